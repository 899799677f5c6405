//! Stage 1: text to AST. Parsing never panics: it returns the scenario, or a syntax
//! diagnostic that says in words what was expected.

pub mod ast;

use crate::diag::{Code, Diagnostic, Span};
use ast::*;
use pest::Parser;
use pest::iterators::Pair;
use pest::pratt_parser::{Assoc, Op, PrattParser};
use std::sync::OnceLock;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/opq.pest"]
struct OpqParser;

/// Parses a whole scenario file.
pub fn parse(source: &str) -> Result<Scenario, Diagnostic> {
    let mut pairs = OpqParser::parse(Rule::file, source).map_err(|e| syntax_error(source, e))?;
    let file = pairs.next().ok_or_else(|| Diagnostic::error(Code::Syntax, "empty parse"))?;
    let mut inner = file.into_inner();
    let header = inner.next().ok_or_else(|| Diagnostic::error(Code::Syntax, "missing header"))?;
    let name = ident(header.into_inner().nth(1).expect("grammar: scenario has a name"));
    let decls = inner.filter(|p| p.as_rule() != Rule::EOI).map(decl).collect();
    Ok(Scenario { name, decls })
}

/// Parses a standalone LTLf formula (the argument of `opq ltlf`).
pub fn parse_formula(source: &str) -> Result<Formula, Diagnostic> {
    let mut pairs = OpqParser::parse(Rule::formula_only, source).map_err(|e| syntax_error(source, e))?;
    let top = pairs.next().expect("grammar: formula_only");
    let f = top.into_inner().next().expect("grammar: formula_only holds a formula");
    Ok(formula(f))
}

fn span(p: &Pair<Rule>) -> Span {
    let s = p.as_span();
    Span::new(s.start(), s.end())
}

fn ident(p: Pair<Rule>) -> Ident {
    Ident { name: p.as_str().to_string(), span: span(&p) }
}

fn idents<'i>(pairs: impl Iterator<Item = Pair<'i, Rule>>) -> Vec<Ident> {
    pairs.filter(|p| p.as_rule() == Rule::ident).map(ident).collect()
}

fn number_value(s: &str) -> f64 {
    // The grammar only admits well-formed decimals, so this parse cannot fail.
    s.parse::<f64>().unwrap_or(f64::NAN)
}

fn prob(p: Pair<Rule>) -> Prob {
    let sp = span(&p);
    let mut nums = p.into_inner().map(|n| number_value(n.as_str()));
    let a = nums.next().unwrap_or(f64::NAN);
    let value = match nums.next() {
        Some(b) => a / b,
        None => a,
    };
    Prob { value, span: sp }
}

fn integer(p: Pair<Rule>) -> u64 {
    // Saturate: a number too large for u64 is certainly outside every grid.
    p.as_str().parse::<u64>().unwrap_or(u64::MAX)
}

fn weighted_states(p: Pair<Rule>) -> Vec<Weighted<Ident>> {
    p.into_inner()
        .map(|w| {
            let mut it = w.into_inner();
            let item = ident(it.next().expect("grammar: weighted_state has a name"));
            Weighted { item, prob: it.next().map(prob) }
        })
        .collect()
}

fn cell(p: Pair<Rule>) -> Cell {
    let sp = span(&p);
    let inner = p.into_inner().next().expect("grammar: cell");
    let at = match inner.as_rule() {
        Rule::integer => CellRef::Index(integer(inner)),
        _ => {
            let mut rc = inner.into_inner().map(integer);
            let r = rc.next().unwrap_or(0);
            let c = rc.next().unwrap_or(0);
            CellRef::RowCol(r, c)
        }
    };
    Cell { at, span: sp }
}

fn cell_set(p: Pair<Rule>) -> Vec<CellItem> {
    p.into_inner()
        .map(|item| match item.as_rule() {
            Rule::cell_range => {
                let sp = span(&item);
                let mut it = item.into_inner().map(cell);
                let a = it.next().expect("grammar: range start");
                let b = it.next().expect("grammar: range end");
                CellItem::Range(a, b, sp)
            }
            _ => CellItem::One(cell(item)),
        })
        .collect()
}

