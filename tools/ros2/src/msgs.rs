//! The ROS 2 messages the bridge speaks, as serde structs in the field
//! order of their `.msg` definitions (CDR is the fields in order, no
//! names): `geometry_msgs`, `tf2_msgs`, `diagnostic_msgs`, `std_srvs` and
//! the ros-sports `soccer_vision_3d_msgs` (with `vision_msgs/BoundingBox3D`
//! and `soccer_vision_attribute_msgs`). [`TypeName`]s give each its ROS 2
//! name; DDS sees `pkg::msg::dds_::Name_`.

use ros2_client::{Message, MessageTypeName, ServiceTypeName};
use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A message's ROS 2 package and name.
pub trait TypeName {
    /// The package, e.g. `geometry_msgs`.
    const PACKAGE: &'static str;
    /// The name, e.g. `PoseWithCovarianceStamped`.
    const NAME: &'static str;

    /// The type name for a topic.
    fn type_name() -> MessageTypeName {
        MessageTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

macro_rules! ros_message {
    ($t:ty, $pkg:literal, $name:literal) => {
        impl Message for $t {}
        impl TypeName for $t {
            const PACKAGE: &'static str = $pkg;
            const NAME: &'static str = $name;
        }
    };
}

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Time {
    /// Seconds since the epoch.
    pub sec: i32,
    /// Nanoseconds within the second, below 1e9.
    pub nanosec: u32,
}

impl Time {
    /// A time of `ns` nanoseconds since the epoch (saturating at the
    /// range of `sec`).
    pub fn from_nanos(ns: i64) -> Self {
        let sec = ns.div_euclid(1_000_000_000);
        Self {
            sec: sec.clamp(i32::MIN as i64, i32::MAX as i64) as i32,
            nanosec: ns.rem_euclid(1_000_000_000) as u32,
        }
    }

    /// Nanoseconds since the epoch; `None` when `nanosec` is not below 1e9.
    pub fn to_nanos(self) -> Option<i64> {
        (self.nanosec < 1_000_000_000)
            .then(|| self.sec as i64 * 1_000_000_000 + self.nanosec as i64)
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// The time the content was true.
    pub stamp: Time,
    /// The frame the content is in.
    pub frame_id: String,
}

/// `geometry_msgs/msg/Point` (and `Vector3`: the same fields).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// z, m.
    pub z: f64,
}

/// `geometry_msgs/msg/Vector3`.
pub type Vector3 = Point;

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::yaw(0.0)
    }
}

impl Quaternion {
    /// The rotation by `yaw` about z.
    pub fn yaw(yaw: f64) -> Self {
        let (s, c) = (0.5 * yaw).sin_cos();
        Self {
            x: 0.0,
            y: 0.0,
            z: s,
            w: c,
        }
    }
}

/// `geometry_msgs/msg/Pose`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position, m.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// A `float64[N]` field: CDR writes the N numbers without a length
/// (serde's arrays stop at 32, `PoseWithCovariance` has 36).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FixedArray<const N: usize>(pub [f64; N]);

impl<const N: usize> Default for FixedArray<N> {
    fn default() -> Self {
        Self([0.0; N])
    }
}

impl<const N: usize> Serialize for FixedArray<N> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(N)?;
        for x in &self.0 {
            t.serialize_element(x)?;
        }
        t.end()
    }
}

impl<'de, const N: usize> Deserialize<'de> for FixedArray<N> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V<const N: usize>;
        impl<'de, const N: usize> Visitor<'de> for V<N> {
            type Value = FixedArray<N>;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                write!(f, "{N} float64")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut out = [0.0; N];
                for (i, x) in out.iter_mut().enumerate() {
                    *x = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                Ok(FixedArray(out))
            }
        }
        d.deserialize_tuple(N, V::<N>)
    }
}

/// `geometry_msgs/msg/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6x6 covariance of (x, y, z, roll, pitch, yaw).
    pub covariance: FixedArray<36>,
}

/// `geometry_msgs/msg/PoseWithCovarianceStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovarianceStamped {
    /// Stamp and frame.
    pub header: Header,
    /// Pose and covariance.
    pub pose: PoseWithCovariance,
}
ros_message!(
    PoseWithCovarianceStamped,
    "geometry_msgs",
    "PoseWithCovarianceStamped"
);

/// `geometry_msgs/msg/PoseArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PoseArray {
    /// Stamp and frame.
    pub header: Header,
    /// The poses.
    pub poses: Vec<Pose>,
}
ros_message!(PoseArray, "geometry_msgs", "PoseArray");

/// Poses a [`BoundedPoseArray`] holds at most.
pub const BOUNDED_POSES: usize = 256;

