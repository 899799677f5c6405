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
    /// The `.sta` valuation `(s, q_task, q_opaque)`: `s` the MDP state's index, `-1` for
    /// the start state `⊤`, `-2` for the sinks (whose `q_task`, `q_opaque` are the
    /// outcome bits).
    pub values: Vec<[i64; 3]>,
    /// Per state, its choices `choice_start[v]..choice_start[v+1]`.
    pub choice_start: Vec<usize>,
    /// Per state, the outcome of a sink (`None` elsewhere).
    pub outcome: Vec<Option<u8>>,
    /// The product state of each choice's origin (`None` for sinks), for the scheduler.
    pub product_choice: Vec<Option<u32>>,
    /// The MDP's state names, the start state's last: names are made when written.
    mdp_names: Vec<String>,
    /// Per choice, its action as an index into `action_names` (`NO_ACTION` on a sink's
    /// self-loop), and its successors at `succ_start[c]..succ_start[c+1]` of `succs`.
    action_of: Vec<u32>,
    action_names: Vec<String>,
    succ_start: Vec<usize>,
    succs: Vec<(u32, f64)>,
}

const NO_ACTION: u32 = u32::MAX;

impl ExplicitProduct {
    pub fn n_states(&self) -> usize {
        self.values.len()
    }
    pub fn n_choices(&self) -> usize {
        self.action_of.len()
    }
    pub fn n_transitions(&self) -> usize {
        self.succs.len()
    }
    pub fn choices(&self, v: usize) -> std::ops::Range<usize> {
        self.choice_start[v]..self.choice_start[v + 1]
    }
    /// The readable name of state `v`: `(s3,t1,o2)` for MDP state `s3`, task state 1,
    /// opaque state 2; the sinks `(stop,task,opaque)` and so on.
    pub fn name(&self, v: usize) -> String {
        match (self.values[v], self.outcome[v]) {
            (_, Some(o)) => sink_name(o),
            // The start state `⊤` (`s = -1`) is named last; `values` come from the product.
            ([s, t, o], None) => {
                named(&self.mdp_names[if s < 0 { self.mdp_names.len() - 1 } else { s as usize }], t, o)
            }
        }
    }
    /// The action of choice `c` (`None` on a sink's self-loop).
    pub fn action(&self, c: usize) -> Option<&str> {
        self.action_names.get(self.action_of[c] as usize).map(String::as_str)
    }
    pub fn succ(&self, c: usize) -> &[(u32, f64)] {
        &self.succs[self.succ_start[c]..self.succ_start[c + 1]]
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
    named(s, st.task, st.opaque)
}

/// `(s3,t1,o2)`: MDP state `s3`, task state 1, opaque state 2.
fn named(mdp_state: &str, task: impl std::fmt::Display, opaque: impl std::fmt::Display) -> String {
    format!("({mdp_state},t{task},o{opaque})")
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
    // Action names: the MDP's, then the start's and the stop's.
    let n_mdp_actions = b.mdp.action_names.len() as u32;
    let mut action_names = b.mdp.action_names.clone();
    action_names.push(b.start_name.to_string());
    action_names.push(b.stop_name.to_string());
    let mut mdp_names = b.mdp.state_names.clone();
    mdp_names.push(b.start_name.to_string());
    let mut e = ExplicitProduct {
        values: p
            .states
            .iter()
            .map(|st| [if st.mdp == TOP { -1 } else { st.mdp as i64 }, st.task as i64, st.opaque as i64])
            .collect(),
        choice_start: Vec::with_capacity(n + 5),
        outcome: vec![None; n],
        product_choice: Vec::with_capacity(p.n_choices() + 4),
        mdp_names,
        action_of: Vec::with_capacity(p.n_choices() + 4),
        action_names,
        succ_start: Vec::with_capacity(p.n_choices() + 5),
        succs: Vec::with_capacity(p.succ_target.len() + 4),
    };
    e.choice_start.push(0);
    e.succ_start.push(0);
    for v in 0..n as u32 {
        for c in p.choices(v) {
            e.action_of.push(match p.choice_action[c] {
                START => n_mdp_actions,
                STOP => n_mdp_actions + 1,
                a => a,
            });
            e.product_choice.push(Some(c as u32));
            if p.choice_action[c] == STOP {
                let o = (p.task_reward[c] as usize) | (p.opaque_reward[c] as usize) << 1;
                e.succs.push((sink_id[o], 1.0));
            } else {
                e.succs.extend(p.succs(c).map(|i| (p.succ_target[i], p.succ_prob.get(i))));
            }
            e.succ_start.push(e.succs.len());
        }
        e.choice_start.push(e.action_of.len());
    }
    for o in 0..4u8 {
        if used[o as usize] {
            let id = e.values.len() as u32;
            e.values.push([-2, (o & TASK != 0) as i64, (o & OPAQUE != 0) as i64]);
            e.outcome.push(Some(o));
            e.action_of.push(NO_ACTION);
            e.product_choice.push(None);
            e.succs.push((id, 1.0));
            e.succ_start.push(e.succs.len());
            e.choice_start.push(e.action_of.len());
        }
    }
    e
}
