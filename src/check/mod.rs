//! Stage 2: names, validation and diagnostics. Turns the AST into a [`Checked`]
//! scenario whose names are resolved to dense ids and whose numbers are in range.
//! All semantic errors of a file are collected, not just the first.

pub mod design;
mod explicit;
pub mod grid;
pub mod prism;

use crate::diag::{Code, Diagnostic, Span, suggest};
use crate::syntax::ast::*;
use std::collections::HashMap;

pub use explicit::{ExplicitSpec, TransitionRow};
pub use grid::GridSpec;
pub use prism::Files;

/// The model part of a scenario, validated.
#[derive(Clone, Debug)]
pub enum ModelSpec {
    Explicit(ExplicitSpec),
    Grid(GridSpec),
}

/// A validated scenario: everything the later stages need, nothing they must re-check.
#[derive(Clone, Debug)]
pub struct Checked {
    pub name: String,
    pub model: ModelSpec,
    pub task: Formula,
    pub secret: Formula,
    pub objective: Option<Objective>,
    pub thresholds: Vec<f64>,
    /// Where each threshold was written.
    pub threshold_spans: Vec<Span>,
    /// Names the policy uses for the start state `⊤` and the stop action.
    pub start_name: String,
    pub stop_name: String,
    /// Variant names, in file order (gridworlds).
    pub variants: Vec<String>,
    /// The kind of observer (semantics.md §3b) and where it was declared.
    pub observer: Observer,
    pub observer_span: Option<Span>,
    /// The candidates and the budget (semantics.md §7), when the gridworld declares
    /// candidates; `model` then holds the fixed sensors and drones only.
    pub design: Option<design::DesignSpec>,
}

/// Checks a parsed scenario. Returns the checked scenario when there is no error, and
/// every diagnostic (errors and warnings) found along the way, sorted by position.
pub fn check(scenario: &Scenario) -> (Option<Checked>, Vec<Diagnostic>) {
    check_variant(scenario, None)
}

/// Checks the scenario with a variant applied (`None`: the base scenario).
pub fn check_variant(scenario: &Scenario, variant: Option<&str>) -> (Option<Checked>, Vec<Diagnostic>) {
    check_variant_with(scenario, variant, &Files::default())
}

/// [`check_variant`] with the text of the files the scenario imports (`model prism`).
pub fn check_variant_with(
    scenario: &Scenario,
    variant: Option<&str>,
    files: &Files,
) -> (Option<Checked>, Vec<Diagnostic>) {
    check_for(scenario, variant, files, Supplied::BOTH)
}

/// What the command line supplies, so that the file need not declare it: `opq compile`
/// (and `opq check`) take `--objective` and `--threshold`. What is neither supplied nor
/// declared is an error of the check, reported with the other semantic errors before
/// anything is built (cheap errors first).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Supplied {
    pub objective: bool,
    pub thresholds: bool,
}

impl Supplied {
    /// Both given: the file need declare neither (drawing, listing variants).
    pub const BOTH: Supplied = Supplied { objective: true, thresholds: true };
    /// Nothing given: the file alone must compile (plain `opq check`, the editor).
    pub const NONE: Supplied = Supplied { objective: false, thresholds: false };
}

/// [`check_variant_with`], requiring an objective and thresholds unless `supplied`.
pub fn check_for(
    scenario: &Scenario,
    variant: Option<&str>,
    files: &Files,
    supplied: Supplied,
) -> (Option<Checked>, Vec<Diagnostic>) {
    let mut cx = Cx::default();
    let checked = check_inner(scenario, variant, files, supplied, &mut cx);
    let mut diags = cx.diags;
    crate::diag::sort(&mut diags);
    let ok = !crate::diag::has_errors(&diags);
    (checked.filter(|_| ok), diags)
}

#[derive(Default)]
pub(crate) struct Cx {
    pub diags: Vec<Diagnostic>,
}

