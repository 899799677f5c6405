//! Iterative solves of `(I − Q) x = b` (or its transpose) for one large strongly
//! connected component of a chain that leaks: BiCGSTAB preconditioned by an incomplete
//! LU factorization with no fill (ILU(0)), each answer certified by an error bound.
//!
//! Why: the components of policies on grids with drones are 3- and 4-dimensional
//! lattices (robot cell × drone phases), where a sparse LU fills in nearly densely
//! whatever the ordering (minutes at 10^4 states), while each Krylov step costs a
//! multiplication by the sparse matrix.
//!
//! The certificate: `A = I − Q` is a nonsingular M-matrix (`Q ≥ 0`, rows summing to at
//! most 1, every state leading to a leak), so `A⁻¹ ≥ 0` and `‖A⁻¹‖∞ = ‖A⁻¹ 1‖∞`. With
//! `τ̃` an approximate solution of `A τ = 1` and `ρ = ‖1 − A τ̃‖∞ < 1`,
//! `‖A⁻¹‖∞ ≤ ‖τ̃‖∞ / (1 − ρ)`, and the error of any `x̃` is at most
//! `‖A⁻¹‖∞ · ‖b − A x̃‖∞`. An answer is returned only when that bound is below
//! [`ACCEPT`] times the size of the solution; otherwise `None`, for the exact LU.

/// The largest error accepted, relative to the largest entry of the solution: far below
/// the 1e-6 of every check downstream, and above what rounding leaves on chains whose
/// runs take 10^4 moves to leave (`‖A⁻¹‖∞ ≈ 10^4` times a relative residual of 1e-14).
pub const ACCEPT: f64 = 1e-9;

/// Restarts from the true residual (iterative refinement) after a run stops short.
const RESTARTS: usize = 3;

/// BiCGSTAB steps per solve before giving up (each is two multiplications and two
/// preconditioner solves).
const MAX_STEPS: usize = 2_000;

/// Steps without a better residual after which a run counts as stalled.
const STALL: usize = 100;

/// Why an answer was refused, on stderr under `OPQ_LP_TRACE`.
fn trace(why: impl FnOnce() -> String) {
    if std::env::var_os("OPQ_LP_TRACE").is_some() {
        crate::say!("krylov: {}", why());
    }
}

/// `A = I − Q` (or `I − Qᵀ`) in CSR form, columns sorted, with its ILU(0) factors in
/// the same pattern.
pub struct System {
    start: Vec<usize>,
    col: Vec<u32>,
    val: Vec<f64>,
    /// Index of the diagonal entry of each row.
    diag: Vec<usize>,
    /// ILU(0): `L` (unit, strictly below the diagonal) and `U` in `A`'s pattern.
    lu: Vec<f64>,
    /// `‖A⁻¹‖∞`, bounded once per system.
    inverse_norm: Option<f64>,
}

impl System {
    /// `q[a]` lists `(b, prob)`, moves from local state `a` to `b` (as in [`super::lu`]).
    pub fn new(q: &[Vec<(usize, f64)>], transpose: bool) -> Option<System> {
        let k = q.len();
        let mut rows: Vec<Vec<(u32, f64)>> = (0..k).map(|a| vec![(a as u32, 1.0)]).collect();
        for (a, row) in q.iter().enumerate() {
            for &(b, pr) in row {
                let (r, c) = if transpose { (b, a) } else { (a, b) };
                rows[r].push((c as u32, -pr));
            }
        }
        let mut start = Vec::with_capacity(k + 1);
        start.push(0);
        let (mut col, mut val, mut diag) = (Vec::new(), Vec::new(), Vec::with_capacity(k));
        for (r, row) in rows.iter_mut().enumerate() {
            crate::sparse::sum_duplicates(row);
            for &(c, v) in row.iter() {
                if c as usize == r {
                    diag.push(col.len());
                }
                col.push(c);
                val.push(v);
            }
            start.push(col.len());
        }
        let mut s = System { start, col, val, diag, lu: Vec::new(), inverse_norm: None };
        s.lu = s.ilu0()?;
        Some(s)
    }

    pub fn n(&self) -> usize {
        self.diag.len()
    }

