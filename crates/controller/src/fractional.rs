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

#[cfg(test)]
mod tests {
    use super::*;

    /// Γ(x) by the Lanczos approximation (g = 7, n = 9), with reflection below 1/2.
    fn gamma_fn(x: f64) -> f64 {
        const P: [f64; 9] = [
            0.999_999_999_999_809_9,
            676.520_368_121_885_1,
            -1_259.139_216_722_402_8,
            771.323_428_777_653_1,
            -176.615_029_162_140_6,
            12.507_343_278_686_905,
            -0.138_571_095_265_720_12,
            9.984_369_578_019_572e-6,
            1.505_632_735_149_311_6e-7,
        ];
        if x < 0.5 {
            std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma_fn(1.0 - x))
        } else {
            let x = x - 1.0;
            let t = x + 7.5;
            let a = P[0] + (1..9).map(|i| P[i] / (x + i as f64)).sum::<f64>();
            (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
        }
    }

    #[test]
    fn lanczos_gamma_is_right() {
        assert!((gamma_fn(0.5) - std::f64::consts::PI.sqrt()).abs() < 1e-13);
        assert!((gamma_fn(5.0) - 24.0).abs() < 1e-10);
        assert!((gamma_fn(1.5) - 0.886_226_925_452_758).abs() < 1e-13);
    }

    /// Error at t = 1 of the streaming operator applied to `t^k`.
    fn error_at_one(gamma: f64, k: i32, h: f64) -> f64 {
        let n = (1.0 / h).round() as usize;
        let mut op = FractionalIntegral::new(gamma, h, n + 1);
        let mut last = [0.0; 2];
        for i in 0..=n {
            let t = i as f64 * h;
            last = op.push([t.powi(k), 2.0 * t.powi(k)]);
        }
        let exact = gamma_fn(k as f64 + 1.0) / gamma_fn(k as f64 + 1.0 - gamma);
        assert!((last[1] - 2.0 * last[0]).abs() < 1e-12 * last[0].abs().max(1.0), "channels are independent");
        (last[0] - exact).abs()
    }

    #[test]
    fn power_functions_match_the_analytic_derivative_with_first_order_convergence() {
        for gamma in [-0.5, 0.3, 0.5, 0.7] {
            for k in [1, 2] {
                let errors: Vec<f64> = [1e-2, 5e-3, 2.5e-3].iter().map(|&h| error_at_one(gamma, k, h)).collect();
                assert!(errors[2] < 5e-3, "γ={gamma}, k={k}: {errors:?}");
                for pair in errors.windows(2) {
                    let ratio = pair[0] / pair[1];
                    assert!((1.8..2.2).contains(&ratio), "γ={gamma}, k={k}: ratio {ratio}, errors {errors:?}");
                }
            }
        }
    }

    #[test]
    fn streaming_matches_the_direct_formula() {
        let h = 0.01;
        let f: Vec<f64> = (0..503).map(|i| (i as f64 * h * 3.0).sin() + 0.2).collect();
        for gamma in [-0.8, -0.5, -0.2, 0.4] {
            let reference = grunwald_letnikov(gamma, h, &f);
            let mut op = FractionalIntegral::new(gamma, h, f.len());
            for (i, &x) in f.iter().enumerate() {
                let got = op.push([x, -x])[0];
                assert!((got - reference[i]).abs() <= 1e-12 * reference[i].abs().max(1.0), "γ={gamma}, n={i}");
            }
        }
    }

    #[test]
    fn order_minus_one_is_the_rectangle_rule_and_order_zero_the_identity() {
        let h = 0.1;
        let f: Vec<f64> = (0..50).map(|i| (i as f64).sqrt() - 3.0).collect();
        let rect = grunwald_letnikov(-1.0, h, &f);
        let mut running = FractionalIntegral::new(-1.0, h, f.len());
        let mut sum = 0.0;
        for (i, &x) in f.iter().enumerate() {
            sum += x;
            assert!((rect[i] - h * sum).abs() < 1e-12);
            assert!((running.push([x, x])[0] - h * sum).abs() < 1e-12);
        }
        let identity = grunwald_letnikov(0.0, h, &f);
        assert_eq!(identity, f);
        assert!(gl_weights(-1.0, 10).iter().all(|&w| w == 1.0));
        assert_eq!(gl_weights(0.0, 4), vec![1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn derivative_is_the_backward_difference_of_the_integral_of_order_alpha_minus_one() {
        let h = 0.01;
        let f: Vec<f64> = (0..300).map(|i| (i as f64 * h).powf(1.3) + (i as f64 * h * 2.0).cos()).collect();
        for alpha in [0.2, 0.5, 0.9] {
            let derivative = grunwald_letnikov(alpha, h, &f);
            let integral = grunwald_letnikov(alpha - 1.0, h, &f);
            for n in 0..f.len() {
                let previous = if n == 0 { 0.0 } else { integral[n - 1] };
                let diff = (integral[n] - previous) / h;
                assert!((diff - derivative[n]).abs() < 1e-9 * derivative[n].abs().max(1.0), "α={alpha}, n={n}");
            }
        }
    }

    #[test]
    fn reset_reuses_the_operator() {
        let mut op = FractionalIntegral::new(-0.5, 0.1, 10);
        for _ in 0..10 {
            op.push([1.0, 1.0]);
        }
        op.reset(-0.5, 0.1, 10);
        let fresh = FractionalIntegral::new(-0.5, 0.1, 10).push([1.0, 2.0]);
        assert_eq!(op.push([1.0, 2.0]), fresh);
        assert_eq!(op.order(), -0.5);
    }
}
