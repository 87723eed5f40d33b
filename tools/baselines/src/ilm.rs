//! Iterative Landmark Matching (the paper's ILM: Hou et al. 2025, an ICP
//! variant, Besl and McKay 1992) with an optional RANSAC front end
//! (Fischler and Bolles 1981).
//!
//! Per landmark frame, from the predicted pose (the last pose carried by the
//! odometry increments):
//!
//! 1. *(ilm-ransac only)* every observation gets its candidates: the
//!    same-label map landmarks within `ransac_gate` of where the predicted
//!    pose maps it. `ransac_iterations` times, two observations and one
//!    candidate each are drawn, the rigid transform of the two pairs is
//!    solved (skipped when its heading is more than `ransac_heading_gate`
//!    from the prediction's, or its position more than `ransac_gate` away,
//!    once localized), and the observations landing within `ransac_inlier_threshold`
//!    of a same-label landmark are counted; the best hypothesis (most
//!    inliers, then least squared residual) with at least
//!    `ransac_min_inliers` starts step 2 on its inliers only. Otherwise the
//!    frame is not used.
//! 2. associate each observation (mapped to the field with the current
//!    pose) with the nearest same-label map landmark within `gate`, solve the
//!    2-D rigid transform in closed form (weighted Procrustes, weights the
//!    inverse vision variances), and repeat until a round moves the pose by
//!    less than the tolerances or `max_iterations` is reached.
//! 3. a match is accepted when it converged with at least `min_pairs`
//!    pairs; it is fused with the prediction by a complementary filter,
//!    `pose = prediction + fusion_gain * (match - prediction)` (heading on
//!    the circle).
//!
//! **Start.** With an initial pose, ILM is localized from the start. Without
//! one it needs some predicted pose: it starts at the centre of the own half
//! facing the opponent goal, `(-length/4, 0, 0)` (whatever the start prior:
//! with `none` the choice is as good as any), reports `NOT_LOCALIZED`, and
//! uses `bootstrap_gate` instead of `gate`. RANSAC, while not localized,
//! takes every same-label landmark as a candidate (no gate around the guess)
//! and, among hypotheses with equally many inliers, prefers with the
//! `own-half` start prior the one deeper in the own half and facing the
//! opponent half (largest `cos(theta) - x`: the field's point symmetry makes
//! a pose and its mirror equally good, and near the halfway line only the
//! heading tells them apart), otherwise the smaller residual. The first match
//! that converges with at least `bootstrap_min_pairs` pairs is taken as is
//! (no blending with a guess) and localizes it.

use crate::map_index::MapIndex;
use crate::observations::ObservationBuffer;
use crate::odometry::OdometryIncrements;
use crate::{BaselineError, InputCounters};
use claploc_geometry::{Pose, RigidFit, angle_diff};
use claploc_offline::{Localizer, PoseOutput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rt_config::{Config, IlmConfig, LandmarkMap, StartPrior, VisionConfig};
use scenario::Observation;
use shared_types::pose_status;

/// Plain ILM or ILM after RANSAC.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IlmVariant {
    /// `--method ilm`: associations from the predicted pose, no outlier rejection.
    Plain,
    /// `--method ilm-ransac`: RANSAC over the associations first.
    Ransac,
}

/// The result of the iterative matching of one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Match {
    pose: Pose,
    pairs: usize,
    converged: bool,
}

/// The ILM baseline (`claploc localize --method ilm | ilm-ransac`).
pub struct Ilm {
    cfg: IlmConfig,
    variant: IlmVariant,
    start_prior: StartPrior,
    vision: VisionConfig,
    map: MapIndex,
    observations: ObservationBuffer,
    /// RANSAC: candidate map indices per observation, `map.len()` slots each.
    candidates: Vec<u16>,
    candidate_counts: Vec<usize>,
    /// RANSAC: observations with at least one candidate.
    with_candidates: Vec<usize>,
    /// RANSAC: inlier flags of the hypothesis being scored and of the best.
    inliers: Vec<bool>,
    best_inliers: Vec<bool>,
    rng: ChaCha8Rng,
    pose: Pose,
    odometry: OdometryIncrements,
    localized: bool,
    /// Pairs of the last accepted match; `None` when the last frame was not used.
    last_pairs: Option<usize>,
    accepted_frames: u64,
    counters: InputCounters,
}

