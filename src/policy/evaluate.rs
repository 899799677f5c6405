//! Exact evaluation of a policy on the product MDP: the probability of an opaque play
//! (`PH`) and of the task, by solving the linear system of the Markov chain the policy
//! induces. The chain is split into strongly connected components, solved from the
//! sinks back; each component is solved by dense Gaussian elimination with partial
//! pivoting (or Gauss–Seidel sweeps when it is large).

use crate::product::ProductMdp;
use petgraph::graph::{DiGraph, NodeIndex};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    pub opacity: f64,
    pub task_probability: f64,
}

/// Components up to this size are solved directly.
const DENSE_LIMIT: usize = 400;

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
    let mut reward = vec![[0.0f64; 2]; m];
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
    let mut h = vec![[0.0f64; 2]; m];
    let mut comp_of = vec![u32::MAX; m];
    for (ci, comp) in petgraph::algo::tarjan_scc(&g).iter().enumerate() {
        let members: Vec<usize> = comp.iter().map(|x| x.index()).collect();
        for &x in &members {
            comp_of[x] = ci as u32;
        }
        // Right-hand sides with the already-solved successors folded in.
        let pos = |x: usize| members.iter().position(|&y| y == x);
        let k = members.len();
        let mut rhs = vec![[0.0f64; 2]; k];
        for (a, &x) in members.iter().enumerate() {
            rhs[a] = reward[x];
            for &(t, pr) in &trans[x] {
                if comp_of[t as usize] != ci as u32 {
                    rhs[a][0] += pr * h[t as usize][0];
                    rhs[a][1] += pr * h[t as usize][1];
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
        let sol = if k <= DENSE_LIMIT {
            let mut mat = vec![0.0f64; k * k];
            for (a, &x) in members.iter().enumerate() {
                mat[a * k + a] += 1.0;
                for &(t, pr) in &trans[x] {
                    if comp_of[t as usize] == ci as u32 {
                        let b = pos(t as usize).expect("member");
                        mat[a * k + b] -= pr;
                    }
                }
            }
            dense_solve(&mut mat, &mut rhs, k)
                .ok_or("the policy does not stop with probability 1 (a closed cycle never takes the stop action)")?
        } else {
            gauss_seidel(&members, &trans, &comp_of, ci as u32, &rhs)?
        };
        for (a, &x) in members.iter().enumerate() {
            h[x] = sol[a];
        }
    }
    Ok(Evaluation { opacity: h[0][0], task_probability: h[0][1] })
}

/// Solves `mat · x = rhs` (two right-hand sides) in place; `None` if singular.
fn dense_solve(mat: &mut [f64], rhs: &mut [[f64; 2]], k: usize) -> Option<Vec<[f64; 2]>> {
    for col in 0..k {
        let piv = (col..k).max_by(|&a, &b| mat[a * k + col].abs().total_cmp(&mat[b * k + col].abs()))?;
        if mat[piv * k + col].abs() < 1e-12 {
            return None;
        }
        if piv != col {
            for j in 0..k {
                mat.swap(piv * k + j, col * k + j);
            }
            rhs.swap(piv, col);
        }
        let d = mat[col * k + col];
        for r in col + 1..k {
            let f = mat[r * k + col] / d;
            if f != 0.0 {
                for j in col..k {
                    mat[r * k + j] -= f * mat[col * k + j];
                }
                rhs[r][0] -= f * rhs[col][0];
                rhs[r][1] -= f * rhs[col][1];
            }
        }
    }
    let mut x = vec![[0.0f64; 2]; k];
    for r in (0..k).rev() {
        let mut s = rhs[r];
        for j in r + 1..k {
            s[0] -= mat[r * k + j] * x[j][0];
            s[1] -= mat[r * k + j] * x[j][1];
        }
        x[r] = [s[0] / mat[r * k + r], s[1] / mat[r * k + r]];
    }
    Some(x)
}

fn gauss_seidel(
    members: &[usize],
    trans: &[Vec<(u32, f64)>],
    comp_of: &[u32],
    ci: u32,
    rhs: &[[f64; 2]],
) -> Result<Vec<[f64; 2]>, String> {
    let mut local = std::collections::HashMap::new();
    for (a, &x) in members.iter().enumerate() {
        local.insert(x as u32, a);
    }
    let inner: Vec<Vec<(usize, f64)>> = members
        .iter()
        .map(|&x| trans[x].iter().filter(|t| comp_of[t.0 as usize] == ci).map(|&(t, pr)| (local[&t], pr)).collect())
        .collect();
    let mut x = vec![[0.0f64; 2]; members.len()];
    for _ in 0..1_000_000 {
        let mut delta = 0.0f64;
        for a in 0..members.len() {
            let (mut s, mut diag) = (rhs[a], 0.0);
            for &(b, pr) in &inner[a] {
                if b == a {
                    diag += pr;
                } else {
                    s[0] += pr * x[b][0];
                    s[1] += pr * x[b][1];
                }
            }
            if diag >= 1.0 - 1e-15 {
                return Err("the policy does not stop with probability 1".into());
            }
            let new = [s[0] / (1.0 - diag), s[1] / (1.0 - diag)];
            delta = delta.max((new[0] - x[a][0]).abs()).max((new[1] - x[a][1]).abs());
            x[a] = new;
        }
        if delta < 1e-14 {
            return Ok(x);
        }
    }
    Err("the evaluation of the policy did not converge".into())
}
