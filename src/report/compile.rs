//! Output formats of `opq compile`: a table for people, JSON and CSV for programs.
//!
//! The table shows, per threshold, one line per MDP state the policy reaches, with its
//! occupancy and action mass summed over the policy's memory (`*` marks a state where
//! the choice depends on the memory); `--policy full` lists every product state, and
//! says what each memory state means (the task done or not yet; what the observer knows,
//! see [`super::knowledge`]). JSON keeps every product state and names the memory once,
//! in a table of the opaque-DFA states the rows refer to (docs/json.md).
//! Rows are sorted by (MDP state, task state, opaque state); numbers are printed by
//! fixed rules (6 digits in tables, full precision in JSON and CSV), thresholds as the
//! user wrote them, so equal inputs give byte-identical output.

use super::knowledge::{MemoryNames, letter_name};
use crate::model::NoiseSource;
use crate::pipeline::Compiled;
use crate::policy::Policy;
use crate::product::{START, STOP, TOP};
use crate::wrap;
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
    /// The variant compiled (`None`: the base scenario), for the JSON.
    pub variant: Option<String>,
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
            variant: None,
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
    /// The summary, sizes, values and task probabilities, without the policies.
    pub values_only: bool,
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
    if !c.mdp.noise_notes.is_empty() {
        let notes = c.mdp.noise_notes.iter().map(String::as_str);
        wrap::fill(&mut s, notes, " | ", "noise: ", "       ", wrap::WIDTH);
    }
    let sizes = [
        format!("MDP {} states", st.mdp_states),
        format!("task DFA {}", st.task_dfa_states),
        format!("secret DFA {}", st.secret_dfa_states),
        format!("opaque DFA {}", st.opaque_dfa_states),
        format!("product {} states ({} up to bisimulation)", st.product_states, c.quotient_states),
        format!("LP {} variables x {} constraints", st.lp_variables, st.lp_constraints),
        format!("solver {}", st.solver),
    ];
    wrap::fill(&mut s, sizes.iter().map(String::as_str), " | ", "sizes: ", "       ", wrap::WIDTH);
    if opts.timings {
        let t = &c.timings;
        let times = [
            format!("parse {:.1}", t.parse),
            format!("automata {:.1}", t.automata),
            format!("opaque {:.1}", t.opaque),
            format!("product {:.1}", t.product),
            format!("lp {:.1}", t.lp),
            format!("total {:.1}", t.total),
        ];
        wrap::fill(&mut s, times.iter().map(String::as_str), " | ", "time (ms): ", "           ", wrap::WIDTH);
    }
    let _ = writeln!(s, "largest achievable task probability: {:.6}", c.max_task_probability);
    let _ = writeln!(s);
    let vn = value_name(c);
    let _ = writeln!(s, "{:>10}  {:>16}  {:>16}", "threshold", vn, "task probability");
    for (i, r) in c.results.iter().enumerate() {
        let _ = writeln!(s, "{:>10}  {:>16.6}  {:>16.6}", view.label(i), r.value, r.task_probability);
    }
    if opts.values_only {
        return s;
    }
    let names = Names::new(c);
    let order = Order::new(c);
    if !c.results.is_empty() {
        s.push('\n');
        let what = if opts.full {
            "Each policy has one line per product state it reaches: its MDP state, task state and opaque \
             state (what they mean follows the policy), the expected visits (occupancy) and the action \
             probabilities."
        } else {
            "Each policy has one line per MDP state it reaches: the expected visits (occupancy) and the \
             action mass, summed over the policy's memory (* the choice depends on the memory; `--policy \
             full` shows it)."
        };
        s.push_str(&wrap::words(what, "", ""));
        if let Some(example) = order.example_state(c) {
            s.push_str(&wrap::words(&example, "", ""));
        }
    }
    // Where each threshold's policy lines are in `s`, for a later threshold with the
    // same policy to copy.
    let mut bodies: Vec<std::ops::Range<usize>> = Vec::with_capacity(c.results.len());
    for (i, r) in c.results.iter().enumerate() {
        let _ = writeln!(s);
        let head =
            format!("policy for threshold {} ({vn} {:.6}, task {:.6}):", view.label(i), r.value, r.task_probability);
        s.push_str(&wrap::words(&head, "", "  "));
        let from = s.len();
        match view.same_policy_as(i) {
            Some(j) => {
                let body = s[bodies[j].clone()].to_string();
                s.push_str(&body);
            }
            None if opts.full => full_policy(&mut s, view, &names, &order, &r.policy),
            None => compact_policy(&mut s, &names, &order, &r.policy),
        }
        bodies.push(from..s.len());
    }
    s
}

