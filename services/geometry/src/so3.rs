//! SO(3): the exponential and its integrals (the Gamma functions of the
//! InEKF paper), the logarithm, and the few rotation helpers the simulator's
//! motion model and the filter share. [`array`] is the same maths on plain
//! row-major `[[f64; 3]; 3]` arrays.
//!
//! `Gamma_m(phi) = sum_n [phi]x^n / (n + m)!`: `Gamma_0` is the exponential
//! (Rodrigues' formula), `Gamma_1` its left Jacobian (the integral of the
//! rotation over the step), `Gamma_2` the double integral. Closed forms cancel
//! catastrophically for small angles, so below [`SERIES_BELOW`] rad the
//! coefficients come from their Taylor series.

pub mod array;

use nalgebra::{Matrix3, Vector3};

/// Angle below which the Taylor series replace the closed forms, rad. At this
/// angle the truncated series (through theta^8) err by < 1e-17 and the closed
/// forms by < 1e-13 relative.
pub const SERIES_BELOW: f64 = 0.1;

/// The cross-product matrix `[w]x` (`[w]x u = w x u`).
#[inline]
pub fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// The coefficients `(a, b, c, e)` of
/// `Gamma_0 = I + a K + b K^2`, `Gamma_1 = I + b K + c K^2`,
/// `Gamma_2 = I/2 + c K + e K^2` with `K = [phi]x`, `theta = |phi|`.
#[inline]
fn coefficients(theta: f64) -> (f64, f64, f64, f64) {
    let t2 = theta * theta;
    if theta < SERIES_BELOW {
        let t4 = t2 * t2;
        let t6 = t4 * t2;
        let t8 = t4 * t4;
        (
            1.0 - t2 / 6.0 + t4 / 120.0 - t6 / 5040.0 + t8 / 362_880.0,
            0.5 - t2 / 24.0 + t4 / 720.0 - t6 / 40_320.0 + t8 / 3_628_800.0,
            1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t6 / 362_880.0 + t8 / 39_916_800.0,
            1.0 / 24.0 - t2 / 720.0 + t4 / 40_320.0 - t6 / 3_628_800.0 + t8 / 479_001_600.0,
        )
    } else {
        let (s, c) = theta.sin_cos();
        let half = (0.5 * theta).sin();
        (
            s / theta,
            // 2 sin^2(theta/2) = 1 - cos(theta), without the cancellation.
            2.0 * half * half / t2,
            (theta - s) / (t2 * theta),
            (t2 + 2.0 * c - 2.0) / (2.0 * t2 * t2),
        )
    }
}

/// `Gamma_0(phi) = Exp(phi)`, the rotation by `|phi|` about `phi`.
pub fn exp(phi: &Vector3<f64>) -> Matrix3<f64> {
    let (a, b, _, _) = coefficients(phi.norm());
    let k = skew(phi);
    Matrix3::identity() + k * a + k * k * b
}

/// `(Gamma_0, Gamma_1, Gamma_2)` of `phi` at once.
pub fn gammas(phi: &Vector3<f64>) -> (Matrix3<f64>, Matrix3<f64>, Matrix3<f64>) {
    let (a, b, c, e) = coefficients(phi.norm());
    let k = skew(phi);
    let k2 = k * k;
    let i = Matrix3::identity();
    (
        i + k * a + k2 * b,
        i + k * b + k2 * c,
        i * 0.5 + k * c + k2 * e,
    )
}

/// `Gamma_1(phi)`, the left Jacobian of SO(3).
pub fn gamma1(phi: &Vector3<f64>) -> Matrix3<f64> {
    let (_, b, c, _) = coefficients(phi.norm());
    let k = skew(phi);
    Matrix3::identity() + k * b + k * k * c
}

/// Re-orthonormalises a rotation that drifted by rounding: one step of the
/// polar iteration `R (3 I - R^T R) / 2`, exact to second order in the drift.
#[inline]
pub fn renormalize(r: &Matrix3<f64>) -> Matrix3<f64> {
    r * (Matrix3::identity() * 3.0 - r.transpose() * r) * 0.5
}

/// `Gamma_2(phi)`, the double integral of the rotation: a constant body rate
/// `phi / dt` and specific force `f` held over `dt` move the position by
/// `R Gamma_2(phi) f dt^2` (plus `v dt + g dt^2 / 2`).
pub fn gamma2(phi: &Vector3<f64>) -> Matrix3<f64> {
    let (_, _, c, e) = coefficients(phi.norm());
    let k = skew(phi);
    Matrix3::identity() * 0.5 + k * c + k * k * e
}

/// `Gamma_1(phi)^-1`, the inverse of the left Jacobian: `I - K / 2 + h K^2`
/// with `K = [phi]x`, `t = |phi| < 2 pi` and `h = (1 - (t/2) cot(t/2)) / t^2`.
pub fn gamma1_inverse(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t2 = phi.norm_squared();
    let t = t2.sqrt();
    let h = if t < SERIES_BELOW {
        let (t4, t6, t8) = (t2 * t2, t2 * t2 * t2, t2 * t2 * t2 * t2);
        // (x/2) cot(x/2) = sum_n (-1)^n B_2n x^2n / (2n)!
        1.0 / 12.0 + t2 / 720.0 + t4 / 30_240.0 + t6 / 1_209_600.0 + t8 / 47_900_160.0
    } else {
        let half = 0.5 * t;
        (1.0 - half * half.cos() / half.sin()) / t2
    };
    let k = skew(phi);
    Matrix3::identity() - k * 0.5 + k * k * h
}

