//! Probabilistic bisimulation of the product MDP: states that offer the same actions,
//! with the same stop rewards and the same probability of moving into each class, are
//! merged. Every policy of the quotient lifts to the product with the same distribution
//! of (task, opacity) outcomes and back, so the occupancy LP of the quotient has the
//! same optimum and its policy, applied to each member state, is optimal for the
//! product. The LP's cost grows much faster than linearly in the number of states, and
//! the opaque DFA distinguishes observer beliefs that, given where the robot is, often
//! no longer matter: the quotient is typically several times smaller.
//!
//! Partition refinement: a state's signature is its class and, per choice, the action,
//! the rewards and the sorted (class, probability) pairs of its successors; a class is
//! split by signature, and only the predecessors of states that changed class are
//! looked at again (the largest part of a split keeps its class), until nothing
//! changes. Probabilities are compared
//! after rounding to 2^-40, far below the 1e-6 at which results are checked.

use super::ProductMdp;
use crate::hash::FxMap;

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
    // Predecessors of each state (any choice), to know whose signature a split changes.
    let mut preds: Vec<Vec<u32>> = vec![Vec::new(); n];
    for v in 0..n as u32 {
        for c in p.choices(v) {
            for e in p.succs(c) {
                let t = p.succ_target[e] as usize;
                if preds[t].last() != Some(&v) {
                    preds[t].push(v);
                }
            }
        }
    }
    let mut class = vec![0u32; n];
    let mut members: Vec<Vec<u32>> = vec![(0..n as u32).collect()];
    let (mut key, mut acc) = (Vec::new(), Vec::new());
    let mut groups: FxMap<Vec<i64>, usize> = FxMap::default();
    let mut parts: Vec<Vec<u32>> = Vec::new();
    // Only classes with a member whose successors changed class can split, and only
    // such members ("dirty") can differ from the rest: the others kept their signature,
    // which they shared when their class was last split. So a split costs its dirty
    // members, and the largest part keeps the class, the smaller ones move: each state
    // moves O(log n) times, not once per round.
    let mut dirty = vec![true; n];
    let mut touched: Vec<u32> = vec![0];
    let mut is_touched = vec![false; 1];
    while !touched.is_empty() {
        let mut changed: Vec<u32> = Vec::new();
        for &b in &touched {
            groups.clear();
            parts.clear();
            // The clean members form one part, under the signature of the first of them.
            let mem = std::mem::take(&mut members[b as usize]);
            if let Some(&v) = mem.iter().find(|&&v| !dirty[v as usize]) {
                signature(p, &class, v, &mut key, &mut acc);
                groups.insert(key.clone(), 0);
                parts.push(mem.iter().copied().filter(|&v| !dirty[v as usize]).collect());
            }
            for &v in &mem {
                if !std::mem::replace(&mut dirty[v as usize], false) {
                    continue;
                }
                signature(p, &class, v, &mut key, &mut acc);
                let g = match groups.get(&key) {
                    Some(&g) => g,
                    None => {
                        groups.insert(key.clone(), parts.len());
                        parts.push(Vec::new());
                        parts.len() - 1
                    }
                };
                parts[g].push(v);
            }
            if parts.len() == 1 {
                members[b as usize] = parts.pop().unwrap_or_default();
                continue;
            }
            // The largest part (the first of them) keeps the class; the others are new.
            let keep = (0..parts.len()).fold(0, |k, g| if parts[g].len() > parts[k].len() { g } else { k });
            members[b as usize] = std::mem::take(&mut parts[keep]);
            for part in parts.drain(..).filter(|p| !p.is_empty()) {
                let id = members.len() as u32;
                for &v in &part {
                    class[v as usize] = id;
                }
                changed.extend_from_slice(&part);
                members.push(part);
            }
        }
        is_touched.resize(members.len(), false);
        touched.clear();
        for &w in &changed {
            for &v in &preds[w as usize] {
                dirty[v as usize] = true;
                let b = class[v as usize];
                if !is_touched[b as usize] {
                    is_touched[b as usize] = true;
                    touched.push(b);
                }
            }
        }
        touched.sort_unstable();
        for &b in &touched {
            is_touched[b as usize] = false;
        }
    }
    // Number the classes in order of their first member (the initial state's is 0).
    let mut renumber = vec![u32::MAX; members.len()];
    let mut count = 0usize;
    for c in class.iter_mut() {
        if renumber[*c as usize] == u32::MAX {
            renumber[*c as usize] = count as u32;
            count += 1;
        }
        *c = renumber[*c as usize];
    }
    // Build the quotient from each class's first member.
    let mut rep = vec![u32::MAX; count];
    for v in 0..n {
        if rep[class[v] as usize] == u32::MAX {
            rep[class[v] as usize] = v as u32;
        }
    }
    let mut q = ProductMdp::with_states(rep.iter().map(|&r| p.states[r as usize]).collect());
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
