//! The compiler driver: source text to checked, verified policies, stage by stage.
//! The core does no IO: it takes the source as a string and returns values; the CLI
//! and the language server do the reading and printing.

use crate::check::{self, Checked};
use crate::control::{Cancel, Progress};
use crate::diag::{Code, Diagnostic, Span};
use crate::limit::{Exceeded, Limits};
use crate::lp::{self, Goal, Lp, LpError, Solver, TOLERANCE};
use crate::ltlf::{self, LtlfDfa};
use crate::model::{self, Mdp};
use crate::opacity::{self, OpaqueDfa};
use crate::policy::{self, Policy};
use crate::product::{self, ProductMdp};
use crate::syntax::{self, ast::Objective};
use std::time::Instant;

/// Command-line overrides of what the file says, and what the caller attaches.
#[derive(Clone, Debug, Default)]
pub struct Options {
    pub objective: Option<Objective>,
    pub thresholds: Option<Vec<f64>>,
    pub variant: Option<String>,
    /// The algorithm for the occupancy LP.
    pub solver: Solver,
    /// The size limits (`--max-states`).
    pub limits: Limits,
    /// Told the stage about to run and its size, and how far a long solve is (the CLI
    /// shows it on a terminal); the core itself prints nothing.
    pub progress: Option<Progress>,
    /// Asked between stages and inside the LP's loops: once it says so the compile
    /// stops with `opq::cancelled`.
    pub cancel: Cancel,
}

impl Options {
    /// What the command line supplies in place of the file.
    pub fn supplied(&self) -> Supplied {
        Supplied { objective: self.objective.is_some(), thresholds: self.thresholds.is_some() }
    }
}

/// The `opq::cancelled` error of a compile stopped between two stages.
pub fn cancelled() -> Vec<Diagnostic> {
    vec![
        Diagnostic::error(Code::Cancelled, "the compile was cancelled")
            .help("the caller stopped the compile before it finished; nothing was returned"),
    ]
}

/// The `opq::cancelled` error of a compile stopped inside a stage: `while` says which
/// (`solving the occupancy LP`).
pub fn cancelled_while(what: &str) -> Vec<Diagnostic> {
    vec![
        Diagnostic::error(Code::Cancelled, format!("the compile was cancelled while {what}"))
            .help("the caller stopped the compile before it finished; nothing was returned"),
    ]
}

/// The hooks a compile reports to.
#[derive(Clone, Copy)]
struct Hooks<'a> {
    progress: Option<&'a Progress>,
    cancel: &'a Cancel,
}

