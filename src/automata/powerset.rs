//! Determinization by the subset construction, building only reachable subsets.
//! Subsets are sorted `u32` lists interned in one arena; a subset's successors on all
//! letters come from one pass over its members' edges into per-letter buckets; the
//! acceptance of a subset is
//! a caller's predicate, so the same code serves ordinary NFA acceptance and the
//! "both outcomes present" acceptance of the opaque-observation DFA (semantics.md §3).

use super::{Dfa, Nfa};
use crate::hash::{FxHasher, FxMap};
use crate::limit::{Exceeded, Limits, reserve};
use std::hash::Hasher;

/// Determinizes `nfa`; `accept(subset)` decides which subsets accept. The empty subset,
/// if reachable, becomes the rejecting sink (it must not accept).
pub fn determinize(nfa: &Nfa, accept: impl Fn(&[u32]) -> bool) -> Dfa {
    // Without limits only a failed allocation can stop it, and std aborts on those too.
    determinize_within(nfa, accept, Limits::NONE).unwrap_or_else(|e| panic!("{}", e.what))
}

/// [`determinize`], stopped as soon as the subsets number more than `limits.max_states`
/// or the transition table or the subsets' members more than `limits.max_entries()`
/// (its size cannot be known before it is built). Tables grow by fallible reservation.
pub fn determinize_within(nfa: &Nfa, accept: impl Fn(&[u32]) -> bool, limits: Limits) -> Result<Dfa, Exceeded> {
    subset_construction(nfa, None, accept, limits)
}

/// The subset construction, with ε-closure when `eps` names the letter that is the empty
/// word (semantics.md §3b; see [`super::closure`]): every subset is then closed under
/// ε-moves and the ε column of each row is the identity. One routine for both, so the
/// size limits hold for every observer.
pub(super) fn subset_construction(
    nfa: &Nfa,
    eps: Option<u32>,
    accept: impl Fn(&[u32]) -> bool,
    limits: Limits,
) -> Result<Dfa, Exceeded> {
    subset_construction_buffered(nfa, eps, accept, limits, BUFFER)
}

/// [`subset_construction`] with each thread's share of a batch stopped once it holds
/// `buffer` members (the tests use tiny buffers: the result must not change).
fn subset_construction_buffered(
    nfa: &Nfa,
    eps: Option<u32>,
    accept: impl Fn(&[u32]) -> bool,
    limits: Limits,
    buffer: usize,
) -> Result<Dfa, Exceeded> {
    const WHAT: &str = "the subset construction of the opaque-observation DFA";
    let k = nfa.n_letters as usize;
    let (max_states, max_entries) = (limits.max_states, limits.max_entries());
    let mut subsets = Subsets::default();
    let mut init = nfa.initial.clone();
    init.sort_unstable();
    init.dedup();
    if let Some(e) = eps {
        super::closure::Closure::new(nfa, e).close(&mut init);
    }
    subsets.insert(&init, WHAT)?;
    let mut delta: Vec<u32> = Vec::new();
    // Successors are computed for a batch of subsets at a time, on both cores (it only
    // reads the subsets), then interned one subset after the other in order: the same
    // numbering as one subset at a time.
    let mut workers = [Successors::new(nfa, eps), Successors::new(nfa, eps)];
    let mut found: [Found; 2] = Default::default();
    let mut i = 0;
    while i < subsets.len() {
        let end = (i + BATCH).min(subsets.len());
        let mid = if end - i >= PARALLEL_FROM { i + (end - i) / 2 } else { end };
        // The second share is used only if the first was computed whole.
        let next = {
            let subsets = &subsets;
            let [w0, w1] = &mut workers;
            let [f0, f1] = &mut found;
            let (done0, done1) = if mid < end {
                crate::parallel::join(
                    || f0.compute(w0, subsets, i..mid, buffer),
                    || f1.compute(w1, subsets, mid..end, buffer),
                )
            } else {
                f1.clear();
                (f0.compute(w0, subsets, i..end, buffer), 0)
            };
            if mid == end || i + done0 < mid {
                f1.clear();
                i + done0
            } else {
                mid + done1
            }
        };
        for f in &found {
            for row_succs in f.subsets() {
                let row = delta.len();
                if row + k > max_entries {
                    return Err(Exceeded::entries(
                        format!("{WHAT} (its transition table)"),
                        (row + k) as u64,
                        max_entries,
                    ));
                }
                reserve(&mut delta, k, WHAT)?;
                delta.resize(row + k, u32::MAX);
                if let Some(e) = eps {
                    delta[row + e as usize] = (row / k) as u32;
                }
                for (letter, target) in row_succs {
                    let id = match subsets.find(target) {
                        Some(id) => id,
                        None => {
                            if subsets.len() >= max_states {
                                return Err(Exceeded::states(WHAT, subsets.len() as u64 + 1, max_states, false));
                            }
                            let members = subsets.members.len() + target.len();
                            if members > max_entries {
                                return Err(Exceeded::entries(
                                    format!("{WHAT} (its subsets' members)"),
                                    members as u64,
                                    max_entries,
                                ));
                            }
                            subsets.insert(target, WHAT)?
                        }
                    };
                    delta[row + letter as usize] = id;
                }
            }
        }
        i = next;
    }
    finish(nfa.n_letters, subsets, delta, accept, WHAT)
}

