//! Stage 1: text to AST. Parsing never panics: it returns the scenario, or a syntax
//! diagnostic that says in words what was expected.

pub mod ast;
mod formula;
pub mod index;

pub use formula::MAX_FORMULA_DEPTH;

use crate::diag::{Code, Diagnostic, Span};
use ast::*;
use pest::Parser;
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/opq.pest"]
struct OpqParser;

/// Parses a whole scenario file.
pub fn parse(source: &str) -> Result<Scenario, Diagnostic> {
    formula::check_parentheses(source)?;
    let mut pairs = parse_rule(Rule::file, source)?;
    let whole = Span::new(0, source.len());
    let file = need(pairs.next(), "file", whole)?;
    let mut inner = file.into_inner();
    let header = need(inner.next(), "scenario header", whole)?;
    let at = span(&header);
    let name = ident(need(header.into_inner().nth(1), "scenario name", at)?);
    let decls = inner.filter(|p| p.as_rule() != Rule::EOI).map(decl).collect::<Result<_, _>>()?;
    Ok(Scenario { name, decls })
}

/// Parses a standalone LTLf formula (the argument of `opq ltlf`).
pub fn parse_formula(source: &str) -> Result<Formula, Diagnostic> {
    formula::check_parentheses(source)?;
    let mut pairs = parse_rule(Rule::formula_only, source).map_err(formula_diagnostic)?;
    let whole = Span::new(0, source.len());
    let top = need(pairs.next(), "formula", whole)?;
    formula(need(top.into_inner().next(), "formula", whole)?)
}

/// A child the grammar guarantees. Its absence would be a bug in opq's tree walk, so it
/// is reported as a diagnostic rather than a panic.
fn need<'i>(p: Option<Pair<'i, Rule>>, what: &str, at: Span) -> Result<Pair<'i, Rule>, Diagnostic> {
    p.ok_or_else(|| tree_error(what, at))
}

fn tree_error(what: &str, at: Span) -> Diagnostic {
    Diagnostic::error(Code::Syntax, format!("internal error: the parse tree has no {what} here"))
        .at(at, "while reading this")
        .help("this is a bug in opq, not in the file: please report it with the file")
}

/// Parses with pest. A failure is parsed again with pest's parse attempts tracked (three
/// times slower, so only then), so that the error can name the punctuation it expected.
fn parse_rule(rule: Rule, source: &str) -> Result<pest::iterators::Pairs<'_, Rule>, Diagnostic> {
    if let Some(at) = unclosed_block_comment(source) {
        return Err(Diagnostic::error(Code::Syntax, "this block comment is never closed")
            .at(Span::new(at, at + 2), "`/*` opens a comment that runs to the end of the file")
            .help("close it with `*/` (block comments do not nest), or use `//` line comments"));
    }
    OpqParser::parse(rule, source).or_else(|_| {
        // The flag is global: it is only set under this lock, and only for this parse.
        static DETAIL: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let _only_us = DETAIL.lock().unwrap_or_else(|e| e.into_inner());
        pest::set_error_detail(true);
        let again = OpqParser::parse(rule, source);
        pest::set_error_detail(false);
        again.map_err(|e| syntax_error(source, e))
    })
}

/// The offset of a `/*` that no `*/` closes (outside `//` comments), if any.
pub fn unclosed_block_comment(source: &str) -> Option<usize> {
    let b = source.as_bytes();
    let mut i = 0;
    while i + 1 < b.len() {
        match (b[i], b[i + 1]) {
            (b'/', b'/') => i = source[i..].find('\n').map_or(b.len(), |n| i + n),
            (b'/', b'*') => match source[i + 2..].find("*/") {
                Some(n) => i += 2 + n + 2,
                None => return Some(i),
            },
            _ => i += 1,
        }
    }
    None
}

/// The pest parse tree of a scenario flattened to (rule, text of leaves): two texts with
/// the same sequence mean the same scenario (whitespace and comments are not in it).
/// Used by `opq fmt` to prove that a layout change kept the meaning.
pub fn tree_fingerprint(source: &str) -> Result<Vec<(String, Option<String>)>, Diagnostic> {
    // Bounded first, as in `parse`: pest recurses on parentheses.
    formula::check_parentheses(source)?;
    let pairs = parse_rule(Rule::file, source)?;
    Ok(pairs
        .flatten()
        .map(|p| {
            let leaf = p.clone().into_inner().next().is_none();
            (format!("{:?}", p.as_rule()), leaf.then(|| p.as_str().to_string()))
        })
        .collect())
}

fn span(p: &Pair<Rule>) -> Span {
    let s = p.as_span();
    Span::new(s.start(), s.end())
}

