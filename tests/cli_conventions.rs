//! The conventions every command follows, checked over every command (a table): a
//! command that writes a result accepts `--format json`, writes the same bytes with
//! `-o x.json` as to stdout, refuses `-o x.xyz` with exit code 2, and its JSON validates
//! against docs/schema/opq.schema.json; diagnostics are JSON under `--format json`, with
//! their code and line/column; every flag has a help line; the README's command table
//! lists exactly the commands of `opq --help`.

#[path = "support/schema.rs"]
mod schema;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const RUNNING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq");
const SMALL_DESIGN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/support/small_design.opq");
const NOISY_GRID: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/support/small_noisy.opq");
const NOISY_EXPLICIT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/support/noisy_explicit.opq");

fn opq(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_opq")).args(args).output().expect("running opq")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("opq-conventions-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// A policy file of the running example, for `evaluate` and `simulate --policy`.
fn policy_file() -> String {
    let p = scratch("policy.json");
    if !p.exists() {
        let o = opq(&["compile", RUNNING, "--no-timings", "-o", p.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    }
    p.to_str().unwrap().to_string()
}

/// Every command that writes a result, how to run it, and the `$defs` entry its JSON
/// follows. `lsp` (a protocol on stdin/stdout), `fmt` (rewrites files), `export` (writes
/// a folder, see below), `completions` and `man` (a script and a page, any file name) write
/// no JSON.
fn commands(policy: &str) -> Vec<(&'static str, Vec<String>, &'static str)> {
    let v = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    vec![
        ("compile", v(&["compile", RUNNING, "--no-timings"]), "compile"),
        ("compile --policy none", v(&["compile", RUNNING, "--no-timings", "--policy", "none"]), "compile"),
        ("compile --all-variants", v(&["compile", RUNNING, "--no-timings", "--all-variants"]), "compile"),
        ("compile noisy", v(&["compile", NOISY_GRID, "--no-timings"]), "compile"),
        ("compile noisy --policy none", v(&["compile", NOISY_GRID, "--no-timings", "--policy", "none"]), "compile"),
        ("compile noisy explicit", v(&["compile", NOISY_EXPLICIT, "--no-timings"]), "compile"),
        ("frontier", v(&["frontier", RUNNING]), "frontier"),
        ("explain-play", v(&["explain-play", RUNNING, "--threshold", "0.6"]), "explain_play"),
        ("simulate", v(&["simulate", RUNNING, "--runs", "300"]), "simulate"),
        ("simulate --policy", v(&["simulate", RUNNING, "--runs", "300", "--policy", policy]), "simulate"),
        ("simulate noisy", v(&["simulate", NOISY_GRID, "--runs", "300"]), "simulate"),
        ("evaluate --policy", v(&["evaluate", RUNNING, "--policy", policy]), "evaluate"),
        ("evaluate --uniform", v(&["evaluate", RUNNING, "--uniform"]), "evaluate"),
        ("evaluate noisy", v(&["evaluate", NOISY_EXPLICIT, "--uniform"]), "evaluate"),
        ("design", v(&["design", SMALL_DESIGN, "--top", "2"]), "design"),
        ("design --by-budget", v(&["design", SMALL_DESIGN, "--by-budget"]), "design_by_budget"),
        ("ltlf", v(&["ltlf", "F a & G !b"]), "ltlf"),
        ("explain", v(&["explain"]), "explain"),
        ("explain CODE", v(&["explain", "limit"]), "explain"),
    ]
}

fn run(args: &[String]) -> Output {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    opq(&a)
}

#[test]
fn every_command_writes_json_that_the_schema_accepts_and_the_same_bytes_to_a_file() {
    let schema = schema::opq_schema();
    let policy = policy_file();
    for (name, args, def) in commands(&policy) {
        let mut json = args.clone();
        json.extend(["--format".to_string(), "json".to_string()]);
        let o = run(&json);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", text(&o.stderr));
        let doc: Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{name}: not JSON: {e}"));
        if let Err(e) = schema::validate(&schema, def, &doc) {
            panic!("{name}: the JSON breaks the schema's $defs/{def}:\n{}", e.join("\n"));
        }
        // The extension picks the same format, and the file holds what stdout did.
        let file = scratch(&format!("{}.json", name.replace(' ', "_")));
        let mut to_file = args.clone();
        to_file.extend(["-o".to_string(), file.to_str().unwrap().to_string()]);
        let f = run(&to_file);
        assert_eq!(f.status.code(), Some(0), "{name} -o: {}", text(&f.stderr));
        assert!(f.stdout.is_empty(), "{name} -o wrote to stdout");
        assert_eq!(std::fs::read(&file).unwrap(), o.stdout, "{name}: -o x.json differs from --format json");
        // `--format json -o x.json` agree; `--format json -o x.txt` (a table) do not.
        let mut both = json.clone();
        both.extend(["-o".to_string(), file.to_str().unwrap().to_string()]);
        assert_eq!(run(&both).status.code(), Some(0), "{name}");
        let mut disagree = json.clone();
        disagree.extend(["-o".to_string(), scratch("x.txt").to_str().unwrap().to_string()]);
        let d = run(&disagree);
        assert_eq!(d.status.code(), Some(2), "{name}: --format json -o x.txt: {}", text(&d.stderr));
        assert!(text(&d.stderr).contains("disagree"), "{name}: {}", text(&d.stderr));
    }
}

#[test]
fn an_unknown_output_extension_is_the_same_usage_error_everywhere() {
    let policy = policy_file();
    let mut all = commands(&policy);
    // Commands without JSON still take `-o`, and name their formats by extension.
    let v = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    all.push(("render", v(&["render", RUNNING]), ""));
    all.push(("check", v(&["check", RUNNING]), ""));
    for (name, args, _) in all {
        let out = scratch("result.xyz");
        let mut a = args.clone();
        a.extend(["-o".to_string(), out.to_str().unwrap().to_string()]);
        let o = run(&a);
        assert_eq!(o.status.code(), Some(2), "{name} -o x.xyz: {}", text(&o.stderr));
        let err = text(&o.stderr);
        assert!(err.contains("does not know the output extension `.xyz`"), "{name}: {err}");
        assert!(!out.exists(), "{name} wrote {}", out.display());
    }
}

#[test]
fn pictures_and_tables_follow_format_and_extension() {
    let svg = opq(&["frontier", RUNNING, "--format", "svg"]);
    assert_eq!(svg.status.code(), Some(0), "{}", text(&svg.stderr));
    assert!(text(&svg.stdout).starts_with("<svg"), "frontier --format svg");
    let csv = opq(&["frontier", RUNNING, "--format", "csv"]);
    assert!(text(&csv.stdout).starts_with("task_probability,value,"));
    let png = scratch("frontier.png");
    let o = opq(&["frontier", RUNNING, "--format", "png", "-o", png.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let r = opq(&["render", RUNNING, "--format", "dot"]);
    assert_eq!(r.status.code(), Some(0), "{}", text(&r.stderr));
    assert!(text(&r.stdout).contains("digraph"), "render --format dot");
    // ltlf's table, with the old name kept as an alias.
    let t = opq(&["ltlf", "F a", "--format", "table"]);
    let old = opq(&["ltlf", "F a", "--format", "text"]);
    assert_eq!(t.status.code(), Some(0));
    assert_eq!(t.stdout, old.stdout);
    // simulate and evaluate write CSV, the keys of their JSON as columns.
    let s = opq(&["simulate", RUNNING, "--runs", "200", "--format", "csv"]);
    assert_eq!(s.status.code(), Some(0), "{}", text(&s.stderr));
    let lines: Vec<String> = text(&s.stdout).lines().map(str::to_string).collect();
    assert!(lines[0].starts_with("scenario,variant,objective,reference,runs,seed,threshold,value,task_probability"));
    assert_eq!(lines.len(), 4, "a line per threshold of the file");
    let e = opq(&["evaluate", RUNNING, "--uniform", "--format", "csv"]);
    assert!(text(&e.stdout).starts_with("scenario,variant,objective,policy,threshold,value,task_probability"));
}

#[test]
fn values_without_the_policy_in_every_format() {
    let full = opq(&["compile", RUNNING, "--no-timings", "--format", "json"]);
    let none = opq(&["compile", RUNNING, "--no-timings", "--format", "json", "--policy", "none"]);
    let (f, n): (Value, Value) =
        (serde_json::from_slice(&full.stdout).unwrap(), serde_json::from_slice(&none.stdout).unwrap());
    assert!(n.get("observer").is_none() && n["results"][0].get("policy").is_none());
    assert!(f["observer"].is_array() && f["results"][0]["policy"].is_array());
    for (a, b) in f["results"].as_array().unwrap().iter().zip(n["results"].as_array().unwrap()) {
        assert_eq!(a["value"], b["value"]);
        assert_eq!(a["task_probability"], b["task_probability"]);
    }
    assert_eq!(f["sizes"], n["sizes"]);
    let csv = text(&opq(&["compile", RUNNING, "--format", "csv", "--policy", "none"]).stdout);
    assert_eq!(csv.lines().next(), Some("threshold,value,task_probability"));
    assert_eq!(csv.lines().count(), 4);
    let table = text(&opq(&["compile", RUNNING, "--format", "table", "--policy", "none"]).stdout);
    assert!(table.contains("task probability") && !table.contains("policy for threshold"), "{table}");
    // Every row's memory is named once, in the observer table.
    let observer: Vec<u64> =
        f["observer"].as_array().unwrap().iter().map(|o| o["opaque_state"].as_u64().unwrap()).collect();
    for r in f["results"].as_array().unwrap() {
        for row in r["policy"].as_array().unwrap() {
            assert!(observer.contains(&row["opaque_state"].as_u64().unwrap()), "{row}");
        }
    }
}

/// A scenario with a syntax error on line 2.
fn broken() -> PathBuf {
    let p = scratch("broken.opq");
    std::fs::write(&p, "scenario broken\nstates s0 s1 ->\n").unwrap();
    p
}

fn diagnostic_lines(s: &str) -> Vec<Value> {
    s.lines().map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("not a JSON line: {l}: {e}"))).collect()
}

#[test]
fn diagnostics_are_json_lines_with_code_and_line_and_column() {
    let schema = schema::opq_schema();
    let bad = broken();
    let bad = bad.to_str().unwrap();
    // `check --format json`: the diagnostics are the result, on stdout; several files.
    let o = opq(&["check", RUNNING, bad, "--format", "json"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    let ds = diagnostic_lines(&text(&o.stdout));
    assert!(!ds.is_empty());
    for d in &ds {
        schema::validate(&schema, "diagnostic", d).unwrap_or_else(|e| panic!("{d}: {e:?}"));
    }
    let e = ds.iter().find(|d| d["severity"] == "error").expect("an error");
    assert_eq!(e["code"], "opq::syntax");
    assert_eq!(e["file"], bad);
    assert_eq!(e["spans"][0]["line"], 2, "{e}");
    assert!(e["spans"][0]["column"].as_u64().unwrap() > 1, "{e}");
    // Any command's errors under `--format json`: JSON lines on stderr, nothing on stdout.
    for cmd in [&["compile", bad, "--format", "json"][..], &["simulate", bad, "--format", "json"]] {
        let o = opq(cmd);
        assert_eq!(o.status.code(), Some(1), "{cmd:?}");
        assert!(o.stdout.is_empty());
        let ds = diagnostic_lines(&text(&o.stderr));
        assert_eq!(ds[0]["code"], "opq::syntax", "{cmd:?}");
        assert_eq!(ds[0]["spans"][0]["line"], 2);
    }
    // Into a file: JSON (by extension or without one); text goes to stderr only.
    let file = scratch("diagnostics");
    let o = opq(&["check", bad, "-o", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(diagnostic_lines(&std::fs::read_to_string(&file).unwrap())[0]["code"], "opq::syntax");
    let txt = scratch("diagnostics.txt");
    assert_eq!(opq(&["check", bad, "-o", txt.to_str().unwrap()]).status.code(), Some(2));
    // A clean file: no diagnostic, exit 0.
    let o = opq(&["check", RUNNING, "--format", "json"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(o.stdout.is_empty());
}

#[test]
fn export_writes_a_folder_and_refuses_a_file() {
    let file = scratch("not-a-folder.txt");
    std::fs::write(&file, "x").unwrap();
    let o = opq(&["export", RUNNING, "--to", "mps", "-o", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("exists and is not a folder"), "{}", text(&o.stderr));
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
    // One threshold needed, none given: the file's first, said on stderr.
    let dir = scratch("mps");
    let o = opq(&["export", RUNNING, "--to", "mps", "--out-dir", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let err = text(&o.stderr);
    assert!(err.contains("it uses the file's first, 0.4, of 3"), "{err}");
    assert!(dir.join("occupancy.mps").is_file());
    let given = opq(&["export", RUNNING, "--to", "mps", "--threshold", "0.6", "-o", dir.to_str().unwrap()]);
    assert_eq!(given.status.code(), Some(0));
    assert!(!text(&given.stderr).contains("file's first"));
}

#[test]
fn usage_errors_say_what_is_missing() {
    let o = opq(&["evaluate", RUNNING]);
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(err.contains("--policy") && err.contains("--uniform"), "{err}");
    let o = opq(&["explain-play", RUNNING, "--threshold", "0.4", "0.6"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
}

/// The commands of `opq --help`, each with its one-line description.
fn help_commands() -> Vec<(String, String)> {
    let help = text(&opq(&["--help"]).stdout);
    let list = help.split("Commands:").nth(1).expect("a list of commands in --help");
    list.lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| {
            let mut parts = l.trim().splitn(2, ' ');
            Some((parts.next()?.to_string(), parts.next().unwrap_or("").trim().to_string()))
        })
        .filter(|(n, _)| n != "help")
        .collect()
}

#[test]
fn every_command_and_flag_has_a_help_line() {
    let cmds = help_commands();
    assert!(cmds.len() >= 14, "{cmds:?}");
    for (name, about) in &cmds {
        assert!(!about.is_empty(), "`{name}` has no description in `opq --help`");
        let help = text(&opq(&[name, "--help"]).stdout);
        let options = help.split_once("Arguments:").map_or(help.as_str(), |x| x.1);
        // Every argument and option line is followed by (or holds) its help text.
        let lines: Vec<&str> = options.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let t = l.trim_start();
            // Flags and arguments stand at most 6 columns in; their help is further in.
            let indent = l.len() - t.len();
            let is_item = (t.starts_with('-') || t.starts_with('<') || t.starts_with('[')) && (2..=6).contains(&indent);
            if !is_item {
                continue;
            }
            let inline = t.split("  ").filter(|p| !p.trim().is_empty()).count() > 1;
            let next_is_help = lines.get(i + 1).is_some_and(|n| {
                let nt = n.trim_start();
                !nt.is_empty() && n.len() - nt.len() > indent
            });
            assert!(inline || next_is_help, "`opq {name} --help`: `{t}` has no help line");
        }
    }
}

#[test]
fn the_readme_lists_exactly_the_commands_of_help() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md")).unwrap();
    // The command table: rows `| `opq NAME …` | … |`.
    let listed: Vec<String> = readme
        .lines()
        .filter_map(|l| l.strip_prefix("| `opq "))
        .filter_map(|l| l.split([' ', '`']).next().map(str::to_string))
        .collect();
    let mut want: Vec<String> = help_commands().into_iter().map(|c| c.0).collect();
    let mut got = listed.clone();
    want.sort();
    got.sort();
    got.dedup();
    assert_eq!(got, want, "the README's command table and `opq --help` differ");
}
