//! The command line. Results go to stdout (or `-o`), diagnostics to stderr.
//! Exit codes: 0 success, 1 the input is wrong (or the result could not be verified),
//! 2 usage.

use crate::diag::{self, Code, Diagnostic, Style};
use crate::lp::Solver;
use crate::pipeline::{self, Options};
use crate::report::compile::{self as fmt, GivenThreshold, TableOptions, View};
use crate::syntax::ast::Objective;
use clap::{Parser, Subcommand, ValueEnum};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};

#[derive(Parser, Debug)]
#[command(
    name = "opq",
    version,
    about = "Plan for secrecy: policies that keep an LTLf secret opaque (or transparent) while a task succeeds"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print no warnings (errors are still printed).
    #[arg(long, global = true)]
    quiet: bool,
}

/// `--quiet`: warnings are not printed.
static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// How `opq compile`'s table shows a policy.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum PolicyView {
    /// One line per MDP state, summed over the policy's memory.
    Compact,
    /// One line per product state (MDP state, task state, opaque state), with what they mean.
    Full,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum ObjectiveArg {
    Opacity,
    Transparency,
}

/// The occupancy LP's solver (see `opq::lp`).
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum SolverArg {
    /// Exact: policy iteration for the Lagrangian, certified by its dual bound.
    PolicyIteration,
    /// clarabel's interior-point method, an independent second route.
    Clarabel,
}

