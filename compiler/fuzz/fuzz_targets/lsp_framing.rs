//! `cargo fuzz run lsp_framing` (from compiler/): any bytes through the language
//! server's framing and message checks, as its stdio reader sees them.
#![no_main]
use libfuzzer_sys::fuzz_target;
use stlc_lsp::framing::{Event, FrameReader};
use stlc_lsp::jsonrpc;

fuzz_target!(|data: &[u8]| {
    // A small bound, so that oversized bodies are reached.
    let mut r = FrameReader::with_limit(data, 4096);
    // Every event but the end consumes input: more events than bytes is a hang.
    for _ in 0..=data.len() + 1 {
        match r.next_event().expect("reading from memory cannot fail") {
            Event::End { .. } => return,
            Event::Body(b) => {
                let _ = jsonrpc::decode(&b);
            }
            Event::Bad { body: Some(b), .. } => {
                let _ = jsonrpc::id_of(&b);
            }
            _ => {}
        }
    }
    panic!("the reader made no progress");
});
