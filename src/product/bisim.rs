//! Probabilistic bisimulation of the product MDP: states that offer the same actions,
//! with the same stop rewards and the same probability of moving into each class, are
//! merged. Every policy of the quotient lifts to the product with the same distribution
//! of (task, opacity) outcomes and back, so the occupancy LP of the quotient has the
//! same optimum and its policy, applied to each member state, is optimal for the
//! product. The LP's cost grows much faster than linearly in the number of states, and
//! the opaque DFA distinguishes observer beliefs that, given where the robot is, often
//! no longer matter: the quotient is typically several times smaller.
//!
//! Partition refinement by signatures, driven by splitters: a state's signature is,
//! per choice, the action, the rewards and the sorted (class, probability) pairs of its
//! successors. The classes live in one array of states (each class a range of it, as in
//! Valmari's refinable partition); a state whose successor changes class is marked
//! (moved to the end of its class's range) and its class queued. Only a class's marked
//! states are signed again: its unmarked ones kept the signature they all shared when
//! they last were. The largest part of a split keeps the class and the others move, so a
//! state moves at most log2(n) times and its predecessors are signed again only then.
//! Signatures are written into one flat buffer and grouped by a 64-bit hash, collisions
//! resolved by comparing them, so nothing is allocated per state. Probabilities are
//! compared after rounding to 2^-40, far below the 1e-6 at which results are checked.
//!
//! The result is the coarsest such partition, whatever the order of the splits, so it is
//! deterministic; [`quotient_by_rounds`] computes it the plain way (split every class by
//! signature until nothing changes), for cross-checking.

use super::ProductMdp;
use crate::hash::{FxHasher, FxMap};
use std::hash::Hasher;

/// The quotient and the class of each product state. Class 0 holds the initial state.
pub struct Quotient {
    pub mdp: ProductMdp,
    pub class_of: Vec<u32>,
}

/// Appends `v`'s signature (without its own class) to `key`.
fn signature(p: &ProductMdp, class: &[u32], v: u32, key: &mut Vec<i64>, acc: &mut Vec<(u32, f64)>) {
    for c in p.choices(v) {
        key.push(-1 - p.choice_action[c] as i64);
        key.push(p.task_reward[c] as i64 * 2 + p.opaque_reward[c] as i64);
        acc.clear();
        acc.extend(p.succs(c).map(|e| (class[p.succ_target[e] as usize], p.succ_prob[e])));
        // A choice has a handful of successors: insertion sort beats a general sort.
        if acc.len() <= 16 {
            for i in 1..acc.len() {
                let x = acc[i];
                let mut j = i;
                while j > 0 && acc[j - 1].0 > x.0 {
                    acc[j] = acc[j - 1];
                    j -= 1;
                }
                acc[j] = x;
            }
        } else {
            acc.sort_unstable_by_key(|e| e.0);
        }
        let mut i = 0;
        while i < acc.len() {
            let (b, mut s) = acc[i];
            i += 1;
            while i < acc.len() && acc[i].0 == b {
                s += acc[i].1;
                i += 1;
            }
            key.push(b as i64);
            key.push((s * (1u64 << 40) as f64).round() as i64);
        }
    }
}

fn hash(key: &[i64]) -> u64 {
    let mut h = FxHasher::default();
    h.write_usize(key.len());
    key.iter().for_each(|&x| h.write_i64(x));
    h.finish()
}

/// Predecessors in CSR form (each predecessor once per state): `pred[start[v]..start[v+1]]`.
fn predecessors(p: &ProductMdp) -> (Vec<u32>, Vec<u32>) {
    let n = p.n_states();
    let mut start = vec![0u32; n + 1];
    let each = |f: &mut dyn FnMut(u32, usize)| {
        for v in 0..n as u32 {
            let mut last = u32::MAX;
            for c in p.choices(v) {
                for e in p.succs(c) {
                    let t = p.succ_target[e];
                    // Successors of one state often repeat; a repeat only costs a re-sign.
                    if t != last {
                        f(v, t as usize);
                        last = t;
                    }
                }
            }
        }
    };
    each(&mut |_, t| start[t + 1] += 1);
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut pred = vec![0u32; start[n] as usize];
    each(&mut |v, t| {
        pred[fill[t] as usize] = v;
        fill[t] += 1;
    });
    (start, pred)
}

