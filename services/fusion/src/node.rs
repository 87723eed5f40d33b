//! The fusion node: everything the fusion process does with one message,
//! as a pure step (explicit stamps in, the pose to publish out), so that
//! the process (`claploc-fusion`) and the offline run (`claploc localize`)
//! run the same code on the same messages.
//!
//! * each `Odometry` sample (fallen = `odometry_status::FALLEN`) predicts
//!   and gives a `FusedPose` (stamp and origin of that sample), whether or
//!   not local estimates arrive (without them the stage flags the pose
//!   `ODOMETRY_ONLY` after `localize.odometry_only_after_s`);
//! * each valid `LocalEstimate` weights the particles, carried from its
//!   frame's time to the newest odometry time with the odometry increments
//!   (one stamped after the newest odometry waits until the odometry reaches
//!   its time: [`FusionNode::apply_pending`]);
//! * each valid `GlobalEstimate` goes to the merge policy (bootstrap, reset,
//!   recovery after a fall), its centroids carried the same way;
//! * each `ResetRequest` sets the pose (`SET_POSE` with one pose) or
//!   spreads the particles over its candidates (`SET_POSE` with up to
//!   `MAX_RESET_POSES`), re-initialises (`OWN_HALF`, `GLOBAL`) or reports a
//!   fall (`FALLEN`).
//!
//! A local or global estimate and a reset also give a pose at once (with the
//! newest odometry stamp and the input's origin). `pose_status::RESET` is
//! set on the first pose after the reset count grew. An odometry message with
//! `REINITIALISED` (a restarted InEKF: a new odometry frame) is re-anchored:
//! the stage sees a continuous odometry.
//!
//! Rejections are counted by [`RejectReason`] ([`FusionNode::counters`]).

use crate::{FusionStage, GlobalResult, Measurement, StageOutput};
use claploc_geometry::frame::{self, Body, FieldPose, Motion, OdometryPose, Transform};
use claploc_geometry::{Pose, PoseHistory};
use rt_config::StartPrior;
use shared_types::queue::BoundedQueue;
use shared_types::stamp::{StampGate, StampVerdict, seconds};
use shared_types::{
    FusedPose, GlobalEstimate, LocalEstimate, MAX_RESET_POSES, Odometry, Particles, Pose2d,
    ResetRequest, odometry_status, pose_status, reset_kind,
};

/// Odometry samples kept to carry estimates to "now" (1 s at 500 Hz).
const HISTORY: usize = 512;
/// Odometry samples in a row going back in time before their source counts
/// as restarted (0.1 s at 500 Hz; a restarted InEKF says so at once with
/// `REINITIALISED`).
const RESYNC_AFTER_SAMPLES: u32 = 50;
/// Estimates in a row going back in time before their source counts as restarted.
const RESYNC_AFTER_ESTIMATES: u32 = 10;

shared_types::reject_reasons! {
    /// Why the fusion did not use an input. Its code is its index in
    /// [`RejectCounters`] and in `Health::rejected` of the fusion service;
    /// its name is the variant's in snake_case.
    pub enum RejectReason {
        /// An odometry sample with a non-finite pose.
        OdometryNonFinite,
        /// An odometry sample not newer than the previous one (after
        /// `RESYNC_AFTER_SAMPLES` in a row, or at once with `REINITIALISED`, the
        /// source counts as restarted and its samples are used again).
        OdometryOutOfOrder,
        /// An odometry sample without the `VALID` status bit.
        OdometryNotValid,
        /// A local estimate with a non-finite pose or covariance.
        LocalNonFinite,
        /// A local estimate not newer than the previous one (resynced after
        /// `RESYNC_AFTER_ESTIMATES` in a row).
        LocalOutOfOrder,
        /// A local estimate stamped more than `localize.odometry_only_after_s`
        /// after the newest odometry sample.
        LocalFromFuture,
        /// A global estimate with non-finite centroids or a `chosen` not 0 or 1.
        GlobalInvalid,
        /// A global estimate older than the previous one (resynced after
        /// `RESYNC_AFTER_ESTIMATES` in a row).
        GlobalOutOfOrder,
        /// A reset request of an unknown kind.
        ResetUnknownKind,
        /// A `SET_POSE` request with a non-finite pose or a negative or
        /// non-finite spread.
        ResetInvalidPose,
        /// The odometry restarted its frame (counted; the stage was re-anchored).
        OdometryReinitialised,
        /// An estimate waiting for the odometry of its time was dropped: more
        /// than [`PENDING`] of one kind were waiting (the odometry
        /// stalled); the newest are kept.
        PendingDropped,
        /// A `SET_POSE` request whose `count` is 0 or more than
        /// `MAX_RESET_POSES`.
        ResetBadCount,
    }
}

