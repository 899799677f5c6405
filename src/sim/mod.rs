//! Monte-Carlo simulation of policies on the original MDP, judged independently of the
//! opaque-observation DFA and of the product MDP.
//!
//! A run starts at `⊤`, samples `s0` from `mu0` and then repeatedly samples an action from
//! the policy and a successor from `P(· | s, a)`, until the policy stops. The policy is a
//! policy on the product MDP, so the run's product state `(s, q_task, q_opaque)` is
//! tracked alongside by stepping the task DFA on `L(s')` and the opaque DFA on
//! `obs(s, a, s')` (markers included); that is the policy's memory and nothing more.
//!
//! Each run is judged twice:
//! - independently: opacity by the observer's own estimate, the set of
//!   `(MDP state, secret DFA state)` pairs consistent with the observation word so far
//!   (opaque iff at the end it holds a pair with the secret satisfied and one with it
//!   violated, semantics.md §3; for an observer that is not a clock, §3b, the estimate
//!   is closed under the moves that emit nothing and does not change on such a move);
//!   the task by evaluating the formula on the run's trace with
//!   the direct LTLf evaluator [`crate::ltlf::eval`];
//! - by the automata the LP uses: the opaque DFA after `⋉` and the task DFA's state.
//!
//! The two judges must agree on every run ([`Outcome::opacity_mismatches`],
//! [`Outcome::task_mismatches`]); the empirical frequencies must agree with the LP's values
//! up to sampling noise ([`Report::disagreements`]).
//!
//! The random numbers come from [`Rng`] (xoshiro256** seeded through SplitMix64): integer
//! arithmetic only, then one exact conversion to `f64`, so one seed gives the same runs on
//! every machine. Runs come in blocks of [`BLOCK`], each with its own stream derived from
//! the seed and the block number, so [`Simulator::run_parallel`] spreads blocks over the
//! cores and still returns exactly what the serial [`Simulator::run`] returns.
//!
//! Speed: the observer's estimates are interned (sorted pair codes) with their
//! transitions cached per `(estimate, observation)`, and the product state a policy
//! action and a successor lead to is memoized after its first lookup, so a move costs a
//! few table reads (about 20 million moves per second and core on the power plant).

pub mod output;

use crate::policy::load;

use crate::control::Progress;
use crate::diag::{Code, Diagnostic};
use crate::hash::FxMap;
use crate::ltlf::LtlfDfa;
use crate::model::Mdp;
use crate::pipeline::{Built, Compiled};
use crate::product::{ProductMdp, ProductState, STOP, TOP};
use crate::syntax::ast::Objective;

// ------------------------------------------------------------------------- random numbers

pub use crate::rng::Rng;
use crate::rng::splitmix64;

/// Cumulative sums of `w`, added up left to right (so the same on every machine).
fn cumulative(w: impl IntoIterator<Item = f64>) -> Vec<f64> {
    let mut acc = 0.0;
    w.into_iter()
        .map(|p| {
            acc += p.max(0.0);
            acc
        })
        .collect()
}

// ------------------------------------------------------------------------- the model

/// What a simulation reads, as a policy file is read against it ([`crate::policy::load`]).
pub use crate::policy::load::Model;

/// The model of a compiled or built scenario.
impl<'a> Model<'a> {
    pub fn of_compiled(c: &'a Compiled) -> Self {
        Model {
            mdp: &c.mdp,
            task: &c.task,
            secret: &c.secret,
            opaque: &c.opaque,
            product: &c.product,
            checked: &c.checked,
        }
    }
    pub fn of_built(b: &'a Built) -> Self {
        Model {
            mdp: &b.mdp,
            task: &b.task,
            secret: &b.secret,
            opaque: &b.opaque,
            product: &b.product,
            checked: &b.checked,
        }
    }
}

// ------------------------------------------------------------------------- the observer's estimate

/// Interned estimate sets: sorted pair codes `s · n_secret + q`, with cached transitions.
#[derive(Clone, Default)]
struct Estimates {
    n_secret: u32,
    sets: Vec<Box<[u32]>>,
    index: FxMap<Box<[u32]>, u32>,
    /// Per set: the play is opaque if it stops here (a satisfied and a violated pair).
    opaque_at_end: Vec<bool>,
    /// The cached transitions. The first [`Estimates::dense_sets`] sets have a dense
    /// row of `n_obs` entries (`u32::MAX`: not computed yet); later sets (a scenario
    /// with very many observations or estimates) use the map, keyed by
    /// `(set << 32) | observation`.
    n_obs: u32,
    dense_sets: u32,
    dense: Vec<u32>,
    next: FxMap<u64, u32>,
    scratch: Vec<u32>,
    /// The observation symbol of a move that emits nothing ([`Mdp::silent`]).
    silent: Option<u32>,
}

