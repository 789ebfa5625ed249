//! One run of a scenario: the glue between [`Scenario`], the controller and the
//! model's stepping loop, with the run's outcome turned into a [`RunRecord`] (a
//! diverging or panicking simulation is a record with a status, never an error).

use std::borrow::Cow;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use wmr_controller::{ControllerBuffers, SmcController};
use wmr_model::{Metrics, MetricsAccumulator, Named, NoProbe, Probe, StepSample, Termination, simulate_guarded};

use crate::scenario::Scenario;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    /// Completed all steps.
    Ok,
    /// Left the finite numbers or the divergence bound.
    Diverged,
    /// Could not be run (invalid scenario or an internal error).
    Failed,
    /// Stopped by the run's time limit or step budget.
    Timeout,
}

impl Status {
    /// Every status, in a stable order (the order of counts in summaries).
    pub const ALL: [Status; 4] = [Status::Ok, Status::Diverged, Status::Failed, Status::Timeout];

    /// Position in [`Status::ALL`].
    pub fn position(self) -> usize {
        self as usize
    }

    /// The name used in tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged => "diverged",
            Status::Failed => "failed",
            Status::Timeout => "timeout",
        }
    }
}

impl Named for Status {
    fn variants() -> Vec<Self> {
        Self::ALL.to_vec()
    }
    fn name(self) -> Cow<'static, str> {
        Cow::Borrowed(self.as_str())
    }
}

/// What may end a run early: an interruption of the whole sweep, and the limits of one
/// run. The default has none.
#[derive(Debug, Clone, Copy, Default)]
pub struct Limits<'a> {
    /// Set when the sweep is interrupted: the run is abandoned (no row; it is simply
    /// recomputed on resume).
    pub stop: Option<&'a AtomicBool>,
    /// Wall-clock limit of one run: beyond it the run ends with status `timeout`.
    pub timeout: Option<Duration>,
    /// Largest number of steps a run may take: a longer run is a `timeout` row without
    /// being simulated (deterministic, unlike the wall-clock limit).
    pub max_steps: Option<usize>,
}

/// The result of one run: one row of a results table.
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// How the run ended.
    pub status: Status,
    /// Why it diverged or failed.
    pub message: Option<String>,
    /// Simulated time reached, s (the duration for completed runs).
    pub end_time: f64,
    /// When and in which phase a diverged run left its bounds; `None` otherwise.
    pub divergence: Option<Divergence>,
    /// The metrics; `None` unless the run completed.
    pub metrics: Option<Metrics>,
    /// Wall-clock time of the run, s.
    pub wall_time: f64,
}

impl RunRecord {
    /// A record for a run that could not start.
    pub fn failed(message: String) -> Self {
        Self {
            status: Status::Failed,
            message: Some(message),
            end_time: 0.0,
            divergence: None,
            metrics: None,
            wall_time: 0.0,
        }
    }
}

/// When a run diverged: the time of the step that left the bounds, and whether that was
/// before the fault (start-up: the initial transient, or the whole run without a fault)
/// or after its onset.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    /// Simulated time of the step that left the bounds, s.
    pub at: f64,
    /// Before or after the fault's onset.
    pub phase: Phase,
}

/// The phase of a run in which it diverged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Before the fault's onset, or in a run without a fault.
    StartUp,
    /// At or after the fault's onset.
    PostFault,
}

impl Phase {
    /// Every phase, in time order.
    pub const ALL: [Phase; 2] = [Phase::StartUp, Phase::PostFault];

    /// The phase called `name` (`start-up`, `post-fault`), as in the `divergence_phase`
    /// column.
    pub fn from_name(name: &str) -> Option<Phase> {
        Phase::ALL.into_iter().find(|p| p.as_str() == name)
    }

    /// `start-up` or `post-fault`, as in the `divergence_phase` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Phase::StartUp => "start-up",
            Phase::PostFault => "post-fault",
        }
    }
}

/// Buffers reused from run to run on one thread.
#[derive(Debug, Default)]
pub struct Workspace {
    buffers: ControllerBuffers,
}

/// Runs `scenario` (already validated) and records the outcome.
pub fn simulate(scenario: &Scenario, workspace: &mut Workspace) -> RunRecord {
    simulate_with_probe(scenario, workspace, &mut NoProbe)
}

/// Runs `scenario` with a probe that sees every step (for traces).
pub fn simulate_with_probe<P: Probe>(scenario: &Scenario, workspace: &mut Workspace, probe: &mut P) -> RunRecord {
    simulate_within(scenario, workspace, probe, Limits::default()).expect("nothing interrupts a run without limits")
}

