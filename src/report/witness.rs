//! `opq explain-play`: one sampled play of a compiled policy, shown as the robot saw it
//! (states and actions) and as the observer saw it (the observation word, §3 and §3b),
//! with the reason for its verdict:
//! - an opaque play gets a witness: a play of the MDP with the same observation word and
//!   the other secret outcome ([`equivalent_play`], a breadth-first search over
//!   `(position in the word, MDP state, secret DFA state)` that follows the word and takes
//!   silent moves without advancing in it);
//! - a transparent play gets the first observation after which the observer knows the
//!   secret's outcome ([`known_after`], from the observer's own estimate of
//!   `(MDP state, secret DFA state)` pairs and what can still follow from it, not from
//!   the opaque-observation DFA).
//!
//! The play is the first run of `opq simulate --seed S` on the same policy (the
//! simulation's sampler and its seeded random numbers). Both answers are checked here by
//! the direct LTLf evaluator before they are printed.

use crate::diag::{Code, Diagnostic};
use crate::hash::FxMap;
use crate::limit::{Exceeded, Limits};
use crate::ltlf::LtlfDfa;
use crate::model::Mdp;
use crate::pipeline::Compiled;
use crate::sim::{Model, Simulator};
use crate::syntax::ast::{Formula, Objective};
use crate::wrap;
use std::fmt::Write;

/// A play of the MDP without its markers: the states `s0 … sn` and the moves between
/// them as `(MDP row, successor entry)`; the play stops after `sn`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Play {
    pub states: Vec<u32>,
    pub moves: Vec<(u32, u32)>,
}

impl Play {
    /// The observation word between `⋊` and `⋉`: one letter per move that emits one.
    pub fn word(&self, mdp: &Mdp) -> Vec<u32> {
        self.moves.iter().map(|&(_, e)| mdp.succ_obs[e as usize]).filter(|&o| Some(o) != mdp.silent).collect()
    }
}

/// The sampled play with the simulation's independent verdicts.
#[derive(Clone, Debug)]
pub struct Sampled {
    pub play: Play,
    /// The play satisfies the secret (its own secret DFA run).
    pub secret: bool,
    /// The play satisfies the task (the direct LTLf evaluation).
    pub task: bool,
    /// The observer's estimate holds both outcomes at `⋉`.
    pub opaque: bool,
}

/// Samples one play of the policy of `compiled.results[index]` from `seed`: the first
/// run `opq simulate --seed seed` makes.
pub fn sample(compiled: &Compiled, index: usize, seed: u64) -> Result<Sampled, String> {
    let r = compiled.results.get(index).ok_or_else(|| format!("no result {index}"))?;
    let dist = r.policy.distributions(compiled.product.n_states());
    let mut sim = Simulator::new(Model::of_compiled(compiled))?;
    let mut out = None;
    sim.run(&dist, 1, seed, |run| {
        out = Some(Sampled {
            play: Play { states: run.states.to_vec(), moves: run.moves.to_vec() },
            secret: run.secret,
            task: run.task,
            opaque: run.opaque,
        })
    })?;
    out.ok_or_else(|| "the simulation made no run".to_string())
}

/// `(MDP state, secret DFA state)` as one code `s · |Q| + q`, refused when it does not fit.
fn pair_codes(mdp: &Mdp, secret: &LtlfDfa) -> Result<u32, Exceeded> {
    let nq = secret.dfa.n_states() as u64;
    let pairs = (mdp.n_states() as u64).saturating_mul(nq);
    if pairs >= u32::MAX as u64 {
        return Err(Exceeded::states("the pairs of MDP states and secret DFA states", pairs, u32::MAX as usize, true));
    }
    Ok(nq as u32)
}

/// The initial pairs: `(s0, δ(q0, L(s0)))` for `s0` in the support of `mu0`, in order.
fn initial_pairs(mdp: &Mdp, secret: &LtlfDfa, letters: &[u32], nq: u32) -> Vec<u32> {
    let d = &secret.dfa;
    let mut v: Vec<u32> = mdp
        .initial
        .iter()
        .filter(|x| x.1 > 0.0)
        .map(|&(s0, _)| s0 * nq + d.next(d.initial, letters[s0 as usize]))
        .collect();
    v.dedup();
    v
}

