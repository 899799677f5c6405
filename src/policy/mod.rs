//! Stage 8: the policy `π(a | v) = m(v, a) / Σ_b m(v, b)` (semantics.md §5), listed on
//! the product states it reaches, and its exact evaluation on the induced Markov chain,
//! independent of the LP; what the policy's memory means to the observer
//! ([`knowledge`]), and policy files read back onto a product ([`load`]).

pub mod evaluate;
pub mod knowledge;
pub mod load;
pub mod visits;

use crate::lp::Occupancy;
use crate::product::ProductMdp;

/// Action probabilities below this fraction of a state's occupancy are solver residue
/// (rounding, or clarabel's interior point), not decisions: they are dropped and the
/// rest renormalized.
/// The evaluation of the cleaned policy must still match the LP within 1e-6.
pub const NEGLIGIBLE: f64 = 1e-7;

/// One listed state of a [`Policy`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PolicyRow<'a> {
    pub state: u32,
    /// `Σ_a m(v, a)`: the expected number of visits to `v`.
    pub occupancy: f64,
    /// `(choice id, probability)`, in choice order.
    pub actions: &'a [(u32, f64)],
}

/// A memoryless randomized policy on the product MDP, for the states it reaches, listed
/// in CSR form (a lifted policy lists millions of states: one table, no Vec per state).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Policy {
    state: Vec<u32>,
    occupancy: Vec<f64>,
    /// Row `i`'s actions are `actions[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    actions: Vec<(u32, f64)>,
}

impl Policy {
    pub fn new() -> Policy {
        Policy { start: vec![0], ..Policy::default() }
    }
    /// The number of listed states.
    pub fn len(&self) -> usize {
        self.state.len()
    }
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }
    pub fn row(&self, i: usize) -> PolicyRow<'_> {
        let actions = &self.actions[self.start[i] as usize..self.start[i + 1] as usize];
        PolicyRow { state: self.state[i], occupancy: self.occupancy[i], actions }
    }
    /// The listed states in order, with their occupancy and distribution.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = PolicyRow<'_>> + '_ {
        (0..self.len()).map(|i| self.row(i))
    }
    /// Lists the next state.
    pub fn push(&mut self, state: u32, occupancy: f64, actions: impl IntoIterator<Item = (u32, f64)>) {
        self.state.push(state);
        self.occupancy.push(occupancy);
        self.actions.extend(actions);
        self.start.push(self.actions.len() as u32);
    }
    /// A hash of the policy's content: equal policies hash alike, for finding the
    /// thresholds that share one (see [`crate::hash::FirstEqual`]).
    pub fn content_hash(&self) -> u64 {
        use std::hash::Hasher;
        let mut h = crate::hash::FxHasher::default();
        h.write_usize(self.state.len());
        for &v in &self.state {
            h.write_u32(v);
        }
        h.write_u64(crate::hash::hash_f64s(&self.occupancy));
        for &(c, p) in &self.actions {
            h.write_u32(c);
            h.write_u64(if p == 0.0 { 0 } else { p.to_bits() });
        }
        h.finish()
    }
    /// The distribution at each product state (empty where the policy is not defined).
    pub fn distributions(&self, n_states: usize) -> Vec<Vec<(u32, f64)>> {
        let mut d = vec![Vec::new(); n_states];
        for r in self.rows() {
            d[r.state as usize] = r.actions.to_vec();
        }
        d
    }
    /// The policy looked up by product state, for [`evaluate::evaluate`].
    pub fn indexed(&self, n_states: usize) -> Indexed<'_> {
        let mut row_of = vec![u32::MAX; n_states];
        for (i, &v) in self.state.iter().enumerate() {
            row_of[v as usize] = i as u32;
        }
        Indexed { policy: self, row_of }
    }
}

/// A [`Policy`] with the row of each product state.
pub struct Indexed<'a> {
    policy: &'a Policy,
    row_of: Vec<u32>,
}

impl evaluate::Distribution for Indexed<'_> {
    fn at(&self, v: u32) -> &[(u32, f64)] {
        match self.row_of.get(v as usize) {
            Some(&i) if i != u32::MAX => self.policy.row(i as usize).actions,
            _ => &[],
        }
    }
}

/// The states of `p` sorted as a policy lists them: by MDP state (`⊤` first), task
/// state, opaque state. The keys are laid out beside the states once, not looked up
/// per comparison (a lifted policy lists millions); no two states share one (product
/// states, and a quotient's representatives, are distinct triples), so the order is
/// the one sort of the keys.
fn listing_order(p: &ProductMdp, states: &mut [u32]) -> Result<(), String> {
    let mut keyed: Vec<((u32, u32, u32), u32)> = Vec::new();
    crate::limit::reserve(&mut keyed, states.len(), "the policy's listing").map_err(|e| e.message())?;
    keyed.extend(states.iter().map(|&v| {
        let st = p.states[v as usize];
        ((st.mdp.wrapping_add(1), st.task, st.opaque), v)
    }));
    keyed.sort_unstable();
    for (s, k) in states.iter_mut().zip(keyed) {
        *s = k.1;
    }
    Ok(())
}

