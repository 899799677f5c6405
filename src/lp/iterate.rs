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

use super::LpError;
use super::quotient::Transient;
use crate::control::{self, Cancel};
use crate::hash::FxMap;
use crate::sparse::chain::{self, Chain, Components, Earlier, Factors, Warm};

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
/// graph and, per large component, the factorizations of its policies' chains (the
/// same matrix factors the same way whenever it is met, so a call's answer does not
/// depend on the calls before it; warm starts from another call's values would make it
/// so, as the switches decided depend on the errors of the values).
#[derive(Default)]
pub struct Cache {
    comps: Option<Components>,
    factors: FxMap<u32, Factors>,
    first: FxMap<u32, Option<FirstRound>>,
    /// How many first rounds were taken from `first`.
    reused: usize,
    parts: Component,
}

/// The first round's evaluation of a large component in the last call, for the next.
/// Calls at other multipliers often start a component on the same policy with the same
/// values outside it (values do not depend on the weights), so the same evaluation
/// would be solved again. A warm evaluation from nothing is a function of the policy
/// and of its rewards with the values outside folded in (the component's moves inside
/// are fixed), so when both are the same, bit for bit, its answer is reused as it is:
/// a call's answer still does not depend on the calls before it.
struct FirstRound {
    policy: Vec<u32>,
    reward: Vec<[u64; 2]>,
    values: Vec<[f64; 2]>,
    warm: Warm<2>,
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
    evaluate_after(t, policy, None, None, None)
}

fn evaluate_after(
    t: &Transient,
    policy: &[u32],
    earlier: Option<Earlier<'_, 2>>,
    factors: Option<&mut Factors>,
    warm: Option<&mut Warm<2>>,
) -> Result<Vec<[f64; 2]>, String> {
    let r: Vec<[f64; 2]> = policy.iter().map(|&c| t.reward[c as usize]).collect();
    // A node's row is its choice's: the choice names it for the factorization cache.
    chain::values_after(&chain_of(t, policy), &r, earlier, factors.map(|f| (f, policy)), warm)
}

/// The nodes a deterministic policy reaches from the initial node (the initial node
/// first, then in order of discovery), and its chain on them in those local numbers.
/// A component of the policy's chain is reached whole or not at all, so what is solved
/// on these nodes is what the whole chain gives there; the rest, often most of the MDP,
/// is never looked at.
fn reached_chain(t: &Transient, policy: &[u32]) -> (Vec<u32>, Chain) {
    let mut local = vec![u32::MAX; t.n_nodes()];
    let mut order = vec![t.initial];
    local[t.initial as usize] = 0;
    let mut i = 0;
    while i < order.len() {
        for e in t.succs(policy[order[i] as usize] as usize) {
            let s = t.succ_node[e] as usize;
            if local[s] == u32::MAX {
                local[s] = order.len() as u32;
                order.push(s as u32);
            }
        }
        i += 1;
    }
    let mut c = Chain::new();
    for &u in &order {
        c.push_row(t.succs(policy[u as usize] as usize).map(|e| (local[t.succ_node[e] as usize], t.succ_prob[e])));
    }
    (order, c)
}

/// The values `[opacity, task]` of a deterministic policy at the initial node, solved on
/// the nodes it reaches only.
pub fn evaluate_initial(t: &Transient, policy: &[u32]) -> Result<[f64; 2], String> {
    let (order, c) = reached_chain(t, policy);
    let r: Vec<[f64; 2]> = order.iter().map(|&u| t.reward[policy[u as usize] as usize]).collect();
    Ok(chain::values(&c, &r)?[0])
}

