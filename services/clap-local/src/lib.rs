//! CLAP's local path (paper: "Geometric Mirroring", "Landmark Matching",
//! "Naive Local Clustering"; Alg. 1 lines 4-13).
//!
//! One [`ClapLocal::step`] per landmark frame:
//!
//! 1. **Observations**: non-finite, absurd (beyond `vision.max_range`) and
//!    unknown-label observations are rejected and counted; the closest
//!    `clap.max_landmarks` are kept.
//! 2. **Pair hypotheses** (paper eq. 1): for every pair of observations and
//!    every map pair with the same labels whose distance is compatible with the
//!    observed one, `theta = atan2(dworld) - atan2(dbody)` and
//!    `p = m_w - R(theta) m_b` (`m` the pair's midpoint; equal to the paper's
//!    `p1w - R p1b` without noise, half the lever arm with it). Same-label
//!    pairs give both orderings: the mirrored hypothesis, heading + pi (eq. 2).
//!    Hypotheses placing the robot beyond the field's border plus
//!    `clap.area_margin_m` are not generated (no robot stands there; a
//!    neighbouring field's features matched to ours put it there).
//!    The compatibility tolerance is `clap.tolerance_sigmas` standard
//!    deviations of the observed distance, from the vision error model of both
//!    ranges. Each hypothesis carries a weight, the inverse of its geometric
//!    variance: heading variance `(s_i^2 + s_j^2) / d_ij^2`, position variance
//!    from both observations plus the lever arm of the heading error, times
//!    the likelihood of the distance residual.
//! 3. **Local cluster** (Alg. 1 line 13, extended): the weighted mean (circular
//!    in heading) of the hypotheses within `delta_t` of the prior, then
//!    re-centred on that mean with a window shrunk by `cluster_shrink` per
//!    round (`cluster_rounds` rounds, not below `cluster_min_radius`), so
//!    false hypotheses at the edge of the first window stop pulling the mean.
//!    No hypothesis in the first window: no estimate.
//! 4. **Refinement**: the winning hypotheses vote for the map landmark of each
//!    observation; a weighted least-squares rigid fit over those associations
//!    (then re-associated to the nearest same-label landmark within
//!    `refine_gate_sigmas`, and re-fitted) gives the pose; its information
//!    matrix gives the covariance. The fit is kept only when it stays inside
//!    the final cluster window.
//! 5. **Pool for the verifier** ([`ClapLocal::pool_hypotheses`]): the frame's
//!    hypotheses, less those of *foreign* observations when the frame
//!    confirmed a pose: under it, an observation farther outside the field's
//!    outermost landmarks than `foreign_margin_m` plus `refine_gate_sigmas` of
//!    its error is no landmark of this field (a neighbouring field beside
//!    ours, spectators), yet its pairs with real ones and with its own field's
//!    features make consistent wrong piles. Without a confirmed pose (lost,
//!    kidnapped, bootstrapping) nothing is gated: the verifier must stay global.
//!
//! Everything is preallocated in [`ClapLocal::new`]; a step allocates nothing.
#![warn(missing_docs)]

pub mod calibration;
mod index;
pub mod node;
mod refine;

use claploc_geometry::screen::{DetectionDrop, screen_detection};
pub use claploc_geometry::{FitInformation, RigidFit};
pub use index::{MapPair, PairIndex};
pub use node::LocalNode;

use claploc_geometry::{Pose, PoseMean, PoseMetric};
use rt_config::{ClapConfig, Config, ConfigError, MapLandmark, VisionConfig};
use shared_types::{Label, MAX_LANDMARKS};