impl Ilm {
    /// ILM on `map`, configured by `config.ilm` (plus `config.vision` for
    /// the error model and `config.clap.max_landmarks` for the per-frame
    /// observation limit). See the module docs for the start without `initial`.
    pub fn new(
        config: &Config,
        map: &LandmarkMap,
        initial: Option<Pose>,
        variant: IlmVariant,
    ) -> Result<Self, BaselineError> {
        config.validate()?;
        if map.is_empty() {
            return Err(BaselineError::EmptyMap);
        }
        if initial.is_some_and(|p| !p.is_finite()) {
            return Err(BaselineError::NonFiniteInitialPose);
        }
        let k = config.clap.max_landmarks.max(1);
        let index = MapIndex::new(map);
        let slots = index.len();
        Ok(Self {
            cfg: config.ilm.clone(),
            variant,
            start_prior: config.localize.start_prior,
            vision: config.vision.clone(),
            observations: ObservationBuffer::new(k),
            candidates: vec![0; k * slots],
            candidate_counts: vec![0; k],
            with_candidates: Vec::with_capacity(k),
            inliers: vec![false; k],
            best_inliers: vec![false; k],
            rng: ChaCha8Rng::seed_from_u64(config.ilm.seed),
            pose: initial.unwrap_or(Pose::new(-map.dimensions.length / 4.0, 0.0, 0.0)),
            odometry: OdometryIncrements::default(),
            localized: initial.is_some(),
            last_pairs: None,
            accepted_frames: 0,
            counters: InputCounters::default(),
            map: index,
        })
    }

    /// Input counters (rejected observations and odometry, frames).
    pub fn counters(&self) -> InputCounters {
        self.counters
    }

    /// Frames whose match was accepted.
    pub fn accepted_frames(&self) -> u64 {
        self.accepted_frames
    }

    /// True once localized (from the initial pose or a bootstrap match).
    pub fn is_localized(&self) -> bool {
        self.localized
    }

    fn gate(&self) -> f64 {
        if self.localized {
            self.cfg.gate
        } else {
            self.cfg.bootstrap_gate
        }
    }

    /// Step 2: iterative association and closed-form solve from `start`,
    /// over every observation, or only RANSAC's inliers with `use_mask`.
    fn iterate(&mut self, start: Pose, gate: f64, use_mask: bool) -> Match {
        let gate2 = gate * gate;
        let mut pose = start;
        let mut converged = false;
        let mut pairs = 0;
        for _ in 0..self.cfg.max_iterations {
            let mut fit = RigidFit::new();
            for (j, o) in self.observations.items().iter().enumerate() {
                if use_mask && !self.best_inliers[j] {
                    continue;
                }
                let q = pose.transform_point(o.body);
                if let Some((m, d2)) = self.map.nearest(o.label, q)
                    && d2 <= gate2
                {
                    fit.add(o.body, self.map.point(m), 1.0 / (o.sigma * o.sigma));
                }
            }
            pairs = fit.count() as usize;
            let Some(next) = fit.solve_or_keep_heading(pose.theta) else {
                break;
            };
            let moved = next.distance(&pose);
            let turned = angle_diff(next.theta, pose.theta).abs();
            pose = next;
            if moved < self.cfg.tolerance_xy && turned < self.cfg.tolerance_theta {
                converged = true;
                break;
            }
        }
        Match {
            pose,
            pairs,
            converged,
        }
    }

