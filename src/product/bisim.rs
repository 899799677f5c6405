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
//! per choice, the action, the rewards and the (class, probability) pairs of its
//! successors, summed by class. The classes live in one array of states (each class a
//! range of it, as in Valmari's refinable partition); a state whose successor changes
//! class is marked (moved to the end of its class's range) and its class queued. Only a
//! class's marked states are signed again: its unmarked ones kept the signature they all
//! shared when they last were. The largest part of a split keeps the class and the
//! others move, so a state moves at most log2(n) times and its predecessors are signed
//! again only then. Probabilities are compared in units of 2^-40 (each edge's rounded,
//! then summed exactly), far below the 1e-6 at which results are checked.
//!
//! Refinement compares signatures by a hash alone: per choice, `Σ units · weight(class)`
//! modulo 2^61 − 1 over its successors, kept up to date through the edges into each
//! state that moves ([`Sums`]), so that signing a state reads its own choices only and no
//! signature is stored. Hashes that differ mean signatures that differ, so no split
//! separates bisimilar states; at the end every state's signature is compared in full
//! with its class neighbour's ([`stable`], on all cores), and should a collision have
//! merged different signatures, refinement goes on from there comparing them in full.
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

/// A probability in units of 2^-40, so that sums are exact and order-free.
#[inline]
fn units(p: f64) -> i64 {
    // Probabilities are in [0, 1]: adding one half and truncating rounds, without the
    // libm call of `f64::round`.
    (p * (1u64 << 40) as f64 + 0.5) as i64
}

/// Appends `v`'s signature (without its own class) to `key`: per choice, the action,
/// the rewards and the (class, summed units) pairs of its successors by class.
fn signature(p: &ProductMdp, class: &[u32], v: u32, key: &mut Vec<i64>, acc: &mut Vec<(u32, i64)>) {
    for c in p.choices(v) {
        key.push(-1 - p.choice_action[c] as i64);
        key.push(p.task_reward[c] as i64 * 2 + p.opaque_reward[c] as i64);
        acc.clear();
        acc.extend(p.succs(c).map(|e| (class[p.succ_target[e] as usize], units(p.succ_prob[e]))));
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
            key.push(s);
        }
    }
}

/// The prime 2^61 − 1: the running sums below are kept modulo it.
const P: u64 = (1 << 61) - 1;

#[inline]
fn reduce(x: u64) -> u64 {
    let y = (x & P) + (x >> 61);
    if y >= P { y - P } else { y }
}

#[inline]
fn mul_mod(a: u64, b: u64) -> u64 {
    let r = a as u128 * b as u128;
    reduce((r as u64 & P) + (r >> 61) as u64)
}

/// A pseudo-random weight modulo [`P`] per class (splitmix64's finalizer).
#[inline]
fn weight(b: u32) -> u64 {
    let mut x = (b as u64).wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    reduce((x ^ (x >> 31)) >> 3)
}

/// Per choice, `Σ units(p)·weight(class of the successor) mod P`, kept up to date as
/// states change class (through the edges into each state), so that signing a state
/// reads its own choices only, not the classes of all its successors. The sum is
/// linear in each class's summed units, so equal signatures give equal sums, and
/// different ones equal sums only by accident (caught by [`stable`]).
struct Sums {
    /// Per choice, its sum and its state (together: one cache line fetched, not two).
    sum: Vec<(u64, u32)>,
    /// The edges into each state as `(choice, probability id)`:
    /// `into[into_start[w]..into_start[w+1]]`, so that a move reads the edges into it in
    /// sequence. A model has few distinct probabilities: `units[id]` holds them.
    into_start: Vec<u32>,
    into: Vec<(u32, u32)>,
    units: Vec<u64>,
}

