//! Output of `opq simulate` and `opq evaluate`: a table for people, JSON and CSV for
//! programs (with the keys of docs/json.md).
//! Numbers are printed by fixed rules (and the simulation is seeded), so equal inputs
//! give byte-identical output.

use super::Report;
use crate::model::NoiseSource;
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

/// What every JSON and CSV result of these commands starts with (docs/json.md).
#[derive(Clone, Copy, Debug)]
pub struct Header<'a> {
    pub scenario: &'a str,
    /// The variant compiled, `None` for the base scenario.
    pub variant: Option<&'a str>,
    /// What `value` is: PH for opacity, PT for transparency.
    pub objective: Objective,
    /// The noisy sensors, cameras or states (empty when every observation is exact).
    pub noise: &'a [NoiseSource],
}

#[derive(Serialize)]
struct SimResultJson {
    /// `null` for a policy of a policy file without a threshold.
    threshold: Option<f64>,
    /// The reference: the LP's value of the policy, or a policy file's exact evaluation.
    value: f64,
    task_probability: f64,
    simulated_value: f64,
    value_ci95: [f64; 2],
    simulated_task_probability: f64,
    task_probability_ci95: [f64; 2],
}

#[derive(Serialize)]
struct SimJson<'a> {
    scenario: &'a str,
    variant: Option<&'a str>,
    objective: &'a str,
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    noise: &'a [NoiseSource],
    /// Where `value` and `task_probability` come from: `LP` or `exact`.
    reference: &'a str,
    runs: u64,
    seed: u64,
    results: Vec<SimResultJson>,
}

/// A threshold in a report: as `fmt_num` prints it, `-` for a policy without one.
pub fn threshold_text(t: f64) -> String {
    if t.is_nan() { "-".into() } else { crate::check::fmt_num(t) }
}

/// The JSON of `opq simulate --format json`.
pub fn simulate_json(h: &Header, runs: u64, seed: u64, reports: &[Report]) -> String {
    let results = reports
        .iter()
        .map(|r| {
            let (vl, vh) = r.value.ci95();
            let (tl, th) = r.task.ci95();
            SimResultJson {
                threshold: (!r.threshold.is_nan()).then_some(r.threshold),
                value: r.lp_value,
                task_probability: r.lp_task_probability,
                simulated_value: r.value.value(),
                value_ci95: [vl, vh],
                simulated_task_probability: r.task.value(),
                task_probability_ci95: [tl, th],
            }
        })
        .collect();
    let reference = reports.first().map_or("LP", |r| r.reference);
    let j = SimJson {
        scenario: h.scenario,
        variant: h.variant,
        objective: h.objective.as_str(),
        noise: h.noise,
        reference,
        runs,
        seed,
        results,
    };
    let mut s = serde_json::to_string_pretty(&j).expect("serializing plain data cannot fail");
    s.push('\n');
    s
}

/// A CSV field: quoted when it holds a comma, a quote or a line break.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

fn csv_opt(x: Option<f64>) -> String {
    x.map(|x| x.to_string()).unwrap_or_default()
}

/// The CSV of `opq simulate --format csv`: one line per policy, the keys of the JSON as
/// columns (an empty field where the JSON has `null`).
pub fn simulate_csv(h: &Header, runs: u64, seed: u64, reports: &[Report]) -> String {
    let mut s = String::from(
        "scenario,variant,objective,reference,runs,seed,threshold,value,task_probability,simulated_value,value_ci95_low,value_ci95_high,simulated_task_probability,task_probability_ci95_low,task_probability_ci95_high\n",
    );
    for r in reports {
        let (vl, vh) = r.value.ci95();
        let (tl, th) = r.task.ci95();
        let _ = writeln!(
            s,
            "{},{},{},{},{runs},{seed},{},{},{},{},{vl},{vh},{},{tl},{th}",
            csv_field(h.scenario),
            csv_field(h.variant.unwrap_or("")),
            h.objective.as_str(),
            r.reference,
            csv_opt((!r.threshold.is_nan()).then_some(r.threshold)),
            r.lp_value,
            r.lp_task_probability,
            r.value.value(),
            r.task.value(),
        );
    }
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
    value: f64,
    task_probability: f64,
    /// What the policy file says the policy has, if it says.
    recorded_value: Option<f64>,
    recorded_task_probability: Option<f64>,
}

#[derive(Serialize)]
struct EvalJson<'a> {
    scenario: &'a str,
    variant: Option<&'a str>,
    objective: &'a str,
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    noise: &'a [NoiseSource],
    policy: &'a str,
    results: Vec<EvalResultJson>,
}

/// The objective's value of an evaluation.
fn value_of(objective: Objective, e: &Evaluation) -> f64 {
    match objective {
        Objective::Opacity => e.opacity,
        Objective::Transparency => e.transparency,
    }
}

/// The JSON of `opq evaluate --format json`. `policy` is the policy file's path, or
/// `uniform`.
pub fn evaluate_json(h: &Header, policy: &str, rows: &[Evaluated]) -> String {
    let results = rows
        .iter()
        .map(|r| EvalResultJson {
            threshold: r.threshold,
            value: value_of(h.objective, &r.evaluation),
            task_probability: r.evaluation.task_probability,
            recorded_value: r.recorded_value,
            recorded_task_probability: r.recorded_task_probability,
        })
        .collect();
    let j = EvalJson {
        scenario: h.scenario,
        variant: h.variant,
        objective: h.objective.as_str(),
        noise: h.noise,
        policy,
        results,
    };
    let mut s = serde_json::to_string_pretty(&j).expect("serializing plain data cannot fail");
    s.push('\n');
    s
}

/// The CSV of `opq evaluate --format csv`: one line per policy, the keys of the JSON as
/// columns.
pub fn evaluate_csv(h: &Header, policy: &str, rows: &[Evaluated]) -> String {
    let mut s = String::from(
        "scenario,variant,objective,policy,threshold,value,task_probability,recorded_value,recorded_task_probability\n",
    );
    for r in rows {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{},{},{}",
            csv_field(h.scenario),
            csv_field(h.variant.unwrap_or("")),
            h.objective.as_str(),
            csv_field(policy),
            csv_opt(r.threshold),
            value_of(h.objective, &r.evaluation),
            r.evaluation.task_probability,
            csv_opt(r.recorded_value),
            csv_opt(r.recorded_task_probability),
        );
    }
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
