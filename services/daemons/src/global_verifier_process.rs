//! `claploc-global-verifier`: CLAP's global K-means verifier as a process:
//! receives, calls [`global_verifier::VerifierNode`], publishes. What the
//! node does (the schedule and its triggers, the prior):
//!
//! Pools the `Hypotheses` of `claploc/hypotheses` in
//! [`global_verifier::KMeansVerifier`] and runs it every `1 / verifier.rate_hz`
//! of odometry time (at the first fused pose of a new stamp, after the
//! odometry of that stamp), and on every new frame of hypotheses while the fused pose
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
//! `Health::rejected` codes: [`global_verifier::node::RejectReason`]. The
//! process wakes on each frame and on a timer at `verifier.rate_hz` (to
//! read the streams); the node decides whether a run is due. Exits 0 on SIGINT/SIGTERM, 2
//! with a one-line message when it cannot start.

use clap::Parser;
use claploc_runtime::service::{self, ServiceArgs, ServiceError, ThinnedLog};
use claploc_runtime::{Runtime, topics};
use global_verifier::VerifierNode;
use global_verifier::node::RejectReason;
use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Duration;

const NAME: &str = "global-verifier";

/// The global K-means verifier of claploc.
#[derive(Parser, Debug)]
#[command(name = "claploc-global-verifier", version)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
}

/// The process: parses its command line (its first item is the program's
/// name), runs until SIGINT/SIGTERM.
pub fn main_from(command_line: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    service::main_from("claploc-global-verifier", command_line, run)
}

fn run(args: Args) -> Result<(), ServiceError> {
    let config = args.service.load()?;
    let mut service = VerifierNode::new(&config)?;
    let mut seen = [0u64; RejectReason::COUNT];
    let period = Duration::try_from_secs_f64(1.0 / config.verifier.rate_hz).map_err(|e| {
        ServiceError::Config(format!(
            "verifier.rate_hz = {:?} gives no usable period: {e}",
            config.verifier.rate_hz
        ))
    })?;
    let rt = Runtime::new(NAME, &config.runtime)?.with_period(period);
    let hypotheses = rt.subscriber(&topics::HYPOTHESES)?;
    let odometry = rt.subscriber(&topics::ODOMETRY)?;
    let poses = rt.subscriber(&topics::POSE)?;
    let locals = rt.subscriber(&topics::LOCAL_ESTIMATE)?;
    let resets = rt.subscriber(&topics::RESET)?;
    let estimates = rt.publisher(&topics::GLOBAL_ESTIMATE)?;
    let mut errors = ThinnedLog::new(NAME, "port");
    let mut report = |e: claploc_runtime::RuntimeError| {
        errors.error(&e);
    };

    let exit = rt.run(&[&hypotheses], Some(period), |_wake| {
        // frames come at camera rate: reading the 500 Hz streams on each
        // keeps up with their buffers
        // odometry before poses: the pose of a stamp finds the
        // odometry of its stamp read (the node verifies at that pose)
        let o = odometry.drain(|m| service.odometry_sample(m));
        let r = resets.drain(|m| service.reset_request(m));
        let l = locals.drain(|m| service.local_estimate(m));
        let h = hypotheses.drain(|h| {
            service.frame(h);
        });
        let mut published = Ok(());
        let p = poses.drain(|m| {
            if service.pose_sample(m)
                && let Err(e) = estimates.publish(service.out())
            {
                published = Err(e);
            }
        });
        for e in [o.err(), r.err(), l.err(), h.err(), p.err(), published.err()]
            .into_iter()
            .flatten()
        {
            report(e);
        }
        rt.health()
            .take_counts(0, service.counters().counts(), &mut seen);
        ControlFlow::Continue(())
    })?;
    tracing::info!("{NAME}: leaving ({exit:?})");
    Ok(())
}
