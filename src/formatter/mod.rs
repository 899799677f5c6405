//! `opq fmt`: one canonical layout for `.opq` files (docs/editor.md, "Formatting").
//!
//! The formatter works on tokens, not on the AST: it only changes the whitespace between
//! tokens, so a declaration it has no rule for (syntax added later) is reprinted with its
//! tokens as they are and one space between them. Its few rules (one declaration per
//! line, one transition row per line, aligned rows and sensors, aligned trailing
//! comments, collapsed blank lines) are layout only. [`format`] then proves that the
//! meaning was kept: the pest parse trees of the input and the output have the same rules
//! and leaves, and the comments are the same, in the same order. Anything else is refused
//! with a diagnostic and the file is left alone. Everything here is a loop over the
//! tokens or the lines: nothing recurses over user-sized input.

pub mod diff;

use crate::diag::{Code, Diagnostic, Span};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Ident,
    Number,
    Punct,
    Str,
    LineComment,
    BlockComment,
    /// A character no rule of the language uses: kept glued to its neighbours as written.
    Other,
}

#[derive(Clone, Copy, Debug)]
struct Tok<'a> {
    kind: Kind,
    text: &'a str,
    /// Newlines in the whitespace before the token.
    newlines: usize,
    /// Whether any whitespace came before the token.
    spaced: bool,
}

impl Tok<'_> {
    fn is(&self, s: &str) -> bool {
        (self.kind == Kind::Punct || self.kind == Kind::Ident) && self.text == s
    }
    fn comment(&self) -> bool {
        matches!(self.kind, Kind::LineComment | Kind::BlockComment)
    }
}

/// Whether `word` begins a declaration (or is a `without` inside a variant).
fn declaration_keyword(word: &str) -> bool {
    word == "without" || crate::syntax::declaration_form(word).is_some()
}

fn lex(src: &str) -> Vec<Tok<'_>> {
    let b = src.as_bytes();
    let mut toks = Vec::new();
    let (mut i, mut newlines, mut spaced) = (0, 0, false);
    let digit = |j: usize| j < b.len() && b[j].is_ascii_digit();
    while i < src.len() {
        let rest = &src[i..];
        let c = rest.chars().next().unwrap_or(' ');
        if c.is_whitespace() || c == '\u{FEFF}' {
            newlines += usize::from(c == '\n');
            spaced = true;
            i += c.len_utf8();
            continue;
        }
        let (kind, len) = if rest.starts_with("//") {
            (Kind::LineComment, rest.find('\n').unwrap_or(rest.len()))
        } else if let Some(inside) = rest.strip_prefix("/*") {
            (Kind::BlockComment, inside.find("*/").map_or(rest.len(), |n| n + 4))
        } else if c.is_ascii_alphabetic() || c == '_' {
            (Kind::Ident, rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).unwrap_or(rest.len()))
        } else if c.is_ascii_digit() || (c == '.' && digit(i + 1)) {
            (Kind::Number, number_len(b, i))
        } else if rest.starts_with("<->") {
            (Kind::Punct, 3)
        } else if rest.starts_with("->") || rest.starts_with("..") {
            (Kind::Punct, 2)
        } else if "{}()=,:|&!".contains(c) {
            (Kind::Punct, 1)
        } else if c == '"' {
            (Kind::Str, string_len(rest))
        } else {
            (Kind::Other, c.len_utf8())
        };
        let mut text = &rest[..len];
        if kind == Kind::LineComment {
            text = text.trim_end();
        }
        toks.push(Tok { kind, text, newlines, spaced });
        i += len;
        newlines = 0;
        spaced = false;
    }
    toks
}

/// A decimal as the grammar's `prob` reads it: `12`, `0.5`, `.5`, `1e-3`, and `p/q`
/// (compound-atomic: no space around the `/`, so it stays one token).
fn number_len(b: &[u8], start: usize) -> usize {
    let digit = |j: usize| j < b.len() && b[j].is_ascii_digit();
    let one = |mut j: usize| {
        while digit(j) {
            j += 1;
        }
        if j < b.len() && b[j] == b'.' && digit(j + 1) {
            j += 1;
            while digit(j) {
                j += 1;
            }
        }
        if j < b.len() && (b[j] | 0x20) == b'e' {
            let k = if j + 1 < b.len() && (b[j + 1] == b'+' || b[j + 1] == b'-') { j + 2 } else { j + 1 };
            if digit(k) {
                j = k;
                while digit(j) {
                    j += 1;
                }
            }
        }
        j
    };
    let mut j = one(start);
    if j < b.len() && b[j] == b'/' && (digit(j + 1) || (j + 2 < b.len() && b[j + 1] == b'.' && digit(j + 2))) {
        j = one(j + 1);
    }
    j - start
}

