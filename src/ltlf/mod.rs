//! Stage 4: LTLf to the minimal complete DFA (semantics.md §2).
//!
//! The DFA is built bottom up from the minimal DFAs of the subformulas (`compose.rs`),
//! which keeps every intermediate automaton near the minimal one. The construction
//! below, kept as an independent cross-check ([`compile_by_progression`]), is the
//! original one; it builds the DFA directly by formula progression: after reading a letter `σ` of a
//! non-empty trace, `prog(φ, σ)` is what the rest of the trace must satisfy
//! (`σ·w ⊨ φ` iff `w ⊨ prog(φ, σ)` for every non-empty `w`), and `end(φ, σ)` says
//! whether the trace may end here (`σ ⊨ φ`). A DFA state is the pair (obligation,
//! may-end); the initial state is the empty prefix (never accepting).
//!
//! Obligations are Boolean combinations of the formula's atoms and of its *temporal*
//! subformulas (`X WX U R F G`), and they are kept as reduced ordered BDDs over those
//! variables. The temporal subformulas are hash-consed with their operands as BDDs,
//! so there are finitely many variables, hence finitely many obligations, and two
//! propositionally equivalent obligations are the same state. (Syntactic normalization
//! of `&` and `|` alone is not enough: progression can nest them ever deeper, and the
//! construction then never ends.) Both `prog` and `end` commute with the Boolean
//! connectives, negation included, so no negation normal form is needed:
//! `prog(ite(v, h, l)) = ite(prog(v), prog(h), prog(l))`, and likewise for `end`.
//!
//! Only the formula's own atoms make up the alphabet: letter `k` is the valuation where
//! atom `j` holds iff bit `j` of `k` is set. Nothing here looks at the propositions of a
//! scenario beyond those the formula mentions.

mod compose;
pub mod eval;
pub mod random;
pub mod render;

use crate::automata::{Dfa, minimize::minimize};
use crate::diag::{Code, Diagnostic};
use crate::limit::{Limits, group};
use crate::model::Mdp;
use crate::syntax::ast::{Formula, FormulaKind};

/// The most atoms a formula may mention: its alphabet has `2^atoms` letters.
pub const MAX_ATOMS: usize = 16;

/// Transitions (states × letters) of any one automaton of the construction allowed per
/// state of `--max-states` (4,000,000 at the default): sixteen atoms and many temporal
/// subformulas could otherwise ask for billions.
pub const DFA_ENTRIES_PER_STATE: usize = 2;

/// Construction steps allowed per state of `--max-states` (4,000,000 at the default):
/// the transitions of all the automata built on the way, one per subformula and a few
/// more for `F`, `G`, `U`, `R` (see `compose.rs`). Each is minimized before it is used,
/// so they stay near the size of the minimal DFA (the fuzzer's formulas: 6,629 and
/// 7,835 states, at most 550,000 steps).
pub const WORK_PER_STATE: usize = 2;

/// The construction's two budgets under `limits`.
fn budgets(limits: Limits) -> (usize, usize) {
    (limits.max_states.saturating_mul(DFA_ENTRIES_PER_STATE), limits.max_states.saturating_mul(WORK_PER_STATE))
}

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

/// Compiles a formula to its minimal DFA, within the default limits.
pub fn compile(f: &Formula) -> Result<LtlfDfa, Diagnostic> {
    compile_within(f, Limits::default())
}

/// Compiles a formula to its minimal DFA, or refuses with `opq::limit` at the formula once
/// the construction passes the budgets that `limits` gives (see [`WORK_PER_STATE`]).
pub fn compile_within(f: &Formula, limits: Limits) -> Result<LtlfDfa, Diagnostic> {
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
    let (max_entries, max_work) = budgets(limits);
    let mut budget = compose::Budget { max_entries, max_work, work: 0, largest: 0 };
    let built = compose::build(f, &aps, &mut budget);
    let dfa = built.map_err(|over| {
        let letters = 1u64 << aps.len();
        let message = match over {
            Over::Entries => format!(
                "the formula's automaton passed the limit of {} transitions ({} letters per state) while being built",
                group(max_entries as u64),
                group(letters)
            ),
            Over::Work => format!(
                "the formula's automaton passed the limit of {} construction steps while being built ({} states so far)",
                group(max_work as u64),
                group(budget.largest as u64)
            ),
        };
        Diagnostic::error(Code::Limit, message).at(f.span, "its automaton is too large").help(format!(
            "split the formula, nest fewer `X`/`WX` under `F`, `G`, `U` or `R`, or mention fewer propositions (each doubles the letters of every state); or raise the limit with `--max-states {}` (now {})",
            limits.max_states.saturating_mul(4).max(1),
            group(limits.max_states as u64)
        ))
    })?;
    Ok(LtlfDfa { aps, dfa: minimize(&dfa) })
}

