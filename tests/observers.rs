//! Observers that are not a clock (semantics.md §3b): silent classes, `changes`, `events`.
//!
//! - the ε-closure construction of the opaque DFA equals the explicit intersection of the
//!   two NFAs of Def. 6 with ε-moves, determinized and minimized, on random scenarios;
//! - a brute force: on small random explicit scenarios whose plays are surely short,
//!   every play of the MDP is enumerated, grouped by its observation word (computed here
//!   from the classes, not from the compiler's MDP), and `PH` of a policy computed from
//!   the definition; it equals the exact evaluation (`opq evaluate`) of that policy;
//! - the simulation's judge, which follows the observer without the opaque DFA, agrees
//!   with it on every run;
//! - hand-computed values of §3b's remark that stopping at once is no longer transparent.

use opq::pipeline::{Options, build, compile};
use opq::policy::evaluate::evaluate;
use opq::product::STOP;
use opq::sim::{Model, Rng, Simulator};
use opq::syntax::ast::{Objective, Observer};
use std::collections::HashMap;

/// A random explicit scenario over base states `b0..b{m-1}` (actions `x y`, rows of one to
/// three successors, self-loops often), observation classes of base states at random,
/// some of them silent, and the given observer. With `layers = Some(l)` every base state
/// is copied into layers `0..=l` (`s{i}_{k}`), every move goes one layer down and the
/// last layer has only `stop`, so every play has at most `l` moves; the proposition `p{i}`
/// holds in every copy of `b{i}`. Returns the source and, per base state, its class and
/// whether that class is silent.
struct Random {
    src: String,
    class_of: Vec<usize>,
    silent: Vec<bool>,
    observer: Observer,
}

fn random_scenario(rng: &mut Rng, layers: Option<usize>) -> Random {
    let m = 2 + rng.below(3);
    let observer = if rng.below(2) == 0 { Observer::Clock } else { Observer::Changes };
    let rows: Vec<Vec<Vec<(usize, u64)>>> = (0..m)
        .map(|i| {
            (0..2)
                .map(|_| {
                    let mut t: Vec<usize> = (0..1 + rng.below(3)).map(|_| rng.below(m)).collect();
                    if rng.below(3) == 0 {
                        t[0] = i;
                    }
                    t.sort_unstable();
                    t.dedup();
                    t.into_iter().map(|t| (t, 1 + rng.below(3) as u64)).collect()
                })
                .collect()
        })
        .collect();
    let n_classes = 1 + rng.below(m);
    let class_of: Vec<usize> = (0..m).map(|_| rng.below(n_classes)).collect();
    let class_silent: Vec<bool> = (0..n_classes).map(|_| rng.below(3) == 0).collect();
    let copies: Vec<usize> = match layers {
        Some(l) => (0..=l).collect(),
        None => vec![0],
    };
    let name = |i: usize, k: usize| if layers.is_some() { format!("s{i}_{k}") } else { format!("b{i}") };
    let mut src = format!("scenario random\nobserver {}\nactions x y\ninitial {}\n", observer.as_str(), name(0, 0));
    src += &format!(
        "states {}\n",
        copies.iter().flat_map(|&k| (0..m).map(move |i| (i, k))).map(|(i, k)| name(i, k)).collect::<Vec<_>>().join(" ")
    );
    src += "transitions {\n";
    for &k in &copies {
        if layers.is_some_and(|l| k == l) {
            continue;
        }
        let next = if layers.is_some() { k + 1 } else { 0 };
        for i in 0..m {
            for (a, row) in ["x", "y"].iter().zip(&rows[i]) {
                let total: u64 = row.iter().map(|x| x.1).sum();
                let succ: Vec<String> = row.iter().map(|&(t, w)| format!("{}: {w}/{total}", name(t, next))).collect();
                src += &format!("  {} {a} -> {}\n", name(i, k), succ.join(", "));
            }
        }
    }
    src += "}\n";
    let classes: Vec<String> = (0..n_classes)
        .filter(|&c| class_of.contains(&c))
        .map(|c| {
            let members: Vec<String> =
                copies.iter().flat_map(|&k| (0..m).filter(|&i| class_of[i] == c).map(move |i| name(i, k))).collect();
            format!("{}{}", if class_silent[c] { "silent " } else { "" }, members.join(" "))
        })
        .collect();
    src += &format!("observe {{ {} }}\n", classes.join(" | "));
    let atom = |i: usize| if layers.is_some() { format!("p{i}") } else { format!("b{i}") };
    if layers.is_some() {
        for i in 0..m {
            src += &format!("label p{i} = {}\n", copies.iter().map(|&k| name(i, k)).collect::<Vec<_>>().join(" "));
        }
    }
    let formula = |rng: &mut Rng| match rng.below(5) {
        0 => format!("G !{}", atom(rng.below(m))),
        1 => format!("F {} & F {}", atom(rng.below(m)), atom(rng.below(m))),
        2 => format!("{} U {}", atom(rng.below(m)), atom(rng.below(m))),
        _ => format!("F {}", atom(1 + rng.below(m - 1))),
    };
    src += &format!("task {}\nsecret {}\n", formula(rng), formula(rng));
    let silent = class_of.iter().map(|&c| class_silent[c]).collect();
    Random { src, class_of, silent, observer }
}

