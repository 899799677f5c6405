//! The picture of a design (`opq design -o design.svg`): the gridworld with the fixed
//! sensors and drones and the design's candidates, drawn as `opq render` draws them.

use crate::design::Answer;
use crate::report::render;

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
