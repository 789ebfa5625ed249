//! The complete description of one simulation, as written in a scenario TOML file or
//! produced by the sweep engine: every parameter of DEFAULTS.md in one serde type, with
//! dotted-path overrides (`fault.onset`, `surface.alpha`, `reaching.k1[0]`) and
//! validation that names each offending key, its value and the accepted range.
//!
//! Paths follow the TOML layout exactly: a table name, a dot, a key, and optionally
//! `[i]` for one element of a vector. The full list is [`Scenario::leaf_paths`].

use serde::{Deserialize, Serialize};
use serde_json::Value;
use wmr_controller::{
    ControllerParams, KinematicGains, ObserverParams, Preset, ReachingParams, SurfaceKind, SurfaceParams,
};
use wmr_model::{
    Experiment, FaultParams, InitialState, InvalidParameter, PlantParams, ReferenceParams, SolverParams, Trajectory,
    Violations,
};

/// One closed-loop simulation. Every field has the default of DEFAULTS.md.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
}

impl Default for Scenario {
    fn default() -> Self {
        Self {
            preset: Preset::FosmcSta,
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
        }
    }
}

/// Why a scenario could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScenarioError {
    /// A path that names no parameter.
    #[error("unknown key `{path}`{}", suggestion(.known))]
    UnknownKey {
        /// The path as written.
        path: String,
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
    /// One or more values outside their accepted range.
    #[error("{}", list(.0))]
    OutOfRange(Vec<InvalidParameter>),
}

fn suggestion(known: &[String]) -> String {
    if known.is_empty() { String::new() } else { format!(" (expected one of: {})", known.join(", ")) }
}

fn list(v: &[InvalidParameter]) -> String {
    v.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; ")
}

impl Scenario {
    /// Checks every parameter's range, and the couplings between them (`h · l < 2`,
    /// `0 < h < T`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let mut v = Violations::default();
        self.plant.validate("plant", &mut v);
        self.initial.validate("initial", &mut v);
        self.reference.validate("reference", &mut v);
        self.controller().validate(self.solver.step, &mut v);
        self.fault.validate("fault", &mut v);
        self.solver.validate("solver", &mut v);
        v.into_result().map_err(ScenarioError::OutOfRange)
    }

    /// Validates, then fixes the parameters the preset ignores at the values it uses
    /// (`α = 0`, `ε = 1` on an integral surface), so that equal simulations have equal
    /// scenarios.
    pub fn resolve(mut self) -> Result<Self, ScenarioError> {
        self.validate()?;
        if self.preset.surface() == SurfaceKind::Integral {
            self.surface.alpha = 0.0;
            self.surface.epsilon = 1.0;
        }
        Ok(self)
    }

    /// Relative computational cost of the run, in steps: `N` for the integral surface,
    /// `N (1 + κ N)` for the full-memory fractional operator, whose per-step cost grows
    /// with the history (κ = 1.4e-3, from the benchmark of a 30,000-step run, 42× the
    /// cost of an integral one). Used to weigh runs in progress estimates.
    pub fn relative_cost(&self) -> f64 {
        const KAPPA: f64 = 1.4e-3;
        let n = self.solver.steps() as f64;
        match self.preset.surface() {
            SurfaceKind::Integral => n,
            SurfaceKind::Fractional => n * (1.0 + KAPPA * n),
        }
    }

    /// The controller's parameters.
    pub fn controller(&self) -> ControllerParams {
        ControllerParams {
            kinematic: self.kinematic,
            surface: self.surface,
            reaching: self.reaching,
            observer: self.observer,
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
        }
    }

    /// The scenario as a JSON tree (every key present; `null` for an unset option).
    pub fn to_tree(&self) -> Value {
        serde_json::to_value(self).expect("a scenario always serialises")
    }

    /// Builds a scenario from a JSON tree, naming the path of any type error.
    pub fn from_tree(tree: Value) -> Result<Self, ScenarioError> {
        serde_path_to_error::deserialize(tree).map_err(|e| {
            let path = e.path().to_string();
            let message = e.into_inner().to_string();
            match message.strip_prefix("unknown field ") {
                Some(_) => ScenarioError::UnknownKey { path, known: vec![] },
                None => ScenarioError::WrongType { path, message },
            }
        })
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

    /// Every settable path with its default value, in declaration order. Vectors are
    /// listed whole; `path[i]` addresses one element.
    pub fn leaf_paths() -> Vec<(String, Value)> {
        fn walk(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
            match v {
                Value::Object(map) => {
                    for (k, child) in map {
                        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                        walk(&path, child, out);
                    }
                }
                leaf => out.push((prefix.to_owned(), leaf.clone())),
            }
        }
        let mut out = Vec::new();
        walk("", &Scenario::default().to_tree(), &mut out);
        out
    }
}

