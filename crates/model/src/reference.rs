//! Reference trajectories (docs/model.md §3), each evaluated in closed form at any time: the
//! paper's `circle` and `eight` (two tangent circles), and a smooth `lemniscate`.

use std::f64::consts::{PI, TAU};

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::params::{Field, Named, Parameters, Slot, positive};

/// Which reference the robot tracks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Trajectory {
    /// Paper case 1: a circle of radius `v_r/ω_r` through the origin, counter-clockwise.
    Circle,
    /// Paper case 2: two tangent circles traversed alternately (`ω_r = ±ω0`).
    Eight,
    /// A smooth figure eight `x = A sin(Ωt)`, `y = (A/2) sin(2Ωt)`.
    Lemniscate,
}

impl Trajectory {
    /// Every trajectory, in a stable order.
    pub const ALL: [Trajectory; 3] = [Trajectory::Circle, Trajectory::Eight, Trajectory::Lemniscate];
}

impl Named for Trajectory {
    fn variants() -> Vec<Self> {
        Self::ALL.to_vec()
    }

    fn name(self) -> Cow<'static, str> {
        Cow::Borrowed(match self {
            Trajectory::Circle => "circle",
            Trajectory::Eight => "eight",
            Trajectory::Lemniscate => "lemniscate",
        })
    }
}

crate::by_name!(Trajectory);

/// Shape parameters of the references; each trajectory reads only its own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReferenceParams {
    /// `v_r` in m/s for `circle` and `eight`. Default 2.
    pub speed: f64,
    /// `ω_r` (circle) or `ω0` (eight) in rad/s. Default 1.
    pub turn_rate: f64,
    /// Lemniscate amplitude `A` in m. Default 4.
    pub amplitude: f64,
    /// Lemniscate angular frequency `Ω` in rad/s. Default 0.25.
    pub frequency: f64,
}

impl Default for ReferenceParams {
    fn default() -> Self {
        Self { speed: 2.0, turn_rate: 1.0, amplitude: 4.0, frequency: 0.25 }
    }
}

impl Parameters for ReferenceParams {
    const FIELDS: &'static [Field<Self>] = &[
        Field::number("speed", "m/s", "v_r of circle and eight", (positive, "a positive speed in m/s"), |s| {
            Slot::Real(&mut s.speed)
        }),
        Field::number(
            "turn_rate",
            "rad/s",
            "ω_r of the circle, ω0 of the eight",
            (positive, "a positive turn rate in rad/s"),
            |s| Slot::Real(&mut s.turn_rate),
        ),
        Field::number("amplitude", "m", "lemniscate amplitude A", (positive, "a positive amplitude in m"), |s| {
            Slot::Real(&mut s.amplitude)
        }),
        Field::number(
            "frequency",
            "rad/s",
            "lemniscate angular frequency Ω",
            (positive, "a positive angular frequency in rad/s"),
            |s| Slot::Real(&mut s.frequency),
        ),
    ];
}

/// The reference at one instant: pose `q_r = [x_r, y_r, θ_r]` and velocities `[v_r, ω_r]`.
/// `θ_r` is continuous in time (unwrapped); its cosine and sine come with it, since each
/// reference has them at hand and the kinematic law needs them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RefSample {
    /// `x_r` in m.
    pub x: f64,
    /// `y_r` in m.
    pub y: f64,
    /// `θ_r` in rad, continuous in time.
    pub theta: f64,
    /// `v_r` in m/s.
    pub v: f64,
    /// `ω_r` in rad/s.
    pub omega: f64,
    /// `[cos θ_r, sin θ_r]`.
    pub heading: [f64; 2],
}

impl RefSample {
    /// The sample with pose `[x, y, theta]` and velocities `[v, omega]`, its heading's
    /// cosine and sine computed from `theta`.
    pub fn new(x: f64, y: f64, theta: f64, v: f64, omega: f64) -> Self {
        let (sin, cos) = theta.sin_cos();
        Self { x, y, theta, v, omega, heading: [cos, sin] }
    }
}

impl Trajectory {
    /// The reference at absolute time `t` (s).
    pub fn sample(self, p: &ReferenceParams, t: f64) -> RefSample {
        match self {
            Trajectory::Circle => arc(p.speed, p.turn_rate, t),
            Trajectory::Eight => {
                let w0 = p.turn_rate;
                let half = TAU / w0;
                let tm = t - 2.0 * half * (t / (2.0 * half)).floor();
                if tm < half {
                    arc(p.speed, w0, tm)
                } else {
                    // Second circle: start at the origin heading 2π, turning clockwise.
                    let r = arc(p.speed, w0, tm - half);
                    let [cos, sin] = r.heading;
                    RefSample { x: r.x, y: -r.y, theta: TAU - r.theta, v: r.v, omega: -w0, heading: [cos, -sin] }
                }
            }
            Trajectory::Lemniscate => lemniscate(p.amplitude, p.frequency, t),
        }
    }
}

/// A counter-clockwise circle from the origin with heading 0: `θ = ωt`,
/// `x = (v/ω) sin θ`, `y = (v/ω)(1 − cos θ)`.
fn arc(v: f64, w: f64, t: f64) -> RefSample {
    let theta = w * t;
    let (s, c) = theta.sin_cos();
    let radius = v / w;
    RefSample { x: radius * s, y: radius * (1.0 - c), theta, v, omega: w, heading: [c, s] }
}

