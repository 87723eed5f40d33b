//! Rotations as plain 3x3 arrays: the few operations the motion model needs.

/// A 3x3 matrix, row major.
pub type Mat3 = [[f64; 3]; 3];
/// A 3-vector.
pub type Vec3 = [f64; 3];

/// The identity rotation.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// Rotation about z by `a` rad.
pub fn rot_z(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// Rotation about x by `a` rad (positive lifts the y axis up: rolls to the right).
pub fn rot_x(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

/// Rotation about y by `a` rad (positive tips the x axis down).
pub fn rot_y(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

/// Matrix product `a * b`.
pub fn mul(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    m
}

/// Transpose (the inverse of a rotation).
pub fn transpose(a: &Mat3) -> Mat3 {
    [
        [a[0][0], a[1][0], a[2][0]],
        [a[0][1], a[1][1], a[2][1]],
        [a[0][2], a[1][2], a[2][2]],
    ]
}

/// `a * v`.
pub fn mul_vec(a: &Mat3, v: &Vec3) -> Vec3 {
    [
        a[0][0] * v[0] + a[0][1] * v[1] + a[0][2] * v[2],
        a[1][0] * v[0] + a[1][1] * v[1] + a[1][2] * v[2],
        a[2][0] * v[0] + a[2][1] * v[1] + a[2][2] * v[2],
    ]
}

/// `a^T * v`.
pub fn mul_t_vec(a: &Mat3, v: &Vec3) -> Vec3 {
    [
        a[0][0] * v[0] + a[1][0] * v[1] + a[2][0] * v[2],
        a[0][1] * v[0] + a[1][1] * v[1] + a[2][1] * v[2],
        a[0][2] * v[0] + a[1][2] * v[1] + a[2][2] * v[2],
    ]
}

/// The exponential map: rotation by |w| about w.
pub fn exp(w: &Vec3) -> Mat3 {
    let th2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    let th = th2.sqrt();
    // Taylor expansions below 1e-4 rad keep full precision where the closed form cancels.
    let (a, b) = if th < 1e-4 {
        (1.0 - th2 / 6.0, 0.5 - th2 / 24.0)
    } else {
        (th.sin() / th, (1.0 - th.cos()) / th2)
    };
    let k = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
    let k2 = mul(&k, &k);
    let mut m = IDENTITY;
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] += a * k[i][j] + b * k2[i][j];
        }
    }
    m
}

/// Angle below which [`gamma2`] and [`gamma1_inverse`] use their Taylor
/// series, rad: there the series truncated after theta^8 err by < 1e-17,
/// while the closed forms lose up to 1e-13 to cancellation.
const SERIES_BELOW: f64 = 0.1;

/// `I + a K + b K^2` with `K = [w]x`.
fn quadratic(w: &Vec3, a: f64, b: f64) -> Mat3 {
    let k = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
    let k2 = mul(&k, &k);
    let mut m = IDENTITY;
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] += a * k[i][j] + b * k2[i][j];
        }
    }
    m
}

/// `Gamma_2(w) = sum_n [w]x^n / (n + 2)!`, the double integral of the
/// rotation: a constant body rate `w / dt` and specific force `f` held over
/// `dt` move the position by `R Gamma_2(w) f dt^2` (plus `v dt + g dt^2 / 2`).
pub fn gamma2(w: &Vec3) -> Mat3 {
    let t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    let t = t2.sqrt();
    let (c, e) = if t < SERIES_BELOW {
        let (t4, t6, t8) = (t2 * t2, t2 * t2 * t2, t2 * t2 * t2 * t2);
        (
            1.0 / 6.0 - t2 / 120.0 + t4 / 5040.0 - t6 / 362_880.0 + t8 / 39_916_800.0,
            1.0 / 24.0 - t2 / 720.0 + t4 / 40_320.0 - t6 / 3_628_800.0 + t8 / 479_001_600.0,
        )
    } else {
        (
            (t - t.sin()) / (t2 * t),
            (t2 + 2.0 * t.cos() - 2.0) / (2.0 * t2 * t2),
        )
    };
    let mut m = quadratic(w, c, e);
    for (i, row) in m.iter_mut().enumerate() {
        row[i] -= 0.5;
    }
    m
}

