//! Hover, go to definition, completion and the outline, from a document's name index.
//!
//! Navigation uses the index of the last text that parsed. While the current text does
//! not parse, positions found in that older text are carried over to the current one
//! line by line (see [`Doc::carry`]), so that a half-typed line does not break
//! navigation elsewhere in the file.

use super::position::LineIndex;
use crate::diag::Span;
use crate::syntax::index::{Def, DefKind, Index, Target};
use lsp_types::{
    CompletionItem, CompletionItemKind, DocumentSymbol, Hover, HoverContents, MarkupContent, MarkupKind, Position,
    Range, SymbolKind,
};
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, OnceLock};

/// One line of documentation per keyword of the language (operators included).
#[rustfmt::skip]
pub const KEYWORD_DOCS: &[(&str, &str)] = &[
    ("scenario", "`scenario NAME`: starts every file and names the scenario."),
    ("states", "`states S1 S2 ...`: the states of an explicit MDP; each state name is also a proposition that holds exactly there."),
    ("actions", "`actions A1 A2 ...`: the actions of an explicit MDP."),
    ("initial", "`initial S` or `initial S1: P, S2: P`: the initial state distribution (one weight may be left out)."),
    ("transitions", "`transitions { S A1 A2 -> T1: P, T2: P ... }`: one row per state and action; the row's probabilities sum to 1."),
    ("label", "`label NAME = S1 S2 ...`: a proposition that holds in the listed states (`label NAME = none`: in no state)."),
    ("observe", "`observe { S1 | S2 S3 | silent S4 ... }`: the observation classes, a partition of the states; the observer sees the class of each state entered, except a `silent` class."),
    ("observer", "`observer clock|changes|events`: what the observer receives per move: a symbol every move (`clock`, the default), only when the observation changes (`changes`), or only when a sensor or camera detects the robot (`events`, gridworlds)."),
    ("noise", "`noise { S -> T1: P, T2 ... }`: noisy observations of an explicit MDP: entering S emits the class of each listed state with its probability (one weight may be left out: it takes the rest); the observer knows which classes are possible."),
    ("silent", "`silent`: in `observe { ... }`, a class whose states the observer does not see: entering one emits nothing."),
    ("start_state", "`start_state NAME`: the name of the start state `⊤` in printed policies (default `start`)."),
    ("stop_action", "`stop_action NAME`: the name of the stop action in printed policies (default `stop`)."),
    ("task", "`task FORMULA`: the LTLf task that must hold with probability at least each threshold."),
    ("secret", "`secret FORMULA`: the LTLf secret whose truth the policy hides (opacity) or reveals (transparency)."),
    ("objective", "`objective opacity` or `objective transparency`: what the policy maximizes."),
    ("opacity", "`opacity`: maximize PH, the probability that the observer cannot tell whether the secret holds."),
    ("transparency", "`transparency`: maximize PT = 1 - PH, the probability that the observer can tell whether the secret holds."),
    ("thresholds", "`thresholds P1 P2 ...`: task probability thresholds; one policy is computed for each."),
    ("threshold", "`threshold P ...`: the same as `thresholds`."),
    ("grid", "`grid W x H`: makes the scenario a gridworld of W columns and H rows; cells are numbered row by row from 0, or written `(row, col)`."),
    ("walls", "`walls CELLS`: cells the robot cannot enter; moving into one (or off the grid) leaves it in place."),
    ("alarms", "`alarms CELLS`: cells where the built-in proposition `alarm` holds."),
    ("slip", "`slip P`: the probability that a move goes as intended; otherwise it slips to either side with (1 - P) / 2 each (default 1)."),
    ("start", "`start CELL` or `start C1: P, C2: P`: the robot's initial cell distribution."),
    ("region", "`region NAME = CELLS`: a proposition that holds in the listed cells."),
    ("sensor", "`sensor NAME binary|precise covers CELLS [miss P] [false P]`: a static sensor; the observer sees whether (binary) or where (precise) the robot is in its cells, through the noise if any."),
    ("miss", "`miss P`: after a sensor's cells or a drone's `camera`, the probability that the sensor or camera misses the robot it covers (it then reads as if the robot were elsewhere)."),
    ("binary", "`binary`: the sensor tells only whether the robot is in one of its cells."),
    ("precise", "`precise`: the sensor tells in which of its cells the robot is."),
    ("covers", "`covers CELLS`: the cells a sensor watches."),
    ("drone", "`drone NAME route CELLS move P [camera DIRS] [miss P]`: a drone patrolling its route back and forth, seeing the robot in its cell and camera cells."),
    ("route", "`route CELLS`: a drone's patrol route, a path of neighbouring open cells."),
    ("move", "`move P`: the probability that a drone advances along its route at each step."),
    ("camera", "`camera DIRS`: the directions in which a drone also sees the neighbouring cell."),
    ("north", "`north`: the camera also sees the cell above the drone."),
    ("south", "`south`: the camera also sees the cell below the drone."),
    ("east", "`east`: the camera also sees the cell to the right of the drone."),
    ("west", "`west`: the camera also sees the cell to the left of the drone."),
    ("candidate", "`candidate sensor ... cost N` or `candidate drone ... cost N`: a sensor or drone the defender may deploy, at a whole-number cost (1 when left out); `opq design` chooses the best candidates within the `budget`, `opq compile` deploys none of them."),
    ("cost", "`cost N`: what a candidate costs, a whole number (default 1)."),
    ("budget", "`budget N`: what the defender may spend on candidates; every set of candidates whose costs sum to at most N is a design (`opq design`)."),
    ("variant", "`variant NAME { ... }`: a named change of the gridworld (`opq compile --variant NAME`); its declarations replace those of the same name or kind."),
    ("without", "`without NAME ...`: inside a variant, removes regions, sensors or drones of the base scenario."),
    ("none", "`none`: in `label NAME = none`, the label holds in no state."),
    ("model", "`model prism \"m.tra\" labels \"m.lab\" [states \"m.sta\"] [observe \"m.obs\"] [initial \"m.init\"]`: the explicit MDP read from PRISM's explicit files (paths relative to the scenario) instead of `states`, `transitions` and `observe`."),
    ("true", "`true`: the formula that holds at every position."),
    ("false", "`false`: the formula that holds nowhere; after a binary sensor's cells, `false P` is its false-alarm probability (it reads `on` where the robot is not)."),
    ("last", "`last`: holds at the last position of the trace."),
    ("X", "`X φ` (next): there is a next position and φ holds there."),
    ("WX", "`WX φ` (weak next): at the last position, or φ holds at the next one."),
    ("F", "`F φ` (eventually): φ holds now or at some later position."),
    ("G", "`G φ` (always): φ holds now and at every later position."),
    ("U", "`φ U ψ` (until): ψ holds at some position, and φ at every position before it."),
    ("R", "`φ R ψ` (release): ψ holds up to and including the first position where φ holds, or to the end."),
];

