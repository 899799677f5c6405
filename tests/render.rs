//! `opq render`: the SVG is well-formed XML holding what the picture must show, the PNG
//! has the right colours where a wall and the start are, and the power-plant pictures
//! in `docs/` are exactly what `opq render` draws (snapshots).

use opq::report::compile::GivenThreshold;
use opq::report::render::{CELL, ORIGIN, Output, START_COLOUR, START_RADIUS, WALL};
use std::path::Path;

const POWER_PLANT: &str = include_str!("../examples/power_plant.opq");
const TRANSPARENCY: &str = include_str!("../examples/power_plant_transparency.opq");
const NOISY: &str = include_str!("../examples/power_plant_noisy.opq");

/// The options of `opq render --threshold T`.
fn at(threshold: Option<&str>) -> opq::api::Options {
    let mut o = opq::api::Options::new();
    if let Some(t) = threshold {
        let t: GivenThreshold = t.parse().unwrap();
        (o.thresholds, o.threshold_texts) = (Some(vec![t.value]), Some(vec![t.text]));
    }
    o
}

fn draw(src: &str, threshold: Option<&str>, out: &str) -> Output {
    let ext = Path::new(out).extension().and_then(|e| e.to_str()).unwrap_or("");
    let s = opq::api::Scenario::from_source(src, "test.opq");
    opq::api::render(&s, &at(threshold), ext).unwrap_or_else(|e| panic!("{}", e.message())).0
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
    let r = START_RADIUS / 2f64.sqrt();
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
    let s = opq::api::Scenario::from_source(POWER_PLANT, "power_plant.opq");
    let e = opq::api::render(&s, &at(Some("0.8")), "jpg").err().unwrap();
    assert_eq!(e.code(), opq::diag::Code::Render);
}

/// A small grid with a region of a long name and a drone whose camera looks onto a wall
/// (cell 5, north of the route's 9).
const DEPOT: &str = "scenario depot_test
grid 4 x 3
walls 5
slip 0.8
start 8
region depot = 3
region hide = 1
sensor s binary covers 10 11
drone d route 9 10 move 0.5 camera north
task F depot
secret F hide
objective opacity
thresholds 0.5
";

/// An axis-aligned box: left, top, right, bottom.
type Box4 = [f64; 4];

fn meets(a: &Box4, b: &Box4) -> bool {
    a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
}

fn f(n: &roxmltree::Node, attr: &str) -> f64 {
    n.attribute(attr).unwrap_or_else(|| panic!("no {attr} on {n:?}")).parse().unwrap()
}

/// A text element's box, from its anchor, font size and the layout's width estimate
/// (ascent 0.8 em above the baseline, descent 0.25 em below).
fn text_box(n: &roxmltree::Node) -> Box4 {
    let (x, y, size) = (f(n, "x"), f(n, "y"), f(n, "font-size"));
    let bold = n.attribute("font-weight") == Some("bold");
    let w = opq::report::svg::text_width(n.text().unwrap_or(""), size, bold);
    let x0 = match n.attribute("text-anchor") {
        Some("end") => x - w,
        Some("middle") => x - w / 2.0,
        _ => x,
    };
    [x0, y - 0.8 * size, x0 + w, y + 0.25 * size]
}

