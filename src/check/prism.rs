//! `model prism "m.tra" labels "m.lab" states "m.sta" observe "m.obs" initial "m.init"`:
//! an explicit MDP read from PRISM's explicit files (the manual's appendix "Explicit
//! Model Files") instead of `states`/`transitions`/`observe`, checked into the same
//! [`ExplicitSpec`] as a written-out scenario, so every later stage is unchanged.
//!
//! The core does no IO: the caller reads the files (paths relative to the scenario)
//! and passes their text in [`Files`]. Every malformed line is an `opq::import`
//! diagnostic that names the file, line and column, placed at the file's name in the
//! scenario.
//!
//! - `.tra`: the MDP form `n c m` then `i k j x [a]` (a DTMC's `n m`, `i j x` also
//!   reads, as an MDP with one choice per state). Choices without an action are named
//!   `choice0`, `choice1`, ... by their index.
//! - `.lab`: `0="init" 1="deadlock" 2="name" ...`, then `i: l1 l2`. Every label but
//!   `init` and `deadlock` becomes a proposition.
//! - `.sta` (optional): `(v1,...)`, then `i:(x1,...)`; state `i` is named `v1x1_v2x2`
//!   (`state3` without a `.sta`). State names are propositions too (semantics.md §3).
//! - `observe` (optional): lines `i CLASS`, the observation class of each state.
//!   Without it the observer sees the labels of the state entered: two states are in
//!   one class iff they have the same labels.
//! - `initial` (optional): lines `i p`, the initial distribution. Without it the one
//!   state labelled `init` starts.
//!
//! Lines starting with `#` and blank lines are skipped.

use super::{Cx, ExplicitSpec};
use crate::diag::{Code, Diagnostic, Span, excerpt};
use crate::syntax::ast::{Decl, DeclKind, PathLit};
use std::collections::HashMap;

/// The text of the files a scenario imports, keyed by the path as written in it.
/// `Err` holds the reason a file could not be read.
#[derive(Clone, Debug, Default)]
pub struct Files {
    pub files: Vec<(String, Result<String, ImportError>)>,
}

impl Files {
    pub fn get(&self, path: &str) -> Option<&Result<String, ImportError>> {
        self.files.iter().find(|(p, _)| p == path).map(|(_, r)| r)
    }
}

/// Why an imported file was not read: the diagnostic's code, the reason (after
/// "cannot read FILE: ") and what to do (a default help line when `None`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ImportError {
    pub code: Code,
    pub reason: String,
    pub help: Option<String>,
}

impl From<String> for ImportError {
    fn from(reason: String) -> Self {
        ImportError { code: Code::Io, reason, help: None }
    }
}

impl From<&str> for ImportError {
    fn from(reason: &str) -> Self {
        reason.to_string().into()
    }
}

/// The paths a parsed scenario imports, in order (what the caller must read).
pub fn imported_paths(decls: &[Decl]) -> Vec<String> {
    let mut out = Vec::new();
    for d in decls {
        if let DeclKind::Model { path, files, .. } = &d.kind {
            out.push(path.value.clone());
            out.extend(files.iter().map(|(_, p)| p.value.clone()));
        }
    }
    out
}

/// At most this many diagnostics per file: a file of garbage is one problem, not a
/// million.
const MAX_PER_FILE: usize = 20;

/// One imported file's lines, with its diagnostics.
struct Reader<'a> {
    path: &'a PathLit,
    errors: Vec<Diagnostic>,
    dropped: usize,
}

