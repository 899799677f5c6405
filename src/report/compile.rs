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

use super::knowledge::{MemoryNames, letter_name};
use crate::pipeline::Compiled;
use crate::policy::Policy;
use crate::product::{START, STOP, TOP};
use serde::Serialize;
use serde::ser::{SerializeMap, SerializeSeq};
use serde_json::value::RawValue;
use std::cell::OnceCell;
use std::fmt::Write;

/// Possible states listed by name before the list is cut, in the table.
const SHOWN_STATES: usize = 6;

/// A compiled scenario with what its output needs besides the numbers.
pub struct View<'a> {
    pub c: &'a Compiled,
    /// Each threshold as the user wrote it.
    pub labels: Vec<String>,
    /// The names of the memory, built on first use: they redo the opacity stage's subset
    /// construction and read every product state, and only `--policy full` and JSON
    /// print them.
    names: OnceCell<MemoryNames>,
    /// A threshold whose policy an earlier one has copies its printed rows (off in a
    /// test, to compare with the rows printed afresh).
    share: bool,
    /// Per threshold, the first one with the same policy, found once for all.
    same_policy: OnceCell<Vec<Option<usize>>>,
}

impl<'a> View<'a> {
    /// `given`: the thresholds' text from the command line, if they came from there;
    /// otherwise the file's text at each threshold's span is echoed.
    pub fn new(c: &'a Compiled, source: &str, given: Option<&[String]>) -> Self {
        View {
            c,
            labels: threshold_labels(c, source, given),
            names: OnceCell::new(),
            share: true,
            same_policy: OnceCell::new(),
        }
    }

    /// The names of the memory: the observer's knowledge per opaque-DFA state, the task
    /// states as done / not yet.
    pub fn names(&self) -> &MemoryNames {
        self.names.get_or_init(|| {
            let t = std::time::Instant::now();
            let c = self.c;
            let task_states: Vec<u32> = c.product.states.iter().map(|v| v.task).collect();
            let names = MemoryNames::new(&c.mdp, &c.task, &c.secret, &c.opaque, &task_states);
            crate::lp::trace_time("name the memory (the observer's knowledge)", t);
            names
        })
    }

    fn label(&self, i: usize) -> String {
        self.labels.get(i).cloned().unwrap_or_else(|| crate::check::fmt_num(self.c.results[i].threshold))
    }

    /// The first threshold before `i` with the same policy, whose printed rows `i` can
    /// copy (the thresholds a lift answers share one policy).
    fn same_policy_as(&self, i: usize) -> Option<usize> {
        if !self.share {
            return None;
        }
        let first = self.same_policy.get_or_init(|| {
            let rs = &self.c.results;
            let mut seen = crate::hash::FirstEqual::default();
            (0..rs.len())
                .map(|i| seen.find_or_insert(rs[i].policy.content_hash(), i, |j| rs[j].policy == rs[i].policy))
                .collect()
        });
        first.get(i).copied().flatten()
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

/// The printed names of the policy's states and actions, looked up by id: rows are read
/// by id and named only where a line is printed. Actions are compared by name (what the
/// table shows), through the first action id that has it.
struct Names<'a> {
    c: &'a Compiled,
    /// Per action key (see [`Names::key`]): the first key with the same name.
    same_action: Vec<u32>,
}

impl<'a> Names<'a> {
    fn new(c: &'a Compiled) -> Self {
        let n = c.mdp.action_names.len() + 2;
        let mut first: crate::hash::FxMap<&str, u32> = crate::hash::FxMap::default();
        let mut names = Names { c, same_action: Vec::with_capacity(n) };
        for k in 0..n as u32 {
            let f = *first.entry(names.key_name(k)).or_insert(k);
            names.same_action.push(f);
        }
        names
    }