fn decl(p: Pair<Rule>) -> Decl {
    let sp = span(&p);
    let rule = p.as_rule();
    let mut it = p.into_inner();
    let kw = it.next().expect("grammar: declarations start with a keyword");
    let keyword = span(&kw);
    let kind = match rule {
        Rule::states_decl => DeclKind::States(idents(it)),
        Rule::actions_decl => DeclKind::Actions(idents(it)),
        Rule::initial_decl => DeclKind::Initial(weighted_states(it.next().expect("grammar"))),
        Rule::transitions_decl => DeclKind::Transitions(
            it.map(|row| {
                let rsp = span(&row);
                let mut parts: Vec<Pair<Rule>> = row.into_inner().collect();
                let succ = parts.pop().expect("grammar: row has successors");
                let mut names = parts.into_iter().map(ident);
                let state = names.next().expect("grammar: row has a state");
                TransitionRow { state, actions: names.collect(), successors: weighted_states(succ), span: rsp }
            })
            .collect(),
        ),
        Rule::label_decl => {
            let name = ident(it.next().expect("grammar"));
            DeclKind::Label { name, states: idents(it) }
        }
        Rule::observe_decl => DeclKind::Observe(it.map(|c| idents(c.into_inner())).collect()),
        Rule::start_state_decl => DeclKind::StartState(ident(it.next().expect("grammar"))),
        Rule::stop_action_decl => DeclKind::StopAction(ident(it.next().expect("grammar"))),
        Rule::grid_decl => {
            let width = integer(it.next().expect("grammar"));
            let height = integer(it.next().expect("grammar"));
            DeclKind::Grid { width, height }
        }
        Rule::walls_decl => DeclKind::Walls(cell_set(it.next().expect("grammar"))),
        Rule::alarms_decl => DeclKind::Alarms(cell_set(it.next().expect("grammar"))),
        Rule::slip_decl => DeclKind::Slip(prob(it.next().expect("grammar"))),
        Rule::start_decl => DeclKind::Start(
            it.next()
                .expect("grammar")
                .into_inner()
                .map(|w| {
                    let mut wi = w.into_inner();
                    let item = cell(wi.next().expect("grammar"));
                    Weighted { item, prob: wi.next().map(prob) }
                })
                .collect(),
        ),
        Rule::region_decl => {
            let name = ident(it.next().expect("grammar"));
            DeclKind::Region { name, cells: cell_set(it.next().expect("grammar")) }
        }
        Rule::sensor_decl => {
            let name = ident(it.next().expect("grammar"));
            let kind_pair = it.next().expect("grammar").into_inner().next().expect("grammar");
            let kind = if kind_pair.as_rule() == Rule::kw_binary { SensorKind::Binary } else { SensorKind::Precise };
            let _covers = it.next();
            DeclKind::Sensor { name, kind, cells: cell_set(it.next().expect("grammar")) }
        }
        Rule::drone_decl => {
            let name = ident(it.next().expect("grammar"));
            let mut route = Vec::new();
            let mut move_prob = None;
            let mut camera = Vec::new();
            for q in it {
                match q.as_rule() {
                    Rule::cell => route.push(cell(q)),
                    Rule::prob => move_prob = Some(prob(q)),
                    Rule::direction => {
                        let dsp = span(&q);
                        let d = match q.into_inner().next().map(|k| k.as_rule()) {
                            Some(Rule::kw_north) => Direction::North,
                            Some(Rule::kw_south) => Direction::South,
                            Some(Rule::kw_east) => Direction::East,
                            _ => Direction::West,
                        };
                        camera.push((d, dsp));
                    }
                    _ => {}
                }
            }
            let move_prob = move_prob.expect("grammar: drone has a move probability");
            DeclKind::Drone { name, route, move_prob, camera }
        }
        Rule::variant_decl => {
            let name = ident(it.next().expect("grammar"));
            let items = it
                .map(|q| {
                    if q.as_rule() == Rule::without {
                        VariantItem::Without(idents(q.into_inner()))
                    } else {
                        VariantItem::Decl(decl(q))
                    }
                })
                .collect();
            DeclKind::Variant { name, items }
        }
        Rule::task_decl => DeclKind::Task(formula(it.next().expect("grammar"))),
        Rule::secret_decl => DeclKind::Secret(formula(it.next().expect("grammar"))),
        Rule::objective_decl => {
            let o = it.next().expect("grammar").into_inner().next().expect("grammar");
            DeclKind::Objective(if o.as_rule() == Rule::kw_opacity {
                Objective::Opacity
            } else {
                Objective::Transparency
            })
        }
        Rule::threshold_decl => DeclKind::Thresholds(it.map(prob).collect()),
        other => unreachable!("grammar: {other:?} is not a declaration"),
    };
    Decl { kind, span: sp, keyword }
}

