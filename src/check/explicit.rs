//! Checks of explicit-MDP scenarios: states, actions, transitions, labels, observations.

use super::{Cx, Names, once, preview};
use crate::diag::{Code, Diagnostic};
use crate::syntax::ast::*;

/// `(state, action, successors with their probabilities)`: one row of `transitions`.
pub type TransitionRow = (u32, u32, Vec<(u32, f64)>);

/// A validated explicit MDP, names resolved to dense ids.
#[derive(Clone, Debug)]
pub struct ExplicitSpec {
    pub states: Vec<String>,
    pub actions: Vec<String>,
    pub initial: Vec<(u32, f64)>,
    /// At most one row per state-action pair.
    pub rows: Vec<TransitionRow>,
    /// Extra labels: proposition name and the states where it holds.
    pub labels: Vec<(String, Vec<u32>)>,
    /// The observation partition: `class_of[s]`, and each class's display name.
    pub class_of: Vec<u32>,
    pub class_names: Vec<String>,
    /// Per class: declared `silent` (entering its states emits nothing, semantics.md §3b).
    pub class_silent: Vec<bool>,
    /// `E(· | s)` (semantics.md §3c): per state, the classes emitted on entering it with
    /// their probabilities; empty for a state that emits its own class surely, and empty
    /// altogether when no state is noisy.
    pub noise: Vec<Vec<(u32, f64)>>,
}

impl ExplicitSpec {
    /// Whether entering some state may emit another class than its own.
    pub fn is_noisy(&self) -> bool {
        !self.noise.is_empty()
    }
}

impl ExplicitSpec {
    /// Every state name is a proposition that holds exactly there, besides the labels.
    pub(crate) fn propositions(&self) -> Names {
        let mut n = Names::default();
        let mut cx = Cx::default();
        for s in self.states.iter().chain(self.labels.iter().map(|(l, _)| l)) {
            n.declare(&mut cx, &Ident { name: s.clone(), span: Default::default() }, "proposition");
        }
        n
    }
}