shared_types::reject_reasons! {
    /// Why an observation, a frame or a sample was not used. Its code is its
    /// index in [`RejectCounters`] and in `Health::rejected` of the
    /// clap-local service; its name is the variant's in snake_case. Codes
    /// 0-5 are counted by [`ClapLocal`], the rest by the
    /// [`LocalNode`](node::LocalNode) (and the process).
    pub enum RejectReason {
        /// An observation with a non-finite coordinate.
        NonFinite,
        /// An observation beyond `vision.max_range`.
        BeyondRange,
        /// An observation with an unknown label code.
        UnknownLabel,
        /// Observations dropped by the `clap.max_landmarks` cap (closest kept).
        LandmarksCapped,
        /// Hypotheses dropped because the frame's capacity was full.
        HypothesesTruncated,
        /// Frames with fewer than two usable observations.
        TooFewLandmarks,
        /// A frame whose `count` exceeds the message capacity.
        FrameCountOverCapacity,
        /// A frame not newer than the previous frame used (after
        /// [`node::RESYNC_AFTER_FRAMES`] such frames in a row the source counts
        /// as restarted and its frames are used again).
        FrameOutOfOrder,
        /// A frame replaced by a newer one waiting with it (counted by the
        /// process, which reads the newest only).
        Superseded,
        /// An odometry or fused-pose sample with non-finite values or older
        /// than the previous one (not used).
        StreamSampleInvalid,
    }
}

/// Rejections counted by [`RejectReason`].
pub type RejectCounters = shared_types::reject::Counters<RejectReason>;

/// The mask bit of observation `i` (none beyond the mask's 32 bits:
/// `MAX_LANDMARKS` is 32, so every observation has one).
fn bit(i: usize) -> u32 {
    u32::try_from(i)
        .ok()
        .and_then(|i| 1u32.checked_shl(i))
        .unwrap_or(0)
}

/// One raw observation as the step takes it (from a `LandmarkFrame` or a scenario).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawObservation {
    /// Label code ([`Label`] as `u8`); anything else is rejected.
    pub label: u8,
    /// Body frame x, m.
    pub x: f64,
    /// Body frame y, m.
    pub y: f64,
}

impl RawObservation {
    /// Map landmark `l` as seen without error from `pose` (body frame): the
    /// exact detections of tests, benchmarks and tools.
    pub fn seen_from(pose: &Pose, l: &MapLandmark) -> Self {
        let b = pose.inverse_transform_point([l.x, l.y]);
        Self {
            label: l.label as u8,
            x: b[0],
            y: b[1],
        }
    }
}

impl From<&shared_types::Landmark> for RawObservation {
    fn from(l: &shared_types::Landmark) -> Self {
        Self {
            label: l.label,
            x: l.x,
            y: l.y,
        }
    }
}

/// An accepted observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Class.
    pub label: Label,
    /// Body frame x, m.
    pub x: f64,
    /// Body frame y, m.
    pub y: f64,
    /// Range, m.
    pub range: f64,
    /// Per-axis standard deviation from the vision error model, m.
    pub sigma: f64,
}

/// The smallest distance within which an observation fits a map landmark
/// ([`ClapLocal::fitting`]), m: the divergence bound. A pose that close to
/// the truth sees its landmarks within about that much, even through a
/// monocular camera's tilted ground projection (a degree of pitch moves a
/// detection 4 m away by a quarter of a metre).
pub const FIT_GATE_MIN_M: f64 = 0.5;

/// One pair hypothesis and where it came from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairHypothesis {
    /// Robot pose, field frame.
    pub pose: Pose,
    /// Inverse geometric variance (1/m^2 in the combined metric).
    pub weight: f64,
    /// Indices of the two observations in [`ClapLocal::observations`].
    pub obs: [u8; 2],
    /// Indices of the two map landmarks they were matched to.
    pub map: [u16; 2],
}

/// The local estimate of a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalEstimate {
    /// Pose, field frame.
    pub pose: Pose,
    /// Covariance, row-major 3x3 (m, m, rad).
    pub cov: [f64; 9],
    /// Hypotheses inside the final cluster window.
    pub support: u32,
    /// Hypotheses of the frame.
    pub total: u32,
    /// Observations associated by the refinement (0 when not refined).
    pub associated: u32,
}

/// The local path's state: configuration, map index and preallocated buffers.
pub struct ClapLocal {
    cfg: ClapConfig,
    vision: VisionConfig,
    metric: PoseMetric,
    map: Vec<MapLandmark>,
    index: PairIndex,
    /// Map landmark indices by label (for the refinement's nearest search).
    by_label: [Vec<u16>; Label::COUNT],
    /// Largest |x| and |y| of the map's landmarks: the outermost lines, m.
    extent: [f64; 2],
    /// Largest |x| and |y| of a hypothesis' position (the field with its
    /// border plus `clap.area_margin_m`), m; infinite with [`Self::with_map`].
    area: [f64; 2],
    obs: Vec<Observation>,
    hyps: Vec<PairHypothesis>,
    /// Indices of the hypotheses within `delta_t` of the prior.
    near: Vec<u32>,
    assoc: [Option<u16>; MAX_LANDMARKS],
    truncated: bool,
    counters: RejectCounters,
    /// Factor on the vision model's sigma (the calibration's measured spread).
    sigma_factor: f64,
}