impl<'a> Reader<'a> {
    fn new(path: &'a PathLit) -> Self {
        Reader { path, errors: Vec::new(), dropped: 0 }
    }
    fn error(&mut self, line: usize, col: usize, msg: impl std::fmt::Display, help: &str) {
        self.coded(Code::Import, line, col, msg, help);
    }
    fn coded(&mut self, code: Code, line: usize, col: usize, msg: impl std::fmt::Display, help: &str) {
        if self.errors.len() >= MAX_PER_FILE {
            self.dropped += 1;
            return;
        }
        self.errors.push(
            Diagnostic::error(code, format!("{}:{line}:{col}: {msg}", excerpt(&self.path.value)))
                .at(self.path.span, "in this file")
                .help(help.to_string()),
        );
    }
    fn finish(self, cx: &mut Cx) -> bool {
        let ok = self.errors.is_empty();
        for d in self.errors {
            cx.push(d);
        }
        if self.dropped > 0 {
            cx.push(
                Diagnostic::error(
                    Code::Import,
                    format!("{}: {} more malformed lines", excerpt(&self.path.value), self.dropped),
                )
                .at(self.path.span, "in this file")
                .help("fix the lines above first; the file may not be in the expected format at all"),
            );
        }
        ok
    }
}

/// The data lines of a file: (1-based line number, line), comments and blanks skipped.
fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
}

/// Whitespace-separated fields with their 1-based columns (counted in characters).
fn fields(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start: Option<(usize, usize)> = None;
    for (col, (i, c)) in line.char_indices().enumerate() {
        match (c.is_whitespace(), start) {
            (false, None) => start = Some((i, col + 1)),
            (true, Some((s, sc))) => {
                out.push((sc, &line[s..i]));
                start = None;
            }
            _ => {}
        }
    }
    if let Some((s, sc)) = start {
        out.push((sc, &line[s..]));
    }
    out
}

/// The most states an imported model may declare: the header's count sizes arrays
/// before any line is read, so it is bounded first.
pub const MAX_STATES: usize = 20_000_000;

fn index(r: &mut Reader, line: usize, (col, f): (usize, &str), what: &str, below: Option<usize>) -> Option<u32> {
    match f.parse::<u32>() {
        Ok(v) if below.is_none_or(|n| (v as usize) < n) => Some(v),
        Ok(v) => {
            r.error(
                line,
                col,
                format!("{what} {v} is out of range: there are {} states", below.unwrap_or(0)),
                "state indices run from 0 to the number of states minus 1",
            );
            None
        }
        Err(_) => {
            r.error(line, col, format!("expected {what}, found `{}`", excerpt(f)), "indices are whole numbers from 0");
            None
        }
    }
}

fn probability(r: &mut Reader, line: usize, (col, f): (usize, &str)) -> Option<f64> {
    match f.parse::<f64>() {
        Ok(p) if p > 0.0 && p <= 1.0 => Some(p),
        Ok(_) => {
            r.error(
                line,
                col,
                format!("probability {} is not in (0, 1]", excerpt(f)),
                "a transition's probability is a positive number at most 1",
            );
            None
        }
        Err(_) => {
            r.error(
                line,
                col,
                format!("expected a probability, found `{}`", excerpt(f)),
                "write probabilities as decimals, such as 0.5 or 5e-1",
            );
            None
        }
    }
}

fn file_text<'a>(cx: &mut Cx, files: &'a Files, path: &PathLit) -> Option<&'a str> {
    match files.get(&path.value) {
        Some(Ok(t)) => Some(t),
        Some(Err(e)) => {
            cx.push(
                Diagnostic::error(e.code, format!("cannot read {}: {}", excerpt(&path.value), e.reason))
                    .at(path.span, "this file")
                    .help(
                        e.help
                            .as_deref()
                            .unwrap_or("paths are relative to the scenario file; check the path and its permissions"),
                    ),
            );
            None
        }
        None => {
            cx.push(
                Diagnostic::error(Code::Io, format!("{} was not read", excerpt(&path.value)))
                    .at(path.span, "this file")
                    .help("imported models are read by `opq compile`, `check`, `export`, `simulate` and `evaluate`"),
            );
            None
        }
    }
}

type Choice = (u32, String, Vec<(u32, f64)>, usize);

