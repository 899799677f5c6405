//! Noisy sensors (semantics.md §3c): sensors and cameras that miss and raise false
//! alarms, and explicit states that may be taken for other classes.
//!
//! - a noise probability of 0 is the noiseless scenario exactly: every shipped example
//!   and variant, with `miss 0` (and `false 0`) added to each sensor and camera
//!   textually, gives the same sizes and bit-for-bit the same values;
//! - more noise never lowers the best opacity, for fixed sensors;
//! - a brute force over runs (plays with their observation words, drawn from the noise
//!   tables written here, not from the compiler's MDP) on random layered explicit
//!   scenarios and on random small grids gives `PH` of the uniform policy and of the LP's
//!   optimum policy exactly;
//! - the opaque DFA equals the explicit intersection of Def. 6 built from the
//!   nondeterministic transducer;
//! - the simulation, which draws the symbols and follows the observer's estimate with the
//!   support, agrees with the exact values.

#[path = "support/schema.rs"]
mod schema;
#[path = "support/shipped.rs"]
mod shipped;
use opq::diag::{Code, Severity};
use opq::pipeline::{Built, Options, build, compile};
use opq::policy::evaluate::{evaluate, uniform};
use opq::product::{ProductState, STOP};
use opq::sim::Rng;
use opq::syntax::ast::{DeclKind, Objective, SensorKind, VariantItem};
use std::collections::HashMap;
use std::path::Path;

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// `src` with `clause(kind)` written after every sensor and drone declaration (those in
/// variants too); `kind` is `None` for a drone. An explicit scenario gets a `noise` row
/// for every state that keeps its own class surely and gives another state's class
/// probability 0.
fn with_noise(src: &str, clause: impl Fn(Option<SensorKind>) -> String) -> String {
    let ast = opq::syntax::parse(src).expect("the example parses");
    let mut inserts: Vec<(usize, String)> = Vec::new();
    let mut decls: Vec<&opq::syntax::ast::Decl> = Vec::new();
    for d in &ast.decls {
        decls.push(d);
        if let DeclKind::Variant { items, .. } = &d.kind {
            decls.extend(items.iter().filter_map(|i| if let VariantItem::Decl(d) = i { Some(d) } else { None }));
        }
    }
    let mut states: Vec<String> = Vec::new();
    let mut classes: Vec<Vec<String>> = Vec::new();
    for d in decls {
        match &d.kind {
            // A declaration that is noisy already keeps its noise.
            DeclKind::Sensor { kind, noise, .. } if noise.is_empty() => {
                inserts.push((d.span.end, format!(" {}", clause(Some(*kind)))))
            }
            DeclKind::Drone { noise, .. } if noise.is_empty() => {
                inserts.push((d.span.end, format!(" {}", clause(None))))
            }
            DeclKind::States(ids) => states.extend(ids.iter().map(|i| i.name.clone())),
            DeclKind::Observe(cs) => {
                classes.extend(cs.iter().map(|c| c.states.iter().map(|i| i.name.clone()).collect()))
            }
            DeclKind::Model { .. } => return src.to_string(),
            _ => {}
        }
    }
    inserts.sort_by_key(|x| std::cmp::Reverse(x.0));
    let mut out = src.to_string();
    for (at, text) in inserts {
        out.insert_str(at, &text);
    }
    if !states.is_empty() {
        // Each state keeps its class surely; another class gets probability 0.
        let rows: Vec<String> = states
            .iter()
            .map(|s| match classes.iter().find(|c| !c.contains(s)) {
                Some(other) => format!("  {s} -> {s}, {}: 0", other[0]),
                None => format!("  {s} -> {s}"),
            })
            .collect();
        out.push_str(&format!("\nnoise {{\n{}\n}}\n", rows.join("\n")));
    }
    out
}

/// The figures a change of noise must leave alone when the noise is 0.
fn sizes(mdp: &opq::model::Mdp, opaque: &opq::opacity::OpaqueDfa, product: &opq::product::ProductMdp) -> [usize; 6] {
    [
        mdp.n_states(),
        mdp.n_transitions(),
        mdp.obs_names.len(),
        opaque.dfa.n_states(),
        product.n_states(),
        product.n_choices(),
    ]
}

#[test]
fn noise_zero_is_the_noiseless_scenario_exactly() {
    let mut compared = 0;
    for path in shipped::scenarios() {
        let src = std::fs::read_to_string(Path::new(ROOT).join(&path)).unwrap();
        let zero = with_noise(&src, |k| match k {
            Some(SensorKind::Binary) => "miss 0 false 0".into(),
            _ => "miss 0".into(),
        });
        if zero == src {
            continue; // an imported model
        }
        let (base, _) = opq::pipeline::front_end(&src, None);
        let variants = base.map(|c| c.variants).unwrap_or_default();
        for variant in std::iter::once(None).chain(variants.iter().map(|v| Some(v.as_str()))) {
            let label = format!("{} {variant:?}", path.display());
            // A compilation keeps the MDP, the opaque DFA and the product it solved on.
            let opts = Options { variant: variant.map(str::to_string), ..Options::default() };
            // The two compiles side by side: together they are most of this test's time.
            let ((ca, _), (cb, _)) = std::thread::scope(|s| {
                let b = s.spawn(|| compile(&zero, &opts));
                let a = compile(&src, &opts).unwrap_or_else(|d| panic!("{label}: {:?}", d[0].message));
                let b = b.join().unwrap().unwrap_or_else(|d| panic!("{label} with noise 0: {:?}", d[0].message));
                (a, b)
            });
            assert_eq!(ca.mdp.noisy, cb.mdp.noisy, "{label}: noise 0 is no noise");
            assert_eq!(sizes(&ca.mdp, &ca.opaque, &ca.product), sizes(&cb.mdp, &cb.opaque, &cb.product), "{label}");
            assert_eq!(ca.mdp.succ_prob, cb.mdp.succ_prob, "{label}");
            assert_eq!(ca.mdp.succ_obs, cb.mdp.succ_obs, "{label}");
            assert_eq!(ca.mdp.obs_names, cb.mdp.obs_names, "{label}");
            assert_eq!(ca.product.succ_prob, cb.product.succ_prob, "{label}");
            for (x, y) in ca.results.iter().zip(&cb.results) {
                assert_eq!(x.value.to_bits(), y.value.to_bits(), "{label} at {}", x.threshold);
                assert_eq!(x.task_probability.to_bits(), y.task_probability.to_bits(), "{label}");
                compared += 1;
            }
        }
    }
    assert!(compared >= 30, "only {compared} values compared");
}

