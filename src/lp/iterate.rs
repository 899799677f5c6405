//! Howard's policy iteration on a [`Transient`] MDP, for the scalar reward `w · r`
//! (`r = [opacity, task]` per choice), one strongly connected component of the MDP's
//! graph at a time, sinks first. A node that is a component of its own (most of a
//! product, whose task and opaque DFAs move one way between components) is decided by
//! one exact Bellman step on the final values of its successors. A larger component is
//! solved by policy iteration on its own, the values outside it fixed: evaluate the
//! current deterministic policy exactly (a sparse solve of its chain,
//! [`crate::sparse::chain`]), switch every node to a choice that gains more than a
//! tolerance, repeat until none does. On an MDP whose every policy stops surely this
//! ends at an optimal policy, optimal from every node, and the number of rounds depends
//! on the components, not on the length of the chains between them (a task `X X … X a`
//! once needed a round per `X`).

use super::quotient::Transient;
use crate::hash::FxMap;
use crate::sparse::chain::{self, Chain, Components, Earlier, Factors};

/// A switch must gain more than this, relative to the size of the weights and of the
/// values, to be taken, so rounding noise in the values can never make the iteration
/// cycle (values of 10² carry noise far above an absolute 1e-11). The loss this can
/// leave is at most the tolerance times the expected length of a play. The stopping
/// rule is the certificate of a plain optimization: no choice gains more than this.
pub const GAIN: f64 = 1e-11;

/// More rounds than this on one component means something is wrong (policy iteration
/// takes a few dozen); the limit grows with the component.
const MAX_ROUNDS: usize = 1_000;

/// A row sum at least this close to 1 at a node of its own means its runs never leave.
const CLOSED: f64 = 1e-12;

/// What policy iteration keeps between calls on the same MDP: the components of its
/// graph and, per large component, the factorizations of its policies' chains.
#[derive(Default)]
pub struct Cache {
    comps: Option<Components>,
    factors: FxMap<u32, Factors>,
}

/// The chain of the deterministic policy `policy[u]` (a choice of node `u`).
fn chain_of(t: &Transient, policy: &[u32]) -> Chain {
    let mut c = Chain::new();
    for &ch in policy {
        let r = t.succs(ch as usize);
        c.push_row(r.map(|e| (t.succ_node[e], t.succ_prob[e])));
    }
    c
}

