//! Robustness evaluation of lowered stlc specifications: offline robustness signals,
//! prefix robustness, online monitoring, PeGLearn graphs and PGA. Lands with the runtime
//! issue; the compiler's checked tree (`stlc_compiler::hir`) is its input.
