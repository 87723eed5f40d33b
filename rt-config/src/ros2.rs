//! `[ros2]`: the ROS 2 bridge (`claploc ros2`): DDS domain, topic and
//! frame names, rates, and how the services' stamps map onto ROS time.

use crate::error::Validator;
use serde::{Deserialize, Serialize};

/// Which clock the services' stamps (`Header::stamp_ns`) are read on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ros2Stamps {
    /// `CLOCK_MONOTONIC` (a robot that stamps its IMU samples with the
    /// monotonic clock): ROS time is the stamp plus
    /// `CLOCK_REALTIME - CLOCK_MONOTONIC`, read when the bridge starts.
    Monotonic,
    /// ROS time already (nanoseconds since the Unix epoch, or the
    /// simulation's clock): no offset.
    Ros,
}

/// How service requests and replies carry their request id on DDS: the
/// ROS 2 middleware of the clients that call the bridge's service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ros2ServiceMapping {
    /// rmw_fastrtps and rmw_connextdds (the sample identity in the inline
    /// QoS): ROS 2's default middleware.
    Enhanced,
    /// rmw_cyclonedds (a 16-byte header before the request).
    Cyclone,
    /// The DDS-RPC basic mapping (a request header in the payload).
    Basic,
}

/// `[ros2]`: the ROS 2 bridge.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ros2Config {
    /// DDS domain id (`ROS_DOMAIN_ID` of the team's stack), 0-232. Default 0.
    pub domain_id: u16,
    /// The bridge's ROS node name. Default `"claploc"`.
    pub node_name: String,
    /// The node's namespace (absolute). Default `"/"`.
    pub namespace: String,
    /// The field frame's name (the frame of the fused pose). Default `"map"`.
    pub map_frame: String,
    /// The odometry frame's name. Default `"odom"`.
    pub odom_frame: String,
    /// The robot's base frame, on the ground under the body (the frame the
    /// detections are in). Default `"base_footprint"`.
    pub base_frame: String,
    /// `PoseWithCovarianceStamped` of the fused pose (frame `map_frame`).
    /// Default `"/claploc/pose"`.
    pub pose_topic: String,
    /// Poses (and transforms) per second on `pose_topic` and TF, Hz; 0:
    /// every fused pose (500 Hz). A lower rate takes the newest pose when
    /// one is due. Default 50.
    pub pose_rate_hz: f64,
    /// Publish `map_frame -> odom_frame` on `/tf`. Default true.
    pub tf: bool,
    /// Publish claploc's own InEKF odometry as `odom_frame -> base_frame`
    /// on `/tf` (false when the robot's stack publishes that transform
    /// itself). Default true.
    pub odom_tf: bool,
    /// `PoseWithCovarianceStamped` in, frame `map_frame`: a set-pose reset
    /// (RViz's "2D Pose Estimate"); empty: not subscribed. Default
    /// `"/initialpose"`.
    pub initialpose_topic: String,
    /// `std_srvs/srv/Empty` service for a global relocalization (a `GLOBAL`
    /// reset); empty: none. Default `"/reinitialize_global_localization"`.
    pub relocalize_service: String,
    /// The service clients' middleware. Default `enhanced`.
    pub service_mapping: Ros2ServiceMapping,
    /// `soccer_vision_3d_msgs/msg/MarkingArray` in (intersections), frame
    /// `base_frame`; empty: not subscribed. Default
    /// `"/soccer_vision_3d/markings"`.
    pub markings_topic: String,
    /// `soccer_vision_3d_msgs/msg/GoalpostArray` in, frame `base_frame`;
    /// empty: not subscribed. Default `"/soccer_vision_3d/goalposts"`.
    pub goalposts_topic: String,
    /// How long the markings of a camera frame wait for its goalposts (and
    /// the other way round) before they go on alone, ms (both subscribed
    /// only). Default 20.
    pub merge_wait_ms: f64,
    /// Largest angle between an intersection's rays and the L, T or X it
    /// claims (two rays at 90 deg, three with two opposite and one at 90
    /// deg, four in two opposite pairs), deg. Default 30.
    pub ray_tolerance_deg: f64,
    /// Detections older than this (ROS now minus their stamp) are rejected
    /// as stale, s. Default 0.5.
    pub max_age_s: f64,
    /// `diagnostic_msgs/msg/DiagnosticArray` of every service's health;
    /// empty: none. Default `"/diagnostics"`.
    pub diagnostics_topic: String,
    /// Diagnostics per second, Hz. Default 1.
    pub diagnostics_hz: f64,
    /// `geometry_msgs/msg/PoseArray` of the global verifier's two centroids
    /// (frame `map_frame`), one per verifier answer; empty: none. Default
    /// `"/claploc/centroids"`.
    pub centroids_topic: String,
    /// `geometry_msgs/msg/PoseArray` of the local pile (frame `map_frame`):
    /// the newest frame's pair hypotheses inside the local cluster's final
    /// window (`clap.cluster_min_radius` in clap-local's pose metric)
    /// around that frame's local estimate, at most 256 of them; empty:
    /// none. Default `"/claploc/pile"`.
    pub pile_topic: String,
    /// Local piles per second at most, Hz (a lower rate than the frames
    /// takes the newest frame when one is due). Default 10.
    pub pile_rate_hz: f64,
    /// `sensor_msgs/msg/Imu` in (best effort), frame `imu_frame`, published
    /// on `claploc/imu` for the InEKF; empty: not subscribed (the IMU comes
    /// over shared memory or UDP). Default `""`.
    pub imu_topic: String,
    /// The IMU's frame: the frame of the `Imu` messages and the InEKF's
    /// body frame (x forward, y left, z up), in which the feet are looked
    /// up. Default `"imu_link"`.
    pub imu_frame: String,
    /// `biped_interfaces/msg/Phase` in (the walking's support phase): with
    /// the sole frames from `/tf` and `/tf_static`, the leg kinematics
    /// published on `claploc/kinematics`; empty: none. Default `""`.
    pub support_phase_topic: String,
    /// The left sole's frame in the robot's TF tree (foot id 0). Default
    /// `"l_sole"`.
    pub left_sole_frame: String,
    /// The right sole's frame (foot id 1). Default `"r_sole"`.
    pub right_sole_frame: String,
    /// The clock of the services' stamps. Default `monotonic`.
    pub stamps: Ros2Stamps,
    /// How often the bridge reads the services and the ROS inputs, ms.
    /// Default 5.
    pub poll_ms: f64,
}

