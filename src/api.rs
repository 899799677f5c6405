//! The library API: what a program holds on to, on top of the stages.
//!
//! Load a [`Scenario`] from text or from a file, choose [`Options`] (variant, objective,
//! thresholds, solver, limits, a progress hook and a cancel flag), [`compile`] it, and
//! read the [`Compilation`]: the value and task probability per threshold, the noise of
//! its sensors, the sizes and timings, the policy by MDP state or by product state with
//! its memory explained, the trade-off curve, pictures, simulations, the exact
//! evaluation of a policy file, and exports. Whatever goes wrong is an [`Error`] holding
//! the diagnostics, rendered exactly as the command line renders them.
//!
//! Besides [`compile`]: [`Scenario::check_with`] and [`Scenario::diagnostics`] (what
//! `opq check` and an editor report), [`build`] (the product without solving, for
//! evaluating given policies), [`frontier`], [`design`] and [`design_by_budget`],
//! [`render`] and [`export_files`]. The command line and the language server are
//! written on these; [`Compilation::view`] is what the report formatters take.
//!
//! ```
//! use opq::api::{Options, Scenario, compile};
//!
//! let scenario = Scenario::from_file("examples/running_example.opq")?;
//! let result = compile(&scenario, &Options::new().thresholds([0.4, 0.6, 0.8]))?;
//! // The paper's Table I: the largest probability of opacity per task threshold.
//! let values = result.values();
//! assert!((values[0] - 0.7).abs() < 1e-9 && (values[2] - 0.4).abs() < 1e-9);
//! assert!(result.task_probabilities().iter().zip([0.4, 0.6, 0.8]).all(|(p, t)| *p >= t - 1e-9));
//! # Ok::<(), opq::api::Error>(())
//! ```
//!
//! The stages' own modules ([`crate::pipeline`], [`crate::report`], ...) stay public
//! for tests and advanced use; this module is the surface meant to stay stable.

use crate::pipeline::{self, Files};
use crate::report::compile::View;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

pub use crate::control::Progress;
pub use crate::design::{Answer as DesignAnswer, DEFAULT_MAX_DESIGNS};
pub use crate::diag::{Code, Diagnostic, Severity, Span, Style};
pub use crate::export::Target as ExportTarget;
pub use crate::export::{MAX_DOT_STATES, OutFile as ExportFile};
pub use crate::limit::Limits;
pub use crate::lp::Solver;
pub use crate::model::{Emission, NoiseSource};
pub use crate::pipeline::{Built, Compiled, Stats, Timings};
pub use crate::policy::evaluate::Evaluation;
pub use crate::policy::load::{LoadedPolicy, PolicyFile};
pub use crate::report::compile::{MemoryRow, StateRow};
pub use crate::report::frontier::{Curve, Mark, Point};
pub use crate::report::render::Output;
pub use crate::sim::Report as Simulation;
pub use crate::syntax::ast::Objective;

/// A scenario's text, its name for diagnostics, and the files it imports.
#[derive(Clone, Debug)]
pub struct Scenario {
    source: Arc<str>,
    name: String,
    files: Arc<Files>,
}

impl Scenario {
    /// A scenario given as text; `name` is what diagnostics call it. It imports nothing
    /// (a `model prism` import is reported as unreadable): load a file for that.
    ///
    /// ```
    /// let s = opq::api::Scenario::from_source("scenario s\nstates a b\n", "inline.opq");
    /// let e = opq::api::compile(&s, &opq::api::Options::new()).unwrap_err();
    /// assert_eq!(e.code(), opq::api::Code::Missing);
    /// assert!(e.render(opq::api::Style::PLAIN).contains("inline.opq"));
    /// ```
    pub fn from_source(source: impl Into<String>, name: impl Into<String>) -> Scenario {
        Scenario { source: Arc::from(source.into()), name: name.into(), files: Arc::new(Files::default()) }
    }

