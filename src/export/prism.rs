//! PRISM's explicit files (the manual's appendix "Explicit Model Files"): `.tra`
//! (`n c m` then `i k j x a`, or `n m` then `i j x` for a DTMC), `.lab`
//! (`0="init" 1="deadlock" ...`, then `i: labels`), `.sta` (`(v1,...)`, then
//! `i:(x1,...)`, integers only), and a property file.
//!
//! For the product: `prism -importtrans product.tra -importlabels product.lab
//! -importstates product.sta -mdp -pf product.props` checks
//! `multi(Pmax=? [ F "opaque" ], P>=ε [ F "task" ])`, opq's problem exactly. `.sta`
//! holds integers only, so the readable names go to `product.names` beside it. Action
//! names are PRISM identifiers: a reserved word gets a trailing `_` (`S` is `S_`).

use super::explicit::{self, ExplicitProduct, OPAQUE, TASK};
use super::{OutFile, num};
use crate::pipeline::{Built, Compiled, ThresholdResult};
use crate::syntax::ast::Objective;
use std::fmt::Write;
use std::sync::Arc;

/// The labels of the product files, after PRISM's two built-in ones.
const LABELS: [&str; 3] = ["task", "opaque", "transparent"];

fn tra_mdp(e: &ExplicitProduct, s: &mut dyn Write) {
    let _ = writeln!(s, "{} {} {}", e.n_states(), e.n_choices(), e.n_transitions());
    for v in 0..e.n_states() {
        for (k, c) in e.choices(v).enumerate() {
            for &(t, p) in e.succ(c) {
                let _ = write!(s, "{v} {k} {t} {}", num(p));
                if let Some(a) = e.action(c) {
                    let _ = write!(s, " {}", super::ident::ident(a));
                }
                let _ = s.write_char('\n');
            }
        }
    }
}

fn lab(e: &ExplicitProduct, s: &mut dyn Write) {
    let _ = s.write_str("0=\"init\" 1=\"deadlock\"");
    for (i, l) in LABELS.iter().enumerate() {
        let _ = write!(s, " {}=\"{l}\"", i + 2);
    }
    let _ = s.write_char('\n');
    for v in 0..e.n_states() {
        let mut ls: Vec<usize> = Vec::new();
        if v == 0 {
            ls.push(0);
        }
        if let Some(o) = e.outcome[v] {
            if o & TASK != 0 {
                ls.push(2);
            }
            ls.push(if o & OPAQUE != 0 { 3 } else { 4 });
        }
        if !ls.is_empty() {
            let _ = writeln!(s, "{v}: {}", ls.iter().map(|l| l.to_string()).collect::<Vec<_>>().join(" "));
        }
    }
}

fn sta(e: &ExplicitProduct, s: &mut dyn Write) {
    let _ = s.write_str("(s,q_task,q_opaque)\n");
    for (v, x) in e.values.iter().enumerate() {
        let _ = writeln!(s, "{v}:({},{},{})", x[0], x[1], x[2]);
    }
}

fn names(e: &ExplicitProduct, s: &mut dyn Write) {
    let _ = s.write_str(
        "# opq: the readable name of each state of the .tra file: (MDP state, task DFA state, opaque DFA state)\n",
    );
    for (v, n) in (0..e.n_states()).map(|v| (v, e.name(v))) {
        let _ = writeln!(s, "{v} {n}");
    }
}

/// `product.tra`, `.lab`, `.sta`, `.names`.
pub fn product_files(b: &Built, stem: &str) -> Vec<OutFile> {
    let e = Arc::new(explicit::build(explicit::View::of_built(b)));
    explicit_files(&e, stem, tra_mdp)
}

