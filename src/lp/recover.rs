//! The moves inside each maximal end component, given the quotient's occupancy of its
//! exits: the flow that enters the MEC must be carried to the states where it leaves.
//!
//! Where the flow leaves at a few states (an exact answer leaves a MEC at one, two where
//! it mixes), each of them gets its share of the inflow by a deterministic policy that
//! surely reaches it: one sparse solve per exit state. Otherwise (an interior-point
//! answer leaves everywhere), one linear solve per MEC, whatever its number of exit
//! states. Let `σ` choose every
//! internal choice of a state with the same probability (a MEC is strongly connected
//! under its internal choices, so `σ`'s chain on it is irreducible), and let `z(v)` be
//! the flow that moves on from `v`. The flow equations of the original LP inside the
//! MEC are `z − Pσᵀ z = b − out` (`b` the inflow from outside, `out` the exits taken at
//! each state), a singular system whose right-hand side sums to zero: its solutions are
//! one particular solution plus any multiple of `σ`'s stationary measure `π`. Both come
//! from one factorization, with `z` and `π` pinned at a reference state `r` (the chain
//! with `r` removed leaks, so the reduced system is regular); the smallest multiple of
//! `π` that makes `z ≥ 0` is added, so at some state nothing circulates. The result is
//! exact: every flow equation of the original LP holds (checked afterwards).
//!
//! (This replaced one policy iteration per exit state, "reach it in the fewest moves",
//! which on a two-drone grid ran 1,000 rounds on one 894-state MEC without settling.)

use super::mec::{Mecs, NONE};
use crate::product::ProductMdp;
use crate::sparse::chain::{self, Chain};

/// Up to this many exit states (an exact answer has one per MEC, two where it mixes),
/// each gets the flow by a deterministic policy that surely reaches it: a much sparser
/// chain to solve than `σ`'s.
const FEW: usize = 4;

/// Carries `share` of the MEC's inflow to `mem[s]` by a policy that surely reaches it:
/// breadth-first layers toward `mem[s]`, and each state takes, among its choices that
/// can move it one layer closer, the one most likely to (so every run reaches `mem[s]`,
/// and soon: taking the first such choice, however unlikely its step, made chains that
/// took thousands of moves to arrive, slow to solve and slow to evaluate again on the
/// product). The flow is the visits of that policy's chain, cut at `mem[s]`.
#[allow(clippy::too_many_arguments)]
fn gather(
    p: &ProductMdp,
    mecs: &Mecs,
    mem: &[u32],
    local: &[u32],
    s: usize,
    share: f64,
    inflow: &[f64],
    m: &mut [f64],
) -> Result<(), String> {
    let k = mem.len();
    let mut preds: Vec<Vec<u32>> = vec![Vec::new(); k];
    for (a, &v) in mem.iter().enumerate() {
        for c in p.choices(v).filter(|&c| mecs.internal[c]) {
            for e in p.succs(c) {
                preds[local[p.succ_target[e] as usize] as usize].push(a as u32);
            }
        }
    }
    let mut layer = vec![u32::MAX; k];
    layer[s] = 0;
    let mut queue = std::collections::VecDeque::from([s as u32]);
    while let Some(w) = queue.pop_front() {
        for &u in &preds[w as usize] {
            if layer[u as usize] == u32::MAX {
                layer[u as usize] = layer[w as usize] + 1;
                queue.push_back(u);
            }
        }
    }
    if layer.contains(&u32::MAX) {
        return Err("an end component is not strongly connected".into());
    }
    let mut policy = vec![u32::MAX; k];
    for (a, &v) in mem.iter().enumerate().filter(|&(a, _)| a != s) {
        let closer = |c: usize| -> f64 {
            p.succs(c)
                .filter(|&e| layer[local[p.succ_target[e] as usize] as usize] < layer[a])
                .map(|e| p.succ_prob.get(e))
                .sum()
        };
        let mut best = (0.0, u32::MAX);
        for c in p.choices(v).filter(|&c| mecs.internal[c]) {
            let pr = closer(c);
            if pr > best.0 {
                best = (pr, c as u32);
            }
        }
        if best.1 == u32::MAX {
            return Err("an end component is not strongly connected".into());
        }
        policy[a] = best.1;
    }
    let mut cut = Chain::new();
    let mut row: Vec<(u32, f64)> = Vec::new();
    for (a, &c) in policy.iter().enumerate() {
        row.clear();
        if a != s {
            row.extend(p.succs(c as usize).map(|e| (local[p.succ_target[e] as usize], p.succ_prob.get(e))));
            crate::sparse::sum_duplicates(&mut row);
        }
        cut.push_row(row.iter().copied());
    }
    let b: Vec<f64> = mem.iter().map(|&v| share * inflow[v as usize]).collect();
    let t0 = std::time::Instant::now();
    let x = chain::visits(&cut, &b)?;
    if super::trace() && k > chain::ITERATIVE {
        crate::say!("recover: MEC of {k} states, one exit: {:.3} s", t0.elapsed().as_secs_f64());
    }
    for (a, &c) in policy.iter().enumerate() {
        if a != s && x[a] > 0.0 {
            if !x[a].is_finite() {
                return Err(format!("the flow inside an end component of {k} states is not finite"));
            }
            m[c as usize] += x[a];
        }
    }
    Ok(())
}

