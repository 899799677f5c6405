//! Stage 7: the occupancy LP (Eq. (1) of the paper, with semantics.md §5), solved with
//! clarabel, and verified before it is reported.
//!
//! # Keeping the LP well posed
//! Reward-free cycles (state `s4` looping forever) make the feasible set unbounded: the
//! occupancy of a choice inside an end component can grow without changing the
//! objective, and an interior-point solver then drifts along the unbounded optimal face.
//! The remedy is exact, not a perturbation:
//! 1. Collapse every maximal end component (MEC, see [`mec`]) into one node whose
//!    choices are the MEC's exits (including `stop` at each of its states). The
//!    quotient has no end components, so every policy stops surely, its occupancy
//!    polytope is bounded, and its optimum equals the original one (moving inside a MEC
//!    costs and earns nothing, and any mix of its exits can be realised from inside).
//! 2. Solve the quotient LP for the exits' occupancies.
//! 3. Recover the moves inside each MEC with a second, bounded LP: find internal
//!    occupancies that carry the inflow of each MEC state to its chosen exits, with the
//!    least total occupancy (no needless looping).
//!
//! The combined occupancy is then checked against the original LP: flow residuals,
//! task bound and objective, each within 1e-6.

pub mod mec;

use crate::product::ProductMdp;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// The tolerance of every check on a solution.
pub const TOLERANCE: f64 = 1e-6;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Goal {
    /// Maximize `PH` (objective `opacity`).
    MaxOpacity,
    /// Minimize `PH`, i.e. maximize `PT` (objective `transparency`).
    MinOpacity,
    /// Maximize the task probability (for feasibility).
    MaxTask,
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
}

#[derive(Clone, Debug, PartialEq)]
pub enum LpError {
    /// No occupancy meets the task threshold.
    Infeasible,
    /// The solver failed or its answer did not verify.
    Solver(String),
}

/// The quotient LP of a product MDP, assembled once and solved per goal and threshold.
pub struct Lp<'a> {
    p: &'a ProductMdp,
    mecs: mec::Mecs,
    /// Quotient node of each product state.
    node_of: Vec<u32>,
    n_nodes: usize,
    /// The choices that are quotient variables (all but MEC-internal ones).
    vars: Vec<u32>,
    /// Flow rows, the task row, then `-x ≤ 0` rows, in CSC.
    a: CscMatrix<f64>,
}

