//! The command line. Results go to stdout (or `-o`), diagnostics to stderr.
//! Exit codes: 0 success, 1 the input is wrong (or the result could not be verified),
//! 2 usage.

use crate::diag::{self, Code, Diagnostic, Span};
use crate::lp::Solver;
use crate::output;
use crate::pipeline::{self, Options};
use crate::report::compile::{self as fmt, GivenThreshold, TableOptions, View};
use crate::syntax::ast::Objective;
use clap::{CommandFactory, Parser, Subcommand, ValueEnum};
use std::io::IsTerminal;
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
    /// The most bytes opq reads from any one input file [default: 64 MiB for a scenario, 256 MiB for an imported model file or a policy file].
    #[arg(long, global = true, value_name = "BYTES", value_parser = clap::value_parser!(u64).range(1..))]
    max_input_bytes: Option<u64>,
    /// A folder that imported model files may come from, besides the scenario's own (repeatable).
    #[arg(long = "import-dir", global = true, value_name = "DIR")]
    import_dirs: Vec<PathBuf>,
}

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
        /// The most states any stage may build (see `opq explain limit`).
        #[arg(long, default_value_t = crate::limit::DEFAULT_MAX_STATES as u64, value_parser = clap::value_parser!(u64).range(1..))]
        max_states: u64,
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
    /// Compile at one threshold, sample one play of the policy, and show why the observer can (not) tell its secret.
    ExplainPlay {
        file: PathBuf,
        /// The task threshold to compile for.
        #[arg(long)]
        threshold: GivenThreshold,
        /// Seed of the random numbers (the play is the first run of `opq simulate --seed S`).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Override the file's objective.
        #[arg(long, value_enum)]
        objective: Option<ObjectiveArg>,
        #[arg(long)]
        variant: Option<String>,
        /// Output format (default: `table`, or from the `-o` extension: `.json` is JSON).
        #[arg(long, value_enum)]
        format: Option<ReportFormat>,
        /// Write the explanation to this file instead of stdout.
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
    },
    /// Choose the candidate sensors and drones that leave the robot the least to hide (or help it be seen best) within the budget.
    Design(crate::design_cli::DesignArgs),
    /// Parse and check a scenario without solving it.
    Check {
        file: PathBuf,
        #[arg(long)]
        variant: Option<String>,
        /// The objective `compile` will be given (then the file need not declare one).
        #[arg(long, value_enum)]
        objective: Option<ObjectiveArg>,
        /// The thresholds `compile` will be given (then the file need not declare any).
        #[arg(long, num_args = 1..)]
        threshold: Option<Vec<f64>>,
    },
    /// Print the minimal DFA of an LTLf formula.
    Ltlf {
        formula: String,
        #[arg(long, value_enum, default_value = "text")]
        format: DfaFormat,
        /// The size limit of the construction (see `opq explain limit`).
        #[arg(long, default_value_t = crate::limit::DEFAULT_MAX_STATES as u64, value_parser = clap::value_parser!(u64).range(1..))]
        max_states: u64,
    },
    /// Explain a diagnostic code (or list them all).
    Explain { code: Option<String> },
    /// Shell completions for opq (e.g. `opq completions bash -o ~/.local/share/bash-completion/completions/opq`).
    Completions {
        /// The shell to complete for.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
        /// Write the script to this file instead of stdout.
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
    },
    /// The manual page of opq, or of one of its commands, in roff (`opq man compile | man -l -`).
    Man {
        /// The command whose page to write (`opq-compile(1)`); without it, opq's own page.
        command: Option<String>,
        /// Write the page to this file instead of stdout (e.g. `opq.1`).
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
    },
    /// Compile, then run each policy on the MDP and compare the frequencies with the LP.
    Simulate {
        file: PathBuf,
        /// Simulate the policies of this file (as `opq evaluate --policy` reads it) instead
        /// of compiling; `--threshold` picks among them, the exact evaluation is the reference.
        #[arg(long)]
        policy: Option<PathBuf>,
        /// Override the file's objective.
        #[arg(long, value_enum)]
        objective: Option<ObjectiveArg>,
        /// Override the file's thresholds (one or more).
        #[arg(long, num_args = 1..)]
        threshold: Option<Vec<GivenThreshold>>,
        /// Runs per policy.
        #[arg(long, default_value_t = 5000, value_parser = clap::value_parser!(u64).range(1..))]
        runs: u64,
        /// The most runs in all (runs per policy times policies) opq makes before refusing.
        #[arg(long, default_value_t = crate::sim::DEFAULT_MAX_RUNS)]
        max_runs: u64,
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
        /// The most states any stage may build (see `opq explain limit`).
        #[arg(long, default_value_t = crate::limit::DEFAULT_MAX_STATES as u64, value_parser = clap::value_parser!(u64).range(1..))]
        max_states: u64,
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
        /// The most states any stage may build (see `opq explain limit`).
        #[arg(long, default_value_t = crate::limit::DEFAULT_MAX_STATES as u64, value_parser = clap::value_parser!(u64).range(1..))]
        max_states: u64,
    },
    /// Run the language server on stdin and stdout (what editors start).
    Lsp,
    /// Format scenarios in place in the canonical layout (stdin to stdout without files).
    Fmt {
        files: Vec<PathBuf>,
        /// Change nothing; print a diff and exit 1 when a file is not formatted.
        #[arg(long)]
        check: bool,
    },
    /// Export the product, the MDP, the policy's chain, the automata or the LP for other tools.
    Export {
        file: PathBuf,
        /// The format: PRISM explicit files, a PRISM module, Storm DRN, the induced DTMC, DOT, MPS or CPLEX LP.
        #[arg(long, value_enum)]
        to: crate::export::Target,
        /// The folder to write the files into (created if missing).
        dir: PathBuf,
        /// Override the file's thresholds (repeatable; `prism-dtmc`, `mps` and `lp` take one).
        #[arg(long)]
        threshold: Option<Vec<f64>>,
        /// Override the file's objective.
        #[arg(long, value_enum)]
        objective: Option<ObjectiveArg>,
        #[arg(long)]
        variant: Option<String>,
        /// The largest graph `--to dot` draws, in states.
        #[arg(long, default_value_t = crate::export::MAX_DOT_STATES)]
        max_dot_states: usize,
        /// The most states any stage may build (see `opq explain limit`).
        #[arg(long, default_value_t = crate::limit::DEFAULT_MAX_STATES as u64, value_parser = clap::value_parser!(u64).range(1..))]
        max_states: u64,
    },
}

