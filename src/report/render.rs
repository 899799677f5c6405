//! `opq render`: pictures of a scenario and of a plan.
//!
//! A gridworld is drawn as its grid: walls, alarm cells (hatched red), labelled regions,
//! the start (a green ring), every static sensor's coverage (one colour per sensor,
//! binary dashed and precise solid, with a legend), each drone's route and camera
//! footprint. With a threshold the plan goes on top: the expected number of visits to
//! each cell as a heat map (summed over the product states of the cell), the action
//! mass at each cell as arrows whose width is its probability, where the robot stops
//! (a square, its side growing with the stop mass), and where the observer sees it (an
//! eye). An explicit scenario becomes Graphviz DOT, one cluster per observation class,
//! the policy's choices weighted; SVG and PNG from there need `dot`.
//!
//! SVG is written by [`super::svg`]; PNG is that SVG rendered by `resvg` at twice the
//! size, with the system's fonts.

use super::svg::{Svg, num, text_width};
use crate::check::ModelSpec;
use crate::check::grid::GridSpec;
use crate::diag::{Code, Diagnostic};
use crate::model::Mdp;
use crate::pipeline::Compiled;
use crate::product::{START, STOP, TOP};
use crate::syntax::ast::{Direction, Objective, SensorKind};
use std::fmt::Write;

/// The largest grid drawn: more cells would not be readable and would make huge files.
pub const MAX_CELLS: u32 = 10_000;

/// Colours, named once so that tests can look for them.
pub const WALL: &str = "#2e2e2e";
pub const START_COLOUR: &str = "#1a9641";
const ALARM_COLOUR: &str = "#d7301f";
const HEAT: &str = "#f16913";
const ARROW: &str = "#1b1b1b";
const EYE: &str = "#2166ac";
const DRONE: &str = "#c51b7d";
/// One colour per static sensor, in declaration order (then again).
const SENSOR_COLOURS: [&str; 6] = ["#e6ab02", "#4daf4a", "#3f3f9f", "#984ea3", "#1f78b4", "#a6761d"];

/// Pixels per cell.
pub const CELL: f64 = 64.0;
/// The grid's top-left corner in the picture.
pub const ORIGIN: (f64, f64) = (24.0, 78.0);

// The layout of a cell, from its centre: the plan's arrows are arms along the axes from
// `ARM_FROM` to `ARM_TO`, at most `ARM_HALF` wide on either side of their axis; the start
// ring and the stop square fit inside `ARM_FROM`; the texts (region top left, visits
// bottom left, cell number bottom right) and the eye (top right) keep to the corners
// the arms leave free.
/// Where an arrow starts, from the cell's centre.
const ARM_FROM: f64 = 0.2 * CELL;
/// Where an arrow's tip is, from the cell's centre.
const ARM_TO: f64 = 0.42 * CELL;
/// The widest stroke of an arrow (action mass 1).
const ARM_WIDTH: f64 = 7.0;
/// An arrow head's length for stroke width `w`; its half-width is 0.6 of that.
fn head_len(w: f64) -> f64 {
    4.0 + 0.6 * w
}
/// How far the widest arrow reaches either side of its axis.
pub const ARM_HALF: f64 = 0.6 * (4.0 + 0.6 * ARM_WIDTH);
/// The start ring's radius (drawn with stroke width `START_STROKE`) and the largest
/// stop square's side: the ring lies between the square and the arrows.
pub const START_RADIUS: f64 = 0.165 * CELL;
const START_STROKE: f64 = 3.0;
const STOP_MAX: f64 = 12.0;
/// Texts in a cell keep this far from its edge.
const PAD: f64 = 4.0;

/// What `opq render` writes.
#[derive(Debug)]
pub enum Output {
    Text(String),
    Bytes(Vec<u8>),
}

fn render_error(msg: impl Into<String>, help: &str) -> Diagnostic {
    Diagnostic::error(Code::Render, msg.into()).help(help.to_string())
}

/// Whether `ext` names a picture format (`svg`, `png`, `dot`, lower case).
pub fn picture_format(ext: &str) -> Result<(), Diagnostic> {
    if matches!(ext, "svg" | "png" | "dot") {
        return Ok(());
    }
    Err(render_error(
        format!("cannot draw a picture as `{}`", crate::diag::escape_controls(ext)),
        "ask for `svg`, `png` or (explicit scenarios) `dot`",
    ))
}

