//! `cargo fuzz run check` (from compiler/): any bytes through the whole task checker.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let out = stlc_compiler::check_source(text, None);
        for d in &out.diagnostics {
            assert!(d.span.end as usize <= text.len());
        }
    }
});
