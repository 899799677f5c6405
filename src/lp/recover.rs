//! The moves inside each maximal end component, given the quotient's occupancy of its
//! exits: the flow that enters the MEC must be carried to the states where it leaves.
//!
//! One linear solve per MEC, whatever its number of exit states. Let `σ` choose every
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
                inflow[p.succ_target[e] as usize] += p.succ_prob[e] * m[c];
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
                row.extend(p.succs(c).map(|e| (local[p.succ_target[e] as usize], p.succ_prob[e] / k)));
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
        let start = std::time::Instant::now();
        let x = chain::visits_many(&cut, &rhs)?;
        super::trace_time(&format!("recover: a MEC of {} states, {} moves", mem.len(), cut.target.len()), start);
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
    /// way at random, or stop. Flow leaves by stopping at three states in given amounts:
    /// the recovered moves must satisfy every flow equation, with no negative flow.
    #[test]
    fn the_flow_reaches_every_exit_in_its_amount() {
        let k = 7u32;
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
        for (v, amount) in [(2, 0.25), (5, 0.6), (7, 0.15)] {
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
                    balance[p.succ_target[e] as usize] -= p.succ_prob[e] * m[c];
                }
            }
        }
        assert!(balance.iter().all(|b| b.abs() < 1e-12), "flow residuals {balance:?}");
        assert_eq!([2, 5, 7].map(|v| m[stop(v)]), [0.25, 0.6, 0.15], "the exits are as given");
    }
}
