//! The deterministic parts of PeGLearn and AL-STL: performance graphs, the
//! performance-graph advantage (PGA), spec weights and the frontier update.
//!
//! Every function takes normalised robustness values ν_i = ρ̃(φ_i, τ) ∈ [−Δ, Δ]
//! (see [`crate::normalize`](mod@crate::normalize)), one `f64` per spec, and is pure: no I/O, no randomness,
//! no panics. Bad input (NaN, an empty vector, mismatched lengths, λ ∉ [0, 1), …) is
//! reported as a [`PegError`].
//!
//! - [`local_graph`], [`node_sum`], [`edge_sum`], [`pga`]: one trajectory's performance
//!   graph G_τ and PGA(τ) = N_τ − λ·E_τ (AL-STL eq. 1).
//! - [`global_graph`], [`node_weights`], [`softmax`], [`cumulative_fitness`],
//!   [`peglearn`]: the global graph over a set of trajectories, node weights
//!   w(φ) = |Φ| − |ancestors(φ)|, spec weights w_Φ = softmax(w) and r_τ = ρ̃(τ)ᵀ w_Φ.
//! - [`update_frontier`]: Algorithm 1's `Update` (replace, strategic merge, naive merge)
//!   with a buffer of size p, and its convergence test.
//!
//! Nodes are numbered by their position in the value vector (spec 0 is φ1).

use std::fmt;

/// Which argument an error is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Argument {
    /// The robustness values of one trajectory (one per spec).
    Values,
    /// A set of trajectories.
    Trajectories,
    /// The spec weights given to [`cumulative_fitness`] or the scores given to [`softmax`].
    Weights,
    /// The frontier's PGAs.
    Frontier,
    /// The candidate's PGAs.
    Candidate,
}

impl fmt::Display for Argument {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Argument::Values => "values",
            Argument::Trajectories => "trajectories",
            Argument::Weights => "weights",
            Argument::Frontier => "frontier PGAs",
            Argument::Candidate => "candidate PGAs",
        })
    }
}

/// Why a PeGLearn or PGA computation was refused.
#[derive(Debug, Clone, PartialEq)]
pub enum PegError {
    /// The input has no elements (no specs, no trajectories, an empty buffer).
    Empty(Argument),
    /// Vector `row` of `input` has `found` elements where `expected` were needed.
    Length {
        input: Argument,
        row: usize,
        expected: usize,
        found: usize,
    },
    /// Element `index` of vector `row` of `input` is NaN or infinite. For a single vector
    /// `row` is 0.
    NotFinite {
        input: Argument,
        row: usize,
        index: usize,
        value: f64,
    },
    /// λ must lie in [0, 1).
    Lambda(f64),
    /// The tie tolerance ε must be finite and ≥ 0.
    Tolerance(f64),
    /// The convergence threshold η must be finite and ≥ 0.
    Threshold(f64),
    /// The buffer size p must be ≥ 1.
    BufferSize,
    /// Edge `edge` names node `node`, but the graph has only `n` nodes.
    NodeOutOfRange { edge: usize, node: usize, n: usize },
    /// The edges contain a directed cycle through `node` (a self-loop included).
    Cycle { node: usize },
}

impl fmt::Display for PegError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PegError::Empty(input) => write!(f, "the {input} are empty"),
            PegError::Length {
                input,
                row,
                expected,
                found,
            } => write!(
                f,
                "{input}: vector {row} has {found} elements, expected {expected}"
            ),
            PegError::NotFinite {
                input,
                row,
                index,
                value,
            } => write!(f, "{input}: element {index} of vector {row} is {value}"),
            PegError::Lambda(l) => write!(f, "λ = {l} is not in [0, 1)"),
            PegError::Tolerance(e) => write!(f, "tie tolerance ε = {e} is not finite and ≥ 0"),
            PegError::Threshold(e) => {
                write!(f, "convergence threshold η = {e} is not finite and ≥ 0")
            }
            PegError::BufferSize => write!(f, "the buffer size p must be at least 1"),
            PegError::NodeOutOfRange { edge, node, n } => {
                write!(f, "edge {edge} names node {node}, but there are {n} nodes")
            }
            PegError::Cycle { node } => write!(f, "the edges have a cycle through node {node}"),
        }
    }
}

impl std::error::Error for PegError {}

// ---------------------------------------------------------------------------------------
// Validation

fn check_vector(input: Argument, row: usize, xs: &[f64]) -> Result<(), PegError> {
    if xs.is_empty() {
        return Err(PegError::Empty(input));
    }
    match xs.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(PegError::NotFinite {
            input,
            row,
            index,
            value: xs[index],
        }),
        None => Ok(()),
    }
}

fn check_lambda(lambda: f64) -> Result<(), PegError> {
    if (0.0..1.0).contains(&lambda) {
        Ok(())
    } else {
        Err(PegError::Lambda(lambda))
    }
}

fn check_tolerance(eps: f64) -> Result<(), PegError> {
    if eps.is_finite() && eps >= 0.0 {
        Ok(())
    } else {
        Err(PegError::Tolerance(eps))
    }
}

// ---------------------------------------------------------------------------------------
// Performance graphs

/// A directed edge `from → to` of a performance graph. In a graph built from values,
/// `weight = ν_from − ν_to > ε`: the amount by which `to` must improve to match `from`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edge {
    pub from: usize,
    pub to: usize,
    pub weight: f64,
}

/// A performance graph: node i is spec φ_{i+1} with value `values[i]`; `edges` holds
/// every pair with `values[from] − values[to] > ε`, in lexicographic (`from`, `to`)
/// order. Edges always point from a strictly higher value to a strictly lower one, so
/// the graph is acyclic.
///
/// For a local graph G_τ, `values` are ρ̃(τ); for the global graph, the per-spec means
/// over the trajectories (see [`global_graph`]).
#[derive(Debug, Clone, PartialEq)]
pub struct PerformanceGraph {
    pub values: Vec<f64>,
    pub edges: Vec<Edge>,
}

