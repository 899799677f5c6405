//! The documentation cannot rot: every scenario, command, output, policy file, table of
//! values and link in `README.md` and `docs/*.md` is checked against what opq does.
//!
//! - A ```` ```opq ```` block parses and checks with no error, or, after
//!   `<!-- expect: opq::CODE -->`, reports that code.
//! - Each line of a ```` ```sh ```` block that starts with `opq ` runs through the built
//!   binary and must exit 0. The lines of a block run in order in one temporary folder in
//!   which `examples/`, `tests/` and `docs/` of the repository are at hand, so outputs land
//!   there and a block may read what it wrote.
//! - A ```` ```text ```` block after `<!-- output -->` equals what the last command of the
//!   `sh` block before it printed; a line `...` stands for any number of lines.
//! - A ```` ```json ```` block after `<!-- policy FILE -->` is a policy file that
//!   `opq evaluate FILE --policy` accepts.
//! - A table after `<!-- values FILE: COLUMNS -->` agrees with `tests/expected/examples.txt`
//!   to the digits it shows: each word of COLUMNS names a column, `threshold`, `_` (not
//!   checked), a variant (`-` for the base scenario) for its value, or `VARIANT/task` for
//!   its task probability.
//! - Every relative link names a file that exists, and its `#anchor` a heading there.
//!
//! `<!-- illustrative -->` before a block exempts it.