impl<'a> Hooks<'a> {
    fn of(opts: &'a Options) -> Hooks<'a> {
        Hooks { progress: opts.progress.as_ref(), cancel: &opts.cancel }
    }

    /// Tells the hook the stage about to run, then stops if the caller asked to.
    fn note(&self, stage: impl FnOnce() -> String) -> Result<(), Vec<Diagnostic>> {
        if let Some(p) = self.progress {
            p.tell(&stage());
        }
        self.check()
    }

    /// `opq::cancelled` once the caller asked to stop.
    fn check(&self) -> Result<(), Vec<Diagnostic>> {
        if self.cancel.requested() { Err(cancelled()) } else { Ok(()) }
    }
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Stats {
    pub mdp_states: usize,
    pub task_dfa_states: usize,
    pub secret_dfa_states: usize,
    pub opaque_dfa_states: usize,
    pub product_states: usize,
    pub lp_variables: usize,
    pub lp_constraints: usize,
    /// The LP's solver (`policy-iteration` or `clarabel`).
    pub solver: &'static str,
}

#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Timings {
    pub parse: f64,
    pub automata: f64,
    pub opaque: f64,
    pub product: f64,
    pub lp: f64,
    pub total: f64,
}

/// One threshold's verified result.
#[derive(Clone, Debug)]
pub struct ThresholdResult {
    pub threshold: f64,
    /// `PH` for `opacity`, `PT = 1 − PH` for `transparency`.
    pub value: f64,
    pub task_probability: f64,
    pub policy: Policy,
}

/// Everything a front end needs to print the result.
pub struct Compiled {
    pub scenario: String,
    pub objective: Objective,
    pub stats: Stats,
    pub timings: Timings,
    pub max_task_probability: f64,
    pub results: Vec<ThresholdResult>,
    pub mdp: Mdp,
    pub task: LtlfDfa,
    pub secret: LtlfDfa,
    pub opaque: OpaqueDfa,
    pub product: ProductMdp,
    pub start_name: String,
    pub stop_name: String,
    /// States of the bisimulation quotient on which the LP was solved.
    pub quotient_states: usize,
    /// The checked scenario (formulas as written, for independent judges).
    pub checked: Checked,
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// Parses and checks a source, without lowering (what `opq check` and the LSP run).
/// Besides the checker's diagnostics it compiles both formulas, so that a formula too
/// large for its automaton is an error here and an unsatisfiable secret or a certain
/// task is a warning.
pub fn front_end(source: &str, variant: Option<&str>) -> (Option<Checked>, Vec<Diagnostic>) {
    front_end_with(source, variant, &Files::default())
}

/// The text of the files a scenario imports (`model prism ...`), read by the caller.
pub use crate::check::Files;

/// [`front_end`] with the files the scenario imports.
pub fn front_end_with(source: &str, variant: Option<&str>, files: &Files) -> (Option<Checked>, Vec<Diagnostic>) {
    front_end_for(source, variant, files, check::Supplied::BOTH)
}

pub use crate::check::Supplied;

/// [`front_end_with`] for a compile: an objective and thresholds neither declared nor
/// `supplied` on the command line are errors, with the others (what `opq check` and the
/// editor run, and `compile` before it builds anything).
pub fn front_end_for(
    source: &str,
    variant: Option<&str>,
    files: &Files,
    supplied: Supplied,
) -> (Option<Checked>, Vec<Diagnostic>) {
    let (checked, mut diags) = match syntax::parse(source) {
        Ok(ast) => check::check_for(&ast, variant, files, supplied),
        Err(d) => return (None, vec![d]),
    };
    let Some(checked) = checked else {
        return (None, diags);
    };
    let ok = formula_warnings(&checked, &mut diags);
    crate::diag::sort(&mut diags);
    (ok.then_some(checked), diags)
}

/// The propositions that hold in each state of the model: an explicit state's name and
/// labels, an open grid cell's regions and `alarm`.
fn state_labels(checked: &Checked) -> Vec<Vec<&str>> {
    match &checked.model {
        check::ModelSpec::Explicit(e) => (0..e.states.len() as u32)
            .map(|s| {
                let mut v = vec![e.states[s as usize].as_str()];
                v.extend(e.labels.iter().filter(|(_, m)| m.contains(&s)).map(|(l, _)| l.as_str()));
                v
            })
            .collect(),
        check::ModelSpec::Grid(g) => (0..g.cells())
            .filter(|&c| !g.wall[c as usize])
            .map(|c| {
                let mut v: Vec<&str> =
                    g.regions.iter().filter(|(_, cs)| cs.binary_search(&c).is_ok()).map(|(r, _)| r.as_str()).collect();
                if g.alarm[c as usize] {
                    v.push(check::grid::ALARM);
                }
                v
            })
            .collect(),
    }
}

/// The DFA states reached after reading one or more letters of `letters`.
fn reached_after_a_letter(dfa: &crate::automata::Dfa, letters: &[u32]) -> Vec<bool> {
    let mut seen = vec![false; dfa.n_states()];
    let mut stack: Vec<u32> = letters.iter().map(|&l| dfa.next(dfa.initial, l)).collect();
    while let Some(q) = stack.pop() {
        if std::mem::replace(&mut seen[q as usize], true) {
            continue;
        }
        stack.extend(letters.iter().map(|&l| dfa.next(q, l)).filter(|&r| !seen[r as usize]));
    }
    seen
}

/// Compiles the task and the secret, reading only the letters some state can produce
/// (an over-approximation of the plays, so both warnings are sound). Returns false
/// after reporting a formula that cannot be compiled.
fn formula_warnings(checked: &Checked, diags: &mut Vec<Diagnostic>) -> bool {
    let labels = state_labels(checked);
    let mut ok = true;
    for (f, is_task) in [(&checked.task, true), (&checked.secret, false)] {
        let dfa = match ltlf::compile(f) {
            Ok(d) => d,
            Err(d) => {
                diags.push(d);
                ok = false;
                continue;
            }
        };
        let mut letters: Vec<u32> = labels
            .iter()
            .map(|l| {
                dfa.aps.iter().enumerate().filter(|(_, a)| l.contains(&a.as_str())).fold(0, |acc, (j, _)| acc | 1 << j)
            })
            .collect();
        letters.sort_unstable();
        letters.dedup();
        let reached = reached_after_a_letter(&dfa.dfa, &letters);
        let accepting = |q: usize| dfa.dfa.accepting[q];
        if is_task && reached.iter().any(|&r| r) && (0..reached.len()).all(|q| !reached[q] || accepting(q)) {
            diags.push(
                Diagnostic::warning(Code::CertainTask, "every play satisfies the task")
                    .at(f.span, "holds on every trace")
                    .help("every policy meets every threshold, so the thresholds constrain nothing; check the formula"),
            );
        }
        if !is_task && !(0..reached.len()).any(|q| reached[q] && accepting(q)) {
            diags.push(
                Diagnostic::warning(Code::UnsatisfiableSecret, "no play can satisfy the secret")
                    .at(f.span, "holds on no trace of this model")
                    .help(
                        "the secret then has probability 0 under every policy: opacity is 0 and transparency 1; check the formula against the propositions of each state",
                    ),
            );
        }
    }
    ok
}

/// The built automata and product of a scenario, before any LP.
pub struct Built {
    pub checked: Checked,
    pub mdp: Mdp,
    pub task: LtlfDfa,
    pub secret: LtlfDfa,
    pub opaque: OpaqueDfa,
    pub product: ProductMdp,
    pub timings: Timings,
}

/// Runs every stage up to the product MDP, within the default size limits.
pub fn build(source: &str, variant: Option<&str>) -> Result<(Built, Vec<Diagnostic>), Vec<Diagnostic>> {
    build_within(source, variant, Limits::default())
}

/// Runs every stage up to the product MDP, refusing with `opq::limit` what would pass
/// `limits`.
pub fn build_within(
    source: &str,
    variant: Option<&str>,
    limits: Limits,
) -> Result<(Built, Vec<Diagnostic>), Vec<Diagnostic>> {
    build_with(source, variant, &Files::default(), limits)
}

/// [`build_within`] with the files the scenario imports.
pub fn build_with(
    source: &str,
    variant: Option<&str>,
    files: &Files,
    limits: Limits,
) -> Result<(Built, Vec<Diagnostic>), Vec<Diagnostic>> {
    let t0 = Instant::now();
    let (checked, warnings) = front_end_with(source, variant, files);
    let Some(checked) = checked else {
        return Err(warnings);
    };
    build_checked(source, checked, warnings, limits, Hooks { progress: None, cancel: &Cancel::never() }, None, t0)
}

/// The declarations of `source` (top level) whose keyword is one of `keywords`, with a
/// label each: what a size limit points at.
fn drivers(source: &str, keywords: &[&str]) -> Vec<(Span, String)> {
    let Ok(ast) = syntax::parse(source) else { return Vec::new() };
    ast.decls
        .iter()
        .filter_map(|d| {
            let kw = &source[d.keyword.start..d.keyword.end];
            keywords.contains(&kw).then(|| {
                let label = match kw {
                    "grid" | "states" => "the model's states",
                    "drone" => "multiplies the states by its route positions",
                    "sensor" => "its readings are observation letters",
                    "secret" => "the secret's automaton",
                    "task" => "the task's automaton",
                    _ => "drives the size",
                };
                (d.span, label.to_string())
            })
        })
        .collect()
}

fn refuse(source: &str, e: Exceeded, keywords: &[&str], limits: Limits) -> Vec<Diagnostic> {
    vec![e.diagnostic(&drivers(source, keywords), limits)]
}

/// The declarations that drive the product's size, and with it the LP's.
const PRODUCT_DRIVERS: &[&str] = &["grid", "states", "sensor", "drone", "task", "secret"];

/// The bisimulation quotient of `source`'s product, or the limit it passed (its tables
/// are allocated fallibly) as a diagnostic; `opq::cancelled` once `cancel` says so
/// (asked before each batch of splits).
pub fn bisimulation(
    source: &str,
    product: &ProductMdp,
    limits: Limits,
    cancel: &Cancel,
) -> Result<product::bisim::Quotient, Vec<Diagnostic>> {
    match product::bisim::quotient_cancellable(product, cancel) {
        Ok(Some(q)) => Ok(q),
        Ok(None) => Err(cancelled_while("computing the bisimulation quotient")),
        Err(e) => Err(refuse(source, e, PRODUCT_DRIVERS, limits)),
    }
}

/// An LP that failed as a diagnostic: a limit points at what drives the LP's size.
pub fn lp_error(source: &str, context: &str, e: LpError, limits: Limits) -> Vec<Diagnostic> {
    match e {
        LpError::Limit(e) => refuse(source, e, PRODUCT_DRIVERS, limits),
        LpError::Infeasible => vec![solver_error(format!("{context}: no policy meets the task threshold"))],
        LpError::Solver(m) => vec![solver_error(format!("{context}: {m}"))],
        LpError::Cancelled => cancelled_while(context),
    }
}

fn build_checked(
    source: &str,
    checked: Checked,
    warnings: Vec<Diagnostic>,
    limits: Limits,
    hooks: Hooks,
    shared: Option<&Shared>,
    t0: Instant,
) -> Result<(Built, Vec<Diagnostic>), Vec<Diagnostic>> {
    // Drones multiply the grid: bound the states before lowering.
    let estimate = model::estimate_states(&checked);
    if estimate > limits.max_states as u64 {
        let e = Exceeded::states("the model (grid cells × drone positions)", estimate, limits.max_states, true);
        return Err(refuse(source, e, &["grid", "drone", "states"], limits));
    }
    hooks.note(|| format!("lowering the model (at most {} states)", crate::limit::group(estimate)))?;
    let mdp = model::lower(&checked);
    let mut timings = Timings { parse: ms(t0), ..Timings::default() };

    let t = Instant::now();
    hooks.note(|| "compiling the task and secret to DFAs".into())?;
    let (task, secret) = match shared.and_then(|s| s.dfas.get()) {
        Some((a, b)) => (a.clone(), b.clone()),
        None => {
            let task = ltlf::compile_within(&checked.task, limits);
            let secret = ltlf::compile_within(&checked.secret, limits);
            match (task, secret) {
                (Ok(a), Ok(b)) => {
                    if let Some(s) = shared {
                        let _ = s.dfas.set((a.clone(), b.clone()));
                    }
                    (a, b)
                }
                (a, b) => return Err(a.err().into_iter().chain(b.err()).collect()),
            }
        }
    };
    timings.automata = ms(t);

    let t = Instant::now();
    hooks.note(|| {
        let (n, o) = (crate::limit::group(mdp.n_states() as u64), mdp.n_obs());
        format!("building the opaque-observation DFA ({n} MDP states, {o} observations)")
    })?;
    let opaque = opacity::build_within(&mdp, &secret, limits)
        .map_err(|e| refuse(source, e, &["grid", "states", "sensor", "drone", "observe", "secret"], limits))?;
    timings.opaque = ms(t);
    lp::trace_time(&format!("opaque DFA ({} states, MDP {})", opaque.dfa.n_states(), mdp.n_states()), t);

    let t = Instant::now();
    hooks.note(|| {
        let (n, o) = (crate::limit::group(mdp.n_states() as u64), opaque.dfa.n_states());
        format!("building the product MDP ({n} MDP states × task DFA {} × opaque DFA {o})", task.dfa.n_states())
    })?;
    let product = product::build_within(&mdp, &task, &opaque, limits)
        .map_err(|e| refuse(source, e, &["grid", "states", "sensor", "drone", "task", "secret"], limits))?;
    timings.product = ms(t);
    lp::trace_time(&format!("product ({} states)", product.n_states()), t);
    timings.total = ms(t0);
    let mut warnings = warnings;
    warnings.extend(trivial_observer(&checked, &mdp, &opaque, &product));
    Ok((Built { checked, mdp, task, secret, opaque, product, timings }, warnings))
}

/// The warning of semantics.md §3b's point that an observer may decide everything: when
/// every play is opaque, or every play transparent, whatever the policy (every reachable
/// stop of the product MDP has the same opacity reward), with the reason.
fn trivial_observer(
    checked: &Checked,
    mdp: &Mdp,
    opaque: &OpaqueDfa,
    product: &ProductMdp,
) -> Option<crate::diag::Diagnostic> {
    use crate::diag::{Code, Diagnostic};
    let stops = (0..product.n_choices()).filter(|&c| product.choice_action[c] == product::STOP);
    let (mut any_opaque, mut any_transparent) = (false, false);
    for c in stops {
        any_opaque |= product.opaque_reward[c];
        any_transparent |= !product.opaque_reward[c];
    }
    if any_opaque && any_transparent {
        return None;
    }
    let observer = checked.observer.as_str();
    let all_silent = (0..mdp.n_transitions()).all(|e| mdp.is_silent(e));
    let (verdict, reason) = if any_opaque {
        let reason = if all_silent {
            "no move emits anything, so every play shows the observer the same word `⋊ ⋉`"
        } else {
            "every observation word is shared by a play that satisfies the secret and one that violates it"
        };
        ("opaque", reason)
    } else {
        let reason = match opaque.secret_outcomes {
            (false, _) => "no play satisfies the secret",
            (_, false) => "every play satisfies the secret",
            _ => "the observer tells from every observation word whether the secret holds",
        };
        ("transparent", reason)
    };
    let mut d = Diagnostic::warning(
        Code::TrivialObserver,
        format!("under `observer {observer}` every play is {verdict}, whatever the policy: {reason}"),
    )
    .help("every policy then has the same opacity; choose another observer, other sensors or another secret");
    d = match checked.observer_span {
        Some(sp) => d.at(sp, "this observer"),
        None => d.at(checked.secret.span, "this secret"),
    };
    Some(d)
}

/// Thresholds given on the command line that are not probabilities (the file's own are
/// checked by the checker, with their spans).
pub fn given_threshold_errors(thresholds: &[f64]) -> Vec<Diagnostic> {
    thresholds
        .iter()
        .filter(|t| !(0.0..=1.0).contains(*t))
        .map(|&t| {
            Diagnostic::error(Code::ProbabilityRange, format!("threshold {} is outside [0, 1]", check::fmt_num(t)))
                .help("a threshold is a probability, from 0 to 1")
        })
        .collect()
}

fn solver_error(msg: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Code::Solver, msg.into())
        .help("this is a bug or a numerically hard instance; please report it together with the scenario file")
}

/// The exact solver failed where clarabel then found a verified answer.
fn fallback_warning(what: &str, why: &str) -> Diagnostic {
    Diagnostic::warning(
        Code::SolverFallback,
        format!("{what}: the exact solver failed ({why}); clarabel solved it instead"),
    )
    .help("the result passed every check; please report the scenario, the exact solver should not fail on it")
}

/// Compiles a scenario to verified policies, one per threshold.
pub fn compile(source: &str, opts: &Options) -> Result<(Compiled, Vec<Diagnostic>), Vec<Diagnostic>> {
    compile_with(source, opts, &Files::default())
}

/// [`compile`] with the files the scenario imports. The stages, in the paper's order:
/// the request checked ([`request`]), the model, automata and product built
/// ([`build_checked`]), the largest task probability ([`largest_task_probability`]), the
/// bisimulation quotient ([`bisimulation`]), the occupancy LP at every threshold
/// ([`solve`]), and each policy lifted to the product and verified there
/// ([`lift_and_verify`]). Each stage is told to [`Options::progress`] as it starts, and
/// [`Options::cancel`] is asked between stages and inside the LP.
pub fn compile_with(
    source: &str,
    opts: &Options,
    files: &Files,
) -> Result<(Compiled, Vec<Diagnostic>), Vec<Diagnostic>> {
    let t0 = Instant::now();
    let (checked, mut warnings) = checked_request(source, opts, files)?;
    if let Some(design) = &checked.design {
        warnings.push(undeployed_candidates(design));
    }
    compile_checked(source, checked, warnings, opts, &Shared::default(), t0)
}

/// Everything of [`compile_with`] after the checker: the paper's stages, one call each,
/// from the checked scenario to verified policies. `shared` carries what an earlier
/// compilation of the same scenario with another observer already computed (empty for a
/// single compilation).
pub fn compile_checked(
    source: &str,
    checked: Checked,
    warnings: Vec<Diagnostic>,
    opts: &Options,
    shared: &Shared,
    t0: Instant,
) -> Result<(Compiled, Vec<Diagnostic>), Vec<Diagnostic>> {
    let hooks = Hooks::of(opts);
    let (Request { checked, objective, thresholds }, warnings) = request(checked, warnings, opts)?;
    let (built, mut warnings) = build_checked(source, checked, warnings, opts.limits, hooks, Some(shared), t0)?;
    let Built { checked, mdp, task, secret, opaque, product, mut timings } = built;

    let t = Instant::now();
    let max_task = largest_task_probability(source, &checked, &mdp, &task, opts, shared, &mut warnings)?;
    let max_task_ms = ms(t);

    // The LP is solved on the bisimulation quotient (same optimum, often far smaller);
    // its policy is lifted back and evaluated on the full product.
    hooks.note(|| {
        format!("bisimulation quotient of {} product states", crate::limit::group(product.n_states() as u64))
    })?;
    let t_q = Instant::now();
    let quotient = bisimulation(source, &product, opts.limits, &opts.cancel)?;
    timings.product += ms(t_q);
    lp::trace_time(&format!("bisimulation ({} states to {})", product.n_states(), quotient.mdp.n_states()), t_q);

    let t = Instant::now();
    let solved = solve(source, &quotient, &thresholds, objective, max_task, opts, hooks, &mut warnings)?;
    let results =
        lift_and_verify(source, &product, &quotient, &thresholds, &solved.occupancies, objective, max_task, opts)?;
    timings.lp = max_task_ms + ms(t);
    timings.total = timings.parse + timings.automata + timings.opaque + timings.product + timings.lp;

    let stats = Stats {
        mdp_states: mdp.n_states(),
        task_dfa_states: task.dfa.n_states(),
        secret_dfa_states: secret.dfa.n_states(),
        opaque_dfa_states: opaque.dfa.n_states(),
        product_states: product.n_states(),
        lp_variables: solved.lp_variables,
        lp_constraints: solved.lp_constraints,
        solver: opts.solver.name(),
    };
    Ok((
        Compiled {
            scenario: match &opts.variant {
                Some(v) => format!("{}/{v}", checked.name),
                None => checked.name.clone(),
            },
            objective,
            stats,
            timings,
            max_task_probability: max_task,
            results,
            mdp,
            task,
            secret,
            opaque,
            product,
            start_name: checked.start_name.clone(),
            stop_name: checked.stop_name.clone(),
            quotient_states: quotient.mdp.n_states(),
            checked,
        },
        warnings,
    ))
}

/// The front end, with the command line's thresholds checked beside the file's errors.
fn checked_request(source: &str, opts: &Options, files: &Files) -> Result<(Checked, Vec<Diagnostic>), Vec<Diagnostic>> {
    let given = given_threshold_errors(opts.thresholds.as_deref().unwrap_or(&[]));
    let (checked, warnings) = front_end_for(source, opts.variant.as_deref(), files, opts.supplied());
    match checked {
        Some(c) if given.is_empty() => Ok((c, warnings)),
        _ => Err(given.into_iter().chain(warnings).collect()),
    }
}

/// The warning of `opq compile` on a file with candidates: it deploys none of them.
fn undeployed_candidates(design: &check::design::DesignSpec) -> Diagnostic {
    let names: Vec<&str> = design.candidates.iter().map(|c| c.name.as_str()).collect();
    let mut d = Diagnostic::warning(
        Code::Design,
        format!(
            "the {} candidate{} ({}) {} not deployed: this result is for the fixed sensors and drones only",
            names.len(),
            if names.len() == 1 { "" } else { "s" },
            names.join(", "),
            if names.len() == 1 { "is" } else { "are" }
        ),
    )
    .help("`opq design FILE` chooses the best candidates within the budget; write a candidate without `candidate` to deploy it here");
    if let Some(c) = design.candidates.first() {
        d = d.at(c.span, "a candidate");
    }
    d
}

/// Work that several compilations of one scenario with different observers share (the
/// designs of `opq design`): the task and secret DFAs, and the largest task probability
/// of each set of drones (it does not depend on the static sensors). Every entry is what
/// a compilation on its own would compute, bit for bit.
#[derive(Default)]
pub struct Shared {
    dfas: std::sync::OnceLock<(LtlfDfa, LtlfDfa)>,
    max_task: std::sync::Mutex<Vec<MaxTask>>,
}

/// The drones' names, the largest task probability with them, the solver's fallback reason.
type MaxTask = (Vec<String>, f64, Option<String>);

fn drone_names(checked: &Checked) -> Vec<String> {
    match &checked.model {
        check::ModelSpec::Grid(g) => g.drones.iter().map(|d| d.name.clone()).collect(),
        check::ModelSpec::Explicit(_) => Vec::new(),
    }
}

/// A checked scenario with what the compile asks of it: the objective and the
/// thresholds, each with the span it was written at (none when given on the command line).
struct Request {
    checked: Checked,
    objective: Objective,
    thresholds: Vec<(f64, Option<Span>)>,
}

/// What the compile asks of the checked scenario, and the cheap errors (no objective, no
/// threshold) before anything is built.
fn request(
    checked: Checked,
    warnings: Vec<Diagnostic>,
    opts: &Options,
) -> Result<(Request, Vec<Diagnostic>), Vec<Diagnostic>> {
    let Some(objective) = opts.objective.or(checked.objective) else {
        return Err(vec![
            Diagnostic::error(Code::Objective, "no objective: the file gives none and neither does the command line")
                .help("add `objective opacity` (or `transparency`) to the file, or pass `--objective opacity`"),
        ]);
    };
    let thresholds: Vec<(f64, Option<Span>)> = match &opts.thresholds {
        Some(ts) => ts.iter().map(|&t| (t, None)).collect(),
        None => checked.thresholds.iter().zip(&checked.threshold_spans).map(|(&t, &s)| (t, Some(s))).collect(),
    };
    if thresholds.is_empty() {
        return Err(vec![
            Diagnostic::error(
                Code::Threshold,
                "no task threshold: the file gives none and neither does the command line",
            )
            .help("add `thresholds 0.5` to the file, or pass `--threshold 0.5`"),
        ]);
    }
    Ok((Request { checked, objective, thresholds }, warnings))
}

/// The largest task probability any policy reaches. It does not depend on the observer:
/// it is solved on the much smaller product with the task DFA alone.
/// Computed once per set of drones when `shared` is shared between designs.
fn largest_task_probability(
    source: &str,
    checked: &Checked,
    mdp: &Mdp,
    task: &LtlfDfa,
    opts: &Options,
    shared: &Shared,
    warnings: &mut Vec<Diagnostic>,
) -> Result<f64, Vec<Diagnostic>> {
    let drones = drone_names(checked);
    let known = shared.max_task.lock().ok().and_then(|m| m.iter().find(|e| e.0 == drones).map(|e| (e.1, e.2.clone())));
    let (max_task, fallback) = match known {
        Some(k) => k,
        None => {
            let t = Instant::now();
            let task_only = product::build_within(mdp, task, &OpaqueDfa::blind(mdp.n_obs()), opts.limits)
                .map_err(|e| refuse(source, e, &["grid", "states", "drone", "task"], opts.limits))?;
            let best = Lp::new(&task_only, opts.solver, opts.limits)
                .with_progress(opts.progress.clone())
                .with_cancel(opts.cancel.clone())
                .max_task()
                .map_err(|e| lp_error(source, "computing the largest task probability", e, opts.limits))?;
            lp::trace_time(&format!("largest task probability ({} states)", task_only.n_states()), t);
            let found = (best.task_probability.min(1.0), best.fallback);
            if let Ok(mut m) = shared.max_task.lock() {
                m.push((drones, found.0, found.1.clone()));
            }
            found
        }
    };
    if let Some(why) = &fallback {
        warnings.push(fallback_warning("computing the largest task probability", why));
    }
    Ok(max_task)
}

/// The largest task probability of a checked scenario on its own (what the editor
/// offers to lower a threshold to): the task-only product's LP, within `limits`.
pub fn largest_task_probability_of(source: &str, checked: &Checked, limits: Limits) -> Result<f64, Vec<Diagnostic>> {
    let estimate = model::estimate_states(checked);
    if estimate > limits.max_states as u64 {
        let e = Exceeded::states("the model (grid cells × drone positions)", estimate, limits.max_states, true);
        return Err(refuse(source, e, &["grid", "drone", "states"], limits));
    }
    let mdp = model::lower(checked);
    let task = ltlf::compile_within(&checked.task, limits).map_err(|d| vec![d])?;
    let task_only = product::build_within(&mdp, &task, &OpaqueDfa::blind(mdp.n_obs()), limits)
        .map_err(|e| refuse(source, e, &["grid", "states", "drone", "task"], limits))?;
    let best = Lp::new(&task_only, Solver::PolicyIteration, limits)
        .max_task()
        .map_err(|e| lp_error(source, "computing the largest task probability", e, limits))?;
    Ok(best.task_probability.min(1.0))
}

/// The occupancy LP's solutions, one per threshold, and its size.
struct Solved {
    occupancies: Vec<Result<lp::Occupancy, LpError>>,
    lp_variables: usize,
    lp_constraints: usize,
}

/// The occupancy LP on the quotient at every threshold (semantics.md §4), after its size
/// is bounded and every threshold is found feasible.
#[allow(clippy::too_many_arguments)]
fn solve(
    source: &str,
    quotient: &product::bisim::Quotient,
    thresholds: &[(f64, Option<Span>)],
    objective: Objective,
    max_task: f64,
    opts: &Options,
    hooks: Hooks,
    warnings: &mut Vec<Diagnostic>,
) -> Result<Solved, Vec<Diagnostic>> {
    // The LP has a variable per choice of the quotient: bound it before assembling.
    let choices = quotient.mdp.n_choices();
    let max_choices = opts.limits.max_states.saturating_mul(4);
    if choices > max_choices {
        let mut e = Exceeded::states("the occupancy LP", choices as u64, max_choices, true);
        e.unit = "variables";
        return Err(refuse(source, e, PRODUCT_DRIVERS, opts.limits));
    }
    hooks.note(|| format!("solving the occupancy LP ({} variables)", crate::limit::group(choices as u64)))?;
    let lp = Lp::new(&quotient.mdp, opts.solver, opts.limits)
        .with_progress(opts.progress.clone())
        .with_cancel(opts.cancel.clone());
    let (lp_variables, lp_constraints) = lp.size();
    let infeasible = |t: f64, sp: Option<Span>| {
        let mut d = Diagnostic::error(
            Code::Infeasible,
            format!(
                "no policy reaches the task with probability {}: the largest achievable task probability is {:.6}",
                check::fmt_num(t),
                max_task
            ),
        )
        .help(format!("lower the threshold to at most {:.6}", (max_task * 1e6).floor() / 1e6));
        if let Some(sp) = sp {
            d = d.at(sp, format!("above the largest achievable {:.6}", max_task));
        }
        d
    };
    let errors: Vec<Diagnostic> =
        thresholds.iter().filter(|&&(t, _)| t > max_task + 1e-9).map(|&(t, sp)| infeasible(t, sp)).collect();
    if !errors.is_empty() {
        return Err(errors);
    }
    let goal = match objective {
        Objective::Opacity => Goal::MaxOpacity,
        Objective::Transparency => Goal::MinOpacity,
    };
    // A threshold equal to the maximum up to rounding (the check above allows 1e-9) is
    // solved at the maximum.
    let capped: Vec<f64> = thresholds.iter().map(|&(eps, _)| eps.min(max_task)).collect();
    let occupancies = lp.sweep(goal, &capped);
    if occupancies.iter().any(|o| matches!(o, Err(LpError::Cancelled))) {
        return Err(cancelled_while("solving the occupancy LP"));
    }
    hooks.check()?;
    for (&(eps, _), occ) in thresholds.iter().zip(&occupancies) {
        if let Ok(lp::Occupancy { fallback: Some(why), .. }) = occ {
            warnings.push(fallback_warning(&format!("threshold {}", check::fmt_num(eps)), why));
        }
    }
    Ok(Solved { occupancies, lp_variables, lp_constraints })
}

/// Each threshold's policy extracted from its occupancy, lifted to the full product and
/// evaluated on the Markov chain it induces there: numbers are checked, not trusted, so
/// a policy whose evaluation differs from the LP's values, or misses its threshold, is an
/// error. Lifting and evaluating cost more than solving: thresholds with the same
/// occupancy (bit for bit) share one, and the distinct ones run on all cores.
#[allow(clippy::too_many_arguments)]
fn lift_and_verify(
    source: &str,
    product: &ProductMdp,
    quotient: &product::bisim::Quotient,
    thresholds: &[(f64, Option<Span>)],
    occupancies: &[Result<lp::Occupancy, LpError>],
    objective: Objective,
    max_task: f64,
    opts: &Options,
) -> Result<Vec<ThresholdResult>, Vec<Diagnostic>> {
    let mut distinct: Vec<&lp::Occupancy> = Vec::new();
    let mut seen = crate::hash::FirstEqual::default();
    let job_of: Vec<Option<usize>> = occupancies
        .iter()
        .map(|occ| {
            let occ = occ.as_ref().ok()?;
            let hash = crate::hash::hash_f64s(&occ.m);
            Some(seen.find(hash, |j| distinct[j].m == occ.m).unwrap_or_else(|| {
                seen.insert(hash, distinct.len());
                distinct.push(occ);
                distinct.len() - 1
            }))
        })
        .collect();
    let lift_one = |occ: &&lp::Occupancy| -> Result<(Policy, policy::evaluate::Evaluation), String> {
        let t = Instant::now();
        let lifted = policy::extract(&quotient.mdp, occ).and_then(|qp| policy::lift(product, quotient, &qp))?;
        lp::trace_time("extract and lift the policy, evaluate it on the product", t);
        Ok(lifted)
    };
    let lifted = crate::parallel::map(&distinct, lift_one);
    let check_one = |eps: f64, occ: &Result<lp::Occupancy, LpError>, job: Option<usize>| {
        let occ = match occ {
            Ok(o) => o,
            // Feasible by the task-only product, infeasible on the full one: the two
            // computations disagree, which is opq's fault, not the threshold's.
            Err(LpError::Infeasible) => {
                return Err(vec![solver_error(format!(
                    "threshold {eps}: the LP finds no policy, though the task alone allows probability {max_task}"
                ))]);
            }
            Err(e) => return Err(lp_error(source, &format!("threshold {eps}"), e.clone(), opts.limits)),
        };
        let (pol, ev) = match job.and_then(|j| lifted.get(j)) {
            Some(Ok((pol, ev))) => (pol.clone(), *ev),
            Some(Err(m)) => return Err(vec![solver_error(format!("threshold {eps}: {m}"))]),
            None => return Err(vec![solver_error(format!("threshold {eps}: its policy was not lifted (a bug)"))]),
        };
        if (ev.opacity - occ.opacity).abs() > TOLERANCE
            || (ev.task_probability - occ.task_probability).abs() > TOLERANCE
        {
            return Err(vec![solver_error(format!(
                "threshold {eps}: the LP and the policy disagree: PH {} vs {}, task {} vs {}",
                occ.opacity, ev.opacity, occ.task_probability, ev.task_probability
            ))]);
        }
        if ev.task_probability < eps.min(max_task) - TOLERANCE {
            return Err(vec![solver_error(format!(
                "threshold {eps}: the policy reaches the task with probability {} only",
                ev.task_probability
            ))]);
        }
        let value = match objective {
            Objective::Opacity => ev.opacity,
            // Rounding may leave `1 − PH` a hair below 0 (every play opaque): print 0, not -0.
            Objective::Transparency => (1.0 - ev.opacity).max(0.0),
        };
        Ok(ThresholdResult { threshold: eps, value, task_probability: ev.task_probability, policy: pol })
    };
    let mut results = Vec::new();
    for ((&(eps, _), occ), &job) in thresholds.iter().zip(occupancies).zip(&job_of) {
        results.push(check_one(eps, occ, job)?);
    }
    Ok(results)
}
