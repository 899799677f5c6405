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
//! they last were. And a marked state is signed by what changed since: its successors
//! in classes created since its class was last signed ([`changed_signature`]), a few
//! entries where the whole signature has one pair per successor class of every choice.
//! The largest part of a split keeps the class and the others move, so a state moves
//! at most log2(n) times and its predecessors are signed again only then.
//! Signatures are written into flat buffers and grouped by a 64-bit hash, collisions
//! resolved by comparing them, so nothing is allocated per state. Probabilities are
//! compared after rounding to 2^-40, far below the 1e-6 at which results are checked.
//!
//! Signing is most of the work and only reads the partition, so classes are taken from
//! the queue in batches, signed on both cores against the partition as it stands, and
//! then split one after the other. The result is the coarsest such partition, whatever
//! the order of the splits (a split only separates states that differ), so it is
//! deterministic, with or without threads; [`quotient_by_rounds`] computes it the plain
//! way (split every class by its whole signatures until nothing changes), for
//! cross-checking.

use super::ProductMdp;
use crate::control::Cancel;
use crate::hash::{FxHasher, FxMap};
use crate::limit::{Exceeded, reserve};
use std::hash::Hasher;

/// The quotient and the class of each product state. Class 0 holds the initial state.
pub struct Quotient {
    pub mdp: ProductMdp,
    pub class_of: Vec<u32>,
}

/// Appends `v`'s signature (without its own class) to `key`.
///
/// Written through slices sized once per state, not pushed entry by entry: a push
/// through `&mut Vec` reloads and stores the length every time, which was a fifth of
/// the signing.
fn signature(p: &ProductMdp, class: &[u32], v: u32, key: &mut Vec<i64>, acc: &mut Vec<(u32, f64)>) {
    let cs = p.choices(v);
    let edges = (p.succ_start[cs.end] - p.succ_start[cs.start]) as usize;
    let base = key.len();
    // At most two entries per choice and two per successor.
    key.resize(base + 2 * cs.len() + 2 * edges, 0);
    let out = &mut key[base..];
    let mut k = 0;
    for c in cs {
        out[k] = -1 - p.choice_action[c] as i64;
        out[k + 1] = p.task_reward[c] as i64 * 2 + p.opaque_reward[c] as i64;
        k += 2;
        let r = p.succs(c);
        let len = r.len();
        if acc.len() < len {
            acc.resize(len, (0, 0.0));
        }
        let a = &mut acc[..len];
        for (slot, e) in a.iter_mut().zip(r) {
            *slot = (class[p.succ_target[e] as usize], p.succ_prob.get(e));
        }
        // A choice has a handful of successors: insertion sort beats a general sort.
        if len <= 16 {
            for i in 1..len {
                let x = a[i];
                let mut j = i;
                while j > 0 && a[j - 1].0 > x.0 {
                    a[j] = a[j - 1];
                    j -= 1;
                }
                a[j] = x;
            }
        } else {
            a.sort_unstable_by_key(|e| e.0);
        }
        let mut i = 0;
        while i < len {
            let (b, mut s) = a[i];
            i += 1;
            while i < len && a[i].0 == b {
                s += a[i].1;
                i += 1;
            }
            out[k] = b as i64;
            // `round()` is a libm call here (x86-64's baseline has no rounding
            // instruction); for 0 ≤ x < 2^52, adding ½ is exact and truncation floors,
            // so this is the same nearest integer at a fraction of the cost.
            out[k + 1] = (s * (1u64 << 40) as f64 + 0.5) as i64;
            k += 2;
        }
    }
    key.truncate(base + k);
}

/// Appends what changed in `v`'s signature since its class was last signed, when its
/// classes numbered `mark`: per choice (by position, which names the same action in
/// every member), the sorted (class, probability) pairs of its successors in classes
/// numbered `mark` or more. A class is only ever split, the largest part keeping its
/// number, so those are exactly the successors that moved since; every member had the
/// same signature then, so the members' signatures are equal now exactly where these
/// are (the mass left in a class that lost members is the old mass less the moved; it
/// is not rounded and compared again, so two masses that rounded alike stay alike).
/// Most successors never move again: the key is a few entries, not the whole signature.
fn changed_signature(p: &ProductMdp, class: &[u32], v: u32, mark: u32, key: &mut Vec<i64>, acc: &mut Vec<(u32, f64)>) {
    for (i, c) in p.choices(v).enumerate() {
        acc.clear();
        for e in p.succs(c) {
            let b = class[p.succ_target[e] as usize];
            if b >= mark {
                acc.push((b, p.succ_prob.get(e)));
            }
        }
        if acc.is_empty() {
            continue;
        }
        if acc.len() > 1 {
            acc.sort_unstable_by_key(|e| e.0);
        }
        key.push(-1 - i as i64);
        let mut j = 0;
        while j < acc.len() {
            let (b, mut s) = acc[j];
            j += 1;
            while j < acc.len() && acc[j].0 == b {
                s += acc[j].1;
                j += 1;
            }
            key.push(b as i64);
            key.push((s * (1u64 << 40) as f64 + 0.5) as i64);
        }
    }
}

