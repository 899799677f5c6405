//! Stage 7: the occupancy LP (Eq. (1) of the paper, with semantics.md §5), solved
//! exactly, and verified before it is reported.
//!
//! # Keeping the LP well posed
//! Reward-free cycles (state `s4` looping forever) make the feasible set unbounded: the
//! occupancy of a choice inside an end component can grow without changing the
//! objective. The remedy is exact, not a perturbation:
//! 1. Collapse every maximal end component (MEC, see [`mec`]) into one node whose
//!    choices are the MEC's exits (including `stop` at each of its states), giving the
//!    [`quotient`]. It has no end components, so every policy stops surely, its
//!    occupancy polytope is bounded, and its optimum equals the original one (moving
//!    inside a MEC costs and earns nothing, and any mix of its exits can be realised
//!    from inside).
//! 2. Solve the quotient LP for the exits' occupancies.
//! 3. Recover the moves inside each MEC ([`recover`]): carry the flow that enters it to
//!    the states where it leaves, by the fewest expected moves.
//!
//! # Solving
//! The default solver ([`frontier`]) uses the LP's structure, one constraint on top of
//! an MDP's flow polytope: policy iteration for the Lagrangian, a search for the
//! multiplier, and a mix of two optimal policies that differ at one node. It is exact up
//! to rounding, returns a dual bound as a certificate, randomizes at one node at most,
//! and shares its work across the thresholds of a sweep. clarabel's interior-point
//! method ([`interior`]) solves the same quotient LP as an independent second route
//! (`--solver clarabel`).
//!
//! The combined occupancy is then checked against the original LP: flow residuals,
//! task bound, and (for the default solver) the objective against the dual bound, each
//! within 1e-6.

pub mod frontier;
pub mod hull;
pub mod interior;
pub mod iterate;
pub mod mec;
pub mod quotient;
pub mod recover;

use crate::control::{Cancel, Progress};
use crate::limit::{Exceeded, Limits};
use crate::product::ProductMdp;

/// The tolerance of every check on a solution.
pub const TOLERANCE: f64 = 1e-6;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Goal {
    /// Maximize `PH` (objective `opacity`).
    MaxOpacity,
    /// Minimize `PH`, i.e. maximize `PT` (objective `transparency`).
    MinOpacity,
}

impl Goal {
    /// The objective is `sign · PH`, maximized.
    fn sign(self) -> f64 {
        match self {
            Goal::MaxOpacity => 1.0,
            Goal::MinOpacity => -1.0,
        }
    }
}

/// Which algorithm solves the quotient LP.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Solver {
    /// Policy iteration for the Lagrangian with an exact multiplier search ([`frontier`]).
    #[default]
    PolicyIteration,
    /// clarabel's interior-point method on the quotient LP ([`interior`]).
    Clarabel,
}

impl Solver {
    /// The name on the command line and in the output.
    pub fn name(self) -> &'static str {
        match self {
            Solver::PolicyIteration => "policy-iteration",
            Solver::Clarabel => "clarabel",
        }
    }
}

/// An optimal occupancy measure `m(v, a)` over all product choices, checked.
#[derive(Clone, Debug)]
pub struct Occupancy {
    pub m: Vec<f64>,
    /// `PH` of the occupancy: `Σ m(v, stop) · [δ̂(q̂, ⋉) ∈ F̂]`.
    pub opacity: f64,
    pub task_probability: f64,
    /// Largest flow residual of the combined solution.
    pub residual: f64,
    /// Why the default solver failed, when clarabel solved this instead.
    pub fallback: Option<String>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum LpError {
    /// No occupancy meets the task threshold.
    Infeasible,
    /// The solver failed or its answer did not verify.
    Solver(String),
    /// The solver would need more than the limits allow (clarabel's factor).
    Limit(Exceeded),
    /// The caller's [`Cancel`] asked to stop.
    Cancelled,
}

impl From<String> for LpError {
    fn from(m: String) -> Self {
        LpError::Solver(m)
    }
}

/// Whether `OPQ_LP_TRACE` asks for the solvers' statistics on stderr.
fn trace() -> bool {
    std::env::var_os("OPQ_LP_TRACE").is_some()
}

/// With `OPQ_LP_TRACE`, prints how long `what` took since `start` (to stderr).
pub fn trace_time(what: &str, start: std::time::Instant) {
    if trace() {
        crate::say!("time: {what}: {:.3} s", start.elapsed().as_secs_f64());
    }
}

/// The quotient LP of a product MDP, assembled once and solved per goal and threshold.
pub struct Lp<'a> {
    p: &'a ProductMdp,
    q: quotient::MecQuotient,
    solver: Solver,
    limits: Limits,
    progress: Option<Progress>,
    cancel: Cancel,
}