#[test]
fn epsilon_closure_equals_the_explicit_intersection_on_random_scenarios() {
    let mut rng = Rng::new(1313);
    let mut with_silent = 0;
    for case in 0..300 {
        let r = random_scenario(&mut rng, if case % 3 == 0 { Some(3) } else { None });
        let (b, _) = build(&r.src, None).unwrap_or_else(|d| panic!("case {case}: {:?}\n{}", d[0].message, r.src));
        let by_pairs = opq::opacity::build_by_intersection(&b.mdp, &b.secret);
        assert_eq!(b.opaque.dfa, by_pairs, "case {case}\n{}", r.src);
        if let Some(eps) = b.mdp.silent {
            with_silent += 1;
            // The product MDP leaves the opaque state unchanged on a silent move.
            for q in 0..b.opaque.dfa.n_states() as u32 {
                assert_eq!(b.opaque.dfa.next(q, eps), q, "case {case}");
            }
        }
    }
    assert!(with_silent > 150, "only {with_silent} scenarios with silent moves");
}

/// The observation word of a trace of base states, from the classes (semantics.md §3b):
/// `None` for a move that emits nothing. Markers are left out (every play has them).
fn word(r: &Random, trace: &[usize]) -> Vec<usize> {
    let mut w = Vec::new();
    for pair in trace.windows(2) {
        let (s, t) = (pair[0], pair[1]);
        let silent = r.silent[t] || (r.observer == Observer::Changes && r.class_of[s] == r.class_of[t]);
        if !silent {
            w.push(r.class_of[t]);
        }
    }
    w
}

/// The base state of an MDP state named `s{i}_{k}`.
fn base(name: &str) -> usize {
    name[1..name.find('_').unwrap()].parse().unwrap()
}

