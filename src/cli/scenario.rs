//! The one place the commands read their input files and report diagnostics: a
//! scenario with the files it imports ([`Scenario`]), a policy file ([`read_policy`]),
//! and [`report`], which clears the progress line first and writes the diagnostics as
//! text or, under `--format json`, as JSON Lines (see [`crate::output::report`]).

use crate::diag::{self, Code, Diagnostic, Span};
use crate::pipeline::Files;
use std::path::Path;

/// Reports diagnostics about the file `name` (with its text `source`) on stderr.
pub fn report(diags: &[Diagnostic], name: &str, source: &str) {
    crate::progress::clear();
    crate::output::report(diags, name, source);
}

/// A scenario read from its file, with the files it imports.
pub struct Scenario {
    /// The path as the user gave it, for diagnostics.
    pub name: String,
    pub source: String,
    pub files: Files,
}

impl Scenario {
    /// Reads `path` (within its size limit, as UTF-8) and what it imports; a failure is
    /// reported and gives the exit code.
    pub fn read(path: &Path) -> Result<Scenario, i32> {
        let source = read_as(path, crate::input::Kind::Scenario)?;
        let files = crate::import::read_imports(&source, path);
        Ok(Scenario { name: path.display().to_string(), source, files })
    }

    /// Reports diagnostics about this scenario.
    pub fn report(&self, diags: &[Diagnostic]) {
        report(diags, &self.name, &self.source);
    }

    /// Reports diagnostics about this scenario and gives exit code 1.
    pub fn fail(&self, diags: &[Diagnostic]) -> i32 {
        self.report(diags);
        1
    }
}

/// A policy file (`--policy`), read as a scenario is.
pub struct PolicyText {
    pub name: String,
    pub text: String,
}

impl PolicyText {
    pub fn report(&self, diags: &[Diagnostic]) {
        report(diags, &self.name, &self.text);
    }
}

pub fn read_policy(path: &Path) -> Result<PolicyText, i32> {
    Ok(PolicyText { name: path.display().to_string(), text: read_as(path, crate::input::Kind::Policy)? })
}

/// Reads a file as UTF-8, within its size limit (see [`crate::input`]). Invalid UTF-8 is
/// an `opq::io` error at the first bad byte, with its offset.
fn read_as(path: &Path, kind: crate::input::Kind) -> Result<String, i32> {
    let name = path.display().to_string();
    let bytes = crate::input::read_named(path, kind).map_err(|r| {
        report(&[r.diagnostic(&name, kind)], &name, "");
        1
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let (d, shown) = invalid_utf8(&name, e.as_bytes(), e.utf8_error());
        report(&[d], &name, &shown);
        1
    })
}

/// The diagnostic for a file that is not UTF-8, and the text to show it against (the
/// valid prefix is exact; bad bytes are shown as U+FFFD).
fn invalid_utf8(name: &str, bytes: &[u8], e: std::str::Utf8Error) -> (Diagnostic, String) {
    let at = e.valid_up_to();
    let prefix = &bytes[..at];
    let line = prefix.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = prefix.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    // The prefix is valid UTF-8 by definition.
    let column = std::str::from_utf8(&prefix[line_start..]).map_or(0, |s| s.chars().count()) + 1;
    let shown = String::from_utf8_lossy(bytes).into_owned();
    let d = Diagnostic::error(
        Code::Io,
        format!(
            "{} is not valid UTF-8: byte 0x{:02X} at byte offset {at} (line {line}, column {column})",
            diag::escape_controls(name),
            bytes[at]
        ),
    )
    .at(Span::new(at, at + '\u{fffd}'.len_utf8()), "not UTF-8")
    .help("opq reads scenarios as UTF-8: re-save the file as UTF-8 (e.g. `iconv -f latin1 -t utf-8`)");
    (d, shown)
}
