//! The camera's online calibration: range scale, bearing (yaw) offset,
//! frame latency and ground-projection tilt, learned from the frames whose
//! pose is confirmed and applied where the detections enter CLAP
//! (`[calibration]`, docs/calibration.md).
//!
//! The camera model: a feature at true body-frame point `b` at the frame's
//! *exposure* is detected at `k R(beta) b` (plus noise), and the frame is
//! stamped `L` after its exposure. Each quantity is told by its own
//! evidence, which the others do not bias:
//!
//! * **`k`**, from the distances between the frame's matched detections:
//!   `|m_i - m_j| = k |l_i - l_j|` whatever the pose (a rotation and a
//!   translation keep distances), so even a mirrored pose teaches the right
//!   scale. One sample per pair whose map distance is over 1 m: the
//!   detections' separation *along* the direction the fix expects it in
//!   (the noise across it would lengthen it by `var / 2d`, a bias of
//!   +0.5 % under +-0.5 m noise), weighted by the inverse variance of the
//!   pair's distance with the frame's sigma share at the *expected*
//!   ranges (at the measured ones, pairs measured short would weigh more,
//!   by up to nine times across a step of the vision model's range bands:
//!   a bias the other way).
//! * **`beta`**, from motion: a rotation of every detection about the body
//!   origin is a heading error of the fix and nothing else, so no single
//!   frame shows it. But the fixes *move* in the direction the robot walks,
//!   while their heading is `beta` off it. Between a fix `j` and a fix `k`
//!   `bearing_baseline_s` later, the odometry's displacement, turned into
//!   the field by the fixes' heading against the odometry's, points
//!   `beta` away from the fixes' own displacement. Only the odometry's
//!   relative motion over the baseline is used (its drift over minutes
//!   does not matter). One sample per fix, against the fix nearest one
//!   baseline earlier; a baseline with a stop in it (less than a third of
//!   its odometry displacement on either side of its middle) teaches
//!   nothing: what the odometry creeps while standing or turning on the
//!   spot is no direction of walking. The odometry's own direction error
//!   (its lateral velocity error) is what limits this estimate.
//! * **`L`**, from turning: a frame shows the heading of its exposure,
//!   `theta(t - L) = theta(t) - omega L`, so the fixes' heading against the
//!   odometry's heading at the stamp falls by `L` per rad/s of yaw rate.
//!   Both are high-passed (`latency_highpass_s`) because that difference
//!   also drifts slowly with the odometry; the regression slope is `-L`.
//!   Both are also low-passed first ([`LATENCY_LOWPASS_S`], two stages),
//!   so the evidence is the turns of the walk and not the gait: a walking
//!   torso yaws back and forth once per stride, and whatever else the gait
//!   does to the fixes in the same rhythm (the torso's roll tilting a
//!   monocular ground projection sideways) is a heading error in step with
//!   that yaw rate, which the regression would take for latency (on a
//!   walk with a torso yaw of +-1.5 degrees and a roll of +-2 degrees in
//!   step with it, 100 ms learned for 45 ms).
//!
//! * **`kappa`**, the tilt a monocular detector leaves in its ground
//!   projection when it takes the camera for level (the inverse of the
//!   height it assumes; 0 for stereo depth): a body leaning by `t` towards
//!   a detection makes its range read `r / (1 - kappa r t)` ([`undo_tilt`];
//!   the tilt from the odometry's orientation at the exposure,
//!   [`tilt_of`]). From the matched detections' ranges against the map's
//!   under the prior (the frame's own fix would move with them).
//!
//! Evidence is averaged in batches of `batch_s` with a memory of
//! `memory_s`, every sample weighted by its inverse variance; an
//! estimate's standard deviation is its inverse information scaled by the
//! batches' scatter against their weights (for the bearing and the
//! latency, whose samples are correlated over longer than a batch,
//! [`CORRELATION_S`] of batches count as one). A value is
//! *applied* as the inverse-variance blend of its prior (the identity, or
//! the persisted file) and the data's estimate once that has `min_batches`
//! batches and lies `significance` standard deviations from the prior
//! (a linear share of the blend in between), bounded by `limits`: on an
//! exact camera the estimates' noise moves nothing. The estimator learns
//! only from confirmed frames (localized, not fallen, no candidates, for
//! `settle_s` since any of those, with a refined fix of at least three
//! associations), so a lost or kidnapped pose teaches nothing; a gap clears
//! the baselines and the high-pass.
//!
//! The residual spread of the matched detections under the fix (normalised
//! by the vision model's sigma, per degree of freedom) gives the factor on
//! that sigma (`adapt_sigma`, bounded to 0.7-2).
//!
//! Nothing here allocates after [`Calibrator::new`].