impl Sums {
    /// Every state in class 0.
    fn new(p: &ProductMdp) -> Sums {
        let n = p.n_states();
        let w0 = weight(0);
        let mut sum = Vec::with_capacity(p.n_choices());
        let mut into_start = vec![0u32; n + 1];
        for v in 0..n as u32 {
            for c in p.choices(v) {
                let units_sum = p.succs(c).fold(0, |s, e| reduce(s + units(p.succ_prob[e]) as u64));
                sum.push((mul_mod(units_sum, w0), v));
            }
        }
        for &t in &p.succ_target {
            into_start[t as usize + 1] += 1;
        }
        for i in 0..n {
            into_start[i + 1] += into_start[i];
        }
        let mut fill = into_start.clone();
        let mut into = vec![(0u32, 0u32); p.succ_target.len()];
        let mut ids: FxMap<u64, u32> = FxMap::default();
        let mut table = Vec::new();
        for c in 0..p.n_choices() {
            for e in p.succs(c) {
                let t = p.succ_target[e] as usize;
                let u = units(p.succ_prob[e]) as u64;
                let id = *ids.entry(u).or_insert_with(|| {
                    table.push(u);
                    table.len() as u32 - 1
                });
                into[fill[t] as usize] = (c as u32, id);
                fill[t] += 1;
            }
        }
        Sums { sum, into_start, into, units: table }
    }

    /// `w` moved from class `from` to class `to`: the sums of the choices leading to it
    /// change, and their states are to be signed again.
    fn moved(&mut self, w: u32, from: u32, to: u32, part: &mut Partition) {
        let d = reduce(weight(to) + P - weight(from));
        let (lo, hi) = (self.into_start[w as usize] as usize, self.into_start[w as usize + 1] as usize);
        for &(c, u) in &self.into[lo..hi] {
            let (s, v) = &mut self.sum[c as usize];
            *s = reduce(*s + mul_mod(self.units[u as usize], d));
            part.mark(*v);
        }
    }

    /// A hash of `v`'s signature: per choice, the action, the rewards and the sum.
    #[inline]
    fn hash(&self, p: &ProductMdp, v: u32) -> u64 {
        let mut h = FxHasher::default();
        for c in p.choices(v) {
            let flags = (p.task_reward[c] as u64) << 1 | p.opaque_reward[c] as u64;
            h.write_u64((p.choice_action[c] as u64) << 2 | flags);
            h.write_u64(self.sum[c].0);
        }
        h.finish()
    }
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
    /// All states in one class, all marked.
    fn one_class(n: usize) -> Partition {
        Partition {
            elems: (0..n as u32).collect(),
            pos: (0..n as u32).collect(),
            class: vec![0; n],
            first: vec![0],
            end: vec![n as u32],
            marked: vec![n as u32],
            queued: vec![true],
            queue: [0].into(),
        }
    }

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

    /// Every state marked and every class queued, in class order.
    fn mark_all(&mut self) {
        self.queue.clear();
        for b in 0..self.first.len() {
            self.marked[b] = self.end[b] - self.first[b];
            self.queued[b] = true;
            self.queue.push_back(b as u32);
        }
    }
}

/// How [`refine`] tells signatures apart.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Compare {
    /// By [`Sums::hash`] alone: no signature is stored, so the first pass over
    /// millions of states needs no buffer of their keys.
    Hash,
    /// By [`Sums::hash`] cut to 2 bits: collisions on purpose, to test the check.
    WeakHash,
    /// By the signatures themselves, hashed only to bucket them.
    Exact,
}

/// Below this many states to sign, one core signs them (a thread costs more).
const PARALLEL_FROM: usize = 1 << 14;

/// `out[j]` = the signature hash of `signed[j]`, on every core for big batches (each
/// hash is a function of its state's sums alone, so the result does not depend on how
/// the batch was split).
fn hash_all(p: &ProductMdp, sums: &Sums, signed: &[u32], workers: usize, out: &mut Vec<u64>) {
    out.clear();
    out.resize(signed.len(), 0);
    if workers == 1 || signed.len() < PARALLEL_FROM {
        for (h, &v) in out.iter_mut().zip(signed) {
            *h = sums.hash(p, v);
        }
        return;
    }
    let chunk = signed.len().div_ceil(workers);
    std::thread::scope(|scope| {
        for (hs, vs) in out.chunks_mut(chunk).zip(signed.chunks(chunk)) {
            scope.spawn(move || {
                for (h, &v) in hs.iter_mut().zip(vs) {
                    *h = sums.hash(p, v);
                }
            });
        }
    });
}