/// Expected visits of every node under a deterministic policy, from the initial node
/// (solved on the nodes it reaches; the others are never visited).
pub fn visits(t: &Transient, policy: &[u32]) -> Result<Vec<f64>, String> {
    let (order, c) = reached_chain(t, policy);
    let mut b = vec![0.0; order.len()];
    b[0] = 1.0;
    let x = chain::visits(&c, &b)?;
    let mut all = vec![0.0; t.n_nodes()];
    for (a, &u) in order.iter().enumerate() {
        all[u as usize] = x[a];
    }
    Ok(all)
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
pub fn optimize(t: &Transient, w: [f64; 2], policy: &mut [u32]) -> Result<(Vec<[f64; 2]>, usize), LpError> {
    optimize_among(t, w, policy, None, None, &Cancel::never())
}

/// [`optimize`] over the choices `allowed` marks (all when `None`); `policy` must start
/// on allowed choices. `cache` keeps the components and factorizations across calls
/// (only for the unrestricted MDP). Returns the values and the most rounds any one
/// component took. `cancel` is asked every [`control::STRIDE`] components and every
/// round on a larger one: [`LpError::Cancelled`] once it says so.
pub fn optimize_among(
    t: &Transient,
    w: [f64; 2],
    policy: &mut [u32],
    allowed: Option<&[bool]>,
    cache: Option<&mut Cache>,
    cancel: &Cancel,
) -> Result<(Vec<[f64; 2]>, usize), LpError> {
    let n = t.n_nodes();
    let ok = |c: usize| allowed.is_none_or(|a| a[c]);
    let owned;
    let (comps, mut factors, mut first, mut parts) = match cache {
        Some(Cache { comps, factors, first, reused, parts }) if allowed.is_none() => {
            let comps = &*comps.get_or_insert_with(|| self::components(t, None));
            (comps, Some(factors), Some((first, reused)), Some(parts))
        }
        _ => {
            owned = self::components(t, allowed);
            (&owned, None, None, None)
        }
    };
    let mut h = vec![[0.0f64; 2]; n];
    let mut local = vec![u32::MAX; n];
    let mut rounds = 1;
    let mut own_part = Component::default();
    for k in 0..comps.count() {
        if k % control::STRIDE == 0 && cancel.requested() {
            return Err(LpError::Cancelled);
        }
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
                return Err(LpError::Solver(never_stops()));
            };
            policy[u] = c as u32;
            h[u] = v;
            continue;
        }
        // A larger component: policy iteration on it alone, the values outside folded
        // into its rewards.
        let part = match parts.as_deref_mut() {
            Some(p) => p,
            None => &mut own_part,
        };
        part.fill(t, mem, &mut local, &h);
        let (mem, sub) = (&part.members, &part.sub);
        let mut sub_policy: Vec<u32> = mem
            .iter()
            .enumerate()
            .map(|(a, &u)| policy[u as usize] - t.choice_start[u as usize] + sub.choice_start[a])
            .collect();
        let sub_allowed: Option<Vec<bool>> =
            allowed.map(|_| mem.iter().flat_map(|&u| t.choices(u as usize)).map(ok).collect());
        let mut own = Factors::default();
        let f = match factors.as_deref_mut() {
            Some(f) => f.entry(k as u32).or_default(),
            None => &mut own,
        };
        let memo = first.as_mut().map(|(m, reused)| (m.entry(k as u32).or_default(), &mut **reused));
        let (sh, r) = settle(sub, w, &mut sub_policy, sub_allowed.as_deref(), f, memo, cancel)?;
        rounds = rounds.max(r);
        for (a, &u) in mem.iter().enumerate() {
            let u = u as usize;
            policy[u] = t.choice_start[u] + (sub_policy[a] - sub.choice_start[a]);
            h[u] = sh[a];
        }
    }
    Ok((h, rounds))
}

/// One large component of the MDP's graph as an MDP of its own: its members in
/// increasing order (so its choices keep their local numbers from one call to the next:
/// they name cached factorizations), its moves inside in those numbers, and each
/// choice's reward with the values of the nodes it moves out to folded in. Every
/// component is built into the same buffers, kept across calls in a [`Cache`]: the
/// large components hold most of a product's MDP, and fresh pages for each of them in
/// every call cost more than filling them.
#[derive(Default)]
struct Component {
    members: Vec<u32>,
    sub: Transient,
    succ: Vec<(u32, f64)>,
}

