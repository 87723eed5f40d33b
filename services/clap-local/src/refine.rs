//! The local estimate's covariance and the least-squares refinement of
//! [`ClapLocal::cluster`] (step 4 of the crate's description): the winning
//! hypotheses vote for the associations, which are fitted, re-associated
//! and re-fitted; the fit's information gives the covariance.

use crate::{ClapLocal, FitInformation, Observation, RigidFit};
use claploc_geometry::Pose;
use rt_config::MapLandmark;
use shared_types::MAX_LANDMARKS;

impl ClapLocal {
    /// Covariance of the mean from the spread of the hypotheses in the window.
    pub(crate) fn spread_covariance(&self, center: &Pose, window: f64, support: u32) -> [f64; 9] {
        let r2 = window * window;
        let (mut sxx, mut syy, mut shh, mut w) = (0.0, 0.0, 0.0, 0.0);
        for &k in &self.near {
            let h = &self.hyps[k as usize];
            if self.metric.distance_sq(&h.pose, center) < r2 {
                let dx = h.pose.x - center.x;
                let dy = h.pose.y - center.y;
                let dh = claploc_geometry::angle_diff(h.pose.theta, center.theta);
                sxx += h.weight * dx * dx;
                syy += h.weight * dy * dy;
                shh += h.weight * dh * dh;
                w += h.weight;
            }
        }
        let n = support.max(1) as f64;
        let floor = 1e-6;
        let f = |s: f64| {
            if w > 0.0 {
                (s / w / n).max(floor)
            } else {
                floor
            }
        };
        [f(sxx), 0.0, 0.0, 0.0, f(syy), 0.0, 0.0, 0.0, f(shh)]
    }

    /// Least-squares refinement: among the heaviest hypotheses within
    /// `delta_t` of the prior, the one that explains the most observations
    /// (within the gate of a same-label landmark; then the smallest residual)
    /// gives the associations, which are fitted, re-associated and re-fitted.
    /// The fit must stay within `delta_t` of the prior.
    pub(crate) fn refine(&mut self, prior: &Pose) -> Option<(Pose, [f64; 9], u32)> {
        const CANDIDATES: usize = 12;
        let center = prior;
        let window = self.cfg.delta_t;
        let mut cand = [(0.0f64, usize::MAX); CANDIDATES];
        for &k in &self.near {
            let (k, h) = (k as usize, &self.hyps[k as usize]);
            // keep the heaviest: cand sorted by weight, descending
            if h.weight > cand[CANDIDATES - 1].0 || cand[CANDIDATES - 1].1 == usize::MAX {
                let mut p = CANDIDATES - 1;
                while p > 0 && (cand[p - 1].1 == usize::MAX || cand[p - 1].0 < h.weight) {
                    cand[p] = cand[p - 1];
                    p -= 1;
                }
                cand[p] = (h.weight, k);
            }
        }
        let mut best: Option<(u32, f64, Pose)> = None;
        for &(_, k) in cand.iter().take_while(|c| c.1 != usize::MAX) {
            let pose = self.hyps[k].pose;
            let (inliers, chi2) = self.score(&pose);
            if best.is_none_or(|(bi, bc, _)| inliers > bi || (inliers == bi && chi2 < bc)) {
                best = Some((inliers, chi2, pose));
            }
        }
        let mut pose = best?.2;
        for _ in 0..self.cfg.refine_rounds {
            self.reassociate(&pose);
            match self.fit_associations() {
                Some((p, _)) => pose = p,
                None => return None,
            }
        }
        self.reassociate(&pose);
        if self.metric.distance(&pose, center) >= window {
            return None;
        }
        let mut info = FitInformation::default();
        let mut n = 0;
        for (i, o) in self.obs.iter().enumerate() {
            if self.assoc[i].is_some() {
                info.add(&pose, [o.x, o.y], o.sigma * o.sigma);
                n += 1;
            }
        }
        if n < 2 {
            return None;
        }
        let cov = info.covariance()?;
        Some((pose, cov, n))
    }

    /// The observations the last refinement associated, with their map
    /// landmarks (meaningful when the frame's estimate has `associated > 0`).
    pub fn associations(&self) -> impl Iterator<Item = (&Observation, &MapLandmark)> {
        self.obs
            .iter()
            .zip(&self.assoc)
            .filter_map(|(o, a)| a.map(|m| (o, &self.map[m as usize])))
    }

    /// Observations within the gate of a same-label landmark at `pose`, and
    /// their summed squared normalised residuals.
    /// Squared distance from `o`, placed with `pose`, to the nearest map
    /// landmark of its class (infinite when the map has none).
    pub(crate) fn nearest_landmark_sq(&self, o: &Observation, pose: &Pose) -> f64 {
        let w = pose.transform_point([o.x, o.y]);
        self.by_label[o.label as usize]
            .iter()
            .map(|&m| {
                let l = &self.map[m as usize];
                (l.x - w[0]).powi(2) + (l.y - w[1]).powi(2)
            })
            .fold(f64::INFINITY, f64::min)
    }

    fn score(&self, pose: &Pose) -> (u32, f64) {
        let mut inliers = 0;
        let mut chi2 = 0.0;
        for o in &self.obs {
            let z2 = self.nearest_landmark_sq(o, pose) / (o.sigma * o.sigma);
            let gate = self.cfg.refine_gate_sigmas;
            if z2 <= gate * gate {
                inliers += 1;
                chi2 += z2;
            }
        }
        (inliers, chi2)
    }

    fn fit_associations(&self) -> Option<(Pose, u32)> {
        let mut fit = RigidFit::new();
        for (i, o) in self.obs.iter().enumerate() {
            if let Some(m) = self.assoc[i] {
                let l = self.map[m as usize];
                fit.add([o.x, o.y], [l.x, l.y], 1.0 / (o.sigma * o.sigma));
            }
        }
        fit.solve().map(|p| (p, fit.count()))
    }

    /// Associates each observation with the nearest same-label landmark
    /// within the gate; a landmark claimed by several observations (it can be
    /// seen only once per frame) goes to the nearest of them.
    fn reassociate(&mut self, pose: &Pose) {
        let mut dist = [f64::INFINITY; MAX_LANDMARKS];
        for (i, o) in self.obs.iter().enumerate() {
            let w = pose.transform_point([o.x, o.y]);
            let gate = self.cfg.refine_gate_sigmas * o.sigma;
            let gate2 = gate * gate;
            let mut best: Option<(u16, f64)> = None;
            for &m in &self.by_label[o.label as usize] {
                let l = &self.map[m as usize];
                let d2 = (l.x - w[0]) * (l.x - w[0]) + (l.y - w[1]) * (l.y - w[1]);
                if d2 <= gate2 && best.is_none_or(|(_, bd)| d2 < bd) {
                    best = Some((m, d2));
                }
            }
            self.assoc[i] = best.map(|(m, _)| m);
            dist[i] = best.map_or(f64::INFINITY, |(_, d2)| d2.sqrt() / o.sigma);
        }
        let n = self.obs.len();
        for i in 0..n {
            for j in 0..n {
                if i != j
                    && self.assoc[i].is_some()
                    && self.assoc[i] == self.assoc[j]
                    && (dist[i] > dist[j] || (dist[i] == dist[j] && i > j))
                {
                    self.assoc[i] = None;
                }
            }
        }
    }
}