// ------------------------------------------------------------------ random grids

/// A random small gridworld: up to 4 x 3 cells, a wall or two, an alarm, one to three
/// sensors (binary or precise) and sometimes a one- or two-cell drone; the given noise
/// clause after each sensor and camera (`{m}` and `{f}` stand for the probabilities).
struct RandomGrid {
    width: usize,
    height: usize,
    body: String,
    sensors: Vec<(String, bool, Vec<usize>)>,
    drone: Option<Vec<usize>>,
}

fn random_grid(rng: &mut Rng) -> RandomGrid {
    let (width, height) = (2 + rng.below(3), 2 + rng.below(2));
    let cells = width * height;
    let start = rng.below(cells);
    let mut walls = Vec::new();
    let mut alarm = None;
    for c in 0..cells {
        if c != start && rng.below(6) == 0 {
            walls.push(c);
        } else if c != start && alarm.is_none() && rng.below(5) == 0 {
            alarm = Some(c);
        }
    }
    let open: Vec<usize> = (0..cells).filter(|c| !walls.contains(c)).collect();
    let pick = |rng: &mut Rng| open[rng.below(open.len())];
    let mut body = format!("scenario g\ngrid {width} x {height}\nslip 0.8\nstart {start}\n");
    if !walls.is_empty() {
        body += &format!("walls {}\n", walls.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" "));
    }
    if let Some(a) = alarm {
        body += &format!("alarms {a}\n");
    }
    let (goal, hide) = (pick(rng), pick(rng));
    body += &format!("region goal = {goal}\nregion hide = {hide}\n");
    let mut sensors = Vec::new();
    for k in 0..1 + rng.below(3) {
        let mut cover: Vec<usize> = (0..1 + rng.below(3)).map(|_| pick(rng)).collect();
        cover.sort_unstable();
        cover.dedup();
        sensors.push((format!("s{k}"), rng.below(3) != 0, cover));
    }
    // A drone on one open cell, or on two neighbouring open cells.
    let drone = if rng.below(3) == 0 {
        let c = pick(rng);
        let east = c + 1;
        Some(if c % width + 1 < width && open.contains(&east) && rng.below(2) == 0 { vec![c, east] } else { vec![c] })
    } else {
        None
    };
    let task = ["F goal", "G !alarm", "F goal | F hide"][rng.below(3)];
    let secret = ["F hide", "G !hide", "F hide & F goal"][rng.below(3)];
    body += &format!("task {task}\nsecret {secret}\n");
    RandomGrid { width, height, body, sensors, drone }
}

impl RandomGrid {
    /// The scenario with each binary sensor's noise `(miss, false)`, each precise
    /// sensor's and the camera's miss.
    fn source(&self, miss: &[f64], false_alarm: &[f64], camera_miss: f64) -> String {
        let mut s = self.body.clone();
        for (i, (name, binary, cover)) in self.sensors.iter().enumerate() {
            let cells = cover.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" ");
            let kind = if *binary { "binary" } else { "precise" };
            s += &format!("sensor {name} {kind} covers {cells} miss {}", miss[i]);
            if *binary {
                s += &format!(" false {}", false_alarm[i]);
            }
            s.push('\n');
        }
        if let Some(route) = &self.drone {
            let cells = route.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" ");
            s += &format!("drone d route {cells} move 0.5 miss {camera_miss}\n");
        }
        s
    }
    fn n(&self) -> usize {
        self.width * self.height
    }
}

fn quiet(src: &str) -> Built {
    let (b, _) = build(src, None).unwrap_or_else(|d| panic!("{:?}\n{src}", d[0].message));
    b
}

#[test]
fn more_noise_never_lowers_the_best_opacity() {
    let mut rng = Rng::new(27);
    let ts = vec![0.0, 0.3, 0.6, 0.9];
    let (mut compared, mut raised) = (0, 0);
    for case in 0..40 {
        let g = random_grid(&mut rng);
        let k = g.sensors.len();
        // A ladder of noise, each rung at least as noisy as the one before in every sensor.
        let mut rungs: Vec<(Vec<f64>, Vec<f64>, f64)> = vec![(vec![0.0; k], vec![0.0; k], 0.0)];
        for _ in 0..3 {
            let (m, f, c) = rungs.last().unwrap().clone();
            let up = |x: f64, rng: &mut Rng| {
                if rng.below(2) == 0 { x } else { (x + 0.1 * (1 + rng.below(3)) as f64).min(0.9) }
            };
            let m: Vec<f64> = m.iter().map(|&x| up(x, &mut rng)).collect();
            let f: Vec<f64> = f.iter().map(|&x| up(x, &mut rng)).collect();
            let c = up(c, &mut rng);
            rungs.push((m, f, c));
        }
        for observer in ["clock", "events"] {
            let mut last: Option<Vec<f64>> = None;
            for (m, f, c) in &rungs {
                let src = format!("{}observer {observer}\n", g.source(m, f, *c));
                let opts =
                    Options { objective: Some(Objective::Opacity), thresholds: Some(ts.clone()), ..Options::default() };
                let vals: Vec<Option<f64>> = ts
                    .iter()
                    .map(|&t| {
                        let o = Options { thresholds: Some(vec![t]), ..opts.clone() };
                        compile(&src, &o).ok().map(|(c, _)| c.results[0].value)
                    })
                    .collect();
                let vals: Vec<f64> = vals.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect();
                if let Some(prev) = &last {
                    for (i, (&a, &b)) in prev.iter().zip(&vals).enumerate() {
                        if a.is_nan() || b.is_nan() {
                            continue; // infeasible: the task does not depend on the noise
                        }
                        assert!(b >= a - 1e-7, "case {case} {observer} at {}: {a} -> {b}\n{src}", ts[i]);
                        compared += 1;
                        raised += (b > a + 1e-7) as usize;
                    }
                }
                last = Some(vals);
            }
        }
    }
    eprintln!("{compared} comparisons, {raised} where more noise raised the best opacity");
    assert!(compared > 300 && raised > 20, "{compared} comparisons, {raised} raised");
}

