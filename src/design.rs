//! The defender's design problem (semantics.md §7): which candidate sensors and drones
//! to deploy within the budget, so that the robot's best answer leaves it the least to
//! hide (`opacity`) or lets it be seen best (`transparency`).
//!
//! Every design is compiled exactly as `opq compile` compiles the scenario with the
//! design's candidates written in as fixed sensors and drones ([`pipeline::compile_checked`]
//! on the checked scenario of the design), so a design's numbers are `compile`'s, bit for
//! bit. Designs share the checked scenario, the task and secret DFAs and, per set of drones,
//! the largest task probability ([`pipeline::Shared`]), and run on all cores.
//!
//! The search, exact at every threshold:
//! 1. Monotonicity: a larger observer never leaves the robot more to hide, so the best
//!    value is reached by a *maximal* affordable design (one that cannot afford another
//!    candidate). Only maximal designs are ranked.
//! 2. Bounds: the value of any superset (affordable or not) bounds every design inside
//!    it. When there are many maximal designs, the full observer and each "all but one
//!    candidate" observer are solved first; a design is pruned when its bound shows it
//!    strictly worse (by more than [`TIE`]) than the `top`-th best found so far at every
//!    threshold.
//! 3. Ties: a smaller design may tie a best one (a candidate that adds nothing at this
//!    threshold). From each best maximal design the search removes one candidate at a
//!    time and keeps going while the value still ties; by monotonicity this finds every
//!    tying design, so the cheapest design that reaches the best value is listed first.

use crate::check::design::{CandidateKind, DesignSpec};
use crate::check::{Checked, ModelSpec, grid::GridSpec};
use crate::diag::{Code, Diagnostic};
use crate::pipeline::{self, Files, Options, Shared};
use crate::syntax::ast::Objective;
use std::collections::HashMap;
use std::time::Instant;

/// Two values closer than this are a tie.
pub const TIE: f64 = 1e-9;

/// The default of `--max-designs`: the most designs one search may solve.
pub const DEFAULT_MAX_DESIGNS: usize = 1024;

/// Designs are sets of candidates held as bit masks.
pub const MAX_CANDIDATES: usize = 63;

/// The most affordable designs counted before the count itself is refused.
const MAX_ENUMERATED: usize = 1 << 22;

/// Designs solved per round of the bounded search (fixed, so that the counts of solved
/// and pruned designs do not depend on the machine's cores).
const ROUND: usize = 4;

/// What `opq design` is asked.
#[derive(Clone, Debug)]
pub struct DesignOptions {
    /// The objective, thresholds, variant, solver and size limits, as for `compile`.
    pub compile: Options,
    /// Overrides the file's `budget`.
    pub budget: Option<u64>,
    /// How many of the best maximal designs to rank at each threshold.
    pub top: usize,
    /// Prune with monotonicity and bounds (false: solve every affordable design).
    pub prune: bool,
    /// The most designs to solve (`--max-designs`).
    pub max_designs: usize,
}

impl Default for DesignOptions {
    fn default() -> Self {
        DesignOptions {
            compile: Options::default(),
            budget: None,
            top: 1,
            prune: true,
            max_designs: DEFAULT_MAX_DESIGNS,
        }
    }
}

/// A design with its value at one threshold.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Ranked {
    /// The chosen candidates, in file order.
    pub candidates: Vec<String>,
    pub cost: u64,
    /// `V(D, ε)`: `PH` for opacity, `PT` for transparency.
    pub value: f64,
    /// The robot's task probability under its best answer.
    pub task_probability: f64,
    /// True when the design cannot afford another candidate.
    pub maximal: bool,
    #[serde(skip)]
    pub mask: u64,
}

/// The answer at one threshold.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ThresholdAnswer {
    pub threshold: f64,
    /// The best value any design reaches.
    pub value: f64,
    /// Every design that reaches it (within [`TIE`]), cheapest first.
    pub best: Vec<Ranked>,
    /// The `top` best maximal designs, best first.
    pub ranking: Vec<Ranked>,
    /// False when the search for ties stopped at `--max-designs` (a warning says so).
    pub ties_complete: bool,
}

/// How much of the design space was solved.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Counts {
    /// Affordable designs, the empty one included.
    pub designs: u64,
    /// Affordable designs that cannot afford another candidate.
    pub maximal: u64,
    /// Designs compiled and solved.
    pub solved: u64,
    /// Unaffordable observers solved for their bounds.
    pub bounds: u64,
    /// Maximal designs pruned by a bound.
    pub pruned_by_bound: u64,
    /// Designs never solved: not maximal and not tying a best one, or pruned.
    pub not_solved: u64,
}

