//! `opq design`: the command-line side of [`crate::design`] (reading the file, the
//! options, printing the answer as a table, JSON or CSV, or drawing the best design).

use crate::design::{self, Answer, DesignOptions, Ranked};
use crate::diag::{Code, Diagnostic};
use crate::output;
use crate::pipeline::Options;
use crate::report::compile::GivenThreshold;
use crate::syntax::ast::Objective;
use std::path::{Path, PathBuf};

#[derive(Copy, Clone, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DesignFormat {
    Table,
    Json,
    Csv,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DesignObjective {
    Opacity,
    Transparency,
}

/// The arguments of `opq design`.
#[derive(clap::Args, Debug)]
pub struct DesignArgs {
    pub file: PathBuf,
    /// Override the file's thresholds (one or more).
    #[arg(long, num_args = 1..)]
    pub threshold: Option<Vec<GivenThreshold>>,
    /// Override the file's objective.
    #[arg(long, value_enum)]
    pub objective: Option<DesignObjective>,
    /// Override the file's budget.
    #[arg(long)]
    pub budget: Option<u64>,
    /// How many of the best maximal designs to rank at each threshold (runners-up past the
    /// first; fewer prune more).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub top: u64,
    /// Output format (default: `table`, or from the `-o` extension: `.json`, `.csv`).
    #[arg(long, value_enum)]
    pub format: Option<DesignFormat>,
    /// Write the answer to this file; `.svg` or `.png` draws the best design at the
    /// first threshold instead.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Design for this variant of the scenario.
    #[arg(long)]
    pub variant: Option<String>,
    /// The best design at every budget, from the cheapest candidate to all of them
    /// (`-o plot.svg` plots its value against the budget).
    #[arg(long, conflicts_with = "budget")]
    pub by_budget: bool,
    /// Solve every affordable design (no pruning): slower, the same answer.
    #[arg(long)]
    pub no_prune: bool,
    /// The most designs the search may solve.
    #[arg(long, default_value_t = design::DEFAULT_MAX_DESIGNS as u64, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_designs: u64,
    /// The most states any stage may build for one design (see `opq explain limit`).
    #[arg(long, default_value_t = crate::limit::DEFAULT_MAX_STATES as u64, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_states: u64,
}

