//! The command line. Results go to stdout (or `-o`), diagnostics to stderr.
//! Exit codes: 0 success, 1 the input is wrong (or the result could not be verified),
//! 2 usage.

use crate::diag::{self, Code, Diagnostic, Style};
use crate::pipeline::{self, Options};
use crate::policy::format::{self as fmt, TableOptions};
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
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum ObjectiveArg {
    Opacity,
    Transparency,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
enum Format {
    Table,
    Json,
    Csv,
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
        threshold: Option<Vec<f64>>,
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
}

/// Diagnostics style for stderr: colour and Unicode only on a terminal.
pub fn stderr_style() -> Style {
    let tty = std::io::stderr().is_terminal();
    let color = tty && std::env::var_os("NO_COLOR").is_none();
    Style { color, unicode: tty, width: 100 }
}

fn report(diags: &[Diagnostic], name: &str, source: &str) {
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
    run(cli.command)
}

fn run(cmd: Command) -> i32 {
    match cmd {
        Command::Compile { file, objective, threshold, format, output, variant, timings, no_timings } => {
            let src = match read(&file) {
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
            };
            let (compiled, warnings) = match pipeline::compile(&src, &opts) {
                Ok(x) => x,
                Err(diags) => {
                    report(&diags, &name, &src);
                    return 1;
                }
            };
            report(&warnings, &name, &src);
            let format =
                format.unwrap_or_else(|| match output.as_ref().and_then(|p| p.extension()).and_then(|e| e.to_str()) {
                    Some("json") => Format::Json,
                    Some("csv") => Format::Csv,
                    Some(_) => Format::Table,
                    None if std::io::stdout().is_terminal() => Format::Table,
                    None => Format::Json,
                });
            let text = match format {
                Format::Table => fmt::table(&compiled, TableOptions { timings }),
                Format::Json => fmt::json(&compiled, !no_timings),
                Format::Csv => fmt::csv(&compiled),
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
