//! The verifier node: everything the global-verifier process does with one
//! message, as a pure step, so that the process (`claploc-global-verifier`)
//! and the offline run (`claploc localize`) run the same code.
//!
//! It pools the frames' `Hypotheses` in a [`KMeansVerifier`]. It verifies
//! ([`VerifierNode::verify`]) at the first fused pose of each new odometry
//! stamp ([`VerifierNode::pose_sample`]), when [`VerifierNode::due`] says
//! so. That pose comes after the odometry sample of its stamp and after
//! everything the pipeline made of the inputs before it, whatever order
//! the topics' messages were read in; so a lockstep replay and the offline
//! run verify on the same state. Due: every
//! `1 / verifier.rate_hz` of odometry time (the schedule runs on the
//! stamps of the odometry it reads, not on a wall clock, so a replay
//! verifies at the same points), and on every new pooled frame while the
//! fused pose says `FALLEN` (the pool is cleared when `FALLEN` rises: its
//! hypotheses were carried with a heading that is lost), while a restarted
//! fusion bootstraps, and while the local path has lost its support
//! (`verifier.lost_after_frames` frames in a row of invalid
//! `LocalEstimate`s although the frame had hypotheses, as after a kidnap),
//! and while the pool refills after the verifier found it stale
//! ([`KMeansVerifier::refilling`]: the newest frames piled elsewhere). The
//! stale check runs on every pooled frame while the newest
//! `verifier.change_frames` local estimates say that at most
//! `verifier.change_max_fit` of their landmarks fit the map at the fused
//! pose (`LocalEstimate::fitting`).
//!
//! The prior that picks a centroid comes from the newest `FusedPose`: its
//! position while `FALLEN`, its pose while localized,
//! `localize.start_prior` while `NOT_LOCALIZED`. A fusion process that
//! restarts comes back `NOT_LOCALIZED`; unless a `ResetRequest` asked for
//! that (`OWN_HALF`, `GLOBAL`), the node keeps the last localized pose,
//! carried with the odometry, as the prior, and verifies every new frame
//! until fusion is localized again.
//!
//! A `SET_POSE` reset to several candidate poses (a penalty return: the
//! sideline on either side) makes the candidates, carried with the
//! odometry, the prior (the centroid nearest any of them), and every new
//! frame is verified, until fusion reports a pose after that reset without
//! `pose_status::CANDIDATES` (it decided).
//!
//! A `GlobalEstimate` (valid 0 with too few hypotheses) is stamped with the
//! odometry time the pool was carried to and carries the prior's support.
//! Rejections are counted by [`RejectReason`] ([`VerifierNode::counters`]).

use crate::{KMeansVerifier, Prior};
use claploc_geometry::Pose;
use claploc_geometry::frame::{FieldPose, Motion, OdometryPose};
use rt_config::{Config, ConfigError, StartPrior};
use shared_types::stamp::StampGate;
use shared_types::{
    FusedPose, GlobalEstimate, Hypotheses, LocalEstimate, MAX_HYPOTHESES, MAX_RESET_POSES,
    Odometry, Pose2d, ResetRequest, odometry_status, pose_status, reset_kind,
};

/// The candidate poses of a multi-pose reset while fusion has not decided.
#[derive(Debug, Clone, Copy)]
struct Candidates {
    poses: [Pose; MAX_RESET_POSES],
    count: usize,
    /// The odometry pose when the reset came (the candidates are carried
    /// from it; before any odometry, from the first sample).
    odometry: Option<OdometryPose>,
    /// `FusedPose::resets` seen before the reset: a later pose without
    /// `CANDIDATES` is fusion's decision.
    resets_before: u32,
}

/// Frames in a row going back in time before their source counts as restarted.
const RESYNC_AFTER_FRAMES: u32 = 10;

/// The ring of the newest local estimates' fit (`verifier.pool_frames` is at most 256).
const FIT_RING: usize = 256;

