//! The editor features that change or annotate the text: formatting (`opq fmt`), find
//! references, rename, semantic tokens, inlay hints and quick fixes. They work on the
//! current text (an edit computed from an older text could damage the file), and all but
//! formatting only when it parses; [`request`] answers their requests, and `null` when the
//! text does not parse. They run on the request thread, not on the request loop: each
//! parses the text, and some check the scenario.

use super::features::Doc;
use crate::diag::{Code, Span};
use crate::syntax::ast::{CellItem, CellRef, Decl, DeclKind, Scenario, VariantItem, Weighted};
use crate::syntax::index::{Def, DefKind, Index};
use lsp_server::{Request, Response};
use lsp_types::request::{self as req, Request as _};
use lsp_types::*;
use std::collections::HashMap;
use std::sync::Arc;

/// Semantic token types, in the order of the legend (one per kind of name).
const TOKEN_TYPES: &[(DefKind, SemanticTokenType)] = &[
    (DefKind::State, SemanticTokenType::ENUM_MEMBER),
    (DefKind::Action, SemanticTokenType::FUNCTION),
    (DefKind::Label, SemanticTokenType::ENUM),
    (DefKind::Region, SemanticTokenType::STRUCT),
    (DefKind::Sensor, SemanticTokenType::PROPERTY),
    (DefKind::Drone, SemanticTokenType::CLASS),
    (DefKind::Variant, SemanticTokenType::NAMESPACE),
];

/// The kinds of names that rename changes.
const RENAMABLE: &[DefKind] =
    &[DefKind::State, DefKind::Action, DefKind::Label, DefKind::Region, DefKind::Sensor, DefKind::Drone];

/// What the server announces for these features.
pub fn capabilities(c: &mut ServerCapabilities) {
    c.document_formatting_provider = Some(OneOf::Left(true));
    c.references_provider = Some(OneOf::Left(true));
    c.rename_provider = Some(OneOf::Left(true));
    c.inlay_hint_provider = Some(OneOf::Left(true));
    c.code_action_provider = Some(CodeActionProviderCapability::Simple(true));
    c.semantic_tokens_provider = Some(SemanticTokensServerCapabilities::SemanticTokensOptions(SemanticTokensOptions {
        legend: SemanticTokensLegend {
            token_types: TOKEN_TYPES.iter().map(|(_, t)| t.clone()).collect(),
            token_modifiers: vec![SemanticTokenModifier::DECLARATION],
        },
        full: Some(SemanticTokensFullOptions::Bool(true)),
        ..SemanticTokensOptions::default()
    }));
}

/// Whether [`request`] answers `method`.
pub fn handles(method: &str) -> bool {
    matches!(
        method,
        req::Formatting::METHOD
            | req::References::METHOD
            | req::Rename::METHOD
            | req::SemanticTokensFullRequest::METHOD
            | req::InlayHintRequest::METHOD
            | req::CodeActionRequest::METHOD
    )
}

