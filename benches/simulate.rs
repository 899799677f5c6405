//! Simulation speed (issue 5: 100,000 runs of the power plant in under 2 s, release):
//! `cargo bench --bench simulate [-- RUNS]`.
//!
//! Times `opq simulate`'s work for each LP policy of the shipped gridworld and the
//! running example, and for two random policies that need no LP (the uniform one and
//! one that stops with probability 0.02 at each step, for long runs). Each timing starts
//! from a fresh simulator (tables and an empty estimate cache), so it is what one
//! `opq simulate` call pays after compiling.

use opq::pipeline::{Options, build, compile};
use opq::policy::evaluate::uniform;
use opq::product::{ProductMdp, STOP};
use opq::sim::{Model, Simulator, simulate_with};
use std::time::Instant;

/// Stops with probability `stop`, else picks one of the other enabled actions uniformly.
fn rarely_stopping(p: &ProductMdp, stop: f64) -> Vec<Vec<(u32, f64)>> {
    (0..p.n_states() as u32)
        .map(|v| {
            let cs: Vec<usize> = p.choices(v).collect();
            let moves = cs.iter().filter(|&&c| p.choice_action[c] != STOP).count();
            let has_stop = moves < cs.len();
            cs.iter()
                .map(|&c| {
                    let pr = if !has_stop || moves == 0 {
                        1.0 / cs.len() as f64
                    } else if p.choice_action[c] == STOP {
                        stop
                    } else {
                        (1.0 - stop) / moves as f64
                    };
                    (c as u32, pr)
                })
                .collect()
        })
        .collect()
}

fn line(label: &str, secs: f64, runs: u64, steps: u64, value: f64, task: f64, sets: usize) {
    println!(
        "  {label:<22} {:>8.1} ms  {:>6.2} M moves/s  mean {:>6.2} moves/run  PH/PT {value:.4}  task {task:.4}  estimates {sets}",
        secs * 1e3,
        steps as f64 / secs / 1e6,
        steps as f64 / runs as f64
    );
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
                for i in 0..c.results.len() {
                    let t = Instant::now();
                    let mut sim = Simulator::new(Model::of_compiled(&c)).expect("simulator");
                    let r = simulate_with(&mut sim, &c, i, runs, 1).expect("simulation");
                    let secs = t.elapsed().as_secs_f64();
                    let label = format!("LP policy at {}", r.threshold);
                    line(&label, secs, runs, r.outcome.steps, r.value.value(), r.task.value(), sim.estimate_sets());
                    if !r.disagreements().is_empty() {
                        println!("    disagreement: {:?}", r.disagreements());
                    }
                }
            }
            Err(d) => println!("  (compile failed, LP policies not timed: {})", d[0].message),
        }
        let (b, _) = build(&src, None).expect("build");
        for (label, dist) in [("uniform", uniform(&b.product)), ("stop 0.02", rarely_stopping(&b.product, 0.02))] {
            let t = Instant::now();
            let mut sim = Simulator::new(Model::of_built(&b)).expect("simulator");
            let out = sim.run(&dist, runs, 1, |_| {}).expect("simulation");
            let secs = t.elapsed().as_secs_f64();
            let n = out.runs as f64;
            line(label, secs, runs, out.steps, out.opaque as f64 / n, out.task as f64 / n, sim.estimate_sets());
        }
    }
}