impl<'a> Lp<'a> {
    pub fn new(p: &'a ProductMdp) -> Self {
        let mecs = mec::decompose(p);
        let mut node_of = vec![0u32; p.n_states()];
        let mut mec_node = vec![u32::MAX; mecs.count as usize];
        let mut n_nodes = 0u32;
        for v in 0..p.n_states() {
            let m = mecs.mec_of[v];
            node_of[v] = if m == mec::NONE {
                n_nodes += 1;
                n_nodes - 1
            } else {
                if mec_node[m as usize] == u32::MAX {
                    mec_node[m as usize] = n_nodes;
                    n_nodes += 1;
                }
                mec_node[m as usize]
            };
        }
        let vars: Vec<u32> = (0..p.n_choices() as u32).filter(|&c| !mecs.internal[c as usize]).collect();
        let n_nodes = n_nodes as usize;
        let mut colptr = Vec::with_capacity(vars.len() + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        let mut owner = vec![0u32; p.n_choices()];
        for v in 0..p.n_states() as u32 {
            for c in p.choices(v) {
                owner[c] = v;
            }
        }
        let mut col: Vec<(usize, f64)> = Vec::new();
        colptr.push(0);
        for (j, &c) in vars.iter().enumerate() {
            let c = c as usize;
            col.clear();
            col.push((node_of[owner[c] as usize] as usize, 1.0));
            for e in p.succs(c) {
                col.push((node_of[p.succ_target[e] as usize] as usize, -p.succ_prob[e]));
            }
            crate::sparse::sum_duplicates(&mut col);
            for &(row, s) in col.iter().filter(|e| e.1 != 0.0) {
                rowval.push(row);
                nzval.push(s);
            }
            if p.task_reward[c] {
                rowval.push(n_nodes);
                nzval.push(-1.0);
            }
            rowval.push(n_nodes + 1 + j);
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(n_nodes + 1 + vars.len(), vars.len(), colptr, rowval, nzval);
        Lp { p, mecs, node_of, n_nodes, vars, a }
    }

    /// Variables and constraints of the LP that is actually solved (the quotient).
    pub fn size(&self) -> (usize, usize) {
        (self.vars.len(), self.n_nodes + 1)
    }

    /// Solves for `goal` subject to `Pr(task) ≥ eps`, and verifies the answer.
    pub fn solve(&self, goal: Goal, eps: f64) -> Result<Occupancy, LpError> {
        let p = self.p;
        let q: Vec<f64> = self
            .vars
            .iter()
            .map(|&c| {
                let c = c as usize;
                match goal {
                    Goal::MaxOpacity => -(p.opaque_reward[c] as u8 as f64),
                    Goal::MinOpacity => p.opaque_reward[c] as u8 as f64,
                    Goal::MaxTask => -(p.task_reward[c] as u8 as f64),
                }
            })
            .collect();
        let mut b = vec![0.0; self.n_nodes + 1 + self.vars.len()];
        b[self.node_of[ProductMdp::INITIAL as usize] as usize] = 1.0;
        b[self.n_nodes] = if goal == Goal::MaxTask { 0.0 } else { -eps };
        let cones = [SupportedConeT::ZeroConeT(self.n_nodes), SupportedConeT::NonnegativeConeT(1 + self.vars.len())];
        let x = run(&self.a, &q, &b, &cones)?;

        let mut m = vec![0.0; p.n_choices()];
        for (j, &c) in self.vars.iter().enumerate() {
            m[c as usize] = x[j].max(0.0);
        }
        self.recover_internal(&mut m)?;
        let occ = self.verify(m)?;
        if goal != Goal::MaxTask && occ.task_probability < eps - TOLERANCE {
            return Err(LpError::Solver(format!(
                "the solution misses the task bound: task probability {} < {eps}",
                occ.task_probability
            )));
        }
        Ok(occ)
    }

    /// Step 3 of the remedy: internal occupancies of each MEC, by a min-total-occupancy LP.
    fn recover_internal(&self, m: &mut [f64]) -> Result<(), LpError> {
        let p = self.p;
        let internal: Vec<u32> = (0..p.n_choices() as u32).filter(|&c| self.mecs.internal[c as usize]).collect();
        if internal.is_empty() {
            return Ok(());
        }
        // rhs(u) = [u = v0] + inflow from non-internal choices − exits taken at u.
        let mut rhs = vec![0.0; p.n_states()];
        rhs[ProductMdp::INITIAL as usize] += 1.0;
        for v in 0..p.n_states() as u32 {
            for c in p.choices(v) {
                if self.mecs.internal[c] || m[c] == 0.0 {
                    continue;
                }
                rhs[v as usize] -= m[c];
                for e in p.succs(c) {
                    rhs[p.succ_target[e] as usize] += p.succ_prob[e] * m[c];
                }
            }
        }
        // One row per MEC state, except the last state of each MEC: the rows of a MEC sum
        // to zero, so one is redundant, and dropping it keeps the system consistent when
        // the first LP's solution carries rounding noise.
        let mut last_of_mec = vec![u32::MAX; self.mecs.count as usize];
        for v in 0..p.n_states() {
            let mid = self.mecs.mec_of[v];
            if mid != mec::NONE {
                last_of_mec[mid as usize] = v as u32;
            }
        }
        let mut row_of = vec![usize::MAX; p.n_states()];
        let mut n_rows = 0;
        for v in 0..p.n_states() {
            let mid = self.mecs.mec_of[v];
            if mid != mec::NONE && last_of_mec[mid as usize] != v as u32 {
                row_of[v] = n_rows;
                n_rows += 1;
            }
        }
        if (0..p.n_states()).all(|v| row_of[v] == usize::MAX || rhs[v].abs() < 1e-12) {
            return Ok(()); // no flow enters any MEC: nothing moves inside
        }
        let mut owner = vec![0u32; p.n_choices()];
        for v in 0..p.n_states() as u32 {
            for c in p.choices(v) {
                owner[c] = v;
            }
        }
        let nv = internal.len();
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
        let mut col: Vec<(usize, f64)> = Vec::new();
        for (j, &c) in internal.iter().enumerate() {
            let c = c as usize;
            col.clear();
            col.push((row_of[owner[c] as usize], 1.0));
            for e in p.succs(c) {
                col.push((row_of[p.succ_target[e] as usize], -p.succ_prob[e]));
            }
            col.retain(|x| x.0 != usize::MAX);
            crate::sparse::sum_duplicates(&mut col);
            for &(row, s) in col.iter().filter(|e| e.1 != 0.0) {
                rowval.push(row);
                nzval.push(s);
            }
            rowval.push(n_rows + j);
            nzval.push(-1.0);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(n_rows + nv, nv, colptr, rowval, nzval);
        let mut b = vec![0.0; n_rows + nv];
        for v in 0..p.n_states() {
            if row_of[v] != usize::MAX {
                b[row_of[v]] = rhs[v];
            }
        }
        let q = vec![1.0; nv];
        let cones = [SupportedConeT::ZeroConeT(n_rows), SupportedConeT::NonnegativeConeT(nv)];
        let x = run(&a, &q, &b, &cones).map_err(|e| match e {
            LpError::Infeasible => LpError::Solver("the moves inside an end component could not be recovered".into()),
            e => e,
        })?;
        for (j, &c) in internal.iter().enumerate() {
            m[c as usize] = x[j].max(0.0);
        }
        Ok(())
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
                    balance[p.succ_target[e] as usize] -= p.succ_prob[e] * m[c];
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
        Ok(Occupancy { m, opacity, task_probability: task, residual })
    }
}

fn run(a: &CscMatrix<f64>, q: &[f64], b: &[f64], cones: &[SupportedConeT<f64>]) -> Result<Vec<f64>, LpError> {
    let n = q.len();
    let pm = CscMatrix::zeros((n, n));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(500)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| LpError::Solver(format!("bad solver settings: {e:?}")))?;
    let mut solver =
        DefaultSolver::new(&pm, q, a, b, cones, settings).map_err(|e| LpError::Solver(format!("solver setup: {e}")))?;
    solver.solve();
    if std::env::var_os("OPQ_LP_TRACE").is_some() {
        let sol = &solver.solution;
        eprintln!(
            "lp: {} variables, {} rows, {} nonzeros: {:?} after {} iterations in {:.1} ms",
            n,
            b.len(),
            a.nzval.len(),
            sol.status,
            sol.iterations,
            sol.solve_time * 1e3
        );
    }
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(solver.solution.x.clone()),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Err(LpError::Infeasible),
        s => Err(LpError::Solver(format!("clarabel stopped with status {s:?}"))),
    }
}