/// Runs `opq design`; returns the exit code (0 done, 1 the input is wrong, 2 usage).
pub fn run(args: DesignArgs) -> i32 {
    let ext = args.output.as_deref().and_then(Path::extension).and_then(|e| e.to_str()).map(str::to_ascii_lowercase);
    let picture = matches!(ext.as_deref(), Some("svg" | "png"));
    let format = match (args.format, ext.as_deref()) {
        (Some(f), _) => f,
        (None, Some("json")) => DesignFormat::Json,
        (None, Some("csv")) => DesignFormat::Csv,
        _ => DesignFormat::Table,
    };
    let src = match crate::cli::read(&args.file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let name = args.file.display().to_string();
    let imports = crate::import::read_imports(&src, &args.file);
    let opts = DesignOptions {
        compile: Options {
            objective: args.objective.map(|o| match o {
                DesignObjective::Opacity => Objective::Opacity,
                DesignObjective::Transparency => Objective::Transparency,
            }),
            thresholds: args.threshold.as_ref().map(|ts| ts.iter().map(|t| t.value).collect()),
            variant: args.variant.clone(),
            limits: crate::limit::Limits { max_states: args.max_states as usize },
            ..Options::default()
        },
        budget: args.budget,
        top: args.top as usize,
        prune: !args.no_prune,
        max_designs: args.max_designs as usize,
    };
    if args.by_budget {
        return match design::by_budget(&src, &imports, &opts) {
            Ok((answers, warnings)) => {
                crate::cli::report(&warnings, &name, &src);
                let text = if picture {
                    let svg = crate::report::design::budget_svg(&answers);
                    if ext.as_deref() == Some("png") {
                        match crate::report::render::png(&svg) {
                            Ok(b) => return write_bytes(args.output.as_deref(), &b),
                            Err(m) => {
                                crate::cli::report(&[Diagnostic::error(Code::Render, m)], "", "");
                                return 1;
                            }
                        }
                    }
                    svg
                } else {
                    match format {
                        DesignFormat::Json => {
                            let mut s = serde_json::to_string_pretty(&answers).unwrap_or_default();
                            s.push('\n');
                            s
                        }
                        DesignFormat::Csv => budget_csv(&answers),
                        DesignFormat::Table => budget_table(&answers),
                    }
                };
                output::emit(output::Target::of(args.output.as_deref()), text.as_bytes())
            }
            Err(diags) => {
                crate::cli::report(&diags, &name, &src);
                1
            }
        };
    }
    let (answer, warnings) = match design::design(&src, &imports, &opts) {
        Ok(a) => a,
        Err(diags) => {
            crate::cli::report(&diags, &name, &src);
            return 1;
        }
    };
    crate::cli::report(&warnings, &name, &src);
    if picture {
        let Some(path) = args.output.as_deref() else { return 2 };
        return match draw(&answer, ext.as_deref() == Some("png")) {
            Ok(bytes) => match crate::report::write_file(path, &bytes) {
                Ok(()) => 0,
                Err(e) => {
                    crate::cli::report(
                        &[Diagnostic::error(Code::Io, format!("cannot write {}: {e}", path.display()))],
                        "",
                        "",
                    );
                    1
                }
            },
            Err(d) => {
                crate::cli::report(&[d], &name, &src);
                1
            }
        };
    }
    let text = match format {
        DesignFormat::Table => table(&answer),
        DesignFormat::Json => json(&answer),
        DesignFormat::Csv => csv(&answer),
    };
    output::emit(output::Target::of(args.output.as_deref()), text.as_bytes())
}

fn write_bytes(path: Option<&Path>, bytes: &[u8]) -> i32 {
    let Some(path) = path else { return 2 };
    match crate::report::write_file(path, bytes) {
        Ok(()) => 0,
        Err(e) => {
            crate::cli::report(&[Diagnostic::error(Code::Io, format!("cannot write {}: {e}", path.display()))], "", "");
            1
        }
    }
}

/// The budget sweep as a table: per budget, the cheapest best design and its value at
/// each threshold.
fn budget_table(answers: &[Answer]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let Some(first) = answers.first() else { return s };
    let v = value_name(first);
    let _ = writeln!(s, "design {}: objective {}, the best design by budget", first.scenario, first.objective);
    let _ = write!(s, "{:>8}", "budget");
    for t in &first.thresholds {
        let _ = write!(s, "  {:>10}", format!("{v} at {}", crate::check::fmt_num(t.threshold)));
    }
    let _ = writeln!(s, "  best design (first threshold)");
    for a in answers {
        let _ = write!(s, "{:>8}", a.budget);
        for t in &a.thresholds {
            let _ = write!(s, "  {:>10.6}", t.value);
        }
        let best = a.thresholds.first().and_then(|t| t.best.first()).map(design_name).unwrap_or_default();
        let _ = writeln!(s, "  {best}");
    }
    s
}

/// One row per budget and threshold: `budget,threshold,value,design,cost`.
fn budget_csv(answers: &[Answer]) -> String {
    use std::fmt::Write;
    let mut s = String::from("budget,threshold,value,design,cost\n");
    for a in answers {
        for t in &a.thresholds {
            let (d, c) = t.best.first().map_or((String::new(), 0), |r| (r.candidates.join(" "), r.cost));
            let _ = writeln!(s, "{},{},{},{d},{c}", a.budget, crate::check::fmt_num(t.threshold), t.value);
        }
    }
    s
}

/// The picture of the best design (the cheapest of the tying ones) at the first threshold.
fn draw(answer: &Answer, png: bool) -> Result<Vec<u8>, Diagnostic> {
    let Some(best) = answer.thresholds.first().and_then(|t| t.best.first()) else {
        return Err(Diagnostic::error(Code::Design, "no design to draw"));
    };
    let svg = crate::report::design::svg(answer, best.mask, answer.thresholds[0].threshold);
    if png {
        crate::report::render::png(&svg).map_err(|m| Diagnostic::error(Code::Render, m))
    } else {
        Ok(svg.into_bytes())
    }
}

fn value_name(a: &Answer) -> &'static str {
    if a.objective == "opacity" { "PH" } else { "PT" }
}

