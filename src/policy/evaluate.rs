//! Exact evaluation of a policy on the product MDP: the probability of an opaque play
//! (`PH`), of a transparent one (`PT`, computed on its own, not as `1 − PH`) and of the
//! task, by solving the linear system of the Markov chain the policy induces. The chain
//! is split into strongly connected components, solved from the sinks back; each
//! component by a sparse LU factorization ([`super::linsolve`]).

use crate::product::ProductMdp;
use petgraph::graph::{DiGraph, NodeIndex};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// `PH`: the probability of an opaque play.
    pub opacity: f64,
    /// `PT`: the probability of a transparent play. Solved for separately, so
    /// `opacity + transparency` is 1 up to rounding exactly when the policy stops.
    pub transparency: f64,
    pub task_probability: f64,
}

/// The uniform random policy: at each product state, every enabled choice (`stop`
/// included) with the same probability.
pub fn uniform(p: &ProductMdp) -> Vec<Vec<(u32, f64)>> {
    (0..p.n_states() as u32)
        .map(|v| {
            let cs = p.choices(v);
            let k = cs.len() as f64;
            cs.map(|c| (c as u32, 1.0 / k)).collect()
        })
        .collect()
}

/// Evaluates the policy `dist[v] = [(choice, probability)]`. Fails if the policy is
/// undefined at a state it reaches, or does not stop with probability 1.
pub fn evaluate(p: &ProductMdp, dist: &[Vec<(u32, f64)>]) -> Result<Evaluation, String> {
    let n = p.n_states();
    // Reached states and the chain's edges.
    let mut local = vec![u32::MAX; n];
    let mut order = vec![ProductMdp::INITIAL];
    local[0] = 0;
    let mut i = 0;
    while i < order.len() {
        let v = order[i];
        if dist[v as usize].is_empty() {
            return Err(format!("the policy reaches product state {v} but gives no action there"));
        }
        for &(c, pr) in &dist[v as usize] {
            if pr <= 0.0 {
                continue;
            }
            for e in p.succs(c as usize) {
                let t = p.succ_target[e];
                if local[t as usize] == u32::MAX {
                    local[t as usize] = order.len() as u32;
                    order.push(t);
                }
            }
        }
        i += 1;
    }
    let m = order.len();
    // Per reached state: immediate rewards and transitions (to local ids).
    let mut reward = vec![[0.0f64; 3]; m];
    let mut trans: Vec<Vec<(u32, f64)>> = vec![Vec::new(); m];
    let mut g: DiGraph<(), ()> = DiGraph::with_capacity(m, m);
    for _ in 0..m {
        g.add_node(());
    }
    for (li, &v) in order.iter().enumerate() {
        for &(c, pr) in &dist[v as usize] {
            let c = c as usize;
            if p.opaque_reward[c] {
                reward[li][0] += pr;
            }
            if p.task_reward[c] {
                reward[li][1] += pr;
            }
            if p.choice_action[c] == crate::product::STOP && !p.opaque_reward[c] {
                reward[li][2] += pr;
            }
            for e in p.succs(c) {
                let t = local[p.succ_target[e] as usize];
                trans[li].push((t, pr * p.succ_prob[e]));
            }
        }
        trans[li].sort_by_key(|x| x.0);
        trans[li].dedup_by(|a, b| {
            if a.0 == b.0 {
                b.1 += a.1;
                true
            } else {
                false
            }
        });
        for &(t, _) in &trans[li] {
            g.add_edge(NodeIndex::new(li), NodeIndex::new(t as usize), ());
        }
    }
    // Values h(v) = r(v) + Σ P(v, w) h(w), components in reverse topological order.
    let mut h = vec![[0.0f64; 3]; m];
    let mut comp_of = vec![u32::MAX; m];
    for (ci, comp) in petgraph::algo::tarjan_scc(&g).iter().enumerate() {
        let members: Vec<usize> = comp.iter().map(|x| x.index()).collect();
        for &x in &members {
            comp_of[x] = ci as u32;
        }
        // Right-hand sides with the already-solved successors folded in.
        let k = members.len();
        let mut rhs = vec![[0.0f64; 3]; k];
        for (a, &x) in members.iter().enumerate() {
            rhs[a] = reward[x];
            for &(t, pr) in &trans[x] {
                if comp_of[t as usize] != ci as u32 {
                    for j in 0..3 {
                        rhs[a][j] += pr * h[t as usize][j];
                    }
                }
            }
        }
        // A component the chain can never leave (no stop, no edge out) is a play that
        // never ends: such a policy is not judged on plays (semantics.md §1).
        let leaks = members.iter().any(|&x| {
            let inside: f64 = trans[x].iter().filter(|t| comp_of[t.0 as usize] == ci as u32).map(|t| t.1).sum();
            inside < 1.0 - 1e-12
        });
        if !leaks {
            return Err(
                "the policy does not stop with probability 1 (a closed cycle never takes the stop action)".into()
            );
        }
        // (I − Q) h = rhs inside the component, by sparse LU (three right-hand sides).
        let local: std::collections::HashMap<usize, usize> = members.iter().enumerate().map(|(a, &x)| (x, a)).collect();
        let q: Vec<Vec<(usize, f64)>> = members
            .iter()
            .map(|&x| trans[x].iter().filter_map(|&(t, pr)| local.get(&(t as usize)).map(|&b| (b, pr))).collect())
            .collect();
        let mut cols: Vec<Vec<f64>> = (0..3).map(|j| rhs.iter().map(|r| r[j]).collect()).collect();
        super::linsolve::solve(&q, false, &mut cols)?;
        let sol: Vec<[f64; 3]> = (0..k).map(|a| [cols[0][a], cols[1][a], cols[2][a]]).collect();
        for (a, &x) in members.iter().enumerate() {
            h[x] = sol[a];
        }
    }
    Ok(Evaluation { opacity: h[0][0], transparency: h[0][2], task_probability: h[0][1] })
}