impl Component {
    /// The component of members `mem`, given the values `h` outside it; `local` is all
    /// `u32::MAX` before and after.
    fn fill(&mut self, t: &Transient, mem: &[u32], local: &mut [u32], h: &[[f64; 2]]) {
        self.members.clear();
        self.members.extend_from_slice(mem);
        self.members.sort_unstable();
        for (a, &u) in self.members.iter().enumerate() {
            local[u as usize] = a as u32;
        }
        let sub = &mut self.sub;
        sub.clear();
        for &u in &self.members {
            for c in t.choices(u as usize) {
                let mut r = t.reward[c];
                self.succ.clear();
                for e in t.succs(c) {
                    let s = t.succ_node[e] as usize;
                    match local[s] {
                        u32::MAX => (0..2).for_each(|j| r[j] += t.succ_prob[e] * h[s][j]),
                        a => self.succ.push((a, t.succ_prob[e])),
                    }
                }
                sub.push_choice(&self.succ, r);
            }
            sub.end_node();
        }
        for &u in &self.members {
            local[u as usize] = u32::MAX;
        }
    }
}

fn never_stops() -> String {
    "the policy does not stop with probability 1 (a node loops on itself forever)".into()
}

/// Policy iteration on one strongly connected MDP.
///
/// Rounds are evaluated by warm-started iterative solves ([`Warm`]): each value comes
/// with a proven error `e(v)` (in `w · h`), and a choice `c` at `u` is taken only when
/// its gain over the current choice `cur`, less [`tolerance`], exceeds what the errors
/// can explain: `|q̃(c) − q(c)| ≤ max e` over `c`'s successors (rewards are exact, the
/// probabilities sum to at most 1), the same for `cur`, and the tolerance moves by at
/// most `GAIN · scale` times the error of `q(cur)`. So every switch taken gains more than
/// the tolerance on the exact values (the iteration cannot cycle), as with exact
/// values. When no switch is certain but some gain is within the errors of the
/// tolerance, or the values at the end are less accurate than the tolerance's floor
/// `GAIN · scale`, the rounds go on with direct solves (sparse LU, factored once per
/// policy, the old way): the stopping rule "no choice gains more than the tolerance"
/// is then decided on those, as before. Otherwise it holds on the exact values, and the
/// values returned are within `GAIN · scale` of them.
fn settle(
    t: &Transient,
    w: [f64; 2],
    policy: &mut [u32],
    allowed: Option<&[bool]>,
    factors: &mut Factors,
    first: Option<(&mut Option<FirstRound>, &mut usize)>,
    cancel: &Cancel,
) -> Result<(Vec<[f64; 2]>, usize), LpError> {
    let n = t.n_nodes();
    let scale = (w[0].abs() + w[1].abs()).max(1.0);
    let floor = GAIN * scale;
    // Below the dense size every solve is direct. The iterative solves aim at a tenth
    // of the floor, so that ties (gain exactly `-tolerance`) are decided; the first
    // round starts from 0, later ones from the round before.
    let mut warm = (n > chain::ITERATIVE).then(|| Warm::<2>::new(n, 0.1 * GAIN / 2.0));
    if cancel.requested() {
        return Err(LpError::Cancelled);
    }
    let mut h = match (first, &mut warm) {
        (Some((slot, reused)), Some(wm)) => {
            let reward: Vec<[u64; 2]> = policy.iter().map(|&c| t.reward[c as usize].map(f64::to_bits)).collect();
            match slot {
                Some(m) if m.policy == policy && m.reward == reward => {
                    *reused += 1;
                    *wm = m.warm.clone();
                    m.values.clone()
                }
                _ => {
                    let values = evaluate_after(t, policy, None, Some(factors), Some(wm))?;
                    *slot =
                        Some(FirstRound { policy: policy.to_vec(), reward, values: values.clone(), warm: wm.clone() });
                    values
                }
            }
        }
        _ => evaluate_after(t, policy, None, Some(factors), warm.as_mut())?,
    };
    let mut switched = vec![false; n];
    let mut err = vec![0.0f64; n];
    let max_rounds = MAX_ROUNDS.max(n);
    for round in 1..=max_rounds {
        if cancel.requested() {
            return Err(LpError::Cancelled);
        }
        if round > 1 {
            let earlier = Some(Earlier { values: &h, changed: &switched });
            h = evaluate_after(t, policy, earlier, Some(factors), warm.as_mut())?;
        }
        match &warm {
            Some(wm) => err.iter_mut().zip(&wm.err).for_each(|(e, v)| *e = w[0].abs() * v[0] + w[1].abs() * v[1]),
            None => err.fill(0.0),
        }
        let off = |c: usize| t.succs(c).fold(0.0f64, |m, e| m.max(err[t.succ_node[e] as usize]));
        switched.fill(false);
        let (mut changed, mut undecided) = (false, false);
        for (u, pol) in policy.iter_mut().enumerate() {
            let cur = *pol as usize;
            let q = q_value(t, w, &h, cur);
            let (line, e_cur) = (q + tolerance(w, q), off(cur));
            let mut best = (cur, line);
            for c in t.choices(u) {
                if c != cur && allowed.is_none_or(|a| a[c]) {
                    let qc = q_value(t, w, &h, c);
                    let margin = off(c) + e_cur * (1.0 + floor);
                    if qc - margin > line && qc > best.1 {
                        best = (c, qc);
                    } else if margin > 0.0 && qc + margin > line {
                        undecided = true;
                    }
                }
            }
            if best.0 != cur {
                *pol = best.0 as u32;
                switched[u] = true;
                changed = true;
            }
        }
        if changed {
            continue;
        }
        let inexact = err.iter().any(|&e| e > floor);
        if warm.is_some() && (undecided || inexact) {
            // Decide on direct solves from here on: every row counts as changed once.
            warm = None;
            switched.fill(true);
            continue;
        }
        return Ok((h, round));
    }
    Err(LpError::Solver(format!(
        "policy iteration did not settle within {max_rounds} rounds on a component of {n} nodes"
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w × w` lattice, each node with a stop choice paying `[a, b]` and four moves
    /// (to a neighbour with 0.85, staying with 0.1, the rest leaks) paying a little: one
    /// strongly connected MDP above the dense size, whose policies' chains are lattices.
    fn lattice(w: u32) -> Transient {
        let mut t = Transient::empty(0);
        let id = |r: u32, c: u32| r * w + c;
        for u in 0..w * w {
            let (r, c) = (u / w, u % w);
            let f = |k: u32| ((u * 7 + k * 13) % 17) as f64 / 17.0;
            t.push_choice(&[], [f(1), f(2) * 0.5]);
            let moves = [
                (r + 1 < w, (r + 1, c)),
                (r > 0, (r.wrapping_sub(1), c)),
                (c + 1 < w, (r, c + 1)),
                (c > 0, (r, c.wrapping_sub(1))),
            ];
            for (k, &(ok, (r2, c2))) in moves.iter().enumerate() {
                let to = if ok { id(r2, c2) } else { u };
                let succ = if to == u { vec![(u, 0.95)] } else { vec![(to, 0.85), (u, 0.1)] };
                t.push_choice(&succ, [0.01 * f(k as u32 + 3), 0.02 * f(k as u32 + 5)]);
            }
            t.end_node();
        }
        t
    }

    /// Howard's policy iteration as it was: every round evaluated afresh by the sparse LU.
    fn reference(t: &Transient, w: [f64; 2], policy: &mut [u32]) -> Vec<[f64; 2]> {
        loop {
            let h = evaluate_after(t, policy, None, Some(&mut Factors::default()), None).unwrap();
            let mut changed = false;
            for (u, pol) in policy.iter_mut().enumerate() {
                let cur = *pol as usize;
                let q = q_value(t, w, &h, cur);
                let mut best = (cur, q + tolerance(w, q));
                for c in t.choices(u).filter(|&c| c != cur) {
                    let qc = q_value(t, w, &h, c);
                    if qc > best.1 {
                        best = (c, qc);
                    }
                }
                changed |= best.0 != cur;
                *pol = best.0 as u32;
            }
            if !changed {
                return h;
            }
        }
    }

    /// Two lattices, the first's every node with one more choice, a jump into the
    /// second: two large components, the first's rewards depending on the second's
    /// values.
    fn two_lattices(w: u32) -> Transient {
        let (a, b) = (lattice(w), lattice(w));
        let n = a.n_nodes() as u32;
        let mut t = Transient::empty(0);
        for u in 0..n as usize {
            for c in a.choices(u) {
                let succ: Vec<(u32, f64)> = a.succs(c).map(|e| (a.succ_node[e], a.succ_prob[e])).collect();
                t.push_choice(&succ, a.reward[c]);
            }
            t.push_choice(&[(n + u as u32, 0.9)], [0.0, 0.0]);
            t.end_node();
        }
        for u in 0..n as usize {
            for c in b.choices(u) {
                let succ: Vec<(u32, f64)> = b.succs(c).map(|e| (n + b.succ_node[e], b.succ_prob[e])).collect();
                t.push_choice(&succ, b.reward[c]);
            }
            t.end_node();
        }
        t
    }

    /// A call that takes a component's first round from the cache (the same start
    /// policy and the same values below it, at other weights) answers exactly what it
    /// answers with a fresh cache, policy and values bit for bit; where the values below
    /// moved, the first round is solved again.
    #[test]
    fn a_reused_first_round_answers_as_a_fresh_call() {
        let t = two_lattices(14);
        let half = t.n_nodes() / 2;
        assert!(half > chain::ITERATIVE);
        // The first lattice jumps to the second at once; the second moves.
        let start: Vec<u32> = (0..t.n_nodes())
            .map(|u| if u < half { t.choices(u).end - 1 } else { t.choices(u).start + 1 } as u32)
            .collect();
        let mut shared = Cache::default();
        let never = Cancel::never();
        let bits = |h: &[[f64; 2]]| h.iter().map(|v| v.map(f64::to_bits)).collect::<Vec<_>>();
        for w in [[1.0, 0.0], [1.0, 3.0], [1.0, 3.0], [0.0, 1.0]] {
            let (mut a, mut b) = (start.clone(), start.clone());
            let (ha, _) = optimize_among(&t, w, &mut a, None, Some(&mut shared), &never).unwrap();
            let (hb, _) = optimize_among(&t, w, &mut b, None, Some(&mut Cache::default()), &never).unwrap();
            assert_eq!(a, b, "w {w:?}");
            assert_eq!(bits(&ha), bits(&hb), "w {w:?}");
        }
        // The second lattice's first round is reused by every call after the first, the
        // first lattice's only by the third (the second's values of the call before).
        assert_eq!(shared.reused, 3 + 1);
    }

    /// On lattice components (where the rounds are solved iteratively) policy iteration
    /// ends on the values the LU-evaluated iteration ends on, for several weights and
    /// restricted to some choices, and the policy it returns evaluates (by the LU) to them.
    #[test]
    fn warm_rounds_end_where_the_exact_rounds_end() {
        let t = lattice(14);
        assert!(t.n_nodes() > chain::ITERATIVE);
        for w in [[1.0, 0.0], [0.0, 1.0], [-1.0, 2.5], [1.0, 40.0]] {
            let start: Vec<u32> = (0..t.n_nodes()).map(|u| t.choices(u).start as u32).collect();
            let (mut fast, mut slow) = (start.clone(), start.clone());
            let (h, _) = optimize(&t, w, &mut fast).unwrap();
            let want = reference(&t, w, &mut slow);
            let exact = evaluate_after(&t, &fast, None, Some(&mut Factors::default()), None).unwrap();
            for u in 0..t.n_nodes() {
                let (a, b, e) = (dot(w, h[u]), dot(w, want[u]), dot(w, exact[u]));
                assert!((a - b).abs() <= 1e-10 && (a - e).abs() <= 1e-10, "w {w:?}, node {u}: {a} vs {b}, {e}");
            }
            // Restricted: no node may stop at even nodes.
            let allowed: Vec<bool> = (0..t.n_nodes())
                .flat_map(|u| t.choices(u).map(move |c| (u, c)))
                .map(|(u, c)| !(u % 2 == 0 && c == t.choices(u).start))
                .collect();
            let mut fast: Vec<u32> = (0..t.n_nodes()).map(|u| t.choices(u).start as u32 + 1).collect();
            let (h, _) = optimize_among(&t, w, &mut fast, Some(&allowed), None, &Cancel::never()).unwrap();
            assert!(fast.iter().all(|&c| allowed[c as usize]));
            let exact = evaluate_after(&t, &fast, None, Some(&mut Factors::default()), None).unwrap();
            // No allowed choice gains on the exact values of the policy returned.
            for u in 0..t.n_nodes() {
                assert!((dot(w, h[u]) - dot(w, exact[u])).abs() <= 1e-10);
                for c in t.choices(u).filter(|&c| allowed[c]) {
                    let gain = q_value(&t, w, &exact, c) - dot(w, exact[u]);
                    assert!(gain <= 2.0 * tolerance(w, dot(w, exact[u])), "w {w:?}, node {u}, choice {c} gains {gain}");
                }
            }
        }
    }
}
