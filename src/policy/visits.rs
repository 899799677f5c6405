//! Expected visits of each product state under a policy: the occupancy
//! `x(w) = [w = v0] + Σ_v x(v) Σ_a π(a | v) P(w | v, a)`, solved forward over the
//! strongly connected components of the induced chain in topological order, with a
//! sparse LU solve inside each component.

use crate::product::ProductMdp;
use petgraph::graph::{DiGraph, NodeIndex};

/// Visits of every product state (0 where the policy never goes).
pub fn visits(p: &ProductMdp, dist: &[Vec<(u32, f64)>]) -> Result<Vec<f64>, String> {
    let n = p.n_states();
    // Incoming transitions of the chain, per state.
    let mut incoming: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    let mut g: DiGraph<(), ()> = DiGraph::with_capacity(n, n);
    for _ in 0..n {
        g.add_node(());
    }
    for v in 0..n {
        for &(c, pr) in &dist[v] {
            for e in p.succs(c as usize) {
                let t = p.succ_target[e] as usize;
                incoming[t].push((v as u32, pr * p.succ_prob[e]));
                g.add_edge(NodeIndex::new(v), NodeIndex::new(t), ());
            }
        }
    }
    let mut x = vec![0.0f64; n];
    let sccs = petgraph::algo::tarjan_scc(&g);
    let mut comp_of = vec![0u32; n];
    for (ci, comp) in sccs.iter().enumerate() {
        for s in comp {
            comp_of[s.index()] = ci as u32;
        }
    }
    // tarjan_scc lists components sinks first: walk them sources first.
    for (ci, comp) in sccs.iter().enumerate().rev() {
        let members: Vec<usize> = comp.iter().map(|s| s.index()).collect();
        let base: Vec<f64> = members
            .iter()
            .map(|&w| {
                let outside: f64 = incoming[w]
                    .iter()
                    .filter(|(v, _)| comp_of[*v as usize] != ci as u32)
                    .map(|&(v, pr)| x[v as usize] * pr)
                    .sum();
                outside + if w == ProductMdp::INITIAL as usize { 1.0 } else { 0.0 }
            })
            .collect();
        let single = members.len() == 1 && !incoming[members[0]].iter().any(|(v, _)| *v as usize == members[0]);
        if single {
            x[members[0]] = base[0];
            continue;
        }
        // Inside the component: (I − Q)ᵀ x = base, by sparse LU.
        let local: std::collections::HashMap<usize, usize> = members.iter().enumerate().map(|(a, &w)| (w, a)).collect();
        let mut q: Vec<Vec<(usize, f64)>> = vec![Vec::new(); members.len()];
        for (b, &w) in members.iter().enumerate() {
            for &(v, pr) in &incoming[w] {
                if let Some(&a) = local.get(&(v as usize)) {
                    q[a].push((b, pr));
                }
            }
        }
        let mut rhs = vec![base];
        super::linsolve::solve(&q, true, &mut rhs)?;
        for (a, &w) in members.iter().enumerate() {
            x[w] = rhs[0][a];
        }
    }
    Ok(x)
}
