//! The LTLf construction bottom up: the minimal DFA of every subformula, from the DFAs of
//! its operands, each minimized before it is used.
//!
//! Progression alone (the builder in `mod.rs`) identifies obligations only up to
//! propositional equivalence, so `X` chains under `F`, `G`, `U`, `R` leave it with many
//! states that mean the same thing: a 91-byte formula built 500,000 states for a minimal
//! 6,600. Here no intermediate automaton outgrows the minimal DFAs of two operands
//! combined, and the automata are tables, so nothing recurses over the formula or over
//! a BDD.
//!
//! Every language is one of non-empty traces; a DFA of a subformula reads the trace
//! from the position where the subformula is evaluated. State 0 of every construction
//! is the empty prefix, never accepting and never re-entered:
//! - Boolean connectives: the product of the operands' DFAs (`¬` complements one).
//! - `X φ` and `WX φ`: one letter, then `φ`'s DFA (`WX` may also end there).
//! - `F φ` and `G φ`: the set of states of the runs of `φ`'s DFA started at every
//!   position so far; `F` accepts when one of them accepts, `G` when all do.
//! - `a U b`: the runs of `a`'s and `b`'s DFAs started at each position, as a list of
//!   pairs in order of the start; it accepts when some position's `b` run accepts and
//!   the `a` runs of all earlier positions do. A pair equal to an earlier one is dropped
//!   (it accepts exactly when the earlier one does, which asks less of `a`), and so is
//!   everything after a position whose `a` can no longer hold, or after a position that
//!   is certain to satisfy the formula. `a R b ≡ ¬(¬a U ¬b)`.

use super::Over;
use crate::automata::{Dfa, minimize::minimize};
use crate::hash::FxMap;
use crate::syntax::ast::{Formula, FormulaKind};

/// A minimized DFA with its sinks (a state that every letter leads back to).
struct Sub {
    dfa: Dfa,
    /// The accepting sink (every continuation accepted) and the rejecting one.
    yes: Option<u32>,
    no: Option<u32>,
    /// `incl[p * n + q]`: the language from `p` is included in the one from `q` (when
    /// the DFA is small enough to compute it; otherwise only equal states are known).
    /// Computed only when a forward construction needs it.
    incl: std::cell::OnceCell<Option<Vec<bool>>>,
}

/// Pairs × letters up to which language inclusion is computed.
const MAX_INCLUSION_WORK: usize = 1 << 24;

/// Language inclusion between the states of a DFA: the greatest relation with
/// `p ⊑ q ⇒ (p accepting ⇒ q accepting) and p·σ ⊑ q·σ for every letter σ` (exact for a
/// DFA: both runs read the same rest of the trace).
fn inclusion(dfa: &Dfa) -> Option<Vec<bool>> {
    let (n, k) = (dfa.n_states(), dfa.n_letters as usize);
    if n.saturating_mul(n).saturating_mul(k) > MAX_INCLUSION_WORK {
        return None;
    }
    let acc = &dfa.accepting;
    let mut incl: Vec<bool> = (0..n * n).map(|i| !acc[i / n] || acc[i % n]).collect();
    loop {
        let mut changed = false;
        for p in 0..n {
            for q in 0..n {
                if p != q
                    && incl[p * n + q]
                    && (0..k).any(|a| !incl[dfa.delta[p * k + a] as usize * n + dfa.delta[q * k + a] as usize])
                {
                    incl[p * n + q] = false;
                    changed = true;
                }
            }
        }
        if !changed {
            return Some(incl);
        }
    }
}

