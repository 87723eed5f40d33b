//! The small dense Cholesky factor and forward substitution of the
//! correction (fixed sizes, on the stack).

/// Lower Cholesky factor of a symmetric matrix (its lower triangle is
/// read); `None` unless positive definite and finite.
// Textbook index loops: the row and column indices address two matrices.
#[allow(clippy::needless_range_loop)]
pub(super) fn cholesky<const N: usize>(s: &[[f64; N]; N]) -> Option<[[f64; N]; N]> {
    let mut l = [[0.0; N]; N];
    for j in 0..N {
        let mut d = s[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..N {
            let mut x = s[i][j];
            for k in 0..j {
                x -= l[i][k] * l[j][k];
            }
            l[i][j] = x / d;
        }
    }
    Some(l)
}

/// `L^-1 b` for the lower triangular factor `L`.
#[allow(clippy::needless_range_loop)]
pub(super) fn forward_solve<const N: usize>(l: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
    let mut y = [0.0; N];
    for i in 0..N {
        let mut x = b[i];
        for k in 0..i {
            x -= l[i][k] * y[k];
        }
        y[i] = x / l[i][i];
    }
    y
}

/// `a . b`.
#[inline]
pub(super) fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