/// Unit and meaning of every leaf path of [`Scenario`], in declaration order (a test
/// keeps it in step with the struct).
pub const PARAMETERS: [(&str, &str, &str); 38] = [
    ("preset", "", "controller: ismc, ismc-era, ismc-sta, fosmc, fosmc-era, fosmc-sta"),
    ("trajectory", "", "reference: circle, eight, lemniscate"),
    ("plant.mass", "kg", "robot mass m"),
    ("plant.inertia", "kg·m²", "moment of inertia I"),
    ("plant.half_track", "m", "wheel to symmetry axis R"),
    ("plant.wheel_radius", "m", "wheel radius r"),
    ("plant.torque_limit", "N·m", "actuator saturation τ_max per wheel (null: none)"),
    ("initial.pose", "m, m, rad", "robot initial pose [x, y, θ]"),
    ("initial.velocity", "m/s, rad/s", "robot initial velocities [v, ω]"),
    ("reference.speed", "m/s", "v_r of circle and eight"),
    ("reference.turn_rate", "rad/s", "ω_r of the circle, ω0 of the eight"),
    ("reference.amplitude", "m", "lemniscate amplitude A"),
    ("reference.frequency", "rad/s", "lemniscate angular frequency Ω"),
    ("kinematic.k1", "1/s", "backstepping gain on x_e"),
    ("kinematic.k2", "1/m²", "backstepping gain on v_r y_e"),
    ("kinematic.k3", "1/s", "backstepping gain on sin θ_e"),
    ("surface.alpha", "", "fractional order α in [0, 1) (0 for integral presets)"),
    ("surface.epsilon", "", "power ε of the error in g(e) (1 for integral presets)"),
    ("surface.lambda", "1/s", "surface gain λ [v, ω]"),
    ("surface.method", "", "fractional operator: gl-full"),
    ("reaching.k", "", "switching gain K [v, ω] (constant, exponential)"),
    ("reaching.q", "1/s", "proportional gain Q [v, ω] (exponential)"),
    ("reaching.k1", "", "super-twisting gain K1 [v, ω]"),
    ("reaching.k2", "", "super-twisting gain K2 [v, ω]"),
    ("reaching.switching", "", "switching function: sigmoid (S-function) or sign"),
    ("reaching.width", "", "S-function boundary width β"),
    ("observer.enabled", "", "fault observer on or off"),
    ("observer.gain", "1/s", "observer gain L [v, ω], h·L < 2"),
    ("fault.enabled", "", "actuator fault on or off"),
    ("fault.onset", "s", "fault onset T_f"),
    ("fault.loss", "", "loss of effectiveness ρ [right, left] in [0, 1)"),
    ("fault.bias", "N·m", "bias amplitude b [right, left]"),
    ("fault.frequency", "rad/s", "bias angular frequency w"),
    ("fault.ramp", "s", "ramp-in time of the fault (0: abrupt)"),
    ("solver.step", "s", "control period h"),
    ("solver.duration", "s", "simulated duration T"),
    ("solver.divergence_bound", "m", "position error that ends a run as diverged"),
    ("solver.recovery_band", "m", "band for the recovery time"),
];

/// A parsed dotted path: the keys and an optional element index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldPath {
    /// Keys from the root, for example `["reaching", "k1"]`.
    pub keys: Vec<String>,
    /// Element of a vector, for `reaching.k1[0]`.
    pub index: Option<usize>,
}

impl FieldPath {
    /// Parses `table.key` or `table.key[i]`.
    pub fn parse(path: &str) -> Result<Self, ScenarioError> {
        let bad = |reason: &str| ScenarioError::BadPath { path: path.to_owned(), reason: reason.to_owned() };
        let (keys, index) = match path.split_once('[') {
            None => (path, None),
            Some((keys, rest)) => {
                let digits = rest.strip_suffix(']').ok_or_else(|| bad("an element index ends with `]`"))?;
                let i = digits.parse::<usize>().map_err(|_| bad("an element index is a non-negative integer"))?;
                (keys, Some(i))
            }
        };
        if keys.is_empty() || keys.split('.').any(str::is_empty) {
            return Err(bad("keys are separated by single dots"));
        }
        Ok(Self { keys: keys.split('.').map(str::to_owned).collect(), index })
    }
}

