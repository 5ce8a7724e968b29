//! Language-server latency (a benchmark, not a test):
//! `cargo bench -p stlc-lsp --bench lsp_latency`. In process over
//! `Connection::memory()`: opens a generated 1 000-line task, then applies single-character
//! edits (alternately breaking and fixing an observation name) and times each from sending
//! `didChange` to receiving its `publishDiagnostics`. Prints min / median / max; the
//! target is under 20 ms.

use std::time::{Duration, Instant};

use lsp_server::{Connection, Message, Notification, Request, RequestId};
use serde_json::{json, Value};

/// About 1 000 lines like the paper's tasks: per group of 8 lines a comment, two signals,
/// four specs with intervals in samples and seconds, and a blank line.
fn generate(lines: usize) -> String {
    let mut s = String::from(
        "task big {\n  env robosuite \"Door\" { horizon = 500, control_freq = 20 }\n  signal hinge: scalar = obs.hinge_qpos\n  signal to_handle: vec3 = obs.handle_to_eef_pos\n",
    );
    let mut n = 4;
    let mut i = 0;
    while n < lines - 4 {
        let k = i % 9 + 1;
        s.push_str(&format!(
            "  // group {i}: θ ≤ 0.3 rad\n  signal d{i}: scalar = norm(to_handle) * {k}\n  signal v{i}: vec3 = to_handle * 0.{k}\n  spec reach{i} = eventually (d{i} < 0.2)\n  spec open{i} = eventually[0, 2.5s] (hinge >= 0.3)\n  spec keep{i} = always[0, 40] (norm(v{i}) < 0.{k} || hinge > {k})\n  spec fast{i} = always (first_time(d{i} < 0.05) <= 50)\n\n"
        ));
        n += 8;
        i += 1;
    }
    s.push_str("  demos { count = 5 }\n  reward { model = mlp[16, 16] }\n  learn { algo = tqc, timesteps = 5e6 }\n}\n");
    s
}

fn wait_diagnostics(conn: &Connection, version: i64) -> usize {
    loop {
        match conn.receiver.recv_timeout(Duration::from_secs(30)) {
            Ok(Message::Notification(n))
                if n.method == "textDocument/publishDiagnostics"
                    && n.params["version"] == version =>
            {
                return n.params["diagnostics"].as_array().map_or(0, Vec::len);
            }
            Ok(_) => {}
            Err(e) => panic!("no diagnostics: {e}"),
        }
    }
}

fn main() {
    let (server, client) = Connection::memory();
    // No debounce: the benchmark times the check and the publish of each edit, not the
    // editor-facing delay.
    let opts = stlc_lsp::server::Options {
        debounce: std::time::Duration::ZERO,
        ..Default::default()
    };
    let handle = std::thread::spawn(move || stlc_lsp::server::serve_with(&server, opts));
    let send = |m: Message| client.sender.send(m).unwrap();
    send(Message::Request(Request::new(
        RequestId::from(1),
        "initialize".into(),
        json!({ "capabilities": { "textDocument": { "publishDiagnostics": { "relatedInformation": true } } } }),
    )));
    let _ = client.receiver.recv().unwrap();
    send(Message::Notification(Notification::new(
        "initialized".into(),
        json!({}),
    )));

    let text = generate(1000);
    let lines = text.lines().count();
    let uri = "untitled:big.task";
    send(Message::Notification(Notification::new(
        "textDocument/didOpen".into(),
        json!({ "textDocument": { "uri": uri, "languageId": "stl-task", "version": 1, "text": text } }),
    )));
    assert_eq!(
        wait_diagnostics(&client, 1),
        0,
        "the generated task checks clean"
    );

    // `obs.hinge_qpos` on line 2: replace its `q` with `x` and back.
    let line = 2u32;
    let col = text.lines().nth(2).unwrap().find("qpos").unwrap() as u32;
    let iters: usize = std::env::var("STLC_BENCH_ITERS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(100);
    let mut times = Vec::with_capacity(iters);
    for i in 0..iters {
        let version = i as i64 + 2;
        let ch = if i % 2 == 0 { "x" } else { "q" };
        let change: Value = json!({
            "textDocument": { "uri": uri, "version": version },
            "contentChanges": [ { "range": {
                "start": { "line": line, "character": col },
                "end": { "line": line, "character": col + 1 } }, "text": ch } ]
        });
        let t = Instant::now();
        send(Message::Notification(Notification::new(
            "textDocument/didChange".into(),
            change,
        )));
        let n = wait_diagnostics(&client, version);
        times.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(
            n > 0,
            i % 2 == 0,
            "the broken name is reported, the fixed one is not"
        );
    }
    times.sort_by(f64::total_cmp);
    println!(
        "lsp: diagnostics after an edit of a {lines}-line task ({} KiB), {iters} edits: min {:.2} ms, median {:.2} ms, max {:.2} ms (target < 20 ms)",
        text.len() / 1024,
        times[0],
        times[times.len() / 2],
        times[times.len() - 1]
    );

    send(Message::Request(Request::new(
        RequestId::from(2),
        "shutdown".into(),
        Value::Null,
    )));
    send(Message::Notification(Notification::new(
        "exit".into(),
        Value::Null,
    )));
    let _ = handle.join();
}