/// The documentation line of a keyword.
pub fn keyword_doc(word: &str) -> Option<&'static str> {
    KEYWORD_DOCS.iter().find(|(k, _)| *k == word).map(|(_, d)| *d)
}

/// An open document: its current text and the index of the last text that parsed.
/// It is shared (read only) between the request loop and the request thread.
pub struct Doc {
    pub text: String,
    pub lines: LineIndex,
    /// Shared with the document's later versions while they do not parse.
    pub good: Option<Arc<Good>>,
    /// Whether `good` is of the current text.
    fresh: bool,
    /// The current text's line numbers by line content, for carrying positions over.
    lines_by_content: OnceLock<HashMap<String, Vec<usize>>>,
    /// Lines of the good text already carried over: old line to current line.
    carried: Mutex<HashMap<usize, Option<usize>>>,
}

/// The last text that parsed, and its index.
#[derive(Clone)]
pub struct Good {
    pub text: String,
    pub lines: LineIndex,
    pub index: Index,
}

impl Doc {
    #[cfg(test)]
    pub fn new(text: String) -> Doc {
        let mut d = Doc::plain(text);
        d.reindex();
        d
    }

    /// A document without an index: its text and line index only.
    pub fn plain(text: String) -> Doc {
        Doc {
            lines: LineIndex::new(&text),
            text,
            good: None,
            fresh: false,
            lines_by_content: OnceLock::new(),
            carried: Mutex::default(),
        }
    }

    /// The next version of `prev`: its index if the new text parses, else `prev`'s last
    /// good one.
    pub fn next(prev: Option<&Doc>, text: String) -> Doc {
        let mut d = Doc::plain(text);
        d.good = prev.and_then(|p| p.good.clone());
        d.reindex();
        d
    }

    #[cfg(test)]
    pub fn set_text(&mut self, text: String) {
        *self = Doc::next(Some(self), text);
    }

