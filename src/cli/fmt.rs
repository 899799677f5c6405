//! `opq fmt [FILE...] [--check]`: scenarios rewritten in the canonical layout
//! ([`crate::formatter`]).

use crate::diag::{Code, Diagnostic};
use crate::formatter;
use crate::output;
use std::io::Read;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario files to format in place; without any, stdin is formatted to stdout.
    #[arg(value_name = "FILE")]
    files: Vec<PathBuf>,
    /// Change nothing; print a diff and exit 1 when a file is not formatted.
    #[arg(long)]
    check: bool,
}

fn report(d: &Diagnostic, name: &str, source: &str) {
    super::scenario::report(std::slice::from_ref(d), name, source);
}

/// Writes to stdout through the one output path (a write error is a diagnostic, a closed
/// pipe ends quietly).
fn out(text: &str) -> bool {
    output::emit(output::Target::Stdout, text.as_bytes()) == 0
}

/// Formats the files in place (stdin to stdout when there are none). With `check`,
/// changes nothing and prints a diff of each file that is not formatted. Exit code 0
/// when all is well, 1 when a file is not formatted (`check`) or cannot be formatted.
pub fn run(a: Args) -> i32 {
    let (files, check) = (&a.files, a.check);
    let mut status = 0;
    let inputs: Vec<Option<&PathBuf>> = if files.is_empty() { vec![None] } else { files.iter().map(Some).collect() };
    for path in inputs {
        let name = path.map_or("<stdin>".to_string(), |p| p.display().to_string());
        let kind = crate::input::Kind::Scenario;
        // Looked at before it is read, so that a change made while it is formatted is seen.
        let original = path.filter(|_| !check).map(|p| output::Original::before_reading(p));
        let bytes = match path {
            Some(p) => crate::input::read_named(p, kind),
            None => {
                let limit = crate::input::settings().limit(kind);
                let mut b = Vec::new();
                match std::io::stdin().lock().take(limit.saturating_add(1)).read_to_end(&mut b) {
                    Ok(n) if n as u64 > limit => {
                        Err(crate::input::Refusal::TooLarge { size: n as u64, limit, at_least: true })
                    }
                    Ok(_) => Ok(b),
                    Err(e) => Err(crate::input::Refusal::Io(e)),
                }
            }
        };
        let source = match bytes.map(String::from_utf8) {
            Ok(Ok(s)) => s,
            Ok(Err(_)) => {
                let d = Diagnostic::error(Code::Io, format!("cannot read {name}: it is not valid UTF-8"))
                    .help("opq reads scenarios as UTF-8: re-save the file as UTF-8");
                report(&d, &name, "");
                status = 1;
                continue;
            }
            Err(r) => {
                report(&r.diagnostic(&name, kind), &name, "");
                status = 1;
                continue;
            }
        };
        let formatted = match formatter::format(&source) {
            Ok(f) => f,
            Err(d) => {
                report(&d, &name, &source);
                status = 1;
                continue;
            }
        };
        if check {
            if formatted != source {
                if !out(&formatter::diff::unified(&name, &source, &formatted)) {
                    return 1;
                }
                status = 1;
            }
        } else if path.is_none() {
            if !out(&formatted) {
                return 1;
            }
        } else if formatted != source {
            let rewritten = match &original {
                Some(Ok(o)) => output::rewrite(o, source.as_bytes(), formatted.as_bytes(), &name),
                Some(Err(e)) => Err(Diagnostic::error(Code::Io, format!("cannot write {name}: {e}"))
                    .help("check that the file and its folder exist and are readable")),
                None => Ok(()),
            };
            if let Err(d) = rewritten {
                report(&d, &name, "");
                status = 1;
            }
        }
    }
    status
}
