//! The physical side of one closed-loop experiment with a two-wheeled differential-drive
//! robot: the plant (docs/model.md §1), the actuator fault (§2), the reference trajectories
//! (§3), the zero-order-hold RK4 time stepping with divergence detection (§7), the
//! tracking metrics (§8), and the departures from the ideal experiment (§10): the
//! control period and input delay ([`ControlParams`]), the actuator's rate limit and
//! the wheels' friction ([`PlantParams`]), and measurement noise ([`NoiseParams`],
//! [`NoiseSource`]).
//!
//! The controller is not part of this crate: [`simulate`] drives any [`FeedbackLaw`],
//! so the same stepping loop serves every control design. Nothing here does I/O, starts
//! a thread or prints.
//!
//! ```
//! use wmr_model::{
//!     simulate, Command, Experiment, FaultParams, FeedbackLaw, InitialState, Measurement,
//!     NoProbe, PlantParams, ReferenceParams, SolverParams, Termination, Trajectory,
//! };
//!
//! /// A law that commands no torque at all.
//! struct Idle;
//! impl FeedbackLaw for Idle {
//!     fn command(&mut self, _m: &Measurement) -> Command { Command::default() }
//!     fn update(&mut self, _m: &Measurement, _applied: [f64; 2]) {}
//! }
//!
//! let experiment = Experiment {
//!     plant: PlantParams::default(),
//!     initial: InitialState { pose: [0.0, 0.0, 0.0], velocity: [1.0, 0.0] },
//!     trajectory: Trajectory::Circle,
//!     reference: ReferenceParams::default(),
//!     fault: FaultParams { enabled: false, ..FaultParams::default() },
//!     solver: SolverParams { duration: 1.0, ..SolverParams::default() },
//!     ..Experiment::default()
//! };
//! let outcome = simulate(&experiment, &mut Idle, &mut NoProbe);
//! assert_eq!(outcome.termination, Termination::Completed);
//! assert_eq!(outcome.steps, 1000);
//! ```

mod angle;
mod control;
mod fault;
mod metrics;
mod noise;
mod params;
mod plant;
mod reference;
mod stepping;
mod suggest;

pub use angle::wrap_angle;
pub use control::{ControlParams, PERIOD_TOLERANCE, control_instants};
pub use fault::FaultParams;
pub use metrics::{Better, METRIC_COUNT, METRICS, MetricInfo, Metrics, MetricsAccumulator};
pub use noise::{MAX_SEED, NOISE_CHANNELS, NoiseParams, NoiseSource, RecordedNoise, SeededNoise, quantise};
pub use params::{
    CHANNELS, Choice, Field, InvalidParameter, Named, Parameters, Range, Slot, Violations, WHEELS, check_slot,
    non_negative, normalize_zero, positive, show_number,
};
pub use plant::{DEFAULT_FRICTION_SPEED, Dynamics, Friction, InitialState, PlantParams, PlantState};
pub use reference::{RefSample, ReferenceParams, Trajectory};
pub use stepping::{
    Command, Experiment, FeedbackLaw, GUARD_INTERVAL, Measurement, NoProbe, Outcome, Probe, SolverParams, StepSample,
    Termination, simulate, simulate_guarded, simulate_with_noise,
};
pub use suggest::{closest, did_you_mean};
