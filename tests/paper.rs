//! The paper's running example (Example 1, Fig. 1): Tables I and II, and the properties
//! that must hold around them.

use opq::lp::Solver;
use opq::pipeline::{Options, compile};
use opq::syntax::ast::Objective;

const RUNNING: &str = include_str!("../examples/running_example.opq");

fn run_with(solver: Solver, objective: Objective, thresholds: &[f64]) -> Vec<(f64, f64)> {
    let opts =
        Options { objective: Some(objective), thresholds: Some(thresholds.to_vec()), solver, ..Options::default() };
    let (c, _) = compile(RUNNING, &opts).unwrap_or_else(|d| panic!("{d:?}"));
    c.results.iter().map(|r| (r.value, r.task_probability)).collect()
}

/// The default solver's values, checked against clarabel's on the same thresholds.
fn run(objective: Objective, thresholds: &[f64]) -> Vec<(f64, f64)> {
    let exact = run_with(Solver::PolicyIteration, objective, thresholds);
    let ipm = run_with(Solver::Clarabel, objective, thresholds);
    for (i, (a, b)) in exact.iter().zip(&ipm).enumerate() {
        assert!((a.0 - b.0).abs() < 1e-6, "threshold {}: policy iteration {} vs clarabel {}", thresholds[i], a.0, b.0);
    }
    exact
}

#[test]
fn table_one_max_opacity() {
    // Reference values (shared/design/reference-values.md): 0.7, 0.6, 0.4.
    let got = run(Objective::Opacity, &[0.4, 0.6, 0.8]);
    for ((v, task), (want, eps)) in got.iter().zip([(0.7, 0.4), (0.6, 0.6), (0.4, 0.8)]) {
        assert!((v - want).abs() < 1e-6, "PH {v} vs {want}");
        assert!(*task >= eps - 1e-6, "task {task} < {eps}");
    }
}

#[test]
fn table_two_max_transparency() {
    // Exact values 172/175, 341/350, 169/175.
    let got = run(Objective::Transparency, &[0.4, 0.6, 0.8]);
    for ((v, task), (want, eps)) in got.iter().zip([(172.0 / 175.0, 0.4), (341.0 / 350.0, 0.6), (169.0 / 175.0, 0.8)]) {
        assert!((v - want).abs() < 1e-6, "PT {v} vs {want}");
        assert!(*task >= eps - 1e-6, "task {task} < {eps}");
    }
}

#[test]
fn values_are_monotone_in_the_threshold() {
    let ts: Vec<f64> = (0..=20).map(|i| i as f64 / 20.0).collect();
    let ph = run(Objective::Opacity, &ts);
    let pt = run(Objective::Transparency, &ts);
    for w in ph.windows(2) {
        assert!(w[1].0 <= w[0].0 + 1e-7, "max PH rose with the threshold: {w:?}");
    }
    for w in pt.windows(2) {
        assert!(w[1].0 <= w[0].0 + 1e-7, "max PT rose with the threshold: {w:?}");
    }
    for (i, t) in ts.iter().enumerate() {
        assert!(ph[i].1 >= t - 1e-6 && pt[i].1 >= t - 1e-6);
        // Max opacity plus max transparency is at least 1 (the same policy gives PH + PT = 1).
        assert!(ph[i].0 + pt[i].0 >= 1.0 - 1e-6);
    }
}

#[test]
fn unconstrained_opacity_is_the_best_and_full_task_is_feasible() {
    // From s4 nothing else is reachable: task 1 is achievable (s4 can be reached surely).
    let r = run(Objective::Opacity, &[1.0]);
    assert!(r[0].1 >= 1.0 - 1e-6);
    let free = run(Objective::Opacity, &[0.0]);
    assert!(free[0].0 >= 0.7 - 1e-6);
}

#[test]
fn infeasible_threshold_names_the_largest_achievable_probability() {
    // A task that needs s1 twice in a row, which never happens.
    let src = RUNNING.replace("task   F s4", "task   F (s1 & X s1)");
    for solver in [Solver::PolicyIteration, Solver::Clarabel] {
        let opts = Options { thresholds: Some(vec![0.5]), solver, ..Options::default() };
        let err = compile(&src, &opts).err().expect("infeasible");
        assert_eq!(err[0].code, opq::diag::Code::Infeasible);
        assert!(err[0].message.contains("largest achievable task probability is 0.000000"), "{}", err[0].message);
    }
}

#[test]
fn opaque_dfa_equals_the_determinized_intersection() {
    let (built, _) = opq::pipeline::build(RUNNING, None).unwrap();
    let by_pairs = opq::opacity::build_by_intersection(&built.mdp, &built.secret);
    assert_eq!(built.opaque.dfa, by_pairs);
}

static HEARD: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

fn hear(what: &str) {
    HEARD.lock().unwrap().push(what.to_string());
}

/// A long clarabel solve tells the progress hook each iteration, per threshold.
#[test]
fn the_progress_hook_hears_clarabels_iterations() {
    let opts = Options {
        thresholds: Some(vec![0.6]),
        solver: Solver::Clarabel,
        progress: Some(opq::control::Progress::new(hear)),
        ..Options::default()
    };
    compile(RUNNING, &opts).unwrap_or_else(|d| panic!("{d:?}"));
    let heard = HEARD.lock().unwrap();
    let iterations = |what: &str| heard.iter().filter(|m| m.starts_with("clarabel") && m.contains(what)).count();
    assert!(iterations("the largest task probability: iteration") >= 2, "{heard:?}");
    assert!(iterations("threshold 0.6: iteration") >= 2, "{heard:?}");
    let stage =
        heard.iter().position(|m| m.starts_with("solving the occupancy LP")).expect("the LP stage is announced");
    assert!(heard[stage..].iter().any(|m| m.contains("threshold 0.6: iteration 1,")), "{heard:?}");
}
