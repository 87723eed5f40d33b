//! The bridge's process: the services' topics on one side, the ROS 2 node
//! on the other, read on one timer (`ros2.poll_ms`).

mod ports;
mod state;

use crate::Reason;
use crate::convert::{
    Clock, TfTree, goalpost_observations, initialpose_request, marking_observations,
};
use crate::msgs::Empty;
use claploc_geometry::{PoseHistory, PoseMetric};
use claploc_runtime::{Runtime, realtime_and_monotonic_ns, topics};
use intake::RejectLog;
use ports::RosPorts;
use rt_config::Config;
use shared_types::{ResetRequest, reset_kind};
use state::State;
use std::ops::ControlFlow;
use std::time::Duration;

/// Odometry samples kept to look the odometry up at a fused pose's time
/// (2 s at 500 Hz).
const ODOMETRY_HISTORY: usize = 1024;
/// Services whose health the bridge keeps at once.
pub(super) const MAX_SERVICES: usize = 32;
/// ROS messages read per topic and tick at most (a flood waits for the
/// next tick instead of holding the loop).
const MAX_TAKE: usize = 64;

/// Runs the bridge until SIGINT/SIGTERM: the services under
/// `config.runtime.prefix`, the ROS 2 side as `config.ros2` says.
pub fn run(config: &Config) -> Result<(), String> {
    let c = &config.ros2;
    let rt = Runtime::new("ros2", &config.runtime).map_err(|e| e.to_string())?;
    let e = |e: claploc_runtime::RuntimeError| e.to_string();
    let poses = rt.subscriber(&topics::POSE).map_err(e)?;
    let odometry = rt.subscriber(&topics::ODOMETRY).map_err(e)?;
    let health = rt.subscriber(&topics::HEALTH).map_err(e)?;
    let globals = rt.subscriber(&topics::GLOBAL_ESTIMATE).map_err(e)?;
    // the local pile's inputs only when it is published
    let pile_inputs = if c.pile_topic.is_empty() {
        None
    } else {
        Some((
            rt.subscriber(&topics::LOCAL_ESTIMATE).map_err(e)?,
            rt.subscriber(&topics::HYPOTHESES).map_err(e)?,
        ))
    };
    let resets = rt.publisher(&topics::RESET).map_err(e)?;
    let detections = rt.publisher(&topics::DETECTIONS).map_err(e)?;
    // the sensor streams only when configured: a robot that publishes
    // them itself keeps its publisher slot
    let imu_out = (!c.imu_topic.is_empty())
        .then(|| rt.publisher(&topics::IMU))
        .transpose()
        .map_err(e)?;
    let kinematics_out = (!c.support_phase_topic.is_empty())
        .then(|| rt.publisher(&topics::KINEMATICS))
        .transpose()
        .map_err(e)?;
    let ros = RosPorts::open(c)?;
    let (realtime_ns, now_ns) = realtime_and_monotonic_ns();
    let clock = Clock::new(c.stamps, realtime_ns, now_ns);
    let mut s = State {
        c,
        clock,
        rt: &rt,
        log: RejectLog::new(shared_types::stamp::Nanos::SECOND.ns()),
        odometry: PoseHistory::new(ODOMETRY_HISTORY),
        next_pose_ns: 0,
        pose_period_ns: shared_types::stamp::Nanos::period(c.pose_rate_hz).ns(),
        services: Vec::with_capacity(MAX_SERVICES),
        next_diagnostics_ns: 0,
        pending: None,
        observations: Vec::with_capacity(2 * shared_types::MAX_LANDMARKS),
        hardware_id: format!("claploc prefix {}", config.runtime.prefix),
        tree: TfTree::default(),
        contacts: None,
        last_kinematics_ns: 0,
        local: None,
        pile_metric: PoseMetric {
            heading_scale: config.clap.heading_scale,
        },
        pile_radius: config.clap.cluster_min_radius,
        pile: Box::default(),
        next_pile_ns: 0,
        pile_period_ns: shared_types::stamp::Nanos::period(c.pile_rate_hz).ns(),
    };
    eprintln!(
        "claploc ros2: node {}{} on DDS domain {}, services under prefix {:?}: {} out (every {}), {}ready",
        if c.namespace == "/" {
            "/"
        } else {
            &c.namespace
        },
        c.node_name,
        c.domain_id,
        config.runtime.prefix,
        c.pose_topic,
        if c.pose_rate_hz > 0.0 {
            format!("{} Hz", c.pose_rate_hz)
        } else {
            "fused pose".to_string()
        },
        if c.tf || c.odom_tf { "/tf out, " } else { "" },
    );
    s.pile.header.frame_id = c.map_frame.clone();
    let tick = Duration::from_secs_f64(c.poll_ms * 1e-3);
    let tol = c.ray_tolerance_deg.to_radians();
    let mut failure = None;
    let exit = rt
        .run(&[], Some(tick), |_| {
            let r = (|| -> Result<(), claploc_runtime::RuntimeError> {
                odometry.drain(|o| s.odometry(o))?;
                poses.drain(|p| s.pose(p, &ros))?;
                health.drain(|h| s.health(h))?;
                globals.drain(|g| s.centroids(g, &ros))?;
                if let Some((locals, hypotheses)) = &pile_inputs {
                    locals.drain(|l| s.local = (l.valid == 1).then_some(*l))?;
                    hypotheses.drain(|h| s.pile(h, &ros))?;
                }
                Ok(())
            })();
            if let Err(e) = r {
                failure = Some(e.to_string());
                return ControlFlow::Break(());
            }
            s.diagnostics(&ros);
            if let Some(sub) = &ros.initialpose {
                for _ in 0..MAX_TAKE {
                    match sub.take() {
                        Ok(Some((m, _))) => match initialpose_request(&m, &c.map_frame) {
                            Ok(r) => s.reset(r, &resets, &c.initialpose_topic),
                            Err((reason, d)) => s.reject(reason, &c.initialpose_topic, &d),
                        },
                        Ok(None) => break,
                        Err(e) => {
                            s.reject(Reason::Malformed, &c.initialpose_topic, &format!("{e:?}"))
                        }
                    }
                }
            }
            if let Some(server) = &ros.relocalize {
                for _ in 0..MAX_TAKE {
                    match server.receive_request() {
                        Ok(Some((id, _))) => {
                            s.reset(
                                ResetRequest::of_kind(reset_kind::GLOBAL),
                                &resets,
                                &c.relocalize_service,
                            );
                            if server.send_response(id, Empty::default()).is_err() {
                                s.reject(
                                    Reason::PublishFailed,
                                    &c.relocalize_service,
                                    "reply not sent",
                                );
                            }
                        }
                        Ok(None) => break,
                        Err(e) => {
                            s.reject(Reason::Malformed, &c.relocalize_service, &format!("{e:?}"))
                        }
                    }
                }
            }
            if let Some(sub) = &ros.markings {
                for _ in 0..MAX_TAKE {
                    match sub.take() {
                        Ok(Some((m, _))) => s.detections(
                            &m.header,
                            &c.markings_topic,
                            true,
                            |s| {
                                let mut dropped = [0u64; Reason::COUNT];
                                marking_observations(&m, tol, &mut s.observations, |r| {
                                    dropped[r.code()] += 1
                                });
                                for (code, n) in dropped.iter().enumerate() {
                                    for _ in 0..*n {
                                        let r = Reason::ALL[code];
                                        s.reject(r, &c.markings_topic, "an intersection dropped");
                                    }
                                }
                            },
                            &detections,
                        ),
                        Ok(None) => break,
                        Err(e) => s.reject(Reason::Malformed, &c.markings_topic, &format!("{e:?}")),
                    }
                }
            }
            if let Some(sub) = &ros.goalposts {
                for _ in 0..MAX_TAKE {
                    match sub.take() {
                        Ok(Some((m, _))) => s.detections(
                            &m.header,
                            &c.goalposts_topic,
                            false,
                            |s| goalpost_observations(&m, &mut s.observations),
                            &detections,
                        ),
                        Ok(None) => break,
                        Err(e) => {
                            s.reject(Reason::Malformed, &c.goalposts_topic, &format!("{e:?}"))
                        }
                    }
                }
            }
            s.flush_if_waited(&detections);
            if let (Some(sub), Some(out)) = (&ros.imu, &imu_out) {
                for _ in 0..MAX_TAKE {
                    match sub.take() {
                        Ok(Some((m, _))) => s.imu(&m, out),
                        Ok(None) => break,
                        Err(e) => s.reject(Reason::Malformed, &c.imu_topic, &format!("{e:?}")),
                    }
                }
            }
            if let Some(out) = &kinematics_out {
                if let Some(sub) = &ros.phase {
                    for _ in 0..MAX_TAKE {
                        match sub.take() {
                            Ok(Some((m, _))) => s.phase(&m),
                            Ok(None) => break,
                            Err(e) => s.reject(
                                Reason::Malformed,
                                &c.support_phase_topic,
                                &format!("{e:?}"),
                            ),
                        }
                    }
                }
                for (sub, is_static) in [(&ros.tf_static_in, true), (&ros.tf_in, false)] {
                    let Some(sub) = sub else { continue };
                    let what = if is_static { "/tf_static" } else { "/tf" };
                    for _ in 0..MAX_TAKE {
                        match sub.take() {
                            Ok(Some((m, _))) => {
                                s.transforms(&m, is_static);
                                s.feet(out);
                            }
                            Ok(None) => break,
                            Err(e) => s.reject(Reason::Malformed, what, &format!("{e:?}")),
                        }
                    }
                }
            }
            ControlFlow::Continue(())
        })
        .map_err(|e| e.to_string())?;
    if let Some(f) = failure {
        return Err(format!("claploc ros2: {f}"));
    }
    eprintln!("claploc ros2: stopped ({exit:?})");
    Ok(())
}
