//! Lowering explicit scenarios: the MDP is what the file says; every state name is also
//! a proposition holding exactly there (semantics.md §3), and `obs(s, a, s')` is the
//! class of `s'`, or nothing (semantics.md §3b) when `s'` is in a silent class or, under
//! `observer changes`, in the class of `s`. A noisy state (semantics.md §3c) emits each
//! class of its `noise` row with that row's probability: one successor entry per class,
//! the same target with the probabilities `P(s' | s, a) · E(o | s')`.

use super::{Mdp, MdpBuilder, SILENT};
use crate::check::ExplicitSpec;
use crate::syntax::ast::Observer;

pub(super) fn lower(e: &ExplicitSpec, observer: Observer) -> Mdp {
    let changes = observer == Observer::Changes;
    let symbol = |s: usize, c: u32| {
        if e.class_silent[c as usize] || (changes && e.class_of[s] == c) { SILENT } else { c }
    };
    let obs = |s: usize, t: u32| symbol(s, e.class_of[t as usize]);
    let n = e.states.len();
    let mut aps: Vec<String> = e.states.clone();
    aps.extend(e.labels.iter().map(|(l, _)| l.clone()));
    let mut label: Vec<Vec<u32>> = (0..n as u32).map(|s| vec![s]).collect();
    for (i, (_, members)) in e.labels.iter().enumerate() {
        for &s in members {
            label[s as usize].push((n + i) as u32);
        }
    }
    let mut rows: Vec<Vec<&crate::check::TransitionRow>> = vec![Vec::new(); n];
    for r in &e.rows {
        rows[r.0 as usize].push(r);
    }
    let mut b = MdpBuilder::new(e.actions.clone(), aps);
    for s in 0..n {
        rows[s].sort_by_key(|r| r.1);
        for (_, a, succ) in &rows[s] {
            // Zero-probability successors are not transitions.
            let live = succ.iter().filter(|(_, p)| *p > 0.0);
            if e.is_noisy() {
                // Noise and `changes` are refused together, so `symbol` ignores `s` here;
                // two silent classes both emit ε, and their entries add up.
                let mut out: Vec<(u32, f64, u32)> = Vec::new();
                for &(t, p) in live {
                    let emit = &e.noise[t as usize];
                    if emit.is_empty() {
                        out.push((t, p, obs(s, t)));
                        continue;
                    }
                    for &(c, q) in emit {
                        let o = symbol(s, c);
                        match out.iter_mut().find(|x| x.0 == t && x.2 == o) {
                            Some(x) => x.1 += p * q,
                            None => out.push((t, p * q, o)),
                        }
                    }
                }
                b.row(*a, out);
            } else {
                b.row(*a, live.map(|&(t, p)| (t, p, obs(s, t))));
            }
        }
        b.end_state(e.states[s].clone(), label[s].iter().copied());
    }
    let initial = e.initial.iter().copied().filter(|(_, p)| *p > 0.0).collect();
    b.finish(initial, e.class_names.clone())
}
