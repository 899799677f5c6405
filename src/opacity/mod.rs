//! Stage 5: the opaque-observation DFA (Section III of the paper).
//!
//! observation transducer `A_o` (Def. 4) × secret DFA → product transducer `A_H`
//! (Def. 5) → the two output NFAs for the satisfied and the violated secret (Def. 6) →
//! their intersection, determinized → [`OpaqueDfa`], minimized.
//!
//! Observation letters are the MDP's observation symbols `0..n_obs`, then the start
//! marker `⋊` ([`OpaqueDfa::start_letter`]) and the end marker `⋉`
//! ([`OpaqueDfa::end_letter`]).
//!
//! The intersection is never built in the pipeline: after reading `w`, the subset
//! construction of `A_H ∩ A_H†` is in the state `S_w × S_w`, where `S_w` is the subset of
//! `A_H` (semantics.md §3). So `A_H`'s subsets are determinized with the acceptance
//! "holds an end state with the secret satisfied and one with it violated". The tests
//! check this against the explicit intersection.
//!
//! Observers that are not a clock (semantics.md §3b): a move that emits nothing is an
//! ε-output of `A_o`, the MDP's observation symbol [`Mdp::silent`]. The subset
//! construction then closes every subset under ε-moves ([`determinize_closed_within`]); the
//! resulting DFA keeps the ε letter with the identity as its column, so the product MDP,
//! which feeds it every move's symbol, leaves the opaque state unchanged on a silent move.
//! The shortcut above still holds: the ε-closed pair-subset after `w` is `S_w × S_w`
//! with `S_w` ε-closed, since either side of a pair moves alone on ε.

use crate::automata::epsilon::{determinize_closed_nfa, determinize_closed_within};
use crate::automata::minimize::{minimize, minimize_sparse};
use crate::automata::{Dfa, Nfa, SparseDfa, powerset::determinize_within};
use crate::hash::FxMap;
use crate::limit::{Exceeded, Limits};
use crate::ltlf::LtlfDfa;
use crate::model::Mdp;

/// A state of the product transducer `A_H`: an MDP state (or `⊤`/`⊥`) and a secret DFA
/// state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct HState {
    pub mdp: u32,
    pub secret: u32,
}

/// Markers for the start and stop states in [`HState::mdp`].
pub const TOP: u32 = u32::MAX;
pub const BOTTOM: u32 = u32::MAX - 1;

/// The observation transducer `A_o` of Def. 4: the MDP read as a machine whose input is a
/// transition `(s, a, s')` and whose output is `obs(s, a, s')`, with `⋊` on the start move
/// and `⋉` on the stop move. It is a view of the MDP; nothing is copied.
pub struct ObservationTransducer<'a> {
    pub mdp: &'a Mdp,
}

