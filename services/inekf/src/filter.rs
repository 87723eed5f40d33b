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
//!   reference implementation does).
//! * [`Inekf::kinematics`]: for every foot of the message, in the reference
//!   implementation's order: feet in contact that are in the state correct it
//!   (one stacked right-invariant update), then lifted feet are removed, then
//!   new contacts are added at `p + R * pos`.

use crate::reject::{RejectCounters, RejectReason};
use crate::so3::{gamma1, gammas, renormalize, skew};
use claploc_geometry::Pose;
use nalgebra::{Cholesky, Matrix3, Rotation3, SMatrix, UnitQuaternion, Vector3};
use rt_config::{ConfigError, InekfConfig};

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

const MEAS: usize = 3 * CAPACITY;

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

/// The contact-aided right-invariant EKF (see the module docs).
#[derive(Clone)]
pub struct Inekf {
    // Noise model (variances), from the config.
    gyro_var: f64,
    accel_var: f64,
    gyro_bias_var: f64,
    accel_bias_var: f64,
    contact_var: f64,
    kinematics_var: f64,
    initial_var: [f64; 5],
    max_dt: f64,
    max_feet: usize,
    cos_fall_tilt: f64,
    hold: ImuHold,

    // The state.
    rotation: Matrix3<f64>,
    velocity: Vector3<f64>,
    position: Vector3<f64>,
    contacts: [Vector3<f64>; CAPACITY],
    /// Foot id held by each slot.
    slot_foot: [Option<u8>; CAPACITY],
    gyro_bias: Vector3<f64>,
    accel_bias: Vector3<f64>,
    /// Boxed with `scratch` so that committing a step swaps two pointers,
    /// not two 5.8 kB matrices.
    cov: Box<Covariance>,

    // Time keeping.
    time: f64,
    anchor: Option<(f64, [f64; 3], [f64; 3])>,
    last_kinematics: Option<f64>,
    counters: RejectCounters,

    /// Preallocated: a step computes its covariance here and, when it is
    /// finite, swaps it with `cov`.
    scratch: Box<Covariance>,
}

/// `m[3i.., 3j..]` as a 3x3 block.
#[inline]
fn block(m: &Covariance, i: usize, j: usize) -> Matrix3<f64> {
    m.fixed_view::<3, 3>(3 * i, 3 * j).into_owned()
}

#[inline]
fn set_block(m: &mut Covariance, i: usize, j: usize, b: &Matrix3<f64>) {
    m.fixed_view_mut::<3, 3>(3 * i, 3 * j).copy_from(b);
}

#[inline]
fn add_block(m: &mut Covariance, i: usize, j: usize, b: &Matrix3<f64>) {
    let mut v = m.fixed_view_mut::<3, 3>(3 * i, 3 * j);
    v += b;
}

/// Every entry is finite. `x * 0` is zero for a finite `x` and NaN
/// otherwise, and a NaN survives the sum: a branch-free pass in independent
/// lanes that vectorises (an early-exit `all` over the entries does not).
#[inline]
fn all_finite(m: &Covariance) -> bool {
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
struct Active {
    idx: [usize; BLOCKS],
    len: usize,
}

impl Active {
    fn as_slice(&self) -> &[usize] {
        &self.idx[..self.len]
    }
}

/// A non-identity block of the transition `Phi = I + E`, kept in the form
/// whose products are cheapest (a third of the blocks are a scaled identity
/// or a cross-product matrix).
#[derive(Debug, Clone, Copy)]
enum Block {
    /// `s I`.
    Scaled(f64),
    /// `[u]x`, the cross-product matrix of `u`.
    Cross(Vector3<f64>),
    /// Any block.
    Dense(Matrix3<f64>),
}

impl Block {
    /// The block as a matrix.
    #[cfg(test)]
    fn matrix(&self) -> Matrix3<f64> {
        match self {
            Block::Scaled(s) => Matrix3::identity() * *s,
            Block::Cross(u) => skew(u),
            Block::Dense(e) => *e,
        }
    }

    /// `self * m`.
    #[inline]
    fn times(&self, m: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            Block::Scaled(s) => m * *s,
            // Column k of [u]x m is u x m_k.
            Block::Cross(u) => Matrix3::from_columns(&[
                u.cross(&m.column(0)),
                u.cross(&m.column(1)),
                u.cross(&m.column(2)),
            ]),
            Block::Dense(e) => e * m,
        }
    }

    /// `m * self^T`.
    #[inline]
    fn times_transposed_by(&self, m: &Matrix3<f64>) -> Matrix3<f64> {
        match self {
            Block::Scaled(s) => m * *s,
            // Row k of m [u]x^T is (u x m_k)^T, m_k row k of m as a column.
            Block::Cross(u) => Matrix3::from_rows(&[
                u.cross(&m.row(0).transpose()).transpose(),
                u.cross(&m.row(1).transpose()).transpose(),
                u.cross(&m.row(2).transpose()).transpose(),
            ]),
            Block::Dense(e) => m * e.transpose(),
        }
    }
}

/// The entries `(row, col, E[row, col])` of one step's transition, in the
/// order of [`Inekf::transition`].
type Transition = [(usize, usize, Block); 8 + CAPACITY];

/// 4-point Gauss-Legendre nodes and weights on [-1, 1].
const GAUSS4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
    (-0.339_981_043_584_856_26, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_26, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
];

fn check_config(cfg: &InekfConfig) -> Result<(), ConfigError> {
    let non_negative = [
        ("inekf.gyro_noise", cfg.gyro_noise),
        ("inekf.accel_noise", cfg.accel_noise),
        ("inekf.gyro_bias_walk", cfg.gyro_bias_walk),
        ("inekf.accel_bias_walk", cfg.accel_bias_walk),
        ("inekf.contact_noise", cfg.contact_noise),
        ("inekf.initial_gyro_bias_std", cfg.initial_gyro_bias_std),
        ("inekf.initial_accel_bias_std", cfg.initial_accel_bias_std),
        ("inekf.fall_tilt", cfg.fall_tilt),
    ];
    for (key, v) in non_negative {
        if !(v.is_finite() && v >= 0.0) {
            return Err(ConfigError::key(
                key,
                format!("must be a finite non-negative number (got {v})"),
            ));
        }
    }
    let positive = [
        ("inekf.kinematics_std", cfg.kinematics_std),
        ("inekf.initial_orientation_std", cfg.initial_orientation_std),
        ("inekf.initial_velocity_std", cfg.initial_velocity_std),
        ("inekf.initial_position_std", cfg.initial_position_std),
        ("inekf.max_dt_s", cfg.max_dt_s),
    ];
    for (key, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return Err(ConfigError::key(
                key,
                format!("must be a finite positive number (got {v})"),
            ));
        }
    }
    if !(1..=CAPACITY).contains(&cfg.max_feet) {
        return Err(ConfigError::key(
            "inekf.max_feet",
            format!("must be within [1, {CAPACITY}] (got {})", cfg.max_feet),
        ));
    }
    Ok(())
}

