//! `opq check FILE...`: parse and check scenarios without solving them; the diagnostics
//! as text on stderr, or (`--format json`) as the result, one JSON object per line.

use super::args::{CheckFormat, OutputArgs, PickArgs, ThresholdArgs};
use super::scenario::{self, Reports};
use crate::api;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scenario files (`.opq`) to check.
    #[arg(value_name = "FILE", required = true)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    pick: PickArgs,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    #[command(flatten)]
    out: OutputArgs<CheckFormat>,
}

pub fn run(a: Args) -> i32 {
    let format = or_exit!(a.out.resolve());
    if format == CheckFormat::Text && a.out.output.is_some() {
        return super::usage(
            "`opq check` writes the diagnostics as text on stderr; only their JSON goes to a file",
            "pass `--format json` (or name the file `.json`)",
        );
    }
    // In JSON the diagnostics of the files are the result: they go to stdout (or `-o`);
    // a file that cannot be read is reported on stderr, as JSON too.
    let mut status = 0;
    let mut lines = String::new();
    for file in &a.files {
        let sc = match scenario::read(file) {
            Ok(s) => s,
            Err(code) => {
                status = status.max(code);
                continue;
            }
        };
        // What `compile` needs and the file lacks is an error unless given here, as
        // `compile` would be given it.
        let opts = api::Options {
            variant: a.pick.variant.clone(),
            objective: a.pick.objective(),
            thresholds: a.thresholds.values(),
            ..api::Options::default()
        };
        let (ok, diags) = match sc.check_with(&opts) {
            Ok(warnings) => (true, warnings),
            Err(e) => (false, e.diagnostics().to_vec()),
        };
        match format {
            CheckFormat::Text => sc.report(&diags),
            CheckFormat::Json => {
                let quiet = crate::output::quiet();
                for d in diags.iter().filter(|d| d.is_error() || !quiet) {
                    lines.push_str(&crate::diag::json(d, sc.name(), sc.source()));
                    lines.push('\n');
                }
            }
        }
        if ok {
            if format == CheckFormat::Text {
                crate::output::message(&format!("{}: no errors\n", crate::diag::escape_controls(sc.name())));
            }
        } else {
            status = 1;
        }
    }
    if format == CheckFormat::Json {
        let code = crate::output::emit(a.out.target(), lines.as_bytes());
        status = status.max(code);
    }
    status
}
