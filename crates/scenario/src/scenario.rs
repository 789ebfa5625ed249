//! The complete description of one simulation, as written in a scenario TOML file or
//! produced by the sweep engine: every parameter, with the defaults of `docs/model.md`
//! §9, in one typed struct; validation that names each offending key, its value and the
//! accepted range; the canonical form and run id.
//!
//! Paths follow the TOML layout exactly: a table name, a dot, a key, and optionally
//! `[i]` for one element of a vector. The full list is [`crate::params::parameters`];
//! overrides are typed [`ParamRef`]/[`ParamValue`] pairs.

use serde::{Deserialize, Serialize};
use wmr_controller::{
    ControllerParams, KinematicGains, NominalParams, ObserverParams, Preset, ReachingParams, SurfaceKind, SurfaceParams,
};
use wmr_model::{
    ControlParams, Experiment, FaultParams, Field, InitialState, InvalidParameter, NoiseParams, Parameters,
    PlantParams, ReferenceParams, Slot, SolverParams, Trajectory, Violations, check_slot, did_you_mean, normalize_zero,
};

use crate::params::{ParamRef, ParamValue, parameters};

/// One closed-loop simulation. Every field has the default of `docs/model.md` §9.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// Controller structure: surface kind and reaching law. Default `fosmc-sta`.
    pub preset: Preset,
    /// Reference trajectory. Default `circle`.
    pub trajectory: Trajectory,
    /// Robot parameters.
    pub plant: PlantParams,
    /// Robot initial state.
    pub initial: InitialState,
    /// Reference shape.
    pub reference: ReferenceParams,
    /// Kinematic-loop gains.
    pub kinematic: KinematicGains,
    /// Sliding surface (α, ε, λ, fractional method).
    pub surface: SurfaceParams,
    /// Reaching law gains and switching function.
    pub reaching: ReachingParams,
    /// Fault observer.
    pub observer: ObserverParams,
    /// Actuator fault.
    pub fault: FaultParams,
    /// Time step, duration and limits.
    pub solver: SolverParams,
    /// The controller's clock: control period and input delay (docs/model.md §10.1,
    /// §10.2). Left out of the canonical form while at its default (control at every
    /// integration step, no delay), so the run ids of ideal scenarios do not change.
    #[serde(skip_serializing_if = "ControlParams::is_default")]
    pub control: ControlParams,
    /// The controller's model of the plant (docs/model.md §10.5); by default the plant's
    /// own values.
    #[serde(skip_serializing_if = "NominalParams::is_default")]
    pub nominal: NominalParams,
    /// Measurement noise and quantisation (docs/model.md §10.6); by default none.
    /// `noise.seed` makes replicates: a grid over it is a Monte Carlo sample.
    #[serde(skip_serializing_if = "NoiseParams::is_default")]
    pub noise: NoiseParams,
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            preset: Preset::FOSMC_STA,
            trajectory: Trajectory::Circle,
            plant: PlantParams::default(),
            initial: InitialState::default(),
            reference: ReferenceParams::default(),
            kinematic: KinematicGains::default(),
            surface: SurfaceParams::default(),
            reaching: ReachingParams::default(),
            observer: ObserverParams::default(),
            fault: FaultParams::default(),
            solver: SolverParams::default(),
            control: ControlParams::default(),
            nominal: NominalParams::default(),
            noise: NoiseParams::default(),
        }
    }
}

/// Why a scenario could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// A path that names no parameter.
    #[error("unknown key `{path}`{}{}", did_you_mean(.suggestion.as_deref()), expected(.known))]
    UnknownKey {
        /// The path as written.
        path: String,
        /// The path it was probably meant to be, if one is close.
        suggestion: Option<String>,
        /// Known keys at the level where the lookup failed.
        known: Vec<String>,
    },
    /// A path with a malformed element index.
    #[error("bad key `{path}`: {reason}")]
    BadPath {
        /// The path as written.
        path: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A value of the wrong type or shape.
    #[error("`{path}`: {message}")]
    WrongType {
        /// The path of the offending value.
        path: String,
        /// What serde expected and found.
        message: String,
    },
    /// A `--set` item without `=`.
    #[error("--set {0:?}: expected PATH=VALUE, for example --set surface.alpha=0.6")]
    NotAnOverride(String),
    /// One or more values outside their accepted range.
    #[error("{}", list(.0))]
    OutOfRange(Vec<InvalidParameter>),
}

