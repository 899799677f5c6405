//! The argument groups the commands share, each written once and flattened into the
//! commands that take it: the scenario ([`ScenarioArgs`]), its thresholds
//! ([`ThresholdArgs`]), the size limit ([`LimitArgs`]), the LP solver ([`SolverArgs`])
//! and the result ([`OutputArgs`], over the formats a command writes, see [`Format`]).

use crate::lp::Solver;
use crate::report::compile::GivenThreshold;
use crate::syntax::ast::Objective;
use clap::{Args, ValueEnum};
use std::fmt::Debug;
use std::path::PathBuf;

/// The scenario a command reads, and the overrides of what it declares.
#[derive(Args, Debug, Clone)]
pub struct ScenarioArgs {
    /// The scenario file (`.opq`).
    #[arg(value_name = "FILE")]
    pub file: PathBuf,
    #[command(flatten)]
    pub pick: PickArgs,
}

/// Which scenario of the file (the base or a variant) and which objective.
#[derive(Args, Debug, Clone, Default)]
pub struct PickArgs {
    /// Use this variant of the scenario (a `variant NAME { ... }` block of the file) instead of the base.
    #[arg(long, value_name = "NAME")]
    pub variant: Option<String>,
    /// Override the file's objective.
    #[arg(long, value_enum)]
    pub objective: Option<ObjectiveArg>,
}

impl PickArgs {
    pub fn objective(&self) -> Option<Objective> {
        self.objective.map(Into::into)
    }

    /// The library's options for this pick and `thresholds` (as written), with the
    /// default solver and limits and no progress.
    pub fn options(&self, thresholds: &ThresholdArgs) -> crate::api::Options {
        crate::api::Options {
            variant: self.variant.clone(),
            objective: self.objective(),
            thresholds: thresholds.values(),
            threshold_texts: thresholds.texts(),
            ..crate::api::Options::default()
        }
    }
}

/// The task thresholds, one or more, in place of the file's.
#[derive(Args, Debug, Clone, Default)]
pub struct ThresholdArgs {
    /// Override the file's task thresholds: one or more probabilities (`--threshold 0.5 0.8`).
    #[arg(long, num_args = 1.., value_name = "EPS")]
    pub threshold: Option<Vec<GivenThreshold>>,
}

impl ThresholdArgs {
    /// The values given, if any.
    pub fn values(&self) -> Option<Vec<f64>> {
        self.threshold.as_ref().map(|ts| ts.iter().map(|t| t.value).collect())
    }

    /// The texts given, if any (printed as the user wrote them).
    pub fn texts(&self) -> Option<Vec<String>> {
        self.threshold.as_ref().map(|ts| ts.iter().map(|t| t.text.clone()).collect())
    }

    /// At most one threshold, for a command that works at one (a usage error otherwise).
    pub fn at_most_one(&self, command: &str) -> Result<Option<&GivenThreshold>, i32> {
        match self.threshold.as_deref() {
            None => Ok(None),
            Some([one]) => Ok(Some(one)),
            Some(many) => Err(super::usage(
                &format!("`opq {command}` works at one threshold, and {} are given", many.len()),
                "pass one value to `--threshold`",
            )),
        }
    }
}

/// The size limit of every stage.
#[derive(Args, Debug, Clone, Copy)]
pub struct LimitArgs {
    /// The most states any stage may build; the default follows the machine's memory
    /// (see `opq explain limit`).
    #[arg(long, value_name = "N", default_value_t = crate::limit::default_max_states() as u64, value_parser = clap::value_parser!(u64).range(1..))]
    pub max_states: u64,
}

impl LimitArgs {
    pub fn limits(&self) -> crate::limit::Limits {
        crate::limit::Limits { max_states: usize::try_from(self.max_states).unwrap_or(usize::MAX) }
    }
}

