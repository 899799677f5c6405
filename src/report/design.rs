//! The picture of a design (`opq design -o design.svg`): the gridworld with the fixed
//! sensors and drones and the design's candidates, drawn as `opq render` draws them.

use crate::design::{Answer, Ranked};
use crate::report::render;
use crate::report::svg::Svg;

/// The SVG of design `mask` of `answer`, titled with its value at `threshold`.
pub fn svg(answer: &Answer, mask: u64, threshold: f64) -> String {
    let g = answer.deployed(mask);
    let chosen: Vec<&str> = answer
        .candidates
        .iter()
        .enumerate()
        .filter(|(i, _)| mask >> i & 1 == 1)
        .map(|(_, c)| c.name.as_str())
        .collect();
    let at = answer.thresholds.iter().find(|t| t.threshold == threshold);
    let value = at.and_then(|t| t.best.iter().find(|r| r.mask == mask)).map(|r| r.value);
    let v = if answer.objective == "opacity" { "PH" } else { "PT" };
    let title = format!(
        "design {} (budget {}){}",
        if chosen.is_empty() { "of no candidate".to_string() } else { chosen.join(" + ") },
        answer.budget,
        match value {
            Some(x) => format!(": best {v} {x:.4} at threshold {}", crate::check::fmt_num(threshold)),
            None => String::new(),
        }
    );
    let mut svg = render::grid_svg(&answer.scenario, None, &g, None);
    // The legend tells the chosen candidates from the fixed sensors and drones.
    for name in &chosen {
        for what in ["sensor", "drone"] {
            let fixed = format!(">{what} {name} ");
            svg = svg.replace(&fixed, &format!(">candidate {what} {name} "));
        }
    }
    // The subtitle of a picture without a plan names the design instead.
    svg.replacen(render::NO_PLAN, &crate::report::svg::esc(&title), 1)
}

