//! The LTLf stage against its semantics (semantics.md §2): the DFA agrees with
//! the direct evaluator on random formulas and traces, it is minimal and complete by an
//! independent check, the classics have the tables worked out by hand, formulas
//! round-trip through `Display`, the parser never panics and explains bad input in words,
//! and `opq ltlf` prints the documented JSON and valid dot.

use opq::automata::Dfa;
use opq::diag::{Code, Diagnostic, Span};
use opq::ltlf::{self, LtlfDfa, eval, random};
use opq::sim::Rng; // seeded, portable: every run tests the same cases
use opq::syntax::ast::Formula;
use opq::syntax::{parse, parse_formula};
use std::collections::{HashMap, VecDeque};

const ATOMS: [&str; 3] = ["a", "b", "c"];

/// A trace as valuations of `a b c`: bit `i` of a position is `ATOMS[i]`.
fn random_trace(rng: &mut Rng, max_len: usize) -> Vec<u8> {
    let n = 1 + rng.below(max_len);
    (0..n).map(|_| rng.below(8) as u8).collect()
}

/// The DFA's letters for a trace of `a b c` valuations: bit `j` of letter is `aps[j]`.
fn letters(d: &LtlfDfa, trace: &[u8]) -> Vec<u32> {
    let bit: Vec<usize> = d.aps.iter().map(|a| ATOMS.iter().position(|x| x == a).unwrap()).collect();
    trace
        .iter()
        .map(|&v| bit.iter().enumerate().filter(|&(_, &i)| v >> i & 1 == 1).fold(0, |acc, (j, _)| acc | 1 << j))
        .collect()
}

fn sat(f: &Formula, trace: &[u8]) -> bool {
    eval::satisfies(f, trace.len(), &|i, a| trace[i] >> ATOMS.iter().position(|x| *x == a).unwrap() & 1 == 1)
}

fn compile(f: &Formula) -> LtlfDfa {
    ltlf::compile(f).unwrap_or_else(|d| panic!("{f}: {}", d.message))
}

fn dfa_of(s: &str) -> LtlfDfa {
    compile(&parse_formula(s).unwrap_or_else(|d| panic!("{s}: {}", d.message)))
}

/// Structural checks every LTLf DFA must pass: complete, in range, initial 0 rejecting.
fn assert_well_formed(d: &LtlfDfa, f: &dyn std::fmt::Display) {
    let dfa = &d.dfa;
    assert_eq!(dfa.n_letters, 1 << d.aps.len(), "{f}: alphabet is 2^atoms");
    assert_eq!(dfa.delta.len(), dfa.n_states() * dfa.n_letters as usize, "{f}: complete table");
    assert!(dfa.delta.iter().all(|&t| (t as usize) < dfa.n_states()), "{f}: successors in range");
    assert_eq!(dfa.initial, 0, "{f}: canonical numbering starts at the initial state");
    assert!(!dfa.accepting[0], "{f}: the empty trace is never accepted");
    assert!(!dfa.accepts([]), "{f}: the empty trace is never accepted");
}

// ------------------------------------------------------------------ DFA == semantics

#[test]
fn dfa_agrees_with_the_direct_evaluator_on_random_formulas_and_traces() {
    let mut rng = Rng::new(0x0B5E_55ED_u64);
    let (formulas, traces_each) = (4_000, 32);
    let mut pairs = 0usize;
    let mut max_states = 0;
    for _ in 0..formulas {
        let f = random::formula(&mut rng, 5, &ATOMS);
        let d = compile(&f);
        assert_well_formed(&d, &f);
        max_states = max_states.max(d.dfa.n_states());
        for _ in 0..traces_each {
            let t = random_trace(&mut rng, 8);
            let want = sat(&f, &t);
            let got = d.dfa.accepts(letters(&d, &t));
            assert_eq!(got, want, "{f} on trace {t:?} (aps {:?})", d.aps);
            pairs += 1;
        }
    }
    assert!(pairs >= 100_000, "{pairs} pairs");
    eprintln!("{pairs} formula-trace pairs agree; largest DFA {max_states} states");
}