/// The box of a drawn mark: a line with its stroke, a polygon's points, a rectangle, a
/// circle or ellipse with its stroke.
fn mark_box(n: &roxmltree::Node) -> Box4 {
    let stroke = n.attribute("stroke-width").and_then(|w| w.parse::<f64>().ok()).unwrap_or(0.0) / 2.0;
    match n.tag_name().name() {
        "line" => {
            // Butt ends: the stroke widens the line across it, not along it.
            let (x1, y1, x2, y2) = (f(n, "x1"), f(n, "y1"), f(n, "x2"), f(n, "y2"));
            let len = (x2 - x1).hypot(y2 - y1).max(1e-9);
            let (ex, ey) = (stroke * ((y2 - y1) / len).abs(), stroke * ((x2 - x1) / len).abs());
            [x1.min(x2) - ex, y1.min(y2) - ey, x1.max(x2) + ex, y1.max(y2) + ey]
        }
        "polygon" | "polyline" => {
            let pts: Vec<(f64, f64)> = n
                .attribute("points")
                .unwrap()
                .split(' ')
                .map(|p| {
                    let (a, b) = p.split_once(',').unwrap();
                    (a.parse().unwrap(), b.parse().unwrap())
                })
                .collect();
            let xs = pts.iter().map(|p| p.0);
            let ys = pts.iter().map(|p| p.1);
            [
                xs.clone().fold(f64::INFINITY, f64::min),
                ys.clone().fold(f64::INFINITY, f64::min),
                xs.fold(f64::NEG_INFINITY, f64::max),
                ys.fold(f64::NEG_INFINITY, f64::max),
            ]
        }
        "rect" => {
            let (x, y) = (f(n, "x"), f(n, "y"));
            [x - stroke, y - stroke, x + f(n, "width") + stroke, y + f(n, "height") + stroke]
        }
        "circle" => {
            let r = f(n, "r") + stroke;
            [f(n, "cx") - r, f(n, "cy") - r, f(n, "cx") + r, f(n, "cy") + r]
        }
        "ellipse" => {
            let (rx, ry) = (f(n, "rx") + stroke, f(n, "ry") + stroke);
            [f(n, "cx") - rx, f(n, "cy") - ry, f(n, "cx") + rx, f(n, "cy") + ry]
        }
        t => panic!("no box for <{t}>"),
    }
}

/// The stroke width a start ring is drawn with (its group's).
fn start_stroke(doc: &roxmltree::Document) -> f64 {
    group(doc, "start").attribute("stroke-width").unwrap().parse().unwrap()
}

/// In the grid, no text overlaps another text or any mark of the plan (arrow, stop,
/// eye, start ring), and no arrow overlaps the start ring.
fn nothing_overlaps(s: &str, what: &str) {
    let doc = roxmltree::Document::parse(s).expect("well-formed XML");
    let texts: Vec<(Box4, String)> = ["labels", "policy"]
        .iter()
        .flat_map(|g| group(&doc, g).children().filter(|n| n.has_tag_name("text")).collect::<Vec<_>>())
        .map(|n| (text_box(&n), n.text().unwrap_or("").to_string()))
        .collect();
    let policy = group(&doc, "policy");
    let mut marks: Vec<(Box4, String)> = policy
        .descendants()
        .filter(|n| n.is_element() && !n.has_tag_name("text") && !n.has_tag_name("g") && n != &policy)
        .map(|n| (mark_box(&n), format!("{} {:?}", n.tag_name().name(), n.attribute("class"))))
        .collect();
    let sw = start_stroke(&doc) / 2.0;
    let rings: Vec<Box4> = group(&doc, "start")
        .children()
        .filter(|n| n.has_tag_name("circle"))
        .map(|n| {
            let r = f(&n, "r") + sw;
            [f(&n, "cx") - r, f(&n, "cy") - r, f(&n, "cx") + r, f(&n, "cy") + r]
        })
        .collect();
    assert!(!rings.is_empty() && marks.len() > 10 && texts.len() > 10, "{what}: nothing to check");
    for (i, (a, ta)) in texts.iter().enumerate() {
        for (b, tb) in &texts[i + 1..] {
            assert!(!meets(a, b), "{what}: texts `{ta}` {a:?} and `{tb}` {b:?} overlap");
        }
        for (b, m) in &marks {
            assert!(!meets(a, b), "{what}: text `{ta}` {a:?} overlaps {m} {b:?}");
        }
        for r in &rings {
            assert!(!meets(a, r), "{what}: text `{ta}` {a:?} overlaps the start ring {r:?}");
        }
    }
    marks.retain(|(_, m)| m.contains("arrow"));
    for (b, m) in &marks {
        for r in &rings {
            assert!(!meets(b, r), "{what}: {m} {b:?} overlaps the start ring {r:?}");
        }
    }
}

