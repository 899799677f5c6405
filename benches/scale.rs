//! How opq scales: `cargo bench --bench scale`.
//!
//! Two families of square gridworlds, written as a user would write them, with one drone
//! and with two, from 6×6 up:
//! - `issue`: the two-drone benchmark grid. At n = 6 with two drones it is
//!   (walls 21 17 23, alarms 1 13, slip 0.6, start 30, C = 9,
//!   A = 34, B = 19 25, binary sensors on 34 33 28 and 7 8 3, precise on 19, drones on
//!   34 28 22 16 and 7 8 9 10 camera north, `F C`, secret `F A & F B`, thresholds 0.4 0.6
//!   0.8); larger n keep every feature at the same corner or edge, the drone routes 4
//!   cells long. One drone
//!   means d1 only. Its values are trivial (PH = 1 at every threshold: the robot can stay
//!   ambiguous for free), so it measures sizes, not a hard LP.
//! - `plant`: the paper's power plant (`examples/power_plant.opq`, thresholds 0.4 0.6 0.8),
//!   grown by the drone's patrol instead of the floor: d1's route is the first N cells
//!   of one patrol through the plant (N = 3 is the paper's route, 7 its `long_route`
//!   variant), and with two drones d2 patrols 19 20 21 22. Its values are not 0/1. (Two
//!   ways of growing the plant's floor, stretching its middle and zooming each cell to a
//!   block, gave PH = 1 at every threshold from 8×8 on: room to go round the sensors.)
//!
//! Each case compiles in a child process of its own (so the peak memory, VmHWM, is the
//! case's alone), with a time limit; a case that times out or is refused ends its series
//! (the larger grids are skipped). The table gives the sizes (MDP, opaque DFA, product,
//! bisimulation quotient), every stage's time from the pipeline's `Timings` (the
//! bisimulation, which `Timings` counts in `product`, and the lifting and checking of the
//! policies on the full product, counted in `lp`, are split out from the `OPQ_LP_TRACE`
//! lines), the peak memory, the values, and per family and drone count the fitted growth
//! exponent of the whole compile's time over the product's states.
//!
//! Environment:
//! - `OPQ_SCALE_FAMILIES`: families to run, default `issue,plant`.
//! - `OPQ_SCALE_ISSUE_ONE`, `OPQ_SCALE_ISSUE_TWO`, `OPQ_SCALE_PLANT_ONE`,
//!   `OPQ_SCALE_PLANT_TWO`: the sizes per family and drone count, comma separated: the
//!   grid's n (n ≥ 6) for `issue`, d1's route length (3 to 24) for `plant` (defaults in
//!   `DEFAULT_SIZES`); empty skips the series.
//! - `OPQ_SCALE_TIMEOUT`: seconds per case (default 300); the child is killed and the row
//!   says `timeout` with the peak memory reached.
//! - `OPQ_SCALE_MAX_STATES`: the pipeline's `--max-states` (default opq's, which follows
//!   the machine's memory).
//! - `OPQ_SCALE_REPEAT`: runs per case (default 1); the fastest is reported (the machine
//!   is shared).
//!
//! `-- --case FAMILY N D --print` prints one case's scenario; `--front` builds its front
//! end only (up to the product and its bisimulation quotient) and prints sizes, times and
//! peak memory; without either it compiles it and prints the child's result line.

use opq::limit::Limits;
use opq::pipeline::{Options, compile};
use std::io::Read;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const DEFAULT_SIZES: [(&str, usize, &str); 4] =
    [("issue", 1, "6,8,10,12,14"), ("issue", 2, "6,8"), ("plant", 1, "3,7,11,15,19,24"), ("plant", 2, "3,7,11")];

fn list(cells: &[usize]) -> String {
    cells.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" ")
}

/// The `issue` family's scenario on an `n × n` grid (`n ≥ 6`) with `drones` drones (1 or 2).
fn issue(n: usize, drones: usize) -> String {
    let cell = |r: usize, c: usize| r * n + c;
    let h = n / 2;
    let mut s = format!("scenario issue_{n}x{n}_{drones}_drones\n\ngrid {n} x {n}\n");
    s += &format!("walls {}\n", list(&[cell(h, h), cell(h - 1, n - 1), cell(h, n - 1)]));
    s += &format!("alarms {}\n", list(&[cell(0, 1), cell(h - 1, 1)]));
    s += &format!("slip 0.6\nstart {}\n\n", cell(n - 1, 0));
    s += &format!("region C = {}\n", cell(1, n - 3));
    s += &format!("region A = {}\n", cell(n - 1, n - 2));
    s += &format!("region B = {}\n\n", list(&[cell(h, 1), cell(h + 1, 1)]));
    s += &format!("sensor s1 binary covers {}\n", list(&[cell(n - 1, n - 2), cell(n - 1, n - 3), cell(n - 2, n - 2)]));
    s += &format!("sensor s2 binary covers {}\n", list(&[cell(1, 1), cell(1, 2), cell(0, 3)]));
    s += &format!("sensor s3 precise covers {}\n\n", cell(h, 1));
    let d1: Vec<usize> = (0..4).map(|k| cell(n - 1 - k, n - 2)).collect();
    s += &format!("drone d1 route {} move 0.65 camera north\n", list(&d1));
    if drones > 1 {
        let d2: Vec<usize> = (1..5).map(|c| cell(1, c)).collect();
        s += &format!("drone d2 route {} move 0.65 camera north\n", list(&d2));
    }
    s += "\ntask   F C\nsecret F A & F B\nobjective  opacity\nthresholds 0.4 0.6 0.8\n";
    s
}