/// The value of the best design against the budget, one line per threshold (`opq design
/// --by-budget -o plot.svg`).
pub fn budget_svg(answers: &[Answer]) -> String {
    let (w, h) = (640.0, 440.0);
    let (left, right, top, bottom) = (70.0, 150.0, 48.0, 56.0);
    let (pw, ph) = (w - left - right, h - top - bottom);
    let lo = answers.first().map_or(0, |a| a.budget) as f64;
    let hi = answers.last().map_or(1, |a| a.budget) as f64;
    let x = |b: u64| left + if hi > lo { (b as f64 - lo) / (hi - lo) } else { 0.5 } * pw;
    let y = |v: f64| top + (1.0 - v.clamp(0.0, 1.0)) * ph;
    let v = answers.first().map_or("PH", |a| if a.objective == "opacity" { "PH" } else { "PT" });
    let name = answers.first().map_or("", |a| a.scenario.as_str());
    let mut g = Svg::new(w, h);
    g.text(
        left + pw / 2.0,
        26.0,
        15.0,
        "middle",
        r#"font-weight="bold""#,
        &format!("{name}: the best design's {v} by budget"),
    );
    g.open_group("axes", r##"stroke="#444" stroke-width="1""##);
    for i in 0..=10 {
        let gy = y(i as f64 / 10.0);
        g.line(left, gy, left + pw, gy, r##"stroke="#e3e3e3""##);
    }
    g.rect(left, top, pw, ph, r#"fill="none""#);
    g.close_group();
    g.open_group("ticks", r##"fill="#333""##);
    for i in 0..=5 {
        let t = i as f64 / 5.0;
        g.text(left - 8.0, y(t) + 4.0, 11.0, "end", "", &format!("{t:.1}"));
    }
    for a in answers {
        g.text(x(a.budget), top + ph + 18.0, 11.0, "middle", "", &a.budget.to_string());
    }
    g.text(left + pw / 2.0, h - 14.0, 13.0, "middle", "", "budget");
    g.y_axis_title(top + ph / 2.0, &format!("{v} of the best design"));
    g.close_group();
    const COLOURS: [&str; 6] = ["#1f5fa8", "#c0392b", "#2e8b57", "#8e44ad", "#d35400", "#555555"];
    let n = answers.first().map_or(0, |a| a.thresholds.len());
    for t in 0..n {
        let col = COLOURS[t % COLOURS.len()];
        // A step line: the best value holds from one budget up to the next.
        let mut pts = Vec::new();
        for (i, a) in answers.iter().enumerate() {
            let val = a.thresholds[t].value;
            if i > 0 {
                pts.push((x(a.budget), pts.last().map_or(y(val), |p: &(f64, f64)| p.1)));
            }
            pts.push((x(a.budget), y(val)));
        }
        g.polyline(&pts, &format!(r#"fill="none" stroke="{col}" stroke-width="2""#));
        g.open_group(&format!("threshold-{t}"), &format!(r#"fill="{col}""#));
        for a in answers {
            g.circle(x(a.budget), y(a.thresholds[t].value), 3.5, "");
        }
        let eps = answers.first().map_or(0.0, |a| a.thresholds[t].threshold);
        g.text(
            left + pw + 12.0,
            top + 16.0 + 18.0 * t as f64,
            12.0,
            "start",
            "",
            &format!("ε = {}", crate::check::fmt_num(eps)),
        );
        g.close_group();
    }
    g.finish()
}

/// The budget sweep as a table: per budget, the cheapest best design and its value at
/// each threshold.
pub fn budget_table(answers: &[Answer]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let Some(first) = answers.first() else { return s };
    let v = value_name(first);
    let _ = writeln!(s, "design {}: objective {}, the best design by budget", first.scenario, first.objective);
    let _ = write!(s, "{:>8}", "budget");
    for t in &first.thresholds {
        let _ = write!(s, "  {:>10}", format!("{v} at {}", crate::check::fmt_num(t.threshold)));
    }
    let _ = writeln!(s, "  best design (first threshold)");
    for a in answers {
        let _ = write!(s, "{:>8}", a.budget);
        for t in &a.thresholds {
            let _ = write!(s, "  {:>10.6}", t.value);
        }
        let best = a.thresholds.first().and_then(|t| t.best.first()).map(design_name).unwrap_or_default();
        let _ = writeln!(s, "  {best}");
    }
    s
}

/// One row per budget and threshold: `budget,threshold,value,design,cost`.
pub fn budget_csv(answers: &[Answer]) -> String {
    use std::fmt::Write;
    let mut s = String::from("budget,threshold,value,design,cost\n");
    for a in answers {
        for t in &a.thresholds {
            let (d, c) = t.best.first().map_or((String::new(), 0), |r| (r.candidates.join(" "), r.cost));
            let _ = writeln!(s, "{},{},{},{d},{c}", a.budget, crate::check::fmt_num(t.threshold), t.value);
        }
    }
    s
}

/// The picture of the best design (the cheapest of the tying ones) at the first
/// threshold; `None` when no threshold has a design.
pub fn best_svg(answer: &Answer) -> Option<String> {
    let t = answer.thresholds.first()?;
    let best = t.best.first()?;
    Some(svg(answer, best.mask, t.threshold))
}

fn value_name(a: &Answer) -> &'static str {
    if a.objective == "opacity" { "PH" } else { "PT" }
}

fn design_name(r: &Ranked) -> String {
    if r.candidates.is_empty() { "(none)".into() } else { r.candidates.join(" + ") }
}

/// The answer as a table for people.
pub fn table(a: &Answer) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let v = value_name(a);
    let goal = if a.objective == "opacity" { "least" } else { "most" };
    let _ = writeln!(s, "design {}: objective {}, budget {}", a.scenario, a.objective, a.budget);
    let cands: Vec<String> =
        a.candidates.iter().map(|c| format!("{} ({}, cost {})", c.name, serde_plain(&c.kind), c.cost)).collect();
    let _ = writeln!(s, "candidates: {}", cands.join(", "));
    let c = &a.counts;
    let _ = writeln!(
        s,
        "designs: {} affordable, {} maximal; solved {}, pruned by bounds {}, not solved {} (bound observers solved: {})",
        c.designs, c.maximal, c.solved, c.pruned_by_bound, c.not_solved, c.bounds
    );
    for t in &a.thresholds {
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "threshold {}: the {goal} {v} any design leaves is {:.6}",
            crate::check::fmt_num(t.threshold),
            t.value
        );
        let _ = writeln!(
            s,
            "  best designs ({}{}):",
            t.best.len(),
            if t.ties_complete { "" } else { ", search for ties incomplete" }
        );
        for r in &t.best {
            let _ = writeln!(
                s,
                "    {:<28} cost {:<4} {v} {:.6}  task {:.6}{}",
                design_name(r),
                r.cost,
                r.value,
                r.task_probability,
                if r.maximal { "" } else { "  (not maximal)" }
            );
        }
        if t.ranking.len() > 1 {
            let _ = writeln!(s, "  the best maximal designs (--top {}):", t.ranking.len());
        }
        for (i, r) in t.ranking.iter().enumerate().filter(|_| t.ranking.len() > 1) {
            let _ = writeln!(
                s,
                "    {}. {:<25} cost {:<4} {v} {:.6}  task {:.6}",
                i + 1,
                design_name(r),
                r.cost,
                r.value,
                r.task_probability
            );
        }
    }
    s
}

fn serde_plain(k: &crate::check::design::CandidateKind) -> &'static str {
    match k {
        crate::check::design::CandidateKind::Sensor => "sensor",
        crate::check::design::CandidateKind::Drone => "drone",
    }
}

/// The budget sweep as JSON.
pub fn budget_json(answers: &[Answer]) -> String {
    let mut s = serde_json::to_string_pretty(answers).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    s.push('\n');
    s
}

/// The answer as JSON (no timings: the same input gives the same bytes).
pub fn json(a: &Answer) -> String {
    let mut s = serde_json::to_string_pretty(a).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"));
    s.push('\n');
    s
}

/// One row per listed design: `threshold,list,rank,design,cost,value,task_probability,maximal`.
pub fn csv(a: &Answer) -> String {
    use std::fmt::Write;
    let mut s = String::from("threshold,list,rank,design,cost,value,task_probability,maximal\n");
    for t in &a.thresholds {
        for (list, rows) in [("best", &t.best), ("ranking", &t.ranking)] {
            for (i, r) in rows.iter().enumerate() {
                let _ = writeln!(
                    s,
                    "{},{list},{},{},{},{},{},{}",
                    crate::check::fmt_num(t.threshold),
                    i + 1,
                    r.candidates.join(" "),
                    r.cost,
                    r.value,
                    r.task_probability,
                    r.maximal
                );
            }
        }
    }
    s
}
