//! The actuator fault (docs/model.md §2): loss of effectiveness `ρ` and a sinusoidal bias
//! `b sin(w t)` from the onset `T_f` on, optionally ramped in over `T_ramp`.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::params::{Field, Parameters, Slot, WHEELS, non_negative};
use crate::plant::PlantParams;

/// Parameters of the actuator fault. Defaults are the paper's eq. 32.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaultParams {
    /// Whether the fault occurs at all. Default true.
    pub enabled: bool,
    /// Onset time `T_f` in s. Default 10.
    pub onset: f64,
    /// Loss of effectiveness `ρ = [ρ1, ρ2]` (right, left wheel), each in `[0, 1)`. Default `[0.5, 0.6]`.
    pub loss: [f64; 2],
    /// Bias amplitude `b = [b1, b2]` in N·m (right, left wheel). Default `[2, 2]`.
    pub bias: [f64; 2],
    /// Bias angular frequency `w` in rad/s. Default 0.2.
    pub frequency: f64,
    /// Ramp duration `T_ramp` in s over which `ρ` and `b` grow linearly; 0 (the default) is abrupt.
    pub ramp: f64,
}

impl Default for FaultParams {
    fn default() -> Self {
        Self { enabled: true, onset: 10.0, loss: [0.5, 0.6], bias: [2.0, 2.0], frequency: 0.2, ramp: 0.0 }
    }
}

/// Times closer than this to the onset count as the onset itself, so that `n h` lands
/// on `T_f` whatever the rounding of the product.
const ONSET_TOLERANCE: f64 = 1e-9;

impl FaultParams {
    /// The severity factor at time `t`: 0 before the onset, then `min(1, (t − T_f)/T_ramp)`.
    /// The fault is on from the onset itself (right-continuous).
    #[inline]
    pub fn severity(&self, t: f64) -> f64 {
        if !self.enabled || t < self.onset - ONSET_TOLERANCE { 0.0 } else { self.ramp_factor(t) }
    }

    /// The severity just before `t` (left limit): an abrupt onset at `T_f` does not act
    /// on the step that ends at `T_f`.
    #[inline]
    pub fn severity_before(&self, t: f64) -> f64 {
        if !self.enabled || t <= self.onset + ONSET_TOLERANCE { 0.0 } else { self.ramp_factor(t) }
    }

    /// True once the fault has started (for the post-fault window of the metrics).
    #[inline]
    pub fn is_active(&self, t: f64) -> bool {
        self.enabled && t >= self.onset - ONSET_TOLERANCE
    }

    #[inline]
    fn ramp_factor(&self, t: f64) -> f64 {
        if self.ramp > 0.0 { ((t - self.onset) / self.ramp).clamp(0.0, 1.0) } else { 1.0 }
    }

    /// The torques the wheels deliver, `τ_F = (1 − ρ) ⊙ τ + τ_s(t)`, at absolute time `t`.
    #[inline]
    pub fn delivered(&self, t: f64, torque: [f64; 2]) -> [f64; 2] {
        self.deliver(self.severity(t), t, torque)
    }

    /// [`FaultParams::delivered`] with the severity just before `t`, for the last RK4
    /// stage of a step.
    #[inline]
    pub fn delivered_before(&self, t: f64, torque: [f64; 2]) -> [f64; 2] {
        self.deliver(self.severity_before(t), t, torque)
    }

    #[inline]
    fn deliver(&self, k: f64, t: f64, torque: [f64; 2]) -> [f64; 2] {
        if k == 0.0 {
            return torque;
        }
        let bias = (self.frequency * t).sin();
        [
            (1.0 - k * self.loss[0]) * torque[0] + k * self.bias[0] * bias,
            (1.0 - k * self.loss[1]) * torque[1] + k * self.bias[1] * bias,
        ]
    }

    /// The rotations of the bias's phase over a half and a whole step `h`, for
    /// [`FaultParams::over_step`].
    pub(crate) fn clock(&self, h: f64) -> FaultClock {
        let turn = |dt: f64| {
            let (sin, cos) = (self.frequency * dt).sin_cos();
            [cos, sin]
        };
        FaultClock { half: turn(0.5 * h), full: turn(h) }
    }

