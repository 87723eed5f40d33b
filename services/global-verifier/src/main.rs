//! `claploc-global-verifier`: CLAP's global K-means verifier as a process.
//!
//! Pools the `Hypotheses` of `claploc/hypotheses` in
//! [`global_verifier::KMeansVerifier`] and runs it at `verifier.rate_hz` on
//! a timerfd tick, and on every new frame of hypotheses while the fused pose
//! says `FALLEN` (the pool is cleared when `FALLEN` rises: its hypotheses
//! were carried with a heading that is lost), and while the local path has
//! lost its support (`verifier.lost_after_frames` frames in a row of
//! `claploc/local-estimate` invalid although the frame had hypotheses, as
//! after a kidnap). The prior that picks a
//! centroid comes from the newest `FusedPose`: its position while `FALLEN`,
//! its pose while localized, `localize.start_prior` while `NOT_LOCALIZED`.
//!
//! A fusion process that restarts comes back `NOT_LOCALIZED`. Unless a
//! `ResetRequest` asked for that (`OWN_HALF`, `GLOBAL`), the verifier keeps
//! the last localized pose, carried with the odometry, as the prior, and
//! verifies every new frame until fusion is localized again: the restarted
//! fusion bootstraps on the right one of the two symmetric answers, at once.
//! Publishes `GlobalEstimate` (valid 0 with too few hypotheses) stamped with
//! the odometry time the pool was carried to, with the prior's support.
//!
//! `Health::rejected` codes: see [`reject`]. Exits 0 on SIGINT/SIGTERM, 2
//! with a one-line message when it cannot start.

use clap::Parser;
use claploc_geometry::Pose;
use claploc_runtime::service::{self, ServiceArgs, ThinnedLog};
use claploc_runtime::{Runtime, StampGate, Wake, topics};
use global_verifier::{KMeansVerifier, Prior};
use rt_config::StartPrior;
use shared_types::{
    FusedPose, GlobalEstimate, Hypotheses, LocalEstimate, MAX_HYPOTHESES, Odometry, Pose2d,
    ResetRequest, odometry_status, pose_status, reset_kind,
};
use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Duration;

const NAME: &str = "global-verifier";
/// Frames in a row going back in time before their source counts as restarted.
const RESYNC_AFTER_FRAMES: u32 = 10;

/// Reason codes of the verifier's `Health::rejected`.
pub mod reject {
    /// A `Hypotheses` message whose `count` exceeds the capacity (rejected whole).
    pub const COUNT_OVER_CAPACITY: usize = 0;
    /// A `Hypotheses` message with a non-finite odometry pose (rejected whole).
    pub const NON_FINITE_ODOMETRY: usize = 1;
    /// A hypothesis with a non-finite pose or a weight that is not positive
    /// (skipped; the rest of its frame is pooled).
    pub const BAD_HYPOTHESIS: usize = 2;
    /// A `Hypotheses` message not newer than the previous one (rejected;
    /// after `RESYNC_AFTER_FRAMES` in a row the source counts as restarted).
    pub const OUT_OF_ORDER: usize = 3;
    /// An odometry or fused-pose sample with non-finite values (ignored).
    pub const BAD_STREAM_SAMPLE: usize = 4;
    /// The pool was cleared because the odometry restarted its frame.
    pub const ODOMETRY_REINITIALISED: usize = 5;
}

/// The global K-means verifier of claploc.
#[derive(Parser, Debug)]
#[command(name = "claploc-global-verifier", version)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
}

fn main() -> ExitCode {
    service::main("claploc-global-verifier", run)
}

