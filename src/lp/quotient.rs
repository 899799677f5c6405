//! The MEC quotient of a product MDP as an explicit MDP every policy of which stops
//! surely (a "transient" MDP): each maximal end component becomes one node whose choices
//! are its exits, every other state is a node of its own.

use super::mec::{self, Mecs};
use crate::product::ProductMdp;
use std::ops::Range;

/// Nodes `0..n`, the choices of node `u` at `choice_start[u]..choice_start[u+1]`, the
/// successors of choice `c` at `succ_start[c]..succ_start[c+1]`; the mass a choice's
/// successors miss is the stop. Rewards per choice: `[opacity, task]`.
#[derive(Clone, Debug, Default)]
pub struct Transient {
    pub choice_start: Vec<u32>,
    pub succ_start: Vec<u32>,
    pub succ_node: Vec<u32>,
    pub succ_prob: Vec<f64>,
    pub reward: Vec<[f64; 2]>,
    pub initial: u32,
}

impl Transient {
    pub fn n_nodes(&self) -> usize {
        self.choice_start.len() - 1
    }
    pub fn n_choices(&self) -> usize {
        self.succ_start.len() - 1
    }
    pub fn choices(&self, u: usize) -> Range<usize> {
        self.choice_start[u] as usize..self.choice_start[u + 1] as usize
    }
    pub fn succs(&self, c: usize) -> Range<usize> {
        self.succ_start[c] as usize..self.succ_start[c + 1] as usize
    }
    /// Appends a choice to the node being built (close the node with [`Self::end_node`]).
    pub fn push_choice(&mut self, succs: &[(u32, f64)], reward: [f64; 2]) {
        for &(t, p) in succs.iter().filter(|e| e.1 != 0.0) {
            self.succ_node.push(t);
            self.succ_prob.push(p);
        }
        self.succ_start.push(self.succ_node.len() as u32);
        self.reward.push(reward);
    }
    pub fn end_node(&mut self) {
        self.choice_start.push(self.n_choices() as u32);
    }
    /// Empty again, keeping the buffers (and `initial`).
    pub fn clear(&mut self) {
        for v in [&mut self.choice_start, &mut self.succ_start] {
            v.clear();
            v.push(0);
        }
        self.succ_node.clear();
        self.succ_prob.clear();
        self.reward.clear();
    }
    pub fn empty(initial: u32) -> Self {
        Transient { choice_start: vec![0], succ_start: vec![0], initial, ..Default::default() }
    }
}

/// The MEC quotient of `p`, and for each of its choices the product choice it stands for.
pub struct MecQuotient {
    pub mecs: Mecs,
    pub node_of: Vec<u32>,
    pub mdp: Transient,
    pub choice: Vec<u32>,
}

pub fn build(p: &ProductMdp) -> MecQuotient {
    let mecs = mec::decompose(p);
    // Nodes in order of their first product state, so `v0` is node 0.
    let mut node_of = vec![0u32; p.n_states()];
    let mut mec_node = vec![u32::MAX; mecs.count as usize];
    let mut nodes = 0u32;
    for (v, node_of_v) in node_of.iter_mut().enumerate() {
        let m = mecs.mec_of[v];
        *node_of_v = if m == mec::NONE {
            nodes += 1;
            nodes - 1
        } else {
            if mec_node[m as usize] == u32::MAX {
                mec_node[m as usize] = nodes;
                nodes += 1;
            }
            mec_node[m as usize]
        };
    }
    // Each node's states in increasing order: `members[first[u]..first[u + 1]]`.
    let (first, members) = crate::sparse::group(nodes as usize, &node_of);
    let mut mdp = Transient::empty(node_of[ProductMdp::INITIAL as usize]);
    let mut choice = Vec::new();
    let mut col: Vec<(u32, f64)> = Vec::new();
    for u in 0..nodes as usize {
        for &v in &members[first[u] as usize..first[u + 1] as usize] {
            for c in p.choices(v).filter(|&c| !mecs.internal[c]) {
                col.clear();
                col.extend(p.succs(c).map(|e| (node_of[p.succ_target[e] as usize], p.succ_prob.get(e))));
                crate::sparse::sum_duplicates(&mut col);
                mdp.push_choice(&col, [p.opaque_reward[c] as u8 as f64, p.task_reward[c] as u8 as f64]);
                choice.push(c as u32);
            }
        }
        mdp.end_node();
    }
    MecQuotient { mecs, node_of, mdp, choice }
}
