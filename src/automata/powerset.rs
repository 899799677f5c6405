//! Determinization by the subset construction, building only reachable subsets.
//! Subsets are sorted `u32` vectors interned in a hash map; the acceptance of a subset is
//! a caller's predicate, so the same code serves ordinary NFA acceptance and the
//! "both outcomes present" acceptance of the opaque-observation DFA (semantics.md §3).

use super::{Dfa, Nfa};
use crate::hash::FxMap;
use crate::limit::{Exceeded, Limits, reserve};

/// Determinizes `nfa`; `accept(subset)` decides which subsets accept. The empty subset,
/// if reachable, becomes the rejecting sink (it must not accept).
pub fn determinize(nfa: &Nfa, accept: impl Fn(&[u32]) -> bool) -> Dfa {
    // Without limits only a failed allocation can stop it, and std aborts on those too.
    determinize_within(nfa, accept, Limits::NONE).unwrap_or_else(|e| panic!("{}", e.what))
}

/// [`determinize`], stopped as soon as the subsets number more than `limits.max_states`
/// or the transition table or the subsets' members more than `limits.max_entries()`
/// (its size cannot be known before it is built). Tables grow by fallible reservation.
pub fn determinize_within(nfa: &Nfa, accept: impl Fn(&[u32]) -> bool, limits: Limits) -> Result<Dfa, Exceeded> {
    subset_construction(nfa, None, accept, limits)
}

/// The subset construction, with ε-closure when `eps` names the letter that is the empty
/// word (semantics.md §3b; see [`super::epsilon`]): every subset is then closed under
/// ε-moves and the ε column of each row is the identity. One routine for both, so the
/// size limits hold for every observer.
pub(super) fn subset_construction(
    nfa: &Nfa,
    eps: Option<u32>,
    accept: impl Fn(&[u32]) -> bool,
    limits: Limits,
) -> Result<Dfa, Exceeded> {
    const WHAT: &str = "the subset construction of the opaque-observation DFA";
    let k = nfa.n_letters as usize;
    let (max_states, max_entries) = (limits.max_states, limits.max_entries());
    let mut closure = eps.map(|e| super::epsilon::Closure::new(nfa, e));
    let mut members = 0usize;
    let mut index: FxMap<Box<[u32]>, u32> = FxMap::default();
    let mut subsets: Vec<Box<[u32]>> = Vec::new();
    let mut init = nfa.initial.clone();
    init.sort_unstable();
    init.dedup();
    if let Some(c) = closure.as_mut() {
        c.close(&mut init);
    }
    let init: Box<[u32]> = init.into();
    index.insert(init.clone(), 0);
    subsets.push(init);
    let mut delta: Vec<u32> = Vec::new();
    let mut scratch: Vec<(u32, u32)> = Vec::new();
    let mut target: Vec<u32> = Vec::new();
    let mut i = 0;
    while i < subsets.len() {
        scratch.clear();
        for &q in subsets[i].iter() {
            let edges = nfa.edges(q);
            match eps {
                None => scratch.extend_from_slice(edges),
                Some(e) => scratch.extend(edges.iter().filter(|x| x.0 != e)),
            }
        }
        scratch.sort_unstable();
        scratch.dedup();
        let row = delta.len();
        if row + k > max_entries {
            return Err(Exceeded::entries(format!("{WHAT} (its transition table)"), (row + k) as u64, max_entries));
        }
        reserve(&mut delta, k, WHAT)?;
        delta.resize(row + k, u32::MAX);
        if let Some(e) = eps {
            delta[row + e as usize] = i as u32;
        }
        let mut j = 0;
        while j < scratch.len() {
            let letter = scratch[j].0;
            let e = letter_run_end(&scratch, j);
            target.clear();
            target.extend(scratch[j..e].iter().map(|x| x.1));
            if let Some(c) = closure.as_mut() {
                c.close(&mut target);
            }
            let n = subsets.len() as u32;
            let id = match index.get(target.as_slice()) {
                Some(&id) => id,
                None => {
                    if subsets.len() >= max_states {
                        return Err(Exceeded::states(WHAT, subsets.len() as u64 + 1, max_states, false));
                    }
                    members += target.len();
                    if members > max_entries {
                        return Err(Exceeded::entries(
                            format!("{WHAT} (its subsets' members)"),
                            members as u64,
                            max_entries,
                        ));
                    }
                    reserve(&mut subsets, 1, WHAT)?;
                    let b: Box<[u32]> = target.as_slice().into();
                    subsets.push(b.clone());
                    index.insert(b, n);
                    n
                }
            };
            delta[row + letter as usize] = id;
            j = e;
        }
        i += 1;
    }
    Ok(finish(nfa.n_letters, subsets, index, delta, accept))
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
fn finish(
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
