//! Laying text out for an 80-column terminal: the one line-filling rule every table and
//! message of opq uses.
//!
//! Text is cut into units (words, or the items of a list) that are never split: lines are
//! filled with as many units as fit in [`WIDTH`] columns, and a unit longer than a line
//! stands alone on its line (the one case where a line is longer). Columns are counted
//! in characters (`⋊`, `≥` and the like are one column wide).

/// The columns of a line of text output.
pub const WIDTH: usize = 80;

/// The columns `s` takes.
pub fn columns(s: &str) -> usize {
    s.chars().count()
}

/// Appends `units`, joined by `sep`, to `out` as lines of at most `width` columns, each
/// ending in a newline: the first line starts with `first`, every later one with
/// `indent`. Where a line breaks, the separator ends it without its trailing spaces
/// (`", "` leaves `,`, `" | "` leaves ` |`, `" "` nothing), within the width: a unit
/// that a further one follows joins a line only with room for that ending too. Empty
/// units are kept.
pub fn fill<'a>(
    out: &mut String,
    units: impl IntoIterator<Item = &'a str>,
    sep: &str,
    first: &str,
    indent: &str,
    width: usize,
) {
    let tail = sep.trim_end();
    let mut line = String::from(first);
    let mut len = columns(first);
    // The line has no unit yet (its prefix only).
    let mut bare = true;
    let mut units = units.into_iter().peekable();
    while let Some(unit) = units.next() {
        // A line that breaks after this unit ends in `tail`.
        let ending = if units.peek().is_some() { columns(tail) } else { 0 };
        let n = columns(unit);
        if !bare && len + columns(sep) + n + ending > width {
            line.push_str(tail);
            out.push_str(line.trim_end());
            out.push('\n');
            line.clear();
            line.push_str(indent);
            len = columns(indent);
            bare = true;
        }
        if !bare {
            line.push_str(sep);
            len += columns(sep);
        }
        line.push_str(unit);
        len += n;
        bare = false;
    }
    out.push_str(line.trim_end());
    out.push('\n');
}

/// The words of `text` (split at single spaces) filled by [`fill`] to [`WIDTH`]; each
/// line of `text` (split at newlines) is filled on its own, so a text keeps its
/// paragraphs.
pub fn words(text: &str, first: &str, indent: &str) -> String {
    let mut out = String::new();
    for (i, para) in text.split('\n').enumerate() {
        let lead = if i == 0 { first } else { indent };
        if para.is_empty() {
            out.push('\n');
        } else {
            fill(&mut out, para.split(' ').filter(|w| !w.is_empty()), " ", lead, indent, WIDTH);
        }
    }
    out
}

/// Whether every line of `text` fits in [`WIDTH`] columns, but for lines that are a
/// single unit (no space after their indentation) and so cannot be broken: the lines
/// that are too long and could be broken.
pub fn too_wide(text: &str) -> Vec<&str> {
    text.lines().filter(|l| columns(l) > WIDTH && l.trim_start().contains(' ')).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_fill_lines_up_to_the_width_and_never_split_a_word() {
        let text = "aaaa bbbb cccc dddd";
        let mut out = String::new();
        fill(&mut out, text.split(' '), " ", "", "  ", 9);
        assert_eq!(out, "aaaa bbbb\n  cccc\n  dddd\n");
        // Exactly the width fits; one more column breaks.
        let mut out = String::new();
        fill(&mut out, ["ab", "cd"], " ", "> ", "> ", 7);
        assert_eq!(out, "> ab cd\n");
        let mut out = String::new();
        fill(&mut out, ["ab", "cde"], " ", "> ", "> ", 7);
        assert_eq!(out, "> ab\n> cde\n");
    }

    #[test]
    fn a_unit_longer_than_a_line_stands_alone() {
        let mut out = String::new();
        fill(&mut out, ["x", "0123456789", "y"], ", ", "", "", 5);
        assert_eq!(out, "x,\n0123456789,\ny\n");
        assert_eq!(too_wide(&"0123456789".repeat(10)), Vec::<&str>::new());
        let long = format!("a {}", "b".repeat(80));
        assert_eq!(too_wide(&long), vec![long.as_str()]);
    }

    #[test]
    fn a_separator_ends_a_broken_line_without_its_spaces() {
        let mut out = String::new();
        fill(&mut out, ["one", "two", "three"], " | ", "s: ", "   ", 14);
        assert_eq!(out, "s: one | two |\n   three\n");
        // The ending counts: `s: one | two |` would pass 13 columns, so `two` goes on.
        let mut out = String::new();
        fill(&mut out, ["one", "two", "six"], " | ", "s: ", "   ", 13);
        assert_eq!(out, "s: one |\n   two | six\n");
        // The last unit needs no room for an ending.
        let mut out = String::new();
        fill(&mut out, ["one", "two"], " | ", "s: ", "   ", 12);
        assert_eq!(out, "s: one | two\n");
    }

    #[test]
    fn no_line_passes_the_width_but_a_lone_unit() {
        let units = ["a", "bb", "ccc", "dddd", "eeeee", "ff", "g", "hhhhhh", "ii"];
        for sep in [" ", ", ", " | "] {
            for width in 4..30 {
                let mut out = String::new();
                fill(&mut out, units, sep, "x: ", "   ", width);
                for line in out.lines() {
                    let lone = line.trim_start().trim_start_matches("x: ").trim_end_matches(sep.trim_end());
                    assert!(columns(line) <= width || units.contains(&lone), "{sep:?} {width}: {out}");
                }
                let back: Vec<&str> = out.split([' ', ',', '|', '\n']).collect();
                let back: Vec<&str> = back.into_iter().filter(|w| !w.is_empty() && *w != "x:").collect();
                assert_eq!(back, units, "{sep:?} {width}: {out}");
            }
        }
    }

    #[test]
    fn paragraphs_and_columns() {
        assert_eq!(words("a b\n\nc", "", ""), "a b\n\nc\n");
        assert_eq!(columns("⋊ a ⋉"), 5);
        let long = "word ".repeat(40);
        let out = words(&long, "  ", "  ");
        assert!(out.lines().all(|l| columns(l) <= WIDTH && l.starts_with("  word")), "{out}");
        assert_eq!(out.split_whitespace().count(), 40);
    }
}
