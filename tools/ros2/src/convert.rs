//! The conversions between claploc's messages and ROS 2's: pure functions,
//! the clock an argument.

use crate::Reason;
use crate::msgs::{
    BoundedPoseArray, DiagnosticStatus, GoalpostArray, Header, Imu, KeyValue, MarkingArray,
    MarkingIntersection, Phase, Point, Pose, PoseWithCovariance, PoseWithCovarianceStamped,
    Quaternion, Time, Transform, TransformStamped, level,
};
use claploc_geometry::{Pose as Pose2, PoseMetric, angle_diff};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rt_config::Ros2Stamps;
use scenario::{FootRecord, Observation};
use shared_types::reject::RejectCode;
use shared_types::stamp::seconds;
use shared_types::{
    FusedPose, Health, Hypotheses, ImuSample, Label, LegKinematics, LocalEstimate, Pose2d,
    ResetRequest,
};

/// The mapping between the services' stamps and ROS time: ROS ns =
/// stamp ns + `offset_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Clock {
    /// ROS time minus the services' time, ns.
    pub offset_ns: i64,
}

impl Clock {
    /// The mapping for `stamps`, with the clocks read now: `realtime_ns`
    /// (`CLOCK_REALTIME`, ROS time) and `monotonic_ns`.
    pub fn new(stamps: Ros2Stamps, realtime_ns: i64, monotonic_ns: u64) -> Self {
        Self {
            offset_ns: match stamps {
                Ros2Stamps::Monotonic => realtime_ns.saturating_sub(monotonic_ns as i64),
                Ros2Stamps::Ros => 0,
            },
        }
    }

    /// A services' stamp as ROS time.
    pub fn to_ros(&self, stamp_ns: u64) -> Time {
        Time::from_nanos((stamp_ns as i64).saturating_add(self.offset_ns))
    }

    /// A ROS time as a services' stamp; `None` for a `nanosec` not below
    /// 1e9 or a time before the services' clock starts.
    pub fn to_stamp(&self, t: Time) -> Option<u64> {
        let ns = t.to_nanos()?.checked_sub(self.offset_ns)?;
        u64::try_from(ns).ok().filter(|s| *s > 0)
    }
}

/// A header in `frame` at the services' `stamp_ns`.
pub fn header(clock: &Clock, stamp_ns: u64, frame: &str) -> Header {
    Header {
        stamp: clock.to_ros(stamp_ns),
        frame_id: frame.to_string(),
    }
}

/// Indices of x, y and yaw in ROS's 6x6 pose covariance.
const POSE_AXES: [usize; 3] = [0, 1, 5];

/// The fused pose as a `PoseWithCovarianceStamped` in `map_frame`: z 0,
/// the 3x3 (x, y, theta) covariance in the x, y, yaw rows and columns of
/// the 6x6, the rest 0 (as nav2's AMCL does).
pub fn pose_message(clock: &Clock, p: &FusedPose, map_frame: &str) -> PoseWithCovarianceStamped {
    let mut pose = PoseWithCovariance {
        pose: planar_pose(&p.pose),
        ..PoseWithCovariance::default()
    };
    for (a, &i) in POSE_AXES.iter().enumerate() {
        for (b, &j) in POSE_AXES.iter().enumerate() {
            pose.covariance.0[i * 6 + j] = p.cov[a * 3 + b];
        }
    }
    PoseWithCovarianceStamped {
        header: header(clock, p.header.stamp_ns, map_frame),
        pose,
    }
}

/// A planar pose as a ROS pose (z 0, a rotation about z).
pub fn planar_pose(p: &Pose2d) -> Pose {
    Pose {
        position: Point {
            x: p.x,
            y: p.y,
            z: 0.0,
        },
        orientation: Quaternion::yaw(p.theta),
    }
}

/// The local pile of one frame into `out` (its poses replaced): the pair
/// hypotheses of `h` closer than `radius` to the local estimate's pose
/// under `metric` (clap-local's pose metric and its final cluster window,
/// `clap.cluster_min_radius`), in the frame's order, as many as `out`
/// holds. Returns how many in the window were left out for the capacity.
/// Nothing when `local` is no estimate or of another frame.
pub fn local_pile(
    h: &Hypotheses,
    local: &LocalEstimate,
    metric: &PoseMetric,
    radius: f64,
    out: &mut BoundedPoseArray,
) -> usize {
    out.clear();
    if local.valid != 1 || local.frame_seq != h.frame_seq {
        return 0;
    }
    let center = Pose2::new(local.pose.x, local.pose.y, local.pose.theta);
    let r2 = radius * radius;
    let mut left_out = 0;
    for hyp in h.poses() {
        let p = Pose2::new(hyp.pose.x, hyp.pose.y, hyp.pose.theta);
        // a non-finite pose compares false and stays out
        if metric.distance_sq(&p, &center) < r2 && !out.push(planar_pose(&hyp.pose)) {
            left_out += 1;
        }
    }
    left_out
}

/// A transform `parent -> child` of the planar pose `p` (the child's pose
/// in the parent's frame) at the services' `stamp_ns`.
pub fn transform(
    clock: &Clock,
    stamp_ns: u64,
    parent: &str,
    child: &str,
    p: &Pose2,
) -> TransformStamped {
    TransformStamped {
        header: header(clock, stamp_ns, parent),
        child_frame_id: child.to_string(),
        transform: Transform {
            translation: Point {
                x: p.x,
                y: p.y,
                z: 0.0,
            },
            rotation: Quaternion::yaw(p.theta),
        },
    }
}

