//! Closed-loop behaviour of every preset on the references (MODEL.md §4–§7).

use wmr_controller::{ControllerParams, Preset, SmcController};
use wmr_model::{Experiment, FaultParams, Probe, SolverParams, StepSample, Termination, Trajectory, simulate};

/// Largest position error over `t ≥ from`.
struct TailError {
    from: f64,
    max: f64,
}

impl Probe for TailError {
    fn record(&mut self, s: &StepSample) {
        let m = &s.measurement;
        if m.t >= self.from {
            self.max = self.max.max((m.reference.x - m.pose[0]).hypot(m.reference.y - m.pose[1]));
        }
    }
}

fn experiment(trajectory: Trajectory, fault: FaultParams, duration: f64) -> Experiment {
    Experiment {
        plant: Default::default(),
        initial: Default::default(),
        trajectory,
        reference: Default::default(),
        fault,
        solver: SolverParams { duration, ..Default::default() },
    }
}

#[test]
fn without_fault_every_preset_is_within_a_millimetre_by_ten_seconds_on_the_circle() {
    let exp = experiment(Trajectory::Circle, FaultParams { enabled: false, ..Default::default() }, 12.0);
    for preset in Preset::ALL {
        let mut probe = TailError { from: 10.0, max: 0.0 };
        let mut law = SmcController::new(preset, &ControllerParams::default(), &exp, Default::default());
        let out = simulate(&exp, &mut law, &mut probe);
        assert_eq!(out.termination, Termination::Completed, "{preset:?}");
        assert!(probe.max < 1e-3, "{preset:?}: position error {} m after t = 10 s", probe.max);
    }
}

#[test]
fn with_the_paper_fault_every_paper_preset_keeps_tracking_every_reference() {
    for trajectory in Trajectory::ALL {
        let exp = experiment(trajectory, FaultParams::default(), 30.0);
        for preset in Preset::PAPER {
            let mut probe = TailError { from: 20.0, max: 0.0 };
            let mut law = SmcController::new(preset, &ControllerParams::default(), &exp, Default::default());
            let out = simulate(&exp, &mut law, &mut probe);
            assert_eq!(out.termination, Termination::Completed, "{preset:?} on {trajectory:?}");
            assert!(probe.max < 0.05, "{preset:?} on {trajectory:?}: error {} m over the last 10 s", probe.max);
            let m = out.metrics;
            println!(
                "{:10} {:11} ise_x {:.6e} ise_y {:.6e} iae_x {:.6e} iae_y {:.6e} max_post {:.4e} rec {:?} est {:?}",
                preset.name(),
                trajectory.name(),
                m.ise_x,
                m.ise_y,
                m.iae_x,
                m.iae_y,
                m.pos_err_max_post.unwrap(),
                m.recovery_time,
                m.fault_est_rms
            );
        }
    }
}
