//! The exports read back by independent readers written here (PRISM explicit,
//! MPS), solved independently (value iteration, clarabel), and the import of PRISM
//! explicit files giving the same values as the scenario they were exported from.

use opq::export::{OutFile, Request, Target, export};
use opq::pipeline::{Files, Options, compile, compile_with};
use opq::sim::Rng;
use opq::syntax::ast::Objective;
use std::collections::HashMap;

const RUNNING: &str = include_str!("../examples/running_example.opq");
const PLANT: &str = include_str!("../examples/power_plant.opq");

fn files(src: &str, target: Target, req: &Request) -> HashMap<String, String> {
    let (fs, _) = export(src, target, req).unwrap_or_else(|d| panic!("{:?}", d[0].message));
    fs.into_iter().map(|f: OutFile| (f.name.clone(), f.text())).collect()
}

fn with(objective: Objective, thresholds: &[f64]) -> Request {
    Request {
        objective: Some(objective),
        thresholds: Some(thresholds.to_vec()),
        max_dot_states: 2000,
        ..Request::default()
    }
}

fn values(src: &str, objective: Objective, ts: &[f64], files: &Files) -> Vec<f64> {
    let opts = Options { objective: Some(objective), thresholds: Some(ts.to_vec()), ..Options::default() };
    let (c, _) = compile_with(src, &opts, files).unwrap_or_else(|d| panic!("{}\n{src}", d[0].message));
    c.results.iter().map(|r| r.value).collect()
}

// ------------------------------------------------------------ a PRISM explicit reader

/// An MDP from `.tra` (`n c m`, `i k j x a`) and the states of each `.lab` label.
struct Explicit {
    /// Per state, per choice: successors.
    choices: Vec<Vec<Vec<(usize, f64)>>>,
    labels: HashMap<String, Vec<bool>>,
}

fn read_explicit(tra: &str, lab: &str) -> Explicit {
    let mut lines = tra.lines();
    let head: Vec<usize> = lines.next().unwrap().split_whitespace().map(|x| x.parse().unwrap()).collect();
    let n = head[0];
    let mdp = head.len() == 3;
    let mut choices: Vec<Vec<Vec<(usize, f64)>>> = vec![Vec::new(); n];
    let mut count = 0;
    for l in lines {
        let f: Vec<&str> = l.split_whitespace().collect();
        let (s, k, t, p) = if mdp {
            (
                f[0].parse::<usize>().unwrap(),
                f[1].parse::<usize>().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
            )
        } else {
            (f[0].parse::<usize>().unwrap(), 0, f[1].parse().unwrap(), f[2].parse().unwrap())
        };
        if choices[s].len() <= k {
            choices[s].resize(k + 1, Vec::new());
        }
        choices[s][k].push((t, p));
        count += 1;
    }
    assert_eq!(count, *head.last().unwrap(), "transition count of the header");
    if mdp {
        assert_eq!(choices.iter().map(Vec::len).sum::<usize>(), head[1], "choice count of the header");
    }
    for (s, cs) in choices.iter().enumerate() {
        for c in cs {
            let sum: f64 = c.iter().map(|e| e.1).sum();
            assert!((sum - 1.0).abs() < 1e-9, "state {s}: a choice sums to {sum}");
        }
    }
    let mut ll = lab.lines();
    let mut by_index: HashMap<String, String> = HashMap::new();
    for decl in ll.next().unwrap().split_whitespace() {
        let (i, name) = decl.split_once('=').unwrap();
        by_index.insert(i.to_string(), name.trim_matches('"').to_string());
    }
    let mut labels: HashMap<String, Vec<bool>> = by_index.values().map(|l| (l.clone(), vec![false; n])).collect();
    for l in ll {
        let (s, ls) = l.split_once(':').unwrap();
        for i in ls.split_whitespace() {
            labels.get_mut(&by_index[i]).unwrap()[s.trim().parse::<usize>().unwrap()] = true;
        }
    }
    Explicit { choices, labels }
}

