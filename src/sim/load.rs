//! Reading a policy file (the JSON that `opq compile --format json` writes) back onto a
//! scenario's product MDP, for `opq evaluate --policy`.
//!
//! Rows are matched by `(mdp_state, task_state, opaque_state)` and actions by name. A
//! file that does not fit the scenario gets `opq::policy` diagnostics, never a panic:
//! malformed JSON (with its line and column), an unknown state or action, an action not
//! enabled at its state, probabilities outside [0, 1] or not summing to 1 (within 1e-6),
//! a state given twice, and a state the policy reaches but does not cover.

use super::Model;
use crate::diag::{Code, Diagnostic, Span, suggest};
use crate::product::{ProductMdp, START, STOP, TOP};
use serde::Deserialize;
use serde::de::{MapAccess, Visitor};
use std::collections::HashMap;

/// Probabilities of a row must sum to 1 within this.
pub const SUM_TOLERANCE: f64 = 1e-6;

/// One policy of the file, mapped to product states and choices.
#[derive(Clone, Debug)]
pub struct LoadedPolicy {
    pub threshold: Option<f64>,
    /// The values the file says the policy has (`value`, `task_probability`), if any.
    pub recorded_value: Option<f64>,
    pub recorded_task_probability: Option<f64>,
    /// `dist[v] = [(choice, probability)]`, as `policy::evaluate::evaluate` takes it.
    pub dist: Vec<Vec<(u32, f64)>>,
}

#[derive(Clone, Debug)]
pub struct PolicyFile {
    pub scenario: Option<String>,
    pub objective: Option<String>,
    pub policies: Vec<LoadedPolicy>,
}

#[derive(Deserialize)]
struct FileJson {
    #[serde(default)]
    scenario: Option<String>,
    #[serde(default)]
    objective: Option<String>,
    results: Vec<ResultJson>,
}

#[derive(Deserialize)]
struct ResultJson {
    #[serde(default)]
    threshold: Option<f64>,
    #[serde(default)]
    value: Option<f64>,
    #[serde(default)]
    task_probability: Option<f64>,
    policy: Vec<RowJson>,
}

#[derive(Deserialize)]
struct RowJson {
    mdp_state: String,
    task_state: u32,
    opaque_state: u32,
    actions: Entries,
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
    if file.results.is_empty() {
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
    let product_id: HashMap<_, u32> = p.states.iter().enumerate().map(|(i, &v)| (v, i as u32)).collect();
    let start_name = m.checked.start_name.as_str();
    let stop_name = m.checked.stop_name.as_str();
    let describe = |v: u32| {
        let st = p.states[v as usize];
        let name = if st.mdp == TOP { start_name } else { mdp.state_names[st.mdp as usize].as_str() };
        format!("({name}, {}, {})", st.task, st.opaque)
    };

    let mut errors = Vec::new();
    let mut policies = Vec::new();
    let many = file.results.len() > 1;
    for (ri, res) in file.results.iter().enumerate() {
        let which = match (many, res.threshold) {
            (_, Some(t)) => format!("threshold {}", crate::check::fmt_num(t)),
            (true, None) => format!("result {}", ri + 1),
            (false, None) => "the policy".into(),
        };
        let mut dist: Vec<Vec<(u32, f64)>> = vec![Vec::new(); p.n_states()];
        let mut given = vec![false; p.n_states()];
        let errors_before = errors.len();
        for (ji, row) in res.policy.iter().enumerate() {
            let at = format!("{which}, row {} `{}`", ji + 1, row.mdp_state);
            let s = if row.mdp_state == start_name {
                TOP
            } else if let Some(&s) = state_id.get(row.mdp_state.as_str()) {
                s
            } else {
                let mut d = policy_error(format!("{at}: unknown state `{}`", row.mdp_state));
                d = match suggest(&row.mdp_state, mdp.state_names.iter().map(String::as_str)) {
                    Some(c) => d.help(format!("did you mean `{c}`?")),
                    None => d.help("the states are those of the scenario (and its start state)"),
                };
                errors.push(d);
                continue;
            };
            let key = crate::product::ProductState { mdp: s, task: row.task_state, opaque: row.opaque_state };
            let Some(&v) = product_id.get(&key) else {
                errors.push(
                    policy_error(format!(
                        "{at}: ({}, {}, {}) is not a reachable state of the product MDP",
                        row.mdp_state, row.task_state, row.opaque_state
                    ))
                    .help("the task and opaque state numbers must be those `opq compile` printed for this scenario"),
                );
                continue;
            };
            if std::mem::replace(&mut given[v as usize], true) {
                errors.push(policy_error(format!("{at}: the state {} is given twice", describe(v))));
                continue;
            }
            let mut acts: Vec<(u32, f64)> = Vec::new();
            let mut ok = true;
            for (name, pr) in &row.actions.0 {
                if !pr.is_finite() || *pr < 0.0 || *pr > 1.0 + SUM_TOLERANCE {
                    errors.push(policy_error(format!(
                        "{at}: action `{name}` has probability {pr}, which is not in [0, 1]"
                    )));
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
                    let mut d = policy_error(format!("{at}: unknown action `{name}`"));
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
                            .help(format!("enabled there: {}", enabled.join(", "))),
                    );
                    ok = false;
                    continue;
                };
                if acts.iter().any(|x| x.0 == c as u32) {
                    errors.push(policy_error(format!("{at}: action `{name}` is given twice")));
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
                    .help("each row's action probabilities must sum to 1 (within 1e-6)"),
                );
                continue;
            }
            acts.retain(|x| x.1 > 0.0);
            acts.iter_mut().for_each(|x| x.1 /= sum);
            acts.sort_by_key(|x| x.0);
            dist[v as usize] = acts;
        }
        // The start state has a single choice: a file may leave it out.
        let v0 = ProductMdp::INITIAL as usize;
        if dist[v0].is_empty() && !given[v0] {
            dist[v0] = p.choices(ProductMdp::INITIAL).map(|c| (c as u32, 1.0)).collect();
        }
        if errors.len() == errors_before {
            // Every state the policy reaches must be covered.
            let mut seen = vec![false; p.n_states()];
            let mut stack = vec![ProductMdp::INITIAL];
            seen[v0] = true;
            let mut uncovered = Vec::new();
            while let Some(v) = stack.pop() {
                if dist[v as usize].is_empty() {
                    uncovered.push(v);
                    continue;
                }
                for &(c, _) in &dist[v as usize] {
                    for e in p.succs(c as usize) {
                        let t = p.succ_target[e];
                        if p.succ_prob[e] > 0.0 && !std::mem::replace(&mut seen[t as usize], true) {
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
        policies.push(LoadedPolicy {
            threshold: res.threshold,
            recorded_value: res.value,
            recorded_task_probability: res.task_probability,
            dist,
        });
    }
    if errors.is_empty() {
        Ok((PolicyFile { scenario: file.scenario, objective: file.objective, policies }, warnings))
    } else {
        errors.truncate(50);
        Err(errors)
    }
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
