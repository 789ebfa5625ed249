//! Tracking metrics of one run (MODEL.md §8), accumulated step by step with the
//! rectangle rule so that a run needs no stored time series.

use crate::fault::FaultParams;
use crate::stepping::{SolverParams, StepSample};
use crate::wrap_angle;

/// Name, unit and meaning of one metric; [`METRICS`] lists them in column order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MetricInfo {
    /// Column name.
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// What it measures.
    pub description: &'static str,
}

const fn info(name: &'static str, unit: &'static str, description: &'static str) -> MetricInfo {
    MetricInfo { name, unit, description }
}

/// Every metric, in the order of [`Metrics::values`].
pub const METRICS: [MetricInfo; 25] = [
    info("ise_x", "m²·s", "∫ e_x² dt over [0, T], e_x = x_r − x (paper eq. 31)"),
    info("iae_x", "m·s", "∫ |e_x| dt over [0, T]"),
    info("itae_x", "m·s²", "∫ t |e_x| dt over [0, T]"),
    info("ise_y", "m²·s", "∫ e_y² dt over [0, T], e_y = y_r − y"),
    info("iae_y", "m·s", "∫ |e_y| dt over [0, T]"),
    info("itae_y", "m·s²", "∫ t |e_y| dt over [0, T]"),
    info("ise_theta", "rad²·s", "∫ θ_e² dt over [0, T], θ_e = wrap(θ_r − θ)"),
    info("iae_theta", "rad·s", "∫ |θ_e| dt over [0, T]"),
    info("itae_theta", "rad·s²", "∫ t |θ_e| dt over [0, T]"),
    info("ise_x_post", "m²·s", "∫ e_x² dt over the post-fault window [T_f, T]"),
    info("iae_x_post", "m·s", "∫ |e_x| dt over [T_f, T]"),
    info("itae_x_post", "m·s²", "∫ t |e_x| dt over [T_f, T] (absolute time t)"),
    info("ise_y_post", "m²·s", "∫ e_y² dt over [T_f, T]"),
    info("iae_y_post", "m·s", "∫ |e_y| dt over [T_f, T]"),
    info("itae_y_post", "m·s²", "∫ t |e_y| dt over [T_f, T] (absolute time t)"),
    info("ise_v", "m²/s", "∫ (v_c − v)² dt over [0, T], velocity tracking"),
    info("ise_omega", "rad²/s", "∫ (ω_c − ω)² dt over [0, T], angular-velocity tracking"),
    info("pos_err_max_post", "m", "max of sqrt(e_x² + e_y²) over [T_f, T]"),
    info("pos_err_final", "m", "sqrt(e_x² + e_y²) at the last sample t = (N−1) h"),
    info("recovery_time", "s", "time after T_f until the position error stays below the recovery band (null if never)"),
    info("effort", "N²·m²·s", "∫ (τ1² + τ2²) dt of the applied torque"),
    info("tau_peak", "N·m", "max |τ_i| of the applied torque over both wheels"),
    info("chatter_right", "N·m/s", "Σ |τ1[n] − τ1[n−1]| / T"),
    info("chatter_left", "N·m/s", "Σ |τ2[n] − τ2[n−1]| / T"),
    info("fault_est_rms", "m/s² (mixed)", "sqrt(mean |φ − φ̂|²) over [T_f, T]"),
];

/// The metrics of one run. Post-fault quantities are `None` when the run has no
/// post-fault samples (fault disabled, or onset at or after the end).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[allow(missing_docs)] // each field is documented in METRICS, in the same order
pub struct Metrics {
    pub ise_x: f64,
    pub iae_x: f64,
    pub itae_x: f64,
    pub ise_y: f64,
    pub iae_y: f64,
    pub itae_y: f64,
    pub ise_theta: f64,
    pub iae_theta: f64,
    pub itae_theta: f64,
    pub ise_x_post: Option<f64>,
    pub iae_x_post: Option<f64>,
    pub itae_x_post: Option<f64>,
    pub ise_y_post: Option<f64>,
    pub iae_y_post: Option<f64>,
    pub itae_y_post: Option<f64>,
    pub ise_v: f64,
    pub ise_omega: f64,
    pub pos_err_max_post: Option<f64>,
    pub pos_err_final: f64,
    pub recovery_time: Option<f64>,
    pub effort: f64,
    pub tau_peak: f64,
    pub chatter_right: f64,
    pub chatter_left: f64,
    pub fault_est_rms: Option<f64>,
}