    /// Rebuilds the index if the text parses; otherwise keeps the last good one.
    fn reindex(&mut self) {
        self.fresh = self.good.as_ref().is_some_and(|g| g.text == self.text);
        if self.fresh {
            return;
        }
        if let Ok(ast) = crate::syntax::parse(&self.text) {
            let good = Good { index: Index::build(&ast), lines: self.lines.clone(), text: self.text.clone() };
            self.good = Some(Arc::new(good));
            self.fresh = true;
        }
    }

    fn fresh(&self) -> bool {
        self.fresh
    }

    /// Carries a byte offset of the good text over to the current text: the same line
    /// content, nearest the old line number. `None` when that line is gone.
    fn carry_offset(&self, g: &Good, off: usize) -> Option<usize> {
        if self.fresh() {
            return Some(off);
        }
        let old_line = g.lines.line_of(off);
        let old = g.lines.line_span(&g.text, old_line);
        let content = &g.text[old.start..old.end];
        let col = off.checked_sub(old.start)?;
        let lines = self.lines_by_content.get_or_init(|| {
            let mut m: HashMap<String, Vec<usize>> = HashMap::new();
            for l in 0..self.lines.lines() {
                let s = self.lines.line_span(&self.text, l);
                m.entry(self.text[s.start..s.end].to_string()).or_default().push(l);
            }
            m
        });
        let mut carried = self.carried.lock().unwrap_or_else(|e| e.into_inner());
        let best = *carried.entry(old_line).or_insert_with(|| {
            lines.get(content).and_then(|ls| ls.iter().copied().min_by_key(|&l| l.abs_diff(old_line)))
        });
        Some(self.lines.line_span(&self.text, best?).start + col)
    }

    /// Carries a span of the good text over to the current text.
    fn carry(&self, g: &Good, span: Span) -> Option<Span> {
        let start = self.carry_offset(g, span.start)?;
        let end = self.carry_offset(g, span.end).filter(|&e| e >= start).unwrap_or(start + (span.end - span.start));
        Some(Span::new(start, end.min(self.text.len())))
    }

    /// The LSP range of a span of the good text, in the current text.
    fn range_of(&self, g: &Good, span: Span) -> Option<Range> {
        self.carry(g, span).map(|s| self.lines.range(&self.text, s))
    }

    /// The identifier at (or just before) byte `offset` of the current text, outside comments.
    fn word_at(&self, offset: usize) -> Option<(Span, &str)> {
        let t = self.text.as_str();
        let offset = offset.min(t.len());
        if !t.is_char_boundary(offset) {
            return None;
        }
        let line = self.lines.line_span(t, self.lines.line_of(offset));
        if t[line.start..offset].contains("//") {
            return None;
        }
        let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_';
        // After the non-word character before the word, which may be wider than a byte.
        let start = t[..offset].char_indices().rfind(|&(_, c)| !is_word(c)).map_or(0, |(i, c)| i + c.len_utf8());
        let end = t[offset..].find(|c: char| !is_word(c)).map_or(t.len(), |i| offset + i);
        (start < end).then(|| (Span::new(start, end), &t[start..end]))
    }

    /// The declaration the name at `pos` refers to (or is), with the name's span in the
    /// current text.
    fn target(&self, pos: Position) -> Option<(&Good, &Def, Span)> {
        let g = self.good.as_ref()?;
        let offset = self.lines.offset(&self.text, pos);
        let (span, word) = self.word_at(offset)?;
        if self.fresh() {
            let def = match g.index.at(offset)? {
                Target::Def(d) => d,
                Target::Ref(r) => g.index.resolve(r)?,
            };
            return Some((g, def, span));
        }
        // A stale index: by name alone, a base declaration first.
        let named = |d: &&Def| !matches!(d.kind, DefKind::Scenario | DefKind::Task | DefKind::Secret);
        let def = g.index.defs_of(word).filter(named).find(|d| d.variant.is_none());
        let def = def.or_else(|| g.index.defs_of(word).find(named))?;
        Some((g, def, span))
    }