#[test]
fn dfa_agrees_with_the_evaluator_on_every_short_trace() {
    // Exhaustive up to length 4 over the formula's own atoms: 8 + 64 + 512 + 4096 traces.
    let mut rng = Rng::new(42);
    for _ in 0..60 {
        let f = random::formula(&mut rng, 4, &ATOMS);
        let d = compile(&f);
        for len in 1..=4u32 {
            for code in 0..8u32.pow(len) {
                let t: Vec<u8> = (0..len).map(|i| (code >> (3 * i) & 7) as u8).collect();
                assert_eq!(d.dfa.accepts(letters(&d, &t)), sat(&f, &t), "{f} on {t:?}");
            }
        }
    }
}

// ------------------------------------------------------------------ round trip

#[test]
fn display_round_trips_through_the_parser() {
    let mut rng = Rng::new(7);
    for _ in 0..2_000 {
        let f = random::formula(&mut rng, 5, &ATOMS);
        let s = f.to_string();
        let g = parse_formula(&s).unwrap_or_else(|d| panic!("{s}: {}", d.message));
        assert_eq!(g.to_string(), s, "printing the re-parsed formula");
        let (df, dg) = (compile(&f), compile(&g));
        assert_eq!(df, dg, "{s}: same DFA after the round trip");
    }
}

// ------------------------------------------------------------------ minimality

/// Shortest access word of every state (BFS from the initial state, letters ascending);
/// `None` for a state that is not reachable.
fn access_words(dfa: &Dfa) -> Vec<Option<Vec<u32>>> {
    let mut words: Vec<Option<Vec<u32>>> = vec![None; dfa.n_states()];
    words[dfa.initial as usize] = Some(Vec::new());
    let mut queue = VecDeque::from([dfa.initial]);
    while let Some(q) = queue.pop_front() {
        for a in 0..dfa.n_letters {
            let t = dfa.next(q, a);
            if words[t as usize].is_none() {
                let mut w = words[q as usize].clone().unwrap();
                w.push(a);
                words[t as usize] = Some(w);
                queue.push_back(t);
            }
        }
    }
    words
}

/// A shortest word that one of `p`, `q` accepts and the other rejects, by breadth-first
/// search over pairs of states (no partition refinement involved).
fn distinguishing_word(dfa: &Dfa, p: u32, q: u32) -> Option<Vec<u32>> {
    let mut parent: HashMap<(u32, u32), ((u32, u32), u32)> = HashMap::new();
    let mut queue = VecDeque::from([(p, q)]);
    let start = (p, q);
    let mut seen = std::collections::HashSet::from([start]);
    while let Some((x, y)) = queue.pop_front() {
        if dfa.accepting[x as usize] != dfa.accepting[y as usize] {
            let mut w = Vec::new();
            let mut cur = (x, y);
            while cur != start {
                let (prev, a) = parent[&cur];
                w.push(a);
                cur = prev;
            }
            w.reverse();
            return Some(w);
        }
        for a in 0..dfa.n_letters {
            let nxt = (dfa.next(x, a), dfa.next(y, a));
            if seen.insert(nxt) {
                parent.insert(nxt, ((x, y), a));
                queue.push_back(nxt);
            }
        }
    }
    None
}

/// Turns DFA letters back into `a b c` valuations.
fn valuations(d: &LtlfDfa, word: &[u32]) -> Vec<u8> {
    let bit: Vec<usize> = d.aps.iter().map(|a| ATOMS.iter().position(|x| x == a).unwrap()).collect();
    word.iter()
        .map(|&l| bit.iter().enumerate().filter(|&(j, _)| l >> j & 1 == 1).fold(0, |acc, (_, &i)| acc | 1 << i))
        .collect()
}

