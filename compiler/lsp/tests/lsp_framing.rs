//! The stdio transport under arbitrary input: the real transport threads and server loop
//! in process, fed from memory. Whatever the bytes, nothing panics, the session ends
//! when the input does, every well-formed request is answered exactly once, and a
//! request after the hostile part is answered (the session went on).

use std::collections::HashMap;
use std::io::{Cursor, Write};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use proptest::prelude::*;
use serde_json::{json, Value};
use stlc_lsp::framing::{Event, FrameReader};
use stlc_lsp::{jsonrpc, serve_with, transport, Options};

/// The message bound in these tests: small, so that oversized bodies are cheap.
const LIMIT: usize = 512;

#[derive(Clone, Default)]
struct Shared(Arc<Mutex<Vec<u8>>>);

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Runs a whole session on `input`; the messages the server wrote and its notes.
fn session(input: Vec<u8>) -> (Vec<Value>, Vec<String>) {
    let out = Shared::default();
    let notes = Arc::new(Mutex::new(Vec::new()));
    let log = notes.clone();
    let (conn, threads) = transport::spawn(
        Cursor::new(input),
        out.clone(),
        LIMIT,
        Arc::new(move |l: &str| log.lock().unwrap().push(l.to_string())),
    );
    let opts = Options {
        debounce: Duration::ZERO,
        ..Options::default()
    };
    serve_with(&conn, opts).expect("the server loop ends normally");
    drop(conn);
    threads.join_all().expect("no transport thread panics");
    let bytes = out.0.lock().unwrap().clone();
    let notes = notes.lock().unwrap().clone();
    (parse_output(&bytes), notes)
}

/// The server's own output, which must always be well framed.
fn parse_output(mut b: &[u8]) -> Vec<Value> {
    let mut out = Vec::new();
    while !b.is_empty() {
        let end = b
            .windows(4)
            .position(|w| w == b"\r\n\r\n")
            .expect("a header");
        let header = std::str::from_utf8(&b[..end]).unwrap();
        let len: usize = header
            .strip_prefix("Content-Length: ")
            .expect("Content-Length")
            .parse()
            .unwrap();
        let body = &b[end + 4..end + 4 + len];
        out.push(serde_json::from_slice(body).expect("the server writes JSON"));
        b = &b[end + 4 + len..];
    }
    out
}

fn frame(body: &[u8]) -> Vec<u8> {
    let mut f = format!("Content-Length: {}\r\n\r\n", body.len()).into_bytes();
    f.extend_from_slice(body);
    f
}

fn request(id: i64, method: &str) -> Vec<u8> {
    let params = json!({ "textDocument": { "uri": "untitled:x.task" }, "position": { "line": 0, "character": 0 } });
    json!({ "jsonrpc": "2.0", "id": id, "method": method, "params": params })
        .to_string()
        .into_bytes()
}

/// One piece of a hostile session.
#[derive(Debug, Clone)]
enum Piece {
    /// A well-formed request, which must be answered.
    Request { method: bool },
    /// A well-formed notification.
    Notification(u8),
    /// Bytes that are not a header.
    Junk(Vec<u8>),
    /// A correctly framed body that is not a message.
    Body(Vec<u8>),
    /// A request whose `Content-Length` is `cut` bytes short.
    Short { cut: usize },
    /// A request whose `Content-Length` is `extra` bytes long.
    Long { extra: usize },
    /// A body over the bound.
    Oversized(usize),
    /// A length over the bound and no body.
    HugeLength(u64),
    /// A header block that is not one.
    BadHeader(Vec<u8>),
}

fn junk() -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(any::<u8>(), 1..200).prop_filter("no header in it", |b| {
        !String::from_utf8_lossy(b)
            .to_ascii_lowercase()
            .contains("content-length")
    })
}

