//! Output formats of `opq compile`: a table for people, JSON and CSV for programs.
//!
//! The table shows, per threshold, one line per MDP state the policy reaches, with its
//! occupancy and action mass summed over the policy's memory (`*` marks a state where
//! the choice depends on the memory); `--policy full` lists every product state, and
//! says what each memory state means (the task done or not yet; what the observer knows,
//! see [`super::knowledge`]). JSON keeps every product state and adds those meanings.
//! Rows are sorted by (MDP state, task state, opaque state); numbers are printed by
//! fixed rules (6 digits in tables, full precision in JSON and CSV), thresholds as the
//! user wrote them, so equal inputs give byte-identical output.

use super::knowledge::{MemoryNames, letter_name, observer_knowledge};
use crate::pipeline::{Compiled, ThresholdResult};
use crate::product::{START, STOP, TOP};
use serde::Serialize;
use serde::ser::SerializeMap;
use serde_json::value::RawValue;
use std::fmt::Write;

/// Possible states listed by name before the list is cut, in the table.
const SHOWN_STATES: usize = 6;

/// A compiled scenario with what its output needs besides the numbers.
pub struct View<'a> {
    pub c: &'a Compiled,
    /// Each threshold as the user wrote it.
    pub labels: Vec<String>,
    /// The names of the memory: the observer's knowledge per opaque-DFA state, the task
    /// states as done / not yet.
    pub names: MemoryNames,
}

impl<'a> View<'a> {
    /// `given`: the thresholds' text from the command line, if they came from there;
    /// otherwise the file's text at each threshold's span is echoed.
    pub fn new(c: &'a Compiled, source: &str, given: Option<&[String]>) -> Self {
        let labels = threshold_labels(c, source, given);
        let knowledge = observer_knowledge(&c.mdp, &c.secret, &c.opaque);
        let task_states: Vec<u32> = c.product.states.iter().map(|v| v.task).collect();
        let names = MemoryNames::with_knowledge(knowledge, &c.task, &c.opaque, &task_states);
        View { c, labels, names }
    }

    fn label(&self, i: usize) -> String {
        self.labels.get(i).cloned().unwrap_or_else(|| crate::check::fmt_num(self.c.results[i].threshold))
    }
}

/// The thresholds as written: the command line's text, or the file's.
pub fn threshold_labels(c: &Compiled, source: &str, given: Option<&[String]>) -> Vec<String> {
    let from_file: Vec<String> = c
        .checked
        .threshold_spans
        .iter()
        .map(|sp| source.get(sp.start..sp.end).unwrap_or("").trim().to_string())
        .collect();
    let texts: Vec<String> = match given {
        Some(g) => g.to_vec(),
        None => from_file,
    };
    c.results
        .iter()
        .enumerate()
        .map(|(i, r)| match texts.get(i) {
            Some(t) if t.parse::<f64>().ok() == Some(r.threshold) => t.clone(),
            _ => crate::check::fmt_num(r.threshold),
        })
        .collect()
}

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

pub fn value_name(c: &Compiled) -> &'static str {
    match c.objective {
        crate::syntax::ast::Objective::Opacity => "opacity PH",
        crate::syntax::ast::Objective::Transparency => "transparency PT",
    }
}

/// Options for the human table.
#[derive(Clone, Copy, Debug, Default)]
pub struct TableOptions {
    pub timings: bool,
    /// Every product state (today's full table) instead of one line per MDP state.
    pub full: bool,
}

/// Whether the task DFA state is accepting: the task holds if the play stops now.
fn task_done(c: &Compiled, q: u32) -> bool {
    c.task.dfa.accepting[q as usize]
}

pub fn table(view: &View, opts: TableOptions) -> String {
    let c = view.c;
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
    for (i, r) in c.results.iter().enumerate() {
        let _ = writeln!(s, "{:>10}  {:>16.6}  {:>16.6}", view.label(i), r.value, r.task_probability);
    }
    for (i, r) in c.results.iter().enumerate() {
        let _ = writeln!(s);
        let head =
            format!("policy for threshold {} ({vn} {:.6}, task {:.6})", view.label(i), r.value, r.task_probability);
        let rows = policy_rows(c, r);
        if opts.full {
            full_policy(&mut s, view, &head, &rows);
        } else {
            compact_policy(&mut s, c, &head, &rows);
        }
    }
    s
}

fn actions_text(actions: &[(String, f64)]) -> String {
    actions.iter().map(|(a, p)| format!("{a} {}", fmt_prob(*p))).collect::<Vec<_>>().join(", ")
}

