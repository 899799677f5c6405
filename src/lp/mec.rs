//! Maximal end components of the product MDP (without `stop`): the sets of states in
//! which some policy can stay forever. They are what makes the occupancy LP unbounded:
//! circulating inside an end component earns no reward and costs nothing.
//!
//! Standard refinement: take the SCCs of the graph of the allowed choices, forbid every
//! choice that can leave its SCC, repeat until stable. What remains allowed are the
//! internal choices of the MECs. Only an SCC that lost a choice can split again, so each
//! round decomposes those alone (a product's graph is mostly settled after the first).

use crate::product::{ProductMdp, START, STOP};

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
    // How many allowed choices each state has left: a state with none left is in no
    // MEC, and neither is a choice that can reach it.
    let mut live: Vec<u32> = (0..n as u32).map(|v| p.choices(v).filter(|&c| allowed[c]).count() as u32).collect();
    let (owner, pred_start, pred) = choices_into(p, &allowed);
    // The part of the current partition each state is in: the SCC it was last found in.
    let mut part = vec![0u32; n];
    let mut parts = 1u32;
    let mut tarjan = Tarjan::new(n);
    let mut todo: Vec<Vec<u32>> = vec![(0..n as u32).collect()];
    let mut dead: Vec<u32> = Vec::new();
    while let Some(set) = todo.pop() {
        tarjan.run(p, &allowed, &part, &set);
        for k in 0..tarjan.first.len() - 1 {
            let scc = &tarjan.members[tarjan.first[k] as usize..tarjan.first[k + 1] as usize];
            let id = parts;
            parts += 1;
            for &v in scc {
                part[v as usize] = id;
            }
            // Successors in earlier SCCs are already renumbered (Tarjan finds sinks first),
            // so a choice leaves this SCC exactly when a successor's part differs.
            let mut changed = false;
            for &v in scc {
                for c in p.choices(v) {
                    if allowed[c] && p.succs(c).any(|e| part[p.succ_target[e] as usize] != id) {
                        allowed[c] = false;
                        changed = true;
                        live[v as usize] -= 1;
                        if live[v as usize] == 0 {
                            dead.push(v);
                        }
                    }
                }
            }
            // A state with no choice left leaves the SCC, and so does every choice into
            // it, at once (else each round would peel one more state off a chain).
            while let Some(w) = dead.pop() {
                part[w as usize] = parts;
                parts += 1;
                for &c in &pred[pred_start[w as usize] as usize..pred_start[w as usize + 1] as usize] {
                    let u = owner[c as usize] as usize;
                    if allowed[c as usize] && part[u] == id {
                        allowed[c as usize] = false;
                        live[u] -= 1;
                        if live[u] == 0 {
                            dead.push(u as u32);
                        }
                    }
                }
            }
            // A single state keeps its self-loops whatever it lost: it cannot split.
            if changed {
                let rest: Vec<u32> = scc.iter().copied().filter(|&v| part[v as usize] == id).collect();
                if rest.len() > 1 {
                    todo.push(rest);
                }
            }
        }
    }
    // Number the MECs in order of their first state, for determinism.
    let mut mec_of = vec![NONE; n];
    let mut id_of_part = vec![NONE; parts as usize];
    let mut count = 0;
    for v in 0..n as u32 {
        if p.choices(v).any(|c| allowed[c]) {
            let id = &mut id_of_part[part[v as usize] as usize];
            if *id == NONE {
                *id = count;
                count += 1;
            }
            mec_of[v as usize] = *id;
        }
    }
    Mecs { mec_of, internal: allowed, count }
}

/// The state of each choice, and for each state the allowed choices that can reach it
/// (each once), in CSR form: `pred[pred_start[w]..pred_start[w + 1]]`.
fn choices_into(p: &ProductMdp, allowed: &[bool]) -> (Vec<u32>, Vec<u32>, Vec<u32>) {
    let n = p.n_states();
    let mut owner = vec![0u32; p.n_choices()];
    for v in 0..n as u32 {
        owner[p.choices(v)].fill(v);
    }
    // `last[w] == c`: `c` is already listed at `w` (a choice may reach a state twice).
    let mut last = vec![u32::MAX; n];
    let mut each = |f: &mut dyn FnMut(u32, usize)| {
        last.fill(u32::MAX);
        for c in (0..p.n_choices()).filter(|&c| allowed[c]) {
            for e in p.succs(c) {
                let w = p.succ_target[e] as usize;
                if last[w] != c as u32 {
                    last[w] = c as u32;
                    f(c as u32, w);
                }
            }
        }
    };
    let mut start = vec![0u32; n + 1];
    each(&mut |_, w| start[w + 1] += 1);
    for w in 0..n {
        start[w + 1] += start[w];
    }
    let mut fill = start.clone();
    let mut pred = vec![0u32; start[n] as usize];
    each(&mut |c, w| {
        pred[fill[w] as usize] = c;
        fill[w] += 1;
    });
    (owner, start, pred)
}

const UNSEEN: u32 = u32::MAX;

/// Tarjan's algorithm without recursion (a recursive one overflows the stack on big
/// grids), on the graph of the allowed choices restricted to one part. Its arrays are
/// sized for the whole product once and reset for the states of each run.
struct Tarjan {
    index: Vec<u32>,
    low: Vec<u32>,
    on_stack: Vec<bool>,
    stack: Vec<u32>,
    /// The call stack: (state, its choice being followed, the next successor of it).
    calls: Vec<(u32, usize, usize)>,
    /// The SCCs of the last run, sinks first: `members[first[k]..first[k + 1]]`.
    members: Vec<u32>,
    first: Vec<u32>,
}