impl From<SolverArg> for Solver {
    fn from(s: SolverArg) -> Self {
        match s {
            SolverArg::PolicyIteration => Solver::PolicyIteration,
            SolverArg::Clarabel => Solver::Clarabel,
        }
    }
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum Format {
    Table,
    Json,
    Csv,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum ReportFormat {
    Table,
    Json,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum DfaFormat {
    Text,
    Json,
    Dot,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compile a scenario to policies, one per task threshold.
    Compile {
        file: PathBuf,
        /// Override the file's objective.
        #[arg(long, value_enum)]
        objective: Option<ObjectiveArg>,
        /// Override the file's thresholds (one or more).
        #[arg(long, num_args = 1..)]
        threshold: Option<Vec<GivenThreshold>>,
        /// Output format (default: `table` on a terminal, `json` otherwise, or from the `-o` extension).
        #[arg(long, value_enum)]
        format: Option<Format>,
        /// Write the result to this file (atomically) instead of stdout.
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
        /// Compile this variant of the scenario.
        #[arg(long)]
        variant: Option<String>,
        /// Show stage timings in the table.
        #[arg(long)]
        timings: bool,
        /// Print zero timings in JSON, for byte-identical output across runs.
        #[arg(long)]
        no_timings: bool,
        /// Compile the base scenario and every variant, and compare them.
        #[arg(long, conflicts_with = "variant")]
        all_variants: bool,
        /// The occupancy LP's solver.
        #[arg(long, value_enum, default_value = "policy-iteration")]
        solver: SolverArg,
        /// How the table shows each policy.
        #[arg(long, value_enum, default_value = "compact")]
        policy: PolicyView,
    },
    /// The exact trade-off curve: the best objective for every task probability.
    Frontier {
        file: PathBuf,
        /// Override the file's objective.
        #[arg(long, value_enum)]
        objective: Option<ObjectiveArg>,
        #[arg(long)]
        variant: Option<String>,
        /// Write to this file; `.svg`, `.json` and `.csv` choose the format (else a table).
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
    },
    /// Draw a scenario, and with a threshold its plan (`.svg`, `.png`; `.dot` for explicit MDPs).
    Render {
        file: PathBuf,
        /// Compile for this task threshold and draw the policy on top.
        #[arg(long)]
        threshold: Option<GivenThreshold>,
        /// Override the file's objective.
        #[arg(long, value_enum)]
        objective: Option<ObjectiveArg>,
        #[arg(long)]
        variant: Option<String>,
        /// The picture: `.svg` or `.png` (gridworlds), `.dot`, `.svg` or `.png` (explicit, via Graphviz).
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
    /// Parse and check a scenario without solving it.
    Check {
        file: PathBuf,
        #[arg(long)]
        variant: Option<String>,
    },
    /// Print the minimal DFA of an LTLf formula.
    Ltlf {
        formula: String,
        #[arg(long, value_enum, default_value = "text")]
        format: DfaFormat,
    },
    /// Explain a diagnostic code (or list them all).
    Explain { code: Option<String> },
    /// Compile, then run each policy on the MDP and compare the frequencies with the LP.
    Simulate {
        file: PathBuf,
        /// Override the file's objective.
        #[arg(long, value_enum)]
        objective: Option<ObjectiveArg>,
        /// Override the file's thresholds (one or more).
        #[arg(long, num_args = 1..)]
        threshold: Option<Vec<f64>>,
        /// Runs per policy.
        #[arg(long, default_value_t = 5000, value_parser = clap::value_parser!(u64).range(1..))]
        runs: u64,
        /// Seed of the random numbers (the same seed gives the same output everywhere).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output format (default: `table` on a terminal, `json` otherwise).
        #[arg(long, value_enum)]
        format: Option<ReportFormat>,
        #[arg(long)]
        variant: Option<String>,
        /// The occupancy LP's solver.
        #[arg(long, value_enum, default_value = "policy-iteration")]
        solver: SolverArg,
    },
    /// Evaluate a policy file (from `opq compile --format json`) or the uniform policy exactly.
    Evaluate {
        file: PathBuf,
        /// The policy file: the JSON that `opq compile --format json` writes.
        #[arg(long, conflicts_with = "uniform", required_unless_present = "uniform")]
        policy: Option<PathBuf>,
        /// Evaluate the uniform random policy over the enabled actions (stop included).
        #[arg(long)]
        uniform: bool,
        /// Evaluate only the file's policy for this threshold.
        #[arg(long)]
        threshold: Option<f64>,
        /// Output format (default: `table` on a terminal, `json` otherwise).
        #[arg(long, value_enum)]
        format: Option<ReportFormat>,
        #[arg(long)]
        variant: Option<String>,
    },
    /// Run the language server on stdin and stdout (what editors start).
    Lsp,
}

/// Diagnostics style for stderr: colour and Unicode only on a terminal.
pub fn stderr_style() -> Style {
    let tty = std::io::stderr().is_terminal();
    let color = tty && std::env::var_os("NO_COLOR").is_none();
    Style { color, unicode: tty, width: 100 }
}

fn report(diags: &[Diagnostic], name: &str, source: &str) {
    let kept: Vec<Diagnostic>;
    let diags = if QUIET.load(std::sync::atomic::Ordering::Relaxed) {
        kept = diags.iter().filter(|d| d.severity != diag::Severity::Warning).cloned().collect();
        &kept[..]
    } else {
        diags
    };
    if diags.is_empty() {
        return;
    }
    let s = diag::render(diags, name, source, stderr_style());
    let _ = std::io::stderr().write_all(s.as_bytes());
}

fn read(path: &Path) -> Result<String, i32> {
    std::fs::read_to_string(path).map_err(|e| {
        let d = Diagnostic::error(Code::Io, format!("cannot read {}: {e}", path.display()))
            .help("check the path and its permissions");
        report(&[d], &path.display().to_string(), "");
        1
    })
}

/// Writes `data` to `path` atomically: a temporary file in the same folder, renamed.
pub fn write_atomically(path: &Path, data: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp.{}", std::process::id()));
    let res = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(data)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if res.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    res
}

fn emit(output: Option<&Path>, text: &str) -> i32 {
    match output {
        Some(p) => match write_atomically(p, text.as_bytes()) {
            Ok(()) => 0,
            Err(e) => {
                report(&[Diagnostic::error(Code::Io, format!("cannot write {}: {e}", p.display()))], "", "");
                1
            }
        },
        None => {
            let mut out = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error worth a message.
            let _ = out.write_all(text.as_bytes());
            let _ = out.flush();
            0
        }
    }
}

impl From<ObjectiveArg> for Objective {
    fn from(o: ObjectiveArg) -> Self {
        match o {
            ObjectiveArg::Opacity => Objective::Opacity,
            ObjectiveArg::Transparency => Objective::Transparency,
        }
    }
}

/// `opq render` and `opq frontier`: read the file, make the output, report, write.
fn picture_command(
    file: &Path,
    output: Option<&Path>,
    make: impl FnOnce(&str) -> Result<(crate::report::render::Output, Vec<Diagnostic>), Vec<Diagnostic>>,
) -> i32 {
    let src = match read(file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let name = file.display().to_string();
    match make(&src) {
        Ok((out, warnings)) => {
            report(&warnings, &name, &src);
            write_output(output, &out)
        }
        Err(diags) => {
            report(&diags, &name, &src);
            1
        }
    }
}

/// A picture or a text result: to its file through `report::write_file`, text alone
/// to stdout.
fn write_output(path: Option<&Path>, out: &crate::report::render::Output) -> i32 {
    use crate::report::render::Output;
    match (path, out) {
        (None, Output::Text(t)) => emit(None, t),
        (None, Output::Bytes(_)) => {
            eprintln!("error: a picture needs an output file: pass `-o FILE`");
            2
        }
        (Some(p), out) => {
            let bytes = match out {
                Output::Text(t) => t.as_bytes(),
                Output::Bytes(b) => b.as_slice(),
            };
            match crate::report::write_file(p, bytes) {
                Ok(()) => 0,
                Err(e) => {
                    report(&[Diagnostic::error(Code::Io, format!("cannot write {}: {e}", p.display()))], "", "");
                    1
                }
            }
        }
    }
}

pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return match e.kind() {
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion => 0,
                _ => 2,
            };
        }
    };
    QUIET.store(cli.quiet, std::sync::atomic::Ordering::Relaxed);
    run(cli.command)
}

fn run(cmd: Command) -> i32 {
    match cmd {
        Command::Compile {
            file,
            objective,
            threshold,
            format,
            output,
            variant,
            timings,
            no_timings,
            all_variants,
            solver,
            policy,
        } => {
            let given: Option<Vec<String>> = threshold.as_ref().map(|ts| ts.iter().map(|t| t.text.clone()).collect());
            let threshold: Option<Vec<f64>> = threshold.map(|ts| ts.iter().map(|t| t.value).collect());
            let src = match read(&file) {
                Ok(s) => s,
                Err(code) => return code,
            };
            let name = file.display().to_string();
            let objective = objective.map(|o| match o {
                ObjectiveArg::Opacity => Objective::Opacity,
                ObjectiveArg::Transparency => Objective::Transparency,
            });
            let variants: Vec<Option<String>> = if all_variants {
                let (checked, diags) = pipeline::front_end(&src, None);
                let Some(checked) = checked else {
                    report(&diags, &name, &src);
                    return 1;
                };
                std::iter::once(None).chain(checked.variants.into_iter().map(Some)).collect()
            } else {
                vec![variant]
            };
            let mut compiled = Vec::new();
            for v in variants {
                let opts = Options { objective, thresholds: threshold.clone(), variant: v, solver: solver.into() };
                match pipeline::compile(&src, &opts) {
                    Ok((c, warnings)) => {
                        report(&warnings, &name, &src);
                        compiled.push(c);
                    }
                    Err(diags) => {
                        report(&diags, &name, &src);
                        return 1;
                    }
                }
            }
            let format =
                format.unwrap_or_else(|| match output.as_ref().and_then(|p| p.extension()).and_then(|e| e.to_str()) {
                    Some("json") => Format::Json,
                    Some("csv") => Format::Csv,
                    Some(_) => Format::Table,
                    None if std::io::stdout().is_terminal() => Format::Table,
                    None => Format::Json,
                });
            let views: Vec<View> = compiled.iter().map(|c| View::new(c, &src, given.as_deref())).collect();
            let topts = TableOptions { timings, full: policy == PolicyView::Full };
            let text = match (format, views.as_slice()) {
                (Format::Table, [one]) => fmt::table(one, topts),
                (Format::Json, [one]) => fmt::json(one, !no_timings),
                (Format::Csv, [one]) => fmt::csv(one),
                (Format::Table, many) => {
                    let mut t = fmt::comparison(many);
                    for v in many {
                        t.push_str("\n");
                        t.push_str(&fmt::table(v, topts));
                    }
                    t
                }
                (Format::Json, many) => {
                    let parts: Vec<String> =
                        many.iter().map(|c| fmt::json(c, !no_timings).trim_end().to_string()).collect();
                    format!("[\n{}\n]\n", parts.join(",\n"))
                }
                (Format::Csv, many) => many
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        let body = fmt::csv(c);
                        let c = c.c;
                        let mut lines = body.lines();
                        let header = lines.next().unwrap_or_default();
                        let rows: String = lines.map(|l| format!("{},{l}\n", c.scenario)).collect();
                        if i == 0 { format!("scenario,{header}\n{rows}") } else { rows }
                    })
                    .collect(),
            };
            emit(output.as_deref(), &text)
        }
        Command::Check { file, variant } => {
            let src = match read(&file) {
                Ok(s) => s,
                Err(code) => return code,
            };
            let name = file.display().to_string();
            let (checked, diags) = pipeline::front_end(&src, variant.as_deref());
            report(&diags, &name, &src);
            if checked.is_some() {
                eprintln!("{name}: no errors");
                0
            } else {
                1
            }
        }
        Command::Ltlf { formula, format } => {
            let f = match crate::syntax::parse_formula(&formula) {
                Ok(f) => f,
                Err(d) => {
                    report(&[d], "<formula>", &formula);
                    return 1;
                }
            };
            let dfa = match crate::ltlf::compile(&f) {
                Ok(d) => d,
                Err(d) => {
                    report(&[d], "<formula>", &formula);
                    return 1;
                }
            };
            let text = match format {
                DfaFormat::Text => crate::ltlf::render::text(&dfa),
                DfaFormat::Json => crate::ltlf::render::json(&dfa) + "\n",
                DfaFormat::Dot => crate::ltlf::render::dot(&dfa),
            };
            emit(None, &text)
        }
        Command::Lsp => crate::lsp::run(),
        Command::Render { file, threshold, objective, variant, output } => {
            picture_command(&file, Some(&output), |src| {
                crate::report::render::command(
                    src,
                    threshold.as_ref(),
                    objective.map(Into::into),
                    variant.as_deref(),
                    &output,
                )
            })
        }
        Command::Frontier { file, objective, variant, output } => picture_command(&file, output.as_deref(), |src| {
            crate::report::frontier::command(src, objective.map(Into::into), variant.as_deref(), output.as_deref())
        }),
        Command::Simulate { file, objective, threshold, runs, seed, format, variant, solver } => {
            simulate_command(&file, objective, threshold, runs, seed, format, variant, solver)
        }
        Command::Evaluate { file, policy, uniform, threshold, format, variant } => {
            evaluate_command(&file, policy.as_deref(), uniform, threshold, format, variant)
        }
        Command::Explain { code } => match code {
            None => {
                let mut s = String::new();
                for c in Code::ALL {
                    s.push_str(&format!("{:<28} {}\n", c.as_str(), c.explain().split(". ").next().unwrap_or("")));
                }
                emit(None, &s)
            }
            Some(c) => match Code::from_str(&c) {
                Some(code) => emit(None, &format!("{}\n\n{}\n", code.as_str(), code.explain())),
                None => {
                    eprintln!("error: no diagnostic code `{c}`; `opq explain` lists them all");
                    2
                }
            },
        },
    }
}