    /// Reads a scenario file within the input size limit, as UTF-8, with the files it
    /// imports (from its folder and below, or the folders allowed by
    /// [`crate::input::allow_import_dirs`]).
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scenario, Error> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let source = crate::input::read_text(path, crate::input::Kind::Scenario)
            .map_err(|e| Error::new(vec![e.0], &name, &e.1))?;
        let files = crate::import::read_imports(&source, path);
        Ok(Scenario { source: Arc::from(source), name, files: Arc::new(files) })
    }

    /// A scenario given as text that stands for the file `path` (an editor's unsaved
    /// buffer): the files it imports are read from beside `path`, as
    /// [`Scenario::from_file`] reads them, and diagnostics call it by `path`.
    ///
    /// ```
    /// let text = std::fs::read_to_string("examples/running_example.opq").unwrap();
    /// let s = opq::api::Scenario::from_source_at(text, "examples/running_example.opq");
    /// assert_eq!(s.name(), "examples/running_example.opq");
    /// assert!(s.check(None).is_ok());
    /// ```
    pub fn from_source_at(source: impl Into<String>, path: impl AsRef<Path>) -> Scenario {
        let (source, path) = (source.into(), path.as_ref());
        let files = crate::import::read_imports(&source, path);
        Scenario { source: Arc::from(source), name: path.display().to_string(), files: Arc::new(files) }
    }

    pub fn source(&self) -> &str {
        &self.source
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Parses and checks the scenario (a variant of it) as `opq check` does: an
    /// objective and thresholds are required of the file. Its warnings, or an error.
    pub fn check(&self, variant: Option<&str>) -> Result<Vec<Diagnostic>, Error> {
        self.check_with(&Options { variant: variant.map(str::to_string), ..Options::default() })
    }

    /// [`Scenario::check`] of `options.variant` as `opq check` runs it with the objective
    /// and thresholds of `options`: what they supply is not required of the file, and a
    /// given threshold outside `[0, 1]` is an error (listed first). The warnings, or an
    /// error holding every diagnostic.
    ///
    /// ```
    /// use opq::api::{Code, Options, Scenario};
    /// // A file without thresholds: an error unless the caller gives some.
    /// let text = std::fs::read_to_string("examples/running_example.opq").unwrap();
    /// let s = Scenario::from_source(text.replace("thresholds 0.4 0.6 0.8", ""), "s.opq");
    /// assert_eq!(s.check(None).unwrap_err().code(), Code::Threshold);
    /// assert!(s.check_with(&Options::new().thresholds([0.5])).is_ok());
    /// assert_eq!(s.check_with(&Options::new().thresholds([1.5])).unwrap_err().code(), Code::ProbabilityRange);
    /// ```
    pub fn check_with(&self, options: &Options) -> Result<Vec<Diagnostic>, Error> {
        let given = pipeline::given_threshold_errors(options.thresholds.as_deref().unwrap_or_default());
        let supplied =
            pipeline::Supplied { objective: options.objective.is_some(), thresholds: options.thresholds.is_some() };
        let (checked, mut diags) =
            pipeline::front_end_for(&self.source, options.variant.as_deref(), &self.files, supplied);
        let ok = checked.is_some() && given.is_empty();
        diags.splice(0..0, given);
        if ok { Ok(diags) } else { Err(self.error(diags)) }
    }

    /// What an editor shows for the scenario: every diagnostic of [`Scenario::check`] of
    /// the base scenario, then each variant's own (those the base does not have, their
    /// message prefixed with ``in variant `NAME`: ``). `stop` is asked before each
    /// variant; the second number is how many variants were left unchecked when it
    /// said so.
    ///
    /// ```
    /// let s = opq::api::Scenario::from_file("examples/power_plant.opq")?;
    /// let (diagnostics, unchecked) = s.diagnostics(&|| false);
    /// assert!(diagnostics.iter().all(|d| !d.is_error()) && unchecked == 0);
    /// let (_, unchecked) = s.diagnostics(&|| true);
    /// assert_eq!(unchecked, s.variants()?.len());
    /// # Ok::<(), opq::api::Error>(())
    /// ```
    pub fn diagnostics(&self, stop: &dyn Fn() -> bool) -> (Vec<Diagnostic>, usize) {
        let none = pipeline::Supplied::NONE;
        let (_, mut diags) = pipeline::front_end_for(&self.source, None, &self.files, none);
        let mut seen = diags.clone();
        let variants = self.declared_variants();
        for (i, v) in variants.iter().enumerate() {
            if stop() {
                return (diags, variants.len() - i);
            }
            for mut d in pipeline::front_end_for(&self.source, Some(v), &self.files, none).1 {
                if !seen.contains(&d) {
                    seen.push(d.clone());
                    d.message = format!("in variant `{v}`: {}", d.message);
                    diags.push(d);
                }
            }
        }
        (diags, 0)
    }

    /// The variants the text declares, whether or not the scenario checks.
    fn declared_variants(&self) -> Vec<String> {
        let Ok(ast) = crate::syntax::parse(&self.source) else { return Vec::new() };
        ast.decls
            .iter()
            .filter_map(|d| match &d.kind {
                crate::syntax::ast::DeclKind::Variant { name, .. } => Some(name.name.clone()),
                _ => None,
            })
            .collect()
    }

    /// The largest probability with which any policy meets the task (of the variant),
    /// within the default size limits. The objective and thresholds are not needed.
    ///
    /// ```
    /// let s = opq::api::Scenario::from_file("examples/running_example.opq")?;
    /// assert!((s.largest_task_probability(None)? - 1.0).abs() < 1e-9);
    /// # Ok::<(), opq::api::Error>(())
    /// ```
    pub fn largest_task_probability(&self, variant: Option<&str>) -> Result<f64, Error> {
        let (checked, diags) = pipeline::front_end_with(&self.source, variant, &self.files);
        let Some(checked) = checked else { return Err(self.error(diags)) };
        pipeline::largest_task_probability_of(&self.source, &checked, Limits::default()).map_err(|d| self.error(d))
    }

    /// The names of the scenario's variants, in the order declared.
    pub fn variants(&self) -> Result<Vec<String>, Error> {
        match pipeline::front_end_with(&self.source, None, &self.files) {
            (Some(c), _) => Ok(c.variants),
            (None, diags) => Err(self.error(diags)),
        }
    }

    fn error(&self, diagnostics: Vec<Diagnostic>) -> Error {
        Error::new(diagnostics, &self.name, &self.source)
    }
}

/// Diagnostics that stopped an operation, with the text they point into.
#[derive(Clone, Debug)]
pub struct Error {
    diagnostics: Vec<Diagnostic>,
    name: String,
    source: Arc<str>,
}

impl Error {
    fn new(diagnostics: Vec<Diagnostic>, name: &str, source: &str) -> Error {
        Error { diagnostics, name: name.to_string(), source: Arc::from(source) }
    }

    /// Every diagnostic, errors and the warnings that came with them.
    pub fn diagnostics(&self) -> &[Diagnostic] {
        &self.diagnostics
    }

    /// The first error (or the first diagnostic, if none is an error).
    pub fn first(&self) -> Option<&Diagnostic> {
        self.diagnostics.iter().find(|d| d.is_error()).or(self.diagnostics.first())
    }

    /// The code of [`Error::first`] (`opq::solver` if there is none, which is a bug).
    pub fn code(&self) -> Code {
        self.first().map_or(Code::Solver, |d| d.code)
    }

    pub fn message(&self) -> &str {
        self.first().map_or("", |d| d.message.as_str())
    }

    /// Line and column (from 1, columns in characters) where [`Error::first`] points.
    pub fn location(&self) -> Option<(usize, usize)> {
        let (span, _) = self.first()?.primary.as_ref()?;
        Some(line_column(&self.source, span.start))
    }

    /// The text the diagnostics point into.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The name of the file the diagnostics are about.
    pub fn file_name(&self) -> &str {
        &self.name
    }

    /// The caller stopped the compile ([`Options::cancel`]).
    pub fn is_cancelled(&self) -> bool {
        self.code() == Code::Cancelled
    }

    /// The diagnostics as miette reports, as the command line prints them on stderr.
    pub fn render(&self, style: Style) -> String {
        crate::diag::render(&self.diagnostics, &self.name, &self.source, style)
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.render(Style::PLAIN))
    }
}

impl std::error::Error for Error {}