/// A candidate as the answer lists it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct CandidateInfo {
    pub name: String,
    pub kind: CandidateKind,
    pub cost: u64,
}

/// The answer of a design search.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Answer {
    pub scenario: String,
    pub objective: &'static str,
    pub budget: u64,
    pub candidates: Vec<CandidateInfo>,
    pub thresholds: Vec<ThresholdAnswer>,
    pub counts: Counts,
    /// Wall-clock time of the search, in milliseconds (not part of the printed result).
    #[serde(skip)]
    pub millis: f64,
    /// The fixed gridworld and the candidates, to draw a design.
    #[serde(skip)]
    pub grid: GridSpec,
    #[serde(skip)]
    pub spec: DesignSpec,
}

impl Answer {
    /// The gridworld of a design: the fixed sensors and drones plus its candidates.
    pub fn deployed(&self, mask: u64) -> GridSpec {
        self.spec.deploy(&self.grid, &chosen(mask, self.spec.candidates.len()))
    }

    /// The design named by a list of candidate names, or why not.
    pub fn design_named(&self, names: &[String]) -> Result<u64, Diagnostic> {
        named(&self.spec, names, self.budget)
    }
}

fn chosen(mask: u64, n: usize) -> Vec<bool> {
    (0..n).map(|i| mask >> i & 1 == 1).collect()
}

fn names_of(spec: &DesignSpec, mask: u64) -> Vec<String> {
    spec.candidates.iter().enumerate().filter(|(i, _)| mask >> i & 1 == 1).map(|(_, c)| c.name.clone()).collect()
}

fn cost_of(costs: &[u64], mask: u64) -> u64 {
    costs.iter().enumerate().filter(|(i, _)| mask >> i & 1 == 1).map(|(_, c)| c).fold(0u64, |a, &c| a.saturating_add(c))
}

/// The mask of the candidates `names`, checked against the budget.
fn named(spec: &DesignSpec, names: &[String], budget: u64) -> Result<u64, Diagnostic> {
    let mut mask = 0u64;
    for n in names {
        match spec.candidates.iter().position(|c| &c.name == n) {
            Some(i) => mask |= 1 << i,
            None => {
                let all: Vec<&str> = spec.candidates.iter().map(|c| c.name.as_str()).collect();
                let help = match crate::diag::suggest(n, all.iter().copied()) {
                    Some(s) => format!("did you mean `{s}`?"),
                    None => format!("the candidates are {}", all.join(", ")),
                };
                return Err(
                    Diagnostic::error(Code::Design, format!("`{n}` is not a candidate of this scenario")).help(help)
                );
            }
        }
    }
    let costs: Vec<u64> = spec.candidates.iter().map(|c| c.cost).collect();
    let cost = cost_of(&costs, mask);
    if cost > budget {
        return Err(Diagnostic::error(
            Code::Design,
            format!("the design {} costs {cost}, over the budget of {budget}", names.join(" + ")),
        )
        .help("drop a candidate, or raise the budget with `--budget`"));
    }
    Ok(mask)
}

/// Every affordable design, in increasing mask order; `None` past [`MAX_ENUMERATED`].
/// Iterative: each affordable set is pushed once, from its largest candidate.
fn affordable(costs: &[u64], budget: u64) -> Option<Vec<u64>> {
    let mut out = Vec::new();
    let mut stack: Vec<(usize, u64, u64)> = vec![(0, 0, 0)];
    while let Some((next, mask, cost)) = stack.pop() {
        if out.len() >= MAX_ENUMERATED {
            return None;
        }
        out.push(mask);
        for (i, &c) in costs.iter().enumerate().skip(next) {
            if let Some(total) = cost.checked_add(c).filter(|&t| t <= budget) {
                stack.push((i + 1, mask | 1 << i, total));
            }
        }
    }
    out.sort_unstable();
    Some(out)
}

fn is_maximal(costs: &[u64], budget: u64, mask: u64) -> bool {
    let cost = cost_of(costs, mask);
    costs.iter().enumerate().all(|(i, &c)| mask >> i & 1 == 1 || cost.checked_add(c).is_none_or(|t| t > budget))
}

/// One solved observer: per threshold, the value and the task probability.
type Values = Vec<(f64, f64)>;

