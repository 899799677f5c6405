//! Sparse direct solves of `(I − Q) x = b` for one strongly connected component of a
//! policy's Markov chain, by a sparse LU factorization (rsparse, a CSparse port: AMD
//! ordering, partial pivoting), factored once and applied to several right-hand sides.

use rsparse::data::{Nmrc, Sprs, Symb};

/// A factorization of `I − Q` (or its transpose), applied to any number of right-hand
/// sides: dense elimination for small components, sparse LU for the others.
pub enum Factor {
    Dense { k: usize, a: Vec<f64>, perm: Vec<usize> },
    Sparse(Box<(Symb, Nmrc<f64>)>),
}

/// `q[a]` lists `(b, prob)`: the chain moves from local state `a` to local state `b`
/// (both inside the component). `transpose` solves `(I − Q)ᵀ x = b` instead (for
/// expected visits). Each vector in `rhs` is overwritten with its solution.
pub fn solve(q: &[Vec<(usize, f64)>], transpose: bool, rhs: &mut [Vec<f64>]) -> Result<(), String> {
    Factor::new(q, transpose)?.solve(rhs)
}

/// Up to this size a dense elimination beats the sparse ordering and factorization
/// (most components of a policy's chain are this small).
pub const DENSE: usize = 64;

impl Factor {
    pub fn new(q: &[Vec<(usize, f64)>], transpose: bool) -> Result<Factor, String> {
        if q.len() <= DENSE { dense(q, transpose) } else { sparse(q, transpose) }
    }

    pub fn solve(&self, rhs: &mut [Vec<f64>]) -> Result<(), String> {
        match self {
            Factor::Dense { k, a, perm } => {
                let k = *k;
                for b in rhs.iter_mut() {
                    let mut x: Vec<f64> = perm.iter().map(|&p| b[p]).collect();
                    for r in 0..k {
                        let s: f64 = (0..r).map(|j| a[r * k + j] * x[j]).sum();
                        x[r] -= s;
                    }
                    for r in (0..k).rev() {
                        let s: f64 = (r + 1..k).map(|j| a[r * k + j] * x[j]).sum();
                        x[r] = (x[r] - s) / a[r * k + r];
                    }
                    b.copy_from_slice(&x);
                }
            }
            Factor::Sparse(f) => {
                let (sym, num) = &**f;
                let mut x = vec![0.0; num.l.n];
                for b in rhs.iter_mut() {
                    permute(&num.pinv, b, &mut x);
                    rsparse::lsolve(&num.l, &mut x);
                    rsparse::usolve(&num.u, &mut x);
                    permute(&sym.q, &x, b);
                }
            }
        }
        if rhs.iter().flatten().any(|v| !v.is_finite()) {
            return Err("singular chain: the policy does not stop with probability 1".into());
        }
        Ok(())
    }
}

fn sparse(q: &[Vec<(usize, f64)>], transpose: bool) -> Result<Factor, String> {
    let k = q.len();
    // Columns of A = I − Q (or its transpose), as (row, value) lists.
    let mut cols: Vec<Vec<(usize, f64)>> = (0..k).map(|j| vec![(j, 1.0)]).collect();
    for (a, row) in q.iter().enumerate() {
        for &(b, pr) in row {
            let (r, c) = if transpose { (b, a) } else { (a, b) };
            cols[c].push((r, -pr));
        }
    }
    let mut m = Sprs { nzmax: 0, m: k, n: k, p: Vec::with_capacity(k + 1), i: Vec::new(), x: Vec::new() };
    m.p.push(0);
    for col in &mut cols {
        crate::sparse::sum_duplicates(col);
        for &(r, v) in col.iter() {
            m.i.push(r);
            m.x.push(v);
        }
        m.p.push(m.i.len() as isize);
    }
    m.nzmax = m.x.len();
    let mut sym = rsparse::sqr(&m, 1, false);
    let num = rsparse::lu(&m, &mut sym, 1.0)
        .map_err(|e| format!("singular chain (the policy does not stop surely?): {e:?}"))?;
    Ok(Factor::Sparse(Box::new((sym, num))))
}

