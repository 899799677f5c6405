//! Reading a policy file (the JSON that `opq compile --format json` writes) back onto a
//! scenario's product MDP, for `opq evaluate --policy` and `opq simulate --policy`.
//!
//! Rows are matched by `(mdp_state, task_state, opaque_state)` and actions by name. A
//! file that does not fit the scenario gets `opq::policy` diagnostics, never a panic:
//! malformed JSON (with its line and column), an unknown state or action, an action not
//! enabled at its state, probabilities outside [0, 1] or not summing to 1 (within 1e-6),
//! a state given twice, and a state the policy reaches but does not cover.
//!
//! What is built is bounded by the file, not the product: the file's size is bounded
//! before it is read ([`crate::input`]), its results ([`MAX_RESULTS`]) and each result's
//! rows (one per product state at most) are counted while they are parsed and refused
//! past their bound with `opq::limit`, and a policy is kept as its rows ([`Rows`]), not
//! as a table over every product state.

use super::knowledge::{MemoryNames, SecretKnowledge, letter_name};
use crate::check::Checked;
use crate::diag::{Code, Diagnostic, Span, suggest};
use crate::ltlf::LtlfDfa;
use crate::model::Mdp;
use crate::opacity::OpaqueDfa;
use crate::product::{ProductMdp, START, STOP, TOP};
use serde::Deserialize;
use serde::de::{DeserializeSeed, MapAccess, SeqAccess, Visitor};
use serde_json::value::RawValue;
use std::cell::{Cell, OnceCell};
use std::collections::{HashMap, HashSet};
use std::fmt::Write;

/// What a policy file is read against (and what a simulation reads): the original MDP,
/// the automata, the product (for the policy's state ids) and the checked scenario (for
/// the task formula and names).
#[derive(Clone, Copy)]
pub struct Model<'a> {
    pub mdp: &'a Mdp,
    pub task: &'a LtlfDfa,
    pub secret: &'a LtlfDfa,
    pub opaque: &'a OpaqueDfa,
    pub product: &'a ProductMdp,
    pub checked: &'a Checked,
}

/// Probabilities of a row must sum to 1 within this.
pub const SUM_TOLERANCE: f64 = 1e-6;

/// The most results (policies) a policy file may hold: `opq compile` writes one per
/// threshold.
pub const MAX_RESULTS: usize = 10_000;

/// A policy as its rows: `(product state, [(choice, probability)])`, sorted by state. As
/// large as the file that gave it, not as the product.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rows(Vec<(u32, Vec<(u32, f64)>)>);

impl Rows {
    /// The rows of a dense table (the states with an empty distribution left out).
    pub fn from_dense(dist: Vec<Vec<(u32, f64)>>) -> Rows {
        Rows(dist.into_iter().enumerate().filter(|(_, d)| !d.is_empty()).map(|(v, d)| (v as u32, d)).collect())
    }

    /// The dense table over `n` product states that the simulator takes.
    pub fn dense(&self, n: usize) -> Result<Vec<Vec<(u32, f64)>>, String> {
        let mut out = Vec::new();
        crate::limit::reserve(&mut out, n, "the policy's table").map_err(|e| e.message())?;
        out.resize_with(n, Vec::new);
        for (v, d) in &self.0 {
            if let Some(slot) = out.get_mut(*v as usize) {
                slot.clone_from(d);
            }
        }
        Ok(out)
    }
}

impl crate::policy::evaluate::Distribution for Rows {
    fn at(&self, v: u32) -> &[(u32, f64)] {
        self.0.binary_search_by_key(&v, |r| r.0).map_or(&[], |i| self.0[i].1.as_slice())
    }
}

/// One policy of the file, mapped to product states and choices.
#[derive(Clone, Debug)]
pub struct LoadedPolicy {
    pub threshold: Option<f64>,
    /// The threshold as written (`threshold_text`), if the file gives it and it is `threshold`.
    pub threshold_text: Option<String>,
    /// The values the file says the policy has (`value`, `task_probability`), if any.
    pub recorded_value: Option<f64>,
    pub recorded_task_probability: Option<f64>,
    /// The distribution at each product state the file gives, as
    /// `policy::evaluate::evaluate` takes it.
    pub dist: Rows,
}

impl LoadedPolicy {
    /// An `opq::policy` error about this policy (`threshold 0.6: …` when it has one).
    pub fn error(&self, message: &str) -> Diagnostic {
        let which = self.threshold.map(|t| format!("threshold {}: ", crate::check::fmt_num(t))).unwrap_or_default();
        Diagnostic::error(Code::Policy, format!("{which}{message}"))
    }
}