/// The compilation of one design (or bound observer), as `compile` would do it.
/// The observers solved so far.
struct Search<'a> {
    solver: &'a Solver<'a>,
    solved: HashMap<u64, Values>,
    fallbacks: Vec<Diagnostic>,
}

impl Search<'_> {
    /// Solves `masks` on all cores; an error of any design stops the search. `bound`
    /// observers that fail (one past a size limit, say) only lose their bound.
    fn run(&mut self, masks: &[u64], bound: bool) -> Result<(), Vec<Diagnostic>> {
        let results = crate::parallel::map(masks, |&m| self.solver.solve(m));
        for (&m, r) in masks.iter().zip(results) {
            match r {
                Ok((v, w)) => {
                    self.fallbacks.extend(w);
                    self.solved.insert(m, v);
                }
                Err(mut e) if !bound => {
                    // Which design failed: a size limit, say, may hold for some designs only.
                    let names = names_of(self.solver.spec, m);
                    let shown = if names.is_empty() { "of no candidate".to_string() } else { names.join(" + ") };
                    e.push(
                        Diagnostic::error(Code::Design, format!("`opq design` stopped at the design {shown}: it does not compile"))
                            .help("the diagnostics before this one are that design's; `opq compile` of the scenario with its candidates written in shows the same"),
                    );
                    return Err(e);
                }
                Err(_) => {}
            }
        }
        Ok(())
    }
}

struct Solver<'a> {
    source: &'a str,
    checked: &'a Checked,
    grid: &'a GridSpec,
    spec: &'a DesignSpec,
    opts: &'a Options,
    shared: Shared,
}

impl Solver<'_> {
    fn solve(&self, mask: u64) -> Result<(Values, Vec<Diagnostic>), Vec<Diagnostic>> {
        let mut c = self.checked.clone();
        c.design = None;
        c.model = ModelSpec::Grid(self.spec.deploy(self.grid, &chosen(mask, self.spec.candidates.len())));
        let (compiled, warnings) =
            pipeline::compile_checked(self.source, c, Vec::new(), self.opts, &self.shared, Instant::now())?;
        // A design's own warnings (a trivial observer, say) are about that observer, not
        // the file; only a solver's fallback is passed on.
        let kept = warnings.into_iter().filter(|d| d.code == Code::SolverFallback).collect();
        Ok((compiled.results.iter().map(|r| (r.value, r.task_probability)).collect(), kept))
    }
}

/// The defender's score of a value: smaller is better for the defender.
fn score(objective: Objective, v: f64) -> f64 {
    match objective {
        Objective::Opacity => v,
        Objective::Transparency => -v,
    }
}

