//! The same quotient LP handed to clarabel's interior-point method, as an independent
//! second solver (`--solver clarabel`): the matrix is assembled once in CSC, one
//! column per quotient choice.

use super::LpError;
use super::quotient::Transient;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Rows: the flow of each node, the task row, then `−x ≤ 0` per variable.
pub struct InteriorLp {
    a: CscMatrix<f64>,
    n_nodes: usize,
    initial: usize,
}

impl InteriorLp {
    pub fn new(t: &Transient) -> Self {
        let n_nodes = t.n_nodes();
        let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
        let mut col: Vec<(usize, f64)> = Vec::new();
        for u in 0..n_nodes {
            for c in t.choices(u) {
                col.clear();
                col.push((u, 1.0));
                col.extend(t.succs(c).map(|e| (t.succ_node[e] as usize, -t.succ_prob[e])));
                crate::sparse::sum_duplicates(&mut col);
                for &(row, s) in col.iter().filter(|e| e.1 != 0.0) {
                    rowval.push(row);
                    nzval.push(s);
                }
                if t.reward[c][1] != 0.0 {
                    rowval.push(n_nodes);
                    nzval.push(-t.reward[c][1]);
                }
                rowval.push(n_nodes + 1 + c);
                nzval.push(-1.0);
                colptr.push(rowval.len());
            }
        }
        let nv = t.n_choices();
        InteriorLp {
            a: CscMatrix::new(n_nodes + 1 + nv, nv, colptr, rowval, nzval),
            n_nodes,
            initial: t.initial as usize,
        }
    }

    /// Maximizes `w · r` subject to `Pr(task) ≥ eps`: the occupancy of each choice.
    pub fn solve(&self, t: &Transient, w: [f64; 2], eps: f64) -> Result<Vec<f64>, LpError> {
        let q: Vec<f64> = t.reward.iter().map(|r| -(w[0] * r[0] + w[1] * r[1])).collect();
        let nv = q.len();
        let mut b = vec![0.0; self.n_nodes + 1 + nv];
        b[self.initial] = 1.0;
        b[self.n_nodes] = -eps;
        let cones = [SupportedConeT::ZeroConeT(self.n_nodes), SupportedConeT::NonnegativeConeT(1 + nv)];
        let x = run(&self.a, &q, &b, &cones)?;
        Ok(x.into_iter().map(|v| v.max(0.0)).collect())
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
    let sol = &solver.solution;
    if super::trace() {
        eprintln!(
            "lp (clarabel): {n} variables, {} rows, {} nonzeros: {:?} after {} iterations in {:.1} ms",
            b.len(),
            a.nzval.len(),
            sol.status,
            sol.iterations,
            sol.solve_time * 1e3
        );
    }
    match sol.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(sol.x.clone()),
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => Err(LpError::Infeasible),
        s => Err(LpError::Solver(format!("clarabel stopped with status {s:?}"))),
    }
}
