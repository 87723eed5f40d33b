//! The SO(3) maths of [`super`] on plain row-major arrays, for code that keeps
//! its rotations as `[[f64; 3]; 3]` (the simulator's motion model, the
//! scenario records).

use nalgebra::{Matrix3, Vector3};

/// A 3x3 matrix, row major.
pub type Mat3 = [[f64; 3]; 3];
/// A 3-vector.
pub type Vec3 = [f64; 3];

/// The identity rotation.
pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// The array as a matrix.
#[inline]
pub fn to_matrix(a: &Mat3) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| a[i][j])
}

/// The matrix as a row-major array.
#[inline]
pub fn from_matrix(m: &Matrix3<f64>) -> Mat3 {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// Rotation about z by `a` rad.
pub fn rot_z(a: f64) -> Mat3 {
    from_matrix(&super::rot_z(a))
}

/// Rotation about x by `a` rad (positive lifts the y axis up: rolls to the right).
pub fn rot_x(a: f64) -> Mat3 {
    let (s, c) = a.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

/// Rotation about y by `a` rad (positive tips the x axis down).
pub fn rot_y(a: f64) -> Mat3 {
    from_matrix(&super::rot_y(a))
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

/// [`super::exp`]: the rotation by `|w|` about `w`.
pub fn exp(w: &Vec3) -> Mat3 {
    from_matrix(&super::exp(&Vector3::from(*w)))
}

/// [`super::gamma2`].
pub fn gamma2(w: &Vec3) -> Mat3 {
    from_matrix(&super::gamma2(&Vector3::from(*w)))
}

/// [`super::gamma1_inverse`].
pub fn gamma1_inverse(w: &Vec3) -> Mat3 {
    from_matrix(&super::gamma1_inverse(&Vector3::from(*w)))
}

/// [`super::log`], inverse of [`exp`] for rotations by less than pi.
pub fn log(r: &Mat3) -> Vec3 {
    super::log(&to_matrix(r)).into()
}

/// [`super::yaw`].
pub fn yaw_of(r: &Mat3) -> f64 {
    super::yaw(&to_matrix(r))
}

/// [`super::tilt`].
pub fn tilt_of(r: &Mat3) -> f64 {
    super::tilt(&to_matrix(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_array_forms_are_the_matrix_forms() {
        let w = [0.3, -0.2, 0.45];
        let m = super::super::exp(&Vector3::from(w));
        assert_eq!(exp(&w), from_matrix(&m));
        assert_eq!(to_matrix(&exp(&w)), m);
        let r = mul(&rot_z(1.0), &rot_y(0.5));
        assert_eq!(
            to_matrix(&r),
            super::super::rot_z(1.0) * super::super::rot_y(0.5)
        );
        assert_eq!(mul(&transpose(&r), &IDENTITY), transpose(&r));
        let v = [0.1, 2.0, -0.7];
        let back = mul_t_vec(&r, &mul_vec(&r, &v));
        assert!((0..3).all(|i| (back[i] - v[i]).abs() < 1e-15));
        assert!((yaw_of(&r) - 1.0).abs() < 1e-15);
        assert!((tilt_of(&r) - 0.5).abs() < 1e-12);
        let back = log(&exp(&w));
        assert!((0..3).all(|i| (back[i] - w[i]).abs() < 1e-12));
    }
}
