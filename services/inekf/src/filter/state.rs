//! Storage and readout: the state, the covariance's block layout, the
//! contact slots, reset, and what the filter reports.

use super::config::NoiseModel;
use super::{
    BIAS_A, BIAS_G, BLOCKS, CAPACITY, Covariance, DIM, FootMeasurement, ImuHold, OdometryEstimate,
    PHI, POS, VEL, foot_block,
};
use crate::reject::{RejectCounters, RejectReason};
use crate::so3::{renormalize, skew};
use claploc_geometry::Pose;
use nalgebra::{Cholesky, Matrix3, Rotation3, UnitQuaternion, Vector3};
use rt_config::{InekfConfig, Valid};

/// The contact-aided right-invariant EKF (see the module docs).
#[derive(Clone)]
pub struct Inekf {
    /// Variances and guards, from the config.
    pub(super) noise: NoiseModel,
    pub(super) hold: ImuHold,

    // The state.
    pub(super) rotation: Matrix3<f64>,
    pub(super) velocity: Vector3<f64>,
    pub(super) position: Vector3<f64>,
    pub(super) contacts: [Vector3<f64>; CAPACITY],
    /// Foot id held by each slot.
    pub(super) slot_foot: [Option<u8>; CAPACITY],
    pub(super) gyro_bias: Vector3<f64>,
    pub(super) accel_bias: Vector3<f64>,
    /// Slip detector per slot (`slip`): averaged innovation, its statistic,
    /// and whether the foot was found slipping in this stance.
    pub(super) slip_mean: [Vector3<f64>; CAPACITY],
    pub(super) slip_statistic: [f64; CAPACITY],
    pub(super) slipping: [bool; CAPACITY],
    /// Boxed with `scratch` so that committing a step swaps two pointers,
    /// not two 5.8 kB matrices.
    pub(super) cov: Box<Covariance>,

    // Time keeping.
    pub(super) time: f64,
    pub(super) anchor: Option<(f64, [f64; 3], [f64; 3])>,
    /// The first IMU sample's time since the filter was made or reset (the
    /// gyro's warm-up counts from it).
    pub(super) started: Option<f64>,
    pub(super) last_kinematics: Option<f64>,
    pub(super) counters: RejectCounters,

    /// Preallocated: a step computes its covariance here and, when it is
    /// finite, swaps it with `cov`.
    pub(super) scratch: Box<Covariance>,
}

/// `m[3i.., 3j..]` as a 3x3 block.
#[inline]
pub(super) fn block(m: &Covariance, i: usize, j: usize) -> Matrix3<f64> {
    m.fixed_view::<3, 3>(3 * i, 3 * j).into_owned()
}

#[inline]
pub(super) fn set_block(m: &mut Covariance, i: usize, j: usize, b: &Matrix3<f64>) {
    m.fixed_view_mut::<3, 3>(3 * i, 3 * j).copy_from(b);
}

#[inline]
pub(super) fn add_block(m: &mut Covariance, i: usize, j: usize, b: &Matrix3<f64>) {
    let mut v = m.fixed_view_mut::<3, 3>(3 * i, 3 * j);
    v += b;
}

/// Every entry is finite. `x * 0` is zero for a finite `x` and NaN
/// otherwise, and a NaN survives the sum: a branch-free pass in independent
/// lanes that vectorises (an early-exit `all` over the entries does not).
#[inline]
pub(super) fn all_finite(m: &Covariance) -> bool {
    let s = m.as_slice();
    let mut acc = [0.0f64; 8];
    let chunks = s.chunks_exact(acc.len());
    let tail = chunks.remainder().iter().fold(0.0, |a, x| a + x * 0.0);
    for c in chunks {
        for (a, x) in acc.iter_mut().zip(c) {
            *a += x * 0.0;
        }
    }
    acc.iter().sum::<f64>() + tail == 0.0
}

/// Active block indices in storage order.
#[derive(Clone, Copy)]
pub(super) struct Active {
    pub(super) idx: [usize; BLOCKS],
    pub(super) len: usize,
}

impl Active {
    pub(super) fn as_slice(&self) -> &[usize] {
        &self.idx[..self.len]
    }

