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

/// `opq fmt` on files made in a fresh folder.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("opq-fmt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }
    fn file(&self, name: &str, text: &str) -> PathBuf {
        let f = self.0.join(name);
        std::fs::write(&f, text).unwrap();
        f
    }
    /// The folder's entries, sorted (a temporary file left behind shows here).
    fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(&self.0)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

const UNFORMATTED: &str = "scenario x\nstates  a\n";
const FORMATTED: &str = "scenario x\nstates a\n";

fn fmt_files(files: &[&Path]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_opq")).arg("fmt").args(files).output().unwrap()
}

#[cfg(unix)]
#[test]
fn fmt_keeps_the_owner_group_and_mode_of_a_file() {
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        println!("skipped: giving a file to uid 65534 needs root");
        return;
    }
    let d = Scratch::new("owner");
    let f = d.file("theirs.opq", UNFORMATTED);
    std::os::unix::fs::chown(&f, Some(65534), Some(65534)).unwrap();
    std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o640)).unwrap();
    let o = fmt_files(&[&f]);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(&f).unwrap(), FORMATTED);
    let m = std::fs::metadata(&f).unwrap();
    assert_eq!((m.uid(), m.gid(), m.mode() & 0o7777), (65534, 65534, 0o640), "owner, group or mode changed");
    assert_eq!(d.names(), ["theirs.opq"]);
}

#[cfg(unix)]
#[test]
fn fmt_refuses_a_read_only_file_and_formats_the_others() {
    use std::os::unix::fs::PermissionsExt;
    let d = Scratch::new("read-only");
    let ro = d.file("ro.opq", UNFORMATTED);
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o444)).unwrap();
    let ok = d.file("ok.opq", UNFORMATTED);
    let o = fmt_files(&[&ro, &ok]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("opq::io") && err.contains("ro.opq") && err.contains("read-only"), "{err}");
    assert!(o.stdout.is_empty());
    assert_eq!(std::fs::read_to_string(&ro).unwrap(), UNFORMATTED, "a read-only file was replaced");
    assert_eq!(std::fs::metadata(&ro).unwrap().permissions().mode() & 0o777, 0o444);
    assert_eq!(std::fs::read_to_string(&ok).unwrap(), FORMATTED);
    // A read-only file that is already formatted needs no write: no complaint.
    std::fs::set_permissions(&ok, std::fs::Permissions::from_mode(0o444)).unwrap();
    assert_eq!(fmt_files(&[&ok]).status.code(), Some(0));
    assert_eq!(d.names(), ["ok.opq", "ro.opq"]);
}

/// A line appended while `opq fmt` writes its temporary file survives: the file is left
/// as it is and the change reported. The append is made while opq is stopped with its
/// temporary file on disk, before the rename.
#[cfg(target_os = "linux")]
#[test]
fn fmt_leaves_a_file_that_changed_while_it_ran() {
    use std::io::Write;
    use std::time::{Duration, Instant};
    let d = Scratch::new("changed");
    let body = format!("{UNFORMATTED}{}", "// a comment line, to give the file some size\n".repeat(200_000));
    let mut caught = 0;
    for _ in 0..20 {
        let f = d.file("x.opq", &body);
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_opq"))
            .arg("fmt")
            .arg(&f)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let pid = child.id() as libc::pid_t;
        let temporary = || d.names().iter().any(|n| n.contains(".opq-tmp."));
        let start = Instant::now();
        while !temporary() && start.elapsed() < Duration::from_secs(20) && child.try_wait().unwrap().is_none() {}
        // SAFETY: signals to our own child, which has not been waited for.
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        let stopped_in_time = temporary();
        if stopped_in_time {
            std::fs::OpenOptions::new().append(true).open(&f).unwrap().write_all(b"// appended\n").unwrap();
        }
        unsafe { libc::kill(pid, libc::SIGCONT) };
        let o = child.wait_with_output().unwrap();
        if !stopped_in_time {
            continue;
        }
        caught += 1;
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(err.contains("x.opq") && err.contains("changed since opq read it"), "{err}");
        assert_eq!(std::fs::read_to_string(&f).unwrap(), format!("{body}// appended\n"), "the appended line was lost");
        assert_eq!(d.names(), ["x.opq"], "a temporary file was left");
        break;
    }
    assert!(caught > 0, "opq fmt was never caught with its temporary file on disk");
}

#[cfg(unix)]
#[test]
fn fmt_rewrites_only_regular_files() {
    let d = Scratch::new("fifo");
    let fifo = d.0.join("p.opq");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::write(fifo, UNFORMATTED).unwrap())
    };
    // Before, opq wrote the formatted text back into the FIFO, which blocks with no reader.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_opq"))
        .arg("fmt")
        .arg(&fifo)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > std::time::Duration::from_secs(20) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("opq fmt on a FIFO did not finish in 20 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let o = child.wait_with_output().unwrap();
    writer.join().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("p.opq") && err.contains("a FIFO"), "{err}");
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
}