/// The occupancy LP's solver.
#[derive(Args, Debug, Clone, Copy)]
pub struct SolverArgs {
    /// The occupancy LP's solver.
    #[arg(long, value_enum, default_value = "policy-iteration")]
    pub solver: SolverArg,
}

#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum ObjectiveArg {
    /// Keep the secret hidden: maximize PH, the probability that the observer cannot tell it.
    Opacity,
    /// Make the secret known: maximize PT = 1 - PH.
    Transparency,
}

impl From<ObjectiveArg> for Objective {
    fn from(o: ObjectiveArg) -> Self {
        match o {
            ObjectiveArg::Opacity => Objective::Opacity,
            ObjectiveArg::Transparency => Objective::Transparency,
        }
    }
}

/// The occupancy LP's solver (see `opq::lp`).
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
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

/// A set of output formats a command can write, with the file extensions that choose
/// each (the first is the canonical one).
pub trait Format: ValueEnum + Copy + PartialEq + Debug + Send + Sync + 'static {
    /// The extensions (lower case, without the dot) that choose this format.
    fn extensions(self) -> &'static [&'static str];
    /// The format when neither `--format` nor an extension says (`terminal`: stdout is one).
    fn default_for(terminal: bool) -> Self;
    /// The format of `-o` without an extension (a device, a FIFO): what a pipe gets.
    fn without_extension() -> Self {
        Self::default_for(false)
    }
    /// Whether this is JSON (then diagnostics are JSON too).
    fn is_json(self) -> bool {
        self.extensions().first() == Some(&"json")
    }
    fn name(self) -> String {
        self.to_possible_value().map(|v| v.get_name().to_string()).unwrap_or_default()
    }
}

/// Where a command writes its result and in which format.
#[derive(Args, Debug, Clone)]
pub struct OutputArgs<F: Format> {
    /// The output format [default: the one the extension of `-o` names, else the first listed; `compile`, `simulate` and `evaluate` write `json` when stdout is not a terminal].
    #[arg(long, value_enum)]
    pub format: Option<F>,
    /// Write the result to this file (atomically) instead of stdout; its extension picks the format when `--format` is absent.
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
}