#[test]
fn brute_force_opacity_equals_the_exact_evaluation() {
    let mut rng = Rng::new(77);
    let (mut policies, mut opaque_somewhere, mut silent) = (0, 0, 0);
    for case in 0..100 {
        let layers = 2 + rng.below(3);
        let r = random_scenario(&mut rng, Some(layers));
        let (b, _) = build(&r.src, None).unwrap_or_else(|d| panic!("case {case}: {:?}\n{}", d[0].message, r.src));
        let (mdp, p) = (&b.mdp, &b.product);
        silent += mdp.silent.is_some() as usize;
        let secret_holds = |trace: &[u32]| {
            let holds = |i: usize, a: &str| a == format!("p{}", base(&mdp.state_names[trace[i] as usize]));
            opq::ltlf::eval::satisfies(&b.checked.secret, trace.len(), &holds)
        };
        // Every play of the MDP (any policy): its word and its secret outcome.
        let mut outcomes: HashMap<Vec<usize>, [bool; 2]> = HashMap::new();
        let mut stack: Vec<Vec<u32>> = mdp.initial.iter().map(|&(s, _)| vec![s]).collect();
        while let Some(trace) = stack.pop() {
            let bases: Vec<usize> = trace.iter().map(|&s| base(&mdp.state_names[s as usize])).collect();
            outcomes.entry(word(&r, &bases)).or_default()[secret_holds(&trace) as usize] = true;
            let s = *trace.last().unwrap();
            for row in mdp.rows(s) {
                for e in mdp.succs(row) {
                    let mut t = trace.clone();
                    t.push(mdp.succ_target[e]);
                    stack.push(t);
                }
            }
        }
        // Two policies: a random one (stop included) and the LP's optimum.
        let mut dists: Vec<Vec<Vec<(u32, f64)>>> = vec![
            (0..p.n_states() as u32)
                .map(|v| {
                    let cs: Vec<(u32, f64)> = p.choices(v).map(|c| (c as u32, rng.below(3) as f64)).collect();
                    let total: f64 = cs.iter().map(|x| x.1).sum();
                    if total == 0.0 {
                        cs.iter().map(|&(c, _)| (c, 1.0 / cs.len() as f64)).collect()
                    } else {
                        cs.iter().map(|&(c, w)| (c, w / total)).collect()
                    }
                })
                .collect(),
        ];
        let opts = Options { objective: Some(Objective::Opacity), thresholds: Some(vec![0.0]), ..Options::default() };
        let (c, _) = compile(&r.src, &opts).unwrap_or_else(|d| panic!("case {case}: {:?}", d[0].message));
        dists.push(c.results[0].policy.distributions(p.n_states()));
        for dist in &dists {
            // The policy's plays, by a walk of the product (the policy's memory).
            let mut ph = 0.0;
            let mut stack: Vec<(u32, Vec<u32>, f64)> = vec![(0, vec![], 1.0)];
            while let Some((v, trace, pr)) = stack.pop() {
                for &(ch, q) in &dist[v as usize] {
                    if q <= 0.0 {
                        continue;
                    }
                    if p.choice_action[ch as usize] == STOP {
                        let bases: Vec<usize> = trace.iter().map(|&s| base(&mdp.state_names[s as usize])).collect();
                        let o = outcomes[&word(&r, &bases)];
                        if o[0] && o[1] {
                            ph += pr * q;
                        }
                        continue;
                    }
                    for e in p.succs(ch as usize) {
                        let w = p.succ_target[e];
                        let mut t = trace.clone();
                        t.push(p.states[w as usize].mdp);
                        stack.push((w, t, pr * q * p.succ_prob.get(e)));
                    }
                }
            }
            let ev = evaluate(p, dist).unwrap();
            assert!(
                (ev.opacity - ph).abs() < 1e-9,
                "case {case}: evaluate {} vs brute force {ph}\n{}",
                ev.opacity,
                r.src
            );
            policies += 1;
            opaque_somewhere += (ph > 1e-9 && ph < 1.0 - 1e-9 && mdp.silent.is_some()) as usize;
        }
    }
    eprintln!(
        "{policies} policies, {silent} scenarios with silent moves, {opaque_somewhere} policies with 0 < PH < 1 there"
    );
    // Not vacuous: many scenarios have silent moves, and some policies there have plays of
    // both kinds.
    assert!(
        policies == 200 && silent > 50 && opaque_somewhere > 10,
        "{policies} policies, {silent} scenarios with silent moves, {opaque_somewhere} policies with 0 < PH < 1 there"
    );
}

/// §3b's remark on a three-state chain: from `a` the robot reaches `b` or `c`, each with
/// probability 1/2, and stays there; the secret is `F b`.
const CHAIN: &str = "scenario chain
states a b c
actions go
initial a
transitions {
  a go -> b: 0.5, c: 0.5
  b go -> b
  c go -> c
}
observe { a | b | c }
task F (b | c)
secret F b
thresholds 0 0.5 1
";

fn values(src: &str, objective: Objective) -> Vec<f64> {
    let opts = Options { objective: Some(objective), ..Options::default() };
    let (c, _) = compile(src, &opts).unwrap_or_else(|d| panic!("{:?}", d[0].message));
    c.results.iter().map(|r| r.value).collect()
}