/// Answers the requests of this module's features, on the current text of each document
/// (`docs`; `None` for a document that is not open or is too large to work on); `None`
/// for any other method. Long work stops early once `cancelled` says so (the caller then
/// answers that the request was cancelled).
pub fn request(docs: &dyn Fn(&Uri) -> Option<Arc<Doc>>, r: &Request, cancelled: &dyn Fn() -> bool) -> Option<Response> {
    fn answer<P: serde::de::DeserializeOwned, R: serde::Serialize>(
        r: &Request,
        f: impl FnOnce(P) -> Result<R, String>,
    ) -> Response {
        match serde_json::from_value::<P>(r.params.clone()) {
            Ok(p) => match f(p) {
                Ok(v) => Response::new_ok(r.id.clone(), v),
                Err(e) => Response::new_err(r.id.clone(), lsp_server::ErrorCode::InvalidParams as i32, e),
            },
            Err(e) => Response::new_err(
                r.id.clone(),
                lsp_server::ErrorCode::InvalidParams as i32,
                format!("invalid parameters for {}: {e}", r.method),
            ),
        }
    }
    // The document, parsed, handed to `f`; `None` when it is not open or does not parse.
    fn parsed<T>(docs: &dyn Fn(&Uri) -> Option<Arc<Doc>>, uri: &Uri, f: impl FnOnce(&Parsed) -> T) -> Option<T> {
        let doc = docs(uri)?;
        Parsed::new(&doc).map(|p| f(&p))
    }
    Some(match r.method.as_str() {
        req::Formatting::METHOD => {
            answer(r, |p: DocumentFormattingParams| Ok(docs(&p.text_document.uri).and_then(|d| formatting(&d))))
        }
        req::References::METHOD => answer(r, |p: ReferenceParams| {
            let at = p.text_document_position;
            let uri = at.text_document.uri;
            Ok(parsed(docs, &uri, |d| {
                d.references(at.position, p.context.include_declaration)
                    .into_iter()
                    .map(|range| Location { uri: uri.clone(), range })
                    .collect::<Vec<_>>()
            }))
        }),
        req::Rename::METHOD => answer(r, |p: RenameParams| {
            let at = p.text_document_position;
            let uri = at.text_document.uri;
            let Some(edits) = parsed(docs, &uri, |d| d.rename(at.position, &p.new_name)) else {
                return Err("the file does not parse: fix its syntax first".into());
            };
            Ok(WorkspaceEdit { changes: Some(HashMap::from([(uri, edits?)])), ..WorkspaceEdit::default() })
        }),
        req::SemanticTokensFullRequest::METHOD => answer(r, |p: SemanticTokensParams| {
            Ok(parsed(docs, &p.text_document.uri, |d| SemanticTokensResult::Tokens(d.semantic_tokens(cancelled))))
        }),
        req::InlayHintRequest::METHOD => {
            answer(r, |p: InlayHintParams| Ok(parsed(docs, &p.text_document.uri, |d| d.inlay_hints())))
        }
        req::CodeActionRequest::METHOD => answer(r, |p: CodeActionParams| {
            let uri = p.text_document.uri;
            Ok(parsed(docs, &uri, |d| d.code_actions(&uri, p.range)))
        }),
        _ => return None,
    })
}

/// `textDocument/formatting`: the whole text replaced by `opq fmt`'s layout (no edit when
/// it is already formatted; `null` when the text cannot be formatted).
fn formatting(doc: &Doc) -> Option<Vec<TextEdit>> {
    let out = crate::formatter::format(&doc.text).ok()?;
    if out == doc.text {
        return Some(Vec::new());
    }
    let range = Range::new(Position::new(0, 0), doc.lines.position(&doc.text, doc.text.len()));
    Some(vec![TextEdit { range, new_text: out }])
}

/// A document whose current text parses: its AST and name index.
struct Parsed<'d> {
    doc: &'d Doc,
    ast: Scenario,
    index: Index,
}