/// The `.tra` (written by `tra`), `.lab`, `.sta` and `.names` of `e`, each written as
/// it is made from the one shared copy.
fn explicit_files(
    e: &Arc<ExplicitProduct>,
    stem: &str,
    tra: impl Fn(&ExplicitProduct, &mut dyn Write) + Send + Sync + 'static,
) -> Vec<OutFile> {
    let file = |ext: &str, write: fn(&ExplicitProduct, &mut dyn Write)| {
        let e = Arc::clone(e);
        OutFile::made(format!("{stem}.{ext}"), move |s| write(&e, s))
    };
    let with_tra = {
        let e = Arc::clone(e);
        OutFile::made(format!("{stem}.tra"), move |s| tra(&e, s))
    };
    vec![with_tra, file("lab", lab), file("sta", sta), file("names", names)]
}

/// The property file, one query per threshold. For transparency the query maximizes
/// reaching a transparent stop rather than minimizing `F "opaque"`: the latter would
/// also count policies that never stop, which opq's problem excludes (semantics.md §1),
/// and which can avoid every opaque stop by looping in an end component.
pub fn properties(objective: Objective, thresholds: &[f64], scenario: &str) -> String {
    let goal = match objective {
        Objective::Opacity => "opaque",
        Objective::Transparency => "transparent",
    };
    let mut s = format!(
        "// opq: scenario {scenario}, objective {}: the largest probability of an {goal} play\n// subject to the task's probability, one query per threshold.\n",
        match objective {
            Objective::Opacity => "opacity",
            Objective::Transparency => "transparency",
        }
    );
    for &t in thresholds {
        let _ = writeln!(s, "multi(Pmax=? [ F \"{goal}\" ], P>={} [ F \"task\" ])", num(t));
    }
    s
}

/// The scenario's MDP as explicit files that `model prism` imports back: `model.tra`
/// (choices named by their actions), `model.lab` (every proposition of every state:
/// state names, labels, regions, `alarm`), `model.sta` (one variable, the state's
/// index) and `model.obs`, the observation class of each state.
///
/// The observation of a move is a function of its target state in both kinds of
/// scenarios (semantics.md §3, §4), so a class per state says it all. A state no move
/// enters is never observed; it gets a class of its own. The initial distribution goes
/// to `model.init` (PRISM's `init` label marks its support).
pub fn model_files(b: &Built, stem: &str) -> Option<Vec<OutFile>> {
    let m = &b.mdp;
    let n = m.n_states();
    let class: Vec<u32> = class_of_target(m)?.into_iter().map(|c| c.unwrap_or(u32::MAX)).collect();
    let mut tra = String::new();
    let n_choices = m.row_action.len();
    let _ = writeln!(tra, "{n} {n_choices} {}", m.n_transitions());
    for s in 0..n as u32 {
        for (k, r) in m.rows(s).enumerate() {
            for i in m.succs(r) {
                let _ = writeln!(
                    tra,
                    "{s} {k} {} {} {}",
                    m.succ_target[i],
                    num(m.succ_prob[i]),
                    super::ident::ident(&m.action_names[m.row_action[r] as usize])
                );
            }
        }
    }
    let mut lab = String::from("0=\"init\" 1=\"deadlock\"");
    for (j, a) in m.ap_names.iter().enumerate() {
        let _ = write!(lab, " {}=\"{a}\"", j + 2);
    }
    lab.push('\n');
    for s in 0..n as u32 {
        let mut ls: Vec<String> = Vec::new();
        if m.initial.iter().any(|&(t, _)| t == s) {
            ls.push("0".into());
        }
        ls.extend(m.label(s).iter().map(|&a| (a + 2).to_string()));
        if !ls.is_empty() {
            let _ = writeln!(lab, "{s}: {}", ls.join(" "));
        }
    }
    let mut sta = String::from("(state)\n");
    for s in 0..n {
        let _ = writeln!(sta, "{s}:({s})");
    }
    let mut obs = String::from("# opq: the observation class of each state (state index, class name)\n");
    let mut unseen = 0;
    for s in 0..n {
        let name = if class[s] == u32::MAX {
            unseen += 1;
            format!("unobserved_{unseen}")
        } else {
            format!("c{}", class[s])
        };
        let _ = writeln!(obs, "{s} {name}");
    }
    let mut init = String::from("# opq: the initial distribution (state index, probability)\n");
    for &(s, p) in &m.initial {
        let _ = writeln!(init, "{s} {}", num(p));
    }
    Some(vec![
        OutFile::new(format!("{stem}.tra"), tra),
        OutFile::new(format!("{stem}.lab"), lab),
        OutFile::new(format!("{stem}.sta"), sta),
        OutFile::new(format!("{stem}.obs"), obs),
        OutFile::new(format!("{stem}.init"), init),
    ])
}