/// The logarithm, inverse of [`exp`] for rotations by less than pi.
pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    let c = ((r.trace() - 1.0) / 2.0).clamp(-1.0, 1.0);
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    );
    let s = v.norm() / 2.0;
    let th = s.atan2(c);
    let f = if th < 1e-4 {
        0.5 + th * th / 12.0
    } else {
        th / (2.0 * s)
    };
    v * f
}

/// Rotation about z by `a` rad.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Rotation about y by `a` rad (positive tips the x axis down).
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Yaw (z-y-x Euler angle): heading of the body x axis on the ground plane.
pub fn yaw(r: &Matrix3<f64>) -> f64 {
    r[(1, 0)].atan2(r[(0, 0)])
}

/// Tilt: angle between the body z axis and the world z axis, rad.
pub fn tilt(r: &Matrix3<f64>) -> f64 {
    r[(2, 2)].clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sum_n K^n / (n + m)!` summed term by term.
    fn series(phi: &Vector3<f64>, m: u32) -> Matrix3<f64> {
        let k = skew(phi);
        let mut term = Matrix3::identity();
        let mut fact: f64 = (1..=m).map(f64::from).product();
        let mut sum = term / fact;
        for n in 1..40u32 {
            term *= k;
            fact *= f64::from(n + m);
            sum += term / fact;
        }
        sum
    }

    #[test]
    fn gammas_match_their_power_series_on_both_sides_of_the_switch() {
        for &theta in &[
            0.0, 1e-9, 1e-4, 0.05, 0.099_999, 0.1, 0.100_001, 0.7, 2.0, 3.1,
        ] {
            let phi = Vector3::new(0.3, -0.5, 0.8).normalize() * theta;
            let (g0, g1, g2) = gammas(&phi);
            for (m, g) in [(0, g0), (1, g1), (2, g2)] {
                let err = (g - series(&phi, m)).amax();
                assert!(err < 1e-13, "theta {theta}, Gamma_{m}: error {err}");
            }
            assert!((exp(&phi) - g0).amax() == 0.0);
            assert!((gamma1(&phi) - g1).amax() == 0.0);
        }
    }

    #[test]
    fn exp_is_a_rotation_about_its_axis() {
        let phi = Vector3::new(0.2, 1.1, -0.4);
        let r = exp(&phi);
        assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-15);
        assert!((r.determinant() - 1.0).abs() < 1e-15);
        assert!((r * phi - phi).amax() < 1e-15);
    }

    #[test]
    fn renormalize_removes_drift() {
        let r = exp(&Vector3::new(0.3, 0.2, 0.1)) * (1.0 + 1e-9);
        let n = renormalize(&r);
        assert!((n.transpose() * n - Matrix3::identity()).amax() < 1e-16 * 10.0);
    }

    #[test]
    fn gamma2_and_the_inverse_left_jacobian_on_both_sides_of_the_switch() {
        for theta in [
            0.0, 1e-9, 1e-4, 0.02, 0.099_999, 0.1, 0.100_001, 0.7, 2.0, 3.1, 5.0,
        ] {
            let phi = Vector3::new(0.3, -0.5, 0.8).normalize() * theta;
            let err = (gamma2(&phi) - series(&phi, 2)).amax();
            assert!(err < 1e-13, "Gamma_2 at {theta}: error {err}");
            assert_eq!(gamma2(&phi), gammas(&phi).2);
            let product = series(&phi, 1) * gamma1_inverse(&phi);
            let err = (product - Matrix3::identity()).amax();
            assert!(err < 1e-12, "Gamma_1^-1 at {theta}: error {err}");
        }
    }

    #[test]
    fn log_inverts_exp() {
        for w in [
            [0.0, 0.0, 0.0],
            [1e-9, -2e-9, 3e-9],
            [1e-5, 0.0, -2e-5],
            [0.3, -0.2, 0.1],
            [0.0, 0.0, 2.5],
            [-1.0, 1.2, 0.4],
        ] {
            let w = Vector3::from(w);
            let err = (log(&exp(&w)) - w).amax();
            assert!(err < 1e-12, "{w:?}: error {err}");
        }
    }

    #[test]
    fn exp_matches_the_axis_rotations() {
        assert!((exp(&Vector3::new(0.0, 0.0, 0.7)) - rot_z(0.7)).amax() < 1e-15);
        assert!((exp(&Vector3::new(0.0, -0.4, 0.0)) - rot_y(-0.4)).amax() < 1e-15);
        let r = rot_z(1.0) * rot_y(0.5);
        assert!((yaw(&r) - 1.0).abs() < 1e-15);
        assert!((tilt(&r) - 0.5).abs() < 1e-12);
    }
}
