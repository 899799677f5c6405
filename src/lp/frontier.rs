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
//! this ends after a handful of solves. Every threshold starts from the same two
//! vertices (the objective alone, the task alone), and the vertex found between two
//! vertices depends on those two only: so it is remembered for the next threshold of a
//! sweep, and still a threshold's policy does not depend on which other thresholds are
//! solved with it. So is the final step's walk between two vertices (below), with the
//! task probability of every policy on it evaluated so far.
//!
//! At `λ*` both `lo` and `hi` are optimal. Their choices that are not optimal at `λ*`
//! (at nodes they never reach) are replaced by an optimal policy's, so every policy that
//! takes `lo`'s choice at some nodes and `hi`'s at the others is optimal too; switching
//! the nodes where they differ one at a time from `lo` to `hi` must cross `ε` between
//! two neighbours, found by bisection. Mixing the occupancies of those two, which differ
//! at one node, meets the task bound with equality, so the answer randomizes at one node
//! only (as a vertex of the LP does) and is deterministic elsewhere. (Two fallbacks for
//! rounding trouble mix `lo` and `hi` as they are: still optimal, but randomized at more
//! nodes.) Its value equals the dual bound `g(λ*) − λ* ε`, which is returned as the
//! certificate of optimality.
//!
//! Where the bound costs nothing (`λ* = 0`: an optimum of the objective alone meets
//! `ε`), it does not bind and nothing is mixed: the answer is that deterministic
//! optimum, `top` itself when it loses no objective (it then has both the best value and
//! the largest task probability, so it answers every threshold, and a sweep lifts and
//! checks one policy). Lowering its task probability to `ε` would gain nothing.

use super::LpError;
use super::iterate::{self, GAIN};
use super::quotient::Transient;
use crate::control::Cancel;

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

/// How close to `ε` a task probability counts as meeting it exactly.
const ON_THRESHOLD: f64 = 1e-12;

/// How far above the largest task probability found a threshold still counts as it.
const FEASIBLE: f64 = 1e-9;

/// How much a choice may lose at `λ` and still count as optimal there.
fn slack(lambda: f64) -> f64 {
    1e3 * GAIN * (1.0 + lambda)
}

/// Stopping at once, a policy that surely stops: where policy iteration starts.
fn stop_at_once(t: &Transient) -> Vec<u32> {
    (0..t.n_nodes())
        .map(|u| {
            let cs = t.choices(u);
            cs.clone().find(|&c| t.succs(c).is_empty()).unwrap_or(cs.start) as u32
        })
        .collect()
}

/// The largest task probability and a policy's occupancy that achieves it. The bound
/// is that policy's own value: its optimality rests on policy iteration's stopping rule
/// (no choice gains more than [`GAIN`]), not on a separate dual solution.
pub fn max_task(t: &Transient, cancel: &Cancel) -> Result<Solution, LpError> {
    let mut policy = stop_at_once(t);
    let (h, _) = iterate::optimize_among(t, [0.0, 1.0], &mut policy, None, None, cancel)?;
    Ok(Solution { x: occupancy(t, &policy, None, 0.0)?, bound: h[t.initial as usize][1], lambda: f64::INFINITY })
}

/// The occupancy of each quotient choice under `first`, or under the mix
/// `(1 − p) · first + p · second` of two deterministic policies' occupancies.
fn occupancy(t: &Transient, first: &[u32], second: Option<&[u32]>, p: f64) -> Result<Vec<f64>, String> {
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
    Ok(x)
}