/// A patrol through the power plant's open cells, neighbour to neighbour: its first 3
/// cells are the paper's route, its first 7 the `long_route` variant's.
const PATROL: [usize; 24] = [34, 28, 22, 21, 20, 19, 25, 24, 18, 12, 6, 0, 1, 2, 3, 4, 10, 9, 8, 7, 13, 14, 15, 16];

/// The power plant (`examples/power_plant.opq`, thresholds 0.4 0.6 0.8) with d1 patrolling
/// the first `route` cells of [`PATROL`] (3 ≤ `route` ≤ 24) and, with two drones, d2 on
/// 19 20 21 22.
fn plant(route: usize, drones: usize) -> String {
    let route = route.clamp(3, PATROL.len());
    let mut s = format!("scenario plant_route_{route}_{drones}_drones\n\ngrid 6 x 6\n");
    s += "walls 17 23\nalarms 1 11 13 15 27 35\nslip 0.6\nstart 30\n\n";
    s += "region C = 8\nregion A = 34\nregion B = 16 25\n\n";
    s += "sensor s1 binary covers 24 30 31\nsensor s2 binary covers 2 3 9\nsensor s3 binary covers 10 16\n";
    s += "sensor s4 binary covers 20 21 26\nsensor s5 precise covers 32 33\n\n";
    s += &format!("drone d1 route {} move 0.65 camera north\n", list(&PATROL[..route]));
    if drones > 1 {
        s += "drone d2 route 19 20 21 22 move 0.65 camera north\n";
    }
    s += "\ntask   F C\nsecret F B & F A\nobjective  opacity\nthresholds 0.4 0.6 0.8\n";
    s
}

fn scenario(family: &str, n: usize, drones: usize) -> String {
    match family {
        "plant" => plant(n, drones),
        _ => issue(n.max(6), drones),
    }
}

/// The case's size as the table shows it.
fn size(family: &str, n: usize) -> String {
    match family {
        "plant" => format!("6×6, route {}", n.clamp(3, PATROL.len())),
        _ => format!("{n}×{n}"),
    }
}

/// A process's peak resident memory in MB, from `/proc/PID/status`.
fn peak_mb(pid: &str) -> Option<f64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb = status.lines().find_map(|l| l.strip_prefix("VmHWM:"))?;
    kb.trim().trim_end_matches("kB").trim().parse::<f64>().ok().map(|kb| kb / 1024.0)
}

fn max_states() -> Limits {
    match std::env::var("OPQ_SCALE_MAX_STATES").ok().and_then(|v| v.replace('_', "").parse().ok()) {
        Some(max_states) => Limits { max_states },
        None => Limits::default(),
    }
}

/// In the child: compile one case and print one line of fields.
fn child(family: &str, n: usize, drones: usize) {
    let src = scenario(family, n, drones);
    let opts = Options { limits: max_states(), ..Options::default() };
    let start = Instant::now();
    match compile(&src, &opts) {
        Ok((c, _)) => {
            let t = &c.timings;
            println!(
                "ok {} {} {} {} {:.3} {:.3} {:.3} {:.3} {:.3} {:.3} {:.3} {:.1} {}",
                c.stats.mdp_states,
                c.stats.opaque_dfa_states,
                c.stats.product_states,
                c.quotient_states,
                t.parse / 1e3,
                t.automata / 1e3,
                t.opaque / 1e3,
                t.product / 1e3,
                t.lp / 1e3,
                t.total / 1e3,
                start.elapsed().as_secs_f64(),
                peak_mb("self").unwrap_or(f64::NAN),
                c.results.iter().map(|r| format!("{:.6}", r.value)).collect::<Vec<_>>().join(",")
            );
        }
        Err(d) => {
            let first = d.first().map(|d| format!("{}: {}", d.code.as_str(), d.message)).unwrap_or_default();
            println!("err {}", first.replace(['\n', '|'], " "));
        }
    }
}