    /// The bias phase `[cos(w t), sin(w t)]`.
    #[inline]
    pub(crate) fn phase(&self, t: f64) -> [f64; 2] {
        let (sin, cos) = (self.frequency * t).sin_cos();
        [cos, sin]
    }

    /// The fault at the three instants at which an RK4 step from `t` to `t + h` evaluates
    /// it: `t`, `t + h/2` and just before `t + h`, from the `phase` at `t`
    /// ([`FaultParams::phase`]) by the angle-addition formula with the `clock`'s rotations.
    #[inline]
    pub(crate) fn over_step(&self, clock: &FaultClock, t: f64, h: f64, phase: [f64; 2]) -> StepFault {
        let severity = [self.severity(t), self.severity(t + 0.5 * h), self.severity_before(t + h)];
        if severity == [0.0; 3] {
            return StepFault { severity, bias: [0.0; 3] };
        }
        let [cos, sin] = phase;
        let later = |[c, s]: [f64; 2]| sin * c + cos * s;
        StepFault { severity, bias: [sin, later(clock.half), later(clock.full)] }
    }

    /// The composite fault in the velocity dynamics, `φ = M̄⁻¹ B̄ (τ_F − τ)` (paper eq. 9).
    #[inline]
    pub fn composite(&self, plant: &PlantParams, t: f64, torque: [f64; 2]) -> [f64; 2] {
        let f = self.delivered(t, torque);
        plant.acceleration([f[0] - torque[0], f[1] - torque[1]])
    }
}

/// `[cos, sin]` of the bias phase `w Δt` over half a step and a whole step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FaultClock {
    half: [f64; 2],
    full: [f64; 2],
}

impl FaultClock {
    /// The phase one step after `phase`.
    #[inline]
    pub(crate) fn advance(&self, phase: [f64; 2]) -> [f64; 2] {
        let ([c, s], [cf, sf]) = (phase, self.full);
        [c * cf - s * sf, s * cf + c * sf]
    }
}

/// The severity and the bias `sin(w t)` at the three instants of one RK4 step: its
/// start, its middle and just before its end ([`FaultParams::over_step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct StepFault {
    severity: [f64; 3],
    bias: [f64; 3],
}

/// The instants of one RK4 step at which [`StepFault`] knows the fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Stage {
    /// `t`: the control instant, RK4's first stage.
    Start = 0,
    /// `t + h/2`: the second and third stages.
    Middle = 1,
    /// Just before `t + h`: the last stage.
    End = 2,
}

impl StepFault {
    /// `τ_F` at `stage` for the held torque.
    #[inline]
    pub(crate) fn delivered(&self, fault: &FaultParams, stage: Stage, torque: [f64; 2]) -> [f64; 2] {
        let i = stage as usize;
        let k = self.severity[i];
        if k == 0.0 {
            return torque;
        }
        // τ_F = (1 − k ρ) ⊙ τ_a + k b sin(w t).
        let (loss, bias) = (Vector2::from(fault.loss), Vector2::from(fault.bias));
        ((Vector2::repeat(1.0) - loss * k).component_mul(&Vector2::from(torque)) + bias * k * self.bias[i]).into()
    }
}