impl PerformanceGraph {
    /// The number of nodes (specs).
    pub fn len(&self) -> usize {
        self.values.len()
    }

    /// Whether the graph has no nodes (never true for a graph built by this module).
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }

    /// The ancestors of each node, ascending; see [`ancestors`].
    pub fn ancestors(&self) -> Result<Vec<Vec<usize>>, PegError> {
        ancestors(self.len(), &self.edges)
    }

    /// w(φ) = |Φ| − |ancestors(φ)| ∈ [1, n] for each node; see [`node_weights`].
    pub fn node_weights(&self) -> Result<Vec<usize>, PegError> {
        node_weights(self.len(), &self.edges)
    }

    /// w_Φ = softmax(node weights), temperature 1; sums to 1.
    pub fn spec_weights(&self) -> Result<Vec<f64>, PegError> {
        let w = self.node_weights()?;
        let w: Vec<f64> = w.into_iter().map(|x| x as f64).collect();
        softmax(&w)
    }
}

fn graph_of(values: Vec<f64>, eps: f64) -> PerformanceGraph {
    let n = values.len();
    let mut edges = Vec::new();
    for from in 0..n {
        for to in 0..n {
            // fl(a − b) > 0 exactly when a > b, so every kept edge goes strictly downhill
            // in `values` even in floating point: no cycle can form.
            let weight = values[from] - values[to];
            if weight > eps {
                edges.push(Edge { from, to, weight });
            }
        }
    }
    PerformanceGraph { values, edges }
}

/// The local performance graph G_τ of one trajectory with robustness values
/// `values[i] = ρ̃(φ_i, τ)`: an edge i → j of weight ν_i − ν_j whenever ν_i − ν_j > `eps`.
///
/// `eps` ≥ 0 is the tie tolerance (1e-3·Δ by default, `learn.tolerance`; docs/algorithm.md); differences of at
/// most `eps` are ties and give no edge.
pub fn local_graph(values: &[f64], eps: f64) -> Result<PerformanceGraph, PegError> {
    check_vector(Argument::Values, 0, values)?;
    check_tolerance(eps)?;
    Ok(graph_of(values.to_vec(), eps))
}

/// N_τ = Σ_i ν_i.
pub fn node_sum(values: &[f64]) -> Result<f64, PegError> {
    check_vector(Argument::Values, 0, values)?;
    Ok(values.iter().sum())
}

/// E_τ = Σ_{i<j} |ν_i − ν_j|: the total weight of G_τ's edges when ε = 0.
///
/// E_τ does not depend on the tie tolerance: pairs within ε still contribute their
/// (≤ ε) difference. This is the paper's E_τ = Σ_{e∈G_τ} w(e) with exact ties; the edges
/// of a graph built with tolerance ε sum to at most n(n−1)/2·ε less.
pub fn edge_sum(values: &[f64]) -> Result<f64, PegError> {
    check_vector(Argument::Values, 0, values)?;
    Ok(pairwise_abs_sum(values))
}

fn pairwise_abs_sum(values: &[f64]) -> f64 {
    let mut e = 0.0;
    for i in 0..values.len() {
        for j in i + 1..values.len() {
            e += (values[i] - values[j]).abs();
        }
    }
    e
}

/// PGA(τ) = N_τ − λ·E_τ, with λ ∈ [0, 1) (AL-STL eq. 1).
///
/// PGA ≤ N_τ ≤ nΔ when every value is at most Δ; PGA = nΔ exactly when all n values
/// equal Δ (no edges).
pub fn pga(values: &[f64], lambda: f64) -> Result<f64, PegError> {
    check_vector(Argument::Values, 0, values)?;
    check_lambda(lambda)?;
    let n: f64 = values.iter().sum();
    Ok(n - lambda * pairwise_abs_sum(values))
}

/// The global graph over a set of trajectories (PeGLearn, paper §3.2; the aggregation rule is ours, see docs/algorithm.md).
///
/// The net weight of i → j is w_G(i, j) = mean over τ of (ν_i(τ) − ν_j(τ)): each local
/// edge contributes its weight in its own direction, an absent edge contributes 0. Only
/// the direction with positive net weight above `eps` is kept. Since
/// mean(ν_i − ν_j) = ν̄_i − ν̄_j, this is the graph of the per-spec means ν̄, which is how
/// it is computed: edges go strictly downhill in ν̄, so the graph is acyclic whatever the
/// rounding.
///
/// The local graphs are aggregated without their tie tolerance (every nonzero difference
/// counts); `eps` is applied once, to the net weights. Thresholding each local graph
/// first would not be acyclic in general: with ε = 0.5 locally and 0 on the net weights,
/// the value vectors [0.3, 0.6, 0], [1.2, 0.6, 0.9], [0.3, 0.6, 0.9] give the cycle
/// 0 → 1 → 2 → 0, each of net weight 0.2.
///
/// Every trajectory must have the same number (≥ 1) of finite values.
pub fn global_graph<V: AsRef<[f64]>>(
    trajectories: &[V],
    eps: f64,
) -> Result<PerformanceGraph, PegError> {
    let means = mean_values(trajectories)?;
    check_tolerance(eps)?;
    Ok(graph_of(means, eps))
}

fn mean_values<V: AsRef<[f64]>>(trajectories: &[V]) -> Result<Vec<f64>, PegError> {
    let first = trajectories
        .first()
        .ok_or(PegError::Empty(Argument::Trajectories))?
        .as_ref();
    let n = first.len();
    let mut sums = vec![0.0; n];
    for (row, t) in trajectories.iter().enumerate() {
        let t = t.as_ref();
        check_vector(Argument::Values, row, t)?;
        if t.len() != n {
            return Err(PegError::Length {
                input: Argument::Trajectories,
                row,
                expected: n,
                found: t.len(),
            });
        }
        for (s, v) in sums.iter_mut().zip(t) {
            *s += v;
        }
    }
    let m = trajectories.len() as f64;
    Ok(sums.into_iter().map(|s| s / m).collect())
}

