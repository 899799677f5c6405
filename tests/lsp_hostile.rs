//! `opq lsp` against hostile input: the built binary, spoken to over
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

/// The peak resident memory of a process, in bytes (Linux; `None` elsewhere).
fn peak_memory(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// `text` as `opq fmt` leaves it.
fn formatted(text: &str, name: &str) -> String {
    let dir = std::env::temp_dir().join(format!("opq-lsp-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_opq")).arg("fmt").arg(&path).stdout(Stdio::null()).status().unwrap();
    assert!(status.success(), "opq fmt failed on {}", path.display());
    let out = std::fs::read_to_string(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    out
}

/// The byte offset of UTF-16 column `character` in `line` (clamped to its end).
fn column(line: &str, character: usize) -> usize {
    let mut units = 0;
    for (i, c) in line.char_indices() {
        if units + c.len_utf16() > character {
            return i;
        }
        units += c.len_utf16();
    }
    line.len()
}

fn change(s: &mut Server, version: i64, changes: Value) {
    s.send(&json!({ "jsonrpc": "2.0", "method": "textDocument/didChange", "params": {
        "textDocument": { "uri": URI, "version": version }, "contentChanges": changes } }));
}

fn range(l0: usize, c0: usize, l1: usize, c1: usize) -> Value {
    json!({ "start": { "line": l0, "character": c0 }, "end": { "line": l1, "character": c1 } })
}

#[test]
fn two_thousand_ranged_changes_of_a_big_document_are_applied_as_they_come() {
    let mut s = Server::start();
    // About 7 MB, with wide characters on every padding line.
    let pad = "// é😀 padding that makes the document big, line after line after line\n";
    let mut lines: Vec<String> =
        SMALL.lines().chain(std::iter::repeat_n(pad.trim_end(), 95_000)).map(String::from).collect();
    let text = lines.join("\n");
    assert!(text.len() > 7_000_000);
    s.open(&text, 1);
    // Each change rewrites part of its own padding line: after the emoji (column 6), some
    // up to a column past the end of the line, some starting between the halves of the emoji.
    let first = SMALL.lines().count();
    let t0 = Instant::now();
    for i in 0..2000usize {
        let line = first + 17 + i * 47;
        let (from, to) = match i % 4 {
            0 => (6, 10),
            1 => (6, 9999),
            2 => (5, 12),
            _ => (6, 6),
        };
        let new = format!("<{i} ü>");
        let l = &mut lines[line];
        let (a, b) = (column(l, from), column(l, to));
        l.replace_range(a..b, &new);
        change(&mut s, 2 + i as i64, json!([{ "range": range(line, from, line, to), "text": new }]));
    }
    // A label at the top, for the hover.
    lines.insert(9, "label late = b".to_string());
    change(&mut s, 2002, json!([{ "range": range(9, 0, 9, 0), "text": "label late = b\n" }]));
    let hover = json!({ "textDocument": { "uri": URI }, "position": { "line": 9, "character": 7 } });
    let id = s.send_request("textDocument/hover", hover.clone());
    s.wait_for("the first hover", |v| v["id"] == json!(id), |_| {});
    let loop_time = t0.elapsed();
    // The request loop took the changes as they came: it answered in seconds (applying each
    // change to the whole text took minutes in a test build).
    assert!(loop_time < Duration::from_secs(10), "the changes held the request loop for {loop_time:?}");
    s.wait_for("the diagnostics of the last version", |v| is_diagnostics(v) && v["params"]["version"] == 2002, |_| {});
    let id = s.send_request("textDocument/hover", hover);
    let h = s.response(id);
    let value = h["result"]["contents"]["value"].as_str().unwrap_or_else(|| panic!("{h}"));
    assert!(value.contains("**label** `late`") && value.contains("line 10"), "{value}");
    // The server's text is the text with the same changes applied plainly.
    let expected = lines.join("\n");
    let id = s.send_request(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": URI },
        "options": { "tabSize": 2, "insertSpaces": true } }),
    );
    let f = s.response(id);
    let got = f["result"][0]["newText"].as_str().unwrap_or_else(|| panic!("no edit: {}", &f.to_string()[..200]));
    assert!(got == formatted(&expected, "changed.opq"), "the server's text is not the changed text");
    if let Some(peak) = peak_memory(s.child.id()) {
        // A few copies of the document (its chunks, the analysed text, the formatter's
        // output, the messages' JSON), not one per change.
        assert!(peak < 40 * expected.len() as u64, "peak memory {peak} bytes for a document of {}", expected.len());
    }
}