impl Metrics {
    /// The values in the order of [`METRICS`].
    pub fn values(&self) -> [Option<f64>; 25] {
        let m = self;
        [
            Some(m.ise_x),
            Some(m.iae_x),
            Some(m.itae_x),
            Some(m.ise_y),
            Some(m.iae_y),
            Some(m.itae_y),
            Some(m.ise_theta),
            Some(m.iae_theta),
            Some(m.itae_theta),
            m.ise_x_post,
            m.iae_x_post,
            m.itae_x_post,
            m.ise_y_post,
            m.iae_y_post,
            m.itae_y_post,
            Some(m.ise_v),
            Some(m.ise_omega),
            m.pos_err_max_post,
            Some(m.pos_err_final),
            m.recovery_time,
            Some(m.effort),
            Some(m.tau_peak),
            Some(m.chatter_right),
            Some(m.chatter_left),
            m.fault_est_rms,
        ]
    }

    /// The value of the metric called `name`, if there is one of that name.
    pub fn get(&self, name: &str) -> Option<Option<f64>> {
        METRICS.iter().position(|m| m.name == name).map(|i| self.values()[i])
    }
}

/// Integral error `[ISE, IAE, ITAE]` of one signal, accumulated without the factor `h`.
#[derive(Debug, Clone, Copy, Default)]
struct Integrals([f64; 3]);

impl Integrals {
    #[inline]
    fn add(&mut self, t: f64, e: f64) {
        let a = e.abs();
        self.0[0] += e * e;
        self.0[1] += a;
        self.0[2] += t * a;
    }
}

/// Accumulates [`Metrics`] over the steps of one run.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    h: f64,
    duration: f64,
    fault: FaultParams,
    post_start: f64,
    band: f64,
    x: Integrals,
    y: Integrals,
    theta: Integrals,
    x_post: Integrals,
    y_post: Integrals,
    ise_v: f64,
    ise_omega: f64,
    post_samples: usize,
    post_max: f64,
    last_outside_band: Option<f64>,
    last_distance: f64,
    effort: f64,
    tau_peak: f64,
    chatter: [f64; 2],
    previous_torque: Option<[f64; 2]>,
    fault_sq: f64,
    next_time: f64,
}

impl MetricsAccumulator {
    /// A fresh accumulator for a run of `steps` steps.
    pub fn new(fault: &FaultParams, solver: &SolverParams, steps: usize) -> Self {
        Self {
            h: solver.step,
            duration: steps as f64 * solver.step,
            fault: *fault,
            post_start: fault.onset,
            band: solver.recovery_band,
            x: Integrals::default(),
            y: Integrals::default(),
            theta: Integrals::default(),
            x_post: Integrals::default(),
            y_post: Integrals::default(),
            ise_v: 0.0,
            ise_omega: 0.0,
            post_samples: 0,
            post_max: 0.0,
            last_outside_band: None,
            last_distance: f64::NAN,
            effort: 0.0,
            tau_peak: 0.0,
            chatter: [0.0; 2],
            previous_torque: None,
            fault_sq: 0.0,
            next_time: 0.0,
        }
    }

