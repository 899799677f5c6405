//! `opq lsp`: a synchronous language server over stdio (lsp-server + lsp-types).
//!
//! It runs the same front end as `opq check` on every open and every change (full
//! document sync) and publishes the diagnostics, converted to UTF-16 positions; it
//! answers hover, go to definition, completion and document symbols from the name index
//! of [`crate::syntax::index`]. Only protocol goes to stdout. A panic while handling a
//! message is caught: a request gets an error response, a notification a log message,
//! and the server keeps serving. A malformed message is skipped (and, when it carried a
//! request id, answered with an error).

mod convert;
mod features;
pub mod position;

use crate::diag;
use features::Doc;
use lsp_server::{Connection, ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use lsp_types::{
    CompletionOptions, CompletionParams, CompletionResponse, DidChangeTextDocumentParams, DidCloseTextDocumentParams,
    DidOpenTextDocumentParams, DocumentSymbolParams, DocumentSymbolResponse, GotoDefinitionParams,
    GotoDefinitionResponse, HoverParams, HoverProviderCapability, Location, LogMessageParams, MessageType, OneOf,
    PositionEncodingKind, PublishDiagnosticsParams, ServerCapabilities, TextDocumentSyncCapability,
    TextDocumentSyncKind, TextDocumentSyncOptions, Uri, notification, request,
};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::io::{BufRead, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// The method the reader thread gives a request it could not decode, so that the main
/// loop answers it with an error.
const INVALID: &str = "$/opq/invalidRequest";

/// Runs the server until `exit`. Returns the process exit code: 0 when `shutdown` came
/// before `exit`, 1 otherwise (as the protocol asks).
pub fn run() -> i32 {
    let (server, client) = Connection::memory();
    let to_server = client.sender;
    let reader = std::thread::Builder::new()
        .name("opq-lsp-reader".into())
        .spawn(move || read_messages(std::io::stdin().lock(), |m| to_server.send(m).is_ok()));
    if let Err(e) = reader {
        eprintln!("opq lsp: cannot start the reader thread: {e}");
        return 1;
    }
    let from_server = client.receiver;
    let writer = std::thread::Builder::new().name("opq-lsp-writer".into()).spawn(move || {
        let mut out = std::io::stdout().lock();
        for m in from_server {
            if m.write(&mut out).is_err() {
                break;
            }
        }
        let _ = out.flush();
    });
    let writer = match writer {
        Ok(w) => w,
        Err(e) => {
            eprintln!("opq lsp: cannot start the writer thread: {e}");
            return 1;
        }
    };
    let code = match serve(&server) {
        Ok(true) => 0,
        Ok(false) => 1,
        Err(e) => {
            eprintln!("opq lsp: {e}");
            1
        }
    };
    // Closing the channel ends the writer once it has written everything. The reader
    // may still wait on stdin; the process exits without it.
    drop(server);
    let _ = writer.join();
    code
}

/// Reads Content-Length framed messages until end of input or `exit`, passing each to
/// `send` (which returns false when nobody listens any more). Malformed frames and
/// payloads are reported on stderr and skipped.
pub fn read_messages(mut input: impl BufRead, mut send: impl FnMut(Message) -> bool) {
    loop {
        let mut length: Option<usize> = None;
        let mut saw_header = false;
        loop {
            let mut line = String::new();
            match input.read_line(&mut line) {
                Ok(0) | Err(_) => return,
                Ok(_) => {}
            }
            let line = line.trim_end_matches(['\r', '\n']);
            if line.is_empty() {
                if saw_header {
                    break;
                }
                continue;
            }
            saw_header = true;
            if let Some((name, value)) = line.split_once(':')
                && name.trim().eq_ignore_ascii_case("content-length")
            {
                length = value.trim().parse().ok();
            }
        }
        let Some(length) = length else {
            eprintln!("opq lsp: skipped a message without a valid Content-Length header");
            continue;
        };
        let mut body = vec![0; length];
        if input.read_exact(&mut body).is_err() {
            return;
        }
        let value: serde_json::Value = match serde_json::from_slice(&body) {
            Ok(v) => v,
            Err(e) => {
                eprintln!("opq lsp: skipped a message that is not JSON: {e}");
                continue;
            }
        };
        // A message with a method is a request (with an id) or a notification; decoding
        // it as such gives the right error when its fields are wrong.
        let has_method = value.get("method").is_some();
        let parsed = match (has_method, value.get("id").is_some()) {
            (true, true) => serde_json::from_value::<Request>(value.clone()).map(Message::Request),
            (true, false) => serde_json::from_value::<Notification>(value.clone()).map(Message::Notification),
            (false, _) => serde_json::from_value::<Message>(value.clone()),
        };
        let msg = match parsed {
            Ok(m) => m,
            Err(e) => {
                eprintln!("opq lsp: skipped a malformed message: {e}");
                // A request the client waits for still gets an answer.
                let id = value.get("id").cloned().and_then(|id| serde_json::from_value::<RequestId>(id).ok());
                match id {
                    Some(id) if has_method => Message::Request(Request::new(id, INVALID.into(), e.to_string())),
                    _ => continue,
                }
            }
        };
        let exit = matches!(&msg, Message::Notification(n) if n.method == notification::Exit::METHOD);
        if !send(msg) || exit {
            return;
        }
    }
}

fn capabilities() -> ServerCapabilities {
    ServerCapabilities {
        position_encoding: Some(PositionEncodingKind::UTF16),
        text_document_sync: Some(TextDocumentSyncCapability::Options(TextDocumentSyncOptions {
            open_close: Some(true),
            change: Some(TextDocumentSyncKind::FULL),
            ..TextDocumentSyncOptions::default()
        })),
        hover_provider: Some(HoverProviderCapability::Simple(true)),
        definition_provider: Some(OneOf::Left(true)),
        completion_provider: Some(CompletionOptions::default()),
        document_symbol_provider: Some(OneOf::Left(true)),
        ..ServerCapabilities::default()
    }
}

/// The handshake, then messages until `exit`. `Ok(true)` when `shutdown` came first.
fn serve(conn: &Connection) -> Result<bool, String> {
    let (id, _params) = conn.initialize_start().map_err(|e| e.to_string())?;
    let result = serde_json::json!({
        "capabilities": capabilities(),
        "serverInfo": { "name": "opq", "version": env!("CARGO_PKG_VERSION") },
    });
    conn.initialize_finish(id, result).map_err(|e| e.to_string())?;
    let mut server = Server { docs: HashMap::new(), conn };
    let mut shutdown = false;
    for msg in &conn.receiver {
        match msg {
            Message::Request(req) => {
                let resp = if req.method == request::Shutdown::METHOD {
                    shutdown = true;
                    Response::new_ok(req.id.clone(), ())
                } else if shutdown {
                    error(&req, ErrorCode::InvalidRequest, "the server is shutting down".into())
                } else {
                    match guarded(|| server.request(&req)) {
                        Ok(r) => r,
                        Err(p) => {
                            error(&req, ErrorCode::InternalError, format!("opq lsp failed on {}: {p}", req.method))
                        }
                    }
                };
                server.send(resp.into());
            }
            Message::Notification(n) => {
                if n.method == notification::Exit::METHOD {
                    return Ok(shutdown);
                }
                if let Err(p) = guarded(|| server.notification(&n)) {
                    server.log(MessageType::ERROR, format!("opq lsp failed on {}: {p}", n.method));
                }
            }
            Message::Response(_) => {}
        }
    }
    // The client went away without `exit`.
    Ok(false)
}

/// Runs `f`, turning a panic into its message.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        p.downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into())
    })
}

