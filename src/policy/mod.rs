//! Stage 8: the policy `π(a | v) = m(v, a) / Σ_b m(v, b)` (semantics.md §5), listed on
//! the product states it reaches, and its exact evaluation on the induced Markov chain,
//! independent of the LP.

pub mod evaluate;
pub mod format;

use crate::lp::Occupancy;
use crate::product::ProductMdp;

/// Action probabilities below this fraction of a state's occupancy are the solver's
/// interior-point residue, not decisions: they are dropped and the rest renormalized.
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
pub fn extract(p: &ProductMdp, occ: &Occupancy) -> Result<Policy, String> {
    let n = p.n_states();
    let mut dist: Vec<Option<(f64, Vec<(u32, f64)>)>> = vec![None; n];
    for v in 0..n as u32 {
        let total: f64 = p.choices(v).map(|c| occ.m[c]).sum();
        if total <= 0.0 {
            continue;
        }
        let mut acts: Vec<(u32, f64)> =
            p.choices(v).filter(|&c| occ.m[c] / total >= NEGLIGIBLE).map(|c| (c as u32, occ.m[c] / total)).collect();
        let s: f64 = acts.iter().map(|a| a.1).sum();
        acts.iter_mut().for_each(|a| a.1 /= s);
        dist[v as usize] = Some((total, acts));
    }
    // The states the cleaned policy reaches from v0.
    let mut seen = vec![false; n];
    let mut stack = vec![ProductMdp::INITIAL];
    seen[ProductMdp::INITIAL as usize] = true;
    let mut rows = Vec::new();
    while let Some(v) = stack.pop() {
        let Some((occupancy, acts)) = &dist[v as usize] else {
            return Err(format!("the policy reaches product state {v}, where the occupancy is zero"));
        };
        for &(c, _) in acts {
            for e in p.succs(c as usize) {
                let t = p.succ_target[e];
                if p.succ_prob[e] > 0.0 && !seen[t as usize] {
                    seen[t as usize] = true;
                    stack.push(t);
                }
            }
        }
        rows.push(PolicyRow { state: v, occupancy: *occupancy, actions: acts.clone() });
    }
    rows.sort_by_key(|r| {
        (
            p.states[r.state as usize].mdp.wrapping_add(1),
            p.states[r.state as usize].task,
            p.states[r.state as usize].opaque,
        )
    });
    Ok(Policy { rows })
}
