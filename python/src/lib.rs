//! The native half of the `opq` Python package (`opq._opq`): thin wrappers of
//! [`opq::api`]. The Python half (`opq/__init__.py`) gives them their public names,
//! keyword arguments and pandas and notebook conveniences.
//!
//! A compile runs on a thread of its own while the calling thread waits without the
//! GIL, waking every [`POLL`] to run the progress callback and Python's signal handlers:
//! Ctrl-C raises `KeyboardInterrupt` at once and tells the compile to stop at its next
//! stage.

use opq::api::{self, Code, Diagnostic, Style};
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::Duration;

create_exception!(opq, OpqError, PyException, "An opq diagnostic: bad input, a limit, a failed check.");

/// How often a waiting compile runs the signal handlers and the progress callback.
const POLL: Duration = Duration::from_millis(20);

/// The stack of the compile thread: the command line runs on a big stack too, a second
/// line of defence behind the parser's nesting limits.
const STACK: usize = 256 << 20;

/// The exception for an [`api::Error`], its attributes filled in.
fn error(py: Python<'_>, e: &api::Error) -> PyErr {
    let report = e.render(Style::PLAIN);
    let err = OpqError::new_err(report.trim_end().to_string());
    let value = err.value(py);
    let (line, column) = e.location().unzip();
    let set = || -> PyResult<()> {
        value.setattr("code", e.code().as_str())?;
        value.setattr("message", e.message())?;
        value.setattr("line", line)?;
        value.setattr("column", column)?;
        value.setattr("report", report.as_str())?;
        value.setattr("file", e.file_name())?;
        let all = PyList::empty(py);
        for d in e.diagnostics() {
            all.append(diagnostic(py, d, Some(e.source()))?)?;
        }
        value.setattr("diagnostics", all)?;
        Ok(())
    };
    match set() {
        Ok(()) => err,
        Err(other) => other,
    }
}

/// A diagnostic as a dict: code, severity, message, help, line and column.
fn diagnostic<'py>(py: Python<'py>, d: &Diagnostic, source: Option<&str>) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("code", d.code.as_str())?;
    out.set_item("severity", if d.is_error() { "error" } else { "warning" })?;
    out.set_item("message", &d.message)?;
    out.set_item("help", d.help.as_deref())?;
    let at = match (source, &d.primary) {
        (Some(s), Some((span, _))) => Some(api::line_column(s, span.start)),
        _ => None,
    };
    out.set_item("line", at.map(|a| a.0))?;
    out.set_item("column", at.map(|a| a.1))?;
    Ok(out)
}

/// A scenario loaded from a file or from text.
#[pyclass(module = "opq", frozen)]
struct Scenario {
    inner: api::Scenario,
}

#[pymethods]
impl Scenario {
    /// The file name diagnostics use.
    #[getter]
    fn name(&self) -> &str {
        self.inner.name()
    }

    /// The scenario's text.
    #[getter]
    fn source(&self) -> &str {
        self.inner.source()
    }

    /// The names of the scenario's variants, in the order declared.
    fn variants(&self, py: Python<'_>) -> PyResult<Vec<String>> {
        self.inner.variants().map_err(|e| error(py, &e))
    }

    /// Checks the scenario (or one variant): its warnings, or OpqError.
    #[pyo3(signature = (variant=None))]
    fn check<'py>(&self, py: Python<'py>, variant: Option<&str>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let warnings = self.inner.check(variant).map_err(|e| error(py, &e))?;
        warnings.iter().map(|d| diagnostic(py, d, Some(self.inner.source()))).collect()
    }

    fn __repr__(&self) -> String {
        format!("<opq.Scenario {:?}>", self.inner.name())
    }
}

