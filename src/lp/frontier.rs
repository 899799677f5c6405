//! The occupancy LP with one task constraint, solved exactly through its Lagrangian.
//!
//! Maximize `A = s · PH` (`s = ±1`) subject to `T = Pr(task) ≥ ε`. For a multiplier
//! `λ ≥ 0`, `g(λ) = max_π A(π) + λ T(π)` is an unconstrained MDP, solved by policy
//! iteration ([`super::iterate`]) with a deterministic optimal policy. LP duality gives
//! `max {A : T ≥ ε} = min_{λ ≥ 0} g(λ) − λ ε`, and the minimizing `λ*` is found by
//! intersecting lines: with a policy `lo` below the threshold and `hi` above it, both
//! optimal for some multiplier, `λ` is where `A_lo + λ T_lo = A_hi + λ T_hi`; either no
//! policy beats that line at `λ` (then `λ* = λ`), or the new policy replaces `lo` or `hi`.
//! Each step finds a new vertex of the upper hull of the achievable `(T, A)` points, so
//! this ends after a handful of solves, and vertices are kept for the next threshold of
//! a sweep.
//!
//! At `λ*` both `lo` and `hi` are optimal. Their choices that are not optimal at `λ*`
//! (at nodes they never reach) are replaced by an optimal policy's, so every policy that
//! takes `lo`'s choice at some nodes and `hi`'s at the others is optimal too; switching
//! the nodes where they differ one at a time from `lo` to `hi` must cross `ε` between
//! two neighbours, found by bisection. Mixing the occupancies of those two, which differ
//! at one node, meets the task bound with equality, so the answer randomizes at one node
//! only (as a vertex of the LP does) and is deterministic elsewhere. Its value equals the
//! dual bound `g(λ*) − λ* ε`, which is returned as the certificate of optimality.

use super::iterate::{self, GAIN};
use super::quotient::Transient;

/// A deterministic policy and its `(A, T)` at the initial node.
#[derive(Clone)]
struct Vertex {
    policy: Vec<u32>,
    a: f64,
    t: f64,
}

/// An exact optimum: the occupancy of each quotient choice and the dual bound on `A`
/// (equal to the `A` of the occupancy, up to rounding).
pub struct Solution {
    pub x: Vec<f64>,
    pub bound: f64,
    pub lambda: f64,
}

#[derive(Debug)]
pub enum Error {
    Infeasible,
    Solver(String),
}

impl From<String> for Error {
    fn from(s: String) -> Self {
        Error::Solver(s)
    }
}

/// How close to `ε` a task probability counts as meeting it exactly.
const ON_THRESHOLD: f64 = 1e-12;

/// How far above the largest task probability found a threshold still counts as it.
const FEASIBLE: f64 = 1e-9;

pub struct Frontier<'a> {
    t: &'a Transient,
    sign: f64,
    /// The optimum at `λ = 0` (the objective alone) and a policy of greatest `T`.
    free: Vertex,
    top: Vertex,
    /// Every vertex found so far (each optimal for some `λ ≥ 0`).
    found: Vec<Vertex>,
    /// Policy evaluations so far, for the trace.
    pub evaluations: usize,
}

