//! `opq lsp` end to end: the built binary, spoken to over JSON-RPC with Content-Length
//! framing, as an editor would. Every wait has a deadline, so the test cannot hang.

#[path = "support/lsp_frames.rs"]
mod lsp_frames;

use serde_json::{Value, json};
use std::io::Write;
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

const WAIT: Duration = Duration::from_secs(30);
const URI: &str = "file:///tmp/opq-lsp-test/scenario.opq";

/// The fixed scenario. Non-ASCII comments come before everything the test points at.
const FIXED: &str = "// Café ☕: état initial 😀\nscenario lsp_test\n// 😀😀 é\nstates  s1 s2 s3\nactions go\ninitial s1\ntransitions {\n  s1 go -> s2: 0.5, s3: 0.5  // moitié 😀\n  s2 go -> s2\n  s3 go -> s3\n}\nobserve { s1 | s2 s3 }\ntask F s2\nsecret F s3\nobjective opacity\nthresholds 0.5\n";

struct Client {
    child: Child,
    stdin: ChildStdin,
    messages: Receiver<Result<Value, String>>,
    /// Notifications that arrived while waiting for something else.
    pending: Vec<Value>,
    next_id: i64,
}

impl Client {
    fn start() -> Client {
        let mut child = Command::new(env!("CARGO_BIN_EXE_opq"))
            .arg("lsp")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("the opq binary starts");
        let stdin = child.stdin.take().unwrap();
        let stdout = child.stdout.take().unwrap();
        let messages = lsp_frames::read_frames(stdout);
        Client { child, stdin, messages, pending: Vec::new(), next_id: 1 }
    }

