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
#[inline]
pub fn wrap_angle(angle: f64) -> f64 {
    if angle > -PI && angle <= PI {
        // Already in range (the usual case of a tracking error); `+ 0.0` turns −0 into 0.
        return angle + 0.0;
    }
    let w = angle.rem_euclid(TAU);
    if w > PI {
        w - TAU
    } else if w == 0.0 && angle.is_sign_negative() {
        0.0
    } else {
        w
    }
}

/// `[cos(θ + δ), sin(θ + δ)]` from `h = [cos θ, sin θ]`: the rotation of `h` by `δ`, for
/// the small increments of an RK4 stage without a new `sin_cos`. For `|δ| ≤ 1/32` the
/// cosine minus one and the sine of `δ` come from their Taylor series to the `δ⁸` and
/// `δ⁷` terms (the first terms left out are below 1e-18 relative); larger increments
/// call `sin_cos`.
#[inline]
pub(crate) fn rotate(h: [f64; 2], delta: f64) -> [f64; 2] {
    let [c, s] = h;
    if delta.abs() <= 1.0 / 32.0 {
        let d2 = delta * delta;
        let cos_m1 = -0.5 * d2 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0) * (1.0 - d2 * (1.0 / 56.0))));
        let sin = delta * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0) * (1.0 - d2 * (1.0 / 42.0))));
        [c + (c * cos_m1 - s * sin), s + (s * cos_m1 + c * sin)]
    } else {
        let (sin, cos) = delta.sin_cos();
        [c * cos - s * sin, s * cos + c * sin]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_by_a_small_angle_is_the_sine_and_cosine_of_the_sum() {
        for theta in [0.0, 0.1, -2.0, 3.1, 30.0, -1e3] {
            let (s, c) = f64::sin_cos(theta);
            for delta in [0.0, 1e-9, -5e-4, 0.01, -1.0 / 32.0, 0.04, -0.7, 3.0] {
                let [rc, rs] = rotate([c, s], delta);
                let (es, ec) = (theta + delta).sin_cos();
                // The sum θ + δ itself is rounded, by up to ulp(θ) ~ 1e-13 at 1000.
                let tol = 4e-16 + 2.0 * f64::EPSILON * (theta + delta).abs();
                assert!(
                    (rc - ec).abs() <= tol && (rs - es).abs() <= tol,
                    "θ={theta}, δ={delta}: {rc} {rs} vs {ec} {es}"
                );
            }
        }
    }

    #[test]
    fn the_fast_path_keeps_the_interval_and_the_sign_of_zero() {
        assert_eq!(wrap_angle(-0.0).to_bits(), 0.0f64.to_bits());
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-3.0), -3.0);
        assert_eq!(wrap_angle(1e-300), 1e-300);
    }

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
