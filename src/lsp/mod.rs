//! `opq lsp`: a language server over stdio (lsp-server's message types, our own framing).
//!
//! It runs the same front end as `opq check` on every open and every change (full
//! document sync) and publishes the diagnostics, converted to UTF-16 positions; it
//! answers hover, go to definition, completion and document symbols from the name index
//! of [`crate::syntax::index`]. Only protocol goes to stdout.
//!
//! Hostile input is normal input (issue 10):
//! - the framing reader ([`read_messages`]) is ours: a `Content-Length` past
//!   [`MAX_MESSAGE`] ends the server cleanly (exit 1, with a message) instead of
//!   allocating; invalid JSON gets a `-32700` reply and the server keeps serving; after a
//!   malformed header (`abc`, `-5`, missing) or a short body it answers `-32700` and
//!   resynchronises at the next `Content-Length` header;
//! - documents are analysed on their own thread, never on the request loop, so hover and
//!   completion answer while a big document is checked; an analysis made stale by a newer
//!   version is dropped (before it starts, between variants, and when it arrives);
//!   documents past [`MAX_ANALYSED`] bytes are not analysed (one `opq::limit`
//!   diagnostic says so) and variants are checked only within [`VARIANT_BUDGET`];
//! - a panic while handling a message or analysing a document is caught: a request gets
//!   an error response, otherwise a log message, and the server keeps serving.

mod convert;
mod edits;
mod features;
pub mod position;