/// `E(· | s')` of a grid from its declarations alone: the readings' tuples (as the
/// observation names print them) with their probabilities.
fn grid_emissions(b: &Built, g: &RandomGrid, target: u32) -> Vec<(String, f64)> {
    let opq::check::ModelSpec::Grid(spec) = &b.checked.model else { unreachable!() };
    let name = &b.mdp.state_names[target as usize];
    let cell: usize = name.split('(').next().unwrap().parse().unwrap();
    let mut out: Vec<(Vec<String>, f64)> = vec![(Vec::new(), 1.0)];
    let mut push = |alts: Vec<(String, f64)>| {
        out = out
            .iter()
            .flat_map(|(w, p)| {
                alts.iter().filter(|a| a.1 > 0.0).map(move |(a, q)| {
                    let mut w = w.clone();
                    w.push(a.clone());
                    (w, p * q)
                })
            })
            .collect();
    };
    for s in &spec.sensors {
        let covered = s.cover.contains(&(cell as u32));
        push(match (s.kind, covered) {
            (SensorKind::Binary, true) => {
                vec![(format!("{}:on", s.name), 1.0 - s.miss), (format!("{}:off", s.name), s.miss)]
            }
            (SensorKind::Binary, false) => {
                vec![(format!("{}:off", s.name), 1.0 - s.false_alarm), (format!("{}:on", s.name), s.false_alarm)]
            }
            (SensorKind::Precise, true) => {
                vec![(format!("{}:{cell}", s.name), 1.0 - s.miss), (format!("{}:-", s.name), s.miss)]
            }
            (SensorKind::Precise, false) => vec![(format!("{}:-", s.name), 1.0)],
        });
    }
    if g.drone.is_some() {
        let d = &spec.drones[0];
        let at: usize = name.split("d@").nth(1).unwrap().split(['>', ' ']).next().unwrap().parse().unwrap();
        // No camera offsets: the camera sees the drone's own cell.
        if at == cell {
            push(vec![(format!("d@{at}:{cell}"), 1.0 - d.miss), (format!("d@{at}:-"), d.miss)]);
        } else {
            push(vec![(format!("d@{at}:-"), 1.0)]);
        }
    }
    out.into_iter().map(|(w, p)| (w.join(" "), p)).collect()
}

/// The observer's estimate after a symbol: every `(s', q')` that some pair of the set
/// reaches by a move of positive probability whose target may emit `o`
/// (`emits(s', o)`), closed under moves that may emit nothing.
fn step_estimate(
    b: &Built,
    set: &[(u32, u32)],
    o: Option<u32>,
    emits: &dyn Fn(u32, Option<u32>) -> bool,
) -> Vec<(u32, u32)> {
    let letters = b.secret.letters(&b.mdp);
    let mut out: Vec<(u32, u32)> = Vec::new();
    for &(s, q) in set {
        for r in b.mdp.rows(s) {
            for e in b.mdp.succs(r) {
                let t = b.mdp.succ_target[e];
                if b.mdp.succ_prob[e] > 0.0 && emits(t, o) {
                    out.push((t, b.secret.dfa.next(q, letters[t as usize])));
                }
            }
        }
    }
    out.sort_unstable();
    out.dedup();
    if o.is_none() {
        return out;
    }
    // ε-closure.
    let mut i = 0;
    while i < out.len() {
        let more = step_estimate(b, &out[i..=i], None, emits);
        for x in more {
            if !out.contains(&x) {
                out.push(x);
            }
        }
        i += 1;
    }
    out.sort_unstable();
    out
}

/// An observer's estimate: `(MDP state, secret DFA state)` pairs, sorted.
type Estimate = Vec<(u32, u32)>;
/// A policy: per product state, its choices with their probabilities.
type Dist = Vec<Vec<(u32, f64)>>;

/// `PH` of the policy `dist` by a forward sweep over runs merged by (product state,
/// observer's estimate): every move is drawn from the MDP's dynamics (the successor
/// probabilities summed per target) and the noise model given by `emit`, symbol by symbol;
/// the run is opaque iff its estimate at the stop holds both secret outcomes. The policy's
/// memory is the product state, found from the symbol drawn. Returns `PH` and the mass
/// still running after `steps` moves (an upper bound on the error).
fn sweep(
    b: &Built,
    dist: &[Vec<(u32, f64)>],
    emit: &dyn Fn(u32) -> Vec<(Option<u32>, f64)>,
    steps: usize,
) -> (f64, f64) {
    let p = &b.product;
    let index: HashMap<ProductState, u32> = p.states.iter().enumerate().map(|(i, &v)| (v, i as u32)).collect();
    let tl = b.task.letters(&b.mdp);
    let sl = b.secret.letters(&b.mdp);
    // Each state's readings, drawn once: the sweep asks for them at every step.
    let emitted: Vec<Vec<(Option<u32>, f64)>> = (0..b.mdp.n_states() as u32).map(emit).collect();
    let emits = |t: u32, o: Option<u32>| emitted[t as usize].iter().any(|&(x, q)| x == o && q > 0.0);
    // The start move: `⋊`, then every initial state entered.
    let qo = b.opaque.dfa.next(b.product.states[0].opaque, b.opaque.start_letter());
    let init: Vec<(u32, u32)> =
        b.mdp.initial.iter().map(|&(s, _)| (s, b.secret.dfa.next(b.secret.dfa.initial, sl[s as usize]))).collect();
    let mut init = init;
    init.sort_unstable();
    init.dedup();
    let init_set = {
        // Closed under silent moves.
        let mut set = init.clone();
        let mut i = 0;
        while i < set.len() {
            for x in step_estimate(b, &set[i..=i], None, &emits) {
                if !set.contains(&x) {
                    set.push(x);
                }
            }
            i += 1;
        }
        set.sort_unstable();
        set
    };
    let mut front: HashMap<(u32, Vec<(u32, u32)>), f64> = HashMap::new();
    for &(s0, pr) in &b.mdp.initial {
        let v = ProductState { mdp: s0, task: b.task.dfa.next(b.task.dfa.initial, tl[s0 as usize]), opaque: qo };
        *front.entry((index[&v], init_set.clone())).or_default() += pr;
    }
    let mut ph = 0.0;
    // The estimate after each (estimate, symbol), by symbol.
    let mut cache: HashMap<Option<u32>, HashMap<Estimate, Estimate>> = HashMap::new();
    for _ in 0..steps {
        let mut next: HashMap<(u32, Vec<(u32, u32)>), f64> = HashMap::new();
        let mut keys: Vec<_> = front.into_iter().collect();
        keys.sort_by(|a, b| a.0.cmp(&b.0));
        for ((v, set), pr) in keys {
            let st = p.states[v as usize];
            for &(c, q) in &dist[v as usize] {
                if q <= 0.0 {
                    continue;
                }
                if p.choice_action[c as usize] == STOP {
                    let both = set.iter().any(|&(_, x)| b.secret.dfa.accepting[x as usize])
                        && set.iter().any(|&(_, x)| !b.secret.dfa.accepting[x as usize]);
                    if both {
                        ph += pr * q;
                    }
                    continue;
                }
                let a = p.choice_action[c as usize];
                let row = b.mdp.rows(st.mdp).find(|&r| b.mdp.row_action[r] == a).unwrap();
                let mut to: Vec<(u32, f64)> = Vec::new();
                for e in b.mdp.succs(row) {
                    match to.iter_mut().find(|x| x.0 == b.mdp.succ_target[e]) {
                        Some(x) => x.1 += b.mdp.succ_prob[e],
                        None => to.push((b.mdp.succ_target[e], b.mdp.succ_prob[e])),
                    }
                }
                for (t, pt) in to {
                    for &(o, po) in &emitted[t as usize] {
                        if po <= 0.0 {
                            continue;
                        }
                        let letter = o.or(b.mdp.silent).unwrap();
                        let w = ProductState {
                            mdp: t,
                            task: b.task.dfa.next(st.task, tl[t as usize]),
                            opaque: b.opaque.dfa.next(st.opaque, letter),
                        };
                        let w = *index.get(&w).expect("the product holds every run's state");
                        let set2 = match o {
                            None => set.clone(),
                            Some(_) => {
                                let known = cache.entry(o).or_default();
                                match known.get(set.as_slice()) {
                                    Some(e) => e.clone(),
                                    None => {
                                        let e = step_estimate(b, &set, o, &emits);
                                        known.insert(set.clone(), e.clone());
                                        e
                                    }
                                }
                            }
                        };
                        *next.entry((w, set2)).or_default() += pr * q * pt * po;
                    }
                }
            }
        }
        front = next;
        // What is still running bounds the error; past 1e-12 it no longer matters.
        if front.values().sum::<f64>() < 1e-12 {
            break;
        }
    }
    (ph, front.values().sum())
}