    /// The scalar indices of the active blocks, ascending: the first
    /// `3 * len` entries.
    pub(super) fn rows(&self) -> [usize; DIM] {
        let mut rows = [0usize; DIM];
        for (n, &b) in self.as_slice().iter().enumerate() {
            for k in 0..3 {
                rows[3 * n + k] = 3 * b + k;
            }
        }
        rows
    }
}

impl Inekf {
    /// A filter at the identity pose, at rest, with the configured initial
    /// covariance. The section's bounds are checked by [`Valid::new`].
    pub fn new(cfg: &Valid<InekfConfig>, hold: ImuHold) -> Self {
        let mut f = Self {
            noise: NoiseModel::new(cfg),
            hold,
            rotation: Matrix3::identity(),
            velocity: Vector3::zeros(),
            position: Vector3::zeros(),
            contacts: [Vector3::zeros(); CAPACITY],
            slot_foot: [None; CAPACITY],
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
            slip_mean: [Vector3::zeros(); CAPACITY],
            slip_statistic: [0.0; CAPACITY],
            slipping: [false; CAPACITY],
            cov: Box::new(Covariance::zeros()),
            time: 0.0,
            anchor: None,
            started: None,
            last_kinematics: None,
            counters: RejectCounters::default(),
            scratch: Box::new(Covariance::zeros()),
        };
        f.reset(&Pose::IDENTITY);
        f
    }

    /// Restarts the filter level and at rest at a planar pose (`z = 0`), with
    /// the initial covariance, no contacts, zero biases and no IMU anchor.
    /// The rejection counters are kept.
    pub fn reset(&mut self, pose: &Pose) {
        let (s, c) = pose.theta.sin_cos();
        self.rotation = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        self.velocity = Vector3::zeros();
        self.position = Vector3::new(pose.x, pose.y, 0.0);
        self.contacts = [Vector3::zeros(); CAPACITY];
        self.slot_foot = [None; CAPACITY];
        for slot in 0..CAPACITY {
            self.clear_slip(slot);
        }
        self.gyro_bias = Vector3::zeros();
        self.accel_bias = Vector3::zeros();
        self.cov.fill(0.0);
        let diag = [
            (PHI, self.noise.initial_var[0]),
            (VEL, self.noise.initial_var[1]),
            (POS, self.noise.initial_var[2]),
            (BIAS_G, self.noise.initial_var[3]),
            (BIAS_A, self.noise.initial_var[4]),
        ];
        for (b, var) in diag {
            set_block(&mut self.cov, b, b, &(Matrix3::identity() * var));
        }
        self.anchor = None;
        self.started = None;
        self.last_kinematics = None;
    }

    /// Restarts the filter at a known full state (body to world rotation,
    /// velocity and position in the world frame), otherwise as
    /// [`Inekf::reset`]. The rotation is re-orthonormalised; a non-finite
    /// value is refused ([`RejectReason::NonFiniteResult`]) and nothing changes.
    pub fn reset_state(
        &mut self,
        rotation: &Matrix3<f64>,
        velocity: &Vector3<f64>,
        position: &Vector3<f64>,
    ) -> Result<(), RejectReason> {
        if !rotation
            .iter()
            .chain(velocity)
            .chain(position)
            .all(|x| x.is_finite())
        {
            return self.reject(RejectReason::NonFiniteResult);
        }
        self.reset(&Pose::IDENTITY);
        self.rotation = renormalize(&renormalize(rotation));
        self.velocity = *velocity;
        self.position = *position;
        Ok(())
    }

    pub(super) fn reject<T>(&mut self, reason: RejectReason) -> Result<T, RejectReason> {
        self.counters.count(reason);
        Err(reason)
    }

    pub(super) fn variance_of(&self, f: &FootMeasurement) -> Vector3<f64> {
        match f.cov {
            Some(c) => Vector3::from(c),
            None => Vector3::repeat(self.noise.kinematics_var),
        }
    }

    pub(super) fn slot_of(&self, id: u8) -> Option<usize> {
        self.slot_foot.iter().position(|s| *s == Some(id))
    }

    pub(super) fn free_slot(&self) -> Option<usize> {
        self.slot_foot[..self.noise.max_feet]
            .iter()
            .position(Option::is_none)
    }

