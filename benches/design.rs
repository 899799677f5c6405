//! `opq design` on the shipped example and on a grid with many cheap candidates: how many
//! designs exist, how many the search solves (with and without pruning), and the time.
//! `cargo bench --bench design` (release mode; results on stderr).

use opq::design::{DesignOptions, design};
use opq::pipeline::Files;
use std::time::Instant;

/// A 6 x 6 grid with `n` one-cell binary candidates along the secret's approaches.
fn many(n: usize, budget: u64) -> String {
    let mut s = String::from(
        "scenario many\ngrid 6 x 6\nwalls 14 15\nslip 0.8\nstart 0\nregion goal = 35\nregion sec = 21 22\n\
         sensor f binary covers 0 1 6\ntask F goal\nsecret F sec\nobjective opacity\nthresholds 0.5 0.9\n",
    );
    let cells = [20, 27, 28, 16, 23, 9, 33, 29, 26, 11, 8, 3];
    for (i, c) in cells.iter().take(n).enumerate() {
        s += &format!("candidate sensor c{i} binary covers {c} cost {}\n", 1 + i % 2);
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
    run("many: 8 candidates, budget 4", &many(8, 4), 1);
    run("many: 12 candidates, budget 5", &many(12, 5), 1);
}