/// A play of the MDP whose observation word is `word` (`whole`) or starts with `word`
/// (not `whole`), and whose secret outcome is `satisfies`; `None` if there is none.
/// Breadth-first, so the play found has the fewest moves, and the first in the MDP's
/// order among those (deterministic). Iterative; the nodes searched are bounded by
/// `limits.max_states`.
pub fn equivalent_play(
    mdp: &Mdp,
    secret: &LtlfDfa,
    word: &[u32],
    whole: bool,
    satisfies: bool,
    limits: Limits,
) -> Result<Option<Play>, Exceeded> {
    const WHAT: &str = "the search for an observation-equivalent play";
    let nq = pair_codes(mdp, secret)?;
    let letters = secret.letters(mdp);
    let (d, len) = (&secret.dfa, word.len() as u64);
    if len >= u32::MAX as u64 - 1 {
        return Err(Exceeded::states(WHAT, len, u32::MAX as usize - 2, true));
    }
    let len = len as u32;
    // Position `len + 1`: past the word's prefix, where any move may follow.
    let free = len + 1;
    struct Node {
        pos: u32,
        code: u32,
        parent: u32,
        mv: (u32, u32),
    }
    let mut nodes: Vec<Node> = Vec::new();
    let mut seen: FxMap<u64, ()> = FxMap::default();
    let key = |pos: u32, code: u32| (pos as u64) << 32 | code as u64;
    for c in initial_pairs(mdp, secret, &letters, nq) {
        if seen.insert(key(0, c), ()).is_none() {
            nodes.push(Node { pos: 0, code: c, parent: u32::MAX, mv: (u32::MAX, u32::MAX) });
        }
    }
    let mut head = 0usize;
    let goal = loop {
        let Some(n) = nodes.get(head) else { return Ok(None) };
        let (pos, code) = (n.pos, n.code);
        let (s, q) = (code / nq, code % nq);
        let done = if whole { pos == len } else { pos >= len };
        if done && d.accepting[q as usize] == satisfies {
            break head;
        }
        for r in mdp.rows(s) {
            for e in mdp.succs(r) {
                if mdp.succ_prob[e] <= 0.0 {
                    continue;
                }
                let (s2, o) = (mdp.succ_target[e], mdp.succ_obs[e]);
                let pos2 = if pos >= len && !whole {
                    free
                } else if Some(o) == mdp.silent {
                    pos
                } else if pos < len && o == word[pos as usize] {
                    pos + 1
                } else {
                    continue;
                };
                let c2 = s2 * nq + d.next(q, letters[s2 as usize]);
                if seen.insert(key(pos2, c2), ()).is_none() {
                    if nodes.len() >= limits.max_states {
                        return Err(Exceeded::states(WHAT, nodes.len() as u64 + 1, limits.max_states, false));
                    }
                    crate::limit::reserve(&mut nodes, 1, WHAT)?;
                    nodes.push(Node { pos: pos2, code: c2, parent: head as u32, mv: (r as u32, e as u32) });
                }
            }
        }
        head += 1;
    };
    let (mut states, mut moves) = (Vec::new(), Vec::new());
    let mut at = goal as u32;
    while at != u32::MAX {
        let n = &nodes[at as usize];
        states.push(n.code / nq);
        if n.parent != u32::MAX {
            moves.push(n.mv);
        }
        at = n.parent;
    }
    states.reverse();
    moves.reverse();
    Ok(Some(Play { states, moves }))
}

