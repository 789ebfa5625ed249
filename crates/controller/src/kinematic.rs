//! The backstepping kinematic law (docs/model.md §4, paper eqs. 13 and 15): pose error in the
//! robot frame and the velocity commands `η_c = [v_c, ω_c]` that drive it to zero.

use serde::{Deserialize, Serialize};
use wmr_model::{Field, Measurement, Parameters, Slot, positive, wrap_angle};

/// Gains of the kinematic law. Defaults `k1 = 5`, `k2 = 10`, `k3 = 5` (docs/model.md §9).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct KinematicGains {
    /// Gain on the longitudinal error `x_e`, 1/s. Typical 1–20.
    pub k1: f64,
    /// Gain on the lateral error `y_e` (multiplied by `v_r`), 1/m². Typical 1–50.
    pub k2: f64,
    /// Gain on `sin θ_e`, 1/s. Typical 1–20.
    pub k3: f64,
}

impl Default for KinematicGains {
    fn default() -> Self {
        Self { k1: 5.0, k2: 10.0, k3: 5.0 }
    }
}

impl Parameters for KinematicGains {
    const FIELDS: &'static [Field<Self>] = &[
        Field::number("k1", "1/s", "backstepping gain on x_e", (positive, "a positive gain"), |s| {
            Slot::Real(&mut s.k1)
        }),
        Field::number("k2", "1/m²", "backstepping gain on v_r y_e", (positive, "a positive gain"), |s| {
            Slot::Real(&mut s.k2)
        }),
        Field::number("k3", "1/s", "backstepping gain on sin θ_e", (positive, "a positive gain"), |s| {
            Slot::Real(&mut s.k3)
        }),
    ];
}

/// The position error `[x_e, y_e]` in the robot's body frame (paper eq. 13).
#[inline]
fn body_error(m: &Measurement) -> [f64; 2] {
    let (dx, dy) = (m.reference.x - m.pose[0], m.reference.y - m.pose[1]);
    let [c, s] = m.heading;
    [c * dx + s * dy, -s * dx + c * dy]
}

/// Pose error `[x_e, y_e, θ_e]` in the robot's body frame (paper eq. 13), `θ_e` wrapped
/// to `(−π, π]`.
#[inline]
pub fn pose_error(m: &Measurement) -> [f64; 3] {
    let [xe, ye] = body_error(m);
    [xe, ye, wrap_angle(m.reference.theta - m.pose[2])]
}

/// Commanded velocities `η_c = [v_c, ω_c]` (paper eq. 15):
/// `v_c = v_r cos θ_e + k1 x_e`, `ω_c = ω_r + k2 v_r y_e + k3 sin θ_e`.
///
/// `cos θ_e` and `sin θ_e` come from the headings' cosines and sines by the difference
/// formulas (wrapping changes neither), without evaluating `θ_e` itself.
#[inline]
pub fn velocity_command(gains: &KinematicGains, m: &Measurement) -> [f64; 2] {
    let [xe, ye] = body_error(m);
    let ([c, s], [cr, sr]) = (m.heading, m.reference.heading);
    let (cos_e, sin_e) = (cr * c + sr * s, sr * c - cr * s);
    let (vr, wr) = (m.reference.v, m.reference.omega);
    [vr * cos_e + gains.k1 * xe, wr + gains.k2 * vr * ye + gains.k3 * sin_e]
}

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_model::RefSample;

    fn measurement(pose: [f64; 3], reference: RefSample) -> Measurement {
        Measurement::new(0, 0.0, pose, [0.0; 2], reference)
    }

    #[test]
    fn on_the_reference_the_command_is_the_reference_velocity() {
        let r = RefSample::new(1.0, 2.0, 0.7 + 4.0 * std::f64::consts::TAU, 2.0, 1.0);
        let m = measurement([1.0, 2.0, 0.7], r);
        let e = pose_error(&m);
        assert!(e.iter().all(|v| v.abs() < 1e-12), "{e:?}");
        let c = velocity_command(&KinematicGains::default(), &m);
        assert!((c[0] - 2.0).abs() < 1e-12 && (c[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_command_is_the_formula_in_theta_e() {
        let gains = KinematicGains { k1: 3.0, k2: 7.0, k3: 2.0 };
        for (theta, theta_r) in [(0.3, 0.5), (3.0, -3.0), (-1.0, 40.0), (0.0, std::f64::consts::PI)] {
            let m = measurement([0.4, -0.2, theta], RefSample::new(1.0, 0.5, theta_r, 1.5, 0.8));
            let [xe, ye, te] = pose_error(&m);
            let want = [1.5 * te.cos() + 3.0 * xe, 0.8 + 7.0 * 1.5 * ye + 2.0 * te.sin()];
            let got = velocity_command(&gains, &m);
            assert!((got[0] - want[0]).abs() < 1e-13 && (got[1] - want[1]).abs() < 1e-13, "{got:?} vs {want:?}");
        }
    }

    #[test]
    fn errors_are_expressed_in_the_body_frame() {
        // Robot at the origin facing +y; reference 1 m ahead of it (at +y) and 2 m to its right (+x).
        let r = RefSample::new(2.0, 1.0, std::f64::consts::FRAC_PI_2, 1.0, 0.0);
        let m = measurement([0.0, 0.0, std::f64::consts::FRAC_PI_2], r);
        let [xe, ye, te] = pose_error(&m);
        assert!((xe - 1.0).abs() < 1e-12 && (ye + 2.0).abs() < 1e-12 && te.abs() < 1e-12);
        let c = velocity_command(&KinematicGains { k1: 5.0, k2: 10.0, k3: 5.0 }, &m);
        assert!((c[0] - 6.0).abs() < 1e-12, "v_c = v_r + k1 x_e");
        assert!((c[1] + 20.0).abs() < 1e-12, "ω_c = k2 v_r y_e");
    }
}