fn error(req: &Request, code: ErrorCode, message: String) -> Response {
    Response::new_err(req.id.clone(), code as i32, message)
}

struct Server<'c> {
    docs: HashMap<Uri, Doc>,
    conn: &'c Connection,
}

impl Server<'_> {
    fn send(&self, m: Message) {
        // Fails only when the writer has stopped (stdout closed); then nobody listens.
        let _ = self.conn.sender.send(m);
    }

    fn log(&self, typ: MessageType, message: String) {
        eprintln!("{message}");
        let params = LogMessageParams { typ, message };
        self.send(Notification::new(notification::LogMessage::METHOD.into(), params).into());
    }

    fn request(&mut self, req: &Request) -> Response {
        match req.method.as_str() {
            request::HoverRequest::METHOD => self.reply(req, |s, p: HoverParams| {
                let at = p.text_document_position_params;
                s.docs.get(&at.text_document.uri).and_then(|d| d.hover(at.position))
            }),
            request::GotoDefinition::METHOD => self.reply(req, |s, p: GotoDefinitionParams| {
                let at = p.text_document_position_params;
                let uri = at.text_document.uri;
                let range = s.docs.get(&uri).and_then(|d| d.definition(at.position))?;
                Some(GotoDefinitionResponse::Scalar(Location { uri, range }))
            }),
            request::Completion::METHOD => self.reply(req, |s, p: CompletionParams| {
                let doc = s.docs.get(&p.text_document_position.text_document.uri)?;
                Some(CompletionResponse::Array(doc.completion()))
            }),
            request::DocumentSymbolRequest::METHOD => self.reply(req, |s, p: DocumentSymbolParams| {
                let doc = s.docs.get(&p.text_document.uri)?;
                Some(DocumentSymbolResponse::Nested(doc.symbols()))
            }),
            INVALID => error(req, ErrorCode::InvalidRequest, format!("malformed request: {}", req.params)),
            m => error(req, ErrorCode::MethodNotFound, format!("opq lsp does not support `{m}`")),
        }
    }

    /// Decodes the parameters and answers with `f`'s result.
    fn reply<P: DeserializeOwned, R: Serialize>(&self, req: &Request, f: impl FnOnce(&Self, P) -> R) -> Response {
        match serde_json::from_value::<P>(req.params.clone()) {
            Ok(p) => Response::new_ok(req.id.clone(), f(self, p)),
            Err(e) => error(req, ErrorCode::InvalidParams, format!("invalid parameters for {}: {e}", req.method)),
        }
    }

    fn notification(&mut self, n: &Notification) {
        match n.method.as_str() {
            notification::DidOpenTextDocument::METHOD => {
                let Ok(p): Result<DidOpenTextDocumentParams, _> = Self::decode(n) else { return self.bad(n) };
                let d = p.text_document;
                self.docs.insert(d.uri.clone(), Doc::new(d.text, d.version));
                self.publish(&d.uri);
            }
            notification::DidChangeTextDocument::METHOD => {
                let Ok(p): Result<DidChangeTextDocumentParams, _> = Self::decode(n) else { return self.bad(n) };
                let uri = p.text_document.uri;
                let Some(doc) = self.docs.get_mut(&uri) else { return };
                let mut text = doc.text.clone();
                for change in p.content_changes {
                    match change.range {
                        // Full sync is what the server asks for; a ranged change is applied anyway.
                        Some(r) => {
                            let lines = position::LineIndex::new(&text);
                            let start = lines.offset(&text, r.start);
                            let end = lines.offset(&text, r.end).max(start);
                            text.replace_range(start..end, &change.text);
                        }
                        None => text = change.text,
                    }
                }
                doc.set_text(text, p.text_document.version);
                self.publish(&uri);
            }
            notification::DidCloseTextDocument::METHOD => {
                let Ok(p): Result<DidCloseTextDocumentParams, _> = Self::decode(n) else { return self.bad(n) };
                let uri = p.text_document.uri;
                self.docs.remove(&uri);
                let params = PublishDiagnosticsParams { uri, diagnostics: Vec::new(), version: None };
                self.send(Notification::new(notification::PublishDiagnostics::METHOD.into(), params).into());
            }
            _ => {}
        }
    }

    fn decode<P: DeserializeOwned>(n: &Notification) -> Result<P, serde_json::Error> {
        serde_json::from_value(n.params.clone())
    }

    fn bad(&self, n: &Notification) {
        self.log(MessageType::WARNING, format!("opq lsp: ignored {} with invalid parameters", n.method));
    }

    fn publish(&self, uri: &Uri) {
        let Some(doc) = self.docs.get(uri) else { return };
        // A scenario that imports its model (`model prism ...`) is checked with the files
        // beside it, as `opq check` would.
        let files = uri
            .as_str()
            .strip_prefix("file://")
            .map(|p| crate::import::read_imports(&doc.text, std::path::Path::new(p)))
            .unwrap_or_default();
        let diagnostics =
            diagnostics(doc, &files).iter().map(|d| convert::diagnostic(d, uri, &doc.text, &doc.lines)).collect();
        let params = PublishDiagnosticsParams { uri: uri.clone(), diagnostics, version: Some(doc.version) };
        self.send(Notification::new(notification::PublishDiagnostics::METHOD.into(), params).into());
    }
}

