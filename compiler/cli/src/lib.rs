//! The parts of the `stlc` command line that tests and fuzzers use on their own: the
//! trace-file reader of `stlc eval`.

pub mod tracefile;
