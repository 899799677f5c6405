//! The front end's fast constructions against their plain definitions, on random
//! scenarios (explicit MDPs with end components everywhere, and small grids with sensors
//! and drones):
//! - the opaque-observation DFA of the pipeline (per-letter buckets, interned subsets)
//!   equals the paper's construction: the two NFAs of Def. 6 intersected, determinized
//!   and minimized;
//! - the splitter-driven bisimulation of the product MDP gives exactly the partition (and
//!   so the quotient) of plain signature refinement, which splits every class by every
//!   state's signature until a round splits nothing;
//! - that partition is a bisimulation: members of a class offer the same actions and
//!   rewards and move into each class with the same probability.

use opq::pipeline::build;
use opq::product::{ProductMdp, bisim};
use opq::sim::Rng;

#[path = "support/random_scenario.rs"]
mod random_scenario;
use random_scenario::scenario;

/// A small random grid: walls, a slip, a binary and sometimes a precise sensor, and
/// sometimes a drone, with reach formulas over random regions.
fn grid(rng: &mut Rng) -> String {
    let (w, h) = (2 + rng.below(3), 2 + rng.below(3));
    let n = w * h;
    let cell = |rng: &mut Rng| 1 + rng.below(n - 1);
    let mut s = format!("scenario g\ngrid {w} x {h}\nslip 0.{}\nstart 0\n", 5 + rng.below(4));
    s += &format!("region A = {}\nregion B = {}\nregion C = {}\n", cell(rng), cell(rng), cell(rng));
    s += &format!("sensor s1 binary covers {} {}\n", cell(rng), cell(rng));
    if rng.below(2) == 0 {
        s += &format!("sensor s2 precise covers {}\n", cell(rng));
    }
    if rng.below(3) == 0 {
        let a = rng.below(n - w);
        s += &format!("drone d route {a} {} move 0.6 camera north\n", a + w);
    }
    let formula = |rng: &mut Rng| match rng.below(3) {
        0 => "F A & F B",
        1 => "F C",
        _ => "!A U B",
    };
    s += &format!("task {}\nsecret {}\nobjective opacity\nthresholds 0.5\n", formula(rng), formula(rng));
    s
}

/// Whether `class` is a bisimulation of `p`, checked from the definition.
fn is_bisimulation(p: &ProductMdp, class: &[u32]) -> bool {
    // Per choice: action, task reward, opaque reward, and the rounded successors.
    type Profile = Vec<(u32, bool, bool, Vec<(u32, u64)>)>;
    let profile = |v: u32| -> Profile {
        p.choices(v)
            .map(|c| {
                let mut to: Vec<(u32, f64)> =
                    p.succs(c).map(|e| (class[p.succ_target[e] as usize], p.succ_prob.get(e))).collect();
                to.sort_by_key(|x| x.0);
                let mut sums: Vec<(u32, u64)> = Vec::new();
                let mut i = 0;
                while i < to.len() {
                    let b = to[i].0;
                    let s: f64 = to[i..].iter().take_while(|x| x.0 == b).map(|x| x.1).sum();
                    i += to[i..].iter().take_while(|x| x.0 == b).count();
                    sums.push((b, (s * 1e9).round() as u64));
                }
                (p.choice_action[c], p.task_reward[c], p.opaque_reward[c], sums)
            })
            .collect()
    };
    let mut first: Vec<Option<u32>> = vec![None; p.n_states()];
    (0..p.n_states() as u32).all(|v| {
        let b = class[v as usize] as usize;
        let r = *first[b].get_or_insert(v);
        profile(r) == profile(v)
    })
}

#[test]
fn the_fast_front_end_equals_the_plain_constructions_on_random_scenarios() {
    let mut rng = Rng::new(4242);
    let (mut merged, mut with_drones) = (0, 0);
    for case in 0..240 {
        let src = if case % 2 == 0 { scenario(&mut rng) } else { grid(&mut rng) };
        let (b, _) = build(&src, None).unwrap_or_else(|d| panic!("case {case}: {}\n{src}", d[0].message));
        with_drones += src.contains("drone") as usize;
        let by_pairs = opq::opacity::build_by_intersection(&b.mdp, &b.secret);
        assert_eq!(b.opaque.dfa, by_pairs, "case {case}: opaque DFA\n{src}");

        let fast = bisim::quotient(&b.product);
        let plain = bisim::quotient_by_rounds(&b.product);
        assert_eq!(fast.class_of, plain.class_of, "case {case}: partitions differ\n{src}");
        // Tiny batches: many classes per batch, big classes over many batches, threads.
        let batched = bisim::quotient_in_batches(&b.product, 1 + case % 7, 2).expect("a small quotient fits in memory");
        assert_eq!(batched.class_of, plain.class_of, "case {case}: partitions differ in batches\n{src}");
        assert_eq!(fast.mdp.states, plain.mdp.states, "case {case}\n{src}");
        assert_eq!(fast.mdp.succ_target, plain.mdp.succ_target, "case {case}\n{src}");
        assert_eq!(fast.mdp.succ_prob, plain.mdp.succ_prob, "case {case}\n{src}");
        assert_eq!(fast.mdp.choice_action, plain.mdp.choice_action, "case {case}\n{src}");
        assert!(is_bisimulation(&b.product, &fast.class_of), "case {case}: not a bisimulation\n{src}");
        merged += (fast.mdp.n_states() < b.product.n_states()) as usize;
    }
    // The cases must exercise what they test: quotients that merge, and drones.
    assert!(merged > 100 && with_drones > 20, "{merged} quotients merged states, {with_drones} cases with drones");
}