/// Line and column (from 1, the column in characters) of byte offset `at` of `source`.
pub fn line_column(source: &str, at: usize) -> (usize, usize) {
    let mut at = at.min(source.len());
    while !source.is_char_boundary(at) {
        at -= 1;
    }
    let before = &source[..at];
    let line = before.matches('\n').count() + 1;
    let column = before[before.rfind('\n').map_or(0, |i| i + 1)..].chars().count() + 1;
    (line, column)
}

/// What a compile may add to, or replace in, what the file says.
#[derive(Clone, Debug, Default)]
pub struct Options {
    pub variant: Option<String>,
    pub objective: Option<Objective>,
    pub thresholds: Option<Vec<f64>>,
    /// Each of [`Options::thresholds`] as the user wrote it (`0.60`), for the labels of
    /// the output; a text that does not parse to its threshold is shown as the number.
    pub threshold_texts: Option<Vec<String>>,
    pub solver: Solver,
    pub limits: Limits,
    /// Told each stage as it starts, with its size, and how far a long solve or a
    /// simulation is.
    pub progress: Option<Progress>,
    /// Set to stop the compile: it is read between stages and inside the long loops
    /// (each batch of the bisimulation quotient, each round of policy iteration, each
    /// clarabel iteration, each split of the trade-off curve), and the compile then
    /// fails with `opq::cancelled`.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Options {
    /// What the file says, with the default solver and limits.
    pub fn new() -> Options {
        Options::default()
    }

    pub fn variant(mut self, name: impl Into<String>) -> Options {
        self.variant = Some(name.into());
        self
    }

    pub fn objective(mut self, objective: Objective) -> Options {
        self.objective = Some(objective);
        self
    }

    pub fn thresholds(mut self, thresholds: impl IntoIterator<Item = f64>) -> Options {
        self.thresholds = Some(thresholds.into_iter().collect());
        self
    }

    pub fn solver(mut self, solver: Solver) -> Options {
        self.solver = solver;
        self
    }

    /// The size limit of every stage (the command line's `--max-states`).
    pub fn max_states(mut self, n: usize) -> Options {
        self.limits.max_states = n;
        self
    }

    pub fn progress(mut self, hook: impl Fn(&str) + Send + Sync + 'static) -> Options {
        self.progress = Some(Progress::new(hook));
        self
    }

    pub fn cancel(mut self, flag: Arc<AtomicBool>) -> Options {
        self.cancel = Some(flag);
        self
    }

    fn pipeline(&self) -> pipeline::Options {
        pipeline::Options {
            objective: self.objective,
            thresholds: self.thresholds.clone(),
            variant: self.variant.clone(),
            solver: self.solver,
            limits: self.limits,
            progress: self.progress.clone(),
            cancel: self.cancel.clone().map(crate::control::Cancel::flag).unwrap_or_default(),
        }
    }
}

/// Compiles a scenario to verified policies, one per threshold.
///
/// ```
/// use opq::api::{Code, Options, Scenario, compile};
/// let s = Scenario::from_file("examples/power_plant.opq")?;
/// // A limit is an error like any other, with its own code.
/// let e = compile(&s, &Options::new().max_states(10)).unwrap_err();
/// assert_eq!(e.code(), Code::Limit);
/// let r = compile(&s, &Options::new().variant("no_drone").thresholds([0.6]))?;
/// assert_eq!(r.scenario(), "power_plant/no_drone");
/// assert!(r.stats().product_states > r.stats().mdp_states);
/// # Ok::<(), opq::api::Error>(())
/// ```
pub fn compile(scenario: &Scenario, options: &Options) -> Result<Compilation, Error> {
    let (compiled, warnings) = pipeline::compile_with(&scenario.source, &options.pipeline(), &scenario.files)
        .map_err(|d| scenario.error(d))?;
    let labels =
        crate::report::compile::threshold_labels(&compiled, &scenario.source, options.threshold_texts.as_deref());
    Ok(Compilation { compiled, scenario: scenario.clone(), options: options.clone(), warnings, labels })
}

/// One policy of a policy file, evaluated exactly on a compiled scenario.
#[derive(Clone, Debug)]
pub struct Evaluated {
    /// The threshold the policy was computed for, as the file records it.
    pub threshold: Option<f64>,
    pub evaluation: Evaluation,
}

/// A compiled scenario: the verified result of every threshold.
pub struct Compilation {
    compiled: Compiled,
    scenario: Scenario,
    options: Options,
    warnings: Vec<Diagnostic>,
    labels: Vec<String>,
}

impl std::fmt::Debug for Compilation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Compilation")
            .field("scenario", &self.compiled.scenario)
            .field("thresholds", &self.thresholds())
            .field("values", &self.values())
            .finish_non_exhaustive()
    }
}

impl Compilation {
    /// The scenario's name, with `/variant` for a variant.
    pub fn scenario(&self) -> &str {
        &self.compiled.scenario
    }

    pub fn objective(&self) -> Objective {
        self.compiled.objective
    }

    pub fn thresholds(&self) -> Vec<f64> {
        self.compiled.results.iter().map(|r| r.threshold).collect()
    }

    /// Each threshold as written in the file (or as a number, when given in [`Options`]).
    pub fn threshold_labels(&self) -> &[String] {
        &self.labels
    }

    /// Per threshold, the objective's value: `PH` for opacity, `PT` for transparency.
    pub fn values(&self) -> Vec<f64> {
        self.compiled.results.iter().map(|r| r.value).collect()
    }

    /// Per threshold, the probability that the policy satisfies the task.
    pub fn task_probabilities(&self) -> Vec<f64> {
        self.compiled.results.iter().map(|r| r.task_probability).collect()
    }

    pub fn max_task_probability(&self) -> f64 {
        self.compiled.max_task_probability
    }