    fn ilu0(&self) -> Option<Vec<f64>> {
        let n = self.n();
        let mut lu = self.val.clone();
        // Where each column of the current row sits, for the eliminations.
        let mut pos = vec![usize::MAX; n];
        for i in 0..n {
            let row = self.start[i]..self.start[i + 1];
            for e in row.clone() {
                pos[self.col[e] as usize] = e;
            }
            for e in self.start[i]..self.diag[i] {
                let k = self.col[e] as usize;
                let f = lu[e] / lu[self.diag[k]];
                lu[e] = f;
                for g in self.diag[k] + 1..self.start[k + 1] {
                    let j = pos[self.col[g] as usize];
                    if j != usize::MAX {
                        lu[j] -= f * lu[g];
                    }
                }
            }
            for e in row {
                pos[self.col[e] as usize] = usize::MAX;
            }
            if !(lu[self.diag[i]].abs() > 1e-300) || !lu[self.diag[i]].is_finite() {
                return None;
            }
        }
        Some(lu)
    }

    /// `y = A x`.
    fn apply(&self, x: &[f64], y: &mut [f64]) {
        for (i, yi) in y.iter_mut().enumerate() {
            *yi = (self.start[i]..self.start[i + 1]).map(|e| self.val[e] * x[self.col[e] as usize]).sum();
        }
    }

    /// `z = (LU)⁻¹ r`.
    fn precondition(&self, r: &[f64], z: &mut [f64]) {
        let n = self.n();
        for i in 0..n {
            let s: f64 = (self.start[i]..self.diag[i]).map(|e| self.lu[e] * z[self.col[e] as usize]).sum();
            z[i] = r[i] - s;
        }
        for i in (0..n).rev() {
            let s: f64 = (self.diag[i] + 1..self.start[i + 1]).map(|e| self.lu[e] * z[self.col[e] as usize]).sum();
            z[i] = (z[i] - s) / self.lu[self.diag[i]];
        }
    }

    /// `‖b − A x‖∞`.
    fn residual(&self, b: &[f64], x: &[f64], scratch: &mut [f64]) -> f64 {
        self.apply(x, scratch);
        b.iter().zip(scratch.iter()).fold(0.0f64, |m, (bi, ai)| m.max((bi - ai).abs()))
    }

    /// Iterative refinement of `x` for `A x = b`, at most `rounds` corrections: the
    /// recurrence's residual drifts from the true one, so each correction is solved for
    /// from the true residual, and kept only while the true residual falls.
    fn refine(&self, b: &[f64], mut x: Vec<f64>, goal: f64, rounds: usize, scratch: &mut [f64]) -> Vec<f64> {
        let mut res = self.residual(b, &x, scratch);
        for _ in 0..rounds {
            if res <= goal {
                break;
            }
            let r: Vec<f64> = b.iter().zip(scratch.iter()).map(|(bi, ai)| bi - ai).collect();
            let d = self.bicgstab(&r, goal);
            let better: Vec<f64> = x.iter().zip(&d).map(|(a, b)| a + b).collect();
            let res2 = self.residual(b, &better, scratch);
            if !(res2 < res) {
                break;
            }
            (x, res) = (better, res2);
        }
        x
    }

    /// BiCGSTAB from `x = 0` until the residual is below `goal` (or it stalls).
    fn bicgstab(&self, b: &[f64], goal: f64) -> Vec<f64> {
        self.bicgstab_from(b, vec![0.0; self.n()], goal)
    }