/// `Pmax [ F label ]` from the `init` state, by value iteration from below (sound with
/// end components: it converges to the least fixed point).
fn pmax_reach(m: &Explicit, label: &str) -> f64 {
    let goal = &m.labels[label];
    let mut x: Vec<f64> = goal.iter().map(|&g| g as u8 as f64).collect();
    for _ in 0..100_000 {
        let mut delta: f64 = 0.0;
        for s in 0..x.len() {
            if goal[s] {
                continue;
            }
            let v = m.choices[s].iter().map(|c| c.iter().map(|&(t, p)| p * x[t]).sum::<f64>()).fold(0.0, f64::max);
            delta = delta.max(v - x[s]);
            x[s] = v;
        }
        if delta < 1e-13 {
            break;
        }
    }
    let init = m.labels["init"].iter().position(|&b| b).unwrap();
    x[init]
}

#[test]
fn the_product_in_prism_explicit_form_has_opq_values() {
    product_values(RUNNING, [0.4, 0.6, 0.8]);
    let f = files(RUNNING, Target::Prism, &with(Objective::Transparency, &[0.5]));
    assert!(f["product.props"].contains("multi(Pmax=? [ F \"transparent\" ], P>=0.5 [ F \"task\" ])"));
}

/// Slow in debug builds (value iteration on 15,000 states): `cargo test --test export -- --ignored`.
#[test]
#[ignore]
fn the_power_plant_product_in_prism_explicit_form_has_opq_values() {
    product_values(PLANT, [0.4, 0.6, 0.7]);
}

fn product_values(src: &str, ts: [f64; 3]) {
    {
        let f = files(src, Target::Prism, &with(Objective::Opacity, &ts));
        let m = read_explicit(&f["product.tra"], &f["product.lab"]);
        let opts = |o| Options { objective: Some(o), thresholds: Some(vec![0.0]), ..Options::default() };
        let (c, _) = compile(src, &opts(Objective::Opacity)).unwrap();
        // The largest task probability, the unconstrained PH and PT: three reachability
        // questions on the exported file alone.
        assert!((pmax_reach(&m, "task") - c.max_task_probability).abs() < 1e-7);
        assert!((pmax_reach(&m, "opaque") - c.results[0].value).abs() < 1e-7);
        let (t, _) = compile(src, &opts(Objective::Transparency)).unwrap();
        assert!((pmax_reach(&m, "transparent") - t.results[0].value).abs() < 1e-7);
        // Every state has a line in .sta and .names; the sinks are labelled by outcome.
        assert_eq!(f["product.sta"].lines().count(), m.choices.len() + 1);
        assert_eq!(f["product.names"].lines().filter(|l| !l.starts_with('#')).count(), m.choices.len());
        for (v, cs) in m.choices.iter().enumerate() {
            let sink = m.labels["opaque"][v] || m.labels["transparent"][v];
            assert_eq!(sink, cs.len() == 1 && cs[0] == vec![(v, 1.0)], "state {v}");
        }
        let props = &f["product.props"];
        for t in ts {
            assert!(props.contains(&format!("multi(Pmax=? [ F \"opaque\" ], P>={t} [ F \"task\" ])")), "{props}");
        }
    }
}

#[test]
fn storm_drn_lists_the_same_product() {
    let f = files(RUNNING, Target::Storm, &with(Objective::Opacity, &[0.4]));
    let p = files(RUNNING, Target::Prism, &with(Objective::Opacity, &[0.4]));
    let m = read_explicit(&p["product.tra"], &p["product.lab"]);
    let drn = &f["product.drn"];
    assert!(drn.contains("@type: MDP\n"));
    let after = |key: &str| drn.split(key).nth(1).unwrap().lines().nth(1).unwrap().trim().parse::<usize>().unwrap();
    assert_eq!(after("@nr_states"), m.choices.len());
    assert_eq!(after("@nr_choices"), m.choices.iter().map(Vec::len).sum::<usize>());
    // State blocks in order, with the labels of the PRISM files.
    let mut v = 0;
    for l in drn.lines().filter(|l| l.starts_with("state ")) {
        let w: Vec<&str> = l.split_whitespace().collect();
        assert_eq!(w[1], v.to_string());
        for label in ["init", "task", "opaque", "transparent"] {
            assert_eq!(w.contains(&label), m.labels[label][v], "{l}");
        }
        v += 1;
    }
    assert_eq!(v, m.choices.len());
    assert_eq!(f["product.props"], p["product.props"]);
}