#[test]
fn dfas_are_minimal_by_an_independent_check() {
    // Every state is reachable, and every two states have a distinguishing suffix. The
    // witnesses are replayed on the direct evaluator, so the state count is a lower bound
    // on the number of Myhill–Nerode classes of the formula's language itself.
    let mut rng = Rng::new(2024);
    let mut checked = 0;
    let mut tries = 0;
    while checked < 2_000 {
        tries += 1;
        assert!(tries < 40_000, "too few small DFAs generated");
        let f = random::formula(&mut rng, 5, &ATOMS);
        let d = compile(&f);
        let n = d.dfa.n_states();
        if n > 32 {
            continue;
        }
        assert_well_formed(&d, &f);
        let access = access_words(&d.dfa);
        for (q, w) in access.iter().enumerate() {
            assert!(w.is_some(), "{f}: state {q} unreachable");
        }
        for p in 0..n as u32 {
            for q in p + 1..n as u32 {
                let w = distinguishing_word(&d.dfa, p, q)
                    .unwrap_or_else(|| panic!("{f}: states {p} and {q} are equivalent\n{:?}", d.dfa));
                // Replay on the semantics: access(p)·w and access(q)·w differ.
                let mut tp = access[p as usize].clone().unwrap();
                let mut tq = access[q as usize].clone().unwrap();
                tp.extend(&w);
                tq.extend(&w);
                let (vp, vq) = (valuations(&d, &tp), valuations(&d, &tq));
                assert_ne!(sat(&f, &vp), sat(&f, &vq), "{f}: states {p}, {q} by {w:?}");
            }
        }
        checked += 1;
    }
}

#[test]
fn minimal_dfas_of_equivalent_formulas_are_identical() {
    // Canonical numbering makes the minimal DFA a normal form of the language.
    for (a, b) in [
        ("last", "WX false"),
        ("!X a", "WX !a"),
        ("!(a U b)", "!a R !b"),
        ("F a", "true U a"),
        ("G a", "false R a"),
        ("a -> b", "!a | b"),
        ("a <-> b", "(a & b) | (!a & !b)"),
        ("F F a", "F a"),
        ("G G a", "G a"),
        ("X true", "!last"),
        ("G F a", "F (a & last)"),
        ("F G a", "F (a & last)"),
        ("a & !a", "a & false"),
        ("F a | !F a", "a | true"),
        ("X a & X !a", "X a & false"),
    ] {
        let (da, db) = (dfa_of(a), dfa_of(b));
        assert_eq!(da.dfa, db.dfa, "{a} vs {b}");
    }
}

// ------------------------------------------------------------------ hand-checked classics

/// Asserts the exact canonical table: aps, accepting states, and one row per state.
fn assert_table(formula: &str, aps: &[&str], accepting: &[u32], delta: &[&[u32]]) {
    let d = dfa_of(formula);
    assert_eq!(d.aps, aps, "{formula}: atoms");
    let rows: Vec<&[u32]> = d.dfa.delta.chunks(d.dfa.n_letters as usize).collect();
    assert_eq!(rows, delta, "{formula}: transitions");
    let acc: Vec<u32> = (0..d.dfa.n_states() as u32).filter(|&q| d.dfa.accepting[q as usize]).collect();
    assert_eq!(acc, accepting, "{formula}: accepting states");
    assert_eq!(d.dfa.initial, 0);
}

#[test]
fn classic_dfas_worked_out_by_hand() {
    // One atom: letter 0 = {}, letter 1 = {a}.
    // Two atoms a b: letter 0 = {}, 1 = {a}, 2 = {b}, 3 = {a, b}.
    // Numbering is breadth-first from the initial state (0) with letters ascending.

    // F a. 0: nothing yet (the empty prefix; after a non-empty a-free prefix the residual
    // is still F a and the prefix is rejected, so the same state). 1: an a was seen,
    // everything is accepted from now on.
    assert_table("F a", &["a"], &[1], &[&[0, 1], &[1, 1]]);

    // G a. 0: empty prefix. Letter {} first reaches 1: some position lacked a, the
    // rejecting sink. Letter {a} reaches 2: a at every position so far, accepting.
    assert_table("G a", &["a"], &[2], &[&[1, 2], &[1, 1], &[1, 2]]);

    // a U b. 0: still waiting for b with a everywhere so far (the empty prefix is the
    // same state: residual a U b, rejected). {} -> 1, the sink (neither a nor b);
    // {a} -> 0; {b}, {a,b} -> 2, b reached: accept everything.
    assert_table("a U b", &["a", "b"], &[2], &[&[1, 0, 2, 2], &[1, 1, 1, 1], &[2, 2, 2, 2]]);

    // G(a -> F b). 0: empty prefix (rejecting, else like 1). 1: no a waits for a b,
    // accepting. 2: an a waits for a b, rejecting; b discharges it.
    // From 0 and 1: {} -> 1, {a} -> 2, {b} -> 1, {a,b} -> 1 (b at the same position
    // satisfies F b). From 2: {} -> 2, {a} -> 2, {b}, {a,b} -> 1.
    assert_table("G(a -> F b)", &["a", "b"], &[1], &[&[1, 2, 1, 1], &[1, 2, 1, 1], &[2, 2, 1, 1]]);

    // F a & F b. 0: neither seen (also the empty prefix). 1: a seen, b owed. 2: b seen,
    // a owed. 3: both seen, accepting sink.
    assert_table("F a & F b", &["a", "b"], &[3], &[&[0, 1, 2, 3], &[1, 1, 3, 3], &[2, 3, 2, 3], &[3, 3, 3, 3]]);

    // X X a. 0: empty prefix. 1: one letter read. 2: two letters read; the third decides.
    // 3: third letter lacked a, the sink. 4: third letter had a, accept everything.
    assert_table("X X a", &["a"], &[4], &[&[1, 1], &[2, 2], &[3, 4], &[3, 3], &[4, 4]]);

    // WX false and last: no atoms, one letter (the empty valuation). 0: empty prefix.
    // 1: length 1, accepting (no next position). 2: longer, the sink.
    assert_table("WX false", &[], &[1], &[&[1], &[2], &[2]]);
    assert_table("last", &[], &[1], &[&[1], &[2], &[2]]);

    // The constants: true is the empty prefix then accept-all; false is the sink alone.
    assert_table("true", &[], &[1], &[&[1], &[1]]);
    assert_table("false", &[], &[], &[&[0]]);
}

