//! Hostile sizes: formulas nested far too deep and models far
//! too large get a coded diagnostic (`opq::nesting`, `opq::limit`) and exit 1, never a
//! signal; formulas up to the stated depth work. The big inputs are generated here rather
//! than committed.

use opq::syntax::{MAX_FORMULA_DEPTH, parse, parse_formula};
use std::process::{Command, Output};

fn opq(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_opq")).args(args).output().expect("run opq")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs `opq ARGS FILE` on a scenario written to a temporary file.
fn opq_on(name: &str, args: &[&str], scenario: &str) -> Output {
    let dir = std::env::temp_dir().join(format!("opq-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.opq"));
    std::fs::write(&path, scenario).unwrap();
    let mut all: Vec<&str> = args.to_vec();
    let p = path.to_str().unwrap();
    all.push(p);
    let out = opq(&all);
    let _ = std::fs::remove_file(&path);
    out
}

fn refused(o: &Output, code: &str) {
    assert_eq!(o.status.code(), Some(1), "exit 1 expected; stderr:\n{}", stderr(o));
    assert!(stderr(o).contains(code), "{code} expected on stderr:\n{}", stderr(o));
}

/// The hostile formulas of the issue, `n` levels deep.
fn deep(n: usize) -> Vec<(&'static str, String)> {
    vec![
        ("not", format!("{}a", "!".repeat(n))),
        ("next", format!("{}a", "X ".repeat(n))),
        ("always", format!("{}a", "G ".repeat(n))),
        ("implies", vec!["a"; n + 1].join(" -> ")),
        ("until", vec!["a"; n + 1].join(" U ")),
        ("and", vec!["a"; n + 1].join(" & ")),
        ("parens", format!("{}a{}", "(".repeat(n), ")".repeat(n))),
    ]
}

#[test]
fn formulas_at_the_depth_limit_parse_and_one_more_level_is_refused_with_its_place() {
    let n = MAX_FORMULA_DEPTH - 1;
    for (what, f) in deep(n) {
        let parsed = parse_formula(&f).unwrap_or_else(|d| panic!("{what}: {}", d.message));
        let mut atoms = 0;
        parsed.for_each_atom(&mut |_, _| atoms += 1);
        assert!(atoms >= 1, "{what}");
        // Every walk over it stays within the stack of a test thread.
        let dfa = opq::ltlf::compile(&parsed).unwrap_or_else(|d| panic!("{what}: {}", d.message));
        assert!(dfa.dfa.n_states() >= 1);
        assert!(!parsed.to_string().is_empty());
        assert_eq!(parsed.clone(), parsed);
        let v = opq::ltlf::eval::values(&parsed, 3, &|i, _| i > 0);
        assert_eq!(v.len(), 3);
    }
    for (what, f) in deep(MAX_FORMULA_DEPTH + 1) {
        let d = parse_formula(&f).expect_err(what);
        assert_eq!(d.code, opq::diag::Code::Nesting, "{what}: {}", d.message);
        let (sp, _) = d.primary.clone().expect("a place");
        assert!(sp.start < f.len() && sp.end <= f.len() && sp.start < sp.end, "{what}: {sp:?}");
        assert!(d.help.is_some(), "{what}");
    }
    // Precedence is unchanged by depth: a long chain is right-nested for `->`.
    let f = parse_formula("a -> b -> c & d | e").unwrap();
    assert_eq!(f.to_string(), "(a -> (b -> ((c & d) | e)))");
}

#[test]
fn opq_ltlf_refuses_ten_thousand_levels_with_a_code() {
    for (what, f) in deep(10_000).into_iter().chain([("parens", format!("{}a{}", "(".repeat(6000), ")".repeat(6000)))])
    {
        let o = opq(&["ltlf", &f]);
        assert_eq!(o.status.code(), Some(1), "{what}: {}", stderr(&o));
        assert!(stderr(&o).contains("opq::nesting"), "{what}: {}", stderr(&o));
    }
}

#[test]
fn opq_ltlf_compiles_a_deep_but_reasonable_formula() {
    // X^500 a: the DFA counts 500 steps, then accepts if `a` holds (and a sink).
    let f = format!("{}a", "X ".repeat(500));
    let o = opq(&["ltlf", "--format", "json", &f]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["states"].as_u64(), Some(503), "{v:.200}");
}

fn scenario_with_task(task: &str) -> String {
    format!(
        "scenario deep\nstates a b\nactions go\ninitial a\ntransitions {{\n a go -> b\n b go -> b\n}}\nobserve {{ a | b }}\ntask {task}\nsecret F b\nobjective opacity\nthresholds 0.5\n"
    )
}

#[test]
fn deep_formulas_in_a_scenario_are_refused_by_check_and_compile() {
    for (what, f) in deep(10_000) {
        let src = scenario_with_task(&f.replace('a', "b"));
        assert!(parse(&src).is_err(), "{what}");
        for cmd in ["check", "compile"] {
            let o = opq_on(&format!("deep-{what}-{cmd}"), &[cmd], &src);
            refused(&o, "opq::nesting");
        }
    }
}

#[test]
fn a_deep_document_does_not_kill_the_language_server() {
    use std::io::Write;
    let text = scenario_with_task(&format!("{}b", "!".repeat(10_000)));
    let uri = "file:///deep.opq";
    let messages = [
        serde_json::json!({"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {"capabilities": {}}}),
        serde_json::json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}),
        serde_json::json!({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {
            "uri": uri, "languageId": "opq", "version": 1, "text": text}}}),
        serde_json::json!({"jsonrpc": "2.0", "id": 2, "method": "textDocument/hover", "params": {
            "textDocument": {"uri": uri}, "position": {"line": 9, "character": 5}}}),
        serde_json::json!({"jsonrpc": "2.0", "id": 3, "method": "shutdown"}),
        serde_json::json!({"jsonrpc": "2.0", "method": "exit"}),
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_opq"))
        .arg("lsp")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // The analysis runs off the request loop, so wait for its diagnostics before shutting
    // the server down (a shutdown first would make them stale).
    let mut reader = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<Vec<u8>>();
    let pump = std::thread::spawn(move || {
        use std::io::Read;
        let mut buf = [0u8; 65536];
        while let Ok(n) = reader.read(&mut buf) {
            if n == 0 || tx.send(buf[..n].to_vec()).is_err() {
                break;
            }
        }
    });
    let send = |stdin: &mut std::process::ChildStdin, m: &serde_json::Value| {
        let body = m.to_string();
        write!(stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
        stdin.flush().unwrap();
    };
    for m in &messages[..4] {
        send(&mut stdin, m);
    }
    let mut seen = Vec::new();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !String::from_utf8_lossy(&seen).contains("publishDiagnostics") {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match rx.recv_timeout(left) {
            Ok(chunk) => seen.extend(chunk),
            Err(_) => break,
        }
    }
    for m in &messages[4..] {
        send(&mut stdin, m);
    }
    drop(stdin);
    let status = child.wait().unwrap();
    pump.join().unwrap();
    seen.extend(rx.try_iter().flatten());
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        use std::io::Read;
        let _ = e.read_to_string(&mut err);
    }
    let stdout = String::from_utf8_lossy(&seen);
    assert_eq!(status.code(), Some(0), "the server exits cleanly after shutdown; stderr:\n{err}");
    assert!(stdout.contains("publishDiagnostics") && stdout.contains("opq::nesting"), "{stdout:.2000}");
    assert!(stdout.contains("\"id\":3"), "the server still answers after the deep document");
}

/// Runs this file's cases of `tests/hostile/` (the `// args:`, `// exit:`, `// code:`
/// header convention; the full runner is `tests/hostile.rs`).
#[test]
fn the_hostile_size_and_depth_cases_are_refused_with_their_codes() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile");
    let mine = ["deep_", "wide_", "three_drones", "half_secret"];
    let mut ran = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if !name.ends_with(".opq") || !mine.iter().any(|m| name.starts_with(m)) {
            continue;
        }
        let text = std::fs::read_to_string(&path).unwrap();
        let header = |key: &str| text.lines().find_map(|l| l.strip_prefix(&format!("// {key}: ")).map(str::to_string));
        let args = header("args").expect("an args line");
        let mut argv: Vec<&str> = args.split_whitespace().collect();
        let p = path.to_str().unwrap();
        argv.push(p);
        let o = opq(&argv);
        let exit: i32 = header("exit").expect("an exit line").parse().unwrap();
        assert_eq!(o.status.code(), Some(exit), "{name}: {}", stderr(&o));
        if let Some(code) = header("code") {
            assert!(stderr(&o).contains(&code), "{name}: {code} expected:\n{}", stderr(&o));
        }
        ran += 1;
    }
    assert!(ran >= 10, "only {ran} cases found");
}

