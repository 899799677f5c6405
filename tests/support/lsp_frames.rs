//! The test side of the language server's framing: reads `Content-Length` frames from
//! the server's stdout on a thread of its own. Strict: anything but headers and JSON
//! bodies on stdout is an error, sent down the channel, and ends the reading.

use serde_json::Value;
use std::io::{BufRead, BufReader, Read};
use std::process::ChildStdout;
use std::sync::mpsc::{Receiver, channel};

pub fn read_frames(stdout: ChildStdout) -> Receiver<Result<Value, String>> {
    let (tx, messages) = channel();
    std::thread::spawn(move || {
        let mut r = BufReader::new(stdout);
        loop {
            let mut length = None;
            loop {
                let mut line = String::new();
                match r.read_line(&mut line) {
                    Ok(0) | Err(_) => return,
                    Ok(_) => {}
                }
                if line == "\r\n" {
                    break;
                }
                match line.strip_prefix("Content-Length: ").and_then(|v| v.trim_end().parse::<usize>().ok()) {
                    Some(n) if line.ends_with("\r\n") => length = Some(n),
                    _ if line.starts_with("Content-Type: ") => {}
                    _ => {
                        let _ = tx.send(Err(format!("not protocol on stdout: {line:?}")));
                        return;
                    }
                }
            }
            let Some(n) = length else {
                let _ = tx.send(Err("a frame without Content-Length".into()));
                return;
            };
            let mut body = vec![0; n];
            if r.read_exact(&mut body).is_err() {
                return;
            }
            let msg = serde_json::from_slice::<Value>(&body).map_err(|e| format!("bad JSON from the server: {e}"));
            if tx.send(msg).is_err() {
                return;
            }
        }
    });
    messages
}