/// Subsets whose successors are computed at once, and from how many on two threads.
const BATCH: usize = 4096;
const PARALLEL_FROM: usize = 256;
/// Members a thread's share of a batch may hold before it stops early (huge subsets
/// then go a few at a time, as the limits on the arena expect).
const BUFFER: usize = 1 << 22;

/// The successors of a run of subsets, flattened: per subset its letters' range, per
/// letter its members' range.
#[derive(Default)]
struct Found {
    out: SuccessorList,
    subset_end: Vec<usize>,
    letters: Vec<(u32, usize)>,
    members: Vec<u32>,
}

impl Found {
    fn clear(&mut self) {
        self.subset_end.clear();
        self.letters.clear();
        self.members.clear();
    }

    /// Computes the successors of the subsets of `range` in order, stopping after the
    /// one that brings the members held past `buffer`; how many it computed.
    fn compute(
        &mut self,
        succ: &mut Successors<'_>,
        subsets: &Subsets,
        range: std::ops::Range<usize>,
        buffer: usize,
    ) -> usize {
        self.clear();
        let mut out = std::mem::take(&mut self.out);
        for j in range {
            if self.members.len() >= buffer {
                break;
            }
            succ.compute(subsets.get(j), &mut out);
            for (letter, target) in out.iter() {
                self.members.extend_from_slice(target);
                self.letters.push((letter, self.members.len()));
            }
            self.subset_end.push(self.letters.len());
        }
        self.out = out;
        self.subset_end.len()
    }

    /// Each subset's successors in order, as `(letter, members)`.
    fn subsets(&self) -> impl Iterator<Item = impl Iterator<Item = (u32, &[u32])>> {
        let mut first_letter = 0;
        self.subset_end.iter().map(move |&end| {
            let letters = &self.letters[first_letter..end];
            let from = if first_letter == 0 { 0 } else { self.letters[first_letter - 1].1 };
            first_letter = end;
            letters.iter().scan(from, move |at, &(letter, to)| {
                let members = &self.members[*at..to];
                *at = to;
                Some((letter, members))
            })
        })
    }
}

/// The successor subsets of one subset on every letter, in increasing letter order:
/// each member's edges are read once and dropped into their letter's bucket, so the
/// cost is linear in the subset's edges (no sort of the whole edge list); each bucket's
/// duplicates go by stamps. With `eps`, ε-edges are skipped and every successor is
/// ε-closed. Shared by the subset construction and whoever walks the same subsets.
pub struct Successors<'a> {
    nfa: &'a Nfa,
    eps: Option<u32>,
    closure: Option<super::closure::Closure<'a>>,
    buckets: Vec<Vec<u32>>,
    used: Vec<u32>,
    seen: Stamps,
}

/// The successors of one subset, as [`Successors::compute`] leaves them: `(letter,
/// sorted members)`, only the first `len` valid (the storage is reused).
#[derive(Default)]
pub struct SuccessorList {
    lists: Vec<(u32, Vec<u32>)>,
    len: usize,
}

impl SuccessorList {
    pub fn iter(&self) -> impl Iterator<Item = (u32, &[u32])> {
        self.lists[..self.len].iter().map(|(a, t)| (*a, t.as_slice()))
    }
}

impl<'a> Successors<'a> {
    pub fn new(nfa: &'a Nfa, eps: Option<u32>) -> Self {
        Successors {
            nfa,
            eps,
            closure: eps.map(|e| super::closure::Closure::new(nfa, e)),
            buckets: vec![Vec::new(); nfa.n_letters as usize],
            used: Vec::new(),
            seen: Stamps::new(nfa.n_states()),
        }
    }