pub(super) fn check(decls: &[Decl], scenario: &Scenario, observer: Observer, cx: &mut Cx) -> Option<ExplicitSpec> {
    let mut states = Names::default();
    let mut actions = Names::default();
    let mut initial: Option<&Decl> = None;
    let mut observe: Option<&Decl> = None;
    let mut any_states = false;
    for d in decls {
        match &d.kind {
            DeclKind::States(ids) => {
                any_states = true;
                for id in ids {
                    states.declare(cx, id, "state");
                }
            }
            DeclKind::Actions(ids) => {
                for id in ids {
                    actions.declare(cx, id, "action");
                }
            }
            DeclKind::Initial(_) => once(cx, &mut initial, d, "initial"),
            DeclKind::Observe(_) => once(cx, &mut observe, d, "observe"),
            _ => {}
        }
    }
    let mut ok = true;
    if !any_states {
        cx.push(
            Diagnostic::error(Code::Missing, "the scenario declares no states")
                .at(scenario.name.span, "no `states` declaration")
                .help("declare the states (`states s1 s2 s3`), or make it a gridworld with `grid W x H`"),
        );
        ok = false;
    }

    // Labels: propositions besides the state names; they share one namespace.
    let mut props = states.clone();
    let mut labels = Vec::new();
    for d in decls {
        if let DeclKind::Label { name, states: members } = &d.kind {
            let declared = props.declare(cx, name, "proposition");
            let ids: Vec<u32> = members.iter().filter_map(|m| states.resolve(cx, m, "state")).collect();
            if declared.is_some() && ids.len() == members.len() {
                labels.push((name.name.clone(), ids));
            } else {
                ok = false;
            }
        }
    }

    // Transition rows.
    let mut rows: Vec<TransitionRow> = Vec::new();
    let mut row_at: std::collections::HashMap<(u32, u32), crate::diag::Span> = Default::default();
    let mut has_incoming = vec![false; states.len()];
    for d in decls {
        let DeclKind::Transitions(trs) = &d.kind else {
            continue;
        };
        for row in trs {
            let s = states.resolve(cx, &row.state, "state");
            let acts: Vec<Option<u32>> = row.actions.iter().map(|a| actions.resolve(cx, a, "action")).collect();
            let what = format!(
                "the row `{} {} -> ...`",
                row.state.name,
                row.actions.iter().map(|a| a.name.as_str()).collect::<Vec<_>>().join(" ")
            );
            let dist =
                cx.distribution(&row.successors, row.span, &what, |i| i.span, |cx, i| states.resolve(cx, i, "state"));
            let Some(s) = s else {
                ok = false;
                continue;
            };
            for (a_id, a) in acts.iter().zip(&row.actions) {
                let Some(a_id) = *a_id else {
                    ok = false;
                    continue;
                };
                if let Some(first) = row_at.insert((s, a_id), a.span) {
                    cx.push(
                        Diagnostic::error(
                            Code::DuplicateRow,
                            format!("state `{}` has two rows for action `{}`", row.state.name, a.name),
                        )
                        .at(a.span, "second row")
                        .also(first, "first row")
                        .help("give each state and action one row listing all successors"),
                    );
                    ok = false;
                    continue;
                }
                if let Some(dist) = &dist {
                    for &(t, p) in dist {
                        if p > 0.0 {
                            has_incoming[t as usize] = true;
                        }
                    }
                    rows.push((s, a_id, dist.clone()));
                }
            }
            ok &= dist.is_some();
        }
    }

    // The initial distribution.
    let init = match initial {
        None => {
            cx.push(
                Diagnostic::error(Code::Missing, "the scenario has no initial state")
                    .at(scenario.name.span, "no `initial` declaration")
                    .help("add `initial s1`, or a distribution such as `initial s1: 0.5, s2: 0.5`"),
            );
            None
        }
        Some(d) => match &d.kind {
            DeclKind::Initial(ws) => cx.distribution(
                ws,
                d.span,
                "the initial distribution",
                |i| i.span,
                |cx, i| states.resolve(cx, i, "state"),
            ),
            _ => None,
        },
    };
    if let Some(init) = &init {
        for &(s, p) in init {
            if p > 0.0 {
                has_incoming[s as usize] = true;
            }
        }
    }

    // The observation partition.
    let mut class_of = vec![u32::MAX; states.len()];
    let mut class_names = Vec::new();
    let mut class_silent = Vec::new();
    let mut silent_spans = Vec::new();
    match observe {
        None => {
            cx.push(
                Diagnostic::error(Code::Missing, "the scenario has no observer")
                    .at(scenario.name.span, "no `observe` declaration")
                    .help("declare what the observer can tell apart, e.g. `observe { s1 | s2 s3 | s4 }`"),
            );
            ok = false;
        }
        Some(d) => {
            let DeclKind::Observe(classes) = &d.kind else { unreachable!() };
            let mut first_span = vec![None; states.len()];
            for (c, class) in classes.iter().enumerate() {
                let members = &class.states;
                class_silent.push(class.silent.is_some());
                silent_spans.push(class.silent);
                for m in members {
                    let Some(s) = states.resolve(cx, m, "state") else {
                        ok = false;
                        continue;
                    };
                    if let Some(prev) = first_span[s as usize] {
                        cx.push(
                            Diagnostic::error(
                                Code::ObservationPartition,
                                format!("state `{}` is in two observation classes", m.name),
                            )
                            .at(m.span, "again here")
                            .also(prev, "first here")
                            .help("observation classes must not overlap: put each state in exactly one class"),
                        );
                        ok = false;
                    } else {
                        first_span[s as usize] = Some(m.span);
                        class_of[s as usize] = c as u32;
                    }
                }
                class_names
                    .push(format!("[{}]", members.iter().map(|m| m.name.as_str()).collect::<Vec<_>>().join(" ")));
            }
            let left: Vec<String> =
                (0..states.len()).filter(|&s| first_span[s].is_none()).map(|s| states.names[s].clone()).collect();
            if !left.is_empty() && any_states {
                cx.push(
                    Diagnostic::error(
                        Code::ObservationPartition,
                        format!(
                            "the observation classes leave out {}: {}",
                            if left.len() == 1 { "a state" } else { "states" },
                            preview(&left)
                        ),
                    )
                    .at(d.keyword, "not a partition of the states")
                    .help(
                        "every state must be in exactly one class; add the missing states (a class may hold one state)",
                    ),
                );
                ok = false;
            }
        }
    }

    // Warn about states nothing reaches (they cannot matter).
    for (s, reached) in has_incoming.iter().enumerate() {
        if !reached && init.is_some() {
            cx.push(
                Diagnostic::warning(Code::Unreachable, format!("state `{}` is never reached", states.names[s]))
                    .at(states.spans[s], "no transition or initial weight leads here")
                    .help("remove it, or add a transition into it"),
            );
        }
    }

    if ok && observer == Observer::Changes {
        ineffective_silent(&rows, &class_of, &silent_spans, &class_names, cx);
    }
    let noise = if ok { noise_rows(decls, &states, &class_of, &class_names, cx) } else { Some(Vec::new()) };
    ok &= noise.is_some();
    let init = init?;
    ok.then_some(ExplicitSpec {
        states: states.names,
        actions: actions.names,
        initial: init,
        rows,
        labels,
        class_of,
        class_names,
        class_silent,
        noise: noise.unwrap_or_default(),
    })
}

