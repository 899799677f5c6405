//! The same quotient LP handed to clarabel's interior-point method, as an independent
//! second solver (`--solver clarabel`): the matrix is assembled once in CSC, one
//! column per quotient choice.
//!
//! An interior-point method factors its KKT matrix at every iteration, and on large
//! cyclic products that factor fills in far beyond the LP (6×6 with two drones: an LP
//! of 2 M variables, a factor of hundreds of millions of entries). clarabel allocates it
//! without asking, so its size is counted first, under the ordering clarabel will use,
//! and a factor past the limit is an `opq::limit` refusal instead of an abort.

use super::LpError;
use super::quotient::Transient;
use crate::control::{Cancel, Progress};
use crate::limit::{self, Exceeded, Limits};
use crate::sparse::symbolic::{self, FactorSize};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Rows: the flow of each node, the task row, then `−x ≤ 0` per variable.
pub struct InteriorLp {
    a: CscMatrix<f64>,
    n_nodes: usize,
    initial: usize,
    /// The LDL factor of the KKT matrix clarabel will build, counted beforehand.
    pub factor: FactorSize,
    /// clarabel's LDL solver for it ([`ldl_for`]).
    ldl: &'static str,
}

/// clarabel's LDL solver for a factor of this size: QDLDL, or with the `faer` feature
/// faer's supernodal one where the factor is dense enough to pay for supernodes (the
/// rule of clarabel's own `auto`, here on the count: about 80 operations per entry).
/// Both order by the same AMD, so the count below sizes either.
fn ldl_for(factor: &FactorSize) -> &'static str {
    if cfg!(feature = "faer") && factor.work >= 80 * factor.entries.max(1) { "faer" } else { "qdldl" }
}

/// What the factor's limit refers to, in the diagnostic.
const FACTOR: &str = "clarabel's LDL factor of the LP's KKT matrix (the default solver builds none)";

impl InteriorLp {
    /// The LP of `t`, refused when clarabel's factor of it would pass
    /// `limits.max_entries()` entries or cannot be reserved.
    pub fn new(t: &Transient, limits: Limits) -> Result<Self, LpError> {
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
        let a = CscMatrix::new(n_nodes + 1 + nv, nv, colptr, rowval, nzval);
        let factor = kkt_factor(&a, limits.max_entries()).map_err(LpError::Limit)?;
        let ldl = ldl_for(&factor);
        if super::trace() {
            crate::say!(
                "lp (clarabel): its KKT factor has {} entries, about {:.1e} operations per factorization ({ldl})",
                limit::group(factor.entries),
                factor.work as f64
            );
        }
        Ok(InteriorLp { a, n_nodes, initial: t.initial as usize, factor, ldl })
    }

    /// How many of these solves fit in the limit at once (at least one).
    pub fn concurrent(&self, limits: Limits) -> usize {
        (limits.max_entries() as u64 / self.factor.entries.max(1)).max(1) as usize
    }

    /// Maximizes `w · r` subject to `Pr(task) ≥ eps`: the occupancy of each choice.
    /// `progress` hears of each iteration (a factorization can take a minute), and
    /// `cancel` is asked after each one ([`LpError::Cancelled`] once it says so).
    pub fn solve(
        &self,
        t: &Transient,
        w: [f64; 2],
        eps: f64,
        progress: Option<&Progress>,
        cancel: &Cancel,
    ) -> Result<Vec<f64>, LpError> {
        let q: Vec<f64> = t.reward.iter().map(|r| -(w[0] * r[0] + w[1] * r[1])).collect();
        let nv = q.len();
        let mut b = vec![0.0; self.n_nodes + 1 + nv];
        b[self.initial] = 1.0;
        b[self.n_nodes] = -eps;
        let cones = [SupportedConeT::ZeroConeT(self.n_nodes), SupportedConeT::NonnegativeConeT(1 + nv)];
        let what =
            if w == [0.0, 1.0] { "the largest task probability".to_string() } else { format!("threshold {eps}") };
        let watch = Watch { what, progress: progress.cloned(), cancel: cancel.clone() };
        let x = run(&self.a, &q, &b, &cones, self.ldl, watch)?;
        Ok(x.into_iter().map(|v| v.max(0.0)).collect())
    }
}

