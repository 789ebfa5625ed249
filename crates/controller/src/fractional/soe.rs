//! The sum-of-exponentials kernel of `gl-fast`: the first [`HEAD`] Grünwald–Letnikov
//! weights exact, the tail `k ≥ HEAD` as `w_k ≈ Σ_j c_j r_j^k`.
//!
//! # Derivation
//!
//! The weights are the coefficients of `(1 − z)^γ = Σ_k w_k z^k`, so
//! `w_k = (−1)^k C(γ, k) = Γ(k − γ) / (Γ(−γ) Γ(k + 1))`. For `−1 < γ < 1`, `γ ≠ 0` and
//! `k > γ`, Euler's Beta integral gives
//! `Γ(k − γ) Γ(1 + γ) / Γ(k + 1) = B(k − γ, 1 + γ) = ∫₀¹ t^(k−γ−1) (1 − t)^γ dt`, and the
//! reflection formula `Γ(−γ) Γ(1 + γ) = −π / sin(πγ)` turns the ratio into
//! `w_k = −(sin πγ / π) B(k − γ, 1 + γ)`. With `t = e^(−λ)`:
//!
//! ```text
//! w_k = −(sin πγ / π) ∫₀^∞ e^(−(k−γ)λ) (1 − e^(−λ))^γ dλ.
//! ```
//!
//! The integrand behaves as `λ^γ` at 0 and as `e^(−kλ)` at infinity: its mass spreads over
//! many decades of `λ`, from `1/k` down. The substitution `λ = φ(x) = exp(x − e^(−x)) / N`
//! (`N` the horizon in steps), `φ'(x) = φ(x) (1 + e^(−x))`, maps it to an integrand in `x`
//! that decays double-exponentially as `x → −∞` (like `exp(−(1 + γ) e^(−x))`) and
//! exponentially as `x → ∞`, smooth in between, where the trapezoidal rule converges
//! geometrically in `1/Δ`. With nodes `x_j` of spacing `Δ`:
//!
//! ```text
//! w_k ≈ Σ_j c_j r_j^k,   r_j = e^(−λ_j),   c_j = −(sin πγ / π) Δ φ'(x_j) e^(γ λ_j) (1 − e^(−λ_j))^γ,   λ_j = φ(x_j).
//! ```
//!
//! Split the sum at `K = HEAD`: `Σ_{k=0..n} w_k f[n−k] = Σ_{k<K} w_k f[n−k] + T[n]`. The
//! head uses the exact weights on a ring of the last `K` samples; the tail is
//!
//! ```text
//! T[n] ≈ Σ_j a_j U_j[n],   a_j = c_j r_j^K,   U_j[n] = Σ_{k=K..n} r_j^(k−K) f[n−k] = r_j U_j[n−1] + f[n−K],
//! ```
//!
//! with `U_j[n] = 0` for `n < K`: one recursive state per node and channel, fed by the
//! sample that leaves the head, so a step costs `O(K + nodes)` whatever `n`.
//!
//! # Numerics
//!
//! - `λ_j`, `c_j` and `a_j` are computed in logarithms: `λ_j` underflows below `x ≈ −6.5`
//!   while `c_j ∝ λ_j^(1+γ)` is still far from negligible when `γ` is close to −1.
//! - The recursion is kept as `U ← U + (f − d_j U)` with `d_j = 1 − r_j = −expm1(−λ_j)`.
//!   A stored `r_j` near 1 carries an absolute rounding error of about 1e-16, a relative
//!   error of `λ_j` of `1e-16/λ_j`, which grows in `r_j^k` to `k · 1e-16` (1e-10 at
//!   `k = 10⁶`); `d_j` keeps `λ_j`'s full relative precision. The addition is plain:
//!   a decrement `d_j U` of a few units in the last place of `U` is rounded the same way
//!   at every step, a drift of the decay of up to `k · 1e-16`, but in the outputs it stays
//!   at 3e-12 of the largest over 10⁶ steps (`γ = −0.9`, the worst order); a compensated
//!   (Kahan) addition removed it at three times the cost of a step.
//! - States below 1e-280 are set to zero every 16 steps, so that no subnormal number
//!   (ten times slower, and stuck: `U − d U` rounds back to `U` there) enters the step
//!   once an input stops.
//! - Nodes with `N λ_j < 1e-18` have `r_j^k = 1` to that precision for every `k ≤ N`:
//!   their gains are summed into one node with `d = 0`, a running sum. This is where a
//!   large part of the weight lies for `γ` close to −1 (`c_j ∝ λ_j^(1+γ)` decays slowly),
//!   and it keeps subnormal `d_j` out of the step.
//! - Nodes whose gain is below `1e-20 |w_N|` are dropped (`w_N` the smallest tail weight).
//! - The nodes run from `x = ln(3N)` (`λ ≈ 3`, `r^K = e^(−24)`) down to where the node's
//!   `c_j` falls below `1e-30` of the largest.
//!
//! With `HEAD = 8` and `Δ = 0.35` (35 exponentials at `N = 10³`, 44 at `3·10⁴`, 54 at
//! `10⁶`) the outputs match the exact sum to 3e-12 of their largest value over 10⁶
//! steps for `γ ∈ {±0.1, ±0.5, ±0.9}`, against a requirement of 1e-10 (test
//! `gl_fast_equals_gl_full_over_a_million_steps`). The weights the operator applies (its
//! impulse response) match the exact recursion to 1e-11 relative for `γ ≤ −0.5` and to
//! 4.4e-10 for `γ = 0.9`, whose tail weights are tiny (test
//! `soe_tail_weights_match_the_recursion`). The alternatives measured: `Δ = 0.25` and
//! `HEAD = 32` (58 exponentials at `3·10⁴`) give outputs within 1e-13; `Δ = 0.3`, 1e-13
//! with 51 exponentials; `Δ = 0.4`, 2e-10, beyond the requirement; a head shorter than 8
//! (`HEAD = 4`) 2e-9. The head's length barely changes the number of exponentials (one
//! more from 32 down to 8), so the short head is cheaper.

