//! DFA minimization by partition refinement (Moore's algorithm: refine blocks by the
//! blocks of successors until stable), after discarding unreachable states. The result
//! is numbered canonically, in breadth-first order from the initial state with letters
//! in increasing order, so equal languages give identical [`Dfa`] values.

use super::{Dfa, SparseDfa};
use crate::hash::FxMap;

pub fn minimize(dfa: &Dfa) -> Dfa {
    minimize_sparse(dfa).to_dense()
}

/// [`minimize`], its rows listing only the letters that do not lead to the sink.
pub fn minimize_sparse(dfa: &Dfa) -> SparseDfa {
    let k = dfa.n_letters as usize;
    let states = canonical_order(dfa);
    // Dense renumbering of reachable states.
    let mut local = vec![u32::MAX; dfa.n_states()];
    for (i, &q) in states.iter().enumerate() {
        local[q as usize] = i as u32;
    }
    let n = states.len();
    // The opaque-observation DFA is mostly its rejecting sink: a subset has successors
    // on a few of the letters. So each state's row is kept as the `(letter, target)`
    // pairs whose target is not the sink (a rejecting state that loops on every letter),
    // and a round costs the DFA's other transitions, not states × letters.
    let sink = (0..n).find(|&i| {
        let q = states[i] as usize;
        !dfa.accepting[q] && dfa.delta[q * k..q * k + k].iter().all(|&t| t as usize == q)
    });
    let sink_local = sink.map_or(u32::MAX, |z| z as u32);
    let mut row_start = Vec::with_capacity(n + 1);
    let mut row: Vec<(u32, u32)> = Vec::new();
    row_start.push(0usize);
    for &q in &states {
        let q = q as usize;
        for (a, &t) in dfa.delta[q * k..q * k + k].iter().enumerate() {
            let t = local[t as usize];
            if t != sink_local {
                row.push((a as u32, t));
            }
        }
        row_start.push(row.len());
    }

    let mut block: Vec<u32> = states.iter().map(|&q| u32::from(dfa.accepting[q as usize])).collect();
    let mut n_blocks = {
        let mut seen = [false; 2];
        block.iter().for_each(|&b| seen[b as usize] = true);
        seen.iter().filter(|&&x| x).count()
    };
    let mut sig: FxMap<Vec<u32>, u32> = FxMap::default();
    let mut key: Vec<u32> = Vec::new();
    let mut next = vec![0u32; n];
    loop {
        sig.clear();
        // Moore's round: a state's key is its block and its successors' blocks. Letters
        // into the sink's block are left out of the key (as the sink's own are), so two
        // keys are equal exactly when the full rows of blocks are.
        let sink_block = sink.map_or(u32::MAX, |z| block[z]);
        for i in 0..n {
            key.clear();
            key.push(block[i]);
            for &(a, t) in &row[row_start[i]..row_start[i + 1]] {
                let b = block[t as usize];
                if b != sink_block {
                    key.push(a);
                    key.push(b);
                }
            }
            // A key is copied into the map only when it is new (most are not).
            next[i] = match sig.get(&key) {
                Some(&b) => b,
                None => {
                    let fresh = sig.len() as u32;
                    sig.insert(key.clone(), fresh);
                    fresh
                }
            };
        }
        let count = sig.len();
        std::mem::swap(&mut block, &mut next);
        if count == n_blocks {
            break;
        }
        n_blocks = count;
    }
    // The quotient, numbered canonically as it is built: blocks in breadth-first order
    // from the initial state's, letters increasing, each read off its first member's
    // row. The letters a row leaves out lead to the sink's block, met at the first one.
    let mut rep = vec![u32::MAX; n_blocks];
    for i in 0..n {
        if rep[block[i] as usize] == u32::MAX {
            rep[block[i] as usize] = i as u32;
        }
    }
    // Without a sink state, states that reject everything may still make up a block
    // that loops on every letter: the quotient's sink (every row lists every letter).
    let loops = |b: u32| {
        let r = rep[b as usize] as usize;
        let row = &row[row_start[r]..row_start[r + 1]];
        row.len() == k && row.iter().all(|&(_, t)| block[t as usize] == b)
    };
    let sink_block = match sink {
        Some(z) => block[z],
        None => (0..n_blocks as u32)
            .find(|&b| !dfa.accepting[states[rep[b as usize] as usize] as usize] && loops(b))
            .unwrap_or(u32::MAX),
    };
    let mut new_id = vec![u32::MAX; n_blocks];
    let first = block[local[dfa.initial as usize] as usize];
    new_id[first as usize] = 0;
    let mut order = vec![first];
    let mut meet = |b: u32, order: &mut Vec<u32>| {
        if new_id[b as usize] == u32::MAX {
            new_id[b as usize] = order.len() as u32;
            order.push(b);
        }
    };
    let mut i = 0;
    while i < order.len() {
        let r = rep[order[i] as usize] as usize;
        let mut expected = 0;
        for &(a, t) in &row[row_start[r]..row_start[r + 1]] {
            if a > expected {
                meet(sink_block, &mut order);
            }
            meet(block[t as usize], &mut order);
            expected = a + 1;
        }
        if (expected as usize) < k {
            meet(sink_block, &mut order);
        }
        i += 1;
    }
    let mut out = SparseDfa::from_rows(
        dfa.n_letters,
        0,
        order.iter().map(|&b| dfa.accepting[states[rep[b as usize] as usize] as usize]).collect(),
        if sink_block == u32::MAX { u32::MAX } else { new_id[sink_block as usize] },
        &[],
    );
    for &b in &order {
        let r = rep[b as usize] as usize;
        out.push_row(
            row[row_start[r]..row_start[r + 1]]
                .iter()
                .map(|&(a, t)| (a, block[t as usize]))
                .filter(|&(_, b)| b != sink_block)
                .map(|(a, b)| (a, new_id[b as usize])),
        );
    }
    out
}

