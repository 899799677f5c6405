//! A direct evaluator of LTLf on a finite, non-empty trace, written from the definitions
//! of De Giacomo and Vardi (semantics.md §2) and sharing nothing with the DFA
//! construction. It is the independent judge of the property tests and of `opq simulate`.
//!
//! Each subformula is evaluated at every position, from the last position back, so the
//! cost is `O(|φ| · n)`.

use crate::syntax::ast::{Formula, FormulaKind};

/// Whether `trace` (positions `0..len`) satisfies `f` at position 0. `holds(i, atom)`
/// tells whether the atom is true at position `i`. The empty trace satisfies nothing.
pub fn satisfies(f: &Formula, len: usize, holds: &dyn Fn(usize, &str) -> bool) -> bool {
    len > 0 && values(f, len, holds)[0]
}

/// The truth value of `f` at each position of the trace.
pub fn values(f: &Formula, n: usize, holds: &dyn Fn(usize, &str) -> bool) -> Vec<bool> {
    use FormulaKind::*;
    match &f.kind {
        True => vec![true; n],
        False => vec![false; n],
        // last: the position has no successor.
        Last => (0..n).map(|i| i + 1 == n).collect(),
        Atom(a) => (0..n).map(|i| holds(i, a)).collect(),
        Not(x) => values(x, n, holds).into_iter().map(|b| !b).collect(),
        // X φ: there is a next position and φ holds there.
        Next(x) => {
            let v = values(x, n, holds);
            (0..n).map(|i| i + 1 < n && v[i + 1]).collect()
        }
        // WX φ: if there is a next position, φ holds there.
        WeakNext(x) => {
            let v = values(x, n, holds);
            (0..n).map(|i| i + 1 >= n || v[i + 1]).collect()
        }
        // F φ: φ at some j ≥ i.
        Eventually(x) => {
            let v = values(x, n, holds);
            let mut out = vec![false; n];
            let mut any = false;
            for i in (0..n).rev() {
                any |= v[i];
                out[i] = any;
            }
            out
        }
        // G φ: φ at every j ≥ i.
        Always(x) => {
            let v = values(x, n, holds);
            let mut out = vec![false; n];
            let mut all = true;
            for i in (0..n).rev() {
                all &= v[i];
                out[i] = all;
            }
            out
        }
        And(a, b) => zip(values(a, n, holds), values(b, n, holds), |x, y| x && y),
        Or(a, b) => zip(values(a, n, holds), values(b, n, holds), |x, y| x || y),
        Implies(a, b) => zip(values(a, n, holds), values(b, n, holds), |x, y| !x || y),
        Iff(a, b) => zip(values(a, n, holds), values(b, n, holds), |x, y| x == y),
        // a U b: b at some j ≥ i, a at every k with i ≤ k < j.
        Until(a, b) => {
            let (va, vb) = (values(a, n, holds), values(b, n, holds));
            let mut out = vec![false; n];
            let mut later = false;
            for i in (0..n).rev() {
                later = vb[i] || (va[i] && later);
                out[i] = later;
            }
            out
        }
        // a R b: for every j ≥ i, b holds at j unless a held at some k with i ≤ k < j.
        Release(a, b) => {
            let (va, vb) = (values(a, n, holds), values(b, n, holds));
            let mut out = vec![false; n];
            let mut later = true; // beyond the end, R holds vacuously
            for i in (0..n).rev() {
                later = vb[i] && (va[i] || later);
                out[i] = later;
            }
            out
        }
    }
}

fn zip(a: Vec<bool>, b: Vec<bool>, f: impl Fn(bool, bool) -> bool) -> Vec<bool> {
    a.into_iter().zip(b).map(|(x, y)| f(x, y)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::parse_formula;

    fn sat(f: &str, trace: &[&[&str]]) -> bool {
        let f = parse_formula(f).unwrap();
        satisfies(&f, trace.len(), &|i, a| trace[i].contains(&a))
    }

    #[test]
    fn definitions_on_small_traces() {
        assert!(sat("F a", &[&[], &["a"]]));
        assert!(!sat("X a", &[&["a"]]), "strong next is false at the last position");
        assert!(sat("WX false", &[&[]]), "weak next is true at the last position");
        assert!(sat("last", &[&[]]));
        assert!(!sat("last", &[&[], &[]]));
        assert!(sat("a U b", &[&["a"], &["a"], &["b"]]));
        assert!(!sat("a U b", &[&["a"], &["a"]]));
        assert!(sat("a R b", &[&["b"], &["b"]]), "release holds if b holds to the end");
        assert!(sat("G (a -> F b)", &[&["a"], &[], &["b"]]));
        assert!(!sat("G (a -> F b)", &[&["a"], &["b"], &["a"]]));
    }
}
