//! Every value opq reports is checked by a second route.
//! Seeded simulations on the original MDP, judged by the observer's estimate and the
//! direct LTLf semantics, agree with the LP (the paper's Tables I and II, the power
//! plant's sweep); `opq evaluate` recomputes the compiled policies exactly; the
//! estimate judge agrees with the opaque DFA on every run; bad policy files get
//! `opq::policy` diagnostics, never a panic.

use opq::pipeline::{Compiled, Options, build, compile};
use opq::policy::evaluate::{evaluate, stopping_with, uniform};
use opq::sim::{Model, Simulator, simulate_all};
use opq::syntax::ast::Objective;
use std::path::PathBuf;
use std::process::{Command, Output};

const RUNNING: &str = include_str!("../examples/running_example.opq");
const EXAMPLES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");

fn compiled(src: &str, objective: Option<Objective>) -> Compiled {
    let opts = Options { objective, ..Options::default() };
    compile(src, &opts).unwrap_or_else(|d| panic!("{d:?}")).0
}

fn opq(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_opq")).args(args).output().expect("running opq")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh path in the temp folder, unique per test.
fn temp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("opq-simulate-{}-{name}", std::process::id()))
}

fn example(name: &str) -> Option<String> {
    std::fs::read_to_string(format!("{EXAMPLES}/{name}")).ok()
}

// ------------------------------------------------------------------ agreement with the LP

/// Simulates every threshold and checks what `opq simulate` checks (no difference from
/// the LP beyond 4 standard errors, the judges agree on every run) and that the LP's
/// values are the expected ones. Returns how many of the 95% intervals (value and task)
/// hold the exact value, and how many intervals there were.
fn check_agreement(c: &Compiled, runs: u64, seed: u64, expected: Option<&[f64]>) -> (usize, usize) {
    let reports = simulate_all(c, runs, seed).unwrap();
    assert_eq!(reports.len(), c.results.len());
    let mut covered = 0;
    for (i, r) in reports.iter().enumerate() {
        let problems = r.disagreements();
        assert!(problems.is_empty(), "{}: {problems:?}", c.scenario);
        let inside = |(lo, hi): (f64, f64), x: f64| lo - 1e-9 <= x && x <= hi + 1e-9;
        covered += inside(r.value.ci95(), r.lp_value) as usize + inside(r.task.ci95(), r.lp_task_probability) as usize;
        if let Some(want) = expected {
            assert!((r.lp_value - want[i]).abs() < 1e-6, "LP {} vs the paper's {}", r.lp_value, want[i]);
        }
        let o = &r.outcome;
        assert_eq!((o.opacity_mismatches, o.task_mismatches, o.estimate_misses), (0, 0, 0));
    }
    (covered, 2 * reports.len())
}

const TABLE_ONE: [f64; 3] = [0.7, 0.6, 0.4];
const TABLE_TWO: [f64; 3] = [172.0 / 175.0, 341.0 / 350.0, 169.0 / 175.0];

/// Over many seeds, the 95% intervals hold the exact values about 95% of the time: at
/// least 88% of 2 x 3 x 40 intervals per table (the expected 95% less 4.5 standard
/// deviations of the binomial count), and the simulation never differs by 4 standard
/// errors.
#[test]
fn running_example_intervals_cover_tables_one_and_two() {
    for (objective, table) in [(Objective::Opacity, TABLE_ONE), (Objective::Transparency, TABLE_TWO)] {
        let c = compiled(RUNNING, Some(objective));
        let (mut covered, mut total) = (0, 0);
        for seed in 100..140 {
            let (a, b) = check_agreement(&c, 2_000, seed, Some(&table));
            covered += a;
            total += b;
        }
        let rate = covered as f64 / total as f64;
        eprintln!("{objective:?}: the 95% intervals held the exact value {covered} times of {total} ({rate:.3})");
        assert!(rate >= 0.88, "{objective:?}: coverage {rate}");
    }
}

#[test]
fn running_example_simulation_agrees_with_table_one() {
    let c = compiled(RUNNING, Some(Objective::Opacity));
    check_agreement(&c, 20_000, 1, Some(&TABLE_ONE));
}

#[test]
fn running_example_simulation_agrees_with_table_two() {
    let c = compiled(RUNNING, Some(Objective::Transparency));
    check_agreement(&c, 20_000, 1, Some(&TABLE_TWO));
}

