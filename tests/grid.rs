//! Gridworld lowering (semantics.md §4) and the power plant case study (Section VI).

use opq::model::Mdp;
use opq::pipeline::{Options, build, compile};

const PLANT: &str = include_str!("../examples/power_plant.opq");

/// A 4 x 3 grid:          0  1  2  3
///                        4 [5] 6  7      [5] wall, 7 alarm
///                        8  9 10 11
const SMALL: &str = "scenario small
grid 4 x 3
walls 5
alarms 7
slip 0.6
start 0
region goal = 11
sensor s binary covers 1 2
drone d route 8 9 10 move 0.5 camera north
task F goal
secret F goal
objective opacity
thresholds 0.5
";

fn mdp(src: &str) -> Mdp {
    build(src, None).unwrap_or_else(|d| panic!("{d:?}")).0.mdp
}

fn state(m: &Mdp, name: &str) -> u32 {
    m.state_names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no state {name}: {:?}", m.state_names))
        as u32
}

/// The successors of `(s, action)` as `(state name, probability)`, sorted by name.
fn row(m: &Mdp, s: u32, action: &str) -> Vec<(String, f64)> {
    let a = m.action_names.iter().position(|x| x == action).unwrap() as u32;
    let r = m.rows(s).find(|&r| m.row_action[r] == a).expect("action enabled");
    let mut v: Vec<(String, f64)> =
        m.succs(r).map(|i| (m.state_names[m.succ_target[i] as usize].clone(), m.succ_prob[i])).collect();
    v.sort_by(|x, y| x.0.cmp(&y.0));
    v
}

fn assert_row(got: Vec<(String, f64)>, want: &[(&str, f64)]) {
    assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
    for ((g, p), (w, q)) in got.iter().zip(want) {
        assert_eq!(g, w, "{got:?}");
        assert!((p - q).abs() < 1e-12, "{g}: {p} vs {q}");
    }
}

#[test]
fn corner_cell_bounces_off_the_border() {
    let m = mdp(SMALL);
    let s0 = state(&m, "0(0,0) d@8>9");
    // N from the corner: north (0.6) and west (0.2) bounce, east (0.2) moves; the drone
    // advances to 9 with 0.5 (still heading east) or stays.
    assert_row(
        row(&m, s0, "N"),
        &[("0(0,0) d@8>9", 0.4), ("0(0,0) d@9>10", 0.4), ("1(0,1) d@8>9", 0.1), ("1(0,1) d@9>10", 0.1)],
    );
}

#[test]
fn cell_next_to_a_wall_and_the_drone_turning_point() {
    let m = mdp(SMALL);
    // Reach 1 with the drone at 10 (it turned around on arriving at the route's end).
    let s = state(&m, "1(0,1) d@10>9");
    // S from 1 hits the wall at 5: stays with 0.6, slips west to 0 and east to 2. The
    // drone at the end moves back towards 9 with 0.5, heading west.
    assert_row(
        row(&m, s, "S"),
        &[
            ("0(0,0) d@10>9", 0.1),
            ("0(0,0) d@9>8", 0.1),
            ("1(0,1) d@10>9", 0.3),
            ("1(0,1) d@9>8", 0.3),
            ("2(0,2) d@10>9", 0.1),
            ("2(0,2) d@9>8", 0.1),
        ],
    );
    // From the middle of the route heading west, the drone reaches 8 and turns east.
    let s = state(&m, "1(0,1) d@9>8");
    assert!(row(&m, s, "W").iter().any(|(n, _)| n == "0(0,0) d@8>9"));
}

#[test]
fn alarm_cells_allow_only_stop_and_every_row_sums_to_one() {
    let m = mdp(SMALL);
    let alarms: Vec<u32> = (0..m.n_states() as u32).filter(|&s| m.state_names[s as usize].starts_with("7(")).collect();
    assert!(!alarms.is_empty(), "the alarm cell is reachable");
    for s in alarms {
        assert!(m.rows(s).is_empty(), "an alarm cell disables the robot");
    }
    for r in 0..m.row_action.len() {
        let total: f64 = m.succs(r).map(|i| m.succ_prob[i]).sum();
        assert!((total - 1.0).abs() < 1e-12);
    }
    assert!(!m.state_names.iter().any(|n| n.starts_with("5(")), "walls are not states");
}