    /// An action's key: its MDP action id, or one past the MDP's actions for the start
    /// action and two past for stop.
    fn key(&self, choice: u32) -> u32 {
        let n = self.c.mdp.action_names.len() as u32;
        match self.c.product.choice_action[choice as usize] {
            START => n,
            STOP => n + 1,
            a => a,
        }
    }

    fn key_name(&self, k: u32) -> &'a str {
        let c = self.c;
        let n = c.mdp.action_names.len() as u32;
        if k == n {
            &c.start_name
        } else if k == n + 1 {
            &c.stop_name
        } else {
            &c.mdp.action_names[k as usize]
        }
    }

    /// The key of the first action with the name of `choice`'s.
    fn action(&self, choice: u32) -> u32 {
        self.same_action[self.key(choice) as usize]
    }

    fn action_name(&self, choice: u32) -> &'a str {
        self.key_name(self.key(choice))
    }

    fn mdp_state(&self, v: u32) -> u32 {
        self.c.product.states[v as usize].mdp
    }

    /// The name of a product state's MDP state.
    fn state(&self, v: u32) -> &'a str {
        let c = self.c;
        match self.mdp_state(v) {
            TOP => &c.start_name,
            s => &c.mdp.state_names[s as usize],
        }
    }

    /// Product states `v` and `w` have the same MDP state name.
    fn same_state(&self, v: u32, w: u32) -> bool {
        self.mdp_state(v) == self.mdp_state(w) || self.state(v) == self.state(w)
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
    let names = Names::new(c);
    // Where each threshold's policy lines are in `s`, for a later threshold with the
    // same policy to copy.
    let mut bodies: Vec<std::ops::Range<usize>> = Vec::with_capacity(c.results.len());
    for (i, r) in c.results.iter().enumerate() {
        let _ = writeln!(s);
        let _ =
            write!(s, "policy for threshold {} ({vn} {:.6}, task {:.6})", view.label(i), r.value, r.task_probability);
        if opts.full {
            s.push_str(":\n");
        } else {
            s.push_str(
                ", by MDP state (summed over the memory; * the choice depends on the memory, `--policy full` shows it):\n",
            );
        }
        let from = s.len();
        match view.same_policy_as(i) {
            Some(j) => {
                let body = s[bodies[j].clone()].to_string();
                s.push_str(&body);
            }
            None if opts.full => full_policy(&mut s, view, &names, &r.policy),
            None => compact_policy(&mut s, &names, &r.policy),
        }
        bodies.push(from..s.len());
    }
    s
}

/// Appends `p` as the table prints a probability: exact-looking when it is, 6 digits
/// otherwise.
fn push_prob(s: &mut String, p: f64) {
    if (p - 1.0).abs() < 5e-7 {
        s.push('1');
    } else {
        let _ = write!(s, "{p:.6}");
    }
}

/// Appends `name p, name p, …`.
fn push_actions<'n>(s: &mut String, actions: impl Iterator<Item = (&'n str, f64)>) {
    for (i, (a, p)) in actions.enumerate() {
        if i > 0 {
            s.push_str(", ");
        }
        s.push_str(a);
        s.push(' ');
        push_prob(s, p);
    }
}

