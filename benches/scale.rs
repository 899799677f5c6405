//! How opq scales (issue 11): `cargo bench --bench scale`.
//!
//! Generates square gridworlds as a user would write them (walls, alarms, two binary
//! and one precise sensor, drones with their camera north, `F C`, secret `F A & F B`,
//! three thresholds) from 6×6 up, with one drone and with two, and compiles each in a
//! child process of its own, so that the peak memory (VmHWM) is the case's alone. It
//! prints the sizes (MDP, opaque DFA, product, bisimulation quotient), every stage's
//! time, the peak memory, and the fitted growth exponent of the whole compile's time
//! over the product's states. The machine is shared: each case runs `OPQ_SCALE_REPEAT`
//! times (default 1) and the best time is reported.
//!
//! `-- --case N D --print` prints the scenario of one case. `OPQ_SCALE_ONE` and `OPQ_SCALE_TWO` list the grid sizes (defaults `6,8,10` and `4,5`;
//! the 6×6 two-drone grid of the issue is `OPQ_SCALE_TWO=6`).

use opq::pipeline::{Options, compile};
use std::process::Command;
use std::time::Instant;

/// The scenario of an `n × n` grid with `drones` drones (1 or 2), `n ≥ 4`.
fn scenario(n: usize, drones: usize) -> String {
    let cell = |r: usize, c: usize| r * n + c;
    let list = |cells: &[usize]| cells.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" ");
    let mut s = format!("scenario grid_{n}x{n}_{drones}_drones\n\ngrid {n} x {n}\n");
    s += &format!("walls {}\n", list(&[cell(n / 2, 2), cell(n / 2 + 1, 2)]));
    s += &format!("alarms {}\n", list(&[cell(0, 1), cell(2, n - 1)]));
    s += &format!("slip 0.6\nstart {}\n\n", cell(n - 1, 0));
    s += &format!("region C = {}\n", cell(0, n - 1));
    s += &format!("region A = {}\n", cell(n - 1, n - 1));
    s += &format!("region B = {}\n\n", list(&[cell(n / 2 - 1, n / 2), cell(n - 2, 1)]));
    s += &format!("sensor s1 binary covers {}\n", list(&[cell(n - 1, 1), cell(n - 2, 0)]));
    s += &format!("sensor s2 binary covers {}\n", list(&[cell(1, 1), cell(1, 2), cell(0, 2)]));
    s += &format!("sensor s3 precise covers {}\n\n", cell(n / 2 - 1, n / 2));
    s += &format!(
        "drone d1 route {} move 0.65 camera north\n",
        list(&[cell(n - 1, n - 1), cell(n - 2, n - 1), cell(n - 3, n - 1)])
    );
    if drones > 1 {
        s += &format!("drone d2 route {} move 0.65 camera north\n", list(&[cell(1, 0), cell(2, 0), cell(3, 0)]));
    }
    s += "\ntask   F C\nsecret F A & F B\nobjective  opacity\nthresholds 0.4 0.6 0.8\n";
    s
}

/// The process's peak resident memory in MB.
fn peak_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kb = status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok());
    kb.unwrap_or(f64::NAN) / 1024.0
}

/// In the child: compile one case and print one line of fields.
fn child(n: usize, drones: usize) {
    let src = scenario(n, drones);
    let start = Instant::now();
    match compile(&src, &Options::default()) {
        Ok((c, _)) => {
            let t = &c.timings;
            println!(
                "ok {} {} {} {} {:.3} {:.3} {:.3} {:.3} {:.3} {:.3} {:.1} {}",
                c.stats.mdp_states,
                c.stats.opaque_dfa_states,
                c.stats.product_states,
                c.quotient_states,
                t.parse / 1e3,
                t.opaque / 1e3,
                t.product / 1e3,
                t.lp / 1e3,
                t.total / 1e3,
                start.elapsed().as_secs_f64(),
                peak_mb(),
                c.results.iter().map(|r| format!("{:.6}", r.value)).collect::<Vec<_>>().join(",")
            );
        }
        Err(d) => println!("err {}", d.first().map(|d| d.message.clone()).unwrap_or_default().replace('\n', " ")),
    }
}

fn sizes(var: &str, default: &str) -> Vec<usize> {
    std::env::var(var).unwrap_or_else(|_| default.into()).split(',').filter_map(|s| s.trim().parse().ok()).collect()
}

/// The least-squares slope of `ln y` over `ln x`.
fn exponent(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let k = points.len() as f64;
    let (lx, ly): (Vec<f64>, Vec<f64>) = points.iter().map(|&(x, y)| (x.ln(), y.ln())).unzip();
    let (mx, my) = (lx.iter().sum::<f64>() / k, ly.iter().sum::<f64>() / k);
    let sxy: f64 = lx.iter().zip(&ly).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = lx.iter().map(|x| (x - mx) * (x - mx)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let n = args.get(i + 1).and_then(|v| v.parse().ok()).unwrap_or(6);
        let d = args.get(i + 2).and_then(|v| v.parse().ok()).unwrap_or(1);
        return match args.iter().any(|a| a == "--print") {
            true => print!("{}", scenario(n, d)),
            false => child(n, d),
        };
    }
    let repeat: usize = std::env::var("OPQ_SCALE_REPEAT").ok().and_then(|v| v.parse().ok()).unwrap_or(1).max(1);
    let exe = std::env::current_exe().expect("the bench's own path");
    println!(
        "| grid | drones | MDP | opaque DFA | product | quotient | parse+lower s | opaque s | product+bisim s | LP s | total s | peak MB | values |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (drones, list) in [(1, sizes("OPQ_SCALE_ONE", "6,8,10")), (2, sizes("OPQ_SCALE_TWO", "4,5"))] {
        let mut points = Vec::new();
        for n in list {
            let mut best: Option<Vec<String>> = None;
            for _ in 0..repeat {
                let out = Command::new(&exe).args(["--case", &n.to_string(), &drones.to_string()]).output();
                let line = out.map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string()).unwrap_or_default();
                let f: Vec<String> = line.split_whitespace().map(str::to_string).collect();
                if f.first().map(String::as_str) != Some("ok") || f.len() < 13 {
                    println!("| {n}×{n} | {drones} | failed: {line} |");
                    best = None;
                    break;
                }
                let total = |f: &[String]| f[9].parse::<f64>().unwrap_or(f64::INFINITY);
                if best.as_ref().is_none_or(|b| total(&f) < total(b)) {
                    best = Some(f);
                }
            }
            let Some(f) = best else { continue };
            println!(
                "| {n}×{n} | {drones} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8], f[9], f[11], f[12]
            );
            if let (Ok(states), Ok(total)) = (f[3].parse::<f64>(), f[9].parse::<f64>()) {
                points.push((states, total));
            }
        }
        match exponent(&points) {
            Some(e) => println!("\n{drones} drone(s): time grows as (product states)^{e:.2} over these grids\n"),
            None => println!("\n{drones} drone(s): too few cases for a growth exponent\n"),
        }
    }
}
