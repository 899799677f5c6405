#!/usr/bin/env node
// The editor features of `opq lsp` through the language client library: the protocol
// layer of vscode-languageclient (vscode-languageserver-protocol, the same requests and
// types the extension sends), against the real server. A headless VS Code cannot be
// used here: @vscode/test-electron downloads VS Code from update.code.visualstudio.com,
// which this CI cannot reach (only the npm registry is).
//
//   OPQ_BIN=path/to/opq node test/lsp-client.js     (default: ../../target/debug/opq)
'use strict';

const assert = require('assert');
const cp = require('child_process');
const path = require('path');
const rpc = require('vscode-languageserver-protocol/node');

const opq = process.env.OPQ_BIN || path.resolve(__dirname, '..', '..', '..', 'target', 'debug', 'opq');
const uri = 'file:///tmp/opq-vscode-test/edit.opq';
const text = [
  'scenario edit',
  'states  s1 s2 s3',
  'actions go',
  'initial s1',
  'transitions {',
  '  s1 go -> s2: 0.5, s3',
  '  s2 go -> s2',
  '  s3 go -> s3',
  '}',
  'label extra = s3',
  'observe {s1|s2 s3}',
  'objective opacity',
  'task   F s2',
  'secret F s3',
  'thresholds 0.9',
  '',
].join('\n');

/** The position of the first `needle` in `text`, plus `extra` characters (ASCII text). */
function pos(needle, extra = 0) {
  const at = text.indexOf(needle);
  assert(at >= 0, needle);
  const before = text.slice(0, at).split('\n');
  return { line: before.length - 1, character: before[before.length - 1].length + extra };
}

/** `text` with LSP text edits applied. */
function apply(edits) {
  const lines = text.split('\n');
  const offset = (p) => lines.slice(0, p.line).reduce((n, l) => n + l.length + 1, 0) + p.character;
  const sorted = [...edits].sort((a, b) => offset(b.range.start) - offset(a.range.start));
  let out = text;
  for (const e of sorted) {
    out = out.slice(0, offset(e.range.start)) + e.newText + out.slice(offset(e.range.end));
  }
  return out;
}

async function main() {
  const server = cp.spawn(opq, ['lsp'], { stdio: ['pipe', 'pipe', 'inherit'] });
  const conn = rpc.createProtocolConnection(
    new rpc.StreamMessageReader(server.stdout),
    new rpc.StreamMessageWriter(server.stdin),
  );
  const diagnostics = new Promise((resolve) =>
    conn.onNotification(rpc.PublishDiagnosticsNotification.type, (p) => resolve(p)),
  );
  conn.listen();
  const timer = setTimeout(() => {
    console.error('lsp-client: no answer within 60 s');
    process.exit(1);
  }, 60000);

  const init = await conn.sendRequest(rpc.InitializeRequest.type, {
    processId: process.pid,
    rootUri: null,
    capabilities: {},
  });
  const caps = init.capabilities;
  for (const c of ['documentFormattingProvider', 'referencesProvider', 'renameProvider', 'inlayHintProvider']) {
    assert.strictEqual(caps[c], true, c);
  }
  assert.ok(caps.semanticTokensProvider.legend.tokenTypes.includes('enumMember'));
  await conn.sendNotification(rpc.InitializedNotification.type, {});
  await conn.sendNotification(rpc.DidOpenTextDocumentNotification.type, {
    textDocument: { uri, languageId: 'opq', version: 1, text },
  });
  const published = await diagnostics;
  assert.deepStrictEqual(
    published.diagnostics.map((d) => d.code),
    ['opq::unused-label'],
  );
  const doc = { textDocument: { uri } };

  // Formatting.
  const fmt = await conn.sendRequest(rpc.DocumentFormattingRequest.type, {
    ...doc,
    options: { tabSize: 2, insertSpaces: true },
  });
  const formatted = apply(fmt);
  assert.ok(formatted.includes('observe { s1 | s2 s3 }\n'), formatted);
  assert.ok(formatted.includes('task   F s2\nsecret F s3\n'), formatted);

  // References and rename.
  const refs = await conn.sendRequest(rpc.ReferencesRequest.type, {
    ...doc,
    position: pos('s2', 1),
    context: { includeDeclaration: true },
  });
  assert.strictEqual(refs.length, 6);
  const edit = await conn.sendRequest(rpc.RenameRequest.type, { ...doc, position: pos('s3\nthresholds'), newName: 'goal' });
  assert.strictEqual(apply(edit.changes[uri]), text.split('s3').join('goal'));
  await assert.rejects(
    conn.sendRequest(rpc.RenameRequest.type, { ...doc, position: pos('s3\nthresholds'), newName: 's1' }),
    /already names a state/,
  );

  // Semantic tokens: `s1` in `states` first, a state's declaration.
  const tokens = await conn.sendRequest(rpc.SemanticTokensRequest.type, doc);
  assert.deepStrictEqual(tokens.data.slice(0, 5), [1, 8, 2, 0, 1]);

  // Inlay hints: the weight the omitted `s3` takes.
  const hints = await conn.sendRequest(rpc.InlayHintRequest.type, {
    ...doc,
    range: { start: { line: 0, character: 0 }, end: { line: 20, character: 0 } },
  });
  assert.deepStrictEqual(hints.map((h) => h.label), [': 0.5']);

  // Quick fixes: the infeasible threshold, the unused label.
  const fixes = async (needle) =>
    conn.sendRequest(rpc.CodeActionRequest.type, {
      ...doc,
      range: { start: pos(needle), end: pos(needle) },
      context: { diagnostics: [] },
    });
  const lower = await fixes('0.9');
  assert.strictEqual(lower[0].title, 'Lower the threshold to 0.5, the largest achievable task probability');
  assert.ok(apply(lower[0].edit.changes[uri]).endsWith('thresholds 0.5\n'));
  const remove = await fixes('extra');
  assert.strictEqual(apply(remove[0].edit.changes[uri]), text.replace('label extra = s3\n', ''));

  await conn.sendRequest(rpc.ShutdownRequest.type);
  await conn.sendNotification(rpc.ExitNotification.type);
  const code = await new Promise((resolve) => server.on('exit', resolve));
  clearTimeout(timer);
  assert.strictEqual(code, 0);
  console.log('lsp-client: formatting, references, rename, semantic tokens, inlay hints and quick fixes: ok');
}

main().catch((e) => {
  console.error(e);
  process.exit(1);
});
