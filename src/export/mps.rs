//! The occupancy LP that opq solves, as a file for other solvers (HiGHS, Gurobi, CPLEX,
//! a solver service): the LP of the MEC quotient of the bisimulation quotient of the
//! product (semantics.md §5, `opq::lp`), whose optimum is the product's. One variable
//! `x ≥ 0` per choice, one flow row per node, the task row, the objective `PH`
//! (maximized for opacity, minimized for transparency, whose value is then `1 − PH`).
//! Written here in free MPS with an `OBJSENSE` section; [`super::lp_file`] writes the
//! same LP in CPLEX LP format.

use crate::lp::quotient::{self, Transient};
use crate::pipeline::Built;
use crate::product::{ProductMdp, bisim};
use crate::syntax::ast::Objective;
use std::fmt::Write;

/// The LP in a solver-neutral form: sparse rows with names.
pub struct QuotientLp {
    pub scenario: String,
    pub objective: Objective,
    pub threshold: f64,
    pub var_names: Vec<String>,
    /// Objective coefficients (of `PH`).
    pub cost: Vec<f64>,
    /// Equality rows `flow_u`: terms and right-hand side.
    pub flow_names: Vec<String>,
    pub flow: Vec<Vec<(usize, f64)>>,
    pub flow_rhs: Vec<f64>,
    /// `task`: `Σ task · x ≥ threshold`.
    pub task: Vec<(usize, f64)>,
}

/// Letters, digits and `_` only: every LP reader accepts those in names.
fn clean(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

impl QuotientLp {
    /// The LP of `b`'s product, given its bisimulation quotient `bq`.
    pub fn new(b: &Built, bq: &bisim::Quotient, objective: Objective, threshold: f64) -> Self {
        let mq = quotient::build(&bq.mdp);
        let t: &Transient = &mq.mdp;
        // A readable name for each bisimulation class: its first product state.
        let mut rep = vec![u32::MAX; bq.mdp.n_states()];
        for (v, &c) in bq.class_of.iter().enumerate().rev() {
            rep[c as usize] = v as u32;
        }
        let view = super::explicit::View::of_built(b);
        let class_name = |c: u32| clean(&super::explicit::state_name(view, rep[c as usize]));
        let state_of_choice = |p: &ProductMdp, c: u32| p.choice_start.partition_point(|&s| s <= c) as u32 - 1;
        let mut var_names = Vec::with_capacity(t.n_choices());
        for (j, &c) in mq.choice.iter().enumerate() {
            let v = state_of_choice(&bq.mdp, c);
            // The product choice with the same position at the representative state.
            let pc = b.product.choice_start[rep[v as usize] as usize] + (c - bq.mdp.choice_start[v as usize]);
            let action = super::explicit::action_name(view, pc as usize);
            var_names.push(format!("x{j}_{}_{}", class_name(v), clean(&action)));
        }
        let mut first_member = vec![u32::MAX; t.n_nodes()];
        for (v, &u) in mq.node_of.iter().enumerate().rev() {
            first_member[u as usize] = v as u32;
        }
        let flow_names: Vec<String> = (0..t.n_nodes())
            .map(|u| {
                let members = mq.node_of.iter().filter(|&&x| x as usize == u).count();
                let base = format!("flow{u}_{}", class_name(first_member[u]));
                if members > 1 { format!("{base}_mec") } else { base }
            })
            .collect();
        let mut flow: Vec<Vec<(usize, f64)>> = vec![Vec::new(); t.n_nodes()];
        for u in 0..t.n_nodes() {
            for c in t.choices(u) {
                flow[u].push((c, 1.0));
                for e in t.succs(c) {
                    flow[t.succ_node[e] as usize].push((c, -t.succ_prob[e]));
                }
            }
        }
        for row in &mut flow {
            crate::sparse::sum_duplicates(row);
            row.retain(|e| e.1 != 0.0);
        }
        let mut flow_rhs = vec![0.0; t.n_nodes()];
        flow_rhs[t.initial as usize] = 1.0;
        let task = (0..t.n_choices()).filter(|&c| t.reward[c][1] != 0.0).map(|c| (c, t.reward[c][1])).collect();
        QuotientLp {
            scenario: b.checked.name.clone(),
            objective,
            threshold,
            var_names,
            cost: t.reward.iter().map(|r| r[0]).collect(),
            flow_names,
            flow,
            flow_rhs,
            task,
        }
    }

    pub fn maximize(&self) -> bool {
        self.objective == Objective::Opacity
    }

    /// The comment every file starts with (the same words in both formats).
    pub fn preamble(&self) -> Vec<String> {
        vec![
            format!(
                "opq: the occupancy LP of scenario {} at task threshold {}",
                self.scenario,
                super::num(self.threshold)
            ),
            format!(
                "{} PH, the probability of an opaque play{}",
                if self.maximize() { "maximize" } else { "minimize" },
                if self.maximize() { "" } else { " (the transparency PT is 1 - PH)" }
            ),
            format!(
                "{} variables (occupancy of each choice of the quotient MDP), {} flow rows, 1 task row",
                self.var_names.len(),
                self.flow.len()
            ),
        ]
    }
}

/// The LP in free MPS, into `s`.
pub fn write(lp: &QuotientLp, s: &mut dyn Write) {
    for l in lp.preamble() {
        let _ = writeln!(s, "* {l}");
    }
    let _ = writeln!(s, "NAME {}", clean(&lp.scenario));
    let _ = writeln!(s, "OBJSENSE\n    {}", if lp.maximize() { "MAX" } else { "MIN" });
    let _ = s.write_str("ROWS\n N  PH\n");
    for n in &lp.flow_names {
        let _ = writeln!(s, " E  {n}");
    }
    let _ = s.write_str(" G  task\n");
    // Columns: the entries of each variable, in row order.
    let mut cols: Vec<Vec<(&str, f64)>> = vec![Vec::new(); lp.var_names.len()];
    for (j, &c) in lp.cost.iter().enumerate() {
        if c != 0.0 {
            cols[j].push(("PH", c));
        }
    }
    for (u, row) in lp.flow.iter().enumerate() {
        for &(j, a) in row {
            cols[j].push((&lp.flow_names[u], a));
        }
    }
    for &(j, a) in &lp.task {
        cols[j].push(("task", a));
    }
    let _ = s.write_str("COLUMNS\n");
    for (j, col) in cols.iter().enumerate() {
        for (r, a) in col {
            let _ = writeln!(s, "    {}  {r}  {}", lp.var_names[j], super::num(*a));
        }
    }
    let _ = s.write_str("RHS\n");
    for (u, &b) in lp.flow_rhs.iter().enumerate() {
        if b != 0.0 {
            let _ = writeln!(s, "    RHS  {}  {}", lp.flow_names[u], super::num(b));
        }
    }
    if lp.threshold != 0.0 {
        let _ = writeln!(s, "    RHS  task  {}", super::num(lp.threshold));
    }
    let _ = s.write_str("ENDATA\n");
}