fn hash(key: &[i64]) -> u64 {
    let mut h = FxHasher::default();
    h.write_usize(key.len());
    key.iter().for_each(|&x| h.write_i64(x));
    h.finish()
}

const WHAT: &str = "the bisimulation quotient";

/// `n` copies of `x`, or the allocation's failure as a limit.
fn filled<T: Clone>(n: usize, x: T) -> Result<Vec<T>, Exceeded> {
    let mut v = Vec::new();
    reserve(&mut v, n, WHAT)?;
    v.resize(n, x);
    Ok(v)
}

/// `0..n` as state ids, or the allocation's failure as a limit.
fn ids(n: usize) -> Result<Vec<u32>, Exceeded> {
    let mut v = Vec::new();
    reserve(&mut v, n, WHAT)?;
    v.extend(0..n as u32);
    Ok(v)
}

/// Predecessors in CSR form, each predecessor once per state: `pred[start[v]..start[v+1]]`.
/// A state reaches the same successor from several choices (the robot's actions share
/// outcomes); listing it once cuts the marking work about threefold.
fn predecessors(p: &ProductMdp) -> Result<(Vec<u32>, Vec<u32>), Exceeded> {
    let n = p.n_states();
    let mut start = filled(n + 1, 0u32)?;
    // `last[t] == v`: t already has v as a predecessor.
    let mut last = filled(n, u32::MAX)?;
    let mut each = |f: &mut dyn FnMut(u32, usize)| {
        last.fill(u32::MAX);
        for v in 0..n as u32 {
            for c in p.choices(v) {
                for e in p.succs(c) {
                    let t = p.succ_target[e] as usize;
                    if last[t] != v {
                        last[t] = v;
                        f(v, t);
                    }
                }
            }
        }
    };
    each(&mut |_, t| start[t + 1] += 1);
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = filled(n + 1, 0u32)?;
    fill.copy_from_slice(&start);
    let mut pred = filled(start[n] as usize, 0u32)?;
    each(&mut |v, t| {
        pred[fill[t] as usize] = v;
        fill[t] += 1;
    });
    Ok((start, pred))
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
    /// Per class: how many classes there were when its members were last signed (and
    /// found to share a signature); 0 before the first signing.
    mark: Vec<u32>,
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

/// States signed at once: enough to keep both cores busy, few enough that their
/// signatures stay in cache.
const BATCH: usize = 1 << 14;
/// Below this many states a batch is signed on one core (a thread costs more).
const PARALLEL_FROM: usize = 1 << 10;

/// Signatures grouped: the distinct ones in order of first appearance, each with its
/// hash and how many states have it. The groups of consecutive segments (one class
/// each) share the tables; a new segment only forgets the hashes of the last one.
#[derive(Default)]
struct Groups {
    keys: Vec<i64>,
    start: Vec<usize>,
    hash: Vec<u64>,
    next: Vec<u32>,
    size: Vec<u32>,
    by_hash: FxMap<u64, u32>,
}

impl Groups {
    fn clear(&mut self, expected: usize) {
        self.keys.clear();
        self.start.clear();
        self.hash.clear();
        self.next.clear();
        self.size.clear();
        self.forget_hashes(expected);
    }

    /// Starts a new segment: the groups so far are kept but no longer matched.
    fn forget_hashes(&mut self, expected: usize) {
        // Clearing a map costs its capacity: one grown on a big class is dropped, not
        // cleared again for each of the many small classes that follow.
        if self.by_hash.capacity() > 4096 && self.by_hash.capacity() > 4 * expected {
            self.by_hash = FxMap::default();
        } else {
            self.by_hash.clear();
        }
    }

    fn len(&self) -> usize {
        self.size.len()
    }

    fn key(&self, g: usize) -> &[i64] {
        &self.keys[self.start[g]..self.start.get(g + 1).copied().unwrap_or(self.keys.len())]
    }

    /// Adds `count` states with this signature to its group, a new one if it is new
    /// in this segment; hashes that collide are told apart by comparing signatures.
    fn add(&mut self, key: &[i64], h: u64, count: u32) -> u32 {
        let mut g = self.by_hash.get(&h).copied().unwrap_or(u32::MAX);
        while g != u32::MAX {
            if self.key(g as usize) == key {
                self.size[g as usize] += count;
                return g;
            }
            g = self.next[g as usize];
        }
        let g = self.size.len() as u32;
        self.start.push(self.keys.len());
        self.keys.extend_from_slice(key);
        self.hash.push(h);
        self.next.push(self.by_hash.insert(h, g).unwrap_or(u32::MAX));
        self.size.push(count);
        g
    }
}

/// One thread's share of a chunk: its states signed and grouped, class by class.
#[derive(Default)]
struct Half {
    /// The position in the batch of the first state.
    offset: usize,
    groups: Groups,
    /// Each state's group.
    local: Vec<u32>,
    /// The states of one class: batch positions `from..to`, groups `g0..g1`.
    segments: Vec<Segment>,
    key: Vec<i64>,
    acc: Vec<(u32, f64)>,
}

#[derive(Clone, Copy)]
struct Segment {
    from: usize,
    to: usize,
    g0: u32,
    g1: u32,
}

impl Half {
    /// Signs and groups `states`, batch positions `offset..`; a class begins at each
    /// position in `cuts` (sorted), its [`Partition::mark`] beside it in `marks`.
    fn sign(
        &mut self,
        p: &ProductMdp,
        class: &[u32],
        states: &[u32],
        offset: usize,
        (cuts, marks): (&[usize], &[u32]),
    ) {
        self.offset = offset;
        self.groups.clear(states.len());
        self.local.clear();
        self.segments.clear();
        let mut next_cut = cuts.partition_point(|&c| c <= offset);
        let mut mark = marks[next_cut.saturating_sub(1)];
        for (i, &v) in states.iter().enumerate() {
            let at = offset + i;
            let cut = cuts.get(next_cut) == Some(&at);
            if i == 0 || cut {
                next_cut += cut as usize;
                mark = marks[next_cut - 1];
                self.close(at);
                let g = self.groups.len() as u32;
                self.segments.push(Segment { from: at, to: at, g0: g, g1: g });
                self.groups.forget_hashes(0);
            }
            self.key.clear();
            match mark {
                0 => signature(p, class, v, &mut self.key, &mut self.acc),
                m => changed_signature(p, class, v, m, &mut self.key, &mut self.acc),
            }
            let h = hash(&self.key);
            self.local.push(self.groups.add(&self.key, h, 1));
        }
        self.close(offset + states.len());
    }

    fn close(&mut self, at: usize) {
        if let Some(s) = self.segments.last_mut() {
            s.to = at;
            s.g1 = self.groups.len() as u32;
        }
    }
}

/// Signs and groups `states` in two halves, the second on another thread when there
/// are enough of them: signing only reads the partition, so the result is the same.
fn sign_on_all_cores(
    p: &ProductMdp,
    class: &[u32],
    (states, offset, cuts): (&[u32], usize, (&[usize], &[u32])),
    parallel_from: usize,
    halves: &mut [Half; 2],
) {
    let [a, b] = halves;
    let mid = if states.len() < parallel_from.max(2) { states.len() } else { states.len() / 2 };
    let (first, second) = states.split_at(mid);
    if second.is_empty() {
        a.sign(p, class, first, offset, cuts);
        b.sign(p, class, second, offset + mid, cuts);
        return;
    }
    crate::parallel::join(|| a.sign(p, class, first, offset, cuts), || b.sign(p, class, second, offset + mid, cuts));
}

/// A class taken from the queue: `signed[from..to]` are the states to sign (its marked
/// ones, after one unmarked one standing for the `clean` others, if any).
struct Job {
    class: usize,
    from: usize,
    to: usize,
    clean: usize,
}

/// The coarsest bisimulation of `p` and its quotient MDP.
pub fn quotient(p: &ProductMdp) -> Quotient {
    // Unlimited, only an allocation failure could stop it (and std aborts on those too).
    quotient_within(p).unwrap_or_else(|e| panic!("{}", e.what))
}

/// [`quotient`], with an allocation that fails (the tables grow with the product's
/// transitions) reported as a limit instead of aborting.
pub fn quotient_within(p: &ProductMdp) -> Result<Quotient, Exceeded> {
    quotient_in_batches(p, BATCH, PARALLEL_FROM)
}

/// [`quotient_within`], asking `cancel` before each batch of splits: `Ok(None)` once it
/// says so.
pub fn quotient_cancellable(p: &ProductMdp, cancel: &Cancel) -> Result<Option<Quotient>, Exceeded> {
    refine(p, BATCH, PARALLEL_FROM, cancel)
}

/// [`quotient`] with other batch sizes: `batch` states signed at once, on two threads
/// from `parallel_from` states. They change the schedule, never the result (which the
/// tests check with tiny batches).
pub fn quotient_in_batches(p: &ProductMdp, batch: usize, parallel_from: usize) -> Result<Quotient, Exceeded> {
    Ok(refine(p, batch, parallel_from, &Cancel::never())?.expect("a refinement that is never cancelled ends"))
}

/// The partition refinement of [`quotient_in_batches`], stopped (`None`) once `cancel`
/// says so.
fn refine(p: &ProductMdp, batch: usize, parallel_from: usize, cancel: &Cancel) -> Result<Option<Quotient>, Exceeded> {
    let batch = batch.max(1);
    let n = p.n_states();
    let (pred_start, pred) = predecessors(p)?;
    let mut part = Partition {
        elems: ids(n)?,
        pos: ids(n)?,
        class: filled(n, 0)?,
        first: vec![0],
        end: vec![n as u32],
        marked: vec![n as u32],
        mark: vec![0],
        queued: vec![true],
        queue: [0].into(),
    };
    let mut halves: [Half; 2] = Default::default();
    let mut groups = Groups::default();
    let (mut jobs, mut signed, mut cuts, mut marks): (Vec<Job>, Vec<u32>, Vec<usize>, Vec<u32>) = Default::default();
    let (mut group_of, mut remap, mut moved): (Vec<u32>, Vec<u32>, Vec<u32>) = Default::default();
    while !part.queue.is_empty() {
        if cancel.requested() {
            return Ok(None);
        }
        // A batch: the classes at the front of the queue, as many as fit in `batch` states
        // to sign (at least one, however big). All are signed against the partition as
        // it is now, then split one after the other, then the predecessors of the moved
        // states are marked: a split only ever separates states that differ, so the
        // order of the splits changes nothing in the result.
        jobs.clear();
        signed.clear();
        cuts.clear();
        marks.clear();
        while let Some(&b) = part.queue.front() {
            let b = b as usize;
            let (lo, hi, m) = (part.first[b] as usize, part.end[b] as usize, part.marked[b] as usize);
            let clean = hi - lo - m;
            let count = if clean > 0 { m + 1 } else { m };
            if !jobs.is_empty() && signed.len() + count > batch {
                break;
            }
            part.queue.pop_front();
            part.queued[b] = false;
            part.marked[b] = 0;
            let from = signed.len();
            if clean > 0 {
                signed.push(part.elems[lo]);
            }
            signed.extend_from_slice(&part.elems[hi - m..hi]);
            // In the order of the product's tables, not of marking: neighbouring states
            // share cache lines (a tenth less time signing on the 6×6 two-drone grid).
            let marked_from = from + (clean > 0) as usize;
            signed[marked_from..].sort_unstable();
            cuts.push(from);
            marks.push(part.mark[b]);
            jobs.push(Job { class: b, from, to: signed.len(), clean });
        }
        // Signed in chunks of `batch` (one, unless the batch is one big class), each in
        // two halves grouped on their own; here the halves' groups of a class are merged
        // (a few per class, against one per state) and the class split once it is whole.
        moved.clear();
        // The classes as they were signed: what moves from here on has a number this high or higher.
        let mark = part.first.len() as u32;
        let mut job = 0;
        let mut pos = 0;
        while pos < signed.len() {
            let end = (pos + batch).min(signed.len());
            sign_on_all_cores(p, &part.class, (&signed[pos..end], pos, (&cuts, &marks)), parallel_from, &mut halves);
            for half in &halves {
                for seg in &half.segments {
                    let j = &jobs[job];
                    if seg.from == j.from {
                        groups.clear(j.to - j.from);
                        group_of.clear();
                    }
                    remap.clear();
                    for g in seg.g0 as usize..seg.g1 as usize {
                        let hg = &half.groups;
                        remap.push(groups.add(hg.key(g), hg.hash[g], hg.size[g]));
                    }
                    let local = &half.local[seg.from - half.offset..seg.to - half.offset];
                    group_of.extend(local.iter().map(|&l| remap[(l - seg.g0) as usize]));
                    if seg.to == j.to {
                        part.mark[j.class] = mark;
                        if groups.len() > 1 {
                            split(&mut part, j, &signed[j.from..j.to], &group_of, &mut groups, &mut moved);
                        }
                        job += 1;
                    }
                }
            }
            pos = end;
        }
        for &w in &moved {
            for &v in &pred[pred_start[w as usize] as usize..pred_start[w as usize + 1] as usize] {
                part.mark(v);
            }
        }
    }
    drop((pred_start, pred));
    finish(p, part.class, part.first.len()).map(Some)
}

/// Splits a job's class by its states' groups: the groups are laid out as consecutive
/// ranges (the unmarked states, already first, with their group); the largest keeps the
/// class, the others become new classes and their states are `moved`.
fn split(part: &mut Partition, job: &Job, signed: &[u32], group_of: &[u32], groups: &mut Groups, moved: &mut Vec<u32>) {
    let (b, clean) = (job.class, job.clean);
    let lo = part.first[b];
    if clean > 0 {
        // The unmarked states stood in as one: count them all.
        groups.size[group_of[0] as usize] += clean as u32 - 1;
    }
    let n_groups = groups.len();
    let g0 = if clean > 0 { group_of[0] as usize } else { usize::MAX };
    let mut range_start = vec![0u32; n_groups];
    let mut at = lo;
    if g0 != usize::MAX {
        range_start[g0] = at;
        at += groups.size[g0];
    }
    for g in (0..n_groups).filter(|&g| g != g0) {
        range_start[g] = at;
        at += groups.size[g];
    }
    let mut fill = range_start.clone();
    let marked_from = if clean > 0 {
        fill[g0] += clean as u32;
        1
    } else {
        0
    };
    for (&v, &g) in signed.iter().zip(group_of).skip(marked_from) {
        let g = g as usize;
        part.elems[fill[g] as usize] = v;
        part.pos[v as usize] = fill[g];
        fill[g] += 1;
    }
    let keep = (0..n_groups).fold(0, |k, g| if groups.size[g] > groups.size[k] { g } else { k });
    for g in 0..n_groups {
        let (s, e) = (range_start[g], range_start[g] + groups.size[g]);
        if g == keep {
            part.first[b] = s;
            part.end[b] = e;
            continue;
        }
        let id = part.first.len() as u32;
        part.first.push(s);
        part.end.push(e);
        part.marked.push(0);
        part.mark.push(part.mark[b]);
        part.queued.push(false);
        for i in s..e {
            let v = part.elems[i as usize];
            part.class[v as usize] = id;
            moved.push(v);
        }
    }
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
    finish(p, class, count).unwrap_or_else(|e| panic!("{}", e.what))
}

/// Numbers the classes in order of their first member (the initial state's is 0) and
/// builds the quotient from each class's first member.
fn finish(p: &ProductMdp, mut class: Vec<u32>, n_classes: usize) -> Result<Quotient, Exceeded> {
    let n = p.n_states();
    let mut acc = Vec::new();
    let mut renumber = filled(n_classes, u32::MAX)?;
    let mut count = 0usize;
    for c in class.iter_mut() {
        if renumber[*c as usize] == u32::MAX {
            renumber[*c as usize] = count as u32;
            count += 1;
        }
        *c = renumber[*c as usize];
    }
    // Build the quotient from each class's first member.
    let mut rep = filled(count, u32::MAX)?;
    for v in 0..n {
        if rep[class[v] as usize] == u32::MAX {
            rep[class[v] as usize] = v as u32;
        }
    }
    let mut q = ProductMdp::with_states(Vec::new());
    reserve(&mut q.states, count, WHAT)?;
    q.states.extend(rep.iter().map(|&r| p.states[r as usize]));
    // Room for the quotient's tables: at most the representatives' own.
    let choices: usize = rep.iter().map(|&r| p.choices(r).len()).sum();
    let succs: usize = rep.iter().flat_map(|&r| p.choices(r)).map(|c| p.succs(c).len()).sum();
    reserve(&mut q.choice_start, count, WHAT)?;
    for v in [&mut q.choice_action, &mut q.succ_start] {
        reserve(v, choices, WHAT)?;
    }
    reserve(&mut q.task_reward, choices, WHAT)?;
    reserve(&mut q.opaque_reward, choices, WHAT)?;
    reserve(&mut q.succ_target, succs, WHAT)?;
    q.succ_prob.reserve(succs, WHAT)?;
    for &r in &rep {
        for c in p.choices(r) {
            acc.clear();
            acc.extend(p.succs(c).map(|e| (class[p.succ_target[e] as usize], p.succ_prob.get(e))));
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
    Ok(Quotient { mdp: q, class_of: class })
}