#[test]
fn every_stage_stops_at_its_limit_with_the_size_in_the_message() {
    use opq::limit::Limits;
    use opq::pipeline::{Options, compile};
    let src = "scenario s\ngrid 12 x 12\nstart 0\nregion goal = 143\nregion s = (6,0)..(11,11)\nsensor b binary covers (0,6)..(5,11)\ntask F goal\nsecret F s\nobjective opacity\nthresholds 0.5\n";
    let ok = compile(src, &Options::default());
    assert!(ok.is_ok(), "within the default limits");
    let (c, _) = ok.unwrap();
    let (mdp, opaque, product) = (c.stats.mdp_states, c.stats.opaque_dfa_states, c.stats.product_states);
    // A limit just under each stage's size stops that stage (or an earlier one), with opq::limit.
    for (max, stage) in [(mdp - 1, "model"), (opaque.max(2) - 1, ""), (product - 1, "")] {
        let opts = Options { limits: Limits { max_states: max }, ..Options::default() };
        let err = compile(src, &opts).err().unwrap_or_else(|| panic!("limit {max} must refuse"));
        assert_eq!(err.len(), 1);
        assert_eq!(err[0].code, opq::diag::Code::Limit, "{}", err[0].message);
        assert!(err[0].message.contains(stage), "{}", err[0].message);
        assert!(err[0].help.as_deref().unwrap_or("").contains("--max-states"));
        assert!(err[0].primary.is_some(), "points at a declaration");
    }
}