/// The `.tra` file: the state count, the choices `(state, action, successors, line)`, and
/// how many states the transitions mention.
fn transitions(r: &mut Reader, text: &str) -> Option<(usize, Vec<Choice>, usize)> {
    let mut it = lines(text);
    let Some((hl, header)) = it.next() else {
        r.error(
            1,
            1,
            "the transitions file is empty",
            "its first line gives the numbers of states, choices and transitions: `n c m`",
        );
        return None;
    };
    let hf = fields(header);
    let counts: Vec<Option<usize>> = hf.iter().map(|(_, f)| f.parse().ok()).collect();
    let (n, n_choices, n_trans, mdp) = match counts.as_slice() {
        [Some(n), Some(c), Some(m)] => (*n, Some(*c), *m, true),
        [Some(n), Some(m)] => (*n, None, *m, false),
        _ => {
            r.error(
                hl,
                1,
                format!("expected `STATES CHOICES TRANSITIONS`, found `{}`", excerpt(header.trim())),
                "the first line of an MDP's .tra file is `n c m`; a POMDP's is not supported",
            );
            return None;
        }
    };
    if n > MAX_STATES {
        r.coded(
            Code::Limit,
            hl,
            1,
            format!("the header announces {n} states, more than the {MAX_STATES} opq imports"),
            "a model this large does not fit the product construction; reduce it first",
        );
        return None;
    }
    let mut choices: Vec<Choice> = Vec::new();
    let mut count = 0usize;
    // (state, choice index) of the choice being read.
    let mut cur: Option<(u32, u32)> = None;
    for (ln, l) in it {
        count += 1;
        let f = fields(l);
        let want = if mdp { 4 } else { 3 };
        if f.len() < want || f.len() > want + 1 {
            r.error(
                ln,
                1,
                format!(
                    "expected {} fields, found {}",
                    if mdp { "`i k j x [action]`: 4 or 5" } else { "`i j x [action]`: 3 or 4" },
                    f.len()
                ),
                "one transition per line: source, choice, target, probability and an optional action",
            );
            continue;
        }
        let s = index(r, ln, f[0], "a source state", Some(n));
        let (k, rest) = if mdp { (index(r, ln, f[1], "a choice index", None), &f[2..]) } else { (Some(0), &f[1..]) };
        let t = index(r, ln, rest[0], "a target state", Some(n));
        let p = probability(r, ln, rest[1]);
        let action = rest.get(2).map(|a| a.1);
        let (Some(s), Some(k), Some(t), Some(p)) = (s, k, t, p) else { continue };
        let name = action.map(str::to_string).unwrap_or_else(|| format!("choice{k}"));
        match cur {
            Some((cs, ck)) if cs == s && ck == k => {
                let c = choices.last_mut().expect("a current choice exists");
                if c.1 != name {
                    r.error(
                        ln,
                        rest[2.min(rest.len() - 1)].0,
                        format!(
                            "choice {k} of state {s} has two actions, `{}` and `{}`",
                            excerpt(&c.1),
                            excerpt(&name)
                        ),
                        "every transition of one choice carries the same action",
                    );
                } else if c.2.iter().any(|e| e.0 == t) {
                    r.error(
                        ln,
                        rest[0].0,
                        format!("choice {k} of state {s} lists target {t} twice"),
                        "list each target of a choice once, with its total probability",
                    );
                } else {
                    c.2.push((t, p));
                }
            }
            _ => {
                let in_order = match cur {
                    None => true,
                    Some((cs, ck)) => s > cs || (s == cs && k == ck + 1),
                };
                let first_of_state = cur.is_none_or(|(cs, _)| s > cs);
                if !in_order || (first_of_state && k != 0) {
                    r.error(
                        ln,
                        1,
                        format!("state {s}, choice {k} is out of order"),
                        "states ascend, and the choices of a state are numbered 0, 1, 2, ... in order",
                    );
                    continue;
                }
                cur = Some((s, k));
                choices.push((s, name, vec![(t, p)], ln));
            }
        }
    }
    if count != n_trans {
        r.error(
            hl,
            hf.last().map_or(1, |f| f.0),
            format!("the header announces {n_trans} transitions, the file has {count}"),
            "fix the count in the first line",
        );
    }
    if let Some(c) = n_choices
        && r.errors.is_empty()
        && c != choices.len()
    {
        r.error(
            hl,
            hf[1].0,
            format!("the header announces {c} choices, the file has {}", choices.len()),
            "fix the count in the first line",
        );
    }
    // The states the transitions mention, as a source or a target: with the lines of the
    // labels and states files, what backs the header's count (see [`check`]).
    let mut seen: Vec<u32> = Vec::new();
    for (s, _, succ, _) in &choices {
        seen.push(*s);
        seen.extend(succ.iter().map(|e| e.0));
    }
    seen.sort_unstable();
    seen.dedup();
    let mentioned = seen.len();
    drop(seen);
    // A dropped line would make its choice's sum wrong too: report the line alone.
    let clean = r.errors.is_empty();
    for (s, a, succ, ln) in choices.iter().filter(|_| clean) {
        let sum: f64 = succ.iter().map(|e| e.1).sum();
        if (sum - 1.0).abs() > 1e-9 {
            r.error(
                *ln,
                1,
                format!("the probabilities of choice `{}` of state {s} sum to {sum}, not 1", excerpt(a)),
                "the transitions of each choice must sum to 1 (within 1e-9)",
            );
        }
    }
    Some((n, choices, mentioned))
}

