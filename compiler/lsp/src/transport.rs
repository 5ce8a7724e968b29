//! The stdio transport: a reader thread that frames ([`super::framing`]) and checks
//! ([`super::jsonrpc`]) what the client sends, and a writer thread, joined to the server
//! loop by the channels of an `lsp_server::Connection`.
//!
//! Unlike `lsp_server::Connection::stdio()`, no input ends the session but the end of
//! the input (or `exit`): each bad frame gets a line on stderr, an error reply when the
//! client meant it as a message, and the reader carries on with the next header.
//! The channels are bounded, so a client that floods the server or never reads its
//! replies is slowed down instead of filling the memory.

use std::io::{self, Read, Write};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::{self, JoinHandle};

use crossbeam_channel::Sender;
use lsp_server::{Connection, ErrorCode, Message};

use super::framing::{self, Event, FrameReader};
use super::jsonrpc;

/// Messages read ahead of the server loop.
const INCOMING: usize = 16;
/// Messages the server may queue before it waits for the writer.
const OUTGOING: usize = 16;

/// Where the transport's notes go: stderr for `stlc lsp`, a list in tests.
pub type Log = Arc<dyn Fn(&str) + Send + Sync>;

/// The transport's threads.
pub struct Transport {
    reader: JoinHandle<()>,
    writer: JoinHandle<io::Result<()>>,
}

impl Transport {
    /// Waits for the writer to send everything the server queued (call after dropping
    /// the connection), and for the reader when it has stopped (after `exit` or the end
    /// of the input; a reader still waiting on a client that keeps its end open is left
    /// to the end of the process).
    pub fn join(self) -> io::Result<()> {
        let written = self
            .writer
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the writer thread panicked")));
        if self.reader.is_finished() {
            let _ = self.reader.join();
        }
        written
    }

    /// Waits for both threads (tests, whose input ends).
    pub fn join_all(self) -> io::Result<()> {
        let Transport { reader, writer } = self;
        let read = reader.join();
        let written = writer
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the writer thread panicked")));
        read.map_err(|_| io::Error::other("the reader thread panicked"))?;
        written
    }
}

/// The transport over stdin and stdout, with notes on stderr.
pub fn stdio() -> (Connection, Transport) {
    spawn(
        io::stdin(),
        io::BufWriter::new(io::stdout()),
        framing::MAX_MESSAGE,
        Arc::new(|line| eprintln!("stlc lsp: {line}")),
    )
}

/// The transport over any byte streams, with a message bound of `max_message` bytes.
pub fn spawn<R, W>(input: R, output: W, max_message: usize, log: Log) -> (Connection, Transport)
where
    R: Read + Send + 'static,
    W: Write + Send + 'static,
{
    let output = Arc::new(Mutex::new(output));
    let (to_server, from_client) = crossbeam_channel::bounded::<Message>(INCOMING);
    let (to_client, from_server) = crossbeam_channel::bounded::<Message>(OUTGOING);
    let out = output.clone();
    let writer = thread::Builder::new()
        .name("stlc-lsp-writer".into())
        .spawn(move || {
            for msg in from_server {
                msg.write(&mut *lock(&out))?;
            }
            Ok(())
        })
        .expect("spawn the writer thread");
    let reader = thread::Builder::new()
        .name("stlc-lsp-reader".into())
        .spawn(move || {
            let frames = FrameReader::with_limit(input, max_message);
            let r = catch_unwind(AssertUnwindSafe(|| {
                read_loop(frames, &to_server, &output, &*log)
            }));
            if r.is_err() {
                log("the message reader failed; ending the session");
            }
        })
        .expect("spawn the reader thread");
    (
        Connection {
            sender: to_client,
            receiver: from_client,
        },
        Transport { reader, writer },
    )
}

fn lock<W>(m: &Mutex<W>) -> MutexGuard<'_, W> {
    // A panic while writing leaves a half-written frame at worst; keep going.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

fn read_loop<R: Read, W: Write>(
    mut frames: FrameReader<R>,
    to_server: &Sender<Message>,
    output: &Mutex<W>,
    log: &dyn Fn(&str),
) {
    let reply = |id: &serde_json::Value, code: i32, message: &str| {
        let body = jsonrpc::error_response(id, code, message);
        let mut w = lock(output);
        // A client that closed its input is gone; the reader notices at the next read.
        let _ = write!(w, "Content-Length: {}\r\n\r\n{body}", body.len()).and_then(|_| w.flush());
    };
    loop {
        let event = match frames.next_event() {
            Ok(e) => e,
            Err(e) => {
                log(&format!("reading the input failed: {e}"));
                return;
            }
        };
        match event {
            Event::Body(body) => match jsonrpc::decode(&body) {
                Ok(msg) => {
                    let exit = matches!(&msg, Message::Notification(n) if n.method == "exit");
                    if to_server.send(msg).is_err() || exit {
                        return;
                    }
                }
                Err(r) => {
                    let what = if r.reply { "rejected" } else { "ignored" };
                    log(&format!(
                        "{what} a message of {} bytes ({}): {}",
                        body.len(),
                        r.code,
                        r.message
                    ));
                    if r.reply {
                        reply(&r.id, r.code, &r.message);
                    }
                }
            },
            Event::Bad {
                why,
                reply: answer,
                body,
            } => {
                log(&format!("bad frame: {why}"));
                if answer {
                    let id = body.map_or(serde_json::Value::Null, |b| jsonrpc::id_of(&b));
                    reply(&id, ErrorCode::InvalidRequest as i32, &why);
                }
            }
            Event::Skipped { bytes } => {
                log(&format!(
                    "skipped {bytes} bytes that are not part of a message (no `Content-Length:` header)"
                ));
            }
            Event::End { why } => {
                if let Some(why) = why {
                    log(&why);
                }
                return;
            }
        }
    }
}