/// `--case FAMILY N D --front`: only the front end (every stage up to the product, then
/// its bisimulation quotient), with the sizes, the seconds and the peak memory.
fn front(family: &str, n: usize, drones: usize) {
    let src = scenario(family, n, drones);
    let start = Instant::now();
    match opq::pipeline::build_within(&src, None, max_states()) {
        Ok((b, _)) => {
            let built = start.elapsed().as_secs_f64();
            let peak_built = peak_mb("self").unwrap_or(f64::NAN);
            let t = Instant::now();
            let q = opq::product::bisim::quotient(&b.product);
            println!(
                "front end: MDP {}, opaque DFA {}, product {} ({} choices, {} transitions) in {built:.3} s, peak {peak_built:.0} MB; bisimulation to {} in {:.3} s, peak {:.0} MB",
                b.mdp.n_states(),
                b.opaque.dfa.n_states(),
                b.product.n_states(),
                b.product.n_choices(),
                b.product.succ_target.len(),
                q.mdp.n_states(),
                t.elapsed().as_secs_f64(),
                peak_mb("self").unwrap_or(f64::NAN)
            );
        }
        Err(d) => {
            let first = d.first().map(|d| format!("{}: {}", d.code.as_str(), d.message)).unwrap_or_default();
            println!("err {}", first.replace(['\n', '|'], " "));
        }
    }
}