/// The LP's optimum policy and the uniform policy, with their exact `PH`.
fn policies(src: &str, b: &Built) -> Vec<(Dist, f64, &'static str)> {
    let opts = Options { objective: Some(Objective::Opacity), thresholds: Some(vec![0.0]), ..Options::default() };
    let (c, _) = compile(src, &opts).unwrap_or_else(|d| panic!("{:?}\n{src}", d[0].message));
    let n = b.product.n_states();
    let best = c.results[0].policy.distributions(n);
    let u = uniform(&b.product);
    let eu = evaluate(&b.product, &u).unwrap().opacity;
    let eb = evaluate(&b.product, &best).unwrap().opacity;
    assert!((eb - c.results[0].value).abs() < 1e-9, "{eb} vs LP {}\n{src}", c.results[0].value);
    vec![(best, eb, "optimum"), (u, eu, "uniform")]
}

#[test]
fn brute_force_over_runs_on_random_grids() {
    let mut rng = Rng::new(2727);
    let (mut checked, mut strictly_opaque) = (0, 0);
    for case in 0..60 {
        let g = random_grid(&mut rng);
        let k = g.sensors.len();
        let noise = |rng: &mut Rng| [0.0, 0.1, 0.25, 0.5][rng.below(4)];
        let m: Vec<f64> = (0..k).map(|_| noise(&mut rng)).collect();
        let f: Vec<f64> = (0..k).map(|_| if rng.below(2) == 0 { 0.0 } else { noise(&mut rng) }).collect();
        let c = noise(&mut rng);
        let observer = ["clock", "events"][rng.below(2)];
        let src = format!("{}observer {observer}\n", g.source(&m, &f, c));
        let b = quiet(&src);
        assert_eq!(b.opaque.dfa, opq::opacity::build_by_intersection(&b.mdp, &b.secret), "case {case}\n{src}");
        let symbol: HashMap<&str, u32> =
            b.mdp.obs_names.iter().enumerate().map(|(i, n)| (n.as_str(), i as u32)).collect();
        let events = observer == "events";
        // The noise model from the declarations; a draw that detects nothing emits
        // nothing under `events`.
        let emit = |t: u32| -> Vec<(Option<u32>, f64)> {
            let mut out: Vec<(Option<u32>, f64)> = Vec::new();
            for (name, p) in grid_emissions(&b, &g, t) {
                let detects = name.split(' ').any(|r| !(r.ends_with(":off") || r.ends_with(":-")));
                let o = if events && !detects { None } else { Some(symbol[name.as_str()]) };
                match out.iter_mut().find(|x| x.0 == o) {
                    Some(x) => x.1 += p,
                    None => out.push((o, p)),
                }
            }
            out
        };
        // The compiler's MDP carries the same noise: per target, the entries' symbols
        // and probabilities are `P(s' | s, a) · E(o | s')`.
        for r in 0..b.mdp.row_action.len() {
            let mut to: Vec<(u32, f64)> = Vec::new();
            for e in b.mdp.succs(r) {
                match to.iter_mut().find(|x| x.0 == b.mdp.succ_target[e]) {
                    Some(x) => x.1 += b.mdp.succ_prob[e],
                    None => to.push((b.mdp.succ_target[e], b.mdp.succ_prob[e])),
                }
            }
            for (t, pt) in to {
                for (o, po) in emit(t) {
                    let o = o.or(b.mdp.silent).unwrap();
                    let got: f64 = b
                        .mdp
                        .succs(r)
                        .filter(|&e| b.mdp.succ_target[e] == t && b.mdp.succ_obs[e] == o)
                        .map(|e| b.mdp.succ_prob[e])
                        .sum();
                    assert!((got - pt * po).abs() < 1e-12, "case {case}: {got} vs {}\n{src}", pt * po);
                }
            }
        }
        for (dist, exact, what) in policies(&src, &b) {
            let (ph, left) = sweep(&b, &dist, &emit, 400);
            assert!(
                (ph - exact).abs() <= left + 1e-9,
                "case {case}, {what}: brute force {ph} (+ at most {left}) vs {exact}\n{src}"
            );
            checked += 1;
            strictly_opaque += (exact > 1e-6 && exact < 1.0 - 1e-6) as usize;
        }
        let _ = g.n();
    }
    eprintln!("{checked} policies, {strictly_opaque} with 0 < PH < 1");
    assert!(checked == 120 && strictly_opaque > 20, "{checked} policies, {strictly_opaque} with 0 < PH < 1");
}

