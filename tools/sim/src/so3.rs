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