    /// [`Self::bicgstab`] from the guess `x` (from `0`, the residual is `b` itself).
    fn bicgstab_from(&self, b: &[f64], mut x: Vec<f64>, goal: f64) -> Vec<f64> {
        let n = self.n();
        let dot = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
        let mut r = b.to_vec();
        if x.iter().any(|&v| v != 0.0) {
            let mut ax = vec![0.0; n];
            self.apply(&x, &mut ax);
            r.iter_mut().zip(&ax).for_each(|(ri, ai)| *ri -= ai);
        }
        let r0 = r.clone();
        let (mut rho, mut alpha, mut omega) = (1.0, 1.0, 1.0);
        let (mut v, mut p) = (vec![0.0; n], vec![0.0; n]);
        let (mut ph, mut sh, mut s, mut t) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        // The best residual so far and when: a run that stops improving is given up.
        let (mut best, mut best_step) = (f64::INFINITY, 0);
        for step in 0..MAX_STEPS {
            let size = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if size < best {
                (best, best_step) = (size, step);
            } else if step - best_step > STALL {
                break;
            }
            let rho1 = dot(&r0, &r);
            if rho1 == 0.0 || !rho1.is_finite() {
                break;
            }
            let beta = (rho1 / rho) * (alpha / omega);
            for i in 0..n {
                p[i] = r[i] + beta * (p[i] - omega * v[i]);
            }
            self.precondition(&p, &mut ph);
            self.apply(&ph, &mut v);
            let rv = dot(&r0, &v);
            if rv == 0.0 || !rv.is_finite() {
                break;
            }
            alpha = rho1 / rv;
            for i in 0..n {
                s[i] = r[i] - alpha * v[i];
            }
            if s.iter().fold(0.0f64, |m, v| m.max(v.abs())) <= goal {
                for i in 0..n {
                    x[i] += alpha * ph[i];
                }
                break;
            }
            self.precondition(&s, &mut sh);
            self.apply(&sh, &mut t);
            let tt = dot(&t, &t);
            if tt == 0.0 || !tt.is_finite() {
                break;
            }
            omega = dot(&t, &s) / tt;
            for i in 0..n {
                x[i] += alpha * ph[i] + omega * sh[i];
                r[i] = s[i] - omega * t[i];
            }
            rho = rho1;
            if r.iter().fold(0.0f64, |m, v| m.max(v.abs())) <= goal || omega == 0.0 {
                break;
            }
        }
        x
    }

    /// A bound on `‖A⁻¹‖∞` (see the module comment), or `None` if it cannot be shown.
    fn inverse_norm(&mut self) -> Option<f64> {
        if self.inverse_norm.is_none() {
            let ones = vec![1.0; self.n()];
            let tau = self.bicgstab(&ones, 1e-9);
            let mut scratch = vec![0.0; self.n()];
            let rho = self.residual(&ones, &tau, &mut scratch);
            let top = tau.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if !(rho < 0.5) || !top.is_finite() {
                trace(|| format!("‖A⁻¹‖∞ not bounded on {} states: ρ = {rho:e}, ‖τ̃‖∞ = {top:e}", self.n()));
                return None;
            }
            self.inverse_norm = Some(top / (1.0 - rho));
        }
        self.inverse_norm
    }

    /// Solves `A x = b` for each vector in `rhs` in place; `false` (with `rhs` as it
    /// was) when some answer cannot be certified to [`ACCEPT`].
    pub fn solve(&mut self, rhs: &mut [Vec<f64>]) -> bool {
        let Some(norm) = self.inverse_norm() else {
            return false;
        };
        self.solve_bounded(rhs, norm, false)
    }

    /// [`Self::solve`] with the error bounded by `norm` times the residual's sup norm,
    /// or (`l1`) its sum: for the transpose `Aᵀ`, `‖A⁻ᵀ‖₁ = ‖A⁻¹‖∞` is the expected
    /// time to leave from the worst state, where `‖A⁻ᵀ‖∞` sums the visits from every
    /// state and grows with the component (visits from one entry are far smaller).
    fn solve_bounded(&self, rhs: &mut [Vec<f64>], norm: f64, l1: bool) -> bool {
        let mut out = Vec::with_capacity(rhs.len());
        let mut scratch = vec![0.0; self.n()];
        for b in rhs.iter() {
            let size = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if size == 0.0 {
                out.push(vec![0.0; b.len()]);
                continue;
            }
            // The solution is at least `size / ‖A‖∞ ≥ size / 2` in size, so this
            // residual shows half the error accepted.
            let goal = 0.25 * ACCEPT * size / norm / if l1 { self.n() as f64 } else { 1.0 };
            let x = self.refine(b, self.bicgstab(b, goal), goal, RESTARTS, &mut scratch);
            // `scratch` may hold a rejected correction's product: recompute `A x`.
            let res = self.residual(b, &x, &mut scratch);
            let top = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let err = norm * if l1 { scratch.iter().zip(b).map(|(ai, bi)| (bi - ai).abs()).sum() } else { res };
            if !(err <= ACCEPT * top)
                && let Some(better) = self.refine_extended(b, &x, norm, l1, ACCEPT)
            {
                out.push(better);
                continue;
            }
            if !(err <= ACCEPT * top) {
                trace(|| {
                    format!(
                        "not certified on {} states (transpose {l1}): bound {err:e} > {ACCEPT:e} · {top:e}, ‖A⁻¹‖∞ ≤ {norm:e}, residual {res:e} (goal {goal:e})",
                        self.n()
                    )
                });
                return false;
            }
            out.push(x);
        }
        for (b, x) in rhs.iter_mut().zip(out) {
            *b = x;
        }
        true
    }
}