/// The order the table lists MDP states in: a gridworld's by robot cell, then by each
/// drone's cell and heading (numerically: cell 2 before cell 10); an explicit model's as
/// declared. The start comes first.
struct Order {
    /// Per MDP state, its place in the listing; `None`: the model's own order.
    rank: Option<Vec<u32>>,
}

impl Order {
    fn new(c: &Compiled) -> Order {
        if !matches!(c.checked.model, crate::check::ModelSpec::Grid(_)) {
            return Order { rank: None };
        }
        let keys: Vec<Vec<Piece>> = c.mdp.state_names.iter().map(|n| natural_key(n)).collect();
        let mut ids: Vec<u32> = (0..keys.len() as u32).collect();
        ids.sort_by(|&a, &b| keys[a as usize].cmp(&keys[b as usize]).then(a.cmp(&b)));
        let mut rank = vec![0u32; ids.len()];
        for (i, &s) in ids.iter().enumerate() {
            rank[s as usize] = i as u32;
        }
        Order { rank: Some(rank) }
    }

    /// The listing key of MDP state `s` (`TOP`, the start, first).
    fn key(&self, s: u32) -> u64 {
        match (&self.rank, s) {
            (_, TOP) => 0,
            (Some(r), s) => 1 + r[s as usize] as u64,
            (None, s) => 1 + s as u64,
        }
    }

    /// A sentence reading a gridworld state's name, with a state of the model as its
    /// example; `None` for an explicit model (its names are the user's).
    fn example_state(&self, c: &Compiled) -> Option<String> {
        let crate::check::ModelSpec::Grid(g) = &c.checked.model else { return None };
        // The first state listed whose drones all move (a heading to show), or the first.
        let mut by_rank: Vec<u32> = (0..c.mdp.state_names.len() as u32).collect();
        by_rank.sort_by_key(|&s| self.key(s));
        let name = by_rank
            .iter()
            .map(|&s| c.mdp.state_names[s as usize].as_str())
            .find(|n| n.split(' ').skip(1).all(|d| d.contains('>')))
            .or_else(|| c.mdp.state_names.first().map(String::as_str))?;
        let mut parts = name.split(' ');
        let cell = parts.next()?;
        let (num, rc) = cell.split_once('(')?;
        let (r, col) = rc.trim_end_matches(')').split_once(',')?;
        let mut out = format!("A state `{name}` is the robot in cell {num} (row {r}, column {col})");
        let drones: Vec<String> = parts
            .filter_map(|d| {
                let (who, at) = d.split_once('@')?;
                Some(match at.split_once('>') {
                    Some((here, next)) => format!("drone {who} at cell {here}, flying to cell {next}"),
                    None => format!("drone {who} at cell {at}"),
                })
            })
            .collect();
        match drones.len() {
            0 => {}
            1 => out.push_str(&format!(" with {}", drones[0])),
            _ => out.push_str(&format!(" with {}", drones.join("; "))),
        }
        out.push_str(&format!("; rows are sorted by cell{}.", if g.drones.is_empty() { "" } else { ", then drones" }));
        Some(out)
    }
}

/// A piece of a name for sorting: a run of digits by its value, other text as text.
#[derive(PartialEq, Eq, PartialOrd, Ord)]
enum Piece {
    Number(u64),
    Text(String),
}

