//! Weighted 2-D rigid fit of body-frame observations onto map landmarks
//! (closed-form Procrustes) and its information matrix.

use claploc_geometry::Pose;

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
        let theta = s.atan2(c);
        let (sn, cs) = theta.sin_cos();
        let tx = cmx - (cs * cbx - sn * cby);
        let ty = cmy - (sn * cbx + cs * cby);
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
}