/// A policy file read against a product: what it says it is for, and its policies.
#[derive(Clone, Debug)]
pub struct PolicyFile {
    pub scenario: Option<String>,
    pub objective: Option<String>,
    pub policies: Vec<LoadedPolicy>,
}

#[derive(Deserialize)]
struct FileJson<'a> {
    #[serde(default)]
    scenario: Option<String>,
    #[serde(default)]
    objective: Option<String>,
    /// Read one by one ([`bounded_list`]), so that their number is bounded.
    #[serde(borrow)]
    results: &'a RawValue,
}

#[derive(Deserialize)]
struct ResultJson<'a> {
    #[serde(default)]
    threshold: Option<f64>,
    #[serde(default)]
    threshold_text: Option<String>,
    #[serde(default)]
    value: Option<f64>,
    #[serde(default)]
    task_probability: Option<f64>,
    /// Rows are read one by one, so that each error points into its row, and their
    /// number is bounded ([`bounded_list`]).
    #[serde(borrow)]
    policy: &'a RawValue,
}

/// A JSON list read as its items, unparsed; past `max` items the read stops and
/// `exceeded` is set, so that a file cannot make a list larger than opq can use.
struct BoundedList<'c> {
    max: usize,
    exceeded: &'c Cell<bool>,
}

impl<'de> DeserializeSeed<'de> for BoundedList<'_> {
    type Value = Vec<&'de RawValue>;
    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<Self::Value, D::Error> {
        d.deserialize_seq(self)
    }
}

impl<'de> Visitor<'de> for BoundedList<'_> {
    type Value = Vec<&'de RawValue>;
    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("a sequence")
    }
    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
        let mut v = Vec::new();
        while let Some(item) = seq.next_element::<&'de RawValue>()? {
            if v.len() == self.max {
                self.exceeded.set(true);
                return Err(serde::de::Error::custom(format!("more than {} items", self.max)));
            }
            v.push(item);
        }
        Ok(v)
    }
}

/// The items of the list `raw` (a part of `text`), at most `max` of them; `what` names
/// them in the diagnostics ("results", "rows").
fn bounded_list<'a>(
    text: &str,
    raw: &'a RawValue,
    max: usize,
    at: &str,
    what: &str,
) -> Result<Vec<&'a RawValue>, Diagnostic> {
    let exceeded = Cell::new(false);
    let mut de = serde_json::Deserializer::from_str(raw.get());
    BoundedList { max, exceeded: &exceeded }.deserialize(&mut de).map_err(|e| {
        if exceeded.get() {
            Diagnostic::error(
                Code::Limit,
                format!("{at} has more than {} {what}, more than opq can use here", crate::limit::group(max as u64)),
            )
            .at(span_of(text, raw), "this list")
            .help(match what {
                "results" => "a policy file holds one result per threshold, as `opq compile --format json` writes it; split the file".to_string(),
                _ => "a result has one row per state of the product MDP at most; check that the file was written for this scenario".to_string(),
            })
        } else {
            let (m, span) = json_error(text, raw, &e);
            policy_error(format!("{at}: `{what}` is not a list: {m}"))
                .at(span, "here")
                .help("a policy file is the JSON that `opq compile --format json` writes")
        }
    })
}

/// A row: the MDP state by name, the memory by numbers (`task_state`, `opaque_state`),
/// by names (`task`, `observer`, see [`MemoryNames`]), both or neither (then the row
/// must fit one product state alone). Other fields (`occupancy`, ...) are ignored.
#[derive(Deserialize)]
struct RowJson<'a> {
    #[serde(borrow)]
    mdp_state: &'a RawValue,
    #[serde(default, borrow)]
    task_state: Option<&'a RawValue>,
    #[serde(default, borrow)]
    opaque_state: Option<&'a RawValue>,
    #[serde(default, borrow)]
    task: Option<&'a RawValue>,
    #[serde(default, borrow)]
    observer: Option<&'a RawValue>,
    #[serde(borrow)]
    actions: &'a RawValue,
}

/// An observer's knowledge by name: any of its parts; `seen` alone names a state.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObserverJson<'a> {
    #[serde(default, borrow)]
    secret: Option<&'a RawValue>,
    #[serde(default, borrow)]
    robot_in: Option<&'a RawValue>,
    #[serde(default, borrow)]
    stopped: Option<&'a RawValue>,
    #[serde(default, borrow)]
    seen: Option<&'a RawValue>,
}

