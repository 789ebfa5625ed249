//! Tracking metrics of one run (docs/model.md §8), accumulated step by step with the
//! rectangle rule so that a run needs no stored time series.
//!
//! Every metric is declared once, in the `metrics!` list below: its column name, whether
//! it can be undefined (post-fault quantities without a fault), unit, direction and
//! meaning. The [`Metrics`] record, the [`METRICS`] table (column order, docs, `wmr run`'s
//! table, the direction that `best` and `check` rank by) and [`Metrics::values`] all come
//! from that list; [`MetricsAccumulator::finish`] must then give each field a value, which
//! the compiler checks. The accumulator is a [`Probe`] of the step loop.

use crate::fault::FaultParams;
use crate::stepping::{Experiment, Probe, StepSample};
use crate::wrap_angle;

/// Which way a metric improves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Better {
    /// Smaller values are better (errors, effort, chattering, recovery time).
    Lower,
    /// Larger values are better.
    Higher,
}

impl Better {
    /// `lower` or `higher`.
    pub fn name(self) -> &'static str {
        match self {
            Better::Lower => "lower",
            Better::Higher => "higher",
        }
    }

    /// True if `a` is strictly better than `b`.
    pub fn prefers(self, a: f64, b: f64) -> bool {
        match self {
            Better::Lower => a < b,
            Better::Higher => a > b,
        }
    }
}

/// Name, unit, direction and meaning of one metric; [`METRICS`] lists them in column order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MetricInfo {
    /// Column name.
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// Which way the metric improves.
    pub better: Better,
    /// What it measures.
    pub description: &'static str,
    /// True if the metric can be undefined for a completed run (null in tables).
    pub optional: bool,
}

impl MetricInfo {
    /// The metric called `name`.
    pub fn find(name: &str) -> Option<&'static MetricInfo> {
        METRICS.iter().find(|m| m.name == name)
    }
}

macro_rules! kind {
    (always) => { f64 };
    (maybe) => { Option<f64> };
}
macro_rules! optional {
    (always, $v:expr) => {
        Some($v)
    };
    (maybe, $v:expr) => {
        $v
    };
}
macro_rules! is_optional {
    (always) => {
        false
    };
    (maybe) => {
        true
    };
}

macro_rules! metrics {
    ($( $field:ident : $kind:ident, $unit:literal, $better:ident, $doc:literal; )*) => {
        /// The metrics of one run, one field per entry of [`METRICS`], in the same order.
        /// Post-fault quantities are `None` when the run has no post-fault samples (fault
        /// disabled, or onset at or after the end).
        #[derive(Debug, Clone, Copy, PartialEq, Default)]
        pub struct Metrics {
            $( #[doc = concat!("`", $doc, "`")] pub $field: kind!($kind), )*
        }

        /// Every metric, in the order of [`Metrics::values`] (the column order).
        pub const METRICS: &[MetricInfo] = &[
            $( MetricInfo {
                name: stringify!($field),
                unit: $unit,
                better: Better::$better,
                description: $doc,
                optional: is_optional!($kind),
            }, )*
        ];

        /// The number of metrics.
        pub const METRIC_COUNT: usize = [$( stringify!($field) ),*].len();

        impl Metrics {
            /// The values in the order of [`METRICS`].
            pub fn values(&self) -> [Option<f64>; METRIC_COUNT] {
                [ $( optional!($kind, self.$field) ),* ]
            }
        }
    };
}

metrics! {
    ise_x: always, "m²·s", Lower, "∫ e_x² dt over [0, T], e_x = x_r − x (paper eq. 31)";
    iae_x: always, "m·s", Lower, "∫ |e_x| dt over [0, T]";
    itae_x: always, "m·s²", Lower, "∫ t |e_x| dt over [0, T]";
    ise_y: always, "m²·s", Lower, "∫ e_y² dt over [0, T], e_y = y_r − y";
    iae_y: always, "m·s", Lower, "∫ |e_y| dt over [0, T]";
    itae_y: always, "m·s²", Lower, "∫ t |e_y| dt over [0, T]";
    ise_theta: always, "rad²·s", Lower, "∫ θ_e² dt over [0, T], θ_e = wrap(θ_r − θ)";
    iae_theta: always, "rad·s", Lower, "∫ |θ_e| dt over [0, T]";
    itae_theta: always, "rad·s²", Lower, "∫ t |θ_e| dt over [0, T]";
    ise_x_post: maybe, "m²·s", Lower, "∫ e_x² dt over the post-fault window [T_f, T]";
    iae_x_post: maybe, "m·s", Lower, "∫ |e_x| dt over [T_f, T]";
    itae_x_post: maybe, "m·s²", Lower, "∫ t |e_x| dt over [T_f, T] (absolute time t)";
    ise_y_post: maybe, "m²·s", Lower, "∫ e_y² dt over [T_f, T]";
    iae_y_post: maybe, "m·s", Lower, "∫ |e_y| dt over [T_f, T]";
    itae_y_post: maybe, "m·s²", Lower, "∫ t |e_y| dt over [T_f, T] (absolute time t)";
    ise_v: always, "m²/s", Lower, "∫ (v_c − v)² dt over [0, T], velocity tracking";
    ise_omega: always, "rad²/s", Lower, "∫ (ω_c − ω)² dt over [0, T], angular-velocity tracking";
    pos_err_max_post: maybe, "m", Lower, "max of sqrt(e_x² + e_y²) over [T_f, T]";
    pos_err_final: always, "m", Lower, "sqrt(e_x² + e_y²) at the last sample t = (N−1) h";
    recovery_time: maybe, "s", Lower, "time after T_f until the position error stays below the recovery band (null if never)";
    convergence_time: maybe, "s", Lower, "time from t = 0 until the position error stays below the recovery band up to T_f (or T without a fault; null if never)";
    effort: always, "N²·m²·s", Lower, "∫ (τ1² + τ2²) dt of the applied torque";
    tau_peak: always, "N·m", Lower, "max |τ_i| of the applied torque over both wheels";
    chatter_right: always, "N·m/s", Lower, "Σ |τ1[n] − τ1[n−1]| / (N h)";
    chatter_left: always, "N·m/s", Lower, "Σ |τ2[n] − τ2[n−1]| / (N h)";
    fault_est_rms: maybe, "m/s² (mixed)", Lower, "sqrt(mean |φ − φ̂|²) over [T_f, T]";
}

impl Metrics {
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

/// Accumulates [`Metrics`] over the steps of one run: a [`Probe`] of the step loop.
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
    pre_samples: usize,
    last_pre: f64,
    last_outside_band_pre: Option<f64>,
    last_distance: f64,
    effort: f64,
    tau_peak: f64,
    chatter: [f64; 2],
    previous_torque: Option<[f64; 2]>,
    fault_sq: f64,
    next_time: f64,
}

impl MetricsAccumulator {
    /// A fresh accumulator for a run of `experiment`.
    pub fn new(experiment: &Experiment) -> Self {
        let (fault, solver) = (&experiment.fault, &experiment.solver);
        let steps = solver.steps();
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
            pre_samples: 0,
            last_pre: f64::NAN,
            last_outside_band_pre: None,
            last_distance: f64::NAN,
            effort: 0.0,
            tau_peak: 0.0,
            chatter: [0.0; 2],
            previous_torque: None,
            fault_sq: 0.0,
            next_time: 0.0,
        }
    }

    /// Adds the sample of one integration step.
    #[inline(always)]
    pub fn add(&mut self, s: &StepSample) {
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
        // No overflow: the step loop has checked that the distance is within its bound.
        let distance = (ex * ex + ey * ey).sqrt();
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
        } else {
            self.pre_samples += 1;
            self.last_pre = t;
            if distance >= self.band {
                self.last_outside_band_pre = Some(t);
            }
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
        // Converged at the sample after the last one outside the band, if that sample is
        // still before the fault (or the end); never, if the last pre-fault sample is out.
        let convergence_time = match (self.pre_samples, self.last_outside_band_pre) {
            (0, _) => None,
            (_, None) => Some(0.0),
            (_, Some(t)) if t >= self.last_pre => None,
            (_, Some(t)) => Some(t + h),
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
            convergence_time,
            effort: self.effort * h,
            tau_peak: self.tau_peak,
            chatter_right: self.chatter[0] / self.duration,
            chatter_left: self.chatter[1] / self.duration,
            fault_est_rms: opt((self.fault_sq / self.post_samples.max(1) as f64).sqrt()),
        }
    }
}

