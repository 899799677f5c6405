//! Stage 3: lowering a checked scenario to an explicit MDP with an observation function
//! (semantics.md §1, §3, §4). Gridworlds and explicit scenarios meet here: every later
//! stage sees only [`Mdp`].

mod explicit;
mod grid;

use crate::check::{Checked, ModelSpec};

/// A finite MDP `M` with labels and the observer's transition-observation function.
///
/// Transitions are stored in CSR form: state `s` owns rows `row_start[s]..row_start[s+1]`
/// (one per enabled action other than `stop`), and row `r` owns successor entries
/// `succ_start[r]..succ_start[r+1]`, each with a target, a probability and the
/// observation `obs(s, a, s')`. The start state `⊤`, the stop state `⊥` and the `stop`
/// action are not stored: later stages add them as semantics.md §1 says.
#[derive(Clone, Debug, Default)]
pub struct Mdp {
    pub state_names: Vec<String>,
    pub action_names: Vec<String>,
    /// `mu0`: initial states with positive probability.
    pub initial: Vec<(u32, f64)>,
    pub row_start: Vec<u32>,
    pub row_action: Vec<u32>,
    pub succ_start: Vec<u32>,
    pub succ_target: Vec<u32>,
    pub succ_prob: Vec<f64>,
    pub succ_obs: Vec<u32>,
    /// Atomic propositions and, per state, the sorted ids of those that hold there.
    pub ap_names: Vec<String>,
    pub label_start: Vec<u32>,
    pub label_aps: Vec<u32>,
    /// Display names of the observation symbols (`obs` values).
    pub obs_names: Vec<String>,
    /// The observation symbol of a move that emits nothing (an ε-output of `A_o`,
    /// semantics.md §3b), when some move does; `None` for every `clock` scenario without
    /// silent classes. It is an ordinary symbol id, named [`SILENT_NAME`], that every
    /// later stage must erase from observation words.
    pub silent: Option<u32>,
    /// Whether some observation is noisy (semantics.md §3c): a row may then hold one
    /// target several times, once per symbol that entering it may emit, with the
    /// probability `P(s' | s, a) · E(o | s')`. Without noise every row's targets are
    /// distinct and each move has one symbol.
    pub noisy: bool,
    /// One line per noisy sensor, camera or state, for legends and exports
    /// (`s1: miss 0.1, false 0.02`).
    pub noise_notes: Vec<String>,
}

/// The display name of the silent observation symbol.
pub const SILENT_NAME: &str = "ε";

/// What lowering passes to [`MdpBuilder::row`] for a move that emits nothing; `finish`
/// turns it into the dense id [`Mdp::silent`].
pub(crate) const SILENT: u32 = u32::MAX;

impl Mdp {
    pub fn n_states(&self) -> usize {
        self.state_names.len()
    }
    pub fn n_obs(&self) -> u32 {
        self.obs_names.len() as u32
    }
    /// Row ids of state `s`.
    pub fn rows(&self, s: u32) -> std::ops::Range<usize> {
        self.row_start[s as usize] as usize..self.row_start[s as usize + 1] as usize
    }
    /// Successor entry ids of row `r`.
    pub fn succs(&self, r: usize) -> std::ops::Range<usize> {
        self.succ_start[r] as usize..self.succ_start[r + 1] as usize
    }
    pub fn label(&self, s: u32) -> &[u32] {
        &self.label_aps[self.label_start[s as usize] as usize..self.label_start[s as usize + 1] as usize]
    }
    pub fn ap_index(&self, name: &str) -> Option<u32> {
        self.ap_names.iter().position(|a| a == name).map(|i| i as u32)
    }
    pub fn n_transitions(&self) -> usize {
        self.succ_target.len()
    }
    /// Whether successor entry `e` emits nothing.
    #[inline]
    pub fn is_silent(&self, e: usize) -> bool {
        self.silent == Some(self.succ_obs[e])
    }
}

/// Accumulates an [`Mdp`] state by state, in CSR order.
#[derive(Default)]
pub(crate) struct MdpBuilder {
    mdp: Mdp,
    labels_done: usize,
}

impl MdpBuilder {
    pub fn new(action_names: Vec<String>, ap_names: Vec<String>) -> Self {
        let mut mdp = Mdp { action_names, ap_names, ..Mdp::default() };
        mdp.row_start.push(0);
        mdp.succ_start.push(0);
        mdp.label_start.push(0);
        MdpBuilder { mdp, labels_done: 0 }
    }
    /// Adds a row of the current state. Successor entries must be distinct pairs of
    /// target and observation; a target appears several times only under noise.
    pub fn row(&mut self, action: u32, succs: impl IntoIterator<Item = (u32, f64, u32)>) {
        for (t, p, o) in succs {
            self.mdp.succ_target.push(t);
            self.mdp.succ_prob.push(p);
            self.mdp.succ_obs.push(o);
        }
        self.mdp.succ_start.push(self.mdp.succ_target.len() as u32);
        self.mdp.row_action.push(action);
    }
    /// Closes the current state.
    pub fn end_state(&mut self, name: String, label: impl IntoIterator<Item = u32>) {
        self.mdp.state_names.push(name);
        self.mdp.row_start.push(self.mdp.row_action.len() as u32);
        let start = self.mdp.label_aps.len();
        self.mdp.label_aps.extend(label);
        self.mdp.label_aps[start..].sort_unstable();
        self.mdp.label_start.push(self.mdp.label_aps.len() as u32);
        self.labels_done += 1;
    }
    pub fn finish(mut self, initial: Vec<(u32, f64)>, mut obs_names: Vec<String>) -> Mdp {
        self.mdp.initial = initial;
        if self.mdp.succ_obs.contains(&SILENT) {
            let eps = obs_names.len() as u32;
            obs_names.push(SILENT_NAME.to_string());
            self.mdp.succ_obs.iter_mut().filter(|o| **o == SILENT).for_each(|o| *o = eps);
            self.mdp.silent = Some(eps);
        }
        self.mdp.obs_names = obs_names;
        self.mdp
    }
}