/// When the observer of a transparent play knows the secret's outcome: the least `k`
/// such that every play whose word starts with `⋊ word[..k]` has the same outcome
/// (`k = word.len() + 1`: only `⋉` tells), with that outcome; `None` when even `⋉` does
/// not tell (the play is opaque).
///
/// Computed from the observer's own estimate (the pairs consistent with what it saw,
/// closed under silent moves) and, for every pair any play reaches, the outcomes that
/// can still follow (backward reachability of accepting and rejecting pairs); the
/// opaque-observation DFA is not used.
pub fn known_after(
    mdp: &Mdp,
    secret: &LtlfDfa,
    word: &[u32],
    limits: Limits,
) -> Result<Option<(usize, bool)>, Exceeded> {
    const WHAT: &str = "the pairs of MDP states and secret DFA states a play reaches";
    let nq = pair_codes(mdp, secret)?;
    let letters = secret.letters(mdp);
    let d = &secret.dfa;
    // The reachable pair graph, in breadth-first order, as CSR with each edge's observation.
    let mut id: FxMap<u32, u32> = FxMap::default();
    let mut codes: Vec<u32> = Vec::new();
    for c in initial_pairs(mdp, secret, &letters, nq) {
        if let std::collections::hash_map::Entry::Vacant(v) = id.entry(c) {
            v.insert(codes.len() as u32);
            codes.push(c);
        }
    }
    let (mut start, mut edges): (Vec<u32>, Vec<(u32, u32)>) = (vec![0], Vec::new());
    let mut i = 0;
    while i < codes.len() {
        let (s, q) = (codes[i] / nq, codes[i] % nq);
        for r in mdp.rows(s) {
            for e in mdp.succs(r) {
                if mdp.succ_prob[e] <= 0.0 {
                    continue;
                }
                let s2 = mdp.succ_target[e];
                let c2 = s2 * nq + d.next(q, letters[s2 as usize]);
                let j = match id.get(&c2) {
                    Some(&j) => j,
                    None => {
                        if codes.len() >= limits.max_states {
                            return Err(Exceeded::states(WHAT, codes.len() as u64 + 1, limits.max_states, false));
                        }
                        id.insert(c2, codes.len() as u32);
                        codes.push(c2);
                        codes.len() as u32 - 1
                    }
                };
                if edges.len() >= limits.max_entries() {
                    return Err(Exceeded::entries(WHAT, edges.len() as u64 + 1, limits.max_entries()));
                }
                crate::limit::reserve(&mut edges, 1, WHAT)?;
                edges.push((j, mdp.succ_obs[e]));
            }
        }
        start.push(edges.len() as u32);
        i += 1;
    }
    let n = codes.len();
    let accepting: Vec<bool> = codes.iter().map(|&c| d.accepting[(c % nq) as usize]).collect();
    // can[o][i]: a play through pair i can still end with secret outcome o (false, true).
    let mut rstart = vec![0u32; n + 1];
    for &(j, _) in &edges {
        rstart[j as usize + 1] += 1;
    }
    for k in 0..n {
        rstart[k + 1] += rstart[k];
    }
    let mut fill = rstart.clone();
    let mut rev = vec![0u32; edges.len()];
    for k in 0..n {
        for &(j, _) in &edges[start[k] as usize..start[k + 1] as usize] {
            rev[fill[j as usize] as usize] = k as u32;
            fill[j as usize] += 1;
        }
    }
    let can: [Vec<bool>; 2] = [false, true].map(|outcome| {
        let mut mark: Vec<bool> = accepting.iter().map(|&a| a == outcome).collect();
        let mut work: Vec<u32> = (0..n as u32).filter(|&k| mark[k as usize]).collect();
        while let Some(k) = work.pop() {
            for &p in &rev[rstart[k as usize] as usize..rstart[k as usize + 1] as usize] {
                if !mark[p as usize] {
                    mark[p as usize] = true;
                    work.push(p);
                }
            }
        }
        mark
    });
    // The estimate: pair ids, closed under silent moves.
    let mut stamp = vec![u32::MAX; n];
    let close = |set: &mut Vec<u32>, stamp: &mut Vec<u32>, round: u32| {
        let mut k = 0;
        while k < set.len() {
            let p = set[k] as usize;
            for &(j, o) in &edges[start[p] as usize..start[p + 1] as usize] {
                if Some(o) == mdp.silent && stamp[j as usize] != round {
                    stamp[j as usize] = round;
                    set.push(j);
                }
            }
            k += 1;
        }
    };
    let mut est: Vec<u32> = initial_pairs(mdp, secret, &letters, nq).iter().map(|c| id[c]).collect();
    est.sort_unstable();
    est.dedup();
    for &p in &est {
        stamp[p as usize] = 0;
    }
    close(&mut est, &mut stamp, 0);
    let decided = |set: &[u32], outcomes: &dyn Fn(usize) -> [bool; 2]| {
        let mut any = [false, false];
        for &p in set {
            let o = outcomes(p as usize);
            any = [any[0] || o[0], any[1] || o[1]];
        }
        match any {
            [true, false] => Some(false),
            [false, true] => Some(true),
            _ => None,
        }
    };
    for k in 0..=word.len() {
        if let Some(outcome) = decided(&est, &|p| [can[0][p], can[1][p]]) {
            return Ok(Some((k, outcome)));
        }
        if k == word.len() {
            break;
        }
        let round = k as u32 + 1;
        let mut next = Vec::new();
        for &p in &est {
            for &(j, o) in &edges[start[p as usize] as usize..start[p as usize + 1] as usize] {
                if o == word[k] && stamp[j as usize] != round {
                    stamp[j as usize] = round;
                    next.push(j);
                }
            }
        }
        close(&mut next, &mut stamp, round);
        est = next;
    }
    // At ⋉ the observer knows the play stopped: the outcomes of the pairs themselves.
    Ok(decided(&est, &|p| [!accepting[p], accepting[p]]).map(|o| (word.len() + 1, o)))
}

