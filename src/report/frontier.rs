//! `opq frontier`: the exact trade-off between the task probability and the objective.
//!
//! `ε ↦ max PH` (or `max PT`) subject to `Pr(task) ≥ ε` is concave and piecewise linear
//! on `[0, max task]`; its breakpoints are deterministic policies, the vertices of the
//! upper hull that [`crate::lp::hull`] finds. Below the first breakpoint (the objective's
//! own optimum) the curve is flat. Printed as a table, JSON, CSV, or an SVG plot with the
//! file's thresholds marked.

use super::svg::{Svg, text_width};
use crate::diag::{Code, Diagnostic};
use crate::lp::{Goal, Lp, LpError, Solver, hull};
use crate::pipeline;
use crate::syntax::ast::Objective;
use serde::Serialize;
use std::fmt::Write;

/// One breakpoint, in the objective's terms.
#[derive(Clone, Debug, Serialize)]
pub struct Point {
    pub task_probability: f64,
    /// `PH` for opacity, `PT = 1 − PH` for transparency.
    pub value: f64,
    pub lambda_lo: f64,
    /// `null` in JSON where infinite (the last breakpoint).
    pub lambda_hi: Option<f64>,
}

/// A threshold of the file, on the curve.
#[derive(Clone, Debug, Serialize)]
pub struct Mark {
    pub threshold: f64,
    pub text: String,
    /// The curve's value there (`None`: above the largest task probability).
    pub value: Option<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Curve {
    pub scenario: String,
    pub objective: &'static str,
    pub max_task_probability: f64,
    pub breakpoints: Vec<Point>,
    pub thresholds: Vec<Mark>,
}

impl Curve {
    /// The value at task probability `eps` (flat below the first breakpoint, linear
    /// between breakpoints, `None` above the last).
    pub fn value_at(&self, eps: f64) -> Option<f64> {
        let first = self.breakpoints.first()?;
        if eps <= first.task_probability {
            return Some(first.value);
        }
        for w in self.breakpoints.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            if eps <= b.task_probability {
                let f = (eps - a.task_probability) / (b.task_probability - a.task_probability);
                return Some(a.value + f * (b.value - a.value));
            }
        }
        let last = self.breakpoints.last()?;
        (eps <= last.task_probability + 1e-9).then_some(last.value)
    }
}

/// Builds the scenario and computes its whole curve.
pub fn compute(
    source: &str,
    objective: Option<Objective>,
    variant: Option<&str>,
) -> Result<(Curve, Vec<Diagnostic>), Vec<Diagnostic>> {
    let opts = pipeline::Options { objective, variant: variant.map(str::to_string), ..pipeline::Options::default() };
    compute_with(source, &pipeline::Files::default(), &opts)
}

/// [`compute`] with the files the scenario imports, for `opts`' objective (else the
/// file's) and variant, within its limits; its cancel question is asked at every split
/// of the curve.
pub fn compute_with(
    source: &str,
    files: &pipeline::Files,
    opts: &pipeline::Options,
) -> Result<(Curve, Vec<Diagnostic>), Vec<Diagnostic>> {
    let (objective, variant, limits) = (opts.objective, opts.variant.as_deref(), opts.limits);
    let (built, warnings) = pipeline::build_with(source, variant, files, limits)?;
    let Some(objective) = objective.or(built.checked.objective) else {
        return Err(vec![
            Diagnostic::error(Code::Objective, "no objective: the file gives none and neither does the command line")
                .help("add `objective opacity` (or `transparency`) to the file, or pass `--objective opacity`"),
        ]);
    };
    let quotient = pipeline::bisimulation(source, &built.product, limits, &opts.cancel)?;
    let lp = Lp::new(&quotient.mdp, Solver::PolicyIteration, limits).with_cancel(opts.cancel.clone());
    let goal = match objective {
        Objective::Opacity => Goal::MaxOpacity,
        Objective::Transparency => Goal::MinOpacity,
    };
    let pts = lp.hull(goal).map_err(|e| match e {
        LpError::Cancelled => pipeline::cancelled_while("computing the trade-off curve"),
        e => vec![
            Diagnostic::error(Code::Solver, format!("computing the trade-off curve: {e:?}"))
                .help("this is a bug or a numerically hard instance; please report it together with the scenario file"),
        ],
    })?;
    let breakpoints: Vec<Point> = pts
        .iter()
        .map(|b: &hull::Breakpoint| Point {
            // Rounding may put a certain task a hair above 1, as `opq compile` caps it.
            task_probability: b.task_probability.min(1.0),
            value: match objective {
                Objective::Opacity => b.opacity,
                Objective::Transparency => 1.0 - b.opacity,
            },
            lambda_lo: b.lambda_lo,
            lambda_hi: b.lambda_hi.is_finite().then_some(b.lambda_hi),
        })
        .collect();
    let max_task = breakpoints.last().map(|p| p.task_probability).unwrap_or(0.0);
    let c = &built.checked;
    let scenario = match variant {
        Some(v) => format!("{}/{v}", c.name),
        None => c.name.clone(),
    };
    let mut curve = Curve {
        scenario,
        objective: objective.as_str(),
        max_task_probability: max_task,
        breakpoints,
        thresholds: Vec::new(),
    };
    curve.thresholds = c
        .thresholds
        .iter()
        .zip(&c.threshold_spans)
        .map(|(&t, sp)| {
            let text = source.get(sp.start..sp.end).map(str::trim).filter(|s| s.parse::<f64>().ok() == Some(t));
            Mark {
                threshold: t,
                text: text.map(str::to_string).unwrap_or_else(|| crate::check::fmt_num(t)),
                value: curve.value_at(t),
            }
        })
        .collect();
    Ok((curve, warnings))
}

