//! Every shipped scenario (`examples/*.opq`, and any `.opq` under `docs/`) and every
//! variant in it compiles, passes its own verification, gives the values stored in
//! `tests/expected/examples.txt`, and agrees with a seeded simulation on the original
//! MDP (no value beyond 4 standard errors, and the 95% intervals hold the values about
//! as often as they should). clarabel, an independent interior-point route, reaches the same values on every
//! one whose product is small enough to solve in seconds.
//!
//! After a deliberate change of a value, regenerate the stored values with
//! `OPQ_BLESS=1 cargo test --test examples` and review the diff.

#[path = "support/shipped.rs"]
mod shipped;
use opq::lp::Solver;
use opq::pipeline::{Compiled, Options, compile_with, front_end};
use opq::sim::simulate_all;
use opq::syntax::ast::Objective;
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");
const EXPECTED: &str = "tests/expected/examples.txt";

/// Simulated runs per threshold: enough that a wrong value shows (the check is at 4
/// standard errors, about 0.045 at 2,000 runs for a value near 1/2).
const RUNS: u64 = 2_000;
const SEED: u64 = 7;

/// clarabel runs where the product has at most this many states (seconds in a test
/// build; the largest shipped variants take minutes).
const CLARABEL_STATES: usize = 40_000;

/// One line of the stored values.
#[derive(Clone, Debug, PartialEq)]
struct Row {
    file: String,
    variant: String,
    objective: String,
    threshold: f64,
    value: f64,
    task: f64,
}

impl Row {
    fn key(&self) -> (String, String, String) {
        (self.file.clone(), self.variant.clone(), format!("{}", self.threshold))
    }
    fn line(&self) -> String {
        format!(
            "{}\t{}\t{}\t{}\t{:.10}\t{:.10}",
            self.file, self.variant, self.objective, self.threshold, self.value, self.task
        )
    }
}

fn parse_expected(text: &str) -> Vec<Row> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            assert_eq!(f.len(), 6, "{EXPECTED}: a line needs 6 tab-separated fields: {l:?}");
            let num = |s: &str| s.parse::<f64>().unwrap_or_else(|_| panic!("{EXPECTED}: `{s}` is not a number"));
            Row {
                file: f[0].into(),
                variant: f[1].into(),
                objective: f[2].into(),
                threshold: num(f[3]),
                value: num(f[4]),
                task: num(f[5]),
            }
        })
        .collect()
}

fn compile_one(file: &Path, src: &str, variant: Option<&str>, solver: Solver) -> Compiled {
    let opts = Options { variant: variant.map(str::to_string), solver, ..Options::default() };
    let files = opq::import::read_imports(src, &Path::new(ROOT).join(file));
    match compile_with(src, &opts, &files) {
        Ok((c, _)) => c,
        Err(d) => panic!("{} variant {variant:?} with {solver:?} failed: {d:#?}", file.display()),
    }
}

fn rows_of(file: &Path, variant: Option<&str>, c: &Compiled) -> Vec<Row> {
    let objective = match c.objective {
        Objective::Opacity => "opacity",
        Objective::Transparency => "transparency",
    };
    c.results
        .iter()
        .map(|r| Row {
            file: file.display().to_string(),
            variant: variant.unwrap_or("-").to_string(),
            objective: objective.into(),
            threshold: r.threshold,
            value: r.value,
            task: r.task_probability,
        })
        .collect()
}

/// The answer of `opq design` for every shipped scenario with candidates: a row per
/// threshold, its variant column `design:` and the cheapest best design (`b1+p1`), its
/// value and task probability. (That a design's numbers are `compile`'s with the
/// candidates written in is tests/design.rs's concern.)
fn design_rows() -> Vec<Row> {
    let mut rows = Vec::new();
    for file in shipped::scenarios() {
        let src = std::fs::read_to_string(Path::new(ROOT).join(&file)).unwrap();
        let has_candidates = front_end(&src, None).0.is_some_and(|c| c.design.is_some());
        if !has_candidates {
            continue;
        }
        let files = opq::import::read_imports(&src, &Path::new(ROOT).join(&file));
        let (a, _) = opq::design::design(&src, &files, &opq::design::DesignOptions::default())
            .unwrap_or_else(|d| panic!("{}: opq design failed: {d:#?}", file.display()));
        for t in &a.thresholds {
            let best = &t.best[0];
            rows.push(Row {
                file: file.display().to_string(),
                variant: format!("design:{}", best.candidates.join("+")),
                objective: a.objective.into(),
                threshold: t.threshold,
                value: best.value,
                task: best.task_probability,
            });
        }
    }
    rows
}

/// Every scenario and variant: `(file, variant, source)`.
fn cases() -> Vec<(PathBuf, Option<String>, String)> {
    let mut out = Vec::new();
    for file in shipped::scenarios() {
        let src = std::fs::read_to_string(Path::new(ROOT).join(&file)).unwrap();
        let (checked, diags) = front_end(&src, None);
        let checked = checked.unwrap_or_else(|| panic!("{} does not check: {diags:#?}", file.display()));
        out.push((file.clone(), None, src.clone()));
        for v in checked.variants {
            out.push((file.clone(), Some(v), src.clone()));
        }
    }
    out
}