/// `name` cut into runs of digits and runs of other characters, so that names compare
/// with their numbers as numbers (`2(0,2)` before `10(1,4)`).
fn natural_key(name: &str) -> Vec<Piece> {
    let mut out = Vec::new();
    let mut rest = name;
    while let Some(ch) = rest.chars().next() {
        let digit = ch.is_ascii_digit();
        let end = rest.find(|c: char| c.is_ascii_digit() != digit).unwrap_or(rest.len());
        let (run, tail) = rest.split_at(end);
        out.push(match run.parse::<u64>() {
            Ok(n) if digit => Piece::Number(n),
            _ => Piece::Text(run.to_string()),
        });
        rest = tail;
    }
    out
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

/// Appends a row: `prefix`, then `name p, name p, …` filled to the width, a broken
/// line going on under the first action.
fn push_actions<'n>(s: &mut String, prefix: &str, actions: impl Iterator<Item = (&'n str, f64)>) {
    let items: Vec<String> = actions
        .map(|(a, p)| {
            let mut item = format!("{a} ");
            push_prob(&mut item, p);
            item
        })
        .collect();
    let indent = " ".repeat(wrap::columns(prefix));
    wrap::fill(s, items.iter().map(String::as_str), ", ", prefix, &indent, wrap::WIDTH);
}

/// One line per product state, then what the memory states of the table mean.
fn full_policy(s: &mut String, view: &View, names: &Names, order: &Order, policy: &Policy) {
    let c = view.c;
    let w = policy.rows().map(|r| names.state(r.state).chars().count()).max().unwrap_or(5).max(5);
    let _ = writeln!(s, "  {:<w$}  {:>4}  {:>6}  {:>10}  actions", "state", "task", "opaque", "occupancy");
    let mut task_seen = vec![false; c.task.dfa.n_states()];
    let mut opaque_seen = vec![false; c.opaque.dfa.n_states()];
    let mut rows: Vec<usize> = (0..policy.len()).collect();
    if order.rank.is_some() {
        // The policy's rows are sorted by (MDP state, task, opaque) ids; only the MDP
        // states move.
        rows.sort_by_key(|&i| order.key(names.mdp_state(policy.row(i).state)));
    }
    let mut prefix = String::new();
    for &i in &rows {
        let row = policy.row(i);
        let v = c.product.states[row.state as usize];
        task_seen[v.task as usize] = true;
        opaque_seen[v.opaque as usize] = true;
        prefix.clear();
        let _ = write!(
            prefix,
            "  {:<w$}  {:>4}  {:>6}  {:>10.6}  ",
            names.state(row.state),
            v.task,
            v.opaque,
            row.occupancy
        );
        push_actions(s, &prefix, row.actions.iter().map(|&(ch, p)| (names.action_name(ch), p)));
    }
    let tasks: Vec<String> = (0..task_seen.len() as u32)
        .filter(|&q| task_seen[q as usize])
        .map(|q| format!("{q} = {}", if task_done(c, q) { "task done" } else { "not yet" }))
        .collect();
    wrap::fill(s, tasks.iter().map(String::as_str), ", ", "  task states: ", "    ", wrap::WIDTH);
    let _ = writeln!(s, "  opaque states (what the observer knows: the secret; where the robot may be):");
    let indent = " ".repeat(10);
    for q in (0..opaque_seen.len() as u32).filter(|&q| opaque_seen[q as usize]) {
        let k = &view.names().knowledge[q as usize];
        // Words, then the state names whole (a grid state's name has a space), comma-separated.
        let secret = format!("secret {}; robot in", k.secret.describe());
        let (shown, more) = k.shown_states(&c.mdp, &c.start_name, SHOWN_STATES);
        let mut units: Vec<String> = secret.split(' ').map(str::to_string).collect();
        let last = shown.len().saturating_sub(1);
        units.extend(shown.iter().enumerate().map(|(i, n)| if i < last { format!("{n},") } else { n.to_string() }));
        if more > 0 {
            units.push(format!("… ({more} more)"));
        }
        wrap::fill(s, units.iter().map(String::as_str), " ", &format!("  {q:>6}  "), &indent, wrap::WIDTH);
    }
}

