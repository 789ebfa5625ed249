//! The closed loop under `gl-fast` gives the metrics of `gl-full` (MODEL.md §6, §8): on
//! the twelve default cases (every reference × the paper's presets, 30 s) and on
//! fractional surfaces off the default order and power.
//!
//! Every metric must agree within 1e-8 relative, or within ten times the run's own
//! sensitivity where that is larger: the largest difference `gl-full` makes to itself
//! when the initial pose is perturbed by ±1e-15 relative. The integral presets use a
//! running sum whatever the method, so there the metrics must be identical.
//!
//! Measured (relative difference gl-fast vs gl-full / own sensitivity):
//!
//! | case (fosmc-sta) | limited metrics | difference | sensitivity |
//! | --- | --- | --- | --- |
//! | circle, α 0.5, ε 0.8 | chatter_right, chatter_left | 5.8e-7, 7.1e-7 | 5.4e-6, 6.7e-6 |
//! | eight, α 0.5, ε 0.8 | chatter_right, chatter_left | 1.3e-6, 1.4e-6 | 1.3e-6, 1.4e-6 |
//! | circle, α 0.3, ε 0.6 | chatter_right, chatter_left | 2.2e-5, 3.0e-5 | 8.9e-6, 1.3e-5 |
//! | circle, α 0.7, ε 0.6 | 20 of the 25, all but ise_y, ise_v, pos_err_max_post, recovery_time, tau_peak | up to 1.0e-5 | up to 1.6e-5 |
//!
//! Every other metric of these cases, and every metric of lemniscate (α 0.5, ε 0.8, at
//! most 6e-14), of ε = 1 (α 0.3, 0.7: at most 5e-12) and of α 0.9, ε 0.6 (1e-13), is
//! within 1e-8. With `ε < 1` the power `|e|^ε` has an unbounded slope at `e = 0`, so
//! where the sliding variable chatters about zero a rounding-level change (the pose
//! perturbation as much as the method) moves the chattering sequence. α 0.9, ε 1 diverges
//! for both methods at t = 0.016 s.

use wmr_controller::{ControllerParams, FractionalMethod, Preset, SmcController, SurfaceKind};
use wmr_model::{Experiment, METRICS, Metrics, Outcome, SolverParams, Termination, Trajectory, simulate};

fn experiment(trajectory: Trajectory) -> Experiment {
    Experiment {
        plant: Default::default(),
        initial: Default::default(),
        trajectory,
        reference: Default::default(),
        fault: Default::default(),
        solver: SolverParams::default(),
    }
}

fn run(preset: Preset, params: &ControllerParams, exp: &Experiment) -> Outcome {
    let mut law = SmcController::new(preset, params, exp, Default::default());
    simulate(exp, &mut law, &mut wmr_model::NoProbe)
}

fn ended_at(outcome: &Outcome) -> Option<f64> {
    match outcome.termination {
        Termination::Completed => None,
        Termination::Diverged { time, .. } => Some(time),
    }
}

/// `|a − b| / max(|a|, |b|)`, 0 for two equal values or two `None`s.
fn relative(a: Option<f64>, b: Option<f64>) -> f64 {
    match (a, b) {
        (Some(a), Some(b)) if a == b => 0.0,
        (Some(a), Some(b)) => (a - b).abs() / a.abs().max(b.abs()),
        (None, None) => 0.0,
        _ => f64::INFINITY,
    }
}

/// Checks gl-fast against gl-full for one case; returns the metrics whose bound is set by
/// the run's sensitivity rather than by 1e-8.
fn check(preset: Preset, trajectory: Trajectory, alpha: f64, epsilon: f64) -> Vec<&'static str> {
    let exp = experiment(trajectory);
    let mut params = ControllerParams::default();
    (params.surface.alpha, params.surface.epsilon) = (alpha, epsilon);
    let full = run(preset, &params, &exp);
    params.surface.method = FractionalMethod::GlFast;
    let fast = run(preset, &params, &exp);
    let case = format!("{} on {} (α = {alpha}, ε = {epsilon})", preset.name(), trajectory.name());
    assert_eq!((fast.steps, ended_at(&fast)), (full.steps, ended_at(&full)), "{case}: the runs end alike");
    let (full, fast) = (full.metrics, fast.metrics);
    if preset.surface() == SurfaceKind::Integral {
        assert_eq!(fast, full, "{case}: the integral surface ignores the method");
        return Vec::new();
    }
    let differences: Vec<f64> = full.values().iter().zip(fast.values()).map(|(a, b)| relative(*a, b)).collect();
    let (worst, at) =
        differences.iter().zip(METRICS).fold((0.0, ""), |m, (&d, i)| if d > m.0 { (d, i.name) } else { m });
    println!("{case}: largest difference {worst:.1e} ({at})");
    if differences.iter().all(|&d| d <= 1e-8) {
        return Vec::new();
    }
    // The run's own sensitivity: gl-full with the initial pose moved by ±1e-15 relative.
    params.surface.method = FractionalMethod::GlFull;
    let moved: Vec<Metrics> = [1e-15, -1e-15]
        .iter()
        .map(|delta| {
            let mut moved = exp;
            moved.initial.pose = moved.initial.pose.map(|p| p * (1.0 + delta));
            run(preset, &params, &moved).metrics
        })
        .collect();
    let mut limited = Vec::new();
    for (i, info) in METRICS.iter().enumerate() {
        let sensitivity = moved.iter().map(|m| relative(full.values()[i], m.values()[i])).fold(0.0, f64::max);
        let d = differences[i];
        assert!(
            d <= 1e-8_f64.max(10.0 * sensitivity),
            "{case}: {} differs by {d:e}, sensitivity {sensitivity:e}",
            info.name
        );
        if d > 1e-8 {
            println!("  {}: difference {d:.1e}, own sensitivity {sensitivity:.1e}", info.name);
            limited.push(info.name);
        }
    }
    limited
}

#[test]
fn default_cases_give_the_metrics_of_gl_full() {
    for trajectory in Trajectory::ALL {
        for preset in Preset::PAPER {
            check(preset, trajectory, 0.5, 0.8);
        }
    }
}

#[test]
fn fractional_cases_off_the_default_give_the_metrics_of_gl_full() {
    for alpha in [0.3, 0.7, 0.9] {
        for epsilon in [0.6, 1.0] {
            let limited = check(Preset::FosmcSta, Trajectory::Circle, alpha, epsilon);
            if epsilon == 1.0 {
                assert!(limited.is_empty(), "α = {alpha}, ε = 1: {limited:?} beyond 1e-8");
            }
        }
    }
}
