//! `stlc lsp` as an editor runs it: the real binary over stdin/stdout with
//! `Content-Length` framing, from `initialize` to the exit code.

use std::io::{BufRead, BufReader, Read, Write};
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use serde_json::{json, Value};

struct Server {
    child: Child,
    stdin: Option<ChildStdin>,
    messages: mpsc::Receiver<Value>,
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
            .stderr(Stdio::null())
            .spawn()
            .expect("stlc starts");
        let stdout = child.stdout.take().unwrap();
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
        }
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
