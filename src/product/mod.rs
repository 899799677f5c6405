//! Stage 6: the product MDP `M × A × A^opaque` of Def. 7, with the stop-time rewards of
//! semantics.md §5. Built from `(⊤, init, init)` over reachable states only.
//!
//! Each state's choices (the LP's variables) are stored in CSR form; a choice's
//! successors likewise. The stop choice has no successors: it leads to `⊥`, which holds
//! no decision and gets no variable, and it carries the two rewards.

pub mod bisim;

use crate::hash::FxMap;
use crate::limit::{Exceeded, Limits, reserve};
use crate::ltlf::LtlfDfa;
use crate::model::Mdp;
use crate::opacity::OpaqueDfa;

/// `mdp` value of the start state `⊤`.
pub const TOP: u32 = u32::MAX;
/// Action ids beyond the MDP's own: the start action at `⊤` and `stop` elsewhere.
pub const START: u32 = u32::MAX;
pub const STOP: u32 = u32::MAX - 1;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ProductState {
    pub mdp: u32,
    pub task: u32,
    pub opaque: u32,
}

#[derive(Clone, Debug)]
pub struct ProductMdp {
    pub states: Vec<ProductState>,
    pub choice_start: Vec<u32>,
    pub choice_action: Vec<u32>,
    pub succ_start: Vec<u32>,
    pub succ_target: Vec<u32>,
    pub succ_prob: Vec<f64>,
    /// Per stop choice: `q_task` accepting (task reward) and `δ̂(q̂, ⋉)` accepting
    /// (opacity reward). False on every other choice.
    pub task_reward: Vec<bool>,
    pub opaque_reward: Vec<bool>,
}

impl ProductMdp {
    pub fn n_states(&self) -> usize {
        self.states.len()
    }
    pub fn n_choices(&self) -> usize {
        self.choice_action.len()
    }
    pub fn choices(&self, v: u32) -> std::ops::Range<usize> {
        self.choice_start[v as usize] as usize..self.choice_start[v as usize + 1] as usize
    }
    pub fn succs(&self, c: usize) -> std::ops::Range<usize> {
        self.succ_start[c] as usize..self.succ_start[c + 1] as usize
    }
    /// The initial state `v0 = (⊤, init, init)` is always state 0.
    pub const INITIAL: u32 = 0;

    /// The given states with no choices yet (choices are appended state by state).
    pub fn with_states(states: Vec<ProductState>) -> Self {
        ProductMdp {
            states,
            choice_start: vec![0],
            choice_action: Vec::new(),
            succ_start: vec![0],
            succ_target: Vec::new(),
            succ_prob: Vec::new(),
            task_reward: Vec::new(),
            opaque_reward: Vec::new(),
        }
    }
}

/// Def. 7 with semantics.md §5: the task DFA reads `L(s')` on every move but stop; the
/// opaque DFA reads `obs(s, a, s')` on every move, markers included.
pub fn build(mdp: &Mdp, task: &LtlfDfa, opaque: &OpaqueDfa) -> ProductMdp {
    // Unlimited, only an allocation failure could stop it (and std aborts on those too).
    build_within(mdp, task, opaque, Limits::NONE).unwrap_or_else(|e| panic!("{}", e.what))
}

/// [`build`], stopped when the product passes `limits.max_states` states or its
/// successor table `limits.max_entries()` entries (only reachable states are built, so
/// they are counted as they come).
pub fn build_within(mdp: &Mdp, task: &LtlfDfa, opaque: &OpaqueDfa, limits: Limits) -> Result<ProductMdp, Exceeded> {
    const WHAT: &str = "the product MDP";
    let letters = task.letters(mdp);
    let (tdfa, odfa) = (&task.dfa, &opaque.dfa);
    let mut index: FxMap<ProductState, u32> = FxMap::default();
    let v0 = ProductState { mdp: TOP, task: tdfa.initial, opaque: odfa.initial };
    let mut p = ProductMdp::with_states(vec![v0]);
    index.insert(v0, 0);
    let mut id = |v: ProductState, states: &mut Vec<ProductState>| -> u32 {
        *index.entry(v).or_insert_with(|| {
            states.push(v);
            (states.len() - 1) as u32
        })
    };
    let mut i = 0;
    while i < p.states.len() {
        let v = p.states[i];
        let close_choice = |p: &mut ProductMdp, action: u32, task_r: bool, opaque_r: bool| {
            p.choice_action.push(action);
            p.succ_start.push(p.succ_target.len() as u32);
            p.task_reward.push(task_r);
            p.opaque_reward.push(opaque_r);
        };
        if v.mdp == TOP {
            let qo = odfa.next(v.opaque, opaque.start_letter());
            for &(s0, pr) in &mdp.initial {
                let w = ProductState { mdp: s0, task: tdfa.next(v.task, letters[s0 as usize]), opaque: qo };
                let t = id(w, &mut p.states);
                p.succ_target.push(t);
                p.succ_prob.push(pr);
            }
            close_choice(&mut p, START, false, false);
        } else {
            for r in mdp.rows(v.mdp) {
                for e in mdp.succs(r) {
                    let s2 = mdp.succ_target[e];
                    let w = ProductState {
                        mdp: s2,
                        task: tdfa.next(v.task, letters[s2 as usize]),
                        opaque: odfa.next(v.opaque, mdp.succ_obs[e]),
                    };
                    let t = id(w, &mut p.states);
                    p.succ_target.push(t);
                    p.succ_prob.push(mdp.succ_prob[e]);
                }
                close_choice(&mut p, mdp.row_action[r], false, false);
            }
            let task_r = tdfa.accepting[v.task as usize];
            let opaque_r = odfa.accepting[odfa.next(v.opaque, opaque.end_letter()) as usize];
            close_choice(&mut p, STOP, task_r, opaque_r);
        }
        p.choice_start.push(p.choice_action.len() as u32);
        if p.states.len() > limits.max_states {
            return Err(Exceeded::states(WHAT, p.states.len() as u64, limits.max_states, false));
        }
        if p.succ_target.len() > limits.max_entries() {
            let what = format!("{WHAT} (its transitions)");
            return Err(Exceeded::entries(what, p.succ_target.len() as u64, limits.max_entries()));
        }
        // Room for the next state's transitions, reserved fallibly.
        let room = p.succ_target.len().max(1024) / 8;
        if p.succ_target.capacity() - p.succ_target.len() < 64 {
            reserve(&mut p.succ_target, room, WHAT)?;
            reserve(&mut p.succ_prob, room, WHAT)?;
        }
        i += 1;
    }
    Ok(p)
}