/// The ancestors of each of `n` nodes under `edges`: `u` is an ancestor of `v` when a
/// directed path leads from `u` to `v` (the transitive closure; a node is not its own
/// ancestor). Each list is ascending. Edge weights are ignored.
///
/// Fails on an edge naming a node ≥ `n`, and on a directed cycle (including a
/// self-loop), for which ancestors, and so the weights, are not defined.
pub fn ancestors(n: usize, edges: &[Edge]) -> Result<Vec<Vec<usize>>, PegError> {
    let mut children = vec![Vec::new(); n];
    for (k, e) in edges.iter().enumerate() {
        for node in [e.from, e.to] {
            if node >= n {
                return Err(PegError::NodeOutOfRange { edge: k, node, n });
            }
        }
        children[e.from].push(e.to);
    }
    // is_ancestor[v][u]: u ⇝ v. One depth-first search per source: O(n·(n + |E|)).
    let mut is_ancestor = vec![vec![false; n]; n];
    let mut seen = vec![false; n];
    let mut stack = Vec::new();
    for u in 0..n {
        seen.iter_mut().for_each(|s| *s = false);
        stack.clear();
        stack.extend_from_slice(&children[u]);
        while let Some(v) = stack.pop() {
            if v == u {
                return Err(PegError::Cycle { node: u });
            }
            if !seen[v] {
                seen[v] = true;
                is_ancestor[v][u] = true;
                stack.extend_from_slice(&children[v]);
            }
        }
    }
    Ok(is_ancestor
        .into_iter()
        .map(|row| (0..n).filter(|&u| row[u]).collect())
        .collect())
}

/// Node weights w(φ) = |Φ| − |ancestors(φ)| for a DAG on `n` nodes (PeGLearn, eq. 1).
///
/// In a DAG a node has at most n − 1 ancestors, so every weight lies in [1, n]; roots
/// weigh n. Fails as [`ancestors`] does.
pub fn node_weights(n: usize, edges: &[Edge]) -> Result<Vec<usize>, PegError> {
    Ok(ancestors(n, edges)?
        .into_iter()
        .map(|a| n - a.len())
        .collect())
}

/// softmax(x)_i = exp(x_i) / Σ_j exp(x_j), temperature 1, computed stably (shifted by
/// max x). The result is positive and sums to 1.
pub fn softmax(scores: &[f64]) -> Result<Vec<f64>, PegError> {
    check_vector(Argument::Weights, 0, scores)?;
    let max = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let exps: Vec<f64> = scores.iter().map(|x| (x - max).exp()).collect();
    let total: f64 = exps.iter().sum();
    Ok(exps.into_iter().map(|e| e / total).collect())
}

/// Cumulative fitness r_τ = ρ̃(τ)ᵀ w_Φ. `values` and `weights` must have the same length.
pub fn cumulative_fitness(values: &[f64], weights: &[f64]) -> Result<f64, PegError> {
    check_vector(Argument::Values, 0, values)?;
    check_vector(Argument::Weights, 0, weights)?;
    if weights.len() != values.len() {
        return Err(PegError::Length {
            input: Argument::Weights,
            row: 0,
            expected: values.len(),
            found: weights.len(),
        });
    }
    Ok(values.iter().zip(weights).map(|(v, w)| v * w).sum())
}

/// Everything PeGLearn derives from a set of trajectories, before reward inference.
#[derive(Debug, Clone, PartialEq)]
pub struct PegLearn {
    /// The global graph ([`global_graph`]).
    pub graph: PerformanceGraph,
    /// w(φ) = |Φ| − |ancestors(φ)| ∈ [1, n].
    pub node_weights: Vec<usize>,
    /// w_Φ = softmax(node_weights).
    pub spec_weights: Vec<f64>,
    /// r_τ = ρ̃(τ)ᵀ w_Φ for each trajectory, in input order.
    pub fitness: Vec<f64>,
}

/// PeGLearn on a set of trajectories (`trajectories[k][i] = ρ̃(φ_i, τ_k)`): the global
/// graph with tie tolerance `eps`, its node and spec weights, and each trajectory's
/// cumulative fitness.
pub fn peglearn<V: AsRef<[f64]>>(trajectories: &[V], eps: f64) -> Result<PegLearn, PegError> {
    let graph = global_graph(trajectories, eps)?;
    let node_weights = graph.node_weights()?;
    let spec_weights = graph.spec_weights()?;
    let fitness = trajectories
        .iter()
        .map(|t| cumulative_fitness(t.as_ref(), &spec_weights))
        .collect::<Result<_, _>>()?;
    Ok(PegLearn {
        graph,
        node_weights,
        spec_weights,
        fitness,
    })
}

// ---------------------------------------------------------------------------------------
// Frontier update

/// The statistic ⊙ that summarises a buffer's PGAs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Statistic {
    Min,
    Max,
    Mean,
}

impl Statistic {
    /// ⊙(pgas); `None` for an empty slice.
    pub fn of(self, pgas: &[f64]) -> Option<f64> {
        if pgas.is_empty() {
            return None;
        }
        Some(match self {
            Statistic::Min => pgas.iter().copied().fold(f64::INFINITY, f64::min),
            Statistic::Max => pgas.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            Statistic::Mean => pgas.iter().sum::<f64>() / pgas.len() as f64,
        })
    }
}

/// How `Update` forms the new frontier F from F and the candidate C (AL-STL §IV-B).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateStrategy {
    /// F ← C (the paper's default, |F| = |C| = 5).
    Replace,
    /// If ⊙(C) > ⊙(F): F ← {τ ∈ F ∪ C : PGA(τ) > ⊙(F)}; otherwise F is unchanged
    /// (Door, |F| = |C| = 20). The paper's proof uses ⊙ = mean.
    StrategicMerge(Statistic),
    /// F ← F ∪ C, no filter.
    NaiveMerge,
}