use claploc_geometry::frame::{Body, Odometry};
use claploc_geometry::{Pose, angle_diff};
use rt_config::CalibrationConfig;
use running::Running;
use shared_types::queue::BoundedQueue;

/// Index of the range scale in the arrays of three.
pub const SCALE: usize = 0;
/// Index of the bearing offset.
pub const BEARING: usize = 1;
/// Index of the frame latency.
pub const LATENCY: usize = 2;
/// Index of the tilt left in the ground projection (1 / m).
pub const TILT: usize = 3;
/// Quantities estimated: range scale, bearing offset, latency, tilt.
pub const QUANTITIES: usize = 4;

/// The identity calibration: scale 1, no offset, no latency, no tilt.
pub const IDENTITY: [f64; QUANTITIES] = [1.0, 0.0, 0.0, 0.0];

/// Fixes kept for the bearing baselines (1.5 default baselines at 57 Hz).
const RING: usize = 512;
/// Shortest map distance of a pair that teaches the scale, m.
const MIN_PAIR_M: f64 = 1.0;
/// Span over which the odometry's yaw rate is taken, s.
const RATE_SPAN_S: f64 = 0.04;
/// Smallest high-passed yaw rate that teaches the latency, rad/s.
const MIN_RATE: f64 = 0.02;
/// Memory of the sigma factor, s (shorter than the calibration's: the
/// spread follows the scale's convergence).
const SIGMA_MEMORY_S: f64 = 60.0;
/// Bounds of the sigma factor.
const SIGMA_BOUNDS: (f64, f64) = (0.7, 2.0);
/// Relative odometry error over one baseline (lateral, as a share of the
/// distance): the floor of one bearing sample's variance (an InEKF's
/// direction over a few metres is good to about a degree), shared by the
/// baselines of one stretch until the blocks' scatter tells how much the
/// odometry's direction really errs.
const ODOMETRY_SHARE: f64 = 0.02;
/// A bearing sample's baseline lies within these shares of
/// `bearing_baseline_s`.
const LAG_RANGE: (f64, f64) = (0.75, 1.25);
/// Largest scatter of single bearing samples about their mean, in their
/// own standard deviations (root mean square), for the bearing to be
/// learned at all: beyond it the odometry does not hold its direction over
/// the baseline. The fixes' noise is in each sample's variance, so noisy
/// fixes (a realistic camera's decimetre scatter makes single samples
/// scatter by about 5 degrees) scatter by about one; the paper's simulated
/// odometry noise scatters them by several.
const MAX_BEARING_SCATTER: f64 = 2.0;
/// Each half of a bearing baseline must hold at least this share of its
/// odometry displacement (a stop in it teaches nothing).
const HALF_SHARE: f64 = 0.35;
/// Time over which the samples of each estimate are correlated, s (scale,
/// bearing, latency): the correlated detection noise for all, the
/// consecutive baselines' shared fixes for the bearing, the high-pass for
/// the latency. So many batches count as one independent sample in the
/// standard deviations.
pub const CORRELATION_S: [f64; QUANTITIES] = [0.5, 1.0, 1.0, 0.5];
/// Smallest tilt towards a detection that teaches the tilt coefficient,
/// rad.
const MIN_TILT: f64 = 0.002;
/// Shortest range of a detection that teaches the tilt coefficient, m.
const MIN_TILT_RANGE_M: f64 = 1.0;
/// Closed blocks before their scatter gives an estimate's standard
/// deviation ([`Running::estimate`]).
pub(super) const MIN_BLOCKS: f64 = 4.0;
/// Largest change of the applied latency per batch, s: frames stay in order.
const LATENCY_STEP_S: f64 = 0.005;
/// Time constant of each of the two low-pass stages the latency's heading
/// difference and yaw rate go through, s: a gait's yaw rhythm (once per
/// stride, 0.8-1.7 Hz) keeps 5-20 % of its amplitude, a turn of a few
/// seconds (0.1-0.3 Hz) 64-94 %.
pub const LATENCY_LOWPASS_S: f64 = 0.4;

