//! A small, tidy SVG writer: one element per line, coordinates with two decimals, text
//! escaped. Deterministic: the same calls give the same bytes.

use std::fmt::Write;

pub struct Svg {
    out: String,
    pub width: f64,
    pub height: f64,
}

/// A coordinate or length, two decimals, no trailing zeros.
pub fn num(x: f64) -> String {
    let s = format!("{:.2}", x);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// Text and attribute values, XML-escaped (control characters dropped: XML 1.0 has none).
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' && c != '\n' => {}
            c => o.push(c),
        }
    }
    o
}

/// A generous estimate of the width of `text` at font size `size` in DejaVu Sans (its
/// digits are 0.64 em wide, most letters less), for laying texts out so that they do not
/// overlap: 0.62 em a character, 0.7 em in bold.
pub fn text_width(text: &str, size: f64, bold: bool) -> f64 {
    text.chars().count() as f64 * size * if bold { 0.7 } else { 0.62 }
}

impl Svg {
    pub fn new(width: f64, height: f64) -> Svg {
        let mut out = String::new();
        let _ = writeln!(
            out,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#,
            w = num(width),
            h = num(height)
        );
        let _ = writeln!(out, r#"<rect x="0" y="0" width="{}" height="{}" fill="white"/>"#, num(width), num(height));
        Svg { out, width, height }
    }

    /// A raw element line (the caller formats it; use [`num`] and [`esc`]).
    pub fn raw(&mut self, line: &str) {
        self.out.push_str(line);
        self.out.push('\n');
    }

    pub fn open_group(&mut self, id: &str, attrs: &str) {
        let _ = writeln!(self.out, r#"<g id="{}"{}{}>"#, esc(id), if attrs.is_empty() { "" } else { " " }, attrs);
    }

    pub fn close_group(&mut self) {
        self.out.push_str("</g>\n");
    }

    pub fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, attrs: &str) {
        let _ = writeln!(
            self.out,
            r#"<rect x="{}" y="{}" width="{}" height="{}" {attrs}/>"#,
            num(x),
            num(y),
            num(w),
            num(h)
        );
    }

    pub fn line(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, attrs: &str) {
        let _ = writeln!(
            self.out,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {attrs}/>"#,
            num(x1),
            num(y1),
            num(x2),
            num(y2)
        );
    }

    pub fn circle(&mut self, cx: f64, cy: f64, r: f64, attrs: &str) {
        let _ = writeln!(self.out, r#"<circle cx="{}" cy="{}" r="{}" {attrs}/>"#, num(cx), num(cy), num(r));
    }

    pub fn polyline(&mut self, pts: &[(f64, f64)], attrs: &str) {
        let p: Vec<String> = pts.iter().map(|&(x, y)| format!("{},{}", num(x), num(y))).collect();
        let _ = writeln!(self.out, r#"<polyline points="{}" {attrs}/>"#, p.join(" "));
    }

    pub fn polygon(&mut self, pts: &[(f64, f64)], attrs: &str) {
        let p: Vec<String> = pts.iter().map(|&(x, y)| format!("{},{}", num(x), num(y))).collect();
        let _ = writeln!(self.out, r#"<polygon points="{}" {attrs}/>"#, p.join(" "));
    }

    /// Text at `(x, y)`; `anchor` is `start`, `middle` or `end`.
    pub fn text(&mut self, x: f64, y: f64, size: f64, anchor: &str, attrs: &str, text: &str) {
        let _ = writeln!(
            self.out,
            r#"<text x="{}" y="{}" font-size="{}" text-anchor="{anchor}"{}{}>{}</text>"#,
            num(x),
            num(y),
            num(size),
            if attrs.is_empty() { "" } else { " " },
            attrs,
            esc(text)
        );
    }

    /// A plot's vertical axis title, centred on height `y` near the left edge, read
    /// from the bottom up.
    pub fn y_axis_title(&mut self, y: f64, text: &str) {
        self.raw(&format!(
            r#"<text x="18" y="{}" font-size="13" text-anchor="middle" transform="rotate(-90 18 {})">{}</text>"#,
            num(y),
            num(y),
            esc(text)
        ));
    }

    pub fn finish(mut self) -> String {
        self.out.push_str("</svg>\n");
        self.out
    }
}