shared_types::reject_reasons! {
    /// Why the verifier did not use an input. Its code is its index in
    /// [`RejectCounters`] and in `Health::rejected` of the global-verifier
    /// service; its name is the variant's in snake_case.
    pub enum RejectReason {
        /// A `Hypotheses` message whose `count` exceeds the capacity (rejected whole).
        CountOverCapacity,
        /// A `Hypotheses` message with a non-finite odometry pose (rejected whole).
        NonFiniteOdometry,
        /// A hypothesis with a non-finite pose or a weight that is not positive
        /// (skipped; the rest of its frame is pooled).
        BadHypothesis,
        /// A `Hypotheses` message not newer than the previous one (rejected;
        /// after `RESYNC_AFTER_FRAMES` in a row the source counts as restarted).
        OutOfOrder,
        /// An odometry or fused-pose sample with non-finite values (ignored).
        BadStreamSample,
        /// The pool was cleared because the odometry restarted its frame.
        OdometryReinitialised,
    }
}

/// Rejections counted by [`RejectReason`].
pub type RejectCounters = shared_types::reject::Counters<RejectReason>;

/// The verifier process's state and policy; see the module doc.
pub struct VerifierNode {
    verifier: KMeansVerifier,
    start_prior: StartPrior,
    /// The newest odometry: stamp and pose.
    odometry: Option<(u64, OdometryPose)>,
    /// The newest fused pose.
    fused: Option<FusedPose>,
    fallen: bool,
    /// The last localized fused pose and the odometry pose of that time,
    /// while fusion is expected to come back to it.
    remembered: Option<(FieldPose, OdometryPose)>,
    frames: StampGate,
    /// `origin_ns` of the newest pooled frame (the chain an answer continues).
    origin_ns: u64,
    /// Frames in a row whose local estimate was invalid although the frame
    /// had hypotheses (the track lost its support), and the config's limit.
    unsupported_frames: u32,
    lost_after_frames: u32,
    /// (observations, fitting) of the newest local estimates, a ring of
    /// `FIT_RING` (the stale-pool check's frames are fewer than
    /// `pool_frames`, at most 256), and the next slot.
    fits: [(u8, u8); FIT_RING],
    fit_next: usize,
    change_frames: usize,
    change_max_fit: f64,
    /// The verifier's period in odometry time, ns, and the stamp from which
    /// the next scheduled run is due.
    period_ns: u64,
    next_due_ns: Option<u64>,
    /// A frame was pooled since the last run.
    pooled_frame: bool,
    candidates: Option<Candidates>,
    /// Stamp of the newest fused pose read.
    pose_stamp: Option<u64>,
    out: GlobalEstimate,
    counters: RejectCounters,
}

impl VerifierNode {
    /// A node for the config.
    pub fn new(config: &Config) -> Result<Self, ConfigError> {
        Ok(Self {
            verifier: KMeansVerifier::new(config)?,
            start_prior: config.localize.start_prior,
            odometry: None,
            fused: None,
            fallen: false,
            remembered: None,
            frames: StampGate::new(RESYNC_AFTER_FRAMES),
            origin_ns: 0,
            unsupported_frames: 0,
            lost_after_frames: config.verifier.lost_after_frames,
            fits: [(0, 0); FIT_RING],
            fit_next: 0,
            change_frames: config.verifier.change_frames.min(FIT_RING),
            change_max_fit: config.verifier.change_max_fit,
            period_ns: shared_types::stamp::Nanos::period(config.verifier.rate_hz).ns(),
            next_due_ns: None,
            pooled_frame: false,
            candidates: None,
            pose_stamp: None,
            out: GlobalEstimate::default(),
            counters: RejectCounters::default(),
        })
    }

    /// The answer of the last [`Self::verify`] that returned `true`.
    pub fn out(&self) -> &GlobalEstimate {
        &self.out
    }

    /// Times the pool was found stale and refilled from its newest frames
    /// ([`KMeansVerifier::check_stale`]).
    pub fn stale_pools(&self) -> u64 {
        self.verifier.stale_pools()
    }

    /// Rejections by [`RejectReason`] since construction.
    pub fn counters(&self) -> &RejectCounters {
        &self.counters
    }