/// One line per product state, then what the memory states of the table mean.
fn full_policy(s: &mut String, view: &View, names: &Names, policy: &Policy) {
    let c = view.c;
    let w = policy.rows().map(|r| names.state(r.state).chars().count()).max().unwrap_or(5).max(5);
    let _ = writeln!(s, "  {:<w$}  {:>4}  {:>6}  {:>10}  actions", "state", "task", "opaque", "occupancy");
    let mut task_seen = vec![false; c.task.dfa.n_states()];
    let mut opaque_seen = vec![false; c.opaque.dfa.n_states()];
    for row in policy.rows() {
        let v = c.product.states[row.state as usize];
        task_seen[v.task as usize] = true;
        opaque_seen[v.opaque as usize] = true;
        let _ =
            write!(s, "  {:<w$}  {:>4}  {:>6}  {:>10.6}  ", names.state(row.state), v.task, v.opaque, row.occupancy);
        push_actions(s, row.actions.iter().map(|&(ch, p)| (names.action_name(ch), p)));
        s.push('\n');
    }
    s.push_str("  task states: ");
    for (i, q) in (0..task_seen.len() as u32).filter(|&q| task_seen[q as usize]).enumerate() {
        let _ = write!(
            s,
            "{}{q} = {}",
            if i > 0 { ", " } else { "" },
            if task_done(c, q) { "task done" } else { "not yet" }
        );
    }
    s.push('\n');
    let _ = writeln!(s, "  opaque states (what the observer knows: the secret; where the robot may be):");
    for q in (0..opaque_seen.len() as u32).filter(|&q| opaque_seen[q as usize]) {
        let k = &view.names().knowledge[q as usize];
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
fn compact_policy(s: &mut String, names: &Names, policy: &Policy) {
    let groups = sorted_by_mdp_state(names, policy);
    let state = |g: &Group| names.state(policy.row(g.first_row).state);
    let w = groups.iter().map(|g| state(g).chars().count() + 1).max().unwrap_or(5).max(5);
    let _ = writeln!(s, "  {:<w$}  {:>10}  actions", "state", "occupancy");
    let mut name = String::new();
    for g in &groups {
        name.clear();
        name.push_str(state(g));
        if g.memory_dependent {
            name.push('*');
        }
        let _ = write!(s, "  {:<w$}  {:>10.6}  ", name, g.occupancy);
        push_actions(s, g.actions.iter().map(|&(k, p)| (names.key_name(k), p)));
        s.push('\n');
    }
}

/// The policy at one MDP state, summed over the product states there (consecutive rows).
struct Group {
    /// The group's first row in the policy.
    first_row: usize,
    occupancy: f64,
    /// Action mass, by action key (see [`Names::action`]): the expected share of the
    /// visits that take each action, in the order the actions first appear.
    actions: Vec<(u32, f64)>,
    /// The product states of this MDP state do not all play the same distribution.
    memory_dependent: bool,
}

/// [`by_mdp_state`] with each group's actions in the model's order (start first, stop
/// last), whatever row came first.
fn sorted_by_mdp_state(names: &Names, policy: &Policy) -> Vec<Group> {
    let c = names.c;
    let rank = |k: u32| {
        let a = names.key_name(k);
        if a == c.start_name {
            0
        } else if a == c.stop_name {
            usize::MAX
        } else {
            1 + c.mdp.action_names.iter().position(|b| b == a).unwrap_or(usize::MAX - 2)
        }
    };
    let mut groups = by_mdp_state(names, policy);
    for g in &mut groups {
        g.actions.sort_by_key(|&(k, _)| rank(k));
    }
    groups
}

fn by_mdp_state(names: &Names, policy: &Policy) -> Vec<Group> {
    let mut out: Vec<Group> = Vec::new();
    let n = policy.len();
    let mut i = 0;
    while i < n {
        let first = policy.row(i).state;
        let mut j = i + 1;
        while j < n && names.same_state(policy.row(j).state, first) {
            j += 1;
        }
        let group = i..j;
        i = j;
        let occ: f64 = group.clone().map(|r| policy.row(r).occupancy).sum();
        let mut mass: Vec<(u32, f64)> = Vec::new();
        for r in group.clone() {
            let row = policy.row(r);
            // Without occupancy (a state reached with probability 0) every row counts alike.
            let w = if occ > 0.0 { row.occupancy / occ } else { 1.0 / group.len() as f64 };
            for &(ch, p) in row.actions {
                let a = names.action(ch);
                match mass.iter_mut().find(|(b, _)| *b == a) {
                    Some(m) => m.1 += w * p,
                    None => mass.push((a, w * p)),
                }
            }
        }
        let same = |x: &[(u32, f64)], y: &[(u32, f64)]| {
            x.len() == y.len()
                && x.iter().zip(y).all(|(&(a, p), &(b, q))| names.action(a) == names.action(b) && (p - q).abs() <= 1e-6)
        };
        let memory_dependent =
            (group.start + 1..group.end).any(|r| !same(policy.row(r - 1).actions, policy.row(r).actions));
        out.push(Group { first_row: group.start, occupancy: occ, actions: mass, memory_dependent });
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

/// A row's actions as a JSON object, name → probability.
struct Actions<'a> {
    names: &'a Names<'a>,
    actions: &'a [(u32, f64)],
}

impl Serialize for Actions<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.actions.len()))?;
        for &(ch, p) in self.actions {
            m.serialize_entry(self.names.action_name(ch), &p)?;
        }
        m.end()
    }
}

