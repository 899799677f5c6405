//! `opq compile`'s output for people: the compact per-MDP-state view, the meaning of
//! the memory (task done, the observer's knowledge), thresholds echoed as written,
//! `--quiet`.

use std::process::Command;

fn opq(args: &[&str]) -> (String, String, i32) {
    let out = Command::new(env!("CARGO_BIN_EXE_opq")).args(args).output().expect("runs");
    (String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap(), out.status.code().unwrap_or(-1))
}

const RUNNING: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/running_example.opq");

#[test]
fn compact_view_sums_over_the_memory_and_marks_memory_dependent_choices() {
    let (out, _, code) = opq(&["compile", RUNNING, "--threshold", "0.60", "--format", "table"]);
    assert_eq!(code, 0);
    // The threshold as written, in the summary and in the heading.
    assert!(out.contains("\n      0.60          0.600000          0.600000\n"), "{out}");
    assert!(out.contains("\npolicy for threshold 0.60 (opacity PH 0.600000, task 0.600000):\n"), "{out}");
    assert!(out.contains("Each policy has one line per MDP state it reaches"), "{out}");
    let rows: Vec<&str> = out.lines().skip_while(|l| !l.starts_with("  state")).skip(1).collect();
    let names: Vec<&str> = rows.iter().map(|l| l.split_whitespace().next().unwrap()).collect();
    // One line per MDP state; s5 and s7 play differently depending on what was observed.
    assert_eq!(names, ["start", "s1", "s2", "s3", "s4", "s5*", "s6", "s7*"], "{out}");
    // s5: occupancy 0.5 + 0.2 + 1.0 over its three memory states (the full view's rows).
    assert!(rows[5].contains("1.700000") && rows[5].contains("a 0.882353, b 0.117647"), "{}", rows[5]);
    assert!(rows[3].ends_with("b 1"), "{}", rows[3]);
}

#[test]
fn full_view_lists_every_product_state_and_says_what_the_memory_means() {
    let (out, _, _) = opq(&["compile", RUNNING, "--threshold", "0.6", "--format", "table", "--policy", "full"]);
    let rows = out.lines().skip_while(|l| !l.starts_with("  state")).skip(1).take_while(|l| !l.contains("task states"));
    assert_eq!(rows.count(), 14, "{out}");
    assert!(out.contains("  task states: 0 = not yet, 1 = task done\n"), "{out}");
    // After the observation [s2 s3] the observer knows the robot is in s2 or s3 and
    // cannot tell yet whether s6 will be visited.
    assert!(out.lines().any(|l| l.trim() == "3  secret still open; robot in s2, s3"), "{out}");
    // The dead state of the opaque DFA: the observer will know.
    let words = out.split_whitespace().collect::<Vec<_>>().join(" ");
    assert!(words.contains("(opacity lost: no continuation leaves the observer unsure)"), "{out}");
}

#[test]
fn json_keeps_every_row_and_adds_the_descriptions() {
    let (out, _, _) = opq(&["compile", RUNNING, "--threshold", "0.60", "--format", "json", "--no-timings"]);
    let j: serde_json::Value = serde_json::from_str(&out).unwrap();
    let r = &j["results"][0];
    assert_eq!(r["threshold"], 0.6);
    assert_eq!(r["threshold_text"], "0.60");
    let rows = r["policy"].as_array().unwrap();
    assert_eq!(rows.len(), 14);
    for row in rows {
        let done = row["task_done"].as_bool().unwrap();
        assert_eq!(done, row["mdp_state"] == "s4", "the task F s4 is done exactly at s4: {row}");
        assert!(row["task"].is_string());
    }
    // The observer's knowledge is named once per opaque-DFA state, and every row's is there.
    let obs = j["observer"].as_array().unwrap();
    for row in rows {
        assert!(obs.iter().any(|o| o["opaque_state"] == row["opaque_state"]), "{row}");
    }
    let three = obs.iter().find(|o| o["opaque_state"] == 3).unwrap();
    assert_eq!(three["robot_in"], serde_json::json!(["s2", "s3"]));
    assert_eq!(three["secret"], "still open");
    // Full precision in JSON: the 6-digit table value 0.333333 is 1/3 here.
    let s7 = rows.iter().find(|r| r["mdp_state"] == "s7" && r["opaque_state"] == 8).unwrap();
    assert!((s7["actions"]["a"].as_f64().unwrap() - 1.0 / 3.0).abs() < 1e-12, "{s7}");
}