/// `noise { s -> t: p, ... }`: each row is a distribution over the classes of the listed
/// states, emitted on entering `s`. Rows that give `s`'s own class surely are dropped, and
/// when none is left the scenario is noiseless.
fn noise_rows(
    decls: &[Decl],
    states: &Names,
    class_of: &[u32],
    class_names: &[String],
    cx: &mut Cx,
) -> Option<Vec<Vec<(u32, f64)>>> {
    let mut noise: Vec<Vec<(u32, f64)>> = vec![Vec::new(); states.len()];
    let mut row_at: Vec<Option<crate::diag::Span>> = vec![None; states.len()];
    let mut ok = true;
    for d in decls {
        let DeclKind::Noise(rows) = &d.kind else { continue };
        for row in rows {
            let s = states.resolve(cx, &row.state, "state");
            let what = format!("the noise of state `{}`", row.state.name);
            let dist =
                cx.distribution(&row.classes, row.span, &what, |i| i.span, |cx, i| states.resolve(cx, i, "state"));
            let (Some(s), Some(dist)) = (s, dist) else {
                ok = false;
                continue;
            };
            if let Some(first) = row_at[s as usize].replace(row.state.span) {
                cx.push(
                    Diagnostic::error(Code::Noise, format!("state `{}` has two noise rows", row.state.name))
                        .at(row.state.span, "second row")
                        .also(first, "first row")
                        .help("give each state one noise row listing every class it may be taken for"),
                );
                ok = false;
                continue;
            }
            // Two states of one class name the same symbol.
            let mut by_class: Vec<(u32, f64)> = Vec::with_capacity(dist.len());
            for (&(t, p), w) in dist.iter().zip(&row.classes) {
                let c = class_of[t as usize];
                if let Some(j) = by_class.iter().position(|e| e.0 == c) {
                    cx.push(
                        Diagnostic::error(
                            Code::Noise,
                            format!("{what} lists the class {} twice", class_names[c as usize]),
                        )
                        .at(w.item.span, "the same class again")
                        .also(row.classes[j].item.span, "first listed here")
                        .help("a state stands for its observation class: list each class once, with its total probability"),
                    );
                    ok = false;
                }
                by_class.push((c, p));
            }
            // The state's own class first (pictures draw the state in it), then by id.
            let own = class_of[s as usize];
            by_class.retain(|e| e.1 > 0.0);
            by_class.sort_by_key(|e| (e.0 != own, e.0));
            if !(by_class.len() == 1 && by_class[0].0 == own) {
                noise[s as usize] = by_class;
            }
        }
    }
    if !ok {
        return None;
    }
    if noise.iter().all(Vec::is_empty) {
        return Some(Vec::new());
    }
    // A class that every state may emit tells the observer nothing (semantics.md §3c).
    let n_classes = class_names.len();
    let mut emitters = vec![0usize; n_classes];
    for (s, e) in noise.iter().enumerate() {
        if e.is_empty() {
            emitters[class_of[s] as usize] += 1;
        } else {
            e.iter().for_each(|&(c, _)| emitters[c as usize] += 1);
        }
    }
    if n_classes > 1
        && let Some(c) = emitters.iter().position(|&n| n == states.len())
        && let Some(d) = decls.iter().find(|d| matches!(d.kind, DeclKind::Noise(_)))
    {
        cx.push(
            Diagnostic::warning(
                Code::UninformativeNoise,
                format!("every state may be taken for the class {}, so seeing it tells the observer nothing", class_names[c]),
            )
            .at(d.keyword, "this noise")
            .help("the observer knows which classes each state may emit, not how likely they are; make some state unable to emit it, or merge the classes"),
        );
    }
    Some(noise)
}

/// Under `observer changes`, a move within a class emits nothing anyway: a silent class
/// that is entered only from its own states (or never) changes no observation word.
fn ineffective_silent(
    rows: &[TransitionRow],
    class_of: &[u32],
    silent: &[Option<crate::diag::Span>],
    names: &[String],
    cx: &mut Cx,
) {
    let mut entered_from_outside = vec![false; silent.len()];
    for (s, _, succ) in rows {
        for &(t, p) in succ {
            let c = class_of[t as usize];
            if p > 0.0 && class_of[*s as usize] != c {
                entered_from_outside[c as usize] = true;
            }
        }
    }
    for (c, sp) in silent.iter().enumerate() {
        if let (Some(sp), false) = (sp, entered_from_outside[c]) {
            cx.push(
                Diagnostic::warning(
                    Code::IneffectiveSilent,
                    format!("declaring the class {} silent changes nothing under `observer changes`", names[c]),
                )
                .at(*sp, "no effect")
                .help("every move into this class comes from the class itself, and `changes` emits nothing for those already; remove `silent`, or use `observer clock`"),
            );
        }
    }
}

/// The start state and stop action names must not clash with declared names.
pub(super) fn check_marker_names(
    e: &ExplicitSpec,
    start: Option<&Decl>,
    stop: Option<&Decl>,
    start_name: &str,
    stop_name: &str,
    cx: &mut Cx,
) {
    if let Some(s) = e.states.iter().find(|s| *s == start_name) {
        let mut d = Diagnostic::error(
            Code::DuplicateName,
            format!("a state is named `{s}`, which is also the name of the start state"),
        );
        if let Some(decl) = start {
            d = d.at(decl.span, "start state named here");
        }
        cx.push(d.help("rename the state, or name the start state otherwise with `start_state NAME`"));
    }
    if let Some(a) = e.actions.iter().find(|a| *a == stop_name) {
        let mut d = Diagnostic::error(
            Code::DuplicateName,
            format!("an action is named `{a}`, which is also the name of the stop action"),
        );
        if let Some(decl) = stop {
            d = d.at(decl.span, "stop action named here");
        }
        cx.push(d.help("rename the action, or name the stop action otherwise with `stop_action NAME`"));
    }
}