/// `opq render`: the picture of the checked scenario in the format `ext` (`svg`, `png`,
/// `dot`), with `plan`'s first threshold drawn on top (its label as written).
pub fn picture(
    checked: &crate::check::Checked,
    variant: Option<&str>,
    plan: Option<(&Compiled, &str)>,
    ext: &str,
) -> Result<Output, Vec<Diagnostic>> {
    picture_format(ext).map_err(|d| vec![d])?;
    let label = plan.map_or("", |p| p.1);
    let compiled = plan.map(|p| p.0);
    match &checked.model {
        ModelSpec::Grid(g) => {
            if ext == "dot" {
                return Err(vec![render_error(
                    "a gridworld is drawn as a picture, not as DOT",
                    "name the output file `.svg` or `.png`",
                )]);
            }
            if g.cells() > MAX_CELLS {
                return Err(vec![render_error(
                    format!("the grid has {} cells; at most {MAX_CELLS} are drawn", g.cells()),
                    "render a smaller grid; a picture of this one would not be readable",
                )]);
            }
            let plan = compiled.map(|c| Plan::of(c, g, label));
            let svg = grid_svg(&checked.name, variant, g, plan.as_ref());
            if ext == "png" {
                Ok(Output::Bytes(png(&svg).map_err(|m| vec![render_error(m, RESVG)])?))
            } else {
                Ok(Output::Text(svg))
            }
        }
        ModelSpec::Explicit(_) => {
            let mdp = crate::model::lower(checked);
            let dot = explicit_dot(&checked.name, &mdp, &checked.start_name, &checked.stop_name, compiled, label);
            Ok(match ext {
                "dot" => Output::Text(dot),
                "svg" => Output::Text(run_dot(&dot)?),
                _ => Output::Bytes(png(&run_dot(&dot)?).map_err(|m| vec![render_error(m, RESVG)])?),
            })
        }
    }
}

const RESVG: &str = "this is a bug in opq's SVG; please report it with the scenario file";

/// The SVG rendered to PNG at twice its size.
pub fn png(svg: &str) -> Result<Vec<u8>, String> {
    rasterize(svg)?.encode_png().map_err(|e| format!("encoding the PNG: {e}"))
}

/// The SVG rendered to pixels at twice its size, with the system's fonts (text is
/// left out where none is installed; the drawing does not depend on it).
pub fn rasterize(svg: &str) -> Result<resvg::tiny_skia::Pixmap, String> {
    let mut opt = resvg::usvg::Options::default();
    let db = opt.fontdb_mut();
    db.load_system_fonts();
    // Generic families default to fonts a Linux system often lacks (Arial, Times New
    // Roman): point them at DejaVu, Debian's default, when it is there.
    if db.faces().any(|f| f.families.iter().any(|(n, _)| n == "DejaVu Sans")) {
        db.set_sans_serif_family("DejaVu Sans");
        db.set_serif_family("DejaVu Serif");
        db.set_monospace_family("DejaVu Sans Mono");
    }
    let tree = resvg::usvg::Tree::from_str(svg, &opt).map_err(|e| format!("reading the SVG: {e}"))?;
    let size = tree.size().to_int_size();
    let mut pixmap = resvg::tiny_skia::Pixmap::new(size.width() * 2, size.height() * 2)
        .ok_or_else(|| "the picture is too large to rasterize".to_string())?;
    resvg::render(&tree, resvg::tiny_skia::Transform::from_scale(2.0, 2.0), &mut pixmap.as_mut());
    Ok(pixmap)
}

/// The neighbour of `c` in direction `d`, inside the grid (semantics.md §4).
fn step(g: &GridSpec, c: u32, d: Direction) -> Option<u32> {
    let (r, col) = g.row_col(c);
    match d {
        Direction::North if r > 0 => Some(c - g.width),
        Direction::South if r + 1 < g.height => Some(c + g.width),
        Direction::East if col + 1 < g.width => Some(c + 1),
        Direction::West if col > 0 => Some(c - 1),
        _ => None,
    }
}

/// A drone's camera footprint at cell `c`: the cell itself and its camera offsets.
fn footprint(g: &GridSpec, d: &crate::check::grid::Drone, c: u32) -> Vec<u32> {
    let mut v = vec![c];
    v.extend(d.camera.iter().filter_map(|&dir| step(g, c, dir)));
    v
}

/// A gridworld MDP state's robot cell and each drone's cell, read from its name
/// (`cell(row,col) d@here>next …`, as `model::grid` writes it).
fn grid_state(name: &str) -> Option<(u32, Vec<u32>)> {
    let mut parts = name.split(' ');
    let cell = parts.next()?.split('(').next()?.parse().ok()?;
    let drones = parts.map(|p| p.split('@').nth(1).and_then(|x| x.split('>').next()).and_then(|x| x.parse().ok()));
    Some((cell, drones.collect::<Option<Vec<u32>>>()?))
}

/// The plan at one threshold, summed per cell.
pub struct Plan {
    pub title: String,
    /// Expected visits per cell.
    pub visits: Vec<f64>,
    /// Expected visits during which the observer sees the robot.
    pub seen: Vec<f64>,
    /// Action mass per cell: `[N, S, E, W, stop]`, shares of the cell's visits.
    pub mass: Vec<[f64; 5]>,
}