    /// Adds the sample of one control step.
    #[inline]
    pub fn record(&mut self, s: &StepSample) {
        let m = &s.measurement;
        let t = m.t;
        let ex = m.reference.x - m.pose[0];
        let ey = m.reference.y - m.pose[1];
        let etheta = wrap_angle(m.reference.theta - m.pose[2]);
        self.x.add(t, ex);
        self.y.add(t, ey);
        self.theta.add(t, etheta);
        let ev = s.command.velocity_command[0] - m.velocity[0];
        let ew = s.command.velocity_command[1] - m.velocity[1];
        self.ise_v += ev * ev;
        self.ise_omega += ew * ew;
        let distance = ex.hypot(ey);
        self.last_distance = distance;
        if self.fault.is_active(t) {
            self.post_samples += 1;
            self.x_post.add(t, ex);
            self.y_post.add(t, ey);
            self.post_max = self.post_max.max(distance);
            if distance >= self.band {
                self.last_outside_band = Some(t);
            }
            let d0 = s.fault[0] - s.command.fault_estimate[0];
            let d1 = s.fault[1] - s.command.fault_estimate[1];
            self.fault_sq += d0 * d0 + d1 * d1;
        }
        let [t1, t2] = s.applied;
        self.effort += t1 * t1 + t2 * t2;
        self.tau_peak = self.tau_peak.max(t1.abs()).max(t2.abs());
        if let Some([p1, p2]) = self.previous_torque {
            self.chatter[0] += (t1 - p1).abs();
            self.chatter[1] += (t2 - p2).abs();
        }
        self.previous_torque = Some(s.applied);
        self.next_time = t + self.h;
    }