    fn count(&mut self, reason: RejectReason) {
        self.counters.count(reason);
    }

    /// Whether a run is due now: the schedule's time has come in the
    /// odometry's stamps, or a frame was pooled while down, while a
    /// restarted fusion bootstraps, while the local path has lost its
    /// support or while the pool refills after it was found stale.
    pub fn due(&self) -> bool {
        let scheduled = match (self.odometry, self.next_due_ns) {
            (Some((stamp, _)), Some(next)) => stamp >= next,
            (Some(_), None) => true,
            (None, _) => false,
        };
        scheduled
            || (self.pooled_frame
                && (self.fallen
                    || self.fusion_came_back()
                    || self.lost()
                    || self.verifier.refilling()
                    || self.candidates.is_some()))
    }

    /// One odometry sample.
    pub fn odometry_sample(&mut self, o: &Odometry) {
        let p = OdometryPose::from_pose(o.planar.into());
        if !p.is_finite() {
            self.count(RejectReason::BadStreamSample);
            return;
        }
        if o.status & odometry_status::REINITIALISED != 0 && self.verifier.pooled() > 0 {
            // the pooled frames' odometry poses are in the old frame
            self.verifier.clear();
            self.count(RejectReason::OdometryReinitialised);
        }
        if o.status & odometry_status::REINITIALISED != 0 {
            self.remembered = None;
        }
        self.odometry = Some((o.header.stamp_ns, p));
        if let Some(c) = &mut self.candidates
            && c.odometry.is_none()
        {
            c.odometry = Some(p);
        }
    }

    /// One fused pose; at the first of a new stamp, runs the verifier
    /// when it is due. `true` when it ran ([`VerifierNode::out`] holds the
    /// answer to publish).
    pub fn pose_sample(&mut self, f: &FusedPose) -> bool {
        if !Pose::from(f.pose).is_finite() {
            self.count(RejectReason::BadStreamSample);
            return false;
        }
        // a stamp that differs (not only a later one: a restarted odometry
        // source starts its stamps over)
        let new_stamp = self.pose_stamp != Some(f.header.stamp_ns);
        if new_stamp {
            self.pose_stamp = Some(f.header.stamp_ns);
        }
        let fallen = f.status & pose_status::FALLEN != 0;
        if fallen && !self.fallen {
            self.verifier.clear();
        }
        self.fallen = fallen;
        self.fused = Some(*f);
        if let Some(c) = self.candidates
            && f.resets > c.resets_before
            && f.status & pose_status::CANDIDATES == 0
        {
            // fusion decided (on a verifier answer)
            self.candidates = None;
        }
        if f.status & pose_status::NOT_LOCALIZED == 0
            && let Some((_, odometry)) = self.odometry
        {
            self.remembered = Some((FieldPose::from_pose(f.pose.into()), odometry));
        }
        new_stamp && self.due() && self.verify()
    }

    /// A local estimate of clap-local (published before its frame's
    /// hypotheses): counts the frames without support, as the offline run does.
    pub fn local_estimate(&mut self, e: &LocalEstimate) {
        self.fits[self.fit_next] = (e.observations, e.fitting.min(e.observations));
        self.fit_next = (self.fit_next + 1) % FIT_RING;
        if e.valid != 0 {
            self.unsupported_frames = 0;
        } else if e.total > 0 {
            self.unsupported_frames = self.unsupported_frames.saturating_add(1);
        }
    }

    /// The newest `verifier.change_frames` frames barely fit the map at the
    /// fused pose: at most `verifier.change_max_fit` of their landmarks lie
    /// near a map landmark of their class (after a kidnap almost none do;
    /// where the pose is right and only its pairs thin out, as with a
    /// monocular camera on a swaying torso, most still do).
    fn frames_do_not_fit(&self) -> bool {
        let n = self.change_frames;
        if n == 0 {
            return false;
        }
        let (mut observations, mut fitting) = (0u32, 0u32);
        for k in 1..=n {
            let (o, f) = self.fits[(self.fit_next + FIT_RING - k) % FIT_RING];
            observations += o as u32;
            fitting += f as u32;
        }
        observations > 0 && fitting as f64 <= self.change_max_fit * observations as f64
    }