/// Reads a scenario file (within the input size limit, with the files it imports).
#[pyfunction]
fn load_file(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Scenario> {
    let inner = py.detach(|| api::Scenario::from_file(&path));
    inner.map(|inner| Scenario { inner }).map_err(|e| error(py, &e))
}

/// A scenario given as text; `name` is what diagnostics call it.
#[pyfunction]
#[pyo3(signature = (source, name="<string>"))]
fn load_source(source: String, name: &str) -> Scenario {
    Scenario { inner: api::Scenario::from_source(source, name) }
}

fn objective_of(name: Option<&str>) -> PyResult<Option<api::Objective>> {
    name.map(|n| {
        api::objective_named(n)
            .ok_or_else(|| PyValueError::new_err(format!("objective must be 'opacity' or 'transparency', not {n:?}")))
    })
    .transpose()
}

fn solver_of(name: &str) -> PyResult<api::Solver> {
    api::solver_named(name)
        .ok_or_else(|| PyValueError::new_err(format!("solver must be 'policy-iteration' or 'clarabel', not {name:?}")))
}

fn options(
    thresholds: Option<Vec<f64>>,
    objective: Option<&str>,
    variant: Option<String>,
    solver: &str,
    max_states: Option<usize>,
) -> PyResult<api::Options> {
    let mut o = api::Options {
        thresholds,
        objective: objective_of(objective)?,
        variant,
        solver: solver_of(solver)?,
        ..api::Options::default()
    };
    if let Some(n) = max_states {
        o = o.max_states(n);
    }
    Ok(o)
}

enum Message {
    Progress(String),
    Done(Box<Result<api::Compilation, api::Error>>),
}

/// Compiles on a thread of its own; see the module's documentation.
#[pyfunction]
#[pyo3(signature = (scenario, thresholds=None, objective=None, variant=None, solver="policy-iteration", max_states=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn compile(
    py: Python<'_>,
    scenario: &Scenario,
    thresholds: Option<Vec<f64>>,
    objective: Option<&str>,
    variant: Option<String>,
    solver: &str,
    max_states: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Compilation> {
    let cancel = Arc::new(AtomicBool::new(false));
    let mut opts = options(thresholds, objective, variant, solver, max_states)?.cancel(cancel.clone());
    let (tx, rx) = mpsc::channel::<Message>();
    if progress.is_some() {
        let tx = tx.clone();
        opts = opts.progress(move |m| {
            let _ = tx.send(Message::Progress(m.to_string()));
        });
    }
    let s = scenario.inner.clone();
    let worker = std::thread::Builder::new()
        .name("opq-compile".into())
        .stack_size(STACK)
        .spawn(move || {
            let r = api::compile(&s, &opts);
            let _ = tx.send(Message::Done(Box::new(r)));
        })
        .map_err(|e| PyRuntimeError::new_err(format!("cannot start the compile thread: {e}")))?;
    // Whatever stops the wait (Ctrl-C, a failing callback) stops the compile too.
    let stop = |e: PyErr| {
        cancel.store(true, Ordering::Relaxed);
        e
    };
    // Waited on without the GIL: a `Receiver` is not `Sync`, a `Mutex` of one is.
    let rx = std::sync::Mutex::new(rx);
    let next = || rx.lock().map_err(|_| mpsc::RecvTimeoutError::Disconnected)?.recv_timeout(POLL);
    loop {
        match py.detach(next) {
            Ok(Message::Progress(m)) => {
                if let Some(p) = &progress {
                    p.call1(py, (m,)).map_err(stop)?;
                }
            }
            Ok(Message::Done(r)) => {
                let _ = py.detach(|| worker.join());
                return match *r {
                    Ok(inner) => Ok(Compilation { inner }),
                    Err(e) => Err(error(py, &e)),
                };
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => {
                return Err(PyRuntimeError::new_err("the compile thread ended without a result (a bug in opq)"));
            }
        }
        py.check_signals().map_err(stop)?;
    }
}

/// Writes what `opq export --to TARGET` writes into `directory`; returns the paths.
#[pyfunction]
#[pyo3(signature = (scenario, to, directory, thresholds=None, objective=None, variant=None, max_states=None))]
#[allow(clippy::too_many_arguments)]
fn export(
    py: Python<'_>,
    scenario: &Scenario,
    to: &str,
    directory: std::path::PathBuf,
    thresholds: Option<Vec<f64>>,
    objective: Option<&str>,
    variant: Option<String>,
    max_states: Option<usize>,
) -> PyResult<Vec<std::path::PathBuf>> {
    let target = api::export_target(to).ok_or_else(|| {
        PyValueError::new_err(format!(
            "export target must be one of prism, prism-model, storm, prism-dtmc, dot, mps, lp; not {to:?}"
        ))
    })?;
    let opts = options(thresholds, objective, variant, "policy-iteration", max_states)?;
    let s = &scenario.inner;
    py.detach(|| api::export(s, &opts, target, &directory)).map_err(|e| error(py, &e))
}

/// A compiled scenario: the verified result of every threshold.
#[pyclass(module = "opq", frozen)]
struct Compilation {
    inner: api::Compilation,
}

fn pairs<'py>(py: Python<'py>, actions: &[(String, f64)]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (a, p) in actions {
        d.set_item(a, p)?;
    }
    Ok(d)
}

#[pymethods]
impl Compilation {
    #[getter]
    fn scenario(&self) -> &str {
        self.inner.scenario()
    }

    #[getter]
    fn objective(&self) -> &'static str {
        self.inner.objective().as_str()
    }

    #[getter]
    fn thresholds(&self) -> Vec<f64> {
        self.inner.thresholds()
    }

    #[getter]
    fn threshold_labels(&self) -> Vec<String> {
        self.inner.threshold_labels().to_vec()
    }

    #[getter]
    fn values(&self) -> Vec<f64> {
        self.inner.values()
    }

    #[getter]
    fn task_probabilities(&self) -> Vec<f64> {
        self.inner.task_probabilities()
    }

    #[getter]
    fn max_task_probability(&self) -> f64 {
        self.inner.max_task_probability()
    }

    #[getter]
    fn noise<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner.noise().iter().map(|n| noise_source(py, n)).collect()
    }

    #[getter]
    fn sizes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.stats();
        let d = PyDict::new(py);
        d.set_item("mdp_states", s.mdp_states)?;
        d.set_item("task_dfa_states", s.task_dfa_states)?;
        d.set_item("secret_dfa_states", s.secret_dfa_states)?;
        d.set_item("opaque_dfa_states", s.opaque_dfa_states)?;
        d.set_item("product_states", s.product_states)?;
        d.set_item("quotient_states", self.inner.quotient_states())?;
        d.set_item("lp_variables", s.lp_variables)?;
        d.set_item("lp_constraints", s.lp_constraints)?;
        d.set_item("solver", s.solver)?;
        Ok(d)
    }

    #[getter]
    fn timings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.inner.timings();
        let d = PyDict::new(py);
        for (k, v) in [
            ("parse", t.parse),
            ("automata", t.automata),
            ("opaque", t.opaque),
            ("product", t.product),
            ("lp", t.lp),
            ("total", t.total),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    #[getter]
    fn warnings<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let src = self.inner.scenario_source();
        self.inner.warnings().iter().map(|d| diagnostic(py, d, Some(src))).collect()
    }

    fn index_of(&self, threshold: f64) -> Option<usize> {
        self.inner.index_of(threshold)
    }

    fn policy<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let rows = self.inner.policy(index).map_err(|e| error(py, &e))?;
        rows.iter()
            .map(|r| {
                let d = PyDict::new(py);
                d.set_item("mdp_state", &r.mdp_state)?;
                d.set_item("occupancy", r.occupancy)?;
                d.set_item("actions", pairs(py, &r.actions)?)?;
                d.set_item("memory_dependent", r.memory_dependent)?;
                Ok(d)
            })
            .collect()
    }

    fn policy_memory<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let rows = py.detach(|| self.inner.policy_memory(index)).map_err(|e| error(py, &e))?;
        rows.iter()
            .map(|r| {
                let d = PyDict::new(py);
                d.set_item("mdp_state", &r.mdp_state)?;
                d.set_item("task_state", r.task_state)?;
                d.set_item("opaque_state", r.opaque_state)?;
                d.set_item("occupancy", r.occupancy)?;
                d.set_item("actions", pairs(py, &r.actions)?)?;
                d.set_item("task_done", r.task_done)?;
                d.set_item("task", &r.task)?;
                d.set_item("observer_secret", &r.observer_secret)?;
                d.set_item("robot_in", &r.robot_in)?;
                Ok(d)
            })
            .collect()
    }

    #[pyo3(signature = (timings=false))]
    fn json(&self, py: Python<'_>, timings: bool) -> String {
        py.detach(|| self.inner.json(timings))
    }

    #[pyo3(signature = (full=false))]
    fn table(&self, py: Python<'_>, full: bool) -> String {
        py.detach(|| self.inner.table(full))
    }

    fn csv(&self, py: Python<'_>) -> String {
        py.detach(|| self.inner.csv())
    }

    fn frontier<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = py.detach(|| self.inner.frontier()).map_err(|e| error(py, &e))?;
        let d = PyDict::new(py);
        d.set_item("scenario", &c.scenario)?;
        d.set_item("objective", c.objective)?;
        d.set_item("max_task_probability", c.max_task_probability)?;
        let points = PyList::empty(py);
        for p in &c.breakpoints {
            let x = PyDict::new(py);
            x.set_item("task_probability", p.task_probability)?;
            x.set_item("value", p.value)?;
            x.set_item("lambda_lo", p.lambda_lo)?;
            x.set_item("lambda_hi", p.lambda_hi)?;
            points.append(x)?;
        }
        d.set_item("breakpoints", points)?;
        let marks = PyList::empty(py);
        for m in &c.thresholds {
            let x = PyDict::new(py);
            x.set_item("threshold", m.threshold)?;
            x.set_item("text", &m.text)?;
            x.set_item("value", m.value)?;
            marks.append(x)?;
        }
        d.set_item("thresholds", marks)?;
        d.set_item("svg", opq::report::frontier::svg(&c))?;
        Ok(d)
    }

    fn render_svg(&self, py: Python<'_>, index: usize) -> PyResult<String> {
        py.detach(|| self.inner.render_svg(index)).map_err(|e| error(py, &e))
    }

    fn render_png<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyBytes>> {
        let png = py.detach(|| self.inner.render_png(index)).map_err(|e| error(py, &e))?;
        Ok(PyBytes::new(py, &png))
    }

    fn render_dot(&self, py: Python<'_>, index: usize) -> PyResult<String> {
        self.inner.render_dot(index).map_err(|e| error(py, &e))
    }

    fn simulate<'py>(&self, py: Python<'py>, runs: u64, seed: u64) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let reports = py.detach(|| self.inner.simulate(runs, seed)).map_err(|e| error(py, &e))?;
        reports
            .iter()
            .map(|r| {
                let d = PyDict::new(py);
                d.set_item("threshold", r.threshold)?;
                d.set_item("runs", r.outcome.runs)?;
                d.set_item("seed", r.seed)?;
                d.set_item("value", r.value.value())?;
                d.set_item("value_ci95", r.value.ci95())?;
                d.set_item("computed_value", r.lp_value)?;
                d.set_item("task_probability", r.task.value())?;
                d.set_item("task_probability_ci95", r.task.ci95())?;
                d.set_item("computed_task_probability", r.lp_task_probability)?;
                Ok(d)
            })
            .collect()
    }

    #[pyo3(signature = (policy_json, name="<policy>"))]
    fn evaluate<'py>(&self, py: Python<'py>, policy_json: &str, name: &str) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let all = py.detach(|| self.inner.evaluate(policy_json, name)).map_err(|e| error(py, &e))?;
        all.iter()
            .map(|e| {
                let d = evaluation(py, &e.evaluation)?;
                d.set_item("threshold", e.threshold)?;
                Ok(d)
            })
            .collect()
    }

    fn evaluate_uniform<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = py.detach(|| self.inner.evaluate_uniform()).map_err(|e| error(py, &e))?;
        evaluation(py, &e)
    }

    fn __repr__(&self) -> String {
        format!("<opq.Result {} ({} thresholds)>", self.inner.scenario(), self.inner.thresholds().len())
    }
}