/// The refinable partition: `elems[first[b]..end[b]]` are class `b`'s states, of which
/// the last `marked[b]` are marked (to be signed again).
struct Partition {
    elems: Vec<u32>,
    pos: Vec<u32>,
    class: Vec<u32>,
    first: Vec<u32>,
    end: Vec<u32>,
    marked: Vec<u32>,
    queued: Vec<bool>,
    queue: std::collections::VecDeque<u32>,
}

impl Partition {
    fn mark(&mut self, v: u32) {
        let b = self.class[v as usize] as usize;
        let i = self.pos[v as usize];
        if i < self.end[b] - self.marked[b] {
            // Unmarked: swap it into the marked tail.
            let hole = self.end[b] - 1 - self.marked[b];
            let w = self.elems[hole as usize];
            self.elems.swap(i as usize, hole as usize);
            self.pos[w as usize] = i;
            self.pos[v as usize] = hole;
            self.marked[b] += 1;
            if !self.queued[b] {
                self.queued[b] = true;
                self.queue.push_back(b as u32);
            }
        }
    }
}

pub fn quotient(p: &ProductMdp) -> Quotient {
    let n = p.n_states();
    let (pred_start, pred) = predecessors(p);
    let mut part = Partition {
        elems: (0..n as u32).collect(),
        pos: (0..n as u32).collect(),
        class: vec![0; n],
        first: vec![0],
        end: vec![n as u32],
        marked: vec![n as u32],
        queued: vec![true],
        queue: [0].into(),
    };
    // Scratch: the signatures of one class's marked states, flat, and their groups.
    let (mut keys, mut key_start, mut acc): (Vec<i64>, Vec<usize>, Vec<(u32, f64)>) = Default::default();
    let mut by_hash: FxMap<u64, u32> = FxMap::default();
    let (mut group_of, mut group_rep, mut group_next, mut group_size): (Vec<u32>, Vec<u32>, Vec<u32>, Vec<u32>) =
        Default::default();
    let mut signed: Vec<u32> = Vec::new();
    let mut moved: Vec<u32> = Vec::new();
    while let Some(b) = part.queue.pop_front() {
        let b = b as usize;
        part.queued[b] = false;
        let (lo, hi, m) = (part.first[b] as usize, part.end[b] as usize, part.marked[b] as usize);
        part.marked[b] = 0;
        let clean = hi - lo - m;
        // Sign the marked states (and one unmarked one, standing for all of them: group 0).
        keys.clear();
        key_start.clear();
        // Clearing a map costs its capacity: one grown on a big class is dropped, not
        // cleared again for each of the many small classes that follow.
        if by_hash.capacity() > 4096 && by_hash.capacity() > 4 * m {
            by_hash = FxMap::default();
        } else {
            by_hash.clear();
        }
        group_of.clear();
        group_rep.clear();
        group_next.clear();
        group_size.clear();
        signed.clear();
        if clean > 0 {
            signed.push(part.elems[lo]);
            signed.extend_from_slice(&part.elems[hi - m..hi]);
        } else {
            signed.extend_from_slice(&part.elems[lo..hi]);
        }
        for (j, &v) in signed.iter().enumerate() {
            key_start.push(keys.len());
            signature(p, &part.class, v, &mut keys, &mut acc);
            let key = &keys[key_start[j]..];
            let h = hash(key);
            let mut g = by_hash.get(&h).copied().unwrap_or(u32::MAX);
            while g != u32::MAX {
                let r = group_rep[g as usize] as usize;
                let end = key_start.get(r + 1).copied().unwrap_or(key_start[j]);
                if keys[key_start[r]..end] == *key {
                    break;
                }
                g = group_next[g as usize];
            }
            if g == u32::MAX {
                g = group_rep.len() as u32;
                group_rep.push(j as u32);
                group_next.push(by_hash.insert(h, g).unwrap_or(u32::MAX));
                group_size.push(0);
            } else {
                // Same signature as the group's first: drop this copy.
                keys.truncate(key_start[j]);
            }
            group_of.push(g);
            group_size[g as usize] += 1;
        }
        if clean > 0 {
            // The unmarked states stood in as one: count them all.
            group_size[group_of[0] as usize] += clean as u32 - 1;
        }
        if group_rep.len() == 1 {
            continue;
        }
        // Lay the groups out as consecutive ranges: the unmarked states (already first)
        // with their group, then the other groups. The largest keeps the class.
        let n_groups = group_rep.len();
        let g0 = if clean > 0 { group_of[0] } else { u32::MAX };
        let mut range_start = vec![0u32; n_groups];
        let mut at = lo as u32;
        let mut rank: Vec<u32> = (0..n_groups as u32).collect();
        if g0 != u32::MAX {
            rank.retain(|&g| g != g0);
            rank.insert(0, g0);
        }
        for &g in &rank {
            range_start[g as usize] = at;
            at += group_size[g as usize];
        }
        let marked_from = if clean > 0 { 1 } else { 0 };
        let mut fill = range_start.clone();
        if g0 != u32::MAX {
            fill[g0 as usize] += clean as u32;
        }
        for j in marked_from..signed.len() {
            let g = group_of[j] as usize;
            let v = signed[j];
            part.elems[fill[g] as usize] = v;
            part.pos[v as usize] = fill[g];
            fill[g] += 1;
        }
        let keep = (0..n_groups).fold(0, |k, g| if group_size[g] > group_size[k] { g } else { k });
        moved.clear();
        for g in 0..n_groups {
            let (s, e) = (range_start[g], range_start[g] + group_size[g]);
            if g == keep {
                part.first[b] = s;
                part.end[b] = e;
                continue;
            }
            let id = part.first.len() as u32;
            part.first.push(s);
            part.end.push(e);
            part.marked.push(0);
            part.queued.push(false);
            for i in s..e {
                let v = part.elems[i as usize];
                part.class[v as usize] = id;
                moved.push(v);
            }
        }
        for &w in &moved {
            for &v in &pred[pred_start[w as usize] as usize..pred_start[w as usize + 1] as usize] {
                part.mark(v);
            }
        }
    }
    finish(p, part.class, part.first.len())
}

