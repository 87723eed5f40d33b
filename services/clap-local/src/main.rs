//! `claploc-clap-local`: CLAP's local path as a process.
//!
//! On each landmark frame of `claploc/landmarks` (the newest wins when
//! several are waiting) it runs [`clap_local::ClapLocal`]: observations,
//! pair hypotheses, and the local cluster around the prior, the fused pose
//! of `claploc/pose` at the frame's time. It publishes the `LocalEstimate`
//! (valid 0 without a prior or without support) and the frame's
//! `Hypotheses` with the odometry pose at the frame's time, for the
//! verifier. Both carry the frame's `stamp_ns` and `origin_ns`.
//!
//! The 500 Hz odometry and fused-pose streams are read into short
//! histories on a 10 ms tick and before each frame, so a frame that arrives
//! late finds the poses of its own time. While fusion says
//! `NOT_LOCALIZED` there is no prior: hypotheses only.
//!
//! `Health::rejected` codes: [`clap_local::reason`] (0-5), then
//! [`FRAME_COUNT_OVER_CAPACITY`], [`FRAME_OUT_OF_ORDER`], [`SUPERSEDED`],
//! [`STREAM_SAMPLE_INVALID`]. Exits 0 on SIGINT/SIGTERM, 2 with a one-line
//! message when it cannot start.

use clap::Parser;
use clap_local::{ClapLocal, RawObservation, reason};
use claploc_geometry::{Pose, PoseHistory};
use claploc_runtime::service::{self, ServiceArgs, ThinnedLog};
use claploc_runtime::{Runtime, StampGate, Wake, topics};
use shared_types::{
    FusedPose, Hypotheses, Hypothesis, LandmarkFrame, LocalEstimate, MAX_LANDMARKS, Odometry,
    Pose2d, odometry_status, pose_status,
};
use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Duration;

const NAME: &str = "clap-local";
/// The tick that reads the pose streams, and the deadline of one frame.
const PERIOD: Duration = Duration::from_millis(10);
/// Samples kept of the odometry and fused-pose streams (1 s at 500 Hz):
/// the longest a frame may arrive after its exposure and still find them.
const HISTORY: usize = 512;
/// Reason code: a frame whose `count` exceeds the message capacity.
const FRAME_COUNT_OVER_CAPACITY: usize = reason::COUNT;
/// Reason code: a frame not newer than the previous frame used (after
/// [`RESYNC_AFTER_FRAMES`] such frames in a row the source counts as
/// restarted and its frames are used again).
const FRAME_OUT_OF_ORDER: usize = reason::COUNT + 1;
/// Frames in a row going back in time before their source counts as restarted.
const RESYNC_AFTER_FRAMES: u32 = 10;
/// Reason code: a frame replaced by a newer one waiting with it.
const SUPERSEDED: usize = reason::COUNT + 2;
/// Reason code: an odometry or fused-pose sample with non-finite values or
/// older than the previous one (not used).
const STREAM_SAMPLE_INVALID: usize = reason::COUNT + 3;

/// CLAP's local path of claploc.
#[derive(Parser, Debug)]
#[command(name = "claploc-clap-local", version)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
}

fn main() -> ExitCode {
    service::main("claploc-clap-local", run)
}

fn seconds(stamp_ns: u64) -> f64 {
    stamp_ns as f64 * 1e-9
}

/// Everything the loop's callback changes.
struct Service {
    local: ClapLocal,
    counted: [u64; reason::COUNT],
    odometry: PoseHistory,
    fused: PoseHistory,
    localized: bool,
    /// Fusion says the heading is lost (a fall, until the verifier gives it
    /// back): the frame's estimate confirms no pose to gate foreign
    /// observations by.
    fallen: bool,
    frames: StampGate,
    hypotheses: Box<Hypotheses>,
    estimate: LocalEstimate,
}

impl Service {
    fn odometry_sample(&mut self, rt: &Runtime, o: &Odometry) {
        if o.status & odometry_status::REINITIALISED != 0 {
            // a new odometry frame: the old samples are not comparable
            self.odometry.clear();
        }
        if !self
            .odometry
            .push(seconds(o.header.stamp_ns), Pose::from(o.planar))
        {
            rt.reject(STREAM_SAMPLE_INVALID);
        }
    }

    fn pose_sample(&mut self, rt: &Runtime, p: &FusedPose) {
        self.localized = p.status & pose_status::NOT_LOCALIZED == 0;
        self.fallen = p.status & pose_status::FALLEN != 0;
        if !self.localized || p.status & pose_status::RESET != 0 {
            // the pose jumped (or is none): no interpolation across it
            self.fused.clear();
        }
        if self.localized
            && !self
                .fused
                .push(seconds(p.header.stamp_ns), Pose::from(p.pose))
        {
            rt.reject(STREAM_SAMPLE_INVALID);
        }
    }

