//! Stage 6: the product MDP `M × A × A^opaque` of Def. 7, with the stop-time rewards of
//! semantics.md §5. Built from `(⊤, init, init)` over reachable states only.
//!
//! Each state's choices (the LP's variables) are stored in CSR form; a choice's
//! successors likewise. The stop choice has no successors: it leads to `⊥`, which holds
//! no decision and gets no variable, and it carries the two rewards.

pub mod bisim;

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
    let v0 = ProductState { mdp: TOP, task: tdfa.initial, opaque: odfa.initial };
    let mut p = ProductMdp::with_states(Vec::new());
    let mut index = Index::new();
    index.id(v0, &mut p.states)?;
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
                let t = index.id(w, &mut p.states)?;
                p.succ_target.push(t);
                p.succ_prob.push(pr);
            }
            close_choice(&mut p, START, false, false);
        } else {
            for r in mdp.rows(v.mdp) {
                let first = p.succ_target.len();
                for e in mdp.succs(r) {
                    let s2 = mdp.succ_target[e];
                    let w = ProductState {
                        mdp: s2,
                        task: tdfa.next(v.task, letters[s2 as usize]),
                        opaque: odfa.next(v.opaque, mdp.succ_obs[e]),
                    };
                    let t = index.id(w, &mut p.states)?;
                    p.succ_target.push(t);
                    p.succ_prob.push(mdp.succ_prob[e]);
                }
                if mdp.noisy {
                    merge_targets(&mut p, first);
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
        // The CSR offsets are u32: whatever the limits, no table may pass u32::MAX.
        let max_entries = limits.max_entries().min(u32::MAX as usize);
        if p.succ_target.len() > max_entries || p.choice_action.len() > max_entries {
            let what = format!("{WHAT} (its transitions)");
            return Err(Exceeded::entries(what, p.succ_target.len() as u64, max_entries));
        }
        // Room for the next state's transitions, reserved fallibly.
        let room = p.succ_target.len().max(1024) / 8;
        if p.succ_target.capacity() - p.succ_target.len() < 64 {
            reserve(&mut p.succ_target, room, WHAT)?;
            reserve(&mut p.succ_prob, room, WHAT)?;
        }
        i += 1;
    }
    // The index is no longer needed, and the tables' spare room is given back before
    // the later stages allocate.
    drop(index);
    p.succ_target.shrink_to_fit();
    p.succ_prob.shrink_to_fit();
    p.states.shrink_to_fit();
    Ok(p)
}

/// Under noise, several symbols of one MDP move may lead to the same product state: the
/// successors of the choice being built (from `first` on) are merged by target, their
/// probabilities added up (semantics.md §3c), in increasing target order.
fn merge_targets(p: &mut ProductMdp, first: usize) {
    let mut pairs: Vec<(u32, f64)> =
        p.succ_target[first..].iter().copied().zip(p.succ_prob[first..].iter().copied()).collect();
    pairs.sort_by_key(|x| x.0);
    p.succ_target.truncate(first);
    p.succ_prob.truncate(first);
    for (t, q) in pairs {
        if p.succ_target.len() > first && p.succ_target.last() == Some(&t) {
            *p.succ_prob.last_mut().expect("a target was pushed") += q;
        } else {
            p.succ_target.push(t);
            p.succ_prob.push(q);
        }
    }
}

/// The build's index from product state to id: open addressing over the ids themselves
/// (4 bytes a slot; the states are looked up in the list being built), linear probing,
/// at most half full. A map from state to id would hold 16 bytes and a control byte per
/// slot, and both tables at once while it grows.
struct Index {
    slots: Vec<u32>,
}

const EMPTY: u32 = u32::MAX;

impl Index {
    fn new() -> Index {
        Index { slots: vec![EMPTY; 1024] }
    }

    fn slot(&self, v: ProductState) -> usize {
        let mut h = (v.mdp as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
            ^ (v.task as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
            ^ (v.opaque as u64).wrapping_mul(0x1656_67b1_9e37_79f9);
        h ^= h >> 29;
        h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 32;
        h as usize & (self.slots.len() - 1)
    }

    /// The id of `v`, listed in `states` (as the next id) if it is new.
    fn id(&mut self, v: ProductState, states: &mut Vec<ProductState>) -> Result<u32, Exceeded> {
        const WHAT: &str = "the product MDP's states";
        let mask = self.slots.len() - 1;
        let mut i = self.slot(v);
        loop {
            match self.slots[i] {
                EMPTY => break,
                id if states[id as usize] == v => return Ok(id),
                _ => i = (i + 1) & mask,
            }
        }
        let id = states.len();
        if id >= EMPTY as usize {
            return Err(Exceeded::states(WHAT, id as u64, EMPTY as usize - 1, false));
        }
        if states.len() == states.capacity() {
            reserve(states, states.len().max(1024), WHAT)?;
        }
        states.push(v);
        self.slots[i] = id as u32;
        if 2 * states.len() > self.slots.len() {
            self.grow(states)?;
        }
        Ok(id as u32)
    }

    /// Doubles the table and places every id again.
    fn grow(&mut self, states: &[ProductState]) -> Result<(), Exceeded> {
        let n = self.slots.len() * 2;
        let mut slots = Vec::new();
        reserve(&mut slots, n, "the product MDP's index")?;
        slots.resize(n, EMPTY);
        drop(std::mem::replace(&mut self.slots, slots));
        let mask = n - 1;
        for (id, &v) in states.iter().enumerate() {
            let mut i = self.slot(v);
            while self.slots[i] != EMPTY {
                i = (i + 1) & mask;
            }
            self.slots[i] = id as u32;
        }
        Ok(())
    }
}
