//! Stage 4: LTLf to the minimal complete DFA (semantics.md §2).
//!
//! Formulas are put in negation normal form in a hash-consed arena, where `&` and `|`
//! are flattened, sorted and deduplicated (so the set of reachable formulas is finite).
//! The DFA is built directly by formula progression: after reading a letter `σ` of a
//! non-empty trace, `prog(φ, σ)` is what the rest of the trace must satisfy, and
//! `end(φ, σ)` says whether the trace may end here. A DFA state is the pair
//! (obligation, may-end); the initial state is the empty prefix (never accepting).
//! Only the formula's own atoms make up the alphabet: letter `k` is the valuation where
//! atom `j` holds iff bit `j` of `k` is set.

pub mod eval;
pub mod render;

use crate::automata::{Dfa, minimize::minimize};
use crate::diag::{Code, Diagnostic};
use crate::model::Mdp;
use crate::syntax::ast::{Formula, FormulaKind};
use std::collections::HashMap;

/// The most atoms a formula may mention: its alphabet has `2^atoms` letters.
pub const MAX_ATOMS: usize = 16;

/// A formula's minimal DFA over the valuations of its atoms.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LtlfDfa {
    pub aps: Vec<String>,
    pub dfa: Dfa,
}

impl LtlfDfa {
    /// The letter each MDP state's label reads as, for this DFA's atoms. Computed once
    /// per state, so later stages never look at `2^AP`.
    pub fn letters(&self, mdp: &Mdp) -> Vec<u32> {
        let ids: Vec<Option<u32>> = self.aps.iter().map(|a| mdp.ap_index(a)).collect();
        (0..mdp.n_states() as u32)
            .map(|s| {
                let label = mdp.label(s);
                ids.iter()
                    .enumerate()
                    .filter(|(_, id)| id.is_some_and(|id| label.binary_search(&id).is_ok()))
                    .fold(0u32, |acc, (j, _)| acc | (1 << j))
            })
            .collect()
    }
}

/// Compiles a formula to its minimal DFA.
pub fn compile(f: &Formula) -> Result<LtlfDfa, Diagnostic> {
    let mut aps: Vec<String> = Vec::new();
    f.for_each_atom(&mut |a, _| {
        if !aps.iter().any(|x| x == a) {
            aps.push(a.to_string());
        }
    });
    if aps.len() > MAX_ATOMS {
        return Err(Diagnostic::error(
            Code::FormulaTooLarge,
            format!("the formula mentions {} propositions; at most {MAX_ATOMS} are supported", aps.len()),
        )
        .at(f.span, "too many propositions")
        .help("group propositions under one label or region, or split the formula"));
    }
    let mut arena = Arena::new();
    let root = arena.nnf(f, false, &aps);
    let dfa = arena.build_dfa(root, aps.len() as u32);
    Ok(LtlfDfa { aps, dfa: minimize(&dfa) })
}

type Id = u32;
const TRUE: Id = 0;
const FALSE: Id = 1;

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
enum Node {
    True,
    False,
    /// An atom (by index) or its negation.
    Lit(u32, bool),
    Next(Id),
    WeakNext(Id),
    Until(Id, Id),
    Release(Id, Id),
    Eventually(Id),
    Always(Id),
    And(Box<[Id]>),
    Or(Box<[Id]>),
}

struct Arena {
    nodes: Vec<Node>,
    index: HashMap<Node, Id>,
    prog: HashMap<(Id, u32), Id>,
    end: HashMap<(Id, u32), bool>,
}

impl Arena {
    fn new() -> Self {
        let mut a = Arena { nodes: Vec::new(), index: HashMap::new(), prog: HashMap::new(), end: HashMap::new() };
        a.intern(Node::True);
        a.intern(Node::False);
        a
    }

    fn intern(&mut self, n: Node) -> Id {
        if let Some(&id) = self.index.get(&n) {
            return id;
        }
        let id = self.nodes.len() as Id;
        self.nodes.push(n.clone());
        self.index.insert(n, id);
        id
    }

    /// `&` (`conj`) or `|` over `items`: flattened, units dropped, sorted, deduplicated,
    /// short-circuited on the absorbing element and on complementary literals.
    fn junction(&mut self, conj: bool, items: impl IntoIterator<Item = Id>) -> Id {
        let (unit, zero) = if conj { (TRUE, FALSE) } else { (FALSE, TRUE) };
        let mut flat: Vec<Id> = Vec::new();
        for x in items {
            if x == zero {
                return zero;
            }
            if x == unit {
                continue;
            }
            match &self.nodes[x as usize] {
                Node::And(xs) if conj => flat.extend_from_slice(xs),
                Node::Or(xs) if !conj => flat.extend_from_slice(xs),
                _ => flat.push(x),
            }
        }
        flat.sort_unstable();
        flat.dedup();
        for w in flat.windows(2) {
            if let (Node::Lit(a, pa), Node::Lit(b, pb)) = (&self.nodes[w[0] as usize], &self.nodes[w[1] as usize]) {
                if a == b && pa != pb {
                    return zero;
                }
            }
        }
        match flat.len() {
            0 => unit,
            1 => flat[0],
            _ => self.intern(if conj { Node::And(flat.into()) } else { Node::Or(flat.into()) }),
        }
    }

