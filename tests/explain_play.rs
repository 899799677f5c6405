//! `opq explain-play`'s witnesses, checked by judges that do not use the
//! opaque-observation DFA. For several seeds on the running example, a small grid under
//! every observer and a chain with a silent class:
//! - the sampled play is a play of the MDP and its word is the simulation's word;
//! - an opaque play's witness is a play of the MDP (positive-probability moves from the
//!   support of `mu0`) whose observation word, recomputed here from `obs(s, a, s')`,
//!   equals the sampled play's, and whose secret outcome by the direct LTLf evaluator is
//!   the other one;
//! - for a transparent play, the reported prefix is where the observer first knows: up to
//!   one observation before it, a play consistent with the prefix with the other outcome
//!   exists (shown and judged by the LTLf evaluator), and from it on none does.

use opq::limit::Limits;
use opq::model::Mdp;
use opq::pipeline::{Compiled, Options, compile};
use opq::report::witness::{Play, equivalent_play, holds_on, known_after, sample};
use opq::syntax::ast::Objective;
use std::process::Command;

const RUNNING: &str = include_str!("../examples/running_example.opq");

/// The small grid of tests/observers.rs (a binary sensor, a drone); the observer is appended.
const GRID: &str = include_str!("support/small_grid.opq");

/// §3b's chain: from `a` to `b` or `c`; entering `b` is silent.
const CHAIN: &str = "scenario chain
states a b c
actions go
initial a
transitions {
  a go -> b: 0.5, c: 0.5
  b go -> b
  c go -> c
}
observe { a | silent b | c }
task F (b | c)
secret F b
thresholds 0.5
";

fn compiled(src: &str, objective: Objective, threshold: f64) -> Compiled {
    let opts = Options { objective: Some(objective), thresholds: Some(vec![threshold]), ..Options::default() };
    compile(src, &opts).unwrap_or_else(|d| panic!("{:?}", d[0].message)).0
}

/// The play is a play of the MDP; returns its observation word, recomputed from the moves.
fn checked_word(mdp: &Mdp, p: &Play) -> Vec<u32> {
    assert_eq!(p.moves.len() + 1, p.states.len());
    assert!(mdp.initial.iter().any(|&(s, pr)| s == p.states[0] && pr > 0.0), "not an initial state");
    let mut word = Vec::new();
    for (i, &(r, e)) in p.moves.iter().enumerate() {
        let (r, e) = (r as usize, e as usize);
        assert!(mdp.rows(p.states[i]).contains(&r), "move {i}: the row is not an action of its state");
        assert!(mdp.succs(r).contains(&e), "move {i}: the successor is not in the row");
        assert_eq!(mdp.succ_target[e], p.states[i + 1]);
        assert!(mdp.succ_prob[e] > 0.0);
        if Some(mdp.succ_obs[e]) != mdp.silent {
            word.push(mdp.succ_obs[e]);
        }
    }
    word
}