pub use crate::output::stderr_style;

/// Progress on stderr: on a terminal only, and not under `--quiet` (`src/progress.rs`).
fn progress() -> Option<fn(&str)> {
    crate::progress::hook()
}

/// Clears the progress line before anything else is written to stderr.
fn clear_progress() {
    crate::progress::clear();
}

pub(crate) fn report(diags: &[Diagnostic], name: &str, source: &str) {
    clear_progress();
    output::report(diags, name, source);
}

/// Reads a scenario file as UTF-8, within its size limit (see [`crate::input`]).
/// Invalid UTF-8 is an `opq::io` error at the first bad byte, with its offset.
pub(crate) fn read(path: &Path) -> Result<String, i32> {
    read_as(path, crate::input::Kind::Scenario)
}

/// Reads a policy file (`--policy`) as [`read`] reads a scenario.
pub(crate) fn read_policy(path: &Path) -> Result<String, i32> {
    read_as(path, crate::input::Kind::Policy)
}

fn read_as(path: &Path, kind: crate::input::Kind) -> Result<String, i32> {
    let name = path.display().to_string();
    let bytes = crate::input::read_named(path, kind).map_err(|r| {
        report(&[r.diagnostic(&name, kind)], &name, "");
        1
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let (d, shown) = invalid_utf8(&name, e.as_bytes(), e.utf8_error());
        report(&[d], &name, &shown);
        1
    })
}

/// The diagnostic for a file that is not UTF-8, and the text to show it against (the
/// valid prefix is exact; bad bytes are shown as U+FFFD).
fn invalid_utf8(name: &str, bytes: &[u8], e: std::str::Utf8Error) -> (Diagnostic, String) {
    let at = e.valid_up_to();
    let prefix = &bytes[..at];
    let line = prefix.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = prefix.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    // The prefix is valid UTF-8 by definition.
    let column = std::str::from_utf8(&prefix[line_start..]).map_or(0, |s| s.chars().count()) + 1;
    let shown = String::from_utf8_lossy(bytes).into_owned();
    let d = Diagnostic::error(
        Code::Io,
        format!(
            "{} is not valid UTF-8: byte 0x{:02X} at byte offset {at} (line {line}, column {column})",
            diag::escape_controls(name),
            bytes[at]
        ),
    )
    .at(Span::new(at, at + '\u{fffd}'.len_utf8()), "not UTF-8")
    .help("opq reads scenarios as UTF-8: re-save the file as UTF-8 (e.g. `iconv -f latin1 -t utf-8`)");
    (d, shown)
}