/// The observation class of each state, when the observation of every move is that of
/// the state it enters (semantics.md §3, §4; `None` for a state no move enters), or
/// `None` when it is not (an observer that also looks at where the move came from).
pub(crate) fn class_of_target(m: &crate::model::Mdp) -> Option<Vec<Option<u32>>> {
    let mut class: Vec<Option<u32>> = vec![None; m.n_states()];
    for i in 0..m.n_transitions() {
        let c = &mut class[m.succ_target[i] as usize];
        if c.is_some_and(|c| c != m.succ_obs[i]) {
            return None;
        }
        *c = Some(m.succ_obs[i]);
    }
    Some(class)
}

/// The Markov chain the policy induces on the explicit product (states the policy
/// never reaches loop on themselves), as `chain.tra`/`.lab`/`.sta`, a property file
/// with `P=? [ F "opaque" ]`, and the policy as `policy.sched`.
pub fn dtmc_files(c: &Compiled, r: &ThresholdResult) -> Vec<OutFile> {
    let e = explicit::build(explicit::View::of_compiled(c));
    let mut dist = r.policy.distributions(c.product.n_states());
    dist.resize(e.n_states(), Vec::new());
    // Choice ids of the explicit product equal the product's (sinks come after). The
    // chain's rows in one array: row `v` at `row_start[v]..row_start[v+1]`.
    let (mut row_start, mut rows): (Vec<usize>, Vec<(u32, f64)>) = (vec![0], Vec::new());
    let mut row: Vec<(u32, f64)> = Vec::new();
    for (v, d) in dist.iter().enumerate() {
        row.clear();
        if d.is_empty() {
            row.push((v as u32, 1.0));
        } else {
            for &(ch, pr) in d {
                row.extend(e.succ(ch as usize).iter().map(|&(t, p)| (t, p * pr)));
            }
            crate::sparse::sum_duplicates(&mut row);
        }
        rows.extend_from_slice(&row);
        row_start.push(rows.len());
    }
    drop(dist);
    // The chain's `.tra`: `n m`, then `i j x`.
    let tra = move |e: &ExplicitProduct, s: &mut dyn Write| {
        let _ = writeln!(s, "{} {}", e.n_states(), rows.len());
        for (v, w) in row_start.windows(2).enumerate() {
            for &(t, p) in &rows[w[0]..w[1]] {
                let _ = writeln!(s, "{v} {t} {}", num(p));
            }
        }
    };
    let value = match c.objective {
        Objective::Opacity => "opacity PH",
        Objective::Transparency => "transparency PT",
    };
    let props = format!(
        "// opq: scenario {}, threshold {}: the policy's PH (its {value} is {}), then its task probability ({})\nP=? [ F \"opaque\" ]\nP=? [ F \"task\" ]\n",
        c.scenario,
        num(r.threshold),
        num(r.value),
        num(r.task_probability)
    );
    let mut sched = format!(
        "# opq: the policy for threshold {} of scenario {} as a memoryless randomized scheduler\n# state index, state name, {{probability: action, ...}}; states the policy never reaches are left out\n",
        num(r.threshold),
        c.scenario
    );
    for row in r.policy.rows() {
        let acts: Vec<String> = row
            .actions
            .iter()
            .map(|&(ch, p)| format!("{}: {}", num(p), super::ident::ident(e.action(ch as usize).unwrap_or(""))))
            .collect();
        let _ = writeln!(sched, "{} {} {{{}}}", row.state, e.name(row.state as usize), acts.join(", "));
    }
    let mut files = explicit_files(&Arc::new(e), "chain", tra);
    files.push(OutFile::new("chain.props", props));
    files.push(OutFile::new("policy.sched", sched));
    files
}
