//! AL-STL's deterministic core (Puranic, Deshmukh, Nikolaidis, *Signal Temporal
//! Logic-Guided Apprenticeship Learning*, IROS 2024, arXiv 2311.05084; docs/algorithm.md).
//!
//! - [`peglearn`]: per-trajectory performance graphs, the global graph and the spec
//!   weights (PeGLearn, the paper's §3.2), the performance-graph advantage
//!   PGA = N − λ·E (Eq. 1), and the frontier update of Algorithm 1 (§4.2.1).
//! - [`reward`]: the learned reward's forward passes (MLP, Gaussian-process mean) as the
//!   training loop calls them once per environment step.
//!
//! Nothing here evaluates STL: the robustness values come in as numbers (from
//! `stlc-runtime`), so the crate has no dependency on the robustness runtime.

pub mod peglearn;
pub mod reward;

pub use peglearn::{
    ancestors, cumulative_fitness, edge_sum, global_graph, local_graph, node_sum, node_weights,
    peglearn, pga, softmax, update_frontier, Argument, Edge, FrontierUpdate, Member, PegError,
    PegLearn, PerformanceGraph, Statistic, UpdateStrategy,
};
