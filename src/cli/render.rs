//! `opq render`: a picture of the scenario, and with a threshold (one) of its plan.

use super::args::{Format, OutputArgs, PictureFormat, ScenarioArgs, ThresholdArgs};
use super::scenario::Scenario;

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
    let sc = match Scenario::read(&a.scenario.file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    // The renderer picks the picture by a file name's extension: it is given the
    // format's canonical one.
    let named = std::path::PathBuf::from(format!("picture.{}", format.extensions()[0]));
    let pick = &a.scenario.pick;
    match crate::report::render::command(&sc.source, threshold, pick.objective(), pick.variant.as_deref(), &named) {
        Ok((out, warnings)) => {
            sc.report(&warnings);
            super::frontier::write(&a.out, out)
        }
        Err(diags) => sc.fail(&diags),
    }
}
