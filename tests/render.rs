//! `opq render`: the SVG is well-formed XML holding what the picture must show, the PNG
//! has the right colours where a wall and the start are, and the power-plant pictures
//! in `docs/` are exactly what `opq render` draws (snapshots).

use opq::report::compile::GivenThreshold;
use opq::report::render::{self, CELL, ORIGIN, Output, START_COLOUR, WALL};
use std::path::Path;

const POWER_PLANT: &str = include_str!("../examples/power_plant.opq");
const TRANSPARENCY: &str = include_str!("../examples/power_plant_transparency.opq");
const NOISY: &str = include_str!("../examples/power_plant_noisy.opq");

fn draw(src: &str, threshold: Option<&str>, out: &str) -> Output {
    let t: Option<GivenThreshold> = threshold.map(|t| t.parse().unwrap());
    render::command(src, t.as_ref(), None, None, Path::new(out)).unwrap_or_else(|d| panic!("{:?}", d[0].message)).0
}

fn svg(src: &str, threshold: Option<&str>) -> String {
    match draw(src, threshold, "plan.svg") {
        Output::Text(s) => s,
        Output::Bytes(_) => panic!("SVG is text"),
    }
}

fn count<'a>(doc: &'a roxmltree::Document, pred: impl Fn(&roxmltree::Node<'a, 'a>) -> bool) -> usize {
    doc.descendants().filter(|n| pred(n)).count()
}

fn group<'a>(doc: &'a roxmltree::Document, id: &str) -> roxmltree::Node<'a, 'a> {
    doc.descendants().find(|n| n.attribute("id") == Some(id)).unwrap_or_else(|| panic!("no group `{id}`"))
}

#[test]
fn power_plant_plan_svg_holds_the_grid_and_the_policy() {
    let s = svg(POWER_PLANT, Some("0.8"));
    let doc = roxmltree::Document::parse(&s).expect("well-formed XML");
    // Walls 17 and 23, six alarm cells, five sensors, one drone with its route.
    assert_eq!(count(&doc, |n| n.attribute("class") == Some("wall")), 2);
    assert_eq!(group(&doc, "alarms").children().filter(|n| n.has_tag_name("rect")).count(), 6);
    for (name, cells, dashed) in [("s1", 3, true), ("s2", 3, true), ("s3", 2, true), ("s4", 3, true), ("s5", 2, false)]
    {
        let g = group(&doc, &format!("sensor-{name}"));
        assert_eq!(g.children().filter(|n| n.has_tag_name("rect")).count(), cells, "sensor {name}");
        assert_eq!(g.attribute("stroke-dasharray").is_some(), dashed, "binary sensors dashed, precise solid");
    }
    let d = group(&doc, "drone-d1");
    let route = d.children().find(|n| n.attribute("class") == Some("route")).expect("route");
    assert_eq!(route.attribute("points").unwrap().split(' ').count(), 3, "route 34 28 22");
    // The footprint: the route and the cells north of it (28, 22, 16).
    assert_eq!(d.children().filter(|n| n.attribute("class") == Some("footprint")).count(), 4);
    assert_eq!(group(&doc, "start").children().filter(|n| n.has_tag_name("circle")).count(), 1);
    let regions: Vec<&str> =
        doc.descendants().filter(|n| n.attribute("class") == Some("region")).filter_map(|n| n.text()).collect();
    assert_eq!(regions, ["C", "A", "B", "B"]);
    // The policy: arrows, stops (the alarms stop the play), eyes where sensors see.
    let p = group(&doc, "policy");
    assert!(p.children().filter(|n| n.attribute("class") == Some("arrow")).count() >= 20);
    assert!(p.children().filter(|n| n.attribute("class") == Some("stop")).count() >= 3);
    assert!(p.children().filter(|n| n.attribute("class") == Some("seen")).count() >= 5);
    assert!(count(&doc, |n| n.attribute("class") == Some("heat")) >= 20);
    let texts: Vec<&str> = doc.descendants().filter_map(|n| n.text()).collect();
    assert!(
        texts.contains(&"maximize opacity with Pr(task) ≥ 0.8: PH 0.500000, task probability 0.800000"),
        "{texts:?}"
    );
    assert!(texts.contains(&"sensor s5 (precise)") && texts.contains(&"sensor s1 (binary)"));
}

