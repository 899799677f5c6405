//! Maximal end components of the product MDP (without `stop`): the sets of states in
//! which some policy can stay forever. They are what makes the occupancy LP unbounded:
//! circulating inside an end component earns no reward and costs nothing.
//!
//! Standard refinement: take the SCCs of the graph of the allowed choices, forbid every
//! choice that can leave its SCC, repeat until stable. What remains allowed are the
//! internal choices of the MECs.

use crate::product::{ProductMdp, START, STOP};
use petgraph::graph::{DiGraph, NodeIndex};

pub const NONE: u32 = u32::MAX;

pub struct Mecs {
    /// MEC id of each product state, or [`NONE`].
    pub mec_of: Vec<u32>,
    /// Whether each choice is internal to a MEC (all successors stay inside).
    pub internal: Vec<bool>,
    pub count: u32,
}

pub fn decompose(p: &ProductMdp) -> Mecs {
    let n = p.n_states();
    let mut allowed: Vec<bool> = p.choice_action.iter().map(|&a| a != STOP && a != START).collect();
    let mut scc = vec![0u32; n];
    loop {
        let mut g: DiGraph<(), ()> = DiGraph::with_capacity(n, p.succ_target.len());
        for _ in 0..n {
            g.add_node(());
        }
        for v in 0..n as u32 {
            for c in p.choices(v) {
                if allowed[c] {
                    for e in p.succs(c) {
                        g.add_edge(NodeIndex::new(v as usize), NodeIndex::new(p.succ_target[e] as usize), ());
                    }
                }
            }
        }
        for (i, comp) in petgraph::algo::tarjan_scc(&g).iter().enumerate() {
            for x in comp {
                scc[x.index()] = i as u32;
            }
        }
        let mut changed = false;
        for v in 0..n as u32 {
            for c in p.choices(v) {
                if allowed[c] && p.succs(c).any(|e| scc[p.succ_target[e] as usize] != scc[v as usize]) {
                    allowed[c] = false;
                    changed = true;
                }
            }
        }
        if !changed {
            break;
        }
    }
    // Number the MECs in order of their first state, for determinism.
    let mut mec_of = vec![NONE; n];
    let mut id_of_scc = vec![NONE; n];
    let mut count = 0;
    for v in 0..n as u32 {
        if p.choices(v).any(|c| allowed[c]) {
            let id = &mut id_of_scc[scc[v as usize] as usize];
            if *id == NONE {
                *id = count;
                count += 1;
            }
            mec_of[v as usize] = *id;
        }
    }
    Mecs { mec_of, internal: allowed, count }
}