/// The same partition computed the plain way: every round splits every class by the
/// signatures of all its states, until a round splits nothing. For cross-checking
/// [`quotient`] (it signs every state every round).
pub fn quotient_by_rounds(p: &ProductMdp) -> Quotient {
    let n = p.n_states();
    let mut class = vec![0u32; n];
    let mut count = 1;
    let (mut key, mut acc) = (Vec::new(), Vec::new());
    let mut ids: FxMap<Vec<i64>, u32> = FxMap::default();
    loop {
        ids.clear();
        let mut next = vec![0u32; n];
        for v in 0..n {
            key.clear();
            key.push(class[v] as i64);
            signature(p, &class, v as u32, &mut key, &mut acc);
            let fresh = ids.len() as u32;
            next[v] = *ids.entry(key.clone()).or_insert(fresh);
        }
        class = next;
        if ids.len() == count {
            break;
        }
        count = ids.len();
    }
    finish(p, class, count)
}

/// Numbers the classes in order of their first member (the initial state's is 0) and
/// builds the quotient from each class's first member.
fn finish(p: &ProductMdp, mut class: Vec<u32>, n_classes: usize) -> Quotient {
    let n = p.n_states();
    let mut acc = Vec::new();
    let mut renumber = vec![u32::MAX; n_classes];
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