fn close(got: &[f64], want: &[f64]) {
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-6, "{got:?} vs {want:?}");
    }
}

#[test]
fn stopping_at_once_is_no_longer_transparent_when_a_silent_move_could_reach_the_secret() {
    // Clock observer, every class seen: the class after one move tells b from c, and
    // stopping at once (word ⋊ ⋉) is the only play with that word: everything transparent.
    close(&values(CHAIN, Objective::Opacity), &[0.0, 0.0, 0.0]);
    close(&values(CHAIN, Objective::Transparency), &[1.0, 1.0, 1.0]);
    // `b` silent: a b ... stop shows ⋊ ⋉, as stopping at once does (secret violated), so
    // both are opaque; a c shows ⋊ [c] ⋉ and stays transparent. Stopping at once is
    // opaque (PH 1 at threshold 0); the task forces going on, half of it to c (PH 1/2 at
    // 1, and 1/2 · 1 + 1/2 · 1/2 at 0.5). The best PT is 1/2 whatever the threshold.
    let silent = CHAIN.replace("observe { a | b | c }", "observe { a | silent b | c }");
    close(&values(&silent, Objective::Opacity), &[1.0, 0.75, 0.5]);
    close(&values(&silent, Objective::Transparency), &[0.5, 0.5, 0.5]);
    // `changes` with a and b in one class: the move a -> b emits nothing, the same word.
    let changes = CHAIN.replace("observe { a | b | c }", "observe { a b | c }\nobserver changes");
    close(&values(&changes, Objective::Opacity), &[1.0, 0.75, 0.5]);
    // ... but under the clock, a b in one class still shows one symbol more than stopping.
    let clock = CHAIN.replace("observe { a | b | c }", "observe { a b | c }");
    close(&values(&clock, Objective::Opacity), &[0.0, 0.0, 0.0]);
}

#[test]
fn the_simulation_judge_follows_the_same_observers() {
    let mut rng = Rng::new(5);
    for case in 0..40 {
        let r = random_scenario(&mut rng, None);
        let (b, _) = build(&r.src, None).unwrap();
        let dist = opq::policy::evaluate::uniform(&b.product);
        let ev = evaluate(&b.product, &dist).unwrap();
        let mut sim = Simulator::new(Model::of_built(&b)).unwrap();
        let mut words_ok = true;
        let out = sim
            .run(&dist, 4000, case as u64, |run| {
                // The word has one letter per move that emits something, markers included.
                let by_dfa = b.opaque.dfa.accepts(run.word.iter().copied());
                words_ok &= by_dfa == run.dfa_opaque && !run.word.iter().any(|&o| Some(o) == b.mdp.silent);
            })
            .unwrap();
        assert_eq!(out.opacity_mismatches, 0, "case {case}\n{}", r.src);
        assert_eq!(out.estimate_misses, 0, "case {case}\n{}", r.src);
        assert!(words_ok, "case {case}\n{}", r.src);
        let freq = opq::sim::Proportion { count: out.opaque, runs: out.runs };
        assert!(!freq.disagrees(ev.opacity), "case {case}: {} vs {}\n{}", freq.value(), ev.opacity, r.src);
    }
}

/// A 4 x 3 grid with a binary sensor and a drone (shared with tests/explain_play.rs).
const GRID: &str = include_str!("support/small_grid.opq");

