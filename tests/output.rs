//! Safe output through the real binary: `-o` onto regular files, links, FIFOs, devices
//! and folders; exports into a folder; long names; signals while a file is written; write
//! errors on stdout; closed pipes.

use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const EXAMPLE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq");

fn opq(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_opq"));
    c.args(args).stdin(Stdio::null());
    c
}

fn run(args: &[&str]) -> Output {
    opq(args).output().expect("opq runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("opq-output-test-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_regular_file_is_replaced_atomically_with_the_format_of_its_extension() {
    let d = scratch("regular");
    let out = d.join("policy.json");
    fs::write(&out, "old").unwrap();
    let o = run(&["compile", EXAMPLE, "--no-timings", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    let v: serde_json::Value = serde_json::from_slice(&fs::read(&out).unwrap()).expect("JSON by the extension");
    assert_eq!(v["scenario"], "running_example");
    let csv = d.join("policy.csv");
    assert_eq!(run(&["compile", EXAMPLE, "-o", csv.to_str().unwrap()]).status.code(), Some(0));
    assert!(fs::read_to_string(&csv).unwrap().lines().next().unwrap().contains(','));
    // Nothing but the two results: no temporary file is left.
    let mut names: Vec<String> =
        fs::read_dir(&d).unwrap().flatten().map(|e| e.file_name().into_string().unwrap()).collect();
    names.sort();
    assert_eq!(names, ["policy.csv", "policy.json"]);
    let _ = fs::remove_dir_all(&d);
}

#[test]
fn unknown_extensions_are_usage_errors_and_write_nothing() {
    let d = scratch("ext");
    let out = d.join("policy.pdf");
    let o = run(&["compile", EXAMPLE, "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("`.pdf`"), "{}", stderr(&o));
    assert!(!out.exists());
    // An explicit format decides instead.
    let o = run(&["compile", EXAMPLE, "--format", "table", "-o", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(fs::read_to_string(&out).unwrap().contains("running_example"));
    let _ = fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn a_link_is_followed_and_stays_a_link() {
    let d = scratch("link");
    let target = d.join("real.json");
    fs::write(&target, "old").unwrap();
    let link = d.join("link.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let o = run(&["compile", EXAMPLE, "-o", link.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link was replaced");
    assert!(fs::read_to_string(&target).unwrap().contains("running_example"));
    let _ = fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn a_fifo_is_written_in_place() {
    use std::os::unix::fs::FileTypeExt;
    let d = scratch("fifo");
    let fifo = d.join("pipe");
    let made = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo runs");
    assert!(made.success());
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || {
            let mut s = String::new();
            fs::File::open(&fifo).unwrap().read_to_string(&mut s).unwrap();
            s
        })
    };
    let o = run(&["compile", EXAMPLE, "--format", "json", "-o", fifo.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let got = reader.join().unwrap();
    assert!(got.contains("running_example"), "{got}");
    assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the FIFO was replaced");
    let _ = fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn a_full_device_is_an_error_and_stays_a_device() {
    use std::os::unix::fs::FileTypeExt;
    let full = Path::new("/dev/full");
    if !full.exists() {
        return;
    }
    let o = run(&["compile", EXAMPLE, "-o", "/dev/full"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("opq::io"), "{}", stderr(&o));
    assert!(fs::symlink_metadata(full).unwrap().file_type().is_char_device(), "/dev/full was replaced");
}

#[cfg(unix)]
#[test]
fn an_export_replaces_a_link_to_a_device_rather_than_writing_it() {
    use std::os::unix::fs::FileTypeExt;
    let full = Path::new("/dev/full");
    if !full.exists() {
        return;
    }
    let d = scratch("export-full");
    std::os::unix::fs::symlink(full, d.join("product.tra")).unwrap();
    let o = run(&["export", "--to", "prism", EXAMPLE, "-o", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(fs::symlink_metadata(d.join("product.tra")).unwrap().is_file(), "the link stayed");
    assert!(fs::read_to_string(d.join("product.tra")).unwrap().lines().count() > 1);
    assert!(fs::symlink_metadata(full).unwrap().file_type().is_char_device());
    let _ = fs::remove_dir_all(&d);
}

/// The names in `d`, sorted.
fn names(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(d).unwrap().flatten().map(|e| e.file_name().into_string().unwrap()).collect();
    v.sort();
    v
}

/// `product.tra` is streamed (product-sized); a write that fails part way (here at the
/// file size limit, `ulimit -f`) is an error, and the folder keeps its old files, with
/// no temporary file left.
#[cfg(target_os = "linux")]
#[test]
fn an_export_that_fails_while_written_leaves_the_folder_as_it_was() {
    use std::os::unix::process::CommandExt;
    let d = scratch("export-fsize");
    let o = run(&["export", "--to", "prism", EXAMPLE, "-o", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let before = names(&d);
    for n in &before {
        fs::write(d.join(n), "old").unwrap();
    }
    let mut c = opq(&["export", "--to", "prism", EXAMPLE, "-o", d.to_str().unwrap()]);
    // SAFETY: only async-signal-safe calls between fork and exec.
    unsafe {
        c.pre_exec(|| {
            // Past the limit a write fails with EFBIG instead of raising SIGXFSZ.
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let limit = libc::rlimit { rlim_cur: 500, rlim_max: 500 };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    let o = c.output().unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("opq::io") && stderr(&o).contains("product.tra"), "{}", stderr(&o));
    assert!(stderr(&o).contains("nothing in"), "{}", stderr(&o));
    assert_eq!(names(&d), before, "a temporary file was left");
    for n in &before {
        assert_eq!(fs::read_to_string(d.join(n)).unwrap(), "old", "{n} changed");
    }
    let _ = fs::remove_dir_all(&d);
}

#[test]
fn a_long_legal_output_name_is_written() {
    let d = scratch("long-name");
    for len in [240, 250, 255] {
        let name = "p".repeat(len - 5) + ".json";
        let out = d.join(&name);
        let o = run(&["compile", EXAMPLE, "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{len} bytes: {}", stderr(&o));
        assert!(fs::read_to_string(&out).unwrap().contains("running_example"));
        // Again, over the file just written.
        let o = run(&["compile", EXAMPLE, "-o", out.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(0), "{len} bytes: {}", stderr(&o));
        fs::remove_file(&out).unwrap();
    }
    assert!(names(&d).is_empty(), "{:?}", names(&d));
    let _ = fs::remove_dir_all(&d);
}

/// SIGINT or SIGTERM while `-o` is written (a JSON result of 18 MB, written as it is made)
/// removes the temporary file, keeps the old result, and ends opq with the signal.
#[cfg(target_os = "linux")]
#[test]
fn an_interrupted_write_leaves_no_temporary_file() {
    use std::os::unix::process::ExitStatusExt;
    use std::time::{Duration, Instant};
    let plant = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/power_plant.opq");
    let temporary = |d: &Path| names(d).into_iter().find(|n| n.contains(".opq-tmp."));
    for (sig, label) in [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM")] {
        let d = scratch(&format!("signal-{sig}"));
        let out = d.join("out.json");
        fs::write(&out, "old").unwrap();
        let mut c = opq(&["compile", plant, "--variant", "long_route", "-o", out.to_str().unwrap()]);
        // A signal ignored by whatever started the tests would stay ignored in opq.
        // SAFETY: only async-signal-safe calls between fork and exec.
        unsafe {
            std::os::unix::process::CommandExt::pre_exec(&mut c, move || {
                libc::signal(sig, libc::SIG_DFL);
                Ok(())
            });
        }
        let mut child = c.stderr(Stdio::piped()).spawn().unwrap();
        let start = Instant::now();
        while temporary(&d).is_none() {
            assert!(child.try_wait().unwrap().is_none(), "{label}: opq ended before its temporary file was seen");
            assert!(start.elapsed() < Duration::from_secs(120), "{label}: no temporary file in 120 s");
            std::thread::sleep(Duration::from_millis(2));
        }
        // SAFETY: a signal to our own child, which has not been waited for.
        assert_eq!(unsafe { libc::kill(child.id() as libc::pid_t, sig) }, 0);
        let o = child.wait_with_output().unwrap();
        assert!(
            o.status.signal() == Some(sig) || o.status.code() == Some(128 + sig),
            "{label}: {:?} {}",
            o.status,
            stderr(&o)
        );
        assert_eq!(temporary(&d), None, "{label}: the temporary file was left");
        assert_eq!(fs::read_to_string(&out).unwrap(), "old", "{label}");
        let _ = fs::remove_dir_all(&d);
    }
}

#[test]
fn a_folder_is_never_replaced() {
    let d = scratch("folder");
    let o = run(&["compile", EXAMPLE, "-o", d.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a regular file"), "{}", stderr(&o));
    assert!(d.is_dir());
    let _ = fs::remove_dir_all(&d);
}

#[cfg(unix)]
#[test]
fn every_command_that_prints_fails_on_a_full_stdout() {
    if !Path::new("/dev/full").exists() {
        return;
    }
    let commands: &[&[&str]] = &[
        &["compile", EXAMPLE],
        &["compile", EXAMPLE, "--format", "table"],
        &["ltlf", "F a & G b"],
        &["ltlf", "F a", "--format", "dot"],
        &["simulate", EXAMPLE, "--runs", "20"],
        &["evaluate", EXAMPLE, "--uniform"],
        &["explain"],
        &["explain", "opq::syntax"],
        &["--help"],
        &["--version"],
    ];
    for args in commands {
        let full = fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = opq(args).stdout(full).stderr(Stdio::piped()).output().unwrap();
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("opq::io") && stderr(&o).contains("stdout"), "{args:?}: {}", stderr(&o));
    }
}

#[test]
fn a_closed_pipe_ends_quietly() {
    // A long output into a pipe whose reader has gone: exit 0, nothing on stderr.
    for args in [&["explain"][..], &["compile", EXAMPLE, "--format", "table"], &["ltlf", "X X X X X X X X a"]] {
        let mut child = opq(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        assert!(o.stderr.is_empty(), "{args:?}: {}", stderr(&o));
    }
}