impl Tarjan {
    fn new(n: usize) -> Tarjan {
        Tarjan {
            index: vec![UNSEEN; n],
            low: vec![0; n],
            on_stack: vec![false; n],
            stack: Vec::new(),
            calls: Vec::new(),
            members: Vec::new(),
            first: Vec::new(),
        }
    }

    /// The first allowed choice of `v` from `c` on (`choices.end` if none), and where
    /// its successors start.
    fn next_choice(p: &ProductMdp, allowed: &[bool], v: u32, mut c: usize) -> (usize, usize) {
        let end = p.choices(v).end;
        while c < end && !allowed[c] {
            c += 1;
        }
        (c, if c < end { p.succs(c).start } else { 0 })
    }

    /// The SCCs of `set` (all of one part) into `members` and `first`, sinks first.
    fn run(&mut self, p: &ProductMdp, allowed: &[bool], part: &[u32], set: &[u32]) {
        let mut counter = 0u32;
        self.members.clear();
        self.first.clear();
        self.first.push(0);
        for &root in set {
            if self.index[root as usize] != UNSEEN {
                continue;
            }
            self.visit(root, &mut counter, p, allowed);
            while let Some(&mut (v, ref mut c, ref mut e)) = self.calls.last_mut() {
                let vu = v as usize;
                let end = p.choices(v).end;
                if *c < end && *e == p.succs(*c).end {
                    (*c, *e) = Self::next_choice(p, allowed, v, *c + 1);
                }
                if *c < end {
                    let w = p.succ_target[*e] as usize;
                    *e += 1;
                    if part[w] != part[vu] {
                        continue;
                    }
                    if self.index[w] == UNSEEN {
                        self.visit(w as u32, &mut counter, p, allowed);
                    } else if self.on_stack[w] {
                        self.low[vu] = self.low[vu].min(self.index[w]);
                    }
                    continue;
                }
                self.calls.pop();
                if let Some(&(parent, _, _)) = self.calls.last() {
                    self.low[parent as usize] = self.low[parent as usize].min(self.low[vu]);
                }
                if self.low[vu] == self.index[vu] {
                    while let Some(w) = self.stack.pop() {
                        self.on_stack[w as usize] = false;
                        self.members.push(w);
                        if w == v {
                            break;
                        }
                    }
                    self.first.push(self.members.len() as u32);
                }
            }
        }
        for &v in set {
            self.index[v as usize] = UNSEEN;
        }
    }

    fn visit(&mut self, v: u32, counter: &mut u32, p: &ProductMdp, allowed: &[bool]) {
        self.index[v as usize] = *counter;
        self.low[v as usize] = *counter;
        *counter += 1;
        self.stack.push(v);
        self.on_stack[v as usize] = true;
        let (c, e) = Self::next_choice(p, allowed, v, p.choices(v).start);
        self.calls.push((v, c, e));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::product::ProductState;
    use crate::sparse::chain::{Chain, components};

    /// The plain refinement: every round takes the SCCs of the whole graph again.
    fn by_rounds(p: &ProductMdp) -> Mecs {
        let n = p.n_states();
        let mut allowed: Vec<bool> = p.choice_action.iter().map(|&a| a != STOP && a != START).collect();
        let mut scc;
        loop {
            let mut g = Chain::new();
            for v in 0..n as u32 {
                g.push_row(
                    p.choices(v).filter(|&c| allowed[c]).flat_map(|c| p.succs(c)).map(|e| (p.succ_target[e], 1.0)),
                );
            }
            scc = components(&g).comp_of;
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
        let mut mec_of = vec![NONE; n];
        let mut id_of_scc = vec![NONE; n];
        let mut count = 0;
        for v in 0..n {
            if p.choices(v as u32).any(|c| allowed[c]) {
                let id = &mut id_of_scc[scc[v] as usize];
                if *id == NONE {
                    *id = count;
                    count += 1;
                }
                mec_of[v] = *id;
            }
        }
        Mecs { mec_of, internal: allowed, count }
    }

    /// Random MDPs with a few sparse choices per state (so end components nest and
    /// split over several rounds): the same MECs, numbered the same, as the plain way.
    #[test]
    fn the_same_end_components_as_the_plain_refinement() {
        let mut rng = crate::rng::Rng::new(29);
        let mut rounds_seen = 0;
        for case in 0..400 {
            let n = 2 + rng.below(40);
            let states = (0..n as u32).map(|i| ProductState { mdp: i, task: 0, opaque: 0 }).collect();
            let mut p = ProductMdp::with_states(states);
            for _ in 0..n {
                for _ in 0..rng.below(4) {
                    let k = 1 + rng.below(3);
                    let mut ts: Vec<u32> = (0..k).map(|_| rng.below(n) as u32).collect();
                    ts.sort_unstable();
                    ts.dedup();
                    for &t in &ts {
                        p.succ_target.push(t);
                        p.succ_prob.push(1.0 / ts.len() as f64);
                    }
                    p.succ_start.push(p.succ_target.len() as u32);
                    p.choice_action.push(0);
                    p.task_reward.push(false);
                    p.opaque_reward.push(false);
                }
                p.succ_start.push(p.succ_target.len() as u32);
                p.choice_action.push(STOP);
                p.task_reward.push(false);
                p.opaque_reward.push(false);
                p.choice_start.push(p.choice_action.len() as u32);
            }
            let (a, b) = (decompose(&p), by_rounds(&p));
            assert_eq!((a.count, &a.mec_of, &a.internal), (b.count, &b.mec_of, &b.internal), "case {case}");
            rounds_seen += (a.count > 0) as usize;
        }
        assert!(rounds_seen > 50, "too few cases with an end component: {rounds_seen}");
    }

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
