//! `opq design`: the defender's best designs (semantics.md §7) as a table, JSON or CSV,
//! or the best design drawn (`.svg`, `.png`); with `--by-budget`, the best design at
//! every budget (drawn as a plot of its value against the budget).

use super::args::{DesignFormat, LimitArgs, OutputArgs, ScenarioArgs, ThresholdArgs};
use super::frontier::{Output, write};
use super::scenario::{self, Reports};
use crate::api::{self, DesignSearch};
use crate::diag::{Code, Diagnostic};
use crate::report::design as out;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    /// Override the file's budget (a whole number).
    #[arg(long, value_name = "B")]
    budget: Option<u64>,
    /// How many of the best maximal designs to rank at each threshold (runners-up past the first; fewer prune more).
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..=1000))]
    top: u64,
    /// The best design at every budget, from the cheapest candidate to all of them.
    #[arg(long, conflicts_with = "budget")]
    by_budget: bool,
    /// Solve every affordable design (no pruning): slower, the same answer.
    #[arg(long)]
    no_prune: bool,
    /// The most designs the search may solve (refused with `opq::limit` before solving any).
    #[arg(long, value_name = "N", default_value_t = api::DEFAULT_MAX_DESIGNS as u64, value_parser = clap::value_parser!(u64).range(1..))]
    max_designs: u64,
    #[command(flatten)]
    limit: LimitArgs,
    #[command(flatten)]
    out: OutputArgs<DesignFormat>,
}

pub fn run(a: Args) -> i32 {
    let format = or_exit!(a.out.resolve());
    let sc = or_exit!(scenario::read(&a.scenario.file));
    let opts = api::Options { limits: a.limit.limits(), ..a.scenario.pick.options(&a.thresholds) };
    let search = DesignSearch {
        budget: a.budget,
        top: usize::try_from(a.top).unwrap_or(usize::MAX),
        prune: !a.no_prune,
        max_designs: usize::try_from(a.max_designs).unwrap_or(usize::MAX),
    };
    let (svg, text) = if a.by_budget {
        let (answers, warnings) = match api::design_by_budget(&sc, &opts, &search) {
            Ok(x) => x,
            Err(e) => return scenario::fail(&e),
        };
        sc.report(&warnings);
        match format {
            DesignFormat::Svg | DesignFormat::Png => (Some(out::budget_svg(&answers)), String::new()),
            DesignFormat::Json => (None, out::budget_json(&answers)),
            DesignFormat::Csv => (None, out::budget_csv(&answers)),
            DesignFormat::Table => (None, out::budget_table(&answers)),
        }
    } else {
        let (answer, warnings) = match api::design(&sc, &opts, &search) {
            Ok(x) => x,
            Err(e) => return scenario::fail(&e),
        };
        sc.report(&warnings);
        match format {
            DesignFormat::Svg | DesignFormat::Png => match out::best_svg(&answer) {
                Some(svg) => (Some(svg), String::new()),
                None => return sc.fail(&[Diagnostic::error(Code::Design, "no design to draw")]),
            },
            DesignFormat::Json => (None, out::json(&answer)),
            DesignFormat::Csv => (None, out::csv(&answer)),
            DesignFormat::Table => (None, out::table(&answer)),
        }
    };
    let result = match (svg, format) {
        (Some(svg), DesignFormat::Png) => match crate::report::render::png(&svg) {
            Ok(b) => Output::Bytes(b),
            Err(m) => return sc.fail(&[Diagnostic::error(Code::Render, m).help("this is a bug; please report it")]),
        },
        (Some(svg), _) => Output::Text(svg),
        (None, _) => Output::Text(text),
    };
    write(&a.out, result)
}