impl<'a> Lp<'a> {
    /// The LP of `p`; `limits` bound what a solver may build (clarabel's factor).
    pub fn new(p: &'a ProductMdp, solver: Solver, limits: Limits) -> Self {
        let t = std::time::Instant::now();
        let q = quotient::build(p);
        trace_time(&format!("MEC quotient ({} MECs, {} nodes)", q.mecs.count, q.mdp.n_nodes()), t);
        Lp { p, q, solver, limits, progress: None, cancel: Cancel::never() }
    }

    /// Tells `progress` how far a long solve is (clarabel's iterations).
    pub fn with_progress(self, progress: Option<Progress>) -> Self {
        Lp { progress, ..self }
    }

    /// Stops every solve with [`LpError::Cancelled`] soon after `cancel` says so: it is
    /// asked every round of policy iteration (and every [`crate::control::STRIDE`]
    /// components), every split of the trade-off curve, every clarabel iteration.
    pub fn with_cancel(self, cancel: Cancel) -> Self {
        Lp { cancel, ..self }
    }

    fn interior(&self) -> Result<interior::InteriorLp, LpError> {
        interior::InteriorLp::new(&self.q.mdp, self.limits)
    }

    /// Variables and constraints of the LP that is actually solved (the quotient).
    pub fn size(&self) -> (usize, usize) {
        (self.q.mdp.n_choices(), self.q.mdp.n_nodes() + 1)
    }

    /// The largest achievable task probability and an occupancy that achieves it.
    pub fn max_task(&self) -> Result<Occupancy, LpError> {
        let t = &self.q.mdp;
        match self.solver {
            Solver::PolicyIteration => {
                let exact = frontier::max_task(t, &self.cancel).and_then(|s| {
                    let occ = self.finish(&s.x)?;
                    // Policy iteration's own value of its policy against the occupancy's.
                    if (occ.task_probability - s.bound).abs() > TOLERANCE {
                        return Err(LpError::Solver(format!(
                            "the largest task probability {} differs from its occupancy's {}",
                            s.bound, occ.task_probability
                        )));
                    }
                    Ok(occ)
                });
                self.or_clarabel(exact, [0.0, 1.0], 0.0)
            }
            Solver::Clarabel => self.clarabel(&self.interior()?, [0.0, 1.0], 0.0),
        }
    }

    /// clarabel's answer for `w · r` subject to `Pr(task) ≥ eps`, checked.
    fn clarabel(&self, lp: &interior::InteriorLp, w: [f64; 2], eps: f64) -> Result<Occupancy, LpError> {
        let x = lp.solve(&self.q.mdp, w, eps, self.progress.as_ref(), &self.cancel)?;
        let occ = self.finish(&x)?;
        self.task_bound(&occ, eps)?;
        Ok(occ)
    }

    /// The exact route's answer or, where it failed (not where it proved the threshold
    /// infeasible), clarabel's, marked with the reason: an answer wherever the LP has one.
    fn or_clarabel(&self, exact: Result<Occupancy, LpError>, w: [f64; 2], eps: f64) -> Result<Occupancy, LpError> {
        match exact {
            Err(LpError::Solver(why)) => {
                let mut occ = self.interior().and_then(|lp| self.clarabel(&lp, w, eps)).map_err(|e| match e {
                    LpError::Solver(m) => LpError::Solver(format!("{why}; clarabel too: {m}")),
                    // The exact route's failure is the error; clarabel only could not stand in.
                    LpError::Limit(e) => LpError::Solver(format!("{why}; clarabel was not tried: {}", e.message())),
                    e => e,
                })?;
                occ.fallback = Some(why);
                Ok(occ)
            }
            other => other,
        }
    }

    /// Every vertex of the trade-off curve `ε ↦ max PH` (or min) s.t. `Pr(task) ≥ ε`
    /// ([`hull`]), in increasing task probability.
    pub fn hull(&self, goal: Goal) -> Result<Vec<hull::Breakpoint>, LpError> {
        hull::hull(&self.q.mdp, goal.sign(), &self.cancel)
    }