#[test]
fn the_induced_chain_gives_the_policy_values() {
    for (src, objective, eps) in
        [(RUNNING, Objective::Opacity, 0.6), (RUNNING, Objective::Transparency, 0.5), (PLANT, Objective::Opacity, 0.6)]
    {
        let f = files(src, Target::PrismDtmc, &with(objective, &[eps]));
        let chain = read_explicit(&f["chain.tra"], &f["chain.lab"]);
        assert!(chain.choices.iter().all(|c| c.len() == 1), "a DTMC has one distribution per state");
        let ph = pmax_reach(&chain, "opaque");
        let task = pmax_reach(&chain, "task");
        let (c, _) =
            compile(src, &Options { objective: Some(objective), thresholds: Some(vec![eps]), ..Options::default() })
                .unwrap();
        let r = &c.results[0];
        let value = if objective == Objective::Opacity { ph } else { 1.0 - ph };
        assert!((value - r.value).abs() < 1e-7, "{value} vs {}", r.value);
        assert!((task - r.task_probability).abs() < 1e-7);
        // The scheduler: one line per state the policy reaches, distributions summing to 1.
        let rows: Vec<&str> = f["policy.sched"].lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(rows.len(), r.policy.len());
        for l in rows {
            let dist = l.split('{').nth(1).unwrap().trim_end_matches('}');
            let sum: f64 = dist.split(", ").map(|e| e.split(": ").next().unwrap().parse::<f64>().unwrap()).sum();
            assert!((sum - 1.0).abs() < 1e-9, "{l}");
        }
    }
}

// ------------------------------------------------------------ an MPS reader and clarabel

struct Mps {
    maximize: bool,
    /// Row name -> kind (`N`, `E`, `G`, `L`).
    rows: Vec<(String, char)>,
    cols: Vec<Vec<(usize, f64)>>,
    rhs: Vec<f64>,
}

fn read_mps(text: &str) -> Mps {
    let (mut section, mut maximize) = ("", false);
    let mut rows: Vec<(String, char)> = Vec::new();
    let mut row_of: HashMap<String, usize> = HashMap::new();
    let mut col_of: HashMap<String, usize> = HashMap::new();
    let mut cols: Vec<Vec<(usize, f64)>> = Vec::new();
    let mut rhs: Vec<f64> = Vec::new();
    for l in text.lines().filter(|l| !l.starts_with('*')) {
        let f: Vec<&str> = l.split_whitespace().collect();
        if !l.starts_with(' ') {
            section = f[0];
            continue;
        }
        match section {
            "OBJSENSE" => maximize = f[0] == "MAX",
            "ROWS" => {
                row_of.insert(f[1].to_string(), rows.len());
                rows.push((f[1].to_string(), f[0].chars().next().unwrap()));
                rhs.push(0.0);
            }
            "COLUMNS" => {
                let n = col_of.len();
                let j = *col_of.entry(f[0].to_string()).or_insert(n);
                if j == cols.len() {
                    cols.push(Vec::new());
                }
                for pair in f[1..].chunks(2) {
                    cols[j].push((row_of[pair[0]], pair[1].parse().unwrap()));
                }
            }
            "RHS" => {
                for pair in f[1..].chunks(2) {
                    rhs[row_of[pair[0]]] = pair[1].parse().unwrap();
                }
            }
            other => panic!("unexpected section {other}"),
        }
    }
    Mps { maximize, rows, cols, rhs }
}