/// Writes a command's result to `-o PATH` or stdout (see [`crate::output`]).
fn emit(output: Option<&Path>, text: &str) -> i32 {
    output::emit(output::Target::of(output), text.as_bytes())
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
            let d = Diagnostic::error(Code::Render, "a picture is not written to stdout")
                .help("pass `-o FILE` (e.g. `-o plan.png`) to write the picture to a file");
            report(&[d], "", "");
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
            return match e.kind() {
                // Help and version are results: on stdout, with its write errors.
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion
                    if !std::io::stdout().is_terminal() =>
                {
                    emit(None, &e.render().to_string())
                }
                clap::error::ErrorKind::DisplayHelp | clap::error::ErrorKind::DisplayVersion => {
                    let _ = e.print();
                    0
                }
                _ => {
                    let _ = e.print();
                    2
                }
            };
        }
    };
    output::set_quiet(cli.quiet);
    crate::input::configure(crate::input::Settings { max_bytes: cli.max_input_bytes, import_dirs: cli.import_dirs });
    let code = run(cli.command);
    clear_progress();
    code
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
            max_states,
            policy,
        } => {
            let format = match (format, output.as_deref()) {
                (Some(f), _) => f,
                (None, Some(p)) => match format_of_path(p) {
                    Ok(f) => f,
                    Err(m) => {
                        output::message(&m);
                        return 2;
                    }
                },
                (None, None) if std::io::stdout().is_terminal() => Format::Table,
                (None, None) => Format::Json,
            };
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
            let imports = crate::import::read_imports(&src, &file);
            // A warning about the file itself comes from every variant: it is shown once.
            let mut shown: Vec<Diagnostic> = Vec::new();
            for v in variants {
                let opts = Options {
                    objective,
                    thresholds: threshold.clone(),
                    variant: v,
                    solver: solver.into(),
                    limits: crate::limit::Limits { max_states: max_states as usize },
                    progress: progress(),
                };
                match pipeline::compile_with(&src, &opts, &imports) {
                    Ok((c, mut warnings)) => {
                        warnings.retain(|w| !shown.contains(w));
                        report(&warnings, &name, &src);
                        shown.extend(warnings);
                        compiled.push(c);
                    }
                    Err(mut diags) => {
                        diags.retain(|d| !shown.contains(d));
                        report(&diags, &name, &src);
                        return 1;
                    }
                }
            }
            let t_out = std::time::Instant::now();
            let views: Vec<View> = compiled.iter().map(|c| View::new(c, &src, given.as_deref())).collect();
            let topts = TableOptions { timings, full: policy == PolicyView::Full };
            if let (Format::Json, [one]) = (format, views.as_slice()) {
                // Written as it is made: a lifted policy's JSON (a line of possible states
                // per row) can be more text than memory holds, 18 GB on an 8x8 grid.
                let code =
                    output::emit_with(output::Target::of(output.as_deref()), |w| fmt::write_json(one, !no_timings, w));
                crate::lp::trace_time("format and write the result", t_out);
                return code;
            }
            let text = match (format, views.as_slice()) {
                (Format::Table, [one]) => fmt::table(one, topts),
                (Format::Csv, [one]) => fmt::csv(one),
                (Format::Table, many) => {
                    let mut t = fmt::comparison(many);
                    for v in many {
                        t.push('\n');
                        t.push_str(&fmt::table(v, topts));
                    }
                    t
                }
                // Each variant's text is appended as it is made: one copy of the output,
                // not a list of parts joined into a second one.
                (Format::Json, many) => {
                    let mut t = String::from("[\n");
                    for (i, v) in many.iter().enumerate() {
                        if i > 0 {
                            t.push_str(",\n");
                        }
                        t.push_str(fmt::json(v, !no_timings).trim_end());
                    }
                    t.push_str("\n]\n");
                    t
                }
                (Format::Csv, many) => {
                    let mut t = String::new();
                    for (i, v) in many.iter().enumerate() {
                        let body = fmt::csv(v);
                        let mut lines = body.lines();
                        let header = lines.next().unwrap_or_default();
                        if i == 0 {
                            t.push_str("scenario,");
                            t.push_str(header);
                            t.push('\n');
                        }
                        for l in lines {
                            t.push_str(&v.c.scenario);
                            t.push(',');
                            t.push_str(l);
                            t.push('\n');
                        }
                    }
                    t
                }
            };
            crate::lp::trace_time(&format!("format the result ({} bytes)", text.len()), t_out);
            emit(output.as_deref(), &text)
        }
        Command::Check { file, variant, objective, threshold } => {
            let src = match read(&file) {
                Ok(s) => s,
                Err(code) => return code,
            };
            let name = file.display().to_string();
            let files = crate::import::read_imports(&src, &file);
            // What `compile` needs and the file lacks is an error unless given here, as
            // `compile` would be given it.
            let supplied = pipeline::Supplied { objective: objective.is_some(), thresholds: threshold.is_some() };
            let given = pipeline::given_threshold_errors(threshold.as_deref().unwrap_or(&[]));
            let (checked, mut diags) = pipeline::front_end_for(&src, variant.as_deref(), &files, supplied);
            let ok = checked.is_some() && given.is_empty();
            diags.splice(0..0, given);
            report(&diags, &name, &src);
            if ok {
                output::message(&format!("{}: no errors\n", diag::escape_controls(&name)));
                0
            } else {
                1
            }
        }
        Command::Ltlf { formula, format, max_states } => {
            let f = match crate::syntax::parse_formula(&formula) {
                Ok(f) => f,
                Err(d) => {
                    report(&[d], "<formula>", &formula);
                    return 1;
                }
            };
            let limits = crate::limit::Limits { max_states: max_states as usize };
            let dfa = match crate::ltlf::compile_within(&f, limits) {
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
        Command::Fmt { files, check } => crate::formatter::cli::run(&files, check),
        Command::Export { file, to, dir, threshold, objective, variant, max_dot_states, max_states } => {
            let objective = objective.map(|o| match o {
                ObjectiveArg::Opacity => Objective::Opacity,
                ObjectiveArg::Transparency => Objective::Transparency,
            });
            let req = crate::export::Request {
                objective,
                thresholds: threshold,
                variant,
                max_dot_states,
                limits: crate::limit::Limits { max_states: max_states as usize },
                ..Default::default()
            };
            crate::export::cli::run(&file, to, &dir, req)
        }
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
        Command::Design(args) => crate::design_cli::run(args),
        Command::Frontier { file, objective, variant, output } => picture_command(&file, output.as_deref(), |src| {
            crate::report::frontier::command(src, objective.map(Into::into), variant.as_deref(), output.as_deref())
        }),
        Command::ExplainPlay { file, threshold, seed, objective, variant, format, output } => {
            let json = match format {
                Some(f) => f == ReportFormat::Json,
                None => {
                    output.as_deref().is_some_and(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")))
                }
            };
            picture_command(&file, output.as_deref(), |src| {
                crate::report::witness::command(
                    src,
                    &threshold,
                    seed,
                    objective.map(Into::into),
                    variant.as_deref(),
                    json,
                )
            })
        }
        Command::Simulate {
            file,
            policy,
            objective,
            threshold,
            runs,
            max_runs,
            seed,
            format,
            variant,
            solver,
            max_states,
        } => {
            let limits = crate::limit::Limits { max_states: max_states as usize };
            // Refused before anything is compiled; the count of policies is checked once known.
            if let Err(d) = crate::sim::check_runs(runs, 1, max_runs) {
                report(&[d], "", "");
                return 1;
            }
            match policy {
                Some(policy) => crate::sim::cli::simulate_policy_file(
                    &file,
                    &policy,
                    objective.map(Into::into),
                    threshold.map(|ts| ts.iter().map(|t| t.value).collect()),
                    runs,
                    seed,
                    format == Some(ReportFormat::Json) || (format.is_none() && !std::io::stdout().is_terminal()),
                    variant,
                    limits,
                    max_runs,
                ),
                None => {
                    simulate_command(&file, objective, threshold, runs, max_runs, seed, format, variant, solver, limits)
                }
            }
        }
        Command::Evaluate { file, policy, uniform, threshold, format, variant, max_states } => {
            let limits = crate::limit::Limits { max_states: max_states as usize };
            evaluate_command(&file, policy.as_deref(), uniform, threshold, format, variant, limits)
        }
        Command::Completions { shell, output } => {
            let mut script = Vec::new();
            clap_complete::generate(shell, &mut Cli::command(), "opq", &mut script);
            output::emit(output::Target::of(output.as_deref()), &script)
        }
        Command::Man { command, output } => {
            let cli = Cli::command();
            let cmd = match command {
                None => cli,
                Some(name) => match cli.find_subcommand(&name) {
                    Some(sub) => sub
                        .clone()
                        .name(format!("opq-{name}"))
                        .bin_name(format!("opq {name}"))
                        .version(env!("CARGO_PKG_VERSION")),
                    None => {
                        // A usage error, as clap reports one: exit 2.
                        let names: Vec<&str> = cli.get_subcommands().map(|c| c.get_name()).collect();
                        output::message(&format!(
                            "error: opq has no command `{}`; the commands are {}\n",
                            diag::excerpt(&name),
                            names.join(", ")
                        ));
                        return 2;
                    }
                },
            };
            let mut page = Vec::new();
            if let Err(e) = clap_mangen::Man::new(cmd).render(&mut page) {
                let d = Diagnostic::error(Code::Io, format!("cannot make the manual page: {e}"))
                    .help("this is a bug; please report it");
                report(&[d], "opq man", "");
                return 1;
            }
            output::emit(output::Target::of(output.as_deref()), &page)
        }
        Command::Explain { code } => match code {
            None => {
                let mut s = String::new();
                for c in Code::ALL {
                    s.push_str(&format!("{:<28} {}\n", c.as_str(), c.explain().split(". ").next().unwrap_or("")));
                }
                emit(None, &s)
            }
            Some(c) => match Code::named(&c) {
                Some(code) => emit(None, &format!("{}\n\n{}\n", code.as_str(), code.explain())),
                None => {
                    output::message(&format!(
                        "error: no diagnostic code `{}`; `opq explain` lists them all\n",
                        diag::escape_controls(&c)
                    ));
                    2
                }
            },
        },
    }
}

/// The format an `-o` path asks for by its extension: `.json`, `.csv`, `.txt` or
/// `.table` (a table); a path without extension (a device, a FIFO) gets JSON, as a
/// non-terminal stdout does. Any other extension is a usage error.
fn format_of_path(p: &Path) -> Result<Format, String> {
    match p.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).as_deref() {
        Some("json") => Ok(Format::Json),
        Some("csv") => Ok(Format::Csv),
        Some("txt" | "table") => Ok(Format::Table),
        None => Ok(Format::Json),
        Some(e) => Err(format!(
            "error: opq does not know the output extension `.{}` of {}\n  help: use .json, .csv or .txt (a table), or pass --format json|csv|table\n",
            diag::escape_controls(e),
            diag::escape_controls(&p.display().to_string())
        )),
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
    threshold: Option<Vec<GivenThreshold>>,
    runs: u64,
    max_runs: u64,
    seed: u64,
    format: Option<ReportFormat>,
    variant: Option<String>,
    solver: SolverArg,
    limits: crate::limit::Limits,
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
        thresholds: threshold.as_ref().map(|ts| ts.iter().map(|t| t.value).collect()),
        variant,
        solver: solver.into(),
        limits,
        progress: progress(),
    };
    let given: Option<Vec<String>> = threshold.map(|ts| ts.into_iter().map(|t| t.text).collect());
    let (compiled, warnings) = match pipeline::compile_with(&src, &opts, &crate::import::read_imports(&src, file)) {
        Ok(x) => x,
        Err(diags) => {
            report(&diags, &name, &src);
            return 1;
        }
    };
    report(&warnings, &name, &src);
    if let Err(d) = crate::sim::check_runs(runs, compiled.results.len(), max_runs) {
        report(&[d], &name, &src);
        return 1;
    }
    let labels = fmt::threshold_labels(&compiled, &src, given.as_deref());
    let reports = match crate::sim::simulate_all_with(&compiled, runs, seed, progress()) {
        Ok(mut r) => {
            r.iter_mut().zip(labels).for_each(|(r, l)| r.label = Some(l));
            r
        }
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
    limits: crate::limit::Limits,
) -> i32 {
    use crate::sim::{Model, load, output};
    if uniform && threshold.is_some() {
        crate::output::message(
            "error: --threshold picks one policy of a --policy file; the uniform policy has no threshold\n",
        );
        return 2;
    }
    let src = match read(file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let name = file.display().to_string();
    let (built, warnings) =
        match pipeline::build_with(&src, variant.as_deref(), &crate::import::read_imports(&src, file), limits) {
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
            let p = load::LoadedPolicy {
                threshold: None,
                threshold_text: None,
                recorded_value: None,
                recorded_task_probability: None,
                dist: load::Rows::from_dense(dist),
            };
            ("uniform".to_string(), String::new(), vec![p])
        }
        (false, Some(path)) => {
            let text = match read_policy(path) {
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
        match load::select(policies, &[t]) {
            Ok(p) => policies = p,
            Err(d) => {
                report(&[d], &label, &text);
                return 1;
            }
        }
    }
    let mut rows = Vec::new();
    for p in &policies {
        match crate::policy::evaluate::evaluate(&built.product, &p.dist) {
            Ok(e) => rows.push(output::Evaluated {
                threshold: p.threshold,
                label: p.threshold_text.clone(),
                evaluation: e,
                recorded_value: p.recorded_value,
                recorded_task_probability: p.recorded_task_probability,
            }),
            Err(m) => {
                report(&[p.error(&m)], &label, &text);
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