// ------------------------------------------------------------------ random explicit

/// A random layered explicit scenario (every move goes one layer down, the last layer has
/// only `stop`): base states `b{i}` copied into layers, observation classes of base
/// states (some silent), and a noise row for some base states (the same in every layer):
/// a distribution over classes. Returns the source, the class of each base state, which
/// classes are silent and `E(c | b)` per base state.
struct RandomExplicit {
    src: String,
    emit: Vec<Vec<(usize, f64)>>,
    silent: Vec<bool>,
    /// The compiler's symbol of each class (classes are numbered in `observe` order).
    symbol: Vec<u32>,
}

fn random_explicit(rng: &mut Rng, layers: usize) -> RandomExplicit {
    let m = 2 + rng.below(3);
    let n_classes = 1 + rng.below(m);
    let class_of: Vec<usize> = (0..m).map(|i| if i < n_classes { i } else { rng.below(n_classes) }).collect();
    let silent: Vec<bool> = (0..n_classes).map(|_| rng.below(4) == 0).collect();
    let name = |i: usize, k: usize| format!("s{i}_{k}");
    let copies: Vec<usize> = (0..=layers).collect();
    let mut src = format!("scenario random\nactions x y\ninitial {}\n", name(0, 0));
    src += &format!(
        "states {}\n",
        copies.iter().flat_map(|&k| (0..m).map(move |i| name(i, k))).collect::<Vec<_>>().join(" ")
    );
    src += "transitions {\n";
    for k in 0..layers {
        for i in 0..m {
            for a in ["x", "y"] {
                let mut t: Vec<usize> = (0..1 + rng.below(3)).map(|_| rng.below(m)).collect();
                t.sort_unstable();
                t.dedup();
                let w: Vec<u64> = t.iter().map(|_| 1 + rng.below(3) as u64).collect();
                let total: u64 = w.iter().sum();
                let succ: Vec<String> =
                    t.iter().zip(&w).map(|(&t, w)| format!("{}: {w}/{total}", name(t, k + 1))).collect();
                src += &format!("  {} {a} -> {}\n", name(i, k), succ.join(", "));
            }
        }
    }
    src += "}\n";
    let class_ref = &class_of;
    let members = |c: usize| -> Vec<String> {
        let mut out = Vec::new();
        for &k in &copies {
            out.extend((0..m).filter(|&i| class_ref[i] == c).map(|i| name(i, k)));
        }
        out
    };
    let classes: Vec<String> =
        (0..n_classes).map(|c| format!("{}{}", if silent[c] { "silent " } else { "" }, members(c).join(" "))).collect();
    src += &format!("observe {{ {} }}\n", classes.join(" | "));
    // Noise: some base states may be taken for other classes.
    let mut emit: Vec<Vec<(usize, f64)>> = (0..m).map(|i| vec![(class_of[i], 1.0)]).collect();
    let mut rows = Vec::new();
    for i in 0..m {
        if n_classes < 2 || rng.below(2) == 0 {
            continue;
        }
        let other = (class_of[i] + 1 + rng.below(n_classes - 1)) % n_classes;
        let q = [0.1, 0.25, 0.5, 1.0][rng.below(4)];
        let rep = (0..m).find(|&j| class_of[j] == other).unwrap();
        emit[i] = vec![(class_of[i], 1.0 - q), (other, q)];
        emit[i].retain(|x| x.1 > 0.0);
        for &k in &copies {
            rows.push(format!("  {} -> {}: {q}, {}", name(i, k), name(rep, k), name(i, k)));
        }
    }
    if !rows.is_empty() {
        src += &format!("noise {{\n{}\n}}\n", rows.join("\n"));
    }
    for i in 0..m {
        src += &format!("label p{i} = {}\n", copies.iter().map(|&k| name(i, k)).collect::<Vec<_>>().join(" "));
    }
    let atom = |i: usize| format!("p{i}");
    let formula = |rng: &mut Rng| match rng.below(4) {
        0 => format!("G !{}", atom(rng.below(m))),
        1 => format!("F {} & F {}", atom(rng.below(m)), atom(rng.below(m))),
        _ => format!("F {}", atom(1 + rng.below(m - 1))),
    };
    src += &format!("task {}\nsecret {}\n", formula(rng), formula(rng));
    // Symbols: the classes in `observe` order.
    let symbol = (0..n_classes as u32).collect();
    RandomExplicit { src, emit, silent, symbol }
}

fn base_of(name: &str) -> usize {
    name[1..name.find('_').unwrap()].parse().unwrap()
}

#[test]
fn brute_force_over_runs_on_random_explicit_scenarios() {
    let mut rng = Rng::new(3131);
    let (mut checked, mut noisy, mut strictly_opaque) = (0, 0, 0);
    for case in 0..100 {
        let layers = 2 + rng.below(2);
        let r = random_explicit(&mut rng, layers);
        let b = quiet(&r.src);
        noisy += b.mdp.noisy as usize;
        assert_eq!(b.opaque.dfa, opq::opacity::build_by_intersection(&b.mdp, &b.secret), "case {case}\n{}", r.src);
        let emit = |t: u32| -> Vec<(Option<u32>, f64)> {
            let mut out: Vec<(Option<u32>, f64)> = Vec::new();
            for &(c, q) in &r.emit[base_of(&b.mdp.state_names[t as usize])] {
                let o = if r.silent[c] { None } else { Some(r.symbol[c]) };
                match out.iter_mut().find(|x| x.0 == o) {
                    Some(x) => x.1 += q,
                    None => out.push((o, q)),
                }
            }
            out
        };
        // Every play stops within the layers, so the sweep is exact.
        for (dist, exact, what) in policies(&r.src, &b) {
            let (ph, left) = sweep(&b, &dist, &emit, 10);
            assert_eq!(left, 0.0, "case {case}");
            assert!((ph - exact).abs() < 1e-9, "case {case}, {what}: brute force {ph} vs {exact}\n{}", r.src);
            checked += 1;
            strictly_opaque += (exact > 1e-6 && exact < 1.0 - 1e-6 && b.mdp.noisy) as usize;
        }
    }
    eprintln!("{checked} policies, {noisy} noisy scenarios, {strictly_opaque} noisy policies with 0 < PH < 1");
    assert!(checked == 200 && noisy > 50 && strictly_opaque > 10, "{checked}, {noisy}, {strictly_opaque}");
}

