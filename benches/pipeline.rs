//! Stage-by-stage sizes and times of the shipped examples (release mode):
//! `cargo bench --bench pipeline [-- FILTER]`.

use opq::pipeline::{Options, build, compile};
use std::time::Instant;

fn main() {
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let mut files: Vec<_> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/examples"))
        .expect("examples/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "opq"))
        .collect();
    files.sort();
    for path in files {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        if filter.as_ref().is_some_and(|f| !name.contains(f.as_str())) {
            continue;
        }
        let src = std::fs::read_to_string(&path).unwrap();
        let (base, _) = opq::pipeline::front_end(&src, None);
        let variants = base.map(|c| c.variants).unwrap_or_default();
        for variant in std::iter::once(None).chain(variants.iter().map(|v| Some(v.as_str()))) {
            let label = match variant {
                Some(v) => format!("{name}/{v}"),
                None => name.clone(),
            };
            let (b, _) = match build(&src, variant) {
                Ok(x) => x,
                Err(d) => {
                    println!("{label}: {d:?}");
                    continue;
                }
            };
            let t = &b.timings;
            println!(
                "{label}: mdp {} states {} transitions | task dfa {} | secret dfa {} | A_H {} | opaque {} (unminimized {}) | product {} states {} choices",
                b.mdp.n_states(),
                b.mdp.n_transitions(),
                b.task.dfa.n_states(),
                b.secret.dfa.n_states(),
                b.opaque.transducer_states,
                b.opaque.dfa.n_states(),
                b.opaque.unminimized_states,
                b.product.n_states(),
                b.product.n_choices()
            );
            println!(
                "  build (ms): parse+check+lower {:.1} | automata {:.1} | opaque {:.1} | product {:.1}",
                t.parse, t.automata, t.opaque, t.product
            );
            let start = Instant::now();
            let opts = Options { variant: variant.map(str::to_string), ..Options::default() };
            match compile(&src, &opts) {
                Ok((c, _)) => {
                    println!(
                        "  compile (ms): lp {:.1} | total {:.1} (wall {:.1}); LP {} vars x {} constraints",
                        c.timings.lp,
                        c.timings.total,
                        start.elapsed().as_secs_f64() * 1e3,
                        c.stats.lp_variables,
                        c.stats.lp_constraints
                    );
                    for r in &c.results {
                        println!("    eps {:<5} value {:.6} task {:.6}", r.threshold, r.value, r.task_probability);
                    }
                    if label == "power_plant" {
                        // The target: the whole sweep, best and median of 5 more runs.
                        let mut walls: Vec<f64> = (0..5)
                            .map(|_| {
                                let t = Instant::now();
                                let _ = std::hint::black_box(compile(&src, &opts));
                                t.elapsed().as_secs_f64()
                            })
                            .collect();
                        walls.sort_by(f64::total_cmp);
                        let verdict = if walls[0] < 2.0 { "met" } else { "MISSED" };
                        println!(
                            "  whole sweep: best {:.3} s, median {:.3} s  [target < 2 s: {verdict}]",
                            walls[0], walls[2]
                        );
                    }
                }
                Err(d) => println!("  compile failed: {}", d[0].message),
            }
        }
    }
}
