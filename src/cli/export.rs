//! `opq export FILE --to FORMAT --out-dir DIR`: the files other tools read, written
//! into a folder, all of them or none ([`crate::api::Export::write`]).

use super::args::{LimitArgs, ScenarioArgs, ThresholdArgs};
use super::scenario::{self, Reports};
use crate::api::{self, ExportTarget};
use crate::diag::escape_controls;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// The format: PRISM explicit files, a PRISM module, Storm DRN, the induced DTMC, DOT, MPS or CPLEX LP.
    #[arg(long, value_enum)]
    to: ExportTarget,
    /// The folder to write the files into (created if missing; files of the same names in it are replaced).
    #[arg(long, short = 'o', visible_alias = "output", value_name = "DIR")]
    out_dir: PathBuf,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    /// The largest graph `--to dot` draws, in states.
    #[arg(long, value_name = "N", default_value_t = api::MAX_DOT_STATES)]
    max_dot_states: usize,
    #[command(flatten)]
    limits: LimitArgs,
}

pub fn run(a: Args) -> i32 {
    let dir = &a.out_dir;
    let shown = || escape_controls(&dir.display().to_string()).into_owned();
    // A file (or anything else but a folder) of that name is a mistake of the command
    // line, found before anything is compiled.
    if let Ok(m) = std::fs::metadata(dir)
        && !m.is_dir()
    {
        return super::usage(
            &format!("{} exists and is not a folder; `opq export` writes a folder of files", shown()),
            "name a folder with `--out-dir DIR` (it is created if missing)",
        );
    }
    let sc = or_exit!(scenario::read(&a.scenario.file));
    let opts = api::Options { limits: a.limits.limits(), ..a.scenario.pick.options(&a.thresholds) };
    let export = match api::export_files(&sc, &opts, a.to, a.max_dot_states) {
        Ok(x) => x,
        Err(e) => return scenario::fail(&e),
    };
    sc.report(export.warnings());
    if let Err(e) = export.write(dir) {
        return scenario::fail(&e);
    }
    let names = export.names();
    // The list of files written goes to stderr: stdout carries results only.
    crate::say!("{}: wrote {} to {}", escape_controls(sc.name()), names.join(", "), shown());
    0
}