impl Sub {
    fn new(dfa: Dfa) -> Sub {
        Sub::unminimized(minimize(&dfa))
    }
    /// A DFA that is minimal but for (at most) its fresh initial state: `X`, `WX` and
    /// `¬` of a minimal DFA. Not minimizing these keeps a chain of 1000 `X`s linear.
    fn unminimized(dfa: Dfa) -> Sub {
        let k = dfa.n_letters as usize;
        let sink = |acc: bool| {
            (0..dfa.n_states() as u32)
                .find(|&q| dfa.accepting[q as usize] == acc && dfa.delta[q as usize * k..][..k].iter().all(|&t| t == q))
        };
        let (yes, no) = (sink(true), sink(false));
        Sub { dfa, yes, no, incl: std::cell::OnceCell::new() }
    }
    /// Whether the language from `p` is known to be included in the one from `q`.
    #[inline]
    fn included(&self, p: u32, q: u32) -> bool {
        p == q
            || Some(q) == self.yes
            || Some(p) == self.no
            || self.inclusion().is_some_and(|i| i[p as usize * self.dfa.n_states() + q as usize])
    }
    fn inclusion(&self) -> Option<&Vec<bool>> {
        self.incl.get_or_init(|| inclusion(&self.dfa)).as_ref()
    }
    #[inline]
    fn next(&self, q: u32, letter: u32) -> u32 {
        self.dfa.next(q, letter)
    }
    #[inline]
    fn accepts(&self, q: u32) -> bool {
        self.dfa.accepting[q as usize]
    }
}

/// The construction's budgets: transitions of one automaton, and transitions of all the
/// automata built on the way.
pub(super) struct Budget {
    pub max_entries: usize,
    pub max_work: usize,
    pub work: usize,
    /// States of the largest automaton built so far (for the diagnostic).
    pub largest: usize,
}

/// The (unminimized) DFA of the configurations reachable from `start`: state 0 is the
/// empty prefix (rejecting, and not entered again even when `start` recurs).
fn explore(
    n_letters: u32,
    start: Vec<u32>,
    budget: &mut Budget,
    mut step: impl FnMut(&[u32], u32, &mut Vec<u32>),
    accept: impl Fn(&[u32]) -> bool,
) -> Result<Dfa, Over> {
    let k = n_letters as usize;
    let mut index: FxMap<Vec<u32>, u32> = FxMap::default();
    let mut states: Vec<Vec<u32>> = vec![start];
    let mut accepting = vec![false];
    let mut delta: Vec<u32> = Vec::new();
    let mut next = Vec::new();
    let mut i = 0;
    while i < states.len() {
        if delta.len() + k > budget.max_entries {
            budget.largest = budget.largest.max(states.len());
            return Err(Over::Entries);
        }
        budget.work += k;
        if budget.work > budget.max_work {
            budget.largest = budget.largest.max(states.len());
            return Err(Over::Work);
        }
        for letter in 0..n_letters {
            next.clear();
            step(&states[i], letter, &mut next);
            let id = match index.get(next.as_slice()) {
                Some(&id) => id,
                None => {
                    let id = states.len() as u32;
                    index.insert(next.clone(), id);
                    accepting.push(accept(&next));
                    states.push(next.clone());
                    id
                }
            };
            delta.push(id);
        }
        i += 1;
    }
    budget.largest = budget.largest.max(states.len());
    Ok(Dfa { n_letters, initial: 0, accepting, delta })
}

/// The DFA that reads one letter and then accepts by `first` (a letter set), ending in
/// the sinks: atoms, `true`, `false`.
fn first_letter(n_letters: u32, budget: &mut Budget, first: impl Fn(u32) -> bool) -> Result<Sub, Over> {
    // Configurations: [] the start, [1] accepted, [0] rejected, for good.
    let dfa = explore(
        n_letters,
        vec![2],
        budget,
        |c, l, out| out.push(if c[0] == 2 { first(l) as u32 } else { c[0] }),
        |c| c[0] == 1,
    )?;
    Ok(Sub::new(dfa))
}

fn product(a: &Sub, b: &Sub, budget: &mut Budget, op: impl Fn(bool, bool) -> bool) -> Result<Sub, Over> {
    let k = a.dfa.n_letters;
    let start = vec![a.dfa.initial, b.dfa.initial];
    let dfa = explore(
        k,
        start,
        budget,
        |c, l, out| out.extend([a.next(c[0], l), b.next(c[1], l)]),
        |c| op(a.accepts(c[0]), b.accepts(c[1])),
    )?;
    Ok(Sub::new(dfa))
}

fn complement(a: &Sub, budget: &mut Budget) -> Result<Sub, Over> {
    let dfa = explore(
        a.dfa.n_letters,
        vec![a.dfa.initial],
        budget,
        |c, l, out| out.push(a.next(c[0], l)),
        |c| !a.accepts(c[0]),
    )?;
    Ok(Sub::unminimized(dfa))
}