/// Rejections counted by [`RejectReason`].
pub type RejectCounters = shared_types::reject::Counters<RejectReason>;

/// Estimates of each kind that may wait for the odometry of their time.
const PENDING: usize = 8;

/// Estimates stamped after the newest odometry sample, oldest first. Such an
/// estimate cannot be carried to "now" (the odometry increment from its time
/// does not exist yet), and taking it as it is would count the motion between
/// the newest odometry and its time twice: once in the estimate, again when
/// that odometry arrives (after a stall the odometry backlog can be behind
/// the frames). It waits until the odometry reaches its time; when more
/// than [`PENDING`] wait, the oldest goes.
type Pending<T> = BoundedQueue<T, PENDING>;

/// The fusion process's state and policy; see the module doc.
pub struct FusionNode {
    stage: FusionStage,
    odometry_only_after: f64,
    /// Maps the odometry source's frame onto the continuous frame the
    /// stage sees (changes when the source re-initialises).
    frame_offset: Transform<frame::Odometry, frame::Odometry>,
    /// Continuous-frame odometry by time.
    history: PoseHistory<frame::Odometry, Body>,
    last_odometry_ns: Option<u64>,
    odometry_gate: StampGate,
    local_gate: StampGate,
    global_gate: StampGate,
    pending_locals: Pending<LocalEstimate>,
    pending_globals: Pending<GlobalEstimate>,
    published_resets: u32,
    out: FusedPose,
    counters: RejectCounters,
    /// The particles' subsample for viewers (4 KiB, allocated once), its
    /// period in odometry time (0: never), and when it was last given.
    particles: Box<Particles>,
    particles_period_ns: u64,
    last_particles_ns: Option<u64>,
}

impl FusionNode {
    /// A node for the config; `initial_pose` is the pose known at start.
    pub fn new(config: &rt_config::Config, initial_pose: Option<Pose>) -> Self {
        Self {
            stage: FusionStage::new(config, initial_pose),
            odometry_only_after: config.localize.odometry_only_after_s,
            frame_offset: Transform::origin(),
            history: PoseHistory::new(HISTORY),
            last_odometry_ns: None,
            odometry_gate: StampGate::new(RESYNC_AFTER_SAMPLES),
            local_gate: StampGate::new(RESYNC_AFTER_ESTIMATES),
            global_gate: StampGate::new(RESYNC_AFTER_ESTIMATES).allowing_equal(),
            pending_locals: Pending::new(),
            pending_globals: Pending::new(),
            published_resets: 0,
            out: FusedPose::default(),
            counters: RejectCounters::default(),
            particles: Box::default(),
            particles_period_ns: shared_types::stamp::Nanos::period(config.fusion.particles_hz)
                .ns(),
            last_particles_ns: None,
        }
    }

    /// The particles' subsample to publish after an odometry sample, at
    /// most once per `fusion.particles_hz` period of odometry time (and at
    /// once when that time went back); `None` when not due, turned off, or
    /// without a particle filter. Reads the filter only, allocates nothing.
    pub fn particles_due(&mut self) -> Option<&Particles> {
        let now = self.last_odometry_ns?;
        if self.particles_period_ns == 0
            || self
                .last_particles_ns
                .is_some_and(|t| now >= t && now - t < self.particles_period_ns)
        {
            return None;
        }
        if !self.stage.particles_into(&mut self.particles) {
            return None;
        }
        self.last_particles_ns = Some(now);
        self.particles.header = shared_types::Header {
            stamp_ns: now,
            origin_ns: self.out.header.origin_ns,
            ..shared_types::Header::default()
        };
        Some(&self.particles)
    }

    /// The pose to publish after a call that returned `true`.
    pub fn out(&self) -> &FusedPose {
        &self.out
    }

    /// The stage's output now (with the supports the message does not carry).
    pub fn output(&self) -> StageOutput {
        self.stage.output()
    }

    /// The odometry's learned distance scale.
    pub fn odometry_scale(&self) -> &crate::odometry_scale::OdometryScale {
        self.stage.odometry_scale()
    }

    /// The motion noise factor averaged since start, and now
    /// ([`crate::FusionStage::motion_scale`]).
    pub fn motion_scale(&self) -> (f64, f64) {
        self.stage.motion_scale()
    }

    /// Sensor resets of the particle filter since start.
    pub fn sensor_resets(&self) -> u64 {
        self.stage.sensor_resets()
    }