/// A value with its standard deviation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard deviation.
    pub std: f64,
}

/// What the estimator says now ([`Calibrator::state`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationState {
    /// The data's estimates (`None` before `min_batches`), by [`SCALE`],
    /// [`BEARING`], [`LATENCY`], [`TILT`].
    pub estimate: [Option<Estimate>; QUANTITIES],
    /// The values applied to the frames, with their standard deviations
    /// (prior and data blended).
    pub applied: [Estimate; QUANTITIES],
    /// Batches of evidence behind each estimate (decayed by the memory, so
    /// a count of the recent past).
    pub batches: [u32; QUANTITIES],
    /// The factor on the vision model's sigma.
    pub sigma_factor: f64,
    /// Frames that taught the estimator.
    pub frames_used: u64,
    /// True when the last frame taught nothing (no confirmed pose, settling
    /// after a reset or a fall, or no refined fix).
    pub frozen: bool,
}

/// One matched detection of the frame, as the estimator takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Match {
    /// The detection as CLAP saw it (corrected), body frame, m.
    pub obs: [f64; 2],
    /// The vision model's per-axis sigma at its range, m (not adapted).
    pub sigma: f64,
    /// The map landmark it was associated with, field frame, m.
    pub map: [f64; 2],
}

/// The body's attitude at a frame's exposure, for the tilt coefficient.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attitude {
    /// The body's tilt ([`tilt_of`]).
    pub tilt: [f64; 2],
    /// The prior pose at the exposure (the fused pose carried there),
    /// field frame: the tilt's residuals are taken under it.
    pub prior: Pose,
}

/// A confirmed fix kept for the bearing baselines.
#[derive(Debug, Clone, Copy, Default)]
struct Fix {
    /// Exposure time (stamp minus the applied latency), s.
    t: f64,
    /// Position (from the corrected detections), field frame.
    p: [f64; 2],
    /// Heading as the raw detections give it (the applied offset undone).
    theta: f64,
    /// Position variance (mean of the two axes), m^2, and heading variance.
    var_p: f64,
    var_theta: f64,
    /// The odometry at the exposure.
    odometry: Pose,
    /// The alignment odometry -> field at this fix (unwrapped along the
    /// ring), the sums of the alignments and heading variances of the ring's
    /// fixes up to this one, and its number.
    align: f64,
    align_sum: f64,
    var_sum: f64,
    n: u64,
}

/// A detection `m` (body frame) with the camera model's errors taken out:
/// `R(-beta) m / k` for range scale `k` and bearing offset `beta` (rad).
/// The one formula the local node and the offline baselines correct with.
pub fn undo_camera_error(m: [f64; 2], k: f64, beta: f64) -> [f64; 2] {
    let (s, c) = (-beta).sin_cos();
    [(c * m[0] - s * m[1]) / k, (s * m[0] + c * m[1]) / k]
}

/// Where the applied value of each quantity stays: the range scale within
/// `1 +- calibration.limits[0]`, the bearing within `+- limits[1]` (rad), the
/// latency in `[0, limits[2]]` (s), the tilt in `[0, tilt_limit]` (1/m).
/// The local node and the baselines' calibration file hold their values
/// there alike.
pub fn bounds(cfg: &CalibrationConfig) -> ([f64; QUANTITIES], [f64; QUANTITIES]) {
    let l = cfg.limits;
    (
        [1.0 - l[0], -l[1], 0.0, 0.0],
        [1.0 + l[0], l[1], l[2], cfg.tilt_limit],
    )
}