    /// The noisy sensors and cameras (gridworlds) or states (explicit scenarios) of the
    /// compiled scenario, with their probabilities (semantics.md §3c); empty when every
    /// observation is exact. The `noise` of the JSON.
    ///
    /// ```
    /// # use opq::api::{NoiseSource, Options, Scenario, compile};
    /// let s = Scenario::from_file("examples/power_plant_noisy.opq")?;
    /// let r = compile(&s, &Options::new().variant("s3_only").thresholds([0.6]))?;
    /// assert_eq!(
    ///     r.noise(),
    ///     [NoiseSource::Sensor { name: "s3".into(), miss: 0.1, false_alarm: 0.0 }]
    /// );
    /// # Ok::<(), opq::api::Error>(())
    /// ```
    pub fn noise(&self) -> Vec<NoiseSource> {
        crate::model::noise_sources(&self.compiled.checked.model)
    }

    /// The sizes of the automata, the product and the LP.
    pub fn stats(&self) -> &Stats {
        &self.compiled.stats
    }

    /// The states of the product's bisimulation quotient, on which the LP was solved.
    pub fn quotient_states(&self) -> usize {
        self.compiled.quotient_states
    }

    /// Milliseconds per stage.
    pub fn timings(&self) -> &Timings {
        &self.compiled.timings
    }

    /// The warnings of the compile.
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    /// The warnings as the command line prints them.
    pub fn render_warnings(&self, style: Style) -> String {
        crate::diag::render(&self.warnings, &self.scenario.name, &self.scenario.source, style)
    }

    /// The index of `threshold` among the compiled ones.
    pub fn index_of(&self, threshold: f64) -> Option<usize> {
        self.compiled.results.iter().position(|r| r.threshold == threshold)
    }

    /// The compile as the report formatters take it: the thresholds labelled as
    /// [`Compilation::threshold_labels`], the variant named (what `opq compile` prints).
    pub fn view(&self) -> View<'_> {
        let mut view = View::new(&self.compiled, &self.scenario.source, self.options.threshold_texts.as_deref());
        view.variant = self.options.variant.clone();
        view
    }

    fn result(&self, index: usize) -> Result<&pipeline::ThresholdResult, Error> {
        self.compiled.results.get(index).ok_or_else(|| {
            self.error(Diagnostic::error(
                Code::Threshold,
                format!("no threshold number {index}: {} were compiled", self.compiled.results.len()),
            ))
        })
    }

    /// The policy of threshold number `index`, one row per MDP state it reaches, summed
    /// over its memory (the table of `opq compile`).
    ///
    /// ```
    /// # use opq::api::{Options, Scenario, compile};
    /// let r = compile(&Scenario::from_file("examples/running_example.opq")?, &Options::new())?;
    /// let rows = r.policy(0)?;
    /// assert_eq!(rows[0].mdp_state, "start");
    /// let s1 = rows.iter().find(|row| row.mdp_state == "s1").expect("s1 is reached");
    /// assert!((s1.actions.iter().map(|(_, p)| p).sum::<f64>() - 1.0).abs() < 1e-9);
    /// # Ok::<(), opq::api::Error>(())
    /// ```
    pub fn policy(&self, index: usize) -> Result<Vec<StateRow>, Error> {
        self.result(index)?;
        Ok(crate::report::compile::state_rows(&self.view(), index))
    }

    /// The policy of threshold number `index` by product state, each with what its
    /// memory means (the rows of the JSON output).
    pub fn policy_memory(&self, index: usize) -> Result<Vec<MemoryRow>, Error> {
        self.result(index)?;
        Ok(crate::report::compile::memory_rows(&self.view(), index))
    }

    /// The JSON of `opq compile --format json` (a policy file `evaluate` reads); with
    /// `timings: false` every timing is 0.
    pub fn json(&self, timings: bool) -> String {
        crate::report::compile::json(&self.view(), crate::report::compile::JsonOptions { timings, policies: true })
    }

    /// The table of `opq compile`.
    pub fn table(&self, full: bool) -> String {
        let opts = crate::report::compile::TableOptions { timings: false, full, values_only: false };
        crate::report::compile::table(&self.view(), opts)
    }

    /// The CSV of `opq compile --format csv`.
    pub fn csv(&self) -> String {
        crate::report::compile::csv(&self.view(), true)
    }

    /// The exact trade-off curve between the task probability and the objective (what
    /// `opq frontier` prints), with the compiled thresholds marked on it.
    pub fn frontier(&self) -> Result<Curve, Error> {
        let options = Options { objective: Some(self.compiled.objective), ..self.options.clone() };
        let (mut curve, _) = frontier(&self.scenario, &options)?;
        curve.thresholds = (self.compiled.results.iter().zip(&self.labels))
            .map(|(r, l)| Mark { threshold: r.threshold, text: l.clone(), value: curve.value_at(r.threshold) })
            .collect();
        Ok(curve)
    }

    /// The plan of threshold number `index` as SVG: a gridworld drawn by opq, an
    /// explicit scenario by Graphviz's `dot` (an `opq::render` error without it).
    pub fn render_svg(&self, index: usize) -> Result<String, Error> {
        use crate::report::render;
        self.result(index)?;
        let c = &self.compiled;
        let label = self.labels[index].as_str();
        match &c.checked.model {
            crate::check::ModelSpec::Grid(g) => {
                if g.cells() > render::MAX_CELLS {
                    return Err(self.error(
                        Diagnostic::error(
                            Code::Render,
                            format!("the grid has {} cells; at most {} are drawn", g.cells(), render::MAX_CELLS),
                        )
                        .help("render a smaller grid; a picture of this one would not be readable"),
                    ));
                }
                let plan = render::Plan::of_result(c, index, g, label);
                Ok(render::grid_svg(&c.checked.name, self.options.variant.as_deref(), g, Some(&plan)))
            }
            crate::check::ModelSpec::Explicit(_) => {
                render::run_dot(&self.render_dot(index)?).map_err(|d| self.scenario.error(d))
            }
        }
    }

    /// The plan of threshold number `index` as PNG (the SVG at twice its size).
    pub fn render_png(&self, index: usize) -> Result<Vec<u8>, Error> {
        let svg = self.render_svg(index)?;
        crate::report::render::png(&svg).map_err(|m| {
            self.error(Diagnostic::error(Code::Render, m).help("this is a bug in opq's SVG; please report it"))
        })
    }

    /// An explicit scenario's plan at threshold number `index` as Graphviz DOT.
    pub fn render_dot(&self, index: usize) -> Result<String, Error> {
        self.result(index)?;
        let c = &self.compiled;
        if matches!(c.checked.model, crate::check::ModelSpec::Grid(_)) {
            return Err(self.error(
                Diagnostic::error(Code::Render, "a gridworld is drawn as a picture, not as DOT")
                    .help("render it as SVG or PNG"),
            ));
        }
        let (name, label) = (&c.checked.name, self.labels[index].as_str());
        Ok(crate::report::render::explicit_dot_at(name, &c.mdp, &c.start_name, &c.stop_name, Some((c, index)), label))
    }

    /// Simulates every threshold's policy for `runs` runs from `seed` (each threshold
    /// from the same seed) and compares the frequencies with the computed values: a
    /// disagreement beyond 4 standard errors is an `opq::simulation` error.
    pub fn simulate(&self, runs: u64, seed: u64) -> Result<Vec<Simulation>, Error> {
        let reports = self.simulations(runs, seed, crate::sim::DEFAULT_MAX_RUNS)?;
        let problems: Vec<Diagnostic> = reports.iter().flat_map(|r| r.disagreements()).collect();
        if !problems.is_empty() {
            return Err(Error::new(problems, &self.scenario.name, &self.scenario.source));
        }
        Ok(reports)
    }

    /// The simulations of [`Compilation::simulate`], not yet judged (each report's
    /// [`Simulation::disagreements`] says where its frequencies and the computed values
    /// part), refused with `opq::limit` past `max_runs` runs in all; the progress
    /// hook of the options hears how far they are.
    ///
    /// ```
    /// # use opq::api::{Options, Scenario, compile};
    /// let r = compile(&Scenario::from_file("examples/running_example.opq")?, &Options::new().thresholds([0.6]))?;
    /// let reports = r.simulations(2000, 7, 10_000)?;
    /// assert_eq!(reports[0].label.as_deref(), Some("0.6"));
    /// assert!(r.simulations(2000, 7, 1000).is_err());
    /// # Ok::<(), opq::api::Error>(())
    /// ```
    pub fn simulations(&self, runs: u64, seed: u64, max_runs: u64) -> Result<Vec<Simulation>, Error> {
        let c = &self.compiled;
        crate::sim::check_runs(runs, c.results.len(), max_runs).map_err(|d| self.error(d))?;
        let mut reports = crate::sim::simulate_all_with(c, runs, seed, self.options.progress.clone())
            .map_err(|m| self.error(Diagnostic::error(Code::Simulation, m)))?;
        for (r, l) in reports.iter_mut().zip(&self.labels) {
            r.label = Some(l.clone());
        }
        Ok(reports)
    }

    /// Evaluates each policy of a policy file (the JSON of [`Compilation::json`], or one
    /// edited by hand) exactly on this compile's product MDP.
    ///
    /// ```
    /// # use opq::api::{Options, Scenario, compile};
    /// let r = compile(&Scenario::from_file("examples/running_example.opq")?, &Options::new())?;
    /// let again = r.evaluate(&r.json(false), "policy.json")?;
    /// for (e, v) in again.iter().zip(r.values()) {
    ///     assert!((e.evaluation.opacity - v).abs() < 1e-9);
    /// }
    /// # Ok::<(), opq::api::Error>(())
    /// ```
    pub fn evaluate(&self, policy_json: &str, name: &str) -> Result<Vec<Evaluated>, Error> {
        let model = crate::sim::Model::of_compiled(&self.compiled);
        let (file, _) = crate::policy::load::load(policy_json, &model).map_err(|d| Error::new(d, name, policy_json))?;
        file.policies
            .iter()
            .map(|p| {
                crate::policy::evaluate::evaluate(&self.compiled.product, &p.dist)
                    .map(|evaluation| Evaluated { threshold: p.threshold, evaluation })
                    .map_err(|m| Error::new(vec![p.error(&m)], name, policy_json))
            })
            .collect()
    }

    /// Evaluates the uniform random policy (every enabled choice alike) exactly.
    pub fn evaluate_uniform(&self) -> Result<Evaluation, Error> {
        let dist = crate::policy::evaluate::uniform(&self.compiled.product);
        crate::policy::evaluate::evaluate(&self.compiled.product, &dist)
            .map_err(|m| self.error(Diagnostic::error(Code::Solver, m)))
    }

    /// The text of the compiled scenario.
    pub fn scenario_source(&self) -> &str {
        &self.scenario.source
    }

    /// The compiled stages themselves (the automata, the product, the policies).
    pub fn compiled(&self) -> &Compiled {
        &self.compiled
    }

    fn error(&self, d: Diagnostic) -> Error {
        self.scenario.error(vec![d])
    }
}