#[test]
fn progression_terminates_on_ever_deeper_obligations() {
    // Regression: with `&` and `|` normalized only syntactically (flattened, sorted,
    // deduplicated), progressing this formula nested them one level deeper at every
    // step and the construction never ended. Semantically it is `true`: `G F ψ` asks ψ
    // at the last position, where `WX last` holds; `true R φ` is φ; and `F WX φ` holds
    // at the last position.
    let d = dfa_of("G F (WX last | G b) R F WX F a");
    assert_eq!(d.aps, ["b", "a"]);
    assert_eq!(d.dfa.accepting, [false, true]);
    assert_eq!(d.dfa.delta, [1, 1, 1, 1, 1, 1, 1, 1]);
    // The same shape, nested further.
    for f in ["G F (WX last | G b) R F WX F a U (G F (WX b | G a) R F WX F c)", "G (F (a & X G b) R (F WX F c))"] {
        let d = dfa_of(f);
        assert!(d.dfa.n_states() < 64, "{f}: {} states", d.dfa.n_states());
    }
}

#[test]
fn benchmark_formula_has_1025_states() {
    // F(a & X^10 b): the last ten positions' a-bits, plus the accepting sink.
    let d = dfa_of("F(a & X X X X X X X X X X b)");
    assert_eq!(d.dfa.n_states(), 1025);
    assert_well_formed(&d, &"F(a & X^10 b)");
}

// ------------------------------------------------------------------ the parser

fn assert_span_inside(d: &Diagnostic, input: &str) {
    let (sp, _) = d.primary.as_ref().unwrap_or_else(|| panic!("{input:?}: error without a span: {}", d.message));
    assert!(sp.start <= sp.end && sp.end <= input.len(), "{input:?}: span {sp:?} outside the input");
    assert!(input.is_char_boundary(sp.start) && input.is_char_boundary(sp.end), "{input:?}: span {sp:?} splits a char");
    assert!(matches!(d.code, Code::Syntax | Code::Keyword), "{input:?}: code {}", d.code);
    assert!(!d.message.contains("op_") && !d.message.contains("kw_"), "{input:?}: rule name in {:?}", d.message);
}

