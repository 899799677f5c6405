//! Byte offsets (what spans hold) to LSP positions and back. LSP counts a line's
//! characters in UTF-16 code units: `é` is one unit (two bytes), `😀` two units (four
//! bytes). Lines end at `\n`; a `\r` before it belongs to no position's column count
//! once past the line's end.

use crate::diag::Span;
use lsp_types::{Position, Range};

/// The line starts of one text, for converting in both directions.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LineIndex {
    /// Byte offset where each line starts; `starts[0] == 0`.
    starts: Vec<usize>,
    /// Whether each line is ASCII (bytes and UTF-16 units then coincide).
    ascii: Vec<bool>,
    len: usize,
}

impl LineIndex {
    pub fn new(text: &str) -> LineIndex {
        let mut starts = vec![0];
        starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        let ascii = (0..starts.len())
            .map(|l| {
                let end = starts.get(l + 1).copied().unwrap_or(text.len());
                text.as_bytes()[starts[l]..end].is_ascii()
            })
            .collect();
        LineIndex { starts, ascii, len: text.len() }
    }

    /// The number of lines (a text ending in `\n` has an empty last line).
    pub fn lines(&self) -> usize {
        self.starts.len()
    }

    /// The 0-based line holding byte `offset`.
    pub fn line_of(&self, offset: usize) -> usize {
        self.starts.partition_point(|&s| s <= offset).saturating_sub(1)
    }

    /// Byte range of line `line` without its line break.
    pub fn line_span(&self, text: &str, line: usize) -> Span {
        let start = self.starts.get(line).copied().unwrap_or(self.len);
        let mut end = self.starts.get(line + 1).map_or(self.len, |&n| n - 1);
        if end > start && text.as_bytes().get(end - 1) == Some(&b'\r') {
            end -= 1;
        }
        Span::new(start, end.max(start))
    }

    /// The LSP position of byte `offset` (clamped to the text, and moved back to the
    /// start of a character if it falls inside one).
    pub fn position(&self, text: &str, offset: usize) -> Position {
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.line_of(offset);
        let start = self.starts[line];
        let character = if self.ascii[line] { offset - start } else { text[start..offset].encode_utf16().count() };
        Position::new(line as u32, character as u32)
    }

    pub fn range(&self, text: &str, span: Span) -> Range {
        Range::new(self.position(text, span.start), self.position(text, span.end.max(span.start)))
    }

    /// The byte offset of an LSP position. A line past the end gives the end of the
    /// text; a character past the end of its line gives the line's end; a position in
    /// the middle of a surrogate pair gives the start of that character.
    pub fn offset(&self, text: &str, pos: Position) -> usize {
        let line = pos.line as usize;
        if line >= self.starts.len() {
            return text.len();
        }
        let Span { start, end } = self.line_span(text, line);
        if self.ascii[line] {
            return (start + pos.character as usize).min(end);
        }
        let mut units = 0usize;
        for (i, c) in text[start..end].char_indices() {
            let next = units + c.len_utf16();
            if next > pos.character as usize {
                return start + i;
            }
            units = next;
        }
        end
    }
}

/// LSP positions of offsets taken in increasing order, each found from the one before:
/// a column is counted from the previous offset on the same line, so a run of positions
/// over one long line costs the line once rather than once per position.
pub struct Cursor<'a> {
    text: &'a str,
    lines: &'a LineIndex,
    /// The last offset, and its position.
    at: usize,
    line: usize,
    character: usize,
}

impl<'a> Cursor<'a> {
    pub fn new(text: &'a str, lines: &'a LineIndex) -> Cursor<'a> {
        Cursor { text, lines, at: 0, line: 0, character: 0 }
    }

    /// The position of `offset`, as [`LineIndex::position`] gives it.
    pub fn position(&mut self, offset: usize) -> Position {
        let text = self.text;
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        if offset < self.at {
            let p = self.lines.position(text, offset);
            (self.at, self.line, self.character) = (offset, p.line as usize, p.character as usize);
            return p;
        }
        let line = self.lines.line_of(offset);
        let (from, before) = if line == self.line { (self.at, self.character) } else { (self.lines.starts[line], 0) };
        let units = if self.lines.ascii[line] { offset - from } else { text[from..offset].encode_utf16().count() };
        (self.at, self.line, self.character) = (offset, line, before + units);
        Position::new(line as u32, self.character as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ascii_positions() {
        let t = "ab\ncd\n";
        let l = LineIndex::new(t);
        assert_eq!(l.lines(), 3);
        assert_eq!(l.position(t, 0), Position::new(0, 0));
        assert_eq!(l.position(t, 2), Position::new(0, 2));
        assert_eq!(l.position(t, 3), Position::new(1, 0));
        assert_eq!(l.position(t, 6), Position::new(2, 0));
        assert_eq!(l.position(t, 99), Position::new(2, 0), "clamped to the end");
        for off in 0..=t.len() {
            assert_eq!(l.offset(t, l.position(t, off)), off);
        }
    }

    #[test]
    fn non_ascii_counts_utf16_units() {
        // é: 2 bytes, 1 unit. 😀: 4 bytes, 2 units. 中: 3 bytes, 1 unit.
        let t = "// café 😀 中\nstates a\n// 😀😀\ntask F b\n";
        let l = LineIndex::new(t);
        let after_emoji = t.find(" 中").unwrap();
        // "// caf" = 6 units, "é" = 1, " " = 1, "😀" = 2.
        assert_eq!(l.position(t, after_emoji), Position::new(0, 10));
        assert_eq!(l.position(t, t.find('中').unwrap()), Position::new(0, 11));
        let b = t.find(" b").unwrap() + 1;
        assert_eq!(l.position(t, b), Position::new(3, 7));
        let line2_end = t.find("\ntask").unwrap();
        assert_eq!(l.position(t, line2_end), Position::new(2, 7), "// + space + two emoji");
        // Back again, for every character boundary.
        for (off, _) in t.char_indices() {
            assert_eq!(l.offset(t, l.position(t, off)), off, "offset {off}");
        }
        // Inside a character: back to its start.
        let emoji = t.find('😀').unwrap();
        assert_eq!(l.position(t, emoji + 1), l.position(t, emoji));
        assert_eq!(l.offset(t, Position::new(0, 9)), emoji, "between the surrogates of 😀");
        // Past the end of a line or of the text.
        assert_eq!(l.offset(t, Position::new(1, 99)), t.find("\n// 😀").unwrap());
        assert_eq!(l.offset(t, Position::new(99, 0)), t.len());
    }

    #[test]
    fn a_cursor_agrees_with_the_index() {
        let t = "ab é😀 cd\n\nx 😀😀 y\r\nz";
        let l = LineIndex::new(t);
        let mut c = Cursor::new(t, &l);
        for off in (0..=t.len() + 2).chain([3, 0, 17, 5]) {
            assert_eq!(c.position(off), l.position(t, off), "offset {off}");
        }
    }

    #[test]
    fn crlf_line_ends() {
        let t = "a é\r\nb\r\n";
        let l = LineIndex::new(t);
        assert_eq!(l.line_span(t, 0), Span::new(0, 4));
        assert_eq!(l.position(t, t.find('b').unwrap()), Position::new(1, 0));
        assert_eq!(l.offset(t, Position::new(0, 50)), 4, "the \\r is not part of the line");
        let r = l.range(t, Span::new(2, 4));
        assert_eq!(r, Range::new(Position::new(0, 2), Position::new(0, 3)));
    }
}
