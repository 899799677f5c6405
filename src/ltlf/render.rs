//! Printing an [`LtlfDfa`]: plain text, JSON (the `opq ltlf` contract) and Graphviz dot
//! with guards written as small Boolean formulas instead of letter numbers.

use super::LtlfDfa;
use serde::Serialize;
use std::fmt::Write;

#[derive(Serialize)]
struct Json<'a> {
    aps: &'a [String],
    states: usize,
    initial: u32,
    accepting: Vec<u32>,
    delta: Vec<&'a [u32]>,
}

pub fn json(d: &LtlfDfa) -> String {
    let k = d.dfa.n_letters as usize;
    let j = Json {
        aps: &d.aps,
        states: d.dfa.n_states(),
        initial: d.dfa.initial,
        accepting: accepting(d),
        delta: d.dfa.delta.chunks(k).collect(),
    };
    serde_json::to_string(&j).expect("serializing plain data cannot fail")
}

fn accepting(d: &LtlfDfa) -> Vec<u32> {
    (0..d.dfa.n_states() as u32).filter(|&q| d.dfa.accepting[q as usize]).collect()
}

/// Edges grouped by (source, target) with a readable guard each.
fn guarded_edges(d: &LtlfDfa) -> Vec<(u32, u32, String)> {
    let k = d.dfa.n_letters;
    let mut out = Vec::new();
    for q in 0..d.dfa.n_states() as u32 {
        let mut targets: Vec<u32> = (0..k).map(|a| d.dfa.next(q, a)).collect();
        targets.sort_unstable();
        targets.dedup();
        for t in targets {
            let letters: Vec<u32> = (0..k).filter(|&a| d.dfa.next(q, a) == t).collect();
            out.push((q, t, guard(&letters, d.aps.len(), &d.aps)));
        }
    }
    out
}

pub fn text(d: &LtlfDfa) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "aps: {}", if d.aps.is_empty() { "(none)".into() } else { d.aps.join(" ") });
    let _ = writeln!(s, "states: {}  initial: {}  accepting: {:?}", d.dfa.n_states(), d.dfa.initial, accepting(d));
    for (q, t, g) in guarded_edges(d) {
        let _ = writeln!(s, "  {q} -> {t}  [{g}]");
    }
    s
}

pub fn dot(d: &LtlfDfa) -> String {
    let mut s = String::from("digraph dfa {\n  rankdir=LR;\n  node [shape=circle];\n  start [shape=point];\n");
    for q in 0..d.dfa.n_states() {
        if d.dfa.accepting[q] {
            let _ = writeln!(s, "  {q} [shape=doublecircle];");
        }
    }
    let _ = writeln!(s, "  start -> {};", d.dfa.initial);
    for (q, t, g) in guarded_edges(d) {
        let _ = writeln!(s, "  {q} -> {t} [label=\"{}\"];", g.replace('"', "\\\""));
    }
    s.push_str("}\n");
    s
}

/// A sum of products covering exactly `letters` over `n` variables: prime implicants by
/// Quine–McCluskey, then a greedy cover. Cubes are (value, care-mask) pairs.
pub fn guard(letters: &[u32], n: usize, names: &[String]) -> String {
    let full = 1u32 << n;
    if letters.len() as u32 == full {
        return "true".into();
    }
    if letters.is_empty() {
        return "false".into();
    }
    let mask_all = full - 1;
    let mut cubes: Vec<(u32, u32)> = letters.iter().map(|&l| (l, mask_all)).collect();
    let mut primes: Vec<(u32, u32)> = Vec::new();
    while !cubes.is_empty() {
        let mut used = vec![false; cubes.len()];
        let mut next: Vec<(u32, u32)> = Vec::new();
        for i in 0..cubes.len() {
            for j in i + 1..cubes.len() {
                let ((v1, m1), (v2, m2)) = (cubes[i], cubes[j]);
                if m1 == m2 && (v1 ^ v2).count_ones() == 1 {
                    let m = m1 & !(v1 ^ v2);
                    next.push((v1 & m, m));
                    used[i] = true;
                    used[j] = true;
                }
            }
        }
        for (i, c) in cubes.iter().enumerate() {
            if !used[i] {
                primes.push(*c);
            }
        }
        next.sort_unstable();
        next.dedup();
        cubes = next;
    }
    primes.sort_unstable();
    primes.dedup();
    let covers = |(v, m): (u32, u32), l: u32| l & m == v;
    let mut left: Vec<u32> = letters.to_vec();
    let mut chosen: Vec<(u32, u32)> = Vec::new();
    while !left.is_empty() {
        let best = *primes
            .iter()
            .max_by_key(|&&p| (left.iter().filter(|&&l| covers(p, l)).count(), std::cmp::Reverse(p.1.count_ones())))
            .expect("primes cover every letter");
        chosen.push(best);
        left.retain(|&l| !covers(best, l));
    }
    let term = |(v, m): (u32, u32)| -> String {
        let lits: Vec<String> = (0..n)
            .filter(|j| m >> j & 1 == 1)
            .map(|j| if v >> j & 1 == 1 { names[j].clone() } else { format!("!{}", names[j]) })
            .collect();
        if lits.is_empty() { "true".into() } else { lits.join(" & ") }
    };
    chosen.sort_by_key(|&(v, m)| (m.trailing_zeros(), std::cmp::Reverse(m.count_ones()), v));
    let terms: Vec<String> = chosen.into_iter().map(term).collect();
    if terms.len() == 1 {
        terms[0].clone()
    } else {
        terms.iter().map(|t| if t.contains('&') { format!("({t})") } else { t.clone() }).collect::<Vec<_>>().join(" | ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn guards_are_small_formulas() {
        let names: Vec<String> = ["a", "b"].iter().map(|s| s.to_string()).collect();
        assert_eq!(guard(&[1, 3], 2, &names), "a");
        assert_eq!(guard(&[0, 2], 2, &names), "!a");
        assert_eq!(guard(&[0, 1, 2, 3], 2, &names), "true");
        assert_eq!(guard(&[3], 2, &names), "a & b");
        assert_eq!(guard(&[1, 2, 3], 2, &names), "a | b");
    }
}