fn value_name(c: &Curve) -> &'static str {
    if c.objective == "opacity" { "opacity PH" } else { "transparency PT" }
}

fn fmt_lambda(l: Option<f64>) -> String {
    l.map(|x| format!("{x:.6}")).unwrap_or_else(|| "inf".into())
}

pub fn table(c: &Curve) -> String {
    let mut s = String::new();
    let vn = value_name(c);
    s.push_str(&crate::wrap::words(
        &format!("scenario {}: the largest {vn} for each task probability", c.scenario),
        "",
        "  ",
    ));
    let _ = writeln!(s, "largest achievable task probability: {:.6}", c.max_task_probability);
    let _ = writeln!(
        s,
        "{} breakpoints (concave, piecewise linear between them, flat below the first):",
        c.breakpoints.len()
    );
    let _ = writeln!(s, "{:>16}  {:>16}  {:>23}", "task probability", vn, "multiplier range");
    for p in &c.breakpoints {
        let _ = writeln!(
            s,
            "{:>16.6}  {:>16.6}  {:>23}",
            p.task_probability,
            p.value,
            format!("[{:.6}, {}]", p.lambda_lo, fmt_lambda(p.lambda_hi))
        );
    }
    if !c.thresholds.is_empty() {
        let _ = writeln!(s);
        let _ = writeln!(s, "{:>10}  {:>16}", "threshold", vn);
        for m in &c.thresholds {
            let v = m.value.map(|v| format!("{v:.6}")).unwrap_or_else(|| "infeasible".into());
            let _ = writeln!(s, "{:>10}  {:>16}", m.text, v);
        }
    }
    s
}

pub fn json(c: &Curve) -> String {
    let mut s = serde_json::to_string_pretty(c).expect("serializing plain data cannot fail");
    s.push('\n');
    s
}

pub fn csv(c: &Curve) -> String {
    let mut s = String::from("task_probability,value,lambda_lo,lambda_hi\n");
    for p in &c.breakpoints {
        let hi = p.lambda_hi.map(|x| x.to_string()).unwrap_or_else(|| "inf".into());
        let _ = writeln!(s, "{},{},{},{}", p.task_probability, p.value, p.lambda_lo, hi);
    }
    s
}

/// The font size of a threshold's label.
const LABEL_SIZE: f64 = 11.0;
/// The height of a row of threshold labels.
const LABEL_ROW: f64 = 14.0;

/// The row of each threshold's label, the labels centred above their lines at `xs`
/// (in any order): a label goes in the first row where it keeps 4 pixels from the
/// labels already there.
fn label_rows(xs: &[f64], texts: &[&str]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..xs.len()).collect();
    order.sort_by(|&a, &b| xs[a].total_cmp(&xs[b]).then(a.cmp(&b)));
    // Per row, the right end of its last label.
    let mut ends: Vec<f64> = Vec::new();
    let mut row = vec![0; xs.len()];
    for i in order {
        let half = text_width(texts[i], LABEL_SIZE, false) / 2.0;
        let r = ends.iter().position(|&e| xs[i] - half >= e + 4.0).unwrap_or(ends.len());
        if r == ends.len() {
            ends.push(0.0);
        }
        ends[r] = xs[i] + half;
        row[i] = r;
    }
    row
}

/// The radius of a breakpoint's marker.
pub const MARKER_RADIUS: f64 = 3.5;
/// Breakpoints this close to a marker (in pixels) share it.
pub const MARKER_REACH: f64 = 2.0 * MARKER_RADIUS + 2.0;

/// Where the markers of the breakpoints (plotted points, in order) go, so that they do
/// not overlap: a marker stands at a breakpoint and stands for the breakpoints after it
/// within [`MARKER_REACH`].
fn markers(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    for &p in pts {
        if out.last().is_none_or(|m| (p.0 - m.0).hypot(p.1 - m.1) >= MARKER_REACH) {
            out.push(p);
        }
    }
    out
}