/// `map -> odom`: the fused pose (the base in the map) after the inverse
/// of the odometry pose (the base in the odometry frame) at the same time.
pub fn map_to_odom(fused: &Pose2, odometry: &Pose2) -> Pose2 {
    fused.compose(&odometry.inverse())
}

/// The yaw of a quaternion (x, y, z, w), normalised first; `None` when it
/// is not finite or far from unit length (norm outside [0.5, 1.5]).
pub fn yaw_of(q: &Quaternion) -> Option<f64> {
    let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
    if !(n.is_finite() && (0.5..=1.5).contains(&n)) {
        return None;
    }
    let (x, y, z, w) = (q.x / n, q.y / n, q.z / n, q.w / n);
    Some((2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z)))
}

/// An `/initialpose` as a `SET_POSE` reset: the pose in `map_frame`, the
/// spread the square roots of the x, y and yaw variances (all zero: the
/// configured spread).
pub fn initialpose_request(
    m: &PoseWithCovarianceStamped,
    map_frame: &str,
) -> Result<ResetRequest, (Reason, String)> {
    if m.header.frame_id != map_frame {
        return Err((
            Reason::WrongFrame,
            format!("frame {:?}, not {map_frame:?}", m.header.frame_id),
        ));
    }
    let p = &m.pose.pose.position;
    let Some(theta) = yaw_of(&m.pose.pose.orientation) else {
        return Err((
            Reason::BadPose,
            format!(
                "orientation {:?} is not a unit quaternion",
                m.pose.pose.orientation
            ),
        ));
    };
    if !(p.x.is_finite() && p.y.is_finite()) {
        return Err((
            Reason::BadPose,
            format!("position ({}, {}) is not finite", p.x, p.y),
        ));
    }
    let mut spread = [0.0; 3];
    for (s, &i) in spread.iter_mut().zip(&POSE_AXES) {
        let var = m.pose.covariance.0[i * 6 + i];
        if !(var.is_finite() && var >= 0.0) {
            return Err((
                Reason::BadPose,
                format!("covariance[{}] = {var} is not a variance", i * 6 + i),
            ));
        }
        *s = var.sqrt();
    }
    Ok(ResetRequest::set_pose(
        Pose2d {
            x: p.x,
            y: p.y,
            theta,
        },
        spread,
    ))
}

/// The checks every sensor message (detections, IMU) passes before its
/// content is read: its `frame`, a valid stamp, not stale. Returns the
/// services' stamp.
pub fn check_header(
    h: &Header,
    clock: &Clock,
    frame: &str,
    now_ros_ns: i64,
    max_age_ns: i64,
) -> Result<u64, (Reason, String)> {
    if h.frame_id != frame {
        return Err((
            Reason::WrongFrame,
            format!("frame {:?}, not {frame:?}", h.frame_id),
        ));
    }
    let stamp = check_stamp(h.stamp, clock)?;
    check_age(h.stamp, now_ros_ns, max_age_ns)?;
    Ok(stamp)
}

/// A ROS stamp as the services' stamp, or `BadStamp`.
pub fn check_stamp(t: Time, clock: &Clock) -> Result<u64, (Reason, String)> {
    clock.to_stamp(t).ok_or_else(|| {
        (
            Reason::BadStamp,
            format!(
                "stamp {}.{:09} is not a time of the services' clock",
                t.sec, t.nanosec
            ),
        )
    })
}

/// `Stale` when the ROS stamp `t` is more than `max_age_ns` before now.
pub fn check_age(t: Time, now_ros_ns: i64, max_age_ns: i64) -> Result<(), (Reason, String)> {
    let age = now_ros_ns - t.to_nanos().unwrap_or(0);
    if age > max_age_ns {
        return Err((
            Reason::Stale,
            format!("stamp {:.3} s old", age as f64 * 1e-9),
        ));
    }
    Ok(())
}

/// The bridge's reason for a sample the intake's sample check refused.
fn sample_rejection(e: intake::udp::DecodeError) -> (Reason, String) {
    let reason = match e.reason {
        intake::Reason::NonFinite => Reason::NonFinite,
        _ => Reason::BadSample,
    };
    (reason, e.detail)
}

/// An `Imu` as claploc's IMU sample at the services' stamp: its header
/// checked as every sensor message's (frame `imu_frame`), its rate and
/// acceleration by the intake's IMU check (the one of every IMU input).
/// The orientation and the covariances are not used.
pub fn imu_sample(
    m: &Imu,
    clock: &Clock,
    imu_frame: &str,
    now_ros_ns: i64,
    max_age_ns: i64,
) -> Result<ImuSample, (Reason, String)> {
    let stamp = check_header(&m.header, clock, imu_frame, now_ros_ns, max_age_ns)?;
    let v = |p: &Point| [p.x, p.y, p.z];
    let mut s = intake::udp::imu_sample(
        seconds(stamp),
        v(&m.angular_velocity),
        v(&m.linear_acceleration),
    )
    .map_err(sample_rejection)?;
    // exact, not through seconds
    s.header.stamp_ns = stamp;
    Ok(s)
}