/// Extracts the policy of an occupancy measure, keeping the states it reaches.
///
/// Solver residue can leave a choice with a little mass that leads to a state
/// whose own occupancy is zero: such a choice is dropped too (and its state's
/// distribution renormalized), so the policy is defined wherever it goes. But where
/// that choice is all its state does, the state it leads to is reached, with a
/// probability too small for a double (a task `X X … X a` goes 480 moves deep, 0.2^480
/// is 0): there the policy stops, which changes no value by a representable amount.
/// The value of the result is checked by evaluation afterwards, so nothing here can
/// hide an error.
pub fn extract(p: &ProductMdp, occ: &Occupancy) -> Result<Policy, String> {
    let n = p.n_states();
    let total: Vec<f64> = (0..n as u32).map(|v| p.choices(v).map(|c| occ.m[c]).sum()).collect();
    let mut banned = vec![false; p.n_choices()];
    for (v, &t) in total.iter().enumerate() {
        for c in p.choices(v as u32) {
            banned[c] = !(t > 0.0) || occ.m[c] / t < NEGLIGIBLE;
        }
    }
    // States reached with a vanishing probability, where the policy stops.
    let mut vanishing = vec![false; n];
    let stop_of = |v: u32| p.choices(v).find(|&c| p.choice_action[c] == crate::product::STOP);
    // The choices the policy plays at `v` (a vanishing state's is stop).
    let live_at = |v: u32, banned: &[bool], vanishing: &[bool], live: &mut Vec<usize>| {
        live.clear();
        match vanishing[v as usize] {
            true => live.extend(stop_of(v)),
            false => live.extend(p.choices(v).filter(|&c| !banned[c])),
        }
    };
    let mut live: Vec<usize> = Vec::new();
    let seen = 'retry: loop {
        let mut seen = vec![false; n];
        let mut stack = vec![ProductMdp::INITIAL];
        seen[ProductMdp::INITIAL as usize] = true;
        while let Some(v) = stack.pop() {
            live_at(v, &banned, &vanishing, &mut live);
            if live.is_empty() {
                return Err(format!("the policy reaches product state {v}, where the occupancy is zero"));
            }
            for &c in &live {
                for e in p.succs(c) {
                    let t = p.succ_target[e] as usize;
                    if p.succ_prob.get(e) > 0.0 && !vanishing[t] && !p.choices(t as u32).any(|d| !banned[d]) {
                        if live.len() == 1 && stop_of(t as u32).is_some() {
                            vanishing[t] = true;
                            continue;
                        }
                        // `c` leads where the policy is undefined: drop it, start again.
                        banned[c] = true;
                        continue 'retry;
                    }
                }
            }
            for &c in &live {
                for e in p.succs(c) {
                    let t = p.succ_target[e];
                    if p.succ_prob.get(e) > 0.0 && !seen[t as usize] {
                        seen[t as usize] = true;
                        stack.push(t);
                    }
                }
            }
        }
        break seen;
    };
    // A state is marked vanishing before it is first pushed, so its choices are the
    // same now as when it was reached.
    let mut states: Vec<u32> = (0..n as u32).filter(|&v| seen[v as usize]).collect();
    drop(seen);
    listing_order(p, &mut states)?;
    let mut policy = Policy::new();
    for v in states {
        live_at(v, &banned, &vanishing, &mut live);
        let s: f64 = live.iter().map(|&c| occ.m[c]).sum();
        match vanishing[v as usize] {
            true => policy.push(v, total[v as usize], [(live[0] as u32, 1.0)]),
            false => policy.push(v, total[v as usize], live.iter().map(|&c| (c as u32, occ.m[c] / s))),
        }
    }
    Ok(policy)
}

/// Lifts a policy of the bisimulation quotient to the product: every member of a class
/// plays its class's distribution (choices correspond by position, since bisimilar
/// states offer the same actions in the same order). Lists the product states the
/// lifted policy reaches, with their expected visits, and evaluates it: the visits and
/// the values are solved on the one Markov chain the lifted policy induces on the
/// product (the evaluation reads the product and the lifted policy only, not the LP).
pub fn lift(
    p: &ProductMdp,
    q: &crate::product::bisim::Quotient,
    qpol: &Policy,
) -> Result<(Policy, evaluate::Evaluation), String> {
    let n = p.n_states();
    let mut class_row: Vec<u32> = vec![u32::MAX; q.mdp.n_states()];
    for (i, &b) in qpol.state.iter().enumerate() {
        class_row[b as usize] = i as u32;
    }
    let class_dist = |v: u32| -> Result<(PolicyRow<'_>, u32, u32), String> {
        let b = q.class_of[v as usize];
        match class_row[b as usize] {
            u32::MAX => Err(format!("the lifted policy reaches product state {v}, whose class has no policy")),
            i => Ok((qpol.row(i as usize), q.mdp.choice_start[b as usize], p.choice_start[v as usize])),
        }
    };
    let t = std::time::Instant::now();
    let mut seen = vec![false; n];
    let mut stack = vec![ProductMdp::INITIAL];
    seen[ProductMdp::INITIAL as usize] = true;
    while let Some(v) = stack.pop() {
        let (row, first_q, first_p) = class_dist(v)?;
        for &(c, _) in row.actions {
            for e in p.succs((first_p + (c - first_q)) as usize) {
                let t = p.succ_target[e];
                if p.succ_prob.get(e) > 0.0 && !seen[t as usize] {
                    seen[t as usize] = true;
                    stack.push(t);
                }
            }
        }
    }
    let mut states: Vec<u32> = (0..n as u32).filter(|&v| seen[v as usize]).collect();
    drop((seen, stack));
    crate::lp::trace_time("lift: the product states the lifted policy reaches", t);
    let t = std::time::Instant::now();
    listing_order(p, &mut states)?;
    let mut policy = Policy::new();
    for v in states {
        let (row, first_q, first_p) = class_dist(v)?;
        policy.push(v, 0.0, row.actions.iter().map(|&(c, pr)| (first_p + (c - first_q), pr)));
    }
    crate::lp::trace_time("lift: its table", t);
    let (ev, x) = evaluate::evaluate_with_visits(p, &policy.indexed(n))?;
    for (o, &v) in policy.occupancy.iter_mut().zip(&policy.state) {
        *o = x[v as usize];
    }
    Ok((policy, ev))
}