pub fn recover(p: &ProductMdp, mecs: &Mecs, m: &mut [f64]) -> Result<(), String> {
    if mecs.count == 0 {
        return Ok(());
    }
    // Inflow from outside the MEC moves (and `v0`), and the exits taken, per state.
    let n = p.n_states();
    let (mut inflow, mut out) = (vec![0.0; n], vec![0.0; n]);
    inflow[ProductMdp::INITIAL as usize] = 1.0;
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); mecs.count as usize];
    for v in 0..n as u32 {
        if mecs.mec_of[v as usize] != NONE {
            members[mecs.mec_of[v as usize] as usize].push(v);
        }
        for c in p.choices(v).filter(|&c| !mecs.internal[c] && m[c] != 0.0) {
            out[v as usize] += m[c];
            for e in p.succs(c) {
                inflow[p.succ_target[e] as usize] += p.succ_prob.get(e) * m[c];
            }
        }
    }
    let mut local = vec![u32::MAX; n];
    let mut row: Vec<(u32, f64)> = Vec::new();
    for mem in &members {
        let total: f64 = mem.iter().map(|&v| out[v as usize]).sum();
        if !(total > 0.0) {
            continue;
        }
        for (a, &v) in mem.iter().enumerate() {
            local[v as usize] = a as u32;
        }
        let exits: Vec<usize> = (0..mem.len()).filter(|&a| out[mem[a] as usize] > 0.0).collect();
        if exits.len() <= FEW {
            for &s in &exits {
                gather(p, mecs, mem, &local, s, out[mem[s] as usize] / total, &inflow, m)?;
            }
            for &v in mem {
                local[v as usize] = u32::MAX;
            }
            continue;
        }
        // The reference: where the most flow leaves (the first such state).
        let r = (0..mem.len()).fold(0, |best, a| if out[mem[a] as usize] > out[mem[best] as usize] { a } else { best });
        // σ's chain with `r` cut out (no row, no moves into it); what `r` sends out is
        // the right-hand side for `π`.
        let mut cut = Chain::new();
        let mut rhs = vec![[0.0f64; 2]; mem.len()];
        for (a, &v) in mem.iter().enumerate() {
            row.clear();
            let k = p.choices(v).filter(|&c| mecs.internal[c]).count() as f64;
            for c in p.choices(v).filter(|&c| mecs.internal[c]) {
                row.extend(p.succs(c).map(|e| (local[p.succ_target[e] as usize], p.succ_prob.get(e) / k)));
            }
            crate::sparse::sum_duplicates(&mut row);
            if a == r {
                for &(b, pr) in row.iter().filter(|e| e.0 as usize != r) {
                    rhs[b as usize][1] += pr;
                }
                cut.push_row([]);
            } else {
                cut.push_row(row.iter().copied().filter(|e| e.0 as usize != r));
                rhs[a][0] = inflow[v as usize] - out[v as usize];
            }
        }
        let t0 = std::time::Instant::now();
        let x = chain::visits_many(&cut, &rhs)?;
        if super::trace() && mem.len() > chain::ITERATIVE {
            crate::say!(
                "recover: MEC of {} states, {} exits: circulation, {:.3} s",
                mem.len(),
                exits.len(),
                t0.elapsed().as_secs_f64()
            );
        }
        // z + c·π ≥ 0 with the least c (π(r) = 1, z(r) = 0).
        let mut c = 0.0f64;
        for (_, xa) in x.iter().enumerate().filter(|&(a, _)| a != r) {
            let (z, pi) = (xa[0], xa[1]);
            if z < 0.0 {
                if !(pi > 0.0) {
                    return Err("an end component is not strongly connected under its internal moves".into());
                }
                c = c.max(-z / pi);
            }
        }
        for (a, &v) in mem.iter().enumerate() {
            let z = if a == r { c } else { (x[a][0] + c * x[a][1]).max(0.0) };
            if !z.is_finite() {
                return Err(format!("the flow inside an end component of {} states is not finite", mem.len()));
            }
            if z > 0.0 {
                let k = p.choices(v).filter(|&c| mecs.internal[c]).count() as f64;
                for ch in p.choices(v).filter(|&c| mecs.internal[c]) {
                    m[ch] += z / k;
                }
            }
        }
        for &v in mem {
            local[v as usize] = u32::MAX;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lp::mec;
    use crate::product::{ProductState, START, STOP};

    /// `v0` moves into a ring of `k` states; each ring state can move on, move either
    /// way at random, or stop. Flow leaves by stopping at some states in given amounts:
    /// the recovered moves must satisfy every flow equation, with no negative flow.
    /// Three exits take the deterministic routes, six the circulation.
    #[test]
    fn the_flow_reaches_every_exit_in_its_amount() {
        check_exits(7, &[(2, 0.25), (5, 0.6), (7, 0.15)]);
        check_exits(7, &[(1, 0.1), (2, 0.3), (3, 0.05), (5, 0.2), (6, 0.15), (7, 0.2)]);
    }

    /// A ring far larger than the dense elimination, so the solves inside are the
    /// certified iterative ones: the same flow equations hold, with few exits and many.
    #[test]
    fn a_large_end_component_carries_its_flow_too() {
        check_exits(400, &[(150, 0.7), (390, 0.3)]);
        let many: Vec<(u32, f64)> = (1..=10).map(|i| (i * 37, 0.1)).collect();
        check_exits(400, &many);
    }

    fn check_exits(k: u32, exits: &[(u32, f64)]) {
        let states = (0..=k).map(|i| ProductState { mdp: i, task: 0, opaque: 0 }).collect();
        let mut p = ProductMdp::with_states(states);
        let choice = |p: &mut ProductMdp, action: u32, to: &[(u32, f64)]| {
            for &(t, pr) in to {
                p.succ_target.push(t);
                p.succ_prob.push(pr);
            }
            p.succ_start.push(p.succ_target.len() as u32);
            p.choice_action.push(action);
            p.task_reward.push(false);
            p.opaque_reward.push(false);
        };
        choice(&mut p, START, &[(1, 1.0)]);
        p.choice_start.push(p.choice_action.len() as u32);
        let ring = |v: u32| 1 + (v - 1 + k) % k;
        for v in 1..=k {
            choice(&mut p, 0, &[(ring(v + 1), 1.0)]);
            choice(&mut p, 1, &[(ring(v + 1), 0.5), (ring(v + k - 1), 0.5)]);
            choice(&mut p, STOP, &[]);
            p.choice_start.push(p.choice_action.len() as u32);
        }
        let mecs = mec::decompose(&p);
        assert_eq!(mecs.count, 1);
        let mut m = vec![0.0; p.n_choices()];
        m[0] = 1.0; // the start
        let stop = |v: u32| p.choices(v).last().unwrap();
        for &(v, amount) in exits {
            m[stop(v)] = amount;
        }
        recover(&p, &mecs, &mut m).unwrap();
        let mut balance = vec![0.0; p.n_states()];
        balance[0] = -1.0;
        for v in 0..p.n_states() as u32 {
            for c in p.choices(v) {
                assert!(m[c] >= 0.0, "negative flow {} on choice {c}", m[c]);
                balance[v as usize] += m[c];
                for e in p.succs(c) {
                    balance[p.succ_target[e] as usize] -= p.succ_prob.get(e) * m[c];
                }
            }
        }
        // Exact elimination in a small MEC; a certified iterative solve in a large one.
        let tolerance = if k as usize <= crate::sparse::lu::DENSE { 1e-12 } else { 1e-10 };
        assert!(balance.iter().all(|b| b.abs() < tolerance), "flow residuals {balance:?}");
        assert!(exits.iter().all(|&(v, amount)| m[stop(v)] == amount), "the exits are as given");
    }
}