    /// The metrics of the samples recorded so far.
    pub fn finish(&self) -> Metrics {
        let h = self.h;
        let post = self.post_samples > 0;
        let opt = |v: f64| post.then_some(v);
        let recovery_time = if !post {
            None
        } else {
            match self.last_outside_band {
                None => Some(0.0),
                // Still outside the band at the last sample: it never recovered.
                Some(t) if t + h >= self.next_time - 0.5 * h => None,
                Some(t) => Some(t + h - self.post_start),
            }
        };
        Metrics {
            ise_x: self.x.0[0] * h,
            iae_x: self.x.0[1] * h,
            itae_x: self.x.0[2] * h,
            ise_y: self.y.0[0] * h,
            iae_y: self.y.0[1] * h,
            itae_y: self.y.0[2] * h,
            ise_theta: self.theta.0[0] * h,
            iae_theta: self.theta.0[1] * h,
            itae_theta: self.theta.0[2] * h,
            ise_x_post: opt(self.x_post.0[0] * h),
            iae_x_post: opt(self.x_post.0[1] * h),
            itae_x_post: opt(self.x_post.0[2] * h),
            ise_y_post: opt(self.y_post.0[0] * h),
            iae_y_post: opt(self.y_post.0[1] * h),
            itae_y_post: opt(self.y_post.0[2] * h),
            ise_v: self.ise_v * h,
            ise_omega: self.ise_omega * h,
            pos_err_max_post: opt(self.post_max),
            pos_err_final: self.last_distance,
            recovery_time,
            effort: self.effort * h,
            tau_peak: self.tau_peak,
            chatter_right: self.chatter[0] / self.duration,
            chatter_left: self.chatter[1] / self.duration,
            fault_est_rms: opt((self.fault_sq / self.post_samples.max(1) as f64).sqrt()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RefSample;
    use crate::stepping::{Command, Measurement};

    /// Feeds a synthetic error signal `e_x(t) = t`, `e_y = 0.5` into the accumulator.
    fn accumulate(fault: &FaultParams, solver: &SolverParams, band_exit: f64) -> Metrics {
        let steps = solver.steps();
        let mut acc = MetricsAccumulator::new(fault, solver, steps);
        for n in 0..steps {
            let t = n as f64 * solver.step;
            let ex = if t < band_exit { 1.0 } else { 0.0 };
            let sample = StepSample {
                measurement: Measurement {
                    n,
                    t,
                    pose: [-ex, 0.0, 0.0],
                    velocity: [0.0, 0.0],
                    reference: RefSample { theta: 0.1, ..RefSample::default() },
                },
                command: Command { velocity_command: [2.0, 0.0], ..Command::default() },
                applied: if n % 2 == 0 { [1.0, -1.0] } else { [-1.0, 1.0] },
                delivered: [0.0; 2],
                fault: [3.0, 4.0],
            };
            acc.record(&sample);
        }
        acc.finish()
    }

    #[test]
    fn rectangle_rule_values() {
        let solver = SolverParams { step: 0.01, duration: 10.0, ..SolverParams::default() };
        let fault = FaultParams { onset: 4.0, ..FaultParams::default() };
        let m = accumulate(&fault, &solver, 6.0);
        // e_x = 1 on [0, 6): 600 samples.
        assert!((m.ise_x - 6.0).abs() < 1e-9 && (m.iae_x - 6.0).abs() < 1e-9);
        // ITAE = h Σ t_n over n < 600 = h² Σ n = 1e-4 · 599·600/2.
        assert!((m.itae_x - 1e-4 * 179_700.0).abs() < 1e-9);
        assert_eq!(m.ise_y, 0.0);
        assert!((m.ise_theta - 0.01 * 10.0).abs() < 1e-9);
        // Post-fault window [4, 10): e_x = 1 on [4, 6).
        assert!((m.ise_x_post.unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(m.pos_err_max_post, Some(1.0));
        assert_eq!(m.pos_err_final, 0.0);
        // Last sample outside the band at t = 5.99, so recovered at 6.0, 2 s after the onset.
        assert!((m.recovery_time.unwrap() - 2.0).abs() < 1e-9);
        assert!((m.ise_v - 4.0 * 10.0).abs() < 1e-9);
        assert!((m.effort - 2.0 * 10.0).abs() < 1e-9);
        assert_eq!(m.tau_peak, 1.0);
        // |Δτ| = 2 at each of 999 steps, over T = 10 s.
        assert!((m.chatter_right - 2.0 * 999.0 / 10.0).abs() < 1e-9);
        // φ̂ = 0, φ = [3, 4]: RMS error 5.
        assert!((m.fault_est_rms.unwrap() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn recovery_is_null_when_the_error_never_settles_and_zero_when_it_never_left() {
        let solver = SolverParams { step: 0.01, duration: 10.0, ..SolverParams::default() };
        let fault = FaultParams { onset: 4.0, ..FaultParams::default() };
        assert_eq!(accumulate(&fault, &solver, 20.0).recovery_time, None);
        assert_eq!(accumulate(&fault, &solver, 1.0).recovery_time, Some(0.0));
    }

    #[test]
    fn post_fault_metrics_are_null_without_a_fault() {
        let solver = SolverParams { step: 0.01, duration: 10.0, ..SolverParams::default() };
        let m = accumulate(&FaultParams { enabled: false, ..FaultParams::default() }, &solver, 6.0);
        assert_eq!((m.ise_x_post, m.recovery_time, m.fault_est_rms, m.pos_err_max_post), (None, None, None, None));
        assert!((m.ise_x - 6.0).abs() < 1e-9);
        let m = accumulate(&FaultParams { onset: 50.0, ..FaultParams::default() }, &solver, 6.0);
        assert_eq!(m.ise_y_post, None);
    }

    #[test]
    fn metric_table_matches_values() {
        let m = Metrics { ise_x: 1.0, fault_est_rms: Some(2.0), ..Metrics::default() };
        assert_eq!(m.get("ise_x"), Some(Some(1.0)));
        assert_eq!(m.get("fault_est_rms"), Some(Some(2.0)));
        assert_eq!(m.get("recovery_time"), Some(None));
        assert_eq!(m.get("nope"), None);
        let names: std::collections::HashSet<_> = METRICS.iter().map(|m| m.name).collect();
        assert_eq!(names.len(), METRICS.len());
    }
}