/// The dense transition table of the estimates holds at most this many entries.
const DENSE_ENTRIES: usize = 1 << 23;

impl Estimates {
    fn intern(&mut self, mut codes: Vec<u32>, accepting: &[bool]) -> u32 {
        codes.sort_unstable();
        codes.dedup();
        let codes = codes.into_boxed_slice();
        if let Some(&id) = self.index.get(&codes) {
            return id;
        }
        let id = self.sets.len() as u32;
        let n = self.n_secret;
        let sat = codes.iter().any(|&c| accepting[(c % n) as usize]);
        let viol = codes.iter().any(|&c| !accepting[(c % n) as usize]);
        self.opaque_at_end.push(sat && viol);
        if id < self.dense_sets {
            self.dense.resize(self.dense.len() + self.n_obs as usize, u32::MAX);
        }
        self.sets.push(codes.clone());
        self.index.insert(codes, id);
        id
    }

    /// Adds to `codes` every pair reachable from them by moves that emit nothing: the
    /// observer cannot rule out that such moves happened after what it saw. Done on
    /// the MDP and the secret DFA directly (not on `A_H`), with an explicit worklist.
    fn close(&self, codes: &mut Vec<u32>, mdp: &Mdp, secret: &LtlfDfa, letters: &[u32]) {
        let Some(eps) = self.silent else {
            return;
        };
        let n = self.n_secret;
        let mut seen: std::collections::HashSet<u32> = codes.iter().copied().collect();
        let mut work: Vec<u32> = seen.iter().copied().collect();
        while let Some(c) = work.pop() {
            let (s, q) = (c / n, c % n);
            for r in mdp.rows(s) {
                for e in mdp.succs(r) {
                    if mdp.succ_obs[e] == eps && mdp.succ_prob[e] > 0.0 {
                        let s2 = mdp.succ_target[e];
                        let c2 = s2 * n + secret.dfa.next(q, letters[s2 as usize]);
                        if seen.insert(c2) {
                            codes.push(c2);
                            work.push(c2);
                        }
                    }
                }
            }
        }
    }