    pub fn hover(&self, pos: Position) -> Option<Hover> {
        let offset = self.lines.offset(&self.text, pos);
        let (span, word) = self.word_at(offset)?;
        let range = Some(self.lines.range(&self.text, span));
        if let Some(doc) = keyword_doc(word) {
            return Some(markdown(format!("**{word}** (keyword): {doc}"), range));
        }
        let (g, def, _) = self.target(pos)?;
        let line = g.lines.line_span(&g.text, g.lines.line_of(def.name_span.start));
        let source_line = g.text[line.start..line.end].trim();
        let mut head = format!("**{}** `{}`", def.kind.noun(), def.name);
        if let Some(v) = def.variant.and_then(|v| g.index.defs.get(v)) {
            head.push_str(&format!(" (in variant `{}`)", v.name));
        }
        if matches!(def.kind, DefKind::State) {
            head.push_str(" (also a proposition that holds exactly there)");
        }
        let decl_line =
            self.carry(g, def.name_span).map_or(g.lines.line_of(def.name_span.start), |s| self.lines.line_of(s.start));
        Some(markdown(format!("{head}, declared on line {}:\n```opq\n{source_line}\n```", decl_line + 1), range))
    }

    pub fn definition(&self, pos: Position) -> Option<Range> {
        let (g, def, _) = self.target(pos)?;
        self.range_of(g, def.name_span)
    }

    pub fn completion(&self) -> Vec<CompletionItem> {
        let mut items: Vec<CompletionItem> = Vec::new();
        let mut named: HashSet<&str> = HashSet::new();
        if let Some(g) = &self.good {
            for d in &g.index.defs {
                let kind = match d.kind {
                    DefKind::State => CompletionItemKind::ENUM_MEMBER,
                    DefKind::Action => CompletionItemKind::FUNCTION,
                    DefKind::Label | DefKind::Region | DefKind::Alarm => CompletionItemKind::CONSTANT,
                    DefKind::Sensor | DefKind::Drone => CompletionItemKind::VARIABLE,
                    DefKind::Variant => CompletionItemKind::MODULE,
                    _ => continue,
                };
                if !named.insert(d.name.as_str()) {
                    continue;
                }
                items.push(CompletionItem {
                    label: d.name.clone(),
                    kind: Some(kind),
                    detail: Some(d.kind.noun().to_string()),
                    sort_text: Some(format!("0{}", d.name)),
                    ..CompletionItem::default()
                });
            }
        }
        for (k, doc) in KEYWORD_DOCS {
            items.push(CompletionItem {
                label: k.to_string(),
                kind: Some(CompletionItemKind::KEYWORD),
                detail: Some(doc.to_string()),
                sort_text: Some(format!("1{k}")),
                ..CompletionItem::default()
            });
        }
        items
    }

    /// The outline: the scenario, with its declarations (a variant's inside it).
    pub fn symbols(&self) -> Vec<DocumentSymbol> {
        let Some(g) = &self.good else { return Vec::new() };
        let ix = &g.index;
        let symbol = |i: usize, children: Option<Vec<DocumentSymbol>>| -> Option<DocumentSymbol> {
            let d = &ix.defs[i];
            let selection = self.range_of(g, d.name_span)?;
            let mut range = self.range_of(g, d.decl_span).unwrap_or(selection);
            if !contains(range, selection) {
                range = selection;
            }
            let (kind, detail) = match d.kind {
                DefKind::Scenario => (SymbolKind::MODULE, "scenario".to_string()),
                DefKind::State => (SymbolKind::ENUM_MEMBER, "state".into()),
                DefKind::Action => (SymbolKind::FUNCTION, "action".into()),
                DefKind::Label => (SymbolKind::CONSTANT, "label".into()),
                DefKind::Region => (SymbolKind::CONSTANT, "region".into()),
                DefKind::Alarm => (SymbolKind::CONSTANT, "alarm cells".into()),
                DefKind::Sensor => (SymbolKind::PROPERTY, "sensor".into()),
                DefKind::Drone => (SymbolKind::OBJECT, "drone".into()),
                DefKind::Variant => (SymbolKind::NAMESPACE, "variant".into()),
                DefKind::Task | DefKind::Secret => {
                    let f = &g.text[d.name_span.end.min(d.decl_span.end)..d.decl_span.end];
                    (SymbolKind::EVENT, f.split_whitespace().collect::<Vec<_>>().join(" "))
                }
                DefKind::StartState => (SymbolKind::CONSTANT, "start state".into()),
                DefKind::StopAction => (SymbolKind::CONSTANT, "stop action".into()),
            };
            #[allow(deprecated)]
            Some(DocumentSymbol {
                name: d.name.clone(),
                detail: Some(detail),
                kind,
                tags: None,
                deprecated: None,
                range,
                selection_range: selection,
                children,
            })
        };
        // The declarations inside each variant, in one pass.
        let mut inside: HashMap<usize, Vec<usize>> = HashMap::new();
        for (i, d) in ix.defs.iter().enumerate().skip(1) {
            if let Some(v) = d.variant {
                inside.entry(v).or_default().push(i);
            }
        }
        let top: Vec<DocumentSymbol> = (1..ix.defs.len())
            .filter(|&i| ix.defs[i].variant.is_none())
            .filter_map(|i| {
                let inner = (ix.defs[i].kind == DefKind::Variant).then(|| {
                    inside.remove(&i).unwrap_or_default().into_iter().filter_map(|j| symbol(j, None)).collect()
                });
                symbol(i, inner)
            })
            .collect();
        let Some(mut root) = symbol(0, Some(top)) else { return Vec::new() };
        // The scenario spans the whole document.
        root.range = Range::new(Position::new(0, 0), self.lines.position(&self.text, self.text.len()));
        vec![root]
    }
}