impl ObservationTransducer<'_> {
    pub fn start_letter(&self) -> u32 {
        self.mdp.n_obs()
    }
    pub fn end_letter(&self) -> u32 {
        self.mdp.n_obs() + 1
    }
    pub fn n_letters(&self) -> u32 {
        self.mdp.n_obs() + 2
    }
    /// The moves out of a transducer state as `(output, next state)`, inputs dropped
    /// (several inputs with the same output and target collapse into one move).
    pub fn moves(&self, s: u32, out: &mut Vec<(u32, u32)>) {
        out.clear();
        match s {
            TOP => out.extend(self.mdp.initial.iter().map(|&(s0, _)| (self.start_letter(), s0))),
            BOTTOM => {}
            s => {
                for r in self.mdp.rows(s) {
                    for i in self.mdp.succs(r) {
                        out.push((self.mdp.succ_obs[i], self.mdp.succ_target[i]));
                    }
                }
                out.push((self.end_letter(), BOTTOM));
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// The product transducer `A_H` of Def. 5, reachable part only, with inputs dropped:
/// it is exactly the shared structure of the two NFAs of Def. 6.
#[derive(Clone, Debug)]
pub struct ProductTransducer {
    pub states: Vec<HState>,
    pub graph: Nfa,
}

impl ProductTransducer {
    /// `F_h`: end states with the secret satisfied.
    pub fn satisfied(&self, secret: &LtlfDfa) -> Vec<bool> {
        self.states.iter().map(|h| h.mdp == BOTTOM && secret.dfa.accepting[h.secret as usize]).collect()
    }
    /// `F_h†`: end states with the secret violated.
    pub fn violated(&self, secret: &LtlfDfa) -> Vec<bool> {
        self.states.iter().map(|h| h.mdp == BOTTOM && !secret.dfa.accepting[h.secret as usize]).collect()
    }
}

/// Def. 5: builds `A_H` from `(⊤, init_s)`. The secret DFA reads `L(s')` on every move
/// into an MDP state and stays put on the stop move.
pub fn product_transducer(mdp: &Mdp, secret: &LtlfDfa) -> ProductTransducer {
    // Unlimited, only an allocation failure could stop it (and std aborts on those too).
    product_transducer_within(mdp, secret, Limits::NONE).unwrap_or_else(|e| panic!("{}", e.what))
}

/// [`product_transducer`], stopped when it passes `limits.max_states` states.
pub fn product_transducer_within(mdp: &Mdp, secret: &LtlfDfa, limits: Limits) -> Result<ProductTransducer, Exceeded> {
    let fst = ObservationTransducer { mdp };
    let letters = secret.letters(mdp);
    let mut index: FxMap<HState, u32> = FxMap::default();
    let start = HState { mdp: TOP, secret: secret.dfa.initial };
    let mut states = vec![start];
    index.insert(start, 0);
    let mut lists: Vec<Vec<(u32, u32)>> = Vec::new();
    let mut moves = Vec::new();
    let mut i = 0;
    while i < states.len() {
        let h = states[i];
        fst.moves(h.mdp, &mut moves);
        let mut out = Vec::with_capacity(moves.len());
        for &(o, s2) in &moves {
            let q2 = if s2 == BOTTOM { h.secret } else { secret.dfa.next(h.secret, letters[s2 as usize]) };
            let h2 = HState { mdp: s2, secret: q2 };
            let n = states.len() as u32;
            let id = *index.entry(h2).or_insert_with(|| {
                states.push(h2);
                n
            });
            if states.len() > limits.max_states {
                let what = "the product transducer A_H (MDP states × secret DFA states)";
                return Err(Exceeded::states(what, states.len() as u64, limits.max_states, false));
            }
            out.push((o, id));
        }
        lists.push(out);
        i += 1;
    }
    let n = states.len();
    let graph = Nfa::from_lists(fst.n_letters(), vec![0], vec![false; n], lists);
    Ok(ProductTransducer { states, graph })
}

/// Def. 6: the NFAs accepting `L_O(A_H)` (secret satisfied) and `L_O(A_H†)` (violated).
pub fn secret_nfas(h: &ProductTransducer, secret: &LtlfDfa) -> (Nfa, Nfa) {
    let sat = Nfa { accepting: h.satisfied(secret), ..h.graph.clone() };
    let viol = Nfa { accepting: h.violated(secret), ..h.graph.clone() };
    (sat, viol)
}

/// The opaque-observation DFA `A^opaque`: accepts exactly the opaque observations.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OpaqueDfa {
    pub dfa: SparseDfa,
    /// Observation symbols of the MDP; letters `n_obs` and `n_obs + 1` are `⋊` and `⋉`.
    pub n_obs: u32,
    /// Size of the product transducer and of the DFA before minimization (for stats).
    pub transducer_states: usize,
    pub unminimized_states: usize,
    /// The letter of a move that emits nothing ([`Mdp::silent`]); its column is the
    /// identity.
    pub silent: Option<u32>,
    /// Whether some end state of `A_H` satisfies the secret, and whether some violates
    /// it (for the diagnostic about observers that decide nothing).
    pub secret_outcomes: (bool, bool),
}

impl OpaqueDfa {
    /// A one-state DFA that accepts nothing: the product with it is `M × A_task` alone,
    /// for questions about the task only (such as its largest achievable probability).
    pub fn blind(n_obs: u32) -> OpaqueDfa {
        let dfa = SparseDfa::from_rows(n_obs + 2, 0, vec![false], 0, &[Vec::new()]);
        OpaqueDfa {
            dfa,
            n_obs,
            transducer_states: 0,
            unminimized_states: 1,
            silent: None,
            secret_outcomes: (false, false),
        }
    }
    pub fn start_letter(&self) -> u32 {
        self.n_obs
    }
    pub fn end_letter(&self) -> u32 {
        self.n_obs + 1
    }
}

/// The whole stage: `A_H`, then the subset construction with the pair-subset
/// acceptance of semantics.md §3, then minimization.
pub fn build(mdp: &Mdp, secret: &LtlfDfa) -> OpaqueDfa {
    build_within(mdp, secret, Limits::NONE).unwrap_or_else(|e| panic!("{}", e.what))
}

/// [`build`], stopped at the size limits (the subset construction cannot be sized before
/// it runs, so it is counted while it runs).
pub fn build_within(mdp: &Mdp, secret: &LtlfDfa, limits: Limits) -> Result<OpaqueDfa, Exceeded> {
    let h = product_transducer_within(mdp, secret, limits)?;
    let sat = h.satisfied(secret);
    let viol = h.violated(secret);
    let accept = |subset: &[u32]| subset.iter().any(|&q| sat[q as usize]) && subset.iter().any(|&q| viol[q as usize]);
    let raw = match mdp.silent {
        None => determinize_within(&h.graph, accept, limits)?,
        Some(eps) => determinize_closed_within(&h.graph, eps, accept, limits)?,
    };
    Ok(OpaqueDfa {
        dfa: minimize_sparse(&raw),
        n_obs: mdp.n_obs(),
        transducer_states: h.states.len(),
        unminimized_states: raw.n_states(),
        silent: mdp.silent,
        secret_outcomes: (sat.contains(&true), viol.contains(&true)),
    })
}

/// The same DFA built the long way, as the paper describes it: intersect the two NFAs of
/// Def. 6, determinize, minimize. For cross-checking [`build`].
pub fn build_by_intersection(mdp: &Mdp, secret: &LtlfDfa) -> Dfa {
    let h = product_transducer(mdp, secret);
    let (sat, viol) = secret_nfas(&h, secret);
    match mdp.silent {
        None => {
            let both = crate::automata::product::intersect(&sat, &viol);
            minimize(&crate::automata::powerset::determinize_nfa(&both))
        }
        // Def. 6's NFAs with ε-moves: either side moves alone on ε.
        Some(eps) => {
            let both = crate::automata::product::intersect_with_epsilon(&sat, &viol, eps);
            minimize(&determinize_closed_nfa(&both, eps))
        }
    }
}