/// Gaussian elimination with partial pivoting on the dense `I − Q` (or its transpose).
fn dense(q: &[Vec<(usize, f64)>], transpose: bool) -> Result<Factor, String> {
    let k = q.len();
    let mut a = vec![0.0f64; k * k];
    for i in 0..k {
        a[i * k + i] = 1.0;
    }
    for (i, row) in q.iter().enumerate() {
        for &(j, pr) in row {
            let (r, c) = if transpose { (j, i) } else { (i, j) };
            a[r * k + c] -= pr;
        }
    }
    let mut perm: Vec<usize> = (0..k).collect();
    for col in 0..k {
        let piv = (col..k).max_by(|&x, &y| a[x * k + col].abs().total_cmp(&a[y * k + col].abs())).unwrap_or(col);
        if !(a[piv * k + col].abs() > 1e-300) {
            return Err("singular chain (the policy does not stop surely?)".into());
        }
        if piv != col {
            for j in 0..k {
                a.swap(piv * k + j, col * k + j);
            }
            perm.swap(piv, col);
        }
        let d = a[col * k + col];
        for r in col + 1..k {
            let f = a[r * k + col] / d;
            if f != 0.0 {
                a[r * k + col] = f;
                for j in col + 1..k {
                    a[r * k + j] -= f * a[col * k + j];
                }
            }
        }
    }
    Ok(Factor::Dense { k, a, perm })
}

/// `x[p[k]] = b[k]` (the identity when there is no permutation).
fn permute(p: &Option<Vec<isize>>, b: &[f64], x: &mut [f64]) {
    match p {
        Some(p) => p.iter().zip(b).for_each(|(&pk, &bk)| x[pk as usize] = bk),
        None => x.copy_from_slice(b),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The dense and the sparse path agree on a chain just above the dense size.
    #[test]
    fn dense_and_sparse_agree() {
        let k = DENSE + 6;
        let q: Vec<Vec<(usize, f64)>> =
            (0..k).map(|a| vec![((a + 1) % k, 0.6), ((a * 7 + 3) % k, 0.3 * (a % 3) as f64 / 2.0)]).collect();
        for transpose in [false, true] {
            let b: Vec<f64> = (0..k).map(|i| (i % 5) as f64).collect();
            let mut sparse = vec![b.clone()];
            solve(&q, transpose, &mut sparse).unwrap();
            let mut small = vec![b.clone()];
            dense(&q, transpose).unwrap().solve(&mut small).unwrap();
            for i in 0..k {
                assert!((sparse[0][i] - small[0][i]).abs() < 1e-10, "{i}: {} vs {}", sparse[0][i], small[0][i]);
            }
            // And the solution solves the system.
            for (a, row) in q.iter().enumerate().filter(|_| !transpose) {
                let lhs = small[0][a] - row.iter().map(|&(j, p)| p * small[0][j]).sum::<f64>();
                assert!((lhs - b[a]).abs() < 1e-10);
            }
        }
    }

    #[test]
    fn two_state_cycle() {
        // 0 -> 1 with 0.5, 1 -> 0 with 0.5, each stops otherwise: h = r + Q h.
        let q = vec![vec![(1, 0.5)], vec![(0, 0.5)]];
        let mut rhs = vec![vec![1.0, 0.0]];
        solve(&q, false, &mut rhs).unwrap();
        assert!((rhs[0][0] - 4.0 / 3.0).abs() < 1e-12 && (rhs[0][1] - 2.0 / 3.0).abs() < 1e-12);
        let mut rhs = vec![vec![1.0, 0.0]];
        solve(&q, true, &mut rhs).unwrap();
        assert!((rhs[0][0] - 4.0 / 3.0).abs() < 1e-12 && (rhs[0][1] - 2.0 / 3.0).abs() < 1e-12);
    }
}