/// A 2 MB scenario of 120,000 labels, each naming two states declared after all of them:
/// 360,000 names to colour, and each use's declaration far down the file.
fn many_labels() -> (String, usize) {
    let n = 120_000;
    let mut text = "scenario s\n".to_string();
    for i in 0..n {
        text.push_str(&format!("label l{i} = a b\n"));
    }
    text.push_str(SMALL.split_once('\n').unwrap().1);
    (text, n)
}

fn tokens(s: &mut Server, uri: &str) -> i64 {
    s.send_request("textDocument/semanticTokens/full", json!({ "textDocument": { "uri": uri } }))
}

#[test]
fn semantic_tokens_of_a_big_document_do_not_hold_the_loop_and_can_be_cancelled() {
    let mut s = Server::start();
    let small_uri = "file:///tmp/opq-lsp-hostile/small.opq";
    s.send(&json!({ "jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {
        "textDocument": { "uri": small_uri, "languageId": "opq", "version": 1, "text": SMALL } } }));
    let id = tokens(&mut s, small_uri);
    let small = s.response(id)["result"]["data"].as_array().unwrap().len() / 5;
    assert!(small > 5, "{small}");
    let (text, labels) = many_labels();
    assert!(text.len() > 2_000_000);
    s.open(&text, 1);
    let t0 = Instant::now();
    let big = tokens(&mut s, URI);
    // The request loop is free while the tokens are made.
    let hover = s.send_request(
        "textDocument/hover",
        json!({ "textDocument": { "uri": URI }, "position": { "line": 0, "character": 2 } }),
    );
    let mut order = Vec::new();
    let mut result = Value::Null;
    while order.len() < 2 {
        let v = s.wait_for("the responses", |v| v["id"] == json!(big) || v["id"] == json!(hover), |_| {});
        order.push(v["id"].clone());
        if v["id"] == json!(big) {
            result = v;
        }
    }
    let took = t0.elapsed();
    assert_eq!(order[0], json!(hover), "the hover waited for the semantic tokens");
    assert!(took < Duration::from_secs(30), "the semantic tokens took {took:?}");
    // Each label's name and its two states.
    let data = result["result"]["data"].as_array().unwrap_or_else(|| panic!("{result}"));
    assert_eq!(data.len() / 5, small + 3 * labels);
    // Queued behind a long request, a cancelled one is answered `RequestCancelled`.
    let first = s.next_id;
    let second = first + 1;
    let (a, b) = (
        json!({ "jsonrpc": "2.0", "id": first, "method": "textDocument/semanticTokens/full",
                "params": { "textDocument": { "uri": URI } } }),
        json!({ "jsonrpc": "2.0", "id": second, "method": "textDocument/semanticTokens/full",
                "params": { "textDocument": { "uri": URI } } }),
    );
    s.next_id += 2;
    let cancel = json!({ "jsonrpc": "2.0", "method": "$/cancelRequest", "params": { "id": second } });
    let frames: String = [a, b, cancel]
        .iter()
        .map(|v| {
            let body = v.to_string();
            format!("Content-Length: {}\r\n\r\n{body}", body.len())
        })
        .collect();
    s.raw(frames.as_bytes());
    let r = s.response(first);
    assert!(r["result"]["data"].is_array(), "{}", &r.to_string()[..200.min(r.to_string().len())]);
    let r = s.response(second);
    assert_eq!(r["error"]["code"], -32800, "{}", &r.to_string()[..200.min(r.to_string().len())]);
    s.still_serves();
}