/// The prior standard deviation of quantity `i` in `cfg`.
pub fn prior_std(cfg: &CalibrationConfig, i: usize) -> f64 {
    if i == TILT {
        cfg.tilt_prior_std
    } else {
        cfg.prior_std[i]
    }
}

/// The estimator; see the module doc.
#[derive(Debug, Clone)]
pub struct Calibrator {
    cfg: CalibrationConfig,
    prior: [Estimate; QUANTITIES],
    running: [Running; QUANTITIES],
    sigma: Running,
    applied: [Estimate; QUANTITIES],
    sigma_factor: f64,
    ring: BoundedQueue<Fix, RING>,
    /// High-pass means of the heading difference and the yaw rate, and
    /// the time of the last sample.
    highpass: Option<(f64, f64, f64)>,
    /// The two low-pass stages of the heading difference and the yaw rate
    /// (before the high-pass), and the time of the last sample.
    lowpass: Option<([[f64; 2]; 2], f64)>,
    /// Until when frames teach nothing.
    settled_after: f64,
    frozen: bool,
    frames_used: u64,
}

impl Calibrator {
    /// An estimator for `cfg` starting from `prior` (value and standard
    /// deviation of each; `None`: the identity with `cfg.prior_std`).
    pub fn new(cfg: &CalibrationConfig, prior: Option<[Estimate; QUANTITIES]>) -> Self {
        let prior = prior.unwrap_or(core::array::from_fn(|i| Estimate {
            value: IDENTITY[i],
            std: prior_std(cfg, i),
        }));
        let mut c = Self {
            cfg: cfg.clone(),
            prior,
            running: [Running::default(); QUANTITIES],
            sigma: Running::default(),
            applied: prior,
            sigma_factor: 1.0,
            ring: BoundedQueue::new(),
            highpass: None,
            lowpass: None,
            settled_after: f64::NEG_INFINITY,
            frozen: true,
            frames_used: 0,
        };
        c.update_applied(true);
        c
    }

    /// True when the calibration is learned and applied.
    pub fn enabled(&self) -> bool {
        self.cfg.enabled
    }

    /// The applied values, by [`SCALE`], [`BEARING`], [`LATENCY`], [`TILT`].
    pub fn applied(&self) -> [f64; QUANTITIES] {
        self.applied.map(|e| e.value)
    }

    /// The factor on the vision model's sigma.
    pub fn sigma_factor(&self) -> f64 {
        self.sigma_factor
    }

    /// A detection corrected with the applied calibration:
    /// `R(-beta) m / k`.
    pub fn correct(&self, m: [f64; 2]) -> [f64; 2] {
        let [k, beta, _, _] = self.applied();
        undo_camera_error(m, k, beta)
    }

    /// A detection corrected with the applied calibration, the body's
    /// tilt at the exposure ([`tilt_of`]) included: [`Self::correct`],
    /// then [`undo_tilt`].
    pub fn correct_tilted(&self, m: [f64; 2], tilt: [f64; 2]) -> [f64; 2] {
        undo_tilt(self.correct(m), self.applied[TILT].value, tilt)
    }

    /// The pose is not confirmed at `t` (reset, fall, candidates, not
    /// localized, odometry restarted): frames teach nothing until
    /// `settle_s` after the last such moment.
    pub fn unsettle(&mut self, t: f64) {
        self.settled_after = t + self.cfg.settle_s;
        self.interrupt();
    }

    fn interrupt(&mut self) {
        self.ring.clear();
        self.highpass = None;
        self.lowpass = None;
        for r in &mut self.running {
            r.interrupt();
        }
        self.frozen = true;
    }

