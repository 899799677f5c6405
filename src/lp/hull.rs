//! The whole trade-off curve `ε ↦ max {A : Pr(task) ≥ ε}` (`A = s · PH`), exactly.
//!
//! The achievable `(T, A)` points of the quotient's policies form a polygon whose
//! vertices are deterministic policies; the curve is its upper hull between the
//! optimum of the objective alone (`λ = 0`) and the best policy among those of greatest
//! task probability. Between two hull vertices `L`, `R` the multiplier at which their
//! lines `A + λ T` meet is `λ = (A_L − A_R) / (T_R − T_L)`; the optimum of the Lagrangian
//! at that `λ` either lies on the segment `LR` (then `LR` is an edge of the hull) or
//! strictly above it (a new vertex, and both halves are split again). The splitting runs
//! on an explicit stack; each split finds a vertex or an edge, so it ends after
//! `2 · vertices` Lagrangian solves (the same solves [`super::frontier`] makes for one
//! threshold, but all of them).

use super::LpError;
use super::iterate::{self, GAIN};
use super::quotient::Transient;
use crate::control::Cancel;

/// One vertex of the curve.
#[derive(Clone, Debug, PartialEq)]
pub struct Breakpoint {
    /// `Pr(task)` of the vertex's deterministic policy.
    pub task_probability: f64,
    /// Its `PH`.
    pub opacity: f64,
    /// The multipliers `λ` at which it is optimal, `[lambda_lo, lambda_hi]`
    /// (`lambda_hi` is infinite at the greatest task probability).
    pub lambda_lo: f64,
    pub lambda_hi: f64,
}

/// More vertices than this means the splitting has gone wrong (rounding).
const MAX_SPLITS: usize = 100_000;

fn slack(lambda: f64) -> f64 {
    1e3 * GAIN * (1.0 + lambda)
}

/// The curve's vertices in increasing task probability, for the objective `sign · PH`.
/// Every policy iteration asks `cancel` ([`LpError::Cancelled`] once it says so).
pub fn hull(t: &Transient, sign: f64, cancel: &Cancel) -> Result<Vec<Breakpoint>, LpError> {
    let optimize = |w: [f64; 2], policy: &mut [u32], allowed: Option<&[bool]>| {
        iterate::optimize_among(t, w, policy, allowed, None, cancel)
    };
    // Stopping at once is a policy that stops surely: policy iteration starts there.
    let start: Vec<u32> = (0..t.n_nodes())
        .map(|u| {
            let cs = t.choices(u);
            cs.clone().find(|&c| t.succs(c).is_empty()).unwrap_or(cs.start) as u32
        })
        .collect();
    let at = |h: &[[f64; 2]]| {
        let v = h[t.initial as usize];
        (sign * v[0], v[1])
    };
    let mut policy = start.clone();
    let (h, _) = optimize([sign, 0.0], &mut policy, None)?;
    let free = (at(&h), policy.clone());
    // The top end: among the policies of greatest task probability, the best for `A`.
    let mut policy = start;
    let (h, _) = optimize([0.0, 1.0], &mut policy, None)?;
    let tol = slack(0.0);
    let allowed: Vec<bool> = (0..t.n_nodes())
        .flat_map(|u| t.choices(u).map(move |c| (u, c)))
        .map(|(u, c)| iterate::q_value(t, [0.0, 1.0], &h, c) >= h[u][1] - tol)
        .collect();
    let (h, _) = optimize([sign, 0.0], &mut policy, Some(&allowed))?;
    let top = (at(&h), policy);

    // Vertices as ((A, T), policy); `edges` collects the hull's vertices left to right.
    let mut out: Vec<(f64, f64)> = vec![free.0];
    if top.0.1 > free.0.1 + 1e-12 {
        let mut stack = vec![(free, top.clone())];
        let mut splits = 0;
        while let Some((l, r)) = stack.pop() {
            splits += 1;
            if splits > MAX_SPLITS {
                return Err(LpError::Solver("the trade-off curve has too many vertices to split".into()));
            }
            let ((al, tl), (ar, tr)) = (l.0, r.0);
            let lambda = ((al - ar) / (tr - tl)).max(0.0);
            let mut policy = l.1.clone();
            let (h, _) = optimize([sign, lambda], &mut policy, None)?;
            let (av, tv) = at(&h);
            let above = av + lambda * tv > al + lambda * tl + slack(lambda);
            if above && tv > tl + 1e-12 && tv < tr - 1e-12 {
                let v = ((av, tv), policy);
                // Right half first on the stack: the left half is popped (and emitted) first.
                stack.push((v.clone(), r));
                stack.push((l, v));
            } else {
                out.push(r.0);
            }
        }
    }
    // Multiplier ranges: between neighbours, the negated slope.
    let n = out.len();
    let slope = |i: usize| {
        let ((a0, t0), (a1, t1)) = (out[i], out[i + 1]);
        ((a0 - a1) / (t1 - t0)).max(0.0)
    };
    Ok((0..n)
        .map(|i| Breakpoint {
            task_probability: out[i].1,
            opacity: sign * out[i].0,
            lambda_lo: if i == 0 { 0.0 } else { slope(i - 1) },
            lambda_hi: if i + 1 == n { f64::INFINITY } else { slope(i) },
        })
        .collect())
}
