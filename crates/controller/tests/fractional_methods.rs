//! `gl-fast` and `gl-short` against the `gl-full` reference (docs/model.md §6): the weights
//! the fast operator applies, its outputs over 10⁶ steps on a smooth and a chattering
//! signal, and the bias of the short memory on a constant.

use std::sync::Arc;

use wmr_controller::fractional::{FractionalIntegral, SoeKernel, gl_weights, soe::HEAD};

const H: f64 = 1e-3;
const ORDERS: [f64; 6] = [-0.9, -0.5, -0.1, 0.1, 0.5, 0.9];

/// A fixed-seed generator (splitmix64) of uniform numbers in `[−1, 1)`.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Channel 0: a smooth mix of sines and cosines; channel 1: `|e|^½ sign(e)` of a sine with
/// uniform noise, which changes sign many times per second near each zero crossing.
fn signals(n: usize) -> [Vec<f64>; 2] {
    let mut noise = Noise(0x5eed);
    let smooth = (0..n).map(|i| {
        let t = i as f64 * H;
        (1.3 * t).sin() + 0.5 * (0.2 * t + 0.3).cos() + 0.2
    });
    let chattering = (0..n).map(|i| {
        let e = (0.7 * i as f64 * H).sin() + 0.05 * noise.next();
        e.abs().sqrt().copysign(e)
    });
    let smooth = smooth.collect();
    [smooth, chattering.collect()]
}

fn run(mut op: FractionalIntegral, f: &[Vec<f64>; 2]) -> [Vec<f64>; 2] {
    let mut out = [Vec::with_capacity(f[0].len()), Vec::with_capacity(f[0].len())];
    for (a, b) in f[0].iter().zip(&f[1]) {
        let v = op.push([*a, *b]);
        out[0].push(v[0]);
        out[1].push(v[1]);
    }
    out
}

/// `h^(−γ) Σ_{k=0..n} w_k f[n−k]` with the exact weights, directly.
fn full_at(w: &[f64], scale: f64, f: &[f64], n: usize) -> f64 {
    scale * (0..=n).map(|k| w[k] * f[n - k]).sum::<f64>()
}

#[test]
fn soe_tail_weights_match_the_recursion() {
    // The operator's response to a unit impulse is h^(−γ) times the weights it applies,
    // through the very recursion of a step; compared with the exact recursion at every k.
    // Relative to each weight, so the tiny weights far out in the tail (|w_k| ~ k^(−γ−1),
    // 1e-12 at k = 10⁶ for γ = 0.9) set the figure: 4.4e-10 at worst (γ = 0.9), 1e-11 and
    // below for γ ≤ −0.5. What the method must meet is the bound on its outputs, checked
    // in the next test.
    for (n, bound) in [(1_000, 1e-9), (30_000, 1e-9), (1_000_000, 1e-9)] {
        for gamma in [-0.99, -0.9, -0.5, -0.1, 0.1, 0.5, 0.9] {
            let kernel = Arc::new(SoeKernel::new(gamma, H, n));
            let mut op = FractionalIntegral::fast(Arc::clone(&kernel));
            let exact = gl_weights(gamma, n);
            let scale = H.powf(-gamma);
            let mut worst: f64 = 0.0;
            for (k, w) in exact.iter().enumerate() {
                let got = op.push([if k == 0 { 1.0 } else { 0.0 }, if k == 0 { -2.0 } else { 0.0 }]);
                assert_eq!(got[1], -2.0 * got[0], "channels are independent");
                let rel = (got[0] / scale - w).abs() / w.abs();
                if k < HEAD {
                    assert!(rel < 1e-15, "γ={gamma}: head weight {k} off by {rel:e}");
                }
                worst = worst.max(rel);
            }
            println!("N = {n:7}, γ = {gamma:5}: {} nodes, tail weights within {worst:.1e}", kernel.node_count());
            assert!(worst <= bound, "N={n}, γ={gamma}: tail weights off by {worst:e} relative");
            let k = n * 3 / 4;
            assert!((kernel.weight(k) - exact[k]).abs() <= bound * exact[k].abs(), "weight({k})");
        }
    }
}

#[test]
fn gl_fast_equals_gl_full_over_a_million_steps() {
    // Checks max_n |fast − full| / max_n |full| ≤ 1e-11 over 10⁶ steps, h = 1e-3, on both
    // signals, with `full` the exact-weight sum at: every n below 20,000 (streaming
    // gl-full), the last 200 steps, and 100 steps spread geometrically in between (each
    // recomputed directly, O(n)). The maximum of |full| is taken over the checked steps
    // only, which can only make the ratio larger. Together with the per-weight test above
    // (every applied weight within 1e-9 of the exact one, relative) this bounds the
    // worst step. The bound asserted, 1e-11, is ten times tighter than required (1e-10).
    let steps = 1_000_000;
    let every = 20_000;
    let f = signals(steps);
    let mut sampled: Vec<usize> =
        (0..100).map(|i| (every as f64 * (50.0f64).powf(i as f64 / 100.0)) as usize).collect();
    sampled.extend(steps - 200..steps);
    for gamma in ORDERS {
        let fast = run(FractionalIntegral::fast(Arc::new(SoeKernel::new(gamma, H, steps))), &f);
        let head = [f[0][..every].to_vec(), f[1][..every].to_vec()];
        let full = run(FractionalIntegral::new(gamma, H, every), &head);
        let w = gl_weights(gamma, steps);
        let scale = H.powf(-gamma);
        for c in 0..2 {
            let mut worst: f64 = 0.0;
            let mut largest: f64 = 0.0;
            for n in 0..every {
                worst = worst.max((fast[c][n] - full[c][n]).abs());
                largest = largest.max(full[c][n].abs());
            }
            for &n in &sampled {
                let reference = full_at(&w, scale, &f[c], n);
                worst = worst.max((fast[c][n] - reference).abs());
                largest = largest.max(reference.abs());
            }
            let rel = worst / largest;
            println!("γ = {gamma:5}, channel {c}: max |fast − full| / max |full| = {rel:.2e}");
            // The requirement is 1e-10; measured at most 2.9e-12 (γ = −0.9).
            assert!(rel <= 1e-11, "γ={gamma}, channel {c}: {rel:e}");
        }
    }
}

