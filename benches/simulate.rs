//! Simulation speed (100,000 runs of the power plant in under 2 s, release):
//! `cargo bench --bench simulate [-- RUNS]`.
//!
//! Times `opq simulate`'s work for each LP policy of the shipped gridworld and the
//! running example, and for two random policies that need no LP (the uniform one and
//! one that stops with probability 0.02 at each step, for long runs), on one thread and
//! on all of them (what `opq simulate` uses). Each timing starts from a fresh simulator
//! (tables and an empty estimate cache), so it is what one `opq simulate` call pays
//! after compiling.

use opq::pipeline::{Options, build, compile};
use opq::policy::evaluate::{stopping_with, uniform};

use opq::sim::{Model, Outcome, Simulator, simulate_all};
use std::time::Instant;

/// One timing; `sets` is the number of observer estimates met (serial runs only: parallel
/// runs work on copies of the cache).
fn line(label: &str, secs: f64, out: &Outcome, sets: &str) {
    let n = out.runs as f64;
    println!(
        "  {label:<26} {:>8.1} ms  {:>6.2} M moves/s  mean {:>6.2} moves/run  PH {:.4}  task {:.4}  estimates {sets}",
        secs * 1e3,
        out.steps as f64 / secs / 1e6,
        out.steps as f64 / n,
        out.opaque as f64 / n,
        out.task as f64 / n
    );
}

/// Times a policy serially and on every core, from fresh simulators; both must agree.
/// Times a policy serially and on every core; returns the time on every core.
fn time(model: Model, label: &str, dist: &[Vec<(u32, f64)>], runs: u64) -> f64 {
    let t = Instant::now();
    let mut sim = Simulator::new(model).expect("simulator");
    let serial = sim.run(dist, runs, 1, |_| {}).expect("simulation");
    line(&format!("{label}, 1 thread"), t.elapsed().as_secs_f64(), &serial, &sim.estimate_sets().to_string());
    let t = Instant::now();
    let mut sim = Simulator::new(model).expect("simulator");
    let parallel = sim.run_parallel(dist, runs, 1, 0).expect("simulation");
    let secs = t.elapsed().as_secs_f64();
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    line(&format!("{label}, {threads} threads"), secs, &parallel, "-");
    assert_eq!(serial, parallel, "the thread count changed the result");
    secs
}

fn main() {
    let runs: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(100_000);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/examples");
    for file in ["power_plant.opq", "running_example.opq"] {
        let Ok(src) = std::fs::read_to_string(format!("{dir}/{file}")) else {
            println!("{file}: missing");
            continue;
        };
        println!("{file}: {runs} runs per policy");
        match compile(&src, &Options::default()) {
            Ok((c, _)) => {
                let mut slowest: f64 = 0.0;
                for r in &c.results {
                    let dist = r.policy.distributions(c.product.n_states());
                    let secs = time(Model::of_compiled(&c), &format!("LP policy at {}", r.threshold), &dist, runs);
                    slowest = slowest.max(secs);
                }
                if file == "power_plant.opq" && runs == 100_000 {
                    // The target: 100,000 runs of a power-plant policy.
                    let verdict = if slowest < 2.0 { "met" } else { "MISSED" };
                    println!("  slowest policy: {slowest:.3} s for {runs} runs  [target < 2 s: {verdict}]");
                }
                // What `opq simulate` reports, with the 4-standard-error check.
                let reports = simulate_all(&c, runs, 1).expect("simulation");
                for r in &reports {
                    for d in r.disagreements() {
                        println!("    disagreement: {}", d.message);
                    }
                }
            }
            Err(d) => println!("  (compile failed, LP policies not timed: {})", d[0].message),
        }
        let (b, _) = build(&src, None).expect("build");
        for (label, dist) in [("uniform", uniform(&b.product)), ("stop 0.02", stopping_with(&b.product, 0.02))] {
            let _ = time(Model::of_built(&b), label, &dist, runs);
        }
    }
}