#[test]
fn no_text_overlaps_an_arrow_a_ring_or_another_text() {
    for t in ["0.4", "0.6", "0.8", "0.95"] {
        nothing_overlaps(&svg(POWER_PLANT, Some(t)), &format!("power plant at {t}"));
        nothing_overlaps(&svg(TRANSPARENCY, Some(t)), &format!("transparency at {t}"));
    }
    nothing_overlaps(&svg(DEPOT, Some("0.5")), "depot");
}

#[test]
fn the_legend_samples_keep_clear_of_the_legend_texts() {
    for (src, t) in [(DEPOT, Some("0.5")), (DEPOT, None), (POWER_PLANT, Some("0.8"))] {
        let s = svg(src, t);
        let doc = roxmltree::Document::parse(&s).expect("well-formed XML");
        let legend = group(&doc, "legend");
        let texts: Vec<Box4> =
            legend.children().filter(|n| n.attribute("class") == Some("legend-text")).map(|n| text_box(&n)).collect();
        let samples: Vec<(Box4, String)> = legend
            .descendants()
            .filter(|n| n.is_element() && n != &legend && n.attribute("class") != Some("legend-text"))
            .filter(|n| !n.has_tag_name("g"))
            .map(|n| {
                let b = if n.has_tag_name("text") { text_box(&n) } else { mark_box(&n) };
                (b, format!("{} {:?}", n.tag_name().name(), n.text()))
            })
            .collect();
        assert!(texts.len() >= 5 && samples.len() >= texts.len());
        for (b, what) in &samples {
            for t in &texts {
                assert!(!meets(b, t), "legend sample {what} {b:?} overlaps a legend text {t:?}");
            }
        }
        // The picture is wide enough for the legend.
        let width: f64 = doc.root_element().attribute("width").unwrap().parse().unwrap();
        assert!(texts.iter().all(|t| t[2] <= width), "the legend runs off the picture");
    }
    let s = svg(DEPOT, Some("0.5"));
    assert!(s.contains(r#"class="legend-sample">depot</text>"#), "the sample is the region's name as cells show it");
}

#[test]
fn walls_have_one_colour_even_under_a_drone_camera() {
    for (src, what) in [(DEPOT, "depot"), (POWER_PLANT, "power plant"), (TRANSPARENCY, "transparency")] {
        for t in [None, Some("0.5")] {
            let s = svg(src, t);
            let doc = roxmltree::Document::parse(&s).expect("well-formed XML");
            let walls: Vec<Box4> =
                doc.descendants().filter(|n| n.attribute("class") == Some("wall")).map(|n| mark_box(&n)).collect();
            assert!(!walls.is_empty());
            assert!(
                doc.descendants()
                    .filter(|n| n.attribute("class") == Some("wall"))
                    .all(|n| n.attribute("fill") == Some(WALL)),
                "{what}: a wall of another colour"
            );
            // Nothing filled is painted over a wall (texts, the cell number, aside).
            let first_wall = doc.descendants().position(|n| n.attribute("class") == Some("wall")).unwrap();
            for n in doc.descendants().skip(first_wall).filter(|n| n.has_tag_name("rect")) {
                if n.attribute("class") == Some("wall") {
                    continue;
                }
                let fill = n.ancestors().find_map(|a| a.attribute("fill")).unwrap_or("black");
                if fill == "none" || fill.starts_with("url(") {
                    continue;
                }
                let inner = |b: &Box4| [b[0] + 1.0, b[1] + 1.0, b[2] - 1.0, b[3] - 1.0];
                let b = mark_box(&n);
                assert!(
                    walls.iter().all(|w| !meets(&inner(w), &b)),
                    "{what}: a rect filled {fill} ({:?}) lies over a wall",
                    n.attribute("class")
                );
            }
        }
    }
    // The depot grid's camera does look onto the wall: its footprint is shaded around it.
    let s = svg(DEPOT, None);
    let doc = roxmltree::Document::parse(&s).unwrap();
    let d = group(&doc, "drone-d");
    assert_eq!(d.children().filter(|n| n.attribute("class") == Some("footprint")).count(), 3, "9, 10 and 6, not 5");
}
