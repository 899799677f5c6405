//! `opq explain [CODE]`: what a diagnostic code means, or the list of all codes.

use super::args::{OutputArgs, ReportFormat};
use crate::diag::Code;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The diagnostic code (`opq::limit`, or just `limit`); without it, every code with its summary.
    code: Option<String>,
    #[command(flatten)]
    out: OutputArgs<ReportFormat>,
}

#[derive(serde::Serialize)]
struct CodeJson {
    code: &'static str,
    summary: &'static str,
    explanation: &'static str,
}

fn summary(c: Code) -> &'static str {
    c.explain().split(". ").next().unwrap_or("")
}

pub fn run(a: Args) -> i32 {
    let format = or_exit!(a.out.resolve());
    let codes: Vec<Code> = match &a.code {
        None => Code::ALL.to_vec(),
        Some(c) => match Code::named(c) {
            Some(code) => vec![code],
            None => {
                return super::usage(
                    &format!("no diagnostic code `{}`", crate::diag::escape_controls(c)),
                    "`opq explain` lists them all",
                );
            }
        },
    };
    let text = match (format, &a.code) {
        (ReportFormat::Json, _) => {
            let all: Vec<CodeJson> = codes
                .iter()
                .map(|&c| CodeJson { code: c.as_str(), summary: summary(c), explanation: c.explain() })
                .collect();
            let mut s = serde_json::to_string_pretty(&all).expect("serializing plain data cannot fail");
            s.push('\n');
            s
        }
        (ReportFormat::Table, None) => Code::list(),
        (ReportFormat::Table, Some(_)) => codes.iter().map(|c| c.page()).collect(),
    };
    crate::output::emit(a.out.target(), text.as_bytes())
}