fn contains(outer: Range, inner: Range) -> bool {
    let le = |a: Position, b: Position| (a.line, a.character) <= (b.line, b.character);
    le(outer.start, inner.start) && le(inner.end, outer.end)
}

fn markdown(value: String, range: Option<Range>) -> Hover {
    Hover { contents: HoverContents::Markup(MarkupContent { kind: MarkupKind::Markdown, value }), range }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SRC: &str = "scenario s\n// é 😀\nstates a b\nactions go\ninitial a\ntransitions { a go -> b }\nlabel goal = b\nobserve { a | b }\ntask F goal\nsecret F a\n";

    fn pos(doc: &Doc, needle: &str, extra: usize) -> Position {
        doc.lines.position(&doc.text, doc.text.find(needle).unwrap() + extra)
    }

    #[test]
    fn every_keyword_of_the_grammar_is_documented() {
        let grammar = include_str!("../../grammar/opq.pest");
        let rule = &grammar[grammar.find("keyword = @{").unwrap()..];
        let rule = &rule[..rule.find('}').unwrap()];
        let words: Vec<&str> = rule.split('"').skip(1).step_by(2).collect();
        assert!(words.len() > 40);
        for w in &words {
            assert!(keyword_doc(w).is_some(), "no documentation for `{w}`");
        }
        assert_eq!(words.len(), KEYWORD_DOCS.len());
    }

    #[test]
    fn hover_definition_and_outline() {
        let doc = Doc::new(SRC.to_string());
        let h = doc.hover(pos(&doc, "goal\nsecret", 2)).unwrap();
        let HoverContents::Markup(m) = h.contents else { panic!() };
        assert!(m.value.contains("**label** `goal`") && m.value.contains("label goal = b"), "{}", m.value);
        let h = doc.hover(pos(&doc, "transitions", 1)).unwrap();
        let HoverContents::Markup(m) = h.contents else { panic!() };
        assert!(m.value.starts_with("**transitions** (keyword)"), "{}", m.value);
        assert!(doc.hover(pos(&doc, "é", 0)).is_none(), "nothing in comments");
        let d = doc.definition(pos(&doc, "b }", 0)).unwrap();
        assert_eq!(d.start, Position::new(2, 9));
        let syms = doc.symbols();
        assert_eq!(syms.len(), 1);
        let names: Vec<&str> = syms[0].children.as_ref().unwrap().iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["a", "b", "go", "goal", "task", "secret"]);
        let labels: Vec<String> = doc.completion().into_iter().map(|c| c.label).collect();
        assert!(labels.contains(&"goal".to_string()) && labels.contains(&"observe".to_string()));
    }

    #[test]
    fn a_broken_text_keeps_the_last_index_and_moves_positions_along() {
        let mut doc = Doc::new(SRC.to_string());
        // Two new lines at the top, and a broken one: the old index carries over.
        let broken = format!("// new\n// lines\n{}initial b:\n", SRC);
        doc.set_text(broken);
        assert!(!doc.fresh());
        let d = doc.definition(pos(&doc, "goal\nsecret", 0)).unwrap();
        assert_eq!(d.start, Position::new(8, 6), "label goal, two lines further down");
        let syms = doc.symbols();
        assert_eq!(syms[0].children.as_ref().unwrap()[0].selection_range.start, Position::new(4, 7));
    }
}
