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

/// Pose error `[x_e, y_e, θ_e]` in the robot's body frame (paper eq. 13), `θ_e` wrapped
/// to `(−π, π]`.
#[inline]
pub fn pose_error(m: &Measurement) -> [f64; 3] {
    let [x, y, theta] = m.pose;
    let (dx, dy) = (m.reference.x - x, m.reference.y - y);
    let (s, c) = theta.sin_cos();
    [c * dx + s * dy, -s * dx + c * dy, wrap_angle(m.reference.theta - theta)]
}

/// Commanded velocities `η_c = [v_c, ω_c]` (paper eq. 15):
/// `v_c = v_r cos θ_e + k1 x_e`, `ω_c = ω_r + k2 v_r y_e + k3 sin θ_e`.
#[inline]
pub fn velocity_command(gains: &KinematicGains, m: &Measurement) -> [f64; 2] {
    let [xe, ye, te] = pose_error(m);
    let (vr, wr) = (m.reference.v, m.reference.omega);
    [vr * te.cos() + gains.k1 * xe, wr + gains.k2 * vr * ye + gains.k3 * te.sin()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_model::RefSample;

    fn measurement(pose: [f64; 3], reference: RefSample) -> Measurement {
        Measurement { n: 0, t: 0.0, pose, velocity: [0.0; 2], reference }
    }

    #[test]
    fn on_the_reference_the_command_is_the_reference_velocity() {
        let r = RefSample { x: 1.0, y: 2.0, theta: 0.7 + 4.0 * std::f64::consts::TAU, v: 2.0, omega: 1.0 };
        let m = measurement([1.0, 2.0, 0.7], r);
        let e = pose_error(&m);
        assert!(e.iter().all(|v| v.abs() < 1e-12), "{e:?}");
        let c = velocity_command(&KinematicGains::default(), &m);
        assert!((c[0] - 2.0).abs() < 1e-12 && (c[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn errors_are_expressed_in_the_body_frame() {
        // Robot at the origin facing +y; reference 1 m ahead of it (at +y) and 2 m to its right (+x).
        let r = RefSample { x: 2.0, y: 1.0, theta: std::f64::consts::FRAC_PI_2, v: 1.0, omega: 0.0 };
        let m = measurement([0.0, 0.0, std::f64::consts::FRAC_PI_2], r);
        let [xe, ye, te] = pose_error(&m);
        assert!((xe - 1.0).abs() < 1e-12 && (ye + 2.0).abs() < 1e-12 && te.abs() < 1e-12);
        let c = velocity_command(&KinematicGains { k1: 5.0, k2: 10.0, k3: 5.0 }, &m);
        assert!((c[0] - 6.0).abs() < 1e-12, "v_c = v_r + k1 x_e");
        assert!((c[1] + 20.0).abs() < 1e-12, "ω_c = k2 v_r y_e");
    }
}
