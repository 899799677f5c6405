//! `opq design` (semantics.md §7): on random small gridworlds with 3 to 6 candidates,
//! the search's answer is the brute force's over every affordable design (each design
//! compiled on its own by `pipeline::compile`, its candidates written in as fixed sensors
//! and drones), ties included; pruning never changes the answer; the best value is
//! monotone in the budget; a design's numbers are `compile`'s bit for bit. Also the
//! design diagnostics, `compile` of a file with candidates, and the formatter.

use opq::design::{Answer, DesignOptions, TIE, design};
use opq::diag::{Code, Diagnostic};
use opq::pipeline::{self, Files, Options};
use opq::rng::Rng;

/// One random design problem: the scenario without candidates, the candidates' lines
/// (without `candidate` and `cost`), their costs, the budget.
struct Problem {
    base: String,
    lines: Vec<String>,
    costs: Vec<u64>,
    budget: u64,
    transparency: bool,
}

impl Problem {
    fn random(rng: &mut Rng) -> Problem {
        let (w, h) = (4usize, 3usize);
        let wall = 1 + rng.below(w * h - 1);
        let open: Vec<usize> = (0..w * h).filter(|&c| c != wall).collect();
        let pick = |rng: &mut Rng| open[rng.below(open.len())];
        let goal = 1 + rng.below(w * h - 1);
        let goal = if goal == wall { (goal + 1) % (w * h) } else { goal };
        let goal = if goal == 0 || goal == wall { open[open.len() - 1] } else { goal };
        let (s1, s2) = (pick(rng), pick(rng));
        let transparency = rng.below(2) == 1;
        let mut base = format!(
            "scenario random_design\ngrid {w} x {h}\nwalls {wall}\nslip 0.8\nstart 0\nregion goal = {goal}\nregion sec = {}\n",
            if s1 == s2 { format!("{s1}") } else { format!("{} {}", s1.min(s2), s1.max(s2)) }
        );
        if rng.below(2) == 0 {
            base += &format!("sensor f1 binary covers {}\n", pick(rng));
        }
        base += &format!(
            "task F goal\nsecret F sec\nobjective {}\nthresholds 0.3 0.9\n",
            if transparency { "transparency" } else { "opacity" }
        );
        let k = 3 + rng.below(4);
        let mut lines = Vec::new();
        let mut drone = false;
        for i in 0..k {
            if !drone && rng.below(4) == 0 {
                // A two-cell route along a row, between open cells.
                let routes: Vec<usize> = open.iter().copied().filter(|&c| c % w + 1 < w && c + 1 != wall).collect();
                let c = routes[rng.below(routes.len())];
                lines.push(format!("drone c{i} route {c} {} move 0.5", c + 1));
                drone = true;
                continue;
            }
            let mut cells: Vec<usize> = (0..1 + rng.below(3)).map(|_| pick(rng)).collect();
            cells.sort_unstable();
            cells.dedup();
            let kind = if rng.below(2) == 0 { "binary" } else { "precise" };
            let cells: Vec<String> = cells.iter().map(|c| c.to_string()).collect();
            lines.push(format!("sensor c{i} {kind} covers {}", cells.join(" ")));
        }
        let costs: Vec<u64> = (0..k).map(|_| 1 + rng.below(3) as u64).collect();
        let total: u64 = costs.iter().sum();
        let budget = 1 + rng.below(total as usize - 1) as u64;
        Problem { base, lines, costs, budget, transparency }
    }

    /// The file `opq design` reads.
    fn design_file(&self) -> String {
        let mut s = self.base.clone();
        for (l, c) in self.lines.iter().zip(&self.costs) {
            s += &format!("candidate {l} cost {c}\n");
        }
        s += &format!("budget {}\n", self.budget);
        s
    }

    /// The scenario of design `mask`: its candidates written in, the others left out.
    fn fixed_file(&self, mask: u64) -> String {
        let mut s = self.base.clone();
        for (i, l) in self.lines.iter().enumerate() {
            if mask >> i & 1 == 1 {
                s += l;
                s.push('\n');
            }
        }
        s
    }

    fn cost(&self, mask: u64) -> u64 {
        (0..self.costs.len()).filter(|i| mask >> i & 1 == 1).map(|i| self.costs[i]).sum()
    }

