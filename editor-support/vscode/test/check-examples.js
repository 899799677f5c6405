#!/usr/bin/env node
// Keeps test/examples/ a faithful copy of the repository's examples/*.opq, so that
// every shipped example has a grammar snapshot.
//
//   node test/check-examples.js           fail if a copy is missing, stale or orphaned,
//                                          or if a snapshot input has no .snap yet
//   node test/check-examples.js --update  refresh the copies (then regenerate the
//                                          snapshots: `npm run update:snapshots` does both)
'use strict';

const fs = require('fs');
const path = require('path');

const examplesDir = path.resolve(__dirname, '..', '..', '..', 'examples');
const copiesDir = path.resolve(__dirname, 'examples');
const update = process.argv.includes('--update');

const listOpq = (dir) =>
  fs.existsSync(dir) ? fs.readdirSync(dir).filter((f) => f.endsWith('.opq')).sort() : [];

const examples = listOpq(examplesDir);
if (examples.length === 0) {
  console.error(`check-examples: no .opq files found in ${examplesDir}`);
  process.exit(1);
}

fs.mkdirSync(copiesDir, { recursive: true });
const problems = [];

for (const name of examples) {
  const source = fs.readFileSync(path.join(examplesDir, name));
  const copy = path.join(copiesDir, name);
  const current = fs.existsSync(copy) ? fs.readFileSync(copy) : undefined;
  if (current !== undefined && current.equals(source)) {
    if (!update && !fs.existsSync(copy + '.snap')) {
      problems.push(`test/examples/${name}.snap is missing`);
    }
    continue;
  }
  if (update) {
    fs.writeFileSync(copy, source);
    console.log(`check-examples: copied examples/${name}`);
  } else {
    problems.push(
      current === undefined
        ? `examples/${name} has no copy in test/examples/`
        : `test/examples/${name} differs from examples/${name}`,
    );
  }
}

for (const name of listOpq(copiesDir)) {
  if (examples.includes(name)) continue;
  if (update) {
    fs.rmSync(path.join(copiesDir, name));
    fs.rmSync(path.join(copiesDir, name + '.snap'), { force: true });
    console.log(`check-examples: removed test/examples/${name} (no longer in examples/)`);
  } else {
    problems.push(`test/examples/${name} has no counterpart in examples/`);
  }
}

// Every other snapshot input in test/ needs its committed .snap too: the snapshot tool
// would otherwise write a fresh one and pass.
for (const name of listOpq(__dirname)) {
  if (name.endsWith('.test.opq')) continue;
  if (!fs.existsSync(path.join(__dirname, name + '.snap'))) {
    problems.push(`test/${name}.snap is missing`);
  }
}

if (problems.length > 0) {
  for (const p of problems) console.error(`check-examples: ${p}`);
  console.error(
    'check-examples: run `npm run update:snapshots` in editor-support/vscode, ' +
      'review the new .snap files and commit them.',
  );
  process.exit(1);
}
console.log(`check-examples: ${examples.length} example(s) in sync with test/examples/`);
