//! `opq simulate`: each policy run on the MDP, its frequencies compared with the LP's
//! values, or (`--policy FILE`) with the exact evaluation of a policy file's policies.

use super::args::{LimitArgs, OutputArgs, ResultFormat, ScenarioArgs, SolverArgs, ThresholdArgs};
use super::scenario::{self, Reports as _, read_policy};
use crate::api;
use crate::diag::{Code, Diagnostic};
use crate::policy::load;
use crate::sim::{Model, Report, Simulator, output};
use crate::syntax::ast::Objective;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    /// Simulate the policies of this file (as `opq evaluate --policy` reads it) instead of compiling; `--threshold` picks among them, the exact evaluation is the reference.
    #[arg(long, value_name = "FILE")]
    policy: Option<PathBuf>,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    /// Runs per policy.
    #[arg(long, value_name = "N", default_value_t = 5000, value_parser = clap::value_parser!(u64).range(1..))]
    runs: u64,
    /// The most runs in all (runs per policy times policies) opq makes before refusing.
    #[arg(long, value_name = "N", default_value_t = crate::sim::DEFAULT_MAX_RUNS)]
    max_runs: u64,
    /// Seed of the random numbers (the same seed gives the same output everywhere).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    #[command(flatten)]
    out: OutputArgs<ResultFormat>,
    #[command(flatten)]
    solver: SolverArgs,
    #[command(flatten)]
    limits: LimitArgs,
}

pub fn run(a: Args) -> i32 {
    let format = or_exit!(a.out.resolve());
    // Refused before anything is compiled; the count of policies is checked once known.
    if let Err(d) = crate::sim::check_runs(a.runs, 1, a.max_runs) {
        super::scenario::report(&[d], "", "");
        return 1;
    }
    let sc = or_exit!(scenario::read(&a.scenario.file));
    let (objective, reports) = match &a.policy {
        Some(policy) => or_exit!(of_policy_file(&a, &sc, policy)),
        None => or_exit!(compiled(&a, &sc)),
    };
    let variant = a.scenario.pick.variant.as_deref();
    let h = output::Header { scenario: &reports.1, variant, objective, noise: &reports.2 };
    let (runs, seed, reports) = (a.runs, a.seed, &reports.0);
    let text = match format {
        ResultFormat::Table => output::simulate_table(h.scenario, objective, runs, seed, reports),
        ResultFormat::Json => output::simulate_json(&h, runs, seed, reports),
        ResultFormat::Csv => output::simulate_csv(&h, runs, seed, reports),
    };
    let code = crate::output::emit(a.out.target(), text.as_bytes());
    let problems: Vec<Diagnostic> = reports.iter().flat_map(|r| r.disagreements()).collect();
    sc.report(&problems);
    if problems.is_empty() { code } else { 1 }
}

/// The reports, the scenario's name and its noisy sensors, cameras or states.
type Reports = (Vec<Report>, String, Vec<crate::model::NoiseSource>);

/// Compiles, then simulates every threshold's policy.
fn compiled(a: &Args, sc: &api::Scenario) -> Result<(Objective, Reports), i32> {
    let opts = api::Options {
        solver: a.solver.solver.into(),
        limits: a.limits.limits(),
        progress: super::progress(),
        ..a.scenario.pick.options(&a.thresholds)
    };
    let compiled = api::compile(sc, &opts).map_err(|e| scenario::fail(&e))?;
    sc.report(compiled.warnings());
    let reports = compiled.simulations(a.runs, a.seed, a.max_runs).map_err(|e| scenario::fail(&e))?;
    Ok((compiled.objective(), (reports, compiled.scenario().to_string(), compiled.noise())))
}

/// Simulates the policies of a policy file beside their exact evaluation.
fn of_policy_file(a: &Args, sc: &api::Scenario, policy: &std::path::Path) -> Result<(Objective, Reports), i32> {
    let pick = &a.scenario.pick;
    let opts = api::Options { limits: a.limits.limits(), ..pick.options(&a.thresholds) };
    let model = api::build(sc, &opts).map_err(|e| scenario::fail(&e))?;
    sc.report(model.warnings());
    let built = model.built();
    let pt = read_policy(policy)?;
    let fail = |d: &[Diagnostic]| {
        pt.report(d);
        1
    };
    let (f, w) = model.load_policies(&pt.text, &pt.name).map_err(|e| scenario::fail(&e))?;
    pt.report(&w);
    // The objective: the command line's, else the scenario's, else the policy file's.
    let from_file = match f.objective.as_deref() {
        Some("opacity") => Some(Objective::Opacity),
        Some("transparency") => Some(Objective::Transparency),
        _ => None,
    };
    let Some(objective) = pick.objective().or(model.objective()).or(from_file) else {
        let d = Diagnostic::error(
            Code::Policy,
            "no objective: the scenario, the policy file and the command line give none",
        )
        .help("pass `--objective opacity` (or `transparency`)");
        return Err(sc.fail(&[d]));
    };
    let policies = match a.thresholds.values() {
        Some(ts) => load::select(f.policies, &ts).map_err(|d| fail(&[d]))?,
        None => f.policies,
    };
    crate::sim::check_runs(a.runs, policies.len(), a.max_runs).map_err(|d| fail(&[d]))?;
    let mut sim = Simulator::new(Model::of_built(built))
        .map_err(|m| sc.fail(&[Diagnostic::error(Code::Simulation, m)]))?
        .with_progress(super::progress());
    let mut reports = Vec::new();
    let n = policies.len();
    for (i, p) in policies.iter().enumerate() {
        if n > 1 {
            sim.progress_label = format!("policy {} of {n}", i + 1);
        }
        let r = crate::sim::simulate_loaded(&mut sim, &built.product, objective, p, a.runs, a.seed)
            .map_err(|m| fail(&[p.error(&m)]))?;
        reports.push(r);
    }
    Ok((objective, (reports, model.name().to_string(), model.noise())))
}
