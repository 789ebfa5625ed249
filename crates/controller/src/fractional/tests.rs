//! Unit tests of the Grünwald–Letnikov weights and of the streaming operators.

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

#[test]
fn feeding_a_history_then_pushing_is_pushing_it_all() {
    let h = 0.01;
    let f: Vec<f64> = (0..400).map(|i| (i as f64 * h * 5.0).sin()).collect();
    let make = |method: usize| match method {
        0 => FractionalIntegral::new(-0.6, h, f.len()),
        1 => FractionalIntegral::short(-0.6, h, f.len(), 50),
        2 => FractionalIntegral::fast(Arc::new(SoeKernel::new(-0.6, h, f.len()))),
        _ => FractionalIntegral::new(-1.0, h, f.len()),
    };
    for method in 0..4 {
        let (mut pushed, mut fed) = (make(method), make(method));
        for &x in &f[..f.len() - 1] {
            pushed.push([x, 2.0 * x]);
            fed.feed([x, 2.0 * x]);
        }
        let last = f[f.len() - 1];
        assert_eq!(fed.push([last, 0.0]), pushed.push([last, 0.0]), "method {method}");
    }
}
