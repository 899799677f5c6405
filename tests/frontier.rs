//! `opq frontier`: the exact trade-off curve against `opq compile` at random thresholds,
//! and the shape every such curve must have (monotone breakpoints, concave).

use opq::pipeline::{Options, compile};
use opq::report::frontier::{Curve, compute};
use opq::sim::Rng;
use opq::syntax::ast::Objective;

#[path = "support/random_scenario.rs"]
mod random_scenario;

/// Task probabilities increase, values never increase, slopes never increase (concave),
/// and the multiplier ranges chain up from 0.
fn check_shape(c: &Curve, what: &str) {
    let b = &c.breakpoints;
    assert!(!b.is_empty(), "{what}: no breakpoints");
    assert_eq!(b[0].lambda_lo, 0.0, "{what}");
    assert!(b.last().unwrap().lambda_hi.is_none(), "{what}");
    for w in b.windows(2) {
        assert!(w[1].task_probability > w[0].task_probability, "{what}: task probabilities not increasing: {b:?}");
        assert!(w[1].value <= w[0].value + 1e-9, "{what}: value increases: {b:?}");
        assert!((w[0].lambda_hi.unwrap() - w[1].lambda_lo).abs() < 1e-12, "{what}: multiplier ranges do not chain");
    }
    for w in b.windows(3) {
        let s0 = (w[1].value - w[0].value) / (w[1].task_probability - w[0].task_probability);
        let s1 = (w[2].value - w[1].value) / (w[2].task_probability - w[1].task_probability);
        assert!(s1 <= s0 + 1e-6, "{what}: not concave: slopes {s0} then {s1}");
    }
}

/// At 25 random thresholds in `[0, max task]` (and at the breakpoints themselves), the
/// interpolated curve equals the compiler's optimum within 1e-6.
fn agrees_with_compile(src: &str, objective: Objective, rng: &mut Rng, what: &str) -> usize {
    let (curve, _) = compute(src, Some(objective), None).unwrap_or_else(|d| panic!("{what}: {:?}", d[0].message));
    check_shape(&curve, what);
    let max = curve.max_task_probability;
    let mut ts: Vec<f64> = (0..25).map(|_| rng.next_f64() * max).collect();
    ts.extend(curve.breakpoints.iter().map(|b| b.task_probability.min(max)));
    let opts = Options { objective: Some(objective), thresholds: Some(ts.clone()), ..Options::default() };
    let (c, _) = compile(src, &opts).unwrap_or_else(|d| panic!("{what}: {:?}", d[0].message));
    assert!((c.max_task_probability - max).abs() < 1e-6, "{what}: max task {} vs {max}", c.max_task_probability);
    for r in &c.results {
        let v = curve.value_at(r.threshold).expect("within [0, max task]");
        assert!((v - r.value).abs() < 1e-6, "{what}: threshold {}: curve {v}, compile {}", r.threshold, r.value);
    }
    ts.len()
}

#[test]
fn running_example_curve_is_the_compilers_optimum() {
    let src = include_str!("../examples/running_example.opq");
    let mut rng = Rng::new(12);
    agrees_with_compile(src, Objective::Opacity, &mut rng, "running example, opacity");
    agrees_with_compile(src, Objective::Transparency, &mut rng, "running example, transparency");
    // The paper's values (Table I): PH 0.7 at 0.4, 0.6 at 0.6, 0.4 at 0.8.
    let (curve, _) = compute(src, None, None).unwrap();
    for (t, v) in [(0.4, 0.7), (0.6, 0.6), (0.8, 0.4)] {
        assert!((curve.value_at(t).unwrap() - v).abs() < 1e-9, "at {t}");
    }
    assert_eq!(curve.thresholds.iter().map(|m| m.text.as_str()).collect::<Vec<_>>(), ["0.4", "0.6", "0.8"]);
}

#[test]
fn power_plant_curve_is_the_compilers_optimum() {
    let src = include_str!("../examples/power_plant.opq");
    let mut rng = Rng::new(13);
    agrees_with_compile(src, Objective::Opacity, &mut rng, "power plant");
}

#[test]
fn random_scenario_curves_are_the_compilers_optimum() {
    let mut rng = Rng::new(2612);
    let mut compared = 0;
    for case in 0..40 {
        let src = random_scenario::scenario(&mut rng);
        for objective in [Objective::Opacity, Objective::Transparency] {
            compared += agrees_with_compile(&src, objective, &mut rng, &format!("case {case} {objective:?}\n{src}"));
        }
    }
    assert!(compared >= 80 * 25, "{compared}");
}

