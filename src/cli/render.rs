//! `opq render`: a picture of the scenario, and with a threshold (one) of its plan.

use super::args::{Format, OutputArgs, PictureFormat, ScenarioArgs, ThresholdArgs};
use super::scenario::{self, Reports};
use crate::api;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    #[command(flatten)]
    out: OutputArgs<PictureFormat>,
}

pub fn run(a: Args) -> i32 {
    let format = match a.out.resolve() {
        Ok(f) => f,
        Err(code) => return code,
    };
    let threshold = match a.thresholds.at_most_one("render") {
        Ok(t) => t,
        Err(code) => return code,
    };
    let sc = match scenario::read(&a.scenario.file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let mut opts = a.scenario.pick.options(&a.thresholds);
    if let Some(t) = threshold {
        (opts.thresholds, opts.threshold_texts) = (Some(vec![t.value]), Some(vec![t.text.clone()]));
    }
    match api::render(&sc, &opts, format.extensions()[0]) {
        Ok((out, warnings)) => {
            sc.report(&warnings);
            super::frontier::write(&a.out, out)
        }
        Err(e) => scenario::fail(&e),
    }
}
