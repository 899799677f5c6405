//! `opq explain-play`: one sampled play of a policy and why the observer can (not) tell
//! its secret.

use super::args::{OutputArgs, ReportFormat, ScenarioArgs, ThresholdArgs};
use super::scenario::{self, Reports};
use crate::api;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    /// Seed of the random numbers (the play is the first run of `opq simulate --seed S`).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    out: OutputArgs<ReportFormat>,
}

pub fn run(a: Args) -> i32 {
    let format = or_exit!(a.out.resolve());
    let threshold = match a.thresholds.at_most_one("explain-play") {
        Ok(Some(t)) => t.clone(),
        Ok(None) => {
            return super::usage(
                "`opq explain-play` needs the task threshold to compile for",
                "pass `--threshold EPS`, e.g. `--threshold 0.6`",
            );
        }
        Err(code) => return code,
    };
    let sc = or_exit!(scenario::read(&a.scenario.file));
    let opts = api::Options {
        thresholds: Some(vec![threshold.value]),
        threshold_texts: Some(vec![threshold.text.clone()]),
        ..a.scenario.pick.options(&a.thresholds)
    };
    let compiled = match api::compile(&sc, &opts) {
        Ok(c) => c,
        Err(e) => return scenario::fail(&e),
    };
    let json = format == ReportFormat::Json;
    match crate::report::witness::report(compiled.compiled(), opts.variant.as_deref(), &threshold.text, a.seed, json) {
        Ok(out) => {
            sc.report(compiled.warnings());
            super::frontier::write(&a.out, crate::report::render::Output::Text(out))
        }
        Err(d) => sc.fail(&[d]),
    }
}