    /// The estimate after observing `o` from estimate `set`: every `(s', δ_s(q, L(s')))`
    /// with `(s, q)` in the set, some action at `s`, `P(s' | s, a) > 0`, `obs = o`, then
    /// closed under silent moves. `o` is never the silent symbol (the observer sees
    /// nothing then, and its estimate stays).
    fn step(&mut self, set: u32, o: u32, mdp: &Mdp, secret: &LtlfDfa, letters: &[u32]) -> u32 {
        let dense = set < self.dense_sets;
        let slot = set as usize * self.n_obs as usize + o as usize;
        let key = (set as u64) << 32 | o as u64;
        if dense {
            if self.dense[slot] != u32::MAX {
                return self.dense[slot];
            }
        } else if let Some(&t) = self.next.get(&key) {
            return t;
        }
        let n = self.n_secret;
        let mut out = std::mem::take(&mut self.scratch);
        out.clear();
        for &c in self.sets[set as usize].iter() {
            let (s, q) = (c / n, c % n);
            for r in mdp.rows(s) {
                for e in mdp.succs(r) {
                    if mdp.succ_obs[e] == o && mdp.succ_prob[e] > 0.0 {
                        let s2 = mdp.succ_target[e];
                        out.push(s2 * n + secret.dfa.next(q, letters[s2 as usize]));
                    }
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        self.close(&mut out, mdp, secret, letters);
        let t = self.intern(out.clone(), &secret.dfa.accepting);
        self.scratch = out;
        if dense {
            self.dense[slot] = t;
        } else {
            self.next.insert(key, t);
        }
        t
    }
}

// ------------------------------------------------------------------------- simulation

/// One finished run, as the visitor of [`Simulator::run`] sees it.
pub struct Run<'r> {
    /// `s0 … sn`: the trace's states (markers excluded).
    pub states: &'r [u32],
    /// Per move but the stop move: the MDP row taken (state and action) and the
    /// successor entry sampled in it (target and observation), `states.len() - 1` of them.
    pub moves: &'r [(u32, u32)],
    /// The observation word, markers included: `⋊ o1 … on ⋉`, as opaque DFA letters
    /// (moves that emit nothing leave no letter).
    pub word: &'r [u32],
    /// The independent judges: the observer's estimate and the direct LTLf evaluation.
    pub opaque: bool,
    pub task: bool,
    /// Whether the run itself satisfies the secret (its own secret DFA run).
    pub secret: bool,
    /// The automata's verdicts: the opaque DFA after `⋉`, the task DFA's last state.
    pub dfa_opaque: bool,
    pub dfa_task: bool,
}

/// Counts over the runs of one simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Outcome {
    pub runs: u64,
    /// Runs judged opaque by the observer's estimate.
    pub opaque: u64,
    /// Runs whose trace satisfies the task formula (direct evaluation).
    pub task: u64,
    /// Runs whose trace satisfies the secret.
    pub secret: u64,
    /// Moves taken, the stop move included.
    pub steps: u64,
    /// Runs where the estimate judge and the opaque DFA disagree (must be 0).
    pub opacity_mismatches: u64,
    /// Runs where the LTLf evaluator and the task DFA disagree (must be 0).
    pub task_mismatches: u64,
    /// Runs whose own (state, secret state) was missing from the observer's estimate (must be 0).
    pub estimate_misses: u64,
}

impl Outcome {
    fn add(&mut self, o: &Outcome) {
        self.runs += o.runs;
        self.opaque += o.opaque;
        self.task += o.task;
        self.secret += o.secret;
        self.steps += o.steps;
        self.opacity_mismatches += o.opacity_mismatches;
        self.task_mismatches += o.task_mismatches;
        self.estimate_misses += o.estimate_misses;
    }
}

/// An MDP successor entry, packed for the simulation loop.
#[derive(Clone, Copy, Debug)]
struct Succ {
    /// Cumulative probability within its row.
    cum: f64,
    target: u32,
    obs: u32,
}

/// One action of the policy at a product state, packed for the simulation loop.
#[derive(Clone, Copy, Debug)]
struct Act {
    /// Cumulative probability within the state's distribution.
    cum: f64,
    /// The MDP row of the action, or [`STOP`].
    row: u32,
    /// The row's successor entries, `first..first + len`.
    first: u32,
    len: u32,
    /// Where this action's memo of successor product states starts.
    memo: u32,
}

/// A policy laid out for the simulation loop: per product state its actions
/// `acts[start[v]..start[v + 1]]`.
struct Table {
    start: Vec<u32>,
    acts: Vec<Act>,
    memo_len: usize,
}

/// A run longer than this many moves is taken for a policy that never stops.
pub const MAX_STEPS: u64 = 10_000_000;

/// Runs come in blocks of this many, each block with its own random stream derived from
/// the seed and the block number. The results do not depend on how blocks are spread
/// over threads.
pub const BLOCK: u64 = 1024;

/// The seed of block `b`'s stream.
fn block_seed(seed: u64, b: u64) -> u64 {
    let mut x = seed ^ b.wrapping_mul(0xd1b5_4a32_d192_ed03);
    splitmix64(&mut x)
}

/// The precomputed tables of a model, shared by all simulations on it (the estimate
/// cache keeps growing across serial runs; parallel runs work on copies of it).
pub struct Simulator<'a> {
    pub model: Model<'a>,
    task_letters: Vec<u32>,
    secret_letters: Vec<u32>,
    /// Per MDP successor entry: cumulative probability within its row, target, obs.
    succs: Vec<Succ>,
    init_cum: Vec<f64>,
    product_index: FxMap<ProductState, u32>,
    estimates: Estimates,
    initial_estimate: u32,
    /// Every atom occurrence of the task formula (compared by address first), with the
    /// MDP states where the atom holds (from `L`).
    atoms: Vec<(&'a str, Vec<bool>)>,
    /// Told how many runs are done, now and then (see [`Simulator::with_progress`]).
    progress: Option<Progress>,
    /// What the progress line says is being simulated.
    pub progress_label: String,
}

/// The most runs `opq simulate` makes in all (runs per policy times policies) unless
/// `--max-runs` allows more. A run costs from about a microsecond (the running example)
/// to tens of them (the power plant) on 2 cores, so 10^8 runs take a minute to about
/// half an hour; a count far past that is more likely a slip than a plan.
pub const DEFAULT_MAX_RUNS: u64 = 100_000_000;

/// Refuses `runs` runs for each of `policies` policies when they add up to more than
/// `max_runs`.
pub fn check_runs(runs: u64, policies: usize, max_runs: u64) -> Result<(), crate::diag::Diagnostic> {
    let total = runs.saturating_mul(policies.max(1) as u64);
    if total <= max_runs {
        return Ok(());
    }
    let g = crate::limit::group;
    let what = if policies > 1 {
        format!("{} runs for each of {policies} policies ({} in all)", g(runs), g(total))
    } else {
        format!("{} runs", g(runs))
    };
    Err(crate::diag::Diagnostic::error(
        crate::diag::Code::Limit,
        format!("{what} are more than the {} runs opq simulates by default", g(max_runs)),
    )
    .help(format!(
        "lower `--runs` (the error of a frequency shrinks as 1/sqrt(runs): 10^6 runs give about 3 decimals), or pass `--max-runs {total}` to run them all"
    )))
}

/// Blocks between two progress messages (about 65,000 runs).
const PROGRESS_BLOCKS: u64 = 64;

impl<'a> Simulator<'a> {
    pub fn new(model: Model<'a>) -> Result<Self, String> {
        let mdp = model.mdp;
        let n_secret = model.secret.dfa.n_states() as u64;
        if (mdp.n_states() as u64).saturating_mul(n_secret) >= u32::MAX as u64 {
            return Err(format!(
                "the observer's estimate needs {} x {} pair codes, more than 32 bits hold",
                mdp.n_states(),
                n_secret
            ));
        }
        let mut succs = Vec::with_capacity(mdp.n_transitions());
        for r in 0..mdp.row_action.len() {
            let range = mdp.succs(r);
            let c = cumulative(mdp.succ_prob[range.clone()].iter().copied());
            succs.extend(range.zip(c).map(|(e, cum)| Succ { cum, target: mdp.succ_target[e], obs: mdp.succ_obs[e] }));
        }
        let init_cum = cumulative(mdp.initial.iter().map(|x| x.1));
        if init_cum.last().is_none_or(|&t| t <= 0.0) {
            return Err("the initial distribution is empty".into());
        }
        let product_index = model.product.states.iter().enumerate().map(|(i, &v)| (v, i as u32)).collect();
        let secret_letters = model.secret.letters(mdp);
        let mut estimates = Estimates {
            n_secret: n_secret as u32,
            sets: Vec::new(),
            index: FxMap::default(),
            opaque_at_end: Vec::new(),
            n_obs: mdp.n_obs(),
            dense_sets: (DENSE_ENTRIES / mdp.n_obs().max(1) as usize).min(u32::MAX as usize) as u32,
            dense: Vec::new(),
            next: FxMap::default(),
            scratch: Vec::new(),
            silent: mdp.silent,
        };
        let sdfa = &model.secret.dfa;
        let mut init: Vec<u32> = mdp
            .initial
            .iter()
            .filter(|x| x.1 > 0.0)
            .map(|&(s0, _)| s0 * n_secret as u32 + sdfa.next(sdfa.initial, secret_letters[s0 as usize]))
            .collect();
        init.sort_unstable();
        init.dedup();
        estimates.close(&mut init, mdp, model.secret, &secret_letters);
        let initial_estimate = estimates.intern(init, &sdfa.accepting);
        let mut atoms: Vec<(&'a str, Vec<bool>)> = Vec::new();
        model.checked.task.for_each_atom(&mut |a, _| {
            let id = mdp.ap_index(a);
            let holds = (0..mdp.n_states() as u32)
                .map(|s| id.is_some_and(|id| mdp.label(s).binary_search(&id).is_ok()))
                .collect();
            atoms.push((a, holds));
        });
        Ok(Simulator {
            model,
            task_letters: model.task.letters(mdp),
            secret_letters,
            succs,
            init_cum,
            product_index,
            estimates,
            initial_estimate,
            atoms,
            progress: None,
            progress_label: String::new(),
        })
    }

    /// Tells `progress` how many runs are done, every few thousand runs (the hook of
    /// [`crate::progress::hook`]: a spinner on a terminal).
    pub fn with_progress(self, progress: Option<Progress>) -> Self {
        Simulator { progress, ..self }
    }

    /// Reports `done` of `runs` runs to the progress hook.
    fn tick(&self, done: u64, runs: u64) {
        if let Some(p) = &self.progress {
            let what = if self.progress_label.is_empty() { "" } else { " " };
            p.tell(&format!(
                "simulating{what}{}: {} of {} runs",
                self.progress_label,
                crate::limit::group(done),
                crate::limit::group(runs)
            ));
        }
    }

    /// Distinct observer estimates met so far by serial runs (parallel runs work on
    /// copies of the cache).
    pub fn estimate_sets(&self) -> usize {
        self.estimates.sets.len()
    }

    /// Lays the policy `dist[v] = [(product choice, probability)]` out for the loop.
    fn table(&self, dist: &[Vec<(u32, f64)>]) -> Result<Table, String> {
        let (mdp, p) = (self.model.mdp, self.model.product);
        let mut start = Vec::with_capacity(p.n_states() + 1);
        let mut acts: Vec<Act> = Vec::new();
        let mut memo_len = 0usize;
        start.push(0u32);
        for (v, d) in dist.iter().enumerate().take(p.n_states()) {
            let s = p.states[v].mdp;
            let mut cum = 0.0;
            for &(c, pr) in d {
                // At ⊤ the only action is `start`, which samples `mu0`.
                if pr <= 0.0 || s == TOP {
                    continue;
                }
                let a = p.choice_action[c as usize];
                let row = if a == STOP {
                    STOP
                } else {
                    match mdp.rows(s).find(|&r| mdp.row_action[r] == a) {
                        Some(r) => r as u32,
                        None => {
                            return Err(format!(
                                "the policy picks an action at product state {v} that its MDP state does not enable"
                            ));
                        }
                    }
                };
                cum += pr;
                let range = if row == STOP { 0..0 } else { mdp.succs(row as usize) };
                acts.push(Act { cum, row, first: range.start as u32, len: range.len() as u32, memo: memo_len as u32 });
                memo_len += range.len();
            }
            start.push(acts.len() as u32);
        }
        start.resize(p.n_states() + 1, acts.len() as u32);
        Ok(Table { start, acts, memo_len })
    }

    /// Simulates `runs` runs of the policy `dist[v] = [(product choice, probability)]`
    /// from `seed`, calling `visit` after each run, in order. Fails if a run reaches a
    /// product state where the policy gives no action, or does not stop within
    /// [`MAX_STEPS`] moves.
    pub fn run(
        &mut self,
        dist: &[Vec<(u32, f64)>],
        runs: u64,
        seed: u64,
        mut visit: impl FnMut(&Run),
    ) -> Result<Outcome, String> {
        let table = self.table(dist)?;
        let mut memo = vec![u32::MAX; table.memo_len];
        let mut est = std::mem::take(&mut self.estimates);
        let mut out = Outcome::default();
        let mut res = Ok(());
        for b in 0..runs.div_ceil(BLOCK) {
            let n = BLOCK.min(runs - b * BLOCK);
            res = self.run_block(&table, &mut memo, &mut est, n, block_seed(seed, b), &mut out, &mut visit);
            if res.is_err() {
                break;
            }
            if b % PROGRESS_BLOCKS == 0 {
                self.tick(b * BLOCK + n, runs);
            }
        }
        self.estimates = est;
        res.map(|()| out)
    }

    /// [`Simulator::run`] without a visitor, on up to `threads` threads (0: as many as
    /// the machine has). The result is the same as [`Simulator::run`]'s, whatever the
    /// number of threads.
    pub fn run_parallel(
        &mut self,
        dist: &[Vec<(u32, f64)>],
        runs: u64,
        seed: u64,
        threads: usize,
    ) -> Result<Outcome, String> {
        let blocks = runs.div_ceil(BLOCK);
        let threads = match threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            t => t,
        }
        .min(blocks as usize)
        .max(1);
        if threads == 1 {
            return self.run(dist, runs, seed, |_| {});
        }
        let table = self.table(dist)?;
        let me = &*self;
        let next = std::sync::atomic::AtomicU64::new(0);
        let done = std::sync::atomic::AtomicU64::new(0);
        // Each thread takes blocks in increasing order and stops at its first error; the
        // error of the lowest block is reported, as a serial run would.
        let results: Vec<(Outcome, Option<(u64, String)>)> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..threads)
                .map(|_| {
                    let (table, next, done) = (&table, &next, &done);
                    scope.spawn(move || {
                        let mut memo = vec![u32::MAX; table.memo_len];
                        let mut est = me.estimates.clone();
                        let mut out = Outcome::default();
                        loop {
                            let b = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                            if b >= blocks {
                                return (out, None);
                            }
                            let n = BLOCK.min(runs - b * BLOCK);
                            let mut block = Outcome::default();
                            let seed = block_seed(seed, b);
                            if let Err(e) = me.run_block(table, &mut memo, &mut est, n, seed, &mut block, &mut |_| {}) {
                                return (out, Some((b, e)));
                            }
                            out.add(&block);
                            let d = done.fetch_add(n, std::sync::atomic::Ordering::Relaxed) + n;
                            if b % PROGRESS_BLOCKS == 0 {
                                me.tick(d, runs);
                            }
                        }
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))).collect()
        });
        if let Some((_, e)) = results.iter().filter_map(|r| r.1.as_ref()).min_by_key(|e| e.0) {
            return Err(e.clone());
        }
        let mut out = Outcome::default();
        for r in &results {
            out.add(&r.0);
        }
        Ok(out)
    }

    /// `n` runs from one random stream, added to `out`.
    #[allow(clippy::too_many_arguments)]
    fn run_block(
        &self,
        table: &Table,
        memo: &mut [u32],
        estimates: &mut Estimates,
        n: u64,
        seed: u64,
        out: &mut Outcome,
        visit: &mut dyn FnMut(&Run),
    ) -> Result<(), String> {
        let m = self.model;
        let (mdp, p) = (m.mdp, m.product);
        let (tdfa, sdfa, odfa) = (&m.task.dfa, &m.secret.dfa, &m.opaque.dfa);
        let (start_letter, end_letter) = (m.opaque.start_letter(), m.opaque.end_letter());
        let (start, pol) = (&table.start, &table.acts);
        let mut rng = Rng::new(seed);
        let mut states: Vec<u32> = Vec::new();
        let mut word: Vec<u32> = Vec::new();
        let mut moves: Vec<(u32, u32)> = Vec::new();
        let nq = estimates.n_secret;
        // No observation symbol is `u32::MAX`: without silent moves this never matches.
        let silent_symbol = mdp.silent.unwrap_or(u32::MAX);
        let lookup = |s: u32, qt: u32, qo: u32| {
            self.product_index.get(&ProductState { mdp: s, task: qt, opaque: qo }).copied().ok_or_else(|| {
                format!(
                    "the run reached ({}, {qt}, {qo}), which is not a state of the product MDP",
                    mdp.state_names[s as usize]
                )
            })
        };
        for _ in 0..n {
            states.clear();
            word.clear();
            moves.clear();
            let mut s = mdp.initial[rng.pick(&self.init_cum)].0;
            let mut qt = tdfa.next(tdfa.initial, self.task_letters[s as usize]);
            let mut qo = odfa.next(odfa.initial, start_letter);
            let mut qs = sdfa.next(sdfa.initial, self.secret_letters[s as usize]);
            let mut est = self.initial_estimate;
            states.push(s);
            word.push(start_letter);
            let mut steps = 0u64;
            let mut v = lookup(s, qt, qo)?;
            loop {
                let (a, b) = (start[v as usize] as usize, start[v as usize + 1] as usize);
                if a == b {
                    return Err(format!(
                        "the policy reaches product state {v} ({}, {qt}, {qo}) but gives no action there",
                        mdp.state_names[s as usize]
                    ));
                }
                steps += 1;
                let act = pol[a + rng.pick_by(&pol[a..b], |x| x.cum)];
                if act.row == STOP {
                    break;
                }
                if steps > MAX_STEPS {
                    return Err(format!(
                        "a run did not stop within {MAX_STEPS} moves: the policy does not stop with probability 1"
                    ));
                }
                let row = &self.succs[act.first as usize..(act.first + act.len) as usize];
                let j = rng.pick_by(row, |x| x.cum);
                let Succ { target: s2, obs: o, .. } = row[j];
                qs = sdfa.next(qs, self.secret_letters[s2 as usize]);
                let silent = o == silent_symbol;
                if !silent {
                    est = estimates.step(est, o, mdp, m.secret, &self.secret_letters);
                }
                // The product state: the task DFA reads L(s'), the opaque DFA reads obs
                // (memoized per policy action and successor entry).
                let slot = &mut memo[act.memo as usize + j];
                if *slot == u32::MAX {
                    let qt2 = tdfa.next(qt, self.task_letters[s2 as usize]);
                    let qo2 = odfa.next(qo, o);
                    *slot = lookup(s2, qt2, qo2)?;
                }
                v = *slot;
                let st = p.states[v as usize];
                (s, qt, qo) = (s2, st.task, st.opaque);
                states.push(s);
                moves.push((act.row, act.first + j as u32));
                if !silent {
                    word.push(o);
                }
            }
            word.push(end_letter);
            let atoms = &self.atoms;
            let trace = &states;
            let holds = |i: usize, a: &str| {
                let hit = atoms.iter().find(|x| std::ptr::eq(x.0, a)).or_else(|| atoms.iter().find(|x| x.0 == a));
                hit.is_some_and(|x| x.1[trace[i] as usize])
            };
            let task = crate::ltlf::eval::satisfies(&m.checked.task, states.len(), &holds);
            let opaque = estimates.opaque_at_end[est as usize];
            let secret = sdfa.accepting[qs as usize];
            let dfa_opaque = odfa.accepting[odfa.next(qo, end_letter) as usize];
            let dfa_task = tdfa.accepting[qt as usize];
            if estimates.sets[est as usize].binary_search(&(s * nq + qs)).is_err() {
                out.estimate_misses += 1;
            }
            out.runs += 1;
            out.steps += steps;
            out.opaque += opaque as u64;
            out.task += task as u64;
            out.secret += secret as u64;
            out.opacity_mismatches += (opaque != dfa_opaque) as u64;
            out.task_mismatches += (task != dfa_task) as u64;
            visit(&Run { states: &states, moves: &moves, word: &word, opaque, task, secret, dfa_opaque, dfa_task });
        }
        Ok(())
    }
}