fn pratt() -> &'static PrattParser<Rule> {
    static PRATT: OnceLock<PrattParser<Rule>> = OnceLock::new();
    PRATT.get_or_init(|| {
        // Loosest first (semantics.md §2).
        PrattParser::new()
            .op(Op::infix(Rule::op_iff, Assoc::Left))
            .op(Op::infix(Rule::op_implies, Assoc::Right))
            .op(Op::infix(Rule::op_or, Assoc::Left))
            .op(Op::infix(Rule::op_and, Assoc::Left))
            .op(Op::infix(Rule::op_until, Assoc::Right) | Op::infix(Rule::op_release, Assoc::Right))
            .op(Op::prefix(Rule::op_not)
                | Op::prefix(Rule::op_next)
                | Op::prefix(Rule::op_wnext)
                | Op::prefix(Rule::op_eventually)
                | Op::prefix(Rule::op_always))
    })
}

fn formula(p: Pair<Rule>) -> Formula {
    pratt()
        .map_primary(|q| {
            let sp = span(&q);
            let kind = match q.as_rule() {
                Rule::paren => {
                    let inner = q.into_inner().next().expect("grammar: parenthesised formula");
                    return Formula { span: sp, ..formula(inner) };
                }
                Rule::lit_true => FormulaKind::True,
                Rule::lit_false => FormulaKind::False,
                Rule::lit_last => FormulaKind::Last,
                Rule::atom => FormulaKind::Atom(q.as_str().to_string()),
                other => unreachable!("grammar: {other:?} is not a primary"),
            };
            Formula { kind, span: sp }
        })
        .map_prefix(|op, x| {
            let sp = span(&op).join(x.span);
            let x = Box::new(x);
            let kind = match op.as_rule() {
                Rule::op_not => FormulaKind::Not(x),
                Rule::op_next => FormulaKind::Next(x),
                Rule::op_wnext => FormulaKind::WeakNext(x),
                Rule::op_eventually => FormulaKind::Eventually(x),
                _ => FormulaKind::Always(x),
            };
            Formula { kind, span: sp }
        })
        .map_infix(|a, op, b| {
            let sp = a.span.join(b.span);
            let (a, b) = (Box::new(a), Box::new(b));
            let kind = match op.as_rule() {
                Rule::op_iff => FormulaKind::Iff(a, b),
                Rule::op_implies => FormulaKind::Implies(a, b),
                Rule::op_or => FormulaKind::Or(a, b),
                Rule::op_and => FormulaKind::And(a, b),
                Rule::op_until => FormulaKind::Until(a, b),
                _ => FormulaKind::Release(a, b),
            };
            Formula { kind, span: sp }
        })
        .parse(p.into_inner())
}

// ------------------------------------------------------------------ syntax errors in words

