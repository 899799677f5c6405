//! The scenario's MDP (before any product) as a PRISM-language module, to explore in
//! PRISM: one variable `s` for the state, one command per state and action, a label per
//! proposition, and the observation as formulas, one Boolean formula `obs_K` per class
//! (the class of the state just entered: semantics.md §3, §4). The stop move and the
//! markers are opq's, not the model's, so they are left out; a state with no action is
//! a deadlock, which PRISM fixes with a self-loop by default. Under noise (semantics.md
//! §3c) a state emits one of several symbols on being entered: the module's moves are the
//! MDP's (the noise does not change where the robot goes), and comments give `E(o | s)`
//! per state instead of the class formulas.

use super::ident::ident;
use super::num;
use crate::pipeline::Built;
use std::fmt::Write;

pub fn module(b: &Built) -> Option<String> {
    let m = &b.mdp;
    let n = m.n_states();
    let mut s = format!("// opq: the MDP of scenario {}; states:\n", b.checked.name);
    for (i, name) in m.state_names.iter().enumerate() {
        let _ = writeln!(s, "//   s={i} is {name}");
    }
    s.push_str("mdp\n\n");
    let point = match m.initial.as_slice() {
        [(s0, _)] => Some(*s0),
        _ => None,
    };
    let _ = writeln!(s, "module {}", ident(&b.checked.name));
    match point {
        Some(s0) => {
            let _ = writeln!(s, "  s : [0..{}] init {s0};", n.saturating_sub(1));
        }
        None => {
            // PRISM's language has no initial distribution: start in `s=-1` and draw it.
            let _ = writeln!(s, "  s : [-1..{}] init -1;", n.saturating_sub(1));
            let d: Vec<String> = m.initial.iter().map(|&(t, p)| format!("{}:(s'={t})", num(p))).collect();
            let _ = writeln!(s, "  [{}] s=-1 -> {};", ident(&b.checked.start_name), d.join(" + "));
        }
    }
    for st in 0..n as u32 {
        for r in m.rows(st) {
            let d: Vec<String> = if m.noisy {
                // One entry per symbol: the move to a target is their sum.
                let mut to: Vec<(u32, f64)> = Vec::new();
                for i in m.succs(r) {
                    match to.iter_mut().find(|x| x.0 == m.succ_target[i]) {
                        Some(x) => x.1 += m.succ_prob[i],
                        None => to.push((m.succ_target[i], m.succ_prob[i])),
                    }
                }
                to.iter().map(|&(t, p)| format!("{}:(s'={t})", num(p))).collect()
            } else {
                m.succs(r).map(|i| format!("{}:(s'={})", num(m.succ_prob[i]), m.succ_target[i])).collect()
            };
            let _ =
                writeln!(s, "  [{}] s={st} -> {};", ident(&m.action_names[m.row_action[r] as usize]), d.join(" + "));
        }
    }
    s.push_str("endmodule\n\n");
    for (j, a) in m.ap_names.iter().enumerate() {
        let states: Vec<String> = (0..n as u32)
            .filter(|&st| m.label(st).binary_search(&(j as u32)).is_ok())
            .map(|st| format!("s={st}"))
            .collect();
        let _ = writeln!(
            s,
            "label \"{}\" = {};",
            ident(a),
            if states.is_empty() { "false".into() } else { states.join(" | ") }
        );
    }
    if m.noisy {
        noise_comments(m, &mut s);
        return Some(s);
    }
    // The class of each state, from the observations of the moves into it.
    let class = super::prism::class_of_target(m)?;
    s.push('\n');
    for (k, name) in m.obs_names.iter().enumerate() {
        let states: Vec<String> =
            (0..n).filter(|&st| class[st] == Some(k as u32)).map(|st| format!("s={st}")).collect();
        let _ = writeln!(
            s,
            "// observation {k}: {name}\nformula obs_{k} = {};",
            if states.is_empty() { "false".into() } else { states.join(" | ") }
        );
    }
    Some(s)
}

/// `E(o | s)` of each state some move enters, as comments: the noise of semantics.md §3c,
/// which no PRISM formula of the state alone can say.
fn noise_comments(m: &crate::model::Mdp, s: &mut String) {
    let _ = writeln!(s, "\n// The observations are noisy (semantics.md §3c); the noise declared:");
    for l in &m.noise_notes {
        let _ = writeln!(s, "//   {l}");
    }
    let _ = writeln!(s, "// Entering a state emits each observation with the probability given here:");
    let mut done = vec![false; m.n_states()];
    for r in 0..m.row_action.len() {
        for i in m.succs(r) {
            let t = m.succ_target[i];
            if std::mem::replace(&mut done[t as usize], true) {
                continue;
            }
            let total: f64 = m.succs(r).filter(|&j| m.succ_target[j] == t).map(|j| m.succ_prob[j]).sum();
            let emits: Vec<String> = m
                .succs(r)
                .filter(|&j| m.succ_target[j] == t)
                .map(|j| format!("{} {}", m.obs_names[m.succ_obs[j] as usize], num(m.succ_prob[j] / total)))
                .collect();
            let _ = writeln!(s, "//   s={t}: {}", emits.join(", "));
        }
    }
}