/// A JSON object read as its list of entries, in file order, duplicates kept (so that
/// they can be reported rather than silently merged).
struct Entries(Vec<(String, f64)>);

impl<'de> Deserialize<'de> for Entries {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Entries;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object mapping action names to probabilities")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut m: A) -> Result<Entries, A::Error> {
                let mut v = Vec::new();
                while let Some((k, p)) = m.next_entry::<String, f64>()? {
                    v.push((k, p));
                }
                Ok(Entries(v))
            }
        }
        d.deserialize_map(V)
    }
}

/// The byte offset of a 1-based line and column (serde_json counts columns in bytes).
fn offset(text: &str, line: usize, column: usize) -> usize {
    let start: usize = text.split_inclusive('\n').take(line.saturating_sub(1)).map(str::len).sum();
    (start + column.saturating_sub(1)).min(text.len())
}

fn policy_error(msg: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Code::Policy, msg)
}

/// Where `raw` lies in `text` (it was borrowed from it).
fn span_of(text: &str, raw: &RawValue) -> Span {
    let at = (raw.get().as_ptr() as usize).saturating_sub(text.as_ptr() as usize).min(text.len());
    Span::new(at, (at + raw.get().len()).min(text.len()))
}

/// A serde_json error inside `raw`, at its place in `text`, without serde's own position.
fn json_error(text: &str, raw: &RawValue, e: &serde_json::Error) -> (String, Span) {
    let base = span_of(text, raw).start;
    let at = (base + offset(raw.get(), e.line(), e.column())).min(text.len());
    let msg = e.to_string();
    let msg = msg.split(" at line ").next().unwrap_or(&msg).to_string();
    (msg, Span::new(at, (at + 1).min(text.len())))
}

/// Reads one field's value; a wrong type is an error at the value.
fn field<'a, T: Deserialize<'a>>(text: &str, raw: &'a RawValue, at: &str, what: &str) -> Result<T, Diagnostic> {
    serde_json::from_str(raw.get()).map_err(|e| {
        let (m, _) = json_error(text, raw, &e);
        policy_error(format!("{at}: `{what}` is not {}: {m}", expected(what)))
            .at(span_of(text, raw), "here")
            .help(format!("`{what}` is {}", expected(what)))
    })
}

fn expected(what: &str) -> &'static str {
    match what {
        "mdp_state" => "a state's name (a string)",
        "task_state" | "opaque_state" => "a state number (as `opq compile --format json` writes it)",
        "task" => "a string: `done` or `not yet`",
        "observer" => "an object with `secret`, `robot_in`, `stopped` or `seen`",
        "secret" => "a string such as `still open` or `surely satisfied`",
        "robot_in" => "a list of state names",
        "stopped" => "true or false",
        "seen" => "a list of observation names (`⋊` first)",
        "actions" => "an object mapping action names to probabilities",
        _ => "of the right type",
    }
}

/// A list of names, each with its place in `text`.
fn name_list(text: &str, raw: &RawValue, at: &str, what: &str) -> Result<Vec<(String, Span)>, Diagnostic> {
    let items: Vec<&RawValue> = field(text, raw, at, what)?;
    items.into_iter().map(|r| field::<String>(text, r, at, what).map(|n| (n, span_of(text, r)))).collect()
}

/// The product states of each MDP state (index `n` for `⊤`), in id order.
fn by_mdp_state(p: &ProductMdp, n: usize) -> (Vec<u32>, Vec<u32>) {
    let idx = |s: u32| if s == TOP { n } else { s as usize };
    let mut start = vec![0u32; n + 2];
    for v in &p.states {
        start[idx(v.mdp) + 1] += 1;
    }
    for i in 0..=n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut ids = vec![0u32; p.n_states()];
    for (i, v) in p.states.iter().enumerate() {
        let k = &mut fill[idx(v.mdp)];
        ids[*k as usize] = i as u32;
        *k += 1;
    }
    (start, ids)
}

/// What resolving the names of one row needs, built once for the file.
struct Resolver<'m> {
    m: &'m Model<'m>,
    names: MemoryNames,
    obs_id: HashMap<&'m str, u32>,
    state_id: HashMap<&'m str, u32>,
}

impl<'m> Resolver<'m> {
    fn new(m: &'m Model<'m>) -> Self {
        let task_states: Vec<u32> = m.product.states.iter().map(|v| v.task).collect();
        let names = MemoryNames::new(m.mdp, m.task, m.secret, m.opaque, &task_states);
        let obs_id = m.mdp.obs_names.iter().enumerate().map(|(i, n)| (n.as_str(), i as u32)).collect();
        let state_id = m.mdp.state_names.iter().enumerate().map(|(i, n)| (n.as_str(), i as u32)).collect();
        Resolver { m, names, obs_id, state_id }
    }