fn check_sweep(file: &str) {
    let Some(src) = example(file) else {
        eprintln!("examples/{file} does not exist; skipped");
        return;
    };
    let c = compiled(&src, None);
    assert!(c.results.len() >= 2, "{file}: a sweep has several thresholds");
    check_agreement(&c, 10_000, 1, None);
}

#[test]
fn power_plant_simulation_agrees_for_every_threshold_of_the_sweep() {
    check_sweep("power_plant.opq");
}

/// The largest example (216,737 product states): about 10 s even in a debug build.
#[test]
fn power_plant_transparency_simulation_agrees_for_every_threshold_of_the_sweep() {
    check_sweep("power_plant_transparency.opq");
}

#[test]
fn random_policies_simulate_to_their_exact_values() {
    // Policies the LP did not produce, on the running example and the power plant: the
    // simulation agrees with the exact evaluation of the induced Markov chain.
    let mut cases = vec![("running_example", RUNNING.to_string())];
    if let Some(src) = example("power_plant.opq") {
        cases.push(("power_plant", src));
    }
    for (name, src) in cases {
        let (b, _) = build(&src, None).unwrap_or_else(|d| panic!("{d:?}"));
        for dist in [uniform(&b.product), stopping_with(&b.product, 0.05), stopping_with(&b.product, 0.01)] {
            let e = evaluate(&b.product, &dist).unwrap();
            let mut sim = Simulator::new(Model::of_built(&b)).unwrap();
            let out = sim.run(&dist, 20_000, 11, |_| {}).unwrap();
            let ph = opq::sim::Proportion { count: out.opaque, runs: out.runs };
            let task = opq::sim::Proportion { count: out.task, runs: out.runs };
            assert!(!ph.disagrees(e.opacity), "{name}: PH {} vs {}", ph.value(), e.opacity);
            assert!(!task.disagrees(e.task_probability), "{name}: task {} vs {}", task.value(), e.task_probability);
            assert_eq!((out.opacity_mismatches, out.task_mismatches, out.estimate_misses), (0, 0, 0), "{name}");
        }
    }
}

#[test]
fn the_thread_count_does_not_change_the_result() {
    let c = compiled(RUNNING, Some(Objective::Opacity));
    let dist = c.results[1].policy.distributions(c.product.n_states());
    let runs = 5 * opq::sim::BLOCK + 17; // a partial last block
    let serial = Simulator::new(Model::of_compiled(&c)).unwrap().run(&dist, runs, 5, |_| {}).unwrap();
    assert_eq!(serial.runs, runs);
    for threads in [1, 2, 3, 8] {
        let mut sim = Simulator::new(Model::of_compiled(&c)).unwrap();
        assert_eq!(sim.run_parallel(&dist, runs, 5, threads).unwrap(), serial, "{threads} threads");
    }
    let other = Simulator::new(Model::of_compiled(&c)).unwrap().run(&dist, runs, 6, |_| {}).unwrap();
    assert_ne!(other, serial, "another seed, other runs");
}

#[test]
fn a_wrong_value_is_flagged_beyond_four_standard_errors() {
    let mut c = compiled(RUNNING, Some(Objective::Opacity));
    c.results[0].value += 0.05; // 0.75 instead of 0.7: ~15 standard errors at 20,000 runs
    let reports = simulate_all(&c, 20_000, 1).unwrap();
    let d = reports[0].disagreements();
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0].code, opq::diag::Code::Simulation);
    assert!(reports[1].disagreements().is_empty());
}

// ------------------------------------------------------------------ the judges

/// Runs many seeded runs of `dist` and counts the runs where the estimate judge and the
/// opaque DFA (run here on the observation word, markers included), or the LTLf
/// evaluation and the task DFA, disagree.
fn judge_disagreements(m: Model, dist: &[Vec<(u32, f64)>], runs: u64, seed: u64) -> (u64, u64, u64) {
    let letters = m.task.letters(m.mdp);
    let mut sim = Simulator::new(m).unwrap();
    let (mut opacity, mut task, mut opaque_runs) = (0u64, 0u64, 0u64);
    let out = sim
        .run(dist, runs, seed, |r| {
            assert_eq!(r.word.first(), Some(&m.opaque.start_letter()));
            assert_eq!(r.word.last(), Some(&m.opaque.end_letter()));
            assert_eq!(r.word.len(), r.states.len() + 1);
            let by_dfa = m.opaque.dfa.accepts(r.word.iter().copied());
            opacity += (by_dfa != r.opaque) as u64;
            let task_by_dfa = m.task.dfa.accepts(r.states.iter().map(|&s| letters[s as usize]));
            task += (task_by_dfa != r.task) as u64;
            opaque_runs += r.opaque as u64;
        })
        .unwrap();
    assert_eq!(out.opacity_mismatches, opacity);
    assert_eq!(out.task_mismatches, task);
    assert_eq!(out.estimate_misses, 0);
    assert_eq!(out.opaque, opaque_runs);
    (opacity, task, opaque_runs)
}