#[test]
fn every_shipped_scenario_and_variant_gives_its_stored_values_and_agrees_with_simulation() {
    let mut got = Vec::new();
    // How many of the 95% intervals (value and task, every threshold) hold the LP's value.
    let (mut covered, mut intervals) = (0, 0);
    for (k, (file, variant, src)) in cases().into_iter().enumerate() {
        let c = compile_one(&file, &src, variant.as_deref(), Solver::PolicyIteration);
        // A seed of its own per case: variants with the same policy would otherwise
        // draw the same runs and miss together.
        for r in simulate_all(&c, RUNS, SEED + k as u64).unwrap() {
            let inside = |(lo, hi): (f64, f64), x: f64| lo - 1e-9 <= x && x <= hi + 1e-9;
            covered += inside(r.value.ci95(), r.lp_value) as usize;
            covered += inside(r.task.ci95(), r.lp_task_probability) as usize;
            intervals += 2;
            let problems = r.disagreements();
            assert!(problems.is_empty(), "{} variant {variant:?}: {problems:#?}", file.display());
            let o = &r.outcome;
            assert_eq!(
                (o.opacity_mismatches, o.task_mismatches, o.estimate_misses),
                (0, 0, 0),
                "{} variant {variant:?}: the simulation's judges disagree with the automata",
                file.display()
            );
        }
        got.extend(rows_of(&file, variant.as_deref(), &c));
    }
    got.extend(design_rows());
    // Each holds its value with probability 0.95 (the degenerate ones, of a value 0 or
    // 1, always), so about 3 of the 96 miss; 10 misses are four standard deviations
    // more, as a simulation of the wrong chain or a biased judge would give.
    assert!(covered * 10 >= intervals * 9, "only {covered} of {intervals} 95% intervals hold the LP's value");
    let path = Path::new(ROOT).join(EXPECTED);
    if std::env::var_os("OPQ_BLESS").is_some() {
        let mut text = String::from(
            "# The values of every shipped scenario and variant (tests/examples.rs).\n\
             # file\tvariant\tobjective\tthreshold\tvalue\ttask_probability\n",
        );
        for r in &got {
            text.push_str(&r.line());
            text.push('\n');
        }
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, text).unwrap();
        return;
    }
    let stored = std::fs::read_to_string(&path).unwrap_or_default();
    let want = parse_expected(&stored);
    let mut problems = Vec::new();
    for r in &got {
        match want.iter().find(|w| w.key() == r.key()) {
            None => problems.push(format!("not stored: {}", r.line())),
            Some(w)
                if w.objective != r.objective || (w.value - r.value).abs() > 1e-8 || (w.task - r.task).abs() > 1e-8 =>
            {
                problems.push(format!("stored {}\n   got {}", w.line(), r.line()))
            }
            Some(_) => {}
        }
    }
    for w in &want {
        if !got.iter().any(|r| r.key() == w.key()) {
            problems.push(format!("stored, but no longer compiled: {}", w.line()));
        }
    }
    assert!(
        problems.is_empty(),
        "{EXPECTED} disagrees with what opq computes (after a deliberate change: OPQ_BLESS=1 cargo test --test examples):\n{}",
        problems.join("\n")
    );
}

/// clarabel solves the same LPs by another method: the same optimum, on every
/// scenario and variant small enough for a test build. (The task probability of an
/// optimal policy need not be unique, so only the value is compared; the pipeline has
/// checked that each policy meets its threshold.) The exact values are the stored ones,
/// which the other test holds to what the exact solver computes.
#[test]
fn clarabel_reaches_the_same_values_on_every_small_shipped_scenario() {
    let stored = parse_expected(&std::fs::read_to_string(Path::new(ROOT).join(EXPECTED)).unwrap());
    let mut compared = 0;
    for (file, variant, src) in cases() {
        // Built within the size clarabel is given, so that a larger product is refused
        // as soon as it passes it rather than built in full only to be skipped.
        let built = opq::pipeline::build_with(
            &src,
            variant.as_deref(),
            &opq::import::read_imports(&src, &Path::new(ROOT).join(&file)),
            opq::limit::Limits { max_states: CLARABEL_STATES },
        );
        match built {
            Ok(_) => {}
            Err(d) if d.iter().any(|d| d.code == opq::diag::Code::Limit) => continue,
            Err(d) => panic!("{}: {d:#?}", file.display()),
        }
        let t = std::time::Instant::now();
        let ipm = compile_one(&file, &src, variant.as_deref(), Solver::Clarabel);
        for b in rows_of(&file, variant.as_deref(), &ipm) {
            let a = stored.iter().find(|w| w.key() == b.key()).unwrap_or_else(|| panic!("not stored: {}", b.line()));
            assert!(
                (a.value - b.value).abs() <= 1e-6,
                "{} variant {variant:?} threshold {}: exact {} vs clarabel {}",
                file.display(),
                a.threshold,
                a.value,
                b.value
            );
        }
        eprintln!("{} {variant:?}: clarabel in {:.1} s", file.display(), t.elapsed().as_secs_f64());
        compared += 1;
    }
    assert!(compared >= 5, "clarabel compared on {compared} scenarios only");
}
