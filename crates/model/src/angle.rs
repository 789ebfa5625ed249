//! Angle wrapping, the one place where headings are brought back to `(−π, π]`.

use std::f64::consts::{PI, TAU};

/// Wraps an angle in radians to `(−π, π]` (docs/model.md §4, the heading error `θ_e`).
///
/// ```
/// use std::f64::consts::PI;
/// assert_eq!(wmr_model::wrap_angle(3.0 * PI), PI);
/// assert_eq!(wmr_model::wrap_angle(-PI), PI);
/// assert!((wmr_model::wrap_angle(-0.5) + 0.5).abs() < 1e-15);
/// ```
pub fn wrap_angle(angle: f64) -> f64 {
    let w = angle.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else if w == 0.0 && angle.is_sign_negative() {
        0.0
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_into_half_open_interval() {
        for (input, expected) in [
            (0.0, 0.0),
            (PI, PI),
            (-PI, PI),
            (PI + 0.1, -PI + 0.1),
            (-PI - 0.1, PI - 0.1),
            (10.0 * TAU + 0.25, 0.25),
            (-10.0 * TAU - 0.25, -0.25),
        ] {
            let got = wrap_angle(input);
            assert!((got - expected).abs() < 1e-12, "wrap({input}) = {got}, want {expected}");
            assert!(got > -PI && got <= PI);
        }
    }
}
