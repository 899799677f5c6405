//! Exports for the tools users already trust: the product MDP in PRISM's
//! explicit format and Storm's DRN with the property that states opq's problem, the
//! scenario's MDP as a PRISM-language module and as explicit files opq imports back,
//! the induced Markov chain and the scheduler of a policy, Graphviz DOT of every
//! automaton, and the occupancy LP as MPS and CPLEX LP files.
//!
//! Like the pipeline, this module does no IO: [`export`] turns a source into named file
//! contents; the command line writes them with [`write_files`]. One file per format.

pub mod dot;
pub mod drn;
pub mod explicit;
pub mod ident;
pub mod lp_file;
pub mod mps;
pub mod prism;
pub mod prism_model;

use crate::diag::{Code, Diagnostic};
use crate::pipeline::{self, Built, Options};
use crate::syntax::ast::Objective;
use std::path::Path;

/// What to export (`opq export --to`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// The product MDP as PRISM explicit files, its property file, and the scenario's MDP
    /// as explicit files that `model prism` imports back.
    Prism,
    /// The scenario's MDP as a PRISM-language module.
    PrismModel,
    /// The product MDP in Storm's DRN format, with the same property file.
    Storm,
    /// The Markov chain a policy induces on the product, and the policy as a scheduler.
    PrismDtmc,
    /// Graphviz DOT of the task DFA, secret DFA, `A_H`, opaque DFA and product MDP.
    Dot,
    /// The occupancy LP (of the quotient) at one threshold, free MPS.
    Mps,
    /// The same LP in CPLEX LP format.
    Lp,
}

/// What the command line adds to the file.
#[derive(Clone, Debug, Default)]
pub struct Request {
    pub objective: Option<Objective>,
    pub thresholds: Option<Vec<f64>>,
    pub variant: Option<String>,
    /// Files the scenario imports (`model prism ...`), read by the caller.
    pub files: pipeline::Files,
    /// The largest graph `--to dot` draws (states of the product MDP).
    pub max_dot_states: usize,
    /// What the stages may build (`--max-states`).
    pub limits: crate::limit::Limits,
}

/// The default cap on a drawn graph: beyond a few thousand nodes no layout is readable.
pub const MAX_DOT_STATES: usize = 2000;

/// One output file: its name inside the target directory and its contents.
/// One exported file. Small files are text; the product-sized ones (a PRISM `.tra` of
/// a million-state product is gigabytes) are written as they are made, from data they
/// own, so that they never sit in memory whole.
pub struct OutFile {
    pub name: String,
    body: Body,
}

/// Writes a file's text into a sink; a failed write is kept by the sink (see [`Sink`]).
type Make = Box<dyn Fn(&mut dyn std::fmt::Write) + Send + Sync>;

enum Body {
    Text(String),
    Made(Make),
}

impl OutFile {
    fn new(name: impl Into<String>, text: String) -> Self {
        OutFile { name: name.into(), body: Body::Text(text) }
    }

    /// A file written by `make` as it goes.
    fn made(name: impl Into<String>, make: impl Fn(&mut dyn std::fmt::Write) + Send + Sync + 'static) -> Self {
        OutFile { name: name.into(), body: Body::Made(Box::new(make)) }
    }

    /// Writes the file into `w`; the first failed write is the error.
    pub fn write_to(&self, w: &mut dyn std::io::Write) -> std::io::Result<()> {
        match &self.body {
            Body::Text(t) => w.write_all(t.as_bytes()),
            Body::Made(make) => {
                let mut sink = Sink { w, error: None };
                make(&mut sink);
                sink.error.map_or(Ok(()), Err)
            }
        }
    }

    /// The whole text (for tests and small files).
    pub fn text(&self) -> String {
        match &self.body {
            Body::Text(t) => t.clone(),
            Body::Made(make) => {
                let mut t = String::new();
                make(&mut t);
                t
            }
        }
    }
}

impl std::fmt::Debug for OutFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("OutFile").field("name", &self.name).finish_non_exhaustive()
    }
}

/// Text into an `io::Write`: the writers format with `fmt::Write`, and the first I/O
/// error is kept here (every later write fails at once), for [`OutFile::write_to`].
struct Sink<'a> {
    w: &'a mut dyn std::io::Write,
    error: Option<std::io::Error>,
}

impl std::fmt::Write for Sink<'_> {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        if self.error.is_some() {
            return Err(std::fmt::Error);
        }
        self.w.write_all(s.as_bytes()).map_err(|e| {
            self.error = Some(e);
            std::fmt::Error
        })
    }
}

