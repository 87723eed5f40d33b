//! Slip detection on the contact (foot position) measurement.
//!
//! The contact-aided InEKF models a stance foot as a contact point `d` that
//! follows a slow random walk (`inekf.contact_noise`). On turf a stance foot
//! slides by about a centimetre per step. Under the holding-foot model the
//! filter cannot put that slide into `d`, so it explains it by the body:
//! mostly by turning the yaw, since a sideways slide of the foot in the body
//! frame during a walk at speed `u` reads like a velocity rotated by
//! `slide_rate / u`, and through the yaw the gyro-bias estimate. The yaw is
//! unobservable from the legs in the long run; it must follow the gyro.
//!
//! The detector tests, per foot in contact, whether its measured position
//! moves beyond its noise. Under the holding model the a-priori innovation
//! `z = R y + p - d` (world frame) of each message is zero-mean with
//! covariance `S = P_pp + P_dd - P_pd - P_dp + R diag(var) R^T`. Its
//! exponential average `m <- (1 - a) m + a z`, `a = dt / inekf.slip_window_s`
//! (capped at 1), has covariance `a / (2 - a) S` for white innovations, so
//! `D = (2 - a) / a * m^T S^-1 m` is chi-square with 3 degrees of freedom.
//! A slide makes the innovations correlated and biased along the slide, so
//! `m` grows where a single innovation stays within its noise. When `D`
//! exceeds `inekf.slip_gate` the foot is slipping for the rest of its
//! stance: its contact point's covariance takes the slide the detector's
//! window could hide (`slip_contact_noise^2 * slip_window_s` per axis) and
//! from then on walks with `inekf.slip_contact_noise`, so the slide goes into
//! the contact point and no longer into the yaw or the position. A foot that
//! lifts off or touches down starts again as holding.
//!
//! While a foot of a kinematics update is slipping, that update leaves the
//! yaw and the vertical gyro bias to the gyro: it is a Schmidt (consider)
//! update along the world yaw `phi_z` and the bias along `R^T e_z`. The
//! gain's rows along those two directions are zero and the covariance is the
//! Joseph form of that gain, `P - M M^T + U (U^T M)(U^T M)^T U^T` with
//! `U = [e_phi_z, e_bg(R^T e_z)]`, so it stays consistent: their variance is
//! not reduced by a measurement that did not correct them. The legs inform
//! the yaw only through the direction of the body's velocity and the line
//! between two feet; a slide of a centimetre over a stance reads as a yaw of
//! several degrees there, far more than the gyro drifts over a step.

use super::state::{add_block, block};
use super::{Inekf, POS, foot_block};
use nalgebra::{Matrix3, Vector3};

impl Inekf {
    /// Updates the slip detector of the foot in `slot` with its measurement
    /// `pos` (body frame, per-axis variance `var`), `a` the averaging weight
    /// of this message; on detection inflates its contact covariance. Returns
    /// whether the foot was newly detected slipping.
    pub(super) fn detect_slip(
        &mut self,
        slot: usize,
        pos: &Vector3<f64>,
        var: &Vector3<f64>,
        a: f64,
    ) -> bool {
        let r = self.rotation;
        let z = r * pos + self.position - self.contacts[slot];
        let fb = foot_block(slot);
        let c = &self.cov;
        let s = block(c, POS, POS) + block(c, fb, fb) - block(c, POS, fb) - block(c, fb, POS)
            + r * Matrix3::from_diagonal(var) * r.transpose();
        let m = self.slip_mean[slot] * (1.0 - a) + z * a;
        self.slip_mean[slot] = m;
        // A singular S (no noise, a certain state) cannot test anything.
        let d = s
            .cholesky()
            .map_or(0.0, |l| m.dot(&l.solve(&m)) * (2.0 - a) / a);
        self.slip_statistic[slot] = d;
        if self.slipping[slot] || d <= self.noise.slip_gate {
            return false;
        }
        self.slipping[slot] = true;
        let inflate = Matrix3::identity() * (self.noise.slip_var * self.noise.slip_window);
        add_block(&mut self.cov, fb, fb, &inflate);
        true
    }

    /// Clears the slip detector of `slot` (a touchdown or a lift-off).
    pub(super) fn clear_slip(&mut self, slot: usize) {
        self.slip_mean[slot] = Vector3::zeros();
        self.slip_statistic[slot] = 0.0;
        self.slipping[slot] = false;
    }

    /// Foot `id` is in contact and detected slipping in this stance.
    pub fn slipping(&self, id: u8) -> Option<bool> {
        self.slot_of(id).map(|s| self.slipping[s])
    }

    /// The slip detector's statistic `D` of foot `id` after its last
    /// message (chi-square, 3 degrees of freedom, for a foot that holds).
    pub fn slip_statistic(&self, id: u8) -> Option<f64> {
        self.slot_of(id).map(|s| self.slip_statistic[s])
    }
}
