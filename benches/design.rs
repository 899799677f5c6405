//! `opq design` on the shipped example and on a grid with many cheap candidates: how many
//! designs exist, how many the search solves (with and without pruning), and the time.
//! `cargo bench --bench design` (release mode; results on stderr).

use opq::design::{DesignOptions, design};
use opq::pipeline::Files;
use std::time::Instant;

/// A 4 x 3 grid with eight cheap candidates (cost 1 each), two of them on the secret's
/// cells: the "all but one" bounds prune most maximal designs.
fn many(budget: u64) -> String {
    let mut s = String::from(
        "scenario many\ngrid 4 x 3\nwalls 5\nslip 0.8\nstart 0\nregion goal = 11\nregion sec = 6 7\n\
         task F goal\nsecret F sec\nobjective opacity\nthresholds 0.3 0.9\n",
    );
    let covers = ["binary covers 6", "binary covers 7", "binary covers 1 2", "precise covers 9 10"];
    let more = ["binary covers 3", "binary covers 8", "binary covers 4", "binary covers 10"];
    for (i, c) in covers.iter().chain(&more).enumerate() {
        s += &format!("candidate sensor c{i} {c}\n");
    }
    s += &format!("budget {budget}\n");
    s
}

fn run(label: &str, src: &str, top: usize) {
    for prune in [true, false] {
        let opts = DesignOptions { prune, top, ..DesignOptions::default() };
        let t = Instant::now();
        match design(src, &Files::default(), &opts) {
            Ok((a, _)) => {
                let c = &a.counts;
                eprintln!(
                    "{label:<28} {:<9} {:>5} designs {:>4} maximal {:>4} solved {:>3} bounds {:>4} pruned by bounds {:>8.2} s  best {}",
                    if prune { "pruned" } else { "no-prune" },
                    c.designs,
                    c.maximal,
                    c.solved,
                    c.bounds,
                    c.pruned_by_bound,
                    t.elapsed().as_secs_f64(),
                    a.thresholds.first().and_then(|t| t.best.first()).map_or(String::new(), |r| r.candidates.join("+"))
                );
            }
            Err(d) => eprintln!("{label}: {}", d[0].message),
        }
    }
}

fn main() {
    let example = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/examples/power_plant_design.opq"))
        .expect("examples/power_plant_design.opq");
    run("power_plant_design", &example, 1);
    run("power_plant_design --top 3", &example, 3);
    run("many: 8 candidates, budget 2", &many(2), 1);
    run("many: 8 candidates, budget 3", &many(3), 1);
    run("many: budget 3, --top 3", &many(3), 3);
}
