//! `opq frontier`: the exact trade-off curve as a table, JSON, CSV or a plot.

use super::args::ThresholdArgs;
use super::args::{CurveFormat, OutputArgs, ScenarioArgs};
use super::scenario::{self, Reports};
use crate::api;
use crate::diag::{Code, Diagnostic};
use crate::report::frontier;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    out: OutputArgs<CurveFormat>,
}

pub fn run(a: Args) -> i32 {
    let format = or_exit!(a.out.resolve());
    let sc = or_exit!(scenario::read(&a.scenario.file));
    let (curve, warnings) = match api::frontier(&sc, &a.scenario.pick.options(&ThresholdArgs::default())) {
        Ok(x) => x,
        Err(e) => return scenario::fail(&e),
    };
    sc.report(&warnings);
    let out = match format {
        CurveFormat::Table => Output::Text(frontier::table(&curve)),
        CurveFormat::Json => Output::Text(frontier::json(&curve)),
        CurveFormat::Csv => Output::Text(frontier::csv(&curve)),
        CurveFormat::Svg => Output::Text(frontier::svg(&curve)),
        CurveFormat::Png => match crate::report::render::png(&frontier::svg(&curve)) {
            Ok(b) => Output::Bytes(b),
            Err(m) => {
                return sc.fail(&[Diagnostic::error(Code::Render, m).help("this is a bug; please report it")]);
            }
        },
    };
    write(&a.out, out)
}

pub use crate::report::render::Output;

/// Writes a text or a picture to `-o` or stdout; a picture is not written to a terminal.
pub fn write<F: super::args::Format>(out: &OutputArgs<F>, result: Output) -> i32 {
    let bytes = match &result {
        Output::Text(t) => t.as_bytes(),
        Output::Bytes(_) if out.output.is_none() && std::io::IsTerminal::is_terminal(&std::io::stdout()) => {
            return super::usage(
                "a picture is not written to a terminal",
                "pass `-o FILE` (e.g. `-o plan.png`), or redirect stdout to a file",
            );
        }
        Output::Bytes(b) => b.as_slice(),
    };
    crate::output::emit(out.target(), bytes)
}