/// `geometry_msgs/msg/PoseArray` of at most [`BOUNDED_POSES`] poses, held
/// inline: filled in place and published without a heap buffer of poses
/// per message (on the wire the same as [`PoseArray`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BoundedPoseArray {
    /// Stamp and frame.
    pub header: Header,
    len: usize,
    poses: [Pose; BOUNDED_POSES],
}

impl Default for BoundedPoseArray {
    fn default() -> Self {
        Self {
            header: Header::default(),
            len: 0,
            poses: [Pose::default(); BOUNDED_POSES],
        }
    }
}

impl BoundedPoseArray {
    /// No poses.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Appends `p`; false (and `p` left out) when full.
    pub fn push(&mut self, p: Pose) -> bool {
        if self.len == BOUNDED_POSES {
            return false;
        }
        self.poses[self.len] = p;
        self.len += 1;
        true
    }

    /// The poses.
    pub fn poses(&self) -> &[Pose] {
        &self.poses[..self.len]
    }
}

impl Serialize for BoundedPoseArray {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeStruct;
        let mut st = s.serialize_struct("PoseArray", 2)?;
        st.serialize_field("header", &self.header)?;
        st.serialize_field("poses", self.poses())?;
        st.end()
    }
}

impl<'de> Deserialize<'de> for BoundedPoseArray {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let wire = PoseArray::deserialize(d)?;
        let mut m = Self {
            header: wire.header,
            ..Self::default()
        };
        for p in wire.poses {
            if !m.push(p) {
                return Err(serde::de::Error::custom(format!(
                    "a PoseArray of more than {BOUNDED_POSES} poses"
                )));
            }
        }
        Ok(m)
    }
}
ros_message!(BoundedPoseArray, "geometry_msgs", "PoseArray");

/// `geometry_msgs/msg/Transform`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// Parent to child.
    pub transform: Transform,
}

/// `tf2_msgs/msg/TFMessage`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}
ros_message!(TfMessage, "tf2_msgs", "TFMessage");

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `diagnostic_msgs/msg/DiagnosticStatus` levels.
pub mod level {
    /// OK.
    pub const OK: u8 = 0;
    /// WARN.
    pub const WARN: u8 = 1;
    /// ERROR.
    pub const ERROR: u8 = 2;
    /// STALE.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticStatus`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// One of [`level`].
    pub level: u8,
    /// What is reported on.
    pub name: String,
    /// A summary.
    pub message: String,
    /// The hardware (here: the machine's process).
    pub hardware_id: String,
    /// The numbers.
    pub values: Vec<KeyValue>,
}

/// `diagnostic_msgs/msg/DiagnosticArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Stamp.
    pub header: Header,
    /// One status per service.
    pub status: Vec<DiagnosticStatus>,
}
ros_message!(DiagnosticArray, "diagnostic_msgs", "DiagnosticArray");

/// `std_srvs/srv/Empty` request and response: an empty structure is one
/// byte in CDR (`structure_needs_at_least_one_member`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Empty {
    /// Always 0.
    pub structure_needs_at_least_one_member: u8,
}
impl Message for Empty {}

/// `std_srvs/srv/Empty`'s service type.
pub fn empty_service_type() -> ServiceTypeName {
    ServiceTypeName::new("std_srvs", "Empty")
}

/// `soccer_vision_attribute_msgs/msg/Confidence`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Confidence {
    /// In [0, 1], or [`Confidence::UNKNOWN`].
    pub confidence: f32,
}

impl Confidence {
    /// `CONFIDENCE_UNKNOWN`.
    pub const UNKNOWN: f32 = -1.0;
}

impl Default for Confidence {
    fn default() -> Self {
        Self {
            confidence: Self::UNKNOWN,
        }
    }
}

/// `soccer_vision_3d_msgs/msg/MarkingEllipse`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkingEllipse {
    /// Diameter, m.
    pub diameter: f64,
    /// Centre pose.
    pub center: Pose,
    /// Confidence.
    pub confidence: Confidence,
}

/// `soccer_vision_3d_msgs/msg/MarkingIntersection`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkingIntersection {
    /// Centre point, m.
    pub center: Point,
    /// Rays leaving the centre: 2 for an L, 3 for a T, 4 for an X.
    pub num_rays: i32,
    /// The rays' directions (`num_rays` of them), or empty when unknown.
    pub rays: Vec<Vector3>,
    /// Confidence.
    pub confidence: Confidence,
}

/// `soccer_vision_3d_msgs/msg/MarkingSegment`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkingSegment {
    /// One end, m.
    pub start: Point,
    /// The other end, m.
    pub end: Point,
    /// Confidence.
    pub confidence: Confidence,
}