impl<'a> Frontier<'a> {
    pub fn new(t: &'a Transient, sign: f64) -> Result<Self, String> {
        // Start from stopping at once: a policy that surely stops.
        let mut policy: Vec<u32> = (0..t.n_nodes())
            .map(|u| {
                let cs = t.choices(u);
                cs.clone().find(|&c| t.succs(c).is_empty()).unwrap_or(cs.start) as u32
            })
            .collect();
        let mut evaluations = 0;
        let mut solve = |w: [f64; 2], policy: &mut Vec<u32>| -> Result<Vertex, String> {
            let (h, n) = iterate::optimize(t, w, policy)?;
            evaluations += n;
            let h0 = h[t.initial as usize];
            Ok(Vertex { policy: policy.clone(), a: sign * h0[0], t: h0[1] })
        };
        let free = solve([sign, 0.0], &mut policy)?;
        let top = solve([0.0, 1.0], &mut policy)?;
        // Among the policies of greatest `T`, the best `A`: the right end of the hull.
        let h = iterate::evaluate(t, &top.policy)?;
        let tol = 1e3 * GAIN;
        let allowed: Vec<bool> = (0..t.n_nodes())
            .flat_map(|u| t.choices(u).map(move |c| (u, c)))
            .map(|(u, c)| iterate::q_value(t, [0.0, 1.0], &h, c) >= h[u][1] - tol)
            .collect();
        let mut policy = top.policy.clone();
        let (h, n) = iterate::optimize_among(t, [sign, 0.0], &mut policy, Some(&allowed))?;
        evaluations += n + 1;
        let h0 = h[t.initial as usize];
        let top = Vertex { policy, a: sign * h0[0], t: h0[1] };
        Ok(Frontier { t, sign, found: vec![free.clone()], free, top, evaluations })
    }

    /// The largest achievable task probability, with its policy's occupancy. The bound
    /// is that policy's own value: its optimality rests on policy iteration's stopping
    /// rule (no choice gains more than [`GAIN`]), not on a separate dual solution.
    pub fn max_task(&mut self) -> Result<Solution, String> {
        let x = self.occupancy(&self.top.policy.clone(), None, 0.0)?;
        Ok(Solution { x, bound: self.top.t, lambda: f64::INFINITY })
    }

    /// The optimum subject to `T ≥ eps`.
    pub fn solve(&mut self, eps: f64) -> Result<Solution, Error> {
        let (t, sign) = (self.t, self.sign);
        // The pipeline's largest task probability comes from another product (the task
        // DFA alone) and policy iteration stops within a tolerance: a threshold that far
        // above `top` is the maximum, solved as such.
        if self.top.t < eps - FEASIBLE {
            return Err(Error::Infeasible);
        }
        let eps = eps.min(self.top.t);
        if self.free.t >= eps - ON_THRESHOLD {
            let x = self.occupancy(&self.free.policy.clone(), None, 0.0)?;
            return Ok(Solution { x, bound: self.free.a, lambda: 0.0 });
        }
        // The closest vertices on either side of `eps`.
        let below = self.found.iter().filter(|v| v.t < eps).max_by(|x, y| x.t.total_cmp(&y.t));
        let above = self
            .found
            .iter()
            .chain([&self.top])
            .filter(|v| v.t >= eps)
            .min_by(|x, y| x.t.total_cmp(&y.t).then(y.a.total_cmp(&x.a)));
        let (Some(lo), Some(hi)) = (below, above) else {
            return Err(Error::Solver("no vertex on one side of the threshold".into()));
        };
        let (mut lo, mut hi) = (lo.clone(), hi.clone());
        for _ in 0..1000 {
            if hi.t - lo.t <= ON_THRESHOLD {
                // Too close for a multiplier: mix the two. `lo` is optimal for some
                // `λ ≥ 0`, so no policy with `T ≥ eps > T_lo` beats `A_lo`: a valid bound
                // (met unless the hull is almost vertical here; then the check fails loudly).
                let p = ((eps - lo.t) / (hi.t - lo.t)).clamp(0.0, 1.0);
                let x = self.occupancy(&lo.policy, Some(&hi.policy), p)?;
                return Ok(Solution { x, bound: lo.a, lambda: f64::NAN });
            }
            let lambda = ((lo.a - hi.a) / (hi.t - lo.t)).max(0.0);
            let w = [sign, lambda];
            let mut policy = lo.policy.clone();
            let (h, n) = iterate::optimize(t, w, &mut policy)?;
            self.evaluations += n;
            let h0 = h[t.initial as usize];
            let v = Vertex { policy, a: sign * h0[0], t: h0[1] };
            let g = v.a + lambda * v.t;
            let line = lo.a + lambda * lo.t;
            let bound = g - lambda * eps;
            if g <= line + 1e3 * GAIN * (1.0 + lambda) {
                return self.mix(lambda, &h, &v.policy, &lo, &hi, eps, bound);
            }
            if (v.t - eps).abs() <= ON_THRESHOLD {
                let x = self.occupancy(&v.policy, None, 0.0)?;
                return Ok(Solution { x, bound, lambda });
            }
            self.found.push(v.clone());
            if v.t >= eps {
                hi = v;
            } else {
                lo = v;
            }
        }
        Err(Error::Solver("the multiplier search did not converge".into()))
    }