fn design_name(r: &Ranked) -> String {
    if r.candidates.is_empty() { "(none)".into() } else { r.candidates.join(" + ") }
}

/// The answer as a table for people.
pub fn table(a: &Answer) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let v = value_name(a);
    let goal = if a.objective == "opacity" { "least" } else { "most" };
    let _ = writeln!(s, "design {}: objective {}, budget {}", a.scenario, a.objective, a.budget);
    let cands: Vec<String> =
        a.candidates.iter().map(|c| format!("{} ({}, cost {})", c.name, serde_plain(&c.kind), c.cost)).collect();
    let _ = writeln!(s, "candidates: {}", cands.join(", "));
    let c = &a.counts;
    let _ = writeln!(
        s,
        "designs: {} affordable, {} maximal; solved {}, pruned by bounds {}, not solved {} (bound observers solved: {})",
        c.designs, c.maximal, c.solved, c.pruned_by_bound, c.not_solved, c.bounds
    );
    for t in &a.thresholds {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "threshold {}: the {goal} {v} any design leaves is {:.6}",
            crate::check::fmt_num(t.threshold),
            t.value
        );
        let _ = writeln!(
            s,
            "  best designs ({}{}):",
            t.best.len(),
            if t.ties_complete { "" } else { ", search for ties incomplete" }
        );
        for r in &t.best {
            let _ = writeln!(
                s,
                "    {:<28} cost {:<4} {v} {:.6}  task {:.6}{}",
                design_name(r),
                r.cost,
                r.value,
                r.task_probability,
                if r.maximal { "" } else { "  (not maximal)" }
            );
        }
        if t.ranking.len() > 1 {
            let _ = writeln!(s, "  the best maximal designs (--top {}):", t.ranking.len());
        }
        for (i, r) in t.ranking.iter().enumerate().filter(|_| t.ranking.len() > 1) {
            let _ = writeln!(
                s,
                "    {}. {:<25} cost {:<4} {v} {:.6}  task {:.6}",
                i + 1,
                design_name(r),
                r.cost,
                r.value,
                r.task_probability
            );
        }
    }
    s
}

fn serde_plain(k: &crate::check::design::CandidateKind) -> &'static str {
    match k {
        crate::check::design::CandidateKind::Sensor => "sensor",
        crate::check::design::CandidateKind::Drone => "drone",
    }
}

/// The answer as JSON (no timings: the same input gives the same bytes).
pub fn json(a: &Answer) -> String {
    let mut s = serde_json::to_string_pretty(a).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    s.push('\n');
    s
}

/// One row per listed design: `threshold,list,rank,design,cost,value,task_probability,maximal`.
pub fn csv(a: &Answer) -> String {
    use std::fmt::Write;
    let mut s = String::from("threshold,list,rank,design,cost,value,task_probability,maximal\n");
    for t in &a.thresholds {
        for (list, rows) in [("best", &t.best), ("ranking", &t.ranking)] {
            for (i, r) in rows.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "{},{list},{},{},{},{},{},{}",
                    crate::check::fmt_num(t.threshold),
                    i + 1,
                    r.candidates.join(" "),
                    r.cost,
                    r.value,
                    r.task_probability,
                    r.maximal
                );
            }
        }
    }
    s
}
