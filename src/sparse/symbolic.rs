//! Symbolic LDLᵀ: how many entries the factor of a symmetric matrix will have under a
//! given ordering, counted before any number is computed. An interior-point solve
//! factors its KKT matrix every iteration; a factor that cannot fit the machine must be
//! refused before the solver allocates it, not discovered as an abort.

use crate::limit::{self, Exceeded};

/// The size of `L` in `P A Pᵀ = L D Lᵀ`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FactorSize {
    /// Entries of `L` below the diagonal (all of them, or more than the `stop` asked).
    pub entries: u64,
    /// About `Σ c²` over the columns' counts `c`: the floating-point work of one
    /// factorization. Only meaningful when `complete`.
    pub work: u64,
    /// False when counting stopped early because `entries` passed `stop`.
    pub complete: bool,
}

const NONE: u32 = u32::MAX;

/// Counts the factor of the symmetric `n × n` matrix whose upper triangle is given in
/// CSC (`colptr`, `rowval`; diagonal entries may be present and are ignored), eliminated
/// in the order `order` (`order[k]` is the index eliminated `k`-th). The count walks the
/// elimination tree (Liu's algorithm: one walk per entry of `L`), so it costs what it
/// counts, and it stops as soon as the count passes `stop`.
pub fn ldl_size(colptr: &[usize], rowval: &[usize], order: &[usize], stop: u64) -> Result<FactorSize, Exceeded> {
    let n = order.len();
    if n >= NONE as usize || colptr.len() != n + 1 {
        return Err(Exceeded::memory("the symbolic factorization's index space", n as u64));
    }
    let mut position = Vec::new();
    limit::reserve(&mut position, n, "the symbolic factorization's positions")?;
    position.resize(n, 0u32);
    for (k, &i) in order.iter().enumerate() {
        position[i] = k as u32;
    }
    // The upper triangle of `P A Pᵀ`, by column: an entry of `A` at (r, c) lands in
    // column max(r', c') at row min(r', c').
    let mut start = Vec::new();
    limit::reserve(&mut start, n + 1, "the symbolic factorization's columns")?;
    start.resize(n + 1, 0usize);
    let position = &position;
    let entries = || {
        (0..n).flat_map(move |c| {
            rowval[colptr[c]..colptr[c + 1]].iter().filter(move |&&r| r != c).map(move |&r| {
                let (a, b) = (position[r], position[c]);
                (a.min(b), a.max(b))
            })
        })
    };
    for (_, col) in entries() {
        start[col as usize + 1] += 1;
    }
    for k in 0..n {
        start[k + 1] += start[k];
    }
    let mut rows = Vec::new();
    limit::reserve(&mut rows, start[n], "the symbolic factorization's entries")?;
    rows.resize(start[n], 0u32);
    let mut next = start.clone();
    for (row, col) in entries() {
        rows[next[col as usize]] = row;
        next[col as usize] += 1;
    }
    drop(next);
    // Column `k` of the permuted matrix adds row `k` to every column of `L` on the tree
    // paths from its entries up to `k`; `flag` stops a path where an earlier entry of
    // the same column already went.
    let mut parent = vec![NONE; n];
    let mut flag = vec![NONE; n];
    let mut count = vec![0u64; n];
    let mut total = 0u64;
    for k in 0..n {
        flag[k] = k as u32;
        for &r in &rows[start[k]..start[k + 1]] {
            let mut i = r as usize;
            while flag[i] != k as u32 {
                if parent[i] == NONE {
                    parent[i] = k as u32;
                }
                count[i] += 1;
                total += 1;
                flag[i] = k as u32;
                i = parent[i] as usize;
            }
        }
        if total > stop {
            return Ok(FactorSize { entries: total, work: 0, complete: false });
        }
    }
    let work = count.iter().fold(0u64, |w, &c| w.saturating_add(c.saturating_mul(c)));
    Ok(FactorSize { entries: total, work, complete: true })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The factor's entries by eliminating a dense boolean pattern vertex by vertex.
    fn by_elimination(n: usize, edges: &[(usize, usize)], order: &[usize]) -> u64 {
        let mut adj = vec![vec![false; n]; n];
        for &(a, b) in edges {
            adj[a][b] = true;
            adj[b][a] = true;
        }
        let mut gone = vec![false; n];
        let mut total = 0;
        for &v in order {
            let nbrs: Vec<usize> = (0..n).filter(|&u| u != v && !gone[u] && adj[v][u]).collect();
            total += nbrs.len() as u64;
            for &a in &nbrs {
                for &b in &nbrs {
                    if a != b {
                        adj[a][b] = true;
                    }
                }
            }
            gone[v] = true;
        }
        total
    }

    #[test]
    fn counts_what_elimination_fills_in_and_stops_past_the_limit() {
        let mut rng = Rng::new(7);
        for case in 0..300 {
            let n = 1 + rng.below(24);
            let m = rng.below(3 * n + 1);
            let edges: Vec<(usize, usize)> = (0..m).map(|_| (rng.below(n), rng.below(n))).collect();
            // The upper triangle in CSC, sorted, with the diagonal, as an LDL solver gets it.
            let mut cols: Vec<Vec<usize>> = (0..n).map(|c| vec![c]).collect();
            for &(a, b) in &edges {
                cols[a.max(b)].push(a.min(b));
            }
            let (mut colptr, mut rowval) = (vec![0], Vec::new());
            for c in &mut cols {
                c.sort_unstable();
                c.dedup();
                rowval.extend_from_slice(c);
                colptr.push(rowval.len());
            }
            let mut order: Vec<usize> = (0..n).collect();
            for i in (1..n).rev() {
                order.swap(i, rng.below(i + 1));
            }
            let expected = by_elimination(n, &edges, &order);
            let got = ldl_size(&colptr, &rowval, &order, u64::MAX).unwrap();
            assert_eq!((got.entries, got.complete), (expected, true), "case {case}");
            if expected > 0 {
                let early = ldl_size(&colptr, &rowval, &order, expected - 1).unwrap();
                assert!(!early.complete && early.entries > expected - 1, "case {case}: {early:?}");
            }
        }
    }

    #[test]
    fn an_arrow_fills_in_or_not_by_its_order() {
        // A star: the hub eliminated first joins all its leaves, last it fills nothing.
        let n = 6;
        let colptr: Vec<usize> = (0..=n).map(|c| if c == 0 { 0 } else { 2 * c - 1 }).collect();
        let rowval: Vec<usize> = std::iter::once(0).chain((1..n).flat_map(|c| [0, c])).collect();
        let hub_first: Vec<usize> = (0..n).collect();
        let hub_last: Vec<usize> = (1..n).chain([0]).collect();
        assert_eq!(ldl_size(&colptr, &rowval, &hub_first, u64::MAX).unwrap().entries, 15);
        assert_eq!(ldl_size(&colptr, &rowval, &hub_last, u64::MAX).unwrap().entries, 5);
    }
}