#[test]
fn a_solver_past_its_limit_is_an_opq_limit_at_the_declarations_that_drive_the_lp() {
    use opq::limit::{Exceeded, Limits};
    use opq::lp::LpError;
    let src = scenario_with_task("F b");
    let e = Exceeded::estimated_entries("clarabel's LDL factor", 380_652_618, 256_000_000, true);
    let d = opq::pipeline::lp_error(&src, "threshold 0.5", LpError::Limit(e), Limits::default());
    assert_eq!(d.len(), 1);
    assert_eq!(d[0].code, opq::diag::Code::Limit);
    assert!(d[0].message.contains("about 380,652,618 entries, over the limit of 256,000,000"), "{}", d[0].message);
    assert!(d[0].primary.is_some() && d[0].help.as_deref().unwrap_or("").contains("--max-states"));
    let e = Exceeded::estimated_entries("clarabel's LDL factor", 1_024_000_001, 256_000_000, false);
    let d = opq::pipeline::lp_error(&src, "threshold 0.5", LpError::Limit(e), Limits::default());
    assert!(d[0].message.contains("more than 1,024,000,001 entries"), "{}", d[0].message);
}

#[test]
fn the_limit_is_documented_and_progress_stays_off_a_pipe() {
    let o = opq(&["explain", "limit"]);
    assert_eq!(o.status.code(), Some(0));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("--max-states") && text.contains("2000000"), "{text}");
    let o = opq_on("progress", &["compile", "--max-states", "100000"], &scenario_with_task("F b"));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("opq: "), "no progress line when stderr is not a terminal: {}", stderr(&o));
    let o = opq(&["compile", "--max-states", "0", "x.opq"]);
    assert_eq!(o.status.code(), Some(2), "a zero limit is a usage error");
}

