//! `claploc-fusion`: the merge stage as a process.
//!
//! Drives [`fusion::FusionStage`] with the messages of the pipeline:
//!
//! * each `Odometry` sample (fallen = `odometry_status::FALLEN`) predicts,
//!   and a `FusedPose` is published for it on `claploc/pose` (stamp and
//!   origin of that sample): 500 Hz, whether or not the local path and the
//!   verifier are alive (without local estimates the stage flags the pose
//!   `ODOMETRY_ONLY` after `localize.odometry_only_after_s`);
//! * each valid `LocalEstimate` weights the particles, carried from its
//!   frame's time to the newest odometry time with the odometry increments;
//! * each valid `GlobalEstimate` goes to the merge policy (bootstrap, reset,
//!   recovery after a fall), its centroids carried the same way;
//! * each `ResetRequest` sets the pose (`SET_POSE`), re-initialises
//!   (`OWN_HALF`, `GLOBAL`) or reports a fall (`FALLEN`).
//!
//! A local or global estimate and a reset also publish a pose at once (with
//! the newest odometry stamp and the input's origin), so the pose reflecting
//! a frame does not wait for the next odometry sample. `pose_status::RESET`
//! is set on the first pose after the reset count grew.
//!
//! An odometry message with `REINITIALISED` (a restarted InEKF: a new
//! odometry frame) is re-anchored: the stage sees a continuous odometry.
//!
//! The initial pose: a `SET_POSE` reset request (how a referee placement
//! arrives on the robot), or `--initial-pose x,y,theta`.
//!
//! `Health::rejected` codes: see [`reject`]. Exits 0 on SIGINT/SIGTERM, 2
//! with a one-line message when it cannot start.

use clap::Parser;
use claploc_geometry::{Pose, PoseHistory};
use claploc_runtime::service::{self, ServiceArgs, ThinnedLog};
use claploc_runtime::{Runtime, StampGate, StampVerdict, Wake, topics};
use fusion::{FusionStage, Measurement};
use global_verifier::GlobalResult;
use rt_config::StartPrior;
use shared_types::{
    FusedPose, GlobalEstimate, LocalEstimate, Odometry, Pose2d, ResetRequest, odometry_status,
    pose_status, reset_kind,
};
use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Duration;

const NAME: &str = "fusion";
/// The odometry period: a cycle longer than this is a deadline miss.
const PERIOD: Duration = Duration::from_millis(2);
/// Odometry samples kept to carry estimates to "now" (1 s at 500 Hz).
const HISTORY: usize = 512;
/// Odometry samples in a row going back in time before their source counts
/// as restarted (0.1 s at 500 Hz; a restarted InEKF says so at once with
/// `REINITIALISED`).
const RESYNC_AFTER_SAMPLES: u32 = 50;
/// Estimates in a row going back in time before their source counts as restarted.
const RESYNC_AFTER_ESTIMATES: u32 = 10;

/// Reason codes of the fusion's `Health::rejected`.
pub mod reject {
    /// An odometry sample with a non-finite pose.
    pub const ODOMETRY_NON_FINITE: usize = 0;
    /// An odometry sample not newer than the previous one (after
    /// `RESYNC_AFTER_SAMPLES` in a row, or at once with `REINITIALISED`, the
    /// source counts as restarted and its samples are used again).
    pub const ODOMETRY_OUT_OF_ORDER: usize = 1;
    /// An odometry sample without the `VALID` status bit.
    pub const ODOMETRY_NOT_VALID: usize = 2;
    /// A local estimate with a non-finite pose or covariance.
    pub const LOCAL_NON_FINITE: usize = 3;
    /// A local estimate not newer than the previous one (resynced after
    /// `RESYNC_AFTER_ESTIMATES` in a row).
    pub const LOCAL_OUT_OF_ORDER: usize = 4;
    /// A local estimate stamped more than `localize.odometry_only_after_s`
    /// after the newest odometry sample.
    pub const LOCAL_FROM_FUTURE: usize = 5;
    /// A global estimate with non-finite centroids or a `chosen` not 0 or 1.
    pub const GLOBAL_INVALID: usize = 6;
    /// A global estimate older than the previous one (resynced after
    /// `RESYNC_AFTER_ESTIMATES` in a row).
    pub const GLOBAL_OUT_OF_ORDER: usize = 7;
    /// A reset request of an unknown kind.
    pub const RESET_UNKNOWN_KIND: usize = 8;
    /// A `SET_POSE` request with a non-finite pose or a negative or
    /// non-finite spread.
    pub const RESET_INVALID_POSE: usize = 9;
    /// The odometry restarted its frame (counted; the stage was re-anchored).
    pub const ODOMETRY_REINITIALISED: usize = 10;
}

