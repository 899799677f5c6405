//! Random formulas, for property tests and benchmarks: every operator, seeded and
//! portable through [`crate::rng::Rng`], so a seed names the same formulas everywhere.

use crate::diag::Span;
use crate::rng::Rng;
use crate::syntax::ast::{Formula, FormulaKind};

fn node(kind: FormulaKind) -> Formula {
    Formula { kind, span: Span::default() }
}

/// A formula of depth at most `depth` over `atoms` (not empty): leaves are mostly atoms,
/// sometimes `true`, `false` or `last`.
pub fn formula(rng: &mut Rng, depth: u32, atoms: &[&str]) -> Formula {
    use FormulaKind::*;
    if depth == 0 || rng.below(5) == 0 {
        return node(match rng.below(6 + atoms.len()) {
            0 => True,
            1 => False,
            2 => Last,
            i => Atom(atoms[i % atoms.len()].to_string()),
        });
    }
    let sub = |rng: &mut Rng| Box::new(formula(rng, depth - 1, atoms));
    node(match rng.below(11) {
        0 => Not(sub(rng)),
        1 => Next(sub(rng)),
        2 => WeakNext(sub(rng)),
        3 => Eventually(sub(rng)),
        4 => Always(sub(rng)),
        5 => And(sub(rng), sub(rng)),
        6 => Or(sub(rng), sub(rng)),
        7 => Implies(sub(rng), sub(rng)),
        8 => Iff(sub(rng), sub(rng)),
        9 => Until(sub(rng), sub(rng)),
        _ => Release(sub(rng), sub(rng)),
    })
}