/// The span of a declaration or row without the whitespace and comments that pest may
/// leave at its end (so that a diagnostic does not underline a trailing comment).
fn tight_span(p: &Pair<Rule>) -> Span {
    let mut text = p.as_str();
    loop {
        let trimmed = text.trim_end();
        let line_start = trimmed.rfind('\n').map_or(0, |i| i + 1);
        if let Some(c) = trimmed[line_start..].find("//") {
            text = &trimmed[..line_start + c];
        } else if let Some(open) = trimmed.strip_suffix("*/").and_then(|t| t.rfind("/*")) {
            text = &trimmed[..open];
        } else {
            text = trimmed;
            break;
        }
    }
    let start = p.as_span().start();
    Span::new(start, start + text.len())
}

/// `miss P` or `false P`.
fn noise_item(p: Pair<Rule>) -> Result<NoiseItem, Diagnostic> {
    let sp = span(&p);
    let mut it = p.into_inner();
    let kw = need(it.next(), "`miss` or `false`", sp)?;
    let kind = if kw.as_rule() == Rule::kw_miss { NoiseKind::Miss } else { NoiseKind::FalseAlarm };
    let pr = prob(need(it.next(), "probability", sp)?);
    Ok(NoiseItem { kind, keyword: span(&kw), prob: pr })
}

fn ident(p: Pair<Rule>) -> Ident {
    Ident { name: p.as_str().to_string(), span: span(&p) }
}