/// Everything the loop's callback changes.
struct Service {
    verifier: KMeansVerifier,
    start_prior: StartPrior,
    /// The newest odometry: stamp and pose.
    odometry: Option<(u64, Pose)>,
    /// The newest fused pose.
    fused: Option<FusedPose>,
    fallen: bool,
    /// The last localized fused pose and the odometry pose of that time,
    /// while fusion is expected to come back to it.
    remembered: Option<(Pose, Pose)>,
    frames: StampGate,
    /// `origin_ns` of the newest pooled frame (the chain an answer continues).
    origin_ns: u64,
    /// Frames in a row whose local estimate was invalid although the frame
    /// had hypotheses (the track lost its support), and the config's limit.
    unsupported_frames: u32,
    lost_after_frames: u32,
    out: GlobalEstimate,
}

impl Service {
    fn odometry_sample(&mut self, rt: &Runtime, o: &Odometry) {
        let p = Pose::from(o.planar);
        if !p.is_finite() {
            rt.reject(reject::BAD_STREAM_SAMPLE);
            return;
        }
        if o.status & odometry_status::REINITIALISED != 0 && self.verifier.pooled() > 0 {
            // the pooled frames' odometry poses are in the old frame
            self.verifier.clear();
            rt.reject(reject::ODOMETRY_REINITIALISED);
        }
        if o.status & odometry_status::REINITIALISED != 0 {
            self.remembered = None;
        }
        self.odometry = Some((o.header.stamp_ns, p));
    }

    fn pose_sample(&mut self, rt: &Runtime, f: &FusedPose) {
        if !Pose::from(f.pose).is_finite() {
            rt.reject(reject::BAD_STREAM_SAMPLE);
            return;
        }
        let fallen = f.status & pose_status::FALLEN != 0;
        if fallen && !self.fallen {
            self.verifier.clear();
        }
        self.fallen = fallen;
        self.fused = Some(*f);
        if f.status & pose_status::NOT_LOCALIZED == 0
            && let Some((_, odometry)) = self.odometry
        {
            self.remembered = Some((Pose::from(f.pose), odometry));
        }
    }

    /// A local estimate of clap-local (published before its frame's
    /// hypotheses): counts the frames without support, as the offline run does.
    fn local_estimate(&mut self, e: &LocalEstimate) {
        if e.valid != 0 {
            self.unsupported_frames = 0;
        } else if e.total > 0 {
            self.unsupported_frames = self.unsupported_frames.saturating_add(1);
        }
    }

    /// The local path lost its support: every new frame is verified.
    fn lost(&self) -> bool {
        self.lost_after_frames > 0 && self.unsupported_frames >= self.lost_after_frames
    }