    /// Solves for `goal` subject to `Pr(task) ≥ eps` for each `eps`, and verifies each
    /// answer. The default solver shares its work across the thresholds.
    pub fn sweep(&self, goal: Goal, eps: &[f64]) -> Vec<Result<Occupancy, LpError>> {
        let t = &self.q.mdp;
        let sign = goal.sign();
        match self.solver {
            Solver::PolicyIteration => {
                let start = std::time::Instant::now();
                let mut f = frontier::Frontier::cancellable(t, sign, self.cancel.clone());
                trace_time("the two ends of the frontier", start);
                // Thresholds whose quotient solution is the same (bit for bit: several
                // thresholds below the objective's own task probability share its
                // optimum) share the recovered, checked occupancy too.
                let mut finished: Vec<(Vec<f64>, Occupancy)> = Vec::new();
                let mut seen = crate::hash::FirstEqual::default();
                eps.iter()
                    .map(|&e| {
                        if self.cancel.requested() {
                            return Err(LpError::Cancelled);
                        }
                        let exact = f.as_mut().map_err(|e| e.clone()).and_then(|f| {
                            let before = f.evaluations;
                            let start = std::time::Instant::now();
                            let s = f.solve(e)?;
                            trace_time("solve", start);
                            if trace() {
                                crate::say!(
                                    "lp (policy iteration): {} nodes, {} choices: threshold {e}: multiplier {:.6}, {} policy evaluations",
                                    t.n_nodes(),
                                    t.n_choices(),
                                    s.lambda,
                                    f.evaluations - before
                                );
                            }
                            let hash = crate::hash::hash_f64s(&s.x);
                            let occ = match seen.find(hash, |j| finished[j].0 == s.x) {
                                Some(j) => finished[j].1.clone(),
                                None => {
                                    let occ = self.finish(&s.x)?;
                                    seen.insert(hash, finished.len());
                                    finished.push((s.x, occ.clone()));
                                    occ
                                }
                            };
                            certify(sign * occ.opacity, s.bound)?;
                            self.task_bound(&occ, e)?;
                            Ok(occ)
                        });
                        self.or_clarabel(exact, [sign, 0.0], e)
                    })
                    .collect()
            }
            Solver::Clarabel => {
                let lp = match self.interior() {
                    Ok(lp) => lp,
                    Err(e) => return eps.iter().map(|_| Err(e.clone())).collect(),
                };
                let solve = |&e: &f64| {
                    if self.cancel.requested() {
                        return Err(LpError::Cancelled);
                    }
                    self.clarabel(&lp, [sign, 0.0], e)
                };
                // Each solve holds its own factor: side by side only where they fit together.
                if lp.concurrent(self.limits) >= 2 {
                    crate::parallel::map(eps, solve)
                } else {
                    eps.iter().map(solve).collect()
                }
            }
        }
    }

    fn task_bound(&self, occ: &Occupancy, eps: f64) -> Result<(), LpError> {
        if occ.task_probability < eps - TOLERANCE {
            return Err(LpError::Solver(format!(
                "the solution misses the task bound: task probability {} < {eps}",
                occ.task_probability
            )));
        }
        Ok(())
    }

    /// The quotient occupancy `x` on the product: exits from `x`, moves inside MECs
    /// recovered, then checked against the original flow equations.
    fn finish(&self, x: &[f64]) -> Result<Occupancy, LpError> {
        let mut m = vec![0.0; self.p.n_choices()];
        for (j, &c) in self.q.choice.iter().enumerate() {
            m[c as usize] = x[j].max(0.0);
        }
        let t = std::time::Instant::now();
        recover::recover(self.p, &self.q.mecs, &mut m).map_err(LpError::Solver)?;
        trace_time("recover the moves inside MECs", t);
        self.verify(m)
    }

    /// Checks an occupancy against the original LP's flow constraints.
    fn verify(&self, m: Vec<f64>) -> Result<Occupancy, LpError> {
        let p = self.p;
        let mut balance = vec![0.0; p.n_states()];
        balance[ProductMdp::INITIAL as usize] = -1.0;
        let (mut task, mut opacity) = (0.0, 0.0);
        for v in 0..p.n_states() as u32 {
            for c in p.choices(v) {
                balance[v as usize] += m[c];
                for e in p.succs(c) {
                    balance[p.succ_target[e] as usize] -= p.succ_prob.get(e) * m[c];
                }
                if p.task_reward[c] {
                    task += m[c];
                }
                if p.opaque_reward[c] {
                    opacity += m[c];
                }
            }
        }
        let residual = balance.iter().fold(0.0f64, |r, x| r.max(x.abs()));
        if !(residual <= TOLERANCE) {
            return Err(LpError::Solver(format!("flow residual {residual:e} exceeds {TOLERANCE:e}")));
        }
        Ok(Occupancy { m, opacity, task_probability: task, residual, fallback: None })
    }
}

/// The value of a solution must equal the solver's dual bound (its proof of optimality).
fn certify(value: f64, bound: f64) -> Result<(), LpError> {
    if (value - bound).abs() > TOLERANCE {
        return Err(LpError::Solver(format!("the objective {value} differs from its dual bound {bound}")));
    }
    Ok(())
}
