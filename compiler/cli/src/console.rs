//! Writing to stdout and stderr without ever panicking.
//!
//! `println!` panics when stdout is gone ("failed printing to stdout"): `stlc check
//! --format json | head -c 10` closes the pipe early, `stlc show X > /dev/full` fills the
//! disk. Every line the CLI prints goes through [`out!`] / [`outln!`] / [`errln!`]
//! instead, with these rules:
//!
//! - stdout closed by the reader (broken pipe): the rest of the output is dropped
//!   quietly and the command finishes with its own exit code, as `grep`/`rg` do;
//! - any other stdout error (a full disk, an I/O error): one line on stderr naming it,
//!   and the process exits with code 2 at once, since the output it exists for is lost;
//! - stderr errors are ignored: there is nowhere left to report them.

use std::fmt::Arguments;
use std::io::{ErrorKind, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once the reader of stdout has gone away.
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// The exit code after a failed write to stdout.
const EXIT_IO: i32 = 2;

/// Writes to stdout; see the module docs for what happens on failure.
pub fn write_out(args: Arguments<'_>) {
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let result = std::io::stdout().lock().write_fmt(args);
    if let Err(e) = result {
        failed(e);
    }
}

/// Flushes stdout before the process exits (a last `print!` without a newline is still
/// buffered, and its error would otherwise be lost).
pub fn flush_out() {
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    if let Err(e) = std::io::stdout().lock().flush() {
        failed(e);
    }
}

fn failed(e: std::io::Error) {
    if e.kind() == ErrorKind::BrokenPipe {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
        return;
    }
    write_err(format_args!("error: cannot write to stdout: {e}\n"));
    std::process::exit(EXIT_IO);
}

/// Writes to stderr, ignoring failures.
pub fn write_err(args: Arguments<'_>) {
    let _ = std::io::stderr().lock().write_fmt(args);
}

/// `print!` that never panics.
macro_rules! out {
    ($($arg:tt)*) => { $crate::console::write_out(format_args!($($arg)*)) };
}

/// `println!` that never panics.
macro_rules! outln {
    () => { $crate::console::write_out(format_args!("\n")) };
    ($($arg:tt)*) => {
        $crate::console::write_out(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `eprintln!` that never panics.
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::console::write_err(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// `eprint!` that never panics.
macro_rules! err {
    ($($arg:tt)*) => { $crate::console::write_err(format_args!($($arg)*)) };
}

pub(crate) use {err, errln, out, outln};