    /// The final step at `λ*`: one optimal policy on each side of `eps` that differ at a
    /// single node, mixed to meet `eps` exactly.
    #[allow(clippy::too_many_arguments)]
    fn mix(
        &mut self,
        lambda: f64,
        h: &[[f64; 2]],
        best: &[u32],
        lo: &Vertex,
        hi: &Vertex,
        eps: f64,
        bound: f64,
    ) -> Result<Solution, Error> {
        let t = self.t;
        let w = [self.sign, lambda];
        let tol = 1e3 * GAIN * (1.0 + lambda);
        let optimal = |u: usize, c: u32| {
            let hu = h[u];
            iterate::q_value(t, w, h, c as usize) >= w[0] * hu[0] + w[1] * hu[1] - tol
        };
        let clean = |p: &[u32]| -> Vec<u32> {
            p.iter().enumerate().map(|(u, &c)| if optimal(u, c) { c } else { best[u] }).collect()
        };
        let (a, b) = (clean(&lo.policy), clean(&hi.policy));
        let differ: Vec<usize> = (0..t.n_nodes()).filter(|&u| a[u] != b[u]).collect();
        let between = |k: usize| -> Vec<u32> {
            let mut p = a.clone();
            for &u in &differ[..k] {
                p[u] = b[u];
            }
            p
        };
        let task_of = |p: &[u32], evaluations: &mut usize| -> Result<f64, String> {
            *evaluations += 1;
            Ok(iterate::evaluate(t, p)?[t.initial as usize][1])
        };
        let (mut k0, mut k1) = (0, differ.len());
        let (mut t0, mut t1) = (task_of(&a, &mut self.evaluations)?, task_of(&b, &mut self.evaluations)?);
        if !(t0 < eps && eps <= t1) {
            // Rounding put a cleaned policy on the other side: mix `lo` and `hi` as they
            // are (both optimal at `λ*`, so the mix is too, but it may randomize at more
            // than one node; the result is checked all the same).
            let p = (eps - lo.t) / (hi.t - lo.t);
            let x = self.occupancy(&lo.policy, Some(&hi.policy), p.clamp(0.0, 1.0))?;
            return Ok(Solution { x, bound, lambda });
        }
        while k1 - k0 > 1 {
            let k = (k0 + k1) / 2;
            let tk = task_of(&between(k), &mut self.evaluations)?;
            if tk < eps {
                (k0, t0) = (k, tk);
            } else {
                (k1, t1) = (k, tk);
            }
        }
        let p = ((eps - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let x = self.occupancy(&between(k0), Some(&between(k1)), p)?;
        Ok(Solution { x, bound, lambda })
    }

    /// The occupancy of each quotient choice under `first`, or under the mix
    /// `(1 − p) · first + p · second` of two deterministic policies' occupancies.
    fn occupancy(&mut self, first: &[u32], second: Option<&[u32]>, p: f64) -> Result<Vec<f64>, String> {
        let t = self.t;
        let mut x = vec![0.0; t.n_choices()];
        let mut add = |policy: &[u32], weight: f64| -> Result<(), String> {
            if weight > 0.0 {
                let visits = iterate::visits(t, policy)?;
                for (u, &c) in policy.iter().enumerate() {
                    x[c as usize] += weight * visits[u];
                }
            }
            Ok(())
        };
        match second {
            None => add(first, 1.0)?,
            Some(second) => {
                add(first, 1.0 - p)?;
                add(second, p)?;
            }
        }
        self.evaluations += 1 + second.is_some() as usize;
        Ok(x)
    }
}
