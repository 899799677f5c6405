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
        let mut text = self.describe_outcomes();
        if self.lost {
            text.push_str(" (opacity lost: no continuation leaves the observer unsure)");
        }
        text
    }

    /// [`Self::describe`] without the note on lost opacity: the part of an observer's
    /// name in a policy file (see [`MemoryNames`]).
    pub fn describe_outcomes(self) -> String {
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
        match v.len() {
            0 => "unreached".to_string(),
            1 => v[0].to_string(),
            n => format!("{} or {}", v[..n - 1].join(", "), v[n - 1]),
        }
    }

    /// Reads what [`Self::describe_outcomes`] writes (the parts in any order, joined by
    /// `,` or `or`); `Err` names the part it does not know.
    pub fn parse_outcomes(text: &str) -> Result<SecretKnowledge, String> {
        let mut k = SecretKnowledge::default();
        for part in text.split(',').flat_map(|p| p.split(" or ")) {
            let part = part.trim();
            match part {
                "surely satisfied" => k.surely_satisfied = true,
                "surely violated" => k.surely_violated = true,
                "still open" => k.open = true,
                "" => {}
                other => return Err(other.to_string()),
            }
        }
        Ok(k)
    }

    /// The outcomes alone, for comparing names (`lost` follows from the state).
    fn outcomes(self) -> (bool, bool, bool) {
        (self.surely_satisfied, self.surely_violated, self.open)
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
    /// The possible states by name, the list cut after `max` names: the names shown
    /// and how many more there are.
    pub fn shown_states<'a>(&self, mdp: &'a Mdp, start_name: &'a str, max: usize) -> (Vec<&'a str>, usize) {
        // Only the names shown are looked up: a state's estimate can hold every MDP state.
        let start = self.start.then_some(start_name);
        let stopped = self.stopped.then_some("(stopped)");
        let all = start.iter().copied().chain(self.states.iter().map(|&s| mdp.state_names[s as usize].as_str()));
        let names: Vec<&str> = all.chain(stopped).take(max).collect();
        let n = self.start as usize + self.states.len() + self.stopped as usize;
        (names, n.saturating_sub(max))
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
    // The subset construction's own successor routine (linear in a subset's edges),
    // with the same ε-closure as the opaque DFA's for observers with silent moves
    // (semantics.md §3b), so the subsets walked are the ones that DFA was built from.
    let mut succ = crate::automata::powerset::Successors::new(&h.graph, opaque.silent);
    let mut init = h.graph.initial.clone();
    succ.close(&mut init);
    let init: Box<[u32]> = init.into();
    index.insert(init.clone(), ());
    let mut stack: Vec<(Box<[u32]>, u32)> = vec![(init, opaque.dfa.initial)];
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
        d.each_move(q, None, |_, t| back[t as usize].push(q));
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

/// Names of the policy's memory a person can read and write: the task
/// DFA state as `done` / `not yet`, and an opaque-DFA state by what the observer knows
/// there (the secret's outcomes it still thinks possible, the MDP states it thinks the
/// robot may be in, whether the play has stopped) and, where two states share that
/// description, by a shortest observation word that leads to it (which names it
/// uniquely: the opaque DFA is deterministic).
pub struct MemoryNames {
    pub knowledge: Vec<Knowledge>,
    /// Breadth-first tree of the opaque DFA from its initial state: `(parent, letter)`,
    /// `u32::MAX` for the initial state and states no word reaches.
    parent: Vec<(u32, u32)>,
    /// The description of an opaque-DFA state is shared with another reached state.
    shared: Vec<bool>,
    /// The name of each task DFA state.
    task_names: Vec<String>,
    /// The opaque-DFA states by the MDP states the observer thinks possible (and
    /// whether the start is one), so that a name is found without a scan.
    by_states: FxMap<(Box<[u32]>, bool), Vec<u32>>,
}

/// What a name compares: the outcomes, the possible states, start and stop.
type Key<'a> = ((bool, bool, bool), &'a [u32], bool, bool);

fn key(k: &Knowledge) -> Key<'_> {
    (k.secret.outcomes(), &k.states, k.start, k.stopped)
}

impl MemoryNames {
    /// `task_states`: the task DFA states the product MDP holds (a class with one of
    /// them is named by the class alone).
    pub fn new(mdp: &Mdp, task: &LtlfDfa, secret: &LtlfDfa, opaque: &OpaqueDfa, task_states: &[u32]) -> Self {
        Self::with_knowledge(observer_knowledge(mdp, secret, opaque), task, opaque, task_states)
    }

