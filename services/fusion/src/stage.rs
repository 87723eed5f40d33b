//! The merge stage (paper Fig. 2, "Merge Estimates"): the pose track (the
//! particle filter, or Alg. 1's direct replacement), bootstrapping without
//! an initial pose, the reset policy against the global verifier, resets
//! from outside (to one pose or to several candidates), and fall handling.
//! The fusion process and the offline runner both drive this one struct.
//!
//! A reset to several candidate poses ([`FusionStage::set_candidates`], a
//! penalty return to either sideline) is undecided until a supported
//! verifier centroid lies within [`CANDIDATE_GATE_M`] of a candidate
//! (carried with the odometry): the pose is set to that centroid at once,
//! without the merge policy's confirmation. Until then the prior is the
//! candidates (the verifier picks the centroid nearest any of them: the
//! mirror image of the true pose lies in the other half, far from all of
//! them), the output carries `pose_status::CANDIDATES`, and the pose is the
//! likeliest candidate's, tracked by the local estimates. These do not
//! decide: they are made around the likeliest candidate, and a few
//! scattered hypotheses near a wrong one would make it the only one left.

use crate::merge::{Decision, MergePolicy};
use crate::odometry_scale::OdometryScale;
use crate::{Measurement, ParticleFilter};
use claploc_geometry::frame::{FieldPose, Motion, OdometryPose};
use claploc_geometry::{Pose, PoseMetric};
use global_verifier::{GlobalResult, Prior, nearest_to_candidates};
use rt_config::{Config, MergeConfig, StartPrior};
use shared_types::{MAX_RESET_POSES, pose_status};

/// How far (in the clustering metric, m; the heading counts
/// `clap.heading_scale` m per rad) a verifier centroid may be from a
/// candidate of a multi-pose reset to decide it.
pub const CANDIDATE_GATE_M: f64 = 1.0;

/// The candidates of a multi-pose reset, as given, and the odometry pose
/// when they were given (they are carried from it; before any odometry,
/// from the first sample).
#[derive(Debug, Clone, Copy)]
struct Candidates {
    poses: [Pose; MAX_RESET_POSES],
    count: usize,
    odometry: Option<OdometryPose>,
}

/// How the pose is kept between and across local estimates.
enum Track {
    /// Alg. 1 alone: the local estimate replaces the pose.
    Direct(Option<(Pose, [f64; 9])>),
    /// The particle filter.
    Filter(Box<ParticleFilter>),
}

/// What the stage outputs at an odometry sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StageOutput {
    /// Pose, field frame (the origin while not localized).
    pub pose: Pose,
    /// Covariance, row-major 3x3 (m, m, rad).
    pub cov: [f64; 9],
    /// [`pose_status`] bits.
    pub status: u32,
    /// Support of the last local estimate used.
    pub local_support: u32,
    /// Support of the last global centroid chosen.
    pub global_support: u32,
    /// Resets since start.
    pub resets: u32,
}

/// The merge stage.
pub struct FusionStage {
    track: Track,
    policy: MergePolicy,
    metric: PoseMetric,
    merge: MergeConfig,
    candidates: Option<Candidates>,
    start_prior: StartPrior,
    odometry_only_after: f64,
    last_odometry: Option<OdometryPose>,
    /// The odometry's learned distance scale; the track moves with the
    /// corrected odometry it gives.
    odometry_scale: OdometryScale,
    now: f64,
    last_local_t: f64,
    local_support: u32,
    global_support: u32,
    resets: u32,
    fallen: bool,
    recovering: bool,
    /// Output smoothing: the part of the last corrections not yet shown,
    /// (x, y, heading) in the field frame, decaying with `smoothing_s`.
    offset: [f64; 3],
    smoothing_s: f64,
    smoothing_max: f64,
    smoothing_max_rad: f64,
    last_t: Option<f64>,
}

impl FusionStage {
    /// A stage for the config; `initial` is the pose known at start, if any.
    pub fn new(config: &Config, initial: Option<Pose>) -> Self {
        let track = if config.localize.particle_filter {
            Track::Filter(Box::new(ParticleFilter::new(&config.fusion)))
        } else {
            Track::Direct(None)
        };
        let metric = PoseMetric {
            heading_scale: config.clap.heading_scale,
        };
        let mut stage = Self {
            track,
            policy: MergePolicy::new(&config.merge, metric),
            metric,
            merge: config.merge.clone(),
            candidates: None,
            start_prior: config.localize.start_prior,
            odometry_only_after: config.localize.odometry_only_after_s,
            last_odometry: None,
            odometry_scale: OdometryScale::new(&config.fusion),
            now: 0.0,
            last_local_t: f64::NEG_INFINITY,
            local_support: 0,
            global_support: 0,
            resets: 0,
            fallen: false,
            recovering: false,
            offset: [0.0; 3],
            smoothing_s: config.fusion.smoothing_s,
            smoothing_max: config.fusion.smoothing_max_m,
            smoothing_max_rad: config.fusion.smoothing_max_rad,
            last_t: None,
        };
        if let Some(p) = initial {
            stage.reset_to(&p, None);
        }
        stage
    }

