//! `opq evaluate`: the exact value and task probability of the policies of a policy file,
//! or of the uniform random policy.

use super::args::{LimitArgs, OutputArgs, ResultFormat, ScenarioArgs, ThresholdArgs};
use super::scenario::{self, Reports, read_policy};
use crate::api;
use crate::diag::{Code, Diagnostic};
use crate::policy::load;
use crate::sim::output;
use crate::syntax::ast::Objective;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// The policy file: the JSON that `opq compile --format json` writes (this or `--uniform` is required).
    #[arg(long, value_name = "FILE", conflicts_with = "uniform")]
    policy: Option<PathBuf>,
    /// Evaluate the uniform random policy over the enabled actions (stop included).
    #[arg(long)]
    uniform: bool,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    #[command(flatten)]
    out: OutputArgs<ResultFormat>,
    #[command(flatten)]
    limits: LimitArgs,
}

pub fn run(a: Args) -> i32 {
    if a.policy.is_none() && !a.uniform {
        return super::usage(
            "`opq evaluate` needs the policy to evaluate",
            "pass `--policy FILE` (what `opq compile --format json` writes) or `--uniform`",
        );
    }
    if a.uniform && a.thresholds.threshold.is_some() {
        return super::usage(
            "`--threshold` picks policies of a `--policy` file; the uniform policy has no threshold",
            "drop `--threshold`, or evaluate a policy file",
        );
    }
    let format = or_exit!(a.out.resolve());
    let sc = or_exit!(scenario::read(&a.scenario.file));
    let pick = &a.scenario.pick;
    let opts = api::Options { limits: a.limits.limits(), ..pick.options(&a.thresholds) };
    let model = match api::build(&sc, &opts) {
        Ok(m) => m,
        Err(e) => return scenario::fail(&e),
    };
    sc.report(model.warnings());
    let (policy_name, file, policies) = match &a.policy {
        None => ("uniform".to_string(), None, vec![model.uniform()]),
        Some(path) => {
            let pt = or_exit!(read_policy(path));
            let (f, w) = match model.load_policies(&pt.text, &pt.name) {
                Ok(x) => x,
                Err(e) => return scenario::fail(&e),
            };
            pt.report(&w);
            let from_file = match f.objective.as_deref() {
                Some("opacity") => Some(Objective::Opacity),
                Some("transparency") => Some(Objective::Transparency),
                _ => None,
            };
            let policies = match a.thresholds.values() {
                Some(ts) => match load::select(f.policies, &ts) {
                    Ok(p) => p,
                    Err(d) => {
                        pt.report(&[d]);
                        return 1;
                    }
                },
                None => f.policies,
            };
            (pt.name.clone(), Some((pt, from_file)), policies)
        }
    };
    // JSON and CSV give the objective's value: the command line's objective, else the
    // scenario's, else the policy file's (the table shows PH and PT both).
    let objective = pick.objective().or(model.objective()).or(file.as_ref().and_then(|f| f.1));
    let mut rows = Vec::new();
    for p in &policies {
        match model.evaluate(p) {
            Ok(e) => rows.push(output::Evaluated {
                threshold: p.threshold,
                label: p.threshold_text.clone(),
                evaluation: e,
                recorded_value: p.recorded_value,
                recorded_task_probability: p.recorded_task_probability,
            }),
            Err(d) => {
                match &file {
                    Some((pt, _)) => pt.report(&[d]),
                    None => sc.report(&[d]),
                }
                return 1;
            }
        }
    }
    let sc_name = model.name();
    let noise = model.noise();
    let out = match (format, objective) {
        (ResultFormat::Table, _) => output::evaluate_table(sc_name, &policy_name, &rows),
        (_, None) => {
            let d = Diagnostic::error(
                Code::Objective,
                "no objective: the scenario, the policy file and the command line give none, and JSON and CSV give its value",
            )
            .help("pass `--objective opacity` (or `transparency`), or `--format table` for both values");
            return sc.fail(&[d]);
        }
        (ResultFormat::Json, Some(objective)) => output::evaluate_json(
            &output::Header { scenario: sc_name, variant: pick.variant.as_deref(), objective, noise: &noise },
            &policy_name,
            &rows,
        ),
        (ResultFormat::Csv, Some(objective)) => output::evaluate_csv(
            &output::Header { scenario: sc_name, variant: pick.variant.as_deref(), objective, noise: &noise },
            &policy_name,
            &rows,
        ),
    };
    crate::output::emit(a.out.target(), out.as_bytes())
}
