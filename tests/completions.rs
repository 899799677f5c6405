//! `opq completions SHELL` and `opq man [COMMAND]`: scripts a shell accepts and pages
//! `groff` renders, naming every command.

use std::process::{Command, Output};

fn opq(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_opq")).args(args).output().expect("running opq")
}

/// The commands opq has, from its own help.
fn commands() -> Vec<String> {
    let help = String::from_utf8(opq(&["--help"]).stdout).unwrap();
    let list = help.split("Commands:").nth(1).expect("a list of commands in --help");
    let names: Vec<String> = list
        .lines()
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|n| n != "help")
        .collect();
    assert!(names.len() >= 14 && names.iter().any(|n| n == "compile"), "{names:?}");
    names
}

#[test]
fn every_shell_gets_a_script_naming_every_command() {
    let commands = commands();
    for shell in ["bash", "zsh", "fish", "powershell", "elvish"] {
        let out = opq(&["completions", shell]);
        assert!(out.status.success(), "{shell}: {}", String::from_utf8_lossy(&out.stderr));
        let script = String::from_utf8(out.stdout).unwrap();
        for c in &commands {
            assert!(script.contains(c.as_str()), "the {shell} script does not complete `{c}`");
        }
    }
    assert_eq!(opq(&["completions", "tcsh"]).status.code(), Some(2), "an unknown shell is a usage error");
}

/// Where bash (or zsh) is installed, it parses the script it is given.
#[test]
fn the_shells_accept_their_scripts() {
    for shell in ["bash", "zsh"] {
        if Command::new(shell).arg("-c").arg("true").output().is_err() {
            eprintln!("note: {shell} is not installed; its script was not parsed");
            continue;
        }
        let dir = std::env::temp_dir().join(format!("opq-completions-{}-{shell}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("opq.sh");
        let out = opq(&["completions", shell, "-o", file.to_str().unwrap()]);
        assert!(out.status.success() && out.stdout.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
        let check = Command::new(shell).arg("-n").arg(&file).output().unwrap();
        assert!(check.status.success(), "{shell} -n: {}", String::from_utf8_lossy(&check.stderr));
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn the_manual_has_a_page_for_opq_and_each_command() {
    let commands = commands();
    let main = String::from_utf8(opq(&["man"]).stdout).unwrap();
    assert!(main.contains(".TH opq 1"), "{}", &main[..main.len().min(300)]);
    for c in &commands {
        assert!(main.contains(&c.replace('-', "\\-")), "opq(1) does not list `{c}`");
        let out = opq(&["man", c]);
        assert!(out.status.success(), "opq man {c}: {}", String::from_utf8_lossy(&out.stderr));
        let page = String::from_utf8(out.stdout).unwrap();
        assert!(
            page.contains(&format!(".TH opq\\-{} 1", c.replace('-', "\\-")))
                || page.contains(&format!(".TH opq-{c} 1")),
            "{c}: {}",
            &page[..page.len().min(200)]
        );
        assert!(page.contains("SYNOPSIS"), "{c}");
    }
    let out = opq(&["man", "nope"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("compile"), "the refusal lists the commands");
}

/// Where groff is installed, it renders the pages without a warning.
#[test]
fn groff_renders_the_pages() {
    if Command::new("groff").arg("--version").output().is_err() {
        eprintln!("note: groff is not installed; the pages were not rendered");
        return;
    }
    for args in [vec!["man"], vec!["man", "compile"]] {
        let page = opq(&args).stdout;
        let mut g = Command::new("groff")
            .args(["-man", "-Tutf8", "-ww", "-P-cbou"])
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        use std::io::Write;
        g.stdin.take().unwrap().write_all(&page).unwrap();
        let out = g.wait_with_output().unwrap();
        assert!(out.status.success(), "{args:?}");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains("SYNOPSIS"), "{args:?}: {text}");
        assert!(out.stderr.is_empty(), "groff warns on {args:?}: {}", String::from_utf8_lossy(&out.stderr));
    }
}