/// Checks `seeds` sampled plays; returns how many were opaque and how many transparent.
fn check(src: &str, objective: Objective, threshold: f64, seeds: std::ops::Range<u64>) -> (usize, usize) {
    let c = compiled(src, objective, threshold);
    let (mdp, secret, f) = (&c.mdp, &c.secret, &c.checked.secret);
    let (mut opaque, mut transparent) = (0, 0);
    for seed in seeds {
        let s = sample(&c, 0, seed).unwrap();
        let word = checked_word(mdp, &s.play);
        assert_eq!(word, s.play.word(mdp));
        assert_eq!(holds_on(f, mdp, &s.play.states), s.secret, "seed {seed}: the judges disagree on the play");
        // Deterministic for a seed.
        assert_eq!(sample(&c, 0, seed).unwrap().play, s.play);
        let whole = equivalent_play(mdp, secret, &word, true, !s.secret, Limits::default()).unwrap();
        if s.opaque {
            opaque += 1;
            let w = whole.unwrap_or_else(|| panic!("seed {seed}: an opaque play without a witness"));
            assert_eq!(checked_word(mdp, &w), word, "seed {seed}: the witness shows another word");
            assert_ne!(holds_on(f, mdp, &w.states), s.secret, "seed {seed}: the witness has the same outcome");
            assert_eq!(known_after(mdp, secret, &word, Limits::default()).unwrap(), None);
        } else {
            transparent += 1;
            assert!(whole.is_none(), "seed {seed}: a transparent play with an equivalent play of the other outcome");
            let (k, known) = known_after(mdp, secret, &word, Limits::default()).unwrap().unwrap();
            assert_eq!(known, s.secret, "seed {seed}");
            assert!(k <= word.len() + 1);
            // From k on, nothing with the other outcome fits the prefix (k = len + 1: the whole word).
            let other = |j: usize| {
                if j > word.len() {
                    equivalent_play(mdp, secret, &word, true, !known, Limits::default()).unwrap()
                } else {
                    equivalent_play(mdp, secret, &word[..j], false, !known, Limits::default()).unwrap()
                }
            };
            assert!(other(k).is_none(), "seed {seed}: at {k} a play with the other outcome still fits");
            if k > 0 {
                let w = other(k - 1).unwrap_or_else(|| panic!("seed {seed}: the observer knew before {k}"));
                let w_word = checked_word(mdp, &w);
                assert!(w_word.len() >= k - 1, "seed {seed}: the counter-play is too short");
                assert_eq!(&w_word[..k - 1], &word[..k - 1], "seed {seed}: the counter-play leaves the prefix");
                assert_ne!(holds_on(f, mdp, &w.states), known, "seed {seed}: the counter-play has the same outcome");
            }
        }
    }
    (opaque, transparent)
}

#[test]
fn running_example_witnesses_and_moments_of_knowledge() {
    let mut total = (0, 0);
    for (objective, threshold) in [(Objective::Opacity, 0.6), (Objective::Opacity, 0.4), (Objective::Transparency, 0.6)]
    {
        let (o, t) = check(RUNNING, objective, threshold, 1..41);
        total = (total.0 + o, total.1 + t);
    }
    // Both kinds occur, so neither branch is vacuous.
    assert!(total.0 > 5 && total.1 > 5, "{total:?}");
}

#[test]
fn grid_witnesses_under_every_observer() {
    let mut total = (0, 0);
    for observer in ["clock", "changes", "events"] {
        let src = format!("{GRID}observer {observer}\n");
        for objective in [Objective::Opacity, Objective::Transparency] {
            let (o, t) = check(&src, objective, 0.5, 1..21);
            total = (total.0 + o, total.1 + t);
        }
    }
    assert!(total.0 > 5 && total.1 > 5, "{total:?}");
}

#[test]
fn silent_moves_are_followed_by_the_witness_search() {
    // a -> b is silent: `⋊ ⋉` is both "stopped at a" (secret violated) and "went to b"
    // (satisfied); a -> c shows `[c]` and is transparent at once.
    let (o, t) = check(CHAIN, Objective::Opacity, 0.5, 1..31);
    assert!(o > 0 && t > 0, "{o} {t}");
    let c = compiled(CHAIN, Objective::Opacity, 0.5);
    let w = equivalent_play(&c.mdp, &c.secret, &[], true, true, Limits::default()).unwrap().unwrap();
    let names: Vec<&str> = w.states.iter().map(|&s| c.mdp.state_names[s as usize].as_str()).collect();
    assert_eq!(names, ["a", "b"]);
    assert_eq!(w.word(&c.mdp), Vec::<u32>::new());
}