    /// The local path lost its support: every new frame is verified.
    fn lost(&self) -> bool {
        self.lost_after_frames > 0 && self.unsupported_frames >= self.lost_after_frames
    }

    /// A reset request.
    pub fn reset_request(&mut self, r: &ResetRequest) {
        match r.kind {
            // the robot was placed (picked up and put down): the pooled
            // hypotheses, carried by odometry, are from where it was
            reset_kind::SET_POSE => {
                self.verifier.clear();
                self.candidates = None;
                let poses = r.poses();
                if poses.len() > 1 && poses.iter().all(|p| Pose::from(*p).is_finite()) {
                    let mut c = Candidates {
                        poses: [Pose::IDENTITY; MAX_RESET_POSES],
                        count: poses.len(),
                        odometry: self.odometry.map(|(_, p)| p),
                        resets_before: self.fused.map_or(0, |f| f.resets),
                    };
                    for (d, s) in c.poses.iter_mut().zip(poses) {
                        *d = Pose::from(*s);
                    }
                    self.candidates = Some(c);
                }
            }
            // fusion forgets its pose on purpose: so does the verifier
            reset_kind::OWN_HALF => {
                self.start_prior = StartPrior::OwnHalf;
                self.remembered = None;
                self.candidates = None;
            }
            reset_kind::GLOBAL => {
                self.start_prior = StartPrior::None;
                self.remembered = None;
                self.candidates = None;
            }
            _ => {}
        }
    }

    /// Fusion is not localized but had a pose it did not give up on purpose
    /// (it restarted): every frame is verified until it is back.
    fn fusion_came_back(&self) -> bool {
        self.remembered.is_some()
            && self
                .fused
                .is_some_and(|f| f.status & pose_status::NOT_LOCALIZED != 0)
    }

    /// The localized fused pose and the prior it gives (as the offline
    /// runner's `FusionStage::prior`).
    fn prior(&self) -> (Option<Pose>, Prior) {
        let localized = self
            .fused
            .filter(|f| f.status & pose_status::NOT_LOCALIZED == 0)
            .map(|f| Pose::from(f.pose));
        if let Some(c) = &self.candidates {
            let d = match (c.odometry, self.odometry) {
                (Some(then), Some((_, now))) => then.between(&now),
                _ => Motion::origin(),
            };
            let mut carried = [Pose::IDENTITY; MAX_RESET_POSES];
            for (d_, p) in carried.iter_mut().zip(&c.poses[..c.count]) {
                *d_ = (FieldPose::from_pose(*p) * d).pose();
            }
            return (localized, Prior::Candidates(carried, c.count));
        }
        let prior = match localized {
            Some(p) if self.fallen => Prior::Position(p),
            Some(p) => Prior::Pose(p),
            None => match (self.remembered, self.odometry) {
                (Some((pose, then)), Some((_, now))) => {
                    Prior::Pose((pose * then.between(&now)).pose())
                }
                _ => match self.start_prior {
                    StartPrior::OwnHalf => Prior::OwnHalf,
                    StartPrior::None => Prior::None,
                },
            },
        };
        (localized, prior)
    }

    /// Pools one frame; `true` when it was used.
    pub fn frame(&mut self, h: &Hypotheses) -> bool {
        if h.count as usize > MAX_HYPOTHESES {
            self.count(RejectReason::CountOverCapacity);
            return false;
        }
        let odometry = Pose::from(h.odometry_at_frame);
        if !odometry.is_finite() {
            self.count(RejectReason::NonFiniteOdometry);
            return false;
        }
        if !self.frames.check(h.header.stamp_ns).accepted() {
            self.count(RejectReason::OutOfOrder);
            return false;
        }
        self.origin_ns = h.header.origin_ns;
        let good = |p: &shared_types::Hypothesis| {
            Pose::from(p.pose).is_finite() && p.weight.is_finite() && p.weight > 0.0
        };
        for _ in h.poses().iter().filter(|p| !good(p)) {
            self.count(RejectReason::BadHypothesis);
        }
        self.verifier.push_frame(
            &odometry,
            h.poses()
                .iter()
                .filter(|p| good(p))
                .map(|p| (Pose::from(p.pose), p.weight)),
        );
        self.pooled_frame = true;
        // the stale check: while the newest frames do not fit the map at the
        // localized fused pose, against that pose, with the pool carried to
        // the newest odometry
        if let (Some((_, now)), Some(f)) = (self.odometry, self.fused)
            && f.status & pose_status::NOT_LOCALIZED == 0
            && !self.fallen
            && self.candidates.is_none()
            && self.frames_do_not_fit()
        {
            self.verifier.check_stale(&now.pose(), &Pose::from(f.pose));
        }
        true
    }