/// The fusion stage of claploc.
#[derive(Parser, Debug)]
#[command(name = "claploc-fusion", version)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
    /// The pose at start, field frame: `x,y,theta` (m, m, rad).
    #[arg(long, value_name = "X,Y,THETA", value_parser = parse_pose, allow_hyphen_values = true)]
    initial_pose: Option<Pose>,
}

fn parse_pose(s: &str) -> Result<Pose, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| format!("expected x,y,theta: {e}"))?;
    match v[..] {
        [x, y, theta] if v.iter().all(|x| x.is_finite()) => Ok(Pose::new(x, y, theta)),
        _ => Err(format!(
            "expected three finite numbers x,y,theta, got {s:?}"
        )),
    }
}

fn main() -> ExitCode {
    service::main("claploc-fusion", run)
}

fn seconds(stamp_ns: u64) -> f64 {
    stamp_ns as f64 * 1e-9
}

/// Everything the loop's callback changes.
struct Service {
    stage: FusionStage,
    odometry_only_after: f64,
    /// Maps the odometry source's frame onto the continuous frame the
    /// stage sees (changes when the source re-initialises).
    frame_offset: Pose,
    /// Continuous-frame odometry by time.
    history: PoseHistory,
    last_odometry_ns: Option<u64>,
    odometry_gate: StampGate,
    local_gate: StampGate,
    global_gate: StampGate,
    published_resets: u32,
    out: FusedPose,
}