// ------------------------------------------------------------------------- statistics

/// The normal quantile of 0.975.
const Z95: f64 = 1.959_963_984_540_054;
/// How many standard errors make a disagreement.
pub const SIGMAS: f64 = 4.0;
/// Differences this small are never disagreements (the verification tolerance).
const SLACK: f64 = 1e-6;

/// A count of successes in a number of runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Proportion {
    pub count: u64,
    pub runs: u64,
}

impl Proportion {
    pub fn value(self) -> f64 {
        if self.runs == 0 { 0.0 } else { self.count as f64 / self.runs as f64 }
    }
    /// The Wilson score interval at 95%.
    pub fn ci95(self) -> (f64, f64) {
        if self.runs == 0 {
            return (0.0, 1.0);
        }
        let n = self.runs as f64;
        let p = self.value();
        let z2 = Z95 * Z95;
        let denom = 1.0 + z2 / n;
        let centre = (p + z2 / (2.0 * n)) / denom;
        let half = Z95 / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
        ((centre - half).max(0.0), (centre + half).min(1.0))
    }
    /// The standard error of the frequency if `expected` is the true probability.
    pub fn standard_error(self, expected: f64) -> f64 {
        let e = expected.clamp(0.0, 1.0);
        (e * (1.0 - e) / self.runs.max(1) as f64).sqrt()
    }
    /// `|frequency − expected|` in standard errors (infinite when the expected value is
    /// 0 or 1 and the frequency differs).
    pub fn sigmas(self, expected: f64) -> f64 {
        let d = (self.value() - expected).abs();
        if d <= SLACK {
            return 0.0;
        }
        let se = self.standard_error(expected);
        if se == 0.0 { f64::INFINITY } else { d / se }
    }
    /// A difference beyond [`SIGMAS`] standard errors (and beyond the 1e-6 tolerance).
    pub fn disagrees(self, expected: f64) -> bool {
        (self.value() - expected).abs() > SIGMAS * self.standard_error(expected) + SLACK
    }
}

