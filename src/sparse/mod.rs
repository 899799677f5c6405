//! Sparse linear algebra shared by the stages: grouping by key into CSR form and the
//! one sparse-vector operation every assembly needs, a sparse LU ([`lu`]), certified iterative solves for large
//! components ([`krylov`]), the Markov-chain solves built on them ([`chain`]) and the
//! size of an LDLᵀ factor counted before it is computed ([`symbolic`]).

pub mod chain;
pub mod krylov;
pub mod lu;
pub mod symbolic;

/// The indices `0..keys.len()` grouped by their key (keys are below `n`), in order within
/// each group (a counting sort): where each group starts (`n + 1` entries) and the
/// grouped indices, so group `k` is `out[start[k]..start[k + 1]]`.
pub fn group(n: usize, keys: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let mut start = vec![0u32; n + 1];
    for &k in keys {
        start[k as usize + 1] += 1;
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut next = start.clone();
    let mut out = vec![0u32; keys.len()];
    for (i, &k) in keys.iter().enumerate() {
        out[next[k as usize] as usize] = i as u32;
        next[k as usize] += 1;
    }
    (start, out)
}

/// Sorts `(index, value)` entries by index and adds up the values of equal indices, in
/// place. Used for transition rows by class, LP columns and LU columns alike.
pub fn sum_duplicates<K: Ord + Copy>(v: &mut Vec<(K, f64)>) {
    v.sort_unstable_by_key(|e| e.0);
    let mut out = 0;
    for i in 0..v.len() {
        if out > 0 && v[out - 1].0 == v[i].0 {
            v[out - 1].1 += v[i].1;
        } else {
            v[out] = v[i];
            out += 1;
        }
    }
    v.truncate(out);
}

#[cfg(test)]
mod tests {
    #[test]
    fn groups_by_key_in_order() {
        let (start, out) = super::group(4, &[2, 0, 2, 1, 0]);
        assert_eq!(start, [0, 2, 3, 5, 5]);
        assert_eq!(out, [1, 4, 3, 0, 2]);
    }

    #[test]
    fn merges_equal_indices() {
        let mut v = vec![(3u32, 0.5), (1, 0.25), (3, 0.25), (0, 1.0)];
        super::sum_duplicates(&mut v);
        assert_eq!(v, vec![(0, 1.0), (1, 0.25), (3, 0.75)]);
    }
}