/// The curve as a plot: task probability across, the objective up, both on [0, 1].
pub fn svg(c: &Curve) -> String {
    let (w, left, right, bottom) = (640.0, 70.0, 24.0, 56.0);
    let pw = w - left - right;
    let xs: Vec<f64> = c.thresholds.iter().map(|m| left + m.threshold.clamp(0.0, 1.0) * pw).collect();
    let texts: Vec<&str> = c.thresholds.iter().map(|m| m.text.as_str()).collect();
    let rows = label_rows(&xs, &texts);
    let n_rows = rows.iter().map(|&r| r + 1).max().unwrap_or(0);
    // The labels sit in rows above the plot, under the title.
    let top = 60.0 + LABEL_ROW * n_rows as f64;
    let ph = 336.0;
    let h = top + ph + bottom;
    let x = |t: f64| left + t.clamp(0.0, 1.0) * pw;
    let y = |v: f64| top + (1.0 - v.clamp(0.0, 1.0)) * ph;
    let plotted: Vec<(f64, f64)> = c.breakpoints.iter().map(|p| (x(p.task_probability), y(p.value))).collect();
    let mut g = Svg::new(w, h);
    let vn = value_name(c);
    g.text(w / 2.0, 26.0, 15.0, "middle", r#"font-weight="bold""#, &format!("{}: the exact trade-off", c.scenario));
    let n = c.breakpoints.len();
    let shared = if markers(&plotted).len() < n { ", close ones under one marker" } else { "" };
    g.text(
        w / 2.0,
        44.0,
        11.0,
        "middle",
        r##"id="breakpoint-count" fill="#333""##,
        &format!("{n} breakpoint{}{shared}; `opq frontier` lists them", if n == 1 { "" } else { "s" }),
    );
    g.open_group("axes", r##"stroke="#444" stroke-width="1""##);
    for i in 0..=10 {
        let t = i as f64 / 10.0;
        let (gx, gy) = (x(t), y(t));
        let grid = r##"stroke="#e3e3e3""##;
        g.line(gx, top, gx, top + ph, grid);
        g.line(left, gy, left + pw, gy, grid);
    }
    g.rect(left, top, pw, ph, r#"fill="none""#);
    g.close_group();
    g.open_group("ticks", r##"fill="#333""##);
    for i in 0..=5 {
        let t = i as f64 / 5.0;
        g.text(x(t), top + ph + 18.0, 11.0, "middle", "", &format!("{t:.1}"));
        g.text(left - 8.0, y(t) + 4.0, 11.0, "end", "", &format!("{t:.1}"));
    }
    g.text(left + pw / 2.0, h - 14.0, 13.0, "middle", "", "task probability threshold ε");
    g.y_axis_title(top + ph / 2.0, &format!("largest {vn}"));
    g.close_group();
    // The feasible region under the curve, then the curve itself.
    let mut pts: Vec<(f64, f64)> = Vec::new();
    if let Some(first) = c.breakpoints.first() {
        pts.push((x(0.0), y(first.value)));
    }
    pts.extend(c.breakpoints.iter().map(|p| (x(p.task_probability), y(p.value))));
    if let (Some(&(x0, _)), Some(&(x1, _))) = (pts.first(), pts.last()) {
        let mut area = pts.clone();
        area.push((x1, y(0.0)));
        area.push((x0, y(0.0)));
        g.polygon(&area, r##"id="achievable" fill="#c6dbef" fill-opacity="0.55" stroke="none""##);
    }
    g.polyline(&pts, r##"id="curve" fill="none" stroke="#1f5fa8" stroke-width="2.5" stroke-linejoin="round""##);
    // Breakpoints closer than a marker's size share one (the subtitle says so), so that
    // a cluster of them does not blur into a blot.
    g.open_group("breakpoints", r##"fill="#1f5fa8" stroke="white" stroke-width="1""##);
    for (mx, my) in markers(&plotted) {
        g.circle(mx, my, MARKER_RADIUS, "");
    }
    g.close_group();
    g.open_group("thresholds", r##"stroke="#c0392b" fill="#c0392b""##);
    // Each mark names its threshold centred above the top of its line (in rows, so
    // that close ones do not collide); the values are listed in a box at the lower left.
    for (i, m) in c.thresholds.iter().enumerate() {
        let tx = xs[i];
        let ly = top - 5.0 - LABEL_ROW * rows[i] as f64;
        g.line(tx, top, tx, top + ph, r#"class="threshold" stroke-dasharray="4 3" stroke-width="1""#);
        if let Some(v) = m.value {
            g.circle(tx, y(v), 4.5, r#"fill="white" stroke-width="2""#);
        }
        g.text(tx, ly, LABEL_SIZE, "middle", r#"class="threshold-label" stroke="none""#, &m.text);
    }
    if !c.thresholds.is_empty() {
        let n = c.thresholds.len() as f64;
        let (bx, by) = (left + 12.0, top + ph - 16.0 - 15.0 * n);
        g.rect(
            bx - 6.0,
            by - 14.0,
            200.0,
            15.0 * n + 20.0,
            r##"fill="white" fill-opacity="0.85" stroke="#c0392b" stroke-width="0.8""##,
        );
        g.text(bx, by, 11.0, "start", r##"stroke="none" fill="#333""##, &format!("the file's thresholds: {vn}"));
        for (i, m) in c.thresholds.iter().enumerate() {
            let v = m.value.map(|v| format!("{v:.6}")).unwrap_or_else(|| "infeasible".into());
            g.text(bx, by + 15.0 * (i + 1) as f64, 11.0, "start", r#"stroke="none""#, &format!("ε={}: {v}", m.text));
        }
    }
    g.close_group();
    g.finish()
}
