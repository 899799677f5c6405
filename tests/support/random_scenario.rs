//! A random explicit scenario, shared by the tests that run many of them.

use opq::sim::Rng;

/// `n` states, actions `a b`, each row one to three successors (often a self-loop, so
/// end components abound), observation classes at random, the task and the secret
/// "reach" or "avoid" formulas over random states.
pub fn scenario(rng: &mut Rng) -> String {
    let n = 3 + rng.below(6);
    let mut s = String::from("scenario random\n");
    s +=
        &format!("states {}\nactions a b\ninitial s0\n", (0..n).map(|i| format!("s{i}")).collect::<Vec<_>>().join(" "));
    s += "transitions {\n";
    for i in 0..n {
        for a in ["a", "b"] {
            let k = 1 + rng.below(3);
            let mut targets: Vec<usize> = (0..k).map(|_| rng.below(n)).collect();
            if rng.below(3) == 0 {
                targets[0] = i; // a self-loop
            }
            targets.sort_unstable();
            targets.dedup();
            let weights: Vec<u64> = targets.iter().map(|_| 1 + rng.below(4) as u64).collect();
            let total: u64 = weights.iter().sum();
            let succ: Vec<String> = targets.iter().zip(&weights).map(|(t, w)| format!("s{t}: {w}/{total}")).collect();
            s += &format!("  s{i} {a} -> {}\n", succ.join(", "));
        }
    }
    s += "}\n";
    let classes = 1 + rng.below(n);
    let mut class_of: Vec<usize> = (0..n).map(|_| rng.below(classes)).collect();
    class_of[0] = 0;
    let groups: Vec<String> = (0..classes)
        .map(|c| (0..n).filter(|&i| class_of[i] == c).map(|i| format!("s{i}")).collect::<Vec<_>>().join(" "))
        .filter(|g| !g.is_empty())
        .collect();
    s += &format!("observe {{ {} }}\n", groups.join(" | "));
    let formula = |rng: &mut Rng| match rng.below(4) {
        0 => format!("G !s{}", rng.below(n)),
        1 => format!("F s{} & F s{}", rng.below(n), rng.below(n)),
        _ => format!("F s{}", 1 + rng.below(n - 1)),
    };
    s += &format!("task {}\nsecret {}\n", formula(rng), formula(rng));
    s
}