    /// Rejections by [`RejectReason`] since construction.
    pub fn counters(&self) -> &RejectCounters {
        &self.counters
    }

    fn count(&mut self, reason: RejectReason) {
        self.counters.count(reason);
    }

    /// One odometry sample; `true` when [`Self::out`] should be published.
    pub fn odometry(&mut self, o: &Odometry) -> bool {
        let raw = OdometryPose::from_pose(o.planar.into());
        if !raw.is_finite() {
            self.count(RejectReason::OdometryNonFinite);
            return false;
        }
        if o.status & odometry_status::VALID == 0 {
            self.count(RejectReason::OdometryNotValid);
            return false;
        }
        let reinitialised = o.status & odometry_status::REINITIALISED != 0;
        if reinitialised {
            // a new odometry frame, possibly on a new time base
            self.odometry_gate.reset();
        }
        let verdict = self.odometry_gate.check(o.header.stamp_ns);
        if !verdict.accepted() {
            self.count(RejectReason::OdometryOutOfOrder);
            return false;
        }
        let last_continuous = self.history.newest().map(|(_, p)| p);
        if verdict == StampVerdict::Resynced
            || self
                .last_odometry_ns
                .is_some_and(|t| o.header.stamp_ns <= t)
        {
            // the time base restarted: times of the old one mean nothing
            self.history.clear();
            self.local_gate.reset();
            self.global_gate.reset();
            self.pending_locals.clear();
            self.pending_globals.clear();
        }
        if reinitialised && let Some(last) = last_continuous {
            // continue where the old frame ended (the motion during the
            // source's restart is not known; the landmarks correct it)
            self.frame_offset = last * raw.inverse();
            self.count(RejectReason::OdometryReinitialised);
            // a fresh filter's first seconds (velocity and biases converging)
            // turn its yaw: the heading spread is widened for the local
            // estimates to pull it back
            self.stage.odometry_restarted();
        }
        let odometry = self.frame_offset * raw;
        let t = seconds(o.header.stamp_ns);
        self.last_odometry_ns = Some(o.header.stamp_ns);
        self.history.push(t, odometry);
        // a fall beginning clears the verifier's pool: the verifier sees
        // the FALLEN bit of the poses and does it itself
        let _fall_begins =
            self.stage
                .odometry(t, &odometry, o.status & odometry_status::FALLEN != 0);
        self.fill(o.header.stamp_ns, o.header.origin_ns);
        true
    }

    /// The increment from `t` to the newest odometry, identity when unknown.
    fn carry_from(&self, t: f64) -> Motion {
        self.history
            .newest()
            .and_then(|(now, _)| self.history.increment(t, now))
            .unwrap_or(Motion::origin())
    }

    /// Whether the odometry has not reached `t` yet (an estimate of that
    /// time must wait; without any odometry there is nothing to wait for).
    fn ahead_of_odometry(&self, t: f64) -> bool {
        self.history.newest().is_some_and(|(now, _)| t > now)
    }

    /// Applies the waiting estimates the odometry has reached, oldest
    /// first; `publish` gets the pose after each.
    pub fn apply_pending(&mut self, publish: &mut impl FnMut(&FusedPose)) {
        let Some((now, _)) = self.history.newest() else {
            return;
        };
        while let Some(e) = self
            .pending_locals
            .pop_front_if(|e| seconds(e.header.stamp_ns) <= now)
        {
            if self.apply_local(&e) {
                publish(&self.out);
            }
        }
        while let Some(g) = self
            .pending_globals
            .pop_front_if(|g| seconds(g.header.stamp_ns) <= now)
        {
            if self.apply_global(&g) {
                publish(&self.out);
            }
        }
    }

    /// A local estimate; `true` when [`Self::out`] should be published.
    pub fn local(&mut self, e: &LocalEstimate) -> bool {
        if e.valid != 1 {
            return false;
        }
        let pose = Pose::from(e.pose);
        if !pose.is_finite() || !e.cov.iter().all(|c| c.is_finite()) {
            self.count(RejectReason::LocalNonFinite);
            return false;
        }
        let t = seconds(e.header.stamp_ns);
        if let Some((now, _)) = self.history.newest()
            && t > now + self.odometry_only_after
        {
            self.count(RejectReason::LocalFromFuture);
            return false;
        }
        if !self.local_gate.check(e.header.stamp_ns).accepted() {
            self.count(RejectReason::LocalOutOfOrder);
            return false;
        }
        if self.ahead_of_odometry(t) {
            if !self.pending_locals.push(*e) {
                self.count(RejectReason::PendingDropped);
            }
            return false;
        }
        self.apply_local(e)
    }