    /// Step 1: the best RANSAC hypothesis from `predicted`, its inliers in
    /// `best_inliers`; `None` when no hypothesis has enough inliers.
    fn ransac(&mut self, predicted: Pose) -> Option<Pose> {
        let gate = self.cfg.ransac_gate;
        // bootstrapping: every same-label landmark is a candidate
        let gate2 = if self.localized {
            gate * gate
        } else {
            f64::INFINITY
        };
        let slots = self.map.len();
        self.with_candidates.clear();
        for (j, o) in self.observations.items().iter().enumerate() {
            let q = predicted.transform_point(o.body);
            let mut count = 0;
            for m in self.map.of_label(o.label) {
                let p = self.map.point(m);
                if (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) <= gate2 {
                    // map indices are < 31 on every field; u16 is ample
                    self.candidates[j * slots + count] = m as u16;
                    count += 1;
                }
            }
            self.candidate_counts[j] = count;
            if count > 0 {
                self.with_candidates.push(j);
            }
        }
        let n = self.with_candidates.len();
        if n < 2 {
            return None;
        }
        let threshold = self.cfg.ransac_inlier_threshold;
        let threshold2 = threshold * threshold;
        let mut best: Option<(usize, f64, Pose)> = None;
        for _ in 0..self.cfg.ransac_iterations {
            let a = self.rng.gen_range(0..n);
            let mut b = self.rng.gen_range(0..n - 1);
            if b >= a {
                b += 1;
            }
            let (ja, jb) = (self.with_candidates[a], self.with_candidates[b]);
            let ma = self.candidates[ja * slots + self.rng.gen_range(0..self.candidate_counts[ja])];
            let mb = self.candidates[jb * slots + self.rng.gen_range(0..self.candidate_counts[jb])];
            if ma == mb {
                continue;
            }
            let (oa, ob) = (self.observations.items()[ja], self.observations.items()[jb]);
            let (pa, pb) = (self.map.point(ma as usize), self.map.point(mb as usize));
            // a rigid transform keeps distances: reject inconsistent pairs early
            let d_obs = (oa.body[0] - ob.body[0]).hypot(oa.body[1] - ob.body[1]);
            let d_map = (pa[0] - pb[0]).hypot(pa[1] - pb[1]);
            if (d_obs - d_map).abs() > 2.0 * threshold {
                continue;
            }
            let mut pair = RigidFit::new();
            pair.add(oa.body, pa, 1.0);
            pair.add(ob.body, pb, 1.0);
            let Some(hypothesis) = pair.solve_or_keep_heading(predicted.theta) else {
                continue;
            };
            if self.localized
                && (angle_diff(hypothesis.theta, predicted.theta).abs()
                    > self.cfg.ransac_heading_gate
                    || hypothesis.distance(&predicted) > gate)
            {
                continue;
            }
            let mut count = 0;
            let mut residual = 0.0;
            for (j, o) in self.observations.items().iter().enumerate() {
                let q = hypothesis.transform_point(o.body);
                let inlier = match self.map.nearest(o.label, q) {
                    Some((_, d2)) if d2 <= threshold2 => {
                        residual += d2;
                        true
                    }
                    _ => false,
                };
                self.inliers[j] = inlier;
                count += inlier as usize;
            }
            // tie-break key, larger is better (see the module docs)
            let key = if !self.localized && self.start_prior == StartPrior::OwnHalf {
                hypothesis.theta.cos() - hypothesis.x
            } else {
                -residual
            };
            let better = match best {
                None => true,
                Some((c, k, _)) => count > c || (count == c && key > k),
            };
            if better {
                best = Some((count, key, hypothesis));
                let k = self.observations.items().len();
                self.best_inliers[..k].copy_from_slice(&self.inliers[..k]);
            }
        }
        match best {
            Some((count, _, pose)) if count >= self.cfg.ransac_min_inliers => Some(pose),
            _ => None,
        }
    }

    fn accept(&mut self, predicted: Pose, m: Match) -> bool {
        let needed = if self.localized {
            self.cfg.min_pairs
        } else {
            self.cfg.bootstrap_min_pairs
        };
        if !m.converged || m.pairs < needed || !m.pose.is_finite() {
            return false;
        }
        if self.localized {
            let g = self.cfg.fusion_gain;
            self.pose = Pose::new(
                predicted.x + g * (m.pose.x - predicted.x),
                predicted.y + g * (m.pose.y - predicted.y),
                predicted.theta + g * angle_diff(m.pose.theta, predicted.theta),
            );
        } else {
            self.pose = m.pose;
            self.localized = true;
        }
        true
    }
}

impl Localizer for Ilm {
    fn odometry(&mut self, _t: f64, odometry: &Pose) {
        if let Some(increment) = self.odometry.next(odometry, &mut self.counters) {
            self.pose = self.pose.compose(&increment);
        }
    }

    fn landmarks(&mut self, _t: f64, observations: &[Observation]) {
        self.observations
            .load(observations, &self.vision, &mut self.counters);
        self.last_pairs = None;
        if self.observations.items().is_empty() {
            return;
        }
        let predicted = self.pose;
        let m = match self.variant {
            IlmVariant::Plain => self.iterate(predicted, self.gate(), false),
            IlmVariant::Ransac => match self.ransac(predicted) {
                Some(start) => self.iterate(start, self.gate(), true),
                None => return,
            },
        };
        if self.accept(predicted, m) {
            self.last_pairs = Some(m.pairs);
            self.accepted_frames += 1;
        }
    }

    fn output(&self) -> PoseOutput {
        let mut status = if self.localized {
            pose_status::LOCALIZED
        } else {
            pose_status::NOT_LOCALIZED
        };
        if self.last_pairs.is_none() {
            status |= pose_status::ODOMETRY_ONLY;
        }
        PoseOutput {
            pose: self.pose,
            status,
            local_support: self.last_pairs.unwrap_or(0) as u32,
            ..PoseOutput::default()
        }
    }
}
