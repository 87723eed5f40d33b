//! Weighted 2-D rigid fit of body-frame observations onto map landmarks
//! (closed-form Procrustes / Kabsch; Arun, Huang, Blostein 1987 and
//! Umeyama 1991 restricted to the plane) and its information matrix.
//! Accumulated one correspondence at a time: no storage, no allocation.

use crate::Pose;

/// Accumulates weighted point correspondences (body -> field).
#[derive(Debug, Clone, Copy, Default)]
pub struct RigidFit {
    w: f64,
    bx: f64,
    by: f64,
    mx: f64,
    my: f64,
    // second moments, for the centred cross terms
    bxmx: f64,
    bymy: f64,
    bxmy: f64,
    bymx: f64,
    /// Weighted sum of the body points' squared norms (their spread).
    bb: f64,
    n: u32,
}

impl RigidFit {
    /// An empty fit.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds the correspondence body point `b` -> field point `m` with weight `w`.
    #[inline]
    pub fn add(&mut self, b: [f64; 2], m: [f64; 2], w: f64) {
        self.w += w;
        self.bx += w * b[0];
        self.by += w * b[1];
        self.mx += w * m[0];
        self.my += w * m[1];
        self.bxmx += w * b[0] * m[0];
        self.bymy += w * b[1] * m[1];
        self.bxmy += w * b[0] * m[1];
        self.bymx += w * b[1] * m[0];
        self.bb += w * (b[0] * b[0] + b[1] * b[1]);
        self.n += 1;
    }

    /// Correspondences added.
    pub fn count(&self) -> u32 {
        self.n
    }

    /// The pose minimising the weighted squared residuals, `None` with fewer
    /// than two correspondences or a degenerate (coincident) set.
    pub fn solve(&self) -> Option<Pose> {
        if self.n < 2 || self.w <= 0.0 {
            return None;
        }
        let w = self.w;
        let (cbx, cby, cmx, cmy) = (self.bx / w, self.by / w, self.mx / w, self.my / w);
        // centred cross covariance
        let sxx = self.bxmx - w * cbx * cmx;
        let syy = self.bymy - w * cby * cmy;
        let sxy = self.bxmy - w * cbx * cmy;
        let syx = self.bymx - w * cby * cmx;
        let c = sxx + syy;
        let s = sxy - syx;
        if c.hypot(s) < 1e-12 * w.max(1.0) {
            return None;
        }
        Self::pose(s.atan2(c), [cbx, cby], [cmx, cmy])
    }

    /// The pose minimising the weighted squared residuals, its heading
    /// `heading_hint` when the set does not observe it (one correspondence,
    /// or body points that coincide): then only the translation is solved.
    /// `None` when the total weight is not positive and finite.
    pub fn solve_or_keep_heading(&self, heading_hint: f64) -> Option<Pose> {
        let w = self.w;
        if !(w > 0.0 && w.is_finite()) {
            return None;
        }
        let (cbx, cby, cmx, cmy) = (self.bx / w, self.by / w, self.mx / w, self.my / w);
        let c = self.bxmx + self.bymy - w * (cbx * cmx + cby * cmy);
        let s = self.bxmy - self.bymx - w * (cbx * cmy - cby * cmx);
        let spread = self.bb - w * (cbx * cbx + cby * cby);
        let theta = if spread > 1e-12 * w && (c != 0.0 || s != 0.0) {
            s.atan2(c)
        } else {
            heading_hint
        };
        Self::pose(theta, [cbx, cby], [cmx, cmy])
    }

    /// The pose of heading `theta` taking the body centroid `cb` onto the
    /// field centroid `cm`; `None` when not finite.
    fn pose(theta: f64, cb: [f64; 2], cm: [f64; 2]) -> Option<Pose> {
        let (sn, cs) = theta.sin_cos();
        let tx = cm[0] - (cs * cb[0] - sn * cb[1]);
        let ty = cm[1] - (sn * cb[0] + cs * cb[1]);
        let p = Pose::new(tx, ty, theta);
        p.is_finite().then_some(p)
    }
}

/// Information matrix (x, y, theta) of a rigid fit at `pose`, accumulated one
/// correspondence at a time; the covariance is its inverse.
#[derive(Debug, Clone, Copy, Default)]
pub struct FitInformation {
    m: [[f64; 3]; 3],
}

