//! Output of `opq simulate` and `opq evaluate`: a table for people, JSON for programs.
//! Numbers are printed by fixed rules (and the simulation is seeded), so equal inputs
//! give byte-identical output.

use super::Report;
use crate::policy::evaluate::Evaluation;
use crate::syntax::ast::Objective;
use serde::Serialize;
use std::fmt::Write;

fn value_name(o: Objective) -> &'static str {
    match o {
        Objective::Opacity => "opacity PH",
        Objective::Transparency => "transparency PT",
    }
}

#[derive(Serialize)]
struct SimResultJson {
    threshold: f64,
    lp_value: f64,
    simulated_value: f64,
    value_ci95: [f64; 2],
    lp_task_probability: f64,
    simulated_task_probability: f64,
    task_ci95: [f64; 2],
}

#[derive(Serialize)]
struct SimJson<'a> {
    scenario: &'a str,
    objective: &'a str,
    runs: u64,
    seed: u64,
    results: Vec<SimResultJson>,
}

/// A threshold in a report: as `fmt_num` prints it, `-` for a policy without one.
pub fn threshold_text(t: f64) -> String {
    if t.is_nan() { "-".into() } else { crate::check::fmt_num(t) }
}

/// The JSON of `opq simulate --format json`.
pub fn simulate_json(scenario: &str, objective: Objective, runs: u64, seed: u64, reports: &[Report]) -> String {
    let results = reports
        .iter()
        .map(|r| {
            let (vl, vh) = r.value.ci95();
            let (tl, th) = r.task.ci95();
            SimResultJson {
                threshold: r.threshold,
                lp_value: r.lp_value,
                simulated_value: r.value.value(),
                value_ci95: [vl, vh],
                lp_task_probability: r.lp_task_probability,
                simulated_task_probability: r.task.value(),
                task_ci95: [tl, th],
            }
        })
        .collect();
    let j = SimJson { scenario, objective: objective.as_str(), runs, seed, results };
    let mut s = serde_json::to_string_pretty(&j).expect("serializing plain data cannot fail");
    s.push('\n');
    s
}

/// The table of `opq simulate`.
pub fn simulate_table(scenario: &str, objective: Objective, runs: u64, seed: u64, reports: &[Report]) -> String {
    let mut s = String::new();
    let vn = value_name(objective);
    let reference = reports.first().map_or("LP", |r| r.reference);
    let _ = writeln!(s, "scenario {scenario}: maximize {}", objective.as_str());
    let head = format!(
        "{runs} runs of each policy on the MDP, seed {seed} (simulated values with 95% Wilson intervals; `!` \
         marks a difference beyond 4 standard errors)"
    );
    s.push_str(&crate::wrap::words(&head, "", ""));
    let _ = writeln!(s);
    // Two lines per threshold, the objective's value and the task probability, so that
    // the columns fit the width.
    let quantity = [vn, "task"];
    let qw = quantity.iter().map(|q| q.len()).max().unwrap_or(4);
    let _ = writeln!(
        s,
        "{:>10}  {:<qw$}  {:>9}  {:>10}  {:>21}",
        "threshold", "quantity", reference, "simulated", "95% CI"
    );
    for r in reports {
        let mark = |bad: bool| if bad { '!' } else { ' ' };
        let label = r.label.clone().unwrap_or_else(|| threshold_text(r.threshold));
        for (k, (est, exact)) in [(&r.value, r.lp_value), (&r.task, r.lp_task_probability)].into_iter().enumerate() {
            let (lo, hi) = est.ci95();
            let _ = writeln!(
                s,
                "{:>10}  {:<qw$}  {:>9.6}  {:>10.6}{}{:>21}",
                if k == 0 { label.as_str() } else { "" },
                quantity[k],
                exact,
                est.value(),
                mark(est.disagrees(exact)),
                format!("[{lo:.6}, {hi:.6}]"),
            );
        }
    }
    let _ = writeln!(s);
    let runs_total: u64 = reports.iter().map(|r| r.outcome.runs).sum();
    let steps: u64 = reports.iter().map(|r| r.outcome.steps).sum();
    let sum = |f: fn(&Report) -> u64| reports.iter().map(f).sum::<u64>();
    let judges = [
        format!("estimate vs opaque DFA {} mismatches", sum(|r| r.outcome.opacity_mismatches)),
        format!("LTLf evaluation vs task DFA {} mismatches", sum(|r| r.outcome.task_mismatches)),
        format!("estimate misses {}", sum(|r| r.outcome.estimate_misses)),
    ];
    crate::wrap::fill(&mut s, judges.iter().map(String::as_str), ", ", "judges: ", "  ", crate::wrap::WIDTH);
    let _ = writeln!(s, "mean moves per run (stop included): {:.3}", steps as f64 / runs_total.max(1) as f64);
    s
}

/// One evaluated policy.
#[derive(Clone, Debug)]
pub struct Evaluated {
    pub threshold: Option<f64>,
    /// The threshold as the policy file writes it (`threshold_text`).
    pub label: Option<String>,
    pub evaluation: Evaluation,
    pub recorded_value: Option<f64>,
    pub recorded_task_probability: Option<f64>,
}

#[derive(Serialize)]
struct EvalResultJson {
    threshold: Option<f64>,
    opacity: f64,
    transparency: f64,
    task_probability: f64,
    recorded_value: Option<f64>,
    recorded_task_probability: Option<f64>,
}

#[derive(Serialize)]
struct EvalJson<'a> {
    scenario: &'a str,
    policy: &'a str,
    results: Vec<EvalResultJson>,
}

/// The JSON of `opq evaluate --format json`. `policy` is the policy file's path, or
/// `uniform`.
pub fn evaluate_json(scenario: &str, policy: &str, rows: &[Evaluated]) -> String {
    let results = rows
        .iter()
        .map(|r| EvalResultJson {
            threshold: r.threshold,
            opacity: r.evaluation.opacity,
            transparency: r.evaluation.transparency,
            task_probability: r.evaluation.task_probability,
            recorded_value: r.recorded_value,
            recorded_task_probability: r.recorded_task_probability,
        })
        .collect();
    let mut s = serde_json::to_string_pretty(&EvalJson { scenario, policy, results })
        .expect("serializing plain data cannot fail");
    s.push('\n');
    s
}

/// The table of `opq evaluate`.
pub fn evaluate_table(scenario: &str, policy: &str, rows: &[Evaluated]) -> String {
    let mut s = String::new();
    let what =
        if policy == "uniform" { "the uniform random policy".to_string() } else { format!("the policy of {policy}") };
    s.push_str(&crate::wrap::words(&format!("scenario {scenario}: exact evaluation of {what}"), "", "  "));
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{:>10}  {:>10}  {:>15}  {:>8}  {:>12}  {:>11}",
        "threshold", "opacity PH", "transparency PT", "task", "file's value", "file's task"
    );
    let opt = |x: Option<f64>| x.map(|x| format!("{x:.6}")).unwrap_or_else(|| "-".into());
    for r in rows {
        let e = &r.evaluation;
        let _ = writeln!(
            s,
            "{:>10}  {:>10.6}  {:>15.6}  {:>8.6}  {:>12}  {:>11}",
            r.label.clone().or_else(|| r.threshold.map(crate::check::fmt_num)).unwrap_or_else(|| "-".into()),
            e.opacity,
            e.transparency,
            e.task_probability,
            opt(r.recorded_value),
            opt(r.recorded_task_probability)
        );
    }
    s
}