fn path_lit(p: Pair<Rule>) -> PathLit {
    let sp = span(&p);
    let value = p.into_inner().next().map(|t| t.as_str().to_string()).unwrap_or_default();
    PathLit { value, span: sp }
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

/// A grid size or cell index. The grammar admits only digits, so the one failure is a
/// number past `u64`: an error at the number, never a silently saturated value that the
/// grid check would then print as `18446744073709551615`.
fn integer(p: Pair<Rule>) -> Result<u64, Diagnostic> {
    p.as_str().parse::<u64>().map_err(|_| {
        let digits = p.as_str();
        let shown = if digits.len() > 40 { format!("a {}-digit number", digits.len()) } else { format!("`{digits}`") };
        Diagnostic::error(Code::Grid, format!("{shown} is out of range for a grid size or cell number"))
            .at(span(&p), "number out of range")
            .help("write a number of at most 1048576: a grid has at most 1048576 cells in all")
    })
}

/// A cost or a budget: a whole number of the user's unit of money.
fn count(p: Pair<Rule>) -> Result<Count, Diagnostic> {
    let at = span(&p);
    let value = p.as_str().parse::<u64>().map_err(|_| {
        Diagnostic::error(Code::Design, "this cost or budget is too large")
            .at(at, "number out of range")
            .help(format!("costs and budgets are whole numbers of at most {}", u64::MAX))
    })?;
    Ok(Count { value, span: at })
}

fn weighted_states(p: Pair<Rule>) -> Result<Vec<Weighted<Ident>>, Diagnostic> {
    p.into_inner()
        .map(|w| {
            let at = span(&w);
            let mut it = w.into_inner();
            let item = ident(need(it.next(), "state name", at)?);
            Ok(Weighted { item, prob: it.next().map(prob) })
        })
        .collect()
}

fn cell(p: Pair<Rule>) -> Result<Cell, Diagnostic> {
    let sp = span(&p);
    let inner = need(p.into_inner().next(), "cell", sp)?;
    let at = match inner.as_rule() {
        Rule::integer => CellRef::Index(integer(inner)?),
        _ => {
            let mut rc = inner.into_inner().map(integer);
            let r = rc.next().transpose()?.unwrap_or(0);
            let c = rc.next().transpose()?.unwrap_or(0);
            CellRef::RowCol(r, c)
        }
    };
    Ok(Cell { at, span: sp })
}

fn cell_set(p: Pair<Rule>) -> Result<Vec<CellItem>, Diagnostic> {
    p.into_inner()
        .map(|item| match item.as_rule() {
            Rule::cell_range => {
                let sp = span(&item);
                let mut it = item.into_inner();
                let a = cell(need(it.next(), "range start", sp)?)?;
                let b = cell(need(it.next(), "range end", sp)?)?;
                Ok(CellItem::Range(a, b, sp))
            }
            _ => Ok(CellItem::One(cell(item)?)),
        })
        .collect()
}

fn decl(p: Pair<Rule>) -> Result<Decl, Diagnostic> {
    let sp = tight_span(&p);
    let rule = p.as_rule();
    let mut it = p.into_inner();
    let kw = need(it.next(), "keyword", sp)?;
    let keyword = span(&kw);
    // The next child the grammar guarantees for this declaration.
    let mut next = |what: &str| need(it.next(), what, sp);
    let kind = match rule {
        Rule::states_decl => DeclKind::States(idents(it)),
        Rule::actions_decl => DeclKind::Actions(idents(it)),
        Rule::initial_decl => DeclKind::Initial(weighted_states(next("initial states")?)?),
        Rule::transitions_decl => DeclKind::Transitions(
            it.map(|row| {
                let rsp = tight_span(&row);
                let mut parts: Vec<Pair<Rule>> = row.into_inner().collect();
                let succ = need(parts.pop(), "successors", rsp)?;
                let mut names = parts.into_iter().map(ident);
                let state = names.next().ok_or_else(|| tree_error("state", rsp))?;
                Ok(TransitionRow { state, actions: names.collect(), successors: weighted_states(succ)?, span: rsp })
            })
            .collect::<Result<_, Diagnostic>>()?,
        ),
        Rule::label_decl => {
            let name = ident(next("label name")?);
            DeclKind::Label { name, states: idents(it) }
        }
        Rule::observe_decl => DeclKind::Observe(
            it.map(|c| {
                let mut parts = c.into_inner().peekable();
                let silent = parts.next_if(|q| q.as_rule() == Rule::kw_silent).map(|q| span(&q));
                ObsClass { silent, states: idents(parts) }
            })
            .collect(),
        ),
        Rule::noise_decl => DeclKind::Noise(
            it.map(|row| {
                let rsp = tight_span(&row);
                let mut parts = row.into_inner();
                let state = ident(need(parts.next(), "state", rsp)?);
                let classes = weighted_states(need(parts.next(), "classes", rsp)?)?;
                Ok(NoiseRow { state, classes, span: rsp })
            })
            .collect::<Result<_, Diagnostic>>()?,
        ),
        Rule::observer_decl => {
            let k = next("observer kind")?;
            let at = span(&k);
            DeclKind::Observer(match need(k.into_inner().next(), "observer kind", at)?.as_rule() {
                Rule::kw_changes => Observer::Changes,
                Rule::kw_events => Observer::Events,
                _ => Observer::Clock,
            })
        }
        Rule::start_state_decl => DeclKind::StartState(ident(next("state")?)),
        Rule::stop_action_decl => DeclKind::StopAction(ident(next("action")?)),
        Rule::grid_decl => {
            let width = integer(next("width")?)?;
            let height = integer(next("height")?)?;
            DeclKind::Grid { width, height }
        }
        Rule::walls_decl => DeclKind::Walls(cell_set(next("cells")?)?),
        Rule::alarms_decl => DeclKind::Alarms(cell_set(next("cells")?)?),
        Rule::slip_decl => DeclKind::Slip(prob(next("probability")?)),
        Rule::start_decl => DeclKind::Start(
            next("start cells")?
                .into_inner()
                .map(|w| {
                    let at = span(&w);
                    let mut wi = w.into_inner();
                    let item = cell(need(wi.next(), "cell", at)?)?;
                    Ok(Weighted { item, prob: wi.next().map(prob) })
                })
                .collect::<Result<_, Diagnostic>>()?,
        ),
        Rule::region_decl => {
            let name = ident(next("region name")?);
            DeclKind::Region { name, cells: cell_set(next("cells")?)? }
        }
        Rule::sensor_decl => {
            let name = ident(next("sensor name")?);
            let kind_pair = next("sensor kind")?;
            let at = span(&kind_pair);
            let kind_pair = need(kind_pair.into_inner().next(), "sensor kind", at)?;
            let kind = if kind_pair.as_rule() == Rule::kw_binary { SensorKind::Binary } else { SensorKind::Precise };
            let _covers = next("`covers`")?;
            let cells = cell_set(next("cells")?)?;
            DeclKind::Sensor { name, kind, cells, noise: it.map(noise_item).collect::<Result<_, _>>()? }
        }
        Rule::drone_decl => {
            let name = ident(next("drone name")?);
            let mut route = Vec::new();
            let mut move_prob = None;
            let mut camera = Vec::new();
            let mut noise = Vec::new();
            for q in it {
                match q.as_rule() {
                    Rule::noise_item => noise.push(noise_item(q)?),
                    Rule::cell => route.push(cell(q)?),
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
            let move_prob = move_prob.ok_or_else(|| tree_error("move probability", sp))?;
            DeclKind::Drone { name, route, move_prob, camera, noise }
        }
        Rule::variant_decl => {
            let name = ident(next("variant name")?);
            let items = it
                .map(|q| {
                    Ok(if q.as_rule() == Rule::without {
                        VariantItem::Without(idents(q.into_inner()))
                    } else {
                        VariantItem::Decl(decl(q)?)
                    })
                })
                .collect::<Result<_, Diagnostic>>()?;
            DeclKind::Variant { name, items }
        }
        Rule::candidate_decl => {
            let inner = decl(next("sensor or drone")?)?;
            let cost = match it.next() {
                Some(c) => {
                    let at = span(&c);
                    let n = need(c.into_inner().nth(1), "cost", at)?;
                    Some(count(n)?)
                }
                None => None,
            };
            DeclKind::Candidate { decl: Box::new(inner), cost }
        }
        Rule::budget_decl => {
            let n = next("budget")?;
            DeclKind::Budget(count(n)?)
        }
        Rule::task_decl => DeclKind::Task(formula(next("formula")?)?),
        Rule::secret_decl => DeclKind::Secret(formula(next("formula")?)?),
        Rule::objective_decl => {
            let o = next("objective")?;
            let at = span(&o);
            let o = need(o.into_inner().next(), "objective", at)?;
            DeclKind::Objective(if o.as_rule() == Rule::kw_opacity {
                Objective::Opacity
            } else {
                Objective::Transparency
            })
        }
        Rule::threshold_decl => DeclKind::Thresholds(it.map(prob).collect()),
        Rule::model_decl => {
            let format = ident(next("model format")?);
            let path = path_lit(next("file name")?);
            let mut files = Vec::new();
            for f in it {
                let fsp = span(&f);
                let mut parts = f.into_inner();
                let key = need(parts.next(), "file kind", fsp)?;
                let key = Ident { name: key.as_str().to_string(), span: span(&key) };
                files.push((key, path_lit(need(parts.next(), "file name", fsp)?)));
            }
            DeclKind::Model { format, path, files }
        }
        _ => return Err(tree_error("declaration", sp)),
    };
    Ok(Decl { kind, span: sp, keyword })
}

fn formula(p: Pair<Rule>) -> Result<Formula, Diagnostic> {
    formula::build(p)
}

// ------------------------------------------------------------------ syntax errors in words

/// What a rule looks like to a person, for "expected ..." messages.
fn describe(rule: Rule) -> Option<&'static str> {
    use Rule::*;
    Some(match rule {
        ident | atom => "a name",
        prob | number => "a probability",
        integer => "a whole number",
        cell | rowcol | cell_set | cell_range | weighted_cell | weighted_cells => "a cell (a number or `(row, col)`)",
        formula | paren | op_not | op_next | op_wnext | op_eventually | op_always | lit_true | lit_false | lit_last => {
            "a formula"
        }
        op_iff | op_implies | op_or | op_and | op_until | op_release => "an operator",
        kw_scenario => "`scenario NAME` (every file starts with it)",
        kw_states | kw_actions | kw_initial | kw_transitions | kw_label | kw_observe | kw_start_state
        | kw_stop_action | kw_task | kw_secret | kw_objective | kw_thresholds | kw_threshold | kw_grid | kw_walls
        | kw_alarms | kw_slip | kw_start | kw_region | kw_sensor | kw_drone | kw_variant | kw_observer | kw_model
        | kw_noise | kw_candidate | kw_budget => "a declaration",
        kw_cost => "`cost`",
        kw_clock | kw_changes | kw_events | observer_kind => "`clock`, `changes` or `events`",
        kw_silent => "`silent`",
        kw_miss | kw_false | noise_item => "`miss P` or `false P` (a noisy reading)",
        noise_row => "a noise row (`STATE -> STATE: PROB, ...`)",
        path | path_text => "a file name in double quotes",
        model_file => "a file kind and name (`labels \"m.lab\"`)",
        kw_without => "`without`",
        kw_none => "`none` (a label that holds nowhere) or state names",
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
pub const KEYWORDS: &[&str] = &[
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
    "observer",
    "silent",
    "noise",
    "miss",
    "candidate",
    "cost",
    "budget",
    "none",
    "model",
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
        t.char_indices()
            .rev()
            .find(|&(_, c)| !(c.is_alphanumeric() || c == '_' || c == '.'))
            .map_or(0, |(i, c)| i + c.len_utf8())
    } else if t.ends_with("->") {
        t.len() - 2
    } else {
        t.len() - last.len_utf8()
    };
    Some(&t[start..])
}

/// How each declaration is written, for help lines.
const FORMS: &[(&str, &str)] = &[
    ("scenario", "`scenario NAME`"),
    ("states", "`states S1 S2 ...`"),
    ("actions", "`actions A1 A2 ...`"),
    ("initial", "`initial S` or `initial S1: P, S2: P`"),
    ("transitions", "`transitions { STATE ACTION ... -> SUCCESSOR: P, SUCCESSOR: P }`, one row per line"),
    ("label", "`label NAME = S1 S2 ...` or `label NAME = none`"),
    ("observe", "`observe { S1 | S2 S3 | silent S4 ... }`"),
    ("observer", "`observer clock`, `observer changes` or `observer events`"),
    ("start_state", "`start_state NAME`"),
    ("stop_action", "`stop_action NAME`"),
    ("task", "`task FORMULA`, for example `task F goal`"),
    ("secret", "`secret FORMULA`, for example `secret F (a & X b)`"),
    ("objective", "`objective opacity` or `objective transparency`"),
    ("thresholds", "`thresholds P1 P2 ...`"),
    ("threshold", "`threshold P ...`"),
    ("grid", "`grid WIDTH x HEIGHT`, for example `grid 6 x 6`"),
    ("walls", "`walls CELLS`, for example `walls 3 7..9 (2,0)..(3,1)`"),
    ("alarms", "`alarms CELLS`"),
    ("slip", "`slip P`"),
    ("start", "`start CELL` or `start C1: P, C2: P`"),
    ("region", "`region NAME = CELLS`"),
    ("noise", "`noise { STATE -> STATE: P, STATE }`: the classes entering a state may emit, one row per state"),
    ("sensor", "`sensor NAME binary covers CELLS` (or `precise`), optionally followed by `miss P false P`"),
    ("drone", "`drone NAME route C1 C2 ... move P`, optionally followed by `camera north east ...` and `miss P`"),
    ("variant", "`variant NAME { without NAME ... DECLARATIONS }`"),
    ("candidate", "`candidate sensor NAME binary covers CELLS cost N` or `candidate drone NAME route ... cost N`"),
    ("budget", "`budget N`"),
];

/// How the declaration that `keyword` begins is written, if it begins one (`opq fmt`
/// starts a line at each).
pub fn declaration_form(keyword: &str) -> Option<&'static str> {
    FORMS.iter().find(|(k, _)| *k == keyword).map(|(_, f)| *f)
}

/// The code of each line before `pos` (comments cut off), with the offset it starts at.
fn code_before(source: &str, pos: usize) -> impl Iterator<Item = (usize, &str)> {
    let before = &source[..pos];
    before.split_inclusive('\n').scan(0, |start, line| {
        let at = *start;
        *start += line.len();
        Some((at, line.split("//").next().unwrap_or("")))
    })
}

/// The keyword of the declaration that `pos` lies in.
fn current_declaration(source: &str, pos: usize) -> Option<&'static str> {
    let mut last = None;
    for (_, code) in code_before(source, pos) {
        for w in code.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')) {
            if let Some((k, _)) = FORMS.iter().find(|(k, _)| *k == w) {
                last = Some(*k);
            }
        }
    }
    last
}

/// The offset of the last `open` bracket before `pos` that is not closed before it.
fn unclosed(source: &str, pos: usize, open: char, close: char) -> Option<usize> {
    let mut stack = Vec::new();
    for (at, code) in code_before(source, pos) {
        for (i, c) in code.char_indices() {
            if c == open {
                stack.push(at + i);
            } else if c == close {
                stack.pop();
            }
        }
    }
    stack.pop()
}

fn syntax_error(source: &str, e: pest::error::Error<Rule>) -> Diagnostic {
    let mut pos = match e.location {
        pest::error::InputLocation::Pos(p) => p,
        pest::error::InputLocation::Span((s, _)) => s,
    };
    let mut positives = match &e.variant {
        pest::error::ErrorVariant::ParsingError { positives, .. } => positives.clone(),
        pest::error::ErrorVariant::CustomError { .. } => Vec::new(),
    };
    // pest names only rules; the literal tokens (`->`, `:`, `x`, `}`) that the grammar
    // wanted come from its parse attempts, which also see past a failed declaration
    // (pest backtracks to the declaration's start, the attempts remember the failure).
    let mut tokens: Vec<String> = Vec::new();
    if let Some(attempts) = e.parse_attempts() {
        // Punctuation, and the `x` of `grid W x H`: not whitespace, comments, character
        // ranges (shown as `a..z`) or the letters of names and keywords.
        let literal = |t: &String| {
            let punctuation = t.chars().all(|c| c.is_ascii_punctuation()) && !["//", "/*", "_"].contains(&t.as_str());
            (punctuation && !(t.len() > 2 && t.contains(".."))) || t == "x"
        };
        let found: Vec<String> =
            attempts.expected_tokens().iter().map(|t| t.to_string()).filter(|t| literal(t)).collect();
        if attempts.max_position >= pos && !found.is_empty() {
            if attempts.max_position > pos {
                pos = attempts.max_position;
                positives = attempts.call_stacks().iter().filter_map(|c| c.deepest.get_rule().copied()).collect();
            }
            tokens = found;
        }
    }
    let mut wanted: Vec<String> = Vec::new();
    for d in positives.into_iter().filter_map(describe) {
        if !wanted.iter().any(|w| w == d) {
            wanted.push(d.to_string());
        }
    }
    let has = |wanted: &[String], s: &str| wanted.iter().any(|w| w == s);
    for t in tokens {
        // Tokens that start or make up what a description already says.
        let said = match t.as_str() {
            "&" | "|" | "->" | "<->" => has(&wanted, "an operator"),
            "!" => has(&wanted, "a formula"),
            "." => has(&wanted, "a probability"),
            "(" => has(&wanted, "a formula") || has(&wanted, "a cell (a number or `(row, col)`)"),
            _ => false,
        };
        if said {
            continue;
        }
        let t = format!("`{t}`");
        if !wanted.contains(&t) {
            wanted.push(t);
        }
    }
    if has(&wanted, "a declaration") {
        wanted.retain(|w| w != "the end of the file");
    }
    if has(&wanted, "a formula") {
        // A name is a formula.
        wanted.retain(|w| w != "a name");
    }
    let word = word_at(source, pos);
    let starts_declaration = FORMS.iter().any(|(k, _)| *k == word);
    // A declaration keyword inside an open `{ ... }` or `( ... )`: it was never closed.
    let unclosed = if starts_declaration {
        unclosed(source, pos, '{', '}')
            .map(|b| (b, '{', '}'))
            .or_else(|| unclosed(source, pos, '(', ')').filter(|_| has(&wanted, "`)`")).map(|b| (b, '(', ')')))
    } else {
        None
    };
    if let Some((_, _, close)) = unclosed {
        let close = format!("`{close}`");
        if !has(&wanted, &close) {
            wanted.push(close);
        }
    }
    let expected = match wanted.split_last() {
        None => "something else".to_string(),
        Some((last, [])) => last.clone(),
        Some((last, init)) => format!("{} or {}", init.join(", "), last),
    };
    let at_end = pos >= source.trim_end().len();
    let found = if at_end {
        "the end of the file".to_string()
    } else if !word.is_empty() {
        // A word may be megabytes long: quote the start of it.
        format!("`{}`", crate::diag::excerpt(word))
    } else {
        let c = source[pos..].chars().next().unwrap_or(' ');
        format!("`{c}`")
    };
    let prev = previous_token(source, pos);
    let message = match prev {
        Some(prev) => format!("expected {expected} after `{}`, found {found}", crate::diag::excerpt(prev)),
        None => format!("expected {expected}, found {found}"),
    };
    let len = if at_end { 0 } else { word.len().max(source[pos..].chars().next().map_or(0, char::len_utf8)) };
    let sp = Span::new(pos, pos + len);
    let mut d = Diagnostic::error(Code::Syntax, message).at(sp, format!("expected {expected}"));
    let wants = |s: &str| has(&wanted, s);
    // A misspelt declaration keyword.
    let suggestion = if word.is_empty() || KEYWORDS.contains(&word) {
        None
    } else {
        crate::diag::suggest(word, FORMS.iter().map(|(k, _)| *k).filter(|k| *k != "scenario"))
    };
    // A keyword on a new line where a name was expected usually starts the next
    // declaration: the one before it is unfinished.
    let same_line = source[..pos].rfind('\n').is_none_or(|nl| {
        let line = &source[nl + 1..pos];
        !line.trim().is_empty() && !line.trim_start().starts_with("//")
    });
    let unfinished = starts_declaration && !same_line;
    if wants(describe(Rule::kw_scenario).unwrap_or_default()) {
        d = d.help("every .opq file starts with `scenario NAME`, after comments only: add it as the first line");
    } else if KEYWORDS.contains(&word) && (wants("a name") || wants("a formula")) && !unfinished {
        d.code = Code::Keyword;
        d = d.help(format!("`{word}` is a keyword of the language and cannot be used as a name; rename it"));
    } else if let Some((b, open, close)) = unclosed {
        let line = source[..b].matches('\n').count() + 1;
        d = d.also(Span::new(b, b + 1), "opened here").help(format!(
            "the `{open}` on line {line} is never closed: add `{close}` before `{}`",
            crate::diag::excerpt(word)
        ));
    } else if unfinished {
        let form = current_declaration(source, pos).and_then(|k| FORMS.iter().find(|(f, _)| *f == k));
        d = d.help(match form {
            Some((k, f)) => {
                format!("`{word}` starts a new declaration, but the `{k}` before it is unfinished: it is written {f}")
            }
            None => format!("`{word}` starts a new declaration, but the one before it is unfinished"),
        });
    } else if wants("a probability") {
        d = d.help("a probability is a number in [0, 1] such as `0.25`, or a fraction such as `1/4`");
    } else if wants("a formula") || wants("an operator") {
        d = d.help(
            "a formula is built from names, `true`, `false`, `last`, `! & | -> <->`, `X WX F G U R` and parentheses",
        );
    } else if let (true, Some(k)) = (wants("a declaration"), suggestion) {
        d = d.help(format!("did you mean `{k}`? {} `{k}` declaration is written {}", article(k, true), form_of(k)));
    } else if let (false, Some(k)) = (wanted.len() == 1 && wants("a declaration"), current_declaration(source, pos)) {
        d = d.help(format!("{} `{k}` declaration is written {}", article(k, false), form_of(k)));
    } else if wants("a declaration") {
        d = d.help("each declaration starts with a keyword: states, actions, initial, transitions, label, observe, task, secret, objective, thresholds, observer (or grid, walls, alarms, slip, start, region, sensor, drone, variant)");
    } else {
        d = d.help("see docs/language.md for the form of each declaration");
    }
    refine_formula_error(source, pos, &wanted, d)
}

/// A syntax error in a standalone formula (`opq ltlf`): its input ends with the formula.
fn formula_diagnostic(mut d: Diagnostic) -> Diagnostic {
    d.message = d.message.replace("the end of the file", "the end of the formula");
    if let Some((_, label)) = &mut d.primary {
        *label = label.replace("the end of the file", "the end of the formula");
    }
    d
}

/// Operators of other notations, with the one to write instead and what it means.
const FOREIGN_OPERATORS: &[(&str, &str, &str)] = &[
    ("&&", "&", "and"),
    ("||", "|", "or"),
    ("=>", "->", "implies"),
    ("==>", "->", "implies"),
    ("<=>", "<->", "if and only if"),
    ("==", "<->", "if and only if"),
    ("=", "<->", "if and only if"),
    ("~", "!", "not"),
    ("∧", "&", "and"),
    ("∨", "|", "or"),
    ("¬", "!", "not"),
    ("→", "->", "implies"),
    ("⇒", "->", "implies"),
    ("↔", "<->", "if and only if"),
    ("⇔", "<->", "if and only if"),
];

/// A foreign operator at `pos`, perhaps continuing a valid one just before it (the
/// second `&` of `&&`): its span, the operator to write instead, and its meaning.
fn foreign_operator(source: &str, pos: usize) -> Option<(Span, &'static str, &'static str)> {
    let is_op = |c: char| "&|=<>~-!∧∨¬→⇒↔⇔".contains(c);
    let end = source[pos..].char_indices().find(|&(_, c)| !is_op(c)).map_or(source.len(), |(i, _)| pos + i);
    let start = source[..pos].char_indices().rev().take_while(|&(_, c)| is_op(c)).last().map_or(pos, |(i, _)| i);
    let lookup = |run: &str| -> Option<(&'static str, &'static str)> {
        if let Some(&(_, fix, meaning)) = FOREIGN_OPERATORS.iter().find(|(op, _, _)| *op == run) {
            return Some((fix, meaning));
        }
        // `&&&`, `|||`: a repeated connective.
        let first = run.chars().next()?;
        match (first, run.len() > 1 && run.chars().all(|c| c == first)) {
            ('&', true) => Some(("&", "and")),
            ('|', true) => Some(("|", "or")),
            _ => None,
        }
    };
    [(start, end), (pos, end)]
        .into_iter()
        .filter(|&(s, e)| s < e)
        .find_map(|(s, e)| lookup(&source[s..e]).map(|(fix, meaning)| (Span::new(s, e), fix, meaning)))
}

/// The positions of the `(` still open at `pos`, comments skipped.
fn open_parens(source: &str, pos: usize) -> Vec<usize> {
    let mut open = Vec::new();
    for (at, code) in code_before(source, pos) {
        for (i, c) in code.char_indices() {
            if c == '(' {
                open.push(at + i);
            } else if c == ')' {
                open.pop();
            }
        }
    }
    open
}

/// Sharper words for mistakes inside a formula: an operator of another notation (`&&`,
/// `=>`, `~`), a temporal keyword used as a name in operand position (`G X`, `a & F`),
/// and unbalanced parentheses.
fn refine_formula_error(source: &str, pos: usize, wanted: &[String], mut d: Diagnostic) -> Diagnostic {
    let wants = |s: &str| wanted.iter().any(|w| w == s);
    if !(wants("a formula") || wants("an operator")) || pos > source.len() || !source.is_char_boundary(pos) {
        return d;
    }
    let at_end = pos >= source.trim_end_matches(|c: char| c.is_whitespace() || c == '\u{FEFF}').len();
    if !at_end && let Some((sp, fix, meaning)) = foreign_operator(source, pos) {
        let op = &source[sp.start..sp.end];
        d.code = Code::Syntax;
        d.message = format!("`{op}` is not an operator of this language: write `{fix}` for \"{meaning}\"");
        d.primary = Some((sp, "unknown operator".into()));
        return d;
    }
    let open = open_parens(source, pos);
    if source[pos..].starts_with(')') && open.is_empty() && d.message.ends_with("found `)`") {
        d.message.push_str(" without a matching `(`");
    }
    if at_end
        && wants("`)`")
        && d.secondary.is_empty()
        && let Some(&p) = open.last()
    {
        d = d.also(Span::new(p, p + 1), "this `(` is never closed");
    }
    // `X` in `G X`: an operator without its operand, where a name is more likely meant.
    let offset = |t: &str| t.as_ptr() as usize - source.as_ptr() as usize;
    if wants("a formula")
        && d.code == Code::Syntax
        && let Some(prev) = previous_token(source, pos).filter(|p| ["X", "WX", "F", "G"].contains(p))
    {
        let start = offset(prev);
        let operand_position = previous_token(source, start)
            .is_some_and(|p| ["X", "WX", "F", "G", "U", "R", "!", "&", "|", "->", "<->", "("].contains(&p));
        if operand_position {
            d.code = Code::Keyword;
            d.primary = Some((Span::new(start, start + prev.len()), format!("`{prev}` is an operator, not a name")));
            d.help = Some(format!(
                "`{prev}` is a keyword (an LTLf operator) and needs an operand; if it is meant as a proposition, rename it"
            ));
        }
    }
    d
}

/// "a" or "an" before a word (capitalised at the start of a sentence).
fn article(word: &str, capital: bool) -> &'static str {
    let vowel = word.starts_with(['a', 'e', 'i', 'o', 'u']);
    match (vowel, capital) {
        (true, true) => "An",
        (true, false) => "an",
        (false, true) => "A",
        (false, false) => "a",
    }
}

