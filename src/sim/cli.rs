//! `opq simulate --policy FILE`: the policies of a policy file (numbers or names, see
//! [`super::load`]) simulated on the MDP and compared with their exact evaluation.

use super::{Model, Simulator, load, output};
use crate::cli::{read, read_policy, report};
use crate::diag::{Code, Diagnostic};
use crate::pipeline;
use crate::syntax::ast::Objective;
use std::path::Path;

#[allow(clippy::too_many_arguments)]
pub fn simulate_policy_file(
    file: &Path,
    policy: &Path,
    objective: Option<Objective>,
    thresholds: Option<Vec<f64>>,
    runs: u64,
    seed: u64,
    json: bool,
    variant: Option<String>,
    limits: crate::limit::Limits,
    max_runs: u64,
) -> i32 {
    let src = match read(file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let name = file.display().to_string();
    let files = crate::import::read_imports(&src, file);
    let (built, warnings) = match pipeline::build_with(&src, variant.as_deref(), &files, limits) {
        Ok(x) => x,
        Err(diags) => {
            report(&diags, &name, &src);
            return 1;
        }
    };
    report(&warnings, &name, &src);
    let text = match read_policy(policy) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let pname = policy.display().to_string();
    let (f, w) = match load::load(&text, &Model::of_built(&built)) {
        Ok(x) => x,
        Err(diags) => {
            report(&diags, &pname, &text);
            return 1;
        }
    };
    report(&w, &pname, &text);
    // The objective: the command line's, else the scenario's, else the policy file's.
    let from_file = match f.objective.as_deref() {
        Some("opacity") => Some(Objective::Opacity),
        Some("transparency") => Some(Objective::Transparency),
        _ => None,
    };
    let Some(objective) = objective.or(built.checked.objective).or(from_file) else {
        let d = Diagnostic::error(
            Code::Policy,
            "no objective: the scenario, the policy file and the command line give none",
        )
        .help("pass `--objective opacity` (or `transparency`)");
        report(&[d], &name, &src);
        return 1;
    };
    let policies = match thresholds {
        Some(ts) => match load::select(f.policies, &ts) {
            Ok(p) => p,
            Err(d) => {
                report(&[d], &pname, &text);
                return 1;
            }
        },
        None => f.policies,
    };
    if let Err(d) = super::check_runs(runs, policies.len(), max_runs) {
        report(&[d], &pname, &text);
        return 1;
    }
    let mut sim = match Simulator::new(Model::of_built(&built)) {
        Ok(s) => s.with_progress(crate::progress::hook()),
        Err(m) => {
            report(&[Diagnostic::error(Code::Simulation, m)], &name, &src);
            return 1;
        }
    };
    let mut reports = Vec::new();
    let n = policies.len();
    for (i, p) in policies.iter().enumerate() {
        if n > 1 {
            sim.progress_label = format!("policy {} of {n}", i + 1);
        }
        match super::simulate_loaded(&mut sim, &built.product, objective, p, runs, seed) {
            Ok(r) => reports.push(r),
            Err(m) => {
                report(&[p.error(&m)], &pname, &text);
                return 1;
            }
        }
    }
    let sc = built.checked.name.as_str();
    let out = if json {
        output::simulate_json(sc, objective, runs, seed, &reports)
    } else {
        output::simulate_table(sc, objective, runs, seed, &reports)
    };
    let code = crate::output::emit(crate::output::Target::of(None), out.as_bytes());
    let problems: Vec<Diagnostic> = reports.iter().flat_map(|r| r.disagreements()).collect();
    report(&problems, &name, &src);
    if problems.is_empty() { code } else { 1 }
}
