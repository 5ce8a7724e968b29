//! Robustness evaluation of lowered stlc specifications.
//!
//! - [`eval`]: offline, the whole robustness signal ρ(φ, τ, t) for every t, O(N) per
//!   node whatever the window widths.
//! - [`incremental`]: prefix robustness p_t = ρ(φ, τ[0..=t], 0) for every t, and the
//!   online monitor, both by recomputing only what a new sample can change.
//! - [`clocked`]: every node's signal under a [`clock::Clock`], for traces with
//!   timestamps (irregular sampling) and for [`explain`]: the sub-formula and sample
//!   that decide each spec's robustness.
//! - [`normalize`](mod@normalize): robustness into [−Δ, Δ].
//!
//! The input is a [`program::Program`], which the compiler produces. AL-STL's own
//! computations (PeGLearn, PGA, the frontier update, the reward kernels) are not
//! robustness: they live in the `stlc-alstl` crate.

// The kernels index several buffers at offsets from one loop variable; iterator chains
// would hide the window arithmetic that the comments explain.
#![allow(clippy::needless_range_loop)]

pub mod arith;
pub mod clock;
pub mod clocked;
pub mod eval;
pub mod explain;
pub mod incremental;
pub mod kernels;
pub mod normalize;
pub mod program;
pub mod trace;
pub mod vector;

pub use clock::{Clock, Timeline, TimesError};
pub use clocked::{evaluate_clocked, node_signals};
pub use eval::{evaluate, try_evaluate, try_evaluate_with, Evaluator};
pub use explain::{explain, Cause, Explanation, Step};
pub use incremental::{prefix_robustness, Incremental, Monitor};
pub use normalize::{normalize, Normalization};
pub use program::{Input, InputKind, NodeId, Op, Program, Root, Window};
pub use trace::{Trace, TraceError};