    /// One frame stamped `stamp` (s): its fix (pose from the corrected
    /// detections, its covariance) and matched detections when the frame
    /// confirmed a pose, the odometry at its exposure and at the stamp
    /// (and `RATE_SPAN_S` before it) when known. Returns true when a batch
    /// closed (the applied values may have changed).
    pub fn frame(
        &mut self,
        stamp: f64,
        fix: Option<(&Pose, &[f64; 9])>,
        matches: &[Match],
        attitude: Option<Attitude>,
        odometry: &claploc_geometry::PoseHistory<Odometry, Body>,
    ) -> bool {
        if !self.cfg.enabled {
            return false;
        }
        let Some((pose, cov)) = fix.filter(|_| stamp >= self.settled_after && matches.len() >= 3)
        else {
            // a frame without a fix breaks no baseline, but teaches nothing
            self.frozen = true;
            return false;
        };
        self.frozen = false;
        self.frames_used += 1;
        let applied = self.applied();
        let mut closed = false;
        closed |= self.learn_scale(stamp, pose, matches, applied[SCALE]);
        closed |= self.learn_sigma(stamp, pose, matches);
        if let Some(a) = attitude {
            closed |= self.learn_tilt(stamp, &a, matches, applied[TILT]);
        }
        let fix = Fix {
            t: stamp - applied[LATENCY],
            p: [pose.x, pose.y],
            theta: claploc_geometry::wrap_angle(pose.theta - applied[BEARING]),
            var_p: 0.5 * (cov[0] + cov[4]).max(0.0),
            var_theta: cov[8].max(0.0),
            ..Fix::default()
        };
        // a frame may be stamped just after the newest odometry sample:
        // that sample stands for it (at most one odometry period off)
        if let Some(o) = odometry.at_or_carried(fix.t, odometry) {
            closed |= self.learn_bearing(Fix {
                odometry: o.pose(),
                ..fix
            });
        }
        // the yaw rate over the last RATE_SPAN_S the odometry covers
        let newest = odometry.newest().map_or(stamp, |(t, _)| t.min(stamp));
        if let (Some(now), Some(end), Some(start)) = (
            odometry.at_or_carried(stamp, odometry),
            odometry.at(newest),
            odometry.at(newest - RATE_SPAN_S),
        ) {
            let rate = angle_diff(end.pose().theta, start.pose().theta) / RATE_SPAN_S;
            let diff = angle_diff(fix.theta, now.pose().theta);
            closed |= self.learn_latency(stamp, diff, rate, fix.var_theta);
        }
        if closed {
            self.update_applied(false);
        }
        closed
    }

    fn learn_scale(&mut self, t: f64, pose: &Pose, matches: &[Match], k_applied: f64) -> bool {
        let current = self.applied[SCALE].value;
        // the frame's sigma as a share of the range (one number: a sigma
        // of each detection's measured range would weigh the pairs measured
        // short more, and the model's range bands make that a step)
        let share = matches
            .iter()
            .map(|m| m.sigma / m.obs[0].hypot(m.obs[1]).max(MIN_PAIR_M))
            .sum::<f64>()
            / matches.len().max(1) as f64;
        // where the fix expects each detection (body frame), and that sigma
        // at its expected range
        let expected = |m: &Match| {
            let e = pose.inverse_transform_point(m.map);
            (e, share * e[0].hypot(e[1]).max(MIN_PAIR_M))
        };
        let mut closed = false;
        for (i, a) in matches.iter().enumerate() {
            let (ea, sa) = expected(a);
            for b in &matches[i + 1..] {
                let dl = (a.map[0] - b.map[0]).hypot(a.map[1] - b.map[1]);
                if dl < MIN_PAIR_M {
                    continue;
                }
                let (eb, sb) = expected(b);
                // the raw separation along the expected direction (the
                // corrected one times the applied scale)
                let u = [(ea[0] - eb[0]) / dl, (ea[1] - eb[1]) / dl];
                let dm = k_applied * (u[0] * (a.obs[0] - b.obs[0]) + u[1] * (a.obs[1] - b.obs[1]));
                let var = (sa * sa + sb * sb) / (dl * dl);
                let x = dm / dl;
                // a wrong association is no evidence
                if (x - current).abs() > (5.0 * var.sqrt()).max(0.05) {
                    continue;
                }
                closed |= self.running[SCALE].add(
                    t,
                    x,
                    var.recip(),
                    self.batches(SCALE),
                    self.cfg.memory_s,
                );
            }
        }
        closed
    }