#[test]
fn gl_fast_special_orders_are_exact() {
    // γ = −1 is the running sum and γ = 0 the identity, with or without a tail.
    let f = signals(500);
    for horizon in [10, 500] {
        let sum = run(FractionalIntegral::fast(Arc::new(SoeKernel::new(-1.0, 0.1, horizon))), &f);
        let identity = run(FractionalIntegral::fast(Arc::new(SoeKernel::new(0.0, 0.1, horizon))), &f);
        let mut running = 0.0;
        for n in 0..500 {
            running += f[0][n];
            assert_eq!(sum[0][n], 0.1 * running);
            assert_eq!(identity[0][n], f[0][n]);
        }
    }
}

#[test]
fn gl_fast_reuses_and_rebuilds_its_kernel() {
    let mut op = FractionalIntegral::default();
    op.reset_fast_for(-0.4, H, 3_000);
    let first = Arc::clone(op.kernel().unwrap());
    op.reset_fast_for(-0.4, H, 3_000);
    assert!(Arc::ptr_eq(&first, op.kernel().unwrap()), "same settings: the same kernel");
    for (gamma, h, horizon) in [(-0.3, H, 3_000), (-0.4, 2e-3, 3_000), (-0.4, H, 3_001)] {
        op.reset_fast_for(gamma, h, horizon);
        assert!(op.kernel().unwrap().is_for(gamma, h, horizon));
    }
}

#[test]
fn gl_short_of_a_constant_misses_exactly_the_tail_of_the_weights() {
    // For f = 1, full − short = h^(−γ) Σ_{k=M..n} w_k at every n, and short stays at
    // h^(−γ) Σ_{k<M} w_k once the window is full: a bias that grows with t for γ < 0.
    // Expected at t = 5 s with L = 1 s: full ≈ t^(−γ)/Γ(1−γ), short ≈ L^(−γ)/Γ(1−γ).
    let (m, n) = (1_000, 5_001);
    for (gamma, full_at_5, short_at_5) in [
        (-0.5, 2.523_133, std::f64::consts::FRAC_2_SQRT_PI), // 2√(5/π), 2/√π
        (-0.2, 1.502_697, 1.089_124),                        // 5^0.2/Γ(1.2), 1/Γ(1.2)
        (0.5, 0.252_313, 0.564_190),                         // 1/√(5π), 1/√π
    ] {
        let ones = [vec![1.0; n], vec![1.0; n]];
        let full = run(FractionalIntegral::new(gamma, H, n), &ones)[0].clone();
        let short = run(FractionalIntegral::short(gamma, H, n, m), &ones)[0].clone();
        let w = gl_weights(gamma, n);
        let scale = H.powf(-gamma);
        let mut tail = 0.0;
        for i in 0..n {
            if i >= m {
                tail += w[i];
            }
            let expected = scale * tail;
            assert!((full[i] - short[i] - expected).abs() <= 1e-12 * full[i].abs(), "γ={gamma}, n={i}");
            if i < m {
                assert_eq!(short[i], full[i], "γ={gamma}: identical while the window holds every sample");
            }
        }
        let last = n - 1;
        assert!((full[last] - full_at_5).abs() < 2e-3, "γ={gamma}: full {}", full[last]);
        assert!((short[last] - short_at_5).abs() < 2e-3, "γ={gamma}: short {}", short[last]);
        assert!((full[last] - short[last]).abs() > 0.25 * full[last].abs(), "γ={gamma}: the bias is visible");
    }
}

#[test]
fn gl_short_with_a_window_longer_than_the_run_is_gl_full() {
    let f = signals(3_000);
    for gamma in [-0.7, -1.0, 0.3] {
        let full = run(FractionalIntegral::new(gamma, H, 3_000), &f);
        let short = run(FractionalIntegral::short(gamma, H, 3_000, 10_000), &f);
        assert_eq!(full, short, "γ={gamma}");
    }
}

#[test]
fn gl_fast_and_gl_short_converge_to_the_analytic_derivative_of_a_power() {
    // D^γ t = t^(1−γ)/Γ(2−γ) at t = 1, first order in h as for gl-full.
    for (gamma, gamma_2_minus) in [(-0.5, 1.329_340_388_179_137), (0.5, 0.886_226_925_452_758)] {
        for h in [1e-2, 5e-3] {
            let n = (1.0 / h) as usize + 1;
            let t: Vec<f64> = (0..n).map(|i| i as f64 * h).collect();
            let f = [t.clone(), t];
            let exact = 1.0 / gamma_2_minus;
            let full = run(FractionalIntegral::new(gamma, h, n), &f)[0][n - 1];
            let fast = run(FractionalIntegral::fast(Arc::new(SoeKernel::new(gamma, h, n))), &f)[0][n - 1];
            // Within the bound of the outputs over 10⁶ steps (above): 3.2e-12 measured.
            assert!((fast - full).abs() < 1e-11 * full.abs(), "γ={gamma}, h={h}: {:e}", fast - full);
            assert!((full - exact).abs() < 2.0 * h, "γ={gamma}, h={h}: {full} vs {exact}");
        }
    }
}
