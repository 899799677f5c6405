//! `opq lsp`: a language server over stdio (lsp-server's message types, our own framing).
//!
//! It runs the same front end as `opq check` on every open and every change and
//! publishes the diagnostics, converted to UTF-16 positions; it answers hover, go to
//! definition, completion and document symbols from the name index of
//! [`crate::syntax::index`], and the features of [`edits`] (formatting, references,
//! rename, semantic tokens, inlay hints, quick fixes) on the current text. Only protocol
//! goes to stdout.
//!
//! Hostile input is normal input:
//! - the framing reader ([`read_messages`]) is ours: a `Content-Length` past
//!   [`MAX_MESSAGE`] ends the server cleanly (exit 1, with a message) instead of
//!   allocating; invalid JSON gets a `-32700` reply and the server keeps serving; after a
//!   malformed header (`abc`, `-5`, missing) or a short body it answers `-32700` and
//!   resynchronises at the next `Content-Length` header;
//! - changes are incremental: the request loop applies a ranged change to the document's
//!   chunked [`text::Text`] in about the change's size; a document that grows past
//!   [`MAX_DOCUMENT`] bytes is no longer followed (one `opq::limit` diagnostic says so)
//!   until it is sent whole again;
//! - documents are analysed on their own thread, never on the request loop, so hover and
//!   completion answer while a big document is checked; the analysis thread takes a
//!   changed document's newest state when it is free, so a burst of changes is analysed
//!   once, and an analysis made stale by a newer state is dropped (between variants, and
//!   when it arrives); documents past [`MAX_ANALYSED`] bytes are not analysed (one
//!   `opq::limit` diagnostic says so) and variants are checked only within
//!   [`VARIANT_BUDGET`];
//! - the requests of [`edits`], which parse the text and some check it, run on a request
//!   thread of their own; `$/cancelRequest` answers a request that has not finished with
//!   `RequestCancelled` (-32800);
//! - a panic while handling a message or analysing a document is caught: a request gets
//!   an error response, otherwise a log message, and the server keeps serving.

mod convert;
mod edits;
mod features;
pub mod position;
mod text;