#[test]
fn the_parser_never_panics_on_random_input() {
    let mut rng = Rng::new(99);
    let chars = [
        'a', 'b', 'F', 'G', 'X', 'W', 'U', 'R', '!', '&', '|', '-', '>', '<', '(', ')', ' ', '\n', '/', ':', '0', '.',
        '1', 'é', '∧', '\u{0}', '\u{FEFF}', '{', '}', '=', ',', 't', 'e', '_',
    ];
    let tokens = [
        "scenario",
        "x",
        "states",
        "s1",
        "s2",
        "actions",
        "go",
        "initial",
        "transitions",
        "{",
        "}",
        "->",
        ":",
        "0.5",
        "1/2",
        ",",
        "label",
        "=",
        "observe",
        "|",
        "task",
        "secret",
        "objective",
        "opacity",
        "thresholds",
        "grid",
        "3",
        "x",
        "walls",
        "..",
        "(1,2)",
        "region",
        "sensor",
        "binary",
        "covers",
        "drone",
        "route",
        "move",
        "camera",
        "north",
        "variant",
        "without",
        "F",
        "G",
        "X",
        "WX",
        "U",
        "R",
        "!",
        "&",
        "<->",
        "(",
        ")",
        "true",
        "false",
        "last",
        "//c\n",
        "a",
        "b",
        "&&",
        "~",
        "é",
    ];
    let mut cases = 0;
    for i in 0..12_000 {
        let s: String = match i % 3 {
            // Random bytes, made valid UTF-8.
            0 => {
                let n = rng.below(24);
                let bytes: Vec<u8> = (0..n).map(|_| rng.next_u64() as u8).collect();
                String::from_utf8_lossy(&bytes).into_owned()
            }
            // Random characters from a set the grammar cares about.
            1 => (0..rng.below(24)).map(|_| chars[rng.below(chars.len())]).collect(),
            // Token soups, often starting like a scenario.
            _ => {
                let mut s = String::new();
                if rng.below(2) == 0 {
                    s.push_str("scenario x\n");
                }
                for _ in 0..rng.below(16) {
                    s.push_str(tokens[rng.below(tokens.len())]);
                    if rng.below(4) != 0 {
                        s.push(' ');
                    }
                }
                s
            }
        };
        if let Err(d) = parse_formula(&s) {
            assert_span_inside(&d, &s);
        }
        if let Err(d) = parse(&s) {
            assert_span_inside(&d, &s);
        }
        // Inside a scenario, as a task.
        let scen = format!("scenario x\ntask {s}\n");
        if let Err(d) = parse(&scen) {
            assert_span_inside(&d, &scen);
        }
        cases += 1;
    }
    assert!(cases >= 10_000);
}

/// Parses `input`, expects an error with `code` at `at` (a substring, its `nth`
/// occurrence, or the end of the input when `None`), and a message containing `words`.
fn bad(input: &str, code: Code, at: Option<(&str, usize)>, words: &[&str]) -> Diagnostic {
    let d = match parse_formula(input) {
        Ok(f) => panic!("{input:?} parsed as {f}"),
        Err(d) => d,
    };
    assert_eq!(d.code, code, "{input:?}: {}", d.message);
    let (sp, _) = d.primary.clone().expect("a span");
    let want = match at {
        Some((tok, nth)) => {
            let start = input.match_indices(tok).nth(nth).expect("token in input").0;
            Span::new(start, start + tok.len())
        }
        None => Span::new(input.len(), input.len()),
    };
    assert_eq!(sp, want, "{input:?}: span ({})", d.message);
    for w in words {
        assert!(d.message.contains(w), "{input:?}: {:?} lacks {w:?}", d.message);
    }
    assert!(!d.message.contains("op_") && !d.message.contains("kw_") && !d.message.contains("Rule"), "{}", d.message);
    assert_span_inside(&d, input);
    d
}