/// One threshold's simulation beside the LP's values.
#[derive(Clone, Debug)]
pub struct Report {
    pub threshold: f64,
    pub objective: Objective,
    /// `PH` (opacity) or `PT` (transparency) of the LP's policy.
    pub lp_value: f64,
    pub lp_task_probability: f64,
    /// Runs judged opaque (opacity) or transparent (transparency).
    pub value: Proportion,
    pub task: Proportion,
    pub outcome: Outcome,
    pub seed: u64,
    /// What the simulation is compared with: `LP` (the compiled policy's values) or
    /// `exact` (a policy file's exact evaluation).
    pub reference: &'static str,
    /// The threshold as the user wrote it, where known.
    pub label: Option<String>,
}

impl Report {
    /// The problems found: a disagreement with the LP beyond [`SIGMAS`] standard errors,
    /// or a run where the independent judges and the automata disagree.
    pub fn disagreements(&self) -> Vec<Diagnostic> {
        let mut d = Vec::new();
        let t = self.label.clone().unwrap_or_else(|| output::threshold_text(self.threshold));
        let name = match self.objective {
            Objective::Opacity => "opacity PH",
            Objective::Transparency => "transparency PT",
        };
        let runs = self.outcome.runs;
        let seed = self.seed;
        for (what, prop, lp) in
            [(name, self.value, self.lp_value), ("task probability", self.task, self.lp_task_probability)]
        {
            if prop.disagrees(lp) {
                let (lo, hi) = prop.ci95();
                d.push(
                    Diagnostic::error(
                        Code::Simulation,
                        format!(
                            "threshold {t}: the simulated {what} {:.6} (95% CI [{lo:.6}, {hi:.6}]) differs from the {} value {lp:.6} by {:.1} standard errors ({runs} runs, seed {seed})",
                            prop.value(),
                            self.reference,
                            prop.sigmas(lp)
                        ),
                    )
                    .help("beyond 4 standard errors this is a bug, not bad luck; please report it with the scenario, the seed and the number of runs"),
                );
            }
        }
        let o = &self.outcome;
        for (n, what) in [
            (o.opacity_mismatches, "the observer's estimate and the opaque-observation DFA"),
            (o.task_mismatches, "the direct LTLf evaluation of the task and the task DFA"),
            (o.estimate_misses, "the run's own state and the observer's estimate (the estimate lost the true state)"),
        ] {
            if n > 0 {
                d.push(
                    Diagnostic::error(
                        Code::Simulation,
                        format!("threshold {t}: {what} disagree on {n} of {runs} runs (seed {seed})"),
                    )
                    .help("the automata do not match the semantics; please report this with the scenario"),
                );
            }
        }
        d
    }
}