#[test]
fn the_search_is_bounded() {
    let c = compiled(RUNNING, Objective::Opacity, 0.6);
    let s = sample(&c, 0, 5).unwrap();
    let word = s.play.word(&c.mdp);
    let tiny = Limits { max_states: 2 };
    let e = equivalent_play(&c.mdp, &c.secret, &word, true, !s.secret, tiny).unwrap_err();
    assert_eq!(e.limit, 2);
    assert!(known_after(&c.mdp, &c.secret, &word, tiny).is_err());
}

#[test]
fn the_command_prints_both_views_deterministically() {
    let run = |seed: &str| {
        Command::new(env!("CARGO_BIN_EXE_opq"))
            .args(["explain-play", "examples/running_example.opq", "--threshold", "0.6", "--seed", seed])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap()
    };
    let mut kinds = (false, false);
    for seed in ["1", "2", "5"] {
        let (a, b) = (run(seed), run(seed));
        assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
        assert_eq!(a.stdout, b.stdout);
        let text = String::from_utf8(a.stdout).unwrap();
        assert!(text.contains("threshold 0.6, seed"), "{text}");
        assert!(text.contains("The play as the robot saw it"), "{text}");
        assert!(text.contains("As the observer saw it: ⋊ [s2 s3]"), "{text}");
        kinds.0 |= text.contains("\nOpaque: ");
        kinds.1 |= text.contains("\nTransparent: ");
    }
    assert_eq!(kinds, (true, true));
    let bad = Command::new(env!("CARGO_BIN_EXE_opq"))
        .args(["explain-play", "examples/running_example.opq", "--threshold", "0.5", "--variant", "nope"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1), "{}", String::from_utf8_lossy(&bad.stderr));
    assert!(bad.stdout.is_empty());
}

/// A play of the JSON output, read back by names onto the MDP: for each move the MDP row
/// of its action and a successor entry with that target and observation.
fn play_from_json(mdp: &Mdp, steps: &[serde_json::Value]) -> Play {
    let id = |n: &serde_json::Value| mdp.state_names.iter().position(|s| s == n.as_str().unwrap()).unwrap() as u32;
    let (first, last) = (&steps[0], &steps[steps.len() - 1]);
    assert_eq!((first["action"].as_str(), first["observed"].as_str()), (Some("start"), Some("⋊")), "{first}");
    assert_eq!(
        (last["action"].as_str(), last["to"].as_str(), last["observed"].as_str()),
        (Some("stop"), Some("⊥"), Some("⋉"))
    );
    let mut states = vec![id(&first["to"])];
    let mut moves = Vec::new();
    for st in &steps[1..steps.len() - 1] {
        let (s, t) = (id(&st["state"]), id(&st["to"]));
        assert_eq!(s, *states.last().unwrap(), "the steps chain: {st}");
        let r = mdp
            .rows(s)
            .find(|&r| mdp.action_names[mdp.row_action[r] as usize] == st["action"].as_str().unwrap())
            .unwrap_or_else(|| panic!("no such action at its state: {st}"));
        let observed = st["observed"].as_str();
        let e = mdp
            .succs(r)
            .find(|&e| {
                let o = mdp.succ_obs[e];
                let shown = (Some(o) != mdp.silent).then(|| mdp.obs_names[o as usize].as_str());
                mdp.succ_target[e] == t && shown == observed
            })
            .unwrap_or_else(|| panic!("no such move with this observation: {st}"));
        states.push(t);
        moves.push((r as u32, e as u32));
    }
    assert_eq!(id(&last["state"]), *states.last().unwrap());
    Play { states, moves }
}