/// `X a` (`weak` false) or `WX a` (`weak` true: a trace may also end after one letter).
fn next(a: &Sub, weak: bool, budget: &mut Budget) -> Result<Sub, Over> {
    // [] before the first letter; [END] after it (accepting for `WX`), then [q], the run
    // of `a` from the second position.
    const END: u32 = u32::MAX;
    let dfa = explore(
        a.dfa.n_letters,
        Vec::new(),
        budget,
        |c, l, out| {
            out.push(match c.first() {
                None => END,
                Some(&END) => a.next(a.dfa.initial, l),
                Some(&q) => a.next(q, l),
            })
        },
        |c| if c[0] == END { weak } else { a.accepts(c[0]) },
    )?;
    Ok(Sub::unminimized(dfa))
}

/// `F a` (`all` false) or `G a` (`all` true).
fn eventually_or_always(a: &Sub, all: bool, budget: &mut Budget) -> Result<Sub, Over> {
    // A sink that decides the whole formula, and one that never matters.
    let (decides, irrelevant) = if all { (a.no, a.yes) } else { (a.yes, a.no) };
    let dfa = explore(
        a.dfa.n_letters,
        Vec::new(),
        budget,
        |c, l, out| {
            out.extend(c.iter().chain([&a.dfa.initial]).map(|&q| a.next(q, l)));
            if let Some(d) = decides.filter(|d| out.contains(d)) {
                out.clear();
                out.push(d);
                return;
            }
            if let Some(x) = irrelevant {
                out.retain(|&q| q != x);
            }
            out.sort_unstable();
            out.dedup();
            // Only the largest languages matter to `F` (a union), the smallest to `G`.
            if out.len() > 1 && a.inclusion().is_some() {
                let all_states = std::mem::take(out);
                out.extend(all_states.iter().copied().filter(|&q| {
                    !all_states.iter().any(|&r| r != q && if all { a.included(r, q) } else { a.included(q, r) })
                }));
            }
        },
        |c| if all { c.iter().all(|&q| a.accepts(q)) } else { c.iter().any(|&q| a.accepts(q)) },
    )?;
    Ok(Sub::new(dfa))
}

/// The DFA of the reverse of an NFA's language, by the subset construction on reversed
/// edges (`fwd(p, σ)` lists the NFA's successors). Applied twice, to an NFA and then to
/// the result, it gives the minimal DFA (Brzozowski).
fn reverse_determinize(
    n: usize,
    k: u32,
    fwd: &dyn Fn(u32, u32, &mut Vec<u32>),
    initial: &[u32],
    accepting: &[bool],
    budget: &mut Budget,
) -> Result<Dfa, Over> {
    let ku = k as usize;
    if n.saturating_mul(ku) > budget.max_entries {
        return Err(Over::Entries);
    }
    let mut pred: Vec<Vec<u32>> = vec![Vec::new(); n * ku];
    let mut succ = Vec::new();
    for p in 0..n as u32 {
        for a in 0..k {
            succ.clear();
            fwd(p, a, &mut succ);
            for &t in &succ {
                pred[t as usize * ku + a as usize].push(p);
            }
        }
    }
    let start: Vec<u32> = (0..n as u32).filter(|&q| accepting[q as usize]).collect();
    explore(
        k,
        start,
        budget,
        |c, a, out| {
            for &t in c {
                out.extend_from_slice(&pred[t as usize * ku + a as usize]);
            }
            out.sort_unstable();
            out.dedup();
        },
        |c| c.iter().any(|q| initial.contains(q)),
    )
}

/// `F a` by Brzozowski's construction: reversed, `F a` looks at a prefix, whose DFA is
/// small where the forward one must remember a window of the last letters (`X` chains).
fn eventually_by_reversal(a: &Sub, budget: &mut Budget) -> Result<Sub, Over> {
    let (n, k, w) = (a.dfa.n_states(), a.dfa.n_letters, a.dfa.n_states() as u32);
    // The NFA: `w` waits, and at any position starts a run of `a`'s DFA.
    let fwd = |p: u32, l: u32, out: &mut Vec<u32>| {
        if p == w {
            out.extend([w, a.next(a.dfa.initial, l)]);
        } else {
            out.push(a.next(p, l));
        }
    };
    let mut accepting = a.dfa.accepting.clone();
    accepting.push(false);
    let once = minimize(&reverse_determinize(n + 1, k, &fwd, &[w], &accepting, budget)?);
    let fwd = |p: u32, l: u32, out: &mut Vec<u32>| out.push(once.next(p, l));
    let twice = reverse_determinize(once.n_states(), k, &fwd, &[once.initial], &once.accepting, budget)?;
    Ok(Sub::new(twice))
}