/// Whether `formula` holds on the trace of `states`, by the direct LTLf evaluator.
pub fn holds_on(formula: &Formula, mdp: &Mdp, states: &[u32]) -> bool {
    let holds = |i: usize, a: &str| mdp.ap_index(a).is_some_and(|id| mdp.label(states[i]).binary_search(&id).is_ok());
    crate::ltlf::eval::satisfies(formula, states.len(), &holds)
}

/// `opq explain-play`: the play sampled from the policy of `compiled.results[0]` (its
/// threshold as written: `threshold`) and why its verdict holds, as text or (`json`)
/// as JSON.
pub fn report(
    compiled: &Compiled,
    variant: Option<&str>,
    threshold: &str,
    seed: u64,
    json: bool,
) -> Result<String, Diagnostic> {
    let e = explanation(compiled, seed, Limits::default())?;
    Ok(if json { to_json(compiled, variant, &e, threshold) } else { text(compiled, &e, threshold) })
}

fn bug(m: impl Into<String>) -> Diagnostic {
    Diagnostic::error(Code::Simulation, m.into())
        .help("the witness search and the simulation's judge disagree: this is a bug; please report it with the scenario and the seed")
}

/// Why the observer can or cannot tell the sampled play's secret.
#[derive(Clone, Debug)]
pub enum Verdict {
    /// A play with the same observation word and the other secret outcome.
    Opaque { witness: Play },
    /// The observer knows after `after` observations (`0`: at `⋊`; `word.len() + 1`: at
    /// `⋉`); `still_fit`: a play with the other outcome that fitted one observation earlier.
    Transparent { after: usize, still_fit: Option<Play> },
}

/// A sampled play and its explanation, checked by the direct LTLf evaluator.
#[derive(Clone, Debug)]
pub struct Explanation {
    pub seed: u64,
    pub sampled: Sampled,
    pub word: Vec<u32>,
    pub verdict: Verdict,
}