    /// Makes `set` a subset as the construction holds it: sorted, duplicates removed,
    /// and ε-closed when there is an ε letter (the initial subset, say).
    pub fn close(&mut self, set: &mut Vec<u32>) {
        match self.closure.as_mut() {
            Some(c) => c.close(set),
            None => {
                set.sort_unstable();
                set.dedup();
            }
        }
    }

    /// The non-empty successors of `subset` (sorted members) into `out`.
    pub fn compute(&mut self, subset: &[u32], out: &mut SuccessorList) {
        for &q in subset {
            for &(a, t) in self.nfa.edges(q) {
                if Some(a) == self.eps {
                    continue;
                }
                let b = &mut self.buckets[a as usize];
                if b.is_empty() {
                    self.used.push(a);
                }
                b.push(t);
            }
        }
        self.used.sort_unstable();
        out.len = 0;
        for &letter in &self.used {
            if out.len == out.lists.len() {
                out.lists.push((0, Vec::new()));
            }
            let (l, target) = &mut out.lists[out.len];
            out.len += 1;
            *l = letter;
            target.clear();
            let bucket = &mut self.buckets[letter as usize];
            match self.closure.as_mut() {
                // The closure removes duplicates and sorts.
                Some(c) => {
                    target.extend_from_slice(bucket);
                    c.close(target);
                }
                None => self.seen.sorted_distinct(bucket, target),
            }
            bucket.clear();
        }
        self.used.clear();
    }
}

/// Interned subsets: every subset's members once, in one arena (`members[start[i]..
/// start[i + 1]]`), found again by a 64-bit hash of its members whose collisions are
/// resolved by comparing the members. Half the memory of a map keyed by boxed copies.
#[derive(Default)]
struct Subsets {
    members: Vec<u32>,
    start: Vec<usize>,
    /// Hash → the last subset with that hash; `same_hash[i]` → the one before it.
    by_hash: FxMap<u64, u32>,
    same_hash: Vec<u32>,
}

impl Subsets {
    fn len(&self) -> usize {
        self.same_hash.len()
    }
    fn get(&self, i: usize) -> &[u32] {
        let end = self.start.get(i + 1).copied().unwrap_or(self.members.len());
        &self.members[self.start[i]..end]
    }
    fn hash(set: &[u32]) -> u64 {
        let mut h = FxHasher::default();
        h.write_usize(set.len());
        for pair in set.chunks(2) {
            h.write_u64(pair[0] as u64 | (pair.get(1).copied().unwrap_or(u32::MAX) as u64) << 32);
        }
        h.finish()
    }
    fn find(&self, set: &[u32]) -> Option<u32> {
        let mut id = *self.by_hash.get(&Self::hash(set))?;
        while id != u32::MAX {
            if self.get(id as usize) == set {
                return Some(id);
            }
            id = self.same_hash[id as usize];
        }
        None
    }
    /// Adds a subset not yet present; its id.
    fn insert(&mut self, set: &[u32], what: &str) -> Result<u32, Exceeded> {
        let id = self.len() as u32;
        reserve(&mut self.members, set.len(), what)?;
        reserve(&mut self.start, 1, what)?;
        reserve(&mut self.same_hash, 1, what)?;
        self.start.push(self.members.len());
        self.members.extend_from_slice(set);
        let before = self.by_hash.insert(Self::hash(set), id);
        self.same_hash.push(before.unwrap_or(u32::MAX));
        Ok(id)
    }
}

/// One stamp per NFA state, to remove duplicates in time linear in a list.
struct Stamps {
    mark: Vec<u32>,
    stamp: u32,
}

impl Stamps {
    fn new(n: usize) -> Stamps {
        Stamps { mark: vec![0; n], stamp: 0 }
    }
    /// The distinct members of `list`, sorted, into `out`. A list that covers much of the
    /// NFA is read off the stamps in order instead of sorted.
    fn sorted_distinct(&mut self, list: &[u32], out: &mut Vec<u32>) {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.stamp = 1;
        }
        let stamp = self.stamp;
        for &t in list {
            if self.mark[t as usize] != stamp {
                self.mark[t as usize] = stamp;
                out.push(t);
            }
        }
        if out.len().saturating_mul(16) >= self.mark.len() {
            out.clear();
            out.extend((0..self.mark.len() as u32).filter(|&t| self.mark[t as usize] == stamp));
        } else {
            out.sort_unstable();
        }
    }
}