impl Service {
    /// One odometry sample; `true` when a pose should be published.
    fn odometry(&mut self, rt: &Runtime, o: &Odometry) -> bool {
        let raw = Pose::from(o.planar);
        if !raw.is_finite() {
            rt.reject(reject::ODOMETRY_NON_FINITE);
            return false;
        }
        if o.status & odometry_status::VALID == 0 {
            rt.reject(reject::ODOMETRY_NOT_VALID);
            return false;
        }
        let reinitialised = o.status & odometry_status::REINITIALISED != 0;
        if reinitialised {
            // a new odometry frame, possibly on a new time base
            self.odometry_gate.reset();
        }
        let verdict = self.odometry_gate.check(o.header.stamp_ns);
        if !verdict.accepted() {
            rt.reject(reject::ODOMETRY_OUT_OF_ORDER);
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
        }
        if reinitialised && let Some(last) = last_continuous {
            // continue where the old frame ended (the motion during the
            // source's restart is not known; the landmarks correct it)
            self.frame_offset = last.compose(&raw.inverse());
            rt.reject(reject::ODOMETRY_REINITIALISED);
            // a fresh filter's first seconds (velocity and biases converging)
            // turn its yaw: the heading spread is widened for the local
            // estimates to pull it back
            self.stage.odometry_restarted();
        }
        let odometry = self.frame_offset.compose(&raw);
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
    fn carry_from(&self, t: f64) -> Pose {
        self.history
            .newest()
            .and_then(|(now, _)| self.history.increment(t, now))
            .unwrap_or(Pose::IDENTITY)
    }

    fn local(&mut self, rt: &Runtime, e: &LocalEstimate) -> bool {
        if e.valid != 1 {
            return false;
        }
        let pose = Pose::from(e.pose);
        if !pose.is_finite() || !e.cov.iter().all(|c| c.is_finite()) {
            rt.reject(reject::LOCAL_NON_FINITE);
            return false;
        }
        let t = seconds(e.header.stamp_ns);
        if let Some((now, _)) = self.history.newest()
            && t > now + self.odometry_only_after
        {
            rt.reject(reject::LOCAL_FROM_FUTURE);
            return false;
        }
        if !self.local_gate.check(e.header.stamp_ns).accepted() {
            rt.reject(reject::LOCAL_OUT_OF_ORDER);
            return false;
        }
        let m = Measurement {
            pose: pose.compose(&self.carry_from(t)),
            cov: e.cov,
            support: e.support,
        };
        self.stage.local(t, &m);
        self.fill_now(e.header.origin_ns)
    }

    fn global(&mut self, rt: &Runtime, g: &GlobalEstimate) -> bool {
        if g.valid != 1 {
            return false;
        }
        let centroids = [Pose::from(g.centroids[0]), Pose::from(g.centroids[1])];
        if !centroids.iter().all(Pose::is_finite) || g.chosen > 1 {
            rt.reject(reject::GLOBAL_INVALID);
            return false;
        }
        if !self.global_gate.check(g.header.stamp_ns).accepted() {
            rt.reject(reject::GLOBAL_OUT_OF_ORDER);
            return false;
        }
        let d = self.carry_from(seconds(g.header.stamp_ns));
        let result = GlobalResult {
            centroids: [centroids[0].compose(&d), centroids[1].compose(&d)],
            support: g.support,
            chosen: g.chosen as usize,
            pooled: g.pooled,
        };
        let odometry = self.history.newest().map_or(Pose::IDENTITY, |(_, p)| p);
        self.stage.global(&result, g.prior_support, &odometry);
        self.fill_now(g.header.origin_ns)
    }

    fn reset(&mut self, rt: &Runtime, r: &ResetRequest) -> bool {
        match r.kind {
            reset_kind::SET_POSE => {
                let pose = Pose::from(r.pose);
                if !pose.is_finite() || !r.spread.iter().all(|s| s.is_finite() && *s >= 0.0) {
                    rt.reject(reject::RESET_INVALID_POSE);
                    return false;
                }
                let spread =
                    (r.spread != [0.0; 3]).then(|| (r.spread[0].max(r.spread[1]), r.spread[2]));
                self.stage.set_pose(&pose, spread);
            }
            reset_kind::OWN_HALF => self.stage.reinitialize(StartPrior::OwnHalf),
            reset_kind::GLOBAL => self.stage.reinitialize(StartPrior::None),
            reset_kind::FALLEN => self.stage.fall_reported(),
            _ => {
                rt.reject(reject::RESET_UNKNOWN_KIND);
                return false;
            }
        }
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

fn run(args: Args) -> Result<(), String> {
    let config = args.service.load()?;
    let rt = Runtime::new(NAME, &config.runtime)
        .map_err(|e| e.to_string())?
        .with_period(PERIOD);
    let odometry = rt
        .subscriber(&topics::ODOMETRY)
        .map_err(|e| e.to_string())?;
    let locals = rt
        .subscriber(&topics::LOCAL_ESTIMATE)
        .map_err(|e| e.to_string())?;
    let globals = rt
        .subscriber(&topics::GLOBAL_ESTIMATE)
        .map_err(|e| e.to_string())?;
    let resets = rt.subscriber(&topics::RESET).map_err(|e| e.to_string())?;
    let poses = rt.publisher(&topics::POSE).map_err(|e| e.to_string())?;
    let mut service = Service {
        stage: FusionStage::new(&config, args.initial_pose),
        odometry_only_after: config.localize.odometry_only_after_s,
        frame_offset: Pose::IDENTITY,
        history: PoseHistory::new(HISTORY),
        last_odometry_ns: None,
        odometry_gate: StampGate::new(RESYNC_AFTER_SAMPLES),
        local_gate: StampGate::new(RESYNC_AFTER_ESTIMATES),
        global_gate: StampGate::new(RESYNC_AFTER_ESTIMATES).allowing_equal(),
        published_resets: 0,
        out: FusedPose::default(),
    };
    let mut publish_errors = ThinnedLog::new(NAME, "publish");
    let mut publish = |out: &FusedPose| {
        if let Err(e) = poses.publish(out) {
            publish_errors.error(&e);
        }
    };
    let mut read_errors = ThinnedLog::new(NAME, "read");

    let exit = rt
        .run(&[&odometry, &locals, &globals, &resets], None, |wake| {
            let Wake::Input(i) = wake else {
                return ControlFlow::Continue(());
            };
            // resets first, on every wake: a placement sent before a sample
            // applies before it however the wake-ups were ordered (and a
            // request whose notification came before our listener was
            // attached does not wait for the next one)
            if let Err(e) = resets.drain(|m| {
                if service.reset(&rt, m) {
                    publish(&service.out);
                }
            }) {
                read_errors.error(&e);
            }
            let drained = match i {
                0 => odometry.drain(|m| {
                    if service.odometry(&rt, m) {
                        publish(&service.out);
                    }
                }),
                1 => locals.drain(|m| {
                    if service.local(&rt, m) {
                        publish(&service.out);
                    }
                }),
                2 => globals.drain(|m| {
                    if service.global(&rt, m) {
                        publish(&service.out);
                    }
                }),
                _ => Ok(0),
            };
            if let Err(e) = drained {
                read_errors.error(&e);
            }
            ControlFlow::Continue(())
        })
        .map_err(|e| e.to_string())?;
    tracing::info!("{NAME}: leaving ({exit:?})");
    Ok(())
}
