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

use crate::pipeline::{self, Compiled, Control, Files};
use crate::report::compile::View;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub use crate::diag::{Code, Diagnostic, Severity, Span, Style};
pub use crate::export::Target as ExportTarget;
pub use crate::limit::Limits;
pub use crate::lp::Solver;
pub use crate::model::{Emission, NoiseSource};
pub use crate::pipeline::{Stats, Timings};
pub use crate::policy::evaluate::Evaluation;
pub use crate::report::compile::{MemoryRow, StateRow};
pub use crate::report::frontier::{Curve, Mark, Point};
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

    pub fn source(&self) -> &str {
        &self.source
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Parses and checks the scenario (a variant of it) as `opq check` does: an
    /// objective and thresholds are required of the file. Its warnings, or an error.
    pub fn check(&self, variant: Option<&str>) -> Result<Vec<Diagnostic>, Error> {
        match pipeline::front_end_for(&self.source, variant, &self.files, pipeline::Supplied::NONE) {
            (Some(_), warnings) => Ok(warnings),
            (None, diags) => Err(self.error(diags)),
        }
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

/// A progress hook: told each stage of a compile as it starts.
pub type ProgressHook = Arc<dyn Fn(&str) + Send + Sync>;

/// What a compile may add to, or replace in, what the file says.
#[derive(Clone, Default)]
pub struct Options {
    pub variant: Option<String>,
    pub objective: Option<Objective>,
    pub thresholds: Option<Vec<f64>>,
    pub solver: Solver,
    pub limits: Limits,
    /// Told each stage as it starts, with its size.
    pub progress: Option<ProgressHook>,
    /// Set to stop the compile: it is read between stages, and the compile then fails
    /// with `opq::cancelled`.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl std::fmt::Debug for Options {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Options")
            .field("variant", &self.variant)
            .field("objective", &self.objective)
            .field("thresholds", &self.thresholds)
            .field("solver", &self.solver)
            .field("limits", &self.limits)
            .field("progress", &self.progress.is_some())
            .field("cancel", &self.cancel)
            .finish()
    }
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
        self.progress = Some(Arc::new(hook));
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
            progress: None,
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
    let progress = options.progress.clone();
    let progress = progress.as_deref().map(|p| p as &(dyn Fn(&str) + Sync));
    let cancel = options.cancel.clone();
    let cancelled = move || cancel.as_ref().is_some_and(|c| c.load(Ordering::Relaxed));
    let control = Control { progress, cancelled: Some(&cancelled) };
    let (compiled, warnings) =
        pipeline::compile_controlled(&scenario.source, &options.pipeline(), &scenario.files, control)
            .map_err(|d| scenario.error(d))?;
    let labels = crate::report::compile::threshold_labels(&compiled, &scenario.source, None);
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

    fn view(&self) -> View<'_> {
        let mut view = View::new(&self.compiled, &self.scenario.source, None);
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
        let s = &self.scenario;
        let (mut curve, _) = crate::report::frontier::compute_with(
            &s.source,
            Some(self.compiled.objective),
            self.options.variant.as_deref(),
            &s.files,
            self.options.limits,
        )
        .map_err(|d| s.error(d))?;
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
        let c = &self.compiled;
        crate::sim::check_runs(runs, c.results.len(), crate::sim::DEFAULT_MAX_RUNS).map_err(|d| self.error(d))?;
        let mut reports =
            crate::sim::simulate_all(c, runs, seed).map_err(|m| self.error(Diagnostic::error(Code::Simulation, m)))?;
        for (r, l) in reports.iter_mut().zip(&self.labels) {
            r.label = Some(l.clone());
        }
        let problems: Vec<Diagnostic> = reports.iter().flat_map(|r| r.disagreements()).collect();
        if !problems.is_empty() {
            return Err(Error::new(problems, &self.scenario.name, &self.scenario.source));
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

/// Writes what `opq export --to TARGET` writes into the folder `dir` (created if
/// missing), for the scenario with `options`; returns the paths written. Files are
/// written as the command line writes them (each to a temporary name, then renamed);
/// a program that handles SIGINT itself calls [`crate::output::leave_signals_alone`]
/// first, or opq's clean-up of the temporary files ends the process on a signal.
pub fn export(scenario: &Scenario, options: &Options, target: ExportTarget, dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let req = crate::export::Request {
        objective: options.objective,
        thresholds: options.thresholds.clone(),
        variant: options.variant.clone(),
        files: (*scenario.files).clone(),
        max_dot_states: crate::export::MAX_DOT_STATES,
        limits: options.limits,
    };
    let (files, _) = crate::export::export(&scenario.source, target, &req).map_err(|d| scenario.error(d))?;
    std::fs::create_dir_all(dir).map_err(|e| {
        let d = Diagnostic::error(Code::Io, format!("cannot create {}: {e}", dir.display()))
            .help("check the path and its permissions");
        Error::new(vec![d], &scenario.name, "")
    })?;
    crate::export::write_files(dir, &files).map_err(|d| scenario.error(vec![d]))?;
    Ok(files.iter().map(|f| dir.join(&f.name)).collect())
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

    const POWER: &str = include_str!("../examples/power_plant.opq");

    #[test]
    fn a_cancelled_compile_stops_with_its_code() {
        let flag = Arc::new(AtomicBool::new(true));
        let s = Scenario::from_source(POWER, "power_plant.opq");
        let e = compile(&s, &Options::new().cancel(flag.clone())).expect_err("cancelled");
        assert!(e.is_cancelled(), "{e}");
        flag.store(false, Ordering::Relaxed);
        assert!(compile(&s, &Options::new().cancel(flag)).is_ok());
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
