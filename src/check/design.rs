//! Checks of the defender's design problem (semantics.md §7): `candidate` sensors and
//! drones with their costs, and the `budget`.
//!
//! The checker sees every candidate as a plain sensor or drone (so a candidate is
//! validated exactly like a fixed one); the [`Checked`](super::Checked) scenario then
//! holds the fixed ones only, and [`DesignSpec`] the rest, from which
//! [`DesignSpec::deploy`] builds the scenario of any design.

use super::{Cx, ModelSpec, once};
use crate::check::grid::{Drone, GridSpec, Sensor};
use crate::diag::{Code, Diagnostic, Span};
use crate::syntax::ast::*;

/// Whether a candidate is a static sensor or a drone.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum CandidateKind {
    Sensor,
    Drone,
}

/// One candidate, as declared.
#[derive(Clone, Debug)]
pub struct Candidate {
    pub name: String,
    pub kind: CandidateKind,
    pub cost: u64,
    /// The whole declaration, `candidate` to the cost.
    pub span: Span,
    pub name_span: Span,
}

/// The candidates of a gridworld and its budget, with every sensor and drone (fixed and
/// candidate) in file order.
#[derive(Clone, Debug)]
pub struct DesignSpec {
    pub candidates: Vec<Candidate>,
    /// The file's `budget` and where it was written.
    pub budget: Option<(u64, Span)>,
    /// Every sensor and drone, fixed and candidate, in file order.
    sensors: Vec<Sensor>,
    drones: Vec<Drone>,
    /// For each of `sensors` / `drones`: its candidate's index, `None` for a fixed one.
    sensor_candidate: Vec<Option<usize>>,
    drone_candidate: Vec<Option<usize>>,
}

impl DesignSpec {
    /// The gridworld of design `chosen` (one flag per candidate): the fixed sensors and
    /// drones plus the chosen candidates, in file order, exactly as if the chosen ones
    /// had been written without `candidate` and the others left out.
    pub fn deploy(&self, base: &GridSpec, chosen: &[bool]) -> GridSpec {
        let keep = |c: &Option<usize>| c.is_none_or(|i| chosen.get(i).copied().unwrap_or(false));
        let mut g = base.clone();
        g.sensors =
            self.sensors.iter().zip(&self.sensor_candidate).filter(|(_, c)| keep(c)).map(|(s, _)| s.clone()).collect();
        g.drones =
            self.drones.iter().zip(&self.drone_candidate).filter(|(_, c)| keep(c)).map(|(d, _)| d.clone()).collect();
        g
    }

    /// The sensor of candidate `i`, when it is a sensor.
    pub fn sensor(&self, i: usize) -> Option<&Sensor> {
        self.sensor_candidate.iter().position(|&c| c == Some(i)).map(|j| &self.sensors[j])
    }

    /// The drone of candidate `i`, when it is a drone.
    pub fn drone(&self, i: usize) -> Option<&Drone> {
        self.drone_candidate.iter().position(|&c| c == Some(i)).map(|j| &self.drones[j])
    }
}

/// What [`unwrap`] found: the candidates' names, costs and spans, and the budget.
pub(super) struct Declared {
    candidates: Vec<Candidate>,
    budget: Option<(u64, Span)>,
    budget_keyword: Option<Span>,
}

/// Replaces each `candidate` declaration by the sensor or drone it declares, so that the
/// checker validates candidates like any other sensor or drone; removes `budget`.
pub(super) fn unwrap(decls: Vec<Decl>, cx: &mut Cx) -> (Vec<Decl>, Declared) {
    let mut out = Vec::with_capacity(decls.len());
    let mut candidates = Vec::new();
    let mut budget_decl: Option<&Decl> = None;
    for d in &decls {
        if matches!(d.kind, DeclKind::Budget(_)) {
            once(cx, &mut budget_decl, d, "budget");
        }
    }
    let budget = budget_decl.and_then(|d| match d.kind {
        DeclKind::Budget(c) => Some((c.value, c.span)),
        _ => None,
    });
    let budget_keyword = budget_decl.map(|d| d.keyword);
    for d in &decls {
        match &d.kind {
            DeclKind::Candidate { decl, cost } => {
                let (name, kind) = match &decl.kind {
                    DeclKind::Sensor { name, .. } => (name, CandidateKind::Sensor),
                    DeclKind::Drone { name, .. } => (name, CandidateKind::Drone),
                    _ => continue,
                };
                candidates.push(Candidate {
                    name: name.name.clone(),
                    kind,
                    cost: cost.map_or(1, |c| c.value),
                    span: d.span,
                    name_span: name.span,
                });
                out.push((**decl).clone());
            }
            DeclKind::Budget(_) => {}
            _ => out.push(d.clone()),
        }
    }
    (out, Declared { candidates, budget, budget_keyword })
}

