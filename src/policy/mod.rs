//! Stage 8: the policy `π(a | v) = m(v, a) / Σ_b m(v, b)` (semantics.md §5), listed on
//! the product states it reaches, and its exact evaluation on the induced Markov chain,
//! independent of the LP.

pub mod evaluate;
pub mod visits;

use crate::lp::Occupancy;
use crate::product::ProductMdp;

/// Action probabilities below this fraction of a state's occupancy are solver residue
/// (rounding, or clarabel's interior point), not decisions: they are dropped and the
/// rest renormalized.
/// The evaluation of the cleaned policy must still match the LP within 1e-6.
pub const NEGLIGIBLE: f64 = 1e-7;

#[derive(Clone, Debug, PartialEq)]
pub struct PolicyRow {
    pub state: u32,
    /// `Σ_a m(v, a)`: the expected number of visits to `v`.
    pub occupancy: f64,
    /// `(choice id, probability)`, in choice order.
    pub actions: Vec<(u32, f64)>,
}

/// A memoryless randomized policy on the product MDP, for the states it reaches.
#[derive(Clone, Debug, PartialEq)]
pub struct Policy {
    pub rows: Vec<PolicyRow>,
}

impl Policy {
    /// The distribution at each product state (empty where the policy is not defined).
    pub fn distributions(&self, n_states: usize) -> Vec<Vec<(u32, f64)>> {
        let mut d = vec![Vec::new(); n_states];
        for r in &self.rows {
            d[r.state as usize] = r.actions.clone();
        }
        d
    }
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
    'retry: loop {
        let mut seen = vec![false; n];
        let mut stack = vec![ProductMdp::INITIAL];
        seen[ProductMdp::INITIAL as usize] = true;
        let mut rows = Vec::new();
        while let Some(v) = stack.pop() {
            let live: Vec<usize> = match vanishing[v as usize] {
                true => stop_of(v).into_iter().collect(),
                false => p.choices(v).filter(|&c| !banned[c]).collect(),
            };
            if live.is_empty() {
                return Err(format!("the policy reaches product state {v}, where the occupancy is zero"));
            }
            for &c in &live {
                for e in p.succs(c) {
                    let t = p.succ_target[e] as usize;
                    if p.succ_prob[e] > 0.0 && !vanishing[t] && !p.choices(t as u32).any(|d| !banned[d]) {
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
                    if p.succ_prob[e] > 0.0 && !seen[t as usize] {
                        seen[t as usize] = true;
                        stack.push(t);
                    }
                }
            }
            let s: f64 = live.iter().map(|&c| occ.m[c]).sum();
            let actions = match vanishing[v as usize] {
                true => vec![(live[0] as u32, 1.0)],
                false => live.iter().map(|&c| (c as u32, occ.m[c] / s)).collect(),
            };
            rows.push(PolicyRow { state: v, occupancy: total[v as usize], actions });
        }
        rows.sort_by_key(|r| {
            let st = p.states[r.state as usize];
            (st.mdp.wrapping_add(1), st.task, st.opaque)
        });
        return Ok(Policy { rows });
    }
}

/// Lifts a policy of the bisimulation quotient to the product: every member of a class
/// plays its class's distribution (choices correspond by position, since bisimilar
/// states offer the same actions in the same order). Lists the product states the
/// lifted policy reaches, with their expected visits.
pub fn lift(p: &ProductMdp, q: &crate::product::bisim::Quotient, qpol: &Policy) -> Result<Policy, String> {
    let n = p.n_states();
    let mut class_dist: Vec<Option<&[(u32, f64)]>> = vec![None; q.mdp.n_states()];
    for r in &qpol.rows {
        class_dist[r.state as usize] = Some(&r.actions);
    }
    let mut dist: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    let mut seen = vec![false; n];
    let mut stack = vec![ProductMdp::INITIAL];
    seen[ProductMdp::INITIAL as usize] = true;
    while let Some(v) = stack.pop() {
        let b = q.class_of[v as usize];
        let Some(acts) = class_dist[b as usize] else {
            return Err(format!("the lifted policy reaches product state {v}, whose class has no policy"));
        };
        let first_q = q.mdp.choice_start[b as usize];
        let first_p = p.choice_start[v as usize];
        dist[v as usize] = acts.iter().map(|&(c, pr)| (first_p + (c - first_q), pr)).collect();
        for &(c, _) in &dist[v as usize] {
            for e in p.succs(c as usize) {
                let t = p.succ_target[e];
                if p.succ_prob[e] > 0.0 && !seen[t as usize] {
                    seen[t as usize] = true;
                    stack.push(t);
                }
            }
        }
    }
    let x = visits::visits(p, &dist)?;
    let mut rows: Vec<PolicyRow> = (0..n as u32)
        .filter(|&v| seen[v as usize])
        .map(|v| PolicyRow { state: v, occupancy: x[v as usize], actions: std::mem::take(&mut dist[v as usize]) })
        .collect();
    rows.sort_by_key(|r| {
        let st = p.states[r.state as usize];
        (st.mdp.wrapping_add(1), st.task, st.opaque)
    });
    Ok(Policy { rows })
}
