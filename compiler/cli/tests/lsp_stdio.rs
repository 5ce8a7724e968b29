//! `stlc lsp` as an editor runs it: the real binary over stdin/stdout with
//! `Content-Length` framing, from `initialize` to the exit code; and as a hostile client
//! drives it: huge and wrong lengths, bodies that are not JSON or not messages, each
//! followed by a request that must still be answered.

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

use serde_json::{json, Value};

struct Server {
    child: Child,
    stdin: Option<ChildStdin>,
    messages: mpsc::Receiver<Value>,
    stderr: Arc<Mutex<String>>,
}

fn read_message(r: &mut BufReader<ChildStdout>) -> Option<Value> {
    let mut len = None;
    loop {
        let mut line = String::new();
        if r.read_line(&mut line).ok()? == 0 {
            return None;
        }
        let line = line.trim_end();
        if line.is_empty() {
            break;
        }
        if let Some(v) = line.strip_prefix("Content-Length: ") {
            len = v.parse().ok();
        }
    }
    let mut body = vec![0; len?];
    r.read_exact(&mut body).ok()?;
    serde_json::from_slice(&body).ok()
}

impl Server {
    fn start() -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_stlc"))
            .args(["lsp", "--stdio"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("stlc starts");
        let stdout = child.stdout.take().unwrap();
        let mut stderr_pipe = child.stderr.take().unwrap();
        let stderr = Arc::new(Mutex::new(String::new()));
        let log = stderr.clone();
        std::thread::spawn(move || {
            let mut buf = [0; 4096];
            while let Ok(n) = stderr_pipe.read(&mut buf) {
                if n == 0 {
                    break;
                }
                log.lock()
                    .unwrap()
                    .push_str(&String::from_utf8_lossy(&buf[..n]));
            }
        });
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            let mut r = BufReader::new(stdout);
            while let Some(m) = read_message(&mut r) {
                if tx.send(m).is_err() {
                    break;
                }
            }
        });
        Server {
            stdin: child.stdin.take(),
            child,
            messages: rx,
            stderr,
        }
    }

    /// Bytes as they are, framing included.
    fn send_raw(&mut self, bytes: &[u8]) {
        let stdin = self.stdin.as_mut().unwrap();
        stdin.write_all(bytes).unwrap();
        stdin.flush().unwrap();
    }

    /// What the server wrote on stderr so far.
    fn stderr(&self) -> String {
        self.stderr.lock().unwrap().clone()
    }

    /// Waits until stderr has `n` lines containing `what`.
    fn wait_stderr(&self, what: &str, n: usize) -> String {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let e = self.stderr();
            if e.lines().filter(|l| l.contains(what)).count() >= n {
                return e;
            }
            assert!(Instant::now() < deadline, "no `{what}` on stderr: {e}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// The server's peak resident memory, in MiB (Linux).
    fn peak_mib(&self) -> Option<u64> {
        let status = std::fs::read_to_string(format!("/proc/{}/status", self.child.id())).ok()?;
        let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
        let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
        Some(kib / 1024)
    }

    fn send(&mut self, msg: Value) {
        let body = msg.to_string();
        let stdin = self.stdin.as_mut().unwrap();
        write!(stdin, "Content-Length: {}\r\n\r\n{body}", body.len()).unwrap();
        stdin.flush().unwrap();
    }

    fn next(&self) -> Value {
        self.messages
            .recv_timeout(Duration::from_secs(20))
            .expect("a message from the server")
    }

    /// Waits for the response to request `id`, skipping notifications.
    fn response(&self, id: i64) -> Value {
        loop {
            let m = self.next();
            if m["id"] == id {
                return m;
            }
        }
    }

    /// Waits for an error reply with a null id (to a message that had no usable id).
    fn null_id_error(&self) -> Value {
        loop {
            let m = self.next();
            if m.get("id") == Some(&Value::Null) {
                assert!(m["error"].is_object(), "{m}");
                return m["error"].clone();
            }
        }
    }

    fn wait(mut self) -> i32 {
        drop(self.stdin.take());
        for _ in 0..200 {
            if let Some(status) = self.child.try_wait().unwrap() {
                return status.code().unwrap_or(-1);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let _ = self.child.kill();
        panic!("the server did not exit");
    }
}

fn initialize(s: &mut Server) {
    s.send(json!({ "jsonrpc": "2.0", "id": 1, "method": "initialize", "params": { "processId": null, "rootUri": null, "capabilities": {} } }));
    let r = s.response(1);
    assert_eq!(r["result"]["serverInfo"]["name"], "stlc");
    assert!(r["result"]["capabilities"]["hoverProvider"]
        .as_bool()
        .unwrap());
    s.send(json!({ "jsonrpc": "2.0", "method": "initialized", "params": {} }));
}

#[test]
fn a_session_over_stdio_exits_zero_after_shutdown() {
    let mut s = Server::start();
    initialize(&mut s);
    let text = "task t {\n  env robosuite \"Door\"\n  signal hinge: scalar = obs.hinge_qpoz\n}\n";
    s.send(json!({ "jsonrpc": "2.0", "method": "textDocument/didOpen", "params": { "textDocument": {
        "uri": "file:///tmp/stlc-lsp-stdio-test.task", "languageId": "stl-task", "version": 1, "text": text } } }));
    let diags = loop {
        let m = s.next();
        if m["method"] == "textDocument/publishDiagnostics" {
            break m["params"]["diagnostics"].clone();
        }
    };
    let codes: Vec<&str> = diags
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d["code"].as_str().unwrap())
        .collect();
    assert!(codes.contains(&"E0023"), "{codes:?}");
    s.send(json!({ "jsonrpc": "2.0", "id": 2, "method": "textDocument/hover", "params": {
        "textDocument": { "uri": "file:///tmp/stlc-lsp-stdio-test.task" }, "position": { "line": 2, "character": 10 } } }));
    let r = s.response(2);
    assert!(r["result"]["contents"]["value"]
        .as_str()
        .unwrap()
        .contains("signal hinge: scalar"));
    s.send(json!({ "jsonrpc": "2.0", "id": 3, "method": "no/such/method", "params": {} }));
    assert_eq!(s.response(3)["error"]["code"], -32601);
    s.send(json!({ "jsonrpc": "2.0", "id": 4, "method": "shutdown" }));
    assert_eq!(s.response(4)["result"], Value::Null);
    s.send(json!({ "jsonrpc": "2.0", "method": "exit" }));
    assert_eq!(s.wait(), 0);
}

#[test]
fn exit_without_shutdown_is_exit_code_one() {
    let mut s = Server::start();
    initialize(&mut s);
    s.send(json!({ "jsonrpc": "2.0", "method": "exit" }));
    assert_eq!(s.wait(), 1);
}

#[test]
fn closing_stdin_ends_the_server() {
    let mut s = Server::start();
    initialize(&mut s);
    assert_eq!(s.wait(), 1);
}

/// `body` framed with its true length.
fn frame(body: &[u8]) -> Vec<u8> {
    let mut f = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
    f.extend_from_slice(body);
    f
}

/// A request every session can answer: a hover in a document that is not open.
fn hover(id: i64) -> Vec<u8> {
    frame(
        json!({ "jsonrpc": "2.0", "id": id, "method": "textDocument/hover", "params": {
        "textDocument": { "uri": "untitled:none.task" }, "position": { "line": 0, "character": 0 } } })
        .to_string()
        .as_bytes(),
    )
}

/// Sends `bad`, then a hover: the hover must be answered, after the error reply
/// (`code`, null id) when `code` is given; stderr must have a note on the bad frame.
/// Ends the session cleanly.
fn survives(bad: &[u8], code: Option<i64>, note: &str) -> (Server, Option<Value>) {
    let mut s = Server::start();
    initialize(&mut s);
    let mut input = bad.to_vec();
    input.extend(hover(10));
    s.send_raw(&input);
    let error = code.map(|code| {
        let e = s.null_id_error();
        assert_eq!(e["code"], code, "{e}");
        e
    });
    let r = s.response(10);
    assert_eq!(
        r["result"],
        Value::Null,
        "the next request is answered: {r}"
    );
    s.wait_stderr(note, 1);
    (s, error)
}

fn finish(mut s: Server) {
    s.send(json!({ "jsonrpc": "2.0", "id": 99, "method": "shutdown" }));
    assert_eq!(s.response(99)["result"], Value::Null);
    s.send(json!({ "jsonrpc": "2.0", "method": "exit" }));
    assert_eq!(s.wait(), 0, "a clean exit after the bad input");
}

#[test]
fn a_huge_content_length_is_discarded_and_the_next_request_answered() {
    let (s, e) = survives(
        b"Content-Length: 99999999999999\r\n\r\n",
        Some(-32600),
        "bad frame: a message announced 99999999999999 bytes",
    );
    assert!(e.unwrap()["message"]
        .as_str()
        .unwrap()
        .contains("next header"));
    if let Some(mib) = s.peak_mib() {
        assert!(mib < 200, "peak memory {mib} MiB");
    }
    finish(s);
}

#[test]
fn a_body_over_the_limit_is_discarded_without_being_stored() {
    let mut big = b"Content-Length: 67108865\r\n\r\n".to_vec();
    big.resize(big.len() + (64 << 20) + 1, b'x');
    let (s, e) = survives(&big, Some(-32600), "over the 64 MiB limit; discarded");
    assert!(e.unwrap()["message"].as_str().unwrap().contains("67108865"));
    if let Some(mib) = s.peak_mib() {
        assert!(mib < 60, "the body was stored: peak memory {mib} MiB");
    }
    finish(s);
}

#[test]
fn a_huge_content_length_then_the_end_exits_promptly_and_small() {
    let mut s = Server::start();
    initialize(&mut s);
    s.send_raw(b"Content-Length: 4000000000\r\n\r\n{\"jsonrpc\":");
    std::thread::sleep(Duration::from_millis(300));
    if let Some(mib) = s.peak_mib() {
        assert!(mib < 200, "peak memory {mib} MiB after announcing 4 GB");
    }
    let t = Instant::now();
    let log = s.stderr.clone();
    assert_eq!(s.wait(), 1, "the client went away without `exit`");
    assert!(t.elapsed() < Duration::from_secs(5), "{:?}", t.elapsed());
    let deadline = Instant::now() + Duration::from_secs(5);
    while !log.lock().unwrap().contains("the input ended") && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let e = log.lock().unwrap().clone();
    assert!(
        e.contains("the input ended 11 bytes into a message of 4000000000 bytes"),
        "{e}"
    );
}

#[test]
fn bad_json_is_a_parse_error() {
    let (s, e) = survives(&frame(b"{not json"), Some(-32700), "is not JSON");
    assert!(e.unwrap()["message"].as_str().unwrap().contains("not JSON"));
    finish(s);
}

#[test]
fn an_empty_object_is_an_invalid_request() {
    let (s, e) = survives(&frame(b"{}"), Some(-32600), "rejected a message of 2 bytes");
    assert!(e.unwrap()["message"].as_str().unwrap().contains("`method`"));
    finish(s);
}

#[test]
fn a_batch_is_an_invalid_request() {
    let batch = br#"[{"jsonrpc":"2.0","id":5,"method":"shutdown"}]"#;
    let (s, e) = survives(&frame(batch), Some(-32600), "batches");
    assert!(e.unwrap()["message"].as_str().unwrap().contains("batches"));
    // The shutdown inside the batch was not obeyed: `finish` gets a normal shutdown.
    finish(s);
}

#[test]
fn an_object_id_is_an_invalid_request_not_a_notification() {
    // `lsp-server` read this as a `shutdown` notification (ignoring the id).
    let body = br#"{"jsonrpc":"2.0","id":{"a":1},"method":"shutdown"}"#;
    let (s, e) = survives(&frame(body), Some(-32600), "`id` must be an integer");
    assert!(e.unwrap()["message"]
        .as_str()
        .unwrap()
        .contains("not an object"));
    finish(s);
}

#[test]
fn invalid_utf8_is_a_parse_error() {
    let body = b"{\"jsonrpc\":\"2.0\",\"id\":3,\"method\":\"x\",\"params\":[\"\xff\xfe\"]}";
    let (s, e) = survives(&frame(body), Some(-32700), "not valid UTF-8");
    assert!(e.unwrap()["message"].as_str().unwrap().contains("UTF-8"));
    finish(s);
}

#[test]
fn a_short_content_length_resynchronises_on_the_next_header() {
    let body = json!({ "jsonrpc": "2.0", "id": 7, "method": "no/such/method" }).to_string();
    let mut bad = b"Content-Length: 10\r\n\r\n".to_vec();
    bad.extend_from_slice(body.as_bytes());
    let (s, _) = survives(&bad, Some(-32700), "skipped");
    let e = s.stderr();
    assert!(e.contains("rejected a message of 10 bytes"), "{e}");
    assert!(
        e.contains(&format!("skipped {} bytes", body.len() - 10)),
        "{e}"
    );
    finish(s);
}

#[test]
fn a_long_content_length_ends_at_the_next_header_and_is_answered_by_id() {
    let body = json!({ "jsonrpc": "2.0", "id": 7, "method": "no/such/method" }).to_string();
    let mut bad = format!("Content-Length: {}\r\n\r\n", body.len() + 500).into_bytes();
    bad.extend_from_slice(body.as_bytes());
    let mut s = Server::start();
    initialize(&mut s);
    bad.extend(hover(10));
    s.send_raw(&bad);
    let r = s.response(7);
    assert_eq!(r["error"]["code"], -32600, "{r}");
    assert_eq!(s.response(10)["result"], Value::Null);
    s.wait_stderr("but the next header came after", 1);
    finish(s);
}

#[test]
fn junk_between_messages_is_skipped() {
    let (s, _) = survives(b"\x00\xffgarbage\r\n\r\n", None, "skipped 13 bytes");
    finish(s);
}

#[test]
fn every_bad_frame_gets_a_note_and_the_session_goes_on() {
    let mut s = Server::start();
    initialize(&mut s);
    let mut input = Vec::new();
    let bad: [&[u8]; 6] = [
        b"{not json",
        b"{}",
        b"[1, 2]",
        br#"{"id":{"a":1},"method":"shutdown"}"#,
        b"\"\xff\"",
        br#"{"id":1,"method":"x","params":5}"#,
    ];
    for (i, b) in bad.iter().enumerate() {
        input.extend(frame(b));
        input.extend(hover(100 + i as i64));
    }
    s.send_raw(&input);
    for i in 0..bad.len() {
        assert_eq!(s.response(100 + i as i64)["result"], Value::Null);
    }
    s.wait_stderr("rejected a message", bad.len());
    finish(s);
}

#[test]
fn a_burst_of_edits_is_checked_once() {
    let mut s = Server::start();
    initialize(&mut s);
    let uri = "untitled:burst.task";
    let text = "task t {\n  env robosuite \"Door\"\n  signal hinge: scalar = obs.hinge_qpoz\n}\n";
    let mut input = frame(
        json!({ "jsonrpc": "2.0", "method": "textDocument/didOpen", "params": { "textDocument": {
            "uri": uri, "languageId": "stl-task", "version": 1, "text": text } } })
        .to_string()
        .as_bytes(),
    );
    // 20 keystrokes in one write: a comment grows at the end of the file.
    for v in 2..=21 {
        input.extend(frame(
            json!({ "jsonrpc": "2.0", "method": "textDocument/didChange", "params": {
                "textDocument": { "uri": uri, "version": v },
                "contentChanges": [ { "range": { "start": { "line": 4, "character": 0 },
                    "end": { "line": 4, "character": 0 } }, "text": if v == 2 { "//" } else { "x" } } ] } })
            .to_string()
            .as_bytes(),
        ));
    }
    s.send_raw(&input);
    let mut versions = Vec::new();
    loop {
        let m = s.next();
        if m["method"] == "textDocument/publishDiagnostics" {
            versions.push(m["params"]["version"].as_i64().unwrap());
            if versions.last() == Some(&21) {
                break;
            }
        }
    }
    // Before the fix: one check and one publish per edit (21).
    assert!(versions.len() <= 2, "published for versions {versions:?}");
    finish(s);
}