/// The exact trade-off curve of the scenario (what `opq frontier` prints), with the
/// file's thresholds marked on it, and the warnings of the scenario. The objective is
/// the options' or the file's; [`Options::cancel`] stops it between the curve's splits.
///
/// ```
/// use opq::api::{Options, Scenario, frontier};
/// let (curve, _) = frontier(&Scenario::from_file("examples/running_example.opq")?, &Options::new())?;
/// // Table I's values lie on the curve.
/// assert!((curve.value_at(0.4).unwrap() - 0.7).abs() < 1e-9);
/// assert!((curve.value_at(0.8).unwrap() - 0.4).abs() < 1e-9);
/// # Ok::<(), opq::api::Error>(())
/// ```
pub fn frontier(scenario: &Scenario, options: &Options) -> Result<(Curve, Vec<Diagnostic>), Error> {
    let o = options.pipeline();
    crate::report::frontier::compute_with(&scenario.source, &scenario.files, &o).map_err(|d| scenario.error(d))
}

/// A scenario built up to its product MDP, without solving anything: what a policy
/// file is read against and evaluated on ([`build`]).
pub struct Model {
    built: Built,
    scenario: Scenario,
    warnings: Vec<Diagnostic>,
}

/// Builds the scenario (`options.variant` of it) up to the product MDP within
/// `options.limits`, solving nothing: for evaluating and simulating given policies.
///
/// ```
/// use opq::api::{Options, Scenario, build, compile};
/// let s = Scenario::from_file("examples/running_example.opq")?;
/// let model = build(&s, &Options::new())?;
/// let uniform = model.evaluate(&model.uniform()).unwrap();
/// assert!((0.0..=1.0).contains(&uniform.opacity));
/// // A policy file read against the model is evaluated exactly, as it was compiled.
/// let r = compile(&s, &Options::new().thresholds([0.6]))?;
/// let (file, _) = model.load_policies(&r.json(false), "policy.json")?;
/// let e = model.evaluate(&file.policies[0]).unwrap();
/// assert!((e.opacity - r.values()[0]).abs() < 1e-9);
/// # Ok::<(), opq::api::Error>(())
/// ```
pub fn build(scenario: &Scenario, options: &Options) -> Result<Model, Error> {
    let (built, warnings) =
        pipeline::build_with(&scenario.source, options.variant.as_deref(), &scenario.files, options.limits)
            .map_err(|d| scenario.error(d))?;
    Ok(Model { built, scenario: scenario.clone(), warnings })
}

