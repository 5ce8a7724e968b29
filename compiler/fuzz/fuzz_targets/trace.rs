//! `cargo fuzz run trace` (from compiler/): any bytes as a trace file for `stlc eval`,
//! read as CSV and as `.npz`, then checked against a vec3 and a scalar signal.
#![no_main]
use libfuzzer_sys::fuzz_target;
use stlc_cli::tracefile;
use stlc_compiler::types::Ty;

fuzz_target!(|data: &[u8]| {
    let declared = [("v".to_string(), Ty::Vec(3)), ("x".to_string(), Ty::Scalar)];
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(t) = tracefile::read_csv(text) {
            let _ = t.check_shapes(&declared);
            let _ = t.signals();
        }
    }
    if let Ok(t) = tracefile::read_npz(data) {
        let _ = t.check_shapes(&declared);
    }
});