/// What a `.lab` file says: label names, the states of each label, and the initial states.
type LabFile = (Vec<String>, Vec<Vec<u32>>, Vec<u32>);

/// The `.lab` file: label names (built-ins dropped) and each state's labels.
fn labels(r: &mut Reader, text: &str, n: usize) -> Option<LabFile> {
    let mut it = lines(text);
    let Some((hl, header)) = it.next() else {
        r.error(
            1,
            1,
            "the labels file is empty",
            "its first line declares the labels: `0=\"init\" 1=\"deadlock\" 2=\"goal\"`",
        );
        return None;
    };
    // file index -> Some(label id) for own labels, None for init/deadlock.
    let mut by_index: HashMap<u32, Option<u32>> = HashMap::new();
    let (mut names, mut init_index) = (Vec::new(), None);
    for (col, f) in fields(header) {
        let parsed = f.split_once('=').and_then(|(i, q)| {
            let q = q.strip_prefix('"')?.strip_suffix('"')?;
            Some((i.parse::<u32>().ok()?, q))
        });
        let Some((i, name)) = parsed else {
            r.error(
                hl,
                col,
                format!("expected `INDEX=\"NAME\"`, found `{}`", excerpt(f)),
                "the first line declares the labels: `0=\"init\" 1=\"deadlock\" 2=\"goal\"`",
            );
            continue;
        };
        let id = match name {
            "init" => {
                init_index = Some(i);
                None
            }
            "deadlock" => None,
            _ => {
                names.push(name.to_string());
                Some(names.len() as u32 - 1)
            }
        };
        if by_index.insert(i, id).is_some() {
            r.error(hl, col, format!("label index {i} is declared twice"), "give each label its own index");
        }
    }
    let mut of_state = vec![Vec::new(); n];
    let mut init = Vec::new();
    for (ln, l) in it {
        let Some((s, rest)) = l.split_once(':') else {
            r.error(
                ln,
                1,
                format!("expected `STATE: LABELS`, found `{}`", excerpt(l.trim())),
                "each line gives a state and the indices of its labels, e.g. `3: 2 4`",
            );
            continue;
        };
        let lead = l.len() - l.trim_start().len();
        let Some(s) = index(r, ln, (lead + 1, s.trim()), "a state", Some(n)) else { continue };
        let off = s.to_string().len() + lead + 1;
        for (col, f) in fields(rest) {
            match f.parse::<u32>().ok().and_then(|i| by_index.get(&i).map(|x| (i, *x))) {
                Some((i, Some(id))) => {
                    if !of_state[s as usize].contains(&id) {
                        of_state[s as usize].push(id);
                    }
                    let _ = i;
                }
                Some((i, None)) => {
                    if Some(i) == init_index {
                        init.push(s);
                    }
                }
                None => r.error(
                    ln,
                    off + col,
                    format!("`{}` is not a label index of the first line", excerpt(f)),
                    "use the indices the first line declares",
                ),
            }
        }
    }
    Some((names, of_state, init))
}

