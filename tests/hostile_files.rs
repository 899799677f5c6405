//! Hostile inputs that need files made at test time (see `tests/hostile/README.md`):
//! FIFOs, links, sparse files of gigabytes, folders around the scenario, a secret in
//! the environment; and links and folders planted in the folder an export writes to. Each runs the real binary with a deadline and checks the coded
//! diagnostic, and that nothing of what opq must not read reaches stderr.

#[path = "support/lsp_frames.rs"]
mod lsp_frames;

use serde_json::{Value, json};
use std::ffi::OsString;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const DEADLINE: Duration = Duration::from_secs(30);
const SECRET: &str = "opq-hostile-secret-5f1b2c";
const LAB: &str = "0=\"init\" 1=\"deadlock\" 2=\"goal\"\n0: 0\n1: 2\n";
const TRA: &str = "2 2 3\n0 0 1 0.5 go\n0 0 0 0.5 go\n0 1 1 1 jump\n";

/// A fresh folder, removed on drop.
struct Dir(PathBuf);

impl Dir {
    fn new(name: &str) -> Dir {
        let d = std::env::temp_dir().join(format!("opq-hostile-files-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }
    fn path(&self, p: &str) -> PathBuf {
        self.0.join(p)
    }
    fn write(&self, p: &str, text: &str) -> PathBuf {
        let f = self.path(p);
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
        std::fs::write(&f, text).unwrap();
        f
    }
    /// A sparse file of `len` bytes (zeros), which costs no disk.
    fn sparse(&self, p: &str, len: u64) -> PathBuf {
        let f = self.path(p);
        std::fs::File::create(&f).unwrap().set_len(len).unwrap();
        f
    }
    /// A scenario importing `tra` and `lab`.
    fn importing(&self, p: &str, tra: &str, lab: &str) -> PathBuf {
        self.write(
            p,
            &format!(
                "scenario s\nmodel prism \"{tra}\" labels \"{lab}\"\ntask F goal\nsecret F goal\nobjective opacity\nthresholds 0.5\n"
            ),
        )
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn mkfifo(p: &Path) {
    assert!(Command::new("mkfifo").arg(p).status().unwrap().success());
}

/// Waits for `child` to end, killing it (and failing the test) past [`DEADLINE`].
fn wait_within(child: &mut std::process::Child, what: &str) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(s) = child.try_wait().unwrap() {
            return s;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what} still running after {DEADLINE:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Runs opq with `args` (and the secret in its environment); the exit code and stderr.
fn opq(args: &[OsString]) -> (i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_opq"))
        .args(args)
        .env("OPQ_HOSTILE_SECRET", SECRET)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut pipe = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = pipe.read_to_end(&mut s);
        String::from_utf8_lossy(&s).into_owned()
    });
    let status = wait_within(&mut child, &format!("opq {args:?}"));
    let err = reader.join().unwrap();
    let code = status.code().unwrap_or_else(|| panic!("opq {args:?} ended by a signal: {status:?}\n{err}"));
    assert!(!err.contains(SECRET), "the secret leaked:\n{err}");
    assert!(!err.chars().any(|c| c.is_control() && c != '\n'), "a raw control character in stderr:\n{err:?}");
    (code, err)
}

fn args(a: &[&str], last: &Path) -> Vec<OsString> {
    a.iter().map(OsString::from).chain([last.as_os_str().to_owned()]).collect()
}

/// Runs `opq check FILE` (with `extra` arguments first) and expects `code` in stderr.
fn refused(extra: &[&str], file: &Path, code: &str) -> String {
    let mut a = vec!["check"];
    a.extend_from_slice(extra);
    let (exit, err) = opq(&args(&a, file));
    assert_eq!(exit, 1, "{err}");
    assert!(err.contains(code), "no {code} in:\n{err}");
    err
}

#[test]
fn the_environment_is_not_read_by_path_nor_by_link() {
    let d = Dir::new("environ");
    d.write("m.lab", LAB);
    let s = d.importing("s.opq", "/proc/self/environ", "m.lab");
    refused(&[], &s, "opq::import-outside");
    std::os::unix::fs::symlink("/proc/self/environ", d.path("env.tra")).unwrap();
    let s = d.importing("link.opq", "env.tra", "m.lab");
    refused(&[], &s, "opq::import-outside");
}

#[test]
fn dotdot_leaves_the_folder_only_into_an_import_dir() {
    let d = Dir::new("dotdot");
    const MARKER: &str = "a-line-outside-the-folder";
    d.write("other/m.tra", &format!("{MARKER}\n"));
    d.write("scenario/m.lab", LAB);
    let s = d.importing("scenario/s.opq", "../other/m.tra", "m.lab");
    let err = refused(&[], &s, "opq::import-outside");
    assert!(!err.contains(MARKER), "{err}");
    let s2 = d.importing("scenario/t.opq", "../../../../../../../../etc/passwd", "m.lab");
    refused(&[], &s2, "opq::import-outside");
    // Allowed explicitly, the file is read (and is no model).
    let other = d.path("other");
    let (exit, err) = opq(&args(&["check", "--import-dir", other.to_str().unwrap()], &s));
    assert_eq!(exit, 1);
    assert!(err.contains("opq::import") && !err.contains("opq::import-outside") && err.contains(MARKER), "{err}");
    // A good model there is imported.
    d.write("other/good.tra", TRA);
    let s3 = d.importing("scenario/u.opq", "../other/good.tra", "m.lab");
    let (exit, err) = opq(&args(&["check", "--import-dir", other.to_str().unwrap()], &s3));
    assert!(!err.contains("opq::import-outside") && !err.contains("opq::io"), "exit {exit}: {err}");
}

#[test]
fn fifos_and_devices_are_refused_without_blocking() {
    let d = Dir::new("fifo");
    d.write("m.lab", LAB);
    mkfifo(&d.path("p.tra"));
    let s = d.importing("s.opq", "p.tra", "m.lab");
    refused(&[], &s, "opq::not-a-file");
    std::os::unix::fs::symlink("/dev/zero", d.path("z.tra")).unwrap();
    let s = d.importing("z.opq", "z.tra", "m.lab");
    refused(&[], &s, "opq::import-outside");
    refused(&["--import-dir", "/dev"], &s, "opq::not-a-file");
    let s = d.importing("stdin.opq", "/dev/stdin", "m.lab");
    refused(&[], &s, "opq::import-outside");
}

#[test]
fn huge_scenarios_are_refused_before_they_are_read() {
    let d = Dir::new("huge");
    let nul = d.sparse("nul.opq", 1 << 30);
    let err = refused(&[], &nul, "opq::limit");
    assert!(err.contains("1,073,741,824") && err.contains("67,108,864"), "{err}");
    refused(&[], Path::new("/dev/zero"), "opq::limit");
    let small = d.write("small.opq", "scenario s\n// padding padding padding\n");
    refused(&["--max-input-bytes", "10"], &small, "opq::limit");
    // A NUL file under the limit is a syntax error, not an abort.
    let nul = d.sparse("nul2.opq", 8 << 20);
    refused(&[], &nul, "opq::syntax");
}

#[test]
fn a_huge_unknown_word_is_quoted_short_and_costs_no_suggestion() {
    let d = Dir::new("word");
    let s = d.write("w.opq", &format!("scenario w\n{}\n", "x".repeat(20_000_000)));
    let start = Instant::now();
    let err = refused(&[], &s, "opq::syntax");
    assert!(start.elapsed() < Duration::from_secs(10), "{:?}", start.elapsed());
    assert!(err.len() < 4000, "{} bytes of stderr", err.len());
}

#[test]
fn huge_imports_and_claimed_sizes_are_refused() {
    let d = Dir::new("imports");
    d.write("m.lab", LAB);
    d.sparse("big.tra", 300 << 20);
    let s = d.importing("big.opq", "big.tra", "m.lab");
    let err = refused(&[], &s, "opq::limit");
    assert!(err.contains("314,572,800") && err.contains("268,435,456"), "{err}");
    // A NUL file within the limit is one malformed line, quoted short.
    d.sparse("nul.tra", 50 << 20);
    let s = d.importing("nul.opq", "nul.tra", "m.lab");
    let err = refused(&[], &s, "opq::import");
    assert!(err.len() < 4000, "{} bytes of stderr", err.len());
    // 25 bytes that claim 20,000,000 states.
    d.write("claim.tra", "20000000 1 1\n0 0 0 1 go\n");
    let s = d.importing("claim.opq", "claim.tra", "m.lab");
    let err = refused(&[], &s, "opq::import");
    assert!(err.contains("20000000 states") && err.contains("describe at most 3 of them"), "{err}");
}

/// The running example, with a policy file of `results`; `opq evaluate`'s outcome.
fn evaluate_policy(d: &Dir, name: &str, policy: &str) -> (i32, String) {
    let s = d.write("run.opq", include_str!("../examples/running_example.opq"));
    let p = d.write(name, policy);
    opq(&[OsString::from("evaluate"), s.into(), "--policy".into(), p.into()])
}

#[test]
fn policy_files_are_bounded() {
    let d = Dir::new("policy");
    let empty = format!("{{\"results\":[{}]}}", vec!["{\"policy\":[]}"; 40_000].join(","));
    let (exit, err) = evaluate_policy(&d, "empty.json", &empty);
    assert_eq!(exit, 1);
    assert!(err.contains("opq::limit") && err.contains("10,000"), "{err}");
    // Fewer empty results: each is an error, cheaply.
    let some = format!("{{\"results\":[{}]}}", vec!["{\"policy\":[]}"; 5_000].join(","));
    let (exit, err) = evaluate_policy(&d, "some.json", &some);
    assert_eq!(exit, 1);
    assert!(err.contains("opq::policy") && err.contains("does not cover"), "{err}");
    // More rows than the product has states.
    let rows = format!("{{\"results\":[{{\"policy\":[{}]}}]}}", vec!["{}"; 100_000].join(","));
    let (exit, err) = evaluate_policy(&d, "rows.json", &rows);
    assert_eq!(exit, 1);
    assert!(err.contains("opq::limit") && err.contains("rows"), "{err}");
    // A file past the limit is not read.
    let s = d.write("run.opq", include_str!("../examples/running_example.opq"));
    let p = d.sparse("big.json", 1 << 30);
    let (exit, err) = opq(&[OsString::from("evaluate"), s.into(), "--policy".into(), p.into()]);
    assert_eq!(exit, 1);
    assert!(err.contains("opq::limit") && err.contains("1,073,741,824"), "{err}");
}

/// `opq lsp` with `importDirs`: the diagnostics of one document.
fn lsp_diagnostics(uri: &str, text: &str, import_dirs: &[&Path]) -> Vec<Value> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_opq"))
        .arg("lsp")
        .env("OPQ_HOSTILE_SECRET", SECRET)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let messages = lsp_frames::read_frames(child.stdout.take().unwrap());
    let mut send = |v: Value| {
        let body = v.to_string();
        let _ = write!(stdin, "Content-Length: {}\r\n\r\n{body}", body.len());
        let _ = stdin.flush();
    };
    let dirs: Vec<String> = import_dirs.iter().map(|d| d.display().to_string()).collect();
    send(json!({ "jsonrpc": "2.0", "id": 1, "method": "initialize",
        "params": { "processId": null, "rootUri": null, "capabilities": {}, "initializationOptions": { "importDirs": dirs } } }));
    send(json!({ "jsonrpc": "2.0", "method": "initialized", "params": {} }));
    send(json!({ "jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {
        "textDocument": { "uri": uri, "languageId": "opq", "version": 1, "text": text } } }));
    let deadline = Instant::now() + DEADLINE;
    let found = loop {
        let left = deadline.saturating_duration_since(Instant::now());
        match messages.recv_timeout(left) {
            Ok(Ok(v)) if v["method"] == "textDocument/publishDiagnostics" => break v,
            Ok(_) => {}
            Err(e) => panic!("no diagnostics from the language server: {e}"),
        }
    };
    let _ = child.kill();
    let _ = child.wait();
    assert!(!found.to_string().contains(SECRET), "the secret leaked: {found}");
    found["params"]["diagnostics"].as_array().cloned().unwrap_or_default()
}

fn codes(diags: &[Value]) -> Vec<String> {
    diags.iter().map(|d| d["code"].as_str().unwrap_or_default().to_string()).collect()
}

#[test]
fn the_language_server_reads_imports_by_the_same_rules() {
    let d = Dir::new("lsp");
    d.write("doc/m.lab", LAB);
    mkfifo(&d.path("doc/p.tra"));
    d.write("other/m.tra", TRA);
    let uri = format!("file://{}", d.path("doc/s.opq").display());
    let text = |tra: &str| {
        format!(
            "scenario s\nmodel prism \"{tra}\" labels \"m.lab\"\ntask F goal\nsecret F goal\nobjective opacity\nthresholds 0.5\n"
        )
    };
    let c = codes(&lsp_diagnostics(&uri, &text("p.tra"), &[]));
    assert!(c.contains(&"opq::not-a-file".to_string()), "{c:?}");
    let c = codes(&lsp_diagnostics(&uri, &text("/proc/self/environ"), &[]));
    assert!(c.contains(&"opq::import-outside".to_string()), "{c:?}");
    let c = codes(&lsp_diagnostics(&uri, &text("../other/m.tra"), &[]));
    assert!(c.contains(&"opq::import-outside".to_string()), "{c:?}");
    let other = d.path("other");
    let c = codes(&lsp_diagnostics(&uri, &text("../other/m.tra"), &[&other]));
    assert!(!c.iter().any(|c| c == "opq::import-outside" || c == "opq::io"), "{c:?}");
}

/// An export folder whose file names are links out of it: a link to a file outside, a
/// dangling link, and a link to a folder. Each is replaced by a new file in the folder,
/// and nothing outside it is written or made.
#[cfg(unix)]
#[test]
fn an_export_never_writes_through_a_link_in_its_folder() {
    let d = Dir::new("export-links");
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq");
    let out = d.path("out");
    std::fs::create_dir_all(&out).unwrap();
    let victim = d.write("o/v", "not opq's to write\n");
    std::os::unix::fs::symlink("../o/v", out.join("product.tra")).unwrap();
    std::os::unix::fs::symlink("../o/made-by-opq", out.join("product.lab")).unwrap();
    std::os::unix::fs::symlink(d.path("o"), out.join("product.sta")).unwrap();
    let (code, err) = opq(&[
        "export".into(),
        "--to".into(),
        "prism".into(),
        scenario.into(),
        "-o".into(),
        out.as_os_str().to_owned(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "not opq's to write\n", "written through a link");
    let outside: Vec<_> = std::fs::read_dir(d.path("o")).unwrap().flatten().map(|e| e.file_name()).collect();
    assert_eq!(outside, ["v"], "a file was made outside the export folder");
    for name in ["product.tra", "product.lab", "product.sta"] {
        let m = std::fs::symlink_metadata(out.join(name)).unwrap();
        assert!(m.is_file(), "{name} is still a link");
        assert!(m.len() > 0, "{name} is empty");
    }
}

/// A folder in place of one of the files is refused before anything is written: the
/// files before it in the list are not replaced either (the folder is never half
/// exported).
#[test]
fn an_export_blocked_by_a_folder_changes_no_file() {
    let d = Dir::new("export-folder");
    let scenario = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq");
    let out = d.path("out");
    let export = || {
        opq(&["export".into(), "--to".into(), "prism".into(), scenario.into(), "-o".into(), out.as_os_str().to_owned()])
    };
    assert_eq!(export().0, 0);
    let mut names: Vec<String> =
        std::fs::read_dir(&out).unwrap().flatten().map(|e| e.file_name().into_string().unwrap()).collect();
    names.sort();
    for n in &names {
        std::fs::write(out.join(n), "old").unwrap();
    }
    // `product.props` comes after the product's own files in the list.
    std::fs::remove_file(out.join("product.props")).unwrap();
    d.write("out/product.props/keep", "a folder that is not empty");
    let (code, err) = export();
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("opq::io") && err.contains("product.props") && err.contains("folder"), "{err}");
    for n in names.iter().filter(|n| *n != "product.props") {
        assert_eq!(std::fs::read_to_string(out.join(n)).unwrap(), "old", "{n} was replaced");
    }
    let mut after: Vec<String> =
        std::fs::read_dir(&out).unwrap().flatten().map(|e| e.file_name().into_string().unwrap()).collect();
    after.sort();
    assert_eq!(after, names, "a temporary file was left");
}

/// Where a test sends opq's stderr.
#[derive(Clone, Copy, Debug)]
enum Stderr {
    /// `/dev/full`: every write fails with ENOSPC.
    Full,
    /// A pipe whose reader is gone before opq starts: every write fails with EPIPE.
    Closed,
}

/// Runs opq with `args` (and `env`), stderr sent to `to`, stdin `input`; its exit code,
/// which must not be a panic's (101) or a signal.
fn with_failing_stderr(args: &[OsString], env: &[(&str, &str)], input: &[u8], to: Stderr) -> i32 {
    let stderr: Stdio = match to {
        Stderr::Full => std::fs::File::options().write(true).open("/dev/full").unwrap().into(),
        Stderr::Closed => {
            let (reader, writer) = std::io::pipe().unwrap();
            drop(reader);
            writer.into()
        }
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_opq"))
        .args(args)
        .envs(env.iter().copied())
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    let _ = stdin.write_all(input);
    drop(stdin);
    let status = wait_within(&mut child, &format!("opq {args:?} (stderr {to:?})"));
    let code = status.code().unwrap_or_else(|| panic!("opq {args:?} (stderr {to:?}) ended by a signal: {status:?}"));
    assert_ne!(code, 101, "opq {args:?} panicked with stderr {to:?}");
    code
}

/// A full or closed stderr loses opq's notes and diagnostics, never its result: no
/// command panics on it (`eprintln!` would), and the exit code stays the command's own.
#[test]
fn a_full_or_closed_stderr_is_no_panic() {
    let d = Dir::new("stderr");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let running = root.join("examples/running_example.opq");
    let plant = root.join("examples/power_plant.opq");
    let bad = d.write("bad.opq", "scenario s\nstates a b\nstates a\ntask F c\n");
    let out = d.path("out");
    let out_arg = out.as_os_str().to_owned();
    let export: Vec<OsString> = ["export", "--to", "prism", running.to_str().unwrap(), "-o"]
        .iter()
        .map(OsString::from)
        .chain([out_arg])
        .collect();
    let lsp_input: Vec<u8> = [
        json!({"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {"capabilities": {}}}),
        json!({"jsonrpc": "2.0", "method": "initialized", "params": {}}),
        json!({"jsonrpc": "2.0", "id": 2, "method": "shutdown"}),
        json!({"jsonrpc": "2.0", "method": "exit"}),
    ]
    .iter()
    .flat_map(|m| {
        let body = m.to_string();
        format!("Content-Length: {}\r\n\r\n{body}", body.len()).into_bytes()
    })
    .collect();
    let trace = [("OPQ_LP_TRACE", "1")];
    for to in [Stderr::Full, Stderr::Closed] {
        assert_eq!(with_failing_stderr(&export, &[], b"", to), 0, "export");
        assert!(std::fs::read_dir(&out).unwrap().count() > 0, "export wrote nothing");
        assert_eq!(with_failing_stderr(&args(&["compile"], &plant), &trace, b"", to), 0, "compile with a trace");
        assert_eq!(with_failing_stderr(&args(&["check"], &bad), &[], b"", to), 1, "check of a bad file");
        assert_eq!(with_failing_stderr(&[OsString::from("lsp")], &[], &lsp_input, to), 0, "lsp");
        // A garbled message makes the server complain on stderr.
        let garbled = b"Content-Length: x\r\n\r\n{}".as_slice();
        with_failing_stderr(&[OsString::from("lsp")], &[], garbled, to);
    }
}

/// The print macros panic when their stream fails: opq writes on stderr through
/// `opq::say!` and `opq::output::report`, on stdout through `opq::output`, and no file of
/// `src/` may use them again.
#[test]
fn no_print_macro_in_the_sources() {
    fn walk(dir: &Path, found: &mut Vec<String>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                walk(&p, found);
            } else if p.extension().is_some_and(|x| x == "rs") {
                let text = std::fs::read_to_string(&p).unwrap();
                for (i, line) in text.lines().enumerate() {
                    let code = line.split("//").next().unwrap_or("");
                    let uses = ["println!", "eprintln!", "print!", "eprint!"].iter().any(|m| {
                        code.match_indices(m).any(|(at, _)| {
                            // Not a longer name ending in the same letters (`say_println!`).
                            !code[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_')
                        })
                    });
                    if uses {
                        found.push(format!("{}:{}: {}", p.display(), i + 1, line.trim()));
                    }
                }
            }
        }
    }
    let mut found = Vec::new();
    walk(&Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), &mut found);
    assert!(found.is_empty(), "print macros (use `opq::say!`):\n{}", found.join("\n"));
}

/// A refusal tells nothing about files outside the folder: a missing one and an
/// existing one get the same text, by `..`, by an absolute path, through a link to a
/// file and through a link to a folder. A missing file inside is still "not found".
#[test]
fn an_outside_file_is_refused_alike_whether_it_exists_or_not() {
    let d = Dir::new("exists");
    d.write("other/yes.tra", TRA);
    d.write("scenario/m.lab", LAB);
    std::os::unix::fs::symlink("../other/yes.tra", d.path("scenario/link-yes.tra")).unwrap();
    std::os::unix::fs::symlink("../other/not.tra", d.path("scenario/link-not.tra")).unwrap();
    std::os::unix::fs::symlink("../other", d.path("scenario/out")).unwrap();
    let other = d.path("other");
    let abs = other.to_str().unwrap();
    let check = |tra: &str| {
        let s = d.importing("scenario/s.opq", tra, "m.lab");
        refused(&[], &s, "opq::import-outside")
    };
    for (yes, not) in [
        ("../other/yes.tra".to_string(), "../other/not.tra".to_string()),
        (format!("{abs}/yes.tra"), format!("{abs}/not.tra")),
        ("link-yes.tra".to_string(), "link-not.tra".to_string()),
        ("out/yes.tra".to_string(), "out/not.tra".to_string()),
        ("out/../other/yes.tra".to_string(), "out/../other/not.tra".to_string()),
    ] {
        let (a, b) = (check(&yes), check(&not));
        assert!(!b.contains("No such file"), "{b}");
        assert_eq!(a.replace("yes.tra", "not.tra"), b, "{yes} and {not} are refused differently");
    }
    // Inside the folder, a missing file is an error of its own.
    let s = d.importing("scenario/s.opq", "sub/not.tra", "m.lab");
    let err = refused(&[], &s, "opq::io");
    assert!(err.contains("No such file") && !err.contains("opq::import-outside"), "{err}");
    // Allowed with `--import-dir`, an outside path is read again, and a missing one is
    // then "not found".
    let s = d.importing("scenario/s.opq", "../other/not.tra", "m.lab");
    let err = refused(&["--import-dir", abs], &s, "opq::io");
    assert!(err.contains("No such file"), "{err}");
}
