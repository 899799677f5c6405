//! Output formats of `opq compile`: a table for people, JSON and CSV for programs.
//! Rows are sorted by (MDP state, task state, opaque state); numbers are printed by
//! fixed rules, so equal inputs give byte-identical output.

use crate::pipeline::{Compiled, ThresholdResult};
use crate::product::{START, STOP, TOP};
use serde::Serialize;
use serde::ser::SerializeMap;
use std::fmt::Write;

fn state_name(c: &Compiled, v: u32) -> String {
    let s = c.product.states[v as usize].mdp;
    if s == TOP { c.start_name.clone() } else { c.mdp.state_names[s as usize].clone() }
}

fn action_name(c: &Compiled, choice: u32) -> String {
    match c.product.choice_action[choice as usize] {
        START => c.start_name.clone(),
        STOP => c.stop_name.clone(),
        a => c.mdp.action_names[a as usize].clone(),
    }
}

fn value_name(c: &Compiled) -> &'static str {
    match c.objective {
        crate::syntax::ast::Objective::Opacity => "opacity PH",
        crate::syntax::ast::Objective::Transparency => "transparency PT",
    }
}

/// Options for the human table.
#[derive(Clone, Copy, Debug, Default)]
pub struct TableOptions {
    pub timings: bool,
}

pub fn table(c: &Compiled, opts: TableOptions) -> String {
    let mut s = String::new();
    let st = &c.stats;
    let _ = writeln!(s, "scenario {}: maximize {}", c.scenario, c.objective.as_str());
    let _ = writeln!(
        s,
        "sizes: MDP {} states | task DFA {} | secret DFA {} | opaque DFA {} | product {} states ({} up to bisimulation) | LP {} variables x {} constraints, solver {}",
        st.mdp_states,
        st.task_dfa_states,
        st.secret_dfa_states,
        st.opaque_dfa_states,
        st.product_states,
        c.quotient_states,
        st.lp_variables,
        st.lp_constraints,
        st.solver
    );
    if opts.timings {
        let t = &c.timings;
        let _ = writeln!(
            s,
            "time (ms): parse {:.1} | automata {:.1} | opaque {:.1} | product {:.1} | lp {:.1} | total {:.1}",
            t.parse, t.automata, t.opaque, t.product, t.lp, t.total
        );
    }
    let _ = writeln!(s, "largest achievable task probability: {:.6}", c.max_task_probability);
    let _ = writeln!(s);
    let vn = value_name(c);
    let _ = writeln!(s, "{:>10}  {:>16}  {:>16}", "threshold", vn, "task probability");
    for r in &c.results {
        let _ =
            writeln!(s, "{:>10}  {:>16.6}  {:>16.6}", crate::check::fmt_num(r.threshold), r.value, r.task_probability);
    }
    for r in &c.results {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "policy for threshold {} ({vn} {:.6}, task {:.6}):",
            crate::check::fmt_num(r.threshold),
            r.value,
            r.task_probability
        );
        let rows = policy_rows(c, r);
        let w = rows.iter().map(|x| x.mdp_state.chars().count()).max().unwrap_or(5).max(5);
        let _ = writeln!(s, "  {:<w$}  {:>4}  {:>6}  {:>10}  actions", "state", "task", "opaque", "occupancy");
        for row in rows {
            let acts: Vec<String> = row.actions.iter().map(|(a, p)| format!("{a} {}", fmt_prob(*p))).collect();
            let _ = writeln!(
                s,
                "  {:<w$}  {:>4}  {:>6}  {:>10.6}  {}",
                row.mdp_state,
                row.task_state,
                row.opaque_state,
                row.occupancy,
                acts.join(", ")
            );
        }
    }
    s
}