    fn maximal(&self, mask: u64, budget: u64) -> bool {
        let c = self.cost(mask);
        (0..self.costs.len()).all(|i| mask >> i & 1 == 1 || c + self.costs[i] > budget)
    }

    /// The defender's score: smaller is better.
    fn score(&self, v: f64) -> f64 {
        if self.transparency { -v } else { v }
    }
}

fn mask_of(answer: &Answer, names: &[String]) -> u64 {
    names.iter().map(|n| 1u64 << answer.candidates.iter().position(|c| &c.name == n).unwrap()).sum()
}

fn run(src: &str, budget: Option<u64>, prune: bool) -> Answer {
    run_top(src, budget, prune, 3)
}

fn run_top(src: &str, budget: Option<u64>, prune: bool, top: usize) -> Answer {
    let opts = DesignOptions { budget, prune, top, ..DesignOptions::default() };
    match design(src, &Files::default(), &opts) {
        Ok((a, _)) => a,
        Err(d) => panic!("design failed: {d:?}\n{src}"),
    }
}

/// Every design's (value, task probability) per threshold, each compiled on its own.
fn brute_force(p: &Problem) -> Vec<Vec<(f64, f64)>> {
    (0..1u64 << p.lines.len())
        .map(|m| {
            let src = p.fixed_file(m);
            let (c, _) = pipeline::compile(&src, &Options::default()).unwrap_or_else(|d| panic!("{d:?}\n{src}"));
            c.results.iter().map(|r| (r.value, r.task_probability)).collect()
        })
        .collect()
}

/// The answer at `budget` against the brute force over every design within it.
fn check_answer(p: &Problem, all: &[Vec<(f64, f64)>], a: &Answer, budget: u64, src: &str) {
    assert_eq!(a.budget, budget);
    let affordable: Vec<u64> = (0..all.len() as u64).filter(|&m| p.cost(m) <= budget).collect();
    assert_eq!(a.counts.designs, affordable.len() as u64, "{src}");
    assert_eq!(a.counts.solved + a.counts.not_solved, a.counts.designs);
    for (t, at) in a.thresholds.iter().enumerate() {
        let best = affordable.iter().map(|&m| p.score(all[m as usize][t].0)).fold(f64::INFINITY, f64::min);
        assert!(
            (p.score(at.value) - best).abs() <= TIE,
            "threshold {t}: best {} vs brute force {best}\n{src}",
            at.value
        );
        // Ties: exactly the designs within TIE of the best, each with compile's numbers.
        let mut want: Vec<u64> =
            affordable.iter().copied().filter(|&m| p.score(all[m as usize][t].0) <= best + TIE).collect();
        let mut got: Vec<u64> = at.best.iter().map(|r| mask_of(a, &r.candidates)).collect();
        want.sort_unstable();
        got.sort_unstable();
        assert_eq!(got, want, "threshold {t}: tying designs\n{src}");
        assert!(at.ties_complete);
        for r in at.best.iter().chain(&at.ranking) {
            let m = mask_of(a, &r.candidates);
            assert_eq!(
                (r.value, r.task_probability),
                all[m as usize][t],
                "design {:?} is not compile's\n{src}",
                r.candidates
            );
            assert_eq!(r.cost, p.cost(m));
            assert_eq!(r.maximal, p.maximal(m, budget));
        }
        // The cheapest tying design comes first.
        assert_eq!(at.best[0].cost, at.best.iter().map(|r| r.cost).min().unwrap());
        // The ranking: the best scores among the maximal designs, in order.
        let mut maximal: Vec<f64> =
            affordable.iter().filter(|&&m| p.maximal(m, budget)).map(|&m| p.score(all[m as usize][t].0)).collect();
        maximal.sort_by(f64::total_cmp);
        let ranked: Vec<f64> = at.ranking.iter().map(|r| p.score(r.value)).collect();
        assert_eq!(ranked, maximal[..ranked.len()].to_vec(), "threshold {t}: ranking\n{src}");
        assert_eq!(ranked.len(), maximal.len().min(at.ranking.len().max(1)));
        assert!(!ranked.is_empty());
    }
}