#[test]
fn the_simulation_draws_the_noise_and_agrees() {
    let mut rng = Rng::new(91);
    let mut ran = 0;
    for case in 0..12 {
        let g = random_grid(&mut rng);
        let k = g.sensors.len();
        let src = format!("{}thresholds 0.3\nobjective opacity\n", g.source(&vec![0.2; k], &vec![0.1; k], 0.3));
        let Ok((c, _)) = compile(&src, &Options::default()) else { continue };
        for r in opq::sim::simulate_all(&c, 20_000, case).unwrap() {
            assert!(r.disagreements().is_empty(), "case {case}: {:?}\n{src}", r.disagreements()[0].message);
            ran += 1;
        }
    }
    assert!(ran >= 8, "only {ran} simulated");
}

// ------------------------------------------------------------------ the language

fn diagnostics(src: &str) -> Vec<opq::diag::Diagnostic> {
    let ast = opq::syntax::parse(src).unwrap_or_else(|d| panic!("{:?}", d.message));
    opq::check::check(&ast).1
}

const PLANT: &str = include_str!("../examples/power_plant_noisy.opq");

#[test]
fn noise_multiplies_moves_not_states() {
    let exact = include_str!("../examples/power_plant.opq");
    let (a, b) = (quiet(exact), quiet(PLANT));
    assert!(b.mdp.noisy && !a.mdp.noisy);
    assert_eq!(a.mdp.n_states(), b.mdp.n_states());
    assert!(b.mdp.n_transitions() > a.mdp.n_transitions());
    // Every row still sums to 1, and each target's entries sum to its noiseless probability.
    for r in 0..b.mdp.row_action.len() {
        let total: f64 = b.mdp.succs(r).map(|e| b.mdp.succ_prob[e]).sum();
        assert!((total - 1.0).abs() < 1e-12);
        for e in a.mdp.succs(r) {
            let t = a.mdp.succ_target[e];
            let sum: f64 = b.mdp.succs(r).filter(|&f| b.mdp.succ_target[f] == t).map(|f| b.mdp.succ_prob[f]).sum();
            assert!((sum - a.mdp.succ_prob[e]).abs() < 1e-12);
        }
    }
    // Product moves of a choice have distinct targets (equal ones were added up).
    for c in 0..b.product.n_choices() {
        let mut ts: Vec<u32> = b.product.succs(c).map(|e| b.product.succ_target[e]).collect();
        let n = ts.len();
        ts.sort_unstable();
        ts.dedup();
        assert_eq!(ts.len(), n);
    }
}

#[test]
fn the_noise_declarations_are_checked() {
    let grid = "scenario g\ngrid 3 x 1\nstart 0\nregion A = 2\ntask F A\nsecret F A\n";
    let codes = |extra: &str| -> Vec<(Code, Severity)> {
        diagnostics(&format!("{grid}{extra}")).iter().map(|d| (d.code, d.severity)).collect()
    };
    let err = |c| (c, Severity::Error);
    assert_eq!(codes("sensor s binary covers 1 miss 1.5\n"), [err(Code::ProbabilityRange)]);
    assert_eq!(codes("sensor s binary covers 1 false 1\n"), [err(Code::ProbabilityRange)]);
    assert_eq!(codes("sensor s binary covers 1 miss 1\n"), [err(Code::Noise)]);
    assert_eq!(codes("sensor s precise covers 1 false 0.1\n"), [err(Code::Noise)]);
    assert_eq!(codes("drone d route 1 move 0.5 camera east false 0.1\n"), [err(Code::Noise)]);
    assert_eq!(codes("sensor s binary covers 1 miss 0.1 miss 0.2\n"), [err(Code::Noise)]);
    assert_eq!(
        codes("sensor s binary covers 1 miss 0.1 false 1/50\n"),
        [(Code::UninformativeNoise, Severity::Warning)]
    );
    assert!(codes("sensor s binary covers 1 miss 1/10\nsensor t precise covers 0 miss 0.05\n").is_empty());
    // All at once: the range, the blind camera and the false alarm of a precise sensor.
    assert_eq!(
        codes("sensor s binary covers 1 miss 2\nsensor t precise covers 0 false 0.1\ndrone d route 1 move 1 miss 1\n")
            .len(),
        3
    );
    // Noise with the observer of changes is refused, naming both declarations; noise 0 is
    // no noise and is accepted.
    let d = diagnostics(&format!("{grid}sensor s binary covers 1 miss 0.1\nobserver changes\n"));
    assert_eq!(d.len(), 1, "{d:?}");
    assert_eq!(d[0].code, Code::Noise);
    assert!(d[0].primary.is_some() && d[0].secondary.len() == 1, "{d:?}");
    assert!(codes("sensor s binary covers 1 miss 0\nobserver changes\n").is_empty());
    // Explicit scenarios: a distribution over classes.
    let explicit = "scenario e\nstates a b c\nactions go\ninitial a\ntransitions {\n  a go -> b: 0.5, c\n}\nobserve { a | b | c }\ntask F b\nsecret F c\n";
    let ecodes =
        |extra: &str| -> Vec<Code> { diagnostics(&format!("{explicit}{extra}")).iter().map(|d| d.code).collect() };
    assert!(ecodes("noise { b -> c: 0.2, b }\n").is_empty());
    assert_eq!(ecodes("noise { b -> c: 0.2, b: 0.7 }\n"), [Code::ProbabilitySum]);
    assert_eq!(ecodes("noise { b -> c: 0.2, b\n b -> c }\n"), [Code::Noise]);
    assert_eq!(ecodes("noise { b -> d: 0.2, b }\n"), [Code::UnknownName]);
    // Every state may be taken for `c`: seeing it tells nothing.
    assert_eq!(ecodes("noise { a -> c: 0.1, a\n b -> c: 0.1, b }\n"), [Code::UninformativeNoise]);
}