/// What a rule looks like to a person, for "expected ..." messages.
fn describe(rule: Rule) -> Option<&'static str> {
    use Rule::*;
    Some(match rule {
        ident | atom => "a name",
        prob | number => "a probability",
        integer => "a whole number",
        cell | rowcol => "a cell (a number or `(row, col)`)",
        formula | paren | op_not | op_next | op_wnext | op_eventually | op_always | lit_true | lit_false | lit_last => {
            "a formula"
        }
        op_iff | op_implies | op_or | op_and | op_until | op_release => "an operator",
        kw_scenario => "`scenario NAME` (every file starts with it)",
        kw_states | kw_actions | kw_initial | kw_transitions | kw_label | kw_observe | kw_start_state
        | kw_stop_action | kw_task | kw_secret | kw_objective | kw_thresholds | kw_threshold | kw_grid | kw_walls
        | kw_alarms | kw_slip | kw_start | kw_region | kw_sensor | kw_drone | kw_variant => "a declaration",
        kw_without => "`without`",
        kw_opacity | kw_transparency | objective => "`opacity` or `transparency`",
        kw_binary | kw_precise | sensor_kind => "`binary` or `precise`",
        kw_covers => "`covers`",
        kw_route => "`route`",
        kw_move => "`move`",
        kw_camera => "`camera`",
        kw_north | kw_south | kw_east | kw_west | direction => "a direction (`north`, `south`, `east`, `west`)",
        EOI => "the end of the file",
        weighted_state | weighted_states => "a state name",
        transition => "a transition (`STATE ACTION -> SUCCESSOR: PROB, ...`)",
        obs_class => "a state name",
        _ => return None,
    })
}

/// Words that cannot be names; used to explain a keyword where a name was expected.
const KEYWORDS: &[&str] = &[
    "scenario",
    "states",
    "actions",
    "initial",
    "transitions",
    "label",
    "observe",
    "start_state",
    "stop_action",
    "task",
    "secret",
    "objective",
    "opacity",
    "transparency",
    "thresholds",
    "threshold",
    "grid",
    "walls",
    "alarms",
    "slip",
    "start",
    "region",
    "sensor",
    "binary",
    "precise",
    "covers",
    "drone",
    "route",
    "move",
    "camera",
    "north",
    "south",
    "east",
    "west",
    "variant",
    "without",
    "true",
    "false",
    "last",
    "WX",
    "X",
    "F",
    "G",
    "U",
    "R",
];

fn word_at(source: &str, pos: usize) -> &str {
    let rest = &source[pos..];
    let end = rest.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(rest.len());
    &rest[..end]
}

/// The token just before `pos`, skipping whitespace and comments (roughly: enough for a message).
fn previous_token(source: &str, pos: usize) -> Option<&str> {
    let before = &source[..pos];
    // Drop comment tails line by line.
    let mut end = before.len();
    loop {
        let trimmed = before[..end].trim_end();
        end = trimmed.len();
        let line_start = trimmed.rfind('\n').map_or(0, |i| i + 1);
        match trimmed[line_start..].find("//") {
            Some(c) => end = line_start + c,
            None => break,
        }
    }
    let t = &before[..end];
    let last = t.chars().next_back()?;
    let start = if last.is_alphanumeric() || last == '_' || last == '.' {
        t.rfind(|c: char| !(c.is_alphanumeric() || c == '_' || c == '.')).map_or(0, |i| i + 1)
    } else if t.ends_with("->") {
        t.len() - 2
    } else {
        t.len() - last.len_utf8()
    };
    Some(&t[start..])
}

