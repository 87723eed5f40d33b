//! Propagation: the guarded IMU step and the covariance propagation.

use super::state::{Active, add_block, all_finite, block, set_block};
use super::{
    BIAS_A, BIAS_G, CAPACITY, GRAVITY, ImuHold, ImuStep, Inekf, MIN_DT, PHI, POS, VEL, foot_block,
};
use crate::reject::RejectReason;
use crate::so3::{gammas, renormalize, skew};
use nalgebra::{Matrix3, Vector3};

/// A non-identity block of the transition `Phi = I + E`, kept in the form
/// whose products are cheapest (a third of the blocks are a scaled identity
/// or a cross-product matrix).
#[derive(Debug, Clone, Copy)]
pub(super) enum Block {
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
    pub(super) fn matrix(&self) -> Matrix3<f64> {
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
pub(super) type Transition = [(usize, usize, Block); 8 + CAPACITY];

/// 4-point Gauss-Legendre nodes and weights on [-1, 1].
pub(super) const GAUSS4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
    (-0.339_981_043_584_856_26, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_26, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_85),
];

impl Inekf {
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
            self.started.get_or_insert(t);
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
        if dt > self.noise.max_dt {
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
        self.bound_unobservable(&active);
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
    pub(super) fn transition(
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

    /// The gyro bias's random walk variance density per body axis now. The
    /// roll and pitch axes (x and y) walk with the warm-up's for
    /// `inekf.gyro_warmup_s` after the first IMU sample since the filter
    /// was made or reset, then with the walking gyro's; a wrong roll or
    /// pitch bias tilts the odometry. The yaw axis (z) always walks with
    /// the walking gyro's: its bias is not observable from the IMU and the
    /// legs, so more noise there only loosens the yaw (the fusion learns
    /// the heading drift from the camera).
    pub(super) fn gyro_bias_var(&self) -> Vector3<f64> {
        let walking = self.noise.gyro_bias_var;
        let warming = self
            .started
            .is_some_and(|t0| self.time - t0 < self.noise.gyro_warmup);
        let tilt = if warming {
            self.noise.gyro_bias_warmup_var
        } else {
            walking
        };
        Vector3::new(tilt, tilt, walking)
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
                VEL => self.noise.accel_var,
                _ if self.slipping[b - 3] => self.noise.slip_var,
                _ => self.noise.contact_var,
            }
        };
        let gyro_bias_var = self.gyro_bias_var();
        let q = &mut *self.scratch;
        q.copy_from(&*self.cov);
        for (n, &i) in group.iter().enumerate() {
            for &j in &group[n..] {
                let mut b = coupling(i, j) * (self.noise.gyro_var * dt);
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
            &Matrix3::from_diagonal(&(gyro_bias_var * dt)),
        );
        add_block(
            q,
            BIAS_A,
            BIAS_A,
            &(Matrix3::identity() * (self.noise.accel_bias_var * dt)),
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
}