    /// Runs the local path on `frame`; `false` when it was rejected.
    fn frame(&mut self, rt: &Runtime, frame: &LandmarkFrame) -> bool {
        if frame.count as usize > MAX_LANDMARKS {
            rt.reject(FRAME_COUNT_OVER_CAPACITY);
            return false;
        }
        let stamp = frame.header.stamp_ns;
        if !self.frames.check(stamp).accepted() {
            rt.reject(FRAME_OUT_OF_ORDER);
            return false;
        }
        let t = seconds(stamp);
        self.local
            .set_observations(frame.landmarks().iter().map(RawObservation::from));
        self.local.generate();
        let odometry = self
            .odometry
            .at_or_carried(t, &self.odometry)
            .unwrap_or(Pose::IDENTITY);
        let prior = if self.localized {
            self.fused.at_or_carried(t, &self.odometry)
        } else {
            None
        };
        let estimate = prior.and_then(|p| self.local.cluster(&p));
        for (code, (now, before)) in self
            .local
            .counters()
            .iter()
            .zip(self.counted.iter_mut())
            .enumerate()
        {
            for _ in *before..*now {
                rt.reject(code);
            }
            *before = *now;
        }

        let header = shared_types::Header {
            stamp_ns: stamp,
            origin_ns: frame.header.origin_ns,
            ..shared_types::Header::default()
        };
        self.estimate = LocalEstimate {
            header,
            frame_seq: frame.header.seq,
            prior: Pose2d::from(prior.unwrap_or(Pose::IDENTITY)),
            total: self.local.hypotheses().len() as u32,
            ..LocalEstimate::default()
        };
        if let Some(e) = estimate {
            self.estimate.pose = Pose2d::from(e.pose);
            self.estimate.cov = e.cov;
            self.estimate.support = e.support;
            self.estimate.total = e.total;
            self.estimate.valid = 1;
        }
        let h = &mut *self.hypotheses;
        h.header = header;
        h.frame_seq = frame.header.seq;
        h.odometry_at_frame = Pose2d::from(odometry);
        h.truncated = self.local.truncated() as u32;
        // the pool's foreign gate, as the offline run does (tools/offline/src/clap.rs)
        let confirmed = estimate.filter(|_| !self.fallen).map(|e| e.pose);
        let mut n = 0;
        for (dst, src) in h
            .poses
            .iter_mut()
            .zip(self.local.pool_hypotheses(confirmed.as_ref()))
        {
            *dst = Hypothesis {
                pose: Pose2d::from(src.pose),
                weight: src.weight,
            };
            n += 1;
        }
        h.count = n as u32;
        true
    }
}

fn run(args: Args) -> Result<(), String> {
    let config = args.service.load()?;
    let local = ClapLocal::new(&config).map_err(|e| e.to_string())?;
    let rt = Runtime::new(NAME, &config.runtime)
        .map_err(|e| e.to_string())?
        .with_period(PERIOD);
    let landmarks = rt
        .subscriber(&topics::LANDMARKS)
        .map_err(|e| e.to_string())?;
    let odometry = rt
        .subscriber(&topics::ODOMETRY)
        .map_err(|e| e.to_string())?;
    let poses = rt.subscriber(&topics::POSE).map_err(|e| e.to_string())?;
    let estimates = rt
        .publisher(&topics::LOCAL_ESTIMATE)
        .map_err(|e| e.to_string())?;
    let hypotheses = rt
        .publisher(&topics::HYPOTHESES)
        .map_err(|e| e.to_string())?;
    let mut service = Service {
        local,
        counted: [0; reason::COUNT],
        odometry: PoseHistory::new(HISTORY),
        fused: PoseHistory::new(HISTORY),
        localized: false,
        fallen: false,
        frames: StampGate::new(RESYNC_AFTER_FRAMES),
        hypotheses: Box::new(Hypotheses::empty()),
        estimate: LocalEstimate::default(),
    };
    let mut newest = LandmarkFrame::default();
    let mut errors = ThinnedLog::new(NAME, "port");
    let mut report = |e: claploc_runtime::RuntimeError| {
        errors.error(&e);
    };

    let exit = rt
        .run(&[&landmarks], Some(PERIOD), |wake| {
            let o = odometry.drain(|m| service.odometry_sample(&rt, m));
            let p = poses.drain(|m| service.pose_sample(&rt, m));
            for e in [o.err(), p.err()].into_iter().flatten() {
                report(e);
            }
            if let Wake::Input(_) = wake {
                let mut waiting = 0;
                match landmarks.drain(|f| {
                    newest = *f;
                    waiting += 1;
                }) {
                    Ok(_) => {}
                    Err(e) => report(e),
                }
                for _ in 1..waiting {
                    rt.reject(SUPERSEDED);
                }
                if waiting > 0 && service.frame(&rt, &newest) {
                    // the estimate first: fusion waits for it, the verifier
                    // runs at its own low rate
                    for r in [
                        estimates.publish(&service.estimate).err(),
                        hypotheses.publish(&service.hypotheses).err(),
                    ]
                    .into_iter()
                    .flatten()
                    {
                        report(r);
                    }
                }
            }
            ControlFlow::Continue(())
        })
        .map_err(|e| e.to_string())?;
    tracing::info!("{NAME}: leaving ({exit:?})");
    Ok(())
}