    /// A product state's memory by name, as a row would write it.
    fn describe(&self, v: u32, with_word: bool) -> String {
        let (m, st) = (self.m, self.m.product.states[v as usize]);
        let k = &self.names.knowledge[st.opaque as usize];
        let list = |v: Vec<String>| v.iter().map(|x| format!("{x:?}")).collect::<Vec<_>>().join(",");
        let mut o = format!(
            "\"secret\": {:?}, \"robot_in\": [{}]",
            k.secret.describe_outcomes(),
            list(k.state_names(m.mdp, &m.checked.start_name))
        );
        if k.stopped {
            o.push_str(", \"stopped\": true");
        }
        if (with_word || self.names.needs_word(st.opaque))
            && let Some(w) = self.names.word(m.opaque, st.opaque)
        {
            let w: Vec<String> = w.iter().map(|&l| letter_name(m.mdp, m.opaque, l)).collect();
            let _ = write!(o, ", \"seen\": [{}]", list(w));
        }
        format!("\"task\": {:?}, \"observer\": {{{o}}}", self.names.task_name(st.task))
    }

    /// The opaque-DFA states an `observer` object names (sorted).
    fn observer(&self, text: &str, raw: &RawValue, at: &str) -> Result<Vec<u32>, Vec<Diagnostic>> {
        let (m, names) = (self.m, &self.names);
        let o: ObserverJson = serde_json::from_str(raw.get()).map_err(|e| {
            let (msg, span) = json_error(text, raw, &e);
            vec![policy_error(format!("{at}: the observer's knowledge is not readable: {msg}")).at(span, "here").help(
                "`observer` is an object with `secret` (e.g. \"still open\"), `robot_in` (state names), `stopped` and `seen` (observation names)",
            )]
        })?;
        let mut errors = Vec::new();
        let outcomes = match o.secret.map(|r| (r, field::<String>(text, r, at, "secret"))) {
            None => None,
            Some((_, Err(d))) => {
                errors.push(d);
                None
            }
            Some((r, Ok(t))) => match SecretKnowledge::parse_outcomes(&t) {
                Ok(k) => Some(k),
                Err(part) => {
                    errors.push(
                        policy_error(format!("{at}: unknown secret status `{part}`"))
                            .at(span_of(text, r), "here")
                            .help("the secret is `surely satisfied`, `surely violated`, `still open`, or several joined by `or`"),
                    );
                    None
                }
            },
        };
        let states = match o.robot_in.map(|r| name_list(text, r, at, "robot_in")) {
            None => None,
            Some(Err(d)) => {
                errors.push(d);
                None
            }
            Some(Ok(list)) => {
                let (mut ids, mut start) = (Vec::new(), false);
                for (n, span) in &list {
                    if *n == m.checked.start_name {
                        start = true;
                    } else if let Some(&s) = self.state_id.get(n.as_str()) {
                        ids.push(s);
                    } else {
                        let d = policy_error(format!("{at}: unknown state `{n}` in `robot_in`"))
                            .at(*span, "not a state of the scenario");
                        errors.push(match suggest(n, m.mdp.state_names.iter().map(String::as_str)) {
                            Some(c) => d.help(format!("did you mean `{c}`?")),
                            None => d.help("`robot_in` lists states of the scenario (and its start state)"),
                        });
                    }
                }
                ids.sort_unstable();
                ids.dedup();
                Some((ids, start))
            }
        };
        let stopped = o.stopped.and_then(|r| field::<bool>(text, r, at, "stopped").map_err(|d| errors.push(d)).ok());
        let word = match o.seen.map(|r| (r, name_list(text, r, at, "seen"))) {
            None => None,
            Some((_, Err(d))) => {
                errors.push(d);
                None
            }
            Some((r, Ok(list))) => {
                let mut q = m.opaque.dfa.initial;
                let mut ok = true;
                for (n, span) in &list {
                    let l = match n.as_str() {
                        "⋊" => m.opaque.n_obs,
                        "⋉" => m.opaque.n_obs + 1,
                        n => match self.obs_id.get(n) {
                            Some(&l) => l,
                            None => {
                                let d = policy_error(format!("{at}: unknown observation `{n}` in `seen`"))
                                    .at(*span, "not an observation of the scenario");
                                errors.push(match suggest(n, m.mdp.obs_names.iter().map(String::as_str)) {
                                    Some(c) => d.help(format!("did you mean `{c}`?")),
                                    None => d.help("`seen` lists the scenario's observations, `⋊` (the start) first"),
                                });
                                ok = false;
                                break;
                            }
                        },
                    };
                    q = m.opaque.dfa.next(q, l);
                }
                ok.then_some((r, q))
            }
        };
        if !errors.is_empty() {
            return Err(errors);
        }
        let states = states.as_ref().map(|(s, b)| (s.as_slice(), *b));
        if let Some((r, q)) = word {
            if !names.describes(q, outcomes, states, stopped) {
                let k = &names.knowledge[q as usize];
                return Err(vec![
                    policy_error(format!(
                        "{at}: after `seen` the observer knows: secret {}, robot in [{}]{}; the other parts of `observer` say otherwise",
                        k.secret.describe_outcomes(),
                        k.state_names(m.mdp, &m.checked.start_name).join(", "),
                        if k.stopped { ", stopped" } else { "" }
                    ))
                    .at(span_of(text, r), "this word")
                    .help("correct `secret`, `robot_in` or `stopped`, or leave them out: `seen` alone names the state"),
                ]);
            }
            return Ok(vec![q]);
        }
        let fits = names.matching(outcomes, states, stopped);
        if fits.is_empty() {
            return Err(vec![
                policy_error(format!("{at}: no state of the observer has this knowledge"))
                    .at(span_of(text, raw), "here")
                    .help("write the observer's knowledge as `opq compile --format json` does in its rows"),
            ]);
        }
        Ok(fits)
    }
}