/// Simulates the policy of `compiled.results[index]` for `runs` runs from `seed`.
pub fn simulate(compiled: &Compiled, index: usize, runs: u64, seed: u64) -> Result<Report, String> {
    let mut sim = Simulator::new(Model::of_compiled(compiled))?;
    simulate_with(&mut sim, compiled, index, runs, seed)
}

/// Simulates every threshold's policy, each from the same `seed` (so a threshold's row
/// does not depend on which other thresholds are simulated).
pub fn simulate_all(compiled: &Compiled, runs: u64, seed: u64) -> Result<Vec<Report>, String> {
    simulate_all_with(compiled, runs, seed, None)
}

/// [`simulate_all`], telling `progress` how far it is.
pub fn simulate_all_with(
    compiled: &Compiled,
    runs: u64,
    seed: u64,
    progress: Option<Progress>,
) -> Result<Vec<Report>, String> {
    let mut sim = Simulator::new(Model::of_compiled(compiled))?.with_progress(progress);
    let n = compiled.results.len();
    (0..n)
        .map(|i| {
            if n > 1 {
                sim.progress_label = format!("policy {} of {n}", i + 1);
            }
            simulate_with(&mut sim, compiled, i, runs, seed)
        })
        .collect()
}

/// [`simulate`] reusing a simulator (and its estimate cache) across thresholds.
pub fn simulate_with(
    sim: &mut Simulator,
    compiled: &Compiled,
    index: usize,
    runs: u64,
    seed: u64,
) -> Result<Report, String> {
    let r = compiled.results.get(index).ok_or_else(|| format!("no result {index}"))?;
    let dist = r.policy.distributions(compiled.product.n_states());
    let outcome = sim.run_parallel(&dist, runs, seed, 0)?;
    let value = match compiled.objective {
        Objective::Opacity => outcome.opaque,
        Objective::Transparency => runs - outcome.opaque,
    };
    Ok(Report {
        threshold: r.threshold,
        objective: compiled.objective,
        lp_value: r.value,
        lp_task_probability: r.task_probability,
        value: Proportion { count: value, runs },
        task: Proportion { count: outcome.task, runs },
        outcome,
        seed,
        reference: "LP",
        label: None,
    })
}