/// One line per MDP state: occupancy and action mass summed over the memory.
fn compact_policy(s: &mut String, names: &Names, order: &Order, policy: &Policy) {
    let mut groups = sorted_by_mdp_state(names, policy);
    groups.sort_by_key(|g| order.key(names.mdp_state(policy.row(g.first_row).state)));
    let state = |g: &Group| names.state(policy.row(g.first_row).state);
    let w = groups.iter().map(|g| state(g).chars().count() + 1).max().unwrap_or(5).max(5);
    let _ = writeln!(s, "  {:<w$}  {:>10}  actions", "state", "occupancy");
    let mut name = String::new();
    let mut prefix = String::new();
    for g in &groups {
        name.clear();
        name.push_str(state(g));
        if g.memory_dependent {
            name.push('*');
        }
        prefix.clear();
        let _ = write!(prefix, "  {:<w$}  {:>10.6}  ", name, g.occupancy);
        push_actions(s, &prefix, g.actions.iter().map(|&(k, p)| (names.key_name(k), p)));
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

/// A variant comparison: one line per scenario variant, one column per threshold; the
/// columns that do not fit the width go on in a further block of lines.
pub fn comparison(all: &[View]) -> String {
    let mut s = String::new();
    let Some(first) = all.first() else { return s };
    let w = all.iter().map(|v| wrap::columns(&v.c.scenario)).max().unwrap_or(8).max(8);
    let _ = writeln!(s, "{} by threshold (task probability in parentheses):", value_name(first.c));
    let n = first.c.results.len();
    // Each column is two spaces and a cell of `CELL` columns: `0.123456 (0.1234)`.
    const CELL: usize = 17;
    let per_block = (wrap::WIDTH.saturating_sub(w) / (CELL + 2)).max(1);
    let cells: Vec<usize> = (0..n).collect();
    for (b, block) in cells.chunks(per_block).enumerate() {
        if b > 0 {
            s.push('\n');
        }
        let _ = write!(s, "{:<w$}", "scenario");
        for &i in block {
            let _ = write!(s, "  {:>CELL$}", first.label(i));
        }
        let _ = writeln!(s);
        for v in all {
            let _ = write!(s, "{:<w$}", v.c.scenario);
            for r in block.iter().filter_map(|&i| v.c.results.get(i)) {
                let _ = write!(s, "  {:>CELL$}", format!("{:.6} ({:.4})", r.value, r.task_probability));
            }
            let _ = writeln!(s);
        }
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
    /// What the observer knows here: the entry of the top-level `observer` table with
    /// this `opaque_state`.
    opaque_state: u32,
    occupancy: f64,
    actions: Actions<'a>,
    /// The task DFA state is accepting.
    task_done: bool,
    /// The task state by name (`opq evaluate --policy` reads it).
    task: &'a str,
}

/// One opaque-DFA state the policies reach, named by what the observer knows (see
/// [`MemoryNames`]): the rows refer to it by `opaque_state`. A policy file's row may
/// name its memory with these fields instead of the number (docs/simulation.md).
#[derive(Serialize)]
struct ObserverJson {
    opaque_state: u32,
    /// What the observer knows of the secret (`still open`, `surely satisfied`, …).
    secret: String,
    /// No continuation leaves the observer unsure.
    opacity_lost: bool,
    /// MDP states the observer considers possible, every one, on one line.
    robot_in: Box<RawValue>,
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

fn observer_json(view: &View, q: u32) -> ObserverJson {
    let c = view.c;
    let names = view.names();
    let k = &names.knowledge[q as usize];
    let seen = names.needs_word(q).then(|| {
        let w = names.word(&c.opaque, q).unwrap_or_default();
        inline(&w.iter().map(|&l| letter_name(&c.mdp, &c.opaque, l)).collect::<Vec<_>>())
    });
    ObserverJson {
        opaque_state: q,
        secret: k.secret.describe_outcomes(),
        opacity_lost: k.secret.lost,
        robot_in: inline(&k.state_names(&c.mdp, &c.start_name)),
        stopped: k.stopped,
        seen,
    }
}

/// One policy's rows, serialized as they are read (a lifted policy has millions).
struct PolicyJson<'a> {
    view: &'a View<'a>,
    names: &'a Names<'a>,
    policy: &'a Policy,
}

impl Serialize for PolicyJson<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let c = self.view.c;
        let memory = self.view.names();
        let mut seq = s.serialize_seq(Some(self.policy.len()))?;
        for row in self.policy.rows() {
            let v = c.product.states[row.state as usize];
            seq.serialize_element(&Row {
                mdp_state: self.names.state(row.state),
                task_state: v.task,
                opaque_state: v.opaque,
                occupancy: row.occupancy,
                actions: Actions { names: self.names, actions: row.actions },
                task_done: task_done(c, v.task),
                task: memory.task_name(v.task),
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
    #[serde(skip_serializing_if = "Option::is_none")]
    policy: Option<PolicyJson<'a>>,
}

#[derive(Serialize)]
struct Sizes<'a> {
    #[serde(flatten)]
    stats: &'a crate::pipeline::Stats,
    /// States of the product's bisimulation quotient, on which the LP is solved.
    quotient_states: usize,
}

#[derive(Serialize)]
struct Json<'a> {
    scenario: &'a str,
    variant: Option<&'a str>,
    objective: &'a str,
    /// The noisy sensors, cameras or states; absent when every observation is exact.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    noise: Vec<NoiseSource>,
    sizes: Sizes<'a>,
    timings_ms: crate::pipeline::Timings,
    max_task_probability: f64,
    results: Vec<ResultJson<'a>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    observer: Option<Vec<ObserverJson>>,
}

/// What `opq compile --format json` writes.
#[derive(Clone, Copy, Debug)]
pub struct JsonOptions {
    /// The stage timings; with `false` every timing is 0, for byte-identical output
    /// across runs (`--no-timings`).
    pub timings: bool,
    /// The policies and the observer table; without them the summary, sizes, values and
    /// task probabilities only (`--policy none`).
    pub policies: bool,
}

impl Default for JsonOptions {
    fn default() -> Self {
        JsonOptions { timings: true, policies: true }
    }
}

/// The JSON object of `--format json` (docs/json.md).
pub fn json(view: &View, opts: JsonOptions) -> String {
    let mut out: Vec<u8> = Vec::new();
    write_json(view, opts, &mut out).expect("writing to memory cannot fail");
    String::from_utf8(out).expect("serde_json writes UTF-8")
}

/// [`json`], written to `out` as it is made, in many small writes (buffer a file): a
/// lifted policy's rows can add up to more text than is worth holding.
pub fn write_json<W: std::io::Write>(view: &View, opts: JsonOptions, mut out: W) -> std::io::Result<()> {
    let c = view.c;
    let names = Names::new(c);
    let observer = opts.policies.then(|| {
        let mut used = vec![false; c.opaque.dfa.n_states()];
        for r in &c.results {
            for row in r.policy.rows() {
                used[c.product.states[row.state as usize].opaque as usize] = true;
            }
        }
        (0..used.len() as u32).filter(|&q| used[q as usize]).map(|q| observer_json(view, q)).collect()
    });
    let results = c
        .results
        .iter()
        .enumerate()
        .map(|(i, r)| ResultJson {
            threshold: r.threshold,
            threshold_text: view.label(i),
            value: r.value,
            task_probability: r.task_probability,
            policy: opts.policies.then_some(PolicyJson { view, names: &names, policy: &r.policy }),
        })
        .collect();
    let round = |x: f64| (x * 1e3).round() / 1e3;
    let t = &c.timings;
    let timings_ms = if opts.timings {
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
    let j = Json {
        scenario: &c.scenario,
        variant: view.variant.as_deref(),
        objective: c.objective.as_str(),
        noise: crate::model::noise_sources(&c.checked.model),
        sizes: Sizes { stats: &c.stats, quotient_states: c.quotient_states },
        timings_ms,
        max_task_probability: c.max_task_probability,
        results,
        observer,
    };
    serde_json::to_writer_pretty(&mut out, &j)?;
    out.write_all(b"\n")
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', ' ']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// Long format: one line per (threshold, state, action); with `policies` false, one line
/// per threshold with its value and task probability only.
pub fn csv(view: &View, policies: bool) -> String {
    let c = view.c;
    if !policies {
        let mut s = String::from("threshold,value,task_probability\n");
        for (i, r) in c.results.iter().enumerate() {
            let _ = writeln!(s, "{},{},{}", csv_field(&view.label(i)), r.value, r.task_probability);
        }
        return s;
    }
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
        for policies in [false, true] {
            assert_eq!(csv(&shared, policies), csv(&fresh, policies));
            let opts = JsonOptions { timings: false, policies };
            assert_eq!(json(&shared, opts), json(&fresh, opts));
        }
    }
}