#[test]
fn the_estimate_judge_agrees_with_the_opaque_dfa_on_every_run() {
    // The running example: the uniform policy (it visits everything) and the LP's policies.
    let c = compiled(RUNNING, Some(Objective::Opacity));
    let m = Model::of_compiled(&c);
    let (o, t, opaque) = judge_disagreements(m, &uniform(&c.product), 200_000, 7);
    assert_eq!((o, t), (0, 0));
    assert!(opaque > 0 && opaque < 200_000, "both verdicts occur");
    for r in &c.results {
        let (o, t, _) = judge_disagreements(m, &r.policy.distributions(c.product.n_states()), 50_000, 8);
        assert_eq!((o, t), (0, 0), "threshold {}", r.threshold);
    }
    // The power plant and its variants (a gridworld with sensors and a drone).
    if let Some(src) = example("power_plant.opq") {
        for variant in [None, Some("no_drone"), Some("long_route"), Some("no_sensor3")] {
            let (b, _) = build(&src, variant).unwrap_or_else(|d| panic!("{d:?}"));
            let (o, t, opaque) = judge_disagreements(Model::of_built(&b), &uniform(&b.product), 50_000, 9);
            assert_eq!((o, t), (0, 0), "{variant:?}");
            let _ = opaque;
        }
    }
}

// ------------------------------------------------------------------ the uniform policy

#[test]
fn the_uniform_policy_on_the_running_example() {
    let (b, _) = build(RUNNING, None).unwrap();
    let e = evaluate(&b.product, &uniform(&b.product)).unwrap();
    // The uniform policy over the enabled actions, stop included (1/3 each at s1..s7).
    // The paper reports task 0.3402 and PH 0.275 from 5,000 runs of "a policy that
    // uniformly chooses an action"; under semantics.md (stop is an action like the
    // others) the exact values are lower. An independent Monte-Carlo script written
    // from the definitions gave 0.1182 and 0.1885 (100,000 runs).
    assert!((e.task_probability - 0.118153).abs() < 1e-6, "{e:?}");
    assert!((e.opacity - 0.187545).abs() < 1e-6, "{e:?}");
    // The simulation agrees with the exact values.
    let mut sim = Simulator::new(Model::of_built(&b)).unwrap();
    let out = sim.run(&uniform(&b.product), 100_000, 3, |_| {}).unwrap();
    let ph = opq::sim::Proportion { count: out.opaque, runs: out.runs };
    let task = opq::sim::Proportion { count: out.task, runs: out.runs };
    assert!(!ph.disagrees(e.opacity), "{} vs {}", ph.value(), e.opacity);
    assert!(!task.disagrees(e.task_probability), "{} vs {}", task.value(), e.task_probability);
}

// ------------------------------------------------------------------ the command line

fn running_example_path() -> String {
    format!("{EXAMPLES}/running_example.opq")
}

