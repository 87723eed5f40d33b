//! SO(3) exponential and its integrals (the Gamma functions of the paper).
//!
//! `Gamma_m(phi) = sum_n [phi]x^n / (n + m)!`: `Gamma_0` is the exponential
//! (Rodrigues' formula), `Gamma_1` its left Jacobian (the integral of the
//! rotation over the step), `Gamma_2` the double integral. Closed forms cancel
//! catastrophically for small angles, so below [`SERIES_BELOW`] rad the
//! coefficients come from their Taylor series.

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
}