    fn and(&mut self, a: Id, b: Id) -> Id {
        self.junction(true, [a, b])
    }
    fn or(&mut self, a: Id, b: Id) -> Id {
        self.junction(false, [a, b])
    }

    fn next(&mut self, weak: bool, x: Id) -> Id {
        // X false ≡ false and WX true ≡ true on non-empty traces.
        match (weak, x) {
            (false, FALSE) => FALSE,
            (true, TRUE) => TRUE,
            (false, _) => self.intern(Node::Next(x)),
            (true, _) => self.intern(Node::WeakNext(x)),
        }
    }
    fn until(&mut self, a: Id, b: Id) -> Id {
        match (a, b) {
            (_, TRUE) | (_, FALSE) => b,
            (TRUE, _) => self.eventually(b),
            _ => self.intern(Node::Until(a, b)),
        }
    }
    fn release(&mut self, a: Id, b: Id) -> Id {
        match (a, b) {
            (_, TRUE) | (_, FALSE) => b,
            (FALSE, _) => self.always(b),
            _ => self.intern(Node::Release(a, b)),
        }
    }
    fn eventually(&mut self, x: Id) -> Id {
        match self.nodes[x as usize] {
            Node::True | Node::False | Node::Eventually(_) => x,
            _ => self.intern(Node::Eventually(x)),
        }
    }
    fn always(&mut self, x: Id) -> Id {
        match self.nodes[x as usize] {
            Node::True | Node::False | Node::Always(_) => x,
            _ => self.intern(Node::Always(x)),
        }
    }

    /// Negation normal form of `f` (negated when `neg`).
    fn nnf(&mut self, f: &Formula, neg: bool, aps: &[String]) -> Id {
        use FormulaKind::*;
        match &f.kind {
            True => {
                if neg {
                    FALSE
                } else {
                    TRUE
                }
            }
            False => {
                if neg {
                    TRUE
                } else {
                    FALSE
                }
            }
            // last ≡ WX false; its negation is X true.
            Last => {
                if neg {
                    self.next(false, TRUE)
                } else {
                    self.next(true, FALSE)
                }
            }
            Atom(a) => {
                let i = aps.iter().position(|x| x == a).expect("atoms collected beforehand") as u32;
                self.intern(Node::Lit(i, !neg))
            }
            Not(x) => self.nnf(x, !neg, aps),
            Next(x) => {
                let x = self.nnf(x, neg, aps);
                self.next(neg, x)
            }
            WeakNext(x) => {
                let x = self.nnf(x, neg, aps);
                self.next(!neg, x)
            }
            Eventually(x) => {
                let x = self.nnf(x, neg, aps);
                if neg { self.always(x) } else { self.eventually(x) }
            }
            Always(x) => {
                let x = self.nnf(x, neg, aps);
                if neg { self.eventually(x) } else { self.always(x) }
            }
            And(a, b) | Or(a, b) => {
                let conj = matches!(f.kind, And(..)) != neg;
                let (a, b) = (self.nnf(a, neg, aps), self.nnf(b, neg, aps));
                self.junction(conj, [a, b])
            }
            Implies(a, b) => {
                // a -> b ≡ !a | b;  !(a -> b) ≡ a & !b.
                let (na, b2) = (self.nnf(a, !neg, aps), self.nnf(b, neg, aps));
                if neg {
                    let a2 = self.nnf(a, false, aps);
                    self.and(a2, b2)
                } else {
                    self.or(na, b2)
                }
            }
            Iff(a, b) => {
                // a <-> b ≡ (a & b) | (!a & !b);  its negation ≡ (a & !b) | (!a & b).
                let (pa, na) = (self.nnf(a, false, aps), self.nnf(a, true, aps));
                let (pb, nb) = (self.nnf(b, false, aps), self.nnf(b, true, aps));
                let (l, r) =
                    if neg { (self.and(pa, nb), self.and(na, pb)) } else { (self.and(pa, pb), self.and(na, nb)) };
                self.or(l, r)
            }
            Until(a, b) => {
                let (a, b) = (self.nnf(a, neg, aps), self.nnf(b, neg, aps));
                if neg { self.release(a, b) } else { self.until(a, b) }
            }
            Release(a, b) => {
                let (a, b) = (self.nnf(a, neg, aps), self.nnf(b, neg, aps));
                if neg { self.until(a, b) } else { self.release(a, b) }
            }
        }
    }