#[test]
fn the_json_output_is_checked_by_the_simulations_judge() {
    let dir = std::env::temp_dir().join(format!("opq-explain-json-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut kinds = (0, 0);
    for (objective, name) in [(Objective::Opacity, "opacity"), (Objective::Transparency, "transparency")] {
        let c = compiled(RUNNING, objective, 0.6);
        let (mdp, f) = (&c.mdp, &c.checked.secret);
        for seed in 1..9u64 {
            let path = dir.join(format!("{name}-{seed}.json"));
            let out = Command::new(env!("CARGO_BIN_EXE_opq"))
                .args(["explain-play", "examples/running_example.opq", "--threshold", "0.60", "--objective", name])
                .args(["--seed", &seed.to_string(), "-o", path.to_str().unwrap()])
                .current_dir(env!("CARGO_MANIFEST_DIR"))
                .output()
                .unwrap();
            assert!(out.status.success() && out.stdout.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
            let j: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            assert_eq!((j["threshold"].as_f64(), j["threshold_text"].as_str()), (Some(0.6), Some("0.60")));
            assert_eq!((j["objective"].as_str(), j["seed"].as_u64()), (Some(name), Some(seed)));
            // The play is the simulation's first run, step for step, with its verdicts.
            let s = sample(&c, 0, seed).unwrap();
            let play = play_from_json(mdp, j["play"]["steps"].as_array().unwrap());
            assert_eq!(play, s.play, "seed {seed}");
            let word = checked_word(mdp, &play);
            assert_eq!(j["play"]["secret"].as_bool(), Some(holds_on(f, mdp, &play.states)));
            assert_eq!(j["task"].as_bool(), Some(holds_on(&c.checked.task, mdp, &play.states)));
            let shown: Vec<&str> = j["observer_word"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
            let expected: Vec<&str> = std::iter::once("⋊")
                .chain(word.iter().map(|&o| mdp.obs_names[o as usize].as_str()))
                .chain(["⋉"])
                .collect();
            assert_eq!(shown, expected);
            let secret = j["play"]["secret"].as_bool().unwrap();
            match (j["verdict"].as_str().unwrap(), s.opaque) {
                ("opaque", true) => {
                    kinds.0 += 1;
                    let w = play_from_json(mdp, j["witness"]["steps"].as_array().unwrap());
                    assert_eq!(checked_word(mdp, &w), word, "seed {seed}: the witness shows another word");
                    assert_ne!(holds_on(f, mdp, &w.states), secret, "seed {seed}: the witness has the same outcome");
                    assert_eq!(j["witness"]["secret"].as_bool(), Some(!secret));
                }
                ("transparent", false) => {
                    kinds.1 += 1;
                    let k = j["known"]["after_observations"].as_u64().unwrap() as usize;
                    assert_eq!(Some((k, secret)), known_after(mdp, &c.secret, &word, Limits::default()).unwrap());
                    assert_eq!(j["known"]["observation"].as_str(), Some(shown[k.min(shown.len() - 1)]));
                    if k > 0 {
                        let w = play_from_json(mdp, j["known"]["still_fit"]["steps"].as_array().unwrap());
                        let ww = checked_word(mdp, &w);
                        assert!(ww.len() >= k - 1 && ww[..k - 1] == word[..k - 1], "seed {seed}: it does not fit");
                        assert_ne!(holds_on(f, mdp, &w.states), secret, "seed {seed}");
                    }
                }
                (v, o) => panic!("seed {seed}: verdict {v}, but the simulation judged opaque = {o}"),
            }
        }
    }
    assert!(kinds.0 > 0 && kinds.1 > 0, "{kinds:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The header counts the robot's moves after the start; the table lists the start's
/// move 0 too.
#[test]
fn the_header_counts_the_moves_it_lists() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_opq"))
        .args(["explain-play", concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq")])
        .args(["--threshold", "0.6", "--seed", "5", "--format", "table"])
        .output()
        .unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let header = text.lines().find(|l| l.starts_with("The play as the robot saw it (")).expect(&text);
    let n: usize = header.split('(').nth(1).and_then(|w| w.split_whitespace().next()?.parse().ok()).expect(header);
    let rows = text
        .lines()
        .skip_while(|l| !l.starts_with("The play as"))
        .skip(2)
        .take_while(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit()))
        .count();
    assert_eq!(rows, n + 1, "{header}\n{text}");
    assert!(header.contains("after the start"), "{header}");
}