fn report_format(format: Option<ReportFormat>) -> ReportFormat {
    format.unwrap_or(if std::io::stdout().is_terminal() { ReportFormat::Table } else { ReportFormat::Json })
}

/// `opq simulate`: compile, simulate every threshold's policy, compare with the LP.
#[allow(clippy::too_many_arguments)]
fn simulate_command(
    file: &Path,
    objective: Option<ObjectiveArg>,
    threshold: Option<Vec<f64>>,
    runs: u64,
    seed: u64,
    format: Option<ReportFormat>,
    variant: Option<String>,
    solver: SolverArg,
) -> i32 {
    let src = match read(file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let name = file.display().to_string();
    let opts = Options {
        objective: objective.map(|o| match o {
            ObjectiveArg::Opacity => Objective::Opacity,
            ObjectiveArg::Transparency => Objective::Transparency,
        }),
        thresholds: threshold,
        variant,
        solver: solver.into(),
    };
    let (compiled, warnings) = match pipeline::compile(&src, &opts) {
        Ok(x) => x,
        Err(diags) => {
            report(&diags, &name, &src);
            return 1;
        }
    };
    report(&warnings, &name, &src);
    let reports = match crate::sim::simulate_all(&compiled, runs, seed) {
        Ok(r) => r,
        Err(m) => {
            report(&[Diagnostic::error(Code::Simulation, m)], &name, &src);
            return 1;
        }
    };
    let (sc, obj) = (compiled.scenario.as_str(), compiled.objective);
    let text = match report_format(format) {
        ReportFormat::Table => crate::sim::output::simulate_table(sc, obj, runs, seed, &reports),
        ReportFormat::Json => crate::sim::output::simulate_json(sc, obj, runs, seed, &reports),
    };
    let code = emit(None, &text);
    let problems: Vec<Diagnostic> = reports.iter().flat_map(|r| r.disagreements()).collect();
    report(&problems, &name, &src);
    if problems.is_empty() { code } else { 1 }
}

/// `opq evaluate`: the exact PH, PT and task probability of a given policy.
fn evaluate_command(
    file: &Path,
    policy: Option<&Path>,
    uniform: bool,
    threshold: Option<f64>,
    format: Option<ReportFormat>,
    variant: Option<String>,
) -> i32 {
    use crate::sim::{Model, load, output};
    if uniform && threshold.is_some() {
        eprintln!("error: --threshold picks one policy of a --policy file; the uniform policy has no threshold");
        return 2;
    }
    let src = match read(file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let name = file.display().to_string();
    let (built, warnings) = match pipeline::build(&src, variant.as_deref()) {
        Ok(x) => x,
        Err(diags) => {
            report(&diags, &name, &src);
            return 1;
        }
    };
    report(&warnings, &name, &src);
    let (label, text, mut policies) = match (uniform, policy) {
        (true, _) | (false, None) => {
            let dist = crate::policy::evaluate::uniform(&built.product);
            let p = load::LoadedPolicy { threshold: None, recorded_value: None, recorded_task_probability: None, dist };
            ("uniform".to_string(), String::new(), vec![p])
        }
        (false, Some(path)) => {
            let text = match read(path) {
                Ok(s) => s,
                Err(code) => return code,
            };
            let pname = path.display().to_string();
            match load::load(&text, &Model::of_built(&built)) {
                Ok((f, w)) => {
                    report(&w, &pname, &text);
                    (pname, text, f.policies)
                }
                Err(diags) => {
                    report(&diags, &pname, &text);
                    return 1;
                }
            }
        }
    };
    if let Some(t) = threshold {
        let have: Vec<String> = policies.iter().filter_map(|p| p.threshold).map(crate::check::fmt_num).collect();
        policies.retain(|p| p.threshold.is_some_and(|x| (x - t).abs() <= 1e-9));
        if policies.is_empty() {
            let d = Diagnostic::error(
                Code::Policy,
                format!("the policy file has no policy for threshold {}", crate::check::fmt_num(t)),
            )
            .help(if have.is_empty() {
                "its results give no thresholds; leave out --threshold".to_string()
            } else {
                format!("it has policies for {}", have.join(", "))
            });
            report(&[d], &label, &text);
            return 1;
        }
    }
    let mut rows = Vec::new();
    for p in &policies {
        match crate::policy::evaluate::evaluate(&built.product, &p.dist) {
            Ok(e) => rows.push(output::Evaluated {
                threshold: p.threshold,
                evaluation: e,
                recorded_value: p.recorded_value,
                recorded_task_probability: p.recorded_task_probability,
            }),
            Err(m) => {
                let which =
                    p.threshold.map(|t| format!("threshold {}: ", crate::check::fmt_num(t))).unwrap_or_default();
                report(&[Diagnostic::error(Code::Policy, format!("{which}{m}"))], &label, &text);
                return 1;
            }
        }
    }
    let sc = built.checked.name.as_str();
    let out = match report_format(format) {
        ReportFormat::Table => output::evaluate_table(sc, &label, &rows),
        ReportFormat::Json => output::evaluate_json(sc, &label, &rows),
    };
    emit(None, &out)
}
