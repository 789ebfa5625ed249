//! Reaching laws (docs/model.md §5.2): the term `u_r` of the control that drives the sliding
//! variable to zero, `ṡ ≈ −u_r`, with the `sign` or S-function switching function.

use std::borrow::Cow;

use serde::{Deserialize, Serialize};
use wmr_model::{CHANNELS, Field, Named, Parameters, Range, Slot, positive};

/// Which reaching law the controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ReachingKind {
    /// Isokinetic: `u_r = K ⊙ σ(s)` (the paper's ISMC).
    Constant,
    /// Exponential approach (ERA): `u_r = Q ⊙ s + K ⊙ σ(s)`.
    Exponential,
    /// Super-twisting (STA): `u_r = K1 ⊙ |s|^½ ⊙ σ(s) + ν`, `ν̇ = K2 ⊙ σ(s)`.
    SuperTwisting,
}

impl ReachingKind {
    /// Every reaching law, in a stable order (the order of the presets).
    pub const ALL: [ReachingKind; 3] = [ReachingKind::Constant, ReachingKind::Exponential, ReachingKind::SuperTwisting];

    /// The suffix of a preset name (`ismc` + `-sta`) and of its label (`ISMC` + `+STA`).
    pub fn preset_suffix(self) -> (&'static str, &'static str) {
        match self {
            ReachingKind::Constant => ("", ""),
            ReachingKind::Exponential => ("-era", "+ERA"),
            ReachingKind::SuperTwisting => ("-sta", "+STA"),
        }
    }
}

impl Named for ReachingKind {
    fn variants() -> Vec<Self> {
        Self::ALL.to_vec()
    }
    fn name(self) -> Cow<'static, str> {
        Cow::Borrowed(match self {
            ReachingKind::Constant => "constant",
            ReachingKind::Exponential => "exponential",
            ReachingKind::SuperTwisting => "super-twisting",
        })
    }
}

wmr_model::by_name!(ReachingKind);

/// The switching function `σ`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Switching {
    /// `sign(x)` (0 at 0).
    Sign,
    /// The paper's S-function (eq. 27): `(1 − e^(−x/β)) / (1 + e^(−x/β)) = tanh(x / 2β)`.
    Sigmoid,
}

impl Named for Switching {
    fn variants() -> Vec<Self> {
        vec![Switching::Sign, Switching::Sigmoid]
    }
    fn name(self) -> Cow<'static, str> {
        Cow::Borrowed(match self {
            Switching::Sign => "sign",
            Switching::Sigmoid => "sigmoid",
        })
    }
}

wmr_model::by_name!(Switching);

impl Switching {
    /// `σ(x)` with boundary width `width` (β; unused by `sign`).
    #[inline]
    pub fn eval(self, x: f64, width: f64) -> f64 {
        match self {
            Switching::Sign => {
                if x > 0.0 {
                    1.0
                } else if x < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Switching::Sigmoid => (x / (2.0 * width)).tanh(),
        }
    }
}

/// Gains of the reaching laws; each law reads only its own.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachingParams {
    /// Switching gain `K` (constant and exponential laws). Default `[5, 5]`.
    pub k: [f64; 2],
    /// Proportional gain `Q` (exponential law), 1/s. Default `[10, 10]`.
    pub q: [f64; 2],
    /// Super-twisting gain `K1`. Default `[10, 10]`.
    pub k1: [f64; 2],
    /// Super-twisting gain `K2`. Default `[20, 20]`.
    pub k2: [f64; 2],
    /// Switching function. Default `sigmoid`.
    pub switching: Switching,
    /// Boundary width `β > 0` of the S-function. Default 0.05.
    pub width: f64,
}

impl Default for ReachingParams {
    fn default() -> Self {
        Self { k: [5.0; 2], q: [10.0; 2], k1: [10.0; 2], k2: [20.0; 2], switching: Switching::Sigmoid, width: 0.05 }
    }
}