/// What `opq check` reports for the base scenario, and besides, each variant's own
/// problems (prefixed with the variant's name).
fn diagnostics(doc: &Doc, files: &crate::pipeline::Files) -> Vec<diag::Diagnostic> {
    let (_, mut diags) = crate::pipeline::front_end_with(&doc.text, None, files);
    let mut seen = diags.clone();
    for v in doc.variants() {
        for mut d in crate::pipeline::front_end_with(&doc.text, Some(&v), files).1 {
            if !seen.contains(&d) {
                seen.push(d.clone());
                d.message = format!("in variant `{v}`: {}", d.message);
                diags.push(d);
            }
        }
    }
    diags
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panics_become_errors() {
        assert_eq!(guarded(|| 3), Ok(3));
        let e = guarded(|| -> i32 { panic!("boom {}", 1) });
        assert_eq!(e, Err("boom 1".to_string()));
    }

    #[test]
    fn framing_skips_garbage_and_answers_broken_requests() {
        let ok = r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#;
        let broken = r#"{"jsonrpc":"2.0","id":7,"method":5}"#;
        let input = format!(
            "Content-Length: 5\r\n\r\nnope!garbage line\r\n\r\nContent-Length: {}\r\n\r\n{broken}Content-Length: {}\r\n\r\n{ok}",
            broken.len(),
            ok.len()
        );
        let mut got = Vec::new();
        read_messages(input.as_bytes(), |m| {
            got.push(m);
            true
        });
        assert_eq!(got.len(), 2, "{got:?}");
        assert!(matches!(&got[0], Message::Request(r) if r.method == INVALID && r.id == RequestId::from(7)));
        assert!(matches!(&got[1], Message::Notification(n) if n.method == "initialized"));
    }

    #[test]
    fn variants_add_their_own_problems() {
        let src = "scenario g\ngrid 2 x 1\nstart 0\nregion A = 1\nsensor s binary covers 1\ntask F A\nsecret F A\nvariant v { without nothing }\n";
        let d = diagnostics(&Doc::new(src.to_string(), 1), &Default::default());
        assert!(d.iter().any(|d| d.message.starts_with("in variant `v`: ") && d.code == diag::Code::Variant), "{d:?}");
    }
}