/// Samples the play of `compiled.results[0]` for `seed` and explains its verdict.
pub fn explanation(compiled: &Compiled, seed: u64, limits: Limits) -> Result<Explanation, Diagnostic> {
    let (mdp, secret, checked) = (&compiled.mdp, &compiled.secret, &compiled.checked);
    let limit = |e: Exceeded| e.diagnostic(&[], limits);
    if compiled.results.is_empty() {
        return Err(bug("no policy was compiled"));
    }
    let sampled = sample(compiled, 0, seed).map_err(|m| Diagnostic::error(Code::Simulation, m))?;
    let word = sampled.play.word(mdp);
    let verdict = if sampled.opaque {
        let w =
            equivalent_play(mdp, secret, &word, true, !sampled.secret, limits).map_err(limit)?.ok_or_else(|| {
                bug("the play is judged opaque, but no play with the same word and the other secret outcome was found")
            })?;
        if w.word(mdp) != word || holds_on(&checked.secret, mdp, &w.states) == sampled.secret {
            return Err(bug("the witness play does not have the same word and the other secret outcome"));
        }
        Verdict::Opaque { witness: w }
    } else {
        let (k, known) = known_after(mdp, secret, &word, limits)
            .map_err(limit)?
            .ok_or_else(|| bug("the play is judged transparent, but the observer's estimate never decides it"))?;
        if known != sampled.secret {
            return Err(bug("the observer's estimate decides the other outcome than the play's"));
        }
        let still_fit = if k > 0 {
            // The reason it did not know one observation earlier: a play that still fit.
            let prefix = &word[..k - 1];
            let w = equivalent_play(mdp, secret, prefix, false, !known, limits)
                .map_err(limit)?
                .ok_or_else(|| bug("the observer's estimate knew the outcome earlier than it says"))?;
            let ww = w.word(mdp);
            if ww.len() < prefix.len()
                || ww[..prefix.len()] != *prefix
                || holds_on(&checked.secret, mdp, &w.states) == known
            {
                return Err(bug("the play that still fit does not fit or has the same outcome"));
            }
            Some(w)
        } else {
            None
        };
        Verdict::Transparent { after: k, still_fit }
    };
    Ok(Explanation { seed, sampled, word, verdict })
}

fn objective_names(o: Objective) -> (&'static str, &'static str) {
    match o {
        Objective::Opacity => ("opacity", "PH"),
        Objective::Transparency => ("transparency", "PT"),
    }
}

fn outcome(b: bool) -> &'static str {
    if b { "satisfied" } else { "violated" }
}

fn text(compiled: &Compiled, e: &Explanation, threshold: &str) -> String {
    let (mdp, checked) = (&compiled.mdp, &compiled.checked);
    let (sampled, word, seed) = (&e.sampled, &e.word, e.seed);
    let r = &compiled.results[0];
    let (obj, value) = objective_names(compiled.objective);
    let mut out = String::new();
    let _ = writeln!(out, "scenario {}, {obj}, threshold {threshold}, seed {seed}", compiled.scenario);
    let policy = format!(
        "policy: {value} {:.6}, task probability {:.6}; the play is the first run of `opq simulate --seed {seed}`",
        r.value, r.task_probability
    );
    out.push_str(&wrap::words(&policy, "", "  "));
    let n = sampled.play.moves.len() + 1;
    // Move 0 is the start marker's, listed but not counted (it is no decision of the robot).
    let _ = writeln!(
        out,
        "\nThe play as the robot saw it ({n} move{} after the start, stop included):",
        if n == 1 { "" } else { "s" }
    );
    play_table(&mut out, compiled, &sampled.play);
    let _ = writeln!(
        out,
        "  task {}: {}; secret {}: {}",
        checked.task,
        outcome(sampled.task),
        checked.secret,
        outcome(sampled.secret)
    );
    out.push('\n');
    let letters = word_letters(mdp, word, word.len() + 1);
    wrap::fill(&mut out, letters.iter().map(String::as_str), " ", "As the observer saw it: ", "  ", wrap::WIDTH);
    match &e.verdict {
        Verdict::Opaque { witness } => {
            let why = format!(
                "Opaque: the observer cannot tell, because this play of the MDP shows the same word and {} the \
                 secret (a shortest one, by a breadth-first search over (state, secret DFA state) pairs along the \
                 word):",
                if sampled.secret { "violates" } else { "satisfies" }
            );
            out.push('\n');
            out.push_str(&wrap::words(&why, "", ""));
            play_table(&mut out, compiled, witness);
            let _ = writeln!(out, "  secret {}: {}", checked.secret, outcome(!sampled.secret));
        }
        Verdict::Transparent { after: k, still_fit } => {
            let k = *k;
            let when = match k {
                0 => "already at ⋊, before any observation".to_string(),
                k if k > word.len() => "only at ⋉, when the robot stops".to_string(),
                k => format!("after observation {k} of {}, {}", word.len(), letter(mdp, word[k - 1])),
            };
            let why = format!(
                "Transparent: the observer knows that the secret is {} {when}.\nEvery play of the MDP whose word \
                 starts so has that outcome; before it, a play with the other outcome still fit (by the observer's \
                 estimate of (state, secret DFA state) pairs, closed under silent moves, and the outcomes that can \
                 still follow from them; not by the opaque DFA).",
                outcome(sampled.secret)
            );
            out.push('\n');
            out.push_str(&wrap::words(&why, "", ""));
            if let Some(w) = still_fit {
                let up_to = format!(
                    "Up to {}, this play with the other outcome still fit (a shortest one):",
                    if k == 1 { "⋊".to_string() } else { format!("observation {}", k - 1) }
                );
                out.push_str(&wrap::words(&up_to, "", ""));
                play_table(&mut out, compiled, w);
                let _ = writeln!(out, "  secret {}: {}", checked.secret, outcome(!sampled.secret));
            }
        }
    }
    out
}

