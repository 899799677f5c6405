//! DFA minimization by partition refinement (Moore's algorithm: refine blocks by the
//! blocks of successors until stable), after discarding unreachable states. The result
//! is numbered canonically, in breadth-first order from the initial state with letters
//! in increasing order, so equal languages give identical [`Dfa`] values.

use super::Dfa;
use crate::hash::FxMap;

pub fn minimize(dfa: &Dfa) -> Dfa {
    let k = dfa.n_letters as usize;
    let reach = canonical_order(dfa);
    // Dense renumbering of reachable states.
    let states: Vec<u32> = reach;
    let mut local = vec![u32::MAX; dfa.n_states()];
    for (i, &q) in states.iter().enumerate() {
        local[q as usize] = i as u32;
    }
    let n = states.len();
    // The successor table in local numbers, built once rather than looked up through
    // two indirections in every round.
    let local_delta: Vec<u32> = states
        .iter()
        .flat_map(|&q| dfa.delta[q as usize * k..q as usize * k + k].iter().map(|&t| local[t as usize]))
        .collect();
    let succ = |i: usize, a: usize| local_delta[i * k + a];

    let mut block: Vec<u32> = states.iter().map(|&q| u32::from(dfa.accepting[q as usize])).collect();
    let mut n_blocks = {
        let mut seen = [false; 2];
        block.iter().for_each(|&b| seen[b as usize] = true);
        seen.iter().filter(|&&x| x).count()
    };
    let mut sig: FxMap<Vec<u32>, u32> = FxMap::default();
    let mut key: Vec<u32> = Vec::with_capacity(k + 1);
    loop {
        sig.clear();
        let mut next = vec![0u32; n];
        for i in 0..n {
            key.clear();
            key.push(block[i]);
            key.extend(local_delta[i * k..i * k + k].iter().map(|&t| block[t as usize]));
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
        block = next;
        if count == n_blocks {
            break;
        }
        n_blocks = count;
    }

    // Quotient, then canonical numbering.
    let mut rep = vec![u32::MAX; n_blocks];
    for i in 0..n {
        if rep[block[i] as usize] == u32::MAX {
            rep[block[i] as usize] = i as u32;
        }
    }
    let quotient = Dfa {
        n_letters: dfa.n_letters,
        initial: block[local[dfa.initial as usize] as usize],
        accepting: rep.iter().map(|&i| dfa.accepting[states[i as usize] as usize]).collect(),
        delta: rep
            .iter()
            .flat_map(|&i| (0..k).map(|a| block[succ(i as usize, a) as usize]).collect::<Vec<_>>())
            .collect(),
    };
    renumber(&quotient)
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

/// Renumbers the reachable part in canonical breadth-first order.
pub fn renumber(dfa: &Dfa) -> Dfa {
    let k = dfa.n_letters as usize;
    let order = canonical_order(dfa);
    let mut new_id = vec![u32::MAX; dfa.n_states()];
    for (i, &q) in order.iter().enumerate() {
        new_id[q as usize] = i as u32;
    }
    Dfa {
        n_letters: dfa.n_letters,
        initial: 0,
        accepting: order.iter().map(|&q| dfa.accepting[q as usize]).collect(),
        delta: order
            .iter()
            .flat_map(|&q| (0..k).map(|a| new_id[dfa.delta[q as usize * k + a] as usize]).collect::<Vec<_>>())
            .collect(),
    }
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
}