#[test]
fn formatting_right_after_did_open_answers_with_edits() {
    let mut s = Server::start();
    let messy = SMALL.replace("states a b", "states    a     b").replace("task F b", "task   F   b");
    s.open(&messy, 1);
    let format = json!({ "textDocument": { "uri": URI }, "options": { "tabSize": 2, "insertSpaces": true } });
    let id = s.send_request("textDocument/formatting", format.clone());
    let r = s.response(id);
    let edits = r["result"].as_array().unwrap_or_else(|| panic!("no edits: {r}"));
    assert_eq!(edits.len(), 1, "{r}");
    assert_eq!(edits[0]["newText"], formatted(&messy, "messy.opq"));
    // Right after a change, formatting is of the changed text.
    change(&mut s, 2, json!([{ "range": range(1, 0, 1, 0), "text": "// a   comment\n" }]));
    let id = s.send_request("textDocument/formatting", format.clone());
    let r = s.response(id);
    let changed = format!("{}// a   comment\n{}", &messy[..11], &messy[11..]);
    assert_eq!(r["result"][0]["newText"], formatted(&changed, "changed.opq"), "{r}");
    // A formatted text needs no edit.
    let clean = formatted(&changed, "clean.opq");
    change(&mut s, 3, json!([{ "text": clean }]));
    let id = s.send_request("textDocument/formatting", format);
    assert_eq!(s.response(id)["result"], json!([]));
}

#[test]
fn a_huge_document_is_followed_within_bounds_and_says_so() {
    let mut s = Server::start();
    // Past the size that is analysed: one limit diagnostic, and changes still cheap.
    let huge = format!("{SMALL}{}", "// padding padding padding padding padding padding padding\n".repeat(160_000));
    s.open(&huge, 1);
    let t0 = Instant::now();
    for v in 2..202 {
        change(&mut s, v, json!([{ "range": range(20 + v as usize, 3, 20 + v as usize, 10), "text": "x" }]));
    }
    let format = json!({ "textDocument": { "uri": URI }, "options": { "tabSize": 2, "insertSpaces": true } });
    let id = s.send_request("textDocument/formatting", format.clone());
    // The last version's diagnostics may come before or after the answer.
    let last = |v: &Value| is_diagnostics(v) && v["params"]["version"] == 201;
    let mut early = None;
    let answer = s.wait_for(
        &format!("the response to {id}"),
        |v| v["id"] == json!(id) && v.get("method").is_none(),
        |v| {
            if last(v) {
                early = Some(v.clone());
            }
        },
    );
    assert_eq!(answer["result"], Value::Null, "a document this large is not formatted");
    assert!(t0.elapsed() < Duration::from_secs(20), "{:?}", t0.elapsed());
    let d = match early {
        Some(d) => d,
        None => s.wait_for("diagnostics of the last version", last, |_| {}),
    };
    assert_eq!(d["params"]["diagnostics"][0]["code"], "opq::limit", "{d}");
    // Growing past what the server follows drops the text, and says so.
    let ten_mb = "// more padding\n".repeat(10 << 16);
    for v in 300..307 {
        change(&mut s, v, json!([{ "range": range(12, 0, 12, 0), "text": ten_mb }]));
    }
    let d =
        s.wait_for("diagnostics of the grown version", |v| is_diagnostics(v) && v["params"]["version"] == 306, |_| {});
    let m = d["params"]["diagnostics"][0]["message"].as_str().unwrap().to_string();
    assert!(m.contains("no longer follows"), "{m}");
    s.still_serves();
    // The whole text again: followed and analysed again.
    change(&mut s, 400, json!([{ "text": SMALL }]));
    let d =
        s.wait_for("diagnostics of the small version", |v| is_diagnostics(v) && v["params"]["version"] == 400, |_| {});
    assert_eq!(d["params"]["diagnostics"], json!([]), "{d}");
}