    pub(super) fn active(&self) -> Active {
        let mut a = Active {
            idx: [0; BLOCKS],
            len: 0,
        };
        let mut push = |b: usize| {
            a.idx[a.len] = b;
            a.len += 1;
        };
        push(PHI);
        push(VEL);
        push(POS);
        for (slot, id) in self.slot_foot.iter().enumerate() {
            if id.is_some() {
                push(foot_block(slot));
            }
        }
        push(BIAS_G);
        push(BIAS_A);
        a
    }

    /// Adds foot `id` in `slot` at `d = p + R pos` with the covariance
    /// augmentation of the right-invariant error: `xi_d = xi_p - R n`, so the
    /// new rows and columns copy those of `p` and `P_dd = P_pp + R diag(var) R^T`.
    pub(super) fn add_contact(
        &mut self,
        slot: usize,
        id: u8,
        pos: &Vector3<f64>,
        var: &Vector3<f64>,
    ) {
        let r = self.rotation;
        self.contacts[slot] = self.position + r * pos;
        self.slot_foot[slot] = Some(id);
        self.clear_slip(slot);
        let fb = foot_block(slot);
        let active = self.active();
        for &b in active.as_slice() {
            if b == fb {
                continue;
            }
            let pb = block(&self.cov, POS, b);
            set_block(&mut self.cov, fb, b, &pb);
            set_block(&mut self.cov, b, fb, &pb.transpose());
        }
        let dd = block(&self.cov, POS, POS) + r * Matrix3::from_diagonal(var) * r.transpose();
        set_block(&mut self.cov, fb, fb, &((dd + dd.transpose()) * 0.5));
    }

    /// Removes the foot in `slot`: marginalises its contact point (drops its
    /// rows and columns).
    pub(super) fn remove_contact(&mut self, slot: usize) {
        let fb = foot_block(slot);
        self.cov.fixed_rows_mut::<3>(3 * fb).fill(0.0);
        self.cov.fixed_columns_mut::<3>(3 * fb).fill(0.0);
        self.slot_foot[slot] = None;
        self.contacts[slot] = Vector3::zeros();
        self.clear_slip(slot);
    }

    pub(super) fn debug_check(&self) {
        debug_assert!(
            self.check_covariance().is_ok(),
            "InEKF covariance invariant broken: {:?}",
            self.check_covariance()
        );
    }

    // -------------------------------------------------------------- readout

    /// Checks that the covariance is finite, exactly symmetric, zero outside
    /// the active blocks and positive semi-definite: the active block plus
    /// `1e-9 * (max diagonal + 1e-12)` on its diagonal has a Cholesky factor.
    /// The filter keeps this after every step (checked in debug builds).
    pub fn check_covariance(&self) -> Result<(), String> {
        let active = self.active();
        let mut is_active = [false; BLOCKS];
        for &b in active.as_slice() {
            is_active[b] = true;
        }
        let mut max_diag: f64 = 0.0;
        for i in 0..DIM {
            for j in 0..DIM {
                let x = self.cov[(i, j)];
                if !x.is_finite() {
                    return Err(format!("entry ({i}, {j}) is {x}"));
                }
                if x != self.cov[(j, i)] {
                    return Err(format!("not symmetric at ({i}, {j})"));
                }
                if x != 0.0 && !(is_active[i / 3] && is_active[j / 3]) {
                    return Err(format!("inactive entry ({i}, {j}) is {x}"));
                }
            }
            max_diag = max_diag.max(self.cov[(i, i)]);
        }
        let mut m = *self.cov;
        let eps = 1e-9 * (max_diag + 1e-12);
        for i in 0..DIM {
            m[(i, i)] += if is_active[i / 3] { eps } else { 1.0 };
        }
        if Cholesky::new(m).is_none() {
            return Err("not positive semi-definite".into());
        }
        Ok(())
    }

    /// Time of the state (the last accepted IMU sample's), s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Orientation, body to world.
    pub fn rotation(&self) -> &Matrix3<f64> {
        &self.rotation
    }

    /// Velocity, world frame, m/s.
    pub fn velocity(&self) -> &Vector3<f64> {
        &self.velocity
    }

    /// Position, world frame, m.
    pub fn position(&self) -> &Vector3<f64> {
        &self.position
    }

    /// Gyroscope bias estimate, rad/s.
    pub fn gyro_bias(&self) -> &Vector3<f64> {
        &self.gyro_bias
    }

    /// Accelerometer bias estimate, m/s^2.
    pub fn accel_bias(&self) -> &Vector3<f64> {
        &self.accel_bias
    }