fn sizes(var: &str, default: &str) -> Vec<usize> {
    let v = std::env::var(var).unwrap_or_else(|_| default.into());
    v.split(',').filter_map(|s| s.trim().parse().ok()).collect()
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

/// One run of a case in a child process.
enum Run {
    /// The child's fields, and the seconds of the trace lines: bisimulation, lift+evaluate.
    Ok(Vec<String>, Option<f64>, Option<f64>),
    Failed(String),
    /// Killed at the time limit: the peak memory seen, and the stages the trace reported.
    Timeout {
        secs: u64,
        peak: Option<f64>,
        reached: String,
    },
}

/// What a killed child's trace says it had built: `opaque DFA (…)`, `product (…)`,
/// `bisimulation (…)` with their times.
fn reached(stderr: &str) -> String {
    let done: Vec<&str> = stderr
        .lines()
        .filter_map(|l| l.strip_prefix("time: "))
        .filter(|l| ["opaque DFA", "product (", "bisimulation"].iter().any(|p| l.starts_with(p)))
        .collect();
    if done.is_empty() { String::new() } else { format!("; built {}", done.join(", ")) }
}

/// Seconds summed over the `time: WHAT…: X s` trace lines whose WHAT starts with a prefix.
fn traced(stderr: &str, prefixes: &[&str]) -> Option<f64> {
    let secs: Vec<f64> = stderr
        .lines()
        .filter_map(|l| l.strip_prefix("time: "))
        .filter(|l| prefixes.iter().any(|p| l.starts_with(p)))
        .filter_map(|l| l.rsplit(": ").next()?.trim_end_matches(" s").parse().ok())
        .collect();
    (!secs.is_empty()).then(|| secs.iter().sum())
}

fn run(exe: &std::path::Path, family: &str, n: usize, drones: usize, timeout: u64) -> Run {
    let spawned = Command::new(exe)
        .args(["--case", family, &n.to_string(), &drones.to_string()])
        .env("OPQ_LP_TRACE", "1")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn();
    let mut child = match spawned {
        Ok(c) => c,
        Err(e) => return Run::Failed(format!("cannot start the child: {e}")),
    };
    let pid = child.id().to_string();
    let pipe = |mut r: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            let _ = r.read_to_string(&mut s);
            s
        })
    };
    let out = pipe(Box::new(child.stdout.take().expect("piped stdout")));
    let err = pipe(Box::new(child.stderr.take().expect("piped stderr")));
    let deadline = Instant::now() + Duration::from_secs(timeout);
    let mut peak = None;
    loop {
        match child.try_wait() {
            Ok(Some(_)) => break,
            Ok(None) if Instant::now() < deadline => {
                peak = peak_mb(&pid).or(peak);
                std::thread::sleep(Duration::from_millis(100));
            }
            _ => {
                let _ = child.kill();
                let _ = child.wait();
                let reached = reached(&err.join().unwrap_or_default());
                return Run::Timeout { secs: timeout, peak, reached };
            }
        }
    }
    let line = out.join().unwrap_or_default().trim().to_string();
    let stderr = err.join().unwrap_or_default();
    let f: Vec<String> = line.split_whitespace().map(str::to_string).collect();
    if f.first().map(String::as_str) != Some("ok") || f.len() < 14 {
        let why = if line.is_empty() { stderr.lines().last().unwrap_or("no output").to_string() } else { line };
        return Run::Failed(why.trim_start_matches("err ").to_string());
    }
    let bisim = traced(&stderr, &["bisimulation"]);
    let verify = traced(&stderr, &["extract and lift", "evaluate the policy"]);
    Run::Ok(f, bisim, verify)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--case") {
        let family = args.get(i + 1).cloned().unwrap_or_else(|| "issue".into());
        let n = args.get(i + 2).and_then(|v| v.parse().ok()).unwrap_or(6usize);
        let d = args.get(i + 3).and_then(|v| v.parse().ok()).unwrap_or(1usize).clamp(1, 2);
        return match (args.iter().any(|a| a == "--print"), args.iter().any(|a| a == "--front")) {
            (true, _) => print!("{}", scenario(&family, n, d)),
            (false, true) => front(&family, n, d),
            (false, false) => child(&family, n, d),
        };
    }
    let env = |k: &str, d: u64| std::env::var(k).ok().and_then(|v| v.parse().ok()).unwrap_or(d);
    let repeat = env("OPQ_SCALE_REPEAT", 1).max(1);
    let timeout = env("OPQ_SCALE_TIMEOUT", 300).max(1);
    let families = std::env::var("OPQ_SCALE_FAMILIES").unwrap_or_else(|_| "issue,plant".into());
    let exe = std::env::current_exe().expect("the bench's own path");
    println!(
        "best of {repeat}, time limit {timeout} s per case, max states {}\n",
        opq::limit::group(max_states().max_states as u64)
    );
    println!(
        "| family | size | drones | MDP | opaque DFA | product | quotient | lower s | LTLf s | opaque DFA s | product s | bisim s | LP+check s | of which lift+check Σ s | total s | peak MB | values |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut fits = Vec::new();
    for (family, drones, default) in DEFAULT_SIZES {
        if !families.split(',').any(|f| f.trim() == family) {
            continue;
        }
        let var = format!("OPQ_SCALE_{}_{}", family.to_uppercase(), if drones == 1 { "ONE" } else { "TWO" });
        let mut points = Vec::new();
        let mut stopped = None;
        for n in sizes(&var, default) {
            let head = format!("| {family} | {} | {drones} |", size(family, n));
            if let Some(why) = &stopped {
                println!("{head} skipped: {why} |");
                continue;
            }
            let mut best: Option<(Vec<String>, Option<f64>, Option<f64>)> = None;
            for _ in 0..repeat {
                match run(&exe, family, n, drones, timeout) {
                    Run::Ok(f, b, v) => {
                        let total = |f: &[String]| f[10].parse::<f64>().unwrap_or(f64::INFINITY);
                        if best.as_ref().is_none_or(|(g, ..)| total(&f) < total(g)) {
                            best = Some((f, b, v));
                        }
                    }
                    Run::Failed(why) => {
                        println!("{head} failed: {why} |");
                        stopped = Some(format!("{} failed", size(family, n)));
                        best = None;
                        break;
                    }
                    Run::Timeout { secs, peak, reached } => {
                        let peak = peak.map(|p| format!(", peak {p:.0} MB")).unwrap_or_default();
                        println!("{head} timeout after {secs} s{peak}{reached} |");
                        stopped = Some(format!("{} timed out", size(family, n)));
                        best = None;
                        break;
                    }
                }
            }
            let Some((f, bisim, verify)) = best else { continue };
            let secs = |i: usize| f[i].parse::<f64>().unwrap_or(f64::NAN);
            let opt = |x: Option<f64>| x.map(|x| format!("{x:.3}")).unwrap_or_else(|| "—".into());
            // `Timings::product` includes the bisimulation; show the product's own build.
            let product = match bisim {
                Some(b) => format!("{:.3}", (secs(8) - b).max(0.0)),
                None => f[8].clone(),
            };
            println!(
                "{head} {} | {} | {} | {} | {} | {} | {} | {product} | {} | {} | {} | {} | {} | {} |",
                f[1],
                f[2],
                f[3],
                f[4],
                f[5],
                f[6],
                f[7],
                opt(bisim),
                f[9],
                opt(verify),
                f[10],
                f[12],
                f[13]
            );
            if let (Ok(states), Ok(total)) = (f[3].parse::<f64>(), f[10].parse::<f64>()) {
                points.push((states, total));
            }
        }
        fits.push((family, drones, exponent(&points), points.len()));
    }
    println!();
    for (family, drones, e, k) in fits {
        match e {
            Some(e) => println!("- {family}, {drones} drone(s): total time ∝ (product states)^{e:.2} over {k} grids"),
            None => println!("- {family}, {drones} drone(s): too few finished cases for a growth exponent"),
        }
    }
}