use crate::diag;
use features::Doc;
use lsp_server::{ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use lsp_types::{
    CompletionOptions, CompletionParams, CompletionResponse, DidChangeTextDocumentParams, DidCloseTextDocumentParams,
    DidOpenTextDocumentParams, DocumentSymbolParams, DocumentSymbolResponse, GotoDefinitionParams,
    GotoDefinitionResponse, HoverParams, HoverProviderCapability, Location, LogMessageParams, MessageType, OneOf,
    PositionEncodingKind, PublishDiagnosticsParams, ServerCapabilities, ShowMessageParams, TextDocumentSyncCapability,
    TextDocumentSyncKind, TextDocumentSyncOptions, Uri, notification, request,
};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::io::{BufRead, Read, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The largest message body the server reads (64 MiB); a larger `Content-Length` ends it.
pub const MAX_MESSAGE: u64 = 64 << 20;
/// The largest document that is analysed (8 MiB); a larger one gets one diagnostic.
pub const MAX_ANALYSED: usize = 8 << 20;
/// How long an analysis may go on checking variants after the base scenario.
pub const VARIANT_BUDGET: Duration = Duration::from_secs(5);
/// The analysis thread's stack.
const ANALYSIS_STACK: usize = 64 << 20;
/// A header line longer than this is junk, not a header.
const MAX_HEADER_LINE: usize = 64 << 10;

/// What the reader makes of the input.
#[derive(Debug)]
pub enum Incoming {
    Message(Message),
    /// A frame that is no message: answered with an error, to `id` when it is known
    /// (else to the `null` id, as JSON-RPC asks when the id cannot be read).
    Invalid {
        id: Option<RequestId>,
        code: ErrorCode,
        message: String,
    },
    /// The input cannot go on (a message too large to read): the server stops.
    Fatal(String),
}

enum Event {
    In(Incoming),
    Analysed(Analysis),
    /// The input ended.
    Closed,
}

enum Out {
    Msg(Message),
    Raw(serde_json::Value),
}

/// Runs the server until `exit`. Returns the process exit code: 0 when `shutdown` came
/// before `exit`, 1 otherwise (as the protocol asks).
pub fn run() -> i32 {
    let (events, inbox) = channel::<Event>();
    let to_loop = events.clone();
    let watch = Arc::new(BodyWatch::default());
    let reader_watch = watch.clone();
    let reader = std::thread::Builder::new().name("opq-lsp-reader".into()).spawn(move || {
        read_watched(std::io::stdin().lock(), &reader_watch, |m| to_loop.send(Event::In(m)).is_ok());
        let _ = to_loop.send(Event::Closed);
    });
    if let Err(e) = reader {
        crate::output::message(&format!("opq lsp: cannot start the reader thread: {e}\n"));
        return 1;
    }
    let (out, outbox) = channel::<Out>();
    let writer = std::thread::Builder::new().name("opq-lsp-writer".into()).spawn(move || {
        let mut stdout = std::io::stdout().lock();
        for m in outbox {
            let ok = match m {
                Out::Msg(m) => m.write(&mut stdout).is_ok(),
                Out::Raw(v) => {
                    let body = v.to_string();
                    write!(stdout, "Content-Length: {}\r\n\r\n{body}", body.len()).and_then(|()| stdout.flush()).is_ok()
                }
            };
            if !ok {
                break;
            }
        }
        let _ = stdout.flush();
    });
    let writer = match writer {
        Ok(w) => w,
        Err(e) => {
            crate::output::message(&format!("opq lsp: cannot start the writer thread: {e}\n"));
            return 1;
        }
    };
    let (jobs, job_inbox) = channel::<Job>();
    let latest: Latest = Arc::default();
    let worker_latest = latest.clone();
    let analyser = std::thread::Builder::new()
        .name("opq-lsp-analysis".into())
        .stack_size(ANALYSIS_STACK)
        .spawn(move || analyse_jobs(job_inbox, &worker_latest, |a| events.send(Event::Analysed(a)).is_ok()));
    if let Err(e) = analyser {
        crate::output::message(&format!("opq lsp: cannot start the analysis thread: {e}\n"));
        return 1;
    }
    let mut server = Server { docs: HashMap::new(), texts: HashMap::new(), out, jobs, latest, seq: 0 };
    let code = server.serve(&inbox, &watch);
    // Closing the channel ends the writer once it has written everything. The reader
    // may still wait on stdin and the analysis may still run; the process exits without them.
    drop(server);
    let _ = writer.join();
    code
}

// ------------------------------------------------------------------ framing

/// The input with bytes pushed back in front (to resynchronise inside a bad frame).
struct Frames<R> {
    input: R,
    back: Vec<u8>,
}

impl<R: BufRead> Frames<R> {
    /// The next line (with its newline), at most [`MAX_HEADER_LINE`] bytes; `None` at the end.
    fn line(&mut self) -> std::io::Result<Option<Vec<u8>>> {
        let mut line = Vec::new();
        if let Some(i) = self.back.iter().position(|&b| b == b'\n') {
            line.extend(self.back.drain(..=i));
            return Ok(Some(line));
        }
        line.append(&mut self.back);
        let limit = MAX_HEADER_LINE.saturating_sub(line.len()) as u64;
        (&mut self.input).take(limit).read_until(b'\n', &mut line)?;
        Ok((!line.is_empty()).then_some(line))
    }

    /// Exactly `n` bytes; `Err(got)` when the input ends first.
    fn body(&mut self, n: usize) -> Result<Vec<u8>, usize> {
        let mut body = Vec::new();
        if body.try_reserve_exact(n).is_err() {
            return Err(0);
        }
        let from_back = n.min(self.back.len());
        body.extend(self.back.drain(..from_back));
        let got = body.len();
        let rest = (&mut self.input).take((n - got) as u64).read_to_end(&mut body);
        if rest.is_err() || body.len() < n { Err(body.len()) } else { Ok(body) }
    }

    fn unread(&mut self, bytes: &[u8]) {
        self.back.splice(0..0, bytes.iter().copied());
    }
}

/// Where `Content-Length:` starts in `b` (ASCII case-insensitively).
fn find_header(b: &[u8]) -> Option<usize> {
    const H: &[u8] = b"content-length:";
    b.windows(H.len()).position(|w| w.eq_ignore_ascii_case(H))
}

fn parse_error(message: String) -> Incoming {
    Incoming::Invalid { id: None, code: ErrorCode::ParseError, message }
}

/// Reads Content-Length framed messages until the end of the input or `exit`, passing
/// each to `send` (which returns false when nobody listens any more). A frame that is no
/// message is passed as [`Incoming::Invalid`]; after a bad header or a body that is not
/// JSON the reader skips to the next `Content-Length` header, even one inside the bad
/// frame's bytes. A `Content-Length` past [`MAX_MESSAGE`] is [`Incoming::Fatal`].
pub fn read_messages(input: impl BufRead, send: impl FnMut(Incoming) -> bool) {
    read_watched(input, &BodyWatch::default(), send)
}

/// Since when the reader waits for the rest of a body, and of how many bytes: the
/// request loop warns when a client stalls inside a message (a wrong Content-Length).
#[derive(Default)]
struct BodyWatch(Mutex<Option<(Instant, u64)>>);

impl BodyWatch {
    fn set(&self, v: Option<(Instant, u64)>) {
        if let Ok(mut w) = self.0.lock() {
            *w = v;
        }
    }
    fn get(&self) -> Option<(Instant, u64)> {
        self.0.lock().ok().and_then(|w| *w)
    }
}

/// How long a body may stall before the request loop says so (10 s; the environment
/// variable `OPQ_LSP_STALL_SECS` changes it, for tests).
fn stall() -> Duration {
    let secs = std::env::var("OPQ_LSP_STALL_SECS").ok().and_then(|v| v.parse().ok()).unwrap_or(10);
    Duration::from_secs(secs)
}

fn read_watched(input: impl BufRead, watch: &BodyWatch, mut send: impl FnMut(Incoming) -> bool) {
    let mut frames = Frames { input, back: Vec::new() };
    // After a bad frame: drop lines until one holds a Content-Length header.
    let mut skipping = false;
    loop {
        let mut length: Option<u64> = None;
        let mut bad: Option<String> = None;
        let mut saw_header = false;
        loop {
            let raw = match frames.line() {
                Ok(Some(l)) => l,
                Ok(None) | Err(_) => return,
            };
            if let Some(p) = find_header(&raw).filter(|&p| p > 0) {
                // A header glued to the end of junk (the body of a frame without a valid length).
                if !skipping && !saw_header {
                    let junk = String::from_utf8_lossy(&raw[..p]).into_owned();
                    if !send(parse_error(format!("skipped {} bytes that are no message: {}", p, excerpt(&junk)))) {
                        return;
                    }
                }
                frames.unread(&raw[p..]);
                skipping = false;
                continue;
            }
            let text = String::from_utf8_lossy(&raw);
            let line = text.trim_end_matches(['\r', '\n']);
            if skipping {
                if find_header(&raw) != Some(0) {
                    continue;
                }
                skipping = false;
            }
            if line.is_empty() {
                if saw_header {
                    break;
                }
                continue;
            }
            saw_header = true;
            match line.split_once(':') {
                Some((name, value))
                    if !name.is_empty() && name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-') =>
                {
                    if name.eq_ignore_ascii_case("content-length") {
                        match value.trim().parse::<u64>() {
                            Ok(n) => length = Some(n),
                            Err(_) => {
                                bad = Some(format!("`Content-Length: {}` is not a byte count", excerpt(value.trim())))
                            }
                        }
                    }
                }
                _ => bad = Some(format!("`{}` is not a message header", excerpt(line))),
            }
            if bad.is_some() && !raw.ends_with(b"\n") {
                // A line too long to be a header: the rest of it is junk too.
                break;
            }
        }
        let problem = bad.or_else(|| length.is_none().then(|| "a message without a Content-Length header".to_string()));
        if let Some(p) = problem {
            skipping = true;
            if !send(parse_error(format!("{p}; skipped to the next Content-Length header"))) {
                return;
            }
            continue;
        }
        let length = length.unwrap_or(0);
        if length > MAX_MESSAGE {
            send(Incoming::Fatal(format!(
                "a message of {length} bytes (Content-Length) is larger than opq lsp reads ({MAX_MESSAGE} bytes)"
            )));
            return;
        }
        watch.set(Some((Instant::now(), length)));
        let body = frames.body(length as usize);
        watch.set(None);
        let body = match body {
            Ok(b) => b,
            Err(got) => {
                crate::output::message(&format!(
                    "opq lsp: the input ended inside a message ({got} of {length} bytes)\n"
                ));
                return;
            }
        };
        let value: serde_json::Value = match serde_json::from_slice(&body) {
            Ok(v) => v,
            Err(e) => {
                // A short body swallowed the next frame's header: read from there again.
                if let Some(p) = find_header(&body) {
                    frames.unread(&body[p..]);
                }
                if !send(parse_error(format!("the message is not JSON: {e}"))) {
                    return;
                }
                continue;
            }
        };
        let msg = match decode(value) {
            Ok(m) => Incoming::Message(m),
            Err(invalid) => invalid,
        };
        let exit =
            matches!(&msg, Incoming::Message(Message::Notification(n)) if n.method == notification::Exit::METHOD);
        if !send(msg) || exit {
            return;
        }
    }
}

/// A JSON value as a message, or why it is none.
fn decode(value: serde_json::Value) -> Result<Message, Incoming> {
    // A message with a method is a request (with an id) or a notification; decoding it
    // as such gives the right error when its fields are wrong.
    let has_method = value.get("method").is_some();
    let parsed = match (has_method, value.get("id").is_some()) {
        (true, true) => serde_json::from_value::<Request>(value.clone()).map(Message::Request),
        (true, false) => serde_json::from_value::<Notification>(value.clone()).map(Message::Notification),
        (false, _) => serde_json::from_value::<Message>(value.clone()),
    };
    parsed.map_err(|e| {
        let id = value.get("id").cloned().and_then(|id| serde_json::from_value::<RequestId>(id).ok());
        Incoming::Invalid { id, code: ErrorCode::InvalidRequest, message: format!("not a valid message: {e}") }
    })
}

/// At most 80 characters of `s`, control characters escaped, for a message.
fn excerpt(s: &str) -> String {
    let short: String = s.chars().take(80).collect();
    let more = if short.len() < s.len() { "…" } else { "" };
    format!("{}{more}", diag::escape_controls(&short))
}

// ------------------------------------------------------------------ analysis

/// The newest job's sequence number of each document.
type Latest = Arc<Mutex<HashMap<Uri, u64>>>;

enum Job {
    Analyse { uri: Uri, seq: u64, version: i32, text: String },
    Close(Uri),
}

struct Analysis {
    uri: Uri,
    seq: u64,
    version: i32,
    /// The analysed document, for hover and the like (`None` when too large).
    doc: Option<Doc>,
    diagnostics: Result<Vec<lsp_types::Diagnostic>, String>,
}

fn is_latest(latest: &Latest, uri: &Uri, seq: u64) -> bool {
    latest.lock().map(|m| m.get(uri) == Some(&seq)).unwrap_or(true)
}

/// The analysis thread: the newest job of each document, one after another.
fn analyse_jobs(inbox: Receiver<Job>, latest: &Latest, mut send: impl FnMut(Analysis) -> bool) {
    let mut docs: HashMap<Uri, Doc> = HashMap::new();
    while let Ok(first) = inbox.recv() {
        let mut batch = vec![first];
        batch.extend(inbox.try_iter());
        for job in batch {
            match job {
                Job::Close(uri) => {
                    docs.remove(&uri);
                }
                Job::Analyse { uri, seq, version, text } => {
                    if !is_latest(latest, &uri, seq) {
                        continue;
                    }
                    let stale = || !is_latest(latest, &uri, seq);
                    let result = guarded(|| analyse(&mut docs, &uri, version, text, &stale));
                    let (doc, diagnostics) = match result {
                        Ok((doc, d)) => (doc, Ok(d)),
                        Err(p) => {
                            docs.remove(&uri);
                            (None, Err(p))
                        }
                    };
                    if !send(Analysis { uri, seq, version, doc, diagnostics }) {
                        return;
                    }
                }
            }
        }
    }
}

/// The document's new state and its diagnostics, in LSP form.
fn analyse(
    docs: &mut HashMap<Uri, Doc>,
    uri: &Uri,
    version: i32,
    text: String,
    stale: &dyn Fn() -> bool,
) -> (Option<Doc>, Vec<lsp_types::Diagnostic>) {
    if text.len() > MAX_ANALYSED {
        docs.remove(uri);
        let d = diag::Diagnostic::error(
            diag::Code::Limit,
            format!("this document is {} bytes; opq lsp analyses documents of up to {MAX_ANALYSED} bytes", text.len()),
        )
        .help("split the scenario, or check it on the command line with `opq check`");
        return (None, vec![convert::diagnostic(&d, uri, "", &position::LineIndex::new(""))]);
    }
    let doc = match docs.get_mut(uri) {
        Some(d) => {
            d.set_text(text, version);
            d
        }
        None => docs.entry(uri.clone()).or_insert_with(|| Doc::new(text, version)),
    };
    // A scenario that imports its model (`model prism ...`) is checked with the files
    // beside it, as `opq check` would.
    let files = uri
        .as_str()
        .strip_prefix("file://")
        .map(|p| crate::import::read_imports(&doc.text, std::path::Path::new(p)))
        .unwrap_or_default();
    let deadline = Instant::now() + VARIANT_BUDGET;
    let (diags, unchecked) = diagnostics_within(doc, &files, &|| Instant::now() > deadline || stale());
    let mut out: Vec<lsp_types::Diagnostic> =
        diags.iter().map(|d| convert::diagnostic(d, uri, &doc.text, &doc.lines)).collect();
    if unchecked > 0 && !stale() {
        let d = diag::Diagnostic::warning(
            diag::Code::Variant,
            format!("{unchecked} variants were not checked within {} s", VARIANT_BUDGET.as_secs()),
        )
        .help("`opq check --variant NAME` checks one variant");
        out.push(convert::diagnostic(&d, uri, &doc.text, &doc.lines));
    }
    (Some(doc.clone()), out)
}

/// What `opq check` reports for the base scenario, and besides, each variant's own
/// problems (prefixed with the variant's name).
#[cfg(test)]
fn diagnostics(doc: &Doc) -> Vec<diag::Diagnostic> {
    diagnostics_within(doc, &crate::pipeline::Files::default(), &|| false).0
}

/// [`diagnostics`], checking variants only until `stop` says so; also the number of
/// variants left unchecked.
fn diagnostics_within(
    doc: &Doc,
    files: &crate::pipeline::Files,
    stop: &dyn Fn() -> bool,
) -> (Vec<diag::Diagnostic>, usize) {
    // The editor has no command line: a file without an objective or thresholds does not
    // compile as it is, which is an error, as in plain `opq check`.
    let none = crate::pipeline::Supplied::NONE;
    let (_, mut diags) = crate::pipeline::front_end_for(&doc.text, None, files, none);
    let mut seen = diags.clone();
    let variants = doc.variants();
    for (i, v) in variants.iter().enumerate() {
        if stop() {
            return (diags, variants.len() - i);
        }
        for mut d in crate::pipeline::front_end_for(&doc.text, Some(v), files, none).1 {
            if !seen.contains(&d) {
                seen.push(d.clone());
                d.message = format!("in variant `{v}`: {}", d.message);
                diags.push(d);
            }
        }
    }
    (diags, 0)
}

/// What the server does with a document, without the protocol: analyse `texts` as
/// successive versions, then ask hover, definition, completion and the outline at each
/// `(line, UTF-16 character)` of the last one. For the fuzz harness (`examples/fuzz.rs`).
#[doc(hidden)]
pub fn exercise(texts: &[&str], positions: &[(u32, u32)]) {
    let uri: Uri = "file:///fuzz.opq".parse().expect("a valid URI");
    let mut docs = HashMap::new();
    let mut last = None;
    for (v, t) in texts.iter().enumerate() {
        last = analyse(&mut docs, &uri, v as i32, t.to_string(), &|| false).0;
    }
    let Some(doc) = last else { return };
    for &(line, character) in positions {
        let p = lsp_types::Position::new(line, character);
        let _ = doc.hover(p);
        let _ = doc.definition(p);
    }
    let _ = doc.completion();
    let _ = doc.symbols();
}

// ------------------------------------------------------------------ the request loop

fn capabilities() -> ServerCapabilities {
    let mut c = ServerCapabilities {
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
    };
    edits::capabilities(&mut c);
    c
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

struct Server {
    /// The last analysed state of each open document: what hover and the like read.
    docs: HashMap<Uri, Doc>,
    /// The current text and version of each open document.
    texts: HashMap<Uri, (String, i32)>,
    out: Sender<Out>,
    jobs: Sender<Job>,
    latest: Latest,
    seq: u64,
}

impl Server {
    /// The handshake, then messages until `exit`; the exit code: 0 when `shutdown` came
    /// first, 1 otherwise (also when the input ends or cannot go on).
    fn serve(&mut self, inbox: &Receiver<Event>, watch: &BodyWatch) -> i32 {
        let mut initialized = false;
        let mut shutdown = false;
        let mut warned: Option<Instant> = None;
        let stall = stall();
        loop {
            let event = match inbox.recv_timeout(Duration::from_secs(1)) {
                Ok(e) => e,
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return 1,
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    // Never wait silently inside a message whose bytes do not come.
                    if let Some((since, length)) = watch.get()
                        && since.elapsed() > stall
                        && warned != Some(since)
                    {
                        warned = Some(since);
                        self.log(
                            MessageType::WARNING,
                            format!(
                                "opq lsp: still waiting after {} s for the rest of a message of {length} bytes \
                                 (its Content-Length); the client may have sent a wrong length",
                                stall.as_secs()
                            ),
                        );
                    }
                    continue;
                }
            };
            let msg = match event {
                Event::Closed => return 1,
                Event::Analysed(a) => {
                    self.analysed(a);
                    continue;
                }
                Event::In(Incoming::Fatal(m)) => {
                    self.show(MessageType::ERROR, format!("opq lsp: {m}; the server stops"));
                    return 1;
                }
                Event::In(Incoming::Invalid { id, code, message }) => {
                    crate::output::message(&format!("opq lsp: {message}\n"));
                    self.send_error(id, code, message);
                    continue;
                }
                Event::In(Incoming::Message(m)) => m,
            };
            match msg {
                Message::Request(req) => {
                    let resp = if req.method == request::Initialize::METHOD {
                        if initialized {
                            error(&req, ErrorCode::InvalidRequest, "the server is initialized already".into())
                        } else {
                            initialized = true;
                            crate::import::allow_editor_dirs(&req.params);
                            let result = serde_json::json!({
                                "capabilities": capabilities(),
                                "serverInfo": { "name": "opq", "version": env!("CARGO_PKG_VERSION") },
                            });
                            Response::new_ok(req.id.clone(), result)
                        }
                    } else if !initialized {
                        error(&req, ErrorCode::ServerNotInitialized, "the server is not initialized yet".into())
                    } else if req.method == request::Shutdown::METHOD {
                        shutdown = true;
                        Response::new_ok(req.id.clone(), ())
                    } else if shutdown {
                        error(&req, ErrorCode::InvalidRequest, "the server is shutting down".into())
                    } else {
                        match guarded(|| self.request(&req)) {
                            Ok(r) => r,
                            Err(p) => {
                                error(&req, ErrorCode::InternalError, format!("opq lsp failed on {}: {p}", req.method))
                            }
                        }
                    };
                    self.send(resp.into());
                }
                Message::Notification(n) => {
                    if n.method == notification::Exit::METHOD {
                        return if shutdown { 0 } else { 1 };
                    }
                    // Before `initialize` the protocol drops notifications.
                    if !initialized {
                        continue;
                    }
                    if let Err(p) = guarded(|| self.notification(&n)) {
                        self.log(MessageType::ERROR, format!("opq lsp failed on {}: {p}", n.method));
                    }
                }
                Message::Response(_) => {}
            }
        }
    }

    fn send(&self, m: Message) {
        // Fails only when the writer has stopped (stdout closed); then nobody listens.
        let _ = self.out.send(Out::Msg(m));
    }

    /// An error response; to the `null` id when the request's id could not be read.
    fn send_error(&self, id: Option<RequestId>, code: ErrorCode, message: String) {
        match id {
            Some(id) => self.send(Response::new_err(id, code as i32, message).into()),
            None => {
                let v = serde_json::json!({
                    "jsonrpc": "2.0", "id": null, "error": { "code": code as i32, "message": message },
                });
                let _ = self.out.send(Out::Raw(v));
            }
        }
    }

    fn log(&self, typ: MessageType, message: String) {
        crate::output::message(&format!("{message}\n"));
        let params = LogMessageParams { typ, message };
        self.send(Notification::new(notification::LogMessage::METHOD.into(), params).into());
    }

    fn show(&self, typ: MessageType, message: String) {
        crate::output::message(&format!("{message}\n"));
        let params = ShowMessageParams { typ, message };
        self.send(Notification::new(notification::ShowMessage::METHOD.into(), params).into());
    }

    fn request(&mut self, req: &Request) -> Response {
        if let Some(r) = edits::request(&self.docs, req) {
            return r;
        }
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
                self.texts.insert(d.uri.clone(), (d.text, d.version));
                self.schedule(&d.uri);
            }
            notification::DidChangeTextDocument::METHOD => {
                let Ok(p): Result<DidChangeTextDocumentParams, _> = Self::decode(n) else { return self.bad(n) };
                let uri = p.text_document.uri;
                let Some((text, version)) = self.texts.get_mut(&uri) else { return };
                for change in p.content_changes {
                    match change.range {
                        // Full sync is what the server asks for; a ranged change is applied anyway.
                        Some(r) => {
                            let lines = position::LineIndex::new(text);
                            let start = lines.offset(text, r.start);
                            let end = lines.offset(text, r.end).max(start);
                            text.replace_range(start..end, &change.text);
                        }
                        None => *text = change.text,
                    }
                }
                *version = p.text_document.version;
                self.schedule(&uri);
            }
            notification::DidCloseTextDocument::METHOD => {
                let Ok(p): Result<DidCloseTextDocumentParams, _> = Self::decode(n) else { return self.bad(n) };
                let uri = p.text_document.uri;
                self.texts.remove(&uri);
                self.docs.remove(&uri);
                if let Ok(mut l) = self.latest.lock() {
                    l.remove(&uri);
                }
                let _ = self.jobs.send(Job::Close(uri.clone()));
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

    /// Hands the document's current text to the analysis thread; older jobs of it go stale.
    fn schedule(&mut self, uri: &Uri) {
        let Some((text, version)) = self.texts.get(uri) else { return };
        self.seq += 1;
        if let Ok(mut l) = self.latest.lock() {
            l.insert(uri.clone(), self.seq);
        }
        let job = Job::Analyse { uri: uri.clone(), seq: self.seq, version: *version, text: text.clone() };
        if self.jobs.send(job).is_err() {
            self.log(MessageType::ERROR, "opq lsp: the analysis thread has stopped".into());
        }
    }

    /// Takes an analysis unless a newer version of its document (or its closing) made it stale.
    fn analysed(&mut self, a: Analysis) {
        if !is_latest(&self.latest, &a.uri, a.seq) || !self.texts.contains_key(&a.uri) {
            return;
        }
        match a.doc {
            Some(d) => {
                self.docs.insert(a.uri.clone(), d);
            }
            None => {
                self.docs.remove(&a.uri);
            }
        }
        match a.diagnostics {
            Ok(diagnostics) => {
                let params = PublishDiagnosticsParams { uri: a.uri, diagnostics, version: Some(a.version) };
                self.send(Notification::new(notification::PublishDiagnostics::METHOD.into(), params).into());
            }
            Err(p) => self.log(MessageType::ERROR, format!("opq lsp failed analysing {}: {p}", a.uri.as_str())),
        }
    }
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

    fn read_all(input: &[u8]) -> Vec<Incoming> {
        let mut got = Vec::new();
        read_messages(input, |m| {
            got.push(m);
            true
        });
        got
    }

    fn frame(body: &str) -> String {
        format!("Content-Length: {}\r\n\r\n{body}", body.len())
    }

    const OK: &str = r#"{"jsonrpc":"2.0","method":"initialized","params":{}}"#;

    fn is_ok(m: &Incoming) -> bool {
        matches!(m, Incoming::Message(Message::Notification(n)) if n.method == "initialized")
    }

    fn is_parse_error(m: &Incoming) -> bool {
        matches!(m, Incoming::Invalid { id: None, code: ErrorCode::ParseError, .. })
    }

    #[test]
    fn framing_answers_garbage_and_broken_requests_and_goes_on() {
        let broken = r#"{"jsonrpc":"2.0","id":7,"method":5}"#;
        let input = format!("Content-Length: 5\r\n\r\nnope!garbage line\r\n\r\n{}{}", frame(broken), frame(OK));
        let got = read_all(input.as_bytes());
        assert_eq!(got.len(), 4, "{got:?}");
        assert!(is_parse_error(&got[0]), "{got:?}");
        assert!(is_parse_error(&got[1]), "{got:?}");
        assert!(
            matches!(&got[2], Incoming::Invalid { id: Some(id), code: ErrorCode::InvalidRequest, .. } if *id == RequestId::from(7))
        );
        assert!(is_ok(&got[3]));
    }

    #[test]
    fn malformed_headers_are_answered_and_the_next_message_is_read() {
        for header in ["Content-Length: abc", "Content-Length: -5", "Content-Type: x", "abc", "Content-Length: "] {
            let input = format!("{header}\r\n\r\n{OK}{}", frame(OK));
            let got = read_all(input.as_bytes());
            assert_eq!(got.len(), 2, "{header}: {got:?}");
            assert!(is_parse_error(&got[0]) && is_ok(&got[1]), "{header}: {got:?}");
        }
        // A short body swallows the next header: a parse error, then the message after it.
        let input = format!("Content-Length: 60\r\n\r\n{{\"jsonrpc\"{}{}", frame(OK), frame(OK));
        let got = read_all(input.as_bytes());
        assert!(is_parse_error(&got[0]) && got[1..].iter().any(is_ok), "{got:?}");
        // A short body at the end of the input ends the reader.
        let got = read_all(b"Content-Length: 100\r\n\r\n{\"a\":");
        assert!(got.is_empty(), "{got:?}");
    }

    #[test]
    fn huge_lengths_stop_the_reader_without_allocating() {
        let got = read_all(b"Content-Length: 99999999999999\r\n\r\n{}");
        assert!(matches!(got.as_slice(), [Incoming::Fatal(m)] if m.contains("99999999999999")), "{got:?}");
    }

    #[test]
    fn invalid_json_is_a_parse_error() {
        let input = format!("{}{}", frame("{not json"), frame(OK));
        let got = read_all(input.as_bytes());
        assert!(is_parse_error(&got[0]) && is_ok(&got[1]), "{got:?}");
    }

    #[test]
    fn a_missing_objective_or_threshold_is_an_error_in_the_editor() {
        let base = "scenario s\nstates a b\nactions go\ninitial a\ntransitions {\n a go -> b\n b go -> b\n}\nobserve { a | b }\ntask F b\nsecret F a\n";
        let codes = |text: &str| -> Vec<diag::Code> {
            diagnostics(&Doc::new(text.to_string(), 1)).iter().map(|d| d.code).collect()
        };
        assert_eq!(codes(base), [diag::Code::Objective, diag::Code::Threshold]);
        assert_eq!(codes(&format!("{base}objective opacity\nthresholds 0.5\n")), []);
    }

    #[test]
    fn variants_add_their_own_problems() {
        let src = "scenario g\ngrid 2 x 1\nstart 0\nregion A = 1\nsensor s binary covers 1\ntask F A\nsecret F A\nvariant v { without nothing }\n";
        let d = diagnostics(&Doc::new(src.to_string(), 1));
        assert!(d.iter().any(|d| d.message.starts_with("in variant `v`: ") && d.code == diag::Code::Variant), "{d:?}");
    }

    #[test]
    fn stale_analyses_are_dropped() {
        let (jobs, inbox) = channel();
        let latest: Latest = Arc::default();
        let uri: Uri = "file:///x.opq".parse().unwrap();
        latest.lock().unwrap().insert(uri.clone(), 2);
        let text = "scenario a\n".to_string();
        jobs.send(Job::Analyse { uri: uri.clone(), seq: 1, version: 1, text: text.clone() }).unwrap();
        jobs.send(Job::Analyse { uri: uri.clone(), seq: 2, version: 2, text }).unwrap();
        drop(jobs);
        let mut got = Vec::new();
        analyse_jobs(inbox, &latest, |a| {
            got.push((a.seq, a.version));
            true
        });
        assert_eq!(got, vec![(2, 2)]);
    }
}