/// One line per product state, then what the memory states of the table mean.
fn full_policy(s: &mut String, view: &View, head: &str, rows: &[RowView]) {
    let c = view.c;
    let _ = writeln!(s, "{head}:");
    let w = rows.iter().map(|x| x.mdp_state.chars().count()).max().unwrap_or(5).max(5);
    let _ = writeln!(s, "  {:<w$}  {:>4}  {:>6}  {:>10}  actions", "state", "task", "opaque", "occupancy");
    for row in rows {
        let _ = writeln!(
            s,
            "  {:<w$}  {:>4}  {:>6}  {:>10.6}  {}",
            row.mdp_state,
            row.task_state,
            row.opaque_state,
            row.occupancy,
            actions_text(&row.actions)
        );
    }
    let mut tasks: Vec<u32> = rows.iter().map(|r| r.task_state).collect();
    tasks.sort_unstable();
    tasks.dedup();
    let t: Vec<String> =
        tasks.iter().map(|&q| format!("{q} = {}", if task_done(c, q) { "task done" } else { "not yet" })).collect();
    let _ = writeln!(s, "  task states: {}", t.join(", "));
    let mut opaque: Vec<u32> = rows.iter().map(|r| r.opaque_state).collect();
    opaque.sort_unstable();
    opaque.dedup();
    let _ = writeln!(s, "  opaque states (what the observer knows: the secret; where the robot may be):");
    for q in opaque {
        let k = &view.names.knowledge[q as usize];
        let _ = writeln!(
            s,
            "  {:>6}  secret {}; robot in {}",
            q,
            k.secret.describe(),
            k.describe_states(&c.mdp, &c.start_name, SHOWN_STATES)
        );
    }
}

/// One line per MDP state: occupancy and action mass summed over the memory.
fn compact_policy(s: &mut String, c: &Compiled, head: &str, rows: &[RowView]) {
    let mut groups = by_mdp_state(rows);
    // Actions in the model's order (start first, stop last), whatever row came first.
    let rank = |a: &str| {
        if a == c.start_name {
            0
        } else if a == c.stop_name {
            usize::MAX
        } else {
            1 + c.mdp.action_names.iter().position(|b| b == a).unwrap_or(usize::MAX - 2)
        }
    };
    for g in &mut groups {
        g.actions.sort_by_key(|(a, _)| rank(a));
    }
    let _ = writeln!(
        s,
        "{head}, by MDP state (summed over the memory; * the choice depends on the memory, `--policy full` shows it):"
    );
    let w = groups.iter().map(|g| g.name.chars().count() + 1).max().unwrap_or(5).max(5);
    let _ = writeln!(s, "  {:<w$}  {:>10}  actions", "state", "occupancy");
    for g in &groups {
        let name = if g.memory_dependent { format!("{}*", g.name) } else { g.name.clone() };
        let _ = writeln!(s, "  {:<w$}  {:>10.6}  {}", name, g.occupancy, actions_text(&g.actions));
    }
}

/// The policy at one MDP state, summed over the product states there.
pub struct Grouped {
    pub name: String,
    pub occupancy: f64,
    /// Action mass: the expected share of the visits that take each action.
    pub actions: Vec<(String, f64)>,
    /// The product states of this MDP state do not all play the same distribution.
    pub memory_dependent: bool,
}

fn by_mdp_state(rows: &[RowView]) -> Vec<Grouped> {
    let mut out: Vec<Grouped> = Vec::new();
    let mut i = 0;
    while i < rows.len() {
        let mut j = i;
        while j < rows.len() && rows[j].mdp_state == rows[i].mdp_state {
            j += 1;
        }
        let group = &rows[i..j];
        i = j;
        let occ: f64 = group.iter().map(|r| r.occupancy).sum();
        let mut mass: Vec<(String, f64)> = Vec::new();
        for r in group {
            // Without occupancy (a state reached with probability 0) every row counts alike.
            let w = if occ > 0.0 { r.occupancy / occ } else { 1.0 / group.len() as f64 };
            for (a, p) in &r.actions {
                match mass.iter_mut().find(|(b, _)| b == a) {
                    Some(m) => m.1 += w * p,
                    None => mass.push((a.clone(), w * p)),
                }
            }
        }
        let same = |x: &[(String, f64)], y: &[(String, f64)]| {
            x.len() == y.len() && x.iter().zip(y).all(|((a, p), (b, q))| a == b && (p - q).abs() <= 1e-6)
        };
        let memory_dependent = group.windows(2).any(|w| !same(&w[0].actions, &w[1].actions));
        out.push(Grouped { name: group[0].mdp_state.clone(), occupancy: occ, actions: mass, memory_dependent });
    }
    out
}

