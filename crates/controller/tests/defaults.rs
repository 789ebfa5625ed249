//! With every parameter of docs/model.md §10 at its default, a run is bit for bit the run
//! of the ideal experiment of §1–§9, and every parameter struct serialises as it did
//! before §10 existed (the run id is a hash of that form).
//!
//! `golden/defaults.txt` was recorded from the step loop as it was before the control
//! period, the delay, the rate limit, friction, the nominal model and the noise existed:
//! for each case the step count, the number of probe samples, an FNV-1a digest of the
//! bits of every number of every step sample, and the bits of every metric.
//! `golden/serde.txt` holds the JSON of the parameter structs recorded at the same time.

use wmr_controller::{
    ControllerParams, FractionalMethod, NominalParams, Preset, ReachingKind, SmcController, SurfaceKind, Switching,
};
use wmr_model::{
    ControlParams, Experiment, FaultParams, InitialState, MetricsAccumulator, Named, NoiseParams, PlantParams, Probe,
    ReferenceParams, SolverParams, StepSample, Trajectory, simulate,
};

const GOLDEN: &str = include_str!("golden/defaults.txt");
const SERDE: &str = include_str!("golden/serde.txt");

/// FNV-1a over the bits of every number the loop hands the probe (the fields that
/// existed when the golden file was recorded), and the number of samples.
struct Digest(u64, usize);

impl Probe for Digest {
    fn record(&mut self, s: &StepSample) {
        let (m, c) = (&s.measurement, &s.command);
        let all = m
            .pose
            .iter()
            .chain(&m.velocity)
            .chain(&m.heading)
            .chain(&c.torque)
            .chain(&c.velocity_command)
            .chain(&c.surface)
            .chain(&c.fault_estimate)
            .chain(&s.applied)
            .chain(&s.delivered)
            .chain(&s.fault);
        for x in all {
            for b in x.to_bits().to_le_bytes() {
                self.0 ^= u64::from(b);
                self.0 = self.0.wrapping_mul(0x100_0000_01b3);
            }
        }
        self.1 += 1;
    }
}

/// One golden case: its name, controller and experiment.
struct Case {
    name: String,
    preset: Preset,
    params: ControllerParams,
    experiment: Experiment,
}

fn cases() -> Vec<Case> {
    let base = |trajectory| Experiment { trajectory, ..Experiment::default() };
    let mut cases = Vec::new();
    for preset in Preset::PAPER {
        for trajectory in Trajectory::ALL {
            cases.push(Case {
                name: format!("{}/{}", preset.name(), trajectory.name()),
                preset,
                params: ControllerParams::default(),
                experiment: base(trajectory),
            });
        }
    }
    let mut e = base(Trajectory::Circle);
    e.plant.torque_limit = Some(3.0);
    e.solver.duration = 15.0;
    cases.push(Case {
        name: "fosmc-sta/circle/saturated".into(),
        preset: Preset::FOSMC_STA,
        params: ControllerParams::default(),
        experiment: e,
    });
    let mut e = base(Trajectory::Eight);
    e.solver.duration = 12.0;
    e.fault = FaultParams { ramp: 2.0, onset: 5.0, ..FaultParams::default() };
    let mut p = ControllerParams::default();
    p.observer.enabled = false;
    p.reaching.switching = Switching::Sign;
    cases.push(Case {
        name: "ismc-sta/eight/no-observer-sign-ramp".into(),
        preset: Preset::ISMC_STA,
        params: p,
        experiment: e,
    });
    let mut e = base(Trajectory::Lemniscate);
    e.solver.duration = 5.0;
    e.solver.step = 2e-3;
    let mut p = ControllerParams::default();
    p.surface.method = FractionalMethod::GlFull;
    p.surface.alpha = 0.3;
    cases.push(Case {
        name: "fosmc-era/lemniscate/gl-full-h2ms".into(),
        preset: Preset { surface: SurfaceKind::Fractional, reaching: ReachingKind::Exponential },
        params: p,
        experiment: e,
    });
    cases
}

