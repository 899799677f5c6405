//! The one place the commands read their input files and report diagnostics: a
//! scenario with the files it imports ([`Scenario`]), a policy file ([`read_policy`]),
//! and [`report`], which clears the progress line first and writes the diagnostics as
//! text or, under `--format json`, as JSON Lines (see [`crate::output::report`]).

use crate::diag::Diagnostic;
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

/// Reads a file as UTF-8, within its size limit (see [`crate::input::read_text`]); a
/// failure is reported and gives exit code 1.
fn read_as(path: &Path, kind: crate::input::Kind) -> Result<String, i32> {
    crate::input::read_text(path, kind).map_err(|e| {
        let (d, shown) = *e;
        report(&[d], &path.display().to_string(), &shown);
        1
    })
}