/// `a + b` as a rounded sum and its exact error.
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

impl System {
    /// Iterative refinement with the residual computed in double-double and `x` kept as
    /// a pair of doubles, from `x`: for a component whose runs take long to leave
    /// (`‖A⁻¹‖∞` of 10^5 and more, where a policy stops with a tiny probability), the
    /// error bound `‖A⁻¹‖∞ · ‖b − A x̃‖` needs a residual below what a residual rounded
    /// to doubles can show (`ε ‖A‖ ‖x‖`). The bound counts the double-double
    /// residual's own rounding and the final rounding of `x`. `Some` once it is below
    /// `accept` times the size of the iterate it bounds: the size of the starting `x`
    /// says nothing (a BiCGSTAB run that diverged hands over entries of 10^19), while
    /// an error below `accept · ‖x̃‖∞` proves `‖x‖∞ ≥ (1 − accept) ‖x̃‖∞`.
    fn refine_extended(&self, b: &[f64], x: &[f64], norm: f64, l1: bool, accept: f64) -> Option<Vec<f64>> {
        const STEPS: usize = 12;
        let n = self.n();
        let (mut hi, mut lo) = (x.to_vec(), vec![0.0; n]);
        let mut r = vec![0.0; n];
        let mut best: Option<(f64, Vec<f64>)> = None;
        for _ in 0..STEPS {
            let mut size = 0.0f64;
            for (i, ri) in r.iter_mut().enumerate() {
                let (mut acc, mut tail) = (b[i], 0.0f64);
                let mut magnitude = b[i].abs();
                let row = self.start[i]..self.start[i + 1];
                for e in row.clone() {
                    let (a, j) = (self.val[e], self.col[e] as usize);
                    let p = a * hi[j];
                    let pe = a.mul_add(hi[j], -p);
                    let (s, se) = two_sum(acc, -p);
                    acc = s;
                    tail += se - pe - a * lo[j];
                    magnitude += a.abs() * (hi[j].abs() + lo[j].abs());
                }
                *ri = acc + tail;
                // What the double-double sum may have lost, generously.
                let lost =
                    4.0 * (row.len() + 4) as f64 * f64::EPSILON * f64::EPSILON * magnitude + f64::EPSILON * ri.abs();
                size = if l1 { size + ri.abs() + lost } else { size.max(ri.abs() + lost) };
            }
            let top = hi.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            // Rounding `hi + lo` to doubles moves each entry by at most `ε |x|`.
            let err = norm * size + f64::EPSILON * top;
            if !err.is_finite() {
                return None;
            }
            let want = accept * top;
            // Certified at `want`; going on to far below it (while it still improves)
            // costs little and leaves the answer as close as the doubles can hold it.
            if err <= want {
                let x: Vec<f64> = hi.iter().zip(&lo).map(|(h, l)| h + l).collect();
                if err <= 1e-6 * want || best.as_ref().is_some_and(|b: &(f64, Vec<f64>)| !(err < 0.5 * b.0)) {
                    return Some(best.filter(|b| b.0 < err).map_or(x, |b| b.1));
                }
                best = Some((err, x));
            }
            let rtop = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let d = self.bicgstab(&r, 1e-6 * rtop);
            for i in 0..n {
                let (s, e) = two_sum(hi[i], d[i]);
                let (s2, e2) = two_sum(s, lo[i] + e);
                (hi[i], lo[i]) = (s2, e2);
            }
        }
        best.map(|b| b.1)
    }
}

