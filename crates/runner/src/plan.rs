//! Dry-run support: a rough wall-time estimate of a sweep from a cost model calibrated
//! on this machine by a few short probe simulations.
//!
//! A run of `N` steps costs `a N + b N²` seconds: the quadratic term is the full-memory
//! fractional operator (zero for the integral surface), the linear one everything else.

use std::time::Instant;

use wmr_controller::{Preset, SurfaceKind};

use crate::scenario::Scenario;
use crate::simulation::{Workspace, simulate};
use crate::sweep::Sweep;

/// Per-step costs for the two surface kinds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostModel {
    /// `(a, b)` for the integral surface.
    pub integral: (f64, f64),
    /// `(a, b)` for the fractional surface with `gl-full`.
    pub fractional: (f64, f64),
}

fn time_run(preset: Preset, duration: f64) -> f64 {
    let mut scenario = Scenario { preset, ..Scenario::default() };
    scenario.solver.duration = duration;
    let mut ws = Workspace::default();
    let start = Instant::now();
    simulate(&scenario, &mut ws);
    start.elapsed().as_secs_f64()
}

fn fit(preset: Preset) -> (f64, f64) {
    // Best of three at 1 s and 2 s simulated time (1000 and 2000 steps).
    let best = |d: f64| (0..3).map(|_| time_run(preset, d)).fold(f64::INFINITY, f64::min);
    let (t1, t2) = (best(1.0), best(2.0));
    let n1 = 1000.0;
    let b = ((t2 - 2.0 * t1) / (2.0 * n1 * n1)).max(0.0);
    let a = ((t1 - b * n1 * n1) / n1).max(1e-9);
    (a, b)
}

impl CostModel {
    /// Calibrates the model with short probe runs (well under a second in all).
    pub fn calibrate() -> Self {
        Self { integral: fit(Preset::IsmcSta), fractional: fit(Preset::FosmcSta) }
    }

    /// Estimated single-thread seconds of one scenario.
    pub fn cost(&self, s: &Scenario) -> f64 {
        let n = s.solver.steps() as f64;
        let (a, b) = match s.preset.surface() {
            SurfaceKind::Integral => self.integral,
            SurfaceKind::Fractional => self.fractional,
        };
        a * n + b * n * n
    }

    /// Estimated wall seconds of the whole sweep on `threads` threads, from at most
    /// 10,000 evenly spaced scenarios.
    pub fn estimate(&self, sweep: &Sweep, threads: usize) -> f64 {
        let total = sweep.len();
        let sampled = total.min(10_000);
        let serial: f64 = (0..sampled)
            .map(|k| k * total / sampled)
            .filter_map(|i| sweep.scenario(i).ok())
            .map(|s| self.cost(&s))
            .sum::<f64>()
            * total as f64
            / sampled.max(1) as f64;
        serial / threads.max(1) as f64
    }
}
