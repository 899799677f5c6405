//! Determinization with ε-closure: the subset construction for an NFA one of whose
//! letters is the empty word (semantics.md §3b: a move that emits nothing). After reading
//! `w`, the subset holds every state reachable by a run whose output is `w`, ε-moves
//! included (before, between and after the letters of `w`).
//!
//! The resulting DFA keeps the ε letter in its alphabet with the identity as its column,
//! so a consumer that feeds it every move's output, ε included (the product MDP), leaves
//! the state unchanged on a silent move without a special case. Minimization preserves
//! an identity column, so the minimized DFA has it too.
//!
//! The subset construction itself is the one of [`super::powerset`] (with its size
//! limits), which closes each subset with [`super::closure`]. The clock observer never
//! closes anything, so the closure costs nothing in the common case.

use super::powerset::subset_construction;
use super::{Dfa, Nfa};
use crate::limit::{Exceeded, Limits};

/// Determinizes `nfa` whose letter `eps` is the empty word; `accept(subset)` decides
/// which (ε-closed) subsets accept. The empty subset, if reachable, is the rejecting sink.
pub fn determinize_closed(nfa: &Nfa, eps: u32, accept: impl Fn(&[u32]) -> bool) -> Dfa {
    // Without limits only a failed allocation can stop it, and std aborts on those too.
    determinize_closed_within(nfa, eps, accept, Limits::NONE).unwrap_or_else(|e| panic!("{}", e.what))
}

/// [`determinize_closed`], stopped at the size limits as [`super::powerset::determinize_within`] is.
pub fn determinize_closed_within(
    nfa: &Nfa,
    eps: u32,
    accept: impl Fn(&[u32]) -> bool,
    limits: Limits,
) -> Result<Dfa, Exceeded> {
    subset_construction(nfa, Some(eps), accept, limits)
}

/// Ordinary acceptance with ε-closure: some member of the closed subset accepts.
pub fn determinize_closed_nfa(nfa: &Nfa, eps: u32) -> Dfa {
    determinize_closed(nfa, eps, |s| s.iter().any(|&q| nfa.accepting[q as usize]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::automata::minimize::minimize;
    use crate::rng::Rng;

    /// Whether the ε-NFA accepts `word`, by the definition: some run whose non-ε labels
    /// spell `word` ends in an accepting state (a breadth-first search over (state,
    /// position) pairs, written independently of [`close`]).
    fn accepts(nfa: &Nfa, eps: u32, word: &[u32]) -> bool {
        let n = nfa.n_states();
        let mut seen = vec![false; n * (word.len() + 1)];
        let mut queue: Vec<(u32, usize)> = nfa.initial.iter().map(|&q| (q, 0)).collect();
        while let Some((q, i)) = queue.pop() {
            if std::mem::replace(&mut seen[i * n + q as usize], true) {
                continue;
            }
            if i == word.len() && nfa.accepting[q as usize] {
                return true;
            }
            for &(a, t) in nfa.edges(q) {
                if a == eps {
                    queue.push((t, i));
                } else if i < word.len() && a == word[i] {
                    queue.push((t, i + 1));
                }
            }
        }
        false
    }

    #[test]
    fn closure_determinization_accepts_what_the_epsilon_nfa_accepts() {
        let mut rng = Rng::new(13);
        for case in 0..300 {
            let n = 1 + rng.below(7);
            let letters = 2 + rng.below(2) as u32; // the last letter is ε
            let eps = letters - 1;
            let lists: Vec<Vec<(u32, u32)>> = (0..n)
                .map(|_| (0..rng.below(5)).map(|_| (rng.below(letters as usize) as u32, rng.below(n) as u32)).collect())
                .collect();
            let accepting = (0..n).map(|_| rng.below(3) == 0).collect();
            let nfa = Nfa::from_lists(letters, vec![0], accepting, lists);
            let dfa = determinize_closed_nfa(&nfa, eps);
            let min = minimize(&dfa);
            for d in [&dfa, &min] {
                for q in 0..d.n_states() as u32 {
                    assert_eq!(d.next(q, eps), q, "case {case}: the ε column is the identity");
                }
            }
            // Every word of length at most 5 over the real letters.
            let real = letters - 1;
            let mut words: Vec<Vec<u32>> = vec![vec![]];
            let mut frontier = words.clone();
            for _ in 0..5 {
                frontier =
                    frontier.iter().flat_map(|w| (0..real).map(move |a| [w.clone(), vec![a]].concat())).collect();
                words.extend(frontier.iter().cloned());
            }
            for w in &words {
                let want = accepts(&nfa, eps, w);
                assert_eq!(dfa.accepts(w.iter().copied()), want, "case {case}: {w:?}");
                assert_eq!(min.accepts(w.iter().copied()), want, "case {case}: {w:?} (minimized)");
                // ε letters anywhere in the word change nothing.
                let padded: Vec<u32> = w.iter().flat_map(|&a| [eps, a, eps]).collect();
                assert_eq!(min.accepts(padded), want, "case {case}: {w:?} with ε");
            }
        }
    }

    #[test]
    fn a_long_epsilon_chain_is_closed_without_recursion() {
        let n = 200_000u32;
        let lists: Vec<Vec<(u32, u32)>> =
            (0..n).map(|q| if q + 1 < n { vec![(1, q + 1)] } else { vec![(0, q)] }).collect();
        let mut accepting = vec![false; n as usize];
        accepting[n as usize - 1] = true;
        let nfa = Nfa::from_lists(2, vec![0], accepting, lists);
        let dfa = determinize_closed_nfa(&nfa, 1);
        assert!(dfa.accepts([]));
        assert!(dfa.accepts([0, 0]));
    }
}