/// The factor clarabel's QDLDL builds for `a`'s LP, counted: the KKT matrix in the
/// upper-triangular form clarabel assembles for an LP (`P = 0`, diagonal cones: the
/// variables' diagonal, then for each row of `a` its variables and its own diagonal),
/// ordered by the same AMD with the same dense-row setting, then counted up to 4× the
/// limit. The factor's index and value arrays are then reserved and released, so that a
/// factor the address space cannot hold is refused here rather than in clarabel.
fn kkt_factor(a: &CscMatrix<f64>, max_entries: usize) -> Result<FactorSize, Exceeded> {
    let start = std::time::Instant::now();
    let (colptr, rowval) = kkt_pattern(a)?;
    let mut control = amd::Control::default();
    control.dense *= 1.5; // clarabel's setting (`amd_dense_scale`)
    let (order, _, _) = amd::order(colptr.len() - 1, &colptr, &rowval, &control)
        .map_err(|s| Exceeded::memory(format!("ordering the KKT matrix ({s:?})"), rowval.len() as u64))?;
    super::trace_time("order the KKT matrix (AMD)", start);
    let start = std::time::Instant::now();
    let size = symbolic::ldl_size(&colptr, &rowval, &order, (max_entries as u64).saturating_mul(4))?;
    super::trace_time("count its LDL factor", start);
    if !size.complete || size.entries > max_entries as u64 {
        return Err(Exceeded::estimated_entries(FACTOR, size.entries, max_entries, size.complete));
    }
    let bytes = (size.entries as usize).saturating_mul(std::mem::size_of::<usize>() + std::mem::size_of::<f64>());
    let mut probe: Vec<u8> = Vec::new();
    limit::reserve(&mut probe, bytes, FACTOR)?;
    Ok(size)
}

/// The pattern of the KKT matrix's upper triangle, in CSC, as clarabel lays it out.
fn kkt_pattern(a: &CscMatrix<f64>) -> Result<(Vec<usize>, Vec<usize>), Exceeded> {
    let (m, n) = (a.m, a.n);
    let mut per_row = vec![0usize; m + 1];
    for &r in &a.rowval {
        per_row[r + 1] += 1;
    }
    for r in 0..m {
        per_row[r + 1] += per_row[r];
    }
    let mut colptr = Vec::new();
    limit::reserve(&mut colptr, n + m + 1, "the KKT matrix's columns")?;
    colptr.extend(0..=n);
    colptr.extend((0..m).map(|r| n + per_row[r + 1] + r + 1));
    let mut rowval = Vec::new();
    limit::reserve(&mut rowval, n + a.rowval.len() + m, "the KKT matrix's entries")?;
    rowval.resize(n + a.rowval.len() + m, 0);
    rowval[..n].iter_mut().enumerate().for_each(|(j, r)| *r = j);
    let mut next: Vec<usize> = (0..m).map(|r| colptr[n + r]).collect();
    // Columns of `a` in order, so each KKT column's rows come out sorted.
    for j in 0..n {
        for &r in &a.rowval[a.colptr[j]..a.colptr[j + 1]] {
            rowval[next[r]] = j;
            next[r] += 1;
        }
    }
    for (r, &at) in next.iter().enumerate() {
        rowval[at] = n + r;
    }
    Ok((colptr, rowval))
}

/// Who hears of a solve's iterations: the trace, and the progress hook under `what`;
/// and who may stop it.
struct Watch {
    what: String,
    progress: Option<Progress>,
    cancel: Cancel,
}