/// Solves the LP with clarabel: the optimal objective value.
fn solve_mps(m: &Mps) -> f64 {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
    let obj = m.rows.iter().position(|r| r.1 == 'N').unwrap();
    let eq: Vec<usize> = (0..m.rows.len()).filter(|&r| m.rows[r].1 == 'E').collect();
    let ge: Vec<usize> = (0..m.rows.len()).filter(|&r| m.rows[r].1 == 'G').collect();
    let nv = m.cols.len();
    // Constraint rows: equalities, then `-a x <= -b` for each `>=`, then `-x <= 0`.
    let mut at = vec![usize::MAX; m.rows.len()];
    for (i, &r) in eq.iter().chain(&ge).enumerate() {
        at[r] = i;
    }
    let n_rows = eq.len() + ge.len() + nv;
    let mut q = vec![0.0; nv];
    let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
    for (j, col) in m.cols.iter().enumerate() {
        let mut entries: Vec<(usize, f64)> = Vec::new();
        for &(r, a) in col {
            if r == obj {
                q[j] = if m.maximize { -a } else { a };
            } else if m.rows[r].1 == 'E' {
                entries.push((at[r], a));
            } else {
                entries.push((at[r], -a));
            }
        }
        entries.push((eq.len() + ge.len() + j, -1.0));
        entries.sort_by_key(|e| e.0);
        for (r, a) in entries {
            rowval.push(r);
            nzval.push(a);
        }
        colptr.push(rowval.len());
    }
    let mut b = vec![0.0; n_rows];
    for &r in &eq {
        b[at[r]] = m.rhs[r];
    }
    for &r in &ge {
        b[at[r]] = -m.rhs[r];
    }
    let a = CscMatrix::new(n_rows, nv, colptr, rowval, nzval);
    let cones = [SupportedConeT::ZeroConeT(eq.len()), SupportedConeT::NonnegativeConeT(ge.len() + nv)];
    let settings =
        DefaultSettingsBuilder::default().verbose(false).tol_gap_abs(1e-10).tol_gap_rel(1e-10).build().unwrap();
    let p = CscMatrix::zeros((nv, nv));
    let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings).unwrap();
    solver.solve();
    assert_eq!(solver.solution.status, SolverStatus::Solved);
    let v: f64 = solver.solution.x.iter().zip(&q).map(|(x, c)| x * c).sum();
    if m.maximize { -v } else { v }
}

#[test]
fn the_mps_file_solves_to_opq_value() {
    mps_values(&[(RUNNING, Objective::Opacity, 0.6), (RUNNING, Objective::Transparency, 0.4)]);
}

/// Slow in debug builds (clarabel on 15,633 variables): `cargo test --test export -- --ignored`.
#[test]
#[ignore]
fn the_power_plant_mps_file_solves_to_opq_value() {
    mps_values(&[(PLANT, Objective::Opacity, 0.7), (PLANT, Objective::Transparency, 0.6)]);
}

fn mps_values(cases: &[(&str, Objective, f64)]) {
    for &(src, objective, eps) in cases {
        let f = files(src, Target::Mps, &with(objective, &[eps]));
        let ph = solve_mps(&read_mps(&f["occupancy.mps"]));
        let value = if objective == Objective::Opacity { ph } else { 1.0 - ph };
        let expected = values(src, objective, &[eps], &Files::default())[0];
        assert!((value - expected).abs() < 1e-6, "{objective:?} at {eps}: {value} vs {expected}");
        // The CPLEX LP file states the same LP: same rows, same variables.
        let lp = &files(src, Target::Lp, &with(objective, &[eps]))["occupancy.lp"];
        let m = read_mps(&f["occupancy.mps"]);
        for (name, kind) in &m.rows {
            if *kind != 'N' {
                assert!(lp.contains(&format!(" {name}:")), "{name} missing from the LP file");
            }
        }
        assert!(lp.starts_with("\\ opq"));
        assert!(lp.contains(if objective == Objective::Opacity { "\nMaximize\n" } else { "\nMinimize\n" }));
    }
}

