//! An open document's text as the request loop keeps it: a sequence of chunks of at most
//! [`CHUNK`] bytes, each with its count of line breaks and of UTF-16 units. A ranged
//! change finds its line by the chunks' counts (no line index of the whole text) and
//! rewrites only the chunks it touches, so it costs about the size of the change plus a
//! walk over the chunks' counts; the text is copied out whole only when it is analysed.
//!
//! Positions mean what [`super::position::LineIndex::offset`] makes of them: a line past
//! the end is the end of the text, a character past the end of its line is the line's end
//! (before a `\r\n`), and a position inside a surrogate pair is the start of its character.

use lsp_types::Position;
use std::ops::Range;

/// The largest chunk (bytes); a rewritten piece is cut into chunks of about this size.
const CHUNK: usize = 8 << 10;
/// A rewritten piece smaller than this takes in a neighbour, so that chunks stay large.
const MIN_CHUNK: usize = CHUNK / 4;

#[derive(Clone, Debug)]
struct Chunk {
    s: String,
    newlines: usize,
    utf16: usize,
}

impl Chunk {
    fn new(s: String) -> Chunk {
        let newlines = s.bytes().filter(|&b| b == b'\n').count();
        let utf16 = if s.is_ascii() { s.len() } else { s.chars().map(char::len_utf16).sum() };
        Chunk { s, newlines, utf16 }
    }
}

/// A document's text, for applying ranged changes.
#[derive(Clone, Debug, Default)]
pub struct Text {
    /// Never empty strings; an empty text has no chunk.
    chunks: Vec<Chunk>,
    len: usize,
}

/// `s` cut into chunks of at most [`CHUNK`] bytes (about equal ones), at character boundaries.
fn cut(s: &str) -> Vec<Chunk> {
    let pieces = s.len().div_ceil(CHUNK);
    let mut out = Vec::with_capacity(pieces);
    let mut rest = s;
    for left in (1..=pieces).rev() {
        if rest.is_empty() {
            break;
        }
        let mut at = rest.len().div_ceil(left).min(rest.len());
        while !rest.is_char_boundary(at) {
            at += 1;
        }
        let (head, tail) = rest.split_at(at);
        out.push(Chunk::new(head.to_string()));
        rest = tail;
    }
    out
}

impl Text {
    pub fn new(s: &str) -> Text {
        Text { chunks: cut(s), len: s.len() }
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The whole text in one string; `None` when that much memory cannot be had.
    pub fn contents(&self) -> Option<String> {
        let mut s = String::new();
        s.try_reserve_exact(self.len).ok()?;
        for c in &self.chunks {
            s.push_str(&c.s);
        }
        Some(s)
    }

    /// The byte offset of an LSP position (see the module's documentation).
    pub fn offset(&self, pos: Position) -> usize {
        // The chunk, and the offset in it, where the line starts.
        let line = pos.line as usize;
        let (mut ci, mut local, mut base) = (0, 0, 0);
        if line > 0 {
            let mut seen = 0;
            loop {
                let Some(c) = self.chunks.get(ci) else { return self.len };
                if seen + c.newlines >= line {
                    let k = line - seen;
                    let nl = c.s.bytes().enumerate().filter(|&(_, b)| b == b'\n').nth(k - 1).map_or(0, |(i, _)| i);
                    local = nl + 1;
                    break;
                }
                seen += c.newlines;
                base += c.s.len();
                ci += 1;
            }
        }
        let line_start = base + local;
        let target = pos.character as usize;
        let mut units = 0usize;
        let mut after_cr = false;
        let line_end = |end: usize, after_cr: bool| if after_cr && end > line_start { end - 1 } else { end };
        loop {
            let Some(c) = self.chunks.get(ci) else { return line_end(self.len, after_cr) };
            if local == 0 && c.newlines == 0 && units + c.utf16 <= target {
                // The whole chunk lies before the position.
                units += c.utf16;
                after_cr = c.s.ends_with('\r');
                base += c.s.len();
                ci += 1;
                continue;
            }
            for (i, ch) in c.s[local..].char_indices() {
                let at = base + local + i;
                if ch == '\n' {
                    return line_end(at, after_cr);
                }
                let next = units + ch.len_utf16();
                if next > target {
                    return at;
                }
                units = next;
                after_cr = ch == '\r';
            }
            base += c.s.len();
            ci += 1;
            local = 0;
        }
    }

    /// Replaces the bytes `range` (clamped to the text, and moved back to character
    /// boundaries) with `with`.
    pub fn replace(&mut self, range: Range<usize>, with: &str) {
        let floor = |mut at: usize| {
            at = at.min(self.len);
            while !self.is_char_boundary(at) {
                at -= 1;
            }
            at
        };
        let start = floor(range.start);
        let end = floor(range.end).max(start);
        if self.is_empty() {
            self.chunks = cut(with);
            self.len = with.len();
            return;
        }
        // The chunks `first..=last` hold the range; `base` is where `first` starts.
        let (mut first, base) = self.chunk_at(start, 0, 0);
        let (mut last, last_base) = self.chunk_at(end, first, base);
        let mut piece = String::with_capacity(start - base + with.len() + CHUNK);
        piece.push_str(&self.chunks[first].s[..start - base]);
        piece.push_str(with);
        piece.push_str(&self.chunks[last].s[end - last_base..]);
        if piece.len() < MIN_CHUNK {
            if last + 1 < self.chunks.len() {
                last += 1;
                piece.push_str(&self.chunks[last].s);
            } else if first > 0 {
                first -= 1;
                piece.insert_str(0, &self.chunks[first].s);
            }
        }
        self.chunks.splice(first..=last, cut(&piece));
        self.len = self.len - (end - start) + with.len();
    }

    /// The first chunk from `from` (which starts at byte `base`) that ends at or after
    /// `offset`, and where it starts. There is at least one chunk and `offset <= len`.
    fn chunk_at(&self, offset: usize, from: usize, mut base: usize) -> (usize, usize) {
        let mut i = from;
        while i + 1 < self.chunks.len() && base + self.chunks[i].s.len() < offset {
            base += self.chunks[i].s.len();
            i += 1;
        }
        (i, base)
    }

    fn is_char_boundary(&self, at: usize) -> bool {
        if at == 0 || at >= self.len {
            return true;
        }
        let (i, base) = self.chunk_at(at, 0, 0);
        self.chunks[i].s.is_char_boundary(at - base)
    }
}

#[cfg(test)]
mod tests {
    use super::super::position::LineIndex;
    use super::*;

