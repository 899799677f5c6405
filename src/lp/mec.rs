//! Maximal end components of the product MDP (without `stop`): the sets of states in
//! which some policy can stay forever. They are what makes the occupancy LP unbounded:
//! circulating inside an end component earns no reward and costs nothing.
//!
//! Standard refinement: take the SCCs of the graph of the allowed choices, forbid every
//! choice that can leave its SCC, repeat until stable. What remains allowed are the
//! internal choices of the MECs.

use crate::product::{ProductMdp, START, STOP};
use crate::sparse::chain::{Chain, components};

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
        // The graph of the allowed moves, as a chain (the weights do not matter), for the
        // project's one iterative Tarjan: a recursive one overflows the stack on big grids.
        let mut g = Chain::new();
        for v in 0..n as u32 {
            g.push_row(p.choices(v).filter(|&c| allowed[c]).flat_map(|c| p.succs(c)).map(|e| (p.succ_target[e], 1.0)));
        }
        scc.copy_from_slice(&components(&g).comp_of);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::product::ProductState;

    /// A ring of `n` states, each with a move to the next and a stop, and one state in
    /// front of it that can only move in: the ring is one MEC, the state in front is
    /// none. 200,000 deep, which overflowed petgraph's recursive Tarjan.
    #[test]
    fn a_long_ring_is_one_end_component() {
        let n = 200_000u32;
        let states = (0..=n).map(|i| ProductState { mdp: i, task: 0, opaque: 0 }).collect();
        let mut p = ProductMdp::with_states(states);
        let choice = |p: &mut ProductMdp, action: u32, to: Option<u32>| {
            if let Some(t) = to {
                p.succ_target.push(t);
                p.succ_prob.push(1.0);
            }
            p.succ_start.push(p.succ_target.len() as u32);
            p.choice_action.push(action);
            p.task_reward.push(false);
            p.opaque_reward.push(false);
        };
        for v in 0..n {
            choice(&mut p, 0, Some((v + 1) % n));
            choice(&mut p, STOP, None);
            p.choice_start.push(p.choice_action.len() as u32);
        }
        choice(&mut p, 0, Some(0));
        choice(&mut p, STOP, None);
        p.choice_start.push(p.choice_action.len() as u32);
        let m = decompose(&p);
        assert_eq!(m.count, 1);
        assert!(m.mec_of[..n as usize].iter().all(|&x| x == 0));
        assert_eq!(m.mec_of[n as usize], NONE);
        let internal: Vec<usize> = (0..p.n_choices()).filter(|&c| m.internal[c]).collect();
        assert_eq!(internal, (0..n as usize).map(|v| 2 * v).collect::<Vec<_>>(), "the ring's moves, nothing else");
    }
}