    fn apply_local(&mut self, e: &LocalEstimate) -> bool {
        let t = seconds(e.header.stamp_ns);
        let m = Measurement {
            pose: (FieldPose::from_pose(e.pose.into()) * self.carry_from(t)).pose(),
            cov: e.cov,
            support: e.support,
        };
        self.stage.local(t, &m);
        self.fill_now(e.header.origin_ns)
    }

    /// A global estimate; `true` when [`Self::out`] should be published.
    pub fn global(&mut self, g: &GlobalEstimate) -> bool {
        if g.valid != 1 {
            return false;
        }
        let centroids = [Pose::from(g.centroids[0]), Pose::from(g.centroids[1])];
        if !centroids.iter().all(Pose::is_finite) || g.chosen > 1 {
            self.count(RejectReason::GlobalInvalid);
            return false;
        }
        if !self.global_gate.check(g.header.stamp_ns).accepted() {
            self.count(RejectReason::GlobalOutOfOrder);
            return false;
        }
        if self.ahead_of_odometry(seconds(g.header.stamp_ns)) {
            if !self.pending_globals.push(*g) {
                self.count(RejectReason::PendingDropped);
            }
            return false;
        }
        self.apply_global(g)
    }

    fn apply_global(&mut self, g: &GlobalEstimate) -> bool {
        let centroids = [Pose::from(g.centroids[0]), Pose::from(g.centroids[1])];
        let d = self.carry_from(seconds(g.header.stamp_ns));
        let result = GlobalResult {
            centroids: centroids.map(|c| (FieldPose::from_pose(c) * d).pose()),
            support: g.support,
            chosen: g.chosen as usize,
            pooled: g.pooled,
        };
        let odometry = self
            .history
            .newest()
            .map_or(OdometryPose::origin(), |(_, p)| p);
        self.stage.global(&result, g.prior_support, &odometry);
        self.fill_now(g.header.origin_ns)
    }

    /// A reset request; `true` when [`Self::out`] should be published.
    pub fn reset(&mut self, r: &ResetRequest) -> bool {
        match r.kind {
            reset_kind::SET_POSE => {
                if r.count == 0 || r.count as usize > MAX_RESET_POSES {
                    self.count(RejectReason::ResetBadCount);
                    return false;
                }
                let mut poses = [Pose::IDENTITY; MAX_RESET_POSES];
                for (p, q) in poses.iter_mut().zip(r.poses()) {
                    *p = Pose::from(*q);
                }
                let poses = &poses[..r.poses().len()];
                if !poses.iter().all(Pose::is_finite)
                    || !r.spread.iter().all(|s| s.is_finite() && *s >= 0.0)
                {
                    self.count(RejectReason::ResetInvalidPose);
                    return false;
                }
                let spread =
                    (r.spread != [0.0; 3]).then(|| (r.spread[0].max(r.spread[1]), r.spread[2]));
                self.stage.set_candidates(poses, spread);
            }
            reset_kind::OWN_HALF => self.stage.reinitialize(StartPrior::OwnHalf),
            reset_kind::GLOBAL => self.stage.reinitialize(StartPrior::None),
            reset_kind::FALLEN => self.stage.fall_reported(),
            _ => {
                self.count(RejectReason::ResetUnknownKind);
                return false;
            }
        }
        // estimates waiting for the odometry were made before the reset
        self.pending_locals.clear();
        self.pending_globals.clear();
        // a reset is answered with a pose at once, also before any odometry
        // (stamped with the request's time): the requester sees it was taken
        if !self.fill_now(r.header.origin_ns) {
            self.fill(r.header.stamp_ns, r.header.origin_ns);
        }
        true
    }

    /// Fills the pose at the newest odometry time; `false` before any odometry.
    fn fill_now(&mut self, origin_ns: u64) -> bool {
        match self.last_odometry_ns {
            Some(stamp) => {
                self.fill(stamp, origin_ns);
                true
            }
            None => false,
        }
    }

    fn fill(&mut self, stamp_ns: u64, origin_ns: u64) {
        let o = self.stage.output();
        let mut status = o.status;
        if o.resets != self.published_resets {
            status |= pose_status::RESET;
            self.published_resets = o.resets;
        }
        self.out = FusedPose {
            header: shared_types::Header {
                stamp_ns,
                origin_ns,
                ..shared_types::Header::default()
            },
            pose: Pose2d {
                x: o.pose.x,
                y: o.pose.y,
                theta: o.pose.theta,
            },
            cov: o.cov,
            status,
            resets: o.resets,
        };
    }
}

#[cfg(test)]
mod tests;
