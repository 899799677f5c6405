//! Text output fits an 80-column terminal: every table and message each command prints
//! on stdout for every shipped scenario has lines of at most 80 columns (diagnostics on
//! stderr are drawn by miette at their own width), but for a line that is a
//! single unbreakable unit (a state or observation name longer than a line, after its
//! indentation; [`opq::wrap::too_wide`]). And a gridworld's policy rows come sorted by
//! the robot's cell, then the drones' cells, numerically.

use opq::diag::Code;
use opq::wrap::{WIDTH, too_wide};
use std::path::{Path, PathBuf};
use std::process::Command;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The shipped scenarios (`examples/*.opq`, any `.opq` under `docs/`), sorted.
fn scenarios() -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut folders = vec![Path::new(ROOT).join("examples"), Path::new(ROOT).join("docs")];
    while let Some(dir) = folders.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                folders.push(p);
            } else if p.extension().is_some_and(|x| x == "opq") {
                found.push(p);
            }
        }
    }
    found.sort();
    assert!(found.len() >= 3, "the shipped examples were not found: {found:?}");
    found
}

/// Runs opq with `args`; its stdout, stderr and whether it succeeded.
fn opq(args: &[&str]) -> (String, String, bool) {
    let out = Command::new(env!("CARGO_BIN_EXE_opq")).args(args).output().expect("opq runs");
    (String::from_utf8(out.stdout).expect("UTF-8"), String::from_utf8(out.stderr).expect("UTF-8"), out.status.success())
}

/// The first threshold a scenario file gives (every shipped one gives some).
fn first_threshold(src: &str) -> String {
    let line = src.lines().find(|l| l.trim_start().starts_with("thresholds")).expect("the file gives thresholds");
    line.split_whitespace().nth(1).expect("a threshold").to_string()
}

fn check_width(what: &str, text: &str, problems: &mut Vec<String>) {
    for l in too_wide(text) {
        problems.push(format!("{what}: {} columns: {l}", l.chars().count()));
    }
}

#[test]
fn every_command_prints_lines_that_fit_80_columns() {
    let mut problems = Vec::new();
    let mut outputs = 0;
    let mut runs: Vec<Vec<String>> = Vec::new();
    for path in scenarios() {
        let file = path.to_str().expect("a UTF-8 path");
        let src = std::fs::read_to_string(&path).expect("readable");
        let t = first_threshold(&src);
        let of = |args: &[&str]| args.iter().map(|a| a.to_string()).collect::<Vec<_>>();
        runs.extend([
            of(&["compile", file, "--format", "table"]),
            of(&["compile", file, "--format", "table", "--policy", "full", "--threshold", &t]),
            of(&["compile", file, "--format", "table", "--all-variants", "--threshold", &t]),
            of(&["simulate", file, "--runs", "50", "--format", "table"]),
            of(&["evaluate", file, "--uniform", "--format", "table"]),
            of(&["explain-play", file, "--threshold", &t]),
            of(&["frontier", file]),
            of(&["check", file]),
        ]);
    }
    // Two commands at a time (each is its own process); the results in the list's order.
    let next = std::sync::atomic::AtomicUsize::new(0);
    let worker = || {
        let mut done = Vec::new();
        loop {
            let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(args) = runs.get(i) else { return done };
            done.push((i, opq(&args.iter().map(String::as_str).collect::<Vec<_>>())));
        }
    };
    let mut printed: Vec<(usize, (String, String, bool))> = std::thread::scope(|s| {
        let other = s.spawn(worker);
        let mut mine = worker();
        mine.extend(other.join().expect("a worker"));
        mine
    });
    printed.sort_by_key(|r| r.0);
    assert_eq!(printed.len(), runs.len());
    for (args, (_, (out, err, ok))) in runs.iter().zip(printed) {
        let what = args.join(" ");
        assert!(ok, "`opq {what}` failed:\n{err}");
        assert!(!out.is_empty() || !err.is_empty(), "`opq {what}` printed nothing");
        check_width(&format!("opq {what} (stdout)"), &out, &mut problems);
        outputs += 1;
    }
    for formula in ["F goal & G !alarm", "(a U b) | X (c R d)", "G (a -> F b)"] {
        let (out, err, ok) = opq(&["ltlf", formula]);
        assert!(ok, "`opq ltlf {formula}` failed:\n{err}");
        check_width(&format!("opq ltlf {formula}"), &out, &mut problems);
        outputs += 1;
    }
    assert!(outputs >= 27);
    assert!(problems.is_empty(), "{} lines are wider than {WIDTH} columns:\n{}", problems.len(), problems.join("\n"));
}