    /// A subsample of the particles into `out`
    /// ([`ParticleFilter::sample_into`]); `false` (and `out` unchanged)
    /// without a particle filter (`localize.particle_filter = false`).
    pub fn particles_into(&self, out: &mut shared_types::Particles) -> bool {
        match &self.track {
            Track::Direct(_) => false,
            Track::Filter(f) => {
                f.sample_into(out);
                true
            }
        }
    }

    /// The odometry's learned distance scale.
    pub fn odometry_scale(&self) -> &OdometryScale {
        &self.odometry_scale
    }

    /// The particle filter's motion noise factor averaged over time since
    /// start, and now ([`ParticleFilter::motion_scale`]; 1 without one).
    pub fn motion_scale(&self) -> (f64, f64) {
        match &self.track {
            Track::Filter(pf) => (pf.mean_motion_scale(), pf.motion_scale()),
            Track::Direct(_) => (1.0, 1.0),
        }
    }

    /// Sensor resets of the particle filter since start (0 without one).
    pub fn sensor_resets(&self) -> u64 {
        match &self.track {
            Track::Filter(pf) => pf.sensor_resets(),
            Track::Direct(_) => 0,
        }
    }

    /// The current pose, `None` while not localized.
    pub fn pose(&self) -> Option<Pose> {
        match &self.track {
            Track::Direct(p) => p.map(|(p, _)| p),
            Track::Filter(f) => f.initialized().then(|| f.estimate().pose),
        }
    }

    /// True from a fall until the verifier has given the heading back.
    pub fn recovering(&self) -> bool {
        self.recovering
    }

    /// Whether a reset to several candidates is not decided yet.
    pub fn undecided(&self) -> bool {
        self.candidates.is_some()
    }

    /// The undecided candidates carried to the last odometry sample.
    fn carried_candidates(&self) -> Option<([Pose; MAX_RESET_POSES], usize)> {
        if !self.undecided() {
            return None;
        }
        let c = self.candidates.as_ref()?;
        let d = match (c.odometry, self.last_odometry) {
            (Some(then), Some(now)) => then.between(&now),
            _ => Motion::origin(),
        };
        let mut out = [Pose::IDENTITY; MAX_RESET_POSES];
        for (o, p) in out.iter_mut().zip(&c.poses[..c.count]) {
            *o = (FieldPose::from_pose(*p) * d).pose();
        }
        Some((out, c.count))
    }

    /// The prior the verifier should choose its centroid with.
    pub fn prior(&self) -> Prior {
        if let Some((poses, n)) = self.carried_candidates() {
            return Prior::Candidates(poses, n);
        }
        match (self.pose(), self.start_prior) {
            (Some(p), _) if self.recovering => Prior::Position(p),
            (Some(p), _) => Prior::Pose(p),
            (None, StartPrior::OwnHalf) => Prior::OwnHalf,
            (None, StartPrior::None) => Prior::None,
        }
    }

    fn reset_direct(&mut self, pose: &Pose, spread: Option<(f64, f64)>) {
        if let Track::Direct(p) = &mut self.track {
            let (sp, sh) = spread.unwrap_or((0.15, 0.05));
            *p = Some((
                *pose,
                [sp * sp, 0.0, 0.0, 0.0, sp * sp, 0.0, 0.0, 0.0, sh * sh],
            ));
        }
    }

    fn reset_to(&mut self, pose: &Pose, spread: Option<(f64, f64)>) {
        match &mut self.track {
            Track::Direct(_) => self.reset_direct(pose, spread),
            Track::Filter(f) => f.reset(pose, spread),
        }
        self.policy.clear();
        self.odometry_scale.restart_span();
        // a reset is a real jump: shown at once
        self.offset = [0.0; 3];
    }