impl Model {
    /// The stages built (the MDP, the automata, the product).
    pub fn built(&self) -> &Built {
        &self.built
    }

    /// The warnings of the scenario.
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    /// The scenario's own name (without the variant).
    pub fn name(&self) -> &str {
        &self.built.checked.name
    }

    /// The objective the file declares, if it does.
    pub fn objective(&self) -> Option<Objective> {
        self.built.checked.objective
    }

    /// The noisy sensors, cameras or states of the scenario (see [`Compilation::noise`]).
    pub fn noise(&self) -> Vec<NoiseSource> {
        crate::model::noise_sources(&self.built.checked.model)
    }

    /// Reads a policy file (`policy_json`, called `name` in its diagnostics) against
    /// the product: its policies, and its warnings.
    pub fn load_policies(&self, policy_json: &str, name: &str) -> Result<(PolicyFile, Vec<Diagnostic>), Error> {
        crate::policy::load::load(policy_json, &crate::sim::Model::of_built(&self.built))
            .map_err(|d| Error::new(d, name, policy_json))
    }

    /// The uniform random policy (every enabled choice alike, stop included).
    pub fn uniform(&self) -> LoadedPolicy {
        LoadedPolicy {
            threshold: None,
            threshold_text: None,
            recorded_value: None,
            recorded_task_probability: None,
            dist: crate::policy::load::Rows::from_dense(crate::policy::evaluate::uniform(&self.built.product)),
        }
    }

    /// Evaluates a policy exactly on the product; a failure is an `opq::policy`
    /// diagnostic about that policy.
    pub fn evaluate(&self, policy: &LoadedPolicy) -> Result<Evaluation, Diagnostic> {
        crate::policy::evaluate::evaluate(&self.built.product, &policy.dist).map_err(|m| policy.error(&m))
    }

    /// The scenario built.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
}

/// The files of `opq export --to TARGET`, made but not written ([`export_files`]).
pub struct Export {
    files: Vec<ExportFile>,
    warnings: Vec<Diagnostic>,
    scenario: Scenario,
}

/// Makes what `opq export --to TARGET` writes, for the scenario with `options`; a
/// `dot` export draws at most `max_dot_states` states ([`MAX_DOT_STATES`] by default).
///
/// ```
/// use opq::api::{ExportTarget, Options, Scenario, export_files};
/// let s = Scenario::from_file("examples/running_example.opq")?;
/// let e = export_files(&s, &Options::new(), ExportTarget::Prism, opq::api::MAX_DOT_STATES)?;
/// assert!(e.names().iter().any(|n| n.ends_with(".tra")), "{:?}", e.names());
/// # Ok::<(), opq::api::Error>(())
/// ```
pub fn export_files(
    scenario: &Scenario,
    options: &Options,
    target: ExportTarget,
    max_dot_states: usize,
) -> Result<Export, Error> {
    let req = crate::export::Request {
        objective: options.objective,
        thresholds: options.thresholds.clone(),
        variant: options.variant.clone(),
        files: (*scenario.files).clone(),
        max_dot_states,
        limits: options.limits,
    };
    let (files, warnings) = crate::export::export(&scenario.source, target, &req).map_err(|d| scenario.error(d))?;
    Ok(Export { files, warnings, scenario: scenario.clone() })
}

impl Export {
    /// The names of the files, in the order they are written.
    pub fn names(&self) -> Vec<&str> {
        self.files.iter().map(|f| f.name.as_str()).collect()
    }

    /// The warnings of the scenario.
    pub fn warnings(&self) -> &[Diagnostic] {
        &self.warnings
    }

    /// Writes the files into the folder `dir` (created if missing), all of them or none,
    /// each to a temporary name, then renamed; returns the paths written. A program that
    /// handles SIGINT itself calls [`crate::output::leave_signals_alone`] first, or
    /// opq's clean-up of the temporary files ends the process on a signal.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, Error> {
        let sc = &self.scenario;
        std::fs::create_dir_all(dir).map_err(|e| {
            let shown = crate::diag::escape_controls(&dir.display().to_string()).into_owned();
            let d = Diagnostic::error(Code::Io, format!("cannot create {shown}: {e}"))
                .help("check the path and its permissions");
            sc.error(vec![d])
        })?;
        crate::export::write_files(dir, &self.files).map_err(|d| sc.error(vec![d]))?;
        Ok(self.files.iter().map(|f| dir.join(&f.name)).collect())
    }
}

/// Writes what `opq export --to TARGET` writes into the folder `dir` (created if
/// missing), for the scenario with `options`; returns the paths written (see
/// [`Export::write`]).
pub fn export(scenario: &Scenario, options: &Options, target: ExportTarget, dir: &Path) -> Result<Vec<PathBuf>, Error> {
    export_files(scenario, options, target, MAX_DOT_STATES)?.write(dir)
}

/// How `opq design` searches, besides the compile's [`Options`].
#[derive(Clone, Debug)]
pub struct DesignSearch {
    /// Overrides the file's `budget` (ignored by [`design_by_budget`]).
    pub budget: Option<u64>,
    /// How many of the best maximal designs to rank at each threshold.
    pub top: usize,
    /// Prune with monotonicity and bounds (`false`: solve every affordable design).
    pub prune: bool,
    /// The most designs to solve (refused with `opq::limit` before solving any).
    pub max_designs: usize,
}

