//! `stlc lsp`: the language server.
//!
//! It speaks the Language Server Protocol over stdio through its own transport (into
//! the message types and channels of rust-analyzer's `lsp-server`) and reuses the compiler front end: the diagnostics are those of
//! `stlc check` (same codes and messages), and hovers, completion and navigation read the
//! error-tolerant parse, so a half-typed file still gets all of them.
//!
//! - [`transport`]: the stdio threads; [`framing`] cuts the input into bodies and
//!   [`jsonrpc`] checks them, so no input can crash the server or make it allocate
//!   without bound;
//! - [`server`]: the message loop, initialisation, shutdown, dispatch and debouncing;
//! - [`document`]: open documents, full and incremental sync, UTF-16 positions;
//! - [`analysis`]: check, parse and index one version of a document;
//! - [`checked`]: the checked form of each spec, even when the file has other errors;
//! - [`diagnostics`]: compiler diagnostics as LSP diagnostics;
//! - [`hover`], [`completion`], [`navigation`], [`symbols`], [`quick_fixes`]: the features;
//! - formatting is [`stlc_compiler::format`], shared with `stlc fmt`.

pub mod analysis;
pub mod checked;
pub mod completion;
pub mod diagnostics;
pub mod document;
pub mod framing;
pub mod hover;
pub mod index;
pub mod jsonrpc;
pub mod navigation;
pub mod quick_fixes;
pub mod server;
pub mod symbols;
pub mod transport;

pub use server::{capabilities, serve, serve_with, Exit, Options};

/// Runs the server on stdin/stdout until the client says `exit`. Returns the process
/// exit code: 0 after `shutdown` then `exit`, 1 otherwise (as the protocol specifies).
pub fn run_stdio() -> u8 {
    let (conn, transport) = transport::stdio();
    let exit = serve(&conn);
    drop(conn);
    if let Err(e) = transport.join() {
        eprintln!("stlc lsp: writing to the client failed: {e}");
    }
    match exit {
        Ok(Exit::Clean) => 0,
        Ok(_) => 1,
        Err(e) => {
            eprintln!("stlc lsp: {e}");
            1
        }
    }
}
