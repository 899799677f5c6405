//! Formulas from pest's flat token list to the AST, without recursion.
//!
//! The grammar leaves a formula flat (`unary* primary (binary unary* primary)*`), so pest
//! itself only recurses on parentheses; those are bounded by [`check_parentheses`] before
//! pest runs. Precedence and associativity (semantics.md §2) are applied here by an
//! operator-precedence (shunting-yard) loop with explicit stacks, parentheses included,
//! and every node's nesting depth is checked against [`MAX_FORMULA_DEPTH`], so that every
//! later walk over a formula (lowering to a DFA, evaluation, printing, dropping) recurses
//! at most that deep.

use super::{Rule, span, tree_error};
use crate::diag::{Code, Diagnostic, Span};
use crate::syntax::ast::{Formula, FormulaKind};
use pest::iterators::{Pair, Pairs};

/// The deepest formula opq reads: parentheses, unary operators and chains of binary
/// operators each add one level (`X X X a` is 4 deep, `a -> b -> c` 3).
pub const MAX_FORMULA_DEPTH: usize = 1000;

fn too_deep(at: Span, what: &str) -> Diagnostic {
    Diagnostic::error(
        Code::Nesting,
        format!("the formula is nested more than {MAX_FORMULA_DEPTH} levels deep ({what})"),
    )
    .at(at, format!("nesting level {} starts here", MAX_FORMULA_DEPTH + 1))
    .help(
        "factor the formula: give a repeated part a label or region, or write long chains with fewer levels of nesting",
    )
}

