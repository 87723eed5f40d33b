//! The right-invariant EKF on SE_{2+K}(3) with IMU biases.
//!
//! # State and error
//!
//! The group part `X` holds the orientation `R` (body to world), velocity `v`
//! and position `p` of the body in the world (odometry) frame, and one contact
//! point `d_k` (world frame) per foot in contact; the biases `b_g`, `b_a` sit
//! beside it (the paper's "imperfect IMU" form, Sec. 4 of Hartley et al. 2020).
//!
//! The error is right-invariant: `X = Exp(xi) * X_hat`, and `b = b_hat + zeta`
//! (true minus estimate). The covariance is over
//! `[phi, v, p, d_1 .. d_K, zeta_g, zeta_a]`, 3 components each, in this order.
//! Storage: one 3-slot for each of the [`CAPACITY`] possible feet, so the
//! covariance is a fixed `DIM x DIM` matrix (`DIM = 9 + 3 CAPACITY + 6`) in
//! the order `[phi, v, p, d_slot0 .. d_slot(CAPACITY-1), zeta_g, zeta_a]`.
//! A slot without a foot in contact has zero rows and columns and takes no
//! part in any computation (its column is not in the group element); a foot
//! that touches down takes the lowest free slot, one that lifts off frees it
//! (its rows and columns removed, i.e. marginalised). Every operation loops
//! over the active 3x3 blocks only, so the cost is that of the compact
//! `(15 + 3K)`-dimensional filter, with no allocation.
//!
//! # Steps
//!
//! * [`Inekf::imu`]: the time-guarded propagation over the interval since the
//!   previous sample (zero-order hold of the previous sample by default, as the
//!   reference implementation does), then the bound on the variance along the
//!   unobservable yaw and translation (`unobservable`).
//! * [`Inekf::kinematics`]: for every foot of the message, in the reference
//!   implementation's order: feet in contact that are in the state first pass
//!   the slip detector (`slip`), then correct it (one stacked right-invariant
//!   update; a consider update that leaves the yaw and the vertical gyro bias
//!   alone while one of them slips), then lifted feet are removed, then new
//!   contacts are added at `p + R * pos`.
//!
//! # Files
//!
//! `state` holds the storage and the readout, `config` the noise model
//! taken from a validated `[inekf]` section, `propagation` the IMU step,
//! `correction` the kinematics step (its small dense Cholesky factor and
//! forward substitution are nalgebra's, on the stack), `slip` the slip
//! detector on the foot measurement, `unobservable` the bound on the
//! variance along the directions IMU and legs cannot observe.

mod config;
mod correction;
mod propagation;
mod slip;
mod state;
#[cfg(test)]
mod tests;
mod unobservable;

pub use state::Inekf;

use crate::reject::RejectReason;
use claploc_geometry::Pose;
use nalgebra::SMatrix;

/// Feet the state can hold at most (the message capacity).
pub const CAPACITY: usize = shared_types::MAX_FEET;
/// Dimension of the stored error state: `phi, v, p` (9), a 3-slot per foot,
/// `zeta_g, zeta_a` (6).
pub const DIM: usize = 9 + 3 * CAPACITY + 6;
/// Number of 3x3 blocks per row of the covariance.
pub const BLOCKS: usize = DIM / 3;
/// Gravity in the world frame, m/s^2.
pub const GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];
/// Intervals up to this are duplicates, s (the reference's `DT_MIN`).
pub const MIN_DT: f64 = 1e-6;

/// Block index of the orientation error.
pub const PHI: usize = 0;
/// Block index of the velocity error.
pub const VEL: usize = 1;
/// Block index of the position error.
pub const POS: usize = 2;
/// Block index of the gyroscope bias error.
pub const BIAS_G: usize = 3 + CAPACITY;
/// Block index of the accelerometer bias error.
pub const BIAS_A: usize = 4 + CAPACITY;

/// Block index of foot slot `slot`.
#[inline]
pub const fn foot_block(slot: usize) -> usize {
    3 + slot
}

/// The covariance storage.
pub type Covariance = SMatrix<f64, DIM, DIM>;

/// Which IMU sample integrates the interval `[t_{k-1}, t_k]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ImuHold {
    /// The sample at `t_{k-1}` (zero-order hold; the reference implementation).
    #[default]
    Previous,
    /// The sample at `t_k`.
    Current,
}

/// One foot of a kinematics message.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FootMeasurement {
    /// Stable small integer per foot.
    pub id: u8,
    /// The foot's contact sensor reports contact.
    pub contact: bool,
    /// Contact point in the body frame, m.
    pub pos: [f64; 3],
    /// Variance of `pos` per body axis, m^2; `None` uses `inekf.kinematics_std`.
    pub cov: Option<[f64; 3]>,
}

impl FootMeasurement {
    /// From a shared-memory message foot, checking its flags.
    pub fn from_message(foot: &shared_types::Foot) -> Result<Self, RejectReason> {
        if foot.contact > 1 || foot.has_cov > 1 {
            return Err(RejectReason::FootInvalidFlag);
        }
        Ok(Self {
            id: foot.id,
            contact: foot.contact == 1,
            pos: foot.pos,
            cov: (foot.has_cov == 1).then_some(foot.cov),
        })
    }

    /// From a scenario file's foot.
    pub fn from_record(foot: &scenario::FootRecord) -> Self {
        Self {
            id: foot.id,
            contact: foot.contact,
            pos: foot.pos,
            cov: foot.cov,
        }
    }
}

/// What an accepted IMU sample did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImuStep {
    /// The first sample: it anchors the integration, the state stays.
    Anchored,
    /// The state was propagated to the sample's time.
    Propagated,
}

/// What an accepted kinematics message did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct KinematicsStep {
    /// Feet whose measurement corrected the state.
    pub corrected: u8,
    /// Feet that touched down and were added.
    pub added: u8,
    /// Feet that lifted off and were removed.
    pub removed: u8,
    /// Touchdowns skipped because `inekf.max_feet` feet were in contact.
    pub skipped: u8,
    /// Feet in contact newly detected slipping (see `slip`).
    pub slipped: u8,
}

/// The filter's estimate as the odometry message carries it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryEstimate {
    /// Time of the IMU sample the state is at, s.
    pub t: f64,
    /// Orientation, unit quaternion `[w, x, y, z]`, `w >= 0`.
    pub orientation: [f64; 4],
    /// Velocity, world (odometry) frame, m/s.
    pub velocity: [f64; 3],
    /// Position, world (odometry) frame, m.
    pub position: [f64; 3],
    /// Planar pose: `x`, `y` of the position and the yaw (z-y-x Euler angle).
    pub planar: Pose,
    /// Covariance of `(x, y, yaw)`, row major (see [`Inekf::planar_covariance`]).
    pub planar_cov: [f64; 9],
    /// The body tilts beyond `inekf.fall_tilt`.
    pub fallen: bool,
}

impl OdometryEstimate {
    /// Fills an odometry message's content (not its header).
    pub fn fill_message(&self, msg: &mut shared_types::Odometry) {
        use shared_types::odometry_status;
        msg.orientation = self.orientation;
        msg.velocity = self.velocity;
        msg.position = self.position;
        msg.planar = shared_types::Pose2d {
            x: self.planar.x,
            y: self.planar.y,
            theta: self.planar.theta,
        };
        msg.planar_cov = self.planar_cov;
        msg.status = odometry_status::VALID
            | if self.fallen {
                odometry_status::FALLEN
            } else {
                0
            };
    }
}