impl ClapLocal {
    /// Builds the local path for the config's field and parameters.
    pub fn new(config: &Config) -> Result<Self, ConfigError> {
        let field = config.field_dimensions()?;
        let mut local =
            Self::with_map(&config.clap, &config.vision, field.landmark_map().landmarks);
        let m = field.border + config.clap.area_margin_m;
        local.area = [field.length / 2.0 + m, field.width / 2.0 + m];
        Ok(local)
    }

    /// Builds the local path for an explicit map (no field area: hypotheses
    /// anywhere are generated).
    pub fn with_map(cfg: &ClapConfig, vision: &VisionConfig, map: Vec<MapLandmark>) -> Self {
        let index = PairIndex::new(&map);
        let extent = map.iter().fold([0.0f64; 2], |e, l| {
            [e[0].max(l.x.abs()), e[1].max(l.y.abs())]
        });
        let n_obs = cfg.max_landmarks.min(MAX_LANDMARKS);
        Self {
            metric: PoseMetric {
                heading_scale: cfg.heading_scale,
            },
            obs: Vec::with_capacity(n_obs),
            hyps: Vec::with_capacity(cfg.max_hypotheses),
            near: Vec::with_capacity(cfg.max_hypotheses),
            index,
            by_label: core::array::from_fn(|k| {
                map.iter()
                    .enumerate()
                    .filter(|(_, l)| l.label as usize == k)
                    .map(|(i, _)| i as u16)
                    .collect()
            }),
            map,
            extent,
            area: [f64::INFINITY; 2],
            cfg: cfg.clone(),
            vision: vision.clone(),
            assoc: [None; MAX_LANDMARKS],
            truncated: false,
            counters: RejectCounters::default(),
            sigma_factor: 1.0,
        }
    }

    /// The map in use.
    pub fn map(&self) -> &[MapLandmark] {
        &self.map
    }

    /// Scales the vision model's sigma of the next frames' observations by
    /// `factor` (finite, positive; else ignored).
    pub fn set_sigma_factor(&mut self, factor: f64) {
        if factor.is_finite() && factor > 0.0 {
            self.sigma_factor = factor;
        }
    }

    /// The factor on the vision model's sigma.
    pub fn sigma_factor(&self) -> f64 {
        self.sigma_factor
    }

    /// The pose metric (position plus scaled heading).
    pub fn metric(&self) -> PoseMetric {
        self.metric
    }

    /// Rejections by [`RejectReason`] since construction (codes 0-5 only).
    pub fn counters(&self) -> &RejectCounters {
        &self.counters
    }

    /// The accepted observations of the last frame, closest first.
    pub fn observations(&self) -> &[Observation] {
        &self.obs
    }

    /// How many of the last frame's observations, placed with `pose`, lie
    /// within `clap.refine_gate_sigmas` of their sigma (at least
    /// [`FIT_GATE_MIN_M`]) of a map landmark of their class: how well the
    /// frame fits the map there, whatever its pairs say. At the robot's
    /// pose most real detections fit; after a kidnap, at the old pose,
    /// almost none do.
    pub fn fitting(&self, pose: &Pose) -> usize {
        self.obs
            .iter()
            .filter(|o| {
                let gate = (self.cfg.refine_gate_sigmas * o.sigma).max(FIT_GATE_MIN_M);
                self.nearest_landmark_sq(o, pose) <= gate * gate
            })
            .count()
    }

    /// The hypotheses of the last frame.
    pub fn hypotheses(&self) -> &[PairHypothesis] {
        &self.hyps
    }