/// A warm-started solve of `(I − Q) x = b` for each vector of `rhs` in place, from the
/// guesses `start` (a policy-iteration round changes few rows, so the last round's
/// values are close), each answer with its proven error: `‖x̃ − x‖∞ ≤ ‖A⁻¹‖∞ ·
/// ‖b − A x̃‖∞`, `‖A⁻¹‖∞` bounded as above from `tau`, the last `τ̃` (updated). Each run
/// aims at an error of `target · max(1, ‖x̃‖∞)`; the caller judges the errors (they
/// are absolute). `None` (with `rhs` untouched) when `‖A⁻¹‖∞` cannot be bounded or an
/// error is not below [`ACCEPT`] of `max(1, ‖x̃‖∞)`.
pub fn solve_warm(
    q: &[Vec<(usize, f64)>],
    rhs: &mut [Vec<f64>],
    start: &[Vec<f64>],
    tau: &mut [f64],
    target: f64,
) -> Option<Vec<f64>> {
    let a = System::new(q, false)?;
    let n = a.n();
    let mut scratch = vec![0.0; n];
    let ones = vec![1.0; n];
    let top = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    // `‖A⁻¹‖∞` needs `ρ < 1` only (the bound is within `1/(1 − ρ)` of `‖τ̃‖∞`).
    let mut t = a.bicgstab_from(&ones, tau.to_vec(), 1e-6);
    let mut rho = a.residual(&ones, &t, &mut scratch);
    if !(rho < 0.5) {
        t = a.bicgstab(&ones, 1e-9);
        rho = a.residual(&ones, &t, &mut scratch);
    }
    let norm = top(&t) / (1.0 - rho);
    if !(rho < 0.5) || !norm.is_finite() {
        trace(|| format!("‖A⁻¹‖∞ not bounded on {n} states (warm): ρ = {rho:e}"));
        return None;
    }
    tau.copy_from_slice(&t);
    let mut out = Vec::with_capacity(rhs.len());
    for (b, x0) in rhs.iter().zip(start) {
        let size = top(b).max(0.5 * top(x0)).max(1.0);
        let goal = target * size / norm;
        let x = a.refine(b, x0.clone(), goal, RESTARTS + 1, &mut scratch);
        let res = a.residual(b, &x, &mut scratch);
        let err = norm * res;
        if !(err <= ACCEPT * top(&x).max(1.0)) {
            trace(|| format!("not certified on {n} states (warm): bound {err:e}, ‖A⁻¹‖∞ ≤ {norm:e}"));
            return None;
        }
        out.push((x, err));
    }
    let mut errs = Vec::with_capacity(out.len());
    for (b, (x, err)) in rhs.iter_mut().zip(out) {
        *b = x;
        errs.push(err);
    }
    Some(errs)
}

/// [`solve`] with the bound on `‖A⁻¹‖∞` in `norm`, computed here unless another solve
/// of the same component (the values and the visits of one chain, on two threads) has
/// computed it already: it is the one iterative solve both certificates share, and is
/// the same bit for bit whoever computes it.
pub fn solve_sharing(
    q: &[Vec<(usize, f64)>],
    transpose: bool,
    rhs: &mut [Vec<f64>],
    norm: &std::sync::OnceLock<Option<f64>>,
) -> bool {
    if !transpose {
        let Some(mut a) = System::new(q, false) else {
            return false;
        };
        let Some(norm) = *norm.get_or_init(|| a.inverse_norm()) else {
            return false;
        };
        return a.solve_bounded(rhs, norm, false);
    }
    let Some(norm) = *norm.get_or_init(|| System::new(q, false).and_then(|mut a| a.inverse_norm())) else {
        return false;
    };
    System::new(q, true).is_some_and(|at| at.solve_bounded(rhs, norm, true))
}