/// The end of a subset construction: letters with no successor (`u32::MAX` in `delta`)
/// lead to the empty subset, the rejecting sink (its row, if new, loops on itself); then
/// `accept` decides the other subsets.
fn finish(
    n_letters: u32,
    mut subsets: Subsets,
    mut delta: Vec<u32>,
    accept: impl Fn(&[u32]) -> bool,
    what: &str,
) -> Result<Dfa, Exceeded> {
    let k = n_letters as usize;
    if delta.contains(&u32::MAX) {
        let sink = match subsets.find(&[]) {
            Some(id) => id,
            None => subsets.insert(&[], what)?,
        };
        if sink as usize * k >= delta.len() {
            delta.resize(delta.len() + k, sink);
        }
        for d in delta.iter_mut() {
            if *d == u32::MAX {
                *d = sink;
            }
        }
    }
    let accepting = (0..subsets.len()).map(|i| !subsets.get(i).is_empty() && accept(subsets.get(i))).collect();
    Ok(Dfa { n_letters, initial: 0, accepting, delta })
}

/// Ordinary NFA acceptance: some member accepts.
pub fn determinize_nfa(nfa: &Nfa) -> Dfa {
    determinize(nfa, |s| s.iter().any(|&q| nfa.accepting[q as usize]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_nfa_for_third_last_letter() {
        // Words over {0,1} whose third-to-last letter is 1: 4 NFA states, 8 DFA states.
        let lists = vec![vec![(0, 0), (1, 0), (1, 1)], vec![(0, 2), (1, 2)], vec![(0, 3), (1, 3)], vec![]];
        let nfa = Nfa::from_lists(2, vec![0], vec![false, false, false, true], lists);
        let dfa = determinize_nfa(&nfa);
        assert_eq!(dfa.n_states(), 8);
        for w in 0..64u32 {
            for len in 0..6 {
                let word: Vec<u32> = (0..len).map(|i| (w >> i) & 1).collect();
                assert_eq!(dfa.accepts(word.iter().copied()), nfa.accepts(&word), "{word:?}");
            }
        }
    }

    /// NFAs for "the m-th letter from the end is 1" (about 2^m subsets, so batches go on
    /// two threads), with a jump at a random place, with and without an ε letter: however small each
    /// thread's share of a batch (down to one subset), the DFA is the one built with the
    /// default share.
    #[test]
    fn batches_cut_short_give_the_same_dfa() {
        let mut rng = crate::rng::Rng::new(11);
        for case in 0..6 {
            let m = 10 + case % 3;
            let n = m + 1;
            let eps = (case % 2 == 1).then_some(2u32);
            let k = if eps.is_some() { 3 } else { 2 };
            let mut lists: Vec<Vec<(u32, u32)>> = (0..n)
                .map(|q| match q {
                    0 => vec![(0, 0), (1, 0), (1, 1)],
                    q if q < m => vec![(0, q as u32 + 1), (1, q as u32 + 1)],
                    _ => vec![],
                })
                .collect();
            // A letter may also be jumped over at one place (an ε-move, or a move on
            // either letter two ahead).
            let at = 1 + rng.below(m - 2);
            match eps {
                Some(e) => lists[at].push((e, at as u32 + 1)),
                None => lists[at].push((rng.below(2) as u32, at as u32 + 2)),
            }
            for l in &mut lists {
                l.sort_unstable();
                l.dedup();
            }
            let accepting: Vec<bool> = (0..n).map(|q| q == m).collect();
            let nfa = Nfa::from_lists(k as u32, vec![0], accepting.clone(), lists);
            let accept = |s: &[u32]| s.iter().any(|&q| accepting[q as usize]);
            let want = subset_construction(&nfa, eps, accept, Limits::NONE).unwrap();
            assert!(want.n_states() > 2 * PARALLEL_FROM, "case {case}: {} subsets", want.n_states());
            for buffer in [1, 5, 64, 300, 1000, 3000, 10_000] {
                let got = subset_construction_buffered(&nfa, eps, accept, Limits::NONE, buffer).unwrap();
                assert_eq!(got, want, "case {case}, buffer {buffer}");
            }
        }
    }
}