    /// Bit `i` set: observation `i` of [`Self::observations`] lies, under
    /// `pose`, farther outside the outermost landmark lines than
    /// `foreign_margin_m` plus `refine_gate_sigmas` of its error (in x or
    /// y): it cannot be a landmark of this field.
    pub fn foreign_observations(&self, pose: &Pose) -> u32 {
        let mut mask = 0;
        for (i, o) in self.obs.iter().enumerate() {
            let w = pose.transform_point([o.x, o.y]);
            let slack = self.cfg.foreign_margin_m + self.cfg.refine_gate_sigmas * o.sigma;
            // not `>`: a non-finite pose gates nothing
            let inside =
                w[0].abs() <= self.extent[0] + slack && w[1].abs() <= self.extent[1] + slack;
            if !inside && w[0].is_finite() && w[1].is_finite() {
                mask |= bit(i);
            }
        }
        mask
    }

    /// The frame's hypotheses for the verifier's pool. `confirmed` is a pose
    /// this frame confirmed (its local estimate, when the prior is trusted):
    /// then the hypotheses of [`Self::foreign_observations`] under it are left
    /// out (with `clap.foreign_gate`); without one, all are given.
    pub fn pool_hypotheses(
        &self,
        confirmed: Option<&Pose>,
    ) -> impl Iterator<Item = &PairHypothesis> + '_ {
        let mask = match confirmed {
            Some(p) if self.cfg.foreign_gate => self.foreign_observations(p),
            _ => 0,
        };
        self.hyps
            .iter()
            .filter(move |h| mask & (bit(h.obs[0].into()) | bit(h.obs[1].into())) == 0)
    }

    /// True when the last frame hit the hypothesis capacity.
    pub fn truncated(&self) -> bool {
        self.truncated
    }

    /// One frame: observations, pair hypotheses, local cluster around `prior`.
    pub fn step<I>(&mut self, observations: I, prior: &Pose) -> Option<LocalEstimate>
    where
        I: IntoIterator<Item = RawObservation>,
    {
        self.set_observations(observations);
        self.generate();
        self.cluster(prior)
    }

    /// Validates the observations and keeps the closest `max_landmarks`.
    pub fn set_observations<I>(&mut self, observations: I)
    where
        I: IntoIterator<Item = RawObservation>,
    {
        self.obs.clear();
        let cap = self.obs.capacity();
        for o in observations {
            let (label, range) = match screen_detection(o.label, o.x, o.y, self.vision.max_range) {
                Ok(usable) => usable,
                Err(drop) => {
                    self.counters.count(match drop {
                        DetectionDrop::NonFinite => RejectReason::NonFinite,
                        DetectionDrop::UnknownLabel => RejectReason::UnknownLabel,
                        DetectionDrop::BeyondRange => RejectReason::BeyondRange,
                    });
                    continue;
                }
            };
            let ob = Observation {
                label,
                x: o.x,
                y: o.y,
                range,
                sigma: self.vision.position_sigma(range) * self.sigma_factor,
            };
            // insertion into the closest-first list of bounded length
            let pos = self.obs.partition_point(|p| p.range <= range);
            if self.obs.len() < cap {
                self.obs.insert(pos, ob);
            } else {
                self.counters.count(RejectReason::LandmarksCapped);
                if pos < cap {
                    self.obs.pop();
                    self.obs.insert(pos, ob);
                }
            }
        }
        if self.obs.len() < 2 {
            self.counters.count(RejectReason::TooFewLandmarks);
        }
    }

    /// Generates the pair hypotheses of the current observations (eq. 1).
    pub fn generate(&mut self) {
        self.hyps.clear();
        let n = self.obs.len();
        let mut unique_pairs = 0;
        for i in 0..n {
            for j in i + 1..n {
                unique_pairs += (self.obs[i].label != self.obs[j].label) as usize;
            }
        }
        let skip_same = self.cfg.skip_same_label_min_unique_pairs > 0
            && unique_pairs >= self.cfg.skip_same_label_min_unique_pairs;
        self.truncated = false;
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = (self.obs[i], self.obs[j]);
                let same = a.label == b.label;
                if same && skip_same {
                    continue;
                }
                // order the pair like the index bucket: first label <= second
                let (i1, i2) = if a.label <= b.label { (i, j) } else { (j, i) };
                let (o1, o2) = (self.obs[i1], self.obs[i2]);
                let dbx = o2.x - o1.x;
                let dby = o2.y - o1.y;
                let d_obs = dbx.hypot(dby);
                let var_d = o1.sigma * o1.sigma + o2.sigma * o2.sigma;
                let sigma_d = var_d.sqrt();
                if d_obs <= 0.0 {
                    continue;
                }
                let tol = self.cfg.tolerance_sigmas * sigma_d;
                let heading_body = dby.atan2(dbx);
                let (cb, sb) = (dbx / d_obs, dby / d_obs);
                let mid_b = [(o1.x + o2.x) / 2.0, (o1.y + o2.y) / 2.0];
                let mid_range_sq = mid_b[0] * mid_b[0] + mid_b[1] * mid_b[1];
                let var_theta = var_d / (d_obs * d_obs);
                let var_pos = var_d / 4.0 + mid_range_sq * var_theta;
                let hs = self.metric.heading_scale;
                let base_weight = 1.0 / (2.0 * var_pos + hs * hs * var_theta);
                for mp in self.index.compatible(o1.label, o2.label, d_obs, tol) {
                    let residual = (mp.distance - d_obs) / sigma_d;
                    // a Cauchy-shaped likelihood of the distance residual
                    let weight = base_weight / (1.0 + 0.5 * residual * residual);
                    // (map i -> obs 1, map j -> obs 2); for a same-label pair
                    // also the mirrored ordering, direction reversed
                    let n_orders = if same { 2 } else { 1 };
                    for order in 0..n_orders {
                        let (m1, m2, sign, angle_w) = if order == 0 {
                            (mp.i, mp.j, 1.0, mp.angle)
                        } else {
                            (mp.j, mp.i, -1.0, mp.angle + core::f64::consts::PI)
                        };
                        let (cw, sw) = (sign * mp.dir[0], sign * mp.dir[1]);
                        // R(theta) = R(angle_w) R(heading_body)^T, no trigonometry
                        let c = cw * cb + sw * sb;
                        let s = sw * cb - cw * sb;
                        let pose = Pose::new(
                            mp.mid[0] - (c * mid_b[0] - s * mid_b[1]),
                            mp.mid[1] - (s * mid_b[0] + c * mid_b[1]),
                            angle_w - heading_body,
                        );
                        // off the carpet (NaN too): no robot stands there
                        if !(pose.x.abs() <= self.area[0] && pose.y.abs() <= self.area[1]) {
                            continue;
                        }
                        if self.hyps.len() == self.hyps.capacity() {
                            self.truncated = true;
                            self.counters.count(RejectReason::HypothesesTruncated);
                            continue;
                        }
                        self.hyps.push(PairHypothesis {
                            pose,
                            weight,
                            obs: [i1 as u8, i2 as u8],
                            map: [m1, m2],
                        });
                    }
                }
            }
        }
    }

    /// The re-centred local cluster around `prior`, refined; `None` when no
    /// hypothesis lies within `delta_t` of the prior.
    pub fn cluster(&mut self, prior: &Pose) -> Option<LocalEstimate> {
        let total = self.hyps.len() as u32;
        // every round works on the hypotheses of the first window
        let r2 = self.cfg.delta_t * self.cfg.delta_t;
        self.near.clear();
        for (k, h) in self.hyps.iter().enumerate() {
            if self.metric.distance_sq(&h.pose, prior) < r2 {
                self.near.push(k as u32);
            }
        }
        let mut center = *prior;
        let mut radius = self.cfg.delta_t;
        let mut found: Option<(Pose, f64, u32)> = None;
        for _ in 0..self.cfg.cluster_rounds {
            let r2 = radius * radius;
            let mut mean = PoseMean::new();
            for &k in &self.near {
                let h = &self.hyps[k as usize];
                if self.metric.distance_sq(&h.pose, &center) < r2 {
                    mean.add(&h.pose, h.weight);
                }
            }
            let Some(m) = mean.mean() else { break };
            center = m;
            found = Some((m, radius, mean.count()));
            radius = (radius * self.cfg.cluster_shrink).max(self.cfg.cluster_min_radius);
        }
        let (mean_pose, window, support) = found?;
        let mut estimate = LocalEstimate {
            pose: mean_pose,
            cov: self.spread_covariance(&mean_pose, window, support),
            support,
            total,
            associated: 0,
        };
        if self.cfg.refine
            && let Some((pose, cov, n)) = self.refine(prior)
        {
            estimate.pose = pose;
            estimate.cov = cov;
            estimate.associated = n;
        }
        Some(estimate)
    }
}

#[cfg(test)]
mod tests;