/// `F a` or `G a` (`G a ≡ ¬F¬a`): by reversal first, within a quarter of the budget of
/// one automaton, else forward.
fn eventually_or_always_small(a: &Sub, all: bool, budget: &mut Budget) -> Result<Sub, Over> {
    let na;
    let x = if all {
        na = complement(a, budget)?;
        &na
    } else {
        a
    };
    let full = budget.max_entries;
    budget.max_entries = full / 4;
    let reversed = eventually_by_reversal(x, budget);
    budget.max_entries = full;
    let f = match reversed {
        Ok(f) => f,
        Err(Over::Work) => return Err(Over::Work),
        Err(Over::Entries) => eventually_or_always(x, false, budget)?,
    };
    if all { complement(&f, budget) } else { Ok(f) }
}

/// `a U b` by Brzozowski's construction on its alternating automaton (`u` reads `σ` as
/// `b·σ ∨ (a·σ ∧ u)`): read backwards, a state is the set of states that accept the
/// rest of the trace (`u` never at its end); then reversed once more.
fn until_by_reversal(a: &Sub, b: &Sub, budget: &mut Budget) -> Result<Sub, Over> {
    let (na, nb, k) = (a.dfa.n_states() as u32, b.dfa.n_states() as u32, a.dfa.n_letters);
    let u = na + nb;
    let mut start: Vec<u32> = (0..na).filter(|&q| a.accepts(q)).collect();
    start.extend((0..nb).filter(|&q| b.accepts(q)).map(|q| na + q));
    let mut holds = vec![false; u as usize + 1];
    let once = explore(
        k,
        start,
        budget,
        |c, l, out| {
            holds.iter_mut().for_each(|h| *h = false);
            c.iter().for_each(|&q| holds[q as usize] = true);
            out.extend((0..na).filter(|&q| holds[a.next(q, l) as usize]));
            out.extend((0..nb).filter(|&q| holds[(na + b.next(q, l)) as usize]).map(|q| na + q));
            let now_b = holds[(na + b.next(b.dfa.initial, l)) as usize];
            if now_b || (holds[a.next(a.dfa.initial, l) as usize] && holds[u as usize]) {
                out.push(u);
            }
        },
        |c| c.last() == Some(&u),
    )?;
    let once = minimize(&once);
    let fwd = |p: u32, l: u32, out: &mut Vec<u32>| out.push(once.next(p, l));
    let twice = reverse_determinize(once.n_states(), k, &fwd, &[once.initial], &once.accepting, budget)?;
    Ok(Sub::new(twice))
}

/// `a U b`: by reversal first, within a quarter of the budget of one automaton, else
/// forward.
fn until_small(a: &Sub, b: &Sub, budget: &mut Budget) -> Result<Sub, Over> {
    let full = budget.max_entries;
    budget.max_entries = full / 4;
    let reversed = until_by_reversal(a, b, budget);
    budget.max_entries = full;
    match reversed {
        Ok(f) => Ok(f),
        Err(Over::Work) => Err(Over::Work),
        Err(Over::Entries) => until(a, b, budget),
    }
}

