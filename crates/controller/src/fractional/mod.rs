//! Grünwald–Letnikov fractional operators (MODEL.md §6) with lower terminal `t = 0`:
//!
//! ```text
//! D^γ f[n] ≈ h^(−γ) Σ_{k=0..n} w_k f[n−k],   w_0 = 1,  w_k = w_{k−1} (1 − (γ + 1)/k)
//! ```
//!
//! A negative order is a fractional integral; `γ = −1` is the rectangle rule and `γ = 0`
//! the identity. [`FractionalIntegral`] evaluates the sum on a stream of two-channel
//! samples with preallocated weights and history, so a step allocates nothing.
//! [`FractionalMethod`] names the selectable evaluation methods; the full-memory sum
//! (`gl-full`) is the reference every faster method is measured against.

use serde::{Deserialize, Serialize};

#[cfg(test)]
mod tests;

/// How the fractional operator of the sliding surface is evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FractionalMethod {
    /// The full-memory Grünwald–Letnikov sum: exact to the definition, `O(n)` per step.
    #[default]
    GlFull,
}

impl FractionalMethod {
    /// The name used in configuration files and tables.
    pub fn name(self) -> &'static str {
        match self {
            FractionalMethod::GlFull => "gl-full",
        }
    }
}

/// The first `count` Grünwald–Letnikov weights of order `gamma`.
pub fn gl_weights(gamma: f64, count: usize) -> Vec<f64> {
    let mut w = Vec::with_capacity(count);
    fill_weights(gamma, count, &mut w);
    w
}

fn fill_weights(gamma: f64, count: usize, w: &mut Vec<f64>) {
    w.clear();
    w.reserve_exact(count);
    let mut current = 1.0;
    for k in 0..count {
        if k > 0 {
            current *= 1.0 - (gamma + 1.0) / k as f64;
        }
        w.push(current);
    }
}

/// The direct `O(n²)` Grünwald–Letnikov evaluation of `D^γ f` at every sample of `f`
/// (`f[k] = f(k h)`): the textbook formula, kept as the independent reference.
pub fn grunwald_letnikov(gamma: f64, h: f64, f: &[f64]) -> Vec<f64> {
    let w = gl_weights(gamma, f.len());
    let scale = h.powf(-gamma);
    (0..f.len()).map(|n| scale * (0..=n).map(|k| w[k] * f[n - k]).sum::<f64>()).collect()
}

/// A streaming fractional operator of order `γ` on two channels at once.
///
/// Each [`push`](FractionalIntegral::push) appends the current samples and returns the
/// operator's value at the current step. `γ = −1` uses a running sum (the GL weights are
/// all 1 there); any other order keeps the full history.
#[derive(Debug, Clone, Default)]
pub struct FractionalIntegral {
    gamma: f64,
    scale: f64,
    running: bool,
    sum: [f64; 2],
    /// Weights in reverse order: `reversed[capacity − 1 − k] = w_k`.
    reversed: Vec<f64>,
    history: [Vec<f64>; 2],
}

impl FractionalIntegral {
    /// An operator of order `gamma` at step `h` for at most `capacity` samples.
    pub fn new(gamma: f64, h: f64, capacity: usize) -> Self {
        let mut op = Self::default();
        op.reset(gamma, h, capacity);
        op
    }

    /// Restarts the operator with new settings, reusing the allocations.
    pub fn reset(&mut self, gamma: f64, h: f64, capacity: usize) {
        self.gamma = gamma;
        self.scale = h.powf(-gamma);
        self.running = gamma == -1.0;
        self.sum = [0.0; 2];
        for channel in &mut self.history {
            channel.clear();
        }
        if self.running {
            self.reversed.clear();
            return;
        }
        fill_weights(gamma, capacity, &mut self.reversed);
        self.reversed.reverse();
        for channel in &mut self.history {
            channel.reserve(capacity);
        }
    }

    /// The order `γ`.
    pub fn order(&self) -> f64 {
        self.gamma
    }

    /// Appends `f[n]` for both channels and returns `D^γ f[n]`.
    ///
    /// # Panics
    /// If more samples are pushed than the capacity given at construction.
    #[inline]
    pub fn push(&mut self, f: [f64; 2]) -> [f64; 2] {
        if self.running {
            self.sum[0] += f[0];
            self.sum[1] += f[1];
            return [self.scale * self.sum[0], self.scale * self.sum[1]];
        }
        self.history[0].push(f[0]);
        self.history[1].push(f[1]);
        let len = self.history[0].len();
        assert!(len <= self.reversed.len(), "fractional history capacity {} exceeded", self.reversed.len());
        let weights = &self.reversed[self.reversed.len() - len..];
        let (a, b) = dot2(weights, &self.history[0], &self.history[1]);
        [self.scale * a, self.scale * b]
    }
}

/// `(Σ w·a, Σ w·b)` with four partial sums per channel in a fixed order: deterministic,
/// and short enough dependency chains for the processor to pipeline.
#[inline]
fn dot2(w: &[f64], a: &[f64], b: &[f64]) -> (f64, f64) {
    const LANES: usize = 4;
    let mut sa = [0.0; LANES];
    let mut sb = [0.0; LANES];
    let (wc, wr) = w.split_at(w.len() - w.len() % LANES);
    let (ac, ar) = a.split_at(wc.len());
    let (bc, br) = b.split_at(wc.len());
    for ((w4, a4), b4) in wc.chunks_exact(LANES).zip(ac.chunks_exact(LANES)).zip(bc.chunks_exact(LANES)) {
        for l in 0..LANES {
            sa[l] += w4[l] * a4[l];
            sb[l] += w4[l] * b4[l];
        }
    }
    let mut ta = (sa[0] + sa[1]) + (sa[2] + sa[3]);
    let mut tb = (sb[0] + sb[1]) + (sb[2] + sb[3]);
    for ((w, a), b) in wr.iter().zip(ar).zip(br) {
        ta += w * a;
        tb += w * b;
    }
    (ta, tb)
}