fn expected(known: &[String]) -> String {
    if known.is_empty() { String::new() } else { format!(" (expected one of: {})", known.join(", ")) }
}

fn list(v: &[InvalidParameter]) -> String {
    v.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; ")
}

impl Parameters for Scenario {
    const FIELDS: &'static [Field<Self>] = &[
        Field::other("preset", "controller: a surface (ismc, fosmc) with a reaching law (-, -era, -sta)", |s| {
            Slot::Choice(&mut s.preset)
        }),
        Field::other("trajectory", "reference: circle, eight, lemniscate", |s| Slot::Choice(&mut s.trajectory)),
    ];
}

impl Scenario {
    /// Checks every parameter's range (from the parameter table), then the couplings
    /// between them (`0 < h < T`, `h · l < 2`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let mut v = Violations::default();
        let mut s = *self;
        for p in parameters() {
            check_slot(&p.path, p.range, p.slot(&mut s), &mut v);
        }
        self.solver.check_couplings("solver", &mut v);
        self.control.check_couplings("control", &self.solver, &mut v);
        // The observer is discretised at the control period, the step it advances by.
        self.observer.check_stability("observer", self.experiment().control_period(), &mut v);
        v.into_result().map_err(ScenarioError::OutOfRange)
    }

    /// Validates, then brings equal simulations to equal scenarios: `-0.0` becomes `0.0`,
    /// and the parameters the preset ignores are fixed at the values it uses (`α = 0`,
    /// `ε = 1` on an integral surface).
    pub fn resolve(mut self) -> Result<Self, ScenarioError> {
        for p in parameters() {
            normalize_zero(p.slot(&mut self));
        }
        self.validate()?;
        if self.preset.surface == SurfaceKind::Integral {
            self.surface.alpha = 0.0;
            self.surface.epsilon = 1.0;
        }
        Ok(self)
    }

    /// This scenario with `overrides` applied in order, resolved.
    pub fn with(mut self, overrides: &[(ParamRef, ParamValue)]) -> Result<Self, ScenarioError> {
        for (p, v) in overrides {
            p.apply(&mut self, v);
        }
        self.resolve()
    }

    /// The controller's parameters.
    pub fn controller(&self) -> ControllerParams {
        ControllerParams {
            kinematic: self.kinematic,
            surface: self.surface,
            reaching: self.reaching,
            observer: self.observer,
            nominal: self.nominal,
        }
    }

    /// The experiment without the controller.
    pub fn experiment(&self) -> Experiment {
        Experiment {
            plant: self.plant,
            initial: self.initial,
            trajectory: self.trajectory,
            reference: self.reference,
            fault: self.fault,
            solver: self.solver,
            control: self.control,
            noise: self.noise,
            replicate: 0,
        }
    }

    /// Parses a scenario from TOML text; missing keys take their defaults. Keys and
    /// types are checked here (errors carry the line and column); ranges are checked by
    /// [`Scenario::resolve`], after any overrides, which every run goes through.
    pub fn from_toml(text: &str) -> Result<Self, toml::de::Error> {
        toml::from_str(text)
    }

    /// A canonical text form: compact JSON with keys in declaration order and floats in
    /// their shortest round-trip form. Equal scenarios give equal text.
    pub fn canonical(&self) -> String {
        serde_json::to_string(self).expect("a scenario always serialises")
    }

    /// The run id: the first 16 hex digits of the SHA-256 of [`Scenario::canonical`].
    pub fn run_id(&self) -> String {
        use sha2::Digest;
        let digest = sha2::Sha256::digest(self.canonical().as_bytes());
        digest[..8].iter().map(|b| format!("{b:02x}")).collect()
    }
}