pub struct Frontier<'a> {
    t: &'a Transient,
    sign: f64,
    /// The optimum at `λ = 0` (the objective alone) and, among the policies of greatest
    /// `T`, one of greatest `A` (the two ends of the hull).
    free: Vertex,
    top: Vertex,
    /// `free`'s values. When `top` loses nothing of the objective, the lines of `free`
    /// and `top` meet at `λ ≤ 0`, and the optimum asked for between them is `free`.
    free_values: Vec<[f64; 2]>,
    /// Vertices found between two others, by the ids of those two (`free` is 0, `top`
    /// is 1, `found[i]` is `i + 2`): the optimum at their multiplier and its values.
    between: crate::hash::FxMap<(usize, usize), usize>,
    found: Vec<(Vertex, Vec<[f64; 2]>)>,
    /// The final step's walk from `lo` to `hi` at their `λ*`, by the pair's ids: every
    /// threshold between the same two vertices bisects the same sequence of policies,
    /// and each task probability there is a fresh evaluation of its policy (so a
    /// threshold's answer still does not depend on the others solved with it).
    walks: crate::hash::FxMap<(usize, usize), Walk>,
    /// The occupancies of `free` and `top`, once a threshold is answered by one of them.
    end_occupancy: [Option<Vec<f64>>; 2],
    /// Components and factorizations shared by all the policy iterations.
    cache: iterate::Cache,
    /// Policy evaluations so far, for the trace.
    pub evaluations: usize,
    /// Asked by every policy iteration.
    cancel: Cancel,
}

impl<'a> Frontier<'a> {
    pub fn new(t: &'a Transient, sign: f64) -> Result<Self, LpError> {
        Frontier::cancellable(t, sign, Cancel::never())
    }

    /// [`Frontier::new`], whose policy iterations (here and in [`Frontier::solve`]) stop
    /// with [`LpError::Cancelled`] once `cancel` says so.
    pub fn cancellable(t: &'a Transient, sign: f64, cancel: Cancel) -> Result<Self, LpError> {
        let mut f = Frontier {
            t,
            sign,
            cancel,
            free: Vertex { policy: Vec::new(), a: 0.0, t: 0.0 },
            top: Vertex { policy: Vec::new(), a: 0.0, t: 0.0 },
            free_values: Vec::new(),
            between: Default::default(),
            found: Vec::new(),
            walks: Default::default(),
            end_occupancy: [None, None],
            cache: iterate::Cache::default(),
            evaluations: 0,
        };
        let mut policy = stop_at_once(t);
        (f.free, f.free_values) = f.optimize([sign, 0.0], &mut policy, None)?;
        let (top, h) = f.optimize([0.0, 1.0], &mut policy, None)?;
        let tol = slack(0.0);
        let allowed: Vec<bool> = (0..t.n_nodes())
            .flat_map(|u| t.choices(u).map(move |c| (u, c)))
            .map(|(u, c)| iterate::q_value(t, [0.0, 1.0], &h, c) >= h[u][1] - tol)
            .collect();
        let mut policy = top.policy;
        f.top = f.optimize([sign, 0.0], &mut policy, Some(&allowed))?.0;
        Ok(f)
    }

    /// Policy iteration from `policy` for `w`, as a vertex, with the values it ends on.
    fn optimize(
        &mut self,
        w: [f64; 2],
        policy: &mut [u32],
        allowed: Option<&[bool]>,
    ) -> Result<(Vertex, Vec<[f64; 2]>), LpError> {
        let (h, n) = iterate::optimize_among(self.t, w, policy, allowed, Some(&mut self.cache), &self.cancel)?;
        self.evaluations += n;
        let h0 = h[self.t.initial as usize];
        Ok((Vertex { policy: policy.to_vec(), a: self.sign * h0[0], t: h0[1] }, h))
    }

    fn occupancy(&mut self, first: &[u32], second: Option<&[u32]>, p: f64) -> Result<Vec<f64>, String> {
        self.evaluations += 1 + second.is_some() as usize;
        occupancy(self.t, first, second, p)
    }

    /// `lo` and `hi` mixed to meet `eps` (when their tasks straddle it).
    fn straddle(&mut self, lo: &Vertex, hi: &Vertex, eps: f64) -> Result<Vec<f64>, String> {
        let p = ((eps - lo.t) / (hi.t - lo.t)).clamp(0.0, 1.0);
        self.occupancy(&lo.policy, Some(&hi.policy), p)
    }

