//! Probabilistic bisimulation of the product MDP: states that offer the same actions,
//! with the same stop rewards and the same probability of moving into each class, are
//! merged. Every policy of the quotient lifts to the product with the same distribution
//! of (task, opacity) outcomes and back, so the occupancy LP of the quotient has the
//! same optimum and its policy, applied to each member state, is optimal for the
//! product. The LP's cost grows much faster than linearly in the number of states, and
//! the opaque DFA distinguishes observer beliefs that, given where the robot is, often
//! no longer matter: the quotient is typically several times smaller.
//!
//! Partition refinement in rounds: a state's signature is its class and, per choice,
//! the action, the rewards and the sorted (class, probability) pairs of its successors;
//! states are split by signature until no class splits. Probabilities are compared
//! after rounding to 2^-40, far below the 1e-6 at which results are checked.

use super::ProductMdp;
use std::collections::HashMap;

/// The quotient and the class of each product state. Class 0 holds the initial state.
pub struct Quotient {
    pub mdp: ProductMdp,
    pub class_of: Vec<u32>,
}

fn signature(p: &ProductMdp, class: &[u32], v: u32, key: &mut Vec<i64>, acc: &mut Vec<(u32, f64)>) {
    key.clear();
    key.push(class[v as usize] as i64);
    for c in p.choices(v) {
        key.push(-1 - p.choice_action[c] as i64);
        key.push(p.task_reward[c] as i64 * 2 + p.opaque_reward[c] as i64);
        acc.clear();
        acc.extend(p.succs(c).map(|e| (class[p.succ_target[e] as usize], p.succ_prob[e])));
        crate::sparse::sum_duplicates(acc);
        for &(b, s) in acc.iter() {
            key.push(b as i64);
            key.push((s * (1u64 << 40) as f64).round() as i64);
        }
    }
}

pub fn quotient(p: &ProductMdp) -> Quotient {
    let n = p.n_states();
    let mut class = vec![0u32; n];
    let mut count = 1usize;
    let (mut key, mut acc) = (Vec::new(), Vec::new());
    let mut index: HashMap<Vec<i64>, u32> = HashMap::new();
    loop {
        index.clear();
        let mut next = vec![0u32; n];
        for v in 0..n as u32 {
            signature(p, &class, v, &mut key, &mut acc);
            let fresh = index.len() as u32;
            next[v as usize] = match index.get(&key) {
                Some(&b) => b,
                None => {
                    index.insert(key.clone(), fresh);
                    fresh
                }
            };
        }
        class = next;
        if index.len() == count {
            break;
        }
        count = index.len();
    }
    // Build the quotient from each class's first member.
    let mut rep = vec![u32::MAX; count];
    for v in 0..n {
        if rep[class[v] as usize] == u32::MAX {
            rep[class[v] as usize] = v as u32;
        }
    }
    let mut q = ProductMdp {
        states: rep.iter().map(|&r| p.states[r as usize]).collect(),
        choice_start: vec![0],
        choice_action: Vec::new(),
        succ_start: vec![0],
        succ_target: Vec::new(),
        succ_prob: Vec::new(),
        task_reward: Vec::new(),
        opaque_reward: Vec::new(),
    };
    for &r in &rep {
        for c in p.choices(r) {
            acc.clear();
            acc.extend(p.succs(c).map(|e| (class[p.succ_target[e] as usize], p.succ_prob[e])));
            crate::sparse::sum_duplicates(&mut acc);
            for &(b, s) in &acc {
                q.succ_target.push(b);
                q.succ_prob.push(s);
            }
            q.succ_start.push(q.succ_target.len() as u32);
            q.choice_action.push(p.choice_action[c]);
            q.task_reward.push(p.task_reward[c]);
            q.opaque_reward.push(p.opaque_reward[c]);
        }
        q.choice_start.push(q.choice_action.len() as u32);
    }
    Quotient { mdp: q, class_of: class }
}
