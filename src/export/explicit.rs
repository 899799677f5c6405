//! The product MDP as a plain explicit MDP, the form PRISM, Storm and Graphviz read:
//! the stop move made explicit, leading to one of up to four absorbing sinks split by
//! outcome (task met or not × opaque or transparent), so that the problem opq solves is
//! two reachability objectives (semantics.md §5: both judged at the stop move).

use crate::model::Mdp;
use crate::pipeline::{Built, Compiled};
use crate::product::{ProductMdp, START, STOP, TOP};

/// What the explicit product is made of, from a [`Built`] or a [`Compiled`] scenario.
#[derive(Clone, Copy)]
pub struct View<'a> {
    pub mdp: &'a Mdp,
    pub product: &'a ProductMdp,
    pub start_name: &'a str,
    pub stop_name: &'a str,
}

impl<'a> View<'a> {
    pub fn of_built(b: &'a Built) -> Self {
        View { mdp: &b.mdp, product: &b.product, start_name: &b.checked.start_name, stop_name: &b.checked.stop_name }
    }
    pub fn of_compiled(c: &'a Compiled) -> Self {
        View { mdp: &c.mdp, product: &c.product, start_name: &c.start_name, stop_name: &c.stop_name }
    }
}

/// The outcome of a stop: bit 0 the task is met, bit 1 the play is opaque.
pub const TASK: u8 = 1;
pub const OPAQUE: u8 = 2;

pub struct ExplicitProduct {
    /// Readable state names: `(s3,t1,o2)` for MDP state `s3`, task state 1, opaque
    /// state 2; the sinks `(stop,task,opaque)` and so on.
    pub names: Vec<String>,
    /// The `.sta` valuation `(s, q_task, q_opaque)`: `s` the MDP state's index, `-1` for
    /// the start state `⊤`, `-2` for the sinks (whose `q_task`, `q_opaque` are the
    /// outcome bits).
    pub values: Vec<[i64; 3]>,
    /// Per state, its choices `choice_start[v]..choice_start[v+1]`; per choice its action
    /// name (`None` on a sink's self-loop) and its successors.
    pub choice_start: Vec<usize>,
    pub action: Vec<Option<String>>,
    pub succ: Vec<Vec<(u32, f64)>>,
    /// Per state, the outcome of a sink (`None` elsewhere).
    pub outcome: Vec<Option<u8>>,
    /// The product state of each choice's origin (`None` for sinks), for the scheduler.
    pub product_choice: Vec<Option<u32>>,
}

impl ExplicitProduct {
    pub fn n_states(&self) -> usize {
        self.names.len()
    }
    pub fn n_choices(&self) -> usize {
        self.action.len()
    }
    pub fn n_transitions(&self) -> usize {
        self.succ.iter().map(Vec::len).sum()
    }
    pub fn choices(&self, v: usize) -> std::ops::Range<usize> {
        self.choice_start[v]..self.choice_start[v + 1]
    }
    /// States with the label: the sinks with (or without) `bit`.
    pub fn sinks_with(&self, bit: u8, set: bool) -> Vec<u32> {
        (0..self.n_states() as u32)
            .filter(|&v| self.outcome[v as usize].is_some_and(|o| (o & bit != 0) == set))
            .collect()
    }
}

/// The name of product state `v`.
pub fn state_name(b: View, v: u32) -> String {
    let st = b.product.states[v as usize];
    let s = if st.mdp == TOP { b.start_name } else { b.mdp.state_names[st.mdp as usize].as_str() };
    format!("({s},t{},o{})", st.task, st.opaque)
}

pub fn sink_name(outcome: u8) -> String {
    format!(
        "(stop,{},{})",
        if outcome & TASK != 0 { "task" } else { "fail" },
        if outcome & OPAQUE != 0 { "opaque" } else { "transparent" }
    )
}

/// The name of a product choice's action.
pub fn action_name(b: View, choice: usize) -> String {
    match b.product.choice_action[choice] {
        START => b.start_name.to_string(),
        STOP => b.stop_name.to_string(),
        a => b.mdp.action_names[a as usize].clone(),
    }
}

pub fn build(b: View) -> ExplicitProduct {
    let p = &b.product;
    let n = p.n_states();
    // Only the sinks some stop reaches, in outcome order.
    let mut used = [false; 4];
    for c in 0..p.n_choices() {
        if p.choice_action[c] == STOP {
            used[(p.task_reward[c] as usize) | (p.opaque_reward[c] as usize) << 1] = true;
        }
    }
    let mut sink_id = [u32::MAX; 4];
    let mut next = n as u32;
    for o in 0..4 {
        if used[o] {
            sink_id[o] = next;
            next += 1;
        }
    }
    let mut e = ExplicitProduct {
        names: (0..n as u32).map(|v| state_name(b, v)).collect(),
        values: p
            .states
            .iter()
            .map(|st| [if st.mdp == TOP { -1 } else { st.mdp as i64 }, st.task as i64, st.opaque as i64])
            .collect(),
        choice_start: vec![0],
        action: Vec::with_capacity(p.n_choices() + 4),
        succ: Vec::with_capacity(p.n_choices() + 4),
        outcome: vec![None; n],
        product_choice: Vec::with_capacity(p.n_choices() + 4),
    };
    for v in 0..n as u32 {
        for c in p.choices(v) {
            e.action.push(Some(action_name(b, c)));
            e.product_choice.push(Some(c as u32));
            if p.choice_action[c] == STOP {
                let o = (p.task_reward[c] as usize) | (p.opaque_reward[c] as usize) << 1;
                e.succ.push(vec![(sink_id[o], 1.0)]);
            } else {
                e.succ.push(p.succs(c).map(|i| (p.succ_target[i], p.succ_prob[i])).collect());
            }
        }
        e.choice_start.push(e.action.len());
    }
    for o in 0..4u8 {
        if used[o as usize] {
            let id = e.names.len() as u32;
            e.names.push(sink_name(o));
            e.values.push([-2, (o & TASK != 0) as i64, (o & OPAQUE != 0) as i64]);
            e.outcome.push(Some(o));
            e.action.push(None);
            e.product_choice.push(None);
            e.succ.push(vec![(id, 1.0)]);
            e.choice_start.push(e.action.len());
        }
    }
    e
}