/// Splits the queued classes until none is queued: the partition is then stable under
/// `compare` (under the hashes alone, for `Hash` and `WeakHash`). Each split is by
/// signature hashes that differ, so by signatures that differ: no split separates
/// bisimilar states.
fn refine(p: &ProductMdp, sums: &mut Sums, part: &mut Partition, compare: Compare, workers: usize) {
    // Scratch: the signatures of one class's marked states, flat, and their groups.
    let (mut keys, mut key_start, mut acc): (Vec<i64>, Vec<usize>, Vec<(u32, i64)>) = Default::default();
    let mut hashes: Vec<u64> = Vec::new();
    let mut by_hash: FxMap<u64, u32> = FxMap::default();
    let (mut group_of, mut group_rep, mut group_next, mut group_size): (Vec<u32>, Vec<u32>, Vec<u32>, Vec<u32>) =
        Default::default();
    let mut signed: Vec<u32> = Vec::new();
    let mut moved: Vec<(u32, u32)> = Vec::new();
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
        hash_all(p, sums, &signed, workers, &mut hashes);
        for (j, &v) in signed.iter().enumerate() {
            let h = match compare {
                Compare::WeakHash => hashes[j] & 3,
                _ => hashes[j],
            };
            let mut g = by_hash.get(&h).copied().unwrap_or(u32::MAX);
            if compare == Compare::Exact {
                key_start.push(keys.len());
                signature(p, &part.class, v, &mut keys, &mut acc);
                let key = &keys[key_start[j]..];
                while g != u32::MAX {
                    let r = group_rep[g as usize] as usize;
                    let end = key_start.get(r + 1).copied().unwrap_or(key_start[j]);
                    if keys[key_start[r]..end] == *key {
                        break;
                    }
                    g = group_next[g as usize];
                }
            }
            if g == u32::MAX {
                g = group_rep.len() as u32;
                group_rep.push(j as u32);
                group_next.push(by_hash.insert(h, g).unwrap_or(u32::MAX));
                group_size.push(0);
            } else if compare == Compare::Exact {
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
                moved.push((v, id));
            }
        }
        for &(w, to) in &moved {
            sums.moved(w, b as u32, to, part);
        }
    }
}

/// Whether every class's states have equal signatures (compared in full), that is,
/// whether the partition is a bisimulation. Each state is compared with the one before
/// it in `elems`, where classes are consecutive; the array is cut into one range per core.
fn stable(p: &ProductMdp, part: &Partition, workers: usize) -> bool {
    let n = part.elems.len();
    let workers = if n < PARALLEL_FROM { 1 } else { workers };
    let check = |lo: usize, hi: usize| -> bool {
        let (mut prev, mut cur, mut acc) = (Vec::new(), Vec::new(), Vec::new());
        let mut prev_class = u32::MAX;
        // Start one state early, so that the ranges overlap and no pair is left out.
        for &v in &part.elems[lo.saturating_sub(1)..hi] {
            cur.clear();
            signature(p, &part.class, v, &mut cur, &mut acc);
            let b = part.class[v as usize];
            if b == prev_class && cur != prev {
                return false;
            }
            std::mem::swap(&mut prev, &mut cur);
            prev_class = b;
        }
        true
    };
    if workers == 1 {
        return check(0, n);
    }
    let chunk = n.div_ceil(workers);
    std::thread::scope(|scope| {
        let handles: Vec<_> =
            (0..n).step_by(chunk).map(|lo| scope.spawn(move || check(lo, (lo + chunk).min(n)))).collect();
        handles.into_iter().all(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
    })
}

/// The coarsest bisimulation: refinement by signature hashes, then a full comparison of
/// every state's signature with its class neighbour's. Should hashes have merged
/// different signatures, refinement goes on from there comparing signatures in full
/// (refinement by hashes never splits bisimilar states, so the coarsest partition is
/// still below).
pub fn quotient(p: &ProductMdp) -> Quotient {
    quotient_comparing(p, Compare::Hash).0
}

/// [`quotient`] with signature hashes cut to 2 bits, so that refinement by hashes
/// merges different signatures and the full comparison must repair it (for tests),
/// and whether it had to.
#[doc(hidden)]
pub fn quotient_with_colliding_hashes(p: &ProductMdp) -> (Quotient, bool) {
    quotient_comparing(p, Compare::WeakHash)
}

fn quotient_comparing(p: &ProductMdp, compare: Compare) -> (Quotient, bool) {
    let workers = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut sums = Sums::new(p);
    let mut part = Partition::one_class(p.n_states());
    refine(p, &mut sums, &mut part, compare, workers);
    let repaired = !stable(p, &part, workers);
    if repaired {
        part.mark_all();
        refine(p, &mut sums, &mut part, Compare::Exact, workers);
    }
    drop(sums);
    (finish(p, part.class, part.first.len()), repaired)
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