use crate::diag;
use features::Doc;
use lsp_server::{ErrorCode, Message, Notification, Request, RequestId, Response};
use lsp_types::notification::Notification as _;
use lsp_types::request::Request as _;
use lsp_types::{
    CancelParams, CompletionOptions, CompletionParams, CompletionResponse, DidChangeTextDocumentParams,
    DidCloseTextDocumentParams, DidOpenTextDocumentParams, DocumentSymbolParams, DocumentSymbolResponse,
    GotoDefinitionParams, GotoDefinitionResponse, HoverParams, HoverProviderCapability, Location, LogMessageParams,
    MessageType, NumberOrString, OneOf, PositionEncodingKind, PublishDiagnosticsParams, ServerCapabilities,
    ShowMessageParams, TextDocumentSyncCapability, TextDocumentSyncKind, TextDocumentSyncOptions, Uri, notification,
    request,
};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::collections::HashMap;
use std::io::{BufRead, Read, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use text::Text;

/// The largest message body the server reads (64 MiB); a larger `Content-Length` ends it.
pub const MAX_MESSAGE: u64 = 64 << 20;
/// The largest document that is analysed (8 MiB); a larger one gets one diagnostic.
pub const MAX_ANALYSED: usize = 8 << 20;
/// The largest document the server follows (64 MiB, the largest message): a change that
/// makes it larger drops its text (one diagnostic says so) until it is sent whole again.
pub const MAX_DOCUMENT: usize = MAX_MESSAGE as usize;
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
    /// The server has stopped: the writer writes nothing more.
    End,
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
                Out::End => false,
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
    let texts: Arc<Texts> = Arc::default();
    let analyser_texts = texts.clone();
    let analyser = std::thread::Builder::new()
        .name("opq-lsp-analysis".into())
        .stack_size(ANALYSIS_STACK)
        .spawn(move || analyse_jobs(&analyser_texts, |a| events.send(Event::Analysed(a)).is_ok()));
    if let Err(e) = analyser {
        crate::output::message(&format!("opq lsp: cannot start the analysis thread: {e}\n"));
        return 1;
    }
    let (work, work_inbox) = channel::<Work>();
    let inflight: Arc<Inflight> = Arc::default();
    let (worker_texts, worker_inflight, worker_out) = (texts.clone(), inflight.clone(), out.clone());
    let worker = std::thread::Builder::new()
        .name("opq-lsp-requests".into())
        .stack_size(ANALYSIS_STACK)
        .spawn(move || serve_requests(work_inbox, &worker_texts, &worker_inflight, &worker_out));
    if let Err(e) = worker {
        crate::output::message(&format!("opq lsp: cannot start the request thread: {e}\n"));
        return 1;
    }
    let mut server = Server { docs: HashMap::new(), texts, out, work, inflight, seq: 0 };
    let code = server.serve(&inbox, &watch);
    // The writer ends once it has written everything the request loop sent. The reader
    // may still wait on stdin, and the analysis and the request thread may still run; the
    // process exits without them.
    server.texts.close();
    let _ = server.out.send(Out::End);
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

/// The open documents' texts. The request loop applies the changes; the analysis thread
/// takes the newest text of a changed document when it is free (so a burst of changes is
/// analysed once, and no queue of copies builds up); the request thread reads the current
/// text of the document a request is about.
#[derive(Default)]
struct Texts {
    state: Mutex<TextState>,
    /// Wakes the analysis thread: a document changed, or the server stops.
    changed: Condvar,
}

#[derive(Default)]
struct TextState {
    docs: HashMap<Uri, Open>,
    /// The server stops: the analysis thread ends.
    closed: bool,
}

struct Open {
    /// `None` once a change made the document larger than [`MAX_DOCUMENT`].
    text: Option<Text>,
    version: i32,
    /// Unique to each state of the document: an analysis of an older one is stale.
    seq: u64,
    /// The `seq` the analysis thread took last.
    taken: u64,
}

impl Texts {
    fn lock(&self) -> MutexGuard<'_, TextState> {
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }

    fn is_latest(&self, uri: &Uri, seq: u64) -> bool {
        self.lock().docs.get(uri).is_some_and(|o| o.seq == seq)
    }

    /// Ends the analysis thread (once it has finished its analysis).
    fn close(&self) {
        self.lock().closed = true;
        self.changed.notify_all();
    }
}

/// What the analysis thread analyses: the text, or why it is not analysed.
enum Body {
    Text(String),
    /// Larger than [`MAX_ANALYSED`] (this many bytes).
    TooLarge(usize),
    /// Grown past [`MAX_DOCUMENT`]; its text is no longer kept.
    Dropped,
    /// A copy of this many bytes could not be allocated.
    NoMemory(usize),
}

struct Job {
    uri: Uri,
    seq: u64,
    version: i32,
    body: Body,
}

struct Analysis {
    uri: Uri,
    seq: u64,
    version: i32,
    /// The analysed document, for hover and the like (`None` when too large).
    doc: Option<Arc<Doc>>,
    diagnostics: Result<Vec<lsp_types::Diagnostic>, String>,
}

/// The next document to analyse, in its newest state; `None` once the server stops.
/// Forgets the analysed documents that were closed.
// A `Uri` holds a `Cell` (for decoding in place), which its hash and equality do not read.
#[allow(clippy::mutable_key_type)]
fn next_job(texts: &Texts, docs: &mut HashMap<Uri, Arc<Doc>>) -> Option<Job> {
    let mut st = texts.lock();
    loop {
        if st.closed {
            return None;
        }
        docs.retain(|u, _| st.docs.contains_key(u));
        if let Some((uri, open)) = st.docs.iter_mut().find(|(_, o)| o.seq > o.taken) {
            open.taken = open.seq;
            let body = match &open.text {
                None => Body::Dropped,
                Some(t) if t.len() > MAX_ANALYSED => Body::TooLarge(t.len()),
                Some(t) => t.contents().map_or(Body::NoMemory(t.len()), Body::Text),
            };
            return Some(Job { uri: uri.clone(), seq: open.seq, version: open.version, body });
        }
        st = texts.changed.wait(st).unwrap_or_else(|e| e.into_inner());
    }
}