use opq::diag::Severity;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The pages: the README and the guide.
fn pages() -> Vec<PathBuf> {
    let mut v = vec![PathBuf::from("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(Path::new(ROOT).join("docs"))
        .expect("docs/")
        .flatten()
        .map(|e| PathBuf::from("docs").join(e.file_name()))
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    docs.sort();
    v.extend(docs);
    v
}

fn read(page: &Path) -> String {
    std::fs::read_to_string(Path::new(ROOT).join(page)).unwrap_or_else(|e| panic!("{}: {e}", page.display()))
}

/// A fenced code block or a table, with the HTML comment just before it (blank lines
/// between allowed).
#[derive(Debug)]
struct Block {
    line: usize,
    /// The fence's info string (`opq`, `sh`, `text`, ...), or `table`.
    kind: String,
    marker: Option<String>,
    body: Vec<String>,
}

fn blocks(text: &str) -> Vec<Block> {
    let mut out = Vec::new();
    let mut marker: Option<String> = None;
    let mut lines = text.lines().enumerate().peekable();
    while let Some((i, line)) = lines.next() {
        let t = line.trim();
        if let Some(info) = t.strip_prefix("```") {
            let mut body = Vec::new();
            for (_, l) in lines.by_ref() {
                if l.trim() == "```" {
                    break;
                }
                body.push(l.to_string());
            }
            out.push(Block { line: i + 1, kind: info.trim().to_string(), marker: marker.take(), body });
        } else if t.starts_with('|') {
            let mut body = vec![t.to_string()];
            while let Some((_, l)) = lines.next_if(|(_, l)| l.trim().starts_with('|')) {
                body.push(l.trim().to_string());
            }
            out.push(Block { line: i + 1, kind: "table".into(), marker: marker.take(), body });
        } else if let Some(c) = t.strip_prefix("<!--").and_then(|c| c.strip_suffix("-->")) {
            marker = Some(c.trim().to_string());
        } else if !t.is_empty() {
            marker = None;
        }
    }
    out
}

fn illustrative(b: &Block) -> bool {
    b.marker.as_deref() == Some("illustrative")
}

#[test]
fn every_scenario_checks() {
    let mut problems = Vec::new();
    let mut count = 0;
    for page in pages() {
        for b in blocks(&read(&page)).iter().filter(|b| b.kind == "opq" && !illustrative(b)) {
            count += 1;
            let src = b.body.join("\n");
            let (_, diags) = opq::pipeline::front_end(&src, None);
            let place = format!("{}:{}", page.display(), b.line);
            match b.marker.as_deref().and_then(|m| m.strip_prefix("expect:")) {
                Some(code) => {
                    let code = code.trim();
                    if !diags.iter().any(|d| d.code.as_str() == code) {
                        let got: Vec<&str> = diags.iter().map(|d| d.code.as_str()).collect();
                        problems.push(format!("{place}: expected {code}, got {got:?}"));
                    }
                }
                None => {
                    for d in diags.iter().filter(|d| d.severity == Severity::Error) {
                        problems.push(format!("{place}: {}: {}", d.code, d.message));
                    }
                }
            }
        }
    }
    assert!(count >= 5, "only {count} scenarios found in the docs");
    assert!(problems.is_empty(), "scenarios in the docs that do not check:\n{}", problems.join("\n"));
}

/// A temporary folder that sees the repository's scenarios, removed when dropped.
struct Sandbox(PathBuf);

impl Sandbox {
    fn new(name: &str) -> Sandbox {
        let dir = std::env::temp_dir().join(format!("opq-docs-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("bin")).unwrap();
        std::os::unix::fs::symlink(env!("CARGO_BIN_EXE_opq"), dir.join("bin/opq")).unwrap();
        for d in ["examples", "tests", "docs"] {
            std::os::unix::fs::symlink(Path::new(ROOT).join(d), dir.join(d)).unwrap();
        }
        Sandbox(dir)
    }

    /// Runs one shell line with the built `opq` first on the PATH: its exit status,
    /// stdout and stderr.
    fn run(&self, line: &str) -> (bool, String, String) {
        let path = format!("{}:{}", self.0.join("bin").display(), std::env::var("PATH").unwrap_or_default());
        let out = Command::new("timeout")
            .args(["300", "bash", "-c", line])
            .current_dir(&self.0)
            .env("PATH", path)
            .output()
            .unwrap_or_else(|e| panic!("cannot run `{line}`: {e}"));
        (
            out.status.success(),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    }
}

impl Drop for Sandbox {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The command lines of a `sh` block: continuation lines joined, blank and comment lines
/// dropped.
fn command_lines(body: &[String]) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for l in body {
        let l = l.trim_end();
        match l.strip_suffix('\\') {
            Some(head) => {
                cur.push_str(head);
                cur.push(' ');
            }
            None => {
                cur.push_str(l);
                let line = std::mem::take(&mut cur).trim().to_string();
                if !line.is_empty() && !line.starts_with('#') {
                    out.push(line);
                }
            }
        }
    }
    out
}

/// `expected` with `...` lines standing for any lines, against `actual`; trailing
/// whitespace is ignored.
fn matches(expected: &[&str], actual: &[&str]) -> bool {
    match expected.split_first() {
        None => actual.is_empty(),
        Some((&"...", rest)) => (0..=actual.len()).any(|k| matches(rest, &actual[k..])),
        Some((e, rest)) => {
            actual.split_first().is_some_and(|(a, tail)| a.trim_end() == e.trim_end() && matches(rest, tail))
        }
    }
}

#[test]
fn every_command_runs_and_shows_what_it_prints() {
    let mut problems = Vec::new();
    let mut commands = 0;
    for page in pages() {
        let bs = blocks(&read(&page));
        let mut last_output: Option<(usize, String)> = None;
        for (k, b) in bs.iter().enumerate() {
            let place = format!("{}:{}", page.display(), b.line);
            match b.kind.as_str() {
                "sh" if !illustrative(b) => {
                    last_output = None;
                    let lines: Vec<String> =
                        command_lines(&b.body).into_iter().filter(|l| l.starts_with("opq ")).collect();
                    if lines.is_empty() {
                        continue;
                    }
                    let sandbox = Sandbox::new(&format!("{}-{k}", page.file_stem().unwrap().to_string_lossy()));
                    for line in &lines {
                        commands += 1;
                        let (ok, stdout, stderr) = sandbox.run(line);
                        if !ok {
                            let err: String = stderr.lines().take(8).collect::<Vec<_>>().join("\n    ");
                            problems.push(format!("{place}: `{line}` failed:\n    {err}"));
                        }
                        last_output = Some((b.line, stdout));
                    }
                }
                "text" if b.marker.as_deref() == Some("output") => {
                    let Some((from, stdout)) = &last_output else {
                        problems.push(format!("{place}: an output block without a command before it"));
                        continue;
                    };
                    let expected: Vec<&str> = b.body.iter().map(String::as_str).collect();
                    let actual: Vec<&str> = stdout.lines().collect();
                    if !matches(&expected, &actual) {
                        problems.push(format!(
                            "{place}: the output shown is not what the command at line {from} prints:\n{stdout}"
                        ));
                    }
                }
                "json" if b.marker.as_deref().is_some_and(|m| m.starts_with("policy ")) => {
                    let scenario = b.marker.as_deref().unwrap()["policy ".len()..].trim();
                    let sandbox = Sandbox::new(&format!("{}-{k}", page.file_stem().unwrap().to_string_lossy()));
                    std::fs::write(sandbox.0.join("policy.json"), b.body.join("\n")).unwrap();
                    let (ok, _, stderr) =
                        sandbox.run(&format!("opq evaluate {scenario} --policy policy.json --format json"));
                    if !ok {
                        problems.push(format!("{place}: the policy file is refused:\n{stderr}"));
                    }
                }
                _ => {}
            }
        }
    }
    assert!(commands >= 20, "only {commands} commands found in the docs");
    assert!(problems.is_empty(), "{}", problems.join("\n\n"));
}

/// `tests/expected/examples.txt`: (file, variant, threshold) to (value, task probability).
fn stored_values() -> BTreeMap<(String, String, String), (f64, f64)> {
    let text = read(Path::new("tests/expected/examples.txt"));
    let mut map = BTreeMap::new();
    for line in text.lines().filter(|l| !l.starts_with('#') && !l.trim().is_empty()) {
        let f: Vec<&str> = line.split('\t').collect();
        let t: f64 = f[3].parse().unwrap();
        map.insert(
            (f[0].to_string(), f[1].to_string(), format!("{t}")),
            (f[4].parse().unwrap(), f[5].parse().unwrap()),
        );
    }
    map
}

fn cells(row: &str) -> Vec<String> {
    let row = row.trim().trim_start_matches('|').trim_end_matches('|');
    row.split('|').map(|c| c.trim().trim_matches('`').to_string()).collect()
}

/// Does the number as shown (to its own digits) agree with the exact value?
fn agrees(shown: &str, exact: f64) -> bool {
    let Ok(v) = shown.parse::<f64>() else { return false };
    let digits = shown.split_once('.').map_or(0, |(_, d)| d.len());
    let tolerance = if digits == 0 { 1e-9 } else { 0.5 * 10f64.powi(-(digits as i32)) + 1e-12 };
    (v - exact).abs() <= tolerance
}

#[test]
fn every_table_of_values_matches_the_stored_values() {
    let stored = stored_values();
    let mut problems = Vec::new();
    let mut checked = 0;
    for page in pages() {
        for b in blocks(&read(&page)) {
            let Some(spec) = b.marker.as_deref().and_then(|m| m.strip_prefix("values ")) else { continue };
            let place = format!("{}:{}", page.display(), b.line);
            if b.kind != "table" {
                problems.push(format!("{place}: a values marker before a {} block, not a table", b.kind));
                continue;
            }
            let (file, columns) = spec.split_once(':').expect("values FILE: COLUMNS");
            let columns: Vec<&str> = columns.split_whitespace().collect();
            let Some(tcol) = columns.iter().position(|c| *c == "threshold") else {
                problems.push(format!("{place}: no threshold column"));
                continue;
            };
            for row in b.body.iter().skip(2).map(|r| cells(r)) {
                if row.len() != columns.len() {
                    problems.push(format!(
                        "{place}: a row of {} cells for {} columns: {row:?}",
                        row.len(),
                        columns.len()
                    ));
                    continue;
                }
                let t: f64 = row[tcol].parse().unwrap_or_else(|_| panic!("{place}: threshold {:?}", row[tcol]));
                for (c, col) in columns.iter().enumerate().filter(|(_, c)| !matches!(**c, "_" | "threshold")) {
                    let (variant, task) = match col.strip_suffix("/task") {
                        Some(v) => (v, true),
                        None => (*col, false),
                    };
                    let key = (file.trim().to_string(), variant.to_string(), format!("{t}"));
                    let Some(&(value, task_p)) = stored.get(&key) else {
                        problems.push(format!("{place}: no stored value for {key:?}"));
                        continue;
                    };
                    let exact = if task { task_p } else { value };
                    checked += 1;
                    if !agrees(&row[c], exact) {
                        problems.push(format!("{place}: {col} at {t} shows {}, opq gives {exact}", row[c]));
                    }
                }
            }
        }
    }
    assert!(checked >= 20, "only {checked} values checked");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

/// A heading's anchor, as GitHub and mdBook make it.
fn anchor(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}

/// The lines of a page outside code blocks.
fn prose(text: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let mut fenced = false;
    for l in text.lines() {
        if l.trim().starts_with("```") {
            fenced = !fenced;
        } else if !fenced {
            out.push(l);
        }
    }
    out
}

fn anchors(text: &str) -> Vec<String> {
    prose(text)
        .iter()
        .filter_map(|l| l.trim_start().strip_prefix('#'))
        .map(|h| anchor(h.trim_start_matches('#')))
        .collect()
}

#[test]
fn every_relative_link_resolves() {
    let mut problems = Vec::new();
    let mut checked = 0;
    for page in pages() {
        let text = read(&page);
        for line in prose(&text) {
            // Inline code may show link syntax without being a link.
            let line: String = line.split('`').step_by(2).collect::<Vec<_>>().join(" ");
            let mut rest = line.as_str();
            while let Some(i) = rest.find("](") {
                rest = &rest[i + 2..];
                let Some(end) = rest.find(')') else { break };
                let target = &rest[..end];
                rest = &rest[end..];
                if target.contains("://") || target.starts_with("mailto:") {
                    continue;
                }
                checked += 1;
                let (file, frag) = target.split_once('#').unwrap_or((target, ""));
                let path = if file.is_empty() {
                    Path::new(ROOT).join(&page)
                } else {
                    Path::new(ROOT).join(page.parent().unwrap()).join(file)
                };
                if !path.exists() {
                    problems.push(format!("{}: `{target}`: no file {}", page.display(), path.display()));
                } else if !frag.is_empty()
                    && !anchors(&std::fs::read_to_string(&path).unwrap()).iter().any(|a| a == frag)
                {
                    problems.push(format!("{}: `{target}`: no heading #{frag} there", page.display()));
                }
            }
        }
    }
    assert!(checked >= 20, "only {checked} links found");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}

#[test]
fn the_readme_is_a_front_page() {
    let text = read(Path::new("README.md"));
    let lines = text.lines().count();
    assert!(lines < 250, "README.md has {lines} lines: the guide belongs in docs/");
    // The test command CI runs is the README's.
    let ci = read(Path::new(".ci/run"));
    assert!(text.contains("\ncargo test\n") && ci.contains("\ncargo test\n"), "README and .ci/run run `cargo test`");
}

/// The guide's semantics page is the contract the project follows
/// (`../shared/design/semantics.md` beside the repository, where it is kept): from its
/// first section on, word for word; only the opening paragraph, which cites the paper
/// instead of a file outside the repository, differs.
#[test]
fn the_semantics_page_is_the_contract() {
    let contract = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/design/semantics.md");
    let Ok(contract) = std::fs::read_to_string(&contract) else {
        eprintln!("note: {} is not beside this checkout; the semantics page was not compared", contract.display());
        return;
    };
    let page = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/semantics.md")).unwrap();
    let sections = |s: &str| s.find("\n## ").map(|i| s[i..].to_string()).unwrap_or_default();
    assert!(!sections(&contract).is_empty(), "the contract has no sections");
    assert!(
        sections(&page) == sections(&contract),
        "docs/semantics.md differs from the contract from its first section on: copy the contract's sections over"
    );
}