/// A noisy sensor, camera or state as a dict with the keys of the JSON's `noise`.
fn noise_source<'py>(py: Python<'py>, n: &api::NoiseSource) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match n {
        api::NoiseSource::Sensor { name, miss, false_alarm } | api::NoiseSource::Drone { name, miss, false_alarm } => {
            let kind = if matches!(n, api::NoiseSource::Sensor { .. }) { "sensor" } else { "drone" };
            d.set_item("kind", kind)?;
            d.set_item("name", name)?;
            d.set_item("miss", miss)?;
            d.set_item("false_alarm", false_alarm)?;
        }
        api::NoiseSource::State { name, emits } => {
            d.set_item("kind", "state")?;
            d.set_item("name", name)?;
            let list = PyList::empty(py);
            for e in emits {
                let x = PyDict::new(py);
                x.set_item("class", &e.class)?;
                x.set_item("states", &e.states)?;
                x.set_item("silent", e.silent)?;
                x.set_item("probability", e.probability)?;
                list.append(x)?;
            }
            d.set_item("emits", list)?;
        }
    }
    Ok(d)
}

fn evaluation<'py>(py: Python<'py>, e: &api::Evaluation) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("opacity", e.opacity)?;
    d.set_item("transparency", e.transparency)?;
    d.set_item("task_probability", e.task_probability)?;
    Ok(d)
}

/// Every diagnostic code, with its explanation.
#[pyfunction]
fn codes() -> Vec<(&'static str, &'static str)> {
    Code::ALL.iter().map(|c| (c.as_str(), c.explain())).collect()
}

/// The native half of opq's Python package; import `opq` instead.
#[pymodule]
mod _opq {
    #[pymodule_export]
    use super::{Compilation, OpqError, Scenario, codes, compile, export, load_file, load_source};

    #[pymodule_init]
    fn init(m: &pyo3::Bound<'_, pyo3::types::PyModule>) -> pyo3::PyResult<()> {
        use pyo3::types::PyModuleMethods;
        // Python owns the process's signals: Ctrl-C must raise KeyboardInterrupt, not
        // end the interpreter after opq's clean-up of temporary files.
        opq::output::leave_signals_alone();
        m.add("__version__", env!("CARGO_PKG_VERSION"))
    }
}