impl Probe for MetricsAccumulator {
    #[inline(always)]
    fn record(&mut self, sample: &StepSample) {
        self.add(sample);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stepping::{Command, Measurement, SolverParams};
    use crate::{InitialState, PlantParams, RefSample, ReferenceParams, Trajectory};

    /// Feeds a synthetic error signal `e_x(t) = t`, `e_y = 0.5` into the accumulator.
    fn accumulate(fault: &FaultParams, solver: &SolverParams, band_exit: f64) -> Metrics {
        let steps = solver.steps();
        let experiment = Experiment {
            plant: PlantParams::default(),
            initial: InitialState::default(),
            trajectory: Trajectory::Circle,
            reference: ReferenceParams::default(),
            fault: *fault,
            solver: *solver,
            ..Experiment::default()
        };
        let mut acc = MetricsAccumulator::new(&experiment);
        for n in 0..steps {
            let t = n as f64 * solver.step;
            let ex = if t < band_exit { 1.0 } else { 0.0 };
            let sample = StepSample {
                measurement: Measurement::new(
                    n,
                    t,
                    [-ex, 0.0, 0.0],
                    [0.0, 0.0],
                    RefSample::new(0.0, 0.0, 0.1, 0.0, 0.0),
                ),
                command: Command { velocity_command: [2.0, 0.0], ..Command::default() },
                applied: if n % 2 == 0 { [1.0, -1.0] } else { [-1.0, 1.0] },
                delivered: [0.0; 2],
                fault: [3.0, 4.0],
                noise: [0.0; 5],
                instant: Some(n),
            };
            acc.add(&sample);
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
        // Outside the band until the fault at 4 s: it never converged before the fault.
        assert_eq!(m.convergence_time, None);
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
    fn convergence_is_the_first_entry_into_the_band_for_good_before_the_fault() {
        let solver = SolverParams { step: 0.01, duration: 10.0, ..SolverParams::default() };
        let fault = FaultParams { onset: 4.0, ..FaultParams::default() };
        // Outside the band on [0, 1.5): the last sample outside is t = 1.49, so 1.5 s.
        assert!((accumulate(&fault, &solver, 1.5).convergence_time.unwrap() - 1.5).abs() < 1e-9);
        // Inside from the start.
        assert_eq!(accumulate(&fault, &solver, 0.0).convergence_time, Some(0.0));
        // Without a fault the window is the whole run: converged at 6 s, and never when
        // still outside at the last sample.
        let none = FaultParams { enabled: false, ..FaultParams::default() };
        assert!((accumulate(&none, &solver, 6.0).convergence_time.unwrap() - 6.0).abs() < 1e-9);
        assert_eq!(accumulate(&none, &solver, 20.0).convergence_time, None);
        // A fault from t = 0 leaves no window.
        assert_eq!(accumulate(&FaultParams { onset: 0.0, ..fault }, &solver, 1.0).convergence_time, None);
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