#[test]
fn bad_formulas_are_explained_in_words_at_the_right_place() {
    // Unknown operators.
    bad("a && b", Code::Syntax, Some(("&&", 0)), &["`&&` is not an operator", "write `&`"]);
    bad("a || b", Code::Syntax, Some(("||", 0)), &["`||`", "`|`"]);
    bad("a ~ b", Code::Syntax, Some(("~", 0)), &["not an operator", "`~`"]);
    bad("a => b", Code::Syntax, Some(("=>", 0)), &["`=>`", "`->`"]);
    bad("a == b", Code::Syntax, Some(("==", 0)), &["`==`", "`<->`"]);
    bad("~a", Code::Syntax, Some(("~", 0)), &["`~`", "`!`"]);
    bad("a &&& b", Code::Syntax, Some(("&&&", 0)), &["`&&&`", "`&`"]);
    bad("a $ b", Code::Syntax, Some(("$", 0)), &["an operator", "the end of the formula", "after `a`", "found `$`"]);
    // Missing operands.
    bad("a &", Code::Syntax, None, &["a formula", "after `&`", "the end of the formula"]);
    bad("F", Code::Syntax, None, &["a formula", "after `F`", "the end of the formula"]);
    bad("a U", Code::Syntax, None, &["a formula", "after `U`"]);
    bad("& a", Code::Syntax, Some(("&", 0)), &["a formula", "found `&`"]);
    bad("", Code::Syntax, None, &["a formula", "the end of the formula"]);
    // Unbalanced parentheses.
    bad("(a | b", Code::Syntax, None, &["`)`", "the end of the formula"]);
    bad("a)", Code::Syntax, Some((")", 0)), &["`)`"]);
    bad("((a)", Code::Syntax, None, &["`)`"]);
    bad("()", Code::Syntax, Some((")", 0)), &["a formula", "found `)`"]);
    // Keywords where an atom belongs.
    bad("F U", Code::Keyword, Some(("U", 0)), &["`U`"]);
    bad("G X", Code::Keyword, Some(("X", 0)), &["a formula", "after `X`"]);
    bad("a & F", Code::Keyword, Some(("F", 0)), &["a formula", "after `F`"]);
    bad("a & task", Code::Keyword, Some(("task", 0)), &["`task`"]);
    bad("a U R", Code::Keyword, Some(("R", 0)), &["`R`"]);
}

#[test]
fn keyword_diagnostics_say_why() {
    let d = parse_formula("F U").unwrap_err();
    let help = d.help.unwrap_or_default();
    assert!(help.contains("keyword"), "{help}");
}

#[test]
fn a_formula_error_in_a_scenario_points_into_the_file() {
    let src = "scenario x\nstates s t\ntask F (s | )\nsecret F t\n";
    let d = parse(src).unwrap_err();
    let (sp, _) = d.primary.clone().unwrap();
    assert_eq!(&src[sp.start..sp.end], ")", "{}", d.message);
    assert!(d.message.contains("a formula"), "{}", d.message);
}

// ------------------------------------------------------------------ `opq ltlf`

fn opq(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_opq")).args(args).output().expect("running opq");
    (out.status.code().unwrap_or(-1), String::from_utf8(out.stdout).unwrap(), String::from_utf8(out.stderr).unwrap())
}

