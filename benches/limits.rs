//! Big but reasonable grids, and hostile ones: time and peak memory of each
//! stage, and whether the size limits refuse up front or while building.
//! `cargo bench --bench limits [-- FILTER]` (release mode; the large cases take minutes on
//! a shared 2-core machine). Peak memory is the process's VmHWM, reset before each stage
//! through /proc/self/clear_refs (Linux).

use opq::limit::Limits;
use opq::pipeline::{Options, compile, front_end};
use opq::{ltlf, model, opacity, product};
use std::time::Instant;

/// A square grid with a binary sensor of `sensor` cells and a small secret region.
fn grid(n: u32, sensor: &str, secret: &str) -> String {
    format!(
        "scenario grid{n}\ngrid {n} x {n}\nstart 0\nregion goal = ({m},{m})\nregion s = {secret}\nsensor b binary covers {sensor}\ntask F goal\nsecret F s\nobjective opacity\nthresholds 0.5\n",
        m = n - 1
    )
}

fn peak_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

fn reset_peak() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

/// Runs `f` as one stage: its time (s) and peak resident memory (MB).
fn stage<R>(name: &str, f: impl FnOnce() -> R) -> R {
    reset_peak();
    let t = Instant::now();
    let r = f();
    eprintln!("  {name:<10} {:>8.2} s {:>8.0} MB", t.elapsed().as_secs_f64(), peak_kb() as f64 / 1024.0);
    r
}

fn run(label: &str, src: &str) {
    eprintln!("{label}");
    let limits = Limits::default();
    let Some(checked) = stage("check", || front_end(src, None).0) else {
        eprintln!("  does not check");
        return;
    };
    let estimate = model::estimate_states(&checked);
    if estimate > limits.max_states as u64 {
        eprintln!("  refused up front: {estimate} states estimated");
        return;
    }
    let mdp = stage("lower", || model::lower(&checked));
    let (task, secret) =
        stage("ltlf", || (ltlf::compile(&checked.task).unwrap(), ltlf::compile(&checked.secret).unwrap()));
    let opaque = match stage("opaque", || opacity::build_within(&mdp, &secret, limits)) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("  refused while building: {}", e.what);
            return;
        }
    };
    let prod = match stage("product", || product::build_within(&mdp, &task, &opaque, limits)) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("  refused while building: {}", e.what);
            return;
        }
    };
    let q = stage("bisim", || product::bisim::quotient(&prod));
    eprintln!(
        "  sizes: mdp {} | opaque {} | product {} | quotient {}",
        mdp.n_states(),
        opaque.dfa.n_states(),
        prod.n_states(),
        q.mdp.n_states()
    );
    drop((prod, q));
    let t = Instant::now();
    reset_peak();
    match stage("compile", || compile(src, &Options::default())) {
        Ok(_) => eprintln!("  whole compile {:.2} s", t.elapsed().as_secs_f64()),
        Err(d) => eprintln!("  compile: {} ({})", d[0].message, d[0].code),
    }
}

fn main() {
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with('-'));
    let cases: Vec<(String, String)> = vec![
        ("corner-100".into(), grid(100, "(0,98)..(1,99)", "(0,99)")),
        ("corner-200".into(), grid(200, "(0,198)..(1,199)", "(0,199)")),
        ("corner-300".into(), grid(300, "(0,298)..(1,299)", "(0,299)")),
        ("middle-200".into(), grid(200, "(90,90)..(109,109)", "(100,100)..(105,105)")),
        ("wide-65536x2".into(), "scenario wide\ngrid 65536 x 2\nstart 0\nregion goal = 131071\ntask F goal\nsecret F goal\nobjective opacity\nthresholds 0.5\n".into()),
    ];
    for (label, src) in cases {
        if filter.as_ref().is_some_and(|f| !label.contains(f.as_str())) {
            continue;
        }
        run(&label, &src);
    }
}