#[test]
fn grid_observers_erase_what_they_say_and_agree_with_the_intersection() {
    for observer in ["clock", "changes", "events"] {
        let src = format!("{GRID}observer {observer}\n");
        let (b, _) = build(&src, None).unwrap();
        let m = &b.mdp;
        // `events`: a move is silent iff nothing detects the robot after it; `changes`: iff
        // the observation is the one before.
        let obs_of: HashMap<u32, u32> =
            (0..m.n_transitions()).filter(|&e| !m.is_silent(e)).map(|e| (m.succ_target[e], m.succ_obs[e])).collect();
        for s in 0..m.n_states() as u32 {
            for row in m.rows(s) {
                for e in m.succs(row) {
                    let t = m.succ_target[e];
                    let name = &m.obs_names[m.succ_obs[e] as usize];
                    match observer {
                        "clock" => assert!(!m.is_silent(e)),
                        "events" => {
                            let cell: u32 = m.state_names[t as usize].split('(').next().unwrap().parse().unwrap();
                            let drone_at: u32 =
                                m.state_names[t as usize].split("d@").nth(1).unwrap()[..1].parse().unwrap();
                            let seen = [9, 10].contains(&cell) || cell == drone_at || cell + 4 == drone_at;
                            assert_eq!(
                                !m.is_silent(e),
                                seen,
                                "{} -> {}: {name}",
                                m.state_names[s as usize],
                                m.state_names[t as usize]
                            );
                        }
                        _ => {
                            if let (Some(&before), Some(&after)) = (obs_of.get(&s), obs_of.get(&t)) {
                                assert_eq!(m.is_silent(e), before == after, "{name}");
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(b.opaque.dfa, opq::opacity::build_by_intersection(m, &b.secret), "{observer}");
        let (c, _) = compile(&src, &Options::default()).unwrap();
        for (i, r) in opq::sim::simulate_all(&c, 20_000, 9).unwrap().iter().enumerate() {
            assert!(r.disagreements().is_empty(), "{observer} {i}: {:?}", r.disagreements()[0].message);
        }
    }
}

#[test]
fn observer_is_a_variant_item_and_defaults_to_clock() {
    let src = format!("{GRID}variant ch {{ observer changes }}\nvariant ev {{ observer events }}\n");
    let (base, _) = opq::pipeline::front_end(&src, None);
    assert_eq!(base.unwrap().observer, Observer::Clock);
    for (v, want) in [("ch", Observer::Changes), ("ev", Observer::Events)] {
        let (c, d) = opq::pipeline::front_end(&src, Some(v));
        assert_eq!(c.unwrap_or_else(|| panic!("{d:?}")).observer, want);
    }
    // The three words are not reserved.
    let named = "scenario n\nstates clock changes events\nactions go\ninitial clock\ntransitions {\n  clock go -> changes\n  changes go -> events\n}\nobserve { clock | silent changes | events }\nobserver changes\ntask F events\nsecret F changes\n";
    let (c, d) = opq::pipeline::front_end(named, None);
    assert!(c.is_some(), "{d:?}");
    // A second observer is a duplicate declaration.
    let (_, d) = opq::pipeline::front_end(&format!("{GRID}observer events\nobserver changes\n"), None);
    assert!(d.iter().any(|d| d.code == opq::diag::Code::DuplicateDecl), "{d:?}");
}

/// The observer's knowledge that reports and policy files print (`policy::knowledge`) walks
/// the same ε-closed subsets as the opaque DFA: wherever the robot truly is, the observer
/// considers that state possible — after silent moves too, which leave the opaque state
/// unchanged (semantics.md §3b).
#[test]
fn the_observer_always_considers_the_true_state_possible() {
    let mut rng = Rng::new(17);
    let mut sources: Vec<String> =
        ["clock", "changes", "events"].iter().map(|o| format!("{GRID}observer {o}\n")).collect();
    sources.extend((0..60).map(|_| random_scenario(&mut rng, None).src));
    let mut silent_checked = 0;
    for src in &sources {
        let (b, _) = build(src, None).unwrap();
        let knowledge = opq::policy::knowledge::observer_knowledge(&b.mdp, &b.secret, &b.opaque);
        for v in &b.product.states {
            if v.mdp == opq::product::TOP {
                continue;
            }
            let k = &knowledge[v.opaque as usize];
            assert!(
                k.states.binary_search(&v.mdp).is_ok(),
                "{}: the observer in opaque state {} does not consider {} possible\n{src}",
                b.checked.name,
                v.opaque,
                b.mdp.state_names[v.mdp as usize]
            );
        }
        silent_checked += usize::from(b.opaque.silent.is_some());
    }
    assert!(silent_checked > 10, "too few scenarios with silent moves: {silent_checked}");
}