/// `opq compile --format json` of the running example, written to a temp file.
fn compiled_policy_file(name: &str, objective: &str) -> (PathBuf, serde_json::Value) {
    let path = temp(name);
    let out = opq(&[
        "compile",
        &running_example_path(),
        "--objective",
        objective,
        "--format",
        "json",
        "--no-timings",
        "-o",
        path.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    (path, v)
}

#[test]
fn exact_evaluation_of_the_compiled_policy_equals_the_lp_value() {
    for objective in ["opacity", "transparency"] {
        let (path, compiled) = compiled_policy_file(&format!("exact-{objective}.json"), objective);
        // The value is the objective's: the command line's over the scenario's.
        let p = path.to_str().unwrap();
        let out =
            opq(&["evaluate", &running_example_path(), "--policy", p, "--objective", objective, "--format", "json"]);
        assert!(out.status.success(), "{}", stderr(&out));
        let ev: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let want = compiled["results"].as_array().unwrap();
        let got = ev["results"].as_array().unwrap();
        assert_eq!(got.len(), want.len());
        assert_eq!(ev["objective"], objective);
        for (g, w) in got.iter().zip(want) {
            let (gv, wv) = (g["value"].as_f64().unwrap(), w["value"].as_f64().unwrap());
            assert!((gv - wv).abs() < 1e-6, "{objective}: {gv} vs {wv}");
            let (gt, wt) = (g["task_probability"].as_f64().unwrap(), w["task_probability"].as_f64().unwrap());
            assert!((gt - wt).abs() < 1e-6, "task {gt} vs {wt}");
            assert_eq!(g["recorded_value"], w["value"], "the file's own value, read back");
        }
        // --threshold picks one policy.
        let out = opq(&[
            "evaluate",
            &running_example_path(),
            "--policy",
            path.to_str().unwrap(),
            "--threshold",
            "0.6",
            "--format",
            "json",
        ]);
        assert!(out.status.success(), "{}", stderr(&out));
        let ev: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(ev["results"].as_array().unwrap().len(), 1);
        assert_eq!(ev["results"][0]["threshold"].as_f64(), Some(0.6));
        let out = opq(&["evaluate", &running_example_path(), "--policy", path.to_str().unwrap(), "--threshold", "0.5"]);
        assert_eq!(out.status.code(), Some(1));
        assert!(stderr(&out).contains("opq::policy"), "{}", stderr(&out));
        let _ = std::fs::remove_file(path);
    }
}

#[test]
fn uniform_evaluation_from_the_command_line() {
    let out = opq(&["evaluate", &running_example_path(), "--uniform", "--format", "json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let ev: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(ev["policy"], "uniform");
    let t = ev["results"][0]["task_probability"].as_f64().unwrap();
    assert!((t - 0.118153).abs() < 1e-6, "{t}");
    let out = opq(&["evaluate", &running_example_path(), "--uniform", "--threshold", "0.4"]);
    assert_eq!(out.status.code(), Some(2), "--threshold picks a policy of a file");
}

#[test]
fn the_same_seed_gives_byte_identical_output() {
    let f = running_example_path();
    let run = |seed: &str, format: &str| {
        let o = opq(&["simulate", &f, "--runs", "3000", "--seed", seed, "--format", format]);
        assert!(o.status.success(), "{}", stderr(&o));
        o.stdout
    };
    assert_eq!(run("42", "json"), run("42", "json"));
    assert_eq!(run("42", "table"), run("42", "table"));
    assert_ne!(run("42", "json"), run("43", "json"));
    // The documented JSON shape; a threshold's row does not depend on the others.
    let all: serde_json::Value = serde_json::from_slice(&run("42", "json")).unwrap();
    assert_eq!(all["scenario"], "running_example");
    assert_eq!(all["objective"], "opacity");
    assert_eq!(all["runs"], 3000);
    assert_eq!(all["seed"], 42);
    let r = &all["results"][1];
    assert_eq!(all["reference"], "LP");
    for k in [
        "threshold",
        "value",
        "simulated_value",
        "value_ci95",
        "task_probability",
        "simulated_task_probability",
        "task_probability_ci95",
    ] {
        assert!(!r[k].is_null(), "missing {k}");
    }
    let one = opq(&["simulate", &f, "--runs", "3000", "--seed", "42", "--threshold", "0.6", "--format", "json"]);
    let one: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    assert_eq!(one["results"][0], *r);
    // The default: 5000 runs, seed 1.
    let d = opq(&["simulate", &f, "--format", "json"]);
    let d: serde_json::Value = serde_json::from_slice(&d.stdout).unwrap();
    assert_eq!((d["runs"].as_u64(), d["seed"].as_u64()), (Some(5000), Some(1)));
}

/// Writes `text` as a policy file and runs `opq evaluate` on it: must exit 1 with an
/// `opq::policy` diagnostic containing `needle`.
fn rejects(name: &str, text: &str, needle: &str) {
    let path = temp(name);
    std::fs::write(&path, text).unwrap();
    let out = opq(&["evaluate", &running_example_path(), "--policy", path.to_str().unwrap(), "--format", "json"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{name}: {err}");
    assert!(err.contains("opq::policy"), "{name}: {err}");
    assert!(err.contains(needle), "{name}: expected `{needle}` in {err}");
    assert!(!err.contains("panicked"), "{name}: {err}");
    assert!(out.stdout.is_empty(), "{name}");
    let _ = std::fs::remove_file(path);
}

#[test]
fn wrong_policy_files_get_diagnostics_not_panics() {
    let (path, good) = compiled_policy_file("good.json", "opacity");
    let text = std::fs::read_to_string(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    let rows = |v: &mut serde_json::Value| v["results"][0]["policy"].as_array_mut().unwrap().clone();
    let find = |v: &serde_json::Value, state: &str| {
        v["results"][0]["policy"].as_array().unwrap().iter().position(|r| r["mdp_state"] == state).unwrap()
    };

    // Probabilities that do not sum to 1.
    let mut v = good.clone();
    let i = find(&v, "s1");
    let acts = v["results"][0]["policy"][i]["actions"].as_object_mut().unwrap();
    let k = acts.keys().next().unwrap().clone();
    acts.insert(k, serde_json::json!(0.5));
    acts.insert("stop".into(), serde_json::json!(0.1));
    rejects("sum.json", &v.to_string(), "not 1");

    // An unknown state.
    let mut v = good.clone();
    v["results"][0]["policy"][i]["mdp_state"] = "s99".into();
    rejects("state.json", &v.to_string(), "unknown state `s99`");

    // An unknown action, and an action not enabled at its state.
    let mut v = good.clone();
    v["results"][0]["policy"][i]["actions"] = serde_json::json!({"jump": 1.0});
    rejects("action.json", &v.to_string(), "unknown action `jump`");
    let mut v = good.clone();
    let top = find(&v, "start");
    v["results"][0]["policy"][top]["actions"] = serde_json::json!({"stop": 1.0});
    rejects("enabled.json", &v.to_string(), "not enabled");

    // A state the policy reaches but does not cover.
    let mut v = good.clone();
    let mut r = rows(&mut v);
    r.remove(find(&v, "s1"));
    v["results"][0]["policy"] = serde_json::Value::Array(r);
    rejects("uncovered.json", &v.to_string(), "does not cover");

    // Malformed JSON: serde's message with the line and column.
    rejects("malformed.json", &text[..text.len() / 2], "line");
    rejects("garbage.json", "{\"results\": [{\"policy\": 3}]}", "expected a sequence");

    // A policy file of no policy at all.
    rejects("empty.json", "{\"results\": []}", "no results");
}

/// The runs in all (per policy times policies) are bounded, `--max-runs` moves the
/// bound, and a policy file's policies count as compiled ones do. Refused counts cost
/// no run: each refusal returns at once.
#[test]
fn the_runs_in_all_are_bounded_and_the_bound_can_be_raised() {
    let ex = running_example_path();
    // Three thresholds of 3,000 runs: 9,000 in all.
    let ok = opq(&["simulate", &ex, "--runs", "3000", "--max-runs", "9000", "--format", "json"]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let refused = opq(&["simulate", &ex, "--runs", "3001", "--max-runs", "9000", "--format", "json"]);
    assert_eq!(refused.status.code(), Some(1));
    assert!(refused.stdout.is_empty());
    let err = stderr(&refused);
    assert!(err.contains("opq::limit") && err.contains("--max-runs 9003"), "{err}");
    // Above the default bound, refused before compiling; raised, the count is allowed.
    let huge = opq(&["simulate", &ex, "--runs", "18446744073709551615", "--threshold", "0.5"]);
    assert_eq!(huge.status.code(), Some(1));
    assert!(stderr(&huge).contains("opq::limit"), "{}", stderr(&huge));
    let (path, _) = compiled_policy_file("max-runs.json", "opacity");
    let p = path.to_str().unwrap();
    let ok = opq(&["simulate", &ex, "--policy", p, "--runs", "2000", "--max-runs", "6000", "--format", "json"]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let refused = opq(&["simulate", &ex, "--policy", p, "--runs", "2001", "--max-runs", "6000"]);
    assert_eq!(refused.status.code(), Some(1));
    assert!(stderr(&refused).contains("2,001 runs for each of 3 policies"), "{}", stderr(&refused));
}