fn run(
    a: &CscMatrix<f64>,
    q: &[f64],
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    ldl: &str,
    watch: Watch,
) -> Result<Vec<f64>, LpError> {
    let n = q.len();
    let pm = CscMatrix::zeros((n, n));
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .direct_solve_method(ldl.to_string())
        .max_iter(500)
        .tol_gap_abs(1e-10)
        .tol_gap_rel(1e-10)
        .tol_feas(1e-10)
        .build()
        .map_err(|e| LpError::Solver(format!("bad solver settings: {e:?}")))?;
    let mut solver =
        DefaultSolver::new(&pm, q, a, b, cones, settings).map_err(|e| LpError::Solver(format!("solver setup: {e}")))?;
    let trace = super::trace();
    {
        // A factorization can take a minute on a large product: each iteration is told,
        // and the caller asked whether to go on (`true` ends the solve).
        let start = std::time::Instant::now();
        let ldl = ldl.to_string();
        solver.set_termination_callback(move |info: &clarabel::solver::DefaultInfo<f64>| {
            if let Some(p) = &watch.progress {
                p.tell(&format!(
                    "clarabel ({ldl}), {}: iteration {}, relative gap {:.1e}",
                    watch.what, info.iterations, info.gap_rel
                ));
            }
            if trace {
                crate::say!(
                    "lp (clarabel, {ldl}), {}: iteration {} at {:.1} s: objective {:.10} (dual {:.10}), gap {:.1e}, residuals {:.1e} (primal) {:.1e} (dual)",
                    watch.what,
                    info.iterations,
                    start.elapsed().as_secs_f64(),
                    -info.cost_primal,
                    -info.cost_dual,
                    info.gap_rel,
                    info.res_primal,
                    info.res_dual
                );
            }
            watch.cancel.requested()
        });
    }
    solver.solve();
    let sol = &solver.solution;
    if trace {
        crate::say!(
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
        SolverStatus::CallbackTerminated => Err(LpError::Cancelled),
        s => Err(LpError::Solver(format!("clarabel stopped with status {s:?}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use clarabel::qdldl::{QDLDLFactorisation, QDLDLSettingsBuilder};

    /// A transient MDP of `n` nodes: a few choices each, successors anywhere, some mass
    /// left to the stop, task rewards here and there.
    fn random(rng: &mut Rng, n: usize) -> Transient {
        let mut t = Transient::empty(0);
        for _ in 0..n {
            for _ in 0..1 + rng.below(3) {
                let k = rng.below(4);
                let succs: Vec<(u32, f64)> = (0..k).map(|_| (rng.below(n) as u32, 0.9 / k as f64)).collect();
                t.push_choice(&succs, [rng.below(2) as f64, rng.below(2) as f64]);
            }
            t.end_node();
        }
        t
    }

    #[test]
    fn the_counted_factor_is_the_one_qdldl_builds() {
        let mut rng = Rng::new(11);
        for case in 0..60 {
            let n = 1 + rng.below(200);
            let t = random(&mut rng, n);
            let lp = InteriorLp::new(&t, Limits::NONE).unwrap();
            let (colptr, rowval) = kkt_pattern(&lp.a).unwrap();
            let dim = colptr.len() - 1;
            let values = vec![1.0; rowval.len()];
            let kkt = CscMatrix::new(dim, dim, colptr, rowval, values);
            let settings = QDLDLSettingsBuilder::default().amd_dense_scale(1.5).logical(true).build().unwrap();
            let f = QDLDLFactorisation::new(&kkt, Some(settings)).unwrap();
            assert_eq!(lp.factor.entries, f.nnzL() as u64, "case {case}");
        }
    }

    /// faer's supernodal LDL and QDLDL are two routes to the same optimum.
    #[cfg(feature = "faer")]
    #[test]
    fn faer_and_qdldl_agree() {
        let mut rng = Rng::new(23);
        for case in 0..20 {
            let n = 50 + rng.below(150);
            let t = random(&mut rng, n);
            let mut lp = InteriorLp::new(&t, Limits::NONE).unwrap();
            let mut solve = |ldl| {
                lp.ldl = ldl;
                lp.solve(&t, [1.0, 0.0], 0.0, None, &Cancel::never()).unwrap()
            };
            let (q, f) = (solve("qdldl"), solve("faer"));
            let value = |x: &[f64]| x.iter().zip(&t.reward).map(|(x, r)| x * r[0]).sum::<f64>();
            assert!((value(&q) - value(&f)).abs() < 1e-7, "case {case}: {} vs {}", value(&q), value(&f));
        }
    }

    #[test]
    fn a_factor_past_the_limit_is_refused_before_clarabel_runs() {
        let mut rng = Rng::new(5);
        let t = random(&mut rng, 300);
        let whole = InteriorLp::new(&t, Limits::NONE).unwrap().factor.entries;
        // `max_entries` is 64 per state: a limit just under the factor, and one far under.
        let tight = Limits { max_states: (whole as usize - 1) / crate::limit::ENTRIES_PER_STATE };
        match InteriorLp::new(&t, tight) {
            Err(LpError::Limit(e)) => {
                assert!(e.estimate && !e.at_least && e.size == whole, "{e:?}");
                assert!(e.message().contains("over the limit"), "{}", e.message());
            }
            other => panic!("expected a limit, got {:?}", other.map(|lp| lp.factor)),
        }
        match InteriorLp::new(&t, Limits { max_states: 1 }) {
            Err(LpError::Limit(e)) => assert!(e.at_least && e.size > 4 * 64, "{e:?}"),
            other => panic!("expected a limit, got {:?}", other.map(|lp| lp.factor)),
        }
        let exact = Limits { max_states: whole as usize / crate::limit::ENTRIES_PER_STATE + 1 };
        let lp = InteriorLp::new(&t, exact).unwrap();
        // One factor fits this limit, two do not: the sweep's solves run one at a time.
        assert_eq!(lp.concurrent(exact), 1);
        let twice = Limits { max_states: 2 * whole as usize / crate::limit::ENTRIES_PER_STATE + 1 };
        assert_eq!(lp.concurrent(twice), 2);
    }
}