impl Parameters for ReachingParams {
    const FIELDS: &'static [Field<Self>] = &[
        Field::vector("k", "m/s², rad/s²", "switching gain K [v, ω] (constant, exponential)", CHANNELS, GAIN, |s| {
            Slot::Vector(&mut s.k)
        }),
        Field::vector("q", "1/s", "proportional gain Q [v, ω] (exponential)", CHANNELS, GAIN, |s| {
            Slot::Vector(&mut s.q)
        }),
        Field::vector("k1", "√m/s^1.5, √rad/s^1.5", "super-twisting gain K1 [v, ω]", CHANNELS, GAIN, |s| {
            Slot::Vector(&mut s.k1)
        }),
        Field::vector("k2", "m/s³, rad/s³", "super-twisting gain K2 [v, ω]", CHANNELS, GAIN, |s| {
            Slot::Vector(&mut s.k2)
        }),
        Field::other("switching", "switching function: sigmoid (S-function) or sign", |s| {
            Slot::Choice(&mut s.switching)
        }),
        Field::number(
            "width",
            "m/s, rad/s",
            "S-function boundary width β",
            (positive, "a positive boundary width β"),
            |s| Slot::Real(&mut s.width),
        ),
    ];
}

/// The range of every reaching gain.
const GAIN: Range = (positive, "a positive gain");

/// The running state of a reaching law over one simulation.
#[derive(Debug, Clone, Copy)]
pub struct ReachingLaw {
    kind: ReachingKind,
    params: ReachingParams,
    nu: [f64; 2],
}

impl ReachingLaw {
    /// A reaching law of `kind` with its state `ν(0) = 0`.
    pub fn new(kind: ReachingKind, params: &ReachingParams) -> Self {
        Self { kind, params: *params, nu: [0.0; 2] }
    }

    /// `u_r` for the sliding variable `s`.
    #[inline]
    pub fn term(&self, s: [f64; 2]) -> [f64; 2] {
        let p = &self.params;
        let sigma = |i: usize| p.switching.eval(s[i], p.width);
        std::array::from_fn(|i| match self.kind {
            ReachingKind::Constant => p.k[i] * sigma(i),
            ReachingKind::Exponential => p.q[i] * s[i] + p.k[i] * sigma(i),
            ReachingKind::SuperTwisting => p.k1[i] * s[i].abs().sqrt() * sigma(i) + self.nu[i],
        })
    }

    /// Advances `ν` by one forward-Euler step of `ν̇ = K2 ⊙ σ(s)` (super-twisting only).
    #[inline]
    pub fn update(&mut self, s: [f64; 2], h: f64) {
        if self.kind == ReachingKind::SuperTwisting {
            let p = &self.params;
            for ((nu, k2), s) in self.nu.iter_mut().zip(p.k2).zip(s) {
                *nu += h * k2 * p.switching.eval(s, p.width);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn s_function_is_the_paper_formula() {
        for &(x, beta) in &[(0.3_f64, 1.0_f64), (-0.02, 0.05), (1.0, 0.05)] {
            let paper = (1.0 - (-x / beta).exp()) / (1.0 + (-x / beta).exp());
            assert!((Switching::Sigmoid.eval(x, beta) - paper).abs() < 1e-12);
        }
        assert_eq!(Switching::Sign.eval(-3.0, 1.0), -1.0);
        assert_eq!(Switching::Sign.eval(0.0, 1.0), 0.0);
    }

    #[test]
    fn each_law_gives_its_formula() {
        let p = ReachingParams { switching: Switching::Sign, ..ReachingParams::default() };
        let s = [0.25, -4.0];
        assert_eq!(ReachingLaw::new(ReachingKind::Constant, &p).term(s), [5.0, -5.0]);
        assert_eq!(ReachingLaw::new(ReachingKind::Exponential, &p).term(s), [2.5 + 5.0, -40.0 - 5.0]);
        let mut sta = ReachingLaw::new(ReachingKind::SuperTwisting, &p);
        assert_eq!(sta.term(s), [10.0 * 0.5, -10.0 * 2.0]);
        sta.update(s, 0.1);
        assert_eq!(sta.term(s), [5.0 + 2.0, -20.0 - 2.0]);
        let mut constant = ReachingLaw::new(ReachingKind::Constant, &p);
        constant.update(s, 0.1);
        assert_eq!(constant.term(s), [5.0, -5.0]);
    }
}