    /// One odometry sample at `t` (s): the odometry-frame pose and whether
    /// the odometry source sees the robot down. Returns true when a fall
    /// begins (the caller clears the verifier's pool: its hypotheses were
    /// carried with a heading that is now lost).
    pub fn odometry(&mut self, t: f64, odometry: &OdometryPose, fallen: bool) -> bool {
        let fall_begins = fallen && !self.fallen;
        self.fallen = fallen;
        self.now = t;
        self.last_odometry = Some(*odometry);
        let last = self.odometry_scale.last_corrected();
        let corrected = self.odometry_scale.correct(t, odometry);
        if let Some(c) = &mut self.candidates
            && c.odometry.is_none()
        {
            c.odometry = Some(*odometry);
        }
        if fall_begins {
            self.begin_fall();
        }
        // while down the body's yaw is ill-defined: the track stays put and
        // is re-anchored to the odometry when the robot is up again
        if fallen {
            if let Track::Filter(f) = &mut self.track {
                f.reanchor(t, &corrected);
            }
            return fall_begins;
        }
        match (&mut self.track, last) {
            (Track::Direct(Some((p, _))), Some(last)) => {
                *p = (FieldPose::from_pose(*p) * last.between(&corrected)).pose();
            }
            (Track::Direct(_), _) => {}
            (Track::Filter(f), _) => f.predict(t, &corrected),
        }
        if let Some(dt) = self.dt_since(t) {
            let k = if self.smoothing_s > 0.0 {
                (-dt / self.smoothing_s).exp()
            } else {
                0.0
            };
            self.offset.iter_mut().for_each(|o| *o *= k);
        }
        self.last_t = Some(t);
        fall_begins
    }

    fn dt_since(&self, t: f64) -> Option<f64> {
        self.last_t.map(|t0| (t - t0).max(0.0))
    }

    fn begin_fall(&mut self) {
        if let Track::Filter(f) = &mut self.track {
            f.widen_heading();
        }
        self.odometry_scale.restart_span();
        self.policy.clear();
        self.recovering = self.pose().is_some();
    }

    /// The odometry source restarted: its first seconds may turn the yaw,
    /// so the particles' heading is widened (no verifier override: the local
    /// estimates pull it back).
    pub fn odometry_restarted(&mut self) {
        if let Track::Filter(f) = &mut self.track {
            f.widen_heading();
        }
        self.odometry_scale.restart_span();
    }

    /// A fall reported from outside (`ResetRequest` of kind fallen).
    pub fn fall_reported(&mut self) {
        self.begin_fall();
    }

    /// A local CLAP estimate of a frame at `t`.
    pub fn local(&mut self, t: f64, m: &Measurement) {
        if self.fallen {
            return;
        }
        let before = self.pose();
        let used = match &mut self.track {
            Track::Direct(p @ Some(_)) => {
                *p = Some((m.pose, m.cov));
                true
            }
            Track::Direct(None) => false,
            Track::Filter(f) => f.update(m),
        };
        if let (Some(b), Some(a)) = (before, self.pose()) {
            // the correction is shown gradually (no 500 Hz step), unless big
            let o = [
                self.offset[0] + b.x - a.x,
                self.offset[1] + b.y - a.y,
                self.offset[2] + claploc_geometry::angle_diff(b.theta, a.theta),
            ];
            let small =
                o[0].hypot(o[1]) <= self.smoothing_max && o[2].abs() <= self.smoothing_max_rad;
            self.offset = if self.smoothing_s > 0.0 && small {
                o
            } else {
                [0.0; 3]
            };
        }
        if used {
            self.local_support = m.support;
            self.last_local_t = t;
            // an estimate of the tracked pose teaches the odometry's scale
            if !self.recovering
                && !self.undecided()
                && let (Some(_), Some(odometry)) = (before, self.last_odometry)
            {
                self.odometry_scale.fix(t, m, &odometry);
            }
        }
    }