#[test]
fn quiet_silences_warnings_only() {
    let dir = std::env::temp_dir().join(format!("opq-report-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("warn.opq");
    let src = std::fs::read_to_string(RUNNING).unwrap().replace("thresholds 0.4 0.6 0.8", "thresholds 0 0.6");
    std::fs::write(&f, src).unwrap();
    let f = f.to_str().unwrap();
    let (_, err, code) = opq(&["compile", f, "--format", "json"]);
    assert_eq!(code, 0);
    assert!(err.contains("opq::trivial-threshold"), "{err}");
    let (out, err, code) = opq(&["compile", f, "--format", "json", "--quiet"]);
    assert_eq!((code, err.as_str()), (0, ""));
    assert!(out.contains("\"threshold_text\": \"0\""));
    // Errors are still printed.
    let (_, err, code) = opq(&["compile", f, "--threshold", "2", "--quiet"]);
    assert_eq!(code, 1);
    assert!(err.contains("opq::probability-range"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn frontier_command_writes_tables_json_and_csv() {
    let (out, _, code) = opq(&["frontier", RUNNING]);
    assert_eq!(code, 0);
    assert!(out.contains("3 breakpoints"), "{out}");
    assert!(out.contains("        0.500000          0.700000"), "{out}");
    let dir = std::env::temp_dir().join(format!("opq-frontier-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let j = dir.join("f.json");
    assert_eq!(opq(&["frontier", RUNNING, "-o", j.to_str().unwrap()]).2, 0);
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    assert_eq!(v["breakpoints"].as_array().unwrap().len(), 3);
    assert_eq!(v["breakpoints"][2]["lambda_hi"], serde_json::Value::Null);
    let c = dir.join("f.csv");
    assert_eq!(opq(&["frontier", RUNNING, "-o", c.to_str().unwrap()]).2, 0);
    assert_eq!(std::fs::read_to_string(&c).unwrap().lines().count(), 4);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_and_evaluate_echo_thresholds_as_written() {
    let (out, err, code) = opq(&["simulate", RUNNING, "--threshold", "0.60", "--runs", "200", "--format", "table"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\n      0.60  "), "{out}");
    // A policy file keeps `threshold_text`, and evaluate prints it.
    let dir = std::env::temp_dir().join(format!("opq-report-echo-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("p.json");
    let (json, _, _) = opq(&["compile", RUNNING, "--threshold", "0.60", "--format", "json"]);
    std::fs::write(&f, json).unwrap();
    let (out, err, code) = opq(&["evaluate", RUNNING, "--policy", f.to_str().unwrap(), "--format", "table"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\n      0.60    0.600000"), "{out}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every step per threshold is linear in their number (the policies thresholds share
/// are found by a hash of their content, not by comparing each with all earlier ones):
/// 100,000 thresholds in the file compile within a deadline the old quadratic search
/// missed by minutes, with one summary row per threshold, as written.
#[test]
fn a_hundred_thousand_thresholds_compile_in_linear_time() {
    use std::io::Read;
    use std::time::{Duration, Instant};
    const N: usize = 100_000;
    let labels: Vec<String> = (1..=N).map(|i| format!("{:.7}", i as f64 / (N + 1) as f64)).collect();
    let src = std::fs::read_to_string(RUNNING)
        .unwrap()
        .replace("thresholds 0.4 0.6 0.8", &format!("thresholds {}", labels.join(" ")));
    let file = std::env::temp_dir().join(format!("opq-report-thresholds-{}.opq", std::process::id()));
    std::fs::write(&file, src).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_opq"))
        .args(["compile", "--format", "table"])
        .arg(&file)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut pipe = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = pipe.read_to_string(&mut s);
        s
    });
    let (start, deadline) = (Instant::now(), Duration::from_secs(45));
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            let _ = std::fs::remove_file(&file);
            panic!("{N} thresholds still compiling after {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let _ = std::fs::remove_file(&file);
    let out = reader.join().unwrap();
    assert_eq!(status.code(), Some(0));
    let rows: Vec<&str> = out
        .lines()
        .skip_while(|l| !l.trim_start().starts_with("threshold "))
        .skip(1)
        .take_while(|l| !l.is_empty())
        .collect();
    assert_eq!(rows.len(), N);
    for (row, label) in rows.iter().zip(&labels) {
        assert_eq!(row.split_whitespace().next(), Some(label.as_str()), "{row}");
    }
    assert_eq!(out.matches("\npolicy for threshold ").count(), N);
}

/// `--all-variants` compiles the file once per variant; a warning about the file itself
/// (here: no observer, an unused region) is shown once, and a variant's own warning is
/// still shown.
#[test]
fn all_variants_shows_each_warning_once() {
    let dir = std::env::temp_dir().join(format!("opq-report-variants-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("g.opq");
    std::fs::write(
        &file,
        "scenario g\ngrid 3 x 2\nstart 0\nregion A = 5\nregion Q = 4\ntask F A\nsecret F A\nobjective opacity\nthresholds 0.5\nvariant v { start 1 }\nvariant w { region Zone = 3 }\n",
    )
    .unwrap();
    let (_, err, code) = opq(&["compile", file.to_str().unwrap(), "--all-variants", "--format", "table"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(err.matches("opq::no-observer").count(), 1, "{err}");
    assert_eq!(err.matches("region `Q` is not used").count(), 1, "{err}");
    assert_eq!(err.matches("region `Zone` is not used").count(), 1, "the variant's own warning: {err}");
    let _ = std::fs::remove_dir_all(&dir);
}