    fn learn_sigma(&mut self, t: f64, pose: &Pose, matches: &[Match]) -> bool {
        let dof = 2 * matches.len() as i64 - 3;
        if dof < 3 {
            return false;
        }
        let chi2: f64 = matches
            .iter()
            .map(|m| {
                let w = pose.transform_point(m.obs);
                ((w[0] - m.map[0]).powi(2) + (w[1] - m.map[1]).powi(2)) / (m.sigma * m.sigma)
            })
            .sum();
        let dof = dof as f64;
        let closed = self
            .sigma
            .add(t, chi2 / dof, dof, [self.cfg.batch_s; 2], SIGMA_MEMORY_S);
        if closed
            && self.cfg.adapt_sigma
            && let Some(e) = self.sigma.estimate(self.cfg.min_batches, 1.0, 1.0, 0.0)
        {
            self.sigma_factor = e.value.sqrt().clamp(SIGMA_BOUNDS.0, SIGMA_BOUNDS.1);
        }
        closed
    }

    /// The tilt coefficient from the matched detections' ranges against
    /// the map's under the prior: a detection read at `r'` for a true `r`
    /// under a tilt `t` towards it says `1/r - 1/r' = kappa t`
    /// ([`undo_tilt`]); `r'` is the range before the applied tilt
    /// correction (undone from the corrected detection). Under the frame's
    /// own fix most of it would be gone: a pitch moves every detection
    /// ahead outwards, and the fix moves back with them.
    fn learn_tilt(&mut self, t: f64, a: &Attitude, matches: &[Match], kappa_applied: f64) -> bool {
        let (pose, tilt) = (&a.prior, a.tilt);
        let mut closed = false;
        for m in matches {
            let r_seen = m.obs[0].hypot(m.obs[1]);
            if r_seen < MIN_TILT_RANGE_M {
                continue;
            }
            let towards = (tilt[0] * m.obs[0] + tilt[1] * m.obs[1]) / r_seen;
            let undo = 1.0 - kappa_applied * r_seen * towards;
            // (beyond 2 the correction was not applied: `undo_tilt` leaves
            // such a detection as it came)
            if towards.abs() < MIN_TILT || !(0.5..=2.0).contains(&undo) {
                continue;
            }
            let r_raw = r_seen / undo;
            let e = pose.inverse_transform_point(m.map);
            let r = e[0].hypot(e[1]).max(MIN_TILT_RANGE_M);
            let y = r.recip() - r_raw.recip();
            // the range's sigma through 1/r
            let var = (m.sigma * m.sigma / r_raw.powi(4)).max(1e-12);
            closed |= self.running[TILT].add(
                t,
                y / towards,
                towards * towards / var,
                self.batches(TILT),
                self.cfg.memory_s,
            );
        }
        closed
    }

    fn learn_bearing(&mut self, mut k: Fix) -> bool {
        let baseline = self.cfg.bearing_baseline_s;
        // keep the fixes of the longest baseline
        while self
            .ring
            .pop_front_if(|f| f.t < k.t - LAG_RANGE.1 * baseline)
            .is_some()
        {}
        // the alignment odometry -> field (the raw fixes' heading against
        // the odometry's), unwrapped and summed along the ring
        let a = angle_diff(k.theta, k.odometry.theta);
        let (last_align, last_sum, last_sum_var, last_n) = self
            .ring
            .as_slice()
            .last()
            .map_or((a, 0.0, 0.0, 0), |f| (f.align, f.align_sum, f.var_sum, f.n));
        k.align = last_align + angle_diff(a, last_align);
        k.align_sum = last_sum + k.align;
        k.var_sum = last_sum_var + k.var_theta;
        k.n = last_n + 1;
        let sample = self.bearing_sample(&k);
        self.ring.push(k);
        sample.is_some_and(|(x, var)| {
            self.running[BEARING].add(
                k.t,
                x,
                var.recip(),
                self.batches(BEARING),
                self.cfg.memory_s,
            )
        })
    }

