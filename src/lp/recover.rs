//! The moves inside each maximal end component, given the quotient's occupancy of its
//! exits: the flow that enters the MEC must be carried to the states where it leaves.
//!
//! For each state `s` where exits are taken, the flow is carried there by the policy
//! that reaches `s` in the fewest expected moves inside the MEC (policy iteration on a
//! small MDP with cost 1 per move, started from the backward breadth-first one, which
//! surely reaches `s`), and the MEC's inflow is split among the exit states in
//! proportion to what leaves from each. The result is exact: every flow equation of the
//! original LP holds, and no move loops needlessly.

use super::iterate;
use super::mec::{Mecs, NONE};
use super::quotient::Transient;
use crate::product::ProductMdp;

/// Exits carrying less than this fraction of a MEC's flow are rounding noise (an
/// interior-point answer has plenty); the flow check afterwards bounds what ignoring
/// them costs.
const NOISE: f64 = 1e-12;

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
    for mem in &members {
        let total: f64 = mem.iter().map(|&v| out[v as usize]).sum();
        if !(total > 0.0) {
            continue;
        }
        for (a, &v) in mem.iter().enumerate() {
            local[v as usize] = a as u32;
        }
        let b: Vec<f64> = mem.iter().map(|&v| inflow[v as usize]).collect();
        // The inflow is split among the exit states that carry more than noise.
        let routed: f64 = mem.iter().map(|&v| out[v as usize]).filter(|&o| o > NOISE * total).sum();
        for (si, &s) in mem.iter().enumerate() {
            if out[s as usize] <= NOISE * total {
                continue;
            }
            let share = out[s as usize] / routed;
            let (t, choice) = reach(p, mecs, mem, &local, si);
            let mut policy = attractor(&t, si)?;
            iterate::optimize(&t, [1.0, 0.0], &mut policy)?;
            let x = iterate::visits_from(&t, &policy, &b)?;
            for (a, &c) in policy.iter().enumerate() {
                if a != si {
                    m[choice[c as usize] as usize] += share * x[a];
                }
            }
        }
        for &v in mem {
            local[v as usize] = u32::MAX;
        }
    }
    Ok(())
}

/// The MDP "reach `mem[si]` inside the MEC": local states, the internal choices with
/// reward −1 each, and at the target a single choice that ends the run. Returns it with
/// the product choice of each of its choices (`u32::MAX` for the end).
fn reach(p: &ProductMdp, mecs: &Mecs, mem: &[u32], local: &[u32], si: usize) -> (Transient, Vec<u32>) {
    let mut t = Transient::empty(0);
    let mut choice = Vec::new();
    let mut succ: Vec<(u32, f64)> = Vec::new();
    for (a, &v) in mem.iter().enumerate() {
        if a == si {
            t.push_choice(&[], [0.0, 0.0]);
            choice.push(u32::MAX);
        } else {
            for c in p.choices(v).filter(|&c| mecs.internal[c]) {
                succ.clear();
                succ.extend(p.succs(c).map(|e| (local[p.succ_target[e] as usize], p.succ_prob[e])));
                crate::sparse::sum_duplicates(&mut succ);
                t.push_choice(&succ, [-1.0, 0.0]);
                choice.push(c as u32);
            }
        }
        t.end_node();
    }
    (t, choice)
}

/// A policy that surely reaches `target`: each state takes a choice that can move it
/// one breadth-first layer closer.
fn attractor(t: &Transient, target: usize) -> Result<Vec<u32>, String> {
    let n = t.n_nodes();
    let mut preds: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n];
    for u in 0..n {
        for c in t.choices(u) {
            for e in t.succs(c) {
                preds[t.succ_node[e] as usize].push((u as u32, c as u32));
            }
        }
    }
    let mut policy = vec![u32::MAX; n];
    policy[target] = t.choice_start[target];
    let mut queue = std::collections::VecDeque::from([target as u32]);
    while let Some(w) = queue.pop_front() {
        for &(u, c) in &preds[w as usize] {
            if policy[u as usize] == u32::MAX {
                policy[u as usize] = c;
                queue.push_back(u);
            }
        }
    }
    if policy.contains(&u32::MAX) {
        return Err("an end component is not strongly connected".into());
    }
    Ok(policy)
}