/// Solves `source`'s design problem. Errors are the file's, the budget's, a limit's
/// (before anything is solved) or a design's compilation's.
pub fn design(source: &str, files: &Files, opts: &DesignOptions) -> Result<(Answer, Vec<Diagnostic>), Vec<Diagnostic>> {
    let t0 = Instant::now();
    let copts = &opts.compile;
    let given = pipeline::given_threshold_errors(copts.thresholds.as_deref().unwrap_or(&[]));
    let (checked, mut warnings) = pipeline::front_end_for(source, copts.variant.as_deref(), files, copts.supplied());
    let checked = match checked {
        Some(c) if given.is_empty() => c,
        _ => return Err(given.into_iter().chain(warnings).collect()),
    };
    let (Some(spec), ModelSpec::Grid(grid)) = (checked.design.clone(), &checked.model) else {
        return Err(vec![
            Diagnostic::error(Code::Design, "the scenario has no candidates: there is nothing to design")
                .help("mark the sensors and drones the defender may deploy with `candidate`, as in `candidate sensor s6 binary covers 4 5 cost 2`, and give a `budget`"),
        ]);
    };
    let n = spec.candidates.len();
    let budget_span = spec.budget.map(|b| b.1);
    let budget = match (opts.budget, spec.budget) {
        (Some(b), _) => {
            let mut diags = Vec::new();
            crate::check::design::budget_diagnostics(&spec.candidates, b, None, &mut diags);
            if crate::diag::has_errors(&diags) {
                return Err(diags);
            }
            // The file's own budget warnings no longer apply.
            warnings.retain(|d| !over_budget(d));
            warnings.extend(diags);
            b
        }
        (None, Some((b, _))) => b,
        (None, None) => {
            let mut d = Diagnostic::error(Code::Design, "the scenario has candidates but no budget")
                .help("add `budget 3` to the file (what the defender may spend), or pass `--budget 3`");
            if let Some(c) = spec.candidates.first() {
                d = d.at(c.span, "a candidate");
            }
            return Err(vec![d]);
        }
    };
    let refuse = |what: String, limit: u64| -> Vec<Diagnostic> {
        let mut d = Diagnostic::error(Code::Limit, format!("{what}, over the limit of {}", crate::limit::group(limit)))
            .help("lower the budget, drop candidates, or raise `--max-designs` if the time is there");
        if let Some(sp) = budget_span {
            d = d.at(sp, format!("budget {budget}"));
        }
        for c in &spec.candidates {
            d = d.also(c.span, format!("candidate `{}`, cost {}", c.name, c.cost));
        }
        vec![d]
    };
    if n > MAX_CANDIDATES {
        return Err(refuse(format!("the scenario has {n} candidates"), MAX_CANDIDATES as u64));
    }
    let costs: Vec<u64> = spec.candidates.iter().map(|c| c.cost).collect();
    let Some(all_designs) = affordable(&costs, budget) else {
        return Err(refuse(
            format!(
                "the {n} candidates have more than {} affordable designs within budget {budget}",
                crate::limit::group(MAX_ENUMERATED as u64)
            ),
            opts.max_designs as u64,
        ));
    };
    let maximal: Vec<u64> = all_designs.iter().copied().filter(|&m| is_maximal(&costs, budget, m)).collect();
    let full: u64 = if n == 64 { u64::MAX } else { (1u64 << n) - 1 };
    let use_bounds = opts.prune && maximal.len() > n + 1;
    let planned = if opts.prune { maximal.len() + if use_bounds { n + 1 } else { 0 } } else { all_designs.len() };
    if planned > opts.max_designs {
        let what = if opts.prune {
            format!(
                "`opq design` would solve {} observers ({} maximal designs of {n} candidates within budget {budget}{})",
                crate::limit::group(planned as u64),
                crate::limit::group(maximal.len() as u64),
                if use_bounds { ", and their bounds" } else { "" }
            )
        } else {
            format!(
                "`opq design --no-prune` would solve all {} affordable designs of {n} candidates within budget {budget}",
                crate::limit::group(planned as u64)
            )
        };
        return Err(refuse(what, opts.max_designs as u64));
    }

    let Some(obj) = copts.objective.or(checked.objective) else {
        return Err(vec![
            Diagnostic::error(Code::Objective, "no objective: the file gives none and neither does the command line")
                .help("add `objective opacity` (or `transparency`) to the file, or pass `--objective opacity`"),
        ]);
    };
    let solver = Solver { source, checked: &checked, grid, spec: &spec, opts: copts, shared: Shared::default() };
    let mut counts = Counts { designs: all_designs.len() as u64, maximal: maximal.len() as u64, ..Counts::default() };
    let mut search = Search { solver: &solver, solved: HashMap::new(), fallbacks: Vec::new() };
    let solved = |search: &Search| -> usize { search.solved.len() };

    let mut candidates_to_rank: Vec<u64> = Vec::new();
    if !opts.prune {
        search.run(&all_designs, false)?;
        candidates_to_rank = maximal.clone();
    } else {
        // Bounds: the full observer and every "all but one" observer.
        let mut bound_masks: Vec<u64> = Vec::new();
        if use_bounds {
            bound_masks.push(full);
            bound_masks.extend((0..n).map(|i| full & !(1 << i)));
            bound_masks.retain(|&m| cost_of(&costs, m) > budget);
            search.run(&bound_masks, true)?;
            counts.bounds = bound_masks.iter().filter(|m| search.solved.contains_key(m)).count() as u64;
        }
        let n_thresholds = search.solved.values().next().map_or(0, Vec::len);
        // A lower bound of a design's score at each threshold, from the solved supersets.
        let lower = |m: u64, solved: &HashMap<u64, Values>| -> Vec<f64> {
            let mut lb = vec![f64::NEG_INFINITY; n_thresholds];
            for u in &bound_masks {
                if u & m == m
                    && let Some(v) = solved.get(u)
                {
                    for (l, (val, _)) in lb.iter_mut().zip(v) {
                        *l = l.max(score(obj, *val));
                    }
                }
            }
            lb
        };
        let mut queue: Vec<(Vec<f64>, u64)> = maximal.iter().map(|&m| (lower(m, &search.solved), m)).collect();
        queue.sort_by(|a, b| {
            let ka = a.0.first().copied().unwrap_or(f64::NEG_INFINITY);
            let kb = b.0.first().copied().unwrap_or(f64::NEG_INFINITY);
            ka.total_cmp(&kb).then(a.1.cmp(&b.1))
        });
        let top = opts.top.max(1);
        for round in queue.chunks(ROUND) {
            // The `top`-th best score among the ranked designs so far, per threshold.
            let kth: Vec<f64> = match candidates_to_rank.first().and_then(|m| search.solved.get(m)) {
                Some(v) => (0..v.len())
                    .map(|t| {
                        let mut s: Vec<f64> =
                            candidates_to_rank.iter().map(|m| score(obj, search.solved[m][t].0)).collect();
                        s.sort_by(f64::total_cmp);
                        s.get(top - 1).copied().unwrap_or(f64::INFINITY)
                    })
                    .collect(),
                None => Vec::new(),
            };
            let mut todo = Vec::new();
            for (lb, m) in round {
                if search.solved.contains_key(m) {
                    candidates_to_rank.push(*m);
                    continue;
                }
                let prunable =
                    !kth.is_empty() && lb.len() == kth.len() && lb.iter().zip(&kth).all(|(l, k)| *l > k + TIE);
                if prunable {
                    counts.pruned_by_bound += 1;
                } else {
                    todo.push(*m);
                }
            }
            search.run(&todo, false)?;
            candidates_to_rank.extend(todo);
        }
    }
    let n_thresholds = candidates_to_rank.first().and_then(|m| search.solved.get(m)).map_or(0, Vec::len);
    let thresholds: Vec<f64> = match &copts.thresholds {
        Some(t) => t.clone(),
        None => checked.thresholds.clone(),
    };
    // The best score per threshold among the maximal designs.
    let best: Vec<f64> = (0..n_thresholds)
        .map(|t| candidates_to_rank.iter().map(|m| score(obj, search.solved[m][t].0)).fold(f64::INFINITY, f64::min))
        .collect();
    let ties_at = |m: u64, t: usize, solved: &HashMap<u64, Values>| {
        solved.get(&m).is_some_and(|v| score(obj, v[t].0) <= best[t] + TIE)
    };
    // Ties: from each tying design, the designs with one candidate fewer, while they tie.
    let mut ties_complete = true;
    if opts.prune {
        let mut frontier: Vec<u64> = candidates_to_rank
            .iter()
            .copied()
            .filter(|&m| (0..n_thresholds).any(|t| ties_at(m, t, &search.solved)))
            .collect();
        let mut seen: std::collections::HashSet<u64> = frontier.iter().copied().collect();
        while !frontier.is_empty() {
            let mut next: Vec<u64> = Vec::new();
            for &m in &frontier {
                for i in 0..n {
                    let sub = m & !(1 << i);
                    if sub != m && seen.insert(sub) {
                        next.push(sub);
                    }
                }
            }
            next.sort_unstable();
            // Keep only the subsets of designs that tie at some threshold where the parent ties.
            let todo: Vec<u64> = next.iter().copied().filter(|m| !search.solved.contains_key(m)).collect();
            let room = opts.max_designs.saturating_sub(solved(&search));
            if todo.len() > room {
                ties_complete = false;
                break;
            }
            search.run(&todo, false)?;
            frontier = next.into_iter().filter(|&m| (0..n_thresholds).any(|t| ties_at(m, t, &search.solved))).collect();
        }
    }
    let Search { solved, fallbacks, .. } = search;
    let ranked = |m: u64, t: usize| {
        let (value, task_probability) = solved[&m][t];
        Ranked {
            candidates: names_of(&spec, m),
            cost: cost_of(&costs, m),
            value,
            task_probability,
            maximal: is_maximal(&costs, budget, m),
            mask: m,
        }
    };
    let key = |r: &Ranked| (r.cost, r.candidates.len(), r.mask.reverse_bits());
    let mut answers = Vec::new();
    for t in 0..n_thresholds {
        let mut ranking: Vec<Ranked> = candidates_to_rank.iter().map(|&m| ranked(m, t)).collect();
        ranking.sort_by(|a, b| score(obj, a.value).total_cmp(&score(obj, b.value)).then(key(a).cmp(&key(b))));
        ranking.truncate(opts.top.max(1));
        let mut ties: Vec<Ranked> =
            all_designs.iter().copied().filter(|&m| ties_at(m, t, &solved)).map(|m| ranked(m, t)).collect();
        ties.sort_by_key(key);
        answers.push(ThresholdAnswer {
            threshold: thresholds.get(t).copied().unwrap_or(f64::NAN),
            value: ranking.first().map_or(f64::NAN, |r| r.value),
            best: ties,
            ranking,
            ties_complete,
        });
    }
    if !ties_complete {
        warnings.push(
            Diagnostic::warning(Code::Limit, "the search for designs that tie the best stopped at `--max-designs`: smaller tying designs may be missing")
                .help("raise `--max-designs` to list every tie"),
        );
    }
    let solved_designs = solved.keys().filter(|&&m| cost_of(&costs, m) <= budget).count() as u64;
    counts.solved = solved_designs;
    counts.not_solved = counts.designs - solved_designs;
    warnings.extend(fallbacks);
    crate::diag::sort(&mut warnings);
    let answer = Answer {
        scenario: match &copts.variant {
            Some(v) => format!("{}/{v}", checked.name),
            None => checked.name.clone(),
        },
        objective: obj.as_str(),
        budget,
        candidates: spec
            .candidates
            .iter()
            .map(|c| CandidateInfo { name: c.name.clone(), kind: c.kind, cost: c.cost })
            .collect(),
        thresholds: answers,
        counts,
        millis: t0.elapsed().as_secs_f64() * 1e3,
        grid: grid.clone(),
        spec: spec.clone(),
    };
    Ok((answer, warnings))
}