#[test]
fn random_designs_match_the_brute_force_with_and_without_pruning() {
    let mut rng = Rng::new(2028);
    for round in 0..10 {
        let p = Problem::random(&mut rng);
        let src = p.design_file();
        let all = brute_force(&p);
        let pruned = run(&src, None, true);
        check_answer(&p, &all, &pruned, p.budget, &src);
        let full = run(&src, None, false);
        check_answer(&p, &all, &full, p.budget, &src);
        // Pruning changes the work, never the answer.
        for (x, y) in pruned.thresholds.iter().zip(&full.thresholds) {
            assert_eq!(x.value.to_bits(), y.value.to_bits());
            assert_eq!(x.best, y.best, "round {round}\n{src}");
            assert_eq!(x.ranking, y.ranking, "round {round}\n{src}");
        }
        assert!(pruned.counts.solved <= full.counts.solved);
        assert_eq!(full.counts.solved, full.counts.designs);
        // The best value is monotone in the budget: more money never helps the robot.
        let total: u64 = p.costs.iter().sum();
        let mut previous: Option<Vec<f64>> = None;
        for b in 0..=total {
            let affordable: Vec<usize> = (0..all.len()).filter(|&m| p.cost(m as u64) <= b).collect();
            let best: Vec<f64> = (0..2)
                .map(|t| affordable.iter().map(|&m| p.score(all[m][t].0)).fold(f64::INFINITY, f64::min))
                .collect();
            if let Some(prev) = &previous {
                for t in 0..2 {
                    assert!(best[t] <= prev[t] + TIE, "budget {b}: the best got worse\n{src}");
                }
            }
            previous = Some(best);
        }
        // Another budget given on the command line.
        let b = 1 + (p.budget % total.max(1)).min(total - 1);
        if p.costs.iter().any(|&c| c <= b) {
            check_answer(&p, &all, &run(&src, Some(b), true), b, &src);
        }
    }
}

/// Many cheap candidates: the bounds of the "all but one" observers prune most maximal
/// designs, and the answer is still the brute force's.
#[test]
fn bounds_prune_without_changing_the_answer() {
    let base = "scenario many\ngrid 4 x 3\nwalls 5\nslip 0.8\nstart 0\nregion goal = 11\nregion sec = 6 7\n\
                task F goal\nsecret F sec\nobjective opacity\nthresholds 0.3 0.9\n";
    let covers = [
        "binary covers 6",
        "binary covers 7",
        "binary covers 1 2",
        "precise covers 9 10",
        "binary covers 3",
        "binary covers 8",
        "binary covers 4",
        "binary covers 10",
    ];
    let p = Problem {
        base: base.into(),
        lines: covers.iter().enumerate().map(|(i, c)| format!("sensor c{i} {c}")).collect(),
        costs: vec![1; 8],
        budget: 3,
        transparency: false,
    };
    let src = p.design_file();
    let all = brute_force(&p);
    let pruned = run_top(&src, None, true, 1);
    assert!(pruned.counts.pruned_by_bound > 0, "{:?}", pruned.counts);
    assert!(pruned.counts.solved < pruned.counts.maximal, "{:?}", pruned.counts);
    check_answer(&p, &all, &pruned, 3, &src);
    let full = run_top(&src, None, false, 1);
    for (x, y) in pruned.thresholds.iter().zip(&full.thresholds) {
        assert_eq!((&x.best, &x.ranking), (&y.best, &y.ranking));
    }
    // The sweep over budgets: each budget's best is the brute force's, and it never gets
    // worse as the budget grows.
    let (sweep, _) = opq::design::by_budget(&src, &Files::default(), &DesignOptions::default()).unwrap();
    assert_eq!(sweep.iter().map(|a| a.budget).collect::<Vec<_>>(), (1..=8).collect::<Vec<u64>>());
    for pair in sweep.windows(2) {
        for (a, b) in pair[0].thresholds.iter().zip(&pair[1].thresholds) {
            assert!(b.value <= a.value + TIE, "budget {}: {} after {}", pair[1].budget, b.value, a.value);
        }
    }
    for a in &sweep {
        for (t, at) in a.thresholds.iter().enumerate() {
            let best = (0..all.len())
                .filter(|&m| p.cost(m as u64) <= a.budget)
                .map(|m| all[m][t].0)
                .fold(f64::INFINITY, f64::min);
            assert!((at.value - best).abs() <= TIE, "budget {}: {} vs brute force {best}", a.budget, at.value);
        }
    }
}

