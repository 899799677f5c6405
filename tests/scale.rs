//! The exact solver where it used to give up: long task
//! chains, and grids with two drones, against clarabel. The large instances are in
//! `cargo bench --bench scale`.

use opq::diag::Code;
use opq::lp::Solver;
use opq::pipeline::{Options, compile};
use opq::syntax::ast::Objective;

const RUNNING: &str = include_str!("../examples/running_example.opq");
const TWO_DRONES: &str = include_str!("scale/two_drones_small.opq");

/// The values of every threshold, with the solver's name checked and no fallback taken.
fn values(source: &str, solver: Solver, objective: Objective, thresholds: &[f64]) -> Vec<f64> {
    let opts = Options {
        objective: Some(objective),
        thresholds: Some(thresholds.to_vec()),
        solver,
        variant: None,
        ..Options::default()
    };
    let (c, warnings) = compile(source, &opts).unwrap_or_else(|d| panic!("{d:?}"));
    assert!(
        warnings.iter().all(|w| w.code != Code::SolverFallback),
        "the exact solver fell back to clarabel: {warnings:?}"
    );
    assert_eq!(c.stats.solver, solver.name());
    c.results.iter().map(|r| r.value).collect()
}

/// `task X X … X s4` with 480 and 999 `X`s: the default solver used to fail ("the
/// policy reaches product state 0, where the occupancy is zero", and with 1,000 `X`s "did
/// not settle within 1000 rounds"); clarabel gave 0.7, and so must the exact route. 999
/// is the deepest chain the formula parser accepts (`opq::nesting` refuses level 1001;
/// tests/limits.rs checks that edge).
#[test]
fn long_task_chains_are_solved_exactly() {
    // The formula parser recurses on `X`; a large stack keeps this test about the solver.
    let run = || {
        for n in [480, 999] {
            let task = format!("task   {}s4", "X ".repeat(n));
            let source = RUNNING.replace("task   F s4", &task);
            assert_ne!(source, RUNNING);
            let exact = values(&source, Solver::PolicyIteration, Objective::Opacity, &[0.5]);
            let ipm = values(&source, Solver::Clarabel, Objective::Opacity, &[0.5]);
            assert!((exact[0] - 0.7).abs() < 1e-6, "{n} X: PH {}", exact[0]);
            assert!((exact[0] - ipm[0]).abs() < 1e-6, "{n} X: {} vs clarabel {}", exact[0], ipm[0]);
        }
    };
    std::thread::Builder::new().stack_size(256 << 20).spawn(run).unwrap().join().unwrap();
}

/// A small grid with two drones (end components everywhere: the robot can wander while
/// the drones fly): both solvers agree at every threshold, for both objectives.
#[test]
fn two_drones_agree_with_clarabel() {
    let eps = [0.4, 0.6, 0.8];
    for objective in [Objective::Opacity, Objective::Transparency] {
        let exact = values(TWO_DRONES, Solver::PolicyIteration, objective, &eps);
        let ipm = values(TWO_DRONES, Solver::Clarabel, objective, &eps);
        for (i, (a, b)) in exact.iter().zip(&ipm).enumerate() {
            assert!((a - b).abs() < 1e-6, "{objective:?} at {}: {a} vs clarabel {b}", eps[i]);
        }
    }
}

/// Thresholds below the objective's own task probability share one optimum: the sweep
/// recovers and checks its occupancy once and the pipeline lifts and evaluates it once,
/// and each threshold still gets exactly what it gets compiled alone.
#[test]
fn thresholds_with_one_optimum_share_their_work() {
    let compiled = |thresholds: &[f64]| {
        let opts = Options { thresholds: Some(thresholds.to_vec()), ..Options::default() };
        compile(RUNNING, &opts).unwrap_or_else(|d| panic!("{d:?}")).0
    };
    let both = compiled(&[0.05, 0.1]);
    let (a, b) = (&both.results[0], &both.results[1]);
    assert_eq!(a.policy, b.policy, "one optimum below both thresholds");
    for (i, eps) in [0.05, 0.1].into_iter().enumerate() {
        let alone = compiled(&[eps]);
        let (r, s) = (&both.results[i], &alone.results[0]);
        assert_eq!((r.value, r.task_probability), (s.value, s.task_probability), "at {eps}");
        assert_eq!(r.policy, s.policy, "at {eps}");
    }
}