    /// The optimum subject to `T ≥ eps`.
    pub fn solve(&mut self, eps: f64) -> Result<Solution, LpError> {
        // Policy iteration stops within a tolerance: a threshold that close above `top`
        // is the maximum, solved as such.
        if self.top.t < eps - FEASIBLE {
            return Err(LpError::Infeasible);
        }
        let eps = eps.min(self.top.t);
        // The task bound binds only when meeting it costs objective (`λ* > 0`). Where it
        // costs nothing, the optimum of the objective alone is the answer, and of those
        // the one of larger task probability: `top` when it loses nothing (it then
        // dominates every other policy), else `free`.
        let end = if self.top.a >= self.free.a - slack(0.0) {
            Some(1)
        } else if self.free.t >= eps - ON_THRESHOLD {
            Some(0)
        } else {
            None
        };
        if let Some(end) = end {
            let x = match &self.end_occupancy[end] {
                Some(x) => x.clone(),
                None => {
                    let policy = self.vertex(end).policy.clone();
                    let x = self.occupancy(&policy, None, 0.0)?;
                    self.end_occupancy[end].insert(x).clone()
                }
            };
            return Ok(Solution { x, bound: self.free.a, lambda: 0.0 });
        }
        let (mut lo, mut hi) = (0, 1);
        for _ in 0..1000 {
            let (l, h) = (self.vertex(lo).clone(), self.vertex(hi).clone());
            if h.a >= self.free.a - slack(0.0) {
                // `hi` meets `eps` and loses nothing of the objective alone: the bound does
                // not bind, and `hi` is the answer as it is (as above).
                let x = self.occupancy(&h.policy, None, 0.0)?;
                return Ok(Solution { x, bound: self.free.a, lambda: 0.0 });
            }
            if h.t - l.t <= ON_THRESHOLD {
                // Too close for a multiplier: mix the two. `lo` is optimal for some
                // `λ ≥ 0`, so no policy with `T ≥ eps > T_lo` beats `A_lo`: a valid bound
                // (met unless the hull is almost vertical here; then the check fails loudly).
                let x = self.straddle(&l, &h, eps)?;
                return Ok(Solution { x, bound: l.a, lambda: f64::NAN });
            }
            let lambda = ((l.a - h.a) / (h.t - l.t)).max(0.0);
            let id = self.split(lo, hi, lambda)?;
            let (v, values) = &self.found[id - 2];
            let g = v.a + lambda * v.t;
            let line = l.a + lambda * l.t;
            let bound = g - lambda * eps;
            if g <= line + slack(lambda) {
                let (values, best) = (values.clone(), v.policy.clone());
                return self.mix((lo, hi), lambda, &values, &best, &l, &h, eps, bound);
            }
            if (v.t - eps).abs() <= ON_THRESHOLD {
                let policy = v.policy.clone();
                let x = self.occupancy(&policy, None, 0.0)?;
                return Ok(Solution { x, bound, lambda });
            }
            if v.t >= eps {
                hi = id;
            } else {
                lo = id;
            }
        }
        Err(LpError::Solver("the multiplier search did not converge".into()))
    }

    fn vertex(&self, id: usize) -> &Vertex {
        match id {
            0 => &self.free,
            1 => &self.top,
            i => &self.found[i - 2].0,
        }
    }

    /// The optimum at the multiplier where the lines of vertices `lo` and `hi` meet, by
    /// policy iteration from `lo`'s policy (found once per pair).
    fn split(&mut self, lo: usize, hi: usize, lambda: f64) -> Result<usize, LpError> {
        if let Some(&id) = self.between.get(&(lo, hi)) {
            return Ok(id);
        }
        // At `λ = 0` the optimum is `free`, already solved for the same weights.
        let found = if lambda == 0.0 && lo == 0 {
            (self.free.clone(), self.free_values.clone())
        } else {
            let mut policy = self.vertex(lo).policy.clone();
            self.optimize([self.sign, lambda], &mut policy, None)?
        };
        self.found.push(found);
        let id = self.found.len() + 1;
        self.between.insert((lo, hi), id);
        Ok(id)
    }