use std::f64::consts::PI;

/// Number of leading weights kept exact.
pub const HEAD: usize = 8;

/// Spacing `Δ` of the trapezoidal rule in `x`.
pub const SPACING: f64 = 0.35;

/// One exponential of the tail: `a r^(k−HEAD)` with `r = 1 − decay`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    /// `d = 1 − r`.
    decay: f64,
    /// `a = c r^HEAD`.
    gain: f64,
}

/// The immutable kernel of the `gl-fast` operator for one `(γ, h, N)`: the exact head
/// weights, the exponentials of the tail and the scale `h^(−γ)`.
///
/// Computing it costs about 6 µs at `N = 3·10⁴`; it is meant to be built once and shared
/// (`Arc<SoeKernel>`) by every run with the same order, step and horizon. The outputs
/// of the operator match the exact sum to 3e-12 of their largest value over `N ≤ 10⁶`
/// steps for `γ ∈ {±0.1, ±0.5, ±0.9}` (checked by the tests); beyond `N` the accuracy
/// degrades slowly.
#[derive(Debug, Clone, PartialEq)]
pub struct SoeKernel {
    gamma: f64,
    h: f64,
    horizon: usize,
    scale: f64,
    /// Head weights in reverse order: `reversed[HEAD − 1 − k] = w_k`.
    reversed: Vec<f64>,
    /// `d_j` of every node, then `a_j` of every node: two arrays that a step runs through
    /// with packed operations.
    coefficients: Vec<f64>,
}

impl SoeKernel {
    /// The kernel of order `gamma` at step `h`, accurate over `horizon` samples. A horizon
    /// of at most [`HEAD`] samples needs no tail: the kernel is then the exact weights.
    ///
    /// # Panics
    /// If `gamma` is outside `[−1, 1)`.
    pub fn new(gamma: f64, h: f64, horizon: usize) -> Self {
        assert!((-1.0..1.0).contains(&gamma), "gl-fast order {gamma} outside [−1, 1)");
        let mut reversed = super::gl_weights(gamma, HEAD);
        reversed.reverse();
        let nodes = if horizon <= HEAD { Vec::new() } else { tail_nodes(gamma, horizon) };
        let coefficients = nodes.iter().map(|n| n.decay).chain(nodes.iter().map(|n| n.gain)).collect();
        Self { gamma, h, horizon, scale: h.powf(-gamma), reversed, coefficients }
    }