/// The feet in contact for a support phase: (left, right).
pub fn phase_contacts(m: &Phase) -> Result<(bool, bool), (Reason, String)> {
    match m.phase {
        Phase::LEFT_STANCE => Ok((true, false)),
        Phase::RIGHT_STANCE => Ok((false, true)),
        Phase::DOUBLE_STANCE => Ok((true, true)),
        p => Err((
            Reason::BadPhase,
            format!("phase {p}, not LEFT_STANCE (0), RIGHT_STANCE (1) or DOUBLE_STANCE (2)"),
        )),
    }
}

/// The kinematics of both soles (positions in the IMU frame, m) at the
/// services' `stamp_ns`, through the intake's kinematics check: the left
/// sole foot id 0, the right 1, contact from the support phase.
pub fn kinematics_sample(
    stamp_ns: u64,
    soles: [[f64; 3]; 2],
    contacts: (bool, bool),
) -> Result<LegKinematics, (Reason, String)> {
    let feet = [
        FootRecord {
            id: 0,
            contact: contacts.0,
            pos: soles[0],
            cov: None,
        },
        FootRecord {
            id: 1,
            contact: contacts.1,
            pos: soles[1],
            cov: None,
        },
    ];
    let mut k =
        intake::udp::kinematics_sample(seconds(stamp_ns), &feet).map_err(sample_rejection)?;
    k.header.stamp_ns = stamp_ns;
    Ok(k)
}

/// Frames a [`TfTree`] holds at most (later new frames are not kept).
pub const MAX_TF_FRAMES: usize = 256;
/// Links walked up from a frame at most (a deeper tree, or a cycle, is
/// not connected).
const MAX_TF_DEPTH: usize = 32;

/// One `parent -> child` transform of the robot's tree.
#[derive(Debug, Clone)]
struct Link {
    child: String,
    parent: String,
    /// The child's pose in the parent.
    pose: Isometry3<f64>,
    /// The services' stamp; 0 for a static transform.
    stamp_ns: u64,
}

/// The newest transform of each frame from `/tf` and `/tf_static`, as
/// tf2's buffer holds them (without the history: the newest wins), and
/// the lookup of one frame in another through their common ancestor.
#[derive(Debug, Default)]
pub struct TfTree {
    links: Vec<Link>,
}

impl TfTree {
    /// Keeps `t` as its child's transform (`stamp_ns` the services' stamp,
    /// 0 for a static one). `Err` for a non-finite translation or no unit
    /// quaternion (not kept); `Ok(false)` when the tree is full and the
    /// frame new.
    pub fn update(
        &mut self,
        t: &TransformStamped,
        stamp_ns: u64,
    ) -> Result<bool, (Reason, String)> {
        let tr = &t.transform.translation;
        let q = &t.transform.rotation;
        let n = (q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w).sqrt();
        if !(tr.x.is_finite() && tr.y.is_finite() && tr.z.is_finite()) {
            return Err((
                Reason::BadTransform,
                format!(
                    "{} -> {}: translation ({}, {}, {}) is not finite",
                    t.header.frame_id, t.child_frame_id, tr.x, tr.y, tr.z
                ),
            ));
        }
        if !(n.is_finite() && (0.5..=1.5).contains(&n)) {
            return Err((
                Reason::BadTransform,
                format!(
                    "{} -> {}: rotation {q:?} is not a unit quaternion",
                    t.header.frame_id, t.child_frame_id
                ),
            ));
        }
        let pose = Isometry3::from_parts(
            Translation3::new(tr.x, tr.y, tr.z),
            UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)),
        );
        if let Some(l) = self.links.iter_mut().find(|l| l.child == t.child_frame_id) {
            if l.parent != t.header.frame_id {
                l.parent.clone_from(&t.header.frame_id);
            }
            l.pose = pose;
            l.stamp_ns = stamp_ns;
            return Ok(true);
        }
        if self.links.len() >= MAX_TF_FRAMES {
            return Ok(false);
        }
        self.links.push(Link {
            child: t.child_frame_id.clone(),
            parent: t.header.frame_id.clone(),
            pose,
            stamp_ns,
        });
        Ok(true)
    }

    /// `frame`'s ancestors with its pose in each: `[(frame, identity),
    /// (parent, pose in parent), ...]` up to the root, and the newest stamp
    /// on the way to each.
    fn up<'a>(&'a self, frame: &'a str, out: &mut Vec<(&'a str, Isometry3<f64>, u64)>) {
        out.clear();
        out.push((frame, Isometry3::identity(), 0));
        let mut at = frame;
        while out.len() <= MAX_TF_DEPTH {
            let Some(l) = self.links.iter().find(|l| l.child == at) else {
                return;
            };
            let (_, pose, stamp) = out[out.len() - 1];
            out.push((&l.parent, l.pose * pose, stamp.max(l.stamp_ns)));
            at = &l.parent;
        }
        // deeper than any robot's tree, or a cycle
        out.clear();
    }

    /// The origin of `frame` in `target` and the newest stamp of the
    /// transforms that connect them (0: static ones only), or `None` when
    /// they are not connected.
    pub fn lookup(&self, target: &str, frame: &str) -> Option<([f64; 3], u64)> {
        let (mut a, mut b) = (Vec::new(), Vec::new());
        self.up(frame, &mut a);
        self.up(target, &mut b);
        for (name, in_common, sa) in &a {
            if let Some((_, target_in_common, sb)) = b.iter().find(|(n, _, _)| n == name) {
                let p = target_in_common.inverse() * in_common;
                let t = p.translation.vector;
                return Some(([t.x, t.y, t.z], (*sa).max(*sb)));
            }
        }
        None
    }
}