    pub fn with_knowledge(knowledge: Vec<Knowledge>, task: &LtlfDfa, opaque: &OpaqueDfa, task_states: &[u32]) -> Self {
        let d = &opaque.dfa;
        let n = d.n_states();
        let mut parent = vec![(u32::MAX, u32::MAX); n];
        let mut seen = vec![false; n];
        seen[d.initial as usize] = true;
        let mut queue = std::collections::VecDeque::from([d.initial]);
        while let Some(q) = queue.pop_front() {
            d.each_move(q, opaque.silent, |l, t| {
                if !std::mem::replace(&mut seen[t as usize], true) {
                    parent[t as usize] = (q, l);
                    queue.push_back(t);
                }
            });
        }
        let mut count: FxMap<Key, u32> = FxMap::default();
        for k in &knowledge {
            *count.entry(key(k)).or_insert(0) += 1;
        }
        let shared = knowledge.iter().map(|k| count[&key(k)] > 1).collect();
        let mut per_class = [0u32; 2];
        let mut present = vec![false; task.dfa.n_states()];
        for &t in task_states {
            if !std::mem::replace(&mut present[t as usize], true) {
                per_class[task.dfa.accepting[t as usize] as usize] += 1;
            }
        }
        let task_names = (0..task.dfa.n_states())
            .map(|t| {
                let done = task.dfa.accepting[t];
                let class = if done { "done" } else { "not yet" };
                if per_class[done as usize] > 1 { format!("{class} ({t})") } else { class.to_string() }
            })
            .collect();
        let mut by_states: FxMap<(Box<[u32]>, bool), Vec<u32>> = FxMap::default();
        for (q, k) in knowledge.iter().enumerate() {
            by_states.entry((k.states.clone().into(), k.start)).or_default().push(q as u32);
        }
        MemoryNames { knowledge, parent, shared, task_names, by_states }
    }

    pub fn task_name(&self, t: u32) -> &str {
        &self.task_names[t as usize]
    }

    /// The task DFA states a name means: `done`, `not yet`, or either with ` (N)`.
    pub fn task_states(&self, task: &LtlfDfa, name: &str) -> Result<Vec<u32>, String> {
        let name = name.trim();
        let (class, number) = match name.split_once('(') {
            Some((c, rest)) => {
                let n = rest.strip_suffix(')').and_then(|x| x.trim().parse::<u32>().ok());
                (c.trim(), Some(n.ok_or_else(|| format!("`{name}` has no task state number in its parentheses"))?))
            }
            None => (name, None),
        };
        let done = match class {
            "done" => true,
            "not yet" => false,
            _ => return Err(format!("the task state is `done` or `not yet`, not `{class}`")),
        };
        let n = task.dfa.n_states() as u32;
        match number {
            Some(t) if t >= n || task.dfa.accepting[t as usize] != done => {
                Err(format!("the task DFA has no `{class}` state {t}"))
            }
            Some(t) => Ok(vec![t]),
            None => Ok((0..n).filter(|&t| task.dfa.accepting[t as usize] == done).collect()),
        }
    }

    /// Whether the observer's description at `q` is shared, so that its name needs the word.
    pub fn needs_word(&self, q: u32) -> bool {
        self.shared[q as usize]
    }

    /// A shortest observation word (opaque-DFA letters) leading to `q`; `None` if no
    /// word does.
    pub fn word(&self, opaque: &OpaqueDfa, q: u32) -> Option<Vec<u32>> {
        let mut w = Vec::new();
        let mut at = q;
        while at != opaque.dfa.initial {
            let (p, l) = self.parent[at as usize];
            if p == u32::MAX {
                return None;
            }
            w.push(l);
            at = p;
        }
        w.reverse();
        Some(w)
    }

    /// The opaque-DFA states whose description is `outcomes`, `states`, `start`, `stopped`
    /// (each `None`: any), sorted.
    pub fn matching(
        &self,
        outcomes: Option<SecretKnowledge>,
        states: Option<(&[u32], bool)>,
        stopped: Option<bool>,
    ) -> Vec<u32> {
        let all: Vec<u32>;
        let candidates: &[u32] = match states {
            Some((s, start)) => self.by_states.get(&(s.into(), start)).map_or(&[], Vec::as_slice),
            None => {
                all = (0..self.knowledge.len() as u32).collect();
                &all
            }
        };
        candidates.iter().copied().filter(|&q| self.describes(q, outcomes, states, stopped)).collect()
    }

    /// Whether the description of `q` is `outcomes`, `states`, `stopped` (`None`: any).
    pub fn describes(
        &self,
        q: u32,
        outcomes: Option<SecretKnowledge>,
        states: Option<(&[u32], bool)>,
        stopped: Option<bool>,
    ) -> bool {
        let k = &self.knowledge[q as usize];
        outcomes.is_none_or(|o| o.outcomes() == k.secret.outcomes())
            && states.is_none_or(|(s, start)| s == k.states.as_slice() && start == k.start)
            && stopped.is_none_or(|b| b == k.stopped)
    }
}

/// The name of an opaque-DFA letter: an observation of the MDP, `⋊` or `⋉`.
pub fn letter_name(mdp: &Mdp, opaque: &OpaqueDfa, l: u32) -> String {
    if l == opaque.n_obs {
        "⋊".into()
    } else if l == opaque.n_obs + 1 {
        "⋉".into()
    } else {
        mdp.obs_names[l as usize].clone()
    }
}