/// Splits the checked gridworld into the fixed part (returned in `model`) and the
/// design problem, and reports what is wrong or useless about the candidates.
pub(super) fn split(declared: Declared, model: &mut Option<ModelSpec>, cx: &mut Cx) -> Option<DesignSpec> {
    let Declared { candidates, budget, budget_keyword } = declared;
    if candidates.is_empty() {
        if let Some(kw) = budget_keyword {
            cx.push(
                Diagnostic::warning(Code::Design, "a budget but no candidates: there is nothing to choose")
                    .at(kw, "budget without candidates")
                    .help("mark the sensors or drones the defender may deploy with `candidate`, or remove the budget"),
            );
        }
        return None;
    }
    if let Some((b, sp)) = budget {
        budget_diagnostics(&candidates, b, Some(sp), cx);
    }
    let Some(ModelSpec::Grid(g)) = model else { return None };
    let index_of = |name: &str| candidates.iter().position(|c| c.name == name);
    let sensor_candidate: Vec<Option<usize>> = g.sensors.iter().map(|s| index_of(&s.name)).collect();
    let drone_candidate: Vec<Option<usize>> = g.drones.iter().map(|d| index_of(&d.name)).collect();
    let spec = DesignSpec {
        budget,
        sensors: g.sensors.clone(),
        drones: g.drones.clone(),
        sensor_candidate,
        drone_candidate,
        candidates,
    };
    g.sensors = spec.deploy(g, &[]).sensors;
    g.drones = spec.deploy(g, &[]).drones;
    useless_candidates(&spec, g, cx);
    Some(spec)
}

/// A budget no candidate fits (an error: no design but the empty one) and candidates
/// dearer than the whole budget (a warning: never deployed). `budget_span` is `None` for a
/// budget given on the command line.
pub fn budget_diagnostics(
    candidates: &[Candidate],
    budget: u64,
    budget_span: Option<Span>,
    cx_push: &mut impl Extend<Diagnostic>,
) {
    let over: Vec<&Candidate> = candidates.iter().filter(|c| c.cost > budget).collect();
    if over.len() == candidates.len() {
        let cheapest = candidates.iter().map(|c| c.cost).min().unwrap_or(0);
        let mut d = Diagnostic::error(
            Code::Design,
            format!("no candidate fits the budget of {budget}: the cheapest costs {cheapest}"),
        )
        .help(format!("raise the budget to at least {cheapest}, or lower the costs"));
        if let Some(sp) = budget_span {
            d = d.at(sp, "too small for any candidate");
        }
        for c in &over {
            d = d.also(c.span, format!("costs {}", c.cost));
        }
        cx_push.extend([d]);
        return;
    }
    for c in over {
        let mut d = Diagnostic::warning(
            Code::Design,
            format!(
                "candidate `{}` costs {}, more than the whole budget of {budget}: no design can deploy it",
                c.name, c.cost
            ),
        )
        .at(c.span, "never affordable")
        .help(format!("lower its cost, raise the budget to at least {}, or remove the candidate", c.cost));
        if let Some(sp) = budget_span {
            d = d.also(sp, "the budget");
        }
        cx_push.extend([d]);
    }
}

impl Extend<Diagnostic> for Cx {
    fn extend<I: IntoIterator<Item = Diagnostic>>(&mut self, iter: I) {
        iter.into_iter().for_each(|d| self.push(d));
    }
}

/// Warns about candidate sensors whose reading the fixed static sensors always determine:
/// deploying one never changes an observation word, so it only costs. (The fixed drones'
/// cameras are left out of the comparison, so the warning is never wrong; a candidate
/// already reported as repeating another sensor is not reported again.)
fn useless_candidates(spec: &DesignSpec, fixed: &GridSpec, cx: &mut Cx) {
    let n = fixed.cells() as usize;
    // Each open cell's signature under the fixed sensors: the cells of one class look the
    // same to them. Classes are numbered by their first cell.
    let mut class: Vec<u32> = vec![0; n];
    for s in &fixed.sensors {
        let mut covered = vec![false; n];
        s.cover.iter().for_each(|&c| covered[c as usize] = true);
        // Refine: a binary sensor splits classes in two, a precise one isolates its cells.
        let mut first_of: std::collections::HashMap<(u32, u64), u32> = std::collections::HashMap::new();
        for c in 0..n {
            let key = match (s.kind, covered[c]) {
                (SensorKind::Precise, true) => (class[c], c as u64 + 1),
                (_, cov) => (class[c], cov as u64 * (n as u64 + 1)),
            };
            class[c] = *first_of.entry(key).or_insert(c as u32);
        }
    }
    let open: Vec<usize> = (0..n).filter(|&c| !fixed.wall[c]).collect();
    let mut size = vec![0u32; n];
    open.iter().for_each(|&c| size[class[c] as usize] += 1);
    for (i, cand) in spec.candidates.iter().enumerate() {
        let Some(s) = spec.sensor(i) else { continue };
        let already = cx
            .diags
            .iter()
            .any(|d| d.code == Code::UnusedSensor && d.primary.as_ref().is_some_and(|p| p.0 == cand.name_span));
        if already {
            continue;
        }
        let mut covered = vec![false; n];
        s.cover.iter().for_each(|&c| covered[c as usize] = true);
        let determined = match s.kind {
            // Every class lies wholly inside or wholly outside the coverage.
            SensorKind::Binary => {
                let mut inside: Vec<Option<bool>> = vec![None; n];
                open.iter().all(|&c| *inside[class[c] as usize].get_or_insert(covered[c]) == covered[c])
            }
            // Every covered cell is alone in its class.
            SensorKind::Precise => s.cover.iter().all(|&c| size[class[c as usize] as usize] == 1),
        };
        if determined {
            cx.push(
                Diagnostic::warning(
                    Code::Design,
                    format!("candidate `{}` can never change what the observer sees: the fixed sensors already tell its reading", cand.name),
                )
                .at(cand.span, "deploying it changes no observation")
                .help("remove the candidate, or let it cover cells the fixed sensors do not tell apart"),
            );
        }
    }
}