/// Sets the value at `path` in a scenario tree. The path must exist; a number given for
/// a vector is broadcast to every element; `[i]` sets one element.
pub fn set_path(tree: &mut Value, path: &str, value: Value) -> Result<(), ScenarioError> {
    let parsed = FieldPath::parse(path)?;
    let mut node = tree;
    for key in &parsed.keys {
        let Value::Object(map) = node else {
            return Err(ScenarioError::UnknownKey { path: path.to_owned(), known: vec![] });
        };
        let known: Vec<String> = map.keys().cloned().collect();
        node = map.get_mut(key).ok_or_else(|| ScenarioError::UnknownKey { path: path.to_owned(), known })?;
    }
    if node.is_object() {
        let known = node.as_object().map(|m| m.keys().map(|k| format!("{path}.{k}")).collect()).unwrap_or_default();
        return Err(ScenarioError::UnknownKey { path: path.to_owned(), known });
    }
    match (parsed.index, &mut *node) {
        (Some(i), Value::Array(items)) => {
            let len = items.len();
            let slot = items.get_mut(i).ok_or_else(|| ScenarioError::BadPath {
                path: path.to_owned(),
                reason: format!("index {i} is out of range for a vector of {len}"),
            })?;
            *slot = value;
        }
        (Some(_), _) => {
            return Err(ScenarioError::BadPath { path: path.to_owned(), reason: "only vectors take an index".into() });
        }
        (None, Value::Array(items)) if value.is_number() => items.iter_mut().for_each(|x| *x = value.clone()),
        (None, Value::Array(items)) => {
            if let Value::Array(new) = &value
                && new.len() != items.len()
            {
                return Err(ScenarioError::WrongType {
                    path: path.to_owned(),
                    message: format!(
                        "expected a vector of {} numbers (or one number for all), got {}",
                        items.len(),
                        new.len()
                    ),
                });
            }
            *node = value;
        }
        (None, _) => *node = value,
    }
    Ok(())
}

/// Converts a TOML value into the equivalent JSON value.
pub fn toml_to_json(v: &toml::Value) -> Value {
    match v {
        toml::Value::String(s) => Value::String(s.clone()),
        toml::Value::Integer(i) => Value::from(*i),
        toml::Value::Float(f) => serde_json::Number::from_f64(*f).map_or(Value::Null, Value::Number),
        toml::Value::Boolean(b) => Value::Bool(*b),
        toml::Value::Datetime(d) => Value::String(d.to_string()),
        toml::Value::Array(a) => Value::Array(a.iter().map(toml_to_json).collect()),
        toml::Value::Table(t) => Value::Object(t.iter().map(|(k, v)| (k.clone(), toml_to_json(v))).collect()),
    }
}

/// Parses the value of a `--set key=value` override: any TOML value (`0.6`, `[1, 2]`,
/// `true`, `"eight"`), or a bare word taken as a string (`eight`).
pub fn parse_cli_value(text: &str) -> Value {
    let text = text.trim();
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(table) => table.get("v").map(toml_to_json).unwrap_or(Value::Null),
        Err(_) if text == "none" => Value::Null,
        Err(_) => Value::String(text.to_owned()),
    }
}