#[test]
fn an_explicit_state_taken_for_another_class_hides_the_secret() {
    // From `a` the robot goes to `b` or `c`; the secret is `F c`. Exact, every play is
    // transparent. When `b` is taken for `c` with probability 1/4, a play seen as `c` may
    // be either: it is opaque. PH = P(seen as c) = 1/2 · 1/4 + 1/2 = 5/8.
    let src = "scenario e\nstates a b c\nactions go\ninitial a\ntransitions {\n  a go -> b: 0.5, c\n  b go -> b\n  c go -> c\n}\nobserve { a | b | c }\nnoise { b -> c: 1/4, b }\ntask F (b | c)\nsecret F c\nobjective opacity\nthresholds 0 1\n";
    let (c, _) = compile(src, &Options::default()).unwrap();
    for r in &c.results {
        assert!((r.value - 5.0 / 8.0).abs() < 1e-12, "{}", r.value);
    }
    let exact = src.replace("noise { b -> c: 1/4, b }\n", "");
    let (c, _) = compile(&exact, &Options::default()).unwrap();
    assert!(c.results.iter().all(|r| r.value.abs() < 1e-12));
}

#[test]
fn a_missed_detection_hides_the_robot() {
    // A 2 x 2 grid: from 0 (top left) to the goal 3 by way of 1 (top right, the secret,
    // watched by a binary sensor) or of 2. Exact, the observer sees whether the robot is in
    // 1 at each step: every play is transparent. When the sensor misses, a word without
    // `on` could come from a play through 1 whose visits were all missed, so the play by
    // way of 2 is opaque: the best opacity is 1 with the task sure.
    let src = |miss: &str| {
        format!(
            "scenario c\ngrid 2 x 2\nstart 0\nregion goal = 3\nregion hide = 1\nsensor s binary covers 1{miss}\ntask F goal\nsecret F hide\nobjective opacity\nthresholds 1\n"
        )
    };
    let value = |s: &str| compile(s, &Options::default()).unwrap().0.results[0].value;
    assert!(value(&src("")).abs() < 1e-12, "{}", value(&src("")));
    assert!((value(&src(" miss 0.3")) - 1.0).abs() < 1e-9, "{}", value(&src(" miss 0.3")));
    // False alarms alone: an `on` proves nothing, so the play by way of 1 (which reads
    // `on` there) could be a play by way of 2 with a false alarm: it is opaque.
    let fa = value(&src(" false 0.2"));
    assert!((fa - 1.0).abs() < 1e-9, "{fa}");
}

#[test]
fn the_example_is_formatted_and_every_variant_compiles() {
    assert_eq!(opq::formatter::layout(PLANT), PLANT, "examples/power_plant_noisy.opq is not in `opq fmt` layout");
    let (base, _) = opq::pipeline::front_end(PLANT, None);
    let variants = base.unwrap().variants;
    assert!(variants.len() >= 4);
}

