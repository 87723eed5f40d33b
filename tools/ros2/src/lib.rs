//! The ROS 2 bridge of claploc (`claploc ros2`): a process of its own
//! beside the five services, on DDS through `ros2-client` (RustDDS, pure
//! Rust: no ROS installation to build or run it).
//!
//! Out: the fused pose as `geometry_msgs/msg/PoseWithCovarianceStamped`,
//! TF (`map -> odom` from the fused pose and claploc's InEKF odometry, and
//! that odometry as `odom -> base_footprint`), the verifier's centroids as
//! a `PoseArray`, the local pile (the newest frame's pair hypotheses in
//! the local cluster's window) as a `PoseArray`, and every service's health as a `DiagnosticArray`.
//! In: `/initialpose` (a `SET_POSE` reset), a `std_srvs/srv/Empty`
//! service for a global relocalization (a `GLOBAL` reset), and the
//! ros-sports detections (`soccer_vision_3d_msgs` `MarkingArray` and
//! `GoalpostArray`), published on `claploc/detections` for the intake,
//! whose validation every frame passes as from any other source;
//! `sensor_msgs/msg/Imu` and the feet (the sole frames from `/tf` with the
//! support phase, `biped_interfaces/msg/Phase`), published on
//! `claploc/imu` and `claploc/kinematics` after the intake's sample checks.
//!
//! The real-time services never wait on the bridge: it only reads their
//! topics (safe overflow: a slow bridge loses its own samples) and
//! publishes inputs like any other source. What the bridge itself rejects
//! (a message that does not decode, a wrong frame, a stale or bad stamp, a
//! bad pose, an intersection that is no L, T or X, a bad IMU sample,
//! transform or phase) is counted in its
//! `Health` (service `ros2`) under [`Reason`].
#![warn(missing_docs)]

mod bridge;
pub mod convert;
pub mod msgs;

pub use bridge::run;

shared_types::reject_reasons! {
    /// The bridge's rejections: codes are its `Health::rejected` indices.
    pub enum Reason {
        /// A ROS message or request that did not decode (wrong sizes,
        /// truncated, a wrong type under the topic's name).
        Malformed,
        /// A message in another frame than the configured one (`map_frame`
        /// for `/initialpose`, `base_frame` for detections, `imu_frame` for
        /// the IMU).
        WrongFrame,
        /// A detection, IMU, phase or `/tf` stamp with `nanosec` not below
        /// 1e9, or before the services' clock starts.
        BadStamp,
        /// A detection or IMU message, or the soles' newest transform, older
        /// than `ros2.max_age_s`.
        Stale,
        /// An `/initialpose` with a non-finite position, no unit
        /// quaternion, or a variance that is negative or not finite.
        BadPose,
        /// An intersection with a number of rays other than 2, 3 or 4
        /// (dropped from its frame).
        UnknownIntersection,
        /// An intersection whose rays are given but not `num_rays` of them
        /// (dropped).
        RaysMismatch,
        /// An intersection whose rays are not an L, T or X within
        /// `ros2.ray_tolerance_deg`, or a zero or non-finite ray (dropped).
        RaysInconsistent,
        /// A ROS or shared-memory publish that failed (the message is lost).
        PublishFailed,
        /// An IMU sample with a non-finite rate or acceleration, or a sole
        /// position that is not finite (the intake's sample check).
        NonFinite,
        /// An IMU or kinematics sample the intake's sample check refused
        /// otherwise (a time outside [0, 1e10] s, a negative variance).
        BadSample,
        /// A `/tf` or `/tf_static` transform with a non-finite translation or
        /// no unit quaternion (the transform is not used).
        BadTransform,
        /// A sole frame not connected to `ros2.imu_frame` by the transforms
        /// received so far (no kinematics for that instant).
        NoTransform,
        /// A support phase other than LEFT_STANCE, RIGHT_STANCE or
        /// DOUBLE_STANCE.
        BadPhase,
        /// A local pile (`ros2.pile_topic`) with more hypotheses in the
        /// window than a message holds (the rest are left out).
        PileTruncated,
    }
}
