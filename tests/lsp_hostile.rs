//! `opq lsp` against hostile input (issue 10, item 6): the built binary, spoken to over
//! raw bytes. Every wait has a deadline, so a server that hangs fails the test.

#[path = "support/lsp_frames.rs"]
mod lsp_frames;

use serde_json::{Value, json};
use std::io::Write;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

const WAIT: Duration = Duration::from_secs(60);
const URI: &str = "file:///tmp/opq-lsp-hostile/scenario.opq";
const SMALL: &str = "scenario s\nstates a b\nactions go\ninitial a\ntransitions {\n  a go -> b\n  b go -> b\n}\nobserve { a | b }\ntask F b\nsecret F a\nobjective opacity\nthresholds 0.5\n";

struct Server {
    child: Child,
    stdin: Option<ChildStdin>,
    messages: Receiver<Result<Value, String>>,
    next_id: i64,
}

impl Server {
    fn start() -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_opq"))
            .arg("lsp")
            .env("OPQ_LSP_STALL_SECS", "1")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the opq binary starts");
        let stdin = child.stdin.take().unwrap();
        let stdout = child.stdout.take().unwrap();
        let messages = lsp_frames::read_frames(stdout);
        let mut s = Server { child, stdin: Some(stdin), messages, next_id: 100 };
        let id = s.send_request("initialize", json!({ "processId": null, "rootUri": null, "capabilities": {} }));
        s.response(id);
        s.send(&json!({ "jsonrpc": "2.0", "method": "initialized", "params": {} }));
        s
    }

    fn raw(&mut self, bytes: &[u8]) {
        // The server may have exited already (that is what some tests expect).
        if let Some(stdin) = self.stdin.as_mut() {
            let _ = stdin.write_all(bytes);
            let _ = stdin.flush();
        }
    }

    fn send(&mut self, v: &Value) {
        let body = v.to_string();
        self.raw(format!("Content-Length: {}\r\n\r\n{body}", body.len()).as_bytes());
    }

    fn send_request(&mut self, method: &str, params: Value) -> i64 {
        let id = self.next_id;
        self.next_id += 1;
        self.send(&json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        id
    }

    /// The next message that satisfies `want`; others are passed to `skipped`.
    fn wait_for(&mut self, what: &str, want: impl Fn(&Value) -> bool, mut skipped: impl FnMut(&Value)) -> Value {
        let deadline = Instant::now() + WAIT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.messages.recv_timeout(left) {
                Ok(Ok(v)) if want(&v) => return v,
                Ok(Ok(v)) => skipped(&v),
                Ok(Err(e)) => panic!("{e}"),
                Err(RecvTimeoutError::Timeout) => panic!("timed out waiting for {what}"),
                Err(RecvTimeoutError::Disconnected) => panic!("the server closed stdout while we waited for {what}"),
            }
        }
    }

    fn response(&mut self, id: i64) -> Value {
        self.wait_for(&format!("the response to {id}"), |v| v["id"] == json!(id) && v.get("method").is_none(), |_| {})
    }

    fn parse_error(&mut self) -> Value {
        let e = self.wait_for("a -32700 reply", |v| v["error"]["code"] == json!(-32700), |_| {});
        assert_eq!(e["id"], Value::Null, "{e}");
        e
    }

    /// A request the server answers, to show it still serves.
    fn still_serves(&mut self) {
        let id = self.send_request("textDocument/documentSymbol", json!({ "textDocument": { "uri": URI } }));
        let r = self.response(id);
        assert!(r.get("error").is_none(), "{r}");
    }

    fn exit_code(&mut self) -> i32 {
        let deadline = Instant::now() + WAIT;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status.code().unwrap_or_else(|| panic!("the server died by a signal: {status:?}"));
            }
            assert!(Instant::now() < deadline, "the server did not exit");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn open(&mut self, text: &str, version: i64) {
        self.send(&json!({ "jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {
            "textDocument": { "uri": URI, "languageId": "opq", "version": version, "text": text } } }));
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn is_diagnostics(v: &Value) -> bool {
    v["method"] == "textDocument/publishDiagnostics"
}

#[test]
fn a_huge_content_length_ends_the_server_cleanly() {
    let mut s = Server::start();
    s.raw(b"Content-Length: 99999999999999\r\n\r\n{}");
    let shown = s.wait_for("a message to the user", |v| v["method"] == "window/showMessage", |_| {});
    assert!(shown["params"]["message"].as_str().unwrap().contains("99999999999999"), "{shown}");
    assert_eq!(s.exit_code(), 1);
}

#[test]
fn invalid_json_gets_a_parse_error_and_the_server_goes_on() {
    let mut s = Server::start();
    s.raw(b"Content-Length: 9\r\n\r\n{not json");
    s.parse_error();
    s.still_serves();
}

