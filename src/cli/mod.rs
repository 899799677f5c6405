//! The command line: one file per command, over the argument groups they share
//! ([`args`]) and the one place that reads a scenario and reports its diagnostics
//! ([`scenario`]).
//!
//! The conventions every command follows: results go to stdout or to `-o FILE`
//! (atomically), diagnostics and notes to stderr; a command that writes a result takes
//! `--format`, and the extension of `-o` picks the format when `--format` is absent (an
//! unknown extension, or one that disagrees with `--format`, is a usage error); under
//! `--format json` diagnostics are JSON too (docs/json.md). Exit codes: 0 success, 1 the
//! input is wrong (or the result could not be verified), 2 usage.

/// The value of a step that either succeeds or has already reported why it failed
/// (`Err(exit code)`): the command then returns that code.
macro_rules! or_exit {
    ($step:expr) => {
        match $step {
            Ok(value) => value,
            Err(code) => return code,
        }
    };
}

mod args;
mod check;
mod compile;
mod completions;
mod design;
mod evaluate;
mod explain;
mod explain_play;
mod export;
mod fmt;
mod frontier;
mod ltlf;
mod man;
mod render;
mod scenario;
mod simulate;

use clap::{CommandFactory, Parser, Subcommand};
use std::io::IsTerminal;
use std::path::PathBuf;

pub use crate::output::stderr_style;

#[derive(Parser, Debug)]
#[command(
    name = "opq",
    version,
    about = "Plan for secrecy: policies that keep an LTLf secret opaque (or transparent) while a task succeeds"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print no warnings and no progress (errors are still printed).
    #[arg(long, global = true)]
    quiet: bool,
    /// The most bytes opq reads from any one input file [default: 64 MiB for a scenario, 256 MiB for an imported model file or a policy file].
    #[arg(long, global = true, value_name = "BYTES", value_parser = clap::value_parser!(u64).range(1..))]
    max_input_bytes: Option<u64>,
    /// A folder that imported model files may come from, besides the scenario's own (repeatable).
    #[arg(long = "import-dir", global = true, value_name = "DIR")]
    import_dirs: Vec<PathBuf>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compile a scenario to policies, one per task threshold.
    Compile(compile::Args),
    /// The exact trade-off curve: the best objective for every task probability.
    Frontier(frontier::Args),
    /// Choose the candidate sensors and drones that leave the robot the least to hide (or help it be seen best) within the budget.
    Design(design::Args),
    /// Draw a scenario, and with a threshold its plan (SVG, PNG; DOT for explicit MDPs).
    Render(render::Args),
    /// Compile at one threshold, sample one play of the policy, and show why the observer can (not) tell its secret.
    ExplainPlay(explain_play::Args),
    /// Parse and check scenarios without solving them.
    Check(check::Args),
    /// Print the minimal DFA of an LTLf formula.
    Ltlf(ltlf::Args),
    /// Explain a diagnostic code (or list them all).
    Explain(explain::Args),
    /// Shell completions for opq (e.g. `opq completions bash -o ~/.local/share/bash-completion/completions/opq`).
    Completions(completions::Args),
    /// The manual page of opq, or of one of its commands, in roff (`opq man compile | man -l -`).
    Man(man::Args),
    /// Compile, then run each policy on the MDP and compare the frequencies with the LP.
    Simulate(simulate::Args),
    /// Evaluate a policy file (from `opq compile --format json`) or the uniform policy exactly.
    Evaluate(evaluate::Args),
    /// Run the language server on stdin and stdout (what editors start).
    Lsp,
    /// Format scenarios in place in the canonical layout (stdin to stdout without files).
    Fmt(fmt::Args),
    /// Export the product, the MDP, the policy's chain, the automata or the LP for other tools.
    Export(export::Args),
}

/// The clap definition of the whole command line (for completions and manual pages).
fn definition() -> clap::Command {
    Cli::command()
}

/// A usage error, as clap reports one: the message and a help line on stderr, exit code 2.
fn usage(message: &str, help: &str) -> i32 {
    crate::progress::clear();
    crate::output::message(&format!("error: {message}\n\n  help: {help}\n"));
    2
}

/// Progress on stderr: on a terminal only, and not under `--quiet` (`src/progress.rs`).
fn progress() -> Option<crate::control::Progress> {
    crate::progress::hook(crate::output::quiet())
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
                    crate::output::emit(crate::output::Target::Stdout, e.render().to_string().as_bytes())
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
    crate::output::set_quiet(cli.quiet);
    crate::input::configure(crate::input::Settings { max_bytes: cli.max_input_bytes, import_dirs: cli.import_dirs });
    let code = run(cli.command);
    crate::progress::clear();
    code
}

fn run(cmd: Command) -> i32 {
    match cmd {
        Command::Compile(a) => compile::run(a),
        Command::Frontier(a) => frontier::run(a),
        Command::Design(a) => design::run(a),
        Command::Render(a) => render::run(a),
        Command::ExplainPlay(a) => explain_play::run(a),
        Command::Check(a) => check::run(a),
        Command::Ltlf(a) => ltlf::run(a),
        Command::Explain(a) => explain::run(a),
        Command::Completions(a) => completions::run(a),
        Command::Man(a) => man::run(a),
        Command::Simulate(a) => simulate::run(a),
        Command::Evaluate(a) => evaluate::run(a),
        Command::Lsp => crate::lsp::run(),
        Command::Fmt(a) => fmt::run(a),
        Command::Export(a) => export::run(a),
    }
}
