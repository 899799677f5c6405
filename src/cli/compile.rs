//! `opq compile`: policies, one per task threshold, as a table, JSON or CSV.

use super::args::{LimitArgs, OutputArgs, ResultFormat, ScenarioArgs, SolverArgs, ThresholdArgs};
use super::scenario::{self, Reports};
use crate::api;
use crate::diag::Diagnostic;
use crate::report::compile::{self as fmt, TableOptions, View};

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    scenario: ScenarioArgs,
    #[command(flatten)]
    thresholds: ThresholdArgs,
    #[command(flatten)]
    out: OutputArgs<ResultFormat>,
    /// Show stage timings in the table.
    #[arg(long)]
    timings: bool,
    /// Print zero timings in JSON, for byte-identical output across runs.
    #[arg(long)]
    no_timings: bool,
    /// Compile the base scenario and every variant, and compare them.
    #[arg(long, conflicts_with = "variant")]
    all_variants: bool,
    #[command(flatten)]
    solver: SolverArgs,
    #[command(flatten)]
    limits: LimitArgs,
    /// How each policy is shown: `none` writes only the summary, sizes, values and task probabilities.
    #[arg(long, value_enum, default_value = "compact")]
    policy: PolicyView,
}

/// How `opq compile` shows a policy.
#[derive(Copy, Clone, Debug, PartialEq, Eq, clap::ValueEnum)]
enum PolicyView {
    /// The table has one line per MDP state, summed over the policy's memory; JSON and CSV every product state.
    Compact,
    /// One line per product state (MDP state, task state, opaque state), with what they mean.
    Full,
    /// No policy: the summary, sizes, values and task probabilities only.
    None,
}

pub fn run(a: Args) -> i32 {
    let format = or_exit!(a.out.resolve());
    let sc = or_exit!(scenario::read(&a.scenario.file));
    let variants: Vec<Option<String>> = if a.all_variants {
        match sc.variants() {
            Ok(vs) => std::iter::once(None).chain(vs.into_iter().map(Some)).collect(),
            Err(e) => return scenario::fail(&e),
        }
    } else {
        vec![a.scenario.pick.variant.clone()]
    };
    let mut compiled = Vec::new();
    // A warning about the file itself comes from every variant: it is shown once.
    let mut shown: Vec<Diagnostic> = Vec::new();
    for v in &variants {
        let opts = api::Options {
            variant: v.clone(),
            solver: a.solver.solver.into(),
            limits: a.limits.limits(),
            progress: super::progress(),
            ..a.scenario.pick.options(&a.thresholds)
        };
        match api::compile(&sc, &opts) {
            Ok(c) => {
                let mut warnings = c.warnings().to_vec();
                warnings.retain(|w| !shown.contains(w));
                sc.report(&warnings);
                shown.extend(warnings);
                compiled.push(c);
            }
            Err(e) => {
                let mut diags = e.diagnostics().to_vec();
                diags.retain(|d| !shown.contains(d));
                return sc.fail(&diags);
            }
        }
    }
    let t_out = std::time::Instant::now();
    let views: Vec<View> = compiled.iter().map(api::Compilation::view).collect();
    let policies = a.policy != PolicyView::None;
    let topts = TableOptions { timings: a.timings, full: a.policy == PolicyView::Full, values_only: !policies };
    let jopts = fmt::JsonOptions { timings: !a.no_timings, policies };
    if let (ResultFormat::Json, [one]) = (format, views.as_slice()) {
        // Written as it is made: a lifted policy's JSON (a line of possible states per
        // row) can be more text than memory holds.
        let code = crate::output::emit_with(a.out.target(), |w| fmt::write_json(one, jopts, w));
        crate::lp::trace_time("format and write the result", t_out);
        return code;
    }
    let text = match (format, views.as_slice()) {
        (ResultFormat::Table, [one]) => fmt::table(one, topts),
        (ResultFormat::Csv, [one]) => fmt::csv(one, policies),
        (ResultFormat::Table, many) => {
            let mut t = fmt::comparison(many);
            for v in many {
                t.push('\n');
                t.push_str(&fmt::table(v, topts));
            }
            t
        }
        // Each variant's text is appended as it is made: one copy of the output, not a
        // list of parts joined into a second one.
        (ResultFormat::Json, many) => {
            let mut t = String::from("[\n");
            for (i, v) in many.iter().enumerate() {
                if i > 0 {
                    t.push_str(",\n");
                }
                t.push_str(fmt::json(v, jopts).trim_end());
            }
            t.push_str("\n]\n");
            t
        }
        (ResultFormat::Csv, many) => {
            let mut t = String::new();
            for (i, v) in many.iter().enumerate() {
                let body = fmt::csv(v, policies);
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
    crate::output::emit(a.out.target(), text.as_bytes())
}
