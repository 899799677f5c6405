//! Stage-by-stage sizes and times of the shipped examples (release mode):
//! `cargo bench --bench pipeline [-- FILTER]`.
//!
//! Then the cost of noise: the exact power plant beside the noisy one (as declared, and
//! with every sensor and the camera missing one time in ten), with the sizes that noise
//! changes and the fastest of 5 whole compiles of each, taking turns (`-- noise` runs
//! this part alone).

use opq::pipeline::{Options, build, compile};
use std::time::Instant;

/// The scenarios of the noise comparison: the file and the variant.
const NOISE_ROWS: [(&str, Option<&str>); 3] =
    [("power_plant", None), ("power_plant_noisy", None), ("power_plant_noisy", Some("miss_0_1"))];

/// Whole compiles per row of the comparison; the best is reported.
const NOISE_RUNS: usize = 5;

fn main() {
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    if filter.as_deref() != Some("noise") {
        examples(filter.as_deref());
    }
    if filter.as_deref().is_none_or(|f| f == "noise" || "power_plant_noisy".contains(f)) {
        noise_cost();
    }
}

fn read_example(name: &str) -> String {
    let path = format!("{}/examples/{name}.opq", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The sizes noise changes and the times of a whole compile, exact against noisy: the
/// rows' compiles take turns, and each row keeps its fastest.
fn noise_cost() {
    struct Row {
        label: String,
        src: String,
        opts: Options,
        built: opq::pipeline::Built,
        best: Option<(f64, opq::pipeline::Compiled)>,
    }
    let mut rows: Vec<Row> = NOISE_ROWS
        .iter()
        .map(|&(file, variant)| {
            let src = read_example(file);
            let (built, _) = build(&src, variant).unwrap_or_else(|d| panic!("{file}: {d:?}"));
            let label = variant.map_or(file.to_string(), |v| format!("{file}/{v}"));
            let opts = Options { variant: variant.map(str::to_string), ..Options::default() };
            Row { label, src, opts, built, best: None }
        })
        .collect();
    for _ in 0..NOISE_RUNS {
        for r in &mut rows {
            let t = Instant::now();
            let (c, _) = compile(&r.src, &r.opts).unwrap_or_else(|d| panic!("{}: {}", r.label, d[0].message));
            let wall = t.elapsed().as_secs_f64() * 1e3;
            if r.best.as_ref().is_none_or(|(w, _)| wall < *w) {
                r.best = Some((wall, c));
            }
        }
    }
    println!();
    println!(
        "noise cost: sizes, and the stage times of the fastest of {NOISE_RUNS} whole compiles (product: with its quotient)"
    );
    println!(
        "{:<26} {:>4} {:>9} {:>6} {:>7} {:>8} {:>7} {:>11} {:>10} {:>9} {:>10} {:>6} {:>10}",
        "scenario",
        "mdp",
        "mdp moves",
        "opaque",
        "product",
        "quotient",
        "choices",
        "prod. moves",
        "per choice",
        "opaque ms",
        "product ms",
        "lp ms",
        "compile ms"
    );
    for r in &rows {
        let (wall, c) = r.best.as_ref().expect("at least one run");
        let (b, p) = (&r.built, &r.built.product);
        let moves = p.succ_target.len();
        println!(
            "{:<26} {:>4} {:>9} {:>6} {:>7} {:>8} {:>7} {:>11} {:>10.2} {:>9.1} {:>10.1} {:>6.1} {:>10.1}",
            r.label,
            b.mdp.n_states(),
            b.mdp.n_transitions(),
            b.opaque.dfa.n_states(),
            p.n_states(),
            c.quotient_states,
            p.n_choices(),
            moves,
            moves as f64 / p.n_choices().max(1) as f64,
            c.timings.opaque,
            c.timings.product,
            c.timings.lp,
            wall,
        );
        let values: Vec<String> = c.results.iter().map(|x| format!("{} {:.6}", x.threshold, x.value)).collect();
        println!("    values: {}", values.join(", "));
    }
}

fn examples(filter: Option<&str>) {
    let mut files: Vec<_> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/examples"))
        .expect("examples/")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "opq"))
        .collect();
    files.sort();
    for path in files {
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        if filter.is_some_and(|f| !name.contains(f)) {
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