    /// What a non-empty rest of the trace must satisfy after reading `letter`.
    fn prog(&mut self, x: Id, letter: u32) -> Id {
        if let Some(&r) = self.prog.get(&(x, letter)) {
            return r;
        }
        let r = match self.nodes[x as usize].clone() {
            Node::True => TRUE,
            Node::False => FALSE,
            Node::Lit(a, pos) => {
                if ((letter >> a) & 1 == 1) == pos {
                    TRUE
                } else {
                    FALSE
                }
            }
            Node::Next(y) | Node::WeakNext(y) => y,
            Node::Until(a, b) => {
                let (pa, pb) = (self.prog(a, letter), self.prog(b, letter));
                let keep = self.and(pa, x);
                self.or(pb, keep)
            }
            Node::Release(a, b) => {
                let (pa, pb) = (self.prog(a, letter), self.prog(b, letter));
                let keep = self.or(pa, x);
                self.and(pb, keep)
            }
            Node::Eventually(y) => {
                let py = self.prog(y, letter);
                self.or(py, x)
            }
            Node::Always(y) => {
                let py = self.prog(y, letter);
                self.and(py, x)
            }
            Node::And(ys) | Node::Or(ys) => {
                let conj = matches!(self.nodes[x as usize], Node::And(_));
                let ps: Vec<Id> = ys.iter().map(|&y| self.prog(y, letter)).collect();
                self.junction(conj, ps)
            }
        };
        self.prog.insert((x, letter), r);
        r
    }

    /// Whether the one-letter trace `letter` satisfies `x`: the trace may end here.
    fn end(&mut self, x: Id, letter: u32) -> bool {
        if let Some(&r) = self.end.get(&(x, letter)) {
            return r;
        }
        let r = match self.nodes[x as usize].clone() {
            Node::True => true,
            Node::False => false,
            Node::Lit(a, pos) => ((letter >> a) & 1 == 1) == pos,
            Node::Next(_) => false,
            Node::WeakNext(_) => true,
            Node::Until(_, b) | Node::Release(_, b) => self.end(b, letter),
            Node::Eventually(y) | Node::Always(y) => self.end(y, letter),
            Node::And(ys) => ys.iter().all(|&y| self.end(y, letter)),
            Node::Or(ys) => ys.iter().any(|&y| self.end(y, letter)),
        };
        self.end.insert((x, letter), r);
        r
    }

    /// The (unminimized) DFA of the reachable (obligation, may-end) pairs.
    fn build_dfa(&mut self, root: Id, n_atoms: u32) -> Dfa {
        let k = 1u32 << n_atoms;
        let mut index: HashMap<(Id, bool), u32> = HashMap::new();
        let mut states: Vec<(Id, bool)> = vec![(root, false)];
        index.insert((root, false), 0);
        let mut delta = Vec::new();
        let mut i = 0;
        while i < states.len() {
            let (x, _) = states[i];
            for letter in 0..k {
                let target = (self.prog(x, letter), self.end(x, letter));
                let n = states.len() as u32;
                let id = *index.entry(target).or_insert_with(|| {
                    states.push(target);
                    n
                });
                delta.push(id);
            }
            i += 1;
        }
        Dfa { n_letters: k, initial: 0, accepting: states.iter().map(|s| s.1).collect(), delta }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::syntax::parse_formula;

    fn dfa(s: &str) -> LtlfDfa {
        compile(&parse_formula(s).unwrap()).unwrap()
    }

    #[test]
    fn eventually_matches_the_papers_figure() {
        // Fig. 3: two states; the initial one loops on !s4 and moves on s4 to the
        // accepting sink. (Our initial state is the empty prefix, which here coincides.)
        let d = dfa("F s4");
        assert_eq!(d.aps, vec!["s4"]);
        assert_eq!(d.dfa.n_states(), 2);
        assert!(!d.dfa.accepting[0]);
        assert_eq!(d.dfa.next(0, 0), 0);
        let acc = d.dfa.next(0, 1);
        assert!(d.dfa.accepting[acc as usize]);
        assert_eq!(d.dfa.next(acc, 0), acc);
        assert_eq!(d.dfa.next(acc, 1), acc);
    }

    #[test]
    fn classic_sizes() {
        // Minimal complete DFAs on non-empty traces, counting the rejecting sink.
        assert_eq!(dfa("G a").dfa.n_states(), 3); // init, all-a-so-far, sink
        assert_eq!(dfa("a U b").dfa.n_states(), 3); // waiting, accepted, sink
        assert_eq!(dfa("F a & F b").dfa.n_states(), 4);
        assert_eq!(dfa("X X a").dfa.n_states(), 5); // init, 1, 2, accept-forever, sink
        assert_eq!(dfa("WX false").dfa.n_states(), 3); // init, length-1 (accepting), longer
        assert_eq!(dfa("last").dfa, dfa("WX false").dfa);
        assert_eq!(dfa("G(a -> F b)").dfa.n_states(), 3); // init, ok, owing b
        assert_eq!(dfa("true").dfa.n_states(), 2);
        assert_eq!(dfa("false").dfa.n_states(), 1);
    }

    #[test]
    fn letters_follow_the_labels() {
        let d = dfa("F (b & !a)");
        assert_eq!(d.aps, vec!["b", "a"]);
        // letter 1 = {b}: accepted at once.
        assert!(d.dfa.accepts([1]));
        assert!(!d.dfa.accepts([3]));
        assert!(!d.dfa.accepts([]), "the empty trace is never accepted");
    }
}