/// The golden line of a run: steps, samples, trace digest and metric bits.
fn line(name: &str, preset: Preset, params: &ControllerParams, exp: &Experiment) -> String {
    let mut law = SmcController::new(preset, params, exp, Default::default());
    let mut probe = (MetricsAccumulator::new(exp), Digest(0xcbf2_9ce4_8422_2325, 0));
    let outcome = simulate(exp, &mut law, &mut probe);
    let metrics = probe.0.finish();
    // The metrics the golden lines were recorded with: `convergence_time` came later
    // (its values are in tests/golden/paper_cases.json, checked against the trace).
    let values: Vec<String> = wmr_model::METRICS
        .iter()
        .zip(metrics.values())
        .filter(|(m, _)| m.name != "convergence_time")
        .map(|(_, v)| match v {
            Some(x) => format!("{:016x}", x.to_bits()),
            None => "none".into(),
        })
        .collect();
    format!("{name} steps={} samples={} trace={:016x} {}", outcome.steps, probe.1.1, probe.1.0, values.join(" "))
}

#[test]
fn every_default_run_is_bit_for_bit_the_run_before_the_real_world_parameters() {
    let golden: Vec<&str> = GOLDEN.lines().collect();
    let cases = cases();
    assert_eq!(golden.len(), cases.len());
    for (case, want) in cases.iter().zip(golden) {
        assert_eq!(line(&case.name, case.preset, &case.params, &case.experiment), want, "{}", case.name);
    }
}

#[test]
fn settings_equal_to_the_defaults_give_the_default_run_bit_for_bit() {
    // A period equal to the step, a delay of 0, nominal values equal to the plant's, a
    // seed without any σ or quantum, and ω_s without Coulomb friction change nothing.
    let golden: Vec<&str> = GOLDEN.lines().collect();
    for (i, case) in cases().into_iter().enumerate().filter(|(i, _)| [2, 9, 13].contains(i)) {
        let mut exp = case.experiment;
        exp.control = ControlParams { period: Some(exp.solver.step), delay: 0.0 };
        exp.noise = NoiseParams { seed: 12345.0, ..NoiseParams::default() };
        exp.replicate = 7;
        exp.plant.friction_speed = 3.0;
        let mut params = case.params;
        params.nominal = NominalParams {
            mass: Some(exp.plant.mass),
            inertia: Some(exp.plant.inertia),
            wheel_radius: Some(exp.plant.wheel_radius),
            half_track: Some(exp.plant.half_track),
        };
        assert_eq!(line(&case.name, case.preset, &params, &exp), golden[i], "{}", case.name);
    }
}

#[test]
fn the_serialised_parameters_are_those_before_the_real_world_parameters() {
    let plant = PlantParams::default();
    let now = [
        serde_json::to_string(&plant).unwrap(),
        serde_json::to_string(&PlantParams { torque_limit: Some(3.0), mass: 2.5, ..plant }).unwrap(),
        serde_json::to_string(&InitialState::default()).unwrap(),
        serde_json::to_string(&ReferenceParams::default()).unwrap(),
        serde_json::to_string(&FaultParams::default()).unwrap(),
        serde_json::to_string(&SolverParams::default()).unwrap(),
        serde_json::to_string(&ControllerParams::default()).unwrap(),
    ];
    assert_eq!(now.to_vec(), SERDE.lines().collect::<Vec<_>>());
    // The new tables at their defaults serialise to nothing, so that a scenario can leave
    // them out when they are at their defaults; set values appear.
    assert_eq!(serde_json::to_string(&ControlParams::default()).unwrap(), "{}");
    assert_eq!(serde_json::to_string(&NoiseParams::default()).unwrap(), "{}");
    assert_eq!(serde_json::to_string(&NominalParams::default()).unwrap(), "{}");
    let set = PlantParams { viscous_friction: 0.01, friction_speed: 0.2, ..plant };
    assert_eq!(
        serde_json::to_string(&set).unwrap(),
        r#"{"mass":2.0,"inertia":0.0675,"half_track":0.15,"wheel_radius":0.05,"torque_limit":null,"viscous_friction":0.01,"friction_speed":0.2}"#
    );
    let back: PlantParams = serde_json::from_str(&serde_json::to_string(&set).unwrap()).unwrap();
    assert_eq!(back, set);
    let control = ControlParams { period: Some(0.01), delay: 2.0 };
    assert_eq!(serde_json::to_string(&control).unwrap(), r#"{"period":0.01,"delay":2.0}"#);
    let noise = NoiseParams { velocity: [0.01, 0.0], seed: 3.0, ..NoiseParams::default() };
    assert_eq!(serde_json::to_string(&noise).unwrap(), r#"{"velocity":[0.01,0.0],"seed":3.0}"#);
    let params =
        ControllerParams { nominal: NominalParams { mass: Some(2.2), ..Default::default() }, ..Default::default() };
    assert!(serde_json::to_string(&params).unwrap().ends_with(r#""nominal":{"mass":2.2}}"#));
}