/// `soccer_vision_3d_msgs/msg/MarkingArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MarkingArray {
    /// Stamp (the camera exposure) and frame.
    pub header: Header,
    /// Ellipses (not used).
    pub ellipses: Vec<MarkingEllipse>,
    /// Intersections: the L, T, X.
    pub intersections: Vec<MarkingIntersection>,
    /// Segments (not used).
    pub segments: Vec<MarkingSegment>,
}
ros_message!(MarkingArray, "soccer_vision_3d_msgs", "MarkingArray");

/// `vision_msgs/msg/BoundingBox3D`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct BoundingBox3D {
    /// Centre pose.
    pub center: Pose,
    /// Size, m.
    pub size: Vector3,
}

/// `soccer_vision_attribute_msgs/msg/Goalpost`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalpostAttributes {
    /// Left or right post (0 unknown).
    pub side: u8,
    /// Own or opponent goal (0 unknown).
    pub team: u8,
}

/// `soccer_vision_3d_msgs/msg/Goalpost`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Goalpost {
    /// The detected part of the post.
    pub bb: BoundingBox3D,
    /// Side and team.
    pub attributes: GoalpostAttributes,
    /// Confidence.
    pub confidence: Confidence,
}

/// `soccer_vision_3d_msgs/msg/GoalpostArray`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GoalpostArray {
    /// Stamp (the camera exposure) and frame.
    pub header: Header,
    /// The posts.
    pub posts: Vec<Goalpost>,
}
ros_message!(GoalpostArray, "soccer_vision_3d_msgs", "GoalpostArray");

/// `sensor_msgs/msg/Imu`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    /// Stamp (the sample's time) and frame (the IMU's).
    pub header: Header,
    /// Orientation (not used: the InEKF integrates the rates).
    pub orientation: Quaternion,
    /// Its covariance, row-major (not used).
    pub orientation_covariance: FixedArray<9>,
    /// Angular rate, rad/s.
    pub angular_velocity: Vector3,
    /// Its covariance (not used).
    pub angular_velocity_covariance: FixedArray<9>,
    /// Linear acceleration (specific force), m/s^2.
    pub linear_acceleration: Vector3,
    /// Its covariance (not used).
    pub linear_acceleration_covariance: FixedArray<9>,
}
ros_message!(Imu, "sensor_msgs", "Imu");

/// `biped_interfaces/msg/Phase` (ros-sports): the support phase of a
/// biped's walk.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Phase {
    /// Stamp; the frame is not used.
    pub header: Header,
    /// One of [`Phase::LEFT_STANCE`], [`Phase::RIGHT_STANCE`],
    /// [`Phase::DOUBLE_STANCE`].
    pub phase: i32,
}
ros_message!(Phase, "biped_interfaces", "Phase");

impl Phase {
    /// The left foot supports (the right swings).
    pub const LEFT_STANCE: i32 = 0;
    /// The right foot supports (the left swings).
    pub const RIGHT_STANCE: i32 = 1;
    /// Both feet support.
    pub const DOUBLE_STANCE: i32 = 2;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_split_into_seconds_and_nanoseconds() {
        let t = Time::from_nanos(1_700_000_000_123_456_789);
        assert_eq!((t.sec, t.nanosec), (1_700_000_000, 123_456_789));
        assert_eq!(t.to_nanos(), Some(1_700_000_000_123_456_789));
        let n = Time::from_nanos(-1);
        assert_eq!((n.sec, n.nanosec), (-1, 999_999_999));
        assert_eq!(
            Time {
                sec: 0,
                nanosec: 1_000_000_000
            }
            .to_nanos(),
            None
        );
    }

    #[test]
    fn a_bounded_pose_array_stops_at_its_capacity() {
        let mut b = BoundedPoseArray::default();
        for i in 0..BOUNDED_POSES {
            assert!(b.push(Pose {
                position: Point {
                    x: i as f64,
                    y: 0.0,
                    z: 0.0
                },
                orientation: Quaternion::yaw(0.5),
            }));
        }
        assert!(!b.push(Pose::default()));
        assert_eq!(b.poses().len(), BOUNDED_POSES);
        assert_eq!(
            b.poses()[BOUNDED_POSES - 1].position.x,
            (BOUNDED_POSES - 1) as f64
        );
        b.clear();
        assert!(b.poses().is_empty());
    }

    #[test]
    fn yaw_quaternions_are_unit() {
        let q = Quaternion::yaw(1.0);
        assert!((q.z * q.z + q.w * q.w - 1.0).abs() < 1e-12);
        assert_eq!(Quaternion::default().w, 1.0);
    }
}