/// Reachable states of `dfa` in breadth-first order (letters ascending).
fn canonical_order(dfa: &Dfa) -> Vec<u32> {
    let k = dfa.n_letters as usize;
    let mut seen = vec![false; dfa.n_states()];
    let mut order = vec![dfa.initial];
    seen[dfa.initial as usize] = true;
    let mut i = 0;
    while i < order.len() {
        let q = order[i] as usize;
        for a in 0..k {
            let t = dfa.delta[q * k + a];
            if !seen[t as usize] {
                seen[t as usize] = true;
                order.push(t);
            }
        }
        i += 1;
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn merges_equivalent_states_and_drops_unreachable_ones() {
        // Language "contains a 1" written with 4 states: 0 -> {0,1}; 1 and 2 equivalent
        // accepting states; 3 unreachable.
        let dfa = Dfa {
            n_letters: 2,
            initial: 0,
            accepting: vec![false, true, true, false],
            delta: vec![0, 1, 2, 1, 2, 2, 3, 3],
        };
        let m = minimize(&dfa);
        assert_eq!(m, Dfa { n_letters: 2, initial: 0, accepting: vec![false, true], delta: vec![0, 1, 1, 1] });
    }

    /// Moore's rounds on the full table, then the breadth-first numbering: what
    /// [`minimize`] computes with its sparse rows.
    fn dense_reference(dfa: &Dfa) -> Dfa {
        let k = dfa.n_letters as usize;
        let n = dfa.n_states();
        let mut block: Vec<u32> = dfa.accepting.iter().map(|&a| a as u32).collect();
        let mut count = 0;
        loop {
            let mut ids: FxMap<Vec<u32>, u32> = FxMap::default();
            let next: Vec<u32> = (0..n)
                .map(|i| {
                    let key: Vec<u32> =
                        std::iter::once(block[i]).chain((0..k).map(|a| block[dfa.delta[i * k + a] as usize])).collect();
                    let fresh = ids.len() as u32;
                    *ids.entry(key).or_insert(fresh)
                })
                .collect();
            block = next;
            if ids.len() == count {
                break;
            }
            count = ids.len();
        }
        let mut rep = vec![u32::MAX; count];
        (0..n).rev().for_each(|i| rep[block[i] as usize] = i as u32);
        let (mut id, mut order) = (vec![u32::MAX; count], vec![block[dfa.initial as usize]]);
        id[order[0] as usize] = 0;
        let mut delta = Vec::new();
        let mut i = 0;
        while i < order.len() {
            let q = rep[order[i] as usize] as usize;
            for a in 0..k {
                let b = block[dfa.delta[q * k + a] as usize] as usize;
                if id[b] == u32::MAX {
                    id[b] = order.len() as u32;
                    order.push(b as u32);
                }
                delta.push(id[b]);
            }
            i += 1;
        }
        let accepting = order.iter().map(|&b| dfa.accepting[rep[b as usize] as usize]).collect();
        Dfa { n_letters: dfa.n_letters, initial: 0, accepting, delta }
    }

    /// Random DFAs that are mostly their rejecting sink (as opaque-observation DFAs are),
    /// some with states that reject everything without being the sink, and some with no
    /// sink at all: the sparse rounds give the dense rounds' DFA, state for state.
    #[test]
    fn sparse_rows_give_the_dense_result() {
        let mut rng = crate::rng::Rng::new(7);
        for case in 0..300 {
            let n = 2 + rng.below(40);
            let k = 1 + rng.below(12);
            let with_sink = case % 3 != 0;
            let sink = n - 1;
            let mut delta = Vec::with_capacity(n * k);
            for q in 0..n {
                for _ in 0..k {
                    let t = if with_sink && (q == sink || rng.below(4) != 0) { sink } else { rng.below(n) };
                    delta.push(t as u32);
                }
            }
            let accepting: Vec<bool> = (0..n).map(|q| !(with_sink && q == sink) && rng.below(3) == 0).collect();
            let dfa = Dfa { n_letters: k as u32, initial: rng.below(n) as u32, accepting, delta };
            let m = minimize(&dfa);
            assert_eq!(m, dense_reference(&dfa), "case {case}");
            assert!(m.n_states() <= dfa.n_states());
            // The sparse form: rows in increasing letters, none of them to the sink, which
            // loops and rejects (and exists exactly when a rejecting state loops).
            let s = minimize_sparse(&dfa);
            let loops = |q: u32| !m.accepting[q as usize] && (0..m.n_letters).all(|a| m.next(q, a) == q);
            match (0..m.n_states() as u32).find(|&q| loops(q)) {
                Some(z) => assert_eq!(s.sink, z, "case {case}"),
                None => assert_eq!(s.sink, u32::MAX, "case {case}"),
            }
            for q in 0..s.n_states() as u32 {
                let r = s.row(q);
                assert!(r.windows(2).all(|w| w[0].0 < w[1].0) && r.iter().all(|e| e.1 != s.sink), "case {case}");
                // Its moves: each target at the first letter that reaches it, as a walk
                // over every letter (but the skipped one) meets them.
                for skip in [None, Some(0), Some(m.n_letters - 1)] {
                    let mut want: Vec<(u32, u32)> = Vec::new();
                    for a in (0..m.n_letters).filter(|&a| Some(a) != skip) {
                        let t = m.next(q, a);
                        if t != s.sink || !want.iter().any(|e| e.1 == t) {
                            want.push((a, t));
                        }
                    }
                    let mut got = Vec::new();
                    s.each_move(q, skip, |a, t| got.push((a, t)));
                    assert_eq!(got, want, "case {case}, state {q}, skip {skip:?}");
                }
            }
        }
    }
}
