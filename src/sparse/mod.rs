//! Sparse linear algebra shared by the stages: the one sparse-vector operation every
//! assembly needs, a sparse LU ([`lu`]), certified iterative solves for large
//! components ([`krylov`]), the Markov-chain solves built on them ([`chain`]) and the
//! size of an LDLᵀ factor counted before it is computed ([`symbolic`]).

pub mod chain;
pub mod krylov;
pub mod lu;
pub mod symbolic;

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
    fn merges_equal_indices() {
        let mut v = vec![(3u32, 0.5), (1, 0.25), (3, 0.25), (0, 1.0)];
        super::sum_duplicates(&mut v);
        assert_eq!(v, vec![(0, 1.0), (1, 0.25), (3, 0.75)]);
    }
}
