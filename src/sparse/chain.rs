//! Markov chains that every run leaves (the mass missing from a row stops the run):
//! expected total rewards `h = r + P h` and expected visits `x = b + Pᵀ x`.
//!
//! Both are solved one strongly connected component at a time, rewards from the sinks
//! back and visits from the sources on, so each solve only sees its own component: a
//! component of one state is a division, a larger one a sparse LU ([`super::lu`]). This
//! is what the policy evaluator, the occupancy of a policy and every policy-iteration
//! step run on, so the components come from an iterative Tarjan over the CSR arrays,
//! with no graph built.

use super::lu::{DENSE, Factor};
use std::ops::Range;

/// A sub-stochastic matrix in CSR form: row `u` is `target/prob[start[u]..start[u+1]]`.
#[derive(Clone, Debug, Default)]
pub struct Chain {
    pub start: Vec<u32>,
    pub target: Vec<u32>,
    pub prob: Vec<f64>,
}

/// A row sum at least this close to 1 inside a component means the runs never leave.
const CLOSED: f64 = 1e-12;

impl Chain {
    pub fn new() -> Self {
        Chain { start: vec![0], target: Vec::new(), prob: Vec::new() }
    }
    /// Appends the next row (entries with probability 0 are left out).
    pub fn push_row(&mut self, entries: impl IntoIterator<Item = (u32, f64)>) {
        for (t, p) in entries {
            if p != 0.0 {
                self.target.push(t);
                self.prob.push(p);
            }
        }
        self.start.push(self.target.len() as u32);
    }
    pub fn n(&self) -> usize {
        self.start.len() - 1
    }
    pub fn row(&self, u: usize) -> Range<usize> {
        self.start[u] as usize..self.start[u + 1] as usize
    }
    /// The moves between different components (`comp_of`), reversed: row `t` lists
    /// `(u, prob)` for each move `u → t` into `t` from another component, by `u`. All
    /// that the visits read of the moves into a component (those inside it are its
    /// own rows), in a fraction of the full transpose.
    fn transpose_across(&self, comp_of: &[u32]) -> Chain {
        let n = self.n();
        let across = |u: usize, e: usize| comp_of[u] != comp_of[self.target[e] as usize];
        let mut count = vec![0u32; n + 1];
        for u in 0..n {
            for e in self.row(u).filter(|&e| across(u, e)) {
                count[self.target[e] as usize + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut next = count.clone();
        let mut target = vec![0u32; count[n] as usize];
        let mut prob = vec![0.0; count[n] as usize];
        for u in 0..n {
            for e in self.row(u).filter(|&e| across(u, e)) {
                let t = self.target[e] as usize;
                let k = next[t] as usize;
                next[t] += 1;
                target[k] = u as u32;
                prob[k] = self.prob[e];
            }
        }
        Chain { start: count, target, prob }
    }
}

/// Strongly connected components, listed sinks first (every edge leaving a component
/// goes to one listed before it): `members[first[k]..first[k+1]]` is component `k`.
pub struct Components {
    pub comp_of: Vec<u32>,
    pub members: Vec<u32>,
    pub first: Vec<u32>,
}

impl Components {
    pub fn count(&self) -> usize {
        self.first.len() - 1
    }
    pub fn of(&self, k: usize) -> &[u32] {
        &self.members[self.first[k] as usize..self.first[k + 1] as usize]
    }
}

/// Tarjan's algorithm without recursion.
pub fn components(c: &Chain) -> Components {
    const UNSEEN: u32 = u32::MAX;
    let n = c.n();
    let mut index = vec![UNSEEN; n];
    let mut low = vec![0u32; n];
    let mut on_stack = vec![false; n];
    let mut stack: Vec<u32> = Vec::new();
    let mut comp_of = vec![0u32; n];
    let mut members = Vec::with_capacity(n);
    let mut first = vec![0u32];
    // The call stack: (state, next edge to look at).
    let mut calls: Vec<(u32, usize)> = Vec::new();
    let mut counter = 0u32;
    for root in 0..n as u32 {
        if index[root as usize] != UNSEEN {
            continue;
        }
        calls.push((root, c.start[root as usize] as usize));
        index[root as usize] = counter;
        low[root as usize] = counter;
        counter += 1;
        stack.push(root);
        on_stack[root as usize] = true;
        while let Some(&mut (v, ref mut e)) = calls.last_mut() {
            let vu = v as usize;
            if *e < c.start[vu + 1] as usize {
                let w = c.target[*e] as usize;
                *e += 1;
                if index[w] == UNSEEN {
                    index[w] = counter;
                    low[w] = counter;
                    counter += 1;
                    stack.push(w as u32);
                    on_stack[w] = true;
                    calls.push((w as u32, c.start[w] as usize));
                } else if on_stack[w] {
                    low[vu] = low[vu].min(index[w]);
                }
                continue;
            }
            calls.pop();
            if let Some(&(parent, _)) = calls.last() {
                low[parent as usize] = low[parent as usize].min(low[vu]);
            }
            if low[vu] == index[vu] {
                let k = first.len() as u32 - 1;
                // Pop down to `v`, which is on the stack.
                while let Some(w) = stack.pop() {
                    on_stack[w as usize] = false;
                    comp_of[w as usize] = k;
                    members.push(w);
                    if w == v {
                        break;
                    }
                }
                first.push(members.len() as u32);
            }
        }
    }
    Components { comp_of, members, first }
}

/// Local numbering of one component's states, reset after each use.
struct Local {
    id: Vec<u32>,
}

impl Local {
    fn enter(&mut self, members: &[u32]) {
        for (a, &u) in members.iter().enumerate() {
            self.id[u as usize] = a as u32;
        }
    }
    fn leave(&mut self, members: &[u32]) {
        for &u in members {
            self.id[u as usize] = u32::MAX;
        }
    }
    fn get(&self, u: u32) -> Option<usize> {
        let a = self.id[u as usize];
        (a != u32::MAX).then_some(a as usize)
    }
}

fn never_stops() -> String {
    "the policy does not stop with probability 1 (a closed cycle never takes the stop action)".into()
}

/// Above this many states (where the dense elimination stops), a component without a
/// cached factorization is solved by
/// the certified iterative method first ([`super::krylov`]): the LU of a lattice-like
/// component fills in nearly densely.
pub const ITERATIVE: usize = DENSE;

/// `(I − Q) x = b` (or the transpose) for one component, each vector of `rhs` in place.
fn solve_component(q: &[Vec<(usize, f64)>], transpose: bool, rhs: &mut [Vec<f64>]) -> Result<(), String> {
    if q.len() > ITERATIVE {
        if super::krylov::solve(q, transpose, rhs) {
            return Ok(());
        }
        refused(q.len());
    }
    super::lu::solve(q, transpose, rhs)
}

fn refused(states: usize) {
    if std::env::var_os("OPQ_LP_TRACE").is_some() {
        crate::say!("solve: the iterative answer on {states} states is not certified: sparse LU");
    }
}

/// The bound on `‖A⁻¹‖∞` of each large component (above [`ITERATIVE`]) of a chain,
/// computed by whichever of its two sweeps comes to the component first.
struct Norms {
    /// `(component, bound)`, by component.
    of: Vec<(u32, std::sync::OnceLock<Option<f64>>)>,
}

impl Norms {
    fn new(comps: &Components) -> Norms {
        let of = (0..comps.count() as u32)
            .filter(|&k| comps.of(k as usize).len() > ITERATIVE)
            .map(|k| (k, std::sync::OnceLock::new()))
            .collect();
        Norms { of }
    }

    fn get(&self, k: usize) -> Option<&std::sync::OnceLock<Option<f64>>> {
        let i = self.of.binary_search_by_key(&(k as u32), |p| p.0).ok()?;
        Some(&self.of[i].1)
    }
}

/// [`solve_component`] sharing the bound on `‖A⁻¹‖∞` through `norm`.
fn solve_sharing(
    q: &[Vec<(usize, f64)>],
    transpose: bool,
    rhs: &mut [Vec<f64>],
    norm: Option<&std::sync::OnceLock<Option<f64>>>,
) -> Result<(), String> {
    let Some(norm) = norm.filter(|_| q.len() > ITERATIVE) else {
        return solve_component(q, transpose, rhs);
    };
    if super::krylov::solve_sharing(q, transpose, rhs, norm) {
        return Ok(());
    }
    refused(q.len());
    super::lu::solve(q, transpose, rhs)
}

/// The values `h` and the visits `x` of one chain, by state.
pub type ValuesAndVisits<const K: usize> = (Vec<[f64; K]>, Vec<[f64; 1]>);

/// The expected total rewards `h = r + P h` ([`values`]) and the expected visits
/// `x = b + Pᵀ x` ([`visits`]) of one chain, the same bit for bit as those two (the
/// rewards `r(u)` asked for once per state, so they need not be listed): one
/// decomposition, then the two sweeps side by side, each on its own thread (they read
/// the chain only), sharing the bound on `‖A⁻¹‖∞` of each large component. The values'
/// failure is reported first, as when they are solved first.
pub fn values_and_visits<const K: usize>(
    c: &Chain,
    r: &dyn Fn(usize) -> [f64; K],
    b: &[[f64; 1]],
) -> Result<ValuesAndVisits<K>, String> {
    let comps = components(c);
    let norms = Norms::new(&comps);
    let (h, x) = crate::parallel::join(
        || values_in(c, r, &comps, None, None, None, Some(&norms)),
        || visits_in(c, b, &comps, Some(&norms)),
    );
    Ok((h?, x?))
}

/// Expected total rewards `h = r + P h` for `K` reward vectors at once. Fails if some
/// component is closed (its runs never stop).
pub fn values<const K: usize>(c: &Chain, r: &[[f64; K]]) -> Result<Vec<[f64; K]>, String> {
    values_after(c, r, None, None, None)
}

/// What warm-started evaluations ([`values_after`] with `warm`) keep per state from one
/// policy-iteration round to the next, and the errors they prove. A large component is
/// solved iteratively from the earlier values ([`super::krylov::solve_warm`]), its error
/// bounded; the error of a value is its own component's plus the largest carried by a
/// successor outside it (the chain leaks, so `(I − Q)⁻¹` times the moves out of a
/// component sums to at most 1 per row: errors coming in do not grow). Components solved
/// directly (one state, the dense elimination, the sparse LU where the iterative answer
/// is refused) add nothing, as in [`values`].
#[derive(Clone)]
pub struct Warm<const K: usize> {
    /// The last `τ̃` (expected time to leave) of each state's component, the start of
    /// the next `‖A⁻¹‖∞` bound.
    tau: Vec<f64>,
    /// The error of each state's own component solve.
    own: Vec<[f64; K]>,
    /// The proven error of each value, against the exact values of the chain.
    pub err: Vec<[f64; K]>,
    /// The error each iterative solve aims at, relative to `max(1, ‖x‖∞)`.
    target: f64,
    /// Where a solve without earlier values starts (empty: from 0), such as the values
    /// of another policy on the same chain's states.
    pub start: Vec<[f64; K]>,
}

impl<const K: usize> Warm<K> {
    pub fn new(n: usize, target: f64) -> Self {
        Warm { tau: vec![0.0; n], own: vec![[0.0; K]; n], err: vec![[0.0; K]; n], target, start: Vec::new() }
    }
}

/// Factorizations of large components, kept from one solve to the next: policy
/// iteration solves chains that differ in a few rows, and a component whose members
/// and rows are the same has the same matrix. Rows are named by the caller (a policy's
/// choice per state); an entry not met in a solve is dropped after it.
#[derive(Default)]
pub struct Factors {
    /// By the component's smallest member.
    entries: crate::hash::FxMap<u32, Cached>,
    generation: u32,
}

struct Cached {
    /// Sorted; the factorization numbers the component in this order.
    members: Vec<u32>,
    rows: Vec<u32>,
    factor: Factor,
    used: u32,
}

/// What [`values_after`] may reuse: the values of an earlier solve and which rows
/// (with their rewards) have changed since.
pub struct Earlier<'a, const K: usize> {
    pub values: &'a [[f64; K]],
    pub changed: &'a [bool],
}

/// [`values`], reusing an earlier solve: a component whose rows are unchanged and whose
/// successors' values did not move keeps its values (they solve the same equations),
/// so a policy-iteration round only pays for the part of the chain its switches reach.
/// With `factors`, the factorizations of large components are looked up first
/// (`row_of[u]` names state `u`'s row); with `warm`, only where the iterative answer is
/// refused.
pub fn values_after<const K: usize>(
    c: &Chain,
    r: &[[f64; K]],
    earlier: Option<Earlier<'_, K>>,
    factors: Option<(&mut Factors, &[u32])>,
    warm: Option<&mut Warm<K>>,
) -> Result<Vec<[f64; K]>, String> {
    values_in(c, &|u| r[u], &components(c), earlier, factors, warm, None)
}

/// [`values_after`] on the components `comps` of `c`, sharing the large ones' `norms`
/// (then without `earlier`, `factors` or `warm`), the rewards `r(u)` asked for once
/// per state.
fn values_in<const K: usize>(
    c: &Chain,
    r: &dyn Fn(usize) -> [f64; K],
    comps: &Components,
    earlier: Option<Earlier<'_, K>>,
    mut factors: Option<(&mut Factors, &[u32])>,
    mut warm: Option<&mut Warm<K>>,
    norms: Option<&Norms>,
) -> Result<Vec<[f64; K]>, String> {
    if let Some((f, _)) = &mut factors {
        f.generation += 1;
    }
    let n = c.n();
    let mut h = vec![[0.0f64; K]; n];
    let mut local = Local { id: vec![u32::MAX; n] };
    // Whether each solved state's value differs from the earlier one.
    let mut moved = vec![true; n];
    for k in 0..comps.count() {
        let mem = comps.of(k);
        // The largest error carried into this component from outside.
        let inherited = warm.as_deref().map(|wm| {
            let mut most = [0.0f64; K];
            for &u in mem {
                for x in c.row(u as usize) {
                    let t = c.target[x] as usize;
                    if comps.comp_of[t] != k as u32 {
                        (0..K).for_each(|j| most[j] = most[j].max(wm.err[t][j]));
                    }
                }
            }
            most
        });
        // Each member's error: its own solve's plus what comes in.
        let settle_err = |wm: &mut Option<&mut Warm<K>>| {
            if let (Some(wm), Some(inh)) = (wm.as_deref_mut(), inherited) {
                for &u in mem {
                    let u = u as usize;
                    (0..K).for_each(|j| wm.err[u][j] = wm.own[u][j] + inh[j]);
                }
            }
        };
        let set_own = |wm: &mut Option<&mut Warm<K>>, own: &[f64]| {
            if let Some(wm) = wm.as_deref_mut() {
                for &u in mem {
                    (0..K).for_each(|j| wm.own[u as usize][j] = own[j]);
                }
            }
        };
        if let Some(e) = &earlier {
            let clean = mem.iter().all(|&u| {
                !e.changed[u as usize]
                    && c.row(u as usize)
                        .all(|x| comps.comp_of[c.target[x] as usize] == k as u32 || !moved[c.target[x] as usize])
            });
            if clean {
                for &u in mem {
                    h[u as usize] = e.values[u as usize];
                    moved[u as usize] = false;
                }
                if let Some((f, _)) = &mut factors
                    && let Some(entry) = mem.iter().min().and_then(|m| f.entries.get_mut(m))
                {
                    entry.used = f.generation;
                }
                settle_err(&mut warm);
                continue;
            }
        }
        let mark = |h: &[[f64; K]], moved: &mut [bool]| {
            if let Some(e) = &earlier {
                for &u in mem {
                    moved[u as usize] = h[u as usize] != e.values[u as usize];
                }
            }
        };
        if let [u] = *mem {
            let u = u as usize;
            let (mut acc, mut stay) = (r(u), 0.0);
            for e in c.row(u) {
                let t = c.target[e] as usize;
                if t == u {
                    stay += c.prob[e];
                } else {
                    (0..K).for_each(|j| acc[j] += c.prob[e] * h[t][j]);
                }
            }
            if stay >= 1.0 - CLOSED {
                return Err(never_stops());
            }
            h[u] = acc.map(|a| a / (1.0 - stay));
            mark(&h, &mut moved);
            set_own(&mut warm, &[0.0; K]);
            settle_err(&mut warm);
            continue;
        }
        // A large component with a cache: numbered in sorted order, factorization looked up.
        let cached = match &factors {
            Some((f, row_of)) if mem.len() > DENSE => {
                let mut sorted = mem.to_vec();
                sorted.sort_unstable();
                let rows: Vec<u32> = sorted.iter().map(|&u| row_of[u as usize]).collect();
                let hit = f.entries.get(&sorted[0]).is_some_and(|e| e.members == sorted && e.rows == rows);
                Some((sorted, rows, hit))
            }
            _ => None,
        };
        let order: &[u32] = cached.as_ref().map_or(mem, |c| &c.0);
        // A warm evaluation solves iteratively even where a factorization is cached, so
        // its answer depends on the chain and the rewards only, never on which solves
        // came before (the LU's answer would differ in the last bits).
        let hit = warm.is_none() && cached.as_ref().is_some_and(|c| c.2);
        local.enter(order);
        let mut q: Vec<Vec<(usize, f64)>> = vec![Vec::new(); if hit { 0 } else { order.len() }];
        let mut rhs: Vec<Vec<f64>> = vec![vec![0.0; order.len()]; K];
        let mut leaks = false;
        for (a, &u) in order.iter().enumerate() {
            let mut inside = 0.0;
            let ru = r(u as usize);
            (0..K).for_each(|j| rhs[j][a] = ru[j]);
            for e in c.row(u as usize) {
                let t = c.target[e];
                match local.get(t) {
                    Some(b) => {
                        if !hit {
                            q[a].push((b, c.prob[e]));
                        }
                        inside += c.prob[e];
                    }
                    None => (0..K).for_each(|j| rhs[j][a] += c.prob[e] * h[t as usize][j]),
                }
            }
            leaks |= inside < 1.0 - CLOSED;
        }
        local.leave(order);
        if !leaks {
            return Err(never_stops());
        }
        let mut solved = false;
        if let Some(wm) = warm.as_deref_mut()
            && order.len() > ITERATIVE
            && !hit
        {
            let start: Vec<Vec<f64>> = (0..K)
                .map(|j| {
                    let from = earlier.as_ref().map_or(&wm.start[..], |e| e.values);
                    order.iter().map(|&u| from.get(u as usize).map_or(0.0, |v| v[j])).collect()
                })
                .collect();
            let mut tau: Vec<f64> = order.iter().map(|&u| wm.tau[u as usize]).collect();
            let taken = std::mem::take(&mut q);
            if let Some(errs) = super::krylov::solve_warm(&taken, &mut rhs, &start, &mut tau, wm.target) {
                for (a, &u) in order.iter().enumerate() {
                    wm.tau[u as usize] = tau[a];
                }
                set_own(&mut warm, &errs);
                solved = true;
            } else {
                // Refused: the direct solve below needs the rows back.
                q = taken;
            }
        }
        match (&cached, &mut factors) {
            _ if solved => {}
            (Some((members, rows, hit)), Some((f, _))) => {
                let generation = f.generation;
                if !hit {
                    let factor = Factor::new(&q, false)?;
                    let entry = Cached { members: members.clone(), rows: rows.clone(), factor, used: 0 };
                    f.entries.insert(members[0], entry);
                }
                if let Some(entry) = f.entries.get_mut(&members[0]) {
                    entry.used = generation;
                    entry.factor.solve(&mut rhs)?;
                }
            }
            _ if warm.is_some() => super::lu::solve(&q, false, &mut rhs)?,
            _ => solve_sharing(&q, false, &mut rhs, norms.and_then(|n| n.get(k)))?,
        }
        if !solved {
            set_own(&mut warm, &[0.0; K]);
        }
        for (a, &u) in order.iter().enumerate() {
            (0..K).for_each(|j| h[u as usize][j] = rhs[j][a]);
        }
        mark(&h, &mut moved);
        settle_err(&mut warm);
    }
    if let Some((f, _)) = factors {
        let g = f.generation;
        f.entries.retain(|_, e| e.used == g);
    }
    Ok(h)
}

/// Expected visits `x = b + Pᵀ x` of every state, for the start distribution `b`.
/// Fails if runs enter a closed component.
pub fn visits(c: &Chain, b: &[f64]) -> Result<Vec<f64>, String> {
    let b: Vec<[f64; 1]> = b.iter().map(|&v| [v]).collect();
    Ok(visits_many(c, &b)?.into_iter().map(|x| x[0]).collect())
}

/// [`visits`] for `K` right-hand sides at once (of any sign), one factorization per
/// component serving all of them.
pub fn visits_many<const K: usize>(c: &Chain, b: &[[f64; K]]) -> Result<Vec<[f64; K]>, String> {
    visits_in(c, b, &components(c), None)
}

/// [`visits_many`] on the components `comps` of `c`, sharing the large ones' `norms`.
fn visits_in<const K: usize>(
    c: &Chain,
    b: &[[f64; K]],
    comps: &Components,
    norms: Option<&Norms>,
) -> Result<Vec<[f64; K]>, String> {
    let incoming = c.transpose_across(&comps.comp_of);
    let n = c.n();
    let mut x = vec![[0.0f64; K]; n];
    let mut local = Local { id: vec![u32::MAX; n] };
    for k in (0..comps.count()).rev() {
        let mem = comps.of(k);
        if let [u] = *mem {
            let u = u as usize;
            let (mut acc, mut stay) = (b[u], 0.0);
            for e in incoming.row(u) {
                let v = incoming.target[e] as usize;
                (0..K).for_each(|j| acc[j] += incoming.prob[e] * x[v][j]);
            }
            for e in c.row(u).filter(|&e| c.target[e] as usize == u) {
                stay += c.prob[e];
            }
            if acc.iter().any(|&a| a != 0.0) && stay >= 1.0 - CLOSED {
                return Err(never_stops());
            }
            x[u] = acc.map(|a| if a == 0.0 { 0.0 } else { a / (1.0 - stay) });
            continue;
        }
        local.enter(mem);
        let mut q: Vec<Vec<(usize, f64)>> = vec![Vec::new(); mem.len()];
        let mut rhs: Vec<Vec<f64>> = vec![vec![0.0; mem.len()]; K];
        let mut leaks = false;
        for (a, &u) in mem.iter().enumerate() {
            (0..K).for_each(|j| rhs[j][a] = b[u as usize][j]);
            for e in incoming.row(u as usize) {
                let v = incoming.target[e] as usize;
                (0..K).for_each(|j| rhs[j][a] += incoming.prob[e] * x[v][j]);
            }
            let mut inside = 0.0;
            for e in c.row(u as usize) {
                if let Some(t) = local.get(c.target[e]) {
                    q[a].push((t, c.prob[e]));
                    inside += c.prob[e];
                }
            }
            leaks |= inside < 1.0 - CLOSED;
        }
        local.leave(mem);
        if rhs.iter().flatten().all(|&v| v == 0.0) {
            continue; // never entered
        }
        if !leaks {
            return Err(never_stops());
        }
        solve_sharing(&q, true, &mut rhs, norms.and_then(|n| n.get(k)))?;
        for (a, &u) in mem.iter().enumerate() {
            (0..K).for_each(|j| x[u as usize][j] = rhs[j][a]);
        }
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0 → 1 → 2 → 1 (a cycle that leaks), 3 alone.
    fn sample() -> Chain {
        let mut c = Chain::new();
        c.push_row([(1, 1.0)]);
        c.push_row([(2, 0.5), (1, 0.25)]);
        c.push_row([(1, 0.5)]);
        c.push_row([]);
        c
    }

    #[test]
    fn components_are_listed_sinks_first() {
        let comps = components(&sample());
        assert_eq!(comps.count(), 3);
        assert_eq!(comps.comp_of[1], comps.comp_of[2]);
        assert!(comps.comp_of[0] > comps.comp_of[1], "0 leads into {{1, 2}}, so it comes later");
    }

    #[test]
    fn values_and_visits_solve_their_equations() {
        let c = sample();
        let r = [[0.0], [1.0], [0.0], [2.0]];
        let h = values(&c, &r).unwrap();
        // h1 = 1 + 0.25 h1 + 0.5 h2, h2 = 0.5 h1  =>  h1 = 2, h2 = 1, h0 = h1.
        let want = [2.0, 2.0, 1.0, 2.0];
        for (u, w) in want.iter().enumerate() {
            assert!((h[u][0] - w).abs() < 1e-12, "h{u} = {}", h[u][0]);
        }
        let x = visits(&c, &[1.0, 0.0, 0.0, 0.0]).unwrap();
        // x1 = 1 + 0.25 x1 + 0.5 x2, x2 = 0.5 x1  =>  x1 = 2, x2 = 1.
        let want = [1.0, 2.0, 1.0, 0.0];
        for (u, w) in want.iter().enumerate() {
            assert!((x[u] - w).abs() < 1e-12, "x{u} = {}", x[u]);
        }
    }

    /// Reusing an earlier solve after changing one row gives what a fresh solve gives.
    #[test]
    fn values_after_a_change_equal_a_fresh_solve() {
        let before = sample();
        let r = [[0.0], [1.0], [0.0], [2.0]];
        let h = values(&before, &r).unwrap();
        // Row 2 now leaks more and pays a reward; rows 0, 1, 3 are as they were.
        let mut after = Chain::new();
        after.push_row([(1, 1.0)]);
        after.push_row([(2, 0.5), (1, 0.25)]);
        after.push_row([(1, 0.25)]);
        after.push_row([]);
        let r2 = [[0.0], [1.0], [0.4], [2.0]];
        let changed = [false, false, true, false];
        let reused = values_after(&after, &r2, Some(Earlier { values: &h, changed: &changed }), None, None).unwrap();
        let fresh = values(&after, &r2).unwrap();
        for u in 0..4 {
            assert!((reused[u][0] - fresh[u][0]).abs() < 1e-12, "{u}: {} vs {}", reused[u][0], fresh[u][0]);
        }
        assert_ne!(reused[0][0], h[0][0], "the change reaches state 0 through the cycle");
        assert_eq!(reused[3], h[3], "state 3 is not downstream of the change");
    }

    /// A ring of `k` states, each moving on with `p` and back with `back`.
    fn ring(k: u32, p: f64, back: f64) -> Chain {
        let mut c = Chain::new();
        for u in 0..k {
            c.push_row([((u + 1) % k, p), ((u + k - 1) % k, back)]);
        }
        c
    }

    /// The factorization cache returns what a fresh solve returns: on a hit (same rows),
    /// and after a row changed (its name changes, so it misses).
    #[test]
    fn cached_factorizations_solve_the_same_systems() {
        let k = 100;
        let r: Vec<[f64; 1]> = (0..k).map(|u| [(u % 7) as f64]).collect();
        let mut factors = Factors::default();
        let names: Vec<u32> = (0..k).collect();
        let c = ring(k, 0.5, 0.3);
        let first = values_after(&c, &r, None, Some((&mut factors, &names)), None).unwrap();
        assert_eq!(factors.entries.len(), 1, "the ring is one large component");
        let again = values_after(&c, &r, None, Some((&mut factors, &names)), None).unwrap();
        assert_eq!(first, again);
        // A fresh factorization, and the certified iterative solve (no cache).
        let fresh = values_after(&c, &r, None, Some((&mut Factors::default(), &names)), None).unwrap();
        assert!(first.iter().zip(&fresh).all(|(a, b)| (a[0] - b[0]).abs() < 1e-12));
        let iterative = values(&c, &r).unwrap();
        assert!(first.iter().zip(&iterative).all(|(a, b)| (a[0] - b[0]).abs() < 1e-9 * a[0].abs().max(1.0)));
        // Another chain whose rows carry other names: a miss, then the right answer.
        let other = ring(k, 0.4, 0.4);
        let renamed: Vec<u32> = (k..2 * k).collect();
        let got = values_after(&other, &r, None, Some((&mut factors, &renamed)), None).unwrap();
        let want = values_after(&other, &r, None, Some((&mut Factors::default(), &renamed)), None).unwrap();
        assert!(got.iter().zip(&want).all(|(a, b)| (a[0] - b[0]).abs() < 1e-12));
        assert_eq!(factors.entries.len(), 1, "the stale entry is gone");
    }

    /// A `w × w` lattice walk leaking at the border, above the dense size.
    fn lattice(w: u32) -> Chain {
        let mut c = Chain::new();
        for u in 0..w * w {
            let (r, col) = (u / w, u % w);
            let mut row = Vec::new();
            (r + 1 < w).then(|| row.push((u + w, 0.3)));
            (r > 0).then(|| row.push((u - w, 0.2)));
            (col + 1 < w).then(|| row.push((u + 1, 0.25)));
            (col > 0).then(|| row.push((u - 1, 0.2)));
            c.push_row(row);
        }
        c
    }

    /// Warm-started iterative values agree with the LU's within the error they prove,
    /// and that error is far below the policy-iteration tolerance; again after a change
    /// of rows, from the earlier values.
    #[test]
    fn warm_values_are_within_their_proven_error() {
        let c = lattice(20);
        let n = c.n();
        assert!(n > ITERATIVE);
        let r: Vec<[f64; 2]> = (0..n).map(|u| [(u % 7) as f64 / 7.0, (u % 3) as f64]).collect();
        let mut warm = Warm::new(n, 1e-13);
        let got = values_after(&c, &r, None, None, Some(&mut warm)).unwrap();
        let lu = values_after(&c, &r, None, Some((&mut Factors::default(), &vec![0; n])), None).unwrap();
        let check = |got: &[[f64; 2]], lu: &[[f64; 2]], warm: &Warm<2>| {
            for u in 0..n {
                for j in 0..2 {
                    let d = (got[u][j] - lu[u][j]).abs();
                    assert!(
                        d <= warm.err[u][j] + 1e-14,
                        "{u}/{j}: {} vs {}, bound {}",
                        got[u][j],
                        lu[u][j],
                        warm.err[u][j]
                    );
                    assert!(warm.err[u][j] < 1e-11, "bound {}", warm.err[u][j]);
                }
            }
            assert!(warm.err.iter().any(|e| e[0] > 0.0), "solved iteratively, with a bound");
        };
        check(&got, &lu, &warm);
        // Row 5 now stops at once, with another reward.
        let mut after = Chain::new();
        for u in 0..n {
            after.push_row(if u == 5 { vec![] } else { c.row(u).map(|e| (c.target[e], c.prob[e])).collect() });
        }
        let mut r2 = r.clone();
        r2[5] = [3.0, -1.0];
        let mut changed = vec![false; n];
        changed[5] = true;
        let earlier = Some(Earlier { values: &got, changed: &changed });
        let again = values_after(&after, &r2, earlier, None, Some(&mut warm)).unwrap();
        let lu = values_after(&after, &r2, None, Some((&mut Factors::default(), &vec![0; n])), None).unwrap();
        check(&again, &lu, &warm);
    }

    /// Two lattices above the iterative size, the first leading into the second
    /// through a line of single states, with a start spread over all of them.
    fn two_lattices(w: u32) -> Chain {
        let (a, line) = (lattice(w), 5);
        let k = a.n() as u32;
        let mut c = Chain::new();
        for u in 0..k {
            let mut row: Vec<(u32, f64)> = a.row(u as usize).map(|e| (a.target[e], a.prob[e])).collect();
            if u % 17 == 0 {
                row.iter_mut().for_each(|e| e.1 *= 0.9);
                row.push((k, 0.1 * (u % 3) as f64 / 2.0));
            }
            c.push_row(row);
        }
        for i in 0..line {
            c.push_row([(k + i + 1, 0.5), (k + i, 0.25)]);
        }
        let b = lattice(w + 3);
        for u in 0..b.n() as u32 {
            c.push_row(b.row(u as usize).map(|e| (b.target[e] + k + line, b.prob[e])));
        }
        c
    }

    /// The values and the visits solved side by side, sharing the bounds, are those
    /// solved one after the other, bit for bit.
    #[test]
    fn values_and_visits_side_by_side_equal_each_alone() {
        for c in [sample(), two_lattices(20)] {
            let n = c.n();
            let r: Vec<[f64; 3]> = (0..n).map(|u| [(u % 7) as f64 / 7.0, (u % 3) as f64, 0.5]).collect();
            let b: Vec<[f64; 1]> = (0..n).map(|u| [if u % 11 == 0 { 1.0 } else { 0.0 }]).collect();
            let (h, x) = values_and_visits(&c, &|u| r[u], &b).unwrap();
            assert_eq!(h, values(&c, &r).unwrap());
            assert_eq!(x, visits_many(&c, &b).unwrap());
        }
        let c = two_lattices(20);
        assert!(components(&c).first.windows(2).filter(|w| (w[1] - w[0]) as usize > ITERATIVE).count() >= 2);
        assert!(visits(&c, &vec![1.0; c.n()]).unwrap().iter().all(|&x| x >= 1.0));
    }

    #[test]
    fn a_closed_cycle_is_an_error() {
        let mut c = Chain::new();
        c.push_row([(1, 1.0)]);
        c.push_row([(0, 1.0)]);
        assert!(values(&c, &[[1.0], [0.0]]).is_err());
        assert!(visits(&c, &[1.0, 0.0]).is_err());
        // Not entered, no harm.
        let mut c = Chain::new();
        c.push_row([]);
        c.push_row([(1, 1.0)]);
        assert_eq!(visits(&c, &[1.0, 0.0]).unwrap(), vec![1.0, 0.0]);
    }
}