/// Simulates a policy read from a file (`opq simulate --policy`) beside its exact
/// evaluation ([`crate::policy::evaluate::evaluate`]); a policy without a threshold has
/// `threshold` NaN.
pub fn simulate_loaded(
    sim: &mut Simulator,
    product: &ProductMdp,
    objective: Objective,
    policy: &load::LoadedPolicy,
    runs: u64,
    seed: u64,
) -> Result<Report, String> {
    let exact = crate::policy::evaluate::evaluate(product, &policy.dist)?;
    let outcome = sim.run_parallel(&policy.dist.dense(product.n_states())?, runs, seed, 0)?;
    let (value, exact_value) = match objective {
        Objective::Opacity => (outcome.opaque, exact.opacity),
        Objective::Transparency => (runs - outcome.opaque, exact.transparency),
    };
    Ok(Report {
        threshold: policy.threshold.unwrap_or(f64::NAN),
        objective,
        lp_value: exact_value,
        lp_task_probability: exact.task_probability,
        value: Proportion { count: value, runs },
        task: Proportion { count: outcome.task, runs },
        outcome,
        seed,
        reference: "exact",
        label: policy.threshold_text.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_generator_is_fixed_bit_for_bit() {
        // Golden values: any change here changes every simulation on every machine.
        let mut r = Rng::new(1);
        let got: Vec<u64> = (0..4).map(|_| r.next_u64()).collect();
        let mut again = Rng::new(1);
        assert_eq!(got, (0..4).map(|_| again.next_u64()).collect::<Vec<_>>());
        assert_eq!(got, GOLDEN);
        assert_ne!(Rng::new(1), Rng::new(2));
    }

    /// The first outputs for seed 1, also computed by an independent Python transcription
    /// of SplitMix64 and xoshiro256** with arbitrary-precision integers masked to 64 bits.
    const GOLDEN: [u64; 4] = [12966619160104079557, 9600361134598540522, 10590380919521690900, 7218738570589545383];

    #[test]
    fn uniform_numbers_look_uniform_and_pick_follows_weights() {
        let mut r = Rng::new(7);
        let n = 200_000;
        let mean: f64 = (0..n).map(|_| r.next_f64()).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
        let cum = cumulative([0.0, 0.25, 0.0, 0.75]);
        let mut counts = [0u32; 4];
        for _ in 0..n {
            counts[r.pick(&cum)] += 1;
        }
        assert_eq!(counts[0], 0);
        assert_eq!(counts[2], 0);
        let f = counts[1] as f64 / n as f64;
        assert!((f - 0.25).abs() < 0.005, "{f}");
    }

    #[test]
    fn wilson_interval_and_sigmas() {
        let p = Proportion { count: 50, runs: 100 };
        let (lo, hi) = p.ci95();
        assert!((lo - 0.4038).abs() < 1e-3 && (hi - 0.5962).abs() < 1e-3, "{lo} {hi}");
        assert!(!p.disagrees(0.5));
        assert!(!p.disagrees(0.32)); // 3.86 standard errors
        assert!(p.disagrees(0.3)); // 4.36
        assert!(Proportion { count: 99, runs: 100 }.disagrees(1.0));
        assert!(!Proportion { count: 100, runs: 100 }.disagrees(1.0));
        let zero = Proportion { count: 0, runs: 10 };
        assert_eq!(zero.ci95().0, 0.0);
    }
}