/// A double-quoted string (with `\` escapes), up to its closing quote or the line's end.
fn string_len(rest: &str) -> usize {
    let mut escaped = false;
    for (k, c) in rest.char_indices().skip(1) {
        match c {
            '\n' => return k,
            '"' if !escaped => return k + 1,
            '\\' => escaped = !escaped,
            _ => escaped = false,
        }
    }
    rest.len()
}

/// The layout of one transition row: the token indices of its state, its last action and
/// its last token.
#[derive(Clone, Copy, Debug)]
struct Row {
    start: usize,
    arrow: usize,
    end: usize,
}

/// The rows of a `transitions` block whose tokens are `open+1 .. close`, when they all have
/// the form `STATE ACTION... -> S (: P)? (, S (: P)?)*` with comments only between rows;
/// those of a `noise` block (`min_names` 1) have no actions: `STATE -> S (: P)?, ...`.
fn rows(toks: &[Tok], open: usize, close: usize, min_names: usize) -> Option<Vec<Row>> {
    let mut out = Vec::new();
    let mut i = open + 1;
    while i < close {
        if toks[i].comment() {
            i += 1;
            continue;
        }
        let start = i;
        while i < close && toks[i].kind == Kind::Ident {
            i += 1;
        }
        if i - start < min_names || i >= close || !toks[i].is("->") {
            return None;
        }
        let arrow = i;
        loop {
            i += 1;
            if i >= close || toks[i].kind != Kind::Ident {
                return None;
            }
            if i + 2 < close && toks[i + 1].is(":") && toks[i + 2].kind == Kind::Number {
                i += 2;
            }
            if i + 1 < close && toks[i + 1].is(",") {
                i += 1;
                continue;
            }
            break;
        }
        out.push(Row { start, arrow, end: i });
        i += 1;
    }
    Some(out)
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum LineKind {
    Plain,
    /// A transition row: cells state, actions, the rest.
    Row,
    /// `sensor NAME KIND covers ...`: cells `sensor NAME`, the kind, the rest.
    Sensor,
    /// A one-line declaration without braces: cells the keyword, the rest.
    Decl,
    /// Only a comment.
    Comment,
}

#[derive(Debug)]
struct Line {
    depth: usize,
    continuation: bool,
    blank_before: bool,
    kind: LineKind,
    cells: Vec<String>,
    /// A `//` comment at the end of the line.
    trailing: Option<String>,
}

/// Whether one space separates `p` and `t` on a line.
fn space(p: &Tok, t: &Tok) -> bool {
    if t.comment() || p.kind == Kind::BlockComment {
        return true;
    }
    if matches!(p.kind, Kind::Other | Kind::Str) || matches!(t.kind, Kind::Other | Kind::Str) {
        return t.spaced;
    }
    !(matches!(t.text, "," | ":" | ")" | "..") && t.kind == Kind::Punct
        || matches!(p.text, "(" | "!" | "..") && p.kind == Kind::Punct)
}

/// Joins tokens with the spacing of [`space`].
fn join(toks: &[Tok]) -> String {
    let mut s = String::new();
    for (k, t) in toks.iter().enumerate() {
        if k > 0 && space(&toks[k - 1], t) {
            s.push(' ');
        }
        s.push_str(t.text);
    }
    s
}

/// The canonical layout of `source`, without the proof that it means the same (see
/// [`format`]). Total: any text gets a layout, with its tokens unchanged.
pub fn layout(source: &str) -> String {
    let toks = lex(source);
    let n = toks.len();

    // Braces: the matching pairs, and which blocks are laid out one item per line.
    let mut close_of = vec![usize::MAX; n];
    let mut stack = Vec::new();
    for (i, t) in toks.iter().enumerate() {
        if t.is("{") {
            stack.push(i);
        } else if t.is("}")
            && let Some(o) = stack.pop()
        {
            close_of[o] = i;
        }
    }
    let mut multi = vec![false; n]; // by the index of `{` and of its `}`
    let mut row_at: Vec<Option<Row>> = vec![None; n]; // by the index of a row's first token
    let mut in_row = vec![false; n]; // tokens after the first of a structured row
    for o in 0..n {
        let c = close_of[o];
        if c == usize::MAX {
            continue;
        }
        let prev_code = toks[..o].iter().rev().find(|t| !t.comment());
        let structured = match prev_code {
            Some(t) if t.is("transitions") => rows(&toks, o, c, 2),
            Some(t) if t.is("noise") => rows(&toks, o, c, 1),
            _ => None,
        };
        let next = &toks[o + 1];
        multi[o] = structured.is_some() || next.newlines > 0 || next.kind == Kind::LineComment;
        multi[c] = multi[o];
        for r in structured.into_iter().flatten() {
            row_at[r.start] = Some(r);
            in_row[r.start + 1..=r.end].iter_mut().for_each(|x| *x = true);
        }
    }

    // Where lines break.
    let mut lines: Vec<Line> = Vec::new();
    let mut cur: Vec<Tok> = Vec::new();
    let mut cur_row: Option<Row> = None;
    let mut cur_start = 0;
    let mut depth = 0usize;
    let mut open_multi: Vec<bool> = Vec::new();
    let mut line_depth = 0;
    let mut blank = false;
    let flush =
        |lines: &mut Vec<Line>, cur: &mut Vec<Tok>, row: Option<Row>, start: usize, depth: usize, blank: bool| {
            if cur.is_empty() {
                return;
            }
            let trailing = (cur.len() > 1 && cur[cur.len() - 1].kind == Kind::LineComment)
                .then(|| cur.pop().map(|t| t.text.to_string()))
                .flatten();
            let kind;
            let cells = if let Some(r) = row {
                kind = LineKind::Row;
                let arrow = r.arrow - start;
                vec![cur[0].text.to_string(), join(&cur[1..arrow]), join(&cur[arrow..])]
            } else if cur.len() >= 5
                && cur[0].is("candidate")
                && cur[1].is("sensor")
                && cur[2].kind == Kind::Ident
                && (cur[3].is("binary") || cur[3].is("precise"))
                && cur[4].is("covers")
            {
                kind = LineKind::Sensor;
                vec![join(&cur[..3]), cur[3].text.to_string(), join(&cur[4..])]
            } else if cur.len() >= 4
                && cur[0].is("sensor")
                && cur[1].kind == Kind::Ident
                && (cur[2].is("binary") || cur[2].is("precise"))
                && cur[3].is("covers")
            {
                kind = LineKind::Sensor;
                vec![join(&cur[..2]), cur[2].text.to_string(), join(&cur[3..])]
            } else if cur.len() >= 2
                && cur[0].kind == Kind::Ident
                && declaration_keyword(cur[0].text)
                && !cur[0].is("scenario")
                && !cur.iter().any(|t| t.is("{") || t.comment())
            {
                kind = LineKind::Decl;
                vec![cur[0].text.to_string(), join(&cur[1..])]
            } else {
                kind = if cur.len() == 1 && cur[0].comment() { LineKind::Comment } else { LineKind::Plain };
                vec![join(cur)]
            };
            lines.push(Line { depth, continuation: false, blank_before: blank, kind, cells, trailing });
            cur.clear();
        };
    let mut prev_last_code: Option<Tok> = None;
    let mut continuation_flags: Vec<bool> = Vec::new();
    for i in 0..n {
        let t = toks[i];
        if t.is("}") {
            depth = depth.saturating_sub(1);
            open_multi.pop();
        }
        let brk = if i == 0 {
            true
        } else {
            let p = &toks[i - 1];
            let inner_multi = open_multi.last().copied().unwrap_or(true);
            if p.kind == Kind::LineComment || (t.is("}") && multi[i]) {
                true
            } else if p.is("{") && multi[i - 1] {
                t.kind != Kind::LineComment || t.newlines > 0
            } else if row_at[i].is_some() {
                true
            } else if in_row[i] || t.is("{") {
                false
            } else if t.kind == Kind::Ident
                && declaration_keyword(t.text)
                && inner_multi
                && p.kind != Kind::BlockComment
                && !p.is("candidate")
            {
                true
            } else {
                t.newlines > 0
            }
        };
        if brk && !cur.is_empty() {
            flush(&mut lines, &mut cur, cur_row, cur_start, line_depth, blank);
        }
        if brk {
            let p = i.checked_sub(1).map(|k| &toks[k]);
            blank = i > 0 && t.newlines >= 2 && !t.is("}") && !p.is_some_and(|p| p.is("{"));
            line_depth = depth;
            cur_row = row_at[i];
            cur_start = i;
            let first_is_decl = t.kind == Kind::Ident && declaration_keyword(t.text);
            let cont = !first_is_decl
                && !t.comment()
                && !t.is("}")
                && row_at[i].is_none()
                && (prev_last_code.is_some_and(|p| {
                    p.kind == Kind::Punct && matches!(p.text, "," | "&" | "|" | "->" | "<->" | "(" | "=" | ":" | "!")
                }) || (t.kind == Kind::Punct && matches!(t.text, "&" | "|" | "->" | "<->" | ")"))
                    || t.is("U")
                    || t.is("R"));
            continuation_flags.push(cont);
        }
        cur.push(t);
        if !t.comment() {
            prev_last_code = Some(t);
        }
        if t.is("{") {
            depth += 1;
            open_multi.push(multi[i]);
        }
    }
    flush(&mut lines, &mut cur, cur_row, cur_start, line_depth, blank);
    for (l, c) in lines.iter_mut().zip(continuation_flags) {
        l.continuation = c;
    }
    render(&mut lines)
}

/// The declarations whose keywords line up when they are on consecutive lines, as the
/// paper's examples write them (`task   F C` over `secret F B`).
fn group(keyword: &str) -> usize {
    const GROUPS: &[&[&str]] = &[
        &["states", "actions", "initial"],
        &["grid", "walls", "alarms", "slip", "start"],
        &["task", "secret"],
        &["objective", "thresholds", "threshold"],
        &["start_state", "stop_action"],
    ];
    GROUPS.iter().position(|g| g.contains(&keyword)).unwrap_or(GROUPS.len() + keyword.len())
}

/// Pads the cells of aligned runs and the trailing comments, then prints the lines.
fn render(lines: &mut [Line]) -> String {
    // Runs of rows, and of sensors: lines of one kind at one depth, with only comments
    // and blank lines between them. Runs of one-line declarations: consecutive lines.
    let mut i = 0;
    while i < lines.len() {
        let kind = lines[i].kind;
        if !matches!(kind, LineKind::Row | LineKind::Sensor | LineKind::Decl) {
            i += 1;
            continue;
        }
        let depth = lines[i].depth;
        let mut j = i;
        let mut members = Vec::new();
        while j < lines.len() {
            let l = &lines[j];
            let member = l.kind == kind
                && l.depth == depth
                && !l.continuation
                && (kind != LineKind::Decl || group(&l.cells[0]) == group(&lines[i].cells[0]));
            if kind == LineKind::Decl && j > i && (!member || l.blank_before) {
                break;
            }
            if !(member || l.kind == LineKind::Comment) {
                break;
            }
            if member {
                members.push(j);
            }
            j += 1;
        }
        let columns = if kind == LineKind::Decl { 1 } else { 2 };
        for col in 0..columns {
            let w = members.iter().map(|&m| lines[m].cells[col].chars().count()).max().unwrap_or(0);
            for &m in &members {
                let c = &mut lines[m].cells[col];
                let pad = w - c.chars().count();
                c.extend(std::iter::repeat_n(' ', pad));
            }
        }
        i = j;
    }

    let code: Vec<String> = lines
        .iter()
        .map(|l| {
            let mut s = "  ".repeat(l.depth);
            if l.continuation {
                s.push_str("    ");
            }
            let cells: Vec<&str> = l.cells.iter().map(String::as_str).filter(|c| !c.is_empty()).collect();
            s.push_str(&cells.join(" "));
            s
        })
        .collect();

    // Trailing comments of consecutive lines share a column, two spaces after the longest code.
    let mut col = vec![0; lines.len()];
    let mut i = 0;
    while i < lines.len() {
        if lines[i].trailing.is_none() {
            i += 1;
            continue;
        }
        let mut j = i + 1;
        while j < lines.len() && lines[j].trailing.is_some() && !lines[j].blank_before {
            j += 1;
        }
        let w = (i..j).map(|k| code[k].trim_end().chars().count()).max().unwrap_or(0) + 2;
        col[i..j].iter_mut().for_each(|c| *c = w);
        i = j;
    }

    let mut out = String::new();
    for (k, l) in lines.iter().enumerate() {
        if l.blank_before && k > 0 {
            out.push('\n');
        }
        let c = code[k].trim_end();
        out.push_str(c);
        if let Some(t) = &l.trailing {
            let pad = col[k] - c.chars().count();
            out.extend(std::iter::repeat_n(' ', pad));
            out.push_str(t);
        }
        out.push('\n');
    }
    out
}

/// Formats a scenario: [`layout`], proved to mean the same. The source must parse (a
/// syntax error is returned as it is); a layout that would not keep the parse tree or the
/// comments is refused (a bug in opq, reported as such).
pub fn format(source: &str) -> Result<String, Diagnostic> {
    let before = crate::syntax::tree_fingerprint(source)?;
    let out = layout(source);
    let same_tree = crate::syntax::tree_fingerprint(&out).is_ok_and(|after| after == before);
    let comments =
        |s: &str| -> Vec<String> { lex(s).into_iter().filter(|t| t.comment()).map(|t| t.text.to_string()).collect() };
    if !same_tree || comments(source) != comments(&out) {
        return Err(Diagnostic::error(Code::Syntax, "internal error: opq fmt would change what this file means")
            .at(Span::new(0, 0), "left unchanged")
            .help("this is a bug in opq, not in the file: please report it with the file"));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_as_the_grammar_reads_them() {
        let t: Vec<&str> =
            lex("a: 1/2, b:.5 1e-3..(2,3) -> <-> // c \n/* d */\"e f\"").iter().map(|t| t.text).collect();
        assert_eq!(
            t,
            [
                "a", ":", "1/2", ",", "b", ":", ".5", "1e-3", "..", "(", "2", ",", "3", ")", "->", "<->", "// c",
                "/* d */", "\"e f\""
            ]
        );
        // `0.5//x` is a number and a comment, `1..5` a range.
        let t: Vec<&str> = lex("0.5//x\n1..5").iter().map(|t| t.text).collect();
        assert_eq!(t, ["0.5", "//x", "1", "..", "5"]);
    }

    #[test]
    fn rows_and_sensors_are_aligned() {
        let src = "scenario x\nstates a bb\nactions go\ninitial a\ntransitions {\na go -> bb: 0.5,a\n  bb go go -> bb // sink\n}\n";
        let out = format(src).unwrap();
        assert_eq!(
            out,
            "scenario x\nstates  a bb\nactions go\ninitial a\ntransitions {\n  a  go    -> bb: 0.5, a\n  bb go go -> bb  // sink\n}\n"
        );
        let g = "scenario g\ngrid 3 x 3\nsensor s1 binary covers 1 2\nsensor long precise covers (0,1)..(1,2)\n";
        assert_eq!(
            format(g).unwrap(),
            "scenario g\ngrid 3 x 3\nsensor s1   binary  covers 1 2\nsensor long precise covers (0, 1)..(1, 2)\n"
        );
    }

    #[test]
    fn declarations_start_lines_and_blank_lines_collapse() {
        let src = "scenario x\n\n\n\nstates a b task F a secret F (a &\nb)\nvariant v {\n\n without a\n\n}\n/* c */ actions go\n\n\n";
        let out = "scenario x\n\nstates a b\ntask   F a\nsecret F (a &\n    b)\nvariant v {\n  without a\n}\n/* c */ actions go\n";
        assert_eq!(format(src).unwrap(), out);
        assert_eq!(format(out).unwrap(), out);
    }

    #[test]
    fn unknown_syntax_keeps_its_tokens() {
        // Declarations this formatter has no rule for (other branches add them): the same
        // tokens, one space apart, the author's line breaks.
        let src = "scenario x\nobserver   clock  4\nobserve {s1|silent s2}\nmodel prism \"a  b.tra\"   \"c.lab\"\n@weird#thing\n";
        let out = layout(src);
        assert_eq!(
            out,
            "scenario x\nobserver clock 4\nobserve { s1 | silent s2 }\nmodel prism \"a  b.tra\" \"c.lab\"\n@weird#thing\n"
        );
        let texts = |s: &str| lex(s).iter().map(|t| t.text.to_string()).collect::<Vec<_>>();
        assert_eq!(texts(src), texts(&out));
        assert_eq!(layout(&out), out);
    }
}