    /// The final step at `λ*`: one optimal policy on each side of `eps` that differ at a
    /// single node, mixed to meet `eps` exactly.
    #[allow(clippy::too_many_arguments)]
    fn mix(
        &mut self,
        pair: (usize, usize),
        lambda: f64,
        h: &[[f64; 2]],
        best: &[u32],
        lo: &Vertex,
        hi: &Vertex,
        eps: f64,
        bound: f64,
    ) -> Result<Solution, LpError> {
        let t = self.t;
        if !self.walks.contains_key(&pair) {
            let w = [self.sign, lambda];
            let tol = slack(lambda);
            let optimal = |u: usize, c: u32| {
                let hu = h[u];
                iterate::q_value(t, w, h, c as usize) >= w[0] * hu[0] + w[1] * hu[1] - tol
            };
            let clean = |p: &[u32]| -> Vec<u32> {
                p.iter().enumerate().map(|(u, &c)| if optimal(u, c) { c } else { best[u] }).collect()
            };
            let (a, b) = (clean(&lo.policy), clean(&hi.policy));
            let differ: Vec<usize> = (0..t.n_nodes()).filter(|&u| a[u] != b[u]).collect();
            self.walks.insert(pair, Walk { a, b, differ, tasks: Default::default() });
        }
        let walk = self.walks.get_mut(&pair).expect("inserted above");
        let n = walk.differ.len();
        let evaluations = &mut self.evaluations;
        let mut task_of = |k: usize| -> Result<f64, String> {
            if let Some(&tk) = walk.tasks.get(&k) {
                return Ok(tk);
            }
            *evaluations += 1;
            let tk = iterate::evaluate_initial(t, &walk.between(k))?[1];
            walk.tasks.insert(k, tk);
            Ok(tk)
        };
        let (mut k0, mut k1) = (0, n);
        let (mut t0, mut t1) = (task_of(k0)?, task_of(k1)?);
        if !(t0 < eps && eps <= t1) {
            // Rounding put a cleaned policy on the other side: mix `lo` and `hi` as they
            // are (both optimal at `λ*`, so the mix is too).
            let x = self.straddle(lo, hi, eps)?;
            return Ok(Solution { x, bound, lambda });
        }
        while k1 - k0 > 1 {
            let k = (k0 + k1) / 2;
            let tk = task_of(k)?;
            if tk < eps {
                (k0, t0) = (k, tk);
            } else {
                (k1, t1) = (k, tk);
            }
        }
        let p = ((eps - t0) / (t1 - t0)).clamp(0.0, 1.0);
        let (first, second) = (walk.between(k0), walk.between(k1));
        let x = self.occupancy(&first, Some(&second), p)?;
        Ok(Solution { x, bound, lambda })
    }
}

/// Policies from `a` to `b`: `between(k)` takes `b`'s choice at the first `k` nodes
/// where they differ and `a`'s elsewhere; with the task probabilities evaluated so far.
struct Walk {
    a: Vec<u32>,
    b: Vec<u32>,
    differ: Vec<usize>,
    tasks: crate::hash::FxMap<usize, f64>,
}