    /// The bearing sample of fix `k` against the ring's fix nearest one
    /// baseline before it: the offset and its variance.
    fn bearing_sample(&self, k: &Fix) -> Option<(f64, f64)> {
        let baseline = self.cfg.bearing_baseline_s;
        let ring = self.ring.as_slice();
        let target = k.t - baseline;
        let i = ring.partition_point(|f| f.t < target);
        let jj = match (i.checked_sub(1), ring.get(i)) {
            (Some(a), Some(b)) if (ring[a].t - target).abs() <= (b.t - target).abs() => a,
            (_, Some(_)) => i,
            (Some(a), None) => a,
            (None, None) => return None,
        };
        let j = &ring[jj];
        let lag = k.t - j.t;
        if !(LAG_RANGE.0 * baseline..=LAG_RANGE.1 * baseline).contains(&lag) {
            return None;
        }
        let d_fix = [k.p[0] - j.p[0], k.p[1] - j.p[1]];
        let d_odo = [k.odometry.x - j.odometry.x, k.odometry.y - j.odometry.y];
        let len = d_fix[0].hypot(d_fix[1]);
        let len_odo = d_odo[0].hypot(d_odo[1]);
        if len < self.cfg.min_baseline_m || len_odo < self.cfg.min_baseline_m {
            return None;
        }
        // a stop within the baseline: one half barely moved
        let middle = 0.5 * (j.t + k.t);
        let m = ring.get(jj + ring[jj..].partition_point(|f| f.t < middle))?;
        let first = (m.odometry.x - j.odometry.x).hypot(m.odometry.y - j.odometry.y);
        let second = (k.odometry.x - m.odometry.x).hypot(k.odometry.y - m.odometry.y);
        if first.min(second) < HALF_SHARE * len_odo {
            return None;
        }
        // the mean alignment over the baseline's fixes, j to k
        let count = (k.n - j.n + 1) as f64;
        let align = (k.align_sum - j.align_sum + j.align) / count;
        let var_align = (k.var_sum - j.var_sum + j.var_theta) / (count * count);
        let predicted = align + d_odo[1].atan2(d_odo[0]);
        let x = angle_diff(d_fix[1].atan2(d_fix[0]), predicted);
        let var = (j.var_p + k.var_p) / (len * len) + var_align + ODOMETRY_SHARE * ODOMETRY_SHARE;
        // a slip or a bad fix: beyond the limit and five of its standard
        // deviations from the prior (not from the applied value, which
        // would hold on to whatever early noise put there)
        let prior = self.prior[BEARING].value;
        let off = angle_diff(x, prior);
        if off.abs() > self.cfg.limits[BEARING] + 5.0 * var.sqrt() {
            return None;
        }
        Some((prior + off, var))
    }

    /// The heading difference and the yaw rate through the two low-pass
    /// stages ([`LATENCY_LOWPASS_S`]): the same linear filter on both keeps
    /// `d = -L r` and takes out the gait's rhythm.
    fn band_limit(&mut self, t: f64, diff: f64, rate: f64) -> (f64, f64) {
        let Some((mut stages, last)) = self.lowpass else {
            self.lowpass = Some(([[diff, rate]; 2], t));
            return (diff, rate);
        };
        let a = 1.0 - (-(t - last).max(0.0) / LATENCY_LOWPASS_S).exp();
        let mut input = [diff, rate];
        for s in &mut stages {
            s[0] = claploc_geometry::wrap_angle(s[0] + a * angle_diff(input[0], s[0]));
            s[1] += a * (input[1] - s[1]);
            input = *s;
        }
        self.lowpass = Some((stages, t));
        (input[0], input[1])
    }

