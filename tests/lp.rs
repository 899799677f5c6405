//! The exact solver against clarabel on random MDPs where every policy stops: the same
//! optimum at every threshold, a feasible occupancy, the dual bound met, and
//! randomization at one node at most (what a vertex of the LP does).

use opq::limit::Limits;
use opq::lp::LpError;
use opq::lp::frontier::{self, Frontier};
use opq::lp::interior::InteriorLp;
use opq::lp::quotient::Transient;
use opq::sim::Rng;

/// Every move leaks at least 5% to the stop, so every policy stops surely; cycles and
/// self-loops are allowed. Rewards are 0/1 as in the product (paid on stopping) or,
/// rarely, on moves.
fn random_mdp(rng: &mut Rng) -> Transient {
    let n = 2 + rng.below(10) as u32;
    let mut t = Transient::empty(0);
    for _ in 0..n {
        let k = 1 + rng.below(4);
        for i in 0..k {
            let r = [rng.below(2) as f64, rng.below(2) as f64];
            if i == 0 || rng.below(4) == 0 {
                t.push_choice(&[], r);
                continue;
            }
            let m = 1 + rng.below(3);
            let mut succ: Vec<(u32, f64)> =
                (0..m).map(|_| (rng.below(n as usize) as u32, 0.1 + rng.next_f64())).collect();
            let total: f64 = succ.iter().map(|e| e.1).sum::<f64>() / (0.95 - 0.5 * rng.next_f64());
            succ.iter_mut().for_each(|e| e.1 /= total);
            opq::sparse::sum_duplicates(&mut succ);
            let r = if rng.below(5) == 0 { r } else { [0.0, 0.0] };
            t.push_choice(&succ, r);
        }
        t.end_node();
    }
    t
}

/// `Σ x · r[j]`.
fn total(t: &Transient, x: &[f64], j: usize) -> f64 {
    x.iter().zip(&t.reward).map(|(x, r)| x * r[j]).sum()
}

fn check_flow(t: &Transient, x: &[f64]) {
    let mut balance = vec![0.0; t.n_nodes()];
    balance[t.initial as usize] = -1.0;
    for u in 0..t.n_nodes() {
        for c in t.choices(u) {
            assert!(x[c] >= 0.0);
            balance[u] += x[c];
            for e in t.succs(c) {
                balance[t.succ_node[e] as usize] -= t.succ_prob[e] * x[c];
            }
        }
    }
    assert!(balance.iter().all(|b| b.abs() < 1e-9), "flow residuals {balance:?}");
}

#[test]
fn the_exact_solver_matches_clarabel_on_random_mdps() {
    let mut rng = Rng::new(7);
    let (mut compared, mut mixed) = (0, 0);
    for case in 0..300 {
        let t = random_mdp(&mut rng);
        let ipm = InteriorLp::new(&t, Limits::NONE).unwrap();
        for sign in [1.0, -1.0] {
            let mut f = Frontier::new(&t, sign).unwrap();
            let tmax = total(&t, &frontier::max_task(&t, &opq::control::Cancel::never()).unwrap().x, 1);
            // At the maximum, and a rounding error above it, the threshold is feasible
            // (the pipeline's maximum comes from another product), and no better than
            // any lower threshold.
            let mut last = f64::INFINITY;
            for eps in [0.5 * tmax, tmax, tmax + 5e-10] {
                let s = f.solve(eps).unwrap_or_else(|e| panic!("case {case}: {e:?} at {eps}, maximum {tmax}"));
                check_flow(&t, &s.x);
                let a = sign * total(&t, &s.x, 0);
                assert!((a - s.bound).abs() < 1e-9 && a <= last + 1e-9, "case {case}: {a} (bound {})", s.bound);
                assert!(total(&t, &s.x, 1) >= eps.min(tmax) - 1e-9, "case {case}: misses {eps}");
                last = a;
            }
            for k in 0..=10 {
                let eps = k as f64 / 10.0;
                if (eps - tmax).abs() < 1e-6 {
                    continue; // on the edge of feasibility, either answer is fair
                }
                let exact = f.solve(eps);
                let other = ipm.solve(&t, [sign, 0.0], eps, None, &opq::control::Cancel::never());
                match (exact, other) {
                    (Err(LpError::Infeasible), Err(LpError::Infeasible)) => {
                        assert!(eps > tmax, "case {case}: infeasible at {eps} below the maximum {tmax}");
                    }
                    (Ok(s), Ok(x)) => {
                        check_flow(&t, &s.x);
                        let (a, b) = (sign * total(&t, &s.x, 0), sign * total(&t, &x, 0));
                        assert!((a - b).abs() < 1e-6, "case {case}, sign {sign}, eps {eps}: exact {a}, clarabel {b}");
                        assert!((a - s.bound).abs() < 1e-9, "case {case}: value {a}, dual bound {}", s.bound);
                        assert!(total(&t, &s.x, 1) >= eps - 1e-9, "case {case}: misses the task bound");
                        let randomized =
                            (0..t.n_nodes()).filter(|&u| t.choices(u).filter(|&c| s.x[c] > 1e-12).count() > 1).count();
                        assert!(randomized <= 1, "case {case}: randomizes at {randomized} nodes");
                        mixed += randomized;
                        compared += 1;
                    }
                    (e, o) => {
                        panic!("case {case}, sign {sign}, eps {eps}: exact {:?} vs clarabel {:?}", e.err(), o.err())
                    }
                }
            }
        }
    }
    eprintln!("{compared} optima compared, {mixed} of them randomized at one node");
    // The cases must exercise both outcomes: deterministic optima and mixes.
    assert!(compared > 3000 && mixed > 300, "{compared} optima compared, {mixed} randomized");
}