    /// The contact point of foot `id` in the world frame, when in contact.
    pub fn contact(&self, id: u8) -> Option<Vector3<f64>> {
        self.slot_of(id).map(|s| self.contacts[s])
    }

    /// Number of feet in the state.
    pub fn contact_count(&self) -> usize {
        self.slot_foot.iter().filter(|s| s.is_some()).count()
    }

    /// The full stored covariance (module docs: slot layout, inactive slots zero).
    pub fn covariance(&self) -> &Covariance {
        &self.cov
    }

    /// Block indices taking part in the state, in storage order.
    pub fn active_blocks(&self) -> ([usize; BLOCKS], usize) {
        let a = self.active();
        (a.idx, a.len)
    }

    /// Rejections so far, by reason.
    pub fn counters(&self) -> &RejectCounters {
        &self.counters
    }

    /// Orientation as a unit quaternion `[w, x, y, z]` with `w >= 0`.
    pub fn quaternion(&self) -> [f64; 4] {
        let q =
            UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(self.rotation));
        let s = if q.w < 0.0 { -1.0 } else { 1.0 };
        [s * q.w, s * q.i, s * q.j, s * q.k]
    }

    /// Yaw (z-y-x Euler angle), rad in (-pi, pi].
    pub fn yaw(&self) -> f64 {
        self.rotation[(1, 0)].atan2(self.rotation[(0, 0)])
    }

    /// Tilt of the body z axis from the world vertical, rad.
    pub fn tilt(&self) -> f64 {
        self.rotation[(2, 2)].clamp(-1.0, 1.0).acos()
    }

    /// The body tilts beyond `inekf.fall_tilt`.
    pub fn fallen(&self) -> bool {
        self.rotation[(2, 2)] < self.noise.cos_fall_tilt
    }

    /// Covariance of the planar pose `(x, y, yaw)`, row major.
    ///
    /// First order in the right-invariant error: `p = p_hat - [p_hat]x phi +
    /// xi_p`, and for the z-y-x Euler yaw `psi` under `R = Exp(phi) R_hat`,
    /// `d psi = phi_z + tan(pitch) (cos(psi) phi_x + sin(psi) phi_y)` (the
    /// inverse of the Euler-rate relation; `tan(pitch)` is clamped where the
    /// body is near vertical). So `J = [[-[p]x rows x, y ; yaw row], [I rows x,
    /// y ; 0]]` on `(phi, p)` and the result is `J P_(phi,p) J^T`.
    pub fn planar_covariance(&self) -> [f64; 9] {
        let r = &self.rotation;
        let yaw = self.yaw();
        let cos_pitch = (r[(0, 0)].powi(2) + r[(1, 0)].powi(2)).sqrt().max(1e-3);
        let tan_pitch = -r[(2, 0)] / cos_pitch;
        let px = skew(&self.position);
        let mut j_phi = Matrix3::zeros();
        let mut j_pos = Matrix3::zeros();
        for row in 0..2 {
            for c in 0..3 {
                j_phi[(row, c)] = -px[(row, c)];
            }
            j_pos[(row, row)] = 1.0;
        }
        j_phi[(2, 0)] = tan_pitch * yaw.cos();
        j_phi[(2, 1)] = tan_pitch * yaw.sin();
        j_phi[(2, 2)] = 1.0;
        let c = &self.cov;
        let m = j_phi * block(c, PHI, PHI) * j_phi.transpose()
            + j_phi * block(c, PHI, POS) * j_pos.transpose()
            + j_pos * block(c, POS, PHI) * j_phi.transpose()
            + j_pos * block(c, POS, POS) * j_pos.transpose();
        let m = (m + m.transpose()) * 0.5;
        let mut out = [0.0; 9];
        for i in 0..3 {
            for k in 0..3 {
                out[3 * i + k] = m[(i, k)];
            }
        }
        out
    }

    /// The estimate for the odometry message.
    pub fn odometry(&self) -> OdometryEstimate {
        OdometryEstimate {
            t: self.time,
            orientation: self.quaternion(),
            velocity: self.velocity.into(),
            position: self.position.into(),
            planar: Pose::new(self.position.x, self.position.y, self.yaw()),
            planar_cov: self.planar_covariance(),
            fallen: self.fallen(),
        }
    }
}