    fn reset_request(&mut self, r: &ResetRequest) {
        match r.kind {
            // the robot was placed (picked up and put down): the pooled
            // hypotheses, carried by odometry, are from where it was
            reset_kind::SET_POSE => self.verifier.clear(),
            // fusion forgets its pose on purpose: so does the verifier
            reset_kind::OWN_HALF => {
                self.start_prior = StartPrior::OwnHalf;
                self.remembered = None;
            }
            reset_kind::GLOBAL => {
                self.start_prior = StartPrior::None;
                self.remembered = None;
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
        let prior = match localized {
            Some(p) if self.fallen => Prior::Position(p),
            Some(p) => Prior::Pose(p),
            None => match (self.remembered, self.odometry) {
                (Some((pose, then)), Some((_, now))) => {
                    Prior::Pose(pose.compose(&then.between(&now)))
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
    fn frame(&mut self, rt: &Runtime, h: &Hypotheses) -> bool {
        if h.count as usize > MAX_HYPOTHESES {
            rt.reject(reject::COUNT_OVER_CAPACITY);
            return false;
        }
        let odometry = Pose::from(h.odometry_at_frame);
        if !odometry.is_finite() {
            rt.reject(reject::NON_FINITE_ODOMETRY);
            return false;
        }
        if !self.frames.check(h.header.stamp_ns).accepted() {
            rt.reject(reject::OUT_OF_ORDER);
            return false;
        }
        self.origin_ns = h.header.origin_ns;
        let good = |p: &shared_types::Hypothesis| {
            Pose::from(p.pose).is_finite() && p.weight.is_finite() && p.weight > 0.0
        };
        for _ in h.poses().iter().filter(|p| !good(p)) {
            rt.reject(reject::BAD_HYPOTHESIS);
        }
        self.verifier.push_frame(
            &odometry,
            h.poses()
                .iter()
                .filter(|p| good(p))
                .map(|p| (Pose::from(p.pose), p.weight)),
        );
        true
    }

    /// One verifier run; fills `out`, `false` when there is no odometry yet.
    fn verify(&mut self) -> bool {
        let Some((stamp_ns, now)) = self.odometry else {
            return false;
        };
        let (localized, prior) = self.prior();
        self.out = GlobalEstimate {
            header: shared_types::Header {
                stamp_ns,
                origin_ns: self.origin_ns,
                ..shared_types::Header::default()
            },
            ..GlobalEstimate::default()
        };
        if let Some(g) = self.verifier.step(&now, prior) {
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

fn run(args: Args) -> Result<(), String> {
    let config = args.service.load()?;
    let verifier = KMeansVerifier::new(&config).map_err(|e| e.to_string())?;
    let period = Duration::try_from_secs_f64(1.0 / config.verifier.rate_hz).map_err(|e| {
        format!(
            "verifier.rate_hz = {:?} gives no usable period: {e}",
            config.verifier.rate_hz
        )
    })?;
    let rt = Runtime::new(NAME, &config.runtime)
        .map_err(|e| e.to_string())?
        .with_period(period);
    let hypotheses = rt
        .subscriber(&topics::HYPOTHESES)
        .map_err(|e| e.to_string())?;
    let odometry = rt
        .subscriber(&topics::ODOMETRY)
        .map_err(|e| e.to_string())?;
    let poses = rt.subscriber(&topics::POSE).map_err(|e| e.to_string())?;
    let locals = rt
        .subscriber(&topics::LOCAL_ESTIMATE)
        .map_err(|e| e.to_string())?;
    let resets = rt.subscriber(&topics::RESET).map_err(|e| e.to_string())?;
    let estimates = rt
        .publisher(&topics::GLOBAL_ESTIMATE)
        .map_err(|e| e.to_string())?;
    let mut service = Service {
        verifier,
        start_prior: config.localize.start_prior,
        odometry: None,
        fused: None,
        fallen: false,
        remembered: None,
        frames: StampGate::new(RESYNC_AFTER_FRAMES),
        origin_ns: 0,
        unsupported_frames: 0,
        lost_after_frames: config.verifier.lost_after_frames,
        out: GlobalEstimate::default(),
    };
    let mut errors = ThinnedLog::new(NAME, "port");
    let mut report = |e: claploc_runtime::RuntimeError| {
        errors.error(&e);
    };

    let exit = rt
        .run(&[&hypotheses], Some(period), |wake| {
            // frames come at camera rate: reading the 500 Hz streams on each
            // keeps up with their buffers
            let o = odometry.drain(|m| service.odometry_sample(&rt, m));
            let p = poses.drain(|m| service.pose_sample(&rt, m));
            let r = resets.drain(|m| service.reset_request(m));
            let l = locals.drain(|m| service.local_estimate(m));
            for e in [o.err(), p.err(), r.err(), l.err()].into_iter().flatten() {
                report(e);
            }
            let run_now = match wake {
                Wake::Tick { .. } => true,
                Wake::Input(_) => {
                    let mut pooled = false;
                    if let Err(e) = hypotheses.drain(|h| pooled |= service.frame(&rt, h)) {
                        report(e);
                    }
                    // while down, while a restarted fusion bootstraps, or
                    // while the local path has lost its support, every new
                    // frame is verified at once
                    pooled && (service.fallen || service.fusion_came_back() || service.lost())
                }
            };
            if run_now
                && service.verify()
                && let Err(e) = estimates.publish(&service.out)
            {
                report(e);
            }
            ControlFlow::Continue(())
        })
        .map_err(|e| e.to_string())?;
    tracing::info!("{NAME}: leaving ({exit:?})");
    Ok(())
}
