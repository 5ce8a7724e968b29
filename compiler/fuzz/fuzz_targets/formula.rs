//! `cargo fuzz run formula` (from compiler/): any bytes as an ad-hoc formula.
#![no_main]
use libfuzzer_sys::fuzz_target;
use stlc_compiler::types::Ty;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let signals = [("x".to_string(), Ty::Scalar), ("v".to_string(), Ty::Vec(3))];
        let _ = stlc_compiler::compile_formula(text, &signals, Some(0.05));
    }
});