/// A detector's confidence: unknown (-1) as 1, else as it is (the
/// intake rejects one outside [0, 1]).
fn confidence(c: f32) -> Option<f64> {
    Some(if c == crate::msgs::Confidence::UNKNOWN {
        1.0
    } else {
        c as f64
    })
}

/// Whether angle `a` is within `tol` of `want` (rad, both in [0, pi]).
fn near(a: f64, want: f64, tol: f64) -> bool {
    (a - want).abs() <= tol
}

/// The label of an intersection from its number of rays, checked against
/// the rays' headings when given (projected on the ground plane): an L has
/// two rays at 90 deg, a T three with two opposite and the third at 90 deg
/// to them, an X four in two opposite pairs at 90 deg; `tol` rad.
pub fn intersection_label(i: &MarkingIntersection, tol: f64) -> Result<Label, Reason> {
    let label = match i.num_rays {
        2 => Label::L,
        3 => Label::T,
        4 => Label::X,
        _ => return Err(Reason::UnknownIntersection),
    };
    if i.rays.is_empty() {
        return Ok(label);
    }
    if i.rays.len() != i.num_rays as usize {
        return Err(Reason::RaysMismatch);
    }
    let mut headings = [0.0f64; 4];
    for (h, r) in headings.iter_mut().zip(&i.rays) {
        if !(r.x.is_finite() && r.y.is_finite()) || r.x.hypot(r.y) < 1e-9 {
            return Err(Reason::RaysInconsistent);
        }
        *h = r.y.atan2(r.x);
    }
    let h = &headings[..i.rays.len()];
    let between = |a: usize, b: usize| angle_diff(h[a], h[b]).abs();
    let half = std::f64::consts::FRAC_PI_2;
    let pi = std::f64::consts::PI;
    let ok = match label {
        Label::L => near(between(0, 1), half, tol),
        Label::T => (0..3).any(|k| {
            let (a, b, c) = (k, (k + 1) % 3, (k + 2) % 3);
            near(between(a, b), pi, tol)
                && near(between(a, c), half, tol)
                && near(between(b, c), half, tol)
        }),
        // every ray has one opposite and two at 90 deg
        _ => (0..4).all(|a| {
            let (mut opposite, mut square) = (0, 0);
            for b in (0..4).filter(|b| *b != a) {
                if near(between(a, b), pi, tol) {
                    opposite += 1;
                } else if near(between(a, b), half, tol) {
                    square += 1;
                }
            }
            opposite == 1 && square == 2
        }),
    };
    if ok {
        Ok(label)
    } else {
        Err(Reason::RaysInconsistent)
    }
}

/// The intersections of a marking message as observations (appended to
/// `out`); those that are no L, T or X are counted in `dropped` by reason.
pub fn marking_observations(
    m: &MarkingArray,
    tol: f64,
    out: &mut Vec<Observation>,
    mut dropped: impl FnMut(Reason),
) {
    for i in &m.intersections {
        match intersection_label(i, tol) {
            Ok(label) => out.push(Observation {
                label,
                x: i.center.x,
                y: i.center.y,
                confidence: confidence(i.confidence.confidence),
            }),
            Err(r) => dropped(r),
        }
    }
}

/// The posts of a goalpost message as `G` observations (the centre of the
/// bounding box on the ground), appended to `out`.
pub fn goalpost_observations(m: &GoalpostArray, out: &mut Vec<Observation>) {
    for p in &m.posts {
        out.push(Observation {
            label: Label::G,
            x: p.bb.center.position.x,
            y: p.bb.center.position.y,
            confidence: confidence(p.confidence.confidence),
        });
    }
}

/// The name of rejection `code` in the health of `service` (its
/// `reject_reasons!` enum), `None` for a service or code the bridge does
/// not know.
pub fn reason_name(service: &str, code: usize) -> Option<&'static str> {
    match service {
        "intake" => intake::Reason::name_of_code(code),
        "inekf" => claploc_inekf::RejectReason::name_of_code(code),
        "clap-local" => clap_local::RejectReason::name_of_code(code),
        "global-verifier" => global_verifier::node::RejectReason::name_of_code(code),
        "fusion" => fusion::node::RejectReason::name_of_code(code),
        "gamecontroller" => gamecontroller::DropReason::name_of_code(code),
        "ros2" => Reason::name_of_code(code),
        _ => None,
    }
}