/// Solves `(I − Q) x = b` (or the transpose) for each vector of `rhs` in place,
/// certified as above; `false` (with `rhs` untouched) when it cannot.
pub fn solve(q: &[Vec<(usize, f64)>], transpose: bool, rhs: &mut [Vec<f64>]) -> bool {
    let Some(mut a) = System::new(q, false) else {
        return false;
    };
    if !transpose {
        return a.solve(rhs);
    }
    let Some(norm) = a.inverse_norm() else {
        return false;
    };
    System::new(q, true).is_some_and(|at| at.solve_bounded(rhs, norm, true))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2-D lattice walk that leaks at the border: the kind of component whose LU fills.
    fn lattice(w: usize) -> Vec<Vec<(usize, f64)>> {
        let id = |r: usize, c: usize| r * w + c;
        (0..w * w)
            .map(|a| {
                let (r, c) = (a / w, a % w);
                let mut row = Vec::new();
                if r + 1 < w {
                    row.push((id(r + 1, c), 0.3));
                }
                if r > 0 {
                    row.push((id(r - 1, c), 0.2));
                }
                if c + 1 < w {
                    row.push((id(r, c + 1), 0.25));
                }
                if c > 0 {
                    row.push((id(r, c - 1), 0.2));
                }
                row
            })
            .collect()
    }

    /// The certified iterative answer agrees with the sparse LU's, both ways round.
    #[test]
    fn agrees_with_the_lu() {
        let q = lattice(30);
        for transpose in [false, true] {
            let b: Vec<f64> = (0..q.len()).map(|i| ((i * 7) % 11) as f64 - 3.0).collect();
            let mut it = vec![b.clone()];
            assert!(solve(&q, transpose, &mut it), "certified");
            let mut lu = vec![b];
            crate::sparse::lu::solve(&q, transpose, &mut lu).unwrap();
            let top = lu[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..q.len() {
                assert!((it[0][i] - lu[0][i]).abs() <= 1e-9 * top, "{i}: {} vs {}", it[0][i], lu[0][i]);
            }
        }
    }

    /// A walk that leaks 1e-6 per move (runs take 10^6 moves to leave, as where a
    /// lifted policy stops with a tiny probability): the visits are certified through
    /// the double-double refinement, and agree with the LU's.
    #[test]
    fn certifies_visits_on_a_chain_that_takes_long_to_leave() {
        let q: Vec<Vec<(usize, f64)>> = lattice(25)
            .into_iter()
            .enumerate()
            .map(|(a, mut row)| {
                let sum: f64 = row.iter().map(|e| e.1).sum();
                row.iter_mut().for_each(|e| e.1 *= 0.9 * (1.0 - 1e-6) / sum);
                row.push((a, 0.1 * (1.0 - 1e-6)));
                row
            })
            .collect();
        let mut b = vec![0.0; q.len()];
        b[0] = 1.0;
        let mut it = vec![b.clone()];
        assert!(solve(&q, true, &mut it), "certified");
        let mut lu = vec![b];
        crate::sparse::lu::solve(&q, true, &mut lu).unwrap();
        let top = lu[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(top > 1e3, "the runs stay long: {top}");
        for i in 0..q.len() {
            assert!((it[0][i] - lu[0][i]).abs() <= 1e-8 * top, "{i}: {} vs {}", it[0][i], lu[0][i]);
        }
    }

    /// Refinement that starts from a diverged iterate (entries of 10^19, as a BiCGSTAB
    /// run on a badly conditioned component hands over) is certified against the size
    /// of what it returns, not of where it started: a bound relative to 10^19 would
    /// accept answers wrong by hundreds.
    #[test]
    fn refinement_from_a_diverged_start_is_certified_against_its_answer() {
        let q = lattice(20);
        let b: Vec<f64> = (0..q.len()).map(|i| ((i * 5) % 7) as f64 / 7.0).collect();
        let mut lu = vec![b.clone()];
        crate::sparse::lu::solve(&q, false, &mut lu).unwrap();
        let top = lu[0].iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut a = System::new(&q, false).unwrap();
        let norm = a.inverse_norm().unwrap();
        let garbage: Vec<f64> = (0..q.len()).map(|i| 1e19 * (((i * 13) % 17) as f64 - 8.0)).collect();
        if let Some(x) = a.refine_extended(&b, &garbage, norm, false, ACCEPT) {
            for i in 0..q.len() {
                assert!((x[i] - lu[0][i]).abs() <= 2.0 * ACCEPT * top, "{i}: {} vs {}", x[i], lu[0][i]);
            }
        }
    }

    /// A chain that barely leaks cannot be certified to the bound: `false`, untouched.
    #[test]
    fn refuses_what_it_cannot_certify() {
        let k = 200;
        // A ring that leaks 1e-15 per step: ‖A⁻¹‖ is about 1e15.
        let q: Vec<Vec<(usize, f64)>> = (0..k).map(|a| vec![((a + 1) % k, 1.0 - 1e-15)]).collect();
        let mut rhs = vec![vec![1.0; k]];
        assert!(!solve(&q, false, &mut rhs));
        assert_eq!(rhs[0], vec![1.0; k]);
    }
}
