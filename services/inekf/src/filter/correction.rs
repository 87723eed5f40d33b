//! Correction: the kinematics step, the stacked right-invariant update.

use super::state::{all_finite, block, set_block};
use super::{
    BIAS_A, BIAS_G, CAPACITY, DIM, FootMeasurement, Inekf, KinematicsStep, PHI, POS, VEL,
    foot_block,
};
use crate::reject::RejectReason;
use crate::so3::{gamma1, renormalize};
use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, Vector3};

const MEAS: usize = 3 * CAPACITY;

impl Inekf {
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
        // The slip detector's averaging weight for this message's interval.
        let a = match self.last_kinematics {
            Some(last) => ((t - last) / self.noise.slip_window).min(1.0),
            None => 1.0,
        };
        // A rejected message changes nothing: keep what the detector touches.
        let saved = (self.slip_mean, self.slip_statistic, self.slipping);
        let saved_blocks: [Matrix3<f64>; CAPACITY] =
            std::array::from_fn(|k| block(&self.cov, foot_block(k), foot_block(k)));
        for k in 0..m {
            if self.detect_slip(meas_slot[k], &meas_pos[k], &meas_var[k], a) {
                step.slipped += 1;
            }
        }
        if m > 0 {
            // `correct` counts its own rejections.
            // A slipping foot leaves the yaw and the vertical gyro bias to
            // the gyro (`slip` module docs).
            let consider_yaw = meas_slot[..m].iter().any(|&s| self.slipping[s]);
            if let Err(r) = self.correct(
                &meas_slot[..m],
                &meas_pos[..m],
                &meas_var[..m],
                consider_yaw,
            ) {
                (self.slip_mean, self.slip_statistic, self.slipping) = saved;
                for (k, b) in saved_blocks.iter().enumerate() {
                    set_block(&mut self.cov, foot_block(k), foot_block(k), b);
                }
                return Err(r);
            }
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
        consider_yaw: bool,
    ) -> Result<(), RejectReason> {
        // Callers pass distinct occupied slots, at most CAPACITY of them. One
        // monomorphised update per measurement size: fixed-length inner loops.
        let m = slots.len().min(pos.len()).min(var.len()).min(CAPACITY);
        const _: () = assert!(CAPACITY == 4, "correct() dispatches 1 to 4 feet");
        match m {
            0 => Ok(()),
            1 => self.correct_n::<3>(slots, pos, var, consider_yaw),
            2 => self.correct_n::<6>(slots, pos, var, consider_yaw),
            3 => self.correct_n::<9>(slots, pos, var, consider_yaw),
            _ => self.correct_n::<MEAS>(slots, pos, var, consider_yaw),
        }
    }

    /// [`Inekf::correct`] for `N / 3` feet (the first `N / 3` of `slots`).
    fn correct_n<const N: usize>(
        &mut self,
        slots: &[usize],
        pos: &[Vector3<f64>],
        var: &[Vector3<f64>],
        consider_yaw: bool,
    ) -> Result<(), RejectReason> {
        let m = N / 3;
        let active = self.active();
        // Scalar indices of the active state.
        let rows = active.rows();
        let rows = &rows[..3 * active.len];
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
        // S is symmetric in exact arithmetic; nalgebra's factor reads its
        // lower triangle (on the stack: fixed size). It fails on a zero,
        // negative or NaN pivot; an infinite one fails here too.
        let factor = Cholesky::new(SMatrix::<f64, N, N>::from_fn(|i, j| s_mat[i][j]));
        let Some(l) = factor
            .map(Cholesky::unpack_dirty)
            .filter(|l| (0..N).all(|j| l[(j, j)].is_finite()))
        else {
            return self.reject(RejectReason::SingularInnovation);
        };
        // `L^-1 b` by forward substitution (the pivots are non-zero).
        let forward_solve = |b: &[f64; N]| -> [f64; N] {
            let mut y = SVector::<f64, N>::from(*b);
            l.solve_lower_triangular_mut(&mut y);
            y.into()
        };
        // w = L^-1 z; M = P H^T L^-T (row i solves L m_i = pht_i), stored
        // transposed (`gain_t[c][i] = M[i, c]`, zero on inactive rows) so that
        // the update below runs down contiguous columns.
        let w = forward_solve(&z);
        let mut gain_t = [[0.0; DIM]; N];
        let mut delta = [0.0; DIM];
        for &i in rows {
            let m_i = forward_solve(&pht[i]);
            delta[i] = m_i.iter().zip(&w).map(|(x, y)| x * y).sum();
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
        if consider_yaw {
            // Schmidt (consider) update along U = [e_phi_z, e_bg(u)], u = R^T
            // e_z: the gain's rows along U are zero, so the covariance is
            // the Joseph form of that gain, P - M M^T + U (U^T M)(U^T M)^T U^T.
            let u = Vector3::new(r[(2, 0)], r[(2, 1)], r[(2, 2)]);
            let (yz, bg) = (3 * PHI + 2, 3 * BIAS_G);
            let mut um = [[0.0; N]; 2];
            for c in 0..N {
                um[0][c] = gain_t[c][yz];
                um[1][c] = (0..3).map(|k| u[k] * gain_t[c][bg + k]).sum();
            }
            let c00: f64 = um[0].iter().map(|x| x * x).sum();
            let c11: f64 = um[1].iter().map(|x| x * x).sum();
            let c01: f64 = um[0].iter().zip(&um[1]).map(|(x, y)| x * y).sum();
            // Entries of U: (index, weight on u1, weight on u2).
            let ents = [
                (yz, 1.0, 0.0),
                (bg, 0.0, u[0]),
                (bg + 1, 0.0, u[1]),
                (bg + 2, 0.0, u[2]),
            ];
            for (n, &(i, a0, a1)) in ents.iter().enumerate() {
                for &(j, b0, b1) in &ents[n..] {
                    let v = a0 * (c00 * b0 + c01 * b1) + a1 * (c01 * b0 + c11 * b1);
                    out[j * DIM + i] += v;
                    if i != j {
                        out[i * DIM + j] += v;
                    }
                }
            }
            delta[yz] = 0.0;
            let along = (0..3).map(|k| u[k] * delta[bg + k]).sum::<f64>();
            for k in 0..3 {
                delta[bg + k] -= u[k] * along;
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
}