#[derive(Serialize)]
struct Row<'a> {
    mdp_state: &'a str,
    task_state: u32,
    opaque_state: u32,
    occupancy: f64,
    actions: Actions<'a>,
    /// The task DFA state is accepting.
    task_done: bool,
    /// What the observer knows of the secret at `opaque_state`.
    observer_secret: &'a str,
    /// The names of the memory a person can edit (`opq evaluate --policy` reads them).
    task: &'a str,
    observer: &'a ObserverName,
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
    let names = view.names();
    let k = &names.knowledge[q as usize];
    let seen = names.needs_word(q).then(|| {
        let w = names.word(&c.opaque, q).unwrap_or_default();
        inline(&w.iter().map(|&l| letter_name(&c.mdp, &c.opaque, l)).collect::<Vec<_>>())
    });
    ObserverName {
        secret: k.secret.describe_outcomes(),
        robot_in: inline(&k.state_names(&c.mdp, &c.start_name)),
        stopped: k.stopped,
        seen,
    }
}

/// What the rows at one opaque-DFA state print of it, made once per state.
struct Observed {
    /// [`super::knowledge::SecretKnowledge::describe`].
    secret: String,
    name: ObserverName,
}

/// One policy's rows, serialized as they are read (a lifted policy has millions).
struct PolicyJson<'a> {
    view: &'a View<'a>,
    names: &'a Names<'a>,
    /// Indexed by opaque-DFA state; set for every state a policy reaches.
    observed: &'a [Option<Observed>],
    policy: &'a Policy,
}

impl Serialize for PolicyJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let c = self.view.c;
        let memory = self.view.names();
        let mut seq = s.serialize_seq(Some(self.policy.len()))?;
        for row in self.policy.rows() {
            let v = c.product.states[row.state as usize];
            let o = self.observed[v.opaque as usize].as_ref().ok_or_else(|| {
                <S::Error as serde::ser::Error>::custom("a reached opaque-DFA state has no name (a bug)")
            })?;
            seq.serialize_element(&Row {
                mdp_state: self.names.state(row.state),
                task_state: v.task,
                opaque_state: v.opaque,
                occupancy: row.occupancy,
                actions: Actions { names: self.names, actions: row.actions },
                task_done: task_done(c, v.task),
                observer_secret: &o.secret,
                task: memory.task_name(v.task),
                observer: &o.name,
            })?;
        }
        seq.end()
    }
}

#[derive(Serialize)]
struct ResultJson<'a> {
    threshold: f64,
    /// The threshold as written.
    threshold_text: String,
    value: f64,
    task_probability: f64,
    policy: PolicyJson<'a>,
}

/// One opaque-DFA state's meaning, for the states the policies reach.
#[derive(Serialize)]
struct ObserverJson<'a> {
    opaque_state: u32,
    secret: &'a str,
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
    results: Vec<ResultJson<'a>>,
    observer: Vec<ObserverJson<'a>>,
}