#[test]
fn malformed_headers_are_answered_and_the_server_recovers() {
    let mut s = Server::start();
    for header in
        ["Content-Length: abc\r\n\r\n{}", "Content-Length: -5\r\n\r\n{}", "abc\r\n\r\n", "\r\n{\"jsonrpc\":\"2.0\"}"]
    {
        // A header may still be arriving until the next one does (a body without a header
        // is junk only once a header follows it), so the next request comes right after.
        s.raw(header.as_bytes());
        let id = s.send_request("textDocument/documentSymbol", json!({ "textDocument": { "uri": URI } }));
        let mut answered = false;
        s.wait_for(
            "a -32700 reply",
            |v| v["error"]["code"] == json!(-32700) && v["id"].is_null(),
            |v| answered |= v["id"] == json!(id),
        );
        if !answered {
            s.response(id);
        }
        s.still_serves();
    }
    // A short body: it swallows the next message's header; the server answers the
    // broken frame and serves the requests after it.
    s.raw(b"Content-Length: 80\r\n\r\n{\"jsonrpc\":");
    s.send(&json!({ "jsonrpc": "2.0", "method": "$/noop", "params": {} }));
    s.parse_error();
    s.still_serves();
}

#[test]
fn a_big_document_does_not_block_requests_and_stale_versions_are_dropped() {
    let mut s = Server::start();
    // About 3 MB of scenario: below the cap, so it is analysed, off the request loop.
    let big = format!("{SMALL}{}", "// a comment to make the document big, line after line\n".repeat(55_000));
    s.open(&big, 1);
    let id = s.send_request(
        "textDocument/completion",
        json!({ "textDocument": { "uri": URI }, "position": { "line": 0, "character": 0 } }),
    );
    let mut early = Vec::new();
    s.wait_for("the completion response", |v| v["id"] == json!(id), |v| early.push(v.clone()));
    assert!(!early.iter().any(is_diagnostics), "the request waited for the analysis: {early:?}");
    // Newer versions make the older analyses stale: diagnostics come in version order and
    // the last one is of the last version.
    for v in 2..=5 {
        let text = if v == 5 { SMALL.to_string() } else { format!("{big}// {v}\n") };
        s.send(&json!({ "jsonrpc": "2.0", "method": "textDocument/didChange", "params": {
            "textDocument": { "uri": URI, "version": v }, "contentChanges": [ { "text": text } ] } }));
    }
    let mut versions = Vec::new();
    loop {
        let d = s.wait_for("diagnostics", is_diagnostics, |_| {});
        let v = d["params"]["version"].as_i64().unwrap();
        versions.push(v);
        if v == 5 {
            assert_eq!(d["params"]["diagnostics"], json!([]), "the small scenario is fine: {d}");
            break;
        }
    }
    assert!(versions.windows(2).all(|w| w[0] < w[1]), "{versions:?}");
    s.still_serves();
}

#[test]
fn a_document_past_the_cap_gets_one_limit_diagnostic() {
    let mut s = Server::start();
    let huge = format!("{SMALL}{}", "// padding padding padding padding padding padding padding\n".repeat(160_000));
    assert!(huge.len() > 8 << 20);
    s.open(&huge, 1);
    let d = s.wait_for("diagnostics", is_diagnostics, |_| {});
    let diags = d["params"]["diagnostics"].as_array().unwrap();
    assert_eq!(diags.len(), 1, "{diags:?}");
    assert_eq!(diags[0]["code"], "opq::limit");
    s.still_serves();
}

#[test]
fn control_characters_are_escaped_in_diagnostics() {
    let mut s = Server::start();
    s.open("scenario \u{1b}]0;owned\u{7}\n", 1);
    let d = s.wait_for("diagnostics", is_diagnostics, |_| {});
    let message = d["params"]["diagnostics"][0]["message"].as_str().unwrap().to_string();
    assert!(message.contains("\\u{1b}"), "{message:?}");
    assert!(!message.chars().any(|c| c.is_control() && c != '\n'), "{message:?}");
}

#[test]
fn a_body_that_stalls_is_reported_not_waited_on_silently() {
    let mut s = Server::start();
    // Fewer bytes than the Content-Length says, and then nothing.
    s.raw(b"Content-Length: 500\r\n\r\n{\"jsonrpc\":\"2.0\"");
    let log = s.wait_for("a warning", |v| v["method"] == "window/logMessage", |_| {});
    assert!(log["params"]["message"].as_str().unwrap().contains("500 bytes"), "{log}");
    // Closing the input ends the server (without `exit`: code 1).
    s.stdin = None;
    assert_eq!(s.exit_code(), 1);
}

#[test]
fn hover_right_after_a_wide_character_answers() {
    // Found by the fuzz harness: the word under the cursor started inside the `é` before it.
    let mut s = Server::start();
    let text = format!("{SMALL}éab\n");
    s.open(&text, 1);
    s.wait_for("diagnostics", is_diagnostics, |_| {});
    let line = text.lines().count() - 1;
    for character in 0..6 {
        for method in ["textDocument/hover", "textDocument/definition"] {
            let id = s.send_request(
                method,
                json!({ "textDocument": { "uri": URI }, "position": { "line": line, "character": character } }),
            );
            let r = s.response(id);
            assert!(r.get("error").is_none(), "{method} at {character}: {r}");
        }
    }
}