impl<'d> Parsed<'d> {
    fn new(doc: &'d Doc) -> Option<Parsed<'d>> {
        let ast = crate::syntax::parse(&doc.text).ok()?;
        let index = Index::build(&ast);
        Some(Parsed { doc, ast, index })
    }

    fn range(&self, s: Span) -> Range {
        self.doc.lines.range(&self.doc.text, s)
    }

    fn offset(&self, p: Position) -> usize {
        self.doc.lines.offset(&self.doc.text, p)
    }

    /// The declaration the name at `pos` declares or uses.
    fn def_at(&self, pos: Position) -> Option<&Def> {
        match self.index.at(self.offset(pos))? {
            crate::syntax::index::Target::Def(d) => Some(d),
            crate::syntax::index::Target::Ref(r) => self.index.resolve(r),
        }
    }

    /// Every span of the name of `def`: its declarations (a variant's redeclarations
    /// included) and its uses, in file order.
    fn occurrences(&self, def: &Def, declarations: bool) -> Vec<Span> {
        let mut spans: Vec<Span> = Vec::new();
        for d in self.index.defs_of(&def.name).filter(|d| d.kind == def.kind) {
            if declarations {
                spans.push(d.name_span);
            }
            spans.extend(self.index.uses_of(d).map(|r| r.span));
        }
        spans.sort();
        spans.dedup();
        spans
    }

    fn references(&self, pos: Position, declarations: bool) -> Vec<Range> {
        let Some(def) = self.def_at(pos) else { return Vec::new() };
        self.occurrences(def, declarations).into_iter().map(|s| self.range(s)).collect()
    }

    fn rename(&self, pos: Position, new: &str) -> Result<Vec<TextEdit>, String> {
        let def = self.def_at(pos).ok_or("there is no state, label, region, sensor or drone name here")?;
        if !RENAMABLE.contains(&def.kind) {
            return Err(format!("a {} cannot be renamed", def.kind.noun()));
        }
        let mut chars = new.chars();
        let well_formed = chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && chars.all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !well_formed {
            return Err(format!("`{new}` is not a name: a letter or `_`, then letters, digits or `_`"));
        }
        if super::features::keyword_doc(new).is_some() {
            return Err(format!("`{new}` is a keyword of the language"));
        }
        let taken = self
            .index
            .defs_of(new)
            .find(|d| !matches!(d.kind, DefKind::Scenario | DefKind::Task | DefKind::Secret | DefKind::Alarm));
        if let Some(d) = taken {
            return Err(format!("`{new}` already names a {}", d.kind.noun()));
        }
        if new == "alarm" && self.index.defs.iter().any(|d| d.kind == DefKind::Alarm) {
            return Err("`alarm` is the proposition of the alarm cells".into());
        }
        Ok(self
            .occurrences(def, true)
            .into_iter()
            .map(|s| TextEdit { range: self.range(s), new_text: new.to_string() })
            .collect())
    }

    /// Every declared name and every use that resolves, in file order (cut short, and
    /// then of no use, once `cancelled` says so).
    fn semantic_tokens(&self, cancelled: &dyn Fn() -> bool) -> SemanticTokens {
        /// How many tokens are made between two looks at `cancelled`.
        const EVERY: usize = 4096;
        let type_of = |k: DefKind| TOKEN_TYPES.iter().position(|(d, _)| *d == k);
        let mut toks: Vec<(Span, u32, u32)> = Vec::new();
        for d in &self.index.defs {
            if let Some(t) = type_of(d.kind) {
                toks.push((d.name_span, t as u32, 1));
            }
        }
        for i in 0..self.index.refs.len() {
            if i % EVERY == 0 && cancelled() {
                return SemanticTokens::default();
            }
            if let Some(t) = self.index.resolved(i).and_then(|d| type_of(d.kind)) {
                toks.push((self.index.refs[i].span, t as u32, 0));
            }
        }
        toks.sort_by_key(|t| t.0);
        toks.dedup_by_key(|t| t.0);
        let text = self.doc.text.as_str();
        let mut at = super::position::Cursor::new(text, &self.doc.lines);
        let mut data = Vec::with_capacity(toks.len());
        let (mut line, mut col) = (0, 0);
        for (i, (s, typ, modifiers)) in toks.into_iter().enumerate() {
            if i % EVERY == 0 && cancelled() {
                return SemanticTokens::default();
            }
            let start = at.position(s.start);
            let end = s.end.clamp(s.start, text.len());
            let length = text.get(s.start..end).map_or(0, |n| n.encode_utf16().count()) as u32;
            let delta_line = start.line - line;
            let delta_start = if delta_line == 0 { start.character - col } else { start.character };
            data.push(SemanticToken {
                delta_line,
                delta_start,
                length,
                token_type: typ,
                token_modifiers_bitset: modifiers,
            });
            (line, col) = (start.line, start.character);
        }
        SemanticTokens { result_id: None, data }
    }

    /// Every declaration, those inside variants included.
    fn decls(&self) -> Vec<&Decl> {
        let mut out = Vec::new();
        for d in &self.ast.decls {
            out.push(d);
            if let DeclKind::Variant { items, .. } = &d.kind {
                out.extend(items.iter().filter_map(|i| if let VariantItem::Decl(d) = i { Some(d) } else { None }));
            }
        }
        out
    }

    fn inlay_hints(&self) -> Vec<InlayHint> {
        let mut hints = Vec::new();
        let mut hint = |at: usize, label: String| {
            hints.push(InlayHint {
                position: self.doc.lines.position(&self.doc.text, at),
                label: InlayHintLabel::String(label),
                kind: Some(InlayHintKind::PARAMETER),
                text_edits: None,
                tooltip: None,
                padding_left: None,
                padding_right: None,
                data: None,
            })
        };
        // The weight an omitted entry takes: the rest of the mass (not shown for a lone
        // entry, which plainly takes 1).
        fn rest<T>(ws: &[Weighted<T>], span: impl Fn(&T) -> Span) -> Option<(usize, f64)> {
            if ws.len() < 2 {
                return None;
            }
            let omitted: Vec<&Weighted<T>> = ws.iter().filter(|w| w.prob.is_none()).collect();
            let [w] = omitted.as_slice() else { return None };
            let given: f64 = ws.iter().filter_map(|w| w.prob.as_ref()).map(|p| p.value).sum();
            Some((span(&w.item).end, 1.0 - given))
        }
        let width = self.ast.decls.iter().find_map(|d| match d.kind {
            DeclKind::Grid { width, .. } => Some(width.max(1)),
            _ => None,
        });
        for d in self.decls() {
            let omitted = match &d.kind {
                DeclKind::Initial(ws) => rest(ws, |i| i.span),
                DeclKind::Start(ws) => rest(ws, |c| c.span),
                _ => None,
            };
            let rows = match &d.kind {
                DeclKind::Transitions(rows) => rows.iter().filter_map(|r| rest(&r.successors, |i| i.span)).collect(),
                _ => Vec::new(),
            };
            for (at, p) in omitted.into_iter().chain(rows) {
                hint(at, format!(": {}", crate::check::fmt_num(p)));
            }
            let Some(w) = width else { continue };
            let mut cells = Vec::new();
            match &d.kind {
                DeclKind::Walls(items)
                | DeclKind::Alarms(items)
                | DeclKind::Region { cells: items, .. }
                | DeclKind::Sensor { cells: items, .. } => {
                    for i in items {
                        match i {
                            CellItem::One(c) => cells.push(c),
                            CellItem::Range(a, b, _) => cells.extend([a, b]),
                        }
                    }
                }
                DeclKind::Start(ws) => cells.extend(ws.iter().map(|w| &w.item)),
                DeclKind::Drone { route, .. } => cells.extend(route),
                _ => {}
            }
            for c in cells {
                if let CellRef::Index(i) = c.at {
                    hint(c.span.end, format!("({}, {})", i / w, i % w));
                }
            }
        }
        hints
    }

    fn code_actions(&self, uri: &Uri, range: Range) -> Vec<CodeActionOrCommand> {
        let text = &self.doc.text;
        let (lo, hi) = (self.offset(range.start), self.offset(range.end));
        let touches = |s: Span| s.start <= hi && lo <= s.end;
        let mut actions = Vec::new();
        let mut action = |title: String, edits: Vec<(Span, String)>| {
            let edits = edits.into_iter().map(|(s, t)| TextEdit { range: self.range(s), new_text: t }).collect();
            actions.push(CodeActionOrCommand::CodeAction(CodeAction {
                title,
                kind: Some(CodeActionKind::QUICKFIX),
                edit: Some(WorkspaceEdit {
                    changes: Some(HashMap::from([(uri.clone(), edits)])),
                    ..Default::default()
                }),
                ..CodeAction::default()
            }));
        };

        let scenario = crate::api::Scenario::from_source(text.as_str(), "");
        let (diags, _) = scenario.diagnostics(&|| true);
        let states_decl = self.ast.decls.iter().find(|d| matches!(d.kind, DeclKind::States(_)));
        let actions_decl = self.ast.decls.iter().find(|d| matches!(d.kind, DeclKind::Actions(_)));
        for d in &diags {
            let Some((span, _)) = d.primary.clone() else { continue };
            if !touches(span) {
                continue;
            }
            let name = &text[span.start..span.end.min(text.len())];
            match d.code {
                Code::UnknownName | Code::UnknownProposition => {
                    let is_action = d.message.starts_with("unknown action");
                    let target = if is_action { actions_decl } else { states_decl };
                    if let Some(decl) = target {
                        let noun = if is_action { "action" } else { "state" };
                        action(
                            format!("Declare {noun} `{name}`"),
                            vec![(Span::new(decl.span.end, decl.span.end), format!(" {name}"))],
                        );
                    }
                    if (d.code == Code::UnknownProposition || d.message.starts_with("unknown proposition"))
                        && let Some(decl) = states_decl
                    {
                        let end = line_end(text, decl.span.end);
                        action(
                            format!("Declare label `{name}` (holding nowhere: `label {name} = none`)"),
                            vec![(Span::new(end, end), format!("\nlabel {name} = none"))],
                        );
                    }
                }
                Code::UnusedLabel | Code::UnusedRegion | Code::UnusedSensor => {
                    if let Some(decl) =
                        self.decls().into_iter().find(|x| x.span.start <= span.start && span.end <= x.span.end)
                    {
                        action(
                            format!("Remove the unused declaration of `{name}`"),
                            vec![(whole_lines(text, decl.span), String::new())],
                        );
                    }
                }
                _ => {}
            }
        }

        // Rows (and initial distributions) whose weights are all given but do not sum to 1:
        // the last entry's weight is dropped, so that it takes the rest.
        for d in self.decls() {
            let lists: Vec<(&[Weighted<crate::syntax::ast::Ident>], Span)> = match &d.kind {
                DeclKind::Transitions(rows) => rows.iter().map(|r| (r.successors.as_slice(), r.span)).collect(),
                DeclKind::Initial(ws) => vec![(ws.as_slice(), d.span)],
                _ => Vec::new(),
            };
            for (ws, at) in lists {
                if !touches(at) || ws.iter().any(|w| w.prob.is_none()) {
                    continue;
                }
                let total: f64 = ws.iter().filter_map(|w| w.prob.as_ref()).map(|p| p.value).sum();
                let Some((last, init)) = ws.split_last() else { continue };
                let others: f64 = init.iter().filter_map(|w| w.prob.as_ref()).map(|p| p.value).sum();
                if (total - 1.0).abs() <= 1e-9 || others > 1.0 + 1e-9 {
                    continue;
                }
                let Some(p) = &last.prob else { continue };
                action(
                    format!(
                        "Complete the row: `{}` takes the rest ({})",
                        last.item.name,
                        crate::check::fmt_num((1.0 - others).max(0.0))
                    ),
                    vec![(Span::new(last.item.span.end, p.span.end), String::new())],
                );
            }
        }

        // Thresholds above the largest achievable task probability.
        let thresholds: Vec<(&crate::syntax::ast::Prob, Span)> = self
            .ast
            .decls
            .iter()
            .filter(|d| touches(d.span))
            .flat_map(|d| match &d.kind {
                DeclKind::Thresholds(ps) => ps.iter().map(|p| (p, d.span)).collect(),
                _ => Vec::new(),
            })
            .collect();
        if !thresholds.is_empty()
            && let Ok(best) = scenario.largest_task_probability(None)
        {
            let lowered = (best * 1e6).floor() / 1e6;
            for (p, _) in thresholds.iter().filter(|(p, _)| p.value > best + 1e-9) {
                action(
                    format!(
                        "Lower the threshold to {}, the largest achievable task probability",
                        crate::check::fmt_num(lowered)
                    ),
                    vec![(p.span, crate::check::fmt_num(lowered))],
                );
            }
        }
        actions
    }
}

/// The offset of the end of the line that `at` is on.
fn line_end(text: &str, at: usize) -> usize {
    text[at..].find('\n').map_or(text.len(), |n| at + n)
}

/// `span` widened to its whole lines (and their line break) when nothing but whitespace
/// and a trailing comment shares them; else `span` itself.
fn whole_lines(text: &str, span: Span) -> Span {
    let start = text[..span.start].rfind('\n').map_or(0, |n| n + 1);
    let end = line_end(text, span.end);
    let after = text[span.end..end].trim();
    if text[start..span.start].trim().is_empty() && (after.is_empty() || after.starts_with("//")) {
        Span::new(start, (end + 1).min(text.len()))
    } else {
        span
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rename_reaches_regions_sensors_and_drones_in_variants() {
        let text = include_str!("../../examples/power_plant.opq");
        let doc = Doc::new(text.to_string());
        let p = Parsed::new(&doc).unwrap();
        let at = |needle: &str| doc.lines.position(text, text.find(needle).unwrap());
        let renamed = |needle: &str, new: &str| {
            let edits = p.rename(at(needle), new).unwrap();
            assert!(edits.iter().all(|e| e.new_text == new));
            edits.len()
        };
        // The sensor's declaration and `without s3`.
        assert_eq!(renamed("s3 binary", "north_watch"), 2);
        // The drone's declaration, its redeclaration in `long_route` and `without d1`.
        assert_eq!(renamed("d1 route 34 28 22 move", "patrol"), 3);
        // The region and the secret's use of it.
        assert_eq!(renamed("B = 16", "data_center"), 2);
        assert!(p.rename(at("B = 16"), "A").unwrap_err().contains("already names a region"));
        assert!(p.rename(at("B = 16"), "alarm").unwrap_err().contains("alarm cells"));
    }
}
