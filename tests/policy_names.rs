//! Policy files written by hand: product states named by MDP state,
//! task state (`done` / `not yet`) and the observer's knowledge, instead of numbers.
//! `opq evaluate --policy` and `opq simulate --policy` read either form; a bad name gets
//! a coded `opq::policy` diagnostic at its line and column, with a help line.

use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::Command;

fn opq(args: &[&str]) -> (String, String, i32) {
    let out = Command::new(env!("CARGO_BIN_EXE_opq")).args(args).output().expect("runs");
    (String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap(), out.status.code().unwrap_or(-1))
}

const RUNNING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq");
const PLANT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/power_plant.opq");

fn scratch(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("opq-policy-names-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join(name);
    std::fs::write(&f, text).unwrap();
    f
}

/// `opq evaluate --format json`'s results: (threshold, value, task probability).
fn evaluate(scenario: &str, policy: &Path) -> Vec<[f64; 3]> {
    let (out, err, code) = opq(&["evaluate", scenario, "--policy", policy.to_str().unwrap(), "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let j: Value = serde_json::from_str(&out).unwrap();
    j["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            let f = |k: &str| r[k].as_f64().unwrap();
            [f("threshold"), f("value"), f("task_probability")]
        })
        .collect()
}

/// The compiled policy file, and the same with every number of the memory removed (the
/// names alone must identify the rows).
fn numeric_and_named(scenario: &str, name: &str) -> (PathBuf, PathBuf) {
    let (out, err, code) = opq(&["compile", scenario, "--format", "json", "--no-timings"]);
    assert_eq!(code, 0, "{err}");
    let numeric = scratch(&format!("{name}.json"), &out);
    let mut j: Value = serde_json::from_str(&out).unwrap();
    // The observer's knowledge by name, from compile's table of opaque-DFA states.
    let table = j.as_object_mut().unwrap().remove("observer").expect("compile writes the observer table");
    let name_of = |q: &Value| {
        let mut o = table.as_array().unwrap().iter().find(|o| o["opaque_state"] == *q).expect("in the table").clone();
        let m = o.as_object_mut().unwrap();
        m.remove("opaque_state");
        m.remove("opacity_lost");
        o
    };
    for r in j["results"].as_array_mut().unwrap() {
        for row in r["policy"].as_array_mut().unwrap() {
            let o = row.as_object_mut().unwrap();
            let q = o["opaque_state"].clone();
            for k in ["task_state", "opaque_state", "occupancy", "task_done"] {
                assert!(o.remove(k).is_some(), "compile writes `{k}`");
            }
            assert!(o["task"].is_string(), "{row}");
            o.insert("observer".into(), name_of(&q));
        }
    }
    let named = scratch(&format!("{name}_named.json"), &serde_json::to_string_pretty(&j).unwrap());
    (numeric, named)
}

#[test]
fn names_alone_give_the_numbers_of_the_numeric_file() {
    for (scenario, name) in [(RUNNING, "running"), (PLANT, "plant")] {
        let (numeric, named) = numeric_and_named(scenario, name);
        let (a, b) = (evaluate(scenario, &numeric), evaluate(scenario, &named));
        assert_eq!(a.len(), if name == "plant" { 5 } else { 3 });
        // The same product states, so the same numbers to the last bit.
        assert_eq!(a, b, "{name}");
    }
}

#[test]
fn compile_names_shared_observer_states_by_a_shortest_word() {
    let (out, _, _) = opq(&["compile", RUNNING, "--threshold", "0.6", "--format", "json", "--no-timings"]);
    let j: Value = serde_json::from_str(&out).unwrap();
    let rows = j["results"][0]["policy"].as_array().unwrap();
    let at = |s: &str, q: u64| rows.iter().find(|r| r["mdp_state"] == s && r["opaque_state"] == q).unwrap();
    let observer = |q: u64| j["observer"].as_array().unwrap().iter().find(|o| o["opaque_state"] == q).unwrap();
    // Opaque states 4 and 5 both mean "secret still open, robot in s5 or s6": the word
    // to each tells them apart (the observer saw [s5 s6] once or twice).
    let four = observer(4);
    assert_eq!((&four["secret"], &four["robot_in"]), (&json!("still open"), &json!(["s5", "s6"])));
    assert_eq!(four["seen"], json!(["⋊", "[s2 s3]", "[s5 s6]"]));
    assert_eq!(observer(5)["seen"], json!(["⋊", "[s2 s3]", "[s5 s6]", "[s5 s6]"]));
    // A description of its own needs no word.
    let eight = observer(8);
    assert_eq!((&eight["secret"], &eight["robot_in"]), (&json!("still open"), &json!(["s7"])));
    assert!(eight.get("seen").is_none(), "{eight}");
    assert_eq!(at("s7", 8)["opaque_state"], 8);
    assert_eq!(at("s7", 8)["task"], "not yet");
    assert_eq!(at("s4", 7)["task"], "done");
}

/// The running example's policy at threshold 0.6, written by hand with as few names as
/// identify each row (from `opq compile --policy full`).
const HAND_WRITTEN: &str = r#"{
  "scenario": "running_example",
  "results": [{"threshold": 0.6, "policy": [
    {"mdp_state": "s1", "actions": {"a": 1}},
    {"mdp_state": "s2", "actions": {"a": 1}},
    {"mdp_state": "s3", "task": "not yet", "actions": {"b": 1}},
    {"mdp_state": "s4", "observer": {"robot_in": ["s4"]}, "actions": {"stop": 1}},
    {"mdp_state": "s4", "observer": {"secret": "surely satisfied, surely violated or still open"}, "actions": {"stop": 1}},
    {"mdp_state": "s5", "observer": {"robot_in": ["s4", "s5", "s6", "s7"], "stopped": true}, "actions": {"a": 1}},
    {"mdp_state": "s5", "observer": {"seen": ["⋊", "[s2 s3]", "[s5 s6]"]}, "actions": {"b": 1}},
    {"mdp_state": "s5", "observer": {"seen": ["⋊", "[s2 s3]", "[s5 s6]", "[s5 s6]"]}, "actions": {"a": 1}},
    {"mdp_state": "s6", "observer": {"robot_in": ["s7", "s6", "s5", "s4"]}, "actions": {"a": 1}},
    {"mdp_state": "s6", "observer": {"secret": "still open", "robot_in": ["s5", "s6"], "seen": ["⋊", "[s2 s3]", "[s5 s6]"]}, "actions": {"a": 1}},
    {"mdp_state": "s6", "observer": {"seen": ["⋊", "[s2 s3]", "[s5 s6]", "[s5 s6]"]}, "actions": {"a": 1}},
    {"mdp_state": "s7", "observer": {"secret": "still open or surely violated, surely satisfied"}, "actions": {"a": 1}},
    {"mdp_state": "s7", "task": "not yet", "observer": {"secret": "still open", "robot_in": ["s7"]},
     "actions": {"a": 0.333333333333333, "stop": 0.666666666666667}}
  ]}]
}"#;

#[test]
fn a_hand_written_policy_with_names_evaluates_and_simulates_like_the_compiled_one() {
    let (out, _, code) = opq(&["compile", RUNNING, "--threshold", "0.6", "--format", "json", "--no-timings"]);
    assert_eq!(code, 0);
    let compiled = scratch("compiled06.json", &out);
    let hand = scratch("hand.json", HAND_WRITTEN);
    let (a, b) = (evaluate(RUNNING, &compiled), evaluate(RUNNING, &hand));
    assert_eq!((a.len(), b.len()), (1, 1));
    for k in 0..3 {
        assert!((a[0][k] - b[0][k]).abs() < 1e-9, "{a:?} {b:?}");
    }
    // The paper's value at 0.6 (semantics.md §5: PH = 0.6 for the running example).
    assert!((b[0][1] - 0.6).abs() < 1e-9 && (b[0][2] - 0.6).abs() < 1e-9, "{b:?}");
    // The simulation reads the same file, and its judges agree with the exact values.
    let (out, err, code) =
        opq(&["simulate", RUNNING, "--policy", hand.to_str().unwrap(), "--runs", "4000", "--format", "table"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains(" exact ") && out.contains("0 mismatches"), "{out}");
    assert!(out.contains("\n       0.6  opacity PH   0.600000"), "{out}");
}

/// Evaluates a one-row-changed copy of [`HAND_WRITTEN`] and returns stderr, after
/// checking that the diagnostic points at the line and column where `points_at` (a piece
/// of `to`) begins.
fn error_for(name: &str, from: &str, to: &str, points_at: &str) -> String {
    assert!(HAND_WRITTEN.contains(from), "{from}");
    let text = HAND_WRITTEN.replacen(from, to, 1);
    let f = scratch(name, &text);
    let (out, err, code) = opq(&["evaluate", RUNNING, "--policy", f.to_str().unwrap(), "--format", "table"]);
    assert_eq!((code, out.as_str()), (1, ""), "{err}");
    assert!(err.contains("opq::policy"), "{err}");
    assert!(err.contains("help:"), "{err}");
    let at = text.find(to).unwrap() + to.find(points_at).unwrap();
    let line = text[..at].matches('\n').count() + 1;
    let column = at - text[..at].rfind('\n').map_or(0, |i| i + 1) + 1;
    assert!(err.contains(&format!("{name}:{line}:{column}]")), "expected {name}:{line}:{column}: {err}");
    // Under `--format json` the same diagnostic is a JSON line with the same place (its
    // column counts characters, not bytes).
    let chars = text[text[..at].rfind('\n').map_or(0, |i| i + 1)..at].chars().count() + 1;
    let (_, json, code) = opq(&["evaluate", RUNNING, "--policy", f.to_str().unwrap(), "--format", "json"]);
    assert_eq!(code, 1);
    let d: Value = serde_json::from_str(json.lines().next().unwrap_or("")).unwrap_or_else(|e| panic!("{e}: {json}"));
    assert_eq!(d["code"], "opq::policy");
    assert_eq!(
        (d["spans"][0]["line"].as_u64(), d["spans"][0]["column"].as_u64()),
        (Some(line as u64), Some(chars as u64))
    );
    assert_eq!(d["spans"][0]["start"].as_u64(), Some(at as u64), "{d}");
    err
}

#[test]
fn bad_names_get_located_diagnostics_with_help() {
    // Unknown: a task class, a state, an observation, a secret status, a knowledge no
    // observer state has.
    let e = error_for(
        "task.json",
        r#""task": "not yet", "actions": {"b""#,
        r#""task": "nearly", "actions": {"b""#,
        "\"nearly",
    );
    assert!(e.contains("the task state is `done` or `not yet`, not `nearly`"), "{e}");
    let e = error_for("state.json", r#"{"robot_in": ["s4"]}"#, r#"{"robot_in": ["s44"]}"#, "\"s44");
    assert!(e.contains("unknown state `s44` in `robot_in`") && e.contains("did you mean `s4`?"), "{e}");
    let e = error_for("obs.json", r#""[s5 s6]"]}, "actions": {"b""#, r#""[s5 s7]"]}, "actions": {"b""#, "\"[s5 s7]");
    assert!(e.contains("unknown observation `[s5 s7]` in `seen`") && e.contains("did you mean `[s5 s6]`?"), "{e}");
    let e = error_for(
        "secret.json",
        r#""secret": "still open", "robot_in": ["s7"]"#,
        r#""secret": "open", "robot_in": ["s7"]"#,
        "\"open",
    );
    assert!(e.contains("unknown secret status `open`"), "{e}");
    let e = error_for("nobody.json", r#"{"robot_in": ["s4"]}"#, r#"{"robot_in": ["s1", "s4"]}"#, "{");
    assert!(e.contains("no state of the observer has this knowledge"), "{e}");
    // Ambiguous: s5 is in two memory states the observer describes alike.
    let row = r#"{"mdp_state": "s5", "observer": {"robot_in": ["s5", "s6"]}, "actions": {"b": 1}}"#;
    let e = error_for(
        "ambiguous.json",
        r#"{"mdp_state": "s5", "observer": {"seen": ["⋊", "[s2 s3]", "[s5 s6]"]}, "actions": {"b": 1}}"#,
        row,
        "{",
    );
    assert!(e.contains("ambiguous: the row fits 2 states of the product MDP"), "{e}");
    assert!(e.contains(r#""seen": ["⋊","[s2 s3]","[s5 s6]","[s5 s6]"]"#), "the help names both: {e}");
    // Unreachable: the observer has this knowledge, but never with the robot in s4.
    let row = r#"{"mdp_state": "s4", "observer": {"robot_in": ["s7"]}, "actions": {"stop": 1}}"#;
    let e = error_for(
        "unreachable.json",
        r#"{"mdp_state": "s4", "observer": {"robot_in": ["s4"]}, "actions": {"stop": 1}}"#,
        row,
        "{",
    );
    assert!(e.contains("no reachable state of the product MDP has this state and memory"), "{e}");
    assert!(e.contains("the memory states reachable at `s4` are"), "{e}");
    // A `seen` word that leads elsewhere than the description, and numbers that disagree
    // with the names: an edit went half-way.
    let e = error_for(
        "word.json",
        r#""robot_in": ["s5", "s6"], "seen": ["⋊", "[s2 s3]", "[s5 s6]"]"#,
        r#""robot_in": ["s5", "s6"], "seen": ["⋊", "[s2 s3]"]"#,
        "[\"⋊",
    );
    assert!(e.contains("after `seen` the observer knows: secret still open, robot in [s2,"), "{e}");
    let e = error_for(
        "both.json",
        r#""task": "not yet", "actions": {"b""#,
        r#""task": "not yet", "task_state": 1, "actions": {"b""#,
        "\"not",
    );
    assert!(e.contains("`task_state` 1 and `task` name different states"), "{e}");
    // The same state twice, by name once and by number once.
    let e = error_for(
        "twice.json",
        r#"{"mdp_state": "s2", "actions": {"a": 1}}"#,
        r#"{"mdp_state": "s1", "task_state": 0, "actions": {"a": 1}}"#,
        "{",
    );
    assert!(e.contains("is given twice"), "{e}");
}