impl Plan {
    /// The plan of the first threshold.
    pub fn of(c: &Compiled, g: &GridSpec, label: &str) -> Plan {
        Plan::of_result(c, 0, g, label)
    }

    /// The plan of threshold `index` of `c` (it must exist).
    pub fn of_result(c: &Compiled, index: usize, g: &GridSpec, label: &str) -> Plan {
        let n = g.cells() as usize;
        let (mut visits, mut seen, mut mass) = (vec![0.0; n], vec![0.0; n], vec![[0.0; 5]; n]);
        let r = &c.results[index];
        let cells: Vec<Option<(u32, Vec<u32>)>> = c.mdp.state_names.iter().map(|s| grid_state(s)).collect();
        let sensed: Vec<bool> = (0..n as u32).map(|x| g.sensors.iter().any(|s| s.cover.contains(&x))).collect();
        for row in r.policy.rows() {
            let s = c.product.states[row.state as usize].mdp;
            if s == TOP {
                continue;
            }
            let Some((cell, drones)) = &cells[s as usize] else { continue };
            let k = *cell as usize;
            visits[k] += row.occupancy;
            let by_drone = g.drones.iter().zip(drones).any(|(d, &at)| footprint(g, d, at).contains(cell));
            if sensed[k] || by_drone {
                seen[k] += row.occupancy;
            }
            for &(ch, p) in row.actions {
                let slot = match c.product.choice_action[ch as usize] {
                    START => continue,
                    STOP => 4,
                    a => match c.mdp.action_names[a as usize].as_str() {
                        "N" => 0,
                        "S" => 1,
                        "E" => 2,
                        _ => 3,
                    },
                };
                mass[k][slot] += row.occupancy * p;
            }
        }
        for (m, &v) in mass.iter_mut().zip(&visits) {
            if v > 0.0 {
                m.iter_mut().for_each(|x| *x /= v);
            }
        }
        let vn = if c.objective == Objective::Opacity { "PH" } else { "PT" };
        let title = format!(
            "maximize {} with Pr(task) ≥ {label}: {vn} {:.6}, task probability {:.6}",
            c.objective.as_str(),
            r.value,
            r.task_probability
        );
        Plan { title, visits, seen, mass }
    }
}

/// The centre of cell `c`.
pub fn centre(g: &GridSpec, c: u32) -> (f64, f64) {
    let (r, col) = g.row_col(c);
    (ORIGIN.0 + (col as f64 + 0.5) * CELL, ORIGIN.1 + (r as f64 + 0.5) * CELL)
}

/// The subtitle of a picture without a plan.
pub const NO_PLAN: &str = "the scenario (no plan: pass --threshold)";