/// The sweep over budgets starts at the cheapest candidate, so a dearer one is over its
/// first budgets: that is the sweep's doing, not the file's, and no warning says it is.
#[test]
fn the_sweep_over_budgets_warns_of_no_candidate_over_its_own_budgets() {
    let src = format!(
        "{BASE}sensor s1 binary covers 1 2\ncandidate sensor c1 binary covers 6 cost 2\n\
         candidate sensor c2 binary covers 3 7\nbudget 3\n"
    );
    let (sweep, warnings) = opq::design::by_budget(&src, &Files::default(), &DesignOptions::default()).unwrap();
    assert_eq!(sweep.iter().map(|a| a.budget).collect::<Vec<_>>(), [1, 2, 3]);
    assert!(warnings.iter().all(|d| !d.message.contains("budget")), "{warnings:#?}");
    // The same budget given to one search is the user's, and is warned of.
    let one = DesignOptions { budget: Some(1), ..DesignOptions::default() };
    let (_, warnings) = opq::design::design(&src, &Files::default(), &one).unwrap();
    assert!(warnings.iter().any(|d| d.message.contains("more than the whole budget of 1")), "{warnings:#?}");
}

fn front(src: &str) -> Vec<Diagnostic> {
    pipeline::front_end(src, None).1
}

const BASE: &str = "scenario d\ngrid 4 x 3\nwalls 5\nstart 0\nregion goal = 11\nregion sec = 6\ntask F goal\nsecret F sec\nobjective opacity\nthresholds 0.5\n";

#[test]
fn design_diagnostics() {
    // A budget no candidate fits: an error naming every candidate.
    let src = format!(
        "{BASE}candidate sensor a binary covers 1 cost 3\ncandidate sensor b binary covers 2 cost 4\nbudget 2\n"
    );
    let d = front(&src);
    let e = d.iter().find(|d| d.is_error()).expect("an error");
    assert_eq!(e.code, Code::Design);
    assert!(e.message.contains("no candidate fits the budget of 2"), "{}", e.message);
    assert_eq!(e.secondary.len(), 2);
    // One candidate dearer than the budget: a warning.
    let src =
        format!("{BASE}candidate sensor a binary covers 1 cost 3\ncandidate sensor b binary covers 2\nbudget 2\n");
    let d = front(&src);
    assert!(!opq::diag::has_errors(&d));
    assert!(d.iter().any(|d| d.code == Code::Design && d.message.contains("candidate `a` costs 3")), "{d:?}");
    // A candidate the fixed sensors already tell: a warning.
    let src = format!(
        "{BASE}sensor f precise covers 1 2\ncandidate sensor a binary covers 1\ncandidate sensor b binary covers 3\nbudget 1\n"
    );
    let d = front(&src);
    assert!(d.iter().any(|d| d.code == Code::Design && d.message.contains("candidate `a` can never change")), "{d:?}");
    assert!(!d.iter().any(|d| d.message.contains("candidate `b` can never change")), "{d:?}");
    // A duplicate name between a fixed sensor and a candidate.
    let src = format!("{BASE}sensor a binary covers 1\ncandidate sensor a binary covers 2\nbudget 1\n");
    assert!(front(&src).iter().any(|d| d.code == Code::DuplicateName));
    // A budget without candidates.
    let src = format!("{BASE}sensor a binary covers 1\nbudget 1\n");
    assert!(front(&src).iter().any(|d| d.code == Code::Design && !d.is_error()));
    // A candidate covering a wall is refused like any sensor.
    let src = format!("{BASE}candidate sensor a binary covers 5\nbudget 1\n");
    assert!(front(&src).iter().any(|d| d.code == Code::Grid && d.is_error()));
    // Candidates without a budget: `opq design` asks for one.
    let src = format!("{BASE}candidate sensor a binary covers 1\n");
    let err = design(&src, &Files::default(), &DesignOptions::default()).expect_err("refused");
    assert!(err[0].code == Code::Design && err[0].message.contains("no budget"), "{err:?}");
    // No candidates at all.
    let err = design(BASE, &Files::default(), &DesignOptions::default()).expect_err("refused");
    assert_eq!(err[0].code, Code::Design);
    // A design named on the command line that is not one.
    let src =
        format!("{BASE}candidate sensor a binary covers 1\ncandidate sensor b binary covers 2 cost 2\nbudget 2\n");
    let (a, _) = design(&src, &Files::default(), &DesignOptions::default()).unwrap();
    assert!(a.design_named(&["a".into()]).is_ok());
    assert_eq!(a.design_named(&["c".into()]).unwrap_err().code, Code::Design);
    assert!(a.design_named(&["a".into(), "b".into()]).unwrap_err().message.contains("over the budget"));
}