#[test]
fn export_takes_the_same_limit_as_compile() {
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq");
    let dir = std::env::temp_dir().join(format!("opq-limits-export-{}", std::process::id()));
    let d = dir.to_str().unwrap();
    for to in ["prism", "storm", "mps"] {
        let tight = opq(&["export", "--to", to, "--threshold", "0.5", "--max-states", "3", example, "-o", d]);
        refused(&tight, "opq::limit");
        assert!(stderr(&tight).contains("--max-states 12"), "the help raises the given limit: {}", stderr(&tight));
        let ok = opq(&["export", "--to", to, "--threshold", "0.5", "--max-states", "100000", example, "-o", d]);
        assert_eq!(ok.status.code(), Some(0), "{to}: {}", stderr(&ok));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn check_reports_a_missing_objective_and_threshold_unless_the_command_line_gives_them() {
    let src = "scenario s\nstates a b\nactions go\ninitial a\ntransitions {\n a go -> b\n b go -> b\n}\nobserve { a | b }\ntask F b\nsecret F a\n";
    let o = opq_on("needs", &["check"], src);
    refused(&o, "opq::objective");
    assert!(stderr(&o).contains("opq::threshold") && stderr(&o).contains("--objective"), "{}", stderr(&o));
    // (`--threshold` takes one or more numbers, so the file comes after another flag.)
    // What `compile` will be given, `check` may be given too; then the file is fine.
    let o = opq_on("needs-given", &["check", "--threshold", "0.5", "--objective", "opacity"], src);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = opq_on("needs-compile", &["compile", "--threshold", "0.5", "--objective", "opacity"], src);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // Only the objective given: the threshold is still missing, for both commands.
    for cmd in ["check", "compile"] {
        let o = opq_on("needs-one", &[cmd, "--objective", "opacity"], src);
        refused(&o, "opq::threshold");
        assert!(!stderr(&o).contains("opq::objective"), "{}", stderr(&o));
    }
    let o = opq_on("needs-range", &["check", "--threshold", "1.5", "--objective", "opacity"], src);
    refused(&o, "opq::probability-range");
}

/// Every walk over a formula at the nesting limit, on a thread with a small stack (a
/// quarter of the 2 MiB a spawned thread gets by default, an eighth of the 8 MiB main
/// thread's): parsing, the checker's atom walks, Display, Clone, PartialEq, the LTLf
/// construction and evaluator, the formatter, the language server's index, hover and
/// outline, and the Drop of the deep tree. The parser refuses deeper formulas, so depth
/// 1000 is the worst any walk sees.
#[test]
fn every_formula_walk_at_the_nesting_limit_fits_a_small_stack() {
    let run = || {
        for (what, f) in deep(MAX_FORMULA_DEPTH - 1) {
            let parsed = parse_formula(&f).unwrap_or_else(|d| panic!("{what}: {}", d.message));
            let mut atoms = 0;
            parsed.for_each_atom(&mut |_, _| atoms += 1);
            assert!(atoms >= 1, "{what}");
            let shown = parsed.to_string();
            assert!(shown.matches('a').count() == atoms, "{what}: Display shows every atom");
            let copy = parsed.clone();
            assert!(copy == parsed);
            drop(copy);
            let dfa = opq::ltlf::compile(&parsed).unwrap_or_else(|d| panic!("{what}: {}", d.message));
            assert!(dfa.dfa.n_states() >= 1);
            assert_eq!(opq::ltlf::eval::values(&parsed, 2, &|i, _| i > 0).len(), 2);
            drop(parsed);
            // In a scenario: check, format, and the editor's analysis of the document.
            let src = scenario_with_task(&f.replace('a', "b"));
            let (checked, diags) = opq::pipeline::front_end(&src, None);
            assert!(checked.is_some(), "{what}: {:?}", diags.iter().map(|d| &d.message).collect::<Vec<_>>());
            let formatted = opq::formatter::format(&src).unwrap_or_else(|d| panic!("{what}: {}", d.message));
            assert!(formatted.contains("task"), "{what}");
            let task_line = src.lines().position(|l| l.starts_with("task")).unwrap() as u32;
            opq::lsp::exercise(&[&src], &[(task_line, 5), (task_line, 2000)]);
        }
    };
    let t = std::thread::Builder::new().stack_size(512 * 1024).spawn(run).unwrap();
    t.join().expect("every walk fits 512 KiB of stack at depth 1000");
}
