//! `opq fmt` keeps the meaning and is idempotent: every example, every `.opq` file under
//! `tests/`, and 300 generated scenarios with random whitespace and comments between their
//! tokens compile to the same result (or the same diagnostics) before and after, and
//! formatting the output again changes nothing.

use opq::diag::Diagnostic;
use opq::formatter::{format, layout};
use opq::pipeline::{Options, compile};
use opq::sim::Rng;
use std::path::{Path, PathBuf};

/// The diagnostics, without positions (formatting moves text) but with the text under
/// each primary span, whitespace removed.
fn said(ds: &[Diagnostic], at: &str) -> String {
    ds.iter()
        .map(|d| {
            let under: String =
                d.primary.as_ref().and_then(|(s, _)| at.get(s.start..s.end)).unwrap_or("").split_whitespace().collect();
            format!("{:?} {:?} {} [{under}] {:?}\n", d.severity, d.code, d.message, d.help)
        })
        .collect()
}

thread_local! {
    /// Set while a hostile case runs: its verdict is the front end's (see `outcome`).
    static HOSTILE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// What a compilation says. `quick`: the front end's verdict and the lowered MDP only, without solving (the
/// power-plant examples take seconds to solve in a debug build; the ignored test
/// `examples_compile_identically` solves them).
fn outcome(src: &str, variant: Option<&str>, quick: bool) -> String {
    let opts = Options { variant: variant.map(str::to_string), ..Options::default() };
    if quick {
        let (checked, ds) = opq::pipeline::front_end(src, variant);
        // The hostile cases are about sizes that must not be built: their verdict is the
        // front end's, with the checked scenario itself.
        if HOSTILE.with(|h| h.get()) {
            return format!("{}{:?}", said(&ds, src), checked.map(|c| format!("{:?}", c.model)));
        }
        return format!("{}{:?}", said(&ds, src), checked.as_ref().map(opq::model::lower));
    }
    match compile(src, &opts) {
        Ok((c, warnings)) => format!(
            "{}max {:?}\n{:?}\n{:?}\n",
            said(&warnings, src),
            c.max_task_probability,
            c.stats.product_states,
            c.results
        ),
        Err(ds) => said(&ds, src),
    }
}

/// Formats `src` and checks the claims; returns the formatted text.
fn check_file(name: &str, src: &str, variants: &[String], quick: bool) -> Option<String> {
    let out = match format(src) {
        Ok(out) => out,
        Err(d) => {
            // Only a file that does not parse is refused, with its syntax error.
            let e = opq::syntax::parse(src).expect_err(&format!("{name}: fmt refused a file that parses: {d:?}"));
            assert_eq!(e.message, d.message, "{name}");
            return None;
        }
    };
    assert_eq!(format(&out).as_deref(), Ok(out.as_str()), "{name}: a second format changed it:\n{out}");
    assert_eq!(layout(&out), out, "{name}");
    for v in std::iter::once(None).chain(variants.iter().map(|v| Some(v.as_str()))) {
        assert_eq!(
            outcome(src, v, quick),
            outcome(&out, v, quick),
            "{name} (variant {v:?}) means something else formatted:\n{out}"
        );
    }
    Some(out)
}

fn variants(src: &str) -> Vec<String> {
    let Ok(ast) = opq::syntax::parse(src) else { return Vec::new() };
    let ix = opq::syntax::index::Index::build(&ast);
    ix.defs
        .iter()
        .filter(|d| d.kind == opq::syntax::index::DefKind::Variant && d.variant.is_none())
        .map(|d| d.name.clone())
        .collect()
}

fn opq_files(root: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut todo = vec![root.to_path_buf()];
    while let Some(dir) = todo.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                todo.push(p);
            } else if p.extension().is_some_and(|x| x == "opq") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

#[test]
fn every_example_and_test_file_keeps_its_meaning() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let files: Vec<PathBuf> =
        opq_files(&root.join("examples")).into_iter().chain(opq_files(&root.join("tests"))).collect();
    assert!(files.len() >= 30, "only {} files", files.len());
    let mut formatted = 0;
    for f in &files {
        // A file that is not UTF-8 (a hostile case) is refused by the reader before any
        // formatting, as `opq fmt` refuses it.
        let Ok(src) = std::fs::read_to_string(f) else { continue };
        let hostile = f.starts_with(root.join("tests").join("hostile"));
        HOSTILE.with(|h| h.set(hostile));
        let quick = hostile || f.starts_with(root.join("examples"));
        if check_file(&f.display().to_string(), &src, &variants(&src), quick).is_some() {
            formatted += 1;
        }
    }
    // Most of the diagnostics suite parses (only its syntax-* files do not).
    assert!(formatted >= 25, "{formatted} of {} files formatted", files.len());
}