/// Lowers the model part of a checked scenario.
pub fn lower(checked: &Checked) -> Mdp {
    let mut m = match &checked.model {
        ModelSpec::Explicit(e) => explicit::lower(e, checked.observer),
        ModelSpec::Grid(g) => grid::lower(g, checked.observer),
    };
    m.noise_notes = noise_notes(&checked.model);
    m.noisy = !m.noise_notes.is_empty();
    m
}

/// A noisy sensor, drone camera or state of a scenario (semantics.md §3c), as the JSON,
/// the library and the legends state it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum NoiseSource {
    /// A static sensor of a gridworld: where it covers the robot it reads as if it did
    /// not with probability `miss`; a binary sensor reads `on` where it does not cover
    /// the robot with probability `false_alarm` (0 for a precise sensor).
    Sensor { name: String, miss: f64, false_alarm: f64 },
    /// The camera of drone `name`: it misses the robot it covers with probability
    /// `miss`; `false_alarm` is 0 (a camera never reports a cell the robot is not in).
    Drone { name: String, miss: f64, false_alarm: f64 },
    /// A state of an explicit scenario and `E(· | s)`: the classes entering it may emit,
    /// its own first, with their probabilities (positive, summing to 1).
    State { name: String, emits: Vec<Emission> },
}

/// One observation class a noisy state may emit.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Emission {
    /// The class's name (`[b c]`: its states in brackets).
    pub class: String,
    /// The states of the class, in the order of `states`.
    pub states: Vec<String>,
    /// The class is declared `silent`: emitting it emits nothing.
    pub silent: bool,
    pub probability: f64,
}

impl NoiseSource {
    /// One line for legends, exports and tables (`s1: miss 0.1, false 0.02`).
    pub fn note(&self) -> String {
        use crate::check::fmt_num;
        match self {
            NoiseSource::Sensor { name, miss, false_alarm } | NoiseSource::Drone { name, miss, false_alarm } => {
                let mut parts = Vec::new();
                if *miss > 0.0 {
                    parts.push(format!("miss {}", fmt_num(*miss)));
                }
                if *false_alarm > 0.0 {
                    parts.push(format!("false {}", fmt_num(*false_alarm)));
                }
                let camera = if matches!(self, NoiseSource::Drone { .. }) { " camera" } else { "" };
                format!("{name}{camera}: {}", parts.join(", "))
            }
            NoiseSource::State { name, emits } => {
                let parts: Vec<String> =
                    emits.iter().map(|e| format!("{} {}", e.class, fmt_num(e.probability))).collect();
                format!("{name}: {}", parts.join(", "))
            }
        }
    }
}

/// Every noisy sensor and camera (gridworlds: sensors, then drones, as declared) or state
/// (explicit scenarios, in the order of `states`); empty for an exact scenario.
pub fn noise_sources(model: &ModelSpec) -> Vec<NoiseSource> {
    match model {
        ModelSpec::Grid(g) => {
            let sensors = g.sensors.iter().filter(|s| s.is_noisy()).map(|s| NoiseSource::Sensor {
                name: s.name.clone(),
                miss: s.miss,
                false_alarm: s.false_alarm,
            });
            let drones = g.drones.iter().filter(|d| d.miss > 0.0).map(|d| NoiseSource::Drone {
                name: d.name.clone(),
                miss: d.miss,
                false_alarm: 0.0,
            });
            sensors.chain(drones).collect()
        }
        ModelSpec::Explicit(e) => {
            let members = |c: u32| -> Vec<String> {
                (0..e.states.len()).filter(|&s| e.class_of[s] == c).map(|s| e.states[s].clone()).collect()
            };
            e.noise
                .iter()
                .enumerate()
                .filter(|(_, n)| !n.is_empty())
                .map(|(s, n)| NoiseSource::State {
                    name: e.states[s].clone(),
                    emits: n
                        .iter()
                        .map(|&(c, q)| Emission {
                            class: e.class_names[c as usize].clone(),
                            states: members(c),
                            silent: e.class_silent[c as usize],
                            probability: q,
                        })
                        .collect(),
                })
                .collect()
        }
    }
}

/// One line per noisy sensor, camera (gridworlds) or state (explicit scenarios).
pub fn noise_notes(model: &ModelSpec) -> Vec<String> {
    noise_sources(model).iter().map(NoiseSource::note).collect()
}

/// An upper bound on the states [`lower`] builds, computed before building: an explicit
/// scenario's states, or a grid's open cells times each drone's `2 × route length`
/// positions and headings (only the reachable ones are built).
pub fn estimate_states(checked: &Checked) -> u64 {
    match &checked.model {
        ModelSpec::Explicit(e) => e.states.len() as u64,
        ModelSpec::Grid(g) => {
            let open = g.wall.iter().filter(|&&w| !w).count() as u64;
            g.drones.iter().fold(open, |n, d| {
                let positions = if d.route.len() <= 1 { 1 } else { 2 * d.route.len() as u64 };
                n.saturating_mul(positions)
            })
        }
    }
}