/// The `.sta` file: a name per state.
fn state_names(r: &mut Reader, text: &str, n: usize) -> Option<Vec<String>> {
    let mut it = lines(text);
    let Some((hl, header)) = it.next() else {
        r.error(1, 1, "the states file is empty", "its first line lists the variables: `(x,y)`");
        return None;
    };
    let h = header.trim();
    let Some(vars) = h.strip_prefix('(').and_then(|x| x.strip_suffix(')')) else {
        r.error(
            hl,
            1,
            format!("expected `(VARIABLES)`, found `{}`", excerpt(h)),
            "the first line lists the variables: `(x,y)`",
        );
        return None;
    };
    let vars: Vec<&str> = vars.split(',').map(str::trim).collect();
    let mut names: Vec<Option<String>> = vec![None; n];
    for (ln, l) in it {
        let parsed = l.split_once(':').and_then(|(i, v)| {
            let v = v.trim().strip_prefix('(')?.strip_suffix(')')?;
            Some((i.trim(), v))
        });
        let Some((i, vals)) = parsed else {
            r.error(
                ln,
                1,
                format!("expected `INDEX:(VALUES)`, found `{}`", excerpt(l.trim())),
                "each line gives a state's index and its values, e.g. `3:(1,0)`",
            );
            continue;
        };
        let Some(s) = index(r, ln, (1, i), "a state", Some(n)) else { continue };
        let vals: Vec<&str> = vals.split(',').map(str::trim).collect();
        if vals.len() != vars.len() {
            r.error(
                ln,
                i.len() + 2,
                format!("{} values for {} variables", vals.len(), vars.len()),
                "give one value per variable of the first line",
            );
            continue;
        }
        let name: String = vars
            .iter()
            .zip(&vals)
            .map(|(v, x)| {
                let x: String = x.chars().map(|c| if c.is_ascii_alphanumeric() { c } else { '_' }).collect();
                format!("{v}{x}")
            })
            .collect::<Vec<_>>()
            .join("_");
        if names[s as usize].replace(name).is_some() {
            r.error(ln, 1, format!("state {s} is listed twice"), "list each state once");
        }
    }
    if let Some(s) = names.iter().position(Option::is_none) {
        r.error(hl, 1, format!("state {s} has no line"), "list every state of the transitions file");
        return None;
    }
    Some(names.into_iter().map(|x| x.unwrap_or_default()).collect())
}

/// `i CLASS` lines (the observation file) or `i p` lines (the initial distribution).
fn pairs<'t>(r: &mut Reader, text: &'t str, n: usize, what: &str) -> Vec<(u32, &'t str, usize, usize)> {
    let mut out = Vec::new();
    for (ln, l) in lines(text) {
        let f = fields(l);
        if f.len() != 2 {
            r.error(
                ln,
                1,
                format!("expected `STATE {what}`, found `{}`", excerpt(l.trim())),
                &format!("one state per line: its index and its {what}"),
            );
            continue;
        }
        if let Some(s) = index(r, ln, f[0], "a state", Some(n)) {
            out.push((s, f[1].1, ln, f[1].0));
        }
    }
    out
}

