//! LTLf → minimal DFA speed, in release: `cargo bench --bench ltlf`.
//!
//! (a) 1,000 random formulas of depth at most 5 over the atoms `a b c`, using every
//!     operator; target: under 1 s in total.
//! (b) `F(a & X X X X X X X X X X b)`, whose minimal DFA has 1,025 states; target: under
//!     50 ms.
//!
//! Each figure is the best of several runs (the machine is shared), with the median.

use opq::ltlf::{compile, random};
use opq::sim::Rng;
use opq::syntax::ast::Formula;
use opq::syntax::parse_formula;
use std::time::{Duration, Instant};

const ATOMS: [&str; 3] = ["a", "b", "c"];

fn best_and_median(mut times: Vec<Duration>) -> (Duration, Duration) {
    times.sort();
    (times[0], times[times.len() / 2])
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() {
    // (a) 1,000 random formulas.
    let mut rng = Rng::new(0x5EED);
    let formulas: Vec<Formula> = (0..1_000).map(|_| random::formula(&mut rng, 5, &ATOMS)).collect();
    let (mut total_states, mut largest) = (0usize, 0usize);
    let mut times = Vec::new();
    for run in 0..7 {
        let t = Instant::now();
        for f in &formulas {
            let d = compile(f).expect("at most 3 atoms");
            if run == 0 {
                total_states += d.dfa.n_states();
                largest = largest.max(d.dfa.n_states());
            }
            std::hint::black_box(d);
        }
        times.push(t.elapsed());
    }
    let (best, median) = best_and_median(times);
    println!(
        "(a) 1000 random formulas (depth <= 5, atoms a b c): best {:.1} ms, median {:.1} ms  \
         [target < 1000 ms: {}]  ({} minimal states in all, largest {}; {:.1} µs per formula)",
        ms(best),
        ms(median),
        if best < Duration::from_secs(1) { "met" } else { "MISSED" },
        total_states,
        largest,
        best.as_secs_f64() * 1e6 / 1_000.0
    );

    // (b) F(a & X^10 b).
    let src = "F(a & X X X X X X X X X X b)";
    let f = parse_formula(src).expect("parses");
    let mut times = Vec::new();
    for _ in 0..15 {
        let t = Instant::now();
        let d = compile(&f).expect("two atoms");
        times.push(t.elapsed());
        assert_eq!(d.dfa.n_states(), 1025, "{src}: minimal DFA size");
    }
    let (best, median) = best_and_median(times);
    println!(
        "(b) {src}: 1025 states, best {:.2} ms, median {:.2} ms  [target < 50 ms: {}]",
        ms(best),
        ms(median),
        if best < Duration::from_millis(50) { "met" } else { "MISSED" }
    );

    // For scale: the same shape with more X's (2^n + 1 states).
    for n in [12usize, 14] {
        let src = format!("F(a & {}b)", "X ".repeat(n));
        let f = parse_formula(&src).expect("parses");
        let t = Instant::now();
        let d = compile(&f).expect("two atoms");
        let el = t.elapsed();
        assert_eq!(d.dfa.n_states(), (1 << n) + 1);
        println!("    F(a & X^{n} b): {} states in {:.1} ms", d.dfa.n_states(), ms(el));
    }
}