/// The most budgets [`by_budget`] sweeps.
pub const MAX_BUDGETS: usize = 64;

/// The warning that a candidate costs more than the budget (check/design.rs).
fn over_budget(d: &Diagnostic) -> bool {
    d.code == Code::Design && d.message.contains("more than the whole budget")
}

/// The best design at every budget from the cheapest candidate's cost to the cost of all
/// candidates (at most [`MAX_BUDGETS`] budgets, evenly spread past that): the value
/// of the best design against the budget. `opts.budget` is ignored.
pub fn by_budget(
    source: &str,
    files: &Files,
    opts: &DesignOptions,
) -> Result<(Vec<Answer>, Vec<Diagnostic>), Vec<Diagnostic>> {
    let (checked, diags) =
        pipeline::front_end_for(source, opts.compile.variant.as_deref(), files, opts.compile.supplied());
    let Some(spec) = checked.and_then(|c| c.design) else {
        // The single search says what is missing, with its own diagnostics.
        let mut o = opts.clone();
        o.budget = Some(u64::MAX);
        return design(source, files, &o).and(Err(diags));
    };
    let costs: Vec<u64> = spec.candidates.iter().map(|c| c.cost).collect();
    let lo = costs.iter().copied().min().unwrap_or(0);
    let hi = costs.iter().fold(0u64, |a, &c| a.saturating_add(c));
    let span = hi - lo;
    let budgets: Vec<u64> = if span < MAX_BUDGETS as u64 {
        (lo..=hi).collect()
    } else {
        let mut b: Vec<u64> = (0..MAX_BUDGETS as u64)
            .map(|i| lo + (span as u128 * i as u128 / (MAX_BUDGETS as u128 - 1)) as u64)
            .collect();
        b.dedup();
        b
    };
    let mut answers = Vec::new();
    let mut warnings = Vec::new();
    for b in budgets {
        let (a, w) = design(source, files, &DesignOptions { budget: Some(b), ..opts.clone() })?;
        // The sweep starts at the cheapest candidate: the dearer ones are over its
        // first budgets by design, not by mistake.
        for d in w.into_iter().filter(|d| !over_budget(d)) {
            if !warnings.contains(&d) {
                warnings.push(d);
            }
        }
        answers.push(a);
    }
    Ok((answers, warnings))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn affordable_designs_are_every_subset_within_the_budget() {
        let costs = [1, 2, 2, 3];
        let got = affordable(&costs, 4).unwrap();
        let want: Vec<u64> = (0u64..16).filter(|&m| cost_of(&costs, m) <= 4).collect();
        assert_eq!(got, want);
        let maximal: Vec<u64> = got.iter().copied().filter(|&m| is_maximal(&costs, 4, m)).collect();
        // {0,1} {0,2} {0,3} {1,2}: each cannot afford any other candidate.
        assert_eq!(maximal, vec![0b0011, 0b0101, 0b0110, 0b1001]);
    }
}
