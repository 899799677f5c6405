//! The ε-closure of subsets of an NFA one of whose letters is the empty word (semantics.md
//! §3b), applied by the subset construction ([`super::powerset`]) to each subset it makes.

use super::Nfa;

/// The ε-closure of subsets of one NFA: a scratch array of one stamp per NFA state, so
/// that each closure is linear in what it visits. Iterative, so a long ε-chain cannot
/// overflow the stack.
pub(super) struct Closure<'a> {
    nfa: &'a Nfa,
    eps: u32,
    mark: Vec<u32>,
    stamp: u32,
    stack: Vec<u32>,
}

impl<'a> Closure<'a> {
    pub(super) fn new(nfa: &'a Nfa, eps: u32) -> Self {
        Closure { nfa, eps, mark: vec![0; nfa.n_states()], stamp: 0, stack: Vec::new() }
    }

    /// The ε-successors of `q`: its edges labelled `eps` (edges are sorted by letter).
    fn eps_edges(&self, q: u32) -> &'a [(u32, u32)] {
        let e = self.nfa.edges(q);
        let lo = e.partition_point(|x| x.0 < self.eps);
        let hi = lo + e[lo..].partition_point(|x| x.0 == self.eps);
        &e[lo..hi]
    }

    /// Closes `set` under ε-moves in place, then sorts it (duplicates removed).
    pub(super) fn close(&mut self, set: &mut Vec<u32>) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.stamp = 1;
        }
        let stamp = self.stamp;
        self.stack.clear();
        let mut kept = 0;
        for i in 0..set.len() {
            let q = set[i];
            if self.mark[q as usize] != stamp {
                self.mark[q as usize] = stamp;
                set[kept] = q;
                kept += 1;
                self.stack.push(q);
            }
        }
        set.truncate(kept);
        while let Some(q) = self.stack.pop() {
            for &(_, t) in self.eps_edges(q) {
                if self.mark[t as usize] != stamp {
                    self.mark[t as usize] = stamp;
                    set.push(t);
                    self.stack.push(t);
                }
            }
        }
        set.sort_unstable();
    }
}