impl FitInformation {
    /// Adds a body point `b` observed with per-axis variance `var`.
    #[inline]
    pub fn add(&mut self, pose: &Pose, b: [f64; 2], var: f64) {
        let (s, c) = pose.theta.sin_cos();
        // d(R b + t)/d theta
        let jx = -s * b[0] - c * b[1];
        let jy = c * b[0] - s * b[1];
        let w = 1.0 / var;
        let m = &mut self.m;
        m[0][0] += w;
        m[1][1] += w;
        m[0][2] += w * jx;
        m[1][2] += w * jy;
        m[2][2] += w * (jx * jx + jy * jy);
        m[2][0] = m[0][2];
        m[2][1] = m[1][2];
    }

    /// The covariance (row-major 3x3), `None` when singular.
    pub fn covariance(&self) -> Option<[f64; 9]> {
        let m = &self.m;
        let det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
        if !det.is_finite() || det.abs() <= 1e-18 {
            return None;
        }
        let inv = |r0: usize, c0: usize, r1: usize, c1: usize| {
            m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
        };
        let c = [
            inv(1, 1, 2, 2) / det,
            -inv(0, 1, 2, 2) / det,
            inv(0, 1, 1, 2) / det,
            -inv(1, 0, 2, 2) / det,
            inv(0, 0, 2, 2) / det,
            -inv(0, 0, 1, 2) / det,
            inv(1, 0, 2, 1) / det,
            -inv(0, 0, 2, 1) / det,
            inv(0, 0, 1, 1) / det,
        ];
        c.iter().all(|x| x.is_finite()).then_some(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_an_exact_transform() {
        let truth = Pose::new(1.5, -2.0, 2.5);
        let mut fit = RigidFit::new();
        let mut info = FitInformation::default();
        for (i, b) in [[1.0, 0.5], [3.0, -1.0], [2.0, 2.0]].iter().enumerate() {
            fit.add(*b, truth.transform_point(*b), 1.0 + i as f64);
            info.add(&truth, *b, 0.01);
        }
        let p = fit.solve().unwrap();
        assert!(p.distance(&truth) < 1e-12 && p.heading_error(&truth) < 1e-12);
        let cov = info.covariance().unwrap();
        assert!(cov[0] > 0.0 && cov[4] > 0.0 && cov[8] > 0.0);
    }

    #[test]
    fn degenerate_sets_have_no_answer() {
        let mut fit = RigidFit::new();
        fit.add([1.0, 1.0], [2.0, 2.0], 1.0);
        assert!(fit.solve().is_none());
        fit.add([1.0, 1.0], [2.0, 2.0], 1.0);
        assert!(fit.solve().is_none());
    }

    #[test]
    fn a_hint_keeps_the_heading_the_set_does_not_observe() {
        let truth = Pose::new(-2.0, 1.5, 2.5);
        let mut fit = RigidFit::new();
        for (i, b) in [[1.0, 0.5], [3.0, -1.0], [2.0, 2.0], [0.5, -0.3]]
            .iter()
            .enumerate()
        {
            fit.add(*b, truth.transform_point(*b), 1.0 + i as f64);
        }
        let p = fit.solve_or_keep_heading(0.0).unwrap();
        assert!(p.distance(&truth) < 1e-12 && p.heading_error(&truth) < 1e-12);

        let mut one = RigidFit::new();
        one.add([1.0, 0.0], [3.0, 3.0], 1.0);
        assert_eq!(one.solve(), None);
        let hint = core::f64::consts::FRAC_PI_2;
        let p = one.solve_or_keep_heading(hint).unwrap();
        assert!((p.theta - hint).abs() < 1e-12);
        let q = p.transform_point([1.0, 0.0]);
        assert!((q[0] - 3.0).abs() < 1e-12 && (q[1] - 3.0).abs() < 1e-12);
        assert_eq!(RigidFit::new().solve_or_keep_heading(0.0), None);
        let mut zero = RigidFit::new();
        zero.add([1.0, 0.0], [3.0, 3.0], 0.0);
        assert_eq!(zero.solve_or_keep_heading(0.0), None);
    }
}