    /// The text with the change applied the plain way: a line index of the whole text.
    fn naive(text: &mut String, start: Position, end: Position, with: &str) {
        let lines = LineIndex::new(text);
        let a = lines.offset(text, start);
        let b = lines.offset(text, end).max(a);
        text.replace_range(a..b, with);
    }

    fn apply(t: &mut Text, start: Position, end: Position, with: &str) {
        let a = t.offset(start);
        let b = t.offset(end).max(a);
        t.replace(a..b, with);
    }

    #[test]
    fn offsets_agree_with_the_line_index() {
        let base = "ab\r\ncé😀\n\r\r\nx\r".to_string();
        for text in [base.clone(), base.repeat(3000), String::new(), "😀".repeat(5000)] {
            let t = Text::new(&text);
            assert_eq!(t.contents().unwrap(), text);
            let lines = LineIndex::new(&text);
            for line in (0..8).chain([2999 * 4, 3000 * 4, 3000 * 4 + 1, 12_005]) {
                for character in (0..12).chain([4999, 5000, 9999, 10_000, 10_001]) {
                    let p = Position::new(line, character);
                    assert_eq!(t.offset(p), lines.offset(&text, p), "{p:?} in a text of {} bytes", text.len());
                }
            }
        }
    }

    #[test]
    fn ranged_changes_agree_with_plain_replacement() {
        let mut plain = "scenario s\n// é 😀\n".repeat(2000);
        let mut t = Text::new(&plain);
        let mut seed = 7u64;
        let mut next = |n: u64| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) % n
        };
        let long = "long line ".repeat(2000);
        for i in 0..3000 {
            let lines = plain.lines().count() as u64 + 3;
            let start = Position::new(next(lines) as u32, next(24) as u32);
            let end = if i % 3 == 0 { start } else { Position::new(next(lines) as u32, next(24) as u32) };
            let with = ["", "x", "é\n", "😀😀\r\n", &long, "\n\n"][next(6) as usize];
            naive(&mut plain, start, end, with);
            apply(&mut t, start, end, with);
            assert_eq!(t.len(), plain.len());
            if i % 100 == 0 {
                assert_eq!(t.contents().unwrap(), plain, "after {i} changes");
            }
        }
        assert_eq!(t.contents().unwrap(), plain);
        assert!(t.chunks.iter().all(|c| !c.s.is_empty() && c.s.len() <= 2 * CHUNK));
        // Deleting everything and writing into the empty text.
        let end = Position::new(u32::MAX, 0);
        naive(&mut plain, Position::new(0, 0), end, "");
        apply(&mut t, Position::new(0, 0), end, "");
        assert!(t.is_empty() && t.chunks.is_empty());
        apply(&mut t, Position::new(3, 3), end, "a\nb");
        assert_eq!(t.contents().unwrap(), "a\nb");
    }
}
