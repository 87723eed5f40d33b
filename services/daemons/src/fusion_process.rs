//! `claploc-fusion`: the merge stage as a process: receives, calls
//! [`fusion::FusionNode`], publishes. What the node does with each message:
//!
//! * each `Odometry` sample (fallen = `odometry_status::FALLEN`) predicts,
//!   and a `FusedPose` is published for it on `claploc/pose` (stamp and
//!   origin of that sample): 500 Hz, whether or not the local path and the
//!   verifier are alive (without local estimates the stage flags the pose
//!   `ODOMETRY_ONLY` after `localize.odometry_only_after_s`);
//! * each valid `LocalEstimate` weights the particles, carried from its
//!   frame's time to the newest odometry time with the odometry increments
//!   (one stamped after the newest odometry waits until the odometry
//!   reaches its time);
//! * each valid `GlobalEstimate` goes to the merge policy (bootstrap, reset,
//!   recovery after a fall), its centroids carried the same way;
//! * each `ResetRequest` sets the pose (`SET_POSE`), re-initialises
//!   (`OWN_HALF`, `GLOBAL`) or reports a fall (`FALLEN`).
//!
//! After an odometry sample, at `fusion.particles_hz` (10 Hz of odometry
//! time), a subsample of the particles goes to `claploc/particles`, for
//! viewers ([`FusionNode::particles_due`]: it reads the filter only).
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
//! `Health::rejected` codes: [`fusion::node::RejectReason`]. Exits 0 on SIGINT/SIGTERM, 2
//! with a one-line message when it cannot start.

use clap::Parser;
use claploc_geometry::Pose;
use claploc_runtime::service::{self, ServiceArgs, ServiceError, ThinnedLog};
use claploc_runtime::{Runtime, Wake, topics};
use fusion::FusionNode;
use fusion::node::RejectReason;
use shared_types::FusedPose;
use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Duration;

const NAME: &str = "fusion";
/// The odometry period: a cycle longer than this is a deadline miss.
const PERIOD: Duration = Duration::from_millis(2);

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

/// The process: parses its command line (its first item is the program's
/// name), runs until SIGINT/SIGTERM.
pub fn main_from(command_line: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    service::main_from("claploc-fusion", command_line, run)
}

fn run(args: Args) -> Result<(), ServiceError> {
    let config = args.service.load()?;
    let rt = Runtime::new(NAME, &config.runtime)?.with_period(PERIOD);
    let odometry = rt.subscriber(&topics::ODOMETRY)?;
    let locals = rt.subscriber(&topics::LOCAL_ESTIMATE)?;
    let globals = rt.subscriber(&topics::GLOBAL_ESTIMATE)?;
    let resets = rt.subscriber(&topics::RESET)?;
    let poses = rt.publisher(&topics::POSE)?;
    let particles = rt.publisher(&topics::PARTICLES)?;
    let mut service = FusionNode::new(&config, args.initial_pose);
    let mut seen = [0u64; RejectReason::COUNT];
    let mut publish_errors = ThinnedLog::new(NAME, "publish");
    let mut publish = |out: &FusedPose| {
        if let Err(e) = poses.publish(out) {
            publish_errors.error(&e);
        }
    };
    let mut read_errors = ThinnedLog::new(NAME, "read");
    let mut particle_errors = ThinnedLog::new(NAME, "publish particles");

    let exit = rt.run(&[&odometry, &locals, &globals, &resets], None, |wake| {
        let Wake::Input(i) = wake else {
            return ControlFlow::Continue(());
        };
        // resets first, on every wake: a placement sent before a sample
        // applies before it however the wake-ups were ordered (and a
        // request whose notification came before our listener was
        // attached does not wait for the next one)
        if let Err(e) = resets.drain(|m| {
            if service.reset(m) {
                publish(service.out());
            }
        }) {
            read_errors.error(&e);
        }
        let drained = match i {
            0 => odometry
                .drain(|m| {
                    if service.odometry(m) {
                        publish(service.out());
                        if let Some(p) = service.particles_due()
                            && let Err(e) = particles.publish(p)
                        {
                            particle_errors.error(&e);
                        }
                    }
                })
                .inspect(|_| service.apply_pending(&mut publish)),
            1 => locals.drain(|m| {
                if service.local(m) {
                    publish(service.out());
                }
            }),
            2 => globals.drain(|m| {
                if service.global(m) {
                    publish(service.out());
                }
            }),
            _ => Ok(0),
        };
        if let Err(e) = drained {
            read_errors.error(&e);
        }
        rt.health()
            .take_counts(0, service.counters().counts(), &mut seen);
        ControlFlow::Continue(())
    })?;
    tracing::info!("{NAME}: leaving ({exit:?})");
    Ok(())
}
