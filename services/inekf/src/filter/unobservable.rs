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
//! so the variance along these directions is bounded: once its standard
//! deviation is 20 % over `inekf.unobservable_yaw_std` or
//! `inekf.unobservable_position_std`, a pseudo-measurement with zero
//! innovation along the direction (a rank-one Kalman update, the state
//! unchanged) brings it back to the bound, and the covariance of everything
//! correlated with it shrinks consistently with it.

use super::state::Active;
use super::{CAPACITY, DIM, Inekf, PHI, POS, foot_block};

/// The variance along a direction is brought back to its bound once it
/// exceeds this many times the bound (20 % over it in standard deviation).
const TRIGGER: f64 = 1.44;

impl Inekf {
    /// Brings the variance along each unobservable direction back to its
    /// bound where it exceeds it by [`TRIGGER`] (module docs). Testing costs
    /// the few entries each direction touches; the update, `O(n^2)`, runs
    /// once in several seconds as the variance regrows. Nothing allocates.
    pub(super) fn bound_unobservable(&mut self, active: &Active) {
        let yaw = self.noise.unobservable_yaw_var;
        if yaw > 0.0 {
            self.bound_along(active, &[3 * PHI + 2], yaw);
        }
        let position = self.noise.unobservable_position_var;
        if position > 0.0 {
            for axis in 0..3 {
                // p and every contact point along `axis`
                let mut support = [0usize; 1 + CAPACITY];
                let mut m = 1;
                support[0] = 3 * POS + axis;
                for (slot, foot) in self.slot_foot.iter().enumerate() {
                    if foot.is_some() {
                        support[m] = 3 * foot_block(slot) + axis;
                        m += 1;
                    }
                }
                self.bound_along(active, &support[..m], position);
            }
        }
    }

    /// The direction that moves every index of `support` by the same amount
    /// (unit length: `1 / sqrt(m)` on each). Its variance per unit of that
    /// amount, `sum P[i, j] / m^2` over the support, is brought back to
    /// `bound` once over [`TRIGGER`] times it by a zero-innovation rank-one
    /// update.
    fn bound_along(&mut self, active: &Active, support: &[usize], bound: f64) {
        let p = &mut *self.cov;
        let m = support.len() as f64;
        let sum: f64 = support
            .iter()
            .map(|&i| support.iter().map(|&j| p[(i, j)]).sum::<f64>())
            .sum();
        // the variance of the common amount, and along the unit direction
        let amount = sum / (m * m);
        if !amount.is_finite() || amount <= TRIGGER * bound {
            return;
        }
        let (s, target) = (amount * m, bound * m);
        let w = 1.0 / m.sqrt();
        let rows = active.rows();
        let rows = &rows[..3 * active.len];
        let mut ph = [0.0; DIM];
        for &i in rows {
            ph[i] = w * support.iter().map(|&j| p[(i, j)]).sum::<f64>();
        }
        // posterior s r / (s + r) = target
        let r = s * target / (s - target);
        let k = 1.0 / (s + r);
        for &i in rows {
            for &j in rows {
                p[(i, j)] -= ph[i] * ph[j] * k;
            }
        }
    }
}