    /// Whether this is the kernel for `(gamma, h, horizon)`.
    pub fn is_for(&self, gamma: f64, h: f64, horizon: usize) -> bool {
        self.gamma == gamma && self.h == h && self.horizon == horizon
    }

    /// The order `γ`.
    pub fn order(&self) -> f64 {
        self.gamma
    }

    /// The horizon `N` in samples over which the tail is accurate.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Number of exponentials in the tail (recursive states per channel).
    pub fn node_count(&self) -> usize {
        self.coefficients.len() / 2
    }

    /// The weight the operator applies to `f[n−k]`: exact for `k < HEAD`, the sum of
    /// exponentials beyond.
    pub fn weight(&self, k: usize) -> f64 {
        if k < HEAD {
            return self.reversed[HEAD - 1 - k];
        }
        let m = (k - HEAD) as f64;
        let (decay, gain) = self.nodes();
        decay.iter().zip(gain).map(|(d, a)| a * (m * (-d).ln_1p()).exp()).sum()
    }

    pub(crate) fn scale(&self) -> f64 {
        self.scale
    }

    pub(crate) fn reversed_head(&self) -> &[f64] {
        &self.reversed
    }

    /// `(d_j, a_j)` of the tail's exponentials, as two arrays of equal length.
    pub(crate) fn nodes(&self) -> (&[f64], &[f64]) {
        self.coefficients.split_at(self.node_count())
    }
}

/// A trapezoidal node in logarithms: `ln λ`, `λ`, `ln |a|`.
struct LogNode {
    ln_lambda: f64,
    lambda: f64,
    ln_gain: f64,
}

fn tail_nodes(gamma: f64, horizon: usize) -> Vec<Node> {
    if gamma == 0.0 {
        return Vec::new(); // the identity: every weight beyond w_0 is 0
    }
    if gamma == -1.0 {
        return vec![Node { decay: 0.0, gain: 1.0 }]; // the rectangle rule: every weight is 1
    }
    let n = horizon as f64;
    let sign = -(PI * gamma).sin().signum();
    // Nodes that are constant to 1e-18 over the horizon join one running-sum node.
    let constant_below = (1e-18 / n).ln();
    let decaying = log_nodes(gamma, n).filter(|c| c.ln_lambda >= constant_below).count();
    let mut nodes = Vec::with_capacity(decaying + 1);
    let mut constant = 0.0;
    for c in log_nodes(gamma, n) {
        if c.ln_lambda < constant_below {
            constant += c.ln_gain.exp();
        } else {
            nodes.push(Node { decay: -(-c.lambda).exp_m1(), gain: sign * c.ln_gain.exp() });
        }
    }
    if constant > 0.0 {
        nodes.push(Node { decay: 0.0, gain: sign * constant });
    }
    let last = horizon.saturating_sub(HEAD) as f64;
    let w_last: f64 = nodes.iter().map(|n| n.gain * (last * (-n.decay).ln_1p()).exp()).sum();
    nodes.retain(|node| node.gain.abs() >= 1e-20 * w_last.abs());
    nodes
}

/// The trapezoidal nodes from `x = ln(3N)` down, until `c_j` is negligible.
fn log_nodes(gamma: f64, n: f64) -> impl Iterator<Item = LogNode> {
    let ln_prefactor = (SPACING * (PI * gamma).sin().abs() / PI).ln();
    let (ln_n, head) = (n.ln(), HEAD as f64);
    let x_top = (3.0 * n).ln();
    let mut largest = f64::NEG_INFINITY;
    (0..).map_while(move |j| {
        let x = x_top - j as f64 * SPACING;
        let e = (-x).exp();
        let ln_lambda = x - e - ln_n;
        let lambda = ln_lambda.exp();
        // ln(1 − e^(−λ)), exact to 1e-27 through the series below λ = 1e-13.
        let ln_one_minus = if ln_lambda < -30.0 { ln_lambda - lambda / 2.0 } else { (-(-lambda).exp_m1()).ln() };
        let ln_c = ln_prefactor + ln_lambda + e.ln_1p() + gamma * lambda + gamma * ln_one_minus;
        largest = largest.max(ln_c);
        // Stop once c_j is below 1e-30 of the largest, and falling.
        (x >= 0.0 || ln_c >= largest - 69.0).then_some(LogNode { ln_lambda, lambda, ln_gain: ln_c - head * lambda })
    })
}