/// Runs the built `opq` with `args` from the repository; its stdout (it must succeed).
fn opq_out(args: &[&str]) -> String {
    let o =
        std::process::Command::new(env!("CARGO_BIN_EXE_opq")).current_dir(ROOT).args(args).output().expect("opq runs");
    assert!(o.status.success(), "opq {args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).expect("UTF-8")
}

/// `(kind, name, miss, false_alarm)` of each entry of a JSON `noise`; `None` when the key
/// is absent.
fn readings(doc: &serde_json::Value) -> Option<Vec<(String, String, f64, f64)>> {
    let entries = doc.get("noise")?.as_array().expect("`noise` is a list");
    Some(
        entries
            .iter()
            .map(|e| {
                let s = |k: &str| e[k].as_str().unwrap_or_else(|| panic!("{e}: no {k}")).to_string();
                let x = |k: &str| e[k].as_f64().unwrap_or_else(|| panic!("{e}: no {k}"));
                (s("kind"), s("name"), x("miss"), x("false_alarm"))
            })
            .collect(),
    )
}

fn reading(kind: &str, name: &str, miss: f64, false_alarm: f64) -> (String, String, f64, f64) {
    (kind.to_string(), name.to_string(), miss, false_alarm)
}

/// The rates `examples/power_plant_noisy.opq` declares, per variant (`None`: the base).
fn declared(variant: Option<&str>) -> Vec<(String, String, f64, f64)> {
    let every = |m: f64| {
        let mut v: Vec<_> = ["s1", "s2", "s3", "s4", "s5"].iter().map(|s| reading("sensor", s, m, 0.0)).collect();
        v.push(reading("drone", "d1", m, 0.0));
        v
    };
    match variant {
        None | Some("events") => vec![
            reading("sensor", "s1", 0.1, 0.0),
            reading("sensor", "s2", 0.1, 0.0),
            reading("sensor", "s3", 0.1, 0.0),
            reading("sensor", "s4", 0.1, 0.0),
            reading("sensor", "s5", 0.05, 0.0),
            reading("drone", "d1", 0.2, 0.0),
        ],
        Some("miss_0_05") => every(0.05),
        Some("miss_0_1") => every(0.1),
        Some("miss_0_3") => every(0.3),
        Some("s3_only") => vec![reading("sensor", "s3", 0.1, 0.0)],
        Some(other) => panic!("the example has a variant `{other}` this test does not know"),
    }
}

#[test]
fn the_json_states_exactly_the_declared_noise() {
    let (base, _) = opq::pipeline::front_end(PLANT, None);
    let variants = base.unwrap().variants;
    // Every variant, also under `--policy none` (the values only): one threshold is
    // enough, the noise does not depend on it.
    let all = opq_out(&[
        "compile",
        "examples/power_plant_noisy.opq",
        "--all-variants",
        "--policy",
        "none",
        "--no-timings",
        "--threshold",
        "0.4",
        "--format",
        "json",
    ]);
    let all: serde_json::Value = serde_json::from_str(&all).unwrap();
    let docs = all.as_array().expect("--all-variants writes a list");
    assert_eq!(docs.len(), 1 + variants.len());
    for doc in docs {
        let variant = doc["variant"].as_str();
        assert_eq!(readings(doc), Some(declared(variant)), "{variant:?}");
    }
    // The library says the same, as typed values.
    let api = |variant: Option<&str>| {
        let s = opq::api::Scenario::from_source(PLANT, "power_plant_noisy.opq");
        let opts = opq::api::Options::new().thresholds([0.4]);
        let opts = match variant {
            Some(v) => opts.variant(v),
            None => opts,
        };
        opq::api::compile(&s, &opts).unwrap()
    };
    let typed = api(Some("s3_only")).noise();
    assert_eq!(typed, [opq::api::NoiseSource::Sensor { name: "s3".into(), miss: 0.1, false_alarm: 0.0 }]);
    let r = api(None);
    let from_json: serde_json::Value = serde_json::from_str(&r.json(false)).unwrap();
    assert_eq!(readings(&from_json), Some(declared(None)));
    assert_eq!(serde_json::to_value(r.noise()).unwrap(), from_json["noise"]);
    // The table says it in its header, after the scenario's line, within 80 columns.
    let table = r.table(false);
    let header: Vec<&str> = table.lines().take_while(|l| !l.starts_with("sizes:")).collect();
    assert!(header[1].starts_with("noise: s1: miss 0.1 | s2: miss 0.1 |"), "{table}");
    let said = header[1..].join(" ");
    for note in ["s3: miss 0.1", "s4: miss 0.1", "s5: miss 0.05", "d1 camera: miss 0.2"] {
        assert!(said.contains(note), "{note}: {table}");
    }
    assert!(header.iter().all(|l| l.chars().count() <= opq::wrap::WIDTH), "{table}");
}

#[test]
fn an_exact_scenario_states_no_noise() {
    for args in [
        &["compile", "examples/power_plant.opq", "--policy", "none", "--no-timings", "--threshold", "0.4"][..],
        &["evaluate", "examples/power_plant.opq", "--uniform", "--objective", "opacity"],
        &["simulate", "examples/running_example.opq", "--runs", "200"],
        // Noise 0 is no noise.
        &["compile", "tests/support/small_grid.opq", "--policy", "none"],
    ] {
        let mut a = args.to_vec();
        a.extend(["--format", "json"]);
        let doc: serde_json::Value = serde_json::from_str(&opq_out(&a)).unwrap();
        assert_eq!(readings(&doc), None, "{args:?}");
        let mut t = args.to_vec();
        t.extend(["--format", "table"]);
        let table = opq_out(&t);
        assert!(!table.contains("noise"), "{args:?}: {table}");
    }
    let zero = include_str!("support/small_grid.opq").replace("covers 9 10", "covers 9 10 miss 0 false 0");
    let s = opq::api::Scenario::from_source(zero, "zero.opq");
    let r = opq::api::compile(&s, &opq::api::Options::new()).unwrap();
    assert!(r.noise().is_empty());
    assert!(!r.json(false).contains("\"noise\""));
}

#[test]
fn simulate_evaluate_and_explain_play_state_the_noise_as_compile_does() {
    let file = "tests/support/small_noisy.opq";
    let want = vec![
        reading("sensor", "s", 0.1, 0.0),
        reading("sensor", "p", 0.05, 0.0),
        reading("sensor", "f", 0.0, 0.02),
        reading("drone", "d", 0.25, 0.0),
    ];
    for args in [
        &["compile", file, "--policy", "none"][..],
        &["simulate", file, "--runs", "300"],
        &["evaluate", file, "--uniform"],
        &["explain-play", file, "--threshold", "0.5"],
    ] {
        let mut a = args.to_vec();
        a.extend(["--format", "json"]);
        let doc: serde_json::Value = serde_json::from_str(&opq_out(&a)).unwrap();
        assert_eq!(readings(&doc), Some(want.clone()), "{args:?}");
    }
    let table = opq_out(&["compile", file, "--policy", "none", "--format", "table"]);
    assert!(table.contains("\nnoise: s: miss 0.1 | p: miss 0.05 | f: false 0.02 | d camera: miss 0.25\n"), "{table}");
}

#[test]
fn an_explicit_scenario_states_each_noisy_state_and_its_classes() {
    let file = "tests/support/noisy_explicit.opq";
    let doc: serde_json::Value =
        serde_json::from_str(&opq_out(&["compile", file, "--policy", "none", "--format", "json"])).unwrap();
    let want = serde_json::json!([
        {
            "kind": "state",
            "name": "b",
            "emits": [
                { "class": "[b]", "states": ["b"], "silent": false, "probability": 0.75 },
                { "class": "[c]", "states": ["c"], "silent": false, "probability": 0.25 }
            ]
        },
        {
            "kind": "state",
            "name": "c",
            "emits": [
                { "class": "[c]", "states": ["c"], "silent": false, "probability": 0.9 },
                { "class": "[d]", "states": ["d"], "silent": true, "probability": 0.1 }
            ]
        }
    ]);
    assert_eq!(doc["noise"], want);
    // Each row is a distribution.
    for s in doc["noise"].as_array().unwrap() {
        let total: f64 = s["emits"].as_array().unwrap().iter().map(|e| e["probability"].as_f64().unwrap()).sum();
        assert!((total - 1.0).abs() < 1e-12, "{s}");
    }
    let table = opq_out(&["compile", file, "--policy", "none", "--format", "table"]);
    assert!(table.contains("\nnoise: b: [b] 0.75, [c] 0.25 | c: [c] 0.9, [d] 0.1\n"), "{table}");
}

#[test]
fn the_schema_takes_the_noise_as_written_and_no_other() {
    let root = schema::opq_schema();
    let file = "tests/support/noisy_explicit.opq";
    let good: serde_json::Value =
        serde_json::from_str(&opq_out(&["compile", file, "--policy", "none", "--format", "json"])).unwrap();
    schema::validate(&root, "compile", &good).unwrap_or_else(|e| panic!("{e:?}"));
    let refused = |change: &dyn Fn(&mut serde_json::Value)| {
        let mut doc = good.clone();
        change(&mut doc);
        assert!(schema::validate(&root, "compile", &doc).is_err(), "the schema takes {}", doc["noise"]);
    };
    // Exact observations leave the key out rather than write an empty list.
    refused(&|d| d["noise"] = serde_json::json!([]));
    refused(&|d| d["noise"][0]["kind"] = "sensor".into());
    refused(&|d| d["noise"][0]["emits"][0]["probability"] = 1.5.into());
    refused(&|d| d["noise"][0]["miss"] = 0.1.into());
    refused(&|d| {
        d["noise"] = serde_json::json!([{ "kind": "drone", "name": "d", "miss": 0.1 }]);
    });
}