/// A scenario from an optional base tree and `(path, value)` overrides, validated and
/// resolved.
pub fn build(base: Option<&Value>, overrides: &[(String, Value)]) -> Result<Scenario, ScenarioError> {
    let mut tree = base.cloned().unwrap_or_else(|| Scenario::default().to_tree());
    for (path, value) in overrides {
        set_path(&mut tree, path, value.clone())?;
    }
    Scenario::from_tree(tree)?.resolve()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn check(overrides: &[(&str, Value)], expected: &str) {
        let ov: Vec<(String, Value)> = overrides.iter().map(|(p, v)| (p.to_string(), v.clone())).collect();
        let err = build(None, &ov).expect_err("must be rejected").to_string();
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
        let s = build(
            None,
            &[
                ("surface.alpha".into(), json!(0.6)),
                ("fault.onset".into(), json!(5)),
                ("reaching.k1[1]".into(), json!(12.5)),
                ("surface.lambda".into(), json!(7)),
                ("trajectory".into(), json!("eight")),
                ("plant.torque_limit".into(), json!(3.0)),
            ],
        )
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
        let s = build(None, &[("preset".into(), json!("ismc-sta")), ("surface.alpha".into(), json!(0.7))]).unwrap();
        assert_eq!((s.surface.alpha, s.surface.epsilon), (0.0, 1.0));
        let f = build(None, &[("surface.alpha".into(), json!(0.7))]).unwrap();
        assert_eq!((f.surface.alpha, f.surface.epsilon), (0.7, 0.8));
    }

    #[test]
    fn bad_input_names_the_key_the_value_and_the_range() {
        check(&[("surface.alpha", json!(1.0))], "surface.alpha = 1.0: expected a fractional order α with 0 ≤ α < 1");
        check(&[("surface.alpha", json!(-0.1))], "surface.alpha = -0.1: expected a fractional order α with 0 ≤ α < 1");
        check(&[("surface.epsilon", json!(0))], "surface.epsilon = 0.0: expected a positive power ε");
        check(&[("reaching.k2[0]", json!(-1))], "reaching.k2[0] = -1.0: expected a positive gain");
        check(&[("kinematic.k3", json!(0))], "kinematic.k3 = 0.0: expected a positive gain");
        check(&[("fault.loss[1]", json!(1.0))], "fault.loss[1] = 1.0: expected a loss of effectiveness in [0, 1)");
        check(
            &[("fault.loss", json!(-0.2))],
            "fault.loss[0] = -0.2: expected a loss of effectiveness in [0, 1); fault.loss[1] = -0.2: expected a loss of effectiveness in [0, 1)",
        );
        check(
            &[("observer.gain", json!([20, 2500]))],
            "observer.gain[1] = 2500.0: expected a gain below 2 / step = 2000 for a stable explicit update (h·l < 2)",
        );
        check(&[("solver.step", json!(0))], "solver.step = 0.0: expected a positive control period in s");
        check(
            &[("solver.duration", json!(0.0005))],
            "solver.duration = 0.0005: expected a duration in s longer than the step (0.001)",
        );
        check(&[("plant.mass", json!(-2))], "plant.mass = -2.0: expected a positive mass in kg");
        check(&[("surface.alpha", json!("half"))], "`surface.alpha`: invalid type: string \"half\", expected f64");
        check(
            &[("preset", json!("pid"))],
            "`preset`: unknown variant `pid`, expected one of `ismc`, `ismc-era`, `ismc-sta`, `fosmc`, `fosmc-era`, `fosmc-sta`",
        );
        check(
            &[("surface.alfa", json!(0.5))],
            "unknown key `surface.alfa` (expected one of: alpha, epsilon, lambda, method)",
        );
        check(
            &[("reaching.k1", json!([1, 2, 3]))],
            "`reaching.k1`: expected a vector of 2 numbers (or one number for all), got 3",
        );
        check(&[("reaching.k1[2]", json!(1))], "bad key `reaching.k1[2]`: index 2 is out of range for a vector of 2");
        check(
            &[("fault", json!(1))],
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
    fn cli_values_parse_as_toml_or_words() {
        assert_eq!(parse_cli_value("0.6"), json!(0.6));
        assert_eq!(parse_cli_value("5"), json!(5));
        assert_eq!(parse_cli_value("[1, 2.5]"), json!([1, 2.5]));
        assert_eq!(parse_cli_value("eight"), json!("eight"));
        assert_eq!(parse_cli_value("\"eight\""), json!("eight"));
        assert_eq!(parse_cli_value("false"), json!(false));
        assert_eq!(parse_cli_value("none"), Value::Null);
    }

    #[test]
    fn run_ids_are_stable_and_distinguish_scenarios() {
        let a = Scenario::default();
        assert_eq!(a.run_id(), Scenario::default().run_id());
        assert_eq!(a.run_id().len(), 16);
        let b = build(None, &[("surface.alpha".into(), json!(0.6))]).unwrap();
        assert_ne!(a.run_id(), b.run_id());
        // A change of representation that is not a change of value keeps the id.
        let c = build(None, &[("fault.onset".into(), json!(10))]).unwrap();
        assert_eq!(a.run_id(), c.run_id());
    }

    #[test]
    fn relative_cost_weighs_the_fractional_history() {
        let fractional = Scenario::default();
        let integral = Scenario { preset: Preset::IsmcSta, ..Scenario::default() };
        assert_eq!(integral.relative_cost(), 30_000.0);
        assert!((fractional.relative_cost() / integral.relative_cost() - 43.0).abs() < 1e-9);
        let mut short = fractional.clone();
        short.solver.duration = 3.0;
        assert!((short.relative_cost() / 3000.0 - 5.2).abs() < 1e-9, "the quadratic term shrinks with N");
    }

    #[test]
    fn the_parameter_table_matches_the_struct() {
        let paths: Vec<String> = Scenario::leaf_paths().into_iter().map(|(p, _)| p).collect();
        let documented: Vec<&str> = PARAMETERS.iter().map(|(p, _, _)| *p).collect();
        assert_eq!(paths, documented);
    }

    #[test]
    fn leaf_paths_cover_every_parameter() {
        let paths: Vec<String> = Scenario::leaf_paths().into_iter().map(|(p, _)| p).collect();
        assert_eq!(paths.len(), 38, "{paths:?}");
        for p in ["preset", "surface.alpha", "reaching.k1", "fault.ramp", "plant.torque_limit", "surface.method"] {
            assert!(paths.iter().any(|x| x == p), "{p}");
        }
        for p in &paths {
            let (_, default) = Scenario::leaf_paths().into_iter().find(|(q, _)| q == p).unwrap();
            build(None, &[(p.clone(), default)]).unwrap_or_else(|e| panic!("{p}: {e}"));
        }
    }
}