impl Default for DesignSearch {
    fn default() -> Self {
        let d = crate::design::DesignOptions::default();
        DesignSearch { budget: d.budget, top: d.top, prune: d.prune, max_designs: d.max_designs }
    }
}

impl DesignSearch {
    fn with(&self, options: &Options) -> crate::design::DesignOptions {
        crate::design::DesignOptions {
            compile: options.pipeline(),
            budget: self.budget,
            top: self.top,
            prune: self.prune,
            max_designs: self.max_designs,
        }
    }
}

/// The defender's best design within the budget (semantics.md §7; what `opq design`
/// prints), and the warnings.
///
/// ```
/// use opq::api::{DesignSearch, Options, Scenario, design};
/// let s = Scenario::from_source(
///     "scenario corner\ngrid 3 x 3\nslip 0.8\nstart 0\nregion goal = 8\nregion hide = 4\n\
///      sensor s1 binary covers 1 2\n\
///      candidate sensor c1 binary covers 4 cost 2\n\
///      candidate sensor c2 binary covers 3 6\n\
///      candidate sensor c3 precise covers 7\n\
///      budget 3\ntask F goal\nsecret F hide\nobjective opacity\nthresholds 0.5\n",
///     "corner.opq",
/// );
/// let (answer, _) = design(&s, &Options::new(), &DesignSearch::default())?;
/// // A binary sensor on the hiding place tells the observer the secret.
/// let best = &answer.thresholds[0].best[0];
/// assert_eq!((best.candidates.clone(), best.value), (vec!["c1".to_string()], 0.0));
/// # Ok::<(), opq::api::Error>(())
/// ```
pub fn design(
    scenario: &Scenario,
    options: &Options,
    search: &DesignSearch,
) -> Result<(DesignAnswer, Vec<Diagnostic>), Error> {
    crate::design::design(&scenario.source, &scenario.files, &search.with(options)).map_err(|d| scenario.error(d))
}

/// The best design at every budget from the cheapest candidate to all of them (what
/// `opq design --by-budget` prints), and the warnings.
///
/// ```
/// use opq::api::{DesignSearch, Options, Scenario, design_by_budget};
/// let s = Scenario::from_source(
///     "scenario corner\ngrid 3 x 3\nslip 0.8\nstart 0\nregion goal = 8\nregion hide = 4\n\
///      sensor s1 binary covers 1 2\n\
///      candidate sensor c1 binary covers 4 cost 2\n\
///      candidate sensor c2 binary covers 3 6\n\
///      candidate sensor c3 precise covers 7\n\
///      budget 3\ntask F goal\nsecret F hide\nobjective opacity\nthresholds 0.5\n",
///     "corner.opq",
/// );
/// let (answers, _) = design_by_budget(&s, &Options::new(), &DesignSearch::default())?;
/// // Budgets 1 to 4 (all the candidates); a larger budget never leaves the robot more
/// // to hide (the defender lowers `PH`), and 2 buys the sensor on the hiding place.
/// let values: Vec<(u64, f64)> = answers.iter().map(|a| (a.budget, a.thresholds[0].value)).collect();
/// assert_eq!(values, [(1, 1.0), (2, 0.0), (3, 0.0), (4, 0.0)]);
/// # Ok::<(), opq::api::Error>(())
/// ```
pub fn design_by_budget(
    scenario: &Scenario,
    options: &Options,
    search: &DesignSearch,
) -> Result<(Vec<DesignAnswer>, Vec<Diagnostic>), Error> {
    crate::design::by_budget(&scenario.source, &scenario.files, &search.with(options)).map_err(|d| scenario.error(d))
}

/// A picture of the scenario (what `opq render` draws): a gridworld as SVG or PNG, an
/// explicit scenario as DOT (SVG and PNG through Graphviz's `dot`); `format` is `svg`,
/// `png` or `dot`. With one threshold in `options` the scenario is compiled at it and
/// the plan drawn on top. The warnings are the scenario's.
///
/// ```
/// use opq::api::{Options, Output, Scenario, render};
/// let s = Scenario::from_file("examples/power_plant.opq")?;
/// let (picture, _) = render(&s, &Options::new().thresholds([0.8]), "svg")?;
/// let Output::Text(svg) = picture else { panic!("SVG is text") };
/// assert!(svg.starts_with("<svg"));
/// assert_eq!(render(&s, &Options::new(), "jpg").unwrap_err().code(), opq::api::Code::Render);
/// # Ok::<(), opq::api::Error>(())
/// ```
pub fn render(scenario: &Scenario, options: &Options, format: &str) -> Result<(Output, Vec<Diagnostic>), Error> {
    use crate::report::render;
    let ext = format.to_ascii_lowercase();
    render::picture_format(&ext).map_err(|d| scenario.error(vec![d]))?;
    let (checked, warnings) = pipeline::front_end_with(&scenario.source, options.variant.as_deref(), &scenario.files);
    let Some(checked) = checked else { return Err(scenario.error(warnings)) };
    let compiled = match &options.thresholds {
        Some(_) => Some(compile(scenario, options)?),
        None => None,
    };
    let plan = compiled.as_ref().map(|c| (c.compiled(), c.threshold_labels()[0].as_str()));
    let out = render::picture(&checked, options.variant.as_deref(), plan, &ext).map_err(|d| scenario.error(d))?;
    Ok((out, warnings))
}

/// An export target by its command-line name (`prism`, `prism-model`, `storm`,
/// `prism-dtmc`, `dot`, `mps`, `lp`).
pub fn export_target(name: &str) -> Option<ExportTarget> {
    <ExportTarget as clap::ValueEnum>::from_str(name, true).ok()
}

/// An objective by name (`opacity` or `transparency`).
pub fn objective_named(name: &str) -> Option<Objective> {
    match name {
        "opacity" => Some(Objective::Opacity),
        "transparency" => Some(Objective::Transparency),
        _ => None,
    }
}