/// The same minimal DFA by formula progression over BDDs (the construction before the
/// compositional one, kept as an independent cross-check for the tests), or `None` past
/// the budgets of `limits`.
#[doc(hidden)]
pub fn compile_by_progression(f: &Formula, limits: Limits) -> Option<LtlfDfa> {
    let mut aps: Vec<String> = Vec::new();
    f.for_each_atom(&mut |a, _| {
        if !aps.iter().any(|x| x == a) {
            aps.push(a.to_string());
        }
    });
    if aps.len() > MAX_ATOMS {
        return None;
    }
    let (max_entries, max_work) = budgets(limits);
    let mut b = Builder::new(aps.len() as u32);
    let root = b.lower(f, &aps);
    let dfa = b.build_dfa(root, max_entries, max_work).ok()?;
    Some(LtlfDfa { aps, dfa: minimize(&dfa) })
}

/// Which budget the construction ran past.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Over {
    Entries,
    Work,
}

type Map<K, V> = crate::hash::FxMap<K, V>;

// ------------------------------------------------------------------ BDDs

/// A BDD node: `BF` and `BT` are the terminals.
type Bdd = u32;
const BF: Bdd = 0;
const BT: Bdd = 1;
/// The variable of a terminal: below every real variable.
const NO_VAR: u32 = u32::MAX;

/// The temporal subformulas, with their operands as BDDs. Each is one BDD variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Temporal {
    Next(Bdd),
    WeakNext(Bdd),
    Until(Bdd, Bdd),
    Release(Bdd, Bdd),
    Eventually(Bdd),
    Always(Bdd),
}

struct Builder {
    n_atoms: u32,
    n_letters: u32,
    /// `(var, lo, hi)`; entries 0 and 1 are the terminals.
    nodes: Vec<(u32, Bdd, Bdd)>,
    unique: Map<(u32, Bdd, Bdd), Bdd>,
    ite_cache: Map<(Bdd, Bdd, Bdd), Bdd>,
    /// Variable `n_atoms + t` is `temporal[t]`; variables `0..n_atoms` are the atoms.
    temporal: Vec<Temporal>,
    temporal_index: Map<Temporal, u32>,
    /// Per (BDD or variable, letter): progression and may-end, memoized.
    prog_bdd: Map<(Bdd, u32), Bdd>,
    end_bdd: Map<(Bdd, u32), bool>,
    prog_var: Map<(u32, u32), Bdd>,
    /// States of the unminimized DFA built so far (for the diagnostic).
    n_built: usize,
}

impl Builder {
    fn new(n_atoms: u32) -> Self {
        Builder {
            n_atoms,
            n_letters: 1 << n_atoms,
            nodes: vec![(NO_VAR, BF, BF), (NO_VAR, BT, BT)],
            unique: Map::default(),
            ite_cache: Map::default(),
            temporal: Vec::new(),
            temporal_index: Map::default(),
            prog_bdd: Map::default(),
            end_bdd: Map::default(),
            prog_var: Map::default(),
            n_built: 0,
        }
    }

    fn mk(&mut self, var: u32, lo: Bdd, hi: Bdd) -> Bdd {
        if lo == hi {
            return lo;
        }
        if let Some(&u) = self.unique.get(&(var, lo, hi)) {
            return u;
        }
        let u = self.nodes.len() as Bdd;
        self.nodes.push((var, lo, hi));
        self.unique.insert((var, lo, hi), u);
        u
    }

    fn var(&mut self, v: u32) -> Bdd {
        self.mk(v, BF, BT)
    }

    /// The cofactors of `u` for `var = 0` and `var = 1`.
    #[inline]
    fn cofactors(&self, u: Bdd, var: u32) -> (Bdd, Bdd) {
        let (v, lo, hi) = self.nodes[u as usize];
        if v == var { (lo, hi) } else { (u, u) }
    }

    /// If-then-else, the one BDD operation everything else is built from.
    fn ite(&mut self, f: Bdd, g: Bdd, h: Bdd) -> Bdd {
        if f == BT || g == h {
            return g;
        }
        if f == BF {
            return h;
        }
        if g == BT && h == BF {
            return f;
        }
        if let Some(&r) = self.ite_cache.get(&(f, g, h)) {
            return r;
        }
        let top = self.nodes[f as usize].0.min(self.nodes[g as usize].0).min(self.nodes[h as usize].0);
        let (f0, f1) = self.cofactors(f, top);
        let (g0, g1) = self.cofactors(g, top);
        let (h0, h1) = self.cofactors(h, top);
        let lo = self.ite(f0, g0, h0);
        let hi = self.ite(f1, g1, h1);
        let r = self.mk(top, lo, hi);
        self.ite_cache.insert((f, g, h), r);
        r
    }

