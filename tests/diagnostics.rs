//! The diagnostics suite: every `.opq` file in `tests/diagnostics/` carries its expected
//! diagnostics inline (see `tests/diagnostics/README.md`) and has the rendered report as
//! a snapshot beside it (`NAME.stderr`). `UPDATE_SNAPSHOTS=1` rewrites the snapshots.

use opq::diag::{self, Code, Diagnostic, Severity, Style};
use opq::pipeline::{self, Options};
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Codes no scenario file can produce: IO errors come from the command line, solver
/// errors are bugs, policy files are not read by the compiler, and simulations run
/// after it.
// `opq::limit` comes from building (compile), not from `opq check`: tests/limits.rs and
// tests/hostile/ cover it.
const NOT_FROM_A_SCENARIO: &[Code] = &[
    Code::Io,
    Code::Solver,
    Code::Policy,
    Code::Simulation,
    Code::Limit,
    Code::SolverFallback,
    Code::Export,
    Code::Render,
    Code::Cancelled,
];

#[derive(Debug)]
struct Expected {
    severity: Severity,
    code: Code,
    /// 1-based line of the primary span; `None` for a diagnostic without a location.
    line: Option<usize>,
    /// Text the message must contain.
    text: String,
    /// Where the annotation is, for failure messages.
    at: usize,
}

#[derive(Debug, Default)]
struct Directives {
    compile: bool,
    /// Plain `opq check`: the file must declare its objective and thresholds.
    check: bool,
    variant: Option<String>,
}

fn directives(source: &str) -> Result<Directives, String> {
    let mut d = Directives::default();
    for (i, line) in source.lines().enumerate() {
        let Some(rest) = line.trim_start().strip_prefix("//@") else { continue };
        let words: Vec<&str> = rest.split_whitespace().collect();
        match words.as_slice() {
            ["compile"] => d.compile = true,
            ["check"] => d.check = true,
            ["variant", v] => d.variant = Some(v.to_string()),
            _ => return Err(format!("line {}: unknown directive `//@{rest}`", i + 1)),
        }
    }
    Ok(d)
}

/// Parses the `//~` annotations of a file.
fn expectations(source: &str) -> Result<Vec<Expected>, String> {
    let mut out = Vec::new();
    for (i, line) in source.lines().enumerate() {
        let Some(at) = line.find("//~") else { continue };
        let rest = &line[at + 3..];
        let marks: String = rest.chars().take_while(|c| matches!(c, '^' | 'v' | '?')).collect();
        let rest = rest[marks.len()..].trim_start();
        let (sev, rest) = rest.split_once(' ').ok_or_else(|| format!("line {}: `//~` needs a severity", i + 1))?;
        let severity = match sev {
            "ERROR" => Severity::Error,
            "WARNING" => Severity::Warning,
            other => return Err(format!("line {}: severity `{other}` is neither ERROR nor WARNING", i + 1)),
        };
        let rest = rest.trim_start();
        let (code, text) = rest.split_once(' ').unwrap_or((rest, ""));
        let code = Code::named(code).ok_or_else(|| format!("line {}: no diagnostic code `{code}`", i + 1))?;
        let line_no = i + 1;
        let target = if marks == "?" {
            None
        } else if marks.chars().all(|c| c == '^') {
            Some(line_no.checked_sub(marks.len()).filter(|&l| l > 0).ok_or("`^` points above the file")?)
        } else if marks.chars().all(|c| c == 'v') {
            Some(line_no + marks.len())
        } else {
            return Err(format!("line {line_no}: mix of `^`, `v` and `?` in `//~{marks}`"));
        };
        out.push(Expected { severity, code, line: target, text: text.trim().to_string(), at: line_no });
    }
    Ok(out)
}

fn line_of(source: &str, d: &Diagnostic) -> Option<usize> {
    d.primary.as_ref().map(|(s, _)| source[..s.start.min(source.len())].matches('\n').count() + 1)
}

fn run(source: &str, dir: &Directives, path: &Path) -> Vec<Diagnostic> {
    // Files a scenario imports (`model prism ...`) lie beside it.
    let files = opq::import::read_imports(source, path);
    if dir.compile {
        let opts = Options { variant: dir.variant.clone(), ..Options::default() };
        match pipeline::compile_with(source, &opts, &files) {
            Ok((_, warnings)) => warnings,
            Err(errors) => errors,
        }
    } else if dir.check {
        pipeline::front_end_for(source, dir.variant.as_deref(), &files, pipeline::Supplied::NONE).1
    } else {
        pipeline::front_end_with(source, dir.variant.as_deref(), &files).1
    }
}