    fn learn_latency(&mut self, t: f64, diff: f64, rate: f64, var_theta: f64) -> bool {
        let (diff, rate) = self.band_limit(t, diff, rate);
        let Some((m_diff, m_rate, last)) = self.highpass else {
            self.highpass = Some((diff, rate, t));
            return false;
        };
        let a = 1.0 - (-(t - last).max(0.0) / self.cfg.latency_highpass_s).exp();
        let d = angle_diff(diff, m_diff);
        let r = rate - m_rate;
        self.highpass = Some((m_diff + a * d, m_rate + a * r, t));
        if r.abs() < MIN_RATE {
            return false;
        }
        let var = var_theta.max(1e-8);
        // d = -L r + noise: the sample -d / r with weight r^2 / var
        self.running[LATENCY].add(
            t,
            -d / r,
            r * r / var,
            self.batches(LATENCY),
            self.cfg.memory_s,
        )
    }

    fn update_applied(&mut self, first: bool) {
        let (lo, hi) = bounds(&self.cfg);
        for i in 0..QUANTITIES {
            let p = self.prior[i];
            // an unlearned bearing or tilt keeps its prior (its estimate
            // is still kept and published)
            let learned = match i {
                BEARING => self.cfg.learn_bearing,
                TILT => self.cfg.learn_tilt,
                _ => true,
            };
            let blended = match self.data_estimate(i).filter(|_| learned) {
                Some(d) => {
                    let (wp, wd) = (p.std.powi(-2), d.std.powi(-2));
                    // the data's share: none until it lies `significance`
                    // standard deviations from the prior
                    let [from, full] = self.cfg.significance;
                    let z = (d.value - p.value).abs() / d.std;
                    let share = ((z - from) / (full - from)).clamp(0.0, 1.0);
                    let value = (wp * p.value + wd * d.value) / (wp + wd);
                    let std = (wp + wd).recip().sqrt();
                    Estimate {
                        value: p.value + share * (value - p.value),
                        std: p.std + share * (std - p.std),
                    }
                }
                None => p,
            };
            let mut value = blended.value.clamp(lo[i], hi[i]);
            if i == LATENCY && !first {
                let now = self.applied[i].value;
                value = value.clamp(now - LATENCY_STEP_S, now + LATENCY_STEP_S);
            }
            self.applied[i] = Estimate {
                value,
                std: blended.std,
            };
        }
    }

    /// The data's estimate `i`, if it has one: enough independent samples
    /// and, for the bearing, samples that agree to [`MAX_BEARING_SCATTER`].
    fn data_estimate(&self, i: usize) -> Option<Estimate> {
        let r = &self.running[i];
        if i == BEARING
            && r.normalized_scatter()
                .is_none_or(|s| s > MAX_BEARING_SCATTER)
        {
            return None;
        }
        r.estimate(
            self.cfg.min_batches,
            self.per_sample(i),
            self.block_s(i) / self.cfg.batch_s,
            if i == BEARING {
                ODOMETRY_SHARE * ODOMETRY_SHARE
            } else {
                0.0
            },
        )
    }

    /// The span of a block of estimate `i`, s: for the bearing one
    /// baseline (the baselines of one stretch share its odometry error),
    /// else its correlation time ([`CORRELATION_S`]).
    fn block_s(&self, i: usize) -> f64 {
        let c = CORRELATION_S[i].max(self.cfg.batch_s);
        if i == BEARING {
            c.max(self.cfg.bearing_baseline_s)
        } else {
            c
        }
    }

    /// The batch and block spans of estimate `i`, s.
    fn batches(&self, i: usize) -> [f64; 2] {
        [self.cfg.batch_s, self.block_s(i)]
    }

    /// Batches per independent sample of estimate `i` ([`CORRELATION_S`]).
    fn per_sample(&self, i: usize) -> f64 {
        (CORRELATION_S[i] / self.cfg.batch_s).max(1.0)
    }

    /// The estimator's state.
    pub fn state(&self) -> CalibrationState {
        CalibrationState {
            estimate: core::array::from_fn(|i| self.data_estimate(i)),
            applied: self.applied,
            batches: self.running.map(|r| r.n.round() as u32),
            sigma_factor: self.sigma_factor,
            frames_used: self.frames_used,
            frozen: self.frozen,
        }
    }
}

mod running;
mod tilt;
pub use tilt::{TiltHistory, tilt_of, undo_tilt};
#[cfg(test)]
mod tests;
