//! The conversions between claploc's messages and ROS 2's: pure functions,
//! the clock an argument.

use crate::Reason;
use crate::msgs::{
    DiagnosticStatus, GoalpostArray, Header, KeyValue, MarkingArray, MarkingIntersection, Point,
    Pose, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion, Time, Transform,
    TransformStamped, level,
};
use claploc_geometry::{Pose as Pose2, angle_diff};
use rt_config::Ros2Stamps;
use scenario::Observation;
use shared_types::{FusedPose, Health, Label, Pose2d, ResetRequest};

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

/// The checks every detection message passes before its detections are
/// read: the base frame, a valid stamp, not stale. Returns the services'
/// stamp.
pub fn check_detection_header(
    h: &Header,
    clock: &Clock,
    base_frame: &str,
    now_ros_ns: i64,
    max_age_ns: i64,
) -> Result<u64, (Reason, String)> {
    if h.frame_id != base_frame {
        return Err((
            Reason::WrongFrame,
            format!("frame {:?}, not {base_frame:?}", h.frame_id),
        ));
    }
    let Some(stamp) = clock.to_stamp(h.stamp) else {
        return Err((
            Reason::BadStamp,
            format!(
                "stamp {}.{:09} is not a time of the services' clock",
                h.stamp.sec, h.stamp.nanosec
            ),
        ));
    };
    let age = now_ros_ns - h.stamp.to_nanos().unwrap_or(0);
    if age > max_age_ns {
        return Err((
            Reason::Stale,
            format!("stamp {:.3} s old", age as f64 * 1e-9),
        ));
    }
    Ok(stamp)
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
            key: format!("rejected_code_{code}"),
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
    use crate::msgs::{Confidence, Vector3};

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
            check_detection_header(&h, &c, "base_footprint", now, 500_000_000),
            Ok(6_000_000_000)
        );
        assert_eq!(
            check_detection_header(&h, &c, "base_link", now, 500_000_000)
                .unwrap_err()
                .0,
            Reason::WrongFrame
        );
        assert_eq!(
            check_detection_header(&h, &c, "base_footprint", now + 1_000_000_000, 500_000_000)
                .unwrap_err()
                .0,
            Reason::Stale
        );
        let zero = Header {
            frame_id: "base_footprint".into(),
            ..Header::default()
        };
        assert_eq!(
            check_detection_header(&zero, &c, "base_footprint", now, 500_000_000)
                .unwrap_err()
                .0,
            Reason::BadStamp
        );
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
        assert!(
            s.values
                .iter()
                .any(|kv| kv.key == "rejected_code_3" && kv.value == "2")
        );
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
