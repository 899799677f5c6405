//! Stage 6: the product MDP `M × A × A^opaque` of Def. 7, with the stop-time rewards of
//! semantics.md §5. Built from `(⊤, init, init)` over reachable states only.
//!
//! Each state's choices (the LP's variables) are stored in CSR form; a choice's
//! successors likewise. The stop choice has no successors: it leads to `⊥`, which holds
//! no decision and gets no variable, and it carries the two rewards.

pub mod bisim;
pub mod probs;

use crate::limit::{Exceeded, Limits, reserve};
use crate::ltlf::LtlfDfa;
use crate::model::Mdp;
use crate::opacity::OpaqueDfa;
pub use probs::Probs;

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
    /// Each transition's probability: `succ_prob.get(e)`.
    pub succ_prob: Probs,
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
            succ_prob: Probs::default(),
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
    // The id of every MDP transition's probability, found once: the product's
    // transitions copy them (all of them, unless there are too many distinct values).
    let start_ids: Option<Vec<u16>> = mdp.initial.iter().map(|&(_, pr)| p.succ_prob.id_of(pr)).collect();
    let move_ids: Option<Vec<u16>> = mdp.succ_prob.iter().map(|&pr| p.succ_prob.id_of(pr)).collect();
    // A state's moves reach the same successor from several actions (the robot's
    // actions share outcomes): each MDP transition is numbered by its distinct (target,
    // observation) among its state's transitions, and the ids found for the state being
    // built are remembered by that number, so the index is asked once per successor.
    let Slots { slot_of, start: slot_start, first: slot_first } = successor_slots(mdp);
    let most = (0..mdp.n_states()).map(|s| slot_start[s + 1] - slot_start[s]).max().unwrap_or(0) as usize;
    let mut found = vec![u32::MAX; most];
    let mut pending = vec![ProductState { mdp: 0, task: 0, opaque: 0 }; most];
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
            for (k, &(s0, pr)) in mdp.initial.iter().enumerate() {
                let w = ProductState { mdp: s0, task: tdfa.next(v.task, letters[s0 as usize]), opaque: qo };
                let t = index.id(w, &mut p.states)?;
                p.succ_target.push(t);
                match &start_ids {
                    Some(ids) => p.succ_prob.push_known(ids[k], pr),
                    None => p.succ_prob.push(pr),
                }
            }
            close_choice(&mut p, START, false, false);
        } else {
            // The state's distinct successors, each from its first transition. Their
            // index slots are far apart in a big table: asking for all of them first
            // lets the cache misses overlap, where the lookups below would wait for one
            // after the other.
            let firsts = &slot_first[slot_start[v.mdp as usize] as usize..slot_start[v.mdp as usize + 1] as usize];
            for (k, &e) in firsts.iter().enumerate() {
                let s2 = mdp.succ_target[e as usize];
                let w = ProductState {
                    mdp: s2,
                    task: tdfa.next(v.task, letters[s2 as usize]),
                    opaque: odfa.next(v.opaque, mdp.succ_obs[e as usize]),
                };
                index.prefetch(w);
                pending[k] = w;
                found[k] = u32::MAX;
            }
            for r in mdp.rows(v.mdp) {
                let first = p.succ_target.len();
                for e in mdp.succs(r) {
                    let slot = slot_of[e] as usize;
                    let t = match found[slot] {
                        u32::MAX => {
                            let t = index.id(pending[slot], &mut p.states)?;
                            found[slot] = t;
                            t
                        }
                        t => t,
                    };
                    p.succ_target.push(t);
                    match &move_ids {
                        Some(ids) => p.succ_prob.push_known(ids[e], mdp.succ_prob[e]),
                        None => p.succ_prob.push(mdp.succ_prob[e]),
                    }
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
        }
        if p.succ_prob.nearly_full(64) {
            p.succ_prob.reserve(room, WHAT)?;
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

/// Each MDP transition's number among the distinct `(target, observation)` pairs of its
/// state's transitions (numbered in sorted order) and, per state, the first transition
/// of each pair: state `s`'s are `first[start[s]..start[s + 1]]`, by number.
struct Slots {
    slot_of: Vec<u32>,
    start: Vec<u32>,
    first: Vec<u32>,
}

fn successor_slots(mdp: &Mdp) -> Slots {
    let mut slot_of = vec![0u32; mdp.succ_target.len()];
    let mut start = Vec::with_capacity(mdp.n_states() + 1);
    let mut first = Vec::new();
    start.push(0);
    let mut keys: Vec<(u32, u32, usize)> = Vec::new();
    for s in 0..mdp.n_states() as u32 {
        keys.clear();
        for r in mdp.rows(s) {
            keys.extend(mdp.succs(r).map(|e| (mdp.succ_target[e], mdp.succ_obs[e], e)));
        }
        keys.sort_unstable();
        for i in 0..keys.len() {
            if i == 0 || (keys[i].0, keys[i].1) != (keys[i - 1].0, keys[i - 1].1) {
                first.push(keys[i].2 as u32);
            }
            slot_of[keys[i].2] = first.len() as u32 - 1 - start[s as usize];
        }
        start.push(first.len() as u32);
    }
    Slots { slot_of, start, first }
}

/// Under noise, several symbols of one MDP move may lead to the same product state: the
/// successors of the choice being built (from `first` on) are merged by target, their
/// probabilities added up (semantics.md §3c), in increasing target order.
fn merge_targets(p: &mut ProductMdp, first: usize) {
    let mut pairs: Vec<(u32, f64)> =
        (first..p.succ_target.len()).map(|e| (p.succ_target[e], p.succ_prob.get(e))).collect();
    pairs.sort_by_key(|x| x.0);
    p.succ_target.truncate(first);
    p.succ_prob.truncate(first);
    let mut merged: Vec<(u32, f64)> = Vec::with_capacity(pairs.len());
    for (t, q) in pairs {
        match merged.last_mut() {
            Some(last) if last.0 == t => last.1 += q,
            _ => merged.push((t, q)),
        }
    }
    for (t, q) in merged {
        p.succ_target.push(t);
        p.succ_prob.push(q);
    }
}

/// The build's index from product state to id: open addressing with linear probing, at
/// most half full, each slot holding the state and its id (16 bytes), so that finding a
/// state reads one slot, not a slot and then the list of states. Nearly every lookup
/// finds a state already built (a state has tens of transitions and is new once).
struct Index {
    slots: Vec<[u32; 4]>,
}

const EMPTY: u32 = u32::MAX;

impl Index {
    fn new() -> Index {
        Index { slots: vec![[0, 0, 0, EMPTY]; 1024] }
    }

    fn slot(v: ProductState, mask: usize) -> usize {
        let mut h = (v.mdp as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
            ^ (v.task as u64).wrapping_mul(0xc2b2_ae3d_27d4_eb4f)
            ^ (v.opaque as u64).wrapping_mul(0x1656_67b1_9e37_79f9);
        h ^= h >> 29;
        h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
        h ^= h >> 32;
        h as usize & mask
    }

    /// Asks the processor to bring `v`'s first slot into the cache (a hint; nothing
    /// else happens).
    fn prefetch(&self, v: ProductState) {
        let i = Self::slot(v, self.slots.len() - 1);
        crate::hash::prefetch(&self.slots[i]);
    }

    /// The id of `v`, listed in `states` (as the next id) if it is new.
    fn id(&mut self, v: ProductState, states: &mut Vec<ProductState>) -> Result<u32, Exceeded> {
        const WHAT: &str = "the product MDP's states";
        let mask = self.slots.len() - 1;
        let mut i = Self::slot(v, mask);
        loop {
            let [mdp, task, opaque, id] = self.slots[i];
            if id == EMPTY {
                break;
            }
            if mdp == v.mdp && task == v.task && opaque == v.opaque {
                return Ok(id);
            }
            i = (i + 1) & mask;
        }
        let id = states.len();
        if id >= EMPTY as usize {
            return Err(Exceeded::states(WHAT, id as u64, EMPTY as usize - 1, false));
        }
        if states.len() == states.capacity() {
            reserve(states, states.len().max(1024), WHAT)?;
        }
        states.push(v);
        self.slots[i] = [v.mdp, v.task, v.opaque, id as u32];
        if 2 * states.len() > self.slots.len() {
            self.grow()?;
        }
        Ok(id as u32)
    }

    /// Doubles the table and places every state again.
    fn grow(&mut self) -> Result<(), Exceeded> {
        let n = self.slots.len() * 2;
        let mut slots = Vec::new();
        reserve(&mut slots, n, "the product MDP's index")?;
        slots.resize(n, [0, 0, 0, EMPTY]);
        let old = std::mem::replace(&mut self.slots, slots);
        let mask = n - 1;
        for s in old.into_iter().filter(|s| s[3] != EMPTY) {
            let mut i = Self::slot(ProductState { mdp: s[0], task: s[1], opaque: s[2] }, mask);
            while self.slots[i][3] != EMPTY {
                i = (i + 1) & mask;
            }
            self.slots[i] = s;
        }
        Ok(())
    }
}
