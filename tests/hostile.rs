//! The hostile-input suite: every `tests/hostile/NAME.opq` is run through the real
//! binary, and must end as its header says, within a deadline, never by a signal.
//!
//! A case's first lines are comments (see `tests/hostile/README.md`):
//!
//! ```text
//! // args: check            opq's arguments; the file's path is appended after them
//! // exit: 1                the exit code
//! // code: opq::limit       optional, repeatable: a code that must appear in stderr
//! // stderr: some text      optional, repeatable: text that must appear in stderr
//! // stdout: some text      optional, repeatable: text that must appear in stdout
//! // timeout: 60            optional: seconds (default 120)
//! ```
//!
//! A `NAME.formula` case is run the same way, but with the text after its header (an
//! LTLf formula) as the last argument instead of the file's path, for `opq ltlf`.
//!
//! Besides, stderr must hold no control character but newlines (diagnostics escape
//! them), whatever the input. Inputs may hold any bytes after the header (invalid UTF-8
//! included); `tests/hostile/open/` holds known findings that are not fixed yet and is
//! not run.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Debug)]
struct Case {
    args: Vec<String>,
    /// The last argument: the file's path, or a `.formula` file's text after the header.
    last: std::ffi::OsString,
    exit: i32,
    codes: Vec<String>,
    stderr: Vec<String>,
    stdout: Vec<String>,
    timeout: Duration,
}

fn parse(path: &Path) -> Result<Case, String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let text = String::from_utf8_lossy(&bytes);
    let (mut args, mut exit, mut codes, mut stderr, mut timeout) = (None, None, Vec::new(), Vec::new(), 120);
    let mut stdout = Vec::new();
    let mut header_lines = 0;
    for line in text.lines() {
        let Some(rest) = line.strip_prefix("// ") else { break };
        header_lines += 1;
        let Some((key, value)) = rest.split_once(':') else { continue };
        let value = value.trim();
        match key {
            "args" => args = Some(value.split_whitespace().map(str::to_string).collect()),
            "exit" => exit = Some(value.parse().map_err(|_| format!("exit `{value}` is not a number"))?),
            "code" => codes.push(value.to_string()),
            "stderr" => stderr.push(value.to_string()),
            "stdout" => stdout.push(value.to_string()),
            "timeout" => timeout = value.parse().map_err(|_| format!("timeout `{value}` is not a number"))?,
            _ => {}
        }
    }
    let last = if path.extension().is_some_and(|e| e == "formula") {
        text.lines().skip(header_lines).collect::<Vec<_>>().join("\n").trim().into()
    } else {
        path.as_os_str().to_owned()
    };
    Ok(Case {
        last,
        args: args.ok_or("no `// args:` line")?,
        exit: exit.ok_or("no `// exit:` line")?,
        codes,
        stderr,
        stdout,
        timeout: Duration::from_secs(timeout),
    })
}

/// Runs one case; `Err` says what went wrong.
fn run(case: &Case) -> Result<(), String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_opq"))
        .args(&case.args)
        .arg(&case.last)
        .stdin(Stdio::null())
        .stdout(if case.stdout.is_empty() { Stdio::null() } else { Stdio::piped() })
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let out_reader = child.stdout.take().map(|mut pipe| {
        std::thread::spawn(move || {
            let mut s = Vec::new();
            let _ = pipe.read_to_end(&mut s);
            s
        })
    });
    let mut pipe = child.stderr.take().expect("piped stderr");
    let reader = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = pipe.read_to_end(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
            break s;
        }
        if start.elapsed() > case.timeout {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("still running after {:?}", case.timeout));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let err = reader.join().unwrap_or_default();
    let err = String::from_utf8_lossy(&err);
    let Some(code) = status.code() else {
        return Err(format!("ended by a signal ({status:?}); stderr:\n{err}"));
    };
    if code != case.exit {
        return Err(format!("exit {code}, expected {}; stderr:\n{err}", case.exit));
    }
    for c in &case.codes {
        if !err.contains(c.as_str()) {
            return Err(format!("no `{c}` in stderr:\n{err}"));
        }
    }
    for t in &case.stderr {
        if !err.contains(t.as_str()) {
            return Err(format!("no `{t}` in stderr:\n{err}"));
        }
    }
    let out = out_reader.map(|r| r.join().unwrap_or_default()).unwrap_or_default();
    let out = String::from_utf8_lossy(&out);
    for t in &case.stdout {
        if !out.contains(t.as_str()) {
            return Err(format!("no `{t}` in stdout:\n{:.2000}", out));
        }
    }
    if let Some(c) = err.chars().find(|&c| c.is_control() && c != '\n') {
        return Err(format!("a raw control character {c:?} in stderr:\n{err:?}"));
    }
    Ok(())
}

#[test]
fn hostile_inputs_end_as_expected() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile");
    let mut paths: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/hostile exists")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "opq" || e == "formula"))
        .collect();
    paths.sort();
    assert!(paths.len() >= 10, "the suite has only {} cases", paths.len());
    // Two at a time: CI has two cores.
    let mut failures = Vec::new();
    for pair in paths.chunks(2) {
        let handles: Vec<_> = pair
            .iter()
            .map(|p| {
                let p = p.clone();
                std::thread::spawn(move || {
                    let r = parse(&p).and_then(|c| run(&c));
                    (p, r)
                })
            })
            .collect();
        for h in handles {
            let (p, r) = h.join().expect("a case thread");
            if let Err(e) = r {
                failures.push(format!("{}: {e}", p.file_name().unwrap_or_default().to_string_lossy()));
            }
        }
    }
    assert!(failures.is_empty(), "{} hostile cases failed:\n{}", failures.len(), failures.join("\n\n"));
}
