//! Determinization by the subset construction, building only reachable subsets.
//! Subsets are sorted `u32` vectors interned in a hash map; the acceptance of a subset is
//! a caller's predicate, so the same code serves ordinary NFA acceptance and the
//! "both outcomes present" acceptance of the opaque-observation DFA (semantics.md §3).

use super::{Dfa, Nfa};
use crate::hash::FxMap;

/// Determinizes `nfa`; `accept(subset)` decides which subsets accept. The empty subset,
/// if reachable, becomes the rejecting sink (it must not accept).
pub fn determinize(nfa: &Nfa, accept: impl Fn(&[u32]) -> bool) -> Dfa {
    let k = nfa.n_letters as usize;
    let mut index: FxMap<Box<[u32]>, u32> = FxMap::default();
    let mut subsets: Vec<Box<[u32]>> = Vec::new();
    let mut init = nfa.initial.clone();
    init.sort_unstable();
    init.dedup();
    let init: Box<[u32]> = init.into();
    index.insert(init.clone(), 0);
    subsets.push(init);
    let mut delta: Vec<u32> = Vec::new();
    let mut scratch: Vec<(u32, u32)> = Vec::new();
    let mut i = 0;
    while i < subsets.len() {
        scratch.clear();
        for &q in subsets[i].iter() {
            scratch.extend_from_slice(nfa.edges(q));
        }
        scratch.sort_unstable();
        scratch.dedup();
        let row = delta.len();
        delta.resize(row + k, u32::MAX);
        let mut j = 0;
        while j < scratch.len() {
            let letter = scratch[j].0;
            let e = letter_run_end(&scratch, j);
            let target: Box<[u32]> = scratch[j..e].iter().map(|x| x.1).collect();
            let n = subsets.len() as u32;
            let id = *index.entry(target).or_insert_with_key(|t| {
                subsets.push(t.clone());
                n
            });
            delta[row + letter as usize] = id;
            j = e;
        }
        i += 1;
    }
    finish(nfa.n_letters, subsets, index, delta, accept)
}

/// The end of the run of edges with the letter of `edges[j]` (edges sorted by letter).
#[inline]
pub(super) fn letter_run_end(edges: &[(u32, u32)], j: usize) -> usize {
    let letter = edges[j].0;
    j + edges[j..].iter().take_while(|e| e.0 == letter).count()
}

/// The end of a subset construction: letters with no successor (`u32::MAX` in `delta`)
/// lead to the empty subset, the rejecting sink (its row, if new, loops on itself); then
/// `accept` decides the other subsets.
pub(super) fn finish(
    n_letters: u32,
    mut subsets: Vec<Box<[u32]>>,
    mut index: FxMap<Box<[u32]>, u32>,
    mut delta: Vec<u32>,
    accept: impl Fn(&[u32]) -> bool,
) -> Dfa {
    let k = n_letters as usize;
    if delta.contains(&u32::MAX) {
        let sink = *index.entry(Box::from([])).or_insert_with(|| {
            subsets.push(Box::from([]));
            (subsets.len() - 1) as u32
        });
        if sink as usize * k >= delta.len() {
            delta.resize(delta.len() + k, sink);
        }
        for d in delta.iter_mut() {
            if *d == u32::MAX {
                *d = sink;
            }
        }
    }
    let accepting = subsets.iter().map(|s| !s.is_empty() && accept(s)).collect();
    Dfa { n_letters, initial: 0, accepting, delta }
}

/// Ordinary NFA acceptance: some member accepts.
pub fn determinize_nfa(nfa: &Nfa) -> Dfa {
    determinize(nfa, |s| s.iter().any(|&q| nfa.accepting[q as usize]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_nfa_for_third_last_letter() {
        // Words over {0,1} whose third-to-last letter is 1: 4 NFA states, 8 DFA states.
        let lists = vec![vec![(0, 0), (1, 0), (1, 1)], vec![(0, 2), (1, 2)], vec![(0, 3), (1, 3)], vec![]];
        let nfa = Nfa::from_lists(2, vec![0], vec![false, false, false, true], lists);
        let dfa = determinize_nfa(&nfa);
        assert_eq!(dfa.n_states(), 8);
        for w in 0..64u32 {
            for len in 0..6 {
                let word: Vec<u32> = (0..len).map(|i| (w >> i) & 1).collect();
                assert_eq!(dfa.accepts(word.iter().copied()), nfa.accepts(&word), "{word:?}");
            }
        }
    }
}