/// A solver by its command-line name (`policy-iteration` or `clarabel`).
pub fn solver_named(name: &str) -> Option<Solver> {
    [Solver::PolicyIteration, Solver::Clarabel].into_iter().find(|s| s.name() == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::Ordering;

    const POWER: &str = include_str!("../examples/power_plant.opq");
    const BIG: &str = include_str!("../examples/power_plant_transparency.opq");

    #[test]
    fn a_cancelled_compile_stops_with_its_code() {
        let flag = Arc::new(AtomicBool::new(true));
        let s = Scenario::from_source(POWER, "power_plant.opq");
        let e = compile(&s, &Options::new().cancel(flag.clone())).expect_err("cancelled");
        assert!(e.is_cancelled(), "{e}");
        flag.store(false, Ordering::Relaxed);
        assert!(compile(&s, &Options::new().cancel(flag)).is_ok());
    }

    /// Compiles `source` at threshold 0.6 with `solver`, and sets the cancel flag from another thread
    /// once the progress hook has said something `trigger` picks (after `delay`): the
    /// compile's error, and whether the flag was set.
    fn cancelled_once(
        source: &str,
        solver: Solver,
        trigger: fn(&str) -> bool,
        delay: std::time::Duration,
    ) -> (Result<Compilation, Error>, bool) {
        let flag = Arc::new(AtomicBool::new(false));
        let (tx, rx) = std::sync::mpsc::channel::<String>();
        let tx = std::sync::Mutex::new(tx);
        let opts = Options::new().solver(solver).thresholds([0.6]).cancel(flag.clone()).progress(move |m| {
            let _ = tx.lock().map(|t| t.send(m.to_string()));
        });
        let setter = std::thread::spawn(move || {
            for m in rx {
                if trigger(&m) {
                    std::thread::sleep(delay);
                    flag.store(true, Ordering::Relaxed);
                    return true;
                }
            }
            false
        });
        let r = compile(&Scenario::from_source(source, "big.opq"), &opts);
        // The hook's sender goes with the options: the setter then hears the end.
        drop(opts);
        let r = r.map(|mut c| {
            c.options.progress = None;
            c
        });
        (r, setter.join().expect("the setter does not panic"))
    }

    /// The LP alone takes seconds here (the power plant's transparency variant: a
    /// quotient of 62,774 nodes): a flag set while it runs stops it, and the error says
    /// so (a flag seen only after the LP would give `cancelled` without `while`).
    #[test]
    fn a_long_lp_stops_when_cancelled_from_another_thread() {
        let lp_started = |m: &str| m.starts_with("solving the occupancy LP");
        let (r, set) = cancelled_once(BIG, Solver::PolicyIteration, lp_started, std::time::Duration::from_millis(100));
        let e = r.expect_err("cancelled");
        assert!(set, "the LP started");
        assert_eq!(e.code(), Code::Cancelled, "{e}");
        assert_eq!(e.message(), "the compile was cancelled while solving the occupancy LP");
        // clarabel asks after every iteration (seconds each here): cancelled once it
        // has begun on the threshold.
        let begun = |m: &str| m.contains("threshold 0.6: iteration 0,");
        let (r, set) = cancelled_once(BIG, Solver::Clarabel, begun, std::time::Duration::ZERO);
        let e = r.expect_err("cancelled");
        assert!(set, "clarabel iterated");
        assert_eq!(e.message(), "the compile was cancelled while solving the occupancy LP", "{e}");
    }

    #[test]
    fn progress_hears_every_stage_and_the_values_are_the_pipelines() {
        let heard = Arc::new(std::sync::Mutex::new(Vec::<String>::new()));
        let h = heard.clone();
        let s = Scenario::from_source(POWER, "power_plant.opq");
        let r = compile(&s, &Options::new().progress(move |m| h.lock().unwrap().push(m.to_string()))).unwrap();
        let heard = heard.lock().unwrap();
        for stage in ["lowering", "opaque-observation DFA", "product MDP", "occupancy LP"] {
            assert!(heard.iter().any(|m| m.contains(stage)), "{stage}: {heard:?}");
        }
        let (c, _) = pipeline::compile(POWER, &pipeline::Options::default()).unwrap_or_else(|d| panic!("{d:?}"));
        assert_eq!(r.values(), c.results.iter().map(|r| r.value).collect::<Vec<_>>());
        assert_eq!(r.threshold_labels(), ["0.4", "0.6", "0.7", "0.8", "0.95"]);
    }

    #[test]
    fn an_error_knows_its_code_and_place() {
        let s = Scenario::from_source("scenario x\nstates a\n  ???\n", "x.opq");
        let e = s.check(None).unwrap_err();
        assert_eq!(e.code(), Code::Syntax);
        assert_eq!(e.location(), Some((3, 3)));
        assert_eq!(line_column("ab\ncé d", 7), (2, 4));
    }

    #[test]
    fn the_json_names_the_variant_compiled() {
        let s = Scenario::from_source(POWER, "power_plant.opq");
        let json =
            |o: &Options| -> serde_json::Value { serde_json::from_str(&compile(&s, o).unwrap().json(false)).unwrap() };
        assert_eq!(json(&Options::new().thresholds([0.6]))["variant"], serde_json::Value::Null);
        assert_eq!(json(&Options::new().variant("no_drone").thresholds([0.6]))["variant"], "no_drone");
    }

    #[test]
    fn the_policy_rows_sum_to_the_tables_occupancy() {
        let s = Scenario::from_source(POWER, "power_plant.opq");
        let r = compile(&s, &Options::new().thresholds([0.6])).unwrap();
        let by_state = r.policy(0).unwrap();
        let by_memory = r.policy_memory(0).unwrap();
        let total = |xs: &mut dyn Iterator<Item = f64>| xs.sum::<f64>();
        let a = total(&mut by_state.iter().map(|x| x.occupancy));
        let b = total(&mut by_memory.iter().map(|x| x.occupancy));
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        assert!(by_memory.len() >= by_state.len());
        assert!(by_memory.iter().all(|m| !m.robot_in.is_empty() && !m.observer_secret.is_empty()));
        assert!(r.policy(1).is_err());
        let svg = r.render_svg(0).unwrap();
        assert!(svg.starts_with("<svg") || svg.starts_with("<?xml"), "{}", &svg[..40]);
    }
}