/// A variant comparison: one line per scenario variant, one column per threshold.
pub fn comparison(all: &[Compiled]) -> String {
    let mut s = String::new();
    let Some(first) = all.first() else { return s };
    let w = all.iter().map(|c| c.scenario.len()).max().unwrap_or(8).max(8);
    let _ = writeln!(s, "{} by threshold (task probability in parentheses):", value_name(first));
    let _ = write!(s, "{:<w$}", "scenario");
    for r in &first.results {
        let _ = write!(s, "  {:>20}", crate::check::fmt_num(r.threshold));
    }
    let _ = writeln!(s);
    for c in all {
        let _ = write!(s, "{:<w$}", c.scenario);
        for r in &c.results {
            let _ = write!(s, "  {:>20}", format!("{:.6} ({:.4})", r.value, r.task_probability));
        }
        let _ = writeln!(s);
    }
    s
}

/// Probabilities in the table: exact-looking when they are, 6 digits otherwise.
fn fmt_prob(p: f64) -> String {
    if (p - 1.0).abs() < 5e-7 { "1".into() } else { format!("{p:.6}") }
}

struct Actions(Vec<(String, f64)>);

impl Serialize for Actions {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

#[derive(Serialize)]
struct Row {
    mdp_state: String,
    task_state: u32,
    opaque_state: u32,
    occupancy: f64,
    actions: Actions,
}

fn policy_rows(c: &Compiled, r: &ThresholdResult) -> Vec<RowView> {
    r.policy
        .rows
        .iter()
        .map(|row| {
            let v = c.product.states[row.state as usize];
            RowView {
                mdp_state: state_name(c, row.state),
                task_state: v.task,
                opaque_state: v.opaque,
                occupancy: row.occupancy,
                actions: row.actions.iter().map(|&(ch, p)| (action_name(c, ch), p)).collect(),
            }
        })
        .collect()
}

struct RowView {
    mdp_state: String,
    task_state: u32,
    opaque_state: u32,
    occupancy: f64,
    actions: Vec<(String, f64)>,
}

#[derive(Serialize)]
struct ResultJson {
    threshold: f64,
    value: f64,
    task_probability: f64,
    policy: Vec<Row>,
}

#[derive(Serialize)]
struct Json<'a> {
    scenario: &'a str,
    objective: &'a str,
    stats: &'a crate::pipeline::Stats,
    timings_ms: crate::pipeline::Timings,
    results: Vec<ResultJson>,
}

/// The JSON object of `--format json`. With `timings: false` every timing is 0, for
/// byte-identical output across runs.
pub fn json(c: &Compiled, timings: bool) -> String {
    let results = c
        .results
        .iter()
        .map(|r| ResultJson {
            threshold: r.threshold,
            value: r.value,
            task_probability: r.task_probability,
            policy: policy_rows(c, r)
                .into_iter()
                .map(|v| Row {
                    mdp_state: v.mdp_state,
                    task_state: v.task_state,
                    opaque_state: v.opaque_state,
                    occupancy: v.occupancy,
                    actions: Actions(v.actions),
                })
                .collect(),
        })
        .collect();
    let round = |x: f64| (x * 1e3).round() / 1e3;
    let t = &c.timings;
    let timings_ms = if timings {
        crate::pipeline::Timings {
            parse: round(t.parse),
            automata: round(t.automata),
            opaque: round(t.opaque),
            product: round(t.product),
            lp: round(t.lp),
            total: round(t.total),
        }
    } else {
        crate::pipeline::Timings::default()
    };
    let j = Json { scenario: &c.scenario, objective: c.objective.as_str(), stats: &c.stats, timings_ms, results };
    let mut s = serde_json::to_string_pretty(&j).expect("serializing plain data cannot fail");
    s.push('\n');
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', ' ']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// Long format: one line per (threshold, state, action).
pub fn csv(c: &Compiled) -> String {
    let mut s = String::from(
        "threshold,value,task_probability,mdp_state,task_state,opaque_state,occupancy,action,probability\n",
    );
    for r in &c.results {
        for row in policy_rows(c, r) {
            for (a, p) in &row.actions {
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},{},{},{}",
                    r.threshold,
                    r.value,
                    r.task_probability,
                    csv_field(&row.mdp_state),
                    row.task_state,
                    row.opaque_state,
                    row.occupancy,
                    csv_field(a),
                    p
                );
            }
        }
    }
    s
}