/// One service's diagnostic status from its latest health report, seen
/// `age_ns` ago, and the report before it (for what changed); stale after
/// `stale_ns`.
pub fn diagnostic_status(
    h: &Health,
    previous: Option<&Health>,
    age_ns: u64,
    stale_ns: u64,
    hardware_id: &str,
) -> DiagnosticStatus {
    let name = h.service_name();
    let rejected: u64 = h.rejected.iter().sum();
    let grew = |f: fn(&Health) -> u64| previous.is_some_and(|p| f(h) > f(p));
    let (level, message) = if age_ns > stale_ns {
        (
            level::STALE,
            format!("no health report for {:.1} s", age_ns as f64 * 1e-9),
        )
    } else if h.period_ns > 0 && h.recent_worst_cycle_ns > h.period_ns {
        (
            level::WARN,
            format!(
                "a cycle of {:.2} ms overran the {:.2} ms period",
                h.recent_worst_cycle_ns as f64 * 1e-6,
                h.period_ns as f64 * 1e-6
            ),
        )
    } else if grew(|h| h.drops) {
        (level::WARN, "inputs lost (sequence gaps)".to_string())
    } else if grew(|h| h.rejected.iter().sum()) {
        (level::OK, "running; inputs rejected".to_string())
    } else {
        (level::OK, "running".to_string())
    };
    let us = |ns: u64| format!("{:.1}", ns as f64 * 1e-3);
    let mut values = vec![
        KeyValue {
            key: "cycles".into(),
            value: h.cycles.to_string(),
        },
        KeyValue {
            key: "deadline_misses".into(),
            value: h.deadline_misses.to_string(),
        },
        KeyValue {
            key: "worst_cycle_us".into(),
            value: us(h.worst_cycle_ns),
        },
        KeyValue {
            key: "recent_worst_cycle_us".into(),
            value: us(h.recent_worst_cycle_ns),
        },
        KeyValue {
            key: "period_us".into(),
            value: us(h.period_ns),
        },
        KeyValue {
            key: "drops".into(),
            value: h.drops.to_string(),
        },
        KeyValue {
            key: "rejected".into(),
            value: rejected.to_string(),
        },
    ];
    for (code, n) in h.rejected.iter().enumerate().filter(|(_, n)| **n > 0) {
        values.push(KeyValue {
            key: match reason_name(name, code) {
                Some(reason) => format!("rejected_{reason}"),
                None => format!("rejected_code_{code}"),
            },
            value: n.to_string(),
        });
    }
    values.push(KeyValue {
        key: "rss_mb".into(),
        value: format!("{:.1}", h.rss_bytes as f64 / (1024.0 * 1024.0)),
    });
    DiagnosticStatus {
        level,
        name: format!("claploc: {name}"),
        message,
        hardware_id: hardware_id.to_string(),
        values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{BOUNDED_POSES, Confidence, Vector3};
    use shared_types::Hypothesis;

    fn hypotheses(seq: u64, poses: &[(f64, f64, f64)]) -> Box<Hypotheses> {
        let mut h = Box::new(Hypotheses::empty());
        h.frame_seq = seq;
        for (i, &(x, y, theta)) in poses.iter().enumerate() {
            h.poses[i] = Hypothesis {
                pose: Pose2d { x, y, theta },
                weight: 1.0,
            };
        }
        h.count = poses.len() as u32;
        h
    }

    fn local(seq: u64, x: f64, y: f64, theta: f64) -> LocalEstimate {
        LocalEstimate {
            frame_seq: seq,
            pose: Pose2d { x, y, theta },
            valid: 1,
            ..LocalEstimate::default()
        }
    }

    #[test]
    fn the_pile_is_the_window_around_the_local_estimate() {
        let metric = PoseMetric { heading_scale: 1.5 };
        let h = hypotheses(
            7,
            &[
                (1.0, 2.0, 0.1),   // at the estimate
                (1.2, 2.1, 0.0),   // 0.22 m, 0.1 rad: inside 0.3
                (1.0, 2.0, 0.4),   // 0.3 rad * 1.5 = 0.45: outside
                (1.5, 2.0, 0.1),   // 0.5 m: outside
                (-1.0, -2.0, 0.1), // the mirror: outside
                (f64::NAN, 2.0, 0.1),
            ],
        );
        let mut out = Box::<BoundedPoseArray>::default();
        assert_eq!(
            local_pile(&h, &local(7, 1.0, 2.0, 0.1), &metric, 0.3, &mut out),
            0
        );
        let xs: Vec<f64> = out.poses().iter().map(|p| p.position.x).collect();
        assert_eq!(xs, [1.0, 1.2]);
        // the heading scale counts: at 0.5 m/rad the turned one is inside
        let loose = PoseMetric { heading_scale: 0.5 };
        local_pile(&h, &local(7, 1.0, 2.0, 0.1), &loose, 0.3, &mut out);
        assert_eq!(out.poses().len(), 3);
        // another frame's estimate, or none: an empty pile
        local_pile(&h, &local(8, 1.0, 2.0, 0.1), &metric, 0.3, &mut out);
        assert!(out.poses().is_empty());
        let mut none = local(7, 1.0, 2.0, 0.1);
        none.valid = 0;
        local_pile(&h, &none, &metric, 0.3, &mut out);
        assert!(out.poses().is_empty());
    }

    #[test]
    fn a_pile_beyond_the_capacity_is_cut_and_counted() {
        let n = BOUNDED_POSES + 10;
        let poses: Vec<_> = (0..n).map(|i| (i as f64 * 1e-4, 0.0, 0.0)).collect();
        let h = hypotheses(1, &poses);
        let mut out = Box::<BoundedPoseArray>::default();
        let metric = PoseMetric { heading_scale: 1.5 };
        assert_eq!(
            local_pile(&h, &local(1, 0.0, 0.0, 0.0), &metric, 0.3, &mut out),
            10
        );
        assert_eq!(out.poses().len(), BOUNDED_POSES);
    }

    const PI: f64 = std::f64::consts::PI;

    fn clock() -> Clock {
        Clock::new(
            Ros2Stamps::Monotonic,
            1_700_000_000_000_000_000,
            5_000_000_000,
        )
    }

    #[test]
    fn stamps_map_both_ways() {
        let c = clock();
        let t = c.to_ros(6_000_000_001);
        assert_eq!((t.sec, t.nanosec), (1_700_000_001, 1));
        assert_eq!(c.to_stamp(t), Some(6_000_000_001));
        // before the services' clock started
        assert_eq!(c.to_stamp(Time::from_nanos(1_000)), None);
        assert_eq!(
            c.to_stamp(Time {
                sec: 1_700_000_000,
                nanosec: 2_000_000_000
            }),
            None
        );
        let ros = Clock::new(Ros2Stamps::Ros, 123, 456);
        assert_eq!(ros.offset_ns, 0);
        assert_eq!(ros.to_stamp(Time::from_nanos(77)), Some(77));
    }

    #[test]
    fn the_covariance_fills_x_y_and_yaw_of_the_6x6() {
        let mut p = FusedPose {
            pose: Pose2d {
                x: 1.0,
                y: -2.0,
                theta: PI / 2.0,
            },
            ..FusedPose::default()
        };
        p.cov = [1.0, 2.0, 3.0, 2.0, 5.0, 6.0, 3.0, 6.0, 9.0];
        p.header.stamp_ns = 5_000_000_000;
        let m = pose_message(&clock(), &p, "map");
        assert_eq!(m.header.frame_id, "map");
        assert_eq!(m.header.stamp.sec, 1_700_000_000);
        let c = &m.pose.covariance.0;
        assert_eq!((c[0], c[1], c[5]), (1.0, 2.0, 3.0));
        assert_eq!((c[6], c[7], c[11]), (2.0, 5.0, 6.0));
        assert_eq!((c[30], c[31], c[35]), (3.0, 6.0, 9.0));
        assert_eq!(c.iter().filter(|v| **v != 0.0).count(), 9);
        assert!((yaw_of(&m.pose.pose.orientation).unwrap() - PI / 2.0).abs() < 1e-12);
        assert_eq!(m.pose.pose.position.y, -2.0);
    }

    #[test]
    fn map_to_odom_composes_with_the_odometry_to_the_fused_pose() {
        let fused = Pose2::new(2.0, 1.0, 0.5);
        let odom = Pose2::new(-1.0, 3.0, -1.2);
        let t = map_to_odom(&fused, &odom);
        let back = t.compose(&odom);
        assert!(back.distance(&fused) < 1e-12);
        assert!(angle_diff(back.theta, fused.theta).abs() < 1e-12);
    }

    fn initialpose(x: f64, yaw: f64, frame: &str) -> PoseWithCovarianceStamped {
        let mut m = PoseWithCovarianceStamped::default();
        m.header.frame_id = frame.into();
        m.pose.pose.position.x = x;
        m.pose.pose.orientation = Quaternion::yaw(yaw);
        m.pose.covariance.0[0] = 0.25;
        m.pose.covariance.0[7] = 0.04;
        m.pose.covariance.0[35] = 0.01;
        m
    }

    #[test]
    fn an_initialpose_is_a_set_pose_reset_or_a_named_rejection() {
        let r = initialpose_request(&initialpose(1.5, -2.0, "map"), "map").unwrap();
        assert_eq!(r.kind, shared_types::reset_kind::SET_POSE);
        assert_eq!(r.poses()[0].x, 1.5);
        assert!((r.poses()[0].theta + 2.0).abs() < 1e-12);
        assert!((r.spread[0] - 0.5).abs() < 1e-12 && (r.spread[2] - 0.1).abs() < 1e-12);
        let e = initialpose_request(&initialpose(1.5, 0.0, "odom"), "map").unwrap_err();
        assert_eq!(e.0, Reason::WrongFrame);
        assert!(e.1.contains("\"odom\""), "{}", e.1);
        let e = initialpose_request(&initialpose(f64::NAN, 0.0, "map"), "map").unwrap_err();
        assert_eq!(e.0, Reason::BadPose);
        let mut m = initialpose(0.0, 0.0, "map");
        m.pose.pose.orientation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert_eq!(
            initialpose_request(&m, "map").unwrap_err().0,
            Reason::BadPose
        );
        let mut m = initialpose(0.0, 0.0, "map");
        m.pose.covariance.0[7] = -1.0;
        let e = initialpose_request(&m, "map").unwrap_err();
        assert!(e.1.contains("covariance[7]"), "{}", e.1);
    }

    fn ray(deg: f64) -> Vector3 {
        let a = deg.to_radians();
        Vector3 {
            x: a.cos(),
            y: a.sin(),
            z: 0.0,
        }
    }

    fn intersection(n: i32, rays: &[f64]) -> MarkingIntersection {
        MarkingIntersection {
            center: Point {
                x: 1.0,
                y: 2.0,
                z: 0.0,
            },
            num_rays: n,
            rays: rays.iter().map(|d| ray(*d)).collect(),
            confidence: Confidence::default(),
        }
    }

    #[test]
    fn intersections_are_labelled_by_their_rays() {
        let tol = 30f64.to_radians();
        let l = |n, r: &[f64]| intersection_label(&intersection(n, r), tol);
        assert_eq!(l(2, &[]), Ok(Label::L));
        assert_eq!(l(3, &[]), Ok(Label::T));
        assert_eq!(l(4, &[]), Ok(Label::X));
        assert_eq!(l(2, &[10.0, 100.0]), Ok(Label::L));
        assert_eq!(l(2, &[170.0, -100.0]), Ok(Label::L), "across +-180");
        assert_eq!(l(2, &[0.0, 180.0]), Err(Reason::RaysInconsistent), "a line");
        assert_eq!(l(3, &[0.0, 90.0, 180.0]), Ok(Label::T));
        assert_eq!(l(3, &[90.0, 0.0, -90.0]), Ok(Label::T));
        assert_eq!(l(3, &[0.0, 120.0, 240.0]), Err(Reason::RaysInconsistent));
        assert_eq!(l(4, &[5.0, 95.0, 185.0, 275.0]), Ok(Label::X));
        assert_eq!(
            l(4, &[0.0, 90.0, 180.0, 200.0]),
            Err(Reason::RaysInconsistent)
        );
        assert_eq!(l(3, &[0.0, 90.0]), Err(Reason::RaysMismatch));
        assert_eq!(l(5, &[]), Err(Reason::UnknownIntersection));
        assert_eq!(l(1, &[]), Err(Reason::UnknownIntersection));
        let mut zero = intersection(2, &[0.0, 90.0]);
        zero.rays[1] = Vector3::default();
        assert_eq!(
            intersection_label(&zero, tol),
            Err(Reason::RaysInconsistent)
        );
    }

    #[test]
    fn markings_and_goalposts_become_observations() {
        let mut m = MarkingArray::default();
        m.intersections.push(intersection(3, &[0.0, 90.0, 180.0]));
        m.intersections.push(intersection(6, &[]));
        m.intersections[0].confidence.confidence = 0.75;
        let mut out = Vec::new();
        let mut dropped = Vec::new();
        marking_observations(&m, 0.5, &mut out, |r| dropped.push(r));
        assert_eq!(dropped, vec![Reason::UnknownIntersection]);
        assert_eq!(out.len(), 1);
        assert_eq!((out[0].label, out[0].x, out[0].y), (Label::T, 1.0, 2.0));
        assert_eq!(out[0].confidence, Some(0.75));
        let mut g = GoalpostArray::default();
        g.posts.push(crate::msgs::Goalpost::default());
        g.posts[0].bb.center.position.x = 4.0;
        goalpost_observations(&g, &mut out);
        assert_eq!(
            (out[1].label, out[1].x, out[1].confidence),
            (Label::G, 4.0, Some(1.0))
        );
    }

    #[test]
    fn detection_headers_are_checked_for_frame_stamp_and_age() {
        let c = clock();
        let h = header(&c, 6_000_000_000, "base_footprint");
        let now = h.stamp.to_nanos().unwrap() + 100_000_000;
        assert_eq!(
            check_header(&h, &c, "base_footprint", now, 500_000_000),
            Ok(6_000_000_000)
        );
        assert_eq!(
            check_header(&h, &c, "base_link", now, 500_000_000)
                .unwrap_err()
                .0,
            Reason::WrongFrame
        );
        assert_eq!(
            check_header(&h, &c, "base_footprint", now + 1_000_000_000, 500_000_000)
                .unwrap_err()
                .0,
            Reason::Stale
        );
        let zero = Header {
            frame_id: "base_footprint".into(),
            ..Header::default()
        };
        assert_eq!(
            check_header(&zero, &c, "base_footprint", now, 500_000_000)
                .unwrap_err()
                .0,
            Reason::BadStamp
        );
    }

    fn imu(frame: &str, stamp: Time, gz: f64) -> Imu {
        let mut m = Imu::default();
        m.header.frame_id = frame.into();
        m.header.stamp = stamp;
        m.angular_velocity.z = gz;
        m.linear_acceleration.z = 9.81;
        m
    }

    #[test]
    fn an_imu_message_is_an_imu_sample_or_a_named_rejection() {
        let c = clock();
        let stamp = c.to_ros(6_000_000_123);
        let now = stamp.to_nanos().unwrap() + 10_000_000;
        let max_age = 500_000_000;
        let s = imu_sample(&imu("imu_link", stamp, 0.5), &c, "imu_link", now, max_age).unwrap();
        assert_eq!(s.header.stamp_ns, 6_000_000_123);
        assert_eq!((s.gyro[2], s.accel[2]), (0.5, 9.81));
        let e = |m: &Imu, now| imu_sample(m, &c, "imu_link", now, max_age).unwrap_err();
        assert_eq!(e(&imu("base_link", stamp, 0.0), now).0, Reason::WrongFrame);
        let (r, detail) = e(&imu("imu_link", stamp, f64::NAN), now);
        assert_eq!(r, Reason::NonFinite);
        assert!(detail.contains("non-finite"), "{detail}");
        assert_eq!(
            e(&imu("imu_link", stamp, 0.0), now + 1_000_000_000).0,
            Reason::Stale
        );
        assert_eq!(
            e(&imu("imu_link", Time::from_nanos(5), 0.0), now).0,
            Reason::BadStamp
        );
    }

    #[test]
    fn phases_give_the_contacts_and_feet_pass_the_kinematics_check() {
        let phase = |p| Phase {
            phase: p,
            ..Phase::default()
        };
        assert_eq!(phase_contacts(&phase(0)), Ok((true, false)));
        assert_eq!(phase_contacts(&phase(1)), Ok((false, true)));
        assert_eq!(phase_contacts(&phase(2)), Ok((true, true)));
        assert_eq!(phase_contacts(&phase(3)).unwrap_err().0, Reason::BadPhase);
        let k = kinematics_sample(
            7_000_000_001,
            [[0.0, 0.1, -0.5], [0.0, -0.1, -0.45]],
            (true, false),
        )
        .unwrap();
        assert_eq!(k.header.stamp_ns, 7_000_000_001);
        let f = k.feet();
        assert_eq!((f.len(), f[0].id, f[0].contact, f[1].contact), (2, 0, 1, 0));
        assert_eq!(f[1].pos, [0.0, -0.1, -0.45]);
        let e = kinematics_sample(1, [[f64::NAN, 0.0, 0.0], [0.0; 3]], (true, true));
        assert_eq!(e.unwrap_err().0, Reason::NonFinite);
    }

    fn tf(parent: &str, child: &str, xyz: [f64; 3], yaw: f64) -> TransformStamped {
        TransformStamped {
            header: Header {
                frame_id: parent.into(),
                ..Header::default()
            },
            child_frame_id: child.into(),
            transform: Transform {
                translation: Point {
                    x: xyz[0],
                    y: xyz[1],
                    z: xyz[2],
                },
                rotation: Quaternion::yaw(yaw),
            },
        }
    }

    #[test]
    fn the_tf_tree_finds_a_frame_in_another_through_their_common_ancestor() {
        let mut t = TfTree::default();
        // base_link -> imu_link (static), base_link -> hip (turned 90 deg)
        // -> l_sole
        t.update(&tf("base_link", "imu_link", [0.0, 0.0, 0.2], 0.0), 0)
            .unwrap();
        t.update(&tf("base_link", "l_hip", [0.0, 0.1, 0.0], PI / 2.0), 10)
            .unwrap();
        assert_eq!(t.lookup("imu_link", "l_sole"), None, "not connected yet");
        t.update(&tf("l_hip", "l_sole", [0.3, 0.0, -0.5], 0.0), 12)
            .unwrap();
        let (p, stamp) = t.lookup("imu_link", "l_sole").unwrap();
        // the hip's x is the base's y: (0, 0.1 + 0.3, -0.5 - 0.2)
        assert!((p[0]).abs() < 1e-12 && (p[1] - 0.4).abs() < 1e-12, "{p:?}");
        assert!((p[2] + 0.7).abs() < 1e-12, "{p:?}");
        assert_eq!(stamp, 12);
        // a newer transform of a frame replaces the older
        t.update(&tf("l_hip", "l_sole", [0.3, 0.0, -0.4], 0.0), 14)
            .unwrap();
        let (p, stamp) = t.lookup("imu_link", "l_sole").unwrap();
        assert!((p[2] + 0.6).abs() < 1e-12 && stamp == 14, "{p:?}");
        // a frame in itself; a cycle is no connection
        assert_eq!(t.lookup("l_sole", "l_sole").unwrap().0, [0.0; 3]);
        t.update(&tf("l_sole", "base_link", [0.0; 3], 0.0), 1)
            .unwrap();
        assert_eq!(t.lookup("imu_link", "l_sole"), None);
        let mut bad = tf("a", "b", [f64::NAN, 0.0, 0.0], 0.0);
        assert_eq!(t.update(&bad, 1).unwrap_err().0, Reason::BadTransform);
        bad.transform.translation.x = 0.0;
        bad.transform.rotation.w = 0.0;
        bad.transform.rotation.z = 0.0;
        assert_eq!(t.update(&bad, 1).unwrap_err().0, Reason::BadTransform);
    }

    #[test]
    fn health_becomes_a_diagnostic_status() {
        let mut h = Health::default();
        h.set_service("fusion");
        h.cycles = 10;
        h.period_ns = 2_000_000;
        h.recent_worst_cycle_ns = 100_000;
        h.rejected[3] = 2;
        let s = diagnostic_status(&h, None, 0, 3_000_000_000, "p_");
        assert_eq!((s.level, s.name.as_str()), (level::OK, "claploc: fusion"));
        // by name: fusion's code 3 is local_non_finite
        assert!(
            s.values
                .iter()
                .any(|kv| kv.key == "rejected_local_non_finite" && kv.value == "2"),
            "{:?}",
            s.values
        );
        let mut other = h;
        other.set_service("vision");
        let s = diagnostic_status(&other, None, 0, 3_000_000_000, "p_");
        assert!(s.values.iter().any(|kv| kv.key == "rejected_code_3"));
        let mut late = h;
        late.recent_worst_cycle_ns = 3_000_000;
        assert_eq!(
            diagnostic_status(&late, Some(&h), 0, 3_000_000_000, "").level,
            level::WARN
        );
        let mut lost = h;
        lost.drops = 1;
        assert_eq!(
            diagnostic_status(&lost, Some(&h), 0, 3_000_000_000, "").level,
            level::WARN
        );
        let s = diagnostic_status(&h, None, 4_000_000_000, 3_000_000_000, "");
        assert_eq!(s.level, level::STALE);
        assert!(s.message.contains("4.0 s"), "{}", s.message);
    }
}
