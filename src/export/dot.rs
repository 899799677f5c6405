//! Graphviz DOT of every automaton of the pipeline: the task DFA and the secret DFA
//! (guards as small formulas), the product transducer `A_H` of Def. 5 (states
//! `(s, q)`, edges the observations it outputs), the opaque-observation DFA and the
//! product MDP of Def. 7 with its explicit stop sinks. Each graph is refused past the
//! size cap with an `opq::export` error: no layout of thousands of nodes is readable.

use super::explicit::{self, OPAQUE};
use super::{OutFile, num};
use crate::diag::{Code, Diagnostic};
use crate::ltlf::LtlfDfa;
use crate::opacity::{self, BOTTOM, TOP};
use crate::pipeline::Built;
use std::fmt::Write;

/// A DOT string literal.
fn q(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c if c.is_control() => out.push(' '),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn dfa(d: &LtlfDfa, name: &str, formula: &str) -> String {
    let body = crate::ltlf::render::dot(d);
    // Name the graph and say what it recognizes.
    body.replacen("digraph dfa {\n", &format!("digraph {name} {{\n  label={};\n  labelloc=t;\n", q(formula)), 1)
}

fn obs_letter(b: &Built, l: u32) -> String {
    let n = b.mdp.n_obs();
    match l {
        l if l == n => "⋊".into(),
        l if l == n + 1 => "⋉".into(),
        l => b.mdp.obs_names[l as usize].clone(),
    }
}

/// Edges grouped by (source, target), their letters joined.
fn grouped(edges: impl Iterator<Item = (u32, u32, u32)>, name: impl Fn(u32) -> String) -> Vec<(u32, u32, String)> {
    let mut v: Vec<(u32, u32, u32)> = edges.collect();
    v.sort_unstable();
    v.dedup();
    let mut out: Vec<(u32, u32, String)> = Vec::new();
    for (s, t, l) in v {
        match out.last_mut() {
            Some(last) if last.0 == s && last.1 == t => {
                last.2.push_str(", ");
                last.2.push_str(&name(l));
            }
            _ => out.push((s, t, name(l))),
        }
    }
    out
}

fn transducer(b: &Built) -> (usize, String) {
    let h = opacity::product_transducer(&b.mdp, &b.secret);
    let sat = h.satisfied(&b.secret);
    let viol = h.violated(&b.secret);
    let mut s = String::from(
        "digraph product_transducer {\n  label=\"A_H: (MDP state, secret DFA state), edges labelled by the observation output\";\n  labelloc=t;\n  rankdir=LR;\n  node [shape=ellipse];\n",
    );
    for (i, st) in h.states.iter().enumerate() {
        let m = match st.mdp {
            TOP => b.checked.start_name.clone(),
            BOTTOM => "⊥".into(),
            x => b.mdp.state_names[x as usize].clone(),
        };
        let shape = if sat[i] {
            ", shape=doublecircle, xlabel=\"secret holds\""
        } else if viol[i] {
            ", shape=doubleoctagon, xlabel=\"secret fails\""
        } else {
            ""
        };
        let _ = writeln!(s, "  {i} [label={}{shape}];", q(&format!("({m}, q{})", st.secret)));
    }
    let g = &h.graph;
    let edges = (0..g.n_states() as u32).flat_map(|u| g.edges(u).iter().map(move |&(l, t)| (u, t, l)));
    for (u, t, l) in grouped(edges, |l| obs_letter(b, l)) {
        let _ = writeln!(s, "  {u} -> {t} [label={}];", q(&l));
    }
    s.push_str("}\n");
    (h.states.len(), s)
}

fn opaque(b: &Built) -> String {
    let d = &b.opaque.dfa;
    let mut s = String::from(
        "digraph opaque_dfa {\n  label=\"opaque-observation DFA: accepts the opaque observation words\";\n  labelloc=t;\n  rankdir=LR;\n  node [shape=circle];\n  start [shape=point];\n",
    );
    for qd in 0..d.n_states() {
        if d.accepting[qd] {
            let _ = writeln!(s, "  {qd} [shape=doublecircle];");
        }
    }
    let _ = writeln!(s, "  start -> {};", d.initial);
    let edges = (0..d.n_states() as u32).flat_map(|u| (0..d.n_letters).map(move |l| (u, d.next(u, l), l)));
    for (u, t, l) in grouped(edges, |l| obs_letter(b, l)) {
        let _ = writeln!(s, "  {u} -> {t} [label={}];", q(&l));
    }
    s.push_str("}\n");
    s
}

fn product(b: &Built) -> String {
    let e = explicit::build(explicit::View::of_built(b));
    let mut s = String::from(
        "digraph product_mdp {\n  label=\"product MDP: (MDP state, task DFA state, opaque DFA state); stop leads to a sink by outcome\";\n  labelloc=t;\n  rankdir=LR;\n  node [shape=box, style=rounded];\n",
    );
    for v in 0..e.n_states() {
        let extra = match e.outcome[v] {
            Some(o) => format!(
                ", shape=doubleoctagon, style=filled, fillcolor={}",
                if o & OPAQUE != 0 { "lightgrey" } else { "white" }
            ),
            None if v == 0 => ", penwidth=2".into(),
            None => String::new(),
        };
        let _ = writeln!(s, "  {v} [label={}{extra}];", q(&e.name(v)));
    }
    for v in 0..e.n_states() {
        for c in e.choices(v) {
            let a = e.action(c).unwrap_or("");
            for &(t, p) in e.succ(c) {
                let label = if p == 1.0 { a.to_string() } else { format!("{a}: {}", num(p)) };
                let _ = writeln!(s, "  {v} -> {t} [label={}];", q(&label));
            }
        }
    }
    s.push_str("}\n");
    s
}

/// All five graphs, or an error naming each one past `cap` states.
pub fn all(b: &Built, cap: usize) -> Result<Vec<OutFile>, Vec<Diagnostic>> {
    let (h_states, h_dot) = transducer(b);
    let sizes = [
        ("task.dot", "the task DFA", b.task.dfa.n_states()),
        ("secret.dot", "the secret DFA", b.secret.dfa.n_states()),
        ("transducer.dot", "the product transducer A_H", h_states),
        ("opaque.dot", "the opaque-observation DFA", b.opaque.dfa.n_states()),
        ("product.dot", "the product MDP", b.product.n_states()),
    ];
    let errors: Vec<Diagnostic> = sizes
        .iter()
        .filter(|(_, _, n)| *n > cap)
        .map(|(file, what, n)| {
            Diagnostic::error(Code::Export, format!("{what} has {n} states, more than the {cap} a drawing is made for ({file})"))
                .help("raise the cap with `--max-dot-states N`, or draw a smaller variant of the scenario; `--to prism` and `--to storm` export any size")
        })
        .collect();
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(vec![
        OutFile::new("task.dot", dfa(&b.task, "task_dfa", &format!("task DFA: {}", b.checked.task))),
        OutFile::new("secret.dot", dfa(&b.secret, "secret_dfa", &format!("secret DFA: {}", b.checked.secret))),
        OutFile::new("transducer.dot", h_dot),
        OutFile::new("opaque.dot", opaque(b)),
        OutFile::new("product.dot", product(b)),
    ])
}