#[test]
fn the_explanations_of_the_codes_fit_80_columns() {
    let list = Code::list();
    assert_eq!(list.lines().filter(|l| l.starts_with("opq::")).count(), Code::ALL.len());
    assert_eq!(too_wide(&list), Vec::<&str>::new());
    for c in Code::ALL {
        let page = c.page();
        assert!(page.starts_with(&format!("{}\n\n", c.as_str())));
        assert_eq!(too_wide(&page), Vec::<&str>::new(), "{}", c.as_str());
        // Filling keeps every word, in order.
        let words: Vec<&str> = page.split_whitespace().skip(1).collect();
        assert_eq!(words, c.explain().split_whitespace().collect::<Vec<_>>());
    }
    // The longest explanation was one line of about 1,000 characters.
    assert!(Code::Limit.page().lines().count() >= 12);
}

/// The numbers of a grid state's name, `30(5,0) d1@34>28` → `[30, 5, 0, 1, 34, 28]`.
fn numbers(name: &str) -> Vec<u64> {
    name.split(|c: char| !c.is_ascii_digit()).filter(|s| !s.is_empty()).map(|s| s.parse().unwrap()).collect()
}

#[test]
fn grid_policy_rows_are_sorted_by_cell_and_drone_and_the_notation_is_explained() {
    let path = Path::new(ROOT).join("examples/power_plant.opq");
    let file = path.to_str().unwrap();
    for full in [false, true] {
        let mut args = vec!["compile", file, "--format", "table", "--threshold", "0.8"];
        if full {
            args.extend(["--policy", "full"]);
        }
        let (out, err, ok) = opq(&args);
        assert!(ok, "{err}");
        let note = out.split("\npolicy for threshold").next().unwrap().replace('\n', " ");
        assert!(note.contains("with drone d1 at cell "), "{note}");
        assert!(note.contains(", flying to cell "), "{note}");
        let body = out.split("\npolicy for threshold").nth(1).expect("a policy");
        let states: Vec<&str> = body
            .lines()
            .skip(2)
            .take_while(|l| l.starts_with("  ") && !l.starts_with("  task states"))
            .filter(|l| !l.starts_with("   "))
            .map(|l| l.trim_start())
            .collect();
        assert_eq!(states.first().map(|l| l.starts_with("start")), Some(true), "{body}");
        let keys: Vec<Vec<u64>> = states[1..]
            .iter()
            .map(|l| {
                let name: String = l.split_whitespace().take(2).collect::<Vec<_>>().join(" ");
                numbers(name.trim_end_matches('*'))
            })
            .collect();
        assert!(keys.len() > 20, "{body}");
        assert!(keys.iter().all(|k| k.len() == 6), "a robot cell and one drone per row: {keys:?}");
        assert!(keys.windows(2).all(|w| w[0] <= w[1]), "rows out of order: {keys:?}");
        // Cell 2 before cell 10 (numerically, not as text) when both are listed.
        let cells: Vec<u64> = keys.iter().map(|k| k[0]).collect();
        assert!(cells.iter().any(|&c| c < 10) && cells.iter().any(|&c| c >= 10), "{cells:?}");
    }
}