#[derive(serde::Serialize)]
struct StepJson {
    state: String,
    action: String,
    to: String,
    /// The observation this move showed the observer; `null` for a silent move.
    observed: Option<String>,
}

#[derive(serde::Serialize)]
struct PlayJson {
    steps: Vec<StepJson>,
    /// The secret holds on this play (the direct LTLf evaluator).
    secret: bool,
}

#[derive(serde::Serialize)]
struct KnownJson {
    /// Observations after which the observer knows (0: at `⋊`; the word's length + 1: at `⋉`).
    after_observations: usize,
    /// The observation that told (`⋊` or `⋉` at the ends).
    observation: String,
    /// A play with the other outcome that still fitted one observation earlier.
    still_fit: Option<PlayJson>,
}

#[derive(serde::Serialize)]
struct ExplainJson<'a> {
    scenario: &'a str,
    variant: Option<&'a str>,
    objective: &'a str,
    /// The noisy sensors, cameras or states; absent when every observation is exact.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    noise: Vec<crate::model::NoiseSource>,
    threshold: f64,
    threshold_text: &'a str,
    seed: u64,
    value: f64,
    task_probability: f64,
    /// The play as the robot saw it, stop included.
    play: PlayJson,
    task: bool,
    /// The play as the observer saw it: `⋊`, one observation per move that shows one, `⋉`.
    observer_word: Vec<String>,
    /// `opaque` or `transparent`.
    verdict: &'static str,
    /// For an opaque play: a play with the same word and the other secret outcome.
    witness: Option<PlayJson>,
    /// For a transparent play: when the observer knows.
    known: Option<KnownJson>,
}

fn steps(c: &Compiled, play: &Play) -> Vec<StepJson> {
    let mdp = &c.mdp;
    // The table's rows, with each observation by its own name (no parentheses).
    let observed = std::iter::once(Some("⋊".to_string()))
        .chain(play.moves.iter().map(|&(_, e)| {
            let o = mdp.succ_obs[e as usize];
            (Some(o) != mdp.silent).then(|| mdp.obs_names[o as usize].clone())
        }))
        .chain([Some("⋉".to_string())]);
    play_rows(c, play)
        .into_iter()
        .zip(observed)
        .map(|([_, state, action, to, _], observed)| StepJson { state, action, to, observed })
        .collect()
}