/// A variant comparison: one line per scenario variant, one column per threshold.
pub fn comparison(all: &[View]) -> String {
    let mut s = String::new();
    let Some(first) = all.first() else { return s };
    let w = all.iter().map(|v| v.c.scenario.len()).max().unwrap_or(8).max(8);
    let _ = writeln!(s, "{} by threshold (task probability in parentheses):", value_name(first.c));
    let _ = write!(s, "{:<w$}", "scenario");
    for i in 0..first.c.results.len() {
        let _ = write!(s, "  {:>20}", first.label(i));
    }
    let _ = writeln!(s);
    for v in all {
        let _ = write!(s, "{:<w$}", v.c.scenario);
        for r in &v.c.results {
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
    /// The task DFA state is accepting.
    task_done: bool,
    /// What the observer knows of the secret at `opaque_state`.
    observer_secret: String,
    /// The names of the memory a person can edit (`opq evaluate --policy` reads them).
    task: String,
    observer: ObserverName,
}

/// An opaque-DFA state named by what the observer knows (see [`MemoryNames`]).
#[derive(Serialize)]
struct ObserverName {
    secret: String,
    /// The lists are written on one line each (they can be long, and there is one per row).
    robot_in: Box<RawValue>,
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    stopped: bool,
    /// A shortest observation word to the state, where another has the same description.
    #[serde(skip_serializing_if = "Option::is_none")]
    seen: Option<Box<RawValue>>,
}

/// A list of names as one line of JSON.
fn inline(names: &[String]) -> Box<RawValue> {
    let text = serde_json::to_string(names).expect("serializing strings cannot fail");
    RawValue::from_string(text).expect("serde_json writes valid JSON")
}

fn observer_name(view: &View, q: u32) -> ObserverName {
    let c = view.c;
    let k = &view.names.knowledge[q as usize];
    let seen = view.names.needs_word(q).then(|| {
        let w = view.names.word(&c.opaque, q).unwrap_or_default();
        inline(&w.iter().map(|&l| letter_name(&c.mdp, &c.opaque, l)).collect::<Vec<_>>())
    });
    ObserverName {
        secret: k.secret.describe_outcomes(),
        robot_in: inline(&k.state_names(&c.mdp, &c.start_name)),
        stopped: k.stopped,
        seen,
    }
}

pub(crate) fn policy_rows(c: &Compiled, r: &ThresholdResult) -> Vec<RowView> {
    r.policy
        .rows()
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

pub(crate) struct RowView {
    pub mdp_state: String,
    pub task_state: u32,
    pub opaque_state: u32,
    pub occupancy: f64,
    pub actions: Vec<(String, f64)>,
}

#[derive(Serialize)]
struct ResultJson {
    threshold: f64,
    /// The threshold as written.
    threshold_text: String,
    value: f64,
    task_probability: f64,
    policy: Vec<Row>,
}

/// One opaque-DFA state's meaning, for the states the policies reach.
#[derive(Serialize)]
struct ObserverJson {
    opaque_state: u32,
    secret: String,
    /// MDP states the observer considers possible, every one.
    robot_in: Vec<String>,
    stopped: bool,
}

#[derive(Serialize)]
struct Json<'a> {
    scenario: &'a str,
    objective: &'a str,
    stats: &'a crate::pipeline::Stats,
    timings_ms: crate::pipeline::Timings,
    results: Vec<ResultJson>,
    observer: Vec<ObserverJson>,
}

/// The JSON object of `--format json`. With `timings: false` every timing is 0, for
/// byte-identical output across runs.
pub fn json(view: &View, timings: bool) -> String {
    let c = view.c;
    let describe = |q: u32| view.names.knowledge[q as usize].secret.describe();
    let mut used: Vec<u32> = Vec::new();
    let results = c
        .results
        .iter()
        .enumerate()
        .map(|(i, r)| ResultJson {
            threshold: r.threshold,
            threshold_text: view.label(i),
            value: r.value,
            task_probability: r.task_probability,
            policy: policy_rows(c, r)
                .into_iter()
                .map(|v| {
                    used.push(v.opaque_state);
                    Row {
                        task_done: task_done(c, v.task_state),
                        observer_secret: describe(v.opaque_state),
                        task: view.names.task_name(v.task_state).to_string(),
                        observer: observer_name(view, v.opaque_state),
                        mdp_state: v.mdp_state,
                        task_state: v.task_state,
                        opaque_state: v.opaque_state,
                        occupancy: v.occupancy,
                        actions: Actions(v.actions),
                    }
                })
                .collect(),
        })
        .collect();
    used.sort_unstable();
    used.dedup();
    let observer = used
        .into_iter()
        .map(|q| {
            let k = &view.names.knowledge[q as usize];
            ObserverJson {
                opaque_state: q,
                secret: k.secret.describe(),
                robot_in: k.state_names(&c.mdp, &c.start_name),
                stopped: k.stopped,
            }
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
    let j =
        Json { scenario: &c.scenario, objective: c.objective.as_str(), stats: &c.stats, timings_ms, results, observer };
    let mut s = serde_json::to_string_pretty(&j).expect("serializing plain data cannot fail");
    s.push('\n');
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', ' ']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// Long format: one line per (threshold, state, action).
pub fn csv(view: &View) -> String {
    let c = view.c;
    let mut s = String::from(
        "threshold,value,task_probability,mdp_state,task_state,opaque_state,occupancy,action,probability\n",
    );
    for (i, r) in c.results.iter().enumerate() {
        let label = view.label(i);
        for row in policy_rows(c, r) {
            for (a, p) in &row.actions {
                let _ = writeln!(
                    s,
                    "{},{},{},{},{},{},{},{},{}",
                    csv_field(&label),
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

/// A threshold from the command line: its value and the text it was written as.
#[derive(Clone, Debug, PartialEq)]
pub struct GivenThreshold {
    pub value: f64,
    pub text: String,
}

impl std::str::FromStr for GivenThreshold {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let value: f64 = s.trim().parse().map_err(|e| format!("`{s}` is not a number: {e}"))?;
        Ok(GivenThreshold { value, text: s.trim().to_string() })
    }
}