/// `Gamma_1(w)^-1`, the inverse of the left Jacobian `Gamma_1(w) = sum_n
/// [w]x^n / (n + 1)!` (the integral of the rotation over the step):
/// `I - K / 2 + h K^2` with `K = [w]x`, `t = |w| < 2 pi` and
/// `h = (1 - (t/2) cot(t/2)) / t^2`.
pub fn gamma1_inverse(w: &Vec3) -> Mat3 {
    let t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
    let t = t2.sqrt();
    let h = if t < SERIES_BELOW {
        let (t4, t6, t8) = (t2 * t2, t2 * t2 * t2, t2 * t2 * t2 * t2);
        // (x/2) cot(x/2) = sum_n (-1)^n B_2n x^2n / (2n)!
        1.0 / 12.0 + t2 / 720.0 + t4 / 30_240.0 + t6 / 1_209_600.0 + t8 / 47_900_160.0
    } else {
        let half = 0.5 * t;
        (1.0 - half * half.cos() / half.sin()) / t2
    };
    quadratic(w, -0.5, h)
}

/// The logarithm map, inverse of [`exp`] for rotations by less than pi.
pub fn log(r: &Mat3) -> Vec3 {
    let tr = r[0][0] + r[1][1] + r[2][2];
    let c = ((tr - 1.0) / 2.0).clamp(-1.0, 1.0);
    let v = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
    let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() / 2.0;
    let th = s.atan2(c);
    let f = if th < 1e-4 {
        0.5 + th * th / 12.0
    } else {
        th / (2.0 * s)
    };
    [f * v[0], f * v[1], f * v[2]]
}

/// Heading of the body x axis projected on the ground plane.
pub fn yaw_of(r: &Mat3) -> f64 {
    r[1][0].atan2(r[0][0])
}

/// Tilt: angle between the body z axis and the world z axis, rad.
pub fn tilt_of(r: &Mat3) -> f64 {
    r[2][2].clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Mat3, b: &Mat3, tol: f64) -> bool {
        (0..3).all(|i| (0..3).all(|j| (a[i][j] - b[i][j]).abs() < tol))
    }

    #[test]
    fn exp_log_round_trip() {
        for w in [
            [0.0, 0.0, 0.0],
            [1e-9, -2e-9, 3e-9],
            [1e-5, 0.0, -2e-5],
            [0.3, -0.2, 0.1],
            [0.0, 0.0, 2.5],
            [-1.0, 1.2, 0.4],
        ] {
            let back = log(&exp(&w));
            for i in 0..3 {
                assert!((back[i] - w[i]).abs() < 1e-12, "{w:?} -> {back:?}");
            }
        }
    }

    /// `sum_n [w]x^n / (n + m)!` term by term.
    fn gamma_series(w: &Vec3, m: u32) -> Mat3 {
        let k = [[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]];
        let mut term = IDENTITY;
        let mut fact: f64 = (1..=m).map(f64::from).product();
        let mut sum = term.map(|row| row.map(|x| x / fact));
        for n in 1..40u32 {
            term = mul(&term, &k);
            fact *= f64::from(n + m);
            for i in 0..3 {
                for j in 0..3 {
                    sum[i][j] += term[i][j] / fact;
                }
            }
        }
        sum
    }

    #[test]
    fn gamma2_and_the_inverse_left_jacobian_on_both_sides_of_the_switch() {
        for theta in [
            0.0, 1e-9, 1e-4, 0.02, 0.099_999, 0.1, 0.100_001, 0.7, 2.0, 3.1, 5.0,
        ] {
            let n = (0.09f64 + 0.25 + 0.64).sqrt();
            let w = [0.3 / n * theta, -0.5 / n * theta, 0.8 / n * theta];
            assert!(
                close(&gamma2(&w), &gamma_series(&w, 2), 1e-13),
                "Gamma_2 at {theta}"
            );
            let product = mul(&gamma_series(&w, 1), &gamma1_inverse(&w));
            assert!(
                close(&product, &IDENTITY, 1e-12),
                "Gamma_1^-1 at {theta}: {product:?}"
            );
        }
    }

    #[test]
    fn exp_matches_axis_rotations() {
        assert!(close(&exp(&[0.0, 0.0, 0.7]), &rot_z(0.7), 1e-15));
        assert!(close(&exp(&[0.0, -0.4, 0.0]), &rot_y(-0.4), 1e-15));
        let r = mul(&rot_z(1.0), &rot_y(0.5));
        assert!(close(&mul(&transpose(&r), &r), &IDENTITY, 1e-15));
        assert!((yaw_of(&r) - 1.0).abs() < 1e-15);
        assert!((tilt_of(&r) - 0.5).abs() < 1e-12);
    }
}
