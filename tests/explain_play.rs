//! Issue 12, item 4: `opq explain-play`'s witnesses, checked by judges that do not use the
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