    /// One verifier run; fills `out`, `false` when there is no odometry yet.
    pub fn verify(&mut self) -> bool {
        let Some((stamp_ns, now)) = self.odometry else {
            return false;
        };
        self.next_due_ns = Some(stamp_ns.saturating_add(self.period_ns));
        self.pooled_frame = false;
        let (localized, prior) = self.prior();
        self.out = GlobalEstimate {
            header: shared_types::Header {
                stamp_ns,
                origin_ns: self.origin_ns,
                ..shared_types::Header::default()
            },
            ..GlobalEstimate::default()
        };
        if let Some(g) = self.verifier.step(&now.pose(), prior) {
            self.out.centroids = [Pose2d::from(g.centroids[0]), Pose2d::from(g.centroids[1])];
            self.out.support = g.support;
            self.out.chosen = g.chosen as u32;
            self.out.pooled = g.pooled;
            self.out.valid = 1;
            self.out.prior_support = localized.map_or(0, |p| self.verifier.support_near(&p));
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn odometry(stamp_ns: u64, x: f64) -> Odometry {
        let mut o = Odometry {
            planar: Pose2d {
                x,
                y: 0.0,
                theta: 0.0,
            },
            status: odometry_status::VALID,
            ..Odometry::default()
        };
        o.header.stamp_ns = stamp_ns;
        o
    }

    fn fused(pose: Pose, status: u32, resets: u32) -> FusedPose {
        FusedPose {
            pose: Pose2d::from(pose),
            status,
            resets,
            ..FusedPose::default()
        }
    }

    #[test]
    fn candidates_are_the_prior_carried_with_the_odometry_until_fusion_decides() {
        let mut n = VerifierNode::new(&Config::default()).unwrap();
        let h = core::f64::consts::FRAC_PI_2;
        let c = [Pose::new(-3.0, 3.0, -h), Pose::new(-3.0, -3.0, h)];
        n.odometry_sample(&odometry(1, 0.0));
        n.pose_sample(&fused(Pose::new(1.0, 1.0, 0.0), pose_status::LOCALIZED, 4));
        let r = ResetRequest::candidates(&[Pose2d::from(c[0]), Pose2d::from(c[1])], [0.0; 3]);
        n.reset_request(&r);
        // the robot walks 0.4 m (odometry x): the candidates go with it
        n.odometry_sample(&odometry(2, 0.4));
        let Prior::Candidates(p, 2) = n.prior().1 else {
            panic!("{:?}", n.prior().1)
        };
        assert!(p[1].distance(&c[1].compose(&Pose::new(0.4, 0.0, 0.0))) < 1e-9);
        // fusion's answer to the reset, still undecided: the candidates stay
        let undecided = pose_status::LOCALIZED | pose_status::CANDIDATES | pose_status::RESET;
        n.pose_sample(&fused(c[0], undecided, 5));
        assert!(matches!(n.prior().1, Prior::Candidates(_, 2)));
        // a frame while undecided is verified at once
        n.verify();
        let mut frame = Hypotheses::empty();
        frame.header.stamp_ns = 3;
        assert!(n.frame(&frame));
        assert!(n.due());
        // fusion decided: the pose is the prior again
        n.pose_sample(&fused(c[1], pose_status::LOCALIZED, 6));
        assert!(matches!(n.prior().1, Prior::Pose(_)));
    }

    /// A frame of `ClapLocal`'s hypotheses of the landmarks in view from
    /// `at`, and its local estimate saying that `fitting` of them fit.
    fn frame_seen_from(
        clap: &mut clap_local::ClapLocal,
        at: &Pose,
        stamp_ns: u64,
        fitting: u8,
    ) -> (LocalEstimate, Box<Hypotheses>) {
        let seen: Vec<_> = clap
            .map()
            .iter()
            .filter(|l| at.sees([l.x, l.y], 7.0, 55f64.to_radians()))
            .map(|l| clap_local::RawObservation::seen_from(at, l))
            .collect();
        clap.set_observations(seen);
        clap.generate();
        let mut h = Box::new(Hypotheses::empty());
        h.header.stamp_ns = stamp_ns;
        for (d, s) in h.poses.iter_mut().zip(clap.hypotheses()) {
            *d = shared_types::Hypothesis {
                pose: Pose2d::from(s.pose),
                weight: s.weight,
            };
        }
        h.count = clap.hypotheses().len().min(MAX_HYPOTHESES) as u32;
        // a valid estimate (a stray hypothesis near the old pose): the
        // local path has not lost its support
        let mut e = LocalEstimate {
            observations: clap.observations().len() as u8,
            fitting,
            total: h.count,
            support: 1,
            valid: 1,
            ..LocalEstimate::default()
        };
        e.header.stamp_ns = stamp_ns;
        (e, h)
    }

    #[test]
    fn the_pool_is_dropped_only_while_the_frames_do_not_fit_the_map_at_the_pose() {
        let config = Config::default();
        assert!(config.verifier.change_frames > 0);
        let here = Pose::new(3.0, 1.0, 0.3);
        let there = Pose::new(-1.5, -1.0, 2.0);
        // (the share of the new frames' landmarks that fit at `here`, stale)
        for (share, stale) in [(0.0, true), (0.5, false)] {
            let mut clap = clap_local::ClapLocal::new(&config).unwrap();
            let mut n = VerifierNode::new(&config).unwrap();
            n.odometry_sample(&odometry(1, 0.0));
            n.pose_sample(&fused(here, pose_status::LOCALIZED, 0));
            let mut stamp = 2;
            for _ in 0..config.verifier.pool_frames {
                let (e, h) = frame_seen_from(&mut clap, &here, stamp, u8::MAX);
                n.local_estimate(&LocalEstimate {
                    fitting: e.observations,
                    ..e
                });
                assert!(n.frame(&h));
                stamp += 1;
            }
            assert_eq!(n.stale_pools(), 0);
            // the kidnap: the robot sees from `there`, the pose is still `here`
            for _ in 0..config.verifier.pool_frames {
                let (e, h) = frame_seen_from(&mut clap, &there, stamp, 0);
                let fitting = (share * e.observations as f64).round() as u8;
                n.local_estimate(&LocalEstimate { fitting, ..e });
                assert!(n.frame(&h));
                stamp += 1;
            }
            assert_eq!(n.stale_pools(), stale as u64, "share {share}");
            assert_eq!(n.verifier.refilling(), stale);
            // after a run, the next frame is verified at once only while refilling
            assert!(n.verify());
            assert!(!n.due());
            let (e, h) = frame_seen_from(&mut clap, &there, stamp, 0);
            n.local_estimate(&e);
            assert!(n.frame(&h));
            assert_eq!(n.due(), stale, "share {share}");
        }
    }

    #[test]
    fn one_pose_or_a_bad_candidate_sets_no_candidates() {
        let mut n = VerifierNode::new(&Config::default()).unwrap();
        n.reset_request(&ResetRequest::set_pose(Pose2d::default(), [0.0; 3]));
        assert!(n.candidates.is_none());
        let nan = Pose2d {
            x: f64::NAN,
            y: 0.0,
            theta: 0.0,
        };
        n.reset_request(&ResetRequest::candidates(
            &[Pose2d::default(), nan],
            [0.0; 3],
        ));
        assert!(n.candidates.is_none());
    }
}