/// Builds the requested files. Errors are diagnostics of the scenario or of the request.
pub fn export(source: &str, target: Target, req: &Request) -> Result<(Vec<OutFile>, Vec<Diagnostic>), Vec<Diagnostic>> {
    let (built, mut warnings) = pipeline::build_with(source, req.variant.as_deref(), &req.files, req.limits)?;
    let per_state = || {
        if built.mdp.noisy {
            return Diagnostic::error(
                Code::Export,
                "the observations are noisy: entering a state emits one of several symbols, and the model files hold one class per state",
            )
            .help("the product files carry the noise in their probabilities (`--to prism`, `--to storm`); `--to prism-model` writes the MDP with the noise of each state as comments");
        }
        Diagnostic::error(
            Code::Export,
            "this observer's observation of a move is not the class of the state it enters, which the model files need",
        )
        .help("export the product instead (`--to prism` writes it, and `--to storm`); its observations are already folded into the opaque DFA")
    };
    let files = match target {
        Target::Prism => {
            let objective = objective(&built, req)?;
            let ts = thresholds(&built, req)?;
            let mut files = prism::product_files(&built, "product");
            files.push(OutFile::new("product.props", prism::properties(objective, &ts, &built.checked.name)));
            match prism::model_files(&built, "model") {
                Some(m) => files.extend(m),
                None => {
                    let mut d = per_state();
                    d.severity = crate::diag::Severity::Warning;
                    d.message = format!("model.* not written: {}", d.message);
                    warnings.push(d);
                }
            }
            files
        }
        Target::Storm => {
            let objective = objective(&built, req)?;
            let ts = thresholds(&built, req)?;
            vec![
                drn::product(&built),
                OutFile::new("product.props", prism::properties(objective, &ts, &built.checked.name)),
            ]
        }
        Target::PrismModel => {
            vec![OutFile::new("model.prism", prism_model::module(&built).ok_or_else(|| vec![per_state()])?)]
        }
        Target::Dot => dot::all(&built, req.max_dot_states.max(1))?,
        Target::Mps | Target::Lp => {
            let objective = objective(&built, req)?;
            let eps = one_threshold(&built, req, &mut warnings)?;
            let bq = pipeline::bisimulation(source, &built.product, req.limits, &crate::control::Cancel::never())?;
            let lp = mps::QuotientLp::new(&built, &bq, objective, eps);
            if target == Target::Mps {
                vec![OutFile::made("occupancy.mps", move |s| mps::write(&lp, s))]
            } else {
                vec![OutFile::made("occupancy.lp", move |s| lp_file::write(&lp, s))]
            }
        }
        Target::PrismDtmc => {
            let objective = objective(&built, req)?;
            let eps = one_threshold(&built, req, &mut warnings)?;
            drop(built);
            let opts = Options {
                objective: Some(objective),
                thresholds: Some(vec![eps]),
                variant: req.variant.clone(),
                limits: req.limits,
                ..Options::default()
            };
            let (compiled, _) = pipeline::compile_with(source, &opts, &req.files)?;
            prism::dtmc_files(&compiled, &compiled.results[0])
        }
    };
    Ok((files, warnings))
}

fn objective(built: &Built, req: &Request) -> Result<Objective, Vec<Diagnostic>> {
    req.objective.or(built.checked.objective).ok_or_else(|| {
        vec![
            Diagnostic::error(Code::Objective, "no objective: the file gives none and neither does the command line")
                .help("add `objective opacity` (or `transparency`) to the file, or pass `--objective opacity`"),
        ]
    })
}

fn thresholds(built: &Built, req: &Request) -> Result<Vec<f64>, Vec<Diagnostic>> {
    let ts = req.thresholds.clone().unwrap_or_else(|| built.checked.thresholds.clone());
    if ts.is_empty() {
        return Err(vec![
            Diagnostic::error(
                Code::Threshold,
                "no task threshold: the file gives none and neither does the command line",
            )
            .help("add `thresholds 0.5` to the file, or pass `--threshold 0.5`"),
        ]);
    }
    if let Some(t) = ts.iter().find(|t| !(0.0..=1.0).contains(*t)) {
        return Err(vec![
            Diagnostic::error(
                Code::ProbabilityRange,
                format!("threshold {} is outside [0, 1]", crate::check::fmt_num(*t)),
            )
            .help("a threshold is a probability, from 0 to 1"),
        ]);
    }
    Ok(ts)
}

/// The LP and the induced chain are written for one threshold: the one given, or the
/// file's first, which a warning then names.
fn one_threshold(built: &Built, req: &Request, warnings: &mut Vec<Diagnostic>) -> Result<f64, Vec<Diagnostic>> {
    match thresholds(built, req)?.as_slice() {
        [one] => Ok(*one),
        [first, rest @ ..] if req.thresholds.is_none() => {
            let mut d = Diagnostic::warning(
                Code::Export,
                format!(
                    "this export is for one threshold: it uses the file's first, {}, of {}",
                    crate::check::fmt_num(*first),
                    rest.len() + 1
                ),
            )
            .help("pick another with `--threshold EPS`");
            if let Some(sp) = built.checked.threshold_spans.first() {
                d = d.at(*sp, "this threshold");
            }
            warnings.push(d);
            Ok(*first)
        }
        many => Err(vec![
            Diagnostic::error(Code::Export, format!("this export is for one threshold, and {} are given", many.len()))
                .help("pick one with `--threshold EPS`"),
        ]),
    }
}

/// Writes the exported files into `dir`, all or none (see [`crate::output::write_into`]):
/// every write of `opq export` goes through here.
pub fn write_files(dir: &Path, files: &[OutFile]) -> Result<(), Diagnostic> {
    let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
    crate::output::write_into(dir, &names, |i, w| files[i].write_to(w))
}

/// Shortest decimal that reads back as the same `f64` (what every reader parses).
pub(crate) fn num(x: f64) -> String {
    let s = format!("{x:?}");
    s.strip_suffix(".0").map(str::to_string).unwrap_or(s)
}