/// The JSON object of `--format json`. With `timings: false` every timing is 0, for
/// byte-identical output across runs.
pub fn json(view: &View, timings: bool) -> String {
    let mut out: Vec<u8> = Vec::new();
    write_json(view, timings, &mut out).expect("writing to memory cannot fail");
    String::from_utf8(out).expect("serde_json writes UTF-8")
}

/// [`json`], written to `out` as it is made, in many small writes (buffer a file): a
/// lifted policy's rows can add up to more text than is worth holding.
pub fn write_json<W: std::io::Write>(view: &View, timings: bool, mut out: W) -> std::io::Result<()> {
    let c = view.c;
    let names = Names::new(c);
    let mut used = vec![false; c.opaque.dfa.n_states()];
    for r in &c.results {
        for row in r.policy.rows() {
            used[c.product.states[row.state as usize].opaque as usize] = true;
        }
    }
    let observed: Vec<Option<Observed>> = (0..used.len() as u32)
        .map(|q| {
            used[q as usize].then(|| Observed {
                secret: view.names().knowledge[q as usize].secret.describe(),
                name: observer_name(view, q),
            })
        })
        .collect();
    let results = c
        .results
        .iter()
        .enumerate()
        .map(|(i, r)| ResultJson {
            threshold: r.threshold,
            threshold_text: view.label(i),
            value: r.value,
            task_probability: r.task_probability,
            policy: PolicyJson { view, names: &names, observed: &observed, policy: &r.policy },
        })
        .collect();
    let observer = observed
        .iter()
        .enumerate()
        .filter_map(|(q, o)| {
            let o = o.as_ref()?;
            let k = &view.names().knowledge[q];
            Some(ObserverJson {
                opaque_state: q as u32,
                secret: &o.secret,
                robot_in: k.state_names(&c.mdp, &c.start_name),
                stopped: k.stopped,
            })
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
    serde_json::to_writer_pretty(&mut out, &j)?;
    out.write_all(b"\n")
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', ' ']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// Long format: one line per (threshold, state, action).
pub fn csv(view: &View) -> String {
    let c = view.c;
    let names = Names::new(c);
    let mut s = String::from(
        "threshold,value,task_probability,mdp_state,task_state,opaque_state,occupancy,action,probability\n",
    );
    // The fields of names, quoted once: actions by key, MDP states (the start last) as met.
    let action_field: Vec<String> = (0..names.same_action.len() as u32).map(|k| csv_field(names.key_name(k))).collect();
    let n_mdp = c.mdp.state_names.len();
    let mut state_field: Vec<Option<String>> = vec![None; n_mdp + 1];
    // Per threshold: the text each of its lines starts with, and where its lines are.
    let mut bodies: Vec<(String, std::ops::Range<usize>)> = Vec::with_capacity(c.results.len());
    for (i, r) in c.results.iter().enumerate() {
        let prefix = format!("{},{},{},", csv_field(&view.label(i)), r.value, r.task_probability);
        let from = s.len();
        match view.same_policy_as(i) {
            Some(j) => {
                let (other, range) = &bodies[j];
                let body = s[range.clone()].to_string();
                for line in body.split_inclusive('\n') {
                    s.push_str(&prefix);
                    s.push_str(&line[other.len()..]);
                }
            }
            None => {
                for row in r.policy.rows() {
                    let v = c.product.states[row.state as usize];
                    let at = if v.mdp == TOP { n_mdp } else { v.mdp as usize };
                    let state = state_field[at].get_or_insert_with(|| csv_field(names.state(row.state)));
                    for &(ch, p) in row.actions {
                        let _ = writeln!(
                            s,
                            "{prefix}{state},{},{},{},{},{p}",
                            v.task,
                            v.opaque,
                            row.occupancy,
                            action_field[names.key(ch) as usize],
                        );
                    }
                }
            }
        }
        bodies.push((prefix, from..s.len()));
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

/// One MDP state of a policy, summed over its memory: a line of the table, as values.
#[derive(Clone, Debug, PartialEq)]
pub struct StateRow {
    pub mdp_state: String,
    /// The expected number of visits.
    pub occupancy: f64,
    /// Action name and the share of the visits that take it, in the model's order.
    pub actions: Vec<(String, f64)>,
    /// The product states of this MDP state do not all play the same distribution.
    pub memory_dependent: bool,
}

/// One product state of a policy, its memory explained: a row of the JSON, as values.
#[derive(Clone, Debug, PartialEq)]
pub struct MemoryRow {
    pub mdp_state: String,
    pub task_state: u32,
    pub opaque_state: u32,
    pub occupancy: f64,
    pub actions: Vec<(String, f64)>,
    /// The task DFA state is accepting: the task holds if the play stops now.
    pub task_done: bool,
    /// The task state's name (`done` or `not yet`, as a policy file writes it).
    pub task: String,
    /// What the observer knows of the secret at `opaque_state`.
    pub observer_secret: String,
    /// The MDP states the observer considers possible there.
    pub robot_in: Vec<String>,
}

/// The policy of threshold `i` by MDP state, as the table lists it.
pub fn state_rows(view: &View, i: usize) -> Vec<StateRow> {
    let c = view.c;
    let names = Names::new(c);
    let Some(r) = c.results.get(i) else { return Vec::new() };
    sorted_by_mdp_state(&names, &r.policy)
        .into_iter()
        .map(|g| StateRow {
            mdp_state: names.state(r.policy.row(g.first_row).state).to_string(),
            occupancy: g.occupancy,
            actions: g.actions.iter().map(|&(k, p)| (names.key_name(k).to_string(), p)).collect(),
            memory_dependent: g.memory_dependent,
        })
        .collect()
}

/// The policy of threshold `i` by product state, as the JSON lists it.
pub fn memory_rows(view: &View, i: usize) -> Vec<MemoryRow> {
    let c = view.c;
    let names = Names::new(c);
    let Some(r) = c.results.get(i) else { return Vec::new() };
    let memory = view.names();
    r.policy
        .rows()
        .map(|row| {
            let v = c.product.states[row.state as usize];
            let k = &memory.knowledge[v.opaque as usize];
            MemoryRow {
                mdp_state: names.state(row.state).to_string(),
                task_state: v.task,
                opaque_state: v.opaque,
                occupancy: row.occupancy,
                actions: row.actions.iter().map(|&(ch, p)| (names.action_name(ch).to_string(), p)).collect(),
                task_done: task_done(c, v.task),
                task: memory.task_name(v.task).to_string(),
                observer_secret: k.secret.describe(),
                robot_in: k.state_names(&c.mdp, &c.start_name),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A threshold with an earlier one's policy copies its printed rows: the output must
    /// be the one printed afresh, in every format.
    #[test]
    fn copied_rows_are_the_rows_printed_afresh() {
        let src = include_str!("../../examples/power_plant.opq");
        // Thresholds the task reaches for free share one policy; the others each have one.
        let opts = crate::pipeline::Options { thresholds: Some(vec![0.0, 0.1, 0.4, 0.6, 0.8]), ..Default::default() };
        let (c, _) = crate::pipeline::compile(src, &opts).unwrap_or_else(|_| panic!("the example compiles"));
        let shared = View::new(&c, src, None);
        let fresh = View { share: false, ..View::new(&c, src, None) };
        assert!((1..c.results.len()).any(|i| shared.same_policy_as(i).is_some()), "no two thresholds share a policy");
        assert!((1..c.results.len()).all(|i| fresh.same_policy_as(i).is_none()));
        for full in [false, true] {
            let opts = TableOptions { full, ..TableOptions::default() };
            assert_eq!(table(&shared, opts), table(&fresh, opts));
        }
        assert_eq!(csv(&shared), csv(&fresh));
        assert_eq!(json(&shared, false), json(&fresh, false));
    }
}
