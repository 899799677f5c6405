//! Exact evaluation of a policy on the product MDP: the probability of an opaque play
//! (`PH`), of a transparent one (`PT`, computed on its own, not as `1 − PH`) and of the
//! task, by solving the linear system of the Markov chain the policy induces. The chain
//! is split into strongly connected components, solved from the sinks back; each
//! component by a sparse LU factorization ([`crate::sparse::chain`]).

use crate::limit::reserve;
use crate::product::ProductMdp;
use crate::sparse::chain::{self, Chain};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// `PH`: the probability of an opaque play.
    pub opacity: f64,
    /// `PT`: the probability of a transparent play. Solved for separately, so
    /// `opacity + transparency` is 1 up to rounding exactly when the policy stops.
    pub transparency: f64,
    pub task_probability: f64,
}

/// The uniform random policy: at each product state, every enabled choice (`stop`
/// included) with the same probability.
pub fn uniform(p: &ProductMdp) -> Vec<Vec<(u32, f64)>> {
    (0..p.n_states() as u32)
        .map(|v| {
            let cs = p.choices(v);
            let k = cs.len() as f64;
            cs.map(|c| (c as u32, 1.0 / k)).collect()
        })
        .collect()
}

/// A policy's distribution at each product state: `[(choice, probability)]`, empty where
/// it is not defined. Implemented by the dense `Vec<Vec<_>>` form the simulator and the
/// tests build, and by [`super::Policy`] through its index ([`super::Indexed`]).
pub trait Distribution {
    fn at(&self, v: u32) -> &[(u32, f64)];
}

impl Distribution for [Vec<(u32, f64)>] {
    fn at(&self, v: u32) -> &[(u32, f64)] {
        self.get(v as usize).map_or(&[], Vec::as_slice)
    }
}

impl Distribution for Vec<Vec<(u32, f64)>> {
    fn at(&self, v: u32) -> &[(u32, f64)] {
        self.as_slice().at(v)
    }
}

/// The Markov chain a policy induces on the product states it reaches, numbered in the
/// order they are first reached (`order[0]` is `v0`), with `dist` checked on the way.
pub(crate) struct Induced {
    pub order: Vec<u32>,
    pub chain: Chain,
}

pub(crate) fn induced<D: Distribution + ?Sized>(p: &ProductMdp, dist: &D) -> Result<Induced, String> {
    const WHAT: &str = "the Markov chain of the policy";
    let n = p.n_states();
    let mut local = vec![u32::MAX; n];
    let mut order = vec![ProductMdp::INITIAL];
    local[ProductMdp::INITIAL as usize] = 0;
    let mut chain = Chain::new();
    let mut row: Vec<(u32, f64)> = Vec::new();
    let mut i = 0;
    while i < order.len() {
        let v = order[i];
        let d = dist.at(v);
        if d.is_empty() {
            return Err(format!("the policy reaches product state {v} but gives no action there"));
        }
        row.clear();
        for &(c, pr) in d.iter().filter(|x| x.1 > 0.0) {
            for e in p.succs(c as usize) {
                let t = p.succ_target[e] as usize;
                if local[t] == u32::MAX {
                    local[t] = order.len() as u32;
                    order.push(t as u32);
                }
                row.push((local[t], pr * p.succ_prob.get(e)));
            }
        }
        crate::sparse::sum_duplicates(&mut row);
        // The chain grows with the states reached: its tables are reserved fallibly.
        if chain.target.capacity() - chain.target.len() < row.len() {
            let room = chain.target.len().max(1024);
            reserve(&mut chain.target, room, WHAT).map_err(|e| e.message())?;
            reserve(&mut chain.prob, room, WHAT).map_err(|e| e.message())?;
        }
        chain.push_row(row.iter().copied());
        i += 1;
    }
    drop(local);
    chain.target.shrink_to_fit();
    chain.prob.shrink_to_fit();
    Ok(Induced { order, chain })
}

/// At state `v`: the expected immediate opacity, task and transparency rewards of
/// `dist`.
fn reward<D: Distribution + ?Sized>(p: &ProductMdp, dist: &D, v: u32) -> [f64; 3] {
    let mut r = [0.0; 3];
    for &(c, pr) in dist.at(v) {
        let c = c as usize;
        r[0] += pr * p.opaque_reward[c] as u8 as f64;
        r[1] += pr * p.task_reward[c] as u8 as f64;
        if p.choice_action[c] == crate::product::STOP && !p.opaque_reward[c] {
            r[2] += pr;
        }
    }
    r
}

/// Per state of the induced chain: its [`reward`]s.
fn rewards<D: Distribution + ?Sized>(p: &ProductMdp, dist: &D, order: &[u32]) -> Vec<[f64; 3]> {
    order.iter().map(|&v| reward(p, dist, v)).collect()
}

/// The evaluation from the values `h` of the induced chain (`h[0]` is `v0`'s).
fn of_values(h: &[[f64; 3]]) -> Evaluation {
    Evaluation { opacity: h[0][0], transparency: h[0][2], task_probability: h[0][1] }
}

/// [`evaluate`] together with the expected visits of every product state (0 where the
/// policy never goes), both solved on the one Markov chain the policy induces.
pub fn evaluate_with_visits<D: Distribution + ?Sized>(
    p: &ProductMdp,
    dist: &D,
) -> Result<(Evaluation, Vec<f64>), String> {
    let t0 = std::time::Instant::now();
    let Induced { order, chain } = induced(p, dist)?;
    crate::lp::trace_time("evaluate: the Markov chain of the policy", t0);
    let mut b = vec![[0.0]; order.len()];
    b[0] = [1.0];
    let t0 = std::time::Instant::now();
    // The rewards are read once per state: not listed, as the visits solve beside them.
    let (h, local) = chain::values_and_visits(&chain, &|u| reward(p, dist, order[u]), &b)?;
    crate::lp::trace_time("evaluate: its values and visits, side by side", t0);
    drop((b, chain));
    let ev = of_values(&h);
    drop(h);
    let mut x = vec![0.0; p.n_states()];
    for (a, &v) in order.iter().enumerate() {
        x[v as usize] = local[a][0];
    }
    Ok((ev, x))
}

/// Stops with probability `stop` at every state where it can also move, else picks one
/// of the moves uniformly (uniform over everything where stop or the moves are alone).
/// Long plays for tests and benchmarks, where [`uniform`] stops after a few moves.
pub fn stopping_with(p: &ProductMdp, stop: f64) -> Vec<Vec<(u32, f64)>> {
    (0..p.n_states() as u32)
        .map(|v| {
            let cs = p.choices(v);
            let moves = cs.clone().filter(|&c| p.choice_action[c] != crate::product::STOP).count();
            let mixed = moves > 0 && moves < cs.len();
            let k = cs.len() as f64;
            cs.map(|c| {
                let pr = match (mixed, p.choice_action[c] == crate::product::STOP) {
                    (false, _) => 1.0 / k,
                    (true, true) => stop,
                    (true, false) => (1.0 - stop) / moves as f64,
                };
                (c as u32, pr)
            })
            .collect()
        })
        .collect()
}

/// Evaluates the policy `dist[v] = [(choice, probability)]`. Fails if the policy is
/// undefined at a state it reaches, or does not stop with probability 1.
pub fn evaluate<D: Distribution + ?Sized>(p: &ProductMdp, dist: &D) -> Result<Evaluation, String> {
    let Induced { order, chain } = induced(p, dist)?;
    let reward = rewards(p, dist, &order);
    Ok(of_values(&chain::values(&chain, &reward)?))
}