#[test]
#[ignore = "solves the power-plant examples twice: a minute in a debug build"]
fn examples_compile_identically() {
    for f in opq_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")) {
        let src = std::fs::read_to_string(&f).unwrap();
        let out = format(&std::fs::read_to_string(&f).unwrap().replace("\n", "\n\n  ")).unwrap();
        for v in std::iter::once(None).chain(variants(&src).iter().map(|v| Some(v.clone()))) {
            assert_eq!(outcome(&src, v.as_deref(), false), outcome(&out, v.as_deref(), false), "{}", f.display());
        }
    }
}

#[test]
fn the_shipped_examples_are_formatted() {
    // `.ci/run` checks this with `opq fmt --check examples/*.opq` too.
    for f in opq_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("examples")) {
        let src = std::fs::read_to_string(&f).unwrap();
        assert_eq!(format(&src).unwrap(), src, "{} is not formatted (run `opq fmt`)", f.display());
    }
}

/// Glue between tokens: any whitespace or comment the grammar allows there.
fn glue(rng: &mut Rng) -> &'static str {
    const GLUE: &[&str] = &[
        " ",
        " ",
        " ",
        "  ",
        "\t",
        "\n",
        "\n",
        "\n\n\n",
        " /* c */ ",
        "/**/",
        " // note\n",
        "\n  // own line\n",
        "\n/* two\n   lines */\n",
    ];
    GLUE[rng.below(GLUE.len())]
}

fn join(rng: &mut Rng, toks: &[String]) -> String {
    let mut s = String::new();
    for (k, t) in toks.iter().enumerate() {
        if k > 0 {
            // Often a plain space, so that some lines stay whole and get aligned.
            s.push_str(if rng.below(3) == 0 { glue(rng) } else { " " });
        }
        s.push_str(t);
    }
    s + "\n"
}

fn words(s: &str) -> Vec<String> {
    s.split_whitespace().map(str::to_string).collect()
}

fn explicit(rng: &mut Rng, case: usize) -> String {
    let n = 2 + rng.below(5);
    let mut t = words(&format!("scenario e{case} states"));
    t.extend((0..n).map(|i| format!("s{i}")));
    t.extend(words("actions a bb initial"));
    t.extend(words(if rng.below(2) == 0 { "s0 : 1/3 , s1" } else { "s0" }));
    t.extend(words("transitions {"));
    for i in 0..n {
        let rows: &[&[&str]] = if rng.below(2) == 0 { &[&["a"], &["bb"]] } else { &[&["a", "bb"]] };
        for acts in rows {
            t.push(format!("s{i}"));
            t.extend(acts.iter().map(|a| a.to_string()));
            t.push("->".into());
            let k = 1 + rng.below(3);
            let mut targets: Vec<usize> = (0..k).map(|_| rng.below(n)).collect();
            targets.sort_unstable();
            targets.dedup();
            let m = targets.len();
            for (j, s) in targets.iter().enumerate() {
                if j > 0 {
                    t.push(",".into());
                }
                t.push(format!("s{s}"));
                // The last weight is sometimes left out (it takes the rest).
                if j + 1 < m || rng.below(2) == 0 {
                    t.extend(words(&format!(": 1/{m}")));
                }
            }
        }
    }
    t.push("}".into());
    t.extend(words("label never = none label some ="));
    t.push(format!("s{}", rng.below(n)));
    t.extend(words("observe { s0"));
    for i in 1..n {
        if rng.below(2) == 0 {
            t.push("|".into());
        }
        t.push(format!("s{i}"));
    }
    t.push("}".into());
    let f = |rng: &mut Rng| match rng.below(4) {
        0 => format!("G ( ! s{} | never )", rng.below(n)),
        1 => format!("F s{} & F some", rng.below(n)),
        2 => format!("( X s{} ) U ( s{} -> last )", rng.below(n), rng.below(n)),
        _ => format!("F s{} & ! never", 1 + rng.below(n - 1)),
    };
    t.push("task".into());
    t.extend(words(&f(rng)));
    t.push("secret".into());
    t.extend(words(&f(rng)));
    t.extend(words(if rng.below(2) == 0 { "objective opacity" } else { "objective transparency" }));
    t.extend(words("thresholds 0.25 .5"));
    join(rng, &t)
}

