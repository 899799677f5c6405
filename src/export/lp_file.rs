//! The occupancy LP of [`super::mps::QuotientLp`] in CPLEX LP format (read by CPLEX,
//! Gurobi, HiGHS, GLPK): `Maximize`/`Minimize`, `Subject To`, `End`; variables are
//! non-negative by default, so no `Bounds` section is needed.

use super::mps::QuotientLp;
use super::num;
use std::fmt::Write;

/// ` + 0.5 x1 - 1 x2 ...`, wrapped every few terms (the format limits line lengths).
fn terms(lp: &QuotientLp, row: &[(usize, f64)]) -> String {
    if row.is_empty() {
        // An empty expression is not allowed: a zero coefficient says the same.
        return format!(" 0 {}", lp.var_names[0]);
    }
    let mut s = String::new();
    for (i, &(j, a)) in row.iter().enumerate() {
        if i > 0 && i % 6 == 0 {
            s.push_str("\n  ");
        }
        let _ = write!(s, " {} {} {}", if a < 0.0 { '-' } else { '+' }, num(a.abs()), lp.var_names[j]);
    }
    s
}

/// The LP in CPLEX LP format, into `s`.
pub fn write(lp: &QuotientLp, s: &mut dyn Write) {
    for l in lp.preamble() {
        let _ = writeln!(s, "\\ {l}");
    }
    let _ = s.write_str(if lp.maximize() { "Maximize\n" } else { "Minimize\n" });
    let cost: Vec<(usize, f64)> = lp.cost.iter().enumerate().filter(|e| *e.1 != 0.0).map(|(j, &c)| (j, c)).collect();
    let _ = writeln!(s, " PH:{}", terms(lp, &cost));
    let _ = s.write_str("Subject To\n");
    for (u, row) in lp.flow.iter().enumerate() {
        let _ = writeln!(s, " {}:{} = {}", lp.flow_names[u], terms(lp, row), num(lp.flow_rhs[u]));
    }
    let _ = writeln!(s, " task:{} >= {}", terms(lp, &lp.task), num(lp.threshold));
    let _ = s.write_str("End\n");
}
