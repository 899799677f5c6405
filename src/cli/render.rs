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
    let format = or_exit!(a.out.resolve());
    let threshold = or_exit!(a.thresholds.at_most_one("render"));
    let sc = or_exit!(scenario::read(&a.scenario.file));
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