fn grid(rng: &mut Rng, case: usize) -> String {
    let (w, h) = (2 + rng.below(2), 2 + rng.below(2));
    let cell = |rng: &mut Rng| -> Vec<String> {
        let (r, c) = (rng.below(h), rng.below(w));
        if rng.below(2) == 0 { vec![format!("{}", r * w + c)] } else { words(&format!("( {r} , {c} )")) }
    };
    let mut t = words(&format!("scenario g{case} grid {w} x {h} slip 0.8 start 0"));
    t.extend(words("region goal ="));
    t.push(format!("{}", w * h - 1));
    t.extend(words("region mid = 1"));
    t.extend(words("sensor s binary covers"));
    t.extend(cell(rng));
    t.extend(words(".. ( 1 , 1 )"));
    t.extend(words("sensor longer_name precise covers"));
    t.extend(cell(rng));
    t.extend(words("task F goal secret F mid objective opacity threshold 0.5"));
    t.extend(words("variant v { without s slip 0.9 }"));
    join(rng, &t)
}

#[test]
fn generated_scenarios_keep_their_meaning() {
    let mut rng = Rng::new(15);
    let (mut formatted, mut compiled) = (0, 0);
    for case in 0..300 {
        let src = if case % 3 == 2 { grid(&mut rng, case) } else { explicit(&mut rng, case) };
        let vs = variants(&src);
        if let Some(out) = check_file(&format!("case {case}"), &src, &vs, false) {
            formatted += 1;
            compiled += usize::from(!outcome(&out, None, false).contains("Error"));
        }
    }
    assert_eq!(formatted, 300);
    // Most compile (the rest have semantic errors the checker reports the same way).
    assert!(compiled >= 200, "only {compiled} compiled");
}

#[test]
fn fmt_check_prints_a_diff_and_fails() {
    let dir = std::env::temp_dir().join(format!("opq-fmt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("x.opq");
    std::fs::write(&f, "scenario x\nstates  a\n").unwrap();
    let opq = env!("CARGO_BIN_EXE_opq");
    let run = |args: &[&str]| std::process::Command::new(opq).args(args).output().unwrap();
    let r = run(&["fmt", "--check", f.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    let diff = String::from_utf8(r.stdout).unwrap();
    assert!(diff.contains("-states  a\n+states a\n"), "{diff}");
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "scenario x\nstates  a\n", "--check changed the file");
    assert_eq!(run(&["fmt", f.to_str().unwrap()]).status.code(), Some(0));
    assert_eq!(std::fs::read_to_string(&f).unwrap(), "scenario x\nstates a\n");
    let r = run(&["fmt", "--check", f.to_str().unwrap()]);
    assert_eq!((r.status.code(), r.stdout.len()), (Some(0), 0));
    // A file that does not parse is refused and left alone.
    std::fs::write(&f, "scenario x\nstates\n").unwrap();
    let r = run(&["fmt", f.to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("opq::syntax"));
    std::fs::remove_dir_all(&dir).unwrap();
}
