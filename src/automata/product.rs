//! The synchronous product (intersection) of two NFAs over one alphabet, reachable part
//! only. Accepts the intersection of the two languages.

use super::Nfa;
use crate::hash::FxMap;

/// Pairs of states met so far, numbered densely, with the initial pairs.
struct Pairs {
    index: FxMap<(u32, u32), u32>,
    pairs: Vec<(u32, u32)>,
    initial: Vec<u32>,
}

impl Pairs {
    fn new(a: &Nfa, b: &Nfa) -> Pairs {
        assert_eq!(a.n_letters, b.n_letters, "intersect: alphabets differ");
        let mut p = Pairs { index: FxMap::default(), pairs: Vec::new(), initial: Vec::new() };
        for &x in &a.initial {
            for &y in &b.initial {
                let i = p.id((x, y));
                p.initial.push(i);
            }
        }
        p
    }
    fn id(&mut self, p: (u32, u32)) -> u32 {
        let pairs = &mut self.pairs;
        *self.index.entry(p).or_insert_with(|| {
            pairs.push(p);
            (pairs.len() - 1) as u32
        })
    }
    /// The NFA on the pairs, accepting where both sides accept.
    fn finish(self, a: &Nfa, b: &Nfa, lists: Vec<Vec<(u32, u32)>>) -> Nfa {
        let accepting = self.pairs.iter().map(|&(x, y)| a.accepting[x as usize] && b.accepting[y as usize]).collect();
        Nfa::from_lists(a.n_letters, self.initial, accepting, lists)
    }
}

pub fn intersect(a: &Nfa, b: &Nfa) -> Nfa {
    let mut ps = Pairs::new(a, b);
    let mut lists: Vec<Vec<(u32, u32)>> = Vec::new();
    let mut i = 0;
    while i < ps.pairs.len() {
        let (x, y) = ps.pairs[i];
        let (ex, ey) = (a.edges(x), b.edges(y));
        let mut out = Vec::new();
        // Both edge lists are sorted by letter: merge them.
        let (mut p, mut q) = (0, 0);
        while p < ex.len() && q < ey.len() {
            let (la, lb) = (ex[p].0, ey[q].0);
            if la < lb {
                p += 1;
            } else if lb < la {
                q += 1;
            } else {
                let pe = ex[p..].iter().take_while(|e| e.0 == la).count();
                let qe = ey[q..].iter().take_while(|e| e.0 == la).count();
                for e1 in &ex[p..p + pe] {
                    for e2 in &ey[q..q + qe] {
                        out.push((la, ps.id((e1.1, e2.1))));
                    }
                }
                p += pe;
                q += qe;
            }
        }
        lists.push(out);
        i += 1;
    }
    ps.finish(a, b, lists)
}

/// The intersection of two NFAs whose letter `eps` is the empty word: the letters other
/// than `eps` move both sides together, an `eps` edge of either side moves that side
/// alone (and stays an `eps` edge). Accepts the intersection of the two languages, ε
/// erased. For cross-checks only (the pipeline never builds pairs).
pub fn intersect_with_epsilon(a: &Nfa, b: &Nfa, eps: u32) -> Nfa {
    let mut ps = Pairs::new(a, b);
    let mut lists: Vec<Vec<(u32, u32)>> = Vec::new();
    let mut i = 0;
    while i < ps.pairs.len() {
        let (x, y) = ps.pairs[i];
        let mut out = Vec::new();
        for &(la, tx) in a.edges(x) {
            if la == eps {
                out.push((eps, ps.id((tx, y))));
                continue;
            }
            for &(lb, ty) in b.edges(y) {
                if lb == la {
                    out.push((la, ps.id((tx, ty))));
                }
            }
        }
        for &(lb, ty) in b.edges(y) {
            if lb == eps {
                out.push((eps, ps.id((x, ty))));
            }
        }
        lists.push(out);
        i += 1;
    }
    ps.finish(a, b, lists)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intersection_accepts_both_languages_only() {
        // a: even number of 1s; b: ends with 0.
        let a = Nfa::from_lists(2, vec![0], vec![true, false], vec![vec![(0, 0), (1, 1)], vec![(0, 1), (1, 0)]]);
        let b = Nfa::from_lists(2, vec![0], vec![false, true], vec![vec![(0, 1), (1, 0)], vec![(0, 1), (1, 0)]]);
        let c = intersect(&a, &b);
        for w in 0..32u32 {
            for len in 0..5 {
                let word: Vec<u32> = (0..len).map(|i| (w >> i) & 1).collect();
                assert_eq!(c.accepts(&word), a.accepts(&word) && b.accepts(&word));
            }
        }
    }
}