fn syntax_error(source: &str, e: pest::error::Error<Rule>) -> Diagnostic {
    let pos = match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let positives = match &e.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        pest::error::ErrorVariant::CustomError { .. } => Vec::new(),
    };
    let mut wanted: Vec<&str> = Vec::new();
    for r in positives {
        if let Some(d) = describe(r) {
            if !wanted.contains(&d) {
                wanted.push(d);
            }
        }
    }
    // pest reports literal tokens (`{`, `->`, `:`) only by their enclosing rule; name the
    // punctuation that the grammar allows at this point when the rule list says nothing.
    let expected = match wanted.len() {
        0 => "something else".to_string(),
        1 => wanted[0].to_string(),
        _ => {
            let (last, init) = wanted.split_last().expect("non-empty");
            format!("{} or {}", init.join(", "), last)
        }
    };
    let at_end = pos >= source.trim_end().len();
    let word = word_at(source, pos);
    let found = if at_end {
        "the end of the file".to_string()
    } else if !word.is_empty() {
        format!("`{word}`")
    } else {
        let c = source[pos..].chars().next().unwrap_or(' ');
        format!("`{c}`")
    };
    let message = match previous_token(source, pos) {
        Some(prev) => format!("expected {expected} after `{prev}`, found {found}"),
        None => format!("expected {expected}, found {found}"),
    };
    let len = if at_end { 0 } else { word.len().max(source[pos..].chars().next().map_or(0, char::len_utf8)) };
    let sp = Span::new(pos, pos + len);
    let mut d = Diagnostic::error(Code::Syntax, message).at(sp, format!("expected {expected}"));
    if KEYWORDS.contains(&word) && wanted.contains(&"a name") {
        d.code = Code::Keyword;
        d = d.help(format!("`{word}` is a keyword of the language and cannot be used as a name; rename it"));
    } else if wanted.contains(&"a probability") {
        d = d.help("a probability is a number in [0, 1] such as `0.25`, or a fraction such as `1/4`");
    } else if wanted.contains(&"a formula") {
        d = d.help(
            "a formula is built from names, `true`, `false`, `last`, `! & | -> <->`, `X WX F G U R` and parentheses",
        );
    } else if wanted.contains(&"a declaration") {
        d = d.help("each declaration starts with a keyword: states, actions, initial, transitions, label, observe, task, secret, objective, thresholds (or grid, walls, alarms, slip, start, region, sensor, drone, variant)");
    } else {
        d = d.help("see the language tour in the README for the form of each declaration");
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    fn f(s: &str) -> String {
        parse_formula(s).map(|f| f.to_string()).unwrap_or_else(|d| panic!("{s}: {}", d.message))
    }

    #[test]
    fn precedence_and_associativity_follow_semantics_md() {
        assert_eq!(f("a | b & c"), "(a | (b & c))");
        assert_eq!(f("a -> b -> c"), "(a -> (b -> c))");
        assert_eq!(f("a <-> b -> c"), "(a <-> (b -> c))");
        assert_eq!(f("a U b U c"), "(a U (b U c))");
        assert_eq!(f("a & b U c"), "(a & (b U c))");
        assert_eq!(f("!a U X b"), "(!a U X b)");
        assert_eq!(f("F B & F A"), "(F B & F A)");
        assert_eq!(f("G (a -> F b)"), "G (a -> F b)");
        assert_eq!(f("WX false | last"), "(WX false | last)");
        assert_eq!(f("Xa"), "Xa", "X followed by letters is a name");
    }

    #[test]
    fn formula_spans_point_into_the_source() {
        let src = "F  (a U b)";
        let g = parse_formula(src).unwrap();
        assert_eq!(g.span, Span::new(0, 10));
        let FormulaKind::Eventually(inner) = g.kind else { panic!() };
        assert_eq!(&src[inner.span.start..inner.span.end], "(a U b)");
    }

    #[test]
    fn syntax_errors_speak_in_words() {
        let d = parse("scenario x\nstates a b\ninitial a:\n").unwrap_err();
        assert_eq!(d.message, "expected a probability after `:`, found the end of the file");
        let d = parse("scenario x\ntask F task\n").unwrap_err();
        assert_eq!(d.code, Code::Keyword);
        let d = parse_formula("a & (b | c").unwrap_err();
        assert!(d.message.contains("expected an operator"), "{}", d.message);
    }

    #[test]
    fn the_parser_never_panics_on_garbage() {
        // A small deterministic generator (no dependencies): xorshift over a token soup.
        let tokens = [
            "scenario", "s", "states", "a", "->", ":", "0.5", ",", "{", "}", "(", ")", "F", "U", "&", "|", "!", "X",
            "WX", "//c\n", "\n", "1/3", "..", "grid", "6", "x", "é", "\u{0}", "task", "=",
        ];
        let mut x: u64 = 0x9E3779B97F4A7C15;
        for _ in 0..20_000 {
            let mut s = String::new();
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let n = (x % 12) as usize;
            for _ in 0..n {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                s.push_str(tokens[(x % tokens.len() as u64) as usize]);
                s.push(' ');
            }
            let _ = parse(&s);
            let _ = parse_formula(&s);
        }
    }
}