impl Cx {
    pub fn push(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// Checks that a probability lies in [0, 1].
    pub fn prob(&mut self, p: &Prob, what: &str) -> f64 {
        if !(0.0..=1.0).contains(&p.value) {
            self.push(
                Diagnostic::error(Code::ProbabilityRange, format!("{what} {} is outside [0, 1]", fmt_num(p.value)))
                    .at(p.span, "not a probability")
                    .help("probabilities are numbers from 0 to 1, such as `0.25` or `1/4`"),
            );
        }
        p.value
    }

    /// Resolves a weighted list (a transition row, an initial distribution) into a
    /// distribution. At most one weight may be left out; it takes the remaining mass.
    /// `resolve` maps an item to its id or reports why it cannot.
    pub fn distribution<T>(
        &mut self,
        items: &[Weighted<T>],
        whole: Span,
        what: &str,
        item_span: impl Fn(&T) -> Span,
        mut resolve: impl FnMut(&mut Cx, &T) -> Option<u32>,
    ) -> Option<Vec<(u32, f64)>> {
        let mut out: Vec<(u32, f64)> = Vec::new();
        let mut seen: HashMap<u32, Span> = HashMap::new();
        let mut missing: Option<(usize, Span)> = None;
        let mut ok = true;
        for w in items {
            let sp = item_span(&w.item);
            let id = resolve(self, &w.item);
            let p = match &w.prob {
                Some(p) => {
                    let before = self.diags.len();
                    let v = self.prob(p, "probability");
                    ok &= self.diags.len() == before;
                    v
                }
                None => {
                    if let Some((_, first)) = missing {
                        self.push(
                            Diagnostic::error(
                                Code::ProbabilitySum,
                                format!("{what}: more than one probability is left out"),
                            )
                            .at(sp, "no probability")
                            .also(first, "this one has none either")
                            .help("leave out at most one probability: it then takes the rest of the mass"),
                        );
                        ok = false;
                    }
                    missing = Some((out.len(), sp));
                    f64::NAN
                }
            };
            match id {
                Some(id) => {
                    if let Some(first) = seen.insert(id, sp) {
                        self.push(
                            Diagnostic::error(Code::DuplicateRow, format!("{what}: the same successor appears twice"))
                                .at(sp, "listed again here")
                                .also(first, "first listed here")
                                .help("give each successor once, with the total probability"),
                        );
                        ok = false;
                    }
                    out.push((id, p));
                }
                None => {
                    ok = false;
                    out.push((u32::MAX, p));
                }
            }
        }
        if !ok {
            return None;
        }
        let given: f64 = out.iter().filter(|(_, p)| !p.is_nan()).map(|(_, p)| p).sum();
        match missing {
            Some((i, sp)) => {
                let rest = 1.0 - given;
                if rest < -1e-9 {
                    self.push(
                        Diagnostic::error(
                            Code::ProbabilitySum,
                            format!(
                                "{what}: the given probabilities already sum to {}, leaving nothing for the last",
                                fmt_num(given)
                            ),
                        )
                        .at(whole, format!("sums to {}", fmt_num(given)))
                        .also(sp, "no probability left for this one")
                        .help("the probabilities must sum to 1: lower the given ones so that the one left out gets the rest"),
                    );
                    return None;
                }
                out[i].1 = rest.max(0.0);
            }
            None => {
                if (given - 1.0).abs() > 1e-9 {
                    self.push(
                        Diagnostic::error(
                            Code::ProbabilitySum,
                            format!("{what}: probabilities sum to {}, not 1", fmt_num(given)),
                        )
                        .at(whole, format!("sums to {}", fmt_num(given)))
                        .help("make the probabilities sum to 1, or leave one out so that it takes the rest"),
                    );
                    return None;
                }
                // Within rounding of 1 (three times 0.3333333333): scale to 1, so no
                // row leaks or gains mass that a long play would accumulate.
                if given != 1.0 {
                    out.iter_mut().for_each(|e| e.1 /= given);
                }
            }
        }
        Some(out)
    }
}

/// Checks the noise clauses of a sensor or drone camera (semantics.md §3c) and returns its
/// miss and false-alarm probabilities (0 where none is given), or `None` after an error.
/// `owner` names it in messages (``sensor `s1` ``); `binary` allows false alarms.
pub(crate) fn noise_clauses(cx: &mut Cx, items: &[NoiseItem], owner: &str, binary: bool) -> Option<(f64, f64)> {
    let before = cx.diags.len();
    let mut got: [Option<(f64, Span)>; 2] = [None, None];
    for it in items {
        let slot = match it.kind {
            NoiseKind::Miss => 0,
            NoiseKind::FalseAlarm => 1,
        };
        let word = it.kind.as_str();
        if let Some((_, first)) = got[slot] {
            cx.push(
                Diagnostic::error(Code::Noise, format!("`{word}` is given twice for {owner}"))
                    .at(it.span(), "given again here")
                    .also(first, "first given here")
                    .help(format!("give one `{word}` probability per sensor or camera")),
            );
            continue;
        }
        let v = it.prob.value;
        if it.kind == NoiseKind::FalseAlarm && !binary {
            cx.push(
                Diagnostic::error(Code::Noise, format!("{owner} cannot raise false alarms"))
                    .at(it.span(), "only binary sensors have false alarms")
                    .help("a precise sensor or a camera reads a cell, and a false alarm would have to invent one; give it a `miss` probability only, or make it a `binary` sensor"),
            );
        } else if !(0.0..=1.0).contains(&v) || (v == 1.0 && it.kind == NoiseKind::FalseAlarm) {
            let what = if it.kind == NoiseKind::Miss { "miss" } else { "false-alarm" };
            let help = if v == 1.0 {
                "a false alarm that always sounds makes the sensor read `on` everywhere; remove the sensor, or give a probability below 1"
            } else {
                "a noise probability is a number from 0 up to (not including) 1, such as `0.05` or `1/20`"
            };
            cx.push(
                Diagnostic::error(
                    Code::ProbabilityRange,
                    format!("{what} probability {} is outside [0, 1)", fmt_num(v)),
                )
                .at(it.prob.span, "not a noise probability")
                .help(help),
            );
        } else if v == 1.0 {
            cx.push(
                Diagnostic::error(Code::Noise, format!("a miss probability of 1 makes {owner} blind"))
                    .at(it.span(), "never sees the robot")
                    .help("a sensor or camera that never detects tells the observer nothing: remove it, or give a miss probability below 1"),
            );
        }
        got[slot] = Some((v, it.span()));
    }
    let (miss, fa) = (got[0].map_or(0.0, |g| g.0), got[1].map_or(0.0, |g| g.0));
    if cx.diags.len() != before {
        return None;
    }
    if miss > 0.0
        && fa > 0.0
        && let (Some((_, ms)), Some((_, fs))) = (got[0], got[1])
    {
        cx.push(
            Diagnostic::warning(Code::UninformativeNoise, format!("{owner} both misses and raises false alarms, so none of its readings proves anything"))
                .at(ms.join(fs), "every reading is possible wherever the robot is")
                .help("the observer knows which readings are possible, not how likely they are: keep only `miss` (an `on` still proves presence) or only `false` (an `off` still proves absence), or remove the sensor"),
        );
    }
    Some((miss, fa))
}

/// Noise needs an observer that sees the symbol drawn on each move: `changes` would have
/// to remember the last one drawn (semantics.md §3c), so the two are refused together.
fn noise_with_changes(decls: &[Decl], observer_decl: Option<&Decl>, cx: &mut Cx) {
    let Some(od) = observer_decl.filter(|d| matches!(d.kind, DeclKind::Observer(Observer::Changes))) else {
        return;
    };
    for d in decls {
        // A probability of 0 is no noise at all (semantics.md §3c), so it is allowed.
        let at = match &d.kind {
            DeclKind::Sensor { noise, .. } | DeclKind::Drone { noise, .. } => {
                match noise.iter().find(|n| n.prob.value > 0.0) {
                    Some(n) => n.span(),
                    None => continue,
                }
            }
            DeclKind::Noise(rows) => {
                let mistaken = |r: &&NoiseRow| {
                    r.classes
                        .iter()
                        .any(|w| w.item.name != r.state.name && w.prob.as_ref().is_none_or(|p| p.value > 0.0))
                };
                match rows.iter().find(mistaken) {
                    Some(r) => r.span,
                    None => continue,
                }
            }
            _ => continue,
        };
        cx.push(
            Diagnostic::error(Code::Noise, "noisy observations cannot be combined with `observer changes`")
                .at(at, "noise declared here")
                .also(od.span, "the observer of changes")
                .help("`changes` compares each reading with the last one drawn, which the observer would have to remember; use `observer clock` or `observer events`, or drop the noise"),
        );
    }
}

/// Prints a number without float noise (`0.30000000000000004` as `0.3`).
pub fn fmt_num(x: f64) -> String {
    let s = format!("{:.10}", x);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A namespace of declared names with their declaration spans.
#[derive(Default, Clone, Debug)]
pub(crate) struct Names {
    pub names: Vec<String>,
    pub spans: Vec<Span>,
    index: HashMap<String, u32>,
}

impl Names {
    /// Declares a name; reports a duplicate in the namespace `what`.
    pub fn declare(&mut self, cx: &mut Cx, id: &Ident, what: &str) -> Option<u32> {
        if let Some(&i) = self.index.get(&id.name) {
            cx.push(
                Diagnostic::error(Code::DuplicateName, format!("{what} `{}` is declared twice", id.name))
                    .at(id.span, "declared again here")
                    .also(self.spans[i as usize], "first declared here")
                    .help(format!("each {what} needs a distinct name")),
            );
            return None;
        }
        let i = self.names.len() as u32;
        self.names.push(id.name.clone());
        self.spans.push(id.span);
        self.index.insert(id.name.clone(), i);
        Some(i)
    }

    pub fn get(&self, name: &str) -> Option<u32> {
        self.index.get(name).copied()
    }

    /// Looks a name up; reports an unknown name with a suggestion.
    pub fn resolve(&self, cx: &mut Cx, id: &Ident, what: &str) -> Option<u32> {
        if let Some(i) = self.get(&id.name) {
            return Some(i);
        }
        let mut d = Diagnostic::error(Code::UnknownName, format!("unknown {what} `{}`", id.name))
            .at(id.span, format!("no {what} of this name"));
        d = match suggest(&id.name, self.names.iter().map(String::as_str)) {
            Some(s) => d.help(format!("did you mean `{s}`?")),
            None if self.names.is_empty() => d.help(format!("declare the {what}s first")),
            None => d.help(format!("declared {what}s: {}", preview(&self.names))),
        };
        cx.push(d);
        None
    }

    pub fn len(&self) -> usize {
        self.names.len()
    }
}

pub(crate) fn preview(names: &[String]) -> String {
    let mut s: Vec<&str> = names.iter().take(8).map(String::as_str).collect();
    if names.len() > 8 {
        s.push("...");
    }
    s.join(", ")
}

/// Reports a declaration that may appear only once but appears again.
pub(crate) fn once<'a>(cx: &mut Cx, slot: &mut Option<&'a Decl>, d: &'a Decl, what: &str) {
    if let Some(first) = slot {
        cx.push(
            Diagnostic::error(Code::DuplicateDecl, format!("`{what}` is declared twice"))
                .at(d.keyword, "declared again here")
                .also(first.keyword, "first declared here")
                .help(format!("keep a single `{what}` declaration")),
        );
    } else {
        *slot = Some(d);
    }
}

fn is_grid_decl(k: &DeclKind) -> bool {
    matches!(
        k,
        DeclKind::Grid { .. }
            | DeclKind::Walls(_)
            | DeclKind::Alarms(_)
            | DeclKind::Slip(_)
            | DeclKind::Start(_)
            | DeclKind::Region { .. }
            | DeclKind::Sensor { .. }
            | DeclKind::Drone { .. }
            | DeclKind::Variant { .. }
            | DeclKind::Candidate { .. }
            | DeclKind::Budget(_)
    )
}

fn is_explicit_decl(k: &DeclKind) -> bool {
    matches!(
        k,
        DeclKind::States(_)
            | DeclKind::Actions(_)
            | DeclKind::Initial(_)
            | DeclKind::Transitions(_)
            | DeclKind::Label { .. }
            | DeclKind::Observe(_)
            | DeclKind::Noise(_)
            | DeclKind::Model { .. }
    )
}

fn check_inner(
    scenario: &Scenario,
    variant: Option<&str>,
    files: &Files,
    supplied: Supplied,
    cx: &mut Cx,
) -> Option<Checked> {
    let grid = scenario.decls.iter().any(|d| matches!(d.kind, DeclKind::Grid { .. }));
    let decls: Vec<Decl> = if grid {
        grid::apply_variant(scenario, variant, cx)?
    } else {
        if let Some(v) = variant {
            cx.push(Diagnostic::error(Code::Variant, format!("no variant `{v}`: this scenario declares none")));
            return None;
        }
        scenario.decls.clone()
    };
    let (decls, candidates) = design::unwrap(decls, cx);
    // A scenario is explicit or a grid; declarations of the other kind are errors.
    for d in &decls {
        let wrong = if grid { is_explicit_decl(&d.kind) } else { is_grid_decl(&d.kind) };
        if wrong {
            let (this, other) = if grid { ("a gridworld", "explicit-MDP") } else { ("an explicit MDP", "gridworld") };
            cx.push(
                Diagnostic::error(Code::MixedScenario, format!("this is a {other} declaration, but the scenario is {this}"))
                    .at(d.keyword, format!("{other} only"))
                    .help(if grid {
                        "a gridworld derives states, actions, transitions and observations from the grid; remove this declaration"
                    } else {
                        "a gridworld needs a `grid W x H` declaration; without one, declare states, actions and transitions explicitly"
                    }),
            );
        }
    }

    let mut task: Option<&Decl> = None;
    let mut secret: Option<&Decl> = None;
    let mut objective: Option<&Decl> = None;
    let mut thresholds: Option<&Decl> = None;
    let mut start_state: Option<&Decl> = None;
    let mut stop_action: Option<&Decl> = None;
    let mut observer_decl: Option<&Decl> = None;
    for d in &decls {
        match &d.kind {
            DeclKind::Observer(_) => once(cx, &mut observer_decl, d, "observer"),
            DeclKind::Task(_) => once(cx, &mut task, d, "task"),
            DeclKind::Secret(_) => once(cx, &mut secret, d, "secret"),
            DeclKind::Objective(_) => once(cx, &mut objective, d, "objective"),
            DeclKind::Thresholds(_) => once(cx, &mut thresholds, d, "thresholds"),
            DeclKind::StartState(_) => once(cx, &mut start_state, d, "start_state"),
            DeclKind::StopAction(_) => once(cx, &mut stop_action, d, "stop_action"),
            _ => {}
        }
    }

    let observer = match observer_decl.map(|d| &d.kind) {
        Some(DeclKind::Observer(o)) => *o,
        _ => Observer::Clock,
    };
    if let (Some(d), Observer::Events, false) = (observer_decl, observer, grid) {
        cx.push(
            Diagnostic::error(Code::Observer, "`observer events` needs a gridworld")
                .at(d.span, "events are sensor and camera detections")
                .help("an explicit scenario observes classes of states: use `observer changes` or `observer clock`, and mark unobserved classes `silent`, as in `observe { s1 | silent s2 }`"),
        );
    }
    noise_with_changes(&decls, observer_decl, cx);
    let import: Vec<&Decl> = decls.iter().filter(|d| matches!(d.kind, DeclKind::Model { .. })).collect();
    let mut model = if grid {
        grid::check(&decls, cx).map(ModelSpec::Grid)
    } else if let Some(&m) = import.first() {
        // The imported files replace the written-out model.
        for d in import.iter().skip(1) {
            cx.push(
                Diagnostic::error(Code::DuplicateDecl, "`model` is declared twice")
                    .at(d.keyword, "declared again here")
                    .also(m.keyword, "first declared here")
                    .help("keep a single `model` declaration"),
            );
        }
        for d in decls.iter().filter(|d| is_explicit_decl(&d.kind) && !matches!(d.kind, DeclKind::Model { .. })) {
            cx.push(
                Diagnostic::error(
                    Code::MixedScenario,
                    "this declaration describes the model, which is imported from files here",
                )
                .at(d.keyword, "the model comes from the files")
                .also(prism::span(m), "imported here")
                .help("remove it, or write the model out and drop the `model` declaration"),
            );
        }
        prism::check(m, files, cx).map(ModelSpec::Explicit)
    } else {
        explicit::check(&decls, scenario, observer, cx).map(ModelSpec::Explicit)
    };

    // Atomic propositions the formulas may name.
    let props: Option<Names> = match &model {
        Some(ModelSpec::Explicit(e)) => Some(e.propositions()),
        Some(ModelSpec::Grid(g)) => Some(g.propositions()),
        None => None,
    };

    let mut formula = |slot: Option<&Decl>, what: &str| -> Option<Formula> {
        let Some(d) = slot else {
            cx.push(
                Diagnostic::error(Code::Missing, format!("the scenario has no {what}"))
                    .at(scenario.name.span, format!("no `{what}` declaration"))
                    .help(format!("add `{what} FORMULA`, for example `{what} F goal`")),
            );
            return None;
        };
        let f = match &d.kind {
            DeclKind::Task(f) | DeclKind::Secret(f) => f,
            _ => return None,
        };
        let mut ok = true;
        if let Some(props) = &props {
            f.for_each_atom(&mut |a, sp| {
                if props.get(a).is_none() {
                    ok = false;
                    let mut d = Diagnostic::error(
                        Code::UnknownProposition,
                        format!("the {what} names `{a}`, which is not a proposition of this scenario"),
                    )
                    .at(sp, "unknown proposition");
                    d = match suggest(a, props.names.iter().map(String::as_str)) {
                        Some(s) => d.help(format!("did you mean `{s}`?")),
                        None => d.help(format!("propositions here: {}", preview(&props.names))),
                    };
                    cx.push(d);
                }
            });
        }
        ok.then(|| f.clone())
    };
    let task_f = formula(task, "task");
    let secret_f = formula(secret, "secret");

    missing_for_compile(scenario, objective.is_some(), thresholds.is_some(), supplied, cx);
    let objective = objective.and_then(|d| match d.kind {
        DeclKind::Objective(o) => Some(o),
        _ => None,
    });
    let mut ths = Vec::new();
    let mut th_spans = Vec::new();
    if let Some(d) = thresholds
        && let DeclKind::Thresholds(ps) = &d.kind
    {
        for p in ps {
            let v = cx.prob(p, "threshold");
            if v == 0.0 {
                cx.push(
                    Diagnostic::warning(Code::TrivialThreshold, "a threshold of 0 constrains nothing")
                        .at(p.span, "trivial threshold")
                        .help("the result is the unconstrained optimum; remove it unless that is what you want"),
                );
            }
            ths.push(v);
            th_spans.push(p.span);
        }
    }
    let name_of = |d: Option<&Decl>, default: &str| match d.map(|d| &d.kind) {
        Some(DeclKind::StartState(i)) | Some(DeclKind::StopAction(i)) => i.name.clone(),
        _ => default.to_string(),
    };
    let start_name = name_of(start_state, "start");
    let stop_name = name_of(stop_action, "stop");
    if let Some(ModelSpec::Explicit(e)) = &model {
        explicit::check_marker_names(e, start_state, stop_action, &start_name, &stop_name, cx);
    }
    unused_propositions(scenario, &decls, grid, cx);
    if let Some(ModelSpec::Grid(g)) = &model {
        grid::redundant_observers(&decls, g, cx);
    }
    let design = design::split(candidates, &mut model, cx);
    let variants = grid::variant_names(scenario);
    Some(Checked {
        name: scenario.name.name.clone(),
        model: model?,
        task: task_f?,
        secret: secret_f?,
        objective,
        thresholds: ths,
        threshold_spans: th_spans,
        start_name,
        stop_name,
        variants,
        observer,
        observer_span: observer_decl.map(|d| d.span),
        design,
    })
}

/// A missing objective or threshold: cheap to find, so found here, not after building.
fn missing_for_compile(scenario: &Scenario, objective: bool, thresholds: bool, supplied: Supplied, cx: &mut Cx) {
    if !objective && !supplied.objective {
        cx.push(
            Diagnostic::error(Code::Objective, "the scenario has no objective, and none is given on the command line")
                .at(scenario.name.span, "no `objective` declaration")
                .help("add `objective opacity` (or `objective transparency`), or pass `--objective opacity` to `opq compile` (and to `opq check`)"),
        );
    }
    if !thresholds && !supplied.thresholds {
        cx.push(
            Diagnostic::error(
                Code::Threshold,
                "the scenario has no task threshold, and none is given on the command line",
            )
            .at(scenario.name.span, "no `thresholds` declaration")
            .help(
                "add `thresholds 0.5` (one or more), or pass `--threshold 0.5` to `opq compile` (and to `opq check`)",
            ),
        );
    }
}

/// Warns about labels (explicit) and regions (grid) that no formula names, neither the
/// scenario's nor any variant's.
fn unused_propositions(scenario: &Scenario, decls: &[Decl], grid: bool, cx: &mut Cx) {
    let mut used: std::collections::HashSet<&str> = Default::default();
    let mut formulas: Vec<&Decl> = Vec::new();
    for d in &scenario.decls {
        formulas.push(d);
        if let DeclKind::Variant { items, .. } = &d.kind {
            formulas.extend(items.iter().filter_map(|i| match i {
                VariantItem::Decl(inner) => Some(inner),
                VariantItem::Without(_) => None,
            }));
        }
    }
    for d in formulas {
        if let DeclKind::Task(f) | DeclKind::Secret(f) = &d.kind {
            f.for_each_atom(&mut |a, _| {
                used.insert(a);
            });
        }
    }
    for d in decls {
        match &d.kind {
            DeclKind::Label { name, .. } if !grid && !used.contains(name.name.as_str()) => cx.push(
                Diagnostic::warning(Code::UnusedLabel, format!("label `{}` is not used by any formula", name.name))
                    .at(name.span, "declared here, never used")
                    .help(format!("use `{}` in the task or the secret, or remove the label", name.name)),
            ),
            DeclKind::Region { name, .. } if grid && name.name != grid::ALARM && !used.contains(name.name.as_str()) => {
                cx.push(
                    Diagnostic::warning(
                        Code::UnusedRegion,
                        format!("region `{}` is not used by any formula", name.name),
                    )
                    .at(name.span, "declared here, never used")
                    .help(format!("use `{}` in the task or the secret, or remove the region", name.name)),
                )
            }
            _ => {}
        }
    }
}
