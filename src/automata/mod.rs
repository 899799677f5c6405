//! Finite automata over dense letter alphabets `0..n_letters`, one file per algorithm
//! (after Spot): [`Dfa`] and [`Nfa`] here, `powerset` (determinization), `epsilon`
//! (determinization with ε-closure, each subset closed by `closure`), `product` (intersection of NFAs) and `minimize`
//! (partition refinement).

pub mod closure;
pub mod epsilon;
pub mod minimize;
pub mod powerset;
pub mod product;

/// A complete DFA with a dense transition table: `delta[q * n_letters + a]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Dfa {
    pub n_letters: u32,
    pub initial: u32,
    pub accepting: Vec<bool>,
    pub delta: Vec<u32>,
}

impl Dfa {
    pub fn n_states(&self) -> usize {
        self.accepting.len()
    }
    #[inline]
    pub fn next(&self, q: u32, letter: u32) -> u32 {
        self.delta[q as usize * self.n_letters as usize + letter as usize]
    }
    /// Runs the DFA on a word from the initial state.
    pub fn run(&self, word: impl IntoIterator<Item = u32>) -> u32 {
        word.into_iter().fold(self.initial, |q, a| self.next(q, a))
    }
    pub fn accepts(&self, word: impl IntoIterator<Item = u32>) -> bool {
        self.accepting[self.run(word) as usize]
    }
}

/// An NFA in CSR form: state `q`'s edges are `edges[edge_start[q]..edge_start[q+1]]`,
/// each `(letter, target)`, sorted and without duplicates.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Nfa {
    pub n_letters: u32,
    pub initial: Vec<u32>,
    pub accepting: Vec<bool>,
    pub edge_start: Vec<u32>,
    pub edges: Vec<(u32, u32)>,
}

impl Nfa {
    pub fn n_states(&self) -> usize {
        self.accepting.len()
    }
    pub fn edges(&self, q: u32) -> &[(u32, u32)] {
        &self.edges[self.edge_start[q as usize] as usize..self.edge_start[q as usize + 1] as usize]
    }
    /// Builds an NFA from per-state edge lists (sorted and deduplicated here).
    pub fn from_lists(n_letters: u32, initial: Vec<u32>, accepting: Vec<bool>, lists: Vec<Vec<(u32, u32)>>) -> Nfa {
        let mut edge_start = Vec::with_capacity(lists.len() + 1);
        let mut edges = Vec::new();
        edge_start.push(0);
        for mut l in lists {
            l.sort_unstable();
            l.dedup();
            edges.extend(l);
            edge_start.push(edges.len() as u32);
        }
        Nfa { n_letters, initial, accepting, edge_start, edges }
    }
    /// Whether the NFA accepts `word` (by simulating the subset of current states).
    pub fn accepts(&self, word: &[u32]) -> bool {
        let mut cur: Vec<u32> = self.initial.clone();
        for &a in word {
            let mut next: Vec<u32> =
                cur.iter().flat_map(|&q| self.edges(q).iter().filter(|e| e.0 == a).map(|e| e.1)).collect();
            next.sort_unstable();
            next.dedup();
            cur = next;
        }
        cur.iter().any(|&q| self.accepting[q as usize])
    }
}