#[test]
fn svg_of_the_curve_is_xml_with_curve_and_marks() {
    let src = include_str!("../examples/power_plant.opq");
    let (curve, _) = compute(src, None, None).unwrap();
    let svg = opq::report::frontier::svg(&curve);
    let doc = roxmltree::Document::parse(&svg).expect("well-formed XML");
    let by_id = |id: &str| doc.descendants().find(|n| n.attribute("id") == Some(id));
    let pts = by_id("curve").expect("the curve").attribute("points").unwrap().split(' ').count();
    assert_eq!(pts, curve.breakpoints.len() + 1, "the flat start and every breakpoint");
    // 26 breakpoints, the close ones sharing markers.
    let circles = by_id("breakpoints").unwrap().children().filter(|n| n.has_tag_name("circle")).count();
    assert!((5..26).contains(&circles), "{circles} markers");
    assert!(by_id("breakpoint-count").unwrap().text().unwrap().starts_with("26 breakpoints, "));
    let marks = by_id("thresholds").unwrap();
    assert_eq!(marks.children().filter(|n| n.has_tag_name("line")).count(), 5, "the file's five thresholds");
    let labels: Vec<&str> = marks.children().filter(|n| n.has_tag_name("text")).filter_map(|n| n.text()).collect();
    assert!(labels.contains(&"ε=0.95: 0.125000") && labels.contains(&"0.95"), "{labels:?}");
}

/// A label's box from its anchor and the layout's width estimate.
fn label_box(n: &roxmltree::Node) -> [f64; 4] {
    let num = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    let (x, y, size) = (num("x"), num("y"), num("font-size"));
    let w = opq::report::svg::text_width(n.text().unwrap_or(""), size, false);
    assert_eq!(n.attribute("text-anchor"), Some("middle"));
    [x - w / 2.0, y - 0.8 * size, x + w / 2.0, y + 0.25 * size]
}

#[test]
fn threshold_labels_sit_above_their_lines_and_markers_stay_apart() {
    let src = include_str!("../examples/power_plant.opq");
    let (curve, _) = compute(src, None, None).expect("the power plant's curve");
    let svg = opq::report::frontier::svg(&curve);
    let doc = roxmltree::Document::parse(&svg).expect("well-formed XML");
    let of = |class: &str| doc.descendants().filter(|n| n.attribute("class") == Some(class)).collect::<Vec<_>>();
    let (lines, labels) = (of("threshold"), of("threshold-label"));
    assert_eq!(lines.len(), curve.thresholds.len());
    assert_eq!(labels.len(), lines.len());
    let top: f64 = lines[0].attribute("y1").unwrap().parse().unwrap();
    for (l, t) in lines.iter().zip(&labels) {
        // Centred on its own line, above the plot.
        assert_eq!(l.attribute("x1"), t.attribute("x"), "{:?}", t.text());
        assert!(label_box(t)[3] <= top, "{:?} reaches into the plot", t.text());
    }
    for (i, a) in labels.iter().enumerate() {
        for b in &labels[i + 1..] {
            let (p, q) = (label_box(a), label_box(b));
            let meet = p[0] < q[2] && q[0] < p[2] && p[1] < q[3] && q[1] < p[3];
            assert!(!meet, "labels {:?} and {:?} overlap", a.text(), b.text());
        }
    }
    // No two markers overlap; a marker holding several breakpoints says how many, and
    // every breakpoint is near its marker.
    let g = doc.descendants().find(|n| n.attribute("id") == Some("breakpoints")).expect("breakpoints");
    let marks: Vec<(f64, f64, f64)> = g
        .children()
        .filter(|n| n.has_tag_name("circle"))
        .map(|n| {
            let v = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
            (v("cx"), v("cy"), v("r"))
        })
        .collect();
    assert!(marks.len() >= 5, "{marks:?}");
    for (i, a) in marks.iter().enumerate() {
        for b in &marks[i + 1..] {
            assert!((b.0 - a.0).hypot(b.1 - a.1) >= a.2 + b.2, "breakpoint markers overlap: {a:?} {b:?}");
        }
    }
    // The power plant's 17 breakpoints between task probabilities 0.548 and 0.562 share
    // markers, and the subtitle says how many there are.
    assert!(marks.len() + 10 <= curve.breakpoints.len(), "{} markers", marks.len());
    let count = doc.descendants().find(|n| n.attribute("id") == Some("breakpoint-count")).expect("the count");
    assert_eq!(
        count.text(),
        Some(
            format!("{} breakpoints, close ones under one marker; `opq frontier` lists them", curve.breakpoints.len())
                .as_str()
        )
    );
    let (x0, pw) = (70.0, 546.0);
    for p in &curve.breakpoints {
        let (px, py) = (x0 + p.task_probability * pw, top + (1.0 - p.value) * 336.0);
        let near = marks.iter().map(|m| (m.0 - px).hypot(m.1 - py)).fold(f64::INFINITY, f64::min);
        assert!(near < opq::report::frontier::MARKER_REACH + 0.1, "breakpoint {p:?} is {near} from a marker");
    }
}