impl Default for Ros2Config {
    fn default() -> Self {
        Self {
            domain_id: 0,
            node_name: "claploc".into(),
            namespace: "/".into(),
            map_frame: "map".into(),
            odom_frame: "odom".into(),
            base_frame: "base_footprint".into(),
            pose_topic: "/claploc/pose".into(),
            pose_rate_hz: 50.0,
            tf: true,
            odom_tf: true,
            initialpose_topic: "/initialpose".into(),
            relocalize_service: "/reinitialize_global_localization".into(),
            service_mapping: Ros2ServiceMapping::Enhanced,
            markings_topic: "/soccer_vision_3d/markings".into(),
            goalposts_topic: "/soccer_vision_3d/goalposts".into(),
            merge_wait_ms: 20.0,
            ray_tolerance_deg: 30.0,
            max_age_s: 0.5,
            diagnostics_topic: "/diagnostics".into(),
            diagnostics_hz: 1.0,
            centroids_topic: "/claploc/centroids".into(),
            pile_topic: "/claploc/pile".into(),
            pile_rate_hz: 10.0,
            imu_topic: String::new(),
            imu_frame: "imu_link".into(),
            support_phase_topic: String::new(),
            left_sole_frame: "l_sole".into(),
            right_sole_frame: "r_sole".into(),
            stamps: Ros2Stamps::Monotonic,
            poll_ms: 5.0,
        }
    }
}

/// A ROS name: `/`-separated tokens of letters, digits and `_`, not
/// starting with a digit, no `__` and no empty token.
fn valid_ros_name(s: &str, absolute: bool) -> bool {
    let body = match s.strip_prefix('/') {
        Some(b) => b,
        None if absolute => return false,
        None => s,
    };
    if body.is_empty() {
        return s == "/";
    }
    body.split('/').all(|t| {
        !t.is_empty()
            && !t.starts_with(|c: char| c.is_ascii_digit())
            && !t.contains("__")
            && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
    })
}