fn sev(s: Severity) -> &'static str {
    match s {
        Severity::Error => "ERROR",
        Severity::Warning => "WARNING",
    }
}

/// Checks one file; returns its problems and the codes it expects.
fn check_file(path: &Path, update: bool) -> (Vec<String>, Vec<Code>) {
    let name = path.file_name().unwrap().to_string_lossy().into_owned();
    let source = std::fs::read_to_string(path).unwrap();
    let mut problems = Vec::new();
    let (dir, expected) = match (directives(&source), expectations(&source)) {
        (Ok(d), Ok(e)) => (d, e),
        (Err(e), _) | (_, Err(e)) => return (vec![format!("{name}: {e}")], Vec::new()),
    };
    if expected.is_empty() {
        problems.push(format!("{name}: no `//~` annotation; every file shows at least one diagnostic"));
    }
    let diags = run(&source, &dir, path);
    let mut matched = vec![false; diags.len()];
    for e in &expected {
        let hit = diags.iter().enumerate().position(|(i, d)| {
            !matched[i]
                && d.severity == e.severity
                && d.code == e.code
                && line_of(&source, d) == e.line
                && d.message.contains(&e.text)
        });
        match hit {
            Some(i) => matched[i] = true,
            None => problems.push(format!(
                "{name}:{}: expected {} {} {} ({}) was not reported",
                e.at,
                sev(e.severity),
                e.code,
                e.line.map_or("without a location".to_string(), |l| format!("on line {l}")),
                if e.text.is_empty() { "any message" } else { &e.text },
            )),
        }
    }
    for (d, _) in diags.iter().zip(&matched).filter(|(_, m)| !**m) {
        problems.push(format!(
            "{name}: unexpected {} {} {}: {}",
            sev(d.severity),
            d.code,
            line_of(&source, d).map_or("without a location".to_string(), |l| format!("on line {l}")),
            d.message
        ));
    }
    let rendered = diag::render(&diags, &name, &source, Style::PLAIN);
    let snap = path.with_extension("stderr");
    if update {
        std::fs::write(&snap, &rendered).unwrap();
    } else {
        match std::fs::read_to_string(&snap) {
            Ok(want) if want == rendered => {}
            Ok(want) => problems.push(format!(
                "{name}: the rendered output differs from {} (UPDATE_SNAPSHOTS=1 rewrites it)\n--- want\n{want}\n--- got\n{rendered}",
                snap.display()
            )),
            Err(_) => problems.push(format!(
                "{name}: no snapshot {}; run with UPDATE_SNAPSHOTS=1 to write it\n{rendered}",
                snap.display()
            )),
        }
    }
    (problems, expected.iter().map(|e| e.code).collect())
}

fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    v.sort();
    v
}

#[test]
fn every_diagnostic_file_reports_what_it_says() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/diagnostics");
    let update = std::env::var_os("UPDATE_SNAPSHOTS").is_some_and(|v| v != "0");
    let mut problems = Vec::new();
    let mut covered = BTreeSet::new();
    let sources = files(&dir, "opq");
    for path in &sources {
        let (p, codes) = check_file(path, update);
        problems.extend(p);
        covered.extend(codes);
    }
    for snap in files(&dir, "stderr") {
        if !snap.with_extension("opq").exists() {
            problems.push(format!("{}: a snapshot without its .opq file", snap.display()));
        }
    }
    assert!(sources.len() >= 25, "only {} diagnostic files", sources.len());
    for c in Code::ALL {
        if !covered.contains(c) && !NOT_FROM_A_SCENARIO.contains(c) {
            problems.push(format!("no file in tests/diagnostics/ expects {c}"));
        }
    }
    assert!(problems.is_empty(), "{} problem(s):\n\n{}", problems.len(), problems.join("\n\n"));
}

#[test]
fn annotations_parse() {
    let src = "a //~ ERROR opq::syntax expected\n//~^^ WARNING unused-label\n//~vv ERROR opq::grid\n//~? ERROR opq::objective\n";
    let e = expectations(src).unwrap_err();
    assert!(e.contains("above the file"), "{e}");
    let e = expectations(&src.replacen("//~^^", "//~^", 1)).unwrap();
    assert_eq!(e.iter().map(|e| e.line).collect::<Vec<_>>(), [Some(1), Some(1), Some(5), None]);
    assert_eq!(e[0].text, "expected");
    assert_eq!(e[1].code, Code::UnusedLabel);
    assert!(expectations("//~ NOTE opq::syntax").is_err());
    assert!(expectations("//~ ERROR opq::nonsense").is_err());
}
