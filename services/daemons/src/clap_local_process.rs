//! `claploc-clap-local`: CLAP's local path as a process: receives, calls
//! [`clap_local::LocalNode`], publishes.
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
//! The frames are corrected with the camera calibration the node learns
//! (`[calibration]`, docs/calibration.md); the calibration is published on
//! `claploc/calibration` at most every `calibration.publish_every_s`, read
//! from `calibration.path` at start and written there on a clean exit.
//!
//! `Health::rejected` codes: [`clap_local::RejectReason`]. Exits 0 on SIGINT/SIGTERM, 2 with a one-line
//! message when it cannot start.

use clap::Parser;
use clap_local::{LocalNode, RejectReason};
use claploc_runtime::service::{self, ServiceArgs, ServiceError, ThinnedLog};
use claploc_runtime::{Runtime, Wake, topics};
use shared_types::LandmarkFrame;
use std::ops::ControlFlow;
use std::process::ExitCode;
use std::time::Duration;

const NAME: &str = "clap-local";
/// The tick that reads the pose streams, and the deadline of one frame.
const PERIOD: Duration = Duration::from_millis(10);

/// CLAP's local path of claploc.
#[derive(Parser, Debug)]
#[command(name = "claploc-clap-local", version)]
struct Args {
    #[command(flatten)]
    service: ServiceArgs,
}

/// The process: parses its command line (its first item is the program's
/// name), runs until SIGINT/SIGTERM.
pub fn main_from(command_line: impl IntoIterator<Item = std::ffi::OsString>) -> ExitCode {
    service::main_from("claploc-clap-local", command_line, run)
}

fn run(args: Args) -> Result<(), ServiceError> {
    let config = args.service.load()?;
    let mut service = LocalNode::new(&config)?;
    let persist = LocalNode::calibration_path(&config);
    // a broken file stops the start; a missing one is the first run
    let loaded = service.load_persisted_calibration(&config)?;
    if let Some(path) = &persist {
        match loaded {
            Some(f) => tracing::info!("{NAME}: calibration from {}: {f:?}", path.display()),
            None => tracing::info!("{NAME}: no calibration at {} yet", path.display()),
        }
    }
    let mut seen = [0u64; RejectReason::COUNT];
    let rt = Runtime::new(NAME, &config.runtime)?.with_period(PERIOD);
    let landmarks = rt.subscriber(&topics::LANDMARKS)?;
    let odometry = rt.subscriber(&topics::ODOMETRY)?;
    let poses = rt.subscriber(&topics::POSE)?;
    let estimates = rt.publisher(&topics::LOCAL_ESTIMATE)?;
    let hypotheses = rt.publisher(&topics::HYPOTHESES)?;
    let calibration = rt.publisher(&topics::CALIBRATION)?;
    let mut newest = LandmarkFrame::default();
    let mut errors = ThinnedLog::new(NAME, "port");
    let mut report = |e: claploc_runtime::RuntimeError| {
        errors.error(&e);
    };

    let exit = rt.run(&[&landmarks], Some(PERIOD), |wake| {
        let o = odometry.drain(|m| service.odometry_sample(m));
        let p = poses.drain(|m| service.pose_sample(m));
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
            if waiting > 1 {
                service.count(RejectReason::Superseded, waiting - 1);
            }
            if waiting > 0 && service.frame(&newest) {
                // the estimate first: fusion waits for it, the verifier
                // runs at its own low rate
                for r in [
                    estimates.publish(service.estimate()).err(),
                    hypotheses.publish(service.hypotheses()).err(),
                ]
                .into_iter()
                .flatten()
                {
                    report(r);
                }
                if let Some(c) = service.calibration_due()
                    && let Err(e) = calibration.publish(&c)
                {
                    report(e);
                }
            }
        }
        rt.health()
            .take_counts(0, service.counters().counts(), &mut seen);
        ControlFlow::Continue(())
    })?;
    tracing::info!("{NAME}: leaving ({exit:?})");
    if let Some(path) = &persist {
        let f = service.calibration_file();
        match f.save(path) {
            Ok(()) => tracing::info!("{NAME}: calibration written to {}: {f:?}", path.display()),
            Err(e) => tracing::error!("{NAME}: cannot write calibration {}: {e}", path.display()),
        }
    }
    Ok(())
}