impl UpdateStrategy {
    /// The statistic that the convergence test compares: the merge's own ⊙, and the mean
    /// (the proof's choice) for [`UpdateStrategy::Replace`] and
    /// [`UpdateStrategy::NaiveMerge`].
    pub fn statistic(self) -> Statistic {
        match self {
            UpdateStrategy::StrategicMerge(s) => s,
            UpdateStrategy::Replace | UpdateStrategy::NaiveMerge => Statistic::Mean,
        }
    }
}

/// Where a member of the new frontier comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Member {
    /// Index into the old frontier.
    Frontier(usize),
    /// Index into the candidate.
    Candidate(usize),
}

/// The outcome of [`update_frontier`].
#[derive(Debug, Clone, PartialEq)]
pub struct FrontierUpdate {
    /// The new frontier, as ascending indices into the concatenation F ++ C: index k < |F|
    /// is `frontier[k]`, index k ≥ |F| is `candidate[k − |F|]`. At most p entries.
    pub selected: Vec<usize>,
    /// |F|, to split `selected` (see [`FrontierUpdate::members`]).
    pub frontier_len: usize,
    /// ⊙(F) of the old frontier, ⊙ = the strategy's [`UpdateStrategy::statistic`].
    pub frontier_stat: f64,
    /// ⊙(C).
    pub candidate_stat: f64,
    /// False only when a strategic merge left F unchanged because ⊙(C) ≤ ⊙(F).
    pub updated: bool,
    /// |⊙(C) − ⊙(F)| < η. The paper also asks for "sufficient exploration" first (e.g. a
    /// minimum number of cycles); that is the caller's to enforce.
    pub converged: bool,
}

impl FrontierUpdate {
    /// `selected` as frontier or candidate indices, in the same order.
    pub fn members(&self) -> Vec<Member> {
        self.selected
            .iter()
            .map(|&k| {
                if k < self.frontier_len {
                    Member::Frontier(k)
                } else {
                    Member::Candidate(k - self.frontier_len)
                }
            })
            .collect()
    }
}

/// Algorithm 1's `Update(C, F)` with buffer size p (`buffer_size`) and convergence
/// threshold η (`eta`), on the PGAs of the frontier and candidate trajectories.
///
/// The set each strategy chooses (C; the filtered F ∪ C or F; F ∪ C) is cut to its top p
/// by PGA, so the result never exceeds p (when |F| ≤ p, an unchanged frontier is all of
/// F; when |C| ≤ p, replace returns all of C).
///
/// Tie-breaking: among equal PGAs the lower index in F ++ C is kept, i.e. frontier
/// members beat candidates and earlier rollouts beat later ones, so that an incumbent is
/// only displaced by a strictly better rollout. The comparisons ⊙(C) > ⊙(F) and
/// PGA(τ) > ⊙(F) are strict, as in the paper.
///
/// A strategic merge never lowers ⊙ of the frontier: when it updates, every kept PGA
/// exceeds ⊙(F), and the kept set is non-empty (for max, the best candidate is kept; for
/// min and mean, some candidate is ≥ ⊙(C) > ⊙(F)).
///
/// Both buffers must be non-empty and finite, p ≥ 1, and η finite and ≥ 0.
pub fn update_frontier(
    frontier: &[f64],
    candidate: &[f64],
    strategy: UpdateStrategy,
    buffer_size: usize,
    eta: f64,
) -> Result<FrontierUpdate, PegError> {
    check_vector(Argument::Frontier, 0, frontier)?;
    check_vector(Argument::Candidate, 0, candidate)?;
    if buffer_size == 0 {
        return Err(PegError::BufferSize);
    }
    if !(eta.is_finite() && eta >= 0.0) {
        return Err(PegError::Threshold(eta));
    }
    let stat = strategy.statistic();
    // Both slices are non-empty, so the statistics exist.
    let frontier_stat = stat.of(frontier).unwrap_or(f64::NAN);
    let candidate_stat = stat.of(candidate).unwrap_or(f64::NAN);
    let nf = frontier.len();
    let all: Vec<f64> = frontier.iter().chain(candidate).copied().collect();

    let (pool, updated): (Vec<usize>, bool) = match strategy {
        UpdateStrategy::Replace => ((nf..all.len()).collect(), true),
        UpdateStrategy::NaiveMerge => ((0..all.len()).collect(), true),
        UpdateStrategy::StrategicMerge(_) => {
            let kept: Vec<usize> = if candidate_stat > frontier_stat {
                (0..all.len()).filter(|&k| all[k] > frontier_stat).collect()
            } else {
                Vec::new()
            };
            // `kept` is non-empty whenever ⊙(C) > ⊙(F) in exact arithmetic; the check only
            // guards against a rounded mean, and then F stays as it is.
            if kept.is_empty() {
                ((0..nf).collect(), false)
            } else {
                (kept, true)
            }
        }
    };
    Ok(FrontierUpdate {
        selected: top_p(pool, &all, buffer_size),
        frontier_len: nf,
        frontier_stat,
        candidate_stat,
        updated,
        converged: (candidate_stat - frontier_stat).abs() < eta,
    })
}

