//! Howard's policy iteration on a [`Transient`] MDP, for the scalar reward `w · r`
//! (`r = [opacity, task]` per choice): evaluate the current deterministic policy exactly
//! (a sparse solve of its chain, [`crate::sparse::chain`]), switch every node to a
//! choice that gains more than a tolerance, repeat until none does. On an MDP whose every
//! policy stops surely this ends at an optimal policy, optimal from every node.

use super::quotient::Transient;
use crate::sparse::chain::{self, Chain, Earlier, Factors};

/// A switch must gain more than this (times the size of the weights) to be taken, so
/// rounding noise in the values can never make the iteration cycle. The loss this can
/// leave is at most the tolerance times the expected length of a play. The stopping
/// rule is the certificate of a plain optimization: no choice gains more than this.
pub const GAIN: f64 = 1e-11;

/// More rounds than this means something is wrong (policy iteration takes a few dozen).
const MAX_ROUNDS: usize = 1_000;

/// The chain of the deterministic policy `policy[u]` (a choice of node `u`).
fn chain_of(t: &Transient, policy: &[u32]) -> Chain {
    let mut c = Chain::new();
    for &ch in policy {
        let r = t.succs(ch as usize);
        c.push_row(r.map(|e| (t.succ_node[e], t.succ_prob[e])));
    }
    c
}

/// The values `[opacity, task]` of a deterministic policy at every node.
pub fn evaluate(t: &Transient, policy: &[u32]) -> Result<Vec<[f64; 2]>, String> {
    evaluate_after(t, policy, None, None)
}

fn evaluate_after(
    t: &Transient,
    policy: &[u32],
    earlier: Option<Earlier<'_, 2>>,
    factors: Option<&mut Factors>,
) -> Result<Vec<[f64; 2]>, String> {
    let r: Vec<[f64; 2]> = policy.iter().map(|&c| t.reward[c as usize]).collect();
    // A node's row is its choice's: the choice names it for the factorization cache.
    chain::values_after(&chain_of(t, policy), &r, earlier, factors.map(|f| (f, policy)))
}

/// Expected visits of every node under a deterministic policy, from the initial node.
pub fn visits(t: &Transient, policy: &[u32]) -> Result<Vec<f64>, String> {
    let mut b = vec![0.0; t.n_nodes()];
    b[t.initial as usize] = 1.0;
    visits_from(t, policy, &b)
}

/// Expected visits of every node under a deterministic policy, from the start
/// distribution (or inflow) `b`.
pub fn visits_from(t: &Transient, policy: &[u32], b: &[f64]) -> Result<Vec<f64>, String> {
    chain::visits(&chain_of(t, policy), b)
}

/// `w · r(c) + Σ_e P(e) · w · h(target e)`: the value of taking `c`, then following `h`.
pub fn q_value(t: &Transient, w: [f64; 2], h: &[[f64; 2]], c: usize) -> f64 {
    let r = t.reward[c];
    let mut q = w[0] * r[0] + w[1] * r[1];
    for e in t.succs(c) {
        let v = h[t.succ_node[e] as usize];
        q += t.succ_prob[e] * (w[0] * v[0] + w[1] * v[1]);
    }
    q
}

/// Improves `policy` in place until it is optimal for `w · r`; returns its values and
/// the number of evaluations.
pub fn optimize(t: &Transient, w: [f64; 2], policy: &mut [u32]) -> Result<(Vec<[f64; 2]>, usize), String> {
    optimize_among(t, w, policy, None, None)
}

/// [`optimize`] over the choices `allowed` marks (all when `None`); `policy` must start
/// on allowed choices. `factors` keeps factorizations across rounds and calls.
pub fn optimize_among(
    t: &Transient,
    w: [f64; 2],
    policy: &mut [u32],
    allowed: Option<&[bool]>,
    mut factors: Option<&mut Factors>,
) -> Result<(Vec<[f64; 2]>, usize), String> {
    let tol = GAIN * (w[0].abs() + w[1].abs()).max(1.0);
    // After the first round only the part of the chain that the switches reach is solved
    // again.
    let mut h = evaluate_after(t, policy, None, factors.as_deref_mut())?;
    let mut switched = vec![false; t.n_nodes()];
    for round in 1..=MAX_ROUNDS {
        if round > 1 {
            let earlier = Some(Earlier { values: &h, changed: &switched });
            h = evaluate_after(t, policy, earlier, factors.as_deref_mut())?;
        }
        switched.fill(false);
        let mut changed = false;
        for (u, pol) in policy.iter_mut().enumerate() {
            let cur = *pol as usize;
            let mut best = (cur, q_value(t, w, &h, cur) + tol);
            for c in t.choices(u) {
                if c != cur && allowed.is_none_or(|a| a[c]) {
                    let q = q_value(t, w, &h, c);
                    if q > best.1 {
                        best = (c, q);
                    }
                }
            }
            if best.0 != cur {
                *pol = best.0 as u32;
                switched[u] = true;
                changed = true;
            }
        }
        if !changed {
            return Ok((h, round));
        }
    }
    Err(format!("policy iteration did not settle within {MAX_ROUNDS} rounds"))
}