/// Runs `scenario` within `limits`; `None` if the sweep was interrupted while it ran.
pub fn simulate_within<P: Probe>(
    scenario: &Scenario,
    workspace: &mut Workspace,
    probe: &mut P,
    limits: Limits<'_>,
) -> Option<RunRecord> {
    let start = Instant::now();
    let experiment = scenario.experiment();
    let steps = experiment.solver.steps();
    if let Some(budget) = limits.max_steps
        && steps > budget
    {
        return Some(RunRecord {
            status: Status::Timeout,
            message: Some(format!("{steps} steps exceed the step budget of {budget} per run")),
            ..RunRecord::failed(String::new())
        });
    }
    let interrupted = || limits.stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let timed_out = || limits.timeout.is_some_and(|t| start.elapsed() > t);
    let buffers = std::mem::take(&mut workspace.buffers);
    let result = catch_unwind(AssertUnwindSafe(|| {
        let mut law = SmcController::new(scenario.preset, &scenario.controller(), &experiment, buffers);
        let mut probes = (MetricsAccumulator::new(&experiment), probe);
        let outcome = simulate_guarded(&experiment, &mut law, &mut probes, |_| !interrupted() && !timed_out());
        (outcome, probes.0.finish(), law.into_buffers())
    }));
    let wall_time = start.elapsed().as_secs_f64();
    Some(match result {
        Ok((outcome, metrics, buffers)) => {
            workspace.buffers = buffers;
            let end_time = outcome.steps as f64 * experiment.solver.step;
            match outcome.termination {
                Termination::Completed => RunRecord {
                    status: Status::Ok,
                    message: None,
                    end_time,
                    divergence: None,
                    metrics: Some(metrics),
                    wall_time,
                },
                Termination::Diverged { time, reason } => RunRecord {
                    status: Status::Diverged,
                    message: Some(format!("diverged at t = {time} s: {reason}")),
                    end_time,
                    divergence: Some(Divergence {
                        at: time,
                        phase: if experiment.fault.is_active(time) { Phase::PostFault } else { Phase::StartUp },
                    }),
                    metrics: None,
                    wall_time,
                },
                Termination::Stopped { .. } if interrupted() => return None,
                Termination::Stopped { time } => RunRecord {
                    status: Status::Timeout,
                    message: Some(format!(
                        "stopped at t = {time} s by the run timeout of {} s",
                        limits.timeout.map_or(0.0, |t| t.as_secs_f64())
                    )),
                    end_time,
                    divergence: None,
                    metrics: None,
                    wall_time,
                },
            }
        }
        Err(panic) => {
            let what = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            RunRecord { wall_time, ..RunRecord::failed(format!("internal error: {what}")) }
        }
    })
}

/// Column names of a trace, in the order of [`Trace::columns`].
pub const TRACE_COLUMNS: [&str; 27] = [
    "t",
    "x",
    "y",
    "theta",
    "x_r",
    "y_r",
    "theta_r",
    "v",
    "omega",
    "v_r",
    "omega_r",
    "v_c",
    "omega_c",
    "e_v",
    "e_omega",
    "s_v",
    "s_omega",
    "tau_right",
    "tau_left",
    "tau_f_right",
    "tau_f_left",
    "phi_v",
    "phi_omega",
    "phi_hat_v",
    "phi_hat_omega",
    "e_x",
    "e_y",
];

/// A probe that keeps every `every`-th step as a row of [`TRACE_COLUMNS`].
#[derive(Debug, Clone)]
pub struct Trace {
    every: usize,
    /// One vector per column of [`TRACE_COLUMNS`].
    pub columns: Vec<Vec<f64>>,
}

impl Trace {
    /// A trace keeping one step in `every` (at least 1).
    pub fn new(every: usize) -> Self {
        Self { every: every.max(1), columns: vec![Vec::new(); TRACE_COLUMNS.len()] }
    }

    /// Number of rows kept.
    pub fn len(&self) -> usize {
        self.columns[0].len()
    }

    /// True when no row was kept.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn row(s: &StepSample) -> [f64; 27] {
        let m = &s.measurement;
        let c = &s.command;
        let r = &m.reference;
        [
            m.t,
            m.pose[0],
            m.pose[1],
            m.pose[2],
            r.x,
            r.y,
            r.theta,
            m.velocity[0],
            m.velocity[1],
            r.v,
            r.omega,
            c.velocity_command[0],
            c.velocity_command[1],
            c.velocity_command[0] - m.velocity[0],
            c.velocity_command[1] - m.velocity[1],
            c.surface[0],
            c.surface[1],
            s.applied[0],
            s.applied[1],
            s.delivered[0],
            s.delivered[1],
            s.fault[0],
            s.fault[1],
            c.fault_estimate[0],
            c.fault_estimate[1],
            r.x - m.pose[0],
            r.y - m.pose[1],
        ]
    }
}

impl Probe for Trace {
    fn record(&mut self, s: &StepSample) {
        if s.measurement.n.is_multiple_of(self.every) {
            for (col, v) in self.columns.iter_mut().zip(Self::row(s)) {
                col.push(v);
            }
        }
    }
}