    /// The verifier's answer; `prior_support` is its support near the
    /// current pose (on the same pooled hypotheses), `odometry` the odometry
    /// pose at the answer's time. Bootstraps, recovers after a fall, or
    /// applies the merge policy; returns the decision taken.
    pub fn global(
        &mut self,
        g: &GlobalResult,
        prior_support: u32,
        odometry: &OdometryPose,
    ) -> Decision {
        if let Some((poses, n)) = self.carried_candidates() {
            // the centroid nearest a candidate decides, once supported
            let (k, d2) = nearest_to_candidates(&g.centroids, &poses[..n], &self.metric);
            self.global_support = g.support[k];
            if g.support[k] >= self.merge.min_support
                && d2 <= CANDIDATE_GATE_M * CANDIDATE_GATE_M
                && !self.fallen
            {
                let p = g.centroids[k];
                self.reset_to(&p, None);
                self.candidates = None;
                self.recovering = false;
                self.resets += 1;
                return Decision::Reset(p);
            }
            return Decision::WeakGlobal;
        }
        self.global_support = g.chosen_support();
        let supported = g.chosen_support() >= self.merge.min_support;
        let Some(p) = self.pose() else {
            // bootstrapping: the chosen centroid seeds the pose once supported;
            // without a start prior the symmetric tie cannot be broken
            if self.start_prior != StartPrior::None && supported {
                self.reset_to(&g.chosen_pose(), None);
                return Decision::Reset(g.chosen_pose());
            }
            return Decision::WeakGlobal;
        };
        if self.recovering {
            if supported && !self.fallen {
                self.reset_to(&g.chosen_pose(), None);
                self.recovering = false;
                self.resets += 1;
                return Decision::Reset(g.chosen_pose());
            }
            return Decision::WeakGlobal;
        }
        let tracking = self.now - self.last_local_t <= self.odometry_only_after;
        let d = self.policy.step(&p, prior_support, g, odometry, tracking);
        if let Decision::Reset(q) = d {
            self.reset_to(&q, None);
            self.resets += 1;
        }
        d
    }

    /// Sets the pose from outside (referee placement, penalty return);
    /// `spread` (m, rad) or the configured reset spread. A placement starts over, the particles' random stream included
    /// ([`ParticleFilter::reseed`]).
    pub fn set_pose(&mut self, pose: &Pose, spread: Option<(f64, f64)>) {
        self.set_candidates(core::slice::from_ref(pose), spread);
    }

    /// Sets the pose to one of several candidates (a penalty return: the
    /// sideline on either side; the first [`MAX_RESET_POSES`]): the
    /// particles are spread evenly over them, each with `spread` (m, rad)
    /// or the configured reset spread, and the stage is undecided until the
    /// local estimates or the verifier pick one (module doc). One candidate
    /// is [`Self::set_pose`]; an empty list changes nothing.
    pub fn set_candidates(&mut self, poses: &[Pose], spread: Option<(f64, f64)>) {
        let n = poses.len().min(MAX_RESET_POSES);
        if n == 0 {
            return;
        }
        match &mut self.track {
            Track::Filter(f) => {
                f.reseed();
                f.reset_to_candidates(&poses[..n], spread);
            }
            Track::Direct(_) => {}
        }
        if let Track::Direct(_) = self.track {
            self.reset_direct(&poses[0], spread);
        }
        self.policy.clear();
        self.odometry_scale.restart_span();
        self.offset = [0.0; 3];
        self.candidates = (n > 1).then(|| {
            let mut c = Candidates {
                poses: [Pose::IDENTITY; MAX_RESET_POSES],
                count: n,
                odometry: self.last_odometry,
            };
            c.poses[..n].copy_from_slice(&poses[..n]);
            c
        });
        self.recovering = false;
        self.resets += 1;
    }

    /// Forgets the pose: bootstraps again with the given start prior
    /// (`OwnHalf` for "set the own-half prior", `None` for a global re-init).
    pub fn reinitialize(&mut self, start_prior: StartPrior) {
        match &mut self.track {
            Track::Direct(p) => *p = None,
            Track::Filter(f) => f.uninitialize(),
        }
        self.candidates = None;
        self.start_prior = start_prior;
        self.recovering = false;
        self.policy.clear();
        self.odometry_scale.restart_span();
    }

    /// The output at the last odometry time. (The RESET status bit is the
    /// publisher's: set it when `resets` grew since its previous output.)
    pub fn output(&self) -> StageOutput {
        let (pose, cov, mut status) = match &self.track {
            Track::Direct(Some((p, c))) => (*p, *c, pose_status::LOCALIZED),
            Track::Filter(f) if f.initialized() => {
                let e = f.estimate();
                (e.pose, e.cov, pose_status::LOCALIZED)
            }
            _ => (Pose::IDENTITY, [0.0; 9], pose_status::NOT_LOCALIZED),
        };
        let pose = Pose::new(
            pose.x + self.offset[0],
            pose.y + self.offset[1],
            pose.theta + self.offset[2],
        );
        if self.now - self.last_local_t > self.odometry_only_after {
            status |= pose_status::ODOMETRY_ONLY;
        }
        if self.recovering || self.fallen {
            status |= pose_status::FALLEN;
        }
        if self.undecided() {
            status |= pose_status::CANDIDATES;
        }
        StageOutput {
            pose,
            cov,
            status,
            local_support: self.local_support,
            global_support: self.global_support,
            resets: self.resets,
        }
    }
}

#[cfg(test)]
mod tests;