/// Refuses a source whose parentheses nest deeper than [`MAX_FORMULA_DEPTH`] (comments
/// skipped), before pest's recursive descent sees them.
pub fn check_parentheses(source: &str) -> Result<(), Diagnostic> {
    let bytes = source.as_bytes();
    let (mut depth, mut i) = (0usize, 0usize);
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'(' => {
                depth += 1;
                if depth > MAX_FORMULA_DEPTH {
                    return Err(too_deep(Span::new(i, i + 1), "parentheses"));
                }
            }
            b')' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Op {
    Not,
    Next,
    WeakNext,
    Eventually,
    Always,
    Iff,
    Implies,
    Or,
    And,
    Until,
    Release,
}

impl Op {
    fn of(rule: Rule) -> Option<Op> {
        Some(match rule {
            Rule::op_not => Op::Not,
            Rule::op_next => Op::Next,
            Rule::op_wnext => Op::WeakNext,
            Rule::op_eventually => Op::Eventually,
            Rule::op_always => Op::Always,
            Rule::op_iff => Op::Iff,
            Rule::op_implies => Op::Implies,
            Rule::op_or => Op::Or,
            Rule::op_and => Op::And,
            Rule::op_until => Op::Until,
            Rule::op_release => Op::Release,
            _ => return None,
        })
    }
    fn is_prefix(self) -> bool {
        matches!(self, Op::Not | Op::Next | Op::WeakNext | Op::Eventually | Op::Always)
    }
    /// Binding strength, loosest first (semantics.md §2), and right associativity.
    fn precedence(self) -> (u8, bool) {
        match self {
            Op::Iff => (1, false),
            Op::Implies => (2, true),
            Op::Or => (3, false),
            Op::And => (4, false),
            Op::Until | Op::Release => (5, true),
            _ => (6, true),
        }
    }
}

/// An entry of the operator stack: an operator, or an open parenthesis (with the span
/// of the whole parenthesised formula).
enum Pending {
    Op(Op, Span),
    Open(Span),
}

/// The operand stack: formulas with their nesting depth.
struct Operands {
    items: Vec<(Formula, usize)>,
    whole: Span,
}

impl Operands {
    fn pop(&mut self) -> Result<(Formula, usize), Diagnostic> {
        self.items.pop().ok_or_else(|| tree_error("operand", self.whole))
    }

    fn push(&mut self, f: Formula, depth: usize, at: Span) -> Result<(), Diagnostic> {
        if depth > MAX_FORMULA_DEPTH {
            return Err(too_deep(at, "operators"));
        }
        self.items.push((f, depth));
        Ok(())
    }

    /// Applies `op` (written at `at`) to the operands on top of the stack.
    fn apply(&mut self, op: Op, at: Span) -> Result<(), Diagnostic> {
        use FormulaKind as K;
        let (b, db) = self.pop()?;
        if op.is_prefix() {
            let sp = at.join(b.span);
            let x = Box::new(b);
            let kind = match op {
                Op::Not => K::Not(x),
                Op::Next => K::Next(x),
                Op::WeakNext => K::WeakNext(x),
                Op::Eventually => K::Eventually(x),
                _ => K::Always(x),
            };
            return self.push(Formula { kind, span: sp }, db + 1, at);
        }
        let (a, da) = self.pop()?;
        let sp = a.span.join(b.span);
        let (a, b) = (Box::new(a), Box::new(b));
        let kind = match op {
            Op::Iff => K::Iff(a, b),
            Op::Implies => K::Implies(a, b),
            Op::Or => K::Or(a, b),
            Op::And => K::And(a, b),
            Op::Until => K::Until(a, b),
            _ => K::Release(a, b),
        };
        self.push(Formula { kind, span: sp }, da.max(db) + 1, at)
    }
}

/// Builds the formula of a `formula` pair.
pub fn build(p: Pair<Rule>) -> Result<Formula, Diagnostic> {
    let whole = span(&p);
    let mut operands = Operands { items: Vec::new(), whole };
    let mut pending: Vec<Pending> = Vec::new();
    // The token lists being read: the formula's, then one per open parenthesis.
    let mut lists: Vec<Pairs<Rule>> = vec![p.into_inner()];
    // After an operand is complete, the prefix operators waiting for it apply.
    let finish_operand = |pending: &mut Vec<Pending>, operands: &mut Operands| -> Result<(), Diagnostic> {
        while let Some(Pending::Op(op, at)) = pending.last() {
            if !op.is_prefix() {
                break;
            }
            let (op, at) = (*op, *at);
            pending.pop();
            operands.apply(op, at)?;
        }
        Ok(())
    };
    while let Some(list) = lists.last_mut() {
        let Some(q) = list.next() else {
            // The end of a list: apply what is left down to its parenthesis.
            lists.pop();
            loop {
                match pending.pop() {
                    Some(Pending::Op(op, at)) => operands.apply(op, at)?,
                    Some(Pending::Open(paren)) => {
                        // The parenthesised formula spans its parentheses.
                        let (mut f, depth) = operands.pop()?;
                        f.span = paren;
                        operands.push(f, depth + 1, Span::new(paren.start, paren.start + 1))?;
                        break;
                    }
                    None => break,
                }
            }
            if !lists.is_empty() {
                finish_operand(&mut pending, &mut operands)?;
            }
            continue;
        };
        let sp = span(&q);
        let kind = match q.as_rule() {
            Rule::paren => {
                pending.push(Pending::Open(sp));
                let inner = q.into_inner().next().ok_or_else(|| tree_error("parenthesised formula", sp))?;
                lists.push(inner.into_inner());
                continue;
            }
            Rule::lit_true => FormulaKind::True,
            Rule::lit_false => FormulaKind::False,
            Rule::lit_last => FormulaKind::Last,
            Rule::atom => FormulaKind::Atom(q.as_str().to_string()),
            rule => match Op::of(rule) {
                Some(op) if op.is_prefix() => {
                    pending.push(Pending::Op(op, sp));
                    continue;
                }
                Some(op) => {
                    let (prec, right) = op.precedence();
                    while let Some(Pending::Op(top, at)) = pending.last() {
                        let (tp, _) = top.precedence();
                        if tp > prec || (tp == prec && !right) {
                            let (top, at) = (*top, *at);
                            pending.pop();
                            operands.apply(top, at)?;
                        } else {
                            break;
                        }
                    }
                    pending.push(Pending::Op(op, sp));
                    continue;
                }
                None => return Err(tree_error("formula", sp)),
            },
        };
        operands.push(Formula { kind, span: sp }, 1, sp)?;
        finish_operand(&mut pending, &mut operands)?;
    }
    let (f, _) = operands.pop()?;
    if !operands.items.is_empty() {
        return Err(tree_error("single formula", whole));
    }
    Ok(f)
}