/// Reads a policy file. Returns the policies and warnings, or every error found.
pub fn load(text: &str, m: &Model) -> Result<(PolicyFile, Vec<Diagnostic>), Vec<Diagnostic>> {
    let file: FileJson = serde_json::from_str(text).map_err(|e| {
        let at = offset(text, e.line(), e.column());
        let span = Span::new(at, (at + 1).min(text.len()).max(at));
        vec![
            policy_error(format!("the policy file is not a valid policy: {e}"))
                .at(span, "here")
                .help("a policy file is the JSON that `opq compile --format json` writes"),
        ]
    })?;
    let mut warnings = Vec::new();
    if let Some(name) = &file.scenario
        && *name != m.checked.name
    {
        warnings.push(Diagnostic::warning(
            Code::Policy,
            format!("the policy file was written for scenario `{name}`, not `{}`", m.checked.name),
        ));
    }
    let results = bounded_list(text, file.results, MAX_RESULTS, "the policy file", "results").map_err(|d| vec![d])?;
    if results.is_empty() {
        return Err(vec![policy_error("the policy file holds no results").help(
            "a policy file is the JSON that `opq compile --format json` writes, with one policy per threshold",
        )]);
    }
    let p = m.product;
    let mdp = m.mdp;
    let state_id: HashMap<&str, u32> =
        mdp.state_names.iter().enumerate().map(|(i, n)| (n.as_str(), i as u32)).collect();
    let action_id: HashMap<&str, u32> =
        mdp.action_names.iter().enumerate().map(|(i, n)| (n.as_str(), i as u32)).collect();
    let (at_start, at_ids) = by_mdp_state(p, mdp.n_states());
    let product_at = |s: u32| {
        let i = if s == TOP { mdp.n_states() } else { s as usize };
        &at_ids[at_start[i] as usize..at_start[i + 1] as usize]
    };
    // The names are worked out only for a file that uses them (or to explain an error).
    let resolver: OnceCell<Resolver> = OnceCell::new();
    let names = || resolver.get_or_init(|| Resolver::new(m));
    let start_name = m.checked.start_name.as_str();
    let stop_name = m.checked.stop_name.as_str();
    let describe = |v: u32| {
        let st = p.states[v as usize];
        let name = if st.mdp == TOP { start_name } else { mdp.state_names[st.mdp as usize].as_str() };
        format!("({name}, {}, {})", st.task, st.opaque)
    };

    let mut errors = Vec::new();
    let mut policies = Vec::new();
    let many = results.len() > 1;
    for (ri, &raw_res) in results.iter().enumerate() {
        let res: ResultJson = match serde_json::from_str(raw_res.get()) {
            Ok(r) => r,
            Err(e) => {
                let (msg, span) = json_error(text, raw_res, &e);
                errors.push(policy_error(format!("result {}: {msg}", ri + 1)).at(span, "in this result").help(
                    "a result has `policy` (its rows) and may have `threshold`, `threshold_text`, `value` and `task_probability`",
                ));
                continue;
            }
        };
        let which = match (many, res.threshold) {
            (_, Some(t)) => format!("threshold {}", crate::check::fmt_num(t)),
            (true, None) => format!("result {}", ri + 1),
            (false, None) => "the policy".into(),
        };
        // One row per product state at most; the start state's may be left out.
        let rows = match bounded_list(text, res.policy, p.n_states(), &which, "rows") {
            Ok(r) => r,
            Err(d) => {
                errors.push(d);
                continue;
            }
        };
        // The rows given, by product state: as many as the file has, never a table
        // over every product state.
        let mut dist: HashMap<u32, Vec<(u32, f64)>> = HashMap::new();
        let mut given: HashSet<u32> = HashSet::new();
        let errors_before = errors.len();
        for (ji, &raw_row) in rows.iter().enumerate() {
            let row_span = span_of(text, raw_row);
            let row: RowJson = match serde_json::from_str(raw_row.get()) {
                Ok(r) => r,
                Err(e) => {
                    let (msg, span) = json_error(text, raw_row, &e);
                    errors.push(
                        policy_error(format!("{which}, row {}: {msg}", ji + 1)).at(span, "in this row").help(
                            "a row has `mdp_state`, `actions`, and its memory by number (`task_state`, `opaque_state`) or by name (`task`, `observer`)",
                        ),
                    );
                    continue;
                }
            };
            let mdp_state: String = match field(text, row.mdp_state, &format!("{which}, row {}", ji + 1), "mdp_state") {
                Ok(n) => n,
                Err(d) => {
                    errors.push(d);
                    continue;
                }
            };
            let at = format!("{which}, row {} `{}`", ji + 1, mdp_state);
            let s = if mdp_state == start_name {
                TOP
            } else if let Some(&s) = state_id.get(mdp_state.as_str()) {
                s
            } else {
                let mut d = policy_error(format!("{at}: unknown state `{}`", mdp_state))
                    .at(span_of(text, row.mdp_state), "not a state of the scenario");
                d = match suggest(&mdp_state, mdp.state_names.iter().map(String::as_str)) {
                    Some(c) => d.help(format!("did you mean `{c}`?")),
                    None => d.help("the states are those of the scenario (and its start state)"),
                };
                errors.push(d);
                continue;
            };
            // The memory: each part by number, by name, both (they must agree) or neither.
            let mut row_errors = Vec::new();
            let mut number = |raw: Option<&RawValue>, what: &str| {
                raw.and_then(|r| field::<u32>(text, r, &at, what).map_err(|d| row_errors.push(d)).ok())
            };
            let (task_no, opaque_no) = (number(row.task_state, "task_state"), number(row.opaque_state, "opaque_state"));
            let task_named: Option<Vec<u32>> = row.task.and_then(|r| {
                let name: String = field(text, r, &at, "task").map_err(|d| row_errors.push(d)).ok()?;
                names()
                    .names
                    .task_states(m.task, &name)
                    .map_err(|msg| {
                        row_errors.push(policy_error(format!("{at}: {msg}")).at(span_of(text, r), "here").help(
                            "the task state is `done` (the task holds if the robot stops now) or `not yet`; `opq compile --format json` writes the names",
                        ))
                    })
                    .ok()
            });
            let observer_named: Option<Vec<u32>> =
                row.observer.and_then(|r| names().observer(text, r, &at).map_err(|d| row_errors.extend(d)).ok());
            if !row_errors.is_empty() {
                errors.extend(row_errors);
                continue;
            }
            for (no, named, raw, what) in
                [(task_no, &task_named, row.task, "task"), (opaque_no, &observer_named, row.observer, "observer")]
            {
                if let (Some(n), Some(set), Some(r)) = (no, named, raw)
                    && set.binary_search(&n).is_err()
                {
                    let num = if what == "task" { "task_state" } else { "opaque_state" };
                    row_errors.push(
                        policy_error(format!("{at}: `{num}` {n} and `{what}` name different states"))
                            .at(span_of(text, r), "this name")
                            .help(format!("correct one of them, or leave out `{num}` when you edit the names")),
                    );
                }
            }
            if !row_errors.is_empty() {
                errors.extend(row_errors);
                continue;
            }
            let tasks = task_no.map(|n| vec![n]).or(task_named);
            let opaques = opaque_no.map(|n| vec![n]).or(observer_named);
            let fits: Vec<u32> = product_at(s)
                .iter()
                .copied()
                .filter(|&v| {
                    let st = p.states[v as usize];
                    tasks.as_ref().is_none_or(|t| t.binary_search(&st.task).is_ok())
                        && opaques.as_ref().is_none_or(|o| o.binary_search(&st.opaque).is_ok())
                })
                .collect();
            let options = |list: &[u32], with_word: bool| {
                let shown: Vec<String> =
                    list.iter().take(4).map(|&v| format!("{{{}}}", names().describe(v, with_word))).collect();
                let more = if list.len() > 4 { format!(" and {} more", list.len() - 4) } else { String::new() };
                format!("{}{more}", shown.join("; "))
            };
            let v = match fits.as_slice() {
                [v] => *v,
                [] => {
                    let there = product_at(s);
                    let d = if let (Some(t), Some(o)) = (task_no, opaque_no) {
                        policy_error(format!(
                            "{at}: ({mdp_state}, {t}, {o}) is not a reachable state of the product MDP"
                        ))
                    } else {
                        policy_error(format!("{at}: no reachable state of the product MDP has this state and memory"))
                    };
                    let d = d.at(row_span, "this row");
                    errors.push(if there.is_empty() {
                        d.help(format!("the product MDP never reaches `{mdp_state}`: leave this row out"))
                    } else {
                        d.help(format!("the memory states reachable at `{mdp_state}` are: {}", options(there, false)))
                    });
                    continue;
                }
                many => {
                    errors.push(
                        policy_error(format!(
                            "{at}: ambiguous: the row fits {} states of the product MDP",
                            many.len()
                        ))
                        .at(row_span, "this row")
                        .help(format!(
                            "tell them apart with `task`, `observer` (its `seen` word names one state) or the numbers: {}",
                            options(many, true)
                        )),
                    );
                    continue;
                }
            };
            if !given.insert(v) {
                errors.push(
                    policy_error(format!("{at}: the state {} is given twice", describe(v)))
                        .at(row_span, "the second row for it")
                        .help("give each product state one row: delete this one or name another state"),
                );
                continue;
            }
            let actions_span = span_of(text, row.actions);
            let actions: Entries = match field(text, row.actions, &at, "actions") {
                Ok(a) => a,
                Err(d) => {
                    errors.push(d);
                    continue;
                }
            };
            let mut acts: Vec<(u32, f64)> = Vec::new();
            let mut ok = true;
            for (name, pr) in &actions.0 {
                if !pr.is_finite() || *pr < 0.0 || *pr > 1.0 + SUM_TOLERANCE {
                    errors.push(
                        policy_error(format!("{at}: action `{name}` has probability {pr}, which is not in [0, 1]"))
                            .at(actions_span, "here")
                            .help("a probability is a number from 0 to 1"),
                    );
                    ok = false;
                    continue;
                }
                let a = if s == TOP && name == start_name {
                    START
                } else if name == stop_name {
                    STOP
                } else if let Some(&a) = action_id.get(name.as_str()) {
                    a
                } else {
                    let mut d = policy_error(format!("{at}: unknown action `{name}`")).at(actions_span, "here");
                    let names = mdp.action_names.iter().map(String::as_str).chain([stop_name]);
                    d = match suggest(name, names) {
                        Some(c) => d.help(format!("did you mean `{c}`?")),
                        None => d.help(format!(
                            "the actions are those of the scenario and `{stop_name}` (`{start_name}` at the start state)"
                        )),
                    };
                    errors.push(d);
                    ok = false;
                    continue;
                };
                let Some(c) = p.choices(v).find(|&c| p.choice_action[c] == a) else {
                    let enabled: Vec<String> = p
                        .choices(v)
                        .map(|c| match p.choice_action[c] {
                            START => start_name.to_string(),
                            STOP => stop_name.to_string(),
                            a => mdp.action_names[a as usize].clone(),
                        })
                        .map(|n| format!("`{n}`"))
                        .collect();
                    errors.push(
                        policy_error(format!("{at}: action `{name}` is not enabled at {}", describe(v)))
                            .at(actions_span, "here")
                            .help(format!("enabled there: {}", enabled.join(", "))),
                    );
                    ok = false;
                    continue;
                };
                if acts.iter().any(|x| x.0 == c as u32) {
                    errors.push(
                        policy_error(format!("{at}: action `{name}` is given twice"))
                            .at(actions_span, "here")
                            .help("give each action once, with its whole probability"),
                    );
                    ok = false;
                    continue;
                }
                acts.push((c as u32, *pr));
            }
            if !ok {
                continue;
            }
            let sum: f64 = acts.iter().map(|x| x.1).sum();
            if (sum - 1.0).abs() > SUM_TOLERANCE {
                errors.push(
                    policy_error(format!(
                        "{at}: the probabilities at {} sum to {}, not 1",
                        describe(v),
                        crate::check::fmt_num(sum)
                    ))
                    .at(actions_span, "here")
                    .help("each row's action probabilities must sum to 1 (within 1e-6)"),
                );
                continue;
            }
            acts.retain(|x| x.1 > 0.0);
            acts.iter_mut().for_each(|x| x.1 /= sum);
            acts.sort_by_key(|x| x.0);
            if !acts.is_empty() {
                dist.insert(v, acts);
            }
        }
        // The start state has a single choice: a file may leave it out.
        let v0 = ProductMdp::INITIAL;
        if !given.contains(&v0) {
            dist.insert(v0, p.choices(v0).map(|c| (c as u32, 1.0)).collect());
        }
        drop(given);
        if errors.len() == errors_before {
            // Every state the policy reaches must be covered. The search stops at the
            // states without a row, so it is as large as the rows.
            let mut seen: HashSet<u32> = HashSet::from([v0]);
            let mut stack = vec![v0];
            let mut uncovered = Vec::new();
            while let Some(v) = stack.pop() {
                let Some(d) = dist.get(&v) else {
                    uncovered.push(v);
                    continue;
                };
                for &(c, _) in d {
                    for e in p.succs(c as usize) {
                        let t = p.succ_target[e];
                        if p.succ_prob.get(e) > 0.0 && seen.insert(t) {
                            stack.push(t);
                        }
                    }
                }
            }
            if !uncovered.is_empty() {
                uncovered.sort_unstable();
                let shown: Vec<String> = uncovered.iter().take(5).map(|&v| describe(v)).collect();
                let more =
                    if uncovered.len() > 5 { format!(" and {} more", uncovered.len() - 5) } else { String::new() };
                errors.push(
                    policy_error(format!(
                        "{which}: the policy reaches {} state{} it does not cover: {}{more}",
                        uncovered.len(),
                        if uncovered.len() == 1 { "" } else { "s" },
                        shown.join(", ")
                    ))
                    .help("give a row with action probabilities for every state the policy can reach"),
                );
            }
        }
        let threshold_text = res
            .threshold_text
            .clone()
            .filter(|t| res.threshold.is_some() && t.trim().parse::<f64>().ok() == res.threshold);
        policies.push(LoadedPolicy {
            threshold: res.threshold,
            threshold_text,
            recorded_value: res.value,
            recorded_task_probability: res.task_probability,
            dist: {
                let mut rows: Vec<(u32, Vec<(u32, f64)>)> = dist.into_iter().collect();
                rows.sort_unstable_by_key(|r| r.0);
                Rows(rows)
            },
        });
    }
    if errors.is_empty() {
        Ok((PolicyFile { scenario: file.scenario, objective: file.objective, policies }, warnings))
    } else {
        errors.truncate(50);
        Err(errors)
    }
}

