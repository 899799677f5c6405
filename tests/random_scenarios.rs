//! Random explicit scenarios through the whole pipeline with both LP solvers: end
//! components everywhere (self-loops, closed cycles, sinks), so the MEC quotient and the
//! recovery of the moves inside MECs are exercised, and every answer is checked by the
//! pipeline itself (flows, task bound, dual bound, exact re-evaluation of the policy).

use opq::diag::Code;
use opq::lp::Solver;
use opq::pipeline::{Options, compile};
use opq::sim::Rng;
use opq::syntax::ast::Objective;

#[path = "support/random_scenario.rs"]
mod random_scenario;
use random_scenario::scenario;

#[test]
fn both_solvers_agree_on_random_scenarios() {
    let mut rng = Rng::new(2026);
    let ts = [0.0, 0.25, 0.5, 0.75, 1.0];
    let (mut compared, mut infeasible, mut with_mecs) = (0, 0, 0);
    for case in 0..200 {
        let src = scenario(&mut rng);
        for objective in [Objective::Opacity, Objective::Transparency] {
            let run = |solver| {
                let opts =
                    Options { objective: Some(objective), thresholds: Some(ts.to_vec()), solver, ..Options::default() };
                compile(&src, &opts)
            };
            match (run(Solver::PolicyIteration), run(Solver::Clarabel)) {
                (Ok((a, _)), Ok((b, _))) => {
                    // The LP's rows are its MEC quotient's nodes (plus the task row): fewer
                    // than the states it was built on when end components were collapsed.
                    with_mecs += (a.stats.lp_constraints - 1 < a.quotient_states) as usize;
                    for (x, y) in a.results.iter().zip(&b.results) {
                        assert!(
                            (x.value - y.value).abs() < 1e-6,
                            "case {case}, {objective:?}, threshold {}: {} vs clarabel {}\n{src}",
                            x.threshold,
                            x.value,
                            y.value
                        );
                        compared += 1;
                    }
                }
                (Err(a), Err(b)) => {
                    // Both refuse, for the same reason (a threshold above the maximum).
                    assert_eq!(a[0].code, b[0].code, "case {case}: {:?} vs {:?}\n{src}", a[0].message, b[0].message);
                    assert_eq!(a[0].code, Code::Infeasible, "case {case}: {}\n{src}", a[0].message);
                    infeasible += 1;
                }
                (a, b) => panic!(
                    "case {case}, {objective:?}: one solver failed\n{:?}\n{:?}\n{src}",
                    a.err().map(|d| d[0].message.clone()),
                    b.err().map(|d| d[0].message.clone())
                ),
            }
        }
    }
    eprintln!(
        "{compared} thresholds compared, {infeasible} sweeps infeasible at some threshold, {with_mecs} sweeps with end components"
    );
    assert!(compared > 1000 && with_mecs > 100, "{compared} comparisons, {with_mecs} with end components");
}
