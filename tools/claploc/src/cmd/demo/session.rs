//! A session: the services started under the prefix, the robot placed,
//! the live run, the services stopped, the summary and the plot.

use super::live::run_live;
use super::observe::Outputs;
use super::source::RobotSource;
use super::summary::Summary;
use super::{Args, STARTUP_TIMEOUT, feed::Feed};
use crate::cmd::run::{print_stopped, view_spec};
use claploc_launcher::{ChildSpec, Event, POLL_PERIOD, STOP_TIMEOUT, Supervisor};
use claploc_runtime::{Runtime, admin, shutdown, topics};
use iceoryx2::service::port_factory::PortFactory as _;
use rt_config::Config;
use scenario::TimedPose;
use scenario::messages::set_pose_request;
use shared_types::FusedPose;
use std::time::Instant;

#[allow(clippy::too_many_arguments)]
pub(super) fn demo(
    a: &Args,
    config: &Config,
    mut source: RobotSource,
    prefix: &str,
    names: &[&'static str],
    bin_dir: &std::path::Path,
    config_path: &std::path::Path,
) -> Result<(), String> {
    let rt = Runtime::with_prefix("demo", prefix).map_err(|e| e.to_string())?;
    let feed = Feed::new(&rt).map_err(|e| e.to_string())?;
    let reset = rt.publisher(&topics::RESET).map_err(|e| e.to_string())?;
    let poses = rt.subscriber(&topics::POSE).map_err(|e| e.to_string())?;
    let landmarks = rt
        .subscriber(&topics::LANDMARKS)
        .map_err(|e| e.to_string())?;
    let locals = rt
        .subscriber(&topics::LOCAL_ESTIMATE)
        .map_err(|e| e.to_string())?;
    let health = rt.subscriber(&topics::HEALTH).map_err(|e| e.to_string())?;
    let calibration = rt
        .subscriber(&topics::CALIBRATION)
        .map_err(|e| e.to_string())?;
    let outputs = Outputs {
        poses,
        landmarks,
        locals,
        health,
        calibration,
    };

    let mut specs = ChildSpec::services(names, bin_dir, config_path, prefix);
    if a.view_wanted() {
        specs.push(view_spec(
            bin_dir,
            config_path,
            prefix,
            a.view_address.as_deref(),
        ));
    }
    let mut sup = Supervisor::start(specs, prefix, &config.runtime).map_err(|e| e.to_string())?;
    println!(
        "claploc demo: {} for {:.0} s at speed {}, prefix {prefix}",
        source.description, a.duration, a.speed
    );
    if let Some(us) = sup.cpu_latency_us() {
        println!("claploc demo: CPU wake-up latency held at {us} us (runtime.cpu_dma_latency_us)");
    }
    // The wake-up events of the inputs the demo feeds: their listeners
    // exist once the services wait on them (a sample notified before its
    // reader's listener exists would wait in the queue unnoticed).
    let events = [
        claploc_runtime::open_event(rt.node(), &topics::IMU),
        claploc_runtime::open_event(rt.node(), &topics::DETECTIONS),
        claploc_runtime::open_event(rt.node(), &topics::RESET),
    ];
    let mut listeners = [0usize; 3];
    let outcome = (|| -> Result<Option<Summary>, String> {
        let mut listening = || -> Result<[usize; 3], String> {
            for (n, e) in listeners.iter_mut().zip(&events) {
                let e = e.as_ref().map_err(|e| e.to_string())?;
                *n = e.dynamic_config().number_of_listeners();
            }
            Ok(listeners)
        };
        if !wait_until_up(&mut sup, names, &mut listening)? {
            return Ok(None);
        }
        print!("{}", attach_help(prefix));
        if let Some(p) = source.initial_pose {
            let r = set_pose_request(&p);
            // fusion answers a reset with a pose at once; until it has (its
            // reset reader may not be connected yet: the verifier also listens
            // on the reset topic), send it again, before any sensor sample
            let deadline = Instant::now() + STARTUP_TIMEOUT;
            let mut confirmed = false;
            while !confirmed && Instant::now() < deadline && shutdown::requested().is_none() {
                reset.publish(&r).map_err(|e| e.to_string())?;
                let until = Instant::now() + std::time::Duration::from_millis(200);
                while !confirmed && Instant::now() < until {
                    outputs
                        .poses
                        .drain(|m: &FusedPose| confirmed |= m.resets >= 1)
                        .map_err(|e| e.to_string())?;
                    std::thread::sleep(std::time::Duration::from_millis(5));
                }
            }
            if !confirmed {
                return Err(
                    "fusion did not take the initial pose (SET_POSE) within the start-up time"
                        .into(),
                );
            }
            println!(
                "initial pose sent (SET_POSE): ({:.2}, {:.2}, {:.1} deg)",
                p.x,
                p.y,
                p.theta.to_degrees()
            );
        } else {
            println!("no initial pose in the scenario: fusion bootstraps on its own");
        }
        run_live(a, &mut source, &mut sup, &feed, &outputs).map(Some)
    })();
    let stopped = sup.stop(STOP_TIMEOUT);
    let restarts: Vec<(String, u32)> = names
        .iter()
        .map(|n| (n.to_string(), sup.restarts(n)))
        .collect();
    let view_restarts = a.view_wanted().then(|| sup.restarts("view"));
    drop(sup);
    print_stopped(&stopped);
    // this process's ports and node go before the prefix is torn down
    drop((events, feed, reset, outputs, rt));
    let Some(summary) = outcome? else {
        println!("claploc demo: interrupted before the services were up");
        return Ok(());
    };
    summary.print(&restarts, view_restarts, &source);
    let svg_poses: Vec<TimedPose> = summary
        .observed
        .poses
        .iter()
        .filter(|p| p.localized)
        .map(|p| TimedPose {
            t: p.t,
            pose: p.pose,
        })
        .collect();
    let svg = claploc_plot::estimate_vs_truth(
        &source.field,
        &format!(
            "claploc demo: {:.0} s live, estimate vs truth",
            summary.elapsed_s
        ),
        &summary.observed.truth,
        &[("claploc (live)", &svg_poses)],
    )
    .map_err(|e| e.to_string())?;
    claploc_plot::write_svg(&a.svg, &svg).map_err(|e| e.to_string())?;
    println!("plot: {}", a.svg.display());
    if stopped.iter().any(|s| !s.clean) {
        return Err("not every service stopped cleanly".to_string());
    }
    Ok(())
}

/// How to attach the bundled tools to the run under `prefix`.
pub(super) fn attach_help(prefix: &str) -> String {
    format!(
        "attach the bundled tools to this run with --prefix {prefix}:\n  \
         claploc probe --prefix {prefix} --duration 10      # latency of every hop\n  \
         claploc trace record --prefix {prefix} --output run.mcap --duration 10\n  \
         claploc trace info --trace run.mcap\n"
    )
}

/// Waits until every service's node is alive and the inputs the demo
/// feeds (imu, detections, reset) have listeners (`listening` counts them).
/// `Ok(false)`: interrupted by a signal.
pub(super) fn wait_until_up(
    sup: &mut Supervisor,
    names: &[&str],
    listening: &mut dyn FnMut() -> Result<[usize; 3], String>,
) -> Result<bool, String> {
    let deadline = Instant::now() + STARTUP_TIMEOUT;
    let mut events = Vec::new();
    loop {
        if shutdown::requested().is_some() {
            return Ok(false);
        }
        sup.poll(Instant::now(), &mut events)
            .map_err(|e| e.to_string())?;
        if let Some(e) = events.iter().find(|e| matches!(e, Event::Exited { .. })) {
            return Err(format!("a service ended during startup: {e}"));
        }
        let nodes = admin::list_nodes(sup.prefix()).map_err(|e| e.to_string())?;
        let down: Vec<&str> = names
            .iter()
            .copied()
            .filter(|n| {
                !nodes
                    .iter()
                    .any(|e| e.name == *n && e.liveness == admin::NodeLiveness::Alive)
            })
            .collect();
        let [imu_readers, frame_readers, reset_readers] = listening()?;
        let wants = |n: &str| names.contains(&n);
        let inputs_ready = (!wants("inekf") || imu_readers >= 1)
            && (!wants("intake") || frame_readers >= 1)
            && (!wants("fusion") || reset_readers >= 1);
        if down.is_empty() && inputs_ready {
            return Ok(true);
        }
        if Instant::now() >= deadline {
            return Err(format!(
                "the services did not come up within {} s (not up: {}; listeners: imu {imu_readers}, detections {frame_readers}, reset {reset_readers})",
                STARTUP_TIMEOUT.as_secs(),
                if down.is_empty() {
                    "none".to_string()
                } else {
                    down.join(", ")
                }
            ));
        }
        std::thread::sleep(POLL_PERIOD);
    }
}