impl Ros2Config {
    pub(crate) fn validate(&self, v: &mut Validator) {
        v.count_in_range("ros2.domain_id", self.domain_id as usize, 0, 232);
        v.check(
            valid_ros_name(&self.node_name, false) && !self.node_name.contains('/'),
            "ros2.node_name",
            &format!(
                "{:?} is not a ROS node name (letters, digits, _)",
                self.node_name
            ),
        );
        v.check(
            valid_ros_name(&self.namespace, true),
            "ros2.namespace",
            &format!(
                "{:?} is not an absolute ROS namespace (\"/\" or \"/name\")",
                self.namespace
            ),
        );
        for (key, frame) in [
            ("ros2.map_frame", &self.map_frame),
            ("ros2.odom_frame", &self.odom_frame),
            ("ros2.base_frame", &self.base_frame),
            ("ros2.imu_frame", &self.imu_frame),
            ("ros2.left_sole_frame", &self.left_sole_frame),
            ("ros2.right_sole_frame", &self.right_sole_frame),
        ] {
            v.check(
                !frame.is_empty()
                    && !frame.starts_with('/')
                    && !frame.contains(char::is_whitespace),
                key,
                &format!("{frame:?} is not a frame name (not empty, no leading /, no spaces)"),
            );
        }
        v.check(
            self.map_frame != self.odom_frame
                && self.odom_frame != self.base_frame
                && self.map_frame != self.base_frame,
            "ros2.odom_frame",
            "map_frame, odom_frame and base_frame must be three different names",
        );
        v.check(
            self.left_sole_frame != self.right_sole_frame
                && self.left_sole_frame != self.imu_frame
                && self.right_sole_frame != self.imu_frame,
            "ros2.right_sole_frame",
            "left_sole_frame, right_sole_frame and imu_frame must be three different names",
        );
        for (key, name, optional) in [
            ("ros2.pose_topic", &self.pose_topic, false),
            ("ros2.initialpose_topic", &self.initialpose_topic, true),
            ("ros2.relocalize_service", &self.relocalize_service, true),
            ("ros2.markings_topic", &self.markings_topic, true),
            ("ros2.goalposts_topic", &self.goalposts_topic, true),
            ("ros2.diagnostics_topic", &self.diagnostics_topic, true),
            ("ros2.centroids_topic", &self.centroids_topic, true),
            ("ros2.pile_topic", &self.pile_topic, true),
            ("ros2.imu_topic", &self.imu_topic, true),
            ("ros2.support_phase_topic", &self.support_phase_topic, true),
        ] {
            v.check(
                (optional && name.is_empty()) || (valid_ros_name(name, true) && name != "/"),
                key,
                &format!(
                    "{name:?} is not an absolute ROS name (\"/a/b\": letters, digits, _){}",
                    if optional { ", or empty for none" } else { "" }
                ),
            );
        }
        v.in_range("ros2.pose_rate_hz", self.pose_rate_hz, 0.0, 500.0);
        v.in_range("ros2.merge_wait_ms", self.merge_wait_ms, 0.0, 1000.0);
        v.in_range("ros2.ray_tolerance_deg", self.ray_tolerance_deg, 1.0, 45.0);
        v.in_range("ros2.max_age_s", self.max_age_s, 0.001, 60.0);
        v.in_range("ros2.diagnostics_hz", self.diagnostics_hz, 0.1, 10.0);
        v.in_range("ros2.pile_rate_hz", self.pile_rate_hz, 0.1, 100.0);
        v.in_range("ros2.poll_ms", self.poll_ms, 1.0, 100.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Config;

    #[test]
    fn ros_names_are_checked() {
        assert!(valid_ros_name("/claploc/pose", true));
        assert!(valid_ros_name("/", true));
        assert!(!valid_ros_name("claploc/pose", true));
        assert!(!valid_ros_name("/claploc//pose", true));
        assert!(!valid_ros_name("/2d", true));
        assert!(!valid_ros_name("/a b", true));
        assert!(!valid_ros_name("/a__b", true));
    }

    #[test]
    fn bad_keys_are_named() {
        for (toml, key) in [
            ("[ros2]\ndomain_id = 300\n", "ros2.domain_id"),
            ("[ros2]\npose_topic = \"pose\"\n", "ros2.pose_topic"),
            ("[ros2]\npose_topic = \"\"\n", "ros2.pose_topic"),
            ("[ros2]\nmap_frame = \"/map\"\n", "ros2.map_frame"),
            ("[ros2]\nodom_frame = \"map\"\n", "ros2.odom_frame"),
            ("[ros2]\npose_rate_hz = -1.0\n", "ros2.pose_rate_hz"),
            ("[ros2]\nnode_name = \"a/b\"\n", "ros2.node_name"),
            ("[ros2]\nstamps = \"wall\"\n", "ros2.stamps"),
            ("[ros2]\nimu_topic = \"imu\"\n", "ros2.imu_topic"),
            (
                "[ros2]\nleft_sole_frame = \"r_sole\"\n",
                "ros2.right_sole_frame",
            ),
            ("[ros2]\nimu_frame = \"\"\n", "ros2.imu_frame"),
            ("[ros2]\npile_topic = \"pile\"\n", "ros2.pile_topic"),
            ("[ros2]\npile_rate_hz = 0.0\n", "ros2.pile_rate_hz"),
        ] {
            let e = Config::from_toml_str(toml, None).unwrap_err();
            assert_eq!(e.key, key, "{toml}: {e}");
        }
        let c = Config::from_toml_str(
            "[ros2]\nmarkings_topic = \"\"\npile_topic = \"\"\nstamps = \"ros\"\nservice_mapping = \"cyclone\"\n",
            None,
        )
        .unwrap();
        assert_eq!(c.ros2.stamps, Ros2Stamps::Ros);
        assert_eq!(c.ros2.service_mapping, Ros2ServiceMapping::Cyclone);
    }
}
