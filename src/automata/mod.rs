//! Finite automata over dense letter alphabets `0..n_letters`, one file per algorithm
//! (after Spot): [`Dfa`], [`SparseDfa`] (rows without the letters to the sink) and
//! [`Nfa`] here, `powerset` (determinization), `epsilon` (determinization with
//! ε-closure, each subset closed by `closure`), `product` (intersection of NFAs) and
//! `minimize` (partition refinement).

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

/// A complete DFA that lists, per state, only the letters that do not lead to its
/// rejecting sink (a state that loops on every letter), in increasing order. The
/// opaque-observation DFA is mostly that sink: a subset of pairs moves on a few of the
/// observations, so its dense table would be mostly copies of one number.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SparseDfa {
    pub n_letters: u32,
    pub initial: u32,
    pub accepting: Vec<bool>,
    /// Where every letter a row leaves out leads (`u32::MAX` if there is no sink: then
    /// every row lists every letter).
    pub sink: u32,
    row_start: Vec<u32>,
    row: Vec<(u32, u32)>,
}

impl SparseDfa {
    /// `rows[q]` lists `(letter, target)` for every letter of `q` that does not lead to
    /// `sink`, letters increasing.
    pub fn from_rows(n_letters: u32, initial: u32, accepting: Vec<bool>, sink: u32, rows: &[Vec<(u32, u32)>]) -> Self {
        let mut d = SparseDfa { n_letters, initial, accepting, sink, row_start: vec![0], row: Vec::new() };
        for r in rows {
            d.push_row(r.iter().copied());
        }
        d
    }
    pub(super) fn push_row(&mut self, entries: impl IntoIterator<Item = (u32, u32)>) {
        self.row.extend(entries);
        self.row_start.push(self.row.len() as u32);
    }
    pub fn n_states(&self) -> usize {
        self.accepting.len()
    }
    /// The letters of `q` that do not lead to the sink, with their targets.
    pub fn row(&self, q: u32) -> &[(u32, u32)] {
        &self.row[self.row_start[q as usize] as usize..self.row_start[q as usize + 1] as usize]
    }
    #[inline]
    pub fn next(&self, q: u32, letter: u32) -> u32 {
        let r = self.row(q);
        match r.binary_search_by_key(&letter, |e| e.0) {
            Ok(i) => r[i].1,
            Err(_) => self.sink,
        }
    }
    pub fn run(&self, word: impl IntoIterator<Item = u32>) -> u32 {
        word.into_iter().fold(self.initial, |q, a| self.next(q, a))
    }
    pub fn accepts(&self, word: impl IntoIterator<Item = u32>) -> bool {
        self.accepting[self.run(word) as usize]
    }
    /// Calls `f(letter, target)` for each letter of `q` but `skip` in increasing order,
    /// except that of the letters to the sink only the first is given: every target `q`
    /// moves to, each first at the letter a walk over all letters would first meet it.
    pub fn each_move(&self, q: u32, skip: Option<u32>, mut f: impl FnMut(u32, u32)) {
        let mut gap = None;
        let mut expected = 0;
        for &(a, t) in self.row(q) {
            if gap.is_none() {
                gap = (expected..a).find(|&l| Some(l) != skip);
                if let Some(g) = gap {
                    f(g, self.sink);
                }
            }
            if Some(a) != skip {
                f(a, t);
            }
            expected = a + 1;
        }
        if gap.is_none()
            && let Some(g) = (expected..self.n_letters).find(|&l| Some(l) != skip)
        {
            f(g, self.sink);
        }
    }
    /// The same DFA with its dense table.
    pub fn to_dense(&self) -> Dfa {
        let k = self.n_letters as usize;
        let mut delta = vec![self.sink; self.n_states() * k];
        for q in 0..self.n_states() {
            for &(a, t) in self.row(q as u32) {
                delta[q * k + a as usize] = t;
            }
        }
        Dfa { n_letters: self.n_letters, initial: self.initial, accepting: self.accepting.clone(), delta }
    }
}

/// The same automaton, state for state.
impl PartialEq<Dfa> for SparseDfa {
    fn eq(&self, d: &Dfa) -> bool {
        self.n_letters == d.n_letters
            && self.initial == d.initial
            && self.accepting == d.accepting
            && (0..self.n_states() as u32).all(|q| (0..self.n_letters).all(|a| self.next(q, a) == d.next(q, a)))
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