    fn not(&mut self, a: Bdd) -> Bdd {
        self.ite(a, BF, BT)
    }
    fn and(&mut self, a: Bdd, b: Bdd) -> Bdd {
        self.ite(a, b, BF)
    }
    fn or(&mut self, a: Bdd, b: Bdd) -> Bdd {
        self.ite(a, BT, b)
    }

    /// The variable of a temporal subformula, after the simplifications that hold on
    /// non-empty traces (`X false ≡ false`, `WX true ≡ true`, `a U true ≡ true`,
    /// `true U b ≡ F b`, `F F b ≡ F b`, ...).
    fn temporal(&mut self, t: Temporal) -> Bdd {
        use Temporal::*;
        let t = match t {
            Next(BF) | Until(_, BF) | Release(_, BF) | Eventually(BF) | Always(BF) => return BF,
            WeakNext(BT) | Until(_, BT) | Release(_, BT) | Eventually(BT) | Always(BT) => return BT,
            Until(BT, b) => Eventually(b),
            Release(BF, b) => Always(b),
            t => t,
        };
        if let Eventually(x) | Always(x) = t {
            match (t, self.temporal_of(x)) {
                (Eventually(_), Some(Eventually(_))) | (Always(_), Some(Always(_))) => return x,
                _ => {}
            }
        }
        let next = self.temporal.len() as u32;
        let t_id = *self.temporal_index.entry(t).or_insert(next);
        if t_id == next {
            self.temporal.push(t);
        }
        self.var(self.n_atoms + t_id)
    }

    /// The temporal subformula that `u` is, when `u` is a single positive variable.
    fn temporal_of(&self, u: Bdd) -> Option<Temporal> {
        let (v, lo, hi) = self.nodes[u as usize];
        (v != NO_VAR && v >= self.n_atoms && lo == BF && hi == BT).then(|| self.temporal[(v - self.n_atoms) as usize])
    }

    /// The formula as a BDD over atoms and temporal subformulas.
    fn lower(&mut self, f: &Formula, aps: &[String]) -> Bdd {
        use FormulaKind::*;
        match &f.kind {
            True => BT,
            False => BF,
            // last ≡ WX false.
            Last => self.temporal(Temporal::WeakNext(BF)),
            Atom(a) => {
                let i = aps.iter().position(|x| x == a).expect("atoms collected beforehand") as u32;
                self.var(i)
            }
            Not(x) => {
                let x = self.lower(x, aps);
                self.not(x)
            }
            Next(x) => {
                let x = self.lower(x, aps);
                self.temporal(Temporal::Next(x))
            }
            WeakNext(x) => {
                let x = self.lower(x, aps);
                self.temporal(Temporal::WeakNext(x))
            }
            Eventually(x) => {
                let x = self.lower(x, aps);
                self.temporal(Temporal::Eventually(x))
            }
            Always(x) => {
                let x = self.lower(x, aps);
                self.temporal(Temporal::Always(x))
            }
            And(a, b) | Or(a, b) | Implies(a, b) | Iff(a, b) | Until(a, b) | Release(a, b) => {
                let (a, b) = (self.lower(a, aps), self.lower(b, aps));
                match &f.kind {
                    And(..) => self.and(a, b),
                    Or(..) => self.or(a, b),
                    Implies(..) => self.ite(a, b, BT),
                    Iff(..) => {
                        let nb = self.not(b);
                        self.ite(a, b, nb)
                    }
                    Until(..) => self.temporal(Temporal::Until(a, b)),
                    _ => self.temporal(Temporal::Release(a, b)),
                }
            }
        }
    }

    /// What a non-empty rest of the trace must satisfy after reading `letter`, for the
    /// obligation `u`.
    fn prog(&mut self, u: Bdd, letter: u32) -> Bdd {
        if u <= BT {
            return u;
        }
        if let Some(&r) = self.prog_bdd.get(&(u, letter)) {
            return r;
        }
        let (v, lo, hi) = self.nodes[u as usize];
        let pv = self.prog_variable(v, letter);
        let r = match pv {
            BT => self.prog(hi, letter),
            BF => self.prog(lo, letter),
            _ => {
                let (ph, pl) = (self.prog(hi, letter), self.prog(lo, letter));
                self.ite(pv, ph, pl)
            }
        };
        self.prog_bdd.insert((u, letter), r);
        r
    }