impl Parameters for FaultParams {
    const FIELDS: &'static [Field<Self>] = &[
        Field::other("enabled", "actuator fault on or off", |s| Slot::Switch(&mut s.enabled)),
        Field::number("onset", "s", "fault onset T_f", (non_negative, "a time ≥ 0 in s"), |s| {
            Slot::Real(&mut s.onset)
        }),
        Field::vector(
            "loss",
            "",
            "loss of effectiveness ρ [right, left] in [0, 1)",
            WHEELS,
            (|r| (0.0..1.0).contains(&r), "a loss of effectiveness in [0, 1)"),
            |s| Slot::Vector(&mut s.loss),
        ),
        Field::vector(
            "bias",
            "N·m",
            "bias amplitude b [right, left]",
            WHEELS,
            (f64::is_finite, "a finite bias amplitude in N·m"),
            |s| Slot::Vector(&mut s.bias),
        ),
        Field::number(
            "frequency",
            "rad/s",
            "bias angular frequency w",
            (f64::is_finite, "a finite angular frequency in rad/s"),
            |s| Slot::Real(&mut s.frequency),
        ),
        Field::number(
            "ramp",
            "s",
            "ramp-in time of the fault (0: abrupt)",
            (non_negative, "a ramp duration ≥ 0 in s"),
            |s| Slot::Real(&mut s.ramp),
        ),
    ];
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_fault_before_onset_or_when_disabled() {
        let fault = FaultParams::default();
        assert_eq!(fault.delivered(9.999, [1.0, -2.0]), [1.0, -2.0]);
        let off = FaultParams { enabled: false, ..fault };
        assert_eq!(off.delivered(20.0, [1.0, -2.0]), [1.0, -2.0]);
        assert_eq!(off.composite(&PlantParams::default(), 20.0, [1.0, -2.0]), [0.0, 0.0]);
    }

    #[test]
    fn abrupt_fault_matches_paper_formula() {
        let fault = FaultParams::default();
        let t = 12.0;
        let s = (0.2_f64 * t).sin();
        let got = fault.delivered(t, [1.0, 3.0]);
        assert!((got[0] - (0.5 * 1.0 + 2.0 * s)).abs() < 1e-15);
        assert!((got[1] - (0.4 * 3.0 + 2.0 * s)).abs() < 1e-15);
    }

    #[test]
    fn an_abrupt_onset_starts_at_the_onset_and_not_before() {
        let fault = FaultParams::default();
        assert_eq!(fault.severity(10.0), 1.0);
        assert_eq!(fault.severity(9999.0 * 1e-3 + 1e-3), 1.0, "n h rounding onto T_f");
        assert_eq!(fault.severity_before(10.0), 0.0, "the step ending at T_f is fault-free");
        assert_eq!(fault.severity_before(10.0 + 1e-6), 1.0);
        assert!(fault.is_active(10.0) && !fault.is_active(9.999));
        assert_eq!(fault.delivered_before(10.0, [1.0, 1.0]), [1.0, 1.0]);
    }

    #[test]
    fn the_step_s_three_instants_deliver_what_the_fault_delivers_there() {
        let h = 1e-3;
        for fault in [FaultParams::default(), FaultParams { ramp: 0.5, frequency: 3.0, ..FaultParams::default() }] {
            let clock = fault.clock(h);
            for n in [0, 9_999, 10_000, 10_001, 10_400, 29_999] {
                let t = n as f64 * h;
                let step = fault.over_step(&clock, t, h, fault.phase(t));
                let tau = [1.5, -0.5];
                for (stage, want) in [
                    (Stage::Start, fault.delivered(t, tau)),
                    (Stage::Middle, fault.delivered(t + 0.5 * h, tau)),
                    (Stage::End, fault.delivered_before(t + h, tau)),
                ] {
                    let got = step.delivered(&fault, stage, tau);
                    for i in 0..2 {
                        assert!((got[i] - want[i]).abs() <= 1e-14, "n={n}, {stage:?}: {got:?} vs {want:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn ramp_scales_loss_and_bias_linearly() {
        let fault = FaultParams { ramp: 4.0, ..FaultParams::default() };
        assert_eq!(fault.severity(10.0), 0.0);
        assert!((fault.severity(11.0) - 0.25).abs() < 1e-15);
        assert_eq!(fault.severity(14.0), 1.0);
        assert_eq!(fault.severity(100.0), 1.0);
        assert_eq!(fault.severity_before(11.0), fault.severity(11.0));
        let t = 12.0;
        let s = (0.2_f64 * t).sin();
        let got = fault.delivered(t, [2.0, 2.0]);
        assert!((got[0] - ((1.0 - 0.5 * 0.5) * 2.0 + 0.5 * 2.0 * s)).abs() < 1e-15);
    }
}