#[test]
fn observations_carry_sensor_readings_and_the_drones_camera() {
    let m = mdp(SMALL);
    // Moving into 4 (row 1) while the drone is at 8: its camera looks north at 4.
    let s0 = state(&m, "0(0,0) d@8>9");
    let a = m.action_names.iter().position(|x| x == "S").unwrap() as u32;
    let r = m.rows(s0).find(|&r| m.row_action[r] == a).unwrap();
    let seen = m
        .succs(r)
        .find(|&i| m.state_names[m.succ_target[i] as usize] == "4(1,0) d@8>9")
        .map(|i| m.obs_names[m.succ_obs[i] as usize].clone())
        .unwrap();
    assert_eq!(seen, "s:off d@8:4");
}

fn sweep(variant: Option<&str>, thresholds: &[f64]) -> Vec<(f64, f64)> {
    let opts =
        Options { thresholds: Some(thresholds.to_vec()), variant: variant.map(str::to_string), ..Options::default() };
    let (c, _) = compile(PLANT, &opts).unwrap_or_else(|d| panic!("{d:?}"));
    c.results.iter().map(|r| (r.value, r.task_probability)).collect()
}

#[test]
fn power_plant_sweep_is_monotone_and_meets_every_threshold() {
    let ts = [0.4, 0.6, 0.7, 0.8, 0.95];
    let r = sweep(None, &ts);
    for (i, &(v, task)) in r.iter().enumerate() {
        assert!(task >= ts[i] - 1e-6, "task {task} below {}", ts[i]);
        assert!((0.0..=1.0 + 1e-9).contains(&v));
        if i > 0 {
            assert!(v <= r[i - 1].0 + 1e-7, "opacity rose with the threshold: {r:?}");
        }
    }
}

#[test]
fn a_coarser_observer_never_lowers_the_maximal_opacity() {
    let ts = [0.6, 0.8, 0.95];
    let base = sweep(None, &ts);
    for variant in ["no_drone", "no_sensor3"] {
        let v = sweep(Some(variant), &ts);
        for i in 0..ts.len() {
            assert!(v[i].0 >= base[i].0 - 1e-6, "{variant} at {}: {} < {}", ts[i], v[i].0, base[i].0);
        }
    }
}

/// The two LP solvers are independent routes to the same optimum: policy iteration with
/// the multiplier search, and clarabel's interior-point method on the same quotient LP.
#[test]
fn power_plant_sweep_is_the_same_with_either_solver() {
    let ts = [0.4, 0.6, 0.7, 0.8, 0.95];
    let run = |solver| {
        let opts = Options { thresholds: Some(ts.to_vec()), solver, ..Options::default() };
        let (c, _) = compile(PLANT, &opts).unwrap_or_else(|d| panic!("{d:?}"));
        c.results.iter().map(|r| r.value).collect::<Vec<_>>()
    };
    let exact = run(opq::lp::Solver::PolicyIteration);
    let ipm = run(opq::lp::Solver::Clarabel);
    for i in 0..ts.len() {
        assert!((exact[i] - ipm[i]).abs() < 1e-6, "at {}: {} vs {}", ts[i], exact[i], ipm[i]);
    }
    // With the sensor coverages chosen in the example (the paper's figure is missing),
    // these are the values both solvers and the simulation agree on.
    for (got, want) in exact.iter().zip([1.0, 0.915885, 0.741260, 0.5, 0.125]) {
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
    }
}

/// A threshold's policy is the same whether it is compiled alone or in a sweep (each
/// threshold's multiplier search starts from the same two vertices).
#[test]
fn a_thresholds_policy_does_not_depend_on_the_rest_of_the_sweep() {
    let policy_at = |ts: &[f64], i: usize| {
        let opts = Options { thresholds: Some(ts.to_vec()), ..Options::default() };
        let (c, _) = compile(PLANT, &opts).unwrap_or_else(|d| panic!("{d:?}"));
        c.results[i].policy.clone()
    };
    assert_eq!(policy_at(&[0.7], 0), policy_at(&[0.4, 0.6, 0.7, 0.8], 2));
    assert_eq!(policy_at(&[0.95], 0), policy_at(&[0.8, 0.95], 1));
}