    /// Progression of one variable: an atom reads the letter; a temporal subformula
    /// unfolds once (`a U b ≡ b | (a & X(a U b))` and so on).
    fn prog_variable(&mut self, v: u32, letter: u32) -> Bdd {
        if v < self.n_atoms {
            return if letter >> v & 1 == 1 { BT } else { BF };
        }
        if let Some(&r) = self.prog_var.get(&(v, letter)) {
            return r;
        }
        let me = self.var(v);
        let r = match self.temporal[(v - self.n_atoms) as usize] {
            Temporal::Next(x) | Temporal::WeakNext(x) => x,
            Temporal::Until(a, b) => {
                let (pa, pb) = (self.prog(a, letter), self.prog(b, letter));
                let keep = self.and(pa, me);
                self.or(pb, keep)
            }
            Temporal::Release(a, b) => {
                let (pa, pb) = (self.prog(a, letter), self.prog(b, letter));
                let keep = self.or(pa, me);
                self.and(pb, keep)
            }
            Temporal::Eventually(x) => {
                let px = self.prog(x, letter);
                self.or(px, me)
            }
            Temporal::Always(x) => {
                let px = self.prog(x, letter);
                self.and(px, me)
            }
        };
        self.prog_var.insert((v, letter), r);
        r
    }

    /// Whether the one-letter trace `letter` satisfies the obligation `u`.
    fn end(&mut self, u: Bdd, letter: u32) -> bool {
        if u <= BT {
            return u == BT;
        }
        if let Some(&r) = self.end_bdd.get(&(u, letter)) {
            return r;
        }
        let (v, lo, hi) = self.nodes[u as usize];
        let ev = if v < self.n_atoms {
            letter >> v & 1 == 1
        } else {
            match self.temporal[(v - self.n_atoms) as usize] {
                Temporal::Next(_) => false,
                Temporal::WeakNext(_) => true,
                Temporal::Until(_, b) | Temporal::Release(_, b) => self.end(b, letter),
                Temporal::Eventually(x) | Temporal::Always(x) => self.end(x, letter),
            }
        };
        let r = self.end(if ev { hi } else { lo }, letter);
        self.end_bdd.insert((u, letter), r);
        r
    }

    /// Memoized results so far: what the construction's time and memory grow with.
    fn work(&self) -> usize {
        self.nodes.len() + self.ite_cache.len() + self.prog_bdd.len() + self.end_bdd.len() + self.prog_var.len()
    }

    /// The (unminimized) DFA of the reachable (obligation, may-end) pairs; an error past
    /// `max_entries` transitions or `max_work` memoized results. The work is checked at
    /// every transition, so it is passed by at most one progression's worth.
    fn build_dfa(&mut self, root: Bdd, max_entries: usize, max_work: usize) -> Result<Dfa, Over> {
        let k = self.n_letters;
        let mut index: Map<(Bdd, bool), u32> = Map::default();
        let mut states: Vec<(Bdd, bool)> = vec![(root, false)];
        index.insert((root, false), 0);
        let mut delta = Vec::new();
        let mut i = 0;
        while i < states.len() {
            let (x, _) = states[i];
            self.n_built = states.len();
            if delta.len() + k as usize > max_entries {
                return Err(Over::Entries);
            }
            for letter in 0..k {
                if self.work() > max_work {
                    return Err(Over::Work);
                }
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
        Ok(Dfa { n_letters: k, initial: 0, accepting: states.iter().map(|s| s.1).collect(), delta })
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

    #[test]
    fn the_construction_stops_at_its_budget() {
        // `X^n a` needs n + 3 states and a handful of memoized steps per state: a budget
        // of 10 states is 20 steps, which 40 `X`s pass long before they are built.
        let f = parse_formula(&format!("{}a", "X ".repeat(40))).unwrap();
        let d = compile_within(&f, Limits { max_states: 10 }).unwrap_err();
        assert_eq!(d.code, Code::Limit);
        assert!(d.message.contains("20 construction steps"), "{}", d.message);
        assert!(d.help.as_deref().unwrap_or("").contains("--max-states 40"), "{:?}", d.help);
        // The same formula fits the default limits, with its exact minimal size.
        assert_eq!(compile(&f).unwrap().dfa.n_states(), 43);
        // The transition budget: 16 atoms make 65,536 letters a state, over 2 × 1,000.
        let wide: Vec<String> = (0..16).map(|i| format!("F p{i}")).collect();
        let f = parse_formula(&wide.join(" & ")).unwrap();
        let d = compile_within(&f, Limits { max_states: 1000 }).unwrap_err();
        assert_eq!(d.code, Code::Limit);
        assert!(d.message.contains("2,000 transitions"), "{}", d.message);
    }
}