#[test]
fn scenario_without_threshold_has_no_policy() {
    let s = svg(POWER_PLANT, None);
    let doc = roxmltree::Document::parse(&s).expect("well-formed XML");
    assert!(doc.descendants().all(|n| n.attribute("id") != Some("policy")));
    assert_eq!(count(&doc, |n| n.attribute("class") == Some("heat")), 0);
}

fn hex(c: &str) -> [u8; 3] {
    let v = u32::from_str_radix(&c[1..], 16).unwrap();
    [(v >> 16) as u8, (v >> 8) as u8, v as u8]
}

/// The PNG at twice the SVG's size: the pixel at picture point `(x, y)`.
fn pixel(png: &[u8], x: f64, y: f64) -> [u8; 3] {
    let pm = resvg::tiny_skia::Pixmap::decode_png(png).expect("a PNG");
    let p = pm.pixel((2.0 * x) as u32, (2.0 * y) as u32).expect("inside").demultiply();
    [p.red(), p.green(), p.blue()]
}

fn close(a: [u8; 3], b: [u8; 3]) -> bool {
    a.iter().zip(b).all(|(&x, y)| (x as i32 - y as i32).abs() <= 6)
}

#[test]
fn power_plant_png_has_the_wall_and_the_start_where_they_are() {
    let Output::Bytes(png) = draw(POWER_PLANT, Some("0.8"), "plan.png") else { panic!("PNG is bytes") };
    assert_eq!(&png[1..4], b"PNG");
    // Cell 17 (row 2, column 5) is a wall: its centre has the wall colour.
    let (x, y) = (ORIGIN.0 + 5.5 * CELL, ORIGIN.1 + 2.5 * CELL);
    assert!(close(pixel(&png, x, y), hex(WALL)), "{:?}", pixel(&png, x, y));
    // The start, cell 30 (row 5, column 0): its ring, down and left of the centre.
    let (cx, cy) = (ORIGIN.0 + 0.5 * CELL, ORIGIN.1 + 5.5 * CELL);
    let r = 0.3 * CELL / 2f64.sqrt();
    assert!(close(pixel(&png, cx - r, cy + r), hex(START_COLOUR)), "{:?}", pixel(&png, cx - r, cy + r));
    // An open cell far from everything drawn is not the wall's colour.
    assert!(!close(pixel(&png, ORIGIN.0 + 1.5 * CELL, ORIGIN.1 + 3.2 * CELL), hex(WALL)));
}

#[test]
fn docs_pictures_are_what_render_draws() {
    for (src, file) in [
        (POWER_PLANT, "power_plant.svg"),
        (TRANSPARENCY, "power_plant_transparency.svg"),
        (NOISY, "power_plant_noisy.svg"),
    ] {
        let want = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs").join(file)).unwrap();
        assert!(
            svg(src, Some("0.8")) == want,
            "docs/{file} is out of date: `opq render examples/{} --threshold 0.8 -o docs/{file}`",
            file.replace(".svg", ".opq")
        );
    }
}

#[test]
fn explicit_scenario_is_dot_with_observation_clusters_and_weighted_choices() {
    let src = include_str!("../examples/running_example.opq");
    let Output::Text(dot) = draw(src, Some("0.6"), "plan.dot") else { panic!("DOT is text") };
    assert!(dot.starts_with("digraph \"running_example\" {"));
    // The five observation classes of Fig. 1.
    assert_eq!(dot.matches("subgraph cluster_").count(), 5, "{dot}");
    assert!(dot.contains("label=\"observed: [s2 s3]\""), "{dot}");
    // The policy at 0.6 plays `b` at s3 (Table I): its edges are drawn heavy.
    assert!(dot.lines().any(|l| l.starts_with("  \"s3\" -> \"s6\" [label=\"b 0.5\" penwidth=")), "{dot}");
    assert!(dot.lines().any(|l| l.starts_with("  \"s3\" -> \"s7\" [label=\"a 0.4\" color=\"#c8c8c8\"")), "{dot}");
    assert_eq!(dot.matches('{').count(), dot.matches('}').count());
}

#[test]
fn unknown_picture_format_is_a_coded_error() {
    let t: GivenThreshold = "0.8".parse().unwrap();
    let e = render::command(POWER_PLANT, Some(&t), None, None, Path::new("plan.jpg")).err().unwrap();
    assert_eq!(e[0].code, opq::diag::Code::Render);
}