fn form_of(keyword: &str) -> &'static str {
    FORMS.iter().find(|(k, _)| *k == keyword).map_or("as docs/language.md shows", |(_, f)| f)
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
    fn declaration_spans_end_at_their_last_token() {
        let src = "scenario x\ninitial a: 0.5, b // the rest\n// more\nstates a b\n";
        let s = parse(src).unwrap();
        let sp = s.decls[0].span;
        assert_eq!(&src[sp.start..sp.end], "initial a: 0.5, b");
    }

    #[test]
    fn a_label_may_hold_nowhere_and_comments_may_be_blocks() {
        let s = parse("scenario x /* a\n // b */ states a /**/ label l = none\nlabel m = a /* end */").unwrap();
        assert!(matches!(&s.decls[1].kind, DeclKind::Label { name, states } if name.name == "l" && states.is_empty()));
        // A trailing block comment is not part of the declaration's span.
        assert_eq!(s.decls[2].span.end - s.decls[2].span.start, "label m = a".len());
        // `none` is reserved: it cannot name a state.
        assert!(parse("scenario x states none").is_err());
        let open = parse("scenario x states a /* b */ /* c").unwrap_err();
        assert_eq!(open.message, "this block comment is never closed");
        assert_eq!(unclosed_block_comment("// /* not a comment\n/* x */"), None);
        assert_eq!(unclosed_block_comment("/* x */ a /* y"), Some(10));
    }

    #[test]
    fn syntax_errors_name_the_punctuation_they_expected() {
        let msg = |src: &str| parse(src).unwrap_err().message;
        assert_eq!(msg("scenario x\ngrid 4 3\n"), "expected `x` after `4`, found `3`");
        assert_eq!(msg("scenario x\nlabel l a b\n"), "expected `=` after `l`, found `a`");
        assert_eq!(msg("scenario x\ntransitions {\n a go b\n}\n"), "expected a name or `->` after `b`, found `}`");
        let d = parse("scenario x\nobserve { a | b\ntask F a\n").unwrap_err();
        assert_eq!(d.message, "expected a name or `}` after `b`, found `task`");
        assert_eq!(d.code, Code::Syntax, "an unclosed brace, not a keyword used as a name");
        assert!(d.help.unwrap().contains("never closed"));
        let d = parse("scenario x\nstate a\n").unwrap_err();
        assert_eq!(
            d.help.as_deref(),
            Some("did you mean `states`? A `states` declaration is written `states S1 S2 ...`")
        );
        // No message names a grammar rule.
        for src in ["scenario", "scenario x\ngrid", "scenario x\ndrone d route 1 move", "scenario x\nsensor s", "x"] {
            let m = msg(src);
            assert!(!m.contains('_') && !m.contains("kw"), "{src:?}: {m}");
        }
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

    #[test]
    fn numbers_past_64_bits_are_an_error_at_the_number() {
        let src = "scenario g\ngrid 4 x 18446744073709551616\nstart 0\n";
        let d = parse(src).unwrap_err();
        assert_eq!(d.code, Code::Grid);
        let at = src.find("1844").unwrap();
        assert_eq!(d.primary.as_ref().map(|p| p.0), Some(Span::new(at, at + 20)), "{d:?}");
        assert!(d.message.contains("`18446744073709551616` is out of range"), "{}", d.message);
        // The largest u64 itself parses: the grid check, not the parser, refuses it.
        assert!(parse("scenario g\ngrid 18446744073709551615 x 2\nstart 0\n").is_ok());
        let d = parse("scenario g\ngrid 2 x 2\nstart 0\nwalls 99999999999999999999\n").unwrap_err();
        assert_eq!(d.code, Code::Grid);
    }
}
