//! `stlc lsp`: the language server.
//!
//! It speaks the Language Server Protocol over stdio through rust-analyzer's
//! `lsp-server` transport and reuses the compiler front end: the diagnostics are those of
//! `stlc check` (same codes and messages), and hovers, completion and navigation read the
//! error-tolerant parse, so a half-typed file still gets all of them.
//!
//! - [`server`]: the message loop, initialisation, shutdown and dispatch;
//! - [`document`]: open documents, full and incremental sync, UTF-16 positions;
//! - [`analysis`]: check, parse and index one version of a document;
//! - [`checked`]: the checked form of each spec, even when the file has other errors;
//! - [`diagnostics`]: compiler diagnostics as LSP diagnostics;
//! - [`hover`], [`completion`], [`navigation`], [`symbols`]: the features;
//! - formatting is [`crate::format`], shared with `stlc fmt`.

pub mod analysis;
pub mod checked;
pub mod completion;
pub mod diagnostics;
pub mod document;
pub mod hover;
pub mod index;
pub mod navigation;
pub mod server;
pub mod symbols;

pub use server::{capabilities, serve, Exit};

/// Runs the server on stdin/stdout until the client says `exit`. Returns the process
/// exit code: 0 after `shutdown` then `exit`, 1 otherwise (as the protocol specifies).
pub fn run_stdio() -> u8 {
    let (conn, io_threads) = lsp_server::Connection::stdio();
    let exit = serve(&conn);
    drop(conn);
    let joined = io_threads.join();
    match (exit, joined) {
        (Ok(Exit::Clean), _) => 0,
        (Ok(_), _) => 1,
        (Err(e), _) => {
            eprintln!("stlc lsp: {e}");
            1
        }
    }
}