/// The policies of `policies` for the thresholds `wanted` (`--threshold`), in file order;
/// a threshold the file has no policy for is an `opq::policy` error.
pub fn select(mut policies: Vec<LoadedPolicy>, wanted: &[f64]) -> Result<Vec<LoadedPolicy>, Diagnostic> {
    let fits = |x: Option<f64>, t: f64| x.is_some_and(|x| (x - t).abs() <= 1e-9);
    let missing: Vec<String> = wanted
        .iter()
        .filter(|&&t| !policies.iter().any(|p| fits(p.threshold, t)))
        .map(|&t| crate::check::fmt_num(t))
        .collect();
    if !missing.is_empty() {
        let have: Vec<String> = policies.iter().filter_map(|p| p.threshold).map(crate::check::fmt_num).collect();
        return Err(policy_error(format!("the policy file has no policy for threshold {}", missing.join(", "))).help(
            if have.is_empty() {
                "its results give no thresholds; leave out --threshold".to_string()
            } else {
                format!("it has policies for {}", have.join(", "))
            },
        ));
    }
    policies.retain(|p| wanted.iter().any(|&t| fits(p.threshold, t)));
    Ok(policies)
}

#[cfg(test)]
mod tests {
    use super::offset;

    #[test]
    fn line_and_column_to_offset() {
        let t = "ab\ncde\nf";
        assert_eq!(offset(t, 1, 1), 0);
        assert_eq!(offset(t, 2, 2), 4);
        assert_eq!(offset(t, 3, 1), 7);
        assert_eq!(offset(t, 9, 9), t.len());
    }
}
