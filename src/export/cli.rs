//! The body of `opq export FILE --to FORMAT DIR` (the command line's enum variant
//! calls [`run`]): read the scenario and its imports, export, write the files.

use super::{Request, Target};
use crate::diag::{Code, Diagnostic};
use crate::syntax::ast::Objective;
use std::path::{Path, PathBuf};

#[derive(Copy, Clone, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TargetArg {
    /// The product MDP as PRISM explicit files (.tra .lab .sta) with its property file, and the MDP as files `model prism` imports.
    Prism,
    /// The scenario's MDP as a PRISM-language module.
    PrismModel,
    /// The product MDP in Storm's DRN format, with the property file.
    Storm,
    /// The Markov chain the policy of one threshold induces, and the policy as a scheduler.
    PrismDtmc,
    /// Graphviz DOT of the task and secret DFAs, A_H, the opaque DFA and the product MDP.
    Dot,
    /// The occupancy LP at one threshold in free MPS.
    Mps,
    /// The occupancy LP at one threshold in CPLEX LP format.
    Lp,
}

impl From<TargetArg> for Target {
    fn from(t: TargetArg) -> Self {
        match t {
            TargetArg::Prism => Target::Prism,
            TargetArg::PrismModel => Target::PrismModel,
            TargetArg::Storm => Target::Storm,
            TargetArg::PrismDtmc => Target::PrismDtmc,
            TargetArg::Dot => Target::Dot,
            TargetArg::Mps => Target::Mps,
            TargetArg::Lp => Target::Lp,
        }
    }
}

pub fn run(
    file: &Path,
    to: TargetArg,
    dir: &PathBuf,
    thresholds: Option<Vec<f64>>,
    objective: Option<Objective>,
    variant: Option<String>,
    max_dot_states: usize,
) -> i32 {
    let src = match crate::cli::read(file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let name = file.display().to_string();
    let req =
        Request { objective, thresholds, variant, files: crate::import::read_imports(&src, file), max_dot_states };
    let (files, warnings) = match super::export(&src, to.into(), &req) {
        Ok(x) => x,
        Err(diags) => {
            crate::cli::report(&diags, &name, &src);
            return 1;
        }
    };
    crate::cli::report(&warnings, &name, &src);
    if let Err(e) = std::fs::create_dir_all(dir) {
        let d = Diagnostic::error(Code::Io, format!("cannot create {}: {e}", dir.display()))
            .help("check the path and its permissions");
        crate::cli::report(&[d], &name, "");
        return 1;
    }
    for f in &files {
        if let Err(e) = super::write_file(dir, f) {
            let d = Diagnostic::error(Code::Io, format!("cannot write {}: {e}", dir.join(&f.name).display()))
                .help("check the folder and its permissions");
            crate::cli::report(&[d], &name, "");
            return 1;
        }
    }
    // The list of files written goes to stderr: stdout carries results only.
    eprintln!(
        "{}: wrote {} to {}",
        name,
        files.iter().map(|f| f.name.as_str()).collect::<Vec<_>>().join(", "),
        dir.display()
    );
    0
}