    fn send(&mut self, v: Value) {
        let body = v.to_string();
        write!(self.stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
        self.stdin.flush().unwrap();
    }

    fn notify(&mut self, method: &str, params: Value) {
        self.send(json!({ "jsonrpc": "2.0", "method": method, "params": params }));
    }

    fn next_message(&mut self, deadline: Instant, what: &str) -> Value {
        let left = deadline.saturating_duration_since(Instant::now());
        match self.messages.recv_timeout(left) {
            Ok(Ok(v)) => v,
            Ok(Err(e)) => panic!("{e}"),
            Err(RecvTimeoutError::Timeout) => panic!("timed out waiting for {what}"),
            Err(RecvTimeoutError::Disconnected) => panic!("the server closed stdout while we waited for {what}"),
        }
    }

    /// Sends a request and returns its response (the whole message).
    fn request(&mut self, method: &str, params: Value) -> Value {
        let id = self.next_id;
        self.next_id += 1;
        self.send(json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params }));
        let deadline = Instant::now() + WAIT;
        loop {
            let m = self.next_message(deadline, &format!("the response to {method}"));
            if m.get("id") == Some(&json!(id)) && m.get("method").is_none() {
                assert_eq!(m["jsonrpc"], "2.0");
                return m;
            }
            self.pending.push(m);
        }
    }

    /// The result of a request that must succeed.
    fn call(&mut self, method: &str, params: Value) -> Value {
        let m = self.request(method, params);
        assert!(m.get("error").is_none(), "{method} failed: {m}");
        m["result"].clone()
    }

    /// Waits for the next `publishDiagnostics` for our document.
    fn diagnostics(&mut self, version: i64) -> Vec<Value> {
        let deadline = Instant::now() + WAIT;
        loop {
            let m = match self.pending.iter().position(|m| m["method"] == "textDocument/publishDiagnostics") {
                Some(i) => self.pending.remove(i),
                None => self.next_message(deadline, "publishDiagnostics"),
            };
            if m["method"] == "textDocument/publishDiagnostics" {
                assert_eq!(m["params"]["uri"], URI);
                assert_eq!(m["params"]["version"], version, "diagnostics of the latest version");
                return m["params"]["diagnostics"].as_array().unwrap().clone();
            }
            self.pending.push(m);
        }
    }

    fn wait_for_exit(&mut self) -> i32 {
        let deadline = Instant::now() + WAIT;
        loop {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status.code().expect("exited normally");
            }
            assert!(Instant::now() < deadline, "the server did not exit after `exit`");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        // Never leave a server behind, whatever failed.
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The LSP position (UTF-16) of the `nth` occurrence of `needle` in `text`, plus `extra` characters.
fn pos(text: &str, needle: &str, nth: usize, extra: usize) -> Value {
    let at = text.match_indices(needle).nth(nth).unwrap_or_else(|| panic!("no {needle:?} #{nth}")).0;
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let line = text[..at].matches('\n').count();
    let character = text[line_start..at].encode_utf16().count() + extra;
    json!({ "line": line, "character": character })
}

fn at(text: &str, needle: &str, nth: usize, extra: usize) -> Value {
    json!({ "textDocument": { "uri": URI }, "position": pos(text, needle, nth, extra) })
}

#[test]
fn an_editor_session() {
    let mut c = Client::start();

    // The handshake.
    let init = c.call("initialize", json!({ "processId": null, "rootUri": null, "capabilities": {} }));
    let caps = &init["capabilities"];
    assert_eq!(caps["textDocumentSync"]["change"], 2, "incremental document sync");
    assert_eq!(caps["hoverProvider"], true);
    assert_eq!(caps["definitionProvider"], true);
    assert_eq!(caps["documentSymbolProvider"], true);
    assert!(caps["completionProvider"].is_object());
    assert_eq!(caps["positionEncoding"], "utf-16");
    assert_eq!(init["serverInfo"]["name"], "opq");
    c.notify("initialized", json!({}));

    // A broken file: an emoji where a probability belongs, after non-ASCII comments.
    let broken = FIXED.replace("initial s1\n", "initial s1: 😀\n");
    c.notify(
        "textDocument/didOpen",
        json!({ "textDocument": { "uri": URI, "languageId": "opq", "version": 1, "text": broken } }),
    );
    let diags = c.diagnostics(1);
    assert_eq!(diags.len(), 1, "{diags:?}");
    let d = &diags[0];
    assert_eq!(d["code"], "opq::syntax");
    assert_eq!(d["source"], "opq");
    assert_eq!(d["severity"], 1);
    assert!(d["message"].as_str().unwrap().starts_with("expected a probability after `:`, found `😀`"), "{d}");
    assert!(d["message"].as_str().unwrap().contains("\nhelp: "), "the help is part of the message: {d}");
    // `initial s1: ` is 12 UTF-16 units; the emoji is 2 units (4 bytes).
    assert_eq!(d["range"], json!({ "start": { "line": 5, "character": 12 }, "end": { "line": 5, "character": 14 } }));
    assert_eq!(d["range"]["start"], pos(&broken, "s1: 😀", 0, 4));

    // Nothing to navigate yet: no version of the file has parsed.
    let r = c.call("textDocument/definition", at(&broken, "s2", 1, 0));
    assert!(r.is_null(), "{r}");

    // The fix: empty diagnostics.
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": URI, "version": 2 }, "contentChanges": [ { "text": FIXED } ] }),
    );
    assert_eq!(c.diagnostics(2), Vec::<Value>::new());

    // Hover on a declared name (used in the task) shows its declaration.
    let h = c.call("textDocument/hover", at(FIXED, "s2\nsecret", 0, 1));
    let text = h["contents"]["value"].as_str().unwrap();
    assert_eq!(h["contents"]["kind"], "markdown");
    assert!(text.contains("**state** `s2`") && text.contains("states  s1 s2 s3"), "{text}");
    assert_eq!(h["range"]["start"], pos(FIXED, "s2\nsecret", 0, 0));

    // Hover on a keyword: its line of documentation.
    let h = c.call("textDocument/hover", at(FIXED, "transitions", 0, 3));
    let text = h["contents"]["value"].as_str().unwrap();
    assert!(text.starts_with("**transitions** (keyword): `transitions {"), "{text}");

    // Nothing inside a comment.
    let h = c.call("textDocument/hover", at(FIXED, "moitié", 0, 2));
    assert!(h.is_null(), "{h}");

    // Go to definition of a state used in a transition row (after a non-ASCII line).
    let target = c.call("textDocument/definition", at(FIXED, "s3: 0.5", 0, 1));
    assert_eq!(target["uri"], URI);
    assert_eq!(target["range"]["start"], pos(FIXED, "s3\n", 0, 0), "`s3` in `states`");
    assert_eq!(target["range"]["start"], json!({ "line": 3, "character": 14 }));
    assert_eq!(target["range"]["end"], json!({ "line": 3, "character": 16 }));

    // Completion: declared names and keywords.
    let items = c.call("textDocument/completion", at(FIXED, "task F s2", 0, 7));
    let labels: Vec<&str> = items.as_array().unwrap().iter().map(|i| i["label"].as_str().unwrap()).collect();
    for want in ["s1", "s2", "s3", "go", "observe", "secret", "F"] {
        assert!(labels.contains(&want), "no completion {want}: {labels:?}");
    }

    // The outline.
    let syms = c.call("textDocument/documentSymbol", json!({ "textDocument": { "uri": URI } }));
    let syms = syms.as_array().unwrap();
    assert_eq!(syms.len(), 1);
    assert_eq!(syms[0]["name"], "lsp_test");
    let names: Vec<&str> =
        syms[0]["children"].as_array().unwrap().iter().map(|s| s["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["s1", "s2", "s3", "go", "task", "secret"]);

    // Broken again below the declarations: navigation keeps the last good index.
    let half = format!("{FIXED}label half =\n");
    c.notify(
        "textDocument/didChange",
        json!({ "textDocument": { "uri": URI, "version": 3 }, "contentChanges": [ { "text": half } ] }),
    );
    let diags = c.diagnostics(3);
    assert_eq!(diags.len(), 1);
    assert_eq!(diags[0]["code"], "opq::syntax");
    let target = c.call("textDocument/definition", at(&half, "s2\nsecret", 0, 0));
    assert_eq!(target["range"]["start"], json!({ "line": 3, "character": 11 }));

    // Bad requests get errors, and the server keeps serving.
    let bad = c.request("textDocument/hover", json!(5));
    assert_eq!(bad["error"]["code"], -32602, "{bad}");
    let unknown = c.request("textDocument/typeDefinition", json!({}));
    assert_eq!(unknown["error"]["code"], -32601, "{unknown}");
    let h = c.call("textDocument/hover", at(&half, "transitions", 0, 0));
    assert!(h["contents"]["value"].as_str().unwrap().contains("(keyword)"));

    // Shutdown, then exit: exit code 0.
    let r = c.request("shutdown", Value::Null);
    assert!(r.get("error").is_none() && r["result"].is_null(), "{r}");
    c.notify("exit", Value::Null);
    assert_eq!(c.wait_for_exit(), 0);
}

#[test]
fn exit_without_shutdown_is_an_error_exit() {
    let mut c = Client::start();
    c.call("initialize", json!({ "processId": null, "rootUri": null, "capabilities": {} }));
    c.notify("initialized", json!({}));
    c.notify("exit", Value::Null);
    assert_eq!(c.wait_for_exit(), 1);
}

/// The text after applying `edits` (LSP `TextEdit`s, on ASCII text) to `text`.
fn apply(text: &str, edits: &Value) -> String {
    let offset = |p: &Value| {
        let line = p["line"].as_u64().unwrap() as usize;
        let start: usize = text.split_inclusive('\n').take(line).map(str::len).sum();
        start + p["character"].as_u64().unwrap() as usize
    };
    let mut es: Vec<(usize, usize, String)> = edits
        .as_array()
        .unwrap()
        .iter()
        .map(|e| (offset(&e["range"]["start"]), offset(&e["range"]["end"]), e["newText"].as_str().unwrap().to_string()))
        .collect();
    es.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = text.to_string();
    for (a, b, t) in es {
        out.replace_range(a..b, &t);
    }
    out
}

fn open(c: &mut Client, text: &str, version: i64) {
    if version == 1 {
        c.notify(
            "textDocument/didOpen",
            json!({ "textDocument": { "uri": URI, "languageId": "opq", "version": 1, "text": text } }),
        );
    } else {
        c.notify(
            "textDocument/didChange",
            json!({ "textDocument": { "uri": URI, "version": version }, "contentChanges": [ { "text": text } ] }),
        );
    }
    c.diagnostics(version);
}

/// The code actions offered at the `nth` `needle`, by title, with their edits.
fn actions(c: &mut Client, text: &str, needle: &str) -> Vec<(String, Value)> {
    let p = pos(text, needle, 0, 0);
    let r = c.call(
        "textDocument/codeAction",
        json!({ "textDocument": { "uri": URI }, "range": { "start": p, "end": p }, "context": { "diagnostics": [] } }),
    );
    r.as_array()
        .unwrap()
        .iter()
        .map(|a| (a["title"].as_str().unwrap().to_string(), a["edit"]["changes"][URI].clone()))
        .collect()
}

const EDIT: &str = "scenario edit\nstates  s1 s2 s3\nactions go\ninitial s1\ntransitions {\n  s1 go -> s2: 0.5, s3\n  s2 go -> s2\n  s3 go -> s3\n}\nlabel extra = s3\nobserve {s1|s2 s3}\nobjective opacity\ntask   F s2\nsecret F s3\nthresholds 0.9\n";

#[test]
fn editing_features() {
    let mut c = Client::start();
    let init = c.call("initialize", json!({ "processId": null, "rootUri": null, "capabilities": {} }));
    let caps = &init["capabilities"];
    for cap in ["documentFormattingProvider", "referencesProvider", "renameProvider", "inlayHintProvider"] {
        assert_eq!(caps[cap], true, "{cap}");
    }
    assert_eq!(caps["codeActionProvider"], true);
    let legend = &caps["semanticTokensProvider"]["legend"];
    assert_eq!(legend["tokenTypes"][0], "enumMember", "states first");
    c.notify("initialized", json!({}));
    open(&mut c, EDIT, 1);
    let doc = json!({ "textDocument": { "uri": URI } });

    // Formatting: the same text as `opq fmt`.
    let edits = c.call(
        "textDocument/formatting",
        json!({ "textDocument": { "uri": URI }, "options": { "tabSize": 2, "insertSpaces": true } }),
    );
    let formatted = apply(EDIT, &edits);
    assert_eq!(formatted, opq::formatter::format(EDIT).unwrap());
    assert!(formatted.contains("observe { s1 | s2 s3 }\n"), "{formatted}");

    // References of `s2`: its declaration, three uses in rows, the observation class, the task.
    let refs = c.call("textDocument/references", json!({ "textDocument": { "uri": URI }, "position": pos(EDIT, "s2", 0, 1), "context": { "includeDeclaration": true } }));
    assert_eq!(refs.as_array().unwrap().len(), 6, "{refs}");
    let refs = c.call("textDocument/references", json!({ "textDocument": { "uri": URI }, "position": pos(EDIT, "s2\nsecret", 0, 0), "context": { "includeDeclaration": false } }));
    assert_eq!(refs.as_array().unwrap().len(), 5, "{refs}");

    // Rename `s3` (from its use in the secret) everywhere; bad names are refused.
    let rename = |c: &mut Client, name: &str| {
        c.request(
            "textDocument/rename",
            json!({ "textDocument": { "uri": URI }, "position": pos(EDIT, "s3\nthresholds", 0, 1), "newName": name }),
        )
    };
    let r = rename(&mut c, "goal");
    let renamed = apply(EDIT, &r["result"]["changes"][URI]);
    assert_eq!(renamed, EDIT.replace("s3", "goal"));
    assert_eq!(opq::pipeline::front_end(&renamed, None).1.len(), opq::pipeline::front_end(EDIT, None).1.len());
    for (bad, why) in
        [("s1", "already names a state"), ("extra", "already names a label"), ("task", "keyword"), ("2x", "not a name")]
    {
        let r = rename(&mut c, bad);
        assert!(r["error"]["message"].as_str().unwrap().contains(why), "{bad}: {r}");
    }

    // Semantic tokens: the first is `s1` in `states`, a state's declaration.
    let t = c.call("textDocument/semanticTokens/full", doc.clone());
    let data: Vec<u64> = t["data"].as_array().unwrap().iter().map(|v| v.as_u64().unwrap()).collect();
    assert_eq!(&data[..5], &[1, 8, 2, 0, 1]);
    // States, the action, the label: 3 + 1 + 1 declarations, and 17 uses (initial 1, rows
    // 10, label 1, observe 3, task and secret 2).
    assert_eq!(data.len() / 5, 22, "{data:?}");

    // Inlay hints: the weight the omitted entry `s3` takes.
    let h = c.call("textDocument/inlayHint", json!({ "textDocument": { "uri": URI }, "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 20, "character": 0 } } }));
    let h = h.as_array().unwrap();
    assert_eq!(h.len(), 1, "{h:?}");
    assert_eq!(h[0]["label"], ": 0.5");
    assert_eq!(h[0]["position"], pos(EDIT, "s3\n  s2", 0, 2));

    // Quick fixes: lower the infeasible threshold (the task holds with at most 0.5) ...
    let a = actions(&mut c, EDIT, "0.9");
    assert_eq!(a.len(), 1, "{a:?}");
    assert_eq!(a[0].0, "Lower the threshold to 0.5, the largest achievable task probability");
    assert!(apply(EDIT, &a[0].1).ends_with("thresholds 0.5\n"));
    // ... and remove the unused label.
    let a = actions(&mut c, EDIT, "extra");
    assert_eq!(a.len(), 1, "{a:?}");
    assert_eq!(apply(EDIT, &a[0].1), EDIT.replace("label extra = s3\n", ""));

    // A row that does not sum to 1, then an undeclared state in the secret.
    let bad = EDIT.replace("s2 go -> s2\n", "s2 go -> s2: 0.5, s3: 0.2\n");
    open(&mut c, &bad, 2);
    let a = actions(&mut c, &bad, "s3: 0.2");
    assert_eq!(a.len(), 1, "{a:?}");
    assert_eq!(a[0].0, "Complete the row: `s3` takes the rest (0.5)");
    assert!(apply(&bad, &a[0].1).contains("s2 go -> s2: 0.5, s3\n"));
    // (The checker reports unknown propositions once the model itself is sound.)
    let bad = EDIT.replace("secret F s3", "secret F s4");
    open(&mut c, &bad, 3);
    let a = actions(&mut c, &bad, "s4");
    let titles: Vec<&str> = a.iter().map(|(t, _)| t.as_str()).collect();
    assert_eq!(titles, ["Declare state `s4`", "Declare label `s4` (holding nowhere: `label s4 = none`)"]);
    assert!(apply(&bad, &a[0].1).contains("states  s1 s2 s3 s4\n"));
    let fixed = apply(&bad, &a[1].1);
    assert!(fixed.contains("states  s1 s2 s3\nlabel s4 = none\n"), "{fixed}");
    assert!(!opq::pipeline::front_end(&fixed, None).1.iter().any(|d| d.code == opq::diag::Code::UnknownProposition));

    // A grid: each numbered cell shows its (row, col).
    let grid = "scenario g\ngrid 3 x 2\nregion goal = 5 (0, 1)\nstart 0\ntask F goal\nsecret F goal\n";
    open(&mut c, grid, 4);
    let h = c.call("textDocument/inlayHint", json!({ "textDocument": { "uri": URI }, "range": { "start": { "line": 0, "character": 0 }, "end": { "line": 9, "character": 0 } } }));
    let labels: Vec<&str> = h.as_array().unwrap().iter().map(|h| h["label"].as_str().unwrap()).collect();
    assert_eq!(labels, ["(1, 2)", "(0, 0)"]);

    let r = c.request("shutdown", Value::Null);
    assert!(r.get("error").is_none());
    c.notify("exit", Value::Null);
    assert_eq!(c.wait_for_exit(), 0);
}
