//! Bounds on the variance along the directions that IMU and legs cannot
//! observe.
//!
//! In the right-invariant error two kinds of direction are exactly
//! unobservable, whatever the state: a rotation of the whole state about the
//! world's vertical (`phi_z` alone), and a translation of the whole state
//! (the same vector in `p` and in every contact point `d_k`). Neither the
//! propagation nor the contact measurement (`H = [0, 0, -I, I]`) moves
//! them, so their variance grows for ever: the gyro's noise and its bias
//! walk make the yaw's grow like `t^3`, to a standard deviation of radians
//! within ten minutes, and through the bias columns (`-[p]x R`) the
//! translation's to metres.
//!
//! In exact arithmetic that growth would not matter. With the biases the
//! filter is not exactly log-linear, and the gain that the legs' updates
//! give the yaw grows with that variance: on a simulated 15-minute walk the
//! per-step yaw correction grew from 0.02 to 0.3 degree, rotating the whole
//! state about the odometry frame's origin, so that the odometry's position
//! jumped by up to 10 cm per step several metres from it (velocity jitter
//! of 0.05 m/s after a minute, 0.45 m/s after fourteen). Nothing downstream
//! uses the absolute yaw or position of the odometry, only its increments,
//! so the variance along these directions is kept at most
//! `inekf.unobservable_yaw_std^2` and `inekf.unobservable_position_std^2`:
//! when it is larger, a pseudo-measurement with zero innovation along the
//! direction (a rank-one Kalman update, the state unchanged) brings it to
//! the bound, and the covariance of everything correlated with it shrinks
//! consistently with it.

use super::state::Active;
use super::{DIM, Inekf, PHI, POS, foot_block};

impl Inekf {
    /// Brings the variance along each unobservable direction to its bound
    /// where it exceeds it (module docs). Nothing allocates.
    pub(super) fn bound_unobservable(&mut self, active: &Active) {
        let yaw = self.noise.unobservable_yaw_var;
        if yaw > 0.0 {
            let mut h = [0.0; DIM];
            h[3 * PHI + 2] = 1.0;
            self.bound_along(active, &h, yaw);
        }
        let position = self.noise.unobservable_position_var;
        if position > 0.0 {
            for axis in 0..3 {
                let mut h = [0.0; DIM];
                h[3 * POS + axis] = 1.0;
                for (slot, foot) in self.slot_foot.iter().enumerate() {
                    if foot.is_some() {
                        h[3 * foot_block(slot) + axis] = 1.0;
                    }
                }
                // the mean translation: unit length over the blocks it moves
                let norm = h.iter().map(|x| x * x).sum::<f64>().sqrt();
                h.iter_mut().for_each(|x| *x /= norm);
                // a translation t of the state is t * norm along h
                self.bound_along(active, &h, position * norm * norm);
            }
        }
    }

    /// A zero-innovation update along the unit vector `h` (nonzero on active
    /// rows only) that leaves its variance at `bound` when larger.
    fn bound_along(&mut self, active: &Active, h: &[f64; DIM], bound: f64) {
        let mut rows = [0usize; DIM];
        let mut n = 0;
        for &b in active.as_slice() {
            for k in 0..3 {
                rows[n] = 3 * b + k;
                n += 1;
            }
        }
        let rows = &rows[..n];
        let p = &mut *self.cov;
        let mut ph = [0.0; DIM];
        for &i in rows {
            ph[i] = rows.iter().map(|&j| p[(i, j)] * h[j]).sum();
        }
        let s: f64 = rows.iter().map(|&i| h[i] * ph[i]).sum();
        if !s.is_finite() || s <= bound {
            return;
        }
        // posterior s r / (s + r) = bound
        let r = s * bound / (s - bound);
        let k = 1.0 / (s + r);
        for &i in rows {
            for &j in rows {
                p[(i, j)] -= ph[i] * ph[j] * k;
            }
        }
    }
}