/// `x = A sin(Ωt)`, `y = (A/2) sin(2Ωt)`, with `v_r`, `ω_r`, `θ_r` from paper eq. 11.
fn lemniscate(a: f64, w: f64, t: f64) -> RefSample {
    let u = w * t;
    let (s1, c1) = u.sin_cos();
    let (s2, c2) = (2.0 * u).sin_cos();
    let (dx, dy) = (a * w * c1, a * w * c2);
    let (ddx, ddy) = (-a * w * w * s1, -2.0 * a * w * w * s2);
    let speed2 = dx * dx + dy * dy;
    // atan2 jumps by 2π where the path crosses the negative x direction, which happens
    // (within each period of u) only for u ∈ (3π/4, 5π/4); shifting that stretch by −2π
    // makes the heading continuous and periodic.
    let um = u.rem_euclid(TAU);
    let mut theta = dy.atan2(dx);
    if um > 0.75 * PI && um < 1.25 * PI && theta > 0.0 {
        theta -= TAU;
    }
    let speed = speed2.sqrt();
    RefSample {
        x: a * s1,
        y: 0.5 * a * s2,
        theta,
        v: speed,
        omega: (dx * ddy - dy * ddx) / speed2,
        heading: [dx / speed, dy / speed],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn every_reference_carries_the_cosine_and_sine_of_its_heading() {
        let p = ReferenceParams::default();
        for trajectory in Trajectory::ALL {
            for i in 0..2_000 {
                let r = trajectory.sample(&p, i as f64 * 0.037);
                let [cos, sin] = r.heading;
                assert!(close(cos, r.theta.cos(), 1e-13) && close(sin, r.theta.sin(), 1e-13), "{trajectory:?}: {r:?}");
            }
        }
    }

    #[test]
    fn circle_is_exact() {
        let p = ReferenceParams::default();
        let r = Trajectory::Circle.sample(&p, PI / 2.0);
        assert!(close(r.x, 2.0, 1e-14) && close(r.y, 2.0, 1e-14) && close(r.theta, PI / 2.0, 1e-15));
        let r = Trajectory::Circle.sample(&p, PI);
        assert!(close(r.x, 0.0, 1e-14) && close(r.y, 4.0, 1e-14));
    }

    #[test]
    fn eight_returns_to_origin_with_heading_zero_every_period() {
        for p in [ReferenceParams::default(), ReferenceParams { speed: 1.5, turn_rate: 0.7, ..Default::default() }] {
            let period = 2.0 * TAU / p.turn_rate;
            for k in 1..=4 {
                let r = Trajectory::Eight.sample(&p, k as f64 * period);
                assert!(close(r.x, 0.0, 1e-9) && close(r.y, 0.0, 1e-9), "period {k}: {r:?}");
                assert!(close(r.theta, 0.0, 1e-9), "period {k}: heading {}", r.theta);
                assert_eq!(r.omega, p.turn_rate);
            }
            // Half way through a period: back at the origin, one full turn done, now turning clockwise.
            let r = Trajectory::Eight.sample(&p, 0.5 * period + 1e-12);
            assert!(close(r.x, 0.0, 1e-9) && close(r.y, 0.0, 1e-9) && close(r.theta, TAU, 1e-9));
            assert_eq!(r.omega, -p.turn_rate);
            // The second circle lies below the x axis: its lowest point is −2 v/ω0.
            let r = Trajectory::Eight.sample(&p, 0.75 * period);
            assert!(close(r.y, -2.0 * p.speed / p.turn_rate, 1e-9), "{r:?}");
        }
    }

    #[test]
    fn eight_is_consistent_with_its_kinematics() {
        // Finite differences of the pose reproduce v_r and ω_r away from the switching instants.
        let p = ReferenceParams::default();
        let dt = 1e-6;
        for &t in &[1.0, 5.0, 8.0, 11.0, 20.0] {
            let (a, b) = (Trajectory::Eight.sample(&p, t), Trajectory::Eight.sample(&p, t + dt));
            let vx = (b.x - a.x) / dt;
            let vy = (b.y - a.y) / dt;
            assert!(close(vx, a.v * a.theta.cos(), 1e-4) && close(vy, a.v * a.theta.sin(), 1e-4), "t={t}");
            assert!(close((b.theta - a.theta) / dt, a.omega, 1e-4), "t={t}");
        }
    }

    #[test]
    fn lemniscate_heading_is_continuous_and_consistent() {
        let p = ReferenceParams::default();
        let dt = 1e-3;
        let mut prev = Trajectory::Lemniscate.sample(&p, 0.0);
        assert!(close(prev.theta, PI / 4.0, 1e-15));
        let mut t = dt;
        while t < 3.0 * TAU / p.frequency {
            let r = Trajectory::Lemniscate.sample(&p, t);
            // Heading increments match ω_r dt (continuity, no 2π jumps).
            let dtheta = r.theta - prev.theta;
            assert!(close(dtheta, 0.5 * (r.omega + prev.omega) * dt, 1e-6), "t={t}: jump {dtheta}");
            // Pose increments match the unicycle kinematics.
            assert!(close(r.x - prev.x, 0.5 * (r.v * r.theta.cos() + prev.v * prev.theta.cos()) * dt, 1e-6));
            prev = r;
            t += dt;
        }
    }
}