/// The analysis thread: the newest state of each changed document, one after another.
// A `Uri` holds a `Cell` (for decoding in place), which its hash and equality do not read.
#[allow(clippy::mutable_key_type)]
fn analyse_jobs(texts: &Texts, mut send: impl FnMut(Analysis) -> bool) {
    let mut docs: HashMap<Uri, Arc<Doc>> = HashMap::new();
    while let Some(Job { uri, seq, version, body }) = next_job(texts, &mut docs) {
        let stale = || !texts.is_latest(&uri, seq);
        let result = guarded(|| analyse(&mut docs, &uri, body, &stale));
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

/// The document's new state and its diagnostics, in LSP form.
// A `Uri` holds a `Cell` (for decoding in place), which its hash and equality do not read.
#[allow(clippy::mutable_key_type)]
fn analyse(
    docs: &mut HashMap<Uri, Arc<Doc>>,
    uri: &Uri,
    body: Body,
    stale: &dyn Fn() -> bool,
) -> (Option<Arc<Doc>>, Vec<lsp_types::Diagnostic>) {
    let refused = |message: String| {
        let d = diag::Diagnostic::error(diag::Code::Limit, message)
            .help("split the scenario, or check it on the command line with `opq check`");
        convert::diagnostic(&d, uri, "", &position::LineIndex::new(""))
    };
    let text = match body {
        Body::Text(t) => t,
        Body::TooLarge(len) => {
            docs.remove(uri);
            let m = format!("this document is {len} bytes; opq lsp analyses documents of up to {MAX_ANALYSED} bytes");
            return (None, vec![refused(m)]);
        }
        Body::Dropped => {
            docs.remove(uri);
            let m = format!(
                "this document grew past {MAX_DOCUMENT} bytes; opq lsp no longer follows it (until it is reopened or \
                 sent whole)"
            );
            return (None, vec![refused(m)]);
        }
        Body::NoMemory(len) => {
            docs.remove(uri);
            return (None, vec![refused(format!("there is no memory for a copy of this document ({len} bytes)"))]);
        }
    };
    let doc = Arc::new(Doc::next(docs.get(uri).map(|d| &**d), text));
    docs.insert(uri.clone(), doc.clone());
    // A scenario that imports its model (`model prism ...`) is checked with the files
    // beside it, as `opq check` would.
    let scenario = match uri.as_str().strip_prefix("file://") {
        Some(p) => crate::api::Scenario::from_source_at(doc.text.as_str(), p),
        None => crate::api::Scenario::from_source(doc.text.as_str(), uri.as_str()),
    };
    let deadline = Instant::now() + VARIANT_BUDGET;
    let (diags, unchecked) = scenario.diagnostics(&|| Instant::now() > deadline || stale());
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
    (Some(doc), out)
}

/// What `opq check` reports for the base scenario, and besides, each variant's own
/// problems (prefixed with the variant's name).
#[cfg(test)]
fn diagnostics(doc: &Doc) -> Vec<diag::Diagnostic> {
    crate::api::Scenario::from_source(doc.text.as_str(), "test.opq").diagnostics(&|| false).0
}

/// What the server does with a document, without the protocol: analyse `texts` as
/// successive versions, then ask hover, definition, completion and the outline at each
/// `(line, UTF-16 character)` of the last one. For the fuzz harness (`fuzz/fuzz.rs`).
#[doc(hidden)]
// A `Uri` holds a `Cell` (for decoding in place), which its hash and equality do not read.
#[allow(clippy::mutable_key_type)]
pub fn exercise(texts: &[&str], positions: &[(u32, u32)]) {
    let uri: Uri = "file:///fuzz.opq".parse().expect("a valid URI");
    let mut docs = HashMap::new();
    let mut last = None;
    for t in texts {
        last = analyse(&mut docs, &uri, Body::Text(t.to_string()), &|| false).0;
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

/// A ranged change for [`exercise_changes`]: `((start line, start character), (end line,
/// end character), text)`.
#[doc(hidden)]
pub type Change<'a> = ((u32, u32), (u32, u32), &'a str);

/// Ranged changes as the server applies them, against the same changes applied plainly
/// (a line index of the whole text, then a replacement): panics when the texts differ.
/// Positions are UTF-16, out of range or inside a character as they come. For the fuzz
/// harness.
#[doc(hidden)]
pub fn exercise_changes(text: &str, changes: &[Change]) {
    let mut plain = text.to_string();
    let mut t = Text::new(text);
    for (i, &((l0, c0), (l1, c1), with)) in changes.iter().enumerate() {
        let (start, end) = (lsp_types::Position::new(l0, c0), lsp_types::Position::new(l1, c1));
        let lines = position::LineIndex::new(&plain);
        let a = lines.offset(&plain, start);
        let b = lines.offset(&plain, end).max(a);
        plain.replace_range(a..b, with);
        let a = t.offset(start);
        let b = t.offset(end).max(a);
        t.replace(a..b, with);
        assert_eq!(t.len(), plain.len(), "after change {i} of {changes:?}");
    }
    assert!(t.contents().as_deref() == Some(plain.as_str()), "the changed texts differ after {changes:?}");
}

// ------------------------------------------------------------------ the request loop

fn capabilities() -> ServerCapabilities {
    let mut c = ServerCapabilities {
        position_encoding: Some(PositionEncodingKind::UTF16),
        text_document_sync: Some(TextDocumentSyncCapability::Options(TextDocumentSyncOptions {
            open_close: Some(true),
            change: Some(TextDocumentSyncKind::INCREMENTAL),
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

/// The `$/cancelRequest` answer.
fn cancelled(req: &Request) -> Response {
    error(req, ErrorCode::RequestCanceled, format!("{} was cancelled", req.method))
}

/// The requests handed to the request thread and not answered yet, and whether each was
/// cancelled.
#[derive(Default)]
struct Inflight(Mutex<HashMap<RequestId, bool>>);

impl Inflight {
    fn lock(&self) -> MutexGuard<'_, HashMap<RequestId, bool>> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }
    fn start(&self, id: &RequestId) {
        self.lock().insert(id.clone(), false);
    }
    /// Marks a request cancelled; a request that is not in flight is already answered.
    fn cancel(&self, id: &RequestId) {
        if let Some(c) = self.lock().get_mut(id) {
            *c = true;
        }
    }
    fn is_cancelled(&self, id: &RequestId) -> bool {
        self.lock().get(id).copied().unwrap_or(false)
    }
    fn done(&self, id: &RequestId) {
        self.lock().remove(id);
    }
}

/// A request for the request thread, with the last analysis of its document (when it is
/// of the document's current state, the request needs no copy of the text).
struct Work {
    req: Request,
    analysed: Option<(Uri, u64, Arc<Doc>)>,
}

/// The request thread: the requests whose answers take long (they parse the document,
/// some check it), in order, each on the current text of its document. A request
/// cancelled before or while it runs is answered with `RequestCancelled`.
fn serve_requests(inbox: Receiver<Work>, texts: &Texts, inflight: &Inflight, out: &Sender<Out>) {
    for Work { req, analysed } in inbox {
        let is_cancelled = || inflight.is_cancelled(&req.id);
        let resp = if is_cancelled() {
            None
        } else {
            let docs = |uri: &Uri| current(texts, uri, analysed.as_ref());
            Some(match guarded(|| edits::request(&docs, &req, &is_cancelled)) {
                Ok(Some(r)) => r,
                Ok(None) => {
                    error(&req, ErrorCode::MethodNotFound, format!("opq lsp does not support `{}`", req.method))
                }
                Err(p) => error(&req, ErrorCode::InternalError, format!("opq lsp failed on {}: {p}", req.method)),
            })
        };
        let resp = resp.filter(|_| !is_cancelled()).unwrap_or_else(|| cancelled(&req));
        inflight.done(&req.id);
        if out.send(Out::Msg(resp.into())).is_err() {
            return;
        }
    }
}

/// The current state of an open document: its last analysis when that is of the current
/// text, else the current text (without an index). `None` when the document is not open
/// or is larger than [`MAX_ANALYSED`].
fn current(texts: &Texts, uri: &Uri, analysed: Option<&(Uri, u64, Arc<Doc>)>) -> Option<Arc<Doc>> {
    let st = texts.lock();
    let open = st.docs.get(uri)?;
    if let Some((u, seq, doc)) = analysed
        && u == uri
        && *seq == open.seq
    {
        return Some(doc.clone());
    }
    let text = open.text.as_ref().filter(|t| t.len() <= MAX_ANALYSED)?.contents()?;
    drop(st);
    Some(Arc::new(Doc::plain(text)))
}

/// The document a request is about (`params.textDocument.uri`).
fn request_uri(req: &Request) -> Option<Uri> {
    req.params.get("textDocument")?.get("uri")?.as_str()?.parse().ok()
}

struct Server {
    /// The last analysed state of each open document (and its `seq`): what hover and the
    /// like read.
    docs: HashMap<Uri, (u64, Arc<Doc>)>,
    /// The current text and version of each open document.
    texts: Arc<Texts>,
    out: Sender<Out>,
    work: Sender<Work>,
    inflight: Arc<Inflight>,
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
                    } else if edits::handles(&req.method) {
                        self.hand_off(req);
                        continue;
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

    /// Passes a request to the request thread.
    fn hand_off(&mut self, req: Request) {
        let analysed = request_uri(&req).and_then(|u| self.docs.get(&u).map(|(seq, d)| (u, *seq, d.clone())));
        self.inflight.start(&req.id);
        let id = req.id.clone();
        if let Err(e) = self.work.send(Work { req, analysed }) {
            self.inflight.done(&id);
            let req = e.0.req;
            self.send(error(&req, ErrorCode::InternalError, "opq lsp: the request thread has stopped".into()).into());
        }
    }

    /// The last analysis of a document.
    fn doc(&self, uri: &Uri) -> Option<&Doc> {
        self.docs.get(uri).map(|(_, d)| &**d)
    }

    fn request(&mut self, req: &Request) -> Response {
        match req.method.as_str() {
            request::HoverRequest::METHOD => self.reply(req, |s, p: HoverParams| {
                let at = p.text_document_position_params;
                s.doc(&at.text_document.uri).and_then(|d| d.hover(at.position))
            }),
            request::GotoDefinition::METHOD => self.reply(req, |s, p: GotoDefinitionParams| {
                let at = p.text_document_position_params;
                let uri = at.text_document.uri;
                let range = s.doc(&uri).and_then(|d| d.definition(at.position))?;
                Some(GotoDefinitionResponse::Scalar(Location { uri, range }))
            }),
            request::Completion::METHOD => self.reply(req, |s, p: CompletionParams| {
                let doc = s.doc(&p.text_document_position.text_document.uri)?;
                Some(CompletionResponse::Array(doc.completion()))
            }),
            request::DocumentSymbolRequest::METHOD => self.reply(req, |s, p: DocumentSymbolParams| {
                let doc = s.doc(&p.text_document.uri)?;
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
                let text = Some(Text::new(&d.text));
                self.seq += 1;
                let open = Open { text, version: d.version, seq: self.seq, taken: 0 };
                self.texts.lock().docs.insert(d.uri, open);
                self.texts.changed.notify_all();
            }
            notification::DidChangeTextDocument::METHOD => {
                let Ok(p): Result<DidChangeTextDocumentParams, _> = Self::decode(n) else { return self.bad(n) };
                let mut st = self.texts.lock();
                let Some(open) = st.docs.get_mut(&p.text_document.uri) else { return };
                for change in p.content_changes {
                    match change.range {
                        Some(r) => {
                            let Some(text) = open.text.as_mut() else { continue };
                            let start = text.offset(r.start);
                            let end = text.offset(r.end).max(start);
                            if text.len() - (end - start) + change.text.len() > MAX_DOCUMENT {
                                open.text = None;
                            } else {
                                text.replace(start..end, &change.text);
                            }
                        }
                        None => open.text = (change.text.len() <= MAX_DOCUMENT).then(|| Text::new(&change.text)),
                    }
                }
                open.version = p.text_document.version;
                self.seq += 1;
                open.seq = self.seq;
                drop(st);
                self.texts.changed.notify_all();
            }
            notification::DidCloseTextDocument::METHOD => {
                let Ok(p): Result<DidCloseTextDocumentParams, _> = Self::decode(n) else { return self.bad(n) };
                let uri = p.text_document.uri;
                self.texts.lock().docs.remove(&uri);
                self.docs.remove(&uri);
                let params = PublishDiagnosticsParams { uri, diagnostics: Vec::new(), version: None };
                self.send(Notification::new(notification::PublishDiagnostics::METHOD.into(), params).into());
            }
            notification::Cancel::METHOD => {
                let Ok(p): Result<CancelParams, _> = Self::decode(n) else { return self.bad(n) };
                let id = match p.id {
                    NumberOrString::Number(n) => RequestId::from(n),
                    NumberOrString::String(s) => RequestId::from(s),
                };
                self.inflight.cancel(&id);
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

    /// Takes an analysis unless a newer version of its document (or its closing) made it stale.
    fn analysed(&mut self, a: Analysis) {
        if !self.texts.is_latest(&a.uri, a.seq) {
            return;
        }
        match a.doc {
            Some(d) => {
                self.docs.insert(a.uri.clone(), (a.seq, d));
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
            diagnostics(&Doc::new(text.to_string())).iter().map(|d| d.code).collect()
        };
        assert_eq!(codes(base), [diag::Code::Objective, diag::Code::Threshold]);
        assert_eq!(codes(&format!("{base}objective opacity\nthresholds 0.5\n")), []);
    }

    #[test]
    fn variants_add_their_own_problems() {
        let src = "scenario g\ngrid 2 x 1\nstart 0\nregion A = 1\nsensor s binary covers 1\ntask F A\nsecret F A\nvariant v { without nothing }\n";
        let d = diagnostics(&Doc::new(src.to_string()));
        assert!(d.iter().any(|d| d.message.starts_with("in variant `v`: ") && d.code == diag::Code::Variant), "{d:?}");
    }

    #[test]
    fn a_burst_of_changes_is_analysed_once_in_its_newest_state() {
        let texts = Texts::default();
        let uri: Uri = "file:///x.opq".parse().unwrap();
        let mut open = Open { text: Some(Text::new("scenario a\n")), version: 1, seq: 1, taken: 0 };
        for v in 2..=5 {
            let t = open.text.as_mut().unwrap();
            t.replace(t.len()..t.len(), "// more\n");
            (open.version, open.seq) = (v, v as u64);
        }
        texts.lock().docs.insert(uri.clone(), open);
        let mut got = Vec::new();
        analyse_jobs(&texts, |a| {
            got.push((a.seq, a.version, a.doc.map(|d| d.text.clone())));
            texts.close();
            true
        });
        assert_eq!(got, vec![(5, 5, Some(format!("scenario a\n{}", "// more\n".repeat(4))))]);
    }
}
