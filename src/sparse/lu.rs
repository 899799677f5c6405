//! Sparse direct solves of `(I − Q) x = b` for one strongly connected component of a
//! policy's Markov chain, by a sparse LU factorization (rsparse, a CSparse port: AMD
//! ordering, partial pivoting), factored once and applied to several right-hand sides.

use rsparse::data::Sprs;

/// `q[a]` lists `(b, prob)`: the chain moves from local state `a` to local state `b`
/// (both inside the component). `transpose` solves `(I − Q)ᵀ x = b` instead (for
/// expected visits). Each vector in `rhs` is overwritten with its solution.
pub fn solve(q: &[Vec<(usize, f64)>], transpose: bool, rhs: &mut [Vec<f64>]) -> Result<(), String> {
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
    let mut x = vec![0.0; k];
    for b in rhs.iter_mut() {
        permute(&num.pinv, b, &mut x);
        rsparse::lsolve(&num.l, &mut x);
        rsparse::usolve(&num.u, &mut x);
        permute(&sym.q, &x, b);
        if b.iter().any(|v| !v.is_finite()) {
            return Err("singular chain: the policy does not stop with probability 1".into());
        }
    }
    Ok(())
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