fn until(a: &Sub, b: &Sub, budget: &mut Budget) -> Result<Sub, Over> {
    // A configuration is the list `qa0 qb0 qa1 qb1 …`, oldest start first.
    let accept = |c: &[u32]| {
        for p in c.chunks_exact(2) {
            if b.accepts(p[1]) {
                return true;
            }
            if !a.accepts(p[0]) {
                return false;
            }
        }
        false
    };
    let dfa = explore(
        a.dfa.n_letters,
        Vec::new(),
        budget,
        |c, l, out| {
            let moved = c.chunks_exact(2).map(|p| (a.next(p[0], l), b.next(p[1], l)));
            let mut prefix_sure = true; // the `a` runs of all earlier positions surely hold
            for (qa, qb) in moved.chain([(a.next(a.dfa.initial, l), b.next(b.dfa.initial, l))]) {
                let earlier = |p: &[u32]| (p[0], p[1]);
                // A later position is not a candidate when an earlier one's `b` holds
                // whenever its own does, and not a constraint when an earlier `a`
                // implies its own (every later candidate needs both).
                let qb = match (b.no, out.chunks_exact(2).any(|p| b.included(qb, earlier(p).1))) {
                    (Some(no), true) => no,
                    _ => qb,
                };
                let qa = match (a.yes, out.chunks_exact(2).any(|p| a.included(earlier(p).0, qa))) {
                    (Some(yes), true) => yes,
                    _ => qa,
                };
                let sure_a = Some(qa) == a.yes;
                if sure_a && Some(qb) == b.no {
                    continue; // neither a candidate nor a constraint
                }
                if out.chunks_exact(2).any(|p| p[0] == qa && p[1] == qb) {
                    continue;
                }
                out.extend([qa, qb]);
                if (prefix_sure && Some(qb) == b.yes) || Some(qa) == a.no {
                    break; // certain already, or no later position can be a candidate
                }
                prefix_sure &= sure_a;
            }
        },
        accept,
    )?;
    Ok(Sub::new(dfa))
}

/// The minimal DFA of `f` over the valuations of `aps` (letter bit `j` is `aps[j]`),
/// built bottom up by an explicit post-order walk.
pub(super) fn build(f: &Formula, aps: &[String], budget: &mut Budget) -> Result<Dfa, Over> {
    use FormulaKind::*;
    let k = 1u32 << aps.len();
    let mut todo: Vec<(&Formula, bool)> = vec![(f, false)];
    let mut done: Vec<Sub> = Vec::new();
    while let Some((g, expanded)) = todo.pop() {
        let children: [Option<&Formula>; 2] = match &g.kind {
            True | False | Last | Atom(_) => [None, None],
            Not(x) | Next(x) | WeakNext(x) | Eventually(x) | Always(x) => [Some(x), None],
            And(a, b) | Or(a, b) | Implies(a, b) | Iff(a, b) | Until(a, b) | Release(a, b) => [Some(a), Some(b)],
        };
        if !expanded && children[0].is_some() {
            todo.push((g, true));
            // The left operand is built first, so its DFA is below the right one's.
            todo.extend(children.iter().rev().flatten().map(|c| (*c, false)));
            continue;
        }
        let last = |budget: &mut Budget| {
            let dfa = explore(k, vec![0], budget, |c, _, out| out.push((c[0] + 1).min(2)), |c| c[0] == 1)?;
            Ok(Sub::new(dfa))
        };
        let sub = match &g.kind {
            True => first_letter(k, budget, |_| true)?,
            False => first_letter(k, budget, |_| false)?,
            Last => last(budget)?,
            Atom(name) => {
                let j = aps.iter().position(|x| x == name).expect("atoms collected beforehand");
                first_letter(k, budget, |l| l >> j & 1 == 1)?
            }
            Not(_) | Next(_) | WeakNext(_) | Eventually(_) | Always(_) => {
                let x = done.pop().expect("the operand was built");
                match &g.kind {
                    Not(_) => complement(&x, budget)?,
                    Next(_) => next(&x, false, budget)?,
                    WeakNext(_) => next(&x, true, budget)?,
                    Eventually(_) => eventually_or_always_small(&x, false, budget)?,
                    _ => eventually_or_always_small(&x, true, budget)?,
                }
            }
            _ => {
                let b = done.pop().expect("the right operand was built");
                let a = done.pop().expect("the left operand was built");
                match &g.kind {
                    And(..) => product(&a, &b, budget, |p, q| p && q)?,
                    Or(..) => product(&a, &b, budget, |p, q| p || q)?,
                    Implies(..) => product(&a, &b, budget, |p, q| !p || q)?,
                    Iff(..) => product(&a, &b, budget, |p, q| p == q)?,
                    Until(..) => until_small(&a, &b, budget)?,
                    _ => {
                        // a R b ≡ ¬(¬a U ¬b)
                        let (na, nb) = (complement(&a, budget)?, complement(&b, budget)?);
                        let u = until_small(&na, &nb, budget)?;
                        complement(&u, budget)?
                    }
                }
            }
        };
        done.push(sub);
    }
    Ok(done.pop().expect("the formula was built").dfa)
}