#[test]
fn exports_for_one_threshold_refuse_several_and_name_the_first_of_the_file() {
    let several = Request { thresholds: Some(vec![0.4, 0.6]), ..Request::default() };
    let err = export(RUNNING, Target::Mps, &several).err().unwrap();
    assert_eq!(err[0].code, opq::diag::Code::Export);
    assert!(err[0].message.contains("2 are given"), "{}", err[0].message);
    // None given: the file's first (of its three), and a warning that says so.
    let (files, warnings) = export(RUNNING, Target::Mps, &Request::default()).unwrap_or_else(|_| panic!("exports"));
    assert_eq!(files.len(), 1);
    let w = warnings.iter().find(|w| w.code == opq::diag::Code::Export).expect("a warning naming the threshold");
    assert!(w.message.contains("the file's first, 0.4, of 3"), "{}", w.message);
    assert!(w.primary.is_some(), "it points at the threshold in the file");
    let first = Request { thresholds: Some(vec![0.4]), ..Request::default() };
    let (same, _) = export(RUNNING, Target::Mps, &first).unwrap_or_else(|_| panic!("exports"));
    assert_eq!(files[0].text(), same[0].text(), "the same LP as with --threshold 0.4");
}

// ------------------------------------------------------------ DOT

#[test]
fn dot_files_parse_with_graphviz_and_respect_the_cap() {
    let f = files(RUNNING, Target::Dot, &with(Objective::Opacity, &[0.4]));
    let mut names: Vec<&String> = f.keys().collect();
    names.sort();
    assert_eq!(names, ["opaque.dot", "product.dot", "secret.dot", "task.dot", "transducer.dot"]);
    let capped = export(RUNNING, Target::Dot, &Request { max_dot_states: 5, ..Request::default() }).err().unwrap();
    assert!(capped.iter().all(|d| d.code == opq::diag::Code::Export));
    assert!(capped.iter().any(|d| d.message.contains("the product MDP has 14 states")), "{:?}", capped[0].message);
    if std::process::Command::new("dot").arg("-V").output().is_err() {
        eprintln!("SKIPPED: Graphviz `dot` is not installed, so the DOT files were not parsed");
        return;
    }
    for (name, text) in &f {
        let mut child = std::process::Command::new("dot")
            .arg("-Tsvg")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        use std::io::Write;
        child.stdin.take().unwrap().write_all(text.as_bytes()).unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(out.status.success(), "{name}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

// ------------------------------------------------------------ import

/// The scenario's MDP exported as explicit files and imported back, with the task,
/// secret and objective of the original.
fn round_trip(src: &str, tail: &str, objective: Objective, ts: &[f64]) {
    let f = files(src, Target::Prism, &with(objective, ts));
    let files = Files { files: f.iter().map(|(k, v)| (k.clone(), Ok(v.clone()))).collect() };
    let imported = format!(
        "scenario imported\nmodel prism \"model.tra\" labels \"model.lab\" states \"model.sta\" observe \"model.obs\" initial \"model.init\"\n{tail}"
    );
    let a = values(src, objective, ts, &Files::default());
    let b = values(&imported, objective, ts, &files);
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() < 1e-7, "{x} vs {y} after the round trip\n{src}");
    }
}

#[test]
fn explicit_files_import_back_with_the_same_values() {
    round_trip(RUNNING, "task F s4\nsecret F s6\n", Objective::Opacity, &[0.4, 0.6, 0.8]);
    round_trip(RUNNING, "task F s4\nsecret F s6\n", Objective::Transparency, &[0.4, 0.6, 0.8]);
    round_trip(PLANT, "task F C\nsecret F B & F A\n", Objective::Opacity, &[0.4, 0.7]);
}

/// A state without choices (only `stop` is enabled there) is written with no transition;
/// its line in the states and labels files backs the header's count on the way back.
#[test]
fn states_without_choices_import_back() {
    const SRC: &str = "scenario ends\nstates s1 s2 s3\nactions a\ninitial s1\ntransitions {\n  s1 a -> s2: 0.5, s3: 0.5\n}\nobserve { s1 | s2 s3 }\ntask F s2\nsecret F s3\nobjective opacity\nthresholds 0.3\n";
    round_trip(SRC, "task F s2\nsecret F s3\n", Objective::Opacity, &[0.3, 0.5]);
    const ALONE: &str = "scenario alone\nstates s1\nactions a\ninitial s1\ntransitions {\n}\nobserve { s1 }\ntask F s1\nsecret F s1\nobjective opacity\nthresholds 0.5\n";
    round_trip(ALONE, "task F s1\nsecret F s1\n", Objective::Opacity, &[0.5]);
}

#[test]
fn random_scenarios_survive_the_round_trip() {
    let mut rng = Rng::new(14);
    let mut compared = 0;
    for _ in 0..25 {
        let n = 2 + rng.below(6);
        let mut s = format!(
            "scenario r\nstates {}\nactions go stay\ninitial s0: 1/2, s{}: 1/2\ntransitions {{\n",
            (0..n).map(|i| format!("s{i}")).collect::<Vec<_>>().join(" "),
            n - 1
        );
        for i in 0..n {
            for a in ["go", "stay"] {
                if a == "stay" && rng.below(4) == 0 {
                    continue; // some states offer one action
                }
                let (t1, t2) = (rng.below(n), rng.below(n));
                if t1 == t2 {
                    s += &format!("  s{i} {a} -> s{t1}\n");
                } else {
                    s += &format!("  s{i} {a} -> s{t1}: 1/3, s{t2}: 2/3\n");
                }
            }
        }
        s += "}\n";
        let k = 1 + rng.below(n);
        let classes: Vec<String> = (0..k)
            .map(|c| (0..n).filter(|i| i % k == c).map(|i| format!("s{i}")).collect::<Vec<_>>().join(" "))
            .collect();
        s += &format!("observe {{ {} }}\n", classes.join(" | "));
        let tail = format!("task F s{}\nsecret G !s{}\n", rng.below(n), rng.below(n));
        s += &tail;
        for objective in [Objective::Opacity, Objective::Transparency] {
            let ts = [0.0];
            if compile(&s, &Options { objective: Some(objective), thresholds: Some(ts.to_vec()), ..Options::default() })
                .is_ok()
            {
                round_trip(&s, &tail, objective, &ts);
                compared += 1;
            }
        }
    }
    assert!(compared >= 40, "{compared} round trips");
}

fn import_errors(tra: &str, lab: &str) -> Vec<String> {
    let files = Files { files: vec![("m.tra".into(), Ok(tra.into())), ("m.lab".into(), Ok(lab.into()))] };
    let src = "scenario bad\nmodel prism \"m.tra\" labels \"m.lab\"\ntask F goal\nsecret F goal\n";
    let opts = Options { objective: Some(Objective::Opacity), thresholds: Some(vec![0.0]), ..Options::default() };
    match compile_with(src, &opts, &files) {
        Ok(_) => Vec::new(),
        Err(d) => d.into_iter().map(|d| format!("{}: {}", d.code, d.message)).collect(),
    }
}

#[test]
fn malformed_lines_name_file_line_and_column() {
    let lab = "0=\"init\" 1=\"deadlock\" 2=\"goal\"\n0: 0\n1: 2\n";
    let good = "2 2 3\n0 0 1 0.5 go\n0 0 0 0.5 go\n0 1 1 1 jump\n";
    assert_eq!(import_errors(good, lab), Vec::<String>::new());
    let errs = import_errors("2 2 3\n0 0 1 0.5 go\n0 0 0 x go\n0 1 7 1 jump\n", lab);
    assert!(errs.contains(&"opq::import: m.tra:3:7: expected a probability, found `x`".to_string()), "{errs:?}");
    assert!(errs.iter().any(|e| e.starts_with("opq::import: m.tra:4:5: a target state 7 is out of range")), "{errs:?}");
    let errs = import_errors("2 1 2\n0 0 1 0.5 go\n0 0 0 0.4 go\n", lab);
    assert!(
        errs.iter().any(|e| e.contains("m.tra:2:1: the probabilities of choice `go` of state 0 sum to 0.9")),
        "{errs:?}"
    );
    let errs = import_errors(good, "0=\"init\" 2=goal\n0: 0\n1: 9\n");
    assert!(errs.iter().any(|e| e.contains("m.lab:1:10: expected `INDEX=\"NAME\"`, found `2=goal`")), "{errs:?}");
    assert!(errs.iter().any(|e| e.contains("m.lab:3:4: `9` is not a label index")), "{errs:?}");
    let errs = import_errors(good, "0=\"init\" 1=\"deadlock\" 2=\"goal\"\n0: 0\n1: 0 2\n");
    assert!(errs.iter().any(|e| e.contains("2 states carry the label \"init\"")), "{errs:?}");
    // A file that could not be read is reported at its name in the scenario.
    let files = Files { files: vec![("m.tra".into(), Err("No such file".into()))] };
    let (_, d) = opq::pipeline::front_end_with(
        "scenario x\nmodel prism \"m.tra\" labels \"m.lab\"\ntask F a\nsecret F a\n",
        None,
        &files,
    );
    assert!(d.iter().any(|d| d.message == "cannot read m.tra: No such file"), "{:?}", d[0].message);
}

#[test]
fn a_header_too_large_is_refused_before_anything_is_allocated() {
    let lab = "0=\"init\" 1=\"deadlock\" 2=\"goal\"\n0: 0\n";
    let errs = import_errors("4000000000 1 1\n0 0 0 1 go\n", lab);
    assert!(errs.iter().any(|e| e.contains("m.tra:1:1: the header announces 4000000000 states")), "{errs:?}");
}

#[test]
fn the_command_writes_the_files_into_the_folder() {
    let dir = std::env::temp_dir().join(format!("opq-export-test-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_opq"))
        .args(["export", concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq"), "--to", "prism", "-o"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stdout.is_empty(), "stdout carries results only");
    let expected = files(RUNNING, Target::Prism, &Request::default());
    for (name, text) in &expected {
        assert_eq!(&std::fs::read_to_string(dir.join(name)).unwrap(), text, "{name}");
    }
    // The files import back from the folder, relative to a scenario written beside them.
    let scenario = dir.join("back.opq");
    std::fs::write(
        &scenario,
        "scenario back\nmodel prism \"model.tra\" labels \"model.lab\" observe \"model.obs\" initial \"model.init\"\ntask F s4\nsecret F s6\nobjective opacity\nthresholds 0.6\n",
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_opq"))
        .args(["compile", "--format", "csv"])
        .arg(&scenario)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = String::from_utf8(out.stdout).unwrap();
    let value: f64 = csv.lines().nth(1).unwrap().split(',').nth(1).unwrap().parse().unwrap();
    assert!((value - 0.6).abs() < 1e-9, "{csv}");
    // Every command reads the scenario through the library, imports and all: the
    // trade-off curve passes through the compiled value, and the plan is drawn.
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_opq"))
            .arg(args[0])
            .arg(&scenario)
            .args(&args[1..])
            .output()
            .unwrap();
        assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        String::from_utf8(out.stdout).unwrap()
    };
    let curve: serde_json::Value = serde_json::from_str(&run(&["frontier", "--format", "json"])).unwrap();
    let marked = &curve["thresholds"][0];
    assert_eq!(marked["threshold"], 0.6, "{curve}");
    assert!((marked["value"].as_f64().unwrap() - value).abs() < 1e-9, "{curve}");
    assert!(run(&["render", "--format", "dot", "--threshold", "0.6"]).starts_with("digraph \"back\""));
    assert!(run(&["explain-play", "--threshold", "0.6"]).starts_with("scenario back, opacity, threshold 0.6"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn action_names_avoid_prism_reserved_words() {
    // PRISM 4.9 refused `S` ("invalid action name") in the power plant's product: the
    // grid's `S`, `E`, `W` are reserved words of its language.
    let f = files(PLANT, Target::Prism, &Request::default());
    for file in ["product.tra", "model.tra"] {
        let actions: std::collections::BTreeSet<&str> =
            f[file].lines().skip(1).filter_map(|l| l.split_whitespace().nth(4)).collect();
        assert_eq!(
            actions.into_iter().collect::<Vec<_>>(),
            ["E_", "N", "S_", "W_", "start", "stop"][..if file == "model.tra" { 4 } else { 6 }],
            "{file}"
        );
    }
}