fn to_json(compiled: &Compiled, variant: Option<&str>, e: &Explanation, threshold: &str) -> String {
    let mdp = &compiled.mdp;
    let r = &compiled.results[0];
    let name = |o: u32| mdp.obs_names[o as usize].clone();
    let mut observer_word = vec!["⋊".to_string()];
    observer_word.extend(e.word.iter().map(|&o| name(o)));
    observer_word.push("⋉".into());
    let other = !e.sampled.secret;
    let (verdict, witness, known) = match &e.verdict {
        Verdict::Opaque { witness } => {
            ("opaque", Some(PlayJson { steps: steps(compiled, witness), secret: other }), None)
        }
        Verdict::Transparent { after, still_fit } => {
            let known = KnownJson {
                after_observations: *after,
                observation: observer_word[(*after).min(observer_word.len() - 1)].clone(),
                still_fit: still_fit.as_ref().map(|w| PlayJson { steps: steps(compiled, w), secret: other }),
            };
            ("transparent", None, Some(known))
        }
    };
    let j = ExplainJson {
        scenario: &compiled.scenario,
        variant,
        objective: compiled.objective.as_str(),
        noise: crate::model::noise_sources(&compiled.checked.model),
        threshold: r.threshold,
        threshold_text: threshold,
        seed: e.seed,
        value: r.value,
        task_probability: r.task_probability,
        play: PlayJson { steps: steps(compiled, &e.sampled.play), secret: e.sampled.secret },
        task: e.sampled.task,
        observer_word,
        verdict,
        witness,
        known,
    };
    let mut s = serde_json::to_string_pretty(&j).expect("serializing plain data cannot fail");
    s.push('\n');
    s
}

/// `⋊ o1 … ⋉` letter by letter, with the first `k` letters of `word` (and `⋉` when
/// `k > word.len()`).
fn word_letters(mdp: &Mdp, word: &[u32], k: usize) -> Vec<String> {
    let mut v = vec!["⋊".to_string()];
    v.extend(word[..k.min(word.len())].iter().map(|&o| letter(mdp, o)));
    if k > word.len() {
        v.push("⋉".into());
    }
    v
}

/// An observation's name, in parentheses when it has spaces and no brackets of its own
/// (a grid's tuple of readings), so that the letters of a word stay apart.
fn letter(mdp: &Mdp, o: u32) -> String {
    let n = &mdp.obs_names[o as usize];
    if n.contains(' ') && !(n.starts_with('[') && n.ends_with(']')) { format!("({n})") } else { n.clone() }
}

/// What a silent move shows in the table.
const SILENT: &str = "(nothing)";

/// One line per move: the state, the action, where it led and what the observer saw.
fn play_table(out: &mut String, c: &Compiled, play: &Play) {
    let mut rows: Vec<[String; 5]> =
        vec![["move".into(), "state".into(), "action".into(), "to".into(), "observed".into()]];
    rows.extend(play_rows(c, play));
    let width: Vec<usize> = (0..5).map(|j| rows.iter().map(|r| r[j].chars().count()).max().unwrap_or(0)).collect();
    // A row too wide for the terminal goes on under the state column.
    let indent = " ".repeat(3 + width[0]);
    let mut cells: Vec<String> = Vec::with_capacity(5);
    for r in &rows {
        cells.clear();
        for (j, cell) in r.iter().enumerate() {
            let pad = if j < 4 { width[j] - cell.chars().count() } else { 0 };
            cells.push(format!("{cell}{}", " ".repeat(pad)));
        }
        wrap::fill(out, cells.iter().map(String::as_str), " ", "  ", &indent, wrap::WIDTH);
    }
}

/// The moves of a play, start and stop included: number, state, action, successor, observation.
fn play_rows(c: &Compiled, play: &Play) -> Vec<[String; 5]> {
    let mdp = &c.mdp;
    let mut rows: Vec<[String; 5]> = Vec::new();
    let name = |s: u32| mdp.state_names[s as usize].clone();
    rows.push(["0".into(), c.start_name.clone(), "start".into(), name(play.states[0]), "⋊".into()]);
    for (i, &(r, e)) in play.moves.iter().enumerate() {
        let (r, e) = (r as usize, e as usize);
        let seen = if Some(mdp.succ_obs[e]) == mdp.silent { SILENT.to_string() } else { letter(mdp, mdp.succ_obs[e]) };
        rows.push([
            (i + 1).to_string(),
            name(play.states[i]),
            mdp.action_names[mdp.row_action[r] as usize].clone(),
            name(mdp.succ_target[e]),
            seen,
        ]);
    }
    let last = *play.states.last().unwrap_or(&0);
    rows.push([(play.moves.len() + 1).to_string(), name(last), c.stop_name.clone(), "⊥".into(), "⋉".into()]);
    rows
}