impl Inekf {
    /// A filter at the identity pose, at rest, with the configured initial
    /// covariance. Errors name the config key of a value the filter cannot use.
    pub fn new(cfg: &InekfConfig, hold: ImuHold) -> Result<Self, ConfigError> {
        check_config(cfg)?;
        let sq = |x: f64| x * x;
        let mut f = Self {
            gyro_var: sq(cfg.gyro_noise),
            accel_var: sq(cfg.accel_noise),
            gyro_bias_var: sq(cfg.gyro_bias_walk),
            accel_bias_var: sq(cfg.accel_bias_walk),
            contact_var: sq(cfg.contact_noise),
            kinematics_var: sq(cfg.kinematics_std),
            initial_var: [
                sq(cfg.initial_orientation_std),
                sq(cfg.initial_velocity_std),
                sq(cfg.initial_position_std),
                sq(cfg.initial_gyro_bias_std),
                sq(cfg.initial_accel_bias_std),
            ],
            max_dt: cfg.max_dt_s,
            max_feet: cfg.max_feet,
            cos_fall_tilt: cfg.fall_tilt.cos(),
            hold,
            rotation: Matrix3::identity(),
            velocity: Vector3::zeros(),
            position: Vector3::zeros(),
            contacts: [Vector3::zeros(); CAPACITY],
            slot_foot: [None; CAPACITY],
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
            cov: Box::new(Covariance::zeros()),
            time: 0.0,
            anchor: None,
            last_kinematics: None,
            counters: RejectCounters::default(),
            scratch: Box::new(Covariance::zeros()),
        };
        f.reset(&Pose::IDENTITY);
        Ok(f)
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
        self.gyro_bias = Vector3::zeros();
        self.accel_bias = Vector3::zeros();
        self.cov.fill(0.0);
        let diag = [
            (PHI, self.initial_var[0]),
            (VEL, self.initial_var[1]),
            (POS, self.initial_var[2]),
            (BIAS_G, self.initial_var[3]),
            (BIAS_A, self.initial_var[4]),
        ];
        for (b, var) in diag {
            set_block(&mut self.cov, b, b, &(Matrix3::identity() * var));
        }
        self.anchor = None;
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

    // ----------------------------------------------------------------- steps

    /// One IMU sample at time `t`, s: gyro (rad/s) and specific force
    /// (m/s^2), body frame.
    ///
    /// The first sample anchors the integration. Each later one propagates
    /// the state over `dt = t - t_prev` with the held sample ([`ImuHold`]).
    /// Rejected (and counted): non-finite values, `dt < 0` (out of order),
    /// `dt <= 1e-6` (duplicate): the sample is ignored; `dt > max_dt_s` (gap):
    /// not integrated, but the integration restarts at this sample (the state
    /// keeps its value, nothing is extrapolated over the gap).
    pub fn imu(
        &mut self,
        t: f64,
        gyro: [f64; 3],
        accel: [f64; 3],
    ) -> Result<ImuStep, RejectReason> {
        let finite = t.is_finite() && gyro.iter().chain(&accel).all(|x| x.is_finite());
        if !finite {
            return self.reject(RejectReason::ImuNonFinite);
        }
        let Some((t_prev, gyro_prev, accel_prev)) = self.anchor else {
            self.anchor = Some((t, gyro, accel));
            self.time = t;
            return Ok(ImuStep::Anchored);
        };
        let dt = t - t_prev;
        if dt < 0.0 {
            return self.reject(RejectReason::ImuOutOfOrder);
        }
        if dt <= MIN_DT {
            return self.reject(RejectReason::ImuDuplicate);
        }
        if dt > self.max_dt {
            self.anchor = Some((t, gyro, accel));
            self.time = t;
            return self.reject(RejectReason::ImuGap);
        }
        let (w, a) = match self.hold {
            ImuHold::Previous => (gyro_prev, accel_prev),
            ImuHold::Current => (gyro, accel),
        };
        self.propagate(&w, &a, dt)?;
        self.anchor = Some((t, gyro, accel));
        self.time = t;
        Ok(ImuStep::Propagated)
    }

    /// One kinematics message at time `t`, s (see the module docs for the
    /// order of corrections, removals and additions). The whole message is
    /// rejected (counted, state unchanged) for non-finite values, a repeated
    /// foot id, a negative variance, more feet than the message capacity, a
    /// time not after the previous message's, or a failed correction.
    /// Touchdowns beyond `inekf.max_feet` are skipped and counted, the rest of
    /// the message is used.
    ///
    /// The correction applies to the state at its current time (the last IMU
    /// sample's): feed the IMU sample of the same instant first.
    pub fn kinematics(
        &mut self,
        t: f64,
        feet: &[FootMeasurement],
    ) -> Result<KinematicsStep, RejectReason> {
        if let Err(r) = self.validate_kinematics(t, feet) {
            return self.reject(r);
        }
        // Feet to correct with: in contact and already in the state.
        let mut meas_slot = [0usize; CAPACITY];
        let mut meas_pos = [Vector3::zeros(); CAPACITY];
        let mut meas_var = [Vector3::zeros(); CAPACITY];
        let mut m = 0;
        for f in feet.iter().filter(|f| f.contact) {
            if let Some(slot) = self.slot_of(f.id) {
                meas_slot[m] = slot;
                meas_pos[m] = Vector3::from(f.pos);
                meas_var[m] = self.variance_of(f);
                m += 1;
            }
        }
        let mut step = KinematicsStep::default();
        if m > 0 {
            // `correct` counts its own rejections.
            self.correct(&meas_slot[..m], &meas_pos[..m], &meas_var[..m])?;
            step.corrected = m as u8;
        }
        for f in feet.iter().filter(|f| !f.contact) {
            if let Some(slot) = self.slot_of(f.id) {
                self.remove_contact(slot);
                step.removed += 1;
            }
        }
        for f in feet.iter().filter(|f| f.contact) {
            if self.slot_of(f.id).is_some() {
                continue;
            }
            match self.free_slot() {
                Some(slot) => {
                    let var = self.variance_of(f);
                    self.add_contact(slot, f.id, &Vector3::from(f.pos), &var);
                    step.added += 1;
                }
                None => {
                    self.counters.count(RejectReason::TooManyFeet);
                    step.skipped += 1;
                }
            }
        }
        self.last_kinematics = Some(t);
        self.debug_check();
        Ok(step)
    }

    fn validate_kinematics(&self, t: f64, feet: &[FootMeasurement]) -> Result<(), RejectReason> {
        if !t.is_finite() {
            return Err(RejectReason::KinematicsNonFinite);
        }
        if feet.len() > CAPACITY {
            return Err(RejectReason::TooManyFeet);
        }
        for (i, f) in feet.iter().enumerate() {
            let cov = f.cov.unwrap_or([0.0; 3]);
            if !f.pos.iter().chain(&cov).all(|x| x.is_finite()) {
                return Err(RejectReason::KinematicsNonFinite);
            }
            if cov.iter().any(|&x| x < 0.0) {
                return Err(RejectReason::FootCovarianceNegative);
            }
            if feet[..i].iter().any(|g| g.id == f.id) {
                return Err(RejectReason::FootIdDuplicate);
            }
        }
        if self.last_kinematics.is_some_and(|last| t <= last) {
            return Err(RejectReason::KinematicsOutOfOrder);
        }
        Ok(())
    }

    fn reject<T>(&mut self, reason: RejectReason) -> Result<T, RejectReason> {
        self.counters.count(reason);
        Err(reason)
    }

    fn variance_of(&self, f: &FootMeasurement) -> Vector3<f64> {
        match f.cov {
            Some(c) => Vector3::from(c),
            None => Vector3::repeat(self.kinematics_var),
        }
    }

    fn slot_of(&self, id: u8) -> Option<usize> {
        self.slot_foot.iter().position(|s| *s == Some(id))
    }

    fn free_slot(&self) -> Option<usize> {
        self.slot_foot[..self.max_feet]
            .iter()
            .position(Option::is_none)
    }

    fn active(&self) -> Active {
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

    // ----------------------------------------------------------- propagation

    /// Propagates the state over `dt` s with one IMU measurement held
    /// constant (no time guard: [`Inekf::imu`] is the guarded entry).
    ///
    /// Mean (paper eq. for the discrete IMU dynamics, exact for a constant
    /// measurement): with `w = gyro - b_g`, `a = accel - b_a`, `phi = w dt`,
    /// `R' = R Gamma_0(phi)`, `v' = v + (R Gamma_1(phi) a + g) dt`,
    /// `p' = p + v dt + (R Gamma_2(phi) a + g/2) dt^2`; contacts and biases
    /// constant. Covariance: `P' = Phi (P + Ad Qc Ad^T dt) Phi^T` with the
    /// state transition `Phi` of the right-invariant error (its blocks are
    /// documented in the source, `transition`) and `Ad` the adjoint of the group part at the
    /// start of the step, as the reference implementation discretises.
    /// Errors (state unchanged): [`RejectReason::ImuNonFinite`],
    /// [`RejectReason::InvalidInterval`], [`RejectReason::NonFiniteResult`].
    pub fn propagate(
        &mut self,
        gyro: &[f64; 3],
        accel: &[f64; 3],
        dt: f64,
    ) -> Result<(), RejectReason> {
        if !gyro.iter().chain(accel).all(|x| x.is_finite()) {
            return self.reject(RejectReason::ImuNonFinite);
        }
        if !(dt.is_finite() && dt > 0.0) {
            return self.reject(RejectReason::InvalidInterval);
        }
        let g = Vector3::from(GRAVITY);
        let w = Vector3::from(*gyro) - self.gyro_bias;
        let a = Vector3::from(*accel) - self.accel_bias;
        let (g0, g1, g2) = gammas(&(w * dt));
        let r = self.rotation;
        let rotation = renormalize(&(r * g0));
        let velocity = self.velocity + (r * g1 * a + g) * dt;
        let position = self.position + self.velocity * dt + (r * g2 * a + g * 0.5) * (dt * dt);
        if !(rotation.iter().chain(&velocity).chain(&position)).all(|x| x.is_finite()) {
            return self.reject(RejectReason::NonFiniteResult);
        }
        let active = self.active();
        self.propagate_covariance(&active, &w, &a, dt, &g1, &g2);
        if !all_finite(&self.scratch) {
            return self.reject(RejectReason::NonFiniteResult);
        }
        std::mem::swap(&mut self.cov, &mut self.scratch);
        self.rotation = rotation;
        self.velocity = velocity;
        self.position = position;
        self.debug_check();
        Ok(())
    }

    /// The non-identity 3x3 blocks `(row, col, E)` of `Phi = I + E` for one
    /// step, evaluated at the state before the step. With `R G1 dt` the
    /// integral of the rotation over the step:
    ///
    /// * `Phi[v, phi] = [g]x dt`, `Phi[p, phi] = [g]x dt^2/2`, `Phi[p, v] = I dt`
    ///   (the constant right-invariant dynamics, exact);
    /// * bias columns, `-int_0^dt exp(A (dt - s)) Ad_{X(s)} B ds`, exact for
    ///   the phi, foot and accelerometer parts, and for `v`, `p` against the
    ///   gyro bias the closed part plus the residual integrals `J_v`, `J_p`
    ///   taken with 4-point Gauss-Legendre quadrature (error of order
    ///   `|w dt|^8`; the reference implementation's closed forms cancel
    ///   catastrophically for small `|w|`).
    fn transition(
        &self,
        w: &Vector3<f64>,
        a: &Vector3<f64>,
        dt: f64,
        g1: &Matrix3<f64>,
        g2: &Matrix3<f64>,
        out: &mut Transition,
    ) -> usize {
        let g = Vector3::from(GRAVITY);
        let r = self.rotation;
        let (v, p) = (self.velocity, self.position);
        let rg1dt = r * g1 * dt;
        let rg2dt2 = r * g2 * (dt * dt);
        // Residual integrals of the gyro-bias columns.
        let mut jv = Matrix3::zeros();
        let mut jp = Matrix3::zeros();
        for (x, wt) in GAUSS4 {
            let s = 0.5 * dt * (1.0 + x);
            let (e0, e1, e2) = gammas(&(w * s));
            let u_v = e1 * a * s;
            let u_p = (e1 * ((dt - s) * s) + e2 * (s * s)) * a;
            let h = 0.5 * dt * wt;
            jv += skew(&u_v) * e0 * h;
            jp += skew(&u_p) * e0 * h;
        }
        let mut n = 0;
        let mut put = |row: usize, col: usize, e: Block| {
            out[n] = (row, col, e);
            n += 1;
        };
        // Order matters for the in-place products: every row (column) is
        // updated before any row (column) it reads is: p reads phi, v and the
        // biases; v reads phi and the biases; phi and the feet read b_g; the
        // bias rows never change.
        put(POS, PHI, Block::Cross(g * (0.5 * dt * dt)));
        put(POS, VEL, Block::Scaled(dt));
        put(
            POS,
            BIAS_G,
            Block::Dense(-skew(&(p + v * dt + g * (0.5 * dt * dt))) * rg1dt - r * jp),
        );
        put(POS, BIAS_A, Block::Dense(-rg2dt2));
        put(VEL, PHI, Block::Cross(g * dt));
        put(
            VEL,
            BIAS_G,
            Block::Dense(-skew(&(v + g * dt)) * rg1dt - r * jv),
        );
        put(VEL, BIAS_A, Block::Dense(-rg1dt));
        put(PHI, BIAS_G, Block::Dense(-rg1dt));
        for (slot, id) in self.slot_foot.iter().enumerate() {
            if id.is_some() {
                put(
                    foot_block(slot),
                    BIAS_G,
                    Block::Dense(-skew(&self.contacts[slot]) * rg1dt),
                );
            }
        }
        n
    }

    /// Writes the propagated covariance `Phi (P + Ad Qc Ad^T dt) Phi^T` into
    /// `scratch`, in place there.
    fn propagate_covariance(
        &mut self,
        active: &Active,
        w: &Vector3<f64>,
        a: &Vector3<f64>,
        dt: f64,
        g1: &Matrix3<f64>,
        g2: &Matrix3<f64>,
    ) {
        let mut e: Transition = [(0, 0, Block::Scaled(0.0)); 8 + CAPACITY];
        let ne = self.transition(w, a, dt, g1, g2, &mut e);
        let e = &e[..ne];
        let act = active.as_slice();
        // P + Ad Qc Ad^T dt. Ad's first block column is (R, [v]x R, [p]x R,
        // [d]x R, ...) = L_b R with L_phi = I and L_b = [x_b]x (x_b the
        // block's vector); its diagonal blocks are R. The gyro noise couples
        // blocks i and j through L_i R R^T L_j^T = L_i L_j^T, with [x]x [y]x^T
        // = (x . y) I - y x^T for two cross-product matrices; the isotropic
        // noises give R (q I) R^T = q I on the diagonal.
        let vector_of = |b: usize| -> Vector3<f64> {
            match b {
                VEL => self.velocity,
                POS => self.position,
                _ => self.contacts[b - 3],
            }
        };
        let coupling = |i: usize, j: usize| -> Matrix3<f64> {
            match (i, j) {
                (PHI, PHI) => Matrix3::identity(),
                (PHI, _) => skew(&vector_of(j)).transpose(),
                (_, PHI) => skew(&vector_of(i)),
                _ => {
                    let (x, y) = (vector_of(i), vector_of(j));
                    Matrix3::identity() * x.dot(&y) - y * x.transpose()
                }
            }
        };
        // The group part: the active list without the two bias blocks.
        let group = &act[..act.len() - 2];
        let own_var = |b: usize| -> f64 {
            match b {
                PHI | POS => 0.0,
                VEL => self.accel_var,
                _ => self.contact_var,
            }
        };
        let q = &mut *self.scratch;
        q.copy_from(&*self.cov);
        for (n, &i) in group.iter().enumerate() {
            for &j in &group[n..] {
                let mut b = coupling(i, j) * (self.gyro_var * dt);
                if i == j {
                    b += Matrix3::identity() * (own_var(i) * dt);
                    add_block(q, i, i, &b);
                } else {
                    add_block(q, i, j, &b);
                    add_block(q, j, i, &b.transpose());
                }
            }
        }
        add_block(
            q,
            BIAS_G,
            BIAS_G,
            &(Matrix3::identity() * (self.gyro_bias_var * dt)),
        );
        add_block(
            q,
            BIAS_A,
            BIAS_A,
            &(Matrix3::identity() * (self.accel_bias_var * dt)),
        );

        // In place (see the entry order in `transition`; its entries come
        // grouped by row): Phi * Q, row blocks r += sum_j E[r, j] Q[j, .]; then
        // (Phi Q) * Phi^T, column blocks c += sum_j (Phi Q)[., j] E[c, j]^T,
        // on the upper block triangle only (rows up to c in storage order; the
        // active list is ascending): the result is symmetric, the lower
        // triangle is its mirror. Each block is loaded and stored once per
        // group, the sum taken in the entries' order.
        for group in e.chunk_by(|x, y| x.0 == y.0) {
            let row = group[0].0;
            for &c in act {
                let mut acc = block(q, row, c);
                for (_, j, ej) in group {
                    acc += ej.times(&block(q, *j, c));
                }
                set_block(q, row, c, &acc);
            }
        }
        for group in e.chunk_by(|x, y| x.0 == y.0) {
            let col = group[0].0;
            for &rb in act.iter().take_while(|&&rb| rb <= col) {
                let mut acc = block(q, rb, col);
                for (_, j, ej) in group {
                    acc += ej.times_transposed_by(&block(q, rb, *j));
                }
                set_block(q, rb, col, &acc);
            }
        }
        // Mirror the upper triangle; make the diagonal blocks exactly symmetric.
        for (n, &i) in act.iter().enumerate() {
            let d = block(q, i, i);
            set_block(q, i, i, &((d + d.transpose()) * 0.5));
            for &j in &act[n + 1..] {
                let b = block(q, i, j);
                set_block(q, j, i, &b.transpose());
            }
        }
    }

    // ------------------------------------------------------------ correction

    /// The stacked right-invariant kinematic update for feet in `slots`
    /// (already in the state) with body-frame positions `pos` and per-axis
    /// variances `var`.
    ///
    /// Measurement `y = R^T (d - p) + n` in the body frame. With `Y = (y, 0,
    /// 1, -1)` the innovation `z = X_hat Y - b` is `R_hat y + p_hat - d_hat`,
    /// linear in the error: `H = [0, 0, -I, (I at d_k), 0, 0]`, noise
    /// `N = R_hat diag(var) R_hat^T`. With the Cholesky factor `S = H P H^T +
    /// N = L L^T` and `M = P H^T L^-T`: the correction is `K z = M (L^-1 z)`,
    /// `X <- Exp(K_x z) X`, `b <- b + K_b z`, and `P <- P - M M^T` (that is
    /// `P - K S K^T`, symmetric by construction; `H` is a difference of two
    /// identity blocks, so no product with it is formed). On a failed
    /// factorisation (S not positive definite) or a non-finite result nothing
    /// changes.
    fn correct(
        &mut self,
        slots: &[usize],
        pos: &[Vector3<f64>],
        var: &[Vector3<f64>],
    ) -> Result<(), RejectReason> {
        // Callers pass distinct occupied slots, at most CAPACITY of them. One
        // monomorphised update per measurement size: fixed-length inner loops.
        let m = slots.len().min(pos.len()).min(var.len()).min(CAPACITY);
        const _: () = assert!(CAPACITY == 4, "correct() dispatches 1 to 4 feet");
        match m {
            0 => Ok(()),
            1 => self.correct_n::<3>(slots, pos, var),
            2 => self.correct_n::<6>(slots, pos, var),
            3 => self.correct_n::<9>(slots, pos, var),
            _ => self.correct_n::<MEAS>(slots, pos, var),
        }
    }

    /// [`Inekf::correct`] for `N / 3` feet (the first `N / 3` of `slots`).
    fn correct_n<const N: usize>(
        &mut self,
        slots: &[usize],
        pos: &[Vector3<f64>],
        var: &[Vector3<f64>],
    ) -> Result<(), RejectReason> {
        let m = N / 3;
        let active = self.active();
        // Scalar indices of the active state.
        let mut rows = [0usize; DIM];
        let mut n = 0;
        for &b in active.as_slice() {
            for k in 0..3 {
                rows[n] = 3 * b + k;
                n += 1;
            }
        }
        let rows = &rows[..n];
        let r = self.rotation;
        // Column-major storage: entry (i, j) at `j * DIM + i`; symmetric.
        let p = self.cov.as_slice();
        // Innovation z and P H^T (by scalar state index; inactive rows zero).
        let mut z = [0.0; N];
        let mut pht = [[0.0; N]; DIM];
        for (k, &slot) in slots[..m].iter().enumerate() {
            let zk = r * pos[k] + self.position - self.contacts[slot];
            let (foot_col, pos_col) = (3 * foot_block(slot), 3 * POS);
            for c in 0..3 {
                z[3 * k + c] = zk[c];
                let foot = &p[(foot_col + c) * DIM..][..DIM];
                let body = &p[(pos_col + c) * DIM..][..DIM];
                for &i in rows {
                    pht[i][3 * k + c] = foot[i] - body[i];
                }
            }
        }
        // S = H P H^T + N.
        let mut s_mat = [[0.0; N]; N];
        for (k, &slot) in slots[..m].iter().enumerate() {
            let noise = r * Matrix3::from_diagonal(&var[k]) * r.transpose();
            let fb = foot_block(slot);
            for c in 0..3 {
                let row = &mut s_mat[3 * k + c];
                for col in 0..N {
                    row[col] = pht[3 * fb + c][col] - pht[3 * POS + c][col];
                }
                for b in 0..3 {
                    row[3 * k + b] += noise[(c, b)];
                }
            }
        }
        // S is symmetric in exact arithmetic; use its lower triangle.
        let Some(l) = cholesky(&s_mat) else {
            return self.reject(RejectReason::SingularInnovation);
        };
        // w = L^-1 z; M = P H^T L^-T (row i solves L m_i = pht_i), stored
        // transposed (`gain_t[c][i] = M[i, c]`, zero on inactive rows) so that
        // the update below runs down contiguous columns.
        let w = forward_solve(&l, &z);
        let mut gain_t = [[0.0; DIM]; N];
        let mut delta = [0.0; DIM];
        for &i in rows {
            let m_i = forward_solve(&l, &pht[i]);
            delta[i] = dot(&m_i, &w);
            for (g, x) in gain_t.iter_mut().zip(m_i) {
                g[i] = x;
            }
        }
        // P' = P - M M^T, every active column whole (inactive rows have a zero
        // gain and stay zero). Exactly symmetric without mirroring: entry
        // (i, j) sums the same products `m_i[c] m_j[c]` in the same order as
        // (j, i), and P is exactly symmetric.
        let out = self.scratch.as_mut_slice();
        out.copy_from_slice(p);
        for &j in rows {
            let m_j: [f64; N] = std::array::from_fn(|c| gain_t[c][j]);
            let col = &mut out[j * DIM..][..DIM];
            let p_col = &p[j * DIM..][..DIM];
            for i in 0..DIM {
                let mut mm = 0.0;
                for c in 0..N {
                    mm += gain_t[c][i] * m_j[c];
                }
                col[i] = p_col[i] - mm;
            }
        }
        let part = |b: usize| Vector3::new(delta[3 * b], delta[3 * b + 1], delta[3 * b + 2]);
        // The new mean.
        let d_phi = part(PHI);
        let dr = crate::so3::exp(&d_phi);
        let jl = gamma1(&d_phi);
        let rotation = renormalize(&(dr * r));
        let velocity = dr * self.velocity + jl * part(VEL);
        let position = dr * self.position + jl * part(POS);
        let mut contacts = self.contacts;
        for (slot, id) in self.slot_foot.iter().enumerate() {
            if id.is_some() {
                contacts[slot] = dr * contacts[slot] + jl * part(foot_block(slot));
            }
        }
        let gyro_bias = self.gyro_bias + part(BIAS_G);
        let accel_bias = self.accel_bias + part(BIAS_A);
        let mean_finite = rotation
            .iter()
            .chain(&velocity)
            .chain(&position)
            .chain(&gyro_bias)
            .chain(&accel_bias)
            .chain(contacts.iter().flat_map(|c| c.iter()))
            .all(|x| x.is_finite());
        if !mean_finite || !all_finite(&self.scratch) {
            return self.reject(RejectReason::NonFiniteResult);
        }
        std::mem::swap(&mut self.cov, &mut self.scratch);
        self.rotation = rotation;
        self.velocity = velocity;
        self.position = position;
        self.contacts = contacts;
        self.gyro_bias = gyro_bias;
        self.accel_bias = accel_bias;
        Ok(())
    }

    /// Adds foot `id` in `slot` at `d = p + R pos` with the covariance
    /// augmentation of the right-invariant error: `xi_d = xi_p - R n`, so the
    /// new rows and columns copy those of `p` and `P_dd = P_pp + R diag(var) R^T`.
    fn add_contact(&mut self, slot: usize, id: u8, pos: &Vector3<f64>, var: &Vector3<f64>) {
        let r = self.rotation;
        self.contacts[slot] = self.position + r * pos;
        self.slot_foot[slot] = Some(id);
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
    fn remove_contact(&mut self, slot: usize) {
        let fb = foot_block(slot);
        self.cov.fixed_rows_mut::<3>(3 * fb).fill(0.0);
        self.cov.fixed_columns_mut::<3>(3 * fb).fill(0.0);
        self.slot_foot[slot] = None;
        self.contacts[slot] = Vector3::zeros();
    }

    fn debug_check(&self) {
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
        self.rotation[(2, 2)] < self.cos_fall_tilt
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

/// Lower Cholesky factor of a symmetric matrix (its lower triangle is
/// read); `None` unless positive definite and finite.
// Textbook index loops: the row and column indices address two matrices.
#[allow(clippy::needless_range_loop)]
fn cholesky<const N: usize>(s: &[[f64; N]; N]) -> Option<[[f64; N]; N]> {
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
fn forward_solve<const N: usize>(l: &[[f64; N]; N], b: &[f64; N]) -> [f64; N] {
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
fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::so3::exp;

    fn filter() -> Inekf {
        Inekf::new(&InekfConfig::default(), ImuHold::Previous).unwrap()
    }

    fn foot(id: u8, contact: bool, pos: [f64; 3]) -> FootMeasurement {
        FootMeasurement {
            id,
            contact,
            pos,
            cov: None,
        }
    }

    /// `Log` of the right-invariant error `X X_hat^-1` (group part), stacked
    /// as `[phi, v, p, d_slots..]` plus the bias difference.
    fn error(truth: &Inekf, est: &Inekf) -> [f64; DIM] {
        let dr = truth.rotation * est.rotation.transpose();
        // Log of a rotation near the identity without acos' ill-conditioning.
        let vee = Vector3::new(
            dr[(2, 1)] - dr[(1, 2)],
            dr[(0, 2)] - dr[(2, 0)],
            dr[(1, 0)] - dr[(0, 1)],
        ) * 0.5;
        let theta = vee.norm().atan2(0.5 * (dr.trace() - 1.0));
        let phi = if theta < 1e-12 {
            vee
        } else {
            vee * (theta / theta.sin())
        };
        let jinv = gamma1(&phi).try_inverse().unwrap();
        let mut out = [0.0; DIM];
        let mut put = |b: usize, x: Vector3<f64>| {
            for i in 0..3 {
                out[3 * b + i] = x[i];
            }
        };
        put(PHI, phi);
        put(VEL, jinv * (truth.velocity - dr * est.velocity));
        put(POS, jinv * (truth.position - dr * est.position));
        for s in 0..CAPACITY {
            if est.slot_foot[s].is_some() {
                put(
                    foot_block(s),
                    jinv * (truth.contacts[s] - dr * est.contacts[s]),
                );
            }
        }
        put(BIAS_G, truth.gyro_bias - est.gyro_bias);
        put(BIAS_A, truth.accel_bias - est.accel_bias);
        out
    }

    /// `truth = Exp(eps e_i) est` (or `b = b_hat + eps e_i`).
    fn perturbed(est: &Inekf, i: usize, eps: f64) -> Inekf {
        let mut t = est.clone();
        let mut e = Vector3::zeros();
        e[i % 3] = eps;
        let b = i / 3;
        let (dr, jl) = if b < 3 + CAPACITY {
            let mut xi = [Vector3::zeros(); BLOCKS];
            xi[b] = e;
            (exp(&xi[PHI]), (gamma1(&xi[PHI]), xi))
        } else {
            (
                Matrix3::identity(),
                (Matrix3::identity(), [Vector3::zeros(); BLOCKS]),
            )
        };
        let (jl, xi) = jl;
        t.rotation = dr * est.rotation;
        t.velocity = dr * est.velocity + jl * xi[VEL];
        t.position = dr * est.position + jl * xi[POS];
        for s in 0..CAPACITY {
            t.contacts[s] = dr * est.contacts[s] + jl * xi[foot_block(s)];
        }
        if b == BIAS_G {
            t.gyro_bias += e;
        }
        if b == BIAS_A {
            t.accel_bias += e;
        }
        t
    }

    /// The analytic transition `I + E` matches central differences of the
    /// nonlinear error propagation, every block, including the bias columns.
    #[test]
    fn transition_matches_numerical_error_propagation() {
        let mut est = filter();
        est.rotation = exp(&Vector3::new(0.2, -0.1, 0.7));
        est.velocity = Vector3::new(0.3, -0.2, 0.05);
        est.position = Vector3::new(1.0, 2.0, 0.6);
        est.gyro_bias = Vector3::new(0.01, -0.02, 0.005);
        est.accel_bias = Vector3::new(0.1, 0.05, -0.2);
        est.slot_foot[1] = Some(7);
        est.contacts[1] = Vector3::new(1.1, 1.9, 0.0);
        let gyro = [0.8, -1.3, 2.1];
        let accel = [0.7, -0.4, 9.6];
        for dt in [0.002, 0.05] {
            let w = Vector3::from(gyro) - est.gyro_bias;
            let a = Vector3::from(accel) - est.accel_bias;
            let (_, g1, g2) = gammas(&(w * dt));
            let mut e: Transition = [(0, 0, Block::Scaled(0.0)); 8 + CAPACITY];
            let n = est.transition(&w, &a, dt, &g1, &g2, &mut e);
            let mut phi = SMatrix::<f64, DIM, DIM>::identity();
            for (r, c, b) in &e[..n] {
                phi.fixed_view_mut::<3, 3>(3 * r, 3 * c)
                    .copy_from(&b.matrix());
            }
            let mut est1 = est.clone();
            est1.propagate(&gyro, &accel, dt).unwrap();
            let eps = 1e-6;
            let active = est.active();
            for &b in active.as_slice() {
                for k in 0..3 {
                    let i = 3 * b + k;
                    let mut tp = perturbed(&est, i, eps);
                    let mut tm = perturbed(&est, i, -eps);
                    tp.propagate(&gyro, &accel, dt).unwrap();
                    tm.propagate(&gyro, &accel, dt).unwrap();
                    let (ep, em) = (error(&tp, &est1), error(&tm, &est1));
                    for &rb in active.as_slice() {
                        for kk in 0..3 {
                            let j = 3 * rb + kk;
                            let num = (ep[j] - em[j]) / (2.0 * eps);
                            let ana = phi[(j, i)];
                            assert!(
                                (num - ana).abs() < 1e-6 * (1.0 + ana.abs()),
                                "dt {dt}: Phi[{j}, {i}] analytic {ana} numerical {num}"
                            );
                        }
                    }
                }
            }
        }
    }

    /// The structured, in-place covariance propagation equals the dense
    /// `Phi (P + G Qc G^T dt) Phi^T` with `G = diag(Ad_X, I)`.
    #[test]
    fn covariance_propagation_matches_the_dense_formula() {
        let mut f = filter();
        f.rotation = exp(&Vector3::new(0.1, 0.2, -0.3));
        f.velocity = Vector3::new(0.3, -0.1, 0.02);
        f.position = Vector3::new(-1.0, 0.5, 0.7);
        for (slot, d) in [
            (0, Vector3::new(-1.0, 0.6, 0.0)),
            (2, Vector3::new(-0.9, 0.4, 0.0)),
        ] {
            f.slot_foot[slot] = Some(slot as u8);
            f.contacts[slot] = d;
        }
        // A dense, correlated, positive definite covariance on the active part.
        let active = f.active();
        let mut p0 = Covariance::zeros();
        for (a, &i) in active.as_slice().iter().enumerate() {
            for (b, &j) in active.as_slice().iter().enumerate() {
                let x = 0.001 * (1.0 + (a as f64 - b as f64).abs()).recip();
                set_block(
                    &mut p0,
                    i,
                    j,
                    &(Matrix3::from_fn(|r, c| x * (1.0 + 0.1 * (r + c) as f64))),
                );
            }
        }
        p0 = p0 * p0.transpose() + Covariance::identity() * 1e-4;
        for b in 0..BLOCKS {
            if !active.as_slice().contains(&b) {
                p0.fixed_rows_mut::<3>(3 * b).fill(0.0);
                p0.fixed_columns_mut::<3>(3 * b).fill(0.0);
            }
        }
        *f.cov = p0;
        let (gyro, accel, dt) = ([0.4, -0.2, 0.9], [0.3, 0.1, 9.7], 0.01);
        let w = Vector3::from(gyro) - f.gyro_bias;
        let a = Vector3::from(accel) - f.accel_bias;
        let (_, g1, g2) = gammas(&(w * dt));
        let mut e: Transition = [(0, 0, Block::Scaled(0.0)); 8 + CAPACITY];
        let n = f.transition(&w, &a, dt, &g1, &g2, &mut e);
        let mut phi = Covariance::identity();
        for (r, c, b) in &e[..n] {
            set_block(&mut phi, *r, *c, &b.matrix());
        }
        let r = f.rotation;
        let mut g = Covariance::identity();
        let mut qc = Covariance::zeros();
        for b in [PHI, VEL, POS, foot_block(0), foot_block(2)] {
            set_block(&mut g, b, b, &r);
            let x = match b {
                PHI => r,
                VEL => skew(&f.velocity) * r,
                POS => skew(&f.position) * r,
                _ => skew(&f.contacts[b - 3]) * r,
            };
            if b != PHI {
                set_block(&mut g, b, PHI, &x);
            }
        }
        set_block(&mut qc, PHI, PHI, &(Matrix3::identity() * f.gyro_var));
        set_block(&mut qc, VEL, VEL, &(Matrix3::identity() * f.accel_var));
        for s in [0, 2] {
            set_block(
                &mut qc,
                foot_block(s),
                foot_block(s),
                &(Matrix3::identity() * f.contact_var),
            );
        }
        set_block(
            &mut qc,
            BIAS_G,
            BIAS_G,
            &(Matrix3::identity() * f.gyro_bias_var),
        );
        set_block(
            &mut qc,
            BIAS_A,
            BIAS_A,
            &(Matrix3::identity() * f.accel_bias_var),
        );
        for b in 0..BLOCKS {
            if !active.as_slice().contains(&b) {
                set_block(&mut g, b, b, &Matrix3::zeros());
            }
        }
        let dense = phi * (p0 + g * qc * g.transpose() * dt) * phi.transpose();
        f.propagate(&gyro, &accel, dt).unwrap();
        let err = (*f.cov - dense).amax();
        assert!(err < 1e-15 * dense.amax().max(1.0) * 100.0, "error {err}");
    }

    #[test]
    fn standing_still_stays_put_and_certain_of_tilt() {
        let mut f = filter();
        let feet = [
            foot(0, true, [0.0, 0.1, -0.6]),
            foot(1, true, [0.0, -0.1, -0.6]),
        ];
        for k in 0..2000 {
            let t = k as f64 * 0.002;
            f.imu(t, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
            f.kinematics(t, &feet).unwrap();
        }
        assert!(f.position().norm() < 1e-12 && f.velocity().norm() < 1e-12);
        assert!((f.rotation() - Matrix3::identity()).amax() < 1e-12);
        assert_eq!(f.contact_count(), 2);
        let c = f.covariance();
        // Roll and pitch are observed (gravity), yaw is not.
        let initial = InekfConfig::default().initial_orientation_std.powi(2);
        assert!(
            c[(0, 0)] < 0.5 * initial && c[(1, 1)] < 0.5 * initial,
            "{} {}",
            c[(0, 0)],
            c[(1, 1)]
        );
        assert!(c[(2, 2)] >= initial, "{}", c[(2, 2)]);
        assert!(f.check_covariance().is_ok());
        assert_eq!(f.counters().total(), 0);
    }

    #[test]
    fn touchdown_adds_the_foot_at_p_plus_r_pos_and_lift_off_removes_it() {
        let mut f = filter();
        f.reset(&Pose::new(1.0, -2.0, 0.5));
        f.imu(0.0, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
        let pos = [0.1, 0.2, -0.6];
        let s = f.kinematics(0.0, &[foot(3, true, pos)]).unwrap();
        assert_eq!((s.added, s.corrected), (1, 0));
        let d = f.contact(3).unwrap();
        let expect = f.position() + f.rotation() * Vector3::from(pos);
        assert!((d - expect).norm() < 1e-15);
        let fb = foot_block(0);
        let c = *f.covariance();
        assert_eq!(block(&c, fb, VEL), block(&c, POS, VEL));
        let s = f.kinematics(0.002, &[foot(3, false, pos)]).unwrap();
        assert_eq!(s.removed, 1);
        assert_eq!(f.contact(3), None);
        assert!(
            f.covariance()
                .fixed_rows::<3>(3 * fb)
                .iter()
                .all(|&x| x == 0.0)
        );
        assert!(
            f.covariance()
                .fixed_columns::<3>(3 * fb)
                .iter()
                .all(|&x| x == 0.0)
        );
        assert!(f.check_covariance().is_ok());
    }

    #[test]
    fn max_feet_caps_the_contacts_and_counts_the_rest() {
        let mut f = filter();
        let feet = [
            foot(0, true, [0.0, 0.1, -0.6]),
            foot(1, true, [0.0, -0.1, -0.6]),
            foot(2, true, [0.1, 0.0, -0.6]),
        ];
        let s = f.kinematics(0.0, &feet).unwrap();
        assert_eq!((s.added, s.skipped), (2, 1));
        assert_eq!(f.counters().get(RejectReason::TooManyFeet), 1);
        assert!(f.contact(2).is_none());
    }

    #[test]
    fn bad_imu_samples_are_rejected_counted_and_change_nothing() {
        let mut f = filter();
        let acc = [0.3, 0.0, 9.81];
        assert_eq!(f.imu(1.0, [0.0; 3], acc), Ok(ImuStep::Anchored));
        assert_eq!(f.imu(1.002, [0.0; 3], acc), Ok(ImuStep::Propagated));
        let v = *f.velocity();
        assert_eq!(
            f.imu(1.001, [0.0; 3], acc),
            Err(RejectReason::ImuOutOfOrder)
        );
        assert_eq!(
            f.imu(1.002 + 5e-7, [0.0; 3], acc),
            Err(RejectReason::ImuDuplicate)
        );
        assert_eq!(
            f.imu(f64::NAN, [0.0; 3], acc),
            Err(RejectReason::ImuNonFinite)
        );
        assert_eq!(
            f.imu(1.004, [f64::INFINITY, 0.0, 0.0], acc),
            Err(RejectReason::ImuNonFinite)
        );
        assert_eq!(*f.velocity(), v);
        assert_eq!(f.time(), 1.002);
        // A gap: not integrated, the next interval starts at the gap sample.
        assert_eq!(f.imu(2.0, [0.0; 3], acc), Err(RejectReason::ImuGap));
        assert_eq!(*f.velocity(), v);
        assert_eq!(f.time(), 2.0);
        f.imu(2.002, [0.0; 3], acc).unwrap();
        assert!((f.velocity().x - v.x - 0.3 * 0.002).abs() < 1e-15);
        let c = f.counters();
        for r in [
            RejectReason::ImuOutOfOrder,
            RejectReason::ImuDuplicate,
            RejectReason::ImuGap,
        ] {
            assert_eq!(c.get(r), 1, "{r}");
        }
        assert_eq!(c.get(RejectReason::ImuNonFinite), 2);
        assert_eq!(
            f.propagate(&[0.0; 3], &acc, 0.0),
            Err(RejectReason::InvalidInterval)
        );
    }

    #[test]
    fn bad_kinematics_are_rejected_whole() {
        let mut f = filter();
        f.kinematics(0.0, &[foot(0, true, [0.0, 0.1, -0.6])])
            .unwrap();
        let before = f.clone();
        let cases: [(f64, Vec<FootMeasurement>, RejectReason); 5] = [
            (
                0.01,
                vec![foot(0, true, [f64::NAN, 0.0, 0.0])],
                RejectReason::KinematicsNonFinite,
            ),
            (
                0.01,
                vec![foot(1, true, [0.0; 3]), foot(1, false, [0.0; 3])],
                RejectReason::FootIdDuplicate,
            ),
            (
                0.01,
                vec![FootMeasurement {
                    cov: Some([1e-4, -1e-4, 1e-4]),
                    ..foot(0, true, [0.0, 0.1, -0.6])
                }],
                RejectReason::FootCovarianceNegative,
            ),
            (
                0.0,
                vec![foot(0, false, [0.0; 3])],
                RejectReason::KinematicsOutOfOrder,
            ),
            (
                0.01,
                vec![foot(0, true, [0.0; 3]); CAPACITY + 1],
                RejectReason::TooManyFeet,
            ),
        ];
        for (t, feet, reason) in cases {
            assert_eq!(f.kinematics(t, &feet), Err(reason));
            assert_eq!(f.contact(0), before.contact(0));
            assert_eq!(f.covariance(), before.covariance());
            assert_eq!(f.counters().get(reason), 1);
        }
        let bad = shared_types::Foot {
            contact: 2,
            ..Default::default()
        };
        assert_eq!(
            FootMeasurement::from_message(&bad),
            Err(RejectReason::FootInvalidFlag)
        );
    }

    /// A zero measurement noise right after touchdown makes S exactly zero:
    /// the update is refused, nothing changes, no NaN.
    #[test]
    fn singular_innovation_is_an_error_not_a_nan() {
        let mut f = filter();
        let exact = FootMeasurement {
            cov: Some([0.0; 3]),
            ..foot(0, true, [0.0, 0.1, -0.6])
        };
        f.kinematics(0.0, &[exact]).unwrap();
        let before = f.clone();
        assert_eq!(
            f.kinematics(0.002, &[exact]),
            Err(RejectReason::SingularInnovation)
        );
        assert_eq!(f.covariance(), before.covariance());
        assert_eq!(f.position(), before.position());
        assert_eq!(f.counters().get(RejectReason::SingularInnovation), 1);
    }

    #[test]
    fn corrections_drive_the_innovation_to_zero() {
        let mut f = filter();
        f.imu(0.0, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
        f.kinematics(0.0, &[foot(0, true, [0.0, 0.0, -0.6])])
            .unwrap();
        // The foot now appears 2 cm further back.
        let y = Vector3::new(-0.02, 0.0, -0.6);
        for k in 1..200 {
            let t = k as f64 * 0.002;
            f.imu(t, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
            f.kinematics(t, &[foot(0, true, y.into())]).unwrap();
        }
        let z = f.rotation() * y + f.position() - f.contact(0).unwrap();
        assert!(z.norm() < 1e-3, "{z}");
        assert!(f.check_covariance().is_ok());
    }

    /// The stacked correction (monomorphised per number of feet) equals the
    /// textbook dense Kalman update `K = P H^T S^-1`, `P' = P - K S K^T`,
    /// `delta = K z`, for every number of feet the state can hold.
    #[test]
    fn correction_matches_the_dense_kalman_update_for_every_foot_count() {
        let cfg = InekfConfig {
            max_feet: CAPACITY,
            ..InekfConfig::default()
        };
        for m in 1..=CAPACITY {
            let mut f = Inekf::new(&cfg, ImuHold::Previous).unwrap();
            f.imu(0.0, [0.0; 3], [0.0, 0.0, 9.81]).unwrap();
            let body = |k: usize, t: f64| {
                let k = k as f64;
                [0.1 * k - 0.15 + 0.01 * t, 0.1 - 0.07 * k, -0.6 - 0.01 * k]
            };
            let feet = |t: f64| -> Vec<FootMeasurement> {
                (0..m)
                    .map(|k| FootMeasurement {
                        cov: (k % 2 == 1).then_some([1e-5, 2e-5, 3e-5]),
                        ..foot(k as u8, true, body(k, t))
                    })
                    .collect()
            };
            f.kinematics(0.0, &feet(0.0)).unwrap();
            // A few steps correlate everything; the feet appear to drift.
            for n in 1..20 {
                let t = n as f64 * 0.002;
                f.imu(t, [0.3, -0.2, 0.5], [0.4, -0.1, 9.9]).unwrap();
                f.kinematics(t, &feet(t)).unwrap();
            }
            let t = 0.04;
            f.imu(t, [0.3, -0.2, 0.5], [0.4, -0.1, 9.9]).unwrap();
            let before = f.clone();
            let step = f.kinematics(t, &feet(1.0)).unwrap();
            assert_eq!(step.corrected as usize, m);

            // Dense reference on the full storage (inactive slots are zero,
            // the measured feet take slots 0..m).
            let p = before.cov.clone_owned();
            let r = before.rotation;
            let n_meas = 3 * m;
            let mut h = nalgebra::DMatrix::<f64>::zeros(n_meas, DIM);
            let mut noise = nalgebra::DMatrix::<f64>::zeros(n_meas, n_meas);
            let mut z = nalgebra::DVector::<f64>::zeros(n_meas);
            for (k, fm) in feet(1.0).iter().enumerate() {
                for c in 0..3 {
                    h[(3 * k + c, 3 * POS + c)] = -1.0;
                    h[(3 * k + c, 3 * foot_block(k) + c)] = 1.0;
                }
                let var = before.variance_of(fm);
                let nk = r * Matrix3::from_diagonal(&var) * r.transpose();
                let zk = r * Vector3::from(fm.pos) + before.position - before.contacts[k];
                for a in 0..3 {
                    z[3 * k + a] = zk[a];
                    for b in 0..3 {
                        noise[(3 * k + a, 3 * k + b)] = nk[(a, b)];
                    }
                }
            }
            let pd = nalgebra::DMatrix::from_fn(DIM, DIM, |i, j| p[(i, j)]);
            let s_mat = &h * &pd * h.transpose() + noise;
            let gain = &pd * h.transpose() * s_mat.clone().try_inverse().unwrap();
            let p_ref = &pd - &gain * &s_mat * gain.transpose();
            let delta = &gain * z;
            let scale = pd.amax();
            let err = (0..DIM)
                .flat_map(|i| (0..DIM).map(move |j| (i, j)))
                .map(|(i, j)| (f.cov[(i, j)] - p_ref[(i, j)]).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-13 * scale, "{m} feet: covariance error {err}");
            let jl = gamma1(&Vector3::new(delta[0], delta[1], delta[2]));
            let dr = exp(&Vector3::new(delta[0], delta[1], delta[2]));
            let d_pos = Vector3::new(delta[6], delta[7], delta[8]);
            let p_ref = dr * before.position + jl * d_pos;
            assert!(
                (f.position() - p_ref).amax() < 1e-12,
                "{m} feet: position {} vs {p_ref}",
                f.position()
            );
            assert!((before.position - p_ref).amax() > 1e-6, "a real correction");
            assert!(f.check_covariance().is_ok());
        }
    }

    /// The gyro-bias blocks of `v` and `p` take their residual integrals
    /// with the 4-point Gauss-Legendre rule: against a 256-panel composite
    /// of the same rule it is exact to rounding at 500 Hz and at the gap
    /// limit. (Printed for the README: what a 2-point rule would err.)
    #[test]
    fn residual_integrals_are_exact_at_500_hz_and_at_the_gap_limit() {
        let mut f = filter();
        f.rotation = exp(&Vector3::new(0.2, -0.1, 0.7));
        f.velocity = Vector3::new(0.3, -0.2, 0.05);
        f.position = Vector3::new(1.0, 2.0, 0.6);
        let a = Vector3::new(0.7, -0.4, 9.6);
        let integrals = |w: &Vector3<f64>, dt: f64, rule: &[(f64, f64)], panels: usize| {
            let (mut jv, mut jp) = (Matrix3::zeros(), Matrix3::zeros());
            for k in 0..panels {
                let (lo, len) = (dt * k as f64 / panels as f64, dt / panels as f64);
                for &(x, wt) in rule {
                    let s = lo + 0.5 * len * (1.0 + x);
                    let (e0, e1, e2) = gammas(&(w * s));
                    let u_p = (e1 * ((dt - s) * s) + e2 * (s * s)) * a;
                    jv += skew(&(e1 * a * s)) * e0 * (0.5 * len * wt);
                    jp += skew(&u_p) * e0 * (0.5 * len * wt);
                }
            }
            (jv, jp)
        };
        let gauss2 = [(-(1.0f64 / 3.0).sqrt(), 1.0), ((1.0f64 / 3.0).sqrt(), 1.0)];
        for (rate, dt) in [(1.0, 0.002), (10.0, 0.002), (2.6, 0.05)] {
            let w = Vector3::new(0.3, -0.5, 0.8).normalize() * rate;
            let (_, g1, g2) = gammas(&(w * dt));
            let mut e: Transition = [(0, 0, Block::Scaled(0.0)); 8 + CAPACITY];
            let n = f.transition(&w, &a, dt, &g1, &g2, &mut e);
            let entry = |row, col| {
                e[..n]
                    .iter()
                    .find(|x| (x.0, x.1) == (row, col))
                    .map(|x| x.2.matrix())
                    .unwrap()
            };
            let (jv, jp) = integrals(&w, dt, &GAUSS4, 256);
            let g = Vector3::from(GRAVITY);
            let r = f.rotation;
            let (v, p) = (f.velocity, f.position);
            let rg1dt = r * g1 * dt;
            let ev = -skew(&(v + g * dt)) * rg1dt - r * jv;
            let ep = -skew(&(p + v * dt + g * (0.5 * dt * dt))) * rg1dt - r * jp;
            let err = [
                (entry(VEL, BIAS_G) - ev).amax() / jv.amax(),
                (entry(POS, BIAS_G) - ep).amax() / jp.amax(),
            ];
            let (jv2, _) = integrals(&w, dt, &gauss2, 1);
            eprintln!(
                "|w| {rate} rad/s, dt {dt} s: J_v {:.2e}, relative error of the 4-point rule \
                 (v, p) {:.1e} / {:.1e}, 2-point rule on J_v {:.1e} absolute",
                jv.amax(),
                err[0],
                err[1],
                (jv2 - jv).amax()
            );
            // The 2-point rule errs by 1e-8 relative at 10 rad/s and 500 Hz.
            assert!(err.iter().all(|&x| x < 1e-12), "{err:?}");
        }
    }

    #[test]
    fn all_finite_finds_a_non_finite_entry_anywhere() {
        let mut m = Covariance::from_fn(|i, j| 1e300 * (i as f64 - j as f64));
        assert!(all_finite(&m));
        for at in [0, 5, 8, DIM * DIM - 2, DIM * DIM - 1] {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let keep = m.as_slice()[at];
                m.as_mut_slice()[at] = bad;
                assert!(!all_finite(&m), "{bad} at {at}");
                m.as_mut_slice()[at] = keep;
            }
        }
        assert!(all_finite(&m));
    }

    #[test]
    fn planar_covariance_at_the_origin_is_the_position_and_yaw_blocks() {
        let f = filter();
        let c = f.planar_covariance();
        let p = f.covariance();
        assert!((c[0] - p[(6, 6)]).abs() < 1e-18);
        assert!((c[4] - p[(7, 7)]).abs() < 1e-18);
        assert!((c[8] - p[(2, 2)]).abs() < 1e-18);
        let o = f.odometry();
        assert_eq!(o.orientation, [1.0, 0.0, 0.0, 0.0]);
        assert!(!o.fallen);
        let mut msg = shared_types::Odometry::default();
        o.fill_message(&mut msg);
        assert_eq!(msg.status, shared_types::odometry_status::VALID);
    }

    #[test]
    fn fall_flag_follows_the_tilt() {
        let mut f = filter();
        f.rotation = exp(&Vector3::new(0.7, 0.0, 0.0));
        assert!(!f.fallen());
        f.rotation = exp(&Vector3::new(0.9, 0.0, 0.0));
        assert!(f.fallen());
        assert!((f.tilt() - 0.9).abs() < 1e-12);
    }

    #[test]
    fn config_errors_name_the_key() {
        let cfg = InekfConfig {
            max_feet: 9,
            ..InekfConfig::default()
        };
        let e = Inekf::new(&cfg, ImuHold::Previous).err().unwrap();
        assert_eq!(e.key, "inekf.max_feet");
        let cfg = InekfConfig {
            kinematics_std: 0.0,
            ..InekfConfig::default()
        };
        let e = Inekf::new(&cfg, ImuHold::Previous).err().unwrap();
        assert_eq!(e.key, "inekf.kinematics_std");
    }
}