#[test]
fn opq_ltlf_prints_the_json_contract() {
    let (code, out, err) = opq(&["ltlf", "F a", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out, "{\"aps\":[\"a\"],\"states\":2,\"initial\":0,\"accepting\":[1],\"delta\":[[0,1],[1,1]]}\n");

    let (code, out, err) = opq(&["ltlf", "a U b", "--format", "json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        v,
        serde_json::json!({"aps": ["a", "b"], "states": 3, "initial": 0, "accepting": [2],
                           "delta": [[1, 0, 2, 2], [1, 1, 1, 1], [2, 2, 2, 2]]})
    );
}

#[test]
fn opq_ltlf_json_matches_the_library_for_random_formulas() {
    let mut rng = Rng::new(5);
    for _ in 0..20 {
        let f = random::formula(&mut rng, 3, &ATOMS);
        let s = f.to_string();
        let (code, out, err) = opq(&["ltlf", &s, "--format", "json"]);
        assert_eq!(code, 0, "{s}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let d = compile(&f);
        assert_eq!(v["aps"], serde_json::json!(d.aps));
        assert_eq!(v["states"], d.dfa.n_states());
        assert_eq!(v["initial"], 0);
        let rows: Vec<Vec<u32>> = d.dfa.delta.chunks(d.dfa.n_letters as usize).map(<[u32]>::to_vec).collect();
        assert_eq!(v["delta"], serde_json::json!(rows));
    }
}

/// A structural check of the dot we print: one graph, balanced, and every line is a
/// graph attribute, a node statement or an edge between known nodes with a quoted label.
fn check_dot(dot: &str, n_states: usize) {
    let lines: Vec<&str> = dot.lines().collect();
    assert_eq!(lines.first(), Some(&"digraph dfa {"));
    assert_eq!(lines.last(), Some(&"}"));
    let node_ok = |s: &str| s == "start" || s.parse::<usize>().is_ok_and(|q| q < n_states);
    for l in &lines[1..lines.len() - 1] {
        let l = l.trim();
        assert!(l.ends_with(';'), "{l}");
        let body = &l[..l.len() - 1];
        if let Some((a, rest)) = body.split_once(" -> ") {
            assert!(node_ok(a), "{l}");
            let (b, attrs) = rest.split_once(' ').unwrap_or((rest, ""));
            assert!(node_ok(b), "{l}");
            if !attrs.is_empty() {
                assert!(attrs.starts_with("[label=\"") && attrs.ends_with("\"]"), "{l}");
                let label = &attrs[8..attrs.len() - 2];
                assert!(!label.contains('"'), "{l}");
                assert!(!label.is_empty());
            }
        } else {
            assert!(
                body.starts_with("rankdir=")
                    || body.starts_with("node [")
                    || body.starts_with("start [")
                    || body.split_once(' ').is_some_and(|(q, _)| node_ok(q)),
                "{l}"
            );
        }
    }
}

#[test]
fn opq_ltlf_prints_valid_dot_and_text() {
    let (code, out, err) = opq(&["ltlf", "G(a -> F b)", "--format", "dot"]);
    assert_eq!(code, 0, "{err}");
    check_dot(&out, 3);
    assert!(out.contains("1 [shape=doublecircle];"), "{out}");
    assert!(out.contains("start -> 0;"), "{out}");
    // Guards are small formulas over the atoms.
    assert!(out.contains("2 -> 1 [label=\"b\"];"), "{out}");
    assert!(out.contains("2 -> 2 [label=\"!b\"];"), "{out}");

    let (code, out, _) = opq(&["ltlf", "F a & F b", "--format", "text"]);
    assert_eq!(code, 0);
    assert!(out.starts_with("aps: a b\nstates: 4  initial: 0  accepting: [3]\n"), "{out}");

    let mut rng = Rng::new(11);
    for _ in 0..10 {
        let f = random::formula(&mut rng, 3, &ATOMS);
        let (code, out, err) = opq(&["ltlf", &f.to_string(), "--format", "dot"]);
        assert_eq!(code, 0, "{err}");
        check_dot(&out, compile(&f).dfa.n_states());
        // If Graphviz is installed, let it judge too.
        if let Ok(mut child) = std::process::Command::new("dot")
            .arg("-Tsvg")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
        {
            use std::io::Write;
            child.stdin.take().unwrap().write_all(out.as_bytes()).unwrap();
            let o = child.wait_with_output().unwrap();
            assert!(o.status.success(), "dot rejected:\n{out}\n{}", String::from_utf8_lossy(&o.stderr));
        }
    }
}

#[test]
fn opq_ltlf_reports_bad_formulas() {
    let (code, out, err) = opq(&["ltlf", "a &&& b", "--format", "json"]);
    assert_eq!(code, 1);
    assert!(out.is_empty());
    assert!(err.contains("opq::syntax"), "{err}");
}

#[test]
fn the_compositional_construction_agrees_with_progression() {
    // Two independent constructions of the same minimal DFA (numbered canonically, so
    // equal languages give equal tables): bottom-up over minimized sub-DFAs, and formula
    // progression over BDDs, on random formulas and on the shapes that made progression
    // build far more states than the minimal DFA has.
    let mut rng = Rng::new(0xC0_4905E_u64);
    let mut formulas: Vec<Formula> = (0..1500).map(|_| random::formula(&mut rng, 6, &ATOMS)).collect();
    for s in [
        "F (X X X a & !b)",
        "G (a -> X X X X b)",
        "(a U X X b) R (c -> X WX X a)",
        "F (WX ((true U a | a) R (b -> X X WX WX X X G WX G a))) <-> X c",
        "!(G G WX G X X !X F F X X G !c U (a R b))",
        "a U b U c U a U b",
        "a R b R c R a",
        "WX WX X G G WX a",
        "last | X last | F last",
    ] {
        formulas.push(parse_formula(s).unwrap());
    }
    for f in &formulas {
        let built = compile(f);
        let by_progression = ltlf::compile_by_progression(f, opq::limit::Limits::default()).expect("within the limits");
        assert_eq!(built, by_progression, "{f}");
    }
}