fn piece() -> impl Strategy<Value = Piece> {
    let bodies = prop_oneof![
        Just(b"{not json".to_vec()),
        Just(b"{}".to_vec()),
        Just(b"[]".to_vec()),
        Just(br#"[{"jsonrpc":"2.0","id":1,"method":"shutdown"}]"#.to_vec()),
        Just(br#"{"jsonrpc":"2.0","id":{"a":1},"method":"shutdown"}"#.to_vec()),
        Just(br#"{"jsonrpc":"2.0","id":null,"method":"shutdown"}"#.to_vec()),
        Just(br#"{"jsonrpc":"2.0","id":1.5,"method":"exit"}"#.to_vec()),
        Just(br#"{"jsonrpc":"2.0","method":7}"#.to_vec()),
        Just(b"{\"jsonrpc\":\"2.0\",\"method\":\"\xff\"}".to_vec()),
        Just(br#"{"jsonrpc":"2.0","id":5,"error":"no"}"#.to_vec()),
        Just(Vec::new()),
        junk(),
    ];
    prop_oneof![
        3 => any::<bool>().prop_map(|method| Piece::Request { method }),
        1 => (0u8..3).prop_map(Piece::Notification),
        2 => junk().prop_map(Piece::Junk),
        3 => bodies.prop_map(Piece::Body),
        1 => (1usize..40).prop_map(|cut| Piece::Short { cut }),
        1 => (1usize..400).prop_map(|extra| Piece::Long { extra }),
        1 => (LIMIT + 1..LIMIT * 4).prop_map(Piece::Oversized),
        1 => prop_oneof![Just(u64::MAX), Just(99_999_999_999_999u64), (LIMIT as u64 + 1..1 << 40)]
            .prop_map(Piece::HugeLength),
        1 => prop_oneof![
            Just(b"Content-Length: 5\r\nnonsense\r\n\r\n".to_vec()),
            Just(b"Content-Length: -3\r\n\r\n".to_vec()),
            Just(b"Content-Length: 2\r\n\r".to_vec()),
            Just(b"Content-Type: x\r\n\r\n".to_vec()),
        ]
        .prop_map(Piece::BadHeader),
    ]
}

/// The session's bytes, and the ids of the well-formed requests in it.
fn render(pieces: &[Piece]) -> (Vec<u8>, Vec<i64>) {
    let mut input = frame(
        json!({ "jsonrpc": "2.0", "id": 0, "method": "initialize", "params": { "capabilities": {} } })
            .to_string()
            .as_bytes(),
    );
    let mut ids = vec![0];
    let mut next = 1000;
    for p in pieces {
        next += 1;
        match p {
            Piece::Request { method } => {
                let m = if *method {
                    "textDocument/hover"
                } else {
                    "no/such/method"
                };
                input.extend(frame(&request(next, m)));
                ids.push(next);
            }
            Piece::Notification(k) => {
                let n = match k {
                    0 => {
                        json!({ "jsonrpc": "2.0", "method": "textDocument/didOpen", "params": { "textDocument": {
                        "uri": "untitled:x.task", "languageId": "stl-task", "version": 1, "text": "task t {" } } })
                    }
                    1 => {
                        json!({ "jsonrpc": "2.0", "method": "$/cancelRequest", "params": { "id": 3 } })
                    }
                    _ => {
                        json!({ "jsonrpc": "2.0", "method": "textDocument/didChange", "params": { "nonsense": 1 } })
                    }
                };
                input.extend(frame(n.to_string().as_bytes()));
            }
            Piece::Junk(b) => input.extend(b),
            Piece::Body(b) => input.extend(frame(b)),
            Piece::Short { cut } => {
                let body = request(-next, "textDocument/hover");
                let len = body.len().saturating_sub(*cut);
                input.extend(format!("Content-Length: {len}\r\n\r\n").into_bytes());
                input.extend(body);
            }
            Piece::Long { extra } => {
                let body = request(-next, "textDocument/hover");
                input
                    .extend(format!("Content-Length: {}\r\n\r\n", body.len() + extra).into_bytes());
                input.extend(body);
            }
            Piece::Oversized(n) => {
                input.extend(format!("Content-Length: {n}\r\n\r\n").into_bytes());
                input.extend(std::iter::repeat_n(b'x', *n));
            }
            Piece::HugeLength(n) => {
                input.extend(format!("Content-Length: {n}\r\n\r\n").into_bytes())
            }
            Piece::BadHeader(b) => input.extend(b),
        }
    }
    // The request after the hostile part.
    input.extend(frame(&request(999_999, "textDocument/hover")));
    ids.push(999_999);
    (input, ids)
}

fn answers(messages: &[Value]) -> HashMap<i64, Vec<&Value>> {
    let mut by_id: HashMap<i64, Vec<&Value>> = HashMap::new();
    for m in messages {
        if let Some(id) = m.get("id").and_then(Value::as_i64) {
            by_id.entry(id).or_default().push(m);
        }
    }
    by_id
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn hostile_sessions_answer_every_request(pieces in proptest::collection::vec(piece(), 0..12)) {
        let (input, ids) = render(&pieces);
        let (messages, notes) = session(input);
        let by_id = answers(&messages);
        for id in &ids {
            let got = by_id.get(id).map_or(0, Vec::len);
            prop_assert_eq!(got, 1, "request {} answered {} times; notes: {:?}", id, got, notes);
            let r = by_id[id][0];
            // A hover in a document that is not open is null; an unknown method is -32601.
            // Anything else (such as "shutting down") means a bad frame got through.
            let ok = r.get("result").is_some() || r["error"]["code"] == -32601;
            prop_assert!(ok, "request {} got {}", id, r);
        }
        // The transport notes every frame that is certainly bad (junk may be blank
        // lines or stray headers, which are not worth a note).
        let clean = pieces.iter().all(|p| matches!(p, Piece::Request { .. } | Piece::Notification(_)));
        let bad = pieces.iter().any(|p| match p {
            Piece::Body(_) | Piece::Short { .. } | Piece::Long { .. } | Piece::Oversized(_) | Piece::HugeLength(_) => true,
            Piece::BadHeader(b) => !b.starts_with(b"Content-Type"),
            _ => false,
        });
        if clean {
            prop_assert!(notes.is_empty(), "notes on a clean session: {:?}", notes);
        }
        if bad {
            prop_assert!(!notes.is_empty(), "a bad frame without a note");
        }
        // Every error reply the transport made is an error with a code.
        for m in &messages {
            if m.get("id") == Some(&Value::Null) {
                prop_assert!(m["error"]["code"].is_i64(), "{}", m);
            }
        }
    }

    #[test]
    fn arbitrary_bytes_never_panic_the_reader(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        let mut r = FrameReader::with_limit(&bytes[..], LIMIT);
        for _ in 0..=bytes.len() + 1 {
            match r.next_event().unwrap() {
                Event::End { .. } => return Ok(()),
                Event::Body(b) => { let _ = jsonrpc::decode(&b); }
                Event::Bad { body: Some(b), .. } => { let _ = jsonrpc::id_of(&b); }
                _ => {}
            }
        }
        prop_assert!(false, "the reader did not reach the end");
    }

    #[test]
    fn a_damaged_stream_recovers_before_the_last_request(
        pieces in proptest::collection::vec(any::<bool>(), 1..6),
        damage in proptest::collection::vec((any::<prop::sample::Index>(), 0u8..3, any::<u8>()), 1..4),
    ) {
        // Well-formed requests with bytes flipped, inserted or deleted, then two
        // untouched requests: the last one is always answered.
        let mut input = Vec::new();
        for (i, m) in pieces.iter().enumerate() {
            let method = if *m { "textDocument/hover" } else { "no/such/method" };
            input.extend(frame(&request(i as i64 + 1, method)));
        }
        for (at, op, byte) in &damage {
            let i = at.index(input.len());
            match op {
                0 => input[i] = *byte,
                1 => input.insert(i, *byte),
                _ => { input.remove(i); }
            }
        }
        let mut head = frame(
            json!({ "jsonrpc": "2.0", "id": 0, "method": "initialize", "params": { "capabilities": {} } })
                .to_string()
                .as_bytes(),
        );
        head.extend(input);
        head.extend(frame(&request(999_998, "textDocument/hover")));
        head.extend(frame(&request(999_999, "textDocument/hover")));
        let (messages, notes) = session(head);
        let by_id = answers(&messages);
        prop_assert_eq!(by_id.get(&999_999).map_or(0, Vec::len), 1, "notes: {:?}", notes);
    }
}
