//! Out: the fused pose, the local pile, TF and an `/initialpose` request.

use super::*;
use crate::Reason;
use crate::msgs::{
    BoundedPoseArray, Point, Pose, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion,
    Transform, TransformStamped,
};
use claploc_geometry::frame::{Field, FieldPose, Odometry, OdometryPose, Transform as Transform2};
use claploc_geometry::{Pose as Pose2, PoseMetric};
use shared_types::{FusedPose, Hypotheses, LocalEstimate, Pose2d, ResetRequest};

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
pub fn map_to_odom(fused: &FieldPose, odometry: &OdometryPose) -> Transform2<Field, Odometry> {
    *fused * odometry.inverse()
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
