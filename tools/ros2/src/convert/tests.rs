use super::*;
use crate::Reason;
use crate::msgs::{BOUNDED_POSES, Confidence, Vector3};
use crate::msgs::{
    BoundedPoseArray, GoalpostArray, Header, Imu, MarkingArray, MarkingIntersection, Phase, Point,
    PoseWithCovarianceStamped, Quaternion, Time, Transform, TransformStamped, level,
};
use claploc_geometry::frame::{FieldPose, OdometryPose};
use claploc_geometry::{PoseMetric, angle_diff};
use rt_config::Ros2Stamps;
use shared_types::Hypothesis;
use shared_types::{FusedPose, Health, Hypotheses, Label, LocalEstimate, Pose2d};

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
    let fused = FieldPose::new(2.0, 1.0, 0.5);
    let odom = OdometryPose::new(-1.0, 3.0, -1.2);
    let t = map_to_odom(&fused, &odom);
    let (back, fused) = ((t * odom).pose(), fused.pose());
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