impl Walk {
    fn between(&self, k: usize) -> Vec<u32> {
        let mut p = self.a.clone();
        for &u in &self.differ[..k] {
            p[u] = self.b[u];
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A line of `n` nodes, each with three choices: stop, go on collecting `1/n` of
    /// opacity, or go on collecting `1/n` of task. Opacity and task add up to 1 on every
    /// play that goes to the end, so the hull is one segment, every threshold strictly
    /// inside it has the multiplier 1, and each is met by the final step's bisection.
    fn line(n: u32) -> Transient {
        let mut t = Transient::empty(0);
        for u in 0..n {
            let next: Vec<(u32, f64)> = if u + 1 < n { vec![(u + 1, 1.0)] } else { vec![] };
            t.push_choice(&[], [0.0, 0.0]);
            t.push_choice(&next, [1.0 / n as f64, 0.0]);
            t.push_choice(&next, [0.0, 1.0 / n as f64]);
            t.end_node();
        }
        t
    }

    /// Where the task bound costs nothing, the answer is the deterministic optimum of
    /// the objective alone with the larger task probability, not a mix that meets the
    /// bound with equality: here stopping early and going on cost no opacity, so the
    /// policy that collects all the task is the answer at every threshold.
    #[test]
    fn a_bound_that_costs_nothing_gets_the_dominating_policy() {
        let mut t = Transient::empty(0);
        for u in 0..4u32 {
            let next: Vec<(u32, f64)> = if u + 1 < 4 { vec![(u + 1, 1.0)] } else { vec![] };
            t.push_choice(&[], [0.0, 0.0]);
            t.push_choice(&next, [0.0, 0.0]);
            t.push_choice(&next, [0.0, 0.25]);
            t.end_node();
        }
        let mut f = Frontier::new(&t, 1.0).unwrap();
        let before = f.evaluations;
        for e in [0.0, 0.3, 0.75, 1.0] {
            let s = f.solve(e).unwrap();
            assert_eq!(f.evaluations - before, 1, "threshold {e}: one occupancy, shared by all");
            assert_eq!((s.bound, s.lambda), (0.0, 0.0), "threshold {e}");
            assert_eq!(task(&t, &s.x), 1.0, "threshold {e}");
            let mixed = (0..t.n_nodes()).filter(|&u| t.choices(u).filter(|&c| s.x[c] > 0.0).count() > 1).count();
            assert_eq!(mixed, 0, "threshold {e}: deterministic");
        }
    }

    fn task(t: &Transient, x: &[f64]) -> f64 {
        x.iter().zip(&t.reward).map(|(x, r)| x * r[1]).sum()
    }

    /// A sweep reuses the walk of the final step between the same two vertices, and
    /// each threshold's answer is still the one it gets when solved alone.
    #[test]
    fn sweep_reuses_the_final_walk_and_answers_as_alone() {
        let t = line(8);
        let eps = [0.3, 0.7, 0.3];
        let mut sweep = Frontier::new(&t, 1.0).unwrap();
        let (mut in_sweep, mut alone) = (0, 0);
        for &e in &eps {
            let before = sweep.evaluations;
            let s = sweep.solve(e).unwrap();
            in_sweep += sweep.evaluations - before;
            let mut f = Frontier::new(&t, 1.0).unwrap();
            let before = f.evaluations;
            let one = f.solve(e).unwrap();
            alone += f.evaluations - before;
            assert_eq!(s.x, one.x, "threshold {e}");
            assert_eq!(s.lambda, 1.0, "threshold {e}");
            assert!((s.bound - (1.0 - e)).abs() < 1e-12, "threshold {e}: bound {}", s.bound);
            assert!((task(&t, &s.x) - e).abs() < 1e-12, "threshold {e}: task {}", task(&t, &s.x));
            // Randomized at one node only: two choices of one node have occupancy.
            let mixed = (0..t.n_nodes()).filter(|&u| t.choices(u).filter(|&c| s.x[c] > 0.0).count() > 1).count();
            assert_eq!(mixed, 1, "threshold {e}: {:?}", s.x);
        }
        // Alone, each threshold solves the multiplier's optimum (one round), evaluates
        // both ends of the walk, three bisection steps and the two policies it mixes (8);
        // in the sweep the second shares the optimum, the ends and the first step, and
        // the third repeats the first's walk entirely.
        assert_eq!(alone, 24);
        assert_eq!(in_sweep, 8 + 4 + 2);
    }
}
