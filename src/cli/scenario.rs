//! The one place the commands read their input files and report diagnostics: a
//! scenario through the library ([`read`], an [`api::Scenario`] with the files it
//! imports), a policy file ([`read_policy`]), and [`report`], which clears the progress
//! line first and writes the diagnostics as text or, under `--format json`, as JSON
//! Lines (see [`crate::output::report`]).

use crate::api;
use crate::diag::Diagnostic;
use std::path::Path;

/// Reports diagnostics about the file `name` (with its text `source`) on stderr.
pub fn report(diags: &[Diagnostic], name: &str, source: &str) {
    crate::progress::clear();
    crate::output::report(diags, name, source);
}

/// Reports an error of the library (about the file its diagnostics point into) and
/// gives exit code 1.
pub fn fail(e: &api::Error) -> i32 {
    report(e.diagnostics(), e.file_name(), e.source());
    1
}

/// Reads `path` (within its size limit, as UTF-8) and what it imports; a failure is
/// reported and gives the exit code.
pub fn read(path: &Path) -> Result<api::Scenario, i32> {
    api::Scenario::from_file(path).map_err(|e| fail(&e))
}

/// Diagnostics about a scenario, reported against its text.
pub trait Reports {
    /// Reports diagnostics about this scenario.
    fn report(&self, diags: &[Diagnostic]);

    /// Reports diagnostics about this scenario and gives exit code 1.
    fn fail(&self, diags: &[Diagnostic]) -> i32 {
        self.report(diags);
        1
    }
}

impl Reports for api::Scenario {
    fn report(&self, diags: &[Diagnostic]) {
        report(diags, self.name(), self.source());
    }
}

/// A policy file (`--policy`), read as a scenario is.
pub struct PolicyText {
    pub name: String,
    pub text: String,
}

impl Reports for PolicyText {
    fn report(&self, diags: &[Diagnostic]) {
        report(diags, &self.name, &self.text);
    }
}

pub fn read_policy(path: &Path) -> Result<PolicyText, i32> {
    let name = path.display().to_string();
    crate::input::read_text(path, crate::input::Kind::Policy)
        .map(|text| PolicyText { name: name.clone(), text })
        .map_err(|e| {
            let (d, shown) = *e;
            report(&[d], &name, &shown);
            1
        })
}