pub fn grid_svg(name: &str, variant: Option<&str>, g: &GridSpec, plan: Option<&Plan>) -> String {
    let (gw, gh) = (g.width as f64 * CELL, g.height as f64 * CELL);
    let vmax = plan.map(|p| p.visits.iter().cloned().fold(0.0, f64::max)).unwrap_or(0.0);
    let entries = legend_entries(g, plan, vmax);
    let legend_w = legend_width(&entries).max(226.0) + 24.0;
    let width = ORIGIN.0 + gw + 24.0 + legend_w;
    let legend_h = 30.0 + 22.0 * entries.len() as f64;
    let height = (ORIGIN.1 + gh + 24.0).max(ORIGIN.1 + legend_h);
    let mut s = Svg::new(width, height);
    let scenario = match variant {
        Some(v) => format!("{name} (variant {v})"),
        None => name.to_string(),
    };
    s.text(ORIGIN.0, 30.0, 18.0, "start", r#"font-weight="bold""#, &scenario);
    let sub = plan.map(|p| p.title.clone()).unwrap_or_else(|| NO_PLAN.into());
    s.text(ORIGIN.0, 54.0, 13.0, "start", r##"fill="#333""##, &sub);
    s.raw(&format!(
        r##"<defs><pattern id="alarm-hatch" width="8" height="8" patternUnits="userSpaceOnUse" patternTransform="rotate(45)"><rect x="0" y="0" width="3" height="8" fill="{ALARM_COLOUR}" fill-opacity="0.45"/></pattern></defs>"##
    ));
    let cell_xy = |c: u32| {
        let (r, col) = g.row_col(c);
        (ORIGIN.0 + col as f64 * CELL, ORIGIN.1 + r as f64 * CELL)
    };
    let open: Vec<u32> = (0..g.cells()).filter(|&c| !g.wall[c as usize]).collect();

    // Cells: the heat map under everything.
    s.open_group("cells", r##"stroke="#b0b0b0" stroke-width="1""##);
    for c in 0..g.cells() {
        let (x, y) = cell_xy(c);
        if g.wall[c as usize] {
            s.rect(x, y, CELL, CELL, &format!(r#"class="wall" fill="{WALL}""#));
        } else {
            let v = plan.map(|p| p.visits[c as usize]).unwrap_or(0.0);
            if v > 0.0 && vmax > 0.0 {
                let a = 0.1 + 0.75 * (v / vmax);
                s.rect(x, y, CELL, CELL, &format!(r#"class="heat" fill="{HEAT}" fill-opacity="{}""#, num3(a)));
            } else {
                s.rect(x, y, CELL, CELL, r#"fill="white""#);
            }
        }
    }
    s.close_group();
    s.open_group("alarms", &format!(r#"stroke="{ALARM_COLOUR}" stroke-width="2""#));
    for &c in open.iter().filter(|&&c| g.alarm[c as usize]) {
        let (x, y) = cell_xy(c);
        s.rect(x + 1.0, y + 1.0, CELL - 2.0, CELL - 2.0, r#"fill="url(#alarm-hatch)""#);
    }
    s.close_group();
    // Sensor coverage: nested outlines, one colour per sensor.
    s.open_group("sensors", r#"fill="none" stroke-width="3""#);
    let mut depth = vec![0u32; g.cells() as usize];
    for (i, sen) in g.sensors.iter().enumerate() {
        let col = SENSOR_COLOURS[i % SENSOR_COLOURS.len()];
        let dash = if sen.kind == SensorKind::Binary { r#" stroke-dasharray="6 4""# } else { "" };
        s.open_group(&format!("sensor-{}", sen.name), &format!(r#"stroke="{col}"{dash}"#));
        for &c in &sen.cover {
            let (x, y) = cell_xy(c);
            let d = 3.0 + 4.0 * depth[c as usize] as f64;
            depth[c as usize] += 1;
            s.rect(x + d, y + d, CELL - 2.0 * d, CELL - 2.0 * d, "");
        }
        s.close_group();
    }
    s.close_group();
    // Drones: camera footprint over the whole route, then the route.
    for d in &g.drones {
        s.open_group(&format!("drone-{}", d.name), &format!(r#"stroke="{DRONE}""#));
        // A wall stays a wall: the footprint is shaded on the open cells it covers.
        let mut seen: Vec<u32> =
            d.route.iter().flat_map(|&c| footprint(g, d, c)).filter(|&c| !g.wall[c as usize]).collect();
        seen.sort_unstable();
        seen.dedup();
        for &c in &seen {
            let (x, y) = cell_xy(c);
            s.rect(x, y, CELL, CELL, &format!(r#"class="footprint" fill="{DRONE}" fill-opacity="0.16" stroke="none""#));
        }
        let pts: Vec<(f64, f64)> = d.route.iter().map(|&c| centre(g, c)).collect();
        s.polyline(&pts, r#"class="route" fill="none" stroke-width="3" stroke-dasharray="2 5" stroke-linecap="round""#);
        if let Some(&(x, y)) = pts.first() {
            let r = 9.0;
            s.polygon(&[(x, y - r), (x + r, y), (x, y + r), (x - r, y)], &format!(r#"fill="{DRONE}" stroke="white""#));
        }
        s.close_group();
    }
    // Labels: regions top left, cell numbers bottom right.
    s.open_group("labels", "");
    for c in 0..g.cells() {
        let (x, y) = cell_xy(c);
        let fill = if g.wall[c as usize] { "#9a9a9a" } else { "#666" };
        s.text(x + CELL - 4.0, y + CELL - 5.0, 9.0, "end", &format!(r#"fill="{fill}""#), &c.to_string());
    }
    // A region's name in the top-left corner: the whole top edge without a plan, the
    // quarter left of the arrows with one; a name too long for its room is drawn smaller
    // (down to 9), then cut short with `…`.
    let room = if plan.is_some() { CELL / 2.0 - ARM_HALF - 6.0 - 1.0 } else { CELL - 2.0 * 6.0 };
    for (r, cells) in &g.regions {
        let (size, shown) = fit(r, room, 16.0, 9.0, true);
        for &c in cells {
            let (x, y) = cell_xy(c);
            s.text(x + 6.0, y + 19.0, size, "start", r#"font-weight="bold" class="region""#, &shown);
        }
    }
    s.close_group();
    // The start.
    s.open_group("start", &format!(r#"fill="none" stroke="{START_COLOUR}" stroke-width="{}""#, num(START_STROKE)));
    for &(c, p) in g.start.iter().filter(|x| x.1 > 0.0) {
        let (x, y) = centre(g, c);
        s.circle(x, y, START_RADIUS, &format!(r#"stroke-opacity="{}""#, num3(0.4 + 0.6 * p)));
    }
    s.close_group();
    if let Some(p) = plan {
        draw_plan(&mut s, g, p, &open);
    }
    legend(&mut s, &entries, ORIGIN.0 + gw + 24.0, ORIGIN.1);
    s.finish()
}

/// The font size (from `size` down to `min`) and text that fit `text` in `room` wide,
/// cut with `…` where even `min` is too large.
fn fit(text: &str, room: f64, size: f64, min: f64, bold: bool) -> (f64, String) {
    let w = text_width(text, size, bold);
    if w <= room {
        return (size, text.to_string());
    }
    let smaller = (size * room / w).floor();
    if smaller >= min {
        return (smaller, text.to_string());
    }
    let keep = (room / text_width("x", min, bold)).floor() as usize;
    let cut: String = text.chars().take(keep.saturating_sub(1)).chain(['…']).collect();
    (min, cut)
}

fn num3(x: f64) -> String {
    let s = format!("{x:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn draw_plan(s: &mut Svg, g: &GridSpec, p: &Plan, open: &[u32]) {
    s.open_group("policy", &format!(r#"fill="{ARROW}" stroke="{ARROW}""#));
    let dirs = [(0.0, -1.0), (0.0, 1.0), (1.0, 0.0), (-1.0, 0.0)];
    for &c in open {
        let k = c as usize;
        if p.visits[k] <= 0.0 {
            continue;
        }
        let (cx, cy) = centre(g, c);
        for (i, &(dx, dy)) in dirs.iter().enumerate() {
            let m = p.mass[k][i];
            if m < 0.005 {
                continue;
            }
            let w = 1.0 + (ARM_WIDTH - 1.0) * m;
            let (x0, y0) = (cx + dx * ARM_FROM, cy + dy * ARM_FROM);
            let (x1, y1) = (cx + dx * ARM_TO, cy + dy * ARM_TO);
            let head = head_len(w);
            let (bx, by) = (x1 - dx * head, y1 - dy * head);
            s.line(x0, y0, bx, by, &format!(r#"class="arrow" stroke-width="{}""#, num(w)));
            let (px, py) = (-dy, dx);
            s.polygon(
                &[(x1, y1), (bx + px * head * 0.6, by + py * head * 0.6), (bx - px * head * 0.6, by - py * head * 0.6)],
                r#"class="arrow-head" stroke="none""#,
            );
        }
        let stop = p.mass[k][4];
        if stop >= 0.005 {
            let side = 4.0 + (STOP_MAX - 4.0) * stop.sqrt();
            s.rect(cx - side / 2.0, cy - side / 2.0, side, side, r#"class="stop" stroke="white" stroke-width="1.5""#);
        }
        if p.seen[k] > 0.0 {
            eye(s, cx + CELL * 0.28, cy - CELL * 0.3, (p.seen[k] / p.visits[k]).clamp(0.0, 1.0));
        }
        // The visits in the bottom-left corner, left of the arrows.
        let v = p.visits[k];
        let text = if v < 10.0 {
            format!("{v:.2}")
        } else if v < 100.0 {
            format!("{v:.1}")
        } else {
            format!("{v:.0}")
        };
        let (size, text) = fit(&text, CELL / 2.0 - PAD - ARM_HALF - 1.0, 9.0, 6.0, false);
        s.text(
            cx - CELL / 2.0 + PAD,
            cy + CELL / 2.0 - 5.0,
            size,
            "start",
            r##"class="visits" stroke="none" fill="#000""##,
            &text,
        );
    }
    s.close_group();
}

/// An eye: where the observer sees the robot; `share` of the cell's visits are seen.
fn eye(s: &mut Svg, x: f64, y: f64, share: f64) {
    s.raw(&format!(
        r#"<g class="seen" opacity="{}"><ellipse cx="{}" cy="{}" rx="9" ry="5.5" fill="white" stroke="{EYE}" stroke-width="1.8"/><circle cx="{}" cy="{}" r="3" fill="{EYE}" stroke="none"/></g>"#,
        num3(0.45 + 0.55 * share),
        num(x),
        num(y),
        num(x),
        num(y)
    ));
}

/// A sensor's or camera's noise for the legend (semantics.md §3c): `, miss 0.1, false
/// 0.02`, empty when it is exact.
fn noise_note(miss: f64, false_alarm: f64) -> String {
    let mut out = String::new();
    if miss > 0.0 {
        out.push_str(&format!(", miss {}", crate::check::fmt_num(miss)));
    }
    if false_alarm > 0.0 {
        out.push_str(&format!(", false {}", crate::check::fmt_num(false_alarm)));
    }
    out
}

/// Draws a legend sample with its box's top left corner at the point given.
pub type DrawSample = Box<dyn Fn(&mut Svg, f64, f64)>;

/// One line of the legend: a sample drawn in a box `width` wide and 16 high, and its
/// text right of the box.
pub struct Entry {
    pub width: f64,
    pub draw: DrawSample,
    pub text: String,
}

impl Entry {
    /// An entry with the usual 20-wide sample.
    fn new(draw: impl Fn(&mut Svg, f64, f64) + 'static, text: impl Into<String>) -> Entry {
        Entry { width: 20.0, draw: Box::new(draw), text: text.into() }
    }
}

/// The legend's font size.
const LEGEND_SIZE: f64 = 12.0;
/// The gap between a legend sample and its text.
const LEGEND_GAP: f64 = 10.0;

/// Where the legend's texts start, right of its widest sample.
fn legend_text_x(entries: &[Entry]) -> f64 {
    entries.iter().map(|e| e.width).fold(20.0, f64::max) + LEGEND_GAP
}

/// The legend's width: its widest text, after the samples.
fn legend_width(entries: &[Entry]) -> f64 {
    legend_text_x(entries) + entries.iter().map(|e| text_width(&e.text, LEGEND_SIZE, false)).fold(0.0, f64::max)
}

/// What the legend explains, one entry a line, in order.
fn legend_entries(g: &GridSpec, plan: Option<&Plan>, vmax: f64) -> Vec<Entry> {
    let mut v = vec![
        Entry::new(|s, x, y| s.rect(x, y, 20.0, 16.0, &format!(r#"fill="{WALL}""#)), "wall"),
        Entry::new(
            |s, x, y| {
                s.rect(
                    x,
                    y,
                    20.0,
                    16.0,
                    &format!(r#"fill="url(#alarm-hatch)" stroke="{ALARM_COLOUR}" stroke-width="2""#),
                )
            },
            "alarm (the play stops)",
        ),
        Entry::new(
            |s, x, y| {
                s.circle(
                    x + 10.0,
                    y + 8.0,
                    START_RADIUS * 0.7,
                    &format!(r#"fill="none" stroke="{START_COLOUR}" stroke-width="{}""#, num(START_STROKE)),
                )
            },
            "start",
        ),
    ];
    if !g.regions.is_empty() {
        let mut names: Vec<String> = g.regions.iter().map(|(r, _)| r.clone()).collect();
        names.sort_unstable();
        names.dedup();
        let shown = if names.len() > 4 { format!("{}, …", names[..4].join(", ")) } else { names.join(", ") };
        // The first name as the cells show it, in its own width.
        let (size, sample) = fit(&names[0], 120.0, 16.0, 9.0, true);
        let width = text_width(&sample, size, true) + 3.0;
        v.push(Entry {
            width,
            draw: Box::new(move |s, x, y| {
                s.text(x + 3.0, y + 14.0, size, "start", r#"font-weight="bold" class="legend-sample""#, &sample)
            }),
            text: format!("region{} {shown}", if names.len() > 1 { "s" } else { "" }),
        });
    }
    for (i, sen) in g.sensors.iter().enumerate() {
        let col = SENSOR_COLOURS[i % SENSOR_COLOURS.len()];
        let (dash, kind) =
            if sen.kind == SensorKind::Binary { (r#" stroke-dasharray="6 4""#, "binary") } else { ("", "precise") };
        v.push(Entry::new(
            move |s, x, y| {
                s.rect(x + 1.5, y + 1.5, 17.0, 13.0, &format!(r#"fill="none" stroke="{col}" stroke-width="3"{dash}"#))
            },
            format!("sensor {} ({kind}{})", sen.name, noise_note(sen.miss, sen.false_alarm)),
        ));
    }
    for d in &g.drones {
        v.push(Entry::new(
            |s, x, y| {
                s.line(
                    x,
                    y + 8.0,
                    x + 20.0,
                    y + 8.0,
                    &format!(r#"stroke="{DRONE}" stroke-width="3" stroke-dasharray="2 5" stroke-linecap="round""#),
                )
            },
            format!("drone {} route (starts at ◆)", d.name),
        ));
        v.push(Entry::new(
            |s, x, y| s.rect(x, y, 20.0, 16.0, &format!(r#"fill="{DRONE}" fill-opacity="0.2""#)),
            if d.miss > 0.0 {
                format!("drone {} camera footprint (miss {})", d.name, crate::check::fmt_num(d.miss))
            } else {
                format!("drone {} camera footprint", d.name)
            },
        ));
    }
    if plan.is_some() {
        v.push(Entry::new(
            |s, x, y| s.rect(x, y, 20.0, 16.0, &format!(r#"fill="{HEAT}" fill-opacity="0.85""#)),
            format!("expected visits (darkest {:.2})", vmax),
        ));
        v.push(Entry::new(
            |s, x, y| {
                s.line(x, y + 8.0, x + 14.0, y + 8.0, &format!(r#"stroke="{ARROW}" stroke-width="6""#));
                s.polygon(
                    &[(x + 20.0, y + 8.0), (x + 12.0, y + 1.0), (x + 12.0, y + 15.0)],
                    &format!(r#"fill="{ARROW}""#),
                );
            },
            "action mass (width = probability)",
        ));
        v.push(Entry::new(
            |s, x, y| s.rect(x + 4.0, y + 2.0, 12.0, 12.0, &format!(r#"fill="{ARROW}""#)),
            "stop (side grows with its mass)",
        ));
        v.push(Entry::new(|s, x, y| eye(s, x + 10.0, y + 8.0, 1.0), "the observer sees the robot"));
        v.push(Entry::new(|s, x, y| eye(s, x + 10.0, y + 8.0, 0.0), "... on part of its visits (paler)"));
    }
    v
}

/// The legend at `(x, y0)`: each entry's sample, its text right of the widest sample
/// so that the texts line up and no sample runs into one.
fn legend(s: &mut Svg, entries: &[Entry], x: f64, y0: f64) {
    s.open_group("legend", "");
    let text_x = x + legend_text_x(entries);
    let mut y = y0 + 12.0;
    for e in entries {
        (e.draw)(s, x, y - 11.0);
        s.text(text_x, y + 2.0, LEGEND_SIZE, "start", r#"class="legend-text""#, &e.text);
        y += 22.0;
    }
    s.close_group();
}

/// The explicit MDP as DOT: one cluster per observation class (the observation of
/// entering a state), edges per action with their probabilities, and with a plan the
/// policy's action mass on each action (pen width) and the expected visits per state.
pub fn explicit_dot(
    name: &str,
    mdp: &Mdp,
    start_name: &str,
    stop_name: &str,
    plan: Option<&Compiled>,
    label: &str,
) -> String {
    explicit_dot_at(name, mdp, start_name, stop_name, plan.map(|c| (c, 0)), label)
}

/// [`explicit_dot`] with the plan of threshold `index` of the compiled scenario (it must
/// exist).
pub fn explicit_dot_at(
    name: &str,
    mdp: &Mdp,
    start_name: &str,
    stop_name: &str,
    plan: Option<(&Compiled, usize)>,
    label: &str,
) -> String {
    let n = mdp.n_states();
    let mut obs_of = vec![u32::MAX; n];
    // The class of a state is the observation of entering it (the start move's is `⋊`).
    // Under noise a state may emit several classes: it is drawn in its own, which the
    // lowering lists first.
    for s in 0..n as u32 {
        for r in mdp.rows(s) {
            for e in mdp.succs(r) {
                let t = mdp.succ_target[e] as usize;
                if !mdp.noisy || obs_of[t] == u32::MAX {
                    obs_of[t] = mdp.succ_obs[e];
                }
            }
        }
    }
    // Per MDP state: visits and action mass, summed over the memory.
    let mut visits = vec![0.0; n];
    let mut mass: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    let mut title = name.to_string();
    if let Some((c, index)) = plan {
        let r = &c.results[index];
        let vn = if c.objective == Objective::Opacity { "PH" } else { "PT" };
        title = format!(
            "{name}: maximize {} with Pr(task) ≥ {label}: {vn} {:.6}, task {:.6}",
            c.objective.as_str(),
            r.value,
            r.task_probability
        );
        for row in r.policy.rows() {
            let s = c.product.states[row.state as usize].mdp;
            if s == TOP {
                continue;
            }
            visits[s as usize] += row.occupancy;
            for &(ch, p) in row.actions {
                let a = c.product.choice_action[ch as usize];
                let m = &mut mass[s as usize];
                match m.iter_mut().find(|x| x.0 == a) {
                    Some(x) => x.1 += row.occupancy * p,
                    None => m.push((a, row.occupancy * p)),
                }
            }
        }
        for (m, &v) in mass.iter_mut().zip(&visits) {
            if v > 0.0 {
                m.iter_mut().for_each(|x| x.1 /= v);
            }
        }
    }
    let q = |s: &str| format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""));
    let mut o = String::new();
    let _ = writeln!(o, "digraph {} {{", q(name));
    // Noisy states (semantics.md §3c) are listed under the title.
    let title = std::iter::once(title)
        .chain(mdp.noise_notes.iter().map(|l| format!("noise {l}")))
        .collect::<Vec<_>>()
        .join("\n");
    let _ = writeln!(o, "  label={}; labelloc=t; fontname=\"Helvetica\";", q(&title));
    let _ = writeln!(o, "  node [shape=circle fontname=\"Helvetica\"]; edge [fontname=\"Helvetica\" fontsize=10];");
    let _ = writeln!(o, "  {} [shape=point width=0.15 label=\"\"];", q(start_name));
    let mut classes: Vec<u32> = obs_of.clone();
    classes.sort_unstable();
    classes.dedup();
    for (i, &o_id) in classes.iter().enumerate() {
        let members: Vec<u32> = (0..n as u32).filter(|&s| obs_of[s as usize] == o_id).collect();
        let cname = if o_id == u32::MAX { "the start only".to_string() } else { mdp.obs_names[o_id as usize].clone() };
        let _ = writeln!(
            o,
            "  subgraph cluster_{i} {{ label={}; style=rounded; color=\"#7a7a7a\";",
            q(&format!("observed: {cname}"))
        );
        for s in members {
            let nm = &mdp.state_names[s as usize];
            let v = visits[s as usize];
            let attrs = if plan.is_some() && v > 0.0 {
                format!(" label={} style=filled fillcolor=\"#fdd0a2\"", q(&format!("{nm}\n{v:.3}")))
            } else {
                String::new()
            };
            let _ = writeln!(
                o,
                "    {}{};",
                q(nm),
                if attrs.is_empty() { String::new() } else { format!(" [{}]", attrs.trim()) }
            );
        }
        let _ = writeln!(o, "  }}");
    }
    for &(s, p) in &mdp.initial {
        let _ = writeln!(o, "  {} -> {} [label={}];", q(start_name), q(&mdp.state_names[s as usize]), q(&fmt_p(p)));
    }
    for s in 0..n as u32 {
        for r in mdp.rows(s) {
            let a = mdp.row_action[r];
            let an = &mdp.action_names[a as usize];
            let m = mass[s as usize].iter().find(|x| x.0 == a).map(|x| x.1);
            for e in mdp.succs(r) {
                let t = mdp.succ_target[e];
                // Under noise a target has one entry per symbol: one edge, their sum.
                if mdp.noisy && mdp.succs(r).start < e && mdp.succ_target[e - 1] == t {
                    continue;
                }
                let p: f64 = if mdp.noisy {
                    mdp.succs(r).filter(|&f| mdp.succ_target[f] == t).map(|f| mdp.succ_prob[f]).sum()
                } else {
                    mdp.succ_prob[e]
                };
                let lbl = format!("{an} {}", fmt_p(p));
                let style = match (plan.is_some(), m) {
                    (true, Some(m)) if m > 1e-9 => format!(" penwidth={} color=\"#1b1b1b\"", num(1.0 + 5.0 * m)),
                    (true, _) => " color=\"#c8c8c8\" fontcolor=\"#a0a0a0\"".to_string(),
                    _ => String::new(),
                };
                let _ = writeln!(
                    o,
                    "  {} -> {} [label={}{style}];",
                    q(&mdp.state_names[s as usize]),
                    q(&mdp.state_names[t as usize]),
                    q(&lbl)
                );
            }
        }
        if let Some(m) = mass[s as usize].iter().find(|x| x.0 == STOP).map(|x| x.1).filter(|&m| m > 1e-9) {
            let _ = writeln!(
                o,
                "  {} [xlabel={}];",
                q(&mdp.state_names[s as usize]),
                q(&format!("{stop_name} {}", fmt_p(m)))
            );
        }
    }
    let _ = writeln!(o, "}}");
    o
}

fn fmt_p(p: f64) -> String {
    let s = format!("{p:.3}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// DOT to SVG with Graphviz's `dot`, or a clear error without it.
pub fn run_dot(dot: &str) -> Result<String, Vec<Diagnostic>> {
    use std::io::Write as _;
    use std::process::{Command, Stdio};
    let child =
        Command::new("dot").arg("-Tsvg").stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn();
    let mut child = child.map_err(|e| {
        vec![render_error(
            format!("an explicit scenario is drawn by Graphviz, and `dot` could not be run: {e}"),
            "install Graphviz (`apt install graphviz`), or write `-o plan.dot` and render it elsewhere",
        )]
    })?;
    if let Some(mut stdin) = child.stdin.take() {
        let _ = stdin.write_all(dot.as_bytes());
    }
    let out = child
        .wait_with_output()
        .map_err(|e| vec![render_error(format!("running `dot`: {e}"), "check the Graphviz installation")])?;
    if !out.status.success() {
        return Err(vec![render_error(
            format!("`dot` failed: {}", String::from_utf8_lossy(&out.stderr).trim()),
            "write `-o plan.dot` to see the DOT opq produced",
        )]);
    }
    String::from_utf8(out.stdout)
        .map_err(|_| vec![render_error("`dot` wrote invalid UTF-8", "check the Graphviz installation")])
}

#[cfg(test)]
mod tests {
    #[test]
    fn grid_state_names_parse() {
        assert_eq!(super::grid_state("30(5,0) d1@34>28"), Some((30, vec![34])));
        assert_eq!(super::grid_state("7(1,1)"), Some((7, vec![])));
        assert_eq!(super::grid_state("s1"), None);
    }
}