macro_rules! formats {
    ($(#[$doc:meta])* $name:ident { $($(#[$vdoc:meta])* $variant:ident => [$($ext:literal),*]),* $(,)? } default $term:ident / $pipe:ident) => {
        $(#[$doc])*
        #[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
        pub enum $name { $($(#[$vdoc])* $variant),* }
        impl Format for $name {
            fn extensions(self) -> &'static [&'static str] {
                match self { $($name::$variant => &[$($ext),*]),* }
            }
            fn default_for(terminal: bool) -> Self {
                if terminal { $name::$term } else { $name::$pipe }
            }
        }
    };
}

formats! {
    /// `compile`, `simulate`, `evaluate`.
    ResultFormat {
        /// A table for people.
        Table => ["txt", "table"],
        /// JSON (docs/json.md).
        Json => ["json"],
        /// CSV, one line per row.
        Csv => ["csv"],
    } default Table / Json
}

formats! {
    /// `frontier`.
    CurveFormat {
        /// A table of the breakpoints.
        Table => ["txt", "table"],
        /// JSON (docs/json.md).
        Json => ["json"],
        /// CSV, one line per breakpoint.
        Csv => ["csv"],
        /// A plot.
        Svg => ["svg"],
        /// The plot as a PNG picture (to a file only).
        Png => ["png"],
    } default Table / Table
}

formats! {
    /// `design`.
    DesignFormat {
        /// A table for people.
        Table => ["txt", "table"],
        /// JSON (docs/json.md).
        Json => ["json"],
        /// CSV, one line per listed design.
        Csv => ["csv"],
        /// The best design at the first threshold drawn on the grid (with `--by-budget`: the value against the budget).
        Svg => ["svg"],
        /// The same picture as a PNG (to a file only).
        Png => ["png"],
    } default Table / Table
}

formats! {
    /// `render`.
    PictureFormat {
        /// SVG (explicit scenarios through Graphviz's `dot`).
        Svg => ["svg"],
        /// PNG (to a file only).
        Png => ["png"],
        /// Graphviz DOT (explicit scenarios).
        Dot => ["dot", "gv"],
    } default Svg / Svg
}

formats! {
    /// `explain-play`, `explain`.
    ReportFormat {
        /// Text for people.
        Table => ["txt", "table"],
        /// JSON (docs/json.md).
        Json => ["json"],
    } default Table / Table
}

/// `check`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum CheckFormat {
    /// Rendered diagnostics on stderr.
    Text,
    /// One JSON object per diagnostic and line, on stdout or into `-o` (docs/json.md).
    Json,
}

impl Format for CheckFormat {
    fn extensions(self) -> &'static [&'static str] {
        match self {
            CheckFormat::Text => &["txt", "text"],
            CheckFormat::Json => &["json", "jsonl"],
        }
    }
    fn default_for(_terminal: bool) -> Self {
        CheckFormat::Text
    }
    /// Only the JSON is a result that goes to a file.
    fn without_extension() -> Self {
        CheckFormat::Json
    }
}

/// `ltlf`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, ValueEnum)]
pub enum DfaFormat {
    /// The states and guarded edges as text.
    #[value(alias = "text")]
    Table,
    /// JSON (docs/json.md).
    Json,
    /// Graphviz DOT.
    Dot,
}

impl Format for DfaFormat {
    fn extensions(self) -> &'static [&'static str] {
        match self {
            DfaFormat::Table => &["txt", "table"],
            DfaFormat::Json => &["json"],
            DfaFormat::Dot => &["dot", "gv"],
        }
    }
    fn default_for(_terminal: bool) -> Self {
        DfaFormat::Table
    }
}

impl<F: Format> OutputArgs<F> {
    /// The format: `--format`, else the extension of `-o`, else the default. An unknown
    /// extension of `-o` (when it picks the format) or one that names another format than
    /// `--format` is a usage error (exit code 2). JSON output also makes the diagnostics
    /// JSON.
    pub fn resolve(&self) -> Result<F, i32> {
        let ext = self.output.as_deref().and_then(|p| p.extension()).map(|e| e.to_string_lossy().to_ascii_lowercase());
        let of_ext = ext.as_deref().map(|e| F::value_variants().iter().copied().find(|f| f.extensions().contains(&e)));
        let shown = || {
            crate::diag::escape_controls(
                &self.output.as_deref().unwrap_or(std::path::Path::new("")).display().to_string(),
            )
            .into_owned()
        };
        let known = || {
            let names: Vec<String> =
                F::value_variants().iter().flat_map(|f| f.extensions().iter().map(|e| format!(".{e}"))).collect();
            names.join(", ")
        };
        let f = match (self.format, of_ext) {
            (Some(f), Some(Some(g))) if f != g => {
                return Err(super::usage(
                    &format!("`--format {}` and the extension of {} (`{}`) disagree", f.name(), shown(), g.name()),
                    "drop one of them, or make them agree",
                ));
            }
            (Some(f), _) => f,
            (None, Some(Some(g))) => g,
            (None, Some(None)) => {
                return Err(super::usage(
                    &format!(
                        "opq does not know the output extension `.{}` of {}",
                        crate::diag::escape_controls(ext.as_deref().unwrap_or("")),
                        shown()
                    ),
                    &format!("use {} or pass `--format`", known()),
                ));
            }
            (None, None) if self.output.is_some() => F::without_extension(),
            (None, None) => F::default_for(std::io::IsTerminal::is_terminal(&std::io::stdout())),
        };
        crate::output::set_json_diagnostics(f.is_json());
        Ok(f)
    }

    pub fn target(&self) -> crate::output::Target<'_> {
        crate::output::Target::of(self.output.as_deref())
    }
}