/// The `p` indices of `pool` (ascending) with the highest `pgas`, lower index first
/// among ties; returned ascending.
fn top_p(mut pool: Vec<usize>, pgas: &[f64], p: usize) -> Vec<usize> {
    if pool.len() > p {
        // Stable: equal PGAs keep their ascending index order.
        pool.sort_by(|&a, &b| pgas[b].total_cmp(&pgas[a]));
        pool.truncate(p);
        pool.sort_unstable();
    }
    pool
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn round2(xs: &[f64]) -> Vec<f64> {
        xs.iter().map(|x| (x * 100.0).round() / 100.0).collect()
    }

    fn edge_triples(g: &PerformanceGraph) -> Vec<(usize, usize, f64)> {
        g.edges.iter().map(|e| (e.from, e.to, e.weight)).collect()
    }

    /// Kahn's algorithm: an acyclicity check independent of `ancestors`.
    fn is_acyclic(n: usize, edges: &[Edge]) -> bool {
        let mut indeg = vec![0usize; n];
        for e in edges {
            indeg[e.to] += 1;
        }
        let mut ready: Vec<usize> = (0..n).filter(|&v| indeg[v] == 0).collect();
        let mut done = 0;
        while let Some(u) = ready.pop() {
            done += 1;
            for e in edges.iter().filter(|e| e.from == u) {
                indeg[e.to] -= 1;
                if indeg[e.to] == 0 {
                    ready.push(e.to);
                }
            }
        }
        done == n
    }

    // Example 1: τ1 = [3, 0, 1] and τ2 = [2, 1, 1] have the same N; τ1's weights are
    // dominated by φ1, τ2's are more uniform "with a little bias towards φ1".
    #[test]
    fn paper_example_1() {
        let t1 = [3.0, 0.0, 1.0];
        let t2 = [2.0, 1.0, 1.0];
        assert_eq!(node_sum(&t1), Ok(4.0));
        assert_eq!(node_sum(&t2), Ok(4.0));
        assert_eq!(edge_sum(&t1), Ok(6.0));
        assert_eq!(edge_sum(&t2), Ok(2.0));

        let g1 = local_graph(&t1, 0.0).unwrap();
        assert_eq!(
            edge_triples(&g1),
            vec![(0, 1, 3.0), (0, 2, 2.0), (2, 1, 1.0)]
        );
        assert_eq!(g1.node_weights(), Ok(vec![3, 1, 2]));
        let g2 = local_graph(&t2, 0.0).unwrap();
        assert_eq!(edge_triples(&g2), vec![(0, 1, 1.0), (0, 2, 1.0)]);
        assert_eq!(g2.node_weights(), Ok(vec![3, 2, 2]));

        let w1 = g1.spec_weights().unwrap();
        let w2 = g2.spec_weights().unwrap();
        // φ1 dominates under τ1 …
        assert!(w1[0] > w1[2] && w1[2] > w1[1]);
        // … while τ2 is closer to uniform but still biased towards φ1.
        assert!(w2[0] > w2[1] && w2[1] == w2[2]);
        assert!(w2[0] < w1[0] && w2[1].min(w2[2]) > w1[1].min(w1[2]));

        // PGA prefers τ2 for every λ > 0, and ties them at λ = 0.
        assert_eq!(pga(&t1, 0.0), pga(&t2, 0.0));
        for lambda in [0.1, 0.3, 0.5, 0.9] {
            assert!(pga(&t2, lambda).unwrap() > pga(&t1, lambda).unwrap());
        }
        assert_eq!(pga(&t1, 0.5), Ok(4.0 - 3.0));
        assert_eq!(pga(&t2, 0.5), Ok(4.0 - 1.0));
    }

    // Example 2: τ3 = [1, 1, 1], τ4 = [−1, −1, −1] (E = 0 for both, τ3 better by N), and
    // τ5 = [−1, 2, −1] with E = 6, "the pair-wise difference when sorted".
    #[test]
    fn paper_example_2() {
        let t3 = [1.0, 1.0, 1.0];
        let t4 = [-1.0, -1.0, -1.0];
        let t5 = [-1.0, 2.0, -1.0];
        assert_eq!(edge_sum(&t3), Ok(0.0));
        assert_eq!(edge_sum(&t4), Ok(0.0));
        assert_eq!(node_sum(&t3), Ok(3.0));
        assert_eq!(node_sum(&t4), Ok(-3.0));
        assert_eq!(edge_sum(&t5), Ok(6.0));
        assert_eq!(node_sum(&t5), Ok(0.0));

        assert!(local_graph(&t3, 0.0).unwrap().edges.is_empty());
        assert!(local_graph(&t4, 0.0).unwrap().edges.is_empty());
        let g5 = local_graph(&t5, 0.0).unwrap();
        assert_eq!(edge_triples(&g5), vec![(1, 0, 3.0), (1, 2, 3.0)]);
        assert_eq!(g5.edges.iter().map(|e| e.weight).sum::<f64>(), 6.0);
        assert_eq!(g5.node_weights(), Ok(vec![2, 3, 2]));

        for lambda in [0.0, 0.3, 0.9] {
            // τ3 beats τ4 whatever λ: equal E, higher N.
            assert!(pga(&t3, lambda).unwrap() > pga(&t4, lambda).unwrap());
            assert_eq!(pga(&t3, lambda), Ok(3.0));
            assert_eq!(pga(&t4, lambda), Ok(-3.0));
        }
        assert_eq!(pga(&t5, 0.5), Ok(-3.0));
        assert_eq!(pga(&t5, 0.25), Ok(-1.5));
    }

    // fig:dag_eg: the figure's TikZ source draws exactly φ1→φ2 (δ12), φ1→φ3 (δ13) and
    // φ2→φ5 (δ25); φ4 is isolated. Labels: 5−0, 5−1, 5−1, 5−0, 5−2. This DAG is
    // illustrative, not one induced by values (a value graph with φ1→φ2→φ5 also has
    // φ1→φ5, and no ε makes φ4 tie with all of φ1, φ2, φ3, φ5), so it is given by edges.
    #[test]
    fn paper_figure_dag_eg() {
        let e = |from, to| Edge {
            from,
            to,
            weight: 1.0,
        };
        let edges = [e(0, 1), e(0, 2), e(1, 4)];
        assert_eq!(
            ancestors(5, &edges),
            Ok(vec![vec![], vec![0], vec![0], vec![], vec![0, 1]])
        );
        assert_eq!(node_weights(5, &edges), Ok(vec![5, 4, 4, 5, 3]));
    }

    // The paper's published weight curves (its Figs. 1–4) are softmax of the integer weights.
    #[test]
    fn published_weight_curves() {
        assert_eq!(
            round2(&softmax(&[3.0, 3.0, 1.0]).unwrap()),
            [0.47, 0.47, 0.06]
        );
        assert_eq!(round2(&softmax(&[2.0, 1.0]).unwrap()), [0.73, 0.27]);

        // FrozenLake, cycle 0: φ1 and φ2 tie above φ3 → weights (3, 3, 1).
        let fl = peglearn(&[[1.0, 1.0, -1.0], [0.5, 0.5, 0.0]], 1e-3).unwrap();
        assert_eq!(fl.node_weights, vec![3, 3, 1]);
        assert_eq!(round2(&fl.spec_weights), [0.47, 0.47, 0.06]);
        // Reach / Pick-and-Place / Door: φ1 above φ2 → weights (2, 1).
        let reach = peglearn(&[vec![0.9, 0.2], vec![0.8, 0.5]], 1e-3).unwrap();
        assert_eq!(reach.node_weights, vec![2, 1]);
        assert_eq!(round2(&reach.spec_weights), [0.73, 0.27]);
        let w = &reach.spec_weights;
        assert_eq!(
            reach.fitness,
            vec![0.9 * w[0] + 0.2 * w[1], 0.8 * w[0] + 0.5 * w[1]]
        );
    }

    // At the extremes (all values ±Δ) there are no edges, E = 0, PGA = ±nΔ and the weights
    // are uniform (1/n); the PGA curves tend to n for Δ = 1 and to 6 for two specs at Δ = 3.
    #[test]
    fn extremes_and_ties() {
        for delta in [1.0, 3.0] {
            for n in 1..=4 {
                let top = vec![delta; n];
                assert_eq!(pga(&top, 0.9), Ok(n as f64 * delta));
                let bottom = vec![-delta; n];
                assert_eq!(pga(&bottom, 0.9), Ok(-(n as f64) * delta));
                let g = global_graph(&[top, bottom], 0.0).unwrap();
                assert!(g.edges.is_empty());
                assert_eq!(g.node_weights(), Ok(vec![n; n]));
                for w in g.spec_weights().unwrap() {
                    assert!((w - 1.0 / n as f64).abs() < 1e-15);
                }
            }
        }
        assert_eq!(pga(&[3.0, 3.0], 0.9), Ok(6.0));
        // Needle-Reach: differences below ε are ties → uniform weights, PGA just under 2.
        let needle = [[0.9990, 0.9988], [0.9992, 0.9996]];
        let r = peglearn(&needle, 1e-3).unwrap();
        assert!(r.graph.edges.is_empty());
        assert_eq!(r.spec_weights, vec![0.5, 0.5]);
        let p = pga(&needle[0], 0.9).unwrap();
        assert!(p < 2.0 && p > 1.997);
        // The same values with ε = 0 do give an edge.
        assert_eq!(global_graph(&needle, 0.0).unwrap().edges.len(), 1);
    }

    #[test]
    fn global_graph_is_the_mean_of_differences() {
        let ts = [[1.0, 0.0, 0.5], [0.0, 1.0, 0.5], [0.5, 0.5, -1.0]];
        let g = global_graph(&ts, 0.1).unwrap();
        assert_eq!(g.values, vec![0.5, 0.5, 0.0]);
        // φ1 and φ2 cancel exactly (a 2-cycle in the locals), both beat φ3 by 0.5.
        assert_eq!(edge_triples(&g), vec![(0, 2, 0.5), (1, 2, 0.5)]);
        assert_eq!(g.node_weights(), Ok(vec![3, 3, 1]));
        // ε above the net weight removes the edges.
        assert!(global_graph(&ts, 0.5).unwrap().edges.is_empty());
        // The counterexample in `global_graph`'s documentation is acyclic here.
        let cex = [[0.3, 0.6, 0.0], [1.2, 0.6, 0.9], [0.3, 0.6, 0.9]];
        for eps in [0.0, 0.5] {
            let g = global_graph(&cex, eps).unwrap();
            assert!(is_acyclic(3, &g.edges));
            assert!(g.ancestors().is_ok());
        }
    }

    #[test]
    fn cumulative_fitness_is_a_dot_product() {
        assert_eq!(cumulative_fitness(&[1.0, -2.0], &[0.75, 0.25]), Ok(0.25));
        assert_eq!(
            cumulative_fitness(&[1.0, -2.0], &[1.0]),
            Err(PegError::Length {
                input: Argument::Weights,
                row: 0,
                expected: 2,
                found: 1
            })
        );
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        assert_eq!(pga(&[1.0], 1.0), Err(PegError::Lambda(1.0)));
        assert_eq!(pga(&[1.0], -0.1), Err(PegError::Lambda(-0.1)));
        assert!(matches!(pga(&[1.0], f64::NAN), Err(PegError::Lambda(_))));
        assert_eq!(pga(&[], 0.5), Err(PegError::Empty(Argument::Values)));
        assert!(matches!(
            pga(&[0.0, f64::NAN], 0.5),
            Err(PegError::NotFinite {
                input: Argument::Values,
                row: 0,
                index: 1,
                ..
            })
        ));
        assert!(matches!(
            edge_sum(&[f64::INFINITY]),
            Err(PegError::NotFinite { .. })
        ));
        assert_eq!(node_sum(&[]), Err(PegError::Empty(Argument::Values)));
        assert_eq!(local_graph(&[1.0], -1.0), Err(PegError::Tolerance(-1.0)));
        assert!(matches!(
            local_graph(&[1.0], f64::NAN),
            Err(PegError::Tolerance(_))
        ));

        let none: [[f64; 2]; 0] = [];
        assert_eq!(
            global_graph(&none, 0.0),
            Err(PegError::Empty(Argument::Trajectories))
        );
        assert_eq!(
            global_graph(&[vec![1.0, 2.0], vec![1.0]], 0.0),
            Err(PegError::Length {
                input: Argument::Trajectories,
                row: 1,
                expected: 2,
                found: 1
            })
        );
        assert!(matches!(
            peglearn(&[vec![1.0, 2.0], vec![1.0, f64::NAN]], 0.0),
            Err(PegError::NotFinite {
                row: 1,
                index: 1,
                ..
            })
        ));
        let empty: Vec<Vec<f64>> = vec![vec![]];
        assert_eq!(
            global_graph(&empty, 0.0),
            Err(PegError::Empty(Argument::Values))
        );

        let e = |from, to| Edge {
            from,
            to,
            weight: 1.0,
        };
        assert_eq!(
            ancestors(2, &[e(0, 1), e(1, 0)]),
            Err(PegError::Cycle { node: 0 })
        );
        assert_eq!(
            node_weights(1, &[e(0, 0)]),
            Err(PegError::Cycle { node: 0 })
        );
        assert_eq!(
            ancestors(2, &[e(0, 2)]),
            Err(PegError::NodeOutOfRange {
                edge: 0,
                node: 2,
                n: 2
            })
        );
        assert_eq!(softmax(&[]), Err(PegError::Empty(Argument::Weights)));

        let s = UpdateStrategy::Replace;
        assert_eq!(
            update_frontier(&[], &[1.0], s, 1, 0.1),
            Err(PegError::Empty(Argument::Frontier))
        );
        assert_eq!(
            update_frontier(&[1.0], &[], s, 1, 0.1),
            Err(PegError::Empty(Argument::Candidate))
        );
        assert_eq!(
            update_frontier(&[1.0], &[1.0], s, 0, 0.1),
            Err(PegError::BufferSize)
        );
        assert_eq!(
            update_frontier(&[1.0], &[1.0], s, 1, -0.1),
            Err(PegError::Threshold(-0.1))
        );
        assert!(matches!(
            update_frontier(&[1.0], &[f64::NAN], s, 1, 0.1),
            Err(PegError::NotFinite {
                input: Argument::Candidate,
                ..
            })
        ));
        // Errors print.
        assert_eq!(
            PegError::Lambda(1.5).to_string(),
            "λ = 1.5 is not in [0, 1)"
        );
    }

    #[test]
    fn strategic_merge_examples() {
        let mean = UpdateStrategy::StrategicMerge(Statistic::Mean);
        let f = [1.0, 2.0, 3.0]; // mean 2
        let c = [2.5, 4.0, 0.5]; // mean 7/3 > 2
        let u = update_frontier(&f, &c, mean, 3, 0.5).unwrap();
        assert_eq!(u.selected, vec![2, 3, 4]); // PGAs 3, 2.5, 4: all > 2
        assert_eq!(
            u.members(),
            vec![
                Member::Frontier(2),
                Member::Candidate(0),
                Member::Candidate(1)
            ]
        );
        assert!(u.updated && u.converged);
        assert_eq!(u.frontier_stat, 2.0);
        // p = 2 keeps the two best.
        let u = update_frontier(&f, &c, mean, 2, 0.1).unwrap();
        assert_eq!(u.selected, vec![2, 4]);
        assert!(!u.converged);
        // ⊙(C) ≤ ⊙(F): unchanged.
        let u = update_frontier(&f, &[2.0, 2.0, 2.0], mean, 3, 0.1).unwrap();
        assert_eq!(u.selected, vec![0, 1, 2]);
        assert!(!u.updated && u.converged);

        // min: min(C) = 1.5 > min(F) = 1 → keep everything above 1.
        let min = UpdateStrategy::StrategicMerge(Statistic::Min);
        let u = update_frontier(&f, &[1.5, 1.5], min, 5, 0.0).unwrap();
        assert_eq!(u.selected, vec![1, 2, 3, 4]);
        assert!(!u.converged); // η = 0 never converges
                               // max: max(C) = 3.5 > 3 → keep everything above 3.
        let max = UpdateStrategy::StrategicMerge(Statistic::Max);
        let u = update_frontier(&f, &[0.0, 3.5], max, 5, 1.0).unwrap();
        assert_eq!(u.selected, vec![4]);
        assert!(u.converged);
    }

    #[test]
    fn replace_naive_and_ties() {
        let u = update_frontier(&[9.0, 9.0], &[1.0, 2.0], UpdateStrategy::Replace, 2, 0.1).unwrap();
        assert_eq!(u.selected, vec![2, 3]);
        assert_eq!(
            u.members(),
            vec![Member::Candidate(0), Member::Candidate(1)]
        );
        assert_eq!((u.frontier_stat, u.candidate_stat), (9.0, 1.5));
        // Replace with |C| > p keeps the top p of C.
        let u = update_frontier(&[0.0], &[1.0, 3.0, 2.0], UpdateStrategy::Replace, 2, 0.1).unwrap();
        assert_eq!(u.selected, vec![2, 3]);

        let u =
            update_frontier(&[1.0, 5.0], &[4.0, 2.0], UpdateStrategy::NaiveMerge, 2, 0.1).unwrap();
        assert_eq!(u.selected, vec![1, 2]);
        // Ties: lower index wins, so the frontier keeps its place against equal candidates,
        // and earlier rollouts beat later ones.
        let u =
            update_frontier(&[1.0, 1.0], &[1.0, 1.0], UpdateStrategy::NaiveMerge, 2, 0.1).unwrap();
        assert_eq!(u.selected, vec![0, 1]);
        let u =
            update_frontier(&[0.0], &[1.0, 1.0, 1.0], UpdateStrategy::NaiveMerge, 2, 0.1).unwrap();
        assert_eq!(u.selected, vec![1, 2]);
    }

    fn values(n: std::ops::Range<usize>) -> impl Strategy<Value = Vec<f64>> {
        // A coarse grid mixed with arbitrary reals, so ties occur often.
        let v = prop_oneof![(-4i32..=4).prop_map(|k| k as f64 / 4.0), -1.0f64..=1.0,];
        proptest::collection::vec(v, n)
    }

    fn statistic() -> impl Strategy<Value = Statistic> {
        prop_oneof![
            Just(Statistic::Min),
            Just(Statistic::Max),
            Just(Statistic::Mean)
        ]
    }

    fn eps() -> impl Strategy<Value = f64> {
        prop_oneof![Just(0.0), Just(1e-3), Just(0.1), Just(0.5)]
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 1000, .. ProptestConfig::default() })]

        #[test]
        fn global_graph_is_acyclic_with_weights_in_range(
            ts in (1usize..8).prop_flat_map(|n| proptest::collection::vec(values(n..n + 1), 1..7)),
            delta in prop_oneof![Just(1.0), Just(3.0)],
            eps in eps(),
        ) {
            let ts: Vec<Vec<f64>> = ts.into_iter().map(|t| t.into_iter().map(|v| v * delta).collect()).collect();
            let n = ts[0].len();
            let r = peglearn(&ts, eps).unwrap();
            prop_assert!(is_acyclic(n, &r.graph.edges));
            for e in &r.graph.edges {
                prop_assert!(e.weight > eps);
                // w_G(i, j) = mean over τ of (ν_i − ν_j).
                let direct = ts.iter().map(|t| t[e.from] - t[e.to]).sum::<f64>() / ts.len() as f64;
                prop_assert!((e.weight - direct).abs() <= 1e-12);
            }
            // Exactly one direction of each pair whose mean difference exceeds ε (by a margin).
            for i in 0..n {
                for j in 0..n {
                    let d = ts.iter().map(|t| t[i] - t[j]).sum::<f64>() / ts.len() as f64;
                    let has = r.graph.edges.iter().any(|e| e.from == i && e.to == j);
                    if d > eps + 1e-9 { prop_assert!(has); }
                    if d < eps - 1e-9 { prop_assert!(!has); }
                }
            }
            prop_assert!(r.node_weights.iter().all(|&w| (1..=n).contains(&w)));
            let total: f64 = r.spec_weights.iter().sum();
            prop_assert!((total - 1.0).abs() < 1e-12);
            prop_assert!(r.spec_weights.iter().all(|&w| w > 0.0));
            prop_assert_eq!(r.fitness.len(), ts.len());
        }

        #[test]
        fn local_graph_and_pga_bounds(
            v in values(1..9),
            delta in prop_oneof![Just(1.0), Just(3.0), Just(0.7)],
            lambda in prop_oneof![Just(0.0), Just(0.3), Just(0.9), 0.0f64..1.0],
            eps in eps(),
        ) {
            let v: Vec<f64> = v.into_iter().map(|x| x * delta).collect();
            let n = v.len() as f64;
            let p = pga(&v, lambda).unwrap();
            // All values ≤ Δ ⇒ PGA ≤ N ≤ nΔ (up to the rounding of the sum).
            prop_assert!(p <= n * delta * (1.0 + 4.0 * n * f64::EPSILON));
            prop_assert!(p <= node_sum(&v).unwrap());
            let e = edge_sum(&v).unwrap();
            prop_assert!(e >= 0.0);
            // With ε = 0 the edges of G_τ sum to E_τ.
            let g0 = local_graph(&v, 0.0).unwrap();
            let total: f64 = g0.edges.iter().map(|e| e.weight).sum();
            prop_assert!((total - e).abs() <= 1e-12 * (1.0 + e));
            let g = local_graph(&v, eps).unwrap();
            prop_assert!(is_acyclic(v.len(), &g.edges));
            prop_assert!(g.edges.iter().all(|e| e.weight > eps && v[e.from] - v[e.to] == e.weight));
            let w = g.node_weights().unwrap();
            prop_assert!(w.iter().all(|&w| (1..=v.len()).contains(&w)));
        }

        #[test]
        fn frontier_update_properties(
            f in values(1..8),
            c in values(1..8),
            p in 1usize..10,
            stat in statistic(),
            eta in prop_oneof![Just(0.0), Just(0.1), 0.0f64..2.0],
        ) {
            let all: Vec<f64> = f.iter().chain(&c).copied().collect();
            let pick = |u: &FrontierUpdate| u.selected.iter().map(|&k| all[k]).collect::<Vec<f64>>();
            for strategy in [UpdateStrategy::Replace, UpdateStrategy::NaiveMerge, UpdateStrategy::StrategicMerge(stat)] {
                let u = update_frontier(&f, &c, strategy, p, eta).unwrap();
                prop_assert!(!u.selected.is_empty() && u.selected.len() <= p);
                prop_assert!(u.selected.windows(2).all(|w| w[0] < w[1]));
                prop_assert!(u.selected.iter().all(|&k| k < all.len()));
                let s = strategy.statistic();
                prop_assert_eq!(u.frontier_stat, s.of(&f).unwrap());
                prop_assert_eq!(u.candidate_stat, s.of(&c).unwrap());
                prop_assert_eq!(u.converged, (u.candidate_stat - u.frontier_stat).abs() < eta);
                match strategy {
                    UpdateStrategy::Replace => {
                        prop_assert!(u.selected.iter().all(|&k| k >= f.len()));
                        if c.len() <= p {
                            prop_assert_eq!(u.selected.clone(), (f.len()..all.len()).collect::<Vec<_>>());
                        }
                    }
                    UpdateStrategy::NaiveMerge => {
                        prop_assert_eq!(u.selected.len(), p.min(all.len()));
                        // Top p: nothing left out beats anything kept.
                        let kept = pick(&u);
                        let low = kept.iter().copied().fold(f64::INFINITY, f64::min);
                        for (k, &v) in all.iter().enumerate() {
                            if !u.selected.contains(&k) { prop_assert!(v <= low); }
                        }
                    }
                    UpdateStrategy::StrategicMerge(_) => {
                        // Never lowers ⊙ of the frontier (a few ulps of slack for the mean).
                        let before = stat.of(&f).unwrap();
                        let after = stat.of(&pick(&u)).unwrap();
                        prop_assert!(after >= before - 8.0 * f64::EPSILON * (1.0 + before.abs()));
                        prop_assert!(!u.updated || s.of(&c).unwrap() > before);
                        if u.updated {
                            prop_assert!(pick(&u).iter().all(|&x| x > before));
                        } else if f.len() <= p {
                            prop_assert_eq!(u.selected.clone(), (0..f.len()).collect::<Vec<_>>());
                        }
                    }
                }
            }
        }
    }
}
