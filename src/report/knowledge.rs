//! What an opaque-DFA state means: the observer's knowledge after the observations that
//! lead there (semantics.md §3).
//!
//! The opaque DFA is minimized, so one of its states stands for every observer estimate
//! `S_w` (a subset of the product transducer `A_H`, Def. 5) with the same opaque futures.
//! The estimates are rebuilt here by the subset construction over `A_H` (the same work
//! the opacity stage did before minimizing), each paired with the minimized state it
//! maps to, and summarized per minimized state: which secret outcomes the observer still
//! thinks possible, and which MDP states it thinks the robot may be in.

use crate::hash::FxMap;
use crate::ltlf::LtlfDfa;
use crate::model::Mdp;
use crate::opacity::{self, BOTTOM, OpaqueDfa, TOP};

/// What the observer knows of the secret, over the plays that reach an opaque-DFA state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SecretKnowledge {
    /// Some estimate here has every continuation satisfy the secret.
    pub surely_satisfied: bool,
    /// Some estimate here has every continuation violate it.
    pub surely_violated: bool,
    /// Some estimate here allows both outcomes.
    pub open: bool,
    /// No observation word from here is opaque: the opaque DFA state accepts nothing.
    pub lost: bool,
}

impl SecretKnowledge {
    /// `satisfied`, `violated`, `open`, or several of them joined by ` or ` (an opaque-DFA
    /// state merges estimates with the same opaque futures, which may differ here).
    pub fn describe(self) -> String {
        let mut v = Vec::new();
        if self.surely_satisfied {
            v.push("surely satisfied");
        }
        if self.surely_violated {
            v.push("surely violated");
        }
        if self.open {
            v.push("still open");
        }
        let mut text = match v.len() {
            0 => "unreached".to_string(),
            1 => v[0].to_string(),
            n => format!("{} or {}", v[..n - 1].join(", "), v[n - 1]),
        };
        if self.lost {
            text.push_str(" (opacity lost: no continuation leaves the observer unsure)");
        }
        text
    }
}

/// The observer's knowledge at one opaque-DFA state.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Knowledge {
    pub secret: SecretKnowledge,
    /// MDP states the observer considers possible (sorted ids); `start` is `⊤`.
    pub states: Vec<u32>,
    pub start: bool,
    /// The play has stopped (`⋉` was read).
    pub stopped: bool,
}

impl Knowledge {
    /// The possible states by name, the list cut after `max` names.
    pub fn describe_states(&self, mdp: &Mdp, start_name: &str, max: usize) -> String {
        let mut names: Vec<&str> = Vec::new();
        if self.start {
            names.push(start_name);
        }
        names.extend(self.states.iter().map(|&s| mdp.state_names[s as usize].as_str()));
        if self.stopped {
            names.push("(stopped)");
        }
        if names.len() <= max {
            names.join(" ")
        } else {
            format!("{} … ({} more)", names[..max].join(" "), names.len() - max)
        }
    }

    /// All possible states by name (for JSON).
    pub fn state_names(&self, mdp: &Mdp, start_name: &str) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        if self.start {
            v.push(start_name.to_string());
        }
        v.extend(self.states.iter().map(|&s| mdp.state_names[s as usize].clone()));
        v
    }
}

/// The knowledge of every opaque-DFA state (index = state id).
pub fn observer_knowledge(mdp: &Mdp, secret: &LtlfDfa, opaque: &OpaqueDfa) -> Vec<Knowledge> {
    let h = opacity::product_transducer(mdp, secret);
    let n = h.states.len();
    // Which end outcomes each A_H state can still reach: backwards search from the
    // satisfied and the violated end states.
    let mut preds: Vec<Vec<u32>> = vec![Vec::new(); n];
    for q in 0..n as u32 {
        for &(_, t) in h.graph.edges(q) {
            preds[t as usize].push(q);
        }
    }
    let reach = |ends: Vec<bool>| -> Vec<bool> {
        let mut seen = ends;
        let mut stack: Vec<u32> = (0..n as u32).filter(|&q| seen[q as usize]).collect();
        while let Some(q) = stack.pop() {
            for &p in &preds[q as usize] {
                if !seen[p as usize] {
                    seen[p as usize] = true;
                    stack.push(p);
                }
            }
        }
        seen
    };
    let can_sat = reach(h.satisfied(secret));
    let can_viol = reach(h.violated(secret));

    let mut out = vec![Knowledge::default(); opaque.dfa.n_states()];
    let mut states_of: Vec<Vec<u32>> = vec![Vec::new(); opaque.dfa.n_states()];
    let mut index: FxMap<Box<[u32]>, ()> = FxMap::default();
    let mut init = h.graph.initial.clone();
    init.sort_unstable();
    init.dedup();
    let init: Box<[u32]> = init.into();
    index.insert(init.clone(), ());
    let mut stack: Vec<(Box<[u32]>, u32)> = vec![(init, opaque.dfa.initial)];
    // The subset construction's own successor routine (linear in a subset's edges).
    let mut succ = crate::automata::powerset::Successors::new(&h.graph, None);
    let mut next = crate::automata::powerset::SuccessorList::default();
    while let Some((set, qo)) = stack.pop() {
        let k = &mut out[qo as usize];
        let (sat, viol) = (set.iter().any(|&q| can_sat[q as usize]), set.iter().any(|&q| can_viol[q as usize]));
        match (sat, viol) {
            (true, true) => k.secret.open = true,
            (true, false) => k.secret.surely_satisfied = true,
            (false, true) => k.secret.surely_violated = true,
            (false, false) => {}
        }
        for &q in set.iter() {
            match h.states[q as usize].mdp {
                TOP => k.start = true,
                BOTTOM => k.stopped = true,
                s => states_of[qo as usize].push(s),
            }
        }
        succ.compute(&set, &mut next);
        for (letter, target) in next.iter() {
            if index.contains_key(target) {
                continue;
            }
            let target: Box<[u32]> = target.into();
            index.insert(target.clone(), ());
            stack.push((target, opaque.dfa.next(qo, letter)));
        }
    }
    // Opacity is lost where no accepting opaque-DFA state can be reached.
    let d = &opaque.dfa;
    let mut back: Vec<Vec<u32>> = vec![Vec::new(); d.n_states()];
    for q in 0..d.n_states() as u32 {
        for l in 0..d.n_letters {
            back[d.next(q, l) as usize].push(q);
        }
    }
    let mut live = d.accepting.clone();
    let mut stack: Vec<u32> = (0..d.n_states() as u32).filter(|&q| live[q as usize]).collect();
    while let Some(q) = stack.pop() {
        for &p in &back[q as usize] {
            if !live[p as usize] {
                live[p as usize] = true;
                stack.push(p);
            }
        }
    }
    for (k, &l) in out.iter_mut().zip(&live) {
        k.secret.lost = !l;
    }
    for (k, mut s) in out.iter_mut().zip(states_of) {
        s.sort_unstable();
        s.dedup();
        k.states = s;
    }
    out
}