/// Reads the imported MDP of a `model` declaration.
pub(super) fn check(d: &Decl, files: &Files, cx: &mut Cx) -> Option<ExplicitSpec> {
    let DeclKind::Model { format, path, files: extra } = &d.kind else { return None };
    if format.name != "prism" {
        cx.push(
            Diagnostic::error(Code::Import, format!("unknown model format `{}`", format.name))
                .at(format.span, "not a format opq reads")
                .help("write `model prism \"m.tra\" labels \"m.lab\"`: PRISM's explicit files"),
        );
        return None;
    }
    let mut by_kind: HashMap<&str, &PathLit> = HashMap::new();
    let mut ok = true;
    for (k, p) in extra {
        if !["labels", "states", "observe", "initial"].contains(&k.name.as_str()) {
            cx.push(
                Diagnostic::error(Code::Import, format!("unknown file kind `{}`", k.name))
                    .at(k.span, "not a file kind")
                    .help("the files after the transitions are `labels`, `states`, `observe` and `initial`"),
            );
            ok = false;
        } else if by_kind.insert(k.name.as_str(), p).is_some() {
            cx.push(
                Diagnostic::error(Code::DuplicateDecl, format!("two `{}` files", k.name))
                    .at(k.span, "again here")
                    .help("give each kind of file once"),
            );
            ok = false;
        }
    }
    let Some(labels_path) = by_kind.get("labels").copied() else {
        cx.push(
            Diagnostic::error(Code::Missing, "an imported model needs its labels file")
                .at(d.keyword, "no `labels \"FILE.lab\"`")
                .help("add `labels \"m.lab\"`: it marks the initial state and names the propositions"),
        );
        return None;
    };
    let tra_text = file_text(cx, files, path)?;
    let mut r = Reader::new(path);
    let tra = transitions(&mut r, tra_text);
    ok &= r.finish(cx);
    let (n, choices, mentioned) = tra?;

    let lab_text = file_text(cx, files, labels_path)?;
    // The header's count of states sizes the tables of every later stage, so the data
    // must back it: a state a transition mentions, or one with a line of its own in the
    // labels or states file (a state without choices, where only `stop` is enabled, is
    // written so). 25 bytes claiming 20,000,000 states are refused before anything of
    // that size is allocated.
    let listed = |t: &str| lines(t).count().saturating_sub(1);
    let sta_lines = match by_kind.get("states") {
        Some(p) => listed(file_text(cx, files, p)?),
        None => 0,
    };
    let backed = mentioned.saturating_add(listed(lab_text)).saturating_add(sta_lines);
    if n > backed {
        let mut r = Reader::new(path);
        r.error(
            1,
            1,
            format!(
                "the header announces {n} states, but the files describe at most {backed} of them (the transitions mention {mentioned})"
            ),
            "every state appears in a transition or has a line in the labels or states file; fix the count in the first line",
        );
        r.finish(cx);
        return None;
    }
    let mut r = Reader::new(labels_path);
    let lab = labels(&mut r, lab_text, n);
    ok &= r.finish(cx);
    let (label_names, of_state, init_states) = lab?;

    let names = match by_kind.get("states") {
        Some(p) => {
            let text = file_text(cx, files, p)?;
            let mut r = Reader::new(p);
            let names = state_names(&mut r, text, n);
            ok &= r.finish(cx);
            names?
        }
        None => (0..n).map(|s| format!("state{s}")).collect(),
    };

    // Actions in order of first appearance; one row per state and action.
    let mut actions: Vec<String> = Vec::new();
    let mut rows = Vec::new();
    let mut seen: HashMap<(u32, u32), usize> = HashMap::new();
    let mut r = Reader::new(path);
    for (s, a, succ, ln) in choices {
        let id = match actions.iter().position(|x| *x == a) {
            Some(i) => i as u32,
            None => {
                actions.push(a.clone());
                actions.len() as u32 - 1
            }
        };
        if let Some(first) = seen.insert((s, id), ln) {
            r.error(
                ln,
                1,
                format!("state {s} has a second choice with action `{}` (the first is on line {first})", excerpt(&a)),
                "opq needs the choices of a state to carry distinct actions; rename one",
            );
            continue;
        }
        rows.push((s, id, succ));
    }
    ok &= r.finish(cx);

    // The observation classes: from the file, or the labels of each state.
    let (class_of, class_names) = match by_kind.get("observe") {
        Some(p) => {
            let text = file_text(cx, files, p)?;
            let mut r = Reader::new(p);
            let mut class_of = vec![u32::MAX; n];
            let mut class_names: Vec<String> = Vec::new();
            for (s, c, ln, col) in pairs(&mut r, text, n, "class") {
                let id = match class_names.iter().position(|x| x == c) {
                    Some(i) => i as u32,
                    None => {
                        class_names.push(c.to_string());
                        class_names.len() as u32 - 1
                    }
                };
                if class_of[s as usize] != u32::MAX {
                    r.error(ln, col, format!("state {s} is given a class twice"), "give each state one class");
                }
                class_of[s as usize] = id;
            }
            if let Some(s) = class_of.iter().position(|&c| c == u32::MAX) {
                r.error(1, 1, format!("state {s} has no class"), "give every state of the transitions file a class");
            }
            ok &= r.finish(cx);
            (class_of, class_names)
        }
        None => {
            let mut keys: Vec<Vec<u32>> = Vec::new();
            let class_of = of_state
                .iter()
                .map(|ls| {
                    let mut k = ls.clone();
                    k.sort_unstable();
                    match keys.iter().position(|x| *x == k) {
                        Some(i) => i as u32,
                        None => {
                            keys.push(k);
                            keys.len() as u32 - 1
                        }
                    }
                })
                .collect();
            let class_names = keys
                .iter()
                .map(|k| {
                    format!("[{}]", k.iter().map(|&l| label_names[l as usize].as_str()).collect::<Vec<_>>().join(" "))
                })
                .collect();
            (class_of, class_names)
        }
    };

    let initial: Vec<(u32, f64)> = match by_kind.get("initial") {
        Some(p) => {
            let text = file_text(cx, files, p)?;
            let mut r = Reader::new(p);
            let mut init = Vec::new();
            for (s, x, ln, col) in pairs(&mut r, text, n, "probability") {
                if let Some(pr) = probability(&mut r, ln, (col, x)) {
                    init.push((s, pr));
                }
            }
            let sum: f64 = init.iter().map(|e| e.1).sum();
            if r.errors.is_empty() && (sum - 1.0).abs() > 1e-9 {
                r.error(
                    1,
                    1,
                    format!("the initial probabilities sum to {sum}, not 1"),
                    "the initial distribution must sum to 1 (within 1e-9)",
                );
            }
            ok &= r.finish(cx);
            init
        }
        None => match init_states.as_slice() {
            [s] => vec![(*s, 1.0)],
            _ => {
                cx.push(
                    Diagnostic::error(Code::Import, format!("{}: {} states carry the label \"init\"; opq needs one", excerpt(&labels_path.value), init_states.len()))
                        .at(labels_path.span, "in this file")
                        .help("label exactly one state \"init\", or give the initial distribution with `initial \"m.init\"` (lines `STATE PROBABILITY`)"),
                );
                return None;
            }
        },
    };

    // Propositions: state names and labels share one namespace.
    let mut seen_names: HashMap<&str, &str> = HashMap::new();
    for (n, what) in names.iter().map(|n| (n, "a state")).chain(label_names.iter().map(|l| (l, "a label"))) {
        if let Some(prev) = seen_names.insert(n.as_str(), what) {
            cx.push(
                Diagnostic::error(Code::DuplicateName, format!("`{}` names both {prev} and {what} of the imported model", excerpt(n)))
                    .at(path.span, "imported here")
                    .help("state names (from the .sta file, or `stateN`) and labels are propositions of one namespace; rename the label"),
            );
            ok = false;
        }
    }
    let labels = label_names
        .iter()
        .enumerate()
        .map(|(i, l)| (l.clone(), (0..n as u32).filter(|&s| of_state[s as usize].contains(&(i as u32))).collect()))
        .collect();
    ok.then_some(ExplicitSpec {
        states: names,
        actions,
        initial,
        rows,
        labels,
        class_of,
        class_silent: vec![false; class_names.len()],
        noise: Vec::new(),
        class_names,
    })
}

/// Where a model declaration puts its primary file, for messages elsewhere.
pub(super) fn span(d: &Decl) -> Span {
    match &d.kind {
        DeclKind::Model { path, .. } => path.span,
        _ => d.span,
    }
}