#[test]
fn too_many_designs_are_refused_before_solving() {
    let mut src = BASE.to_string();
    for i in 0..8 {
        src += &format!("candidate sensor c{i} binary covers {}\n", i + 1 + usize::from(i >= 4));
    }
    src += "budget 4\n";
    let opts = DesignOptions { max_designs: 20, ..DesignOptions::default() };
    let err = design(&src, &Files::default(), &opts).expect_err("refused");
    assert_eq!(err[0].code, Code::Limit);
    assert!(err[0].message.contains("70 maximal designs of 8 candidates within budget 4"), "{}", err[0].message);
    // The budget is the primary label, every candidate a secondary one.
    assert!(err[0].primary.is_some());
    assert_eq!(err[0].secondary.len(), 8);
}

#[test]
fn a_design_that_does_not_compile_is_named() {
    // The drone multiplies the states past the limit; the designs without it compile.
    let src =
        format!("{BASE}candidate sensor a binary covers 1\ncandidate drone d route 1 2 3 move 0.5 cost 2\nbudget 2\n");
    let mut opts = DesignOptions::default();
    opts.compile.limits = opq::limit::Limits { max_states: 30 };
    let err = design(&src, &Files::default(), &opts).expect_err("refused");
    assert!(err.iter().any(|d| d.code == Code::Limit), "{err:?}");
    let last = err.last().unwrap();
    assert_eq!(last.code, Code::Design);
    assert!(last.message.contains("stopped at the design a:"), "{}", last.message);
}

#[test]
fn compile_deploys_no_candidate_and_says_so() {
    let fixed = format!("{BASE}sensor f binary covers 1 2\n");
    let with = format!("{fixed}candidate sensor a precise covers 6 7\nbudget 1\n");
    let (c1, w1) = pipeline::compile(&with, &Options::default()).unwrap();
    let (c2, _) = pipeline::compile(&fixed, &Options::default()).unwrap();
    assert!(w1.iter().any(|d| d.code == Code::Design && d.message.contains("not deployed")), "{w1:?}");
    assert_eq!(c1.results[0].value.to_bits(), c2.results[0].value.to_bits());
    assert_eq!(c1.stats.opaque_dfa_states, c2.stats.opaque_dfa_states);
}

#[test]
fn the_formatter_keeps_candidates_on_one_line() {
    let src = format!(
        "{BASE}candidate   sensor a binary covers 1 cost 2\ncandidate drone d route 1 2 move 0.5   camera south cost 3\nbudget 4\n"
    );
    let out = opq::formatter::format(&src).unwrap();
    assert!(out.contains("candidate sensor a binary covers 1 cost 2\n"), "{out}");
    assert!(out.contains("candidate drone d route 1 2 move 0.5 camera south cost 3\n"), "{out}");
    assert_eq!(opq::formatter::format(&out).unwrap(), out);
}

/// The guide's picture of the power plant's best design is what `opq design -o` draws.
#[test]
fn the_guide_shows_what_opq_design_draws() {
    let root = env!("CARGO_MANIFEST_DIR");
    let src = std::fs::read_to_string(format!("{root}/examples/power_plant_design.opq")).unwrap();
    let (a, _) = design(&src, &Files::default(), &DesignOptions::default()).unwrap();
    let first = &a.thresholds[0];
    // The cheapest best design: the binary sensor on the data center and the precise one
    // on the drone's corridor.
    assert_eq!(first.best[0].candidates, ["b1", "p1"]);
    let svg = opq::report::design::svg(&a, first.best[0].mask, first.threshold);
    let stored = std::fs::read_to_string(format!("{root}/docs/power_plant_design.svg")).unwrap();
    assert!(
        svg == stored,
        "docs/power_plant_design.svg is stale: opq design examples/power_plant_design.opq -o docs/power_plant_design.svg"
    );
    assert!(svg.contains(">candidate sensor b1 (binary)") && svg.contains(">candidate sensor p1 (precise)"));
}