/// Parses `--set PATH=VALUE` overrides into typed values, in order.
pub fn parse_overrides(items: &[String]) -> Result<Vec<(ParamRef, ParamValue)>, ScenarioError> {
    items
        .iter()
        .map(|item| {
            let (path, text) = item.split_once('=').ok_or_else(|| ScenarioError::NotAnOverride(item.clone()))?;
            let p = ParamRef::parse(path.trim())?;
            let v = p.value_from_text(text).map_err(|message| ScenarioError::WrongType { path: p.path(), message })?;
            Ok((p, v))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default scenario with `--set`-style overrides, resolved.
    fn build(items: &[(&str, &str)]) -> Result<Scenario, ScenarioError> {
        let items: Vec<String> = items.iter().map(|(p, v)| format!("{p}={v}")).collect();
        Scenario::default().with(&parse_overrides(&items)?)
    }

    fn check(overrides: &[(&str, &str)], expected: &str) {
        let err = build(overrides).expect_err("must be rejected").to_string();
        assert_eq!(err, expected);
    }

    #[test]
    fn defaults_are_those_of_defaults_md() {
        let s = Scenario::default();
        assert_eq!((s.solver.step, s.solver.duration), (1e-3, 30.0));
        assert_eq!(
            (s.plant.mass, s.plant.inertia, s.plant.half_track, s.plant.wheel_radius),
            (2.0, 0.0675, 0.15, 0.05)
        );
        assert_eq!(s.initial.pose, [0.5, 0.5, 0.1]);
        assert_eq!((s.kinematic.k1, s.kinematic.k2, s.kinematic.k3), (5.0, 10.0, 5.0));
        assert_eq!((s.surface.alpha, s.surface.epsilon, s.surface.lambda), (0.5, 0.8, [5.0, 5.0]));
        assert_eq!(
            (s.reaching.k, s.reaching.q, s.reaching.k1, s.reaching.k2),
            ([5.0; 2], [10.0; 2], [10.0; 2], [20.0; 2])
        );
        assert_eq!(s.reaching.width, 0.05);
        assert_eq!(s.observer.gain, [20.0, 20.0]);
        assert_eq!((s.fault.onset, s.fault.loss, s.fault.bias, s.fault.frequency), (10.0, [0.5, 0.6], [2.0, 2.0], 0.2));
        assert_eq!(s.plant.torque_limit, None);
        assert_eq!(s.solver.divergence_bound, 100.0);
        s.validate().unwrap();
    }

    #[test]
    fn overrides_reach_nested_fields_and_vector_elements() {
        let s = build(&[
            ("surface.alpha", "0.6"),
            ("fault.onset", "5"),
            ("reaching.k1[1]", "12.5"),
            ("surface.lambda", "7"),
            ("trajectory", "eight"),
            ("plant.torque_limit", "3.0"),
        ])
        .unwrap();
        assert_eq!(s.surface.alpha, 0.6);
        assert_eq!(s.fault.onset, 5.0);
        assert_eq!(s.reaching.k1, [10.0, 12.5]);
        assert_eq!(s.surface.lambda, [7.0, 7.0]);
        assert_eq!(s.trajectory, Trajectory::Eight);
        assert_eq!(s.plant.torque_limit, Some(3.0));
    }

    #[test]
    fn integral_presets_fix_alpha_and_epsilon() {
        let s = build(&[("preset", "ismc-sta"), ("surface.alpha", "0.7")]).unwrap();
        assert_eq!((s.surface.alpha, s.surface.epsilon), (0.0, 1.0));
        let f = build(&[("surface.alpha", "0.7")]).unwrap();
        assert_eq!((f.surface.alpha, f.surface.epsilon), (0.7, 0.8));
    }

    #[test]
    fn bad_input_names_the_key_the_value_and_the_range() {
        check(&[("surface.alpha", "1.0")], "surface.alpha = 1.0: expected a fractional order α with 0 ≤ α < 1");
        check(&[("surface.alpha", "-0.1")], "surface.alpha = -0.1: expected a fractional order α with 0 ≤ α < 1");
        check(&[("surface.epsilon", "0")], "surface.epsilon = 0.0: expected a positive power ε");
        check(&[("reaching.k2[0]", "-1")], "reaching.k2[0] = -1.0: expected a positive gain");
        check(&[("kinematic.k3", "0")], "kinematic.k3 = 0.0: expected a positive gain");
        check(&[("fault.loss[1]", "1.0")], "fault.loss[1] = 1.0: expected a loss of effectiveness in [0, 1)");
        check(
            &[("fault.loss", "-0.2")],
            "fault.loss[0] = -0.2: expected a loss of effectiveness in [0, 1); fault.loss[1] = -0.2: expected a loss of effectiveness in [0, 1)",
        );
        check(
            &[("observer.gain", "[20, 2500]")],
            "observer.gain[1] = 2500.0: expected a gain below 2 / step = 2000 for a stable explicit update (h·l < 2)",
        );
        check(&[("solver.step", "0")], "solver.step = 0.0: expected a positive integration step in s");
        check(
            &[("solver.duration", "0.0005")],
            "solver.duration = 0.0005: expected a duration in s longer than the step (0.001)",
        );
        check(&[("plant.mass", "-2")], "plant.mass = -2.0: expected a positive mass in kg");
        check(&[("surface.alpha", "half")], "`surface.alpha`: expected a number, got \"half\"");
        check(
            &[("preset", "pid")],
            "`preset`: unknown variant `pid`, expected one of `ismc`, `ismc-era`, `ismc-sta`, `fosmc`, `fosmc-era`, `fosmc-sta`",
        );
        check(
            &[("surface.alfa", "0.5")],
            "unknown key `surface.alfa`; did you mean `surface.alpha`? (expected one of: alpha, epsilon, lambda, \
             method, memory)",
        );
        check(
            &[("surfce.alpha", "0.5")],
            "unknown key `surfce.alpha`; did you mean `surface.alpha`? (expected one of: preset, trajectory, plant, \
             initial, reference, kinematic, surface, reaching, observer, fault, solver, control, nominal, noise)",
        );
        check(
            &[("reaching.k1", "[1, 2, 3]")],
            "`reaching.k1`: expected a vector of 2 numbers (or one number for all), got 3",
        );
        check(&[("reaching.k1[2]", "1")], "bad key `reaching.k1[2]`: index 2 is out of range for a vector of 2");
        check(
            &[("fault", "1")],
            "unknown key `fault` (expected one of: fault.enabled, fault.onset, fault.loss, fault.bias, fault.frequency, fault.ramp)",
        );
    }

    #[test]
    fn toml_files_report_unknown_keys_and_wrong_types_with_their_line() {
        let err = Scenario::from_toml("preset = \"ismc\"\n[surface]\nalpha = 0.5\nbeta = 1\n").unwrap_err().to_string();
        assert!(err.contains("line 4") && err.contains("unknown field `beta`"), "{err}");
        let err = Scenario::from_toml("[fault]\nonset = \"soon\"\n").unwrap_err().to_string();
        assert!(err.contains("line 2") && err.contains("invalid type: string \"soon\", expected f64"), "{err}");
        let err = Scenario::from_toml("[fault]\nloss = [0.5, 1.5]\n").unwrap().resolve().unwrap_err().to_string();
        assert_eq!(err, "fault.loss[1] = 1.5: expected a loss of effectiveness in [0, 1)");
        let s = Scenario::from_toml("trajectory = \"lemniscate\"\n[fault]\nenabled = false\n").unwrap();
        assert_eq!((s.trajectory, s.fault.enabled, s.fault.onset), (Trajectory::Lemniscate, false, 10.0));
    }

    #[test]
    fn run_ids_are_stable_and_distinguish_scenarios() {
        let a = Scenario::default();
        assert_eq!(a.run_id(), Scenario::default().run_id());
        assert_eq!(a.run_id().len(), 16);
        let b = build(&[("surface.alpha", "0.6")]).unwrap();
        assert_ne!(a.run_id(), b.run_id());
        // A change of representation that is not a change of value keeps the id.
        let c = build(&[("fault.onset", "10")]).unwrap();
        assert_eq!(a.run_id(), c.run_id());
        // So does the sign of a zero.
        let zero = build(&[("fault.ramp", "0.0")]).unwrap();
        let negative_zero = build(&[("fault.ramp", "-0.0")]).unwrap();
        assert_eq!(zero.run_id(), negative_zero.run_id());
        assert_eq!(zero.run_id(), a.run_id());
    }

    #[test]
    fn every_default_is_accepted_back_as_an_override() {
        for p in parameters() {
            let text = match p.default_value() {
                ParamValue::Choice(name) => name,
                other => other.to_string(),
            };
            build(&[(p.path.as_str(), text.as_str())]).unwrap_or_else(|e| panic!("{}: {e}", p.path));
        }
    }

    #[test]
    fn a_step_longer_than_the_duration_is_reported_as_such() {
        check(
            &[("solver.step", "0.5"), ("solver.duration", "0.2")],
            "solver.duration = 0.2: expected a duration in s longer than the step (0.5); observer.gain[0] = 20.0: expected a gain below 2 / step = 4 for a stable explicit update (h·l < 2); observer.gain[1] = 20.0: expected a gain below 2 / step = 4 for a stable explicit update (h·l < 2)",
        );
        check(&[("surface.alpha", "nan")], "`surface.alpha`: expected a finite number, got nan");
    }
}