/// The components of the graph of the choices `allowed` marks, sinks first.
fn components(t: &Transient, allowed: Option<&[bool]>) -> Components {
    let mut g = Chain::new();
    for u in 0..t.n_nodes() {
        g.push_row(
            t.choices(u)
                .filter(|&c| allowed.is_none_or(|a| a[c]))
                .flat_map(|c| t.succs(c))
                .map(|e| (t.succ_node[e], 1.0)),
        );
    }
    chain::components(&g)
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
    chain::visits(&chain_of(t, policy), &b)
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

fn dot(w: [f64; 2], v: [f64; 2]) -> f64 {
    w[0] * v[0] + w[1] * v[1]
}

/// The gain a switch at a node of value `value` must beat.
fn tolerance(w: [f64; 2], value: f64) -> f64 {
    GAIN * (w[0].abs() + w[1].abs()).max(1.0) * (1.0 + value.abs())
}

/// Improves `policy` in place until it is optimal for `w · r`; returns its values and
/// the number of evaluations.
pub fn optimize(t: &Transient, w: [f64; 2], policy: &mut [u32]) -> Result<(Vec<[f64; 2]>, usize), String> {
    optimize_among(t, w, policy, None, None)
}

/// [`optimize`] over the choices `allowed` marks (all when `None`); `policy` must start
/// on allowed choices. `cache` keeps the components and factorizations across calls
/// (only for the unrestricted MDP). Returns the values and the most rounds any one
/// component took.
pub fn optimize_among(
    t: &Transient,
    w: [f64; 2],
    policy: &mut [u32],
    allowed: Option<&[bool]>,
    cache: Option<&mut Cache>,
) -> Result<(Vec<[f64; 2]>, usize), String> {
    let n = t.n_nodes();
    let ok = |c: usize| allowed.is_none_or(|a| a[c]);
    let owned;
    let (comps, mut factors) = match cache {
        Some(Cache { comps, factors }) if allowed.is_none() => {
            (&*comps.get_or_insert_with(|| self::components(t, None)), Some(factors))
        }
        _ => {
            owned = self::components(t, allowed);
            (&owned, None)
        }
    };
    let mut h = vec![[0.0f64; 2]; n];
    let mut local = vec![u32::MAX; n];
    let mut rounds = 1;
    for k in 0..comps.count() {
        let mem = comps.of(k);
        if let [u] = *mem {
            // One exact Bellman step: each choice's value, its self-loop solved for.
            let u = u as usize;
            let value_of = |c: usize| {
                let (mut acc, mut stay) = (t.reward[c], 0.0);
                for e in t.succs(c) {
                    let s = t.succ_node[e] as usize;
                    if s == u {
                        stay += t.succ_prob[e];
                    } else {
                        (0..2).for_each(|j| acc[j] += t.succ_prob[e] * h[s][j]);
                    }
                }
                (stay < 1.0 - CLOSED).then(|| acc.map(|a| a / (1.0 - stay)))
            };
            let cur = policy[u] as usize;
            let mut best = value_of(cur).map(|v| (cur, dot(w, v) + tolerance(w, dot(w, v)), v));
            for c in t.choices(u).filter(|&c| c != cur && ok(c)) {
                if let Some(v) = value_of(c)
                    && best.is_none_or(|b| dot(w, v) > b.1)
                {
                    best = Some((c, dot(w, v), v));
                }
            }
            let Some((c, _, v)) = best else {
                return Err(never_stops());
            };
            policy[u] = c as u32;
            h[u] = v;
            continue;
        }
        // A larger component: policy iteration on it alone, the values outside folded
        // into its rewards. Members in increasing order, so its choices keep their
        // local numbers from one call to the next (they name cached factorizations).
        let mut mem = mem.to_vec();
        mem.sort_unstable();
        for (a, &u) in mem.iter().enumerate() {
            local[u as usize] = a as u32;
        }
        let mut sub = Transient::empty(0);
        let mut sub_allowed = Vec::new();
        let mut sub_policy = Vec::with_capacity(mem.len());
        let mut succ: Vec<(u32, f64)> = Vec::new();
        for &u in &mem {
            for c in t.choices(u as usize) {
                if c == policy[u as usize] as usize {
                    sub_policy.push(sub.n_choices() as u32);
                }
                let mut r = t.reward[c];
                succ.clear();
                for e in t.succs(c) {
                    let s = t.succ_node[e] as usize;
                    match local[s] {
                        u32::MAX => (0..2).for_each(|j| r[j] += t.succ_prob[e] * h[s][j]),
                        a => succ.push((a, t.succ_prob[e])),
                    }
                }
                sub.push_choice(&succ, r);
                sub_allowed.push(ok(c));
            }
            sub.end_node();
        }
        for &u in &mem {
            local[u as usize] = u32::MAX;
        }
        let f = factors.as_deref_mut().map(|f| f.entry(k as u32).or_default());
        let sub_ok = allowed.map(|_| &sub_allowed[..]);
        let (sh, r) = settle(&sub, w, &mut sub_policy, sub_ok, f)?;
        rounds = rounds.max(r);
        for (a, &u) in mem.iter().enumerate() {
            let u = u as usize;
            policy[u] = t.choice_start[u] + (sub_policy[a] - sub.choice_start[a]);
            h[u] = sh[a];
        }
    }
    Ok((h, rounds))
}

fn never_stops() -> String {
    "the policy does not stop with probability 1 (a node loops on itself forever)".into()
}

/// Policy iteration on one strongly connected MDP.
fn settle(
    t: &Transient,
    w: [f64; 2],
    policy: &mut [u32],
    allowed: Option<&[bool]>,
    mut factors: Option<&mut Factors>,
) -> Result<(Vec<[f64; 2]>, usize), String> {
    // After the first round only the part of the chain that the switches reach is solved
    // again.
    let mut h = evaluate_after(t, policy, None, factors.as_deref_mut())?;
    let mut switched = vec![false; t.n_nodes()];
    let max_rounds = MAX_ROUNDS.max(t.n_nodes());
    for round in 1..=max_rounds {
        if round > 1 {
            let earlier = Some(Earlier { values: &h, changed: &switched });
            h = evaluate_after(t, policy, earlier, factors.as_deref_mut())?;
        }
        switched.fill(false);
        let mut changed = false;
        for (u, pol) in policy.iter_mut().enumerate() {
            let cur = *pol as usize;
            let q = q_value(t, w, &h, cur);
            let mut best = (cur, q + tolerance(w, q));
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
    Err(format!("policy iteration did not settle within {max_rounds} rounds on a component of {} nodes", t.n_nodes()))
}
