//! The ROS side of the bridge: the node, its publishers, subscriptions and
//! service, with the QoS profiles they use.

use crate::msgs::{
    BoundedPoseArray, DiagnosticArray, Empty, GoalpostArray, Imu, MarkingArray, Phase, PoseArray,
    PoseWithCovarianceStamped, TfMessage, TypeName, empty_service_type,
};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, Name, Node, NodeName, NodeOptions, QosProfile, ServiceMapping,
};
use rt_config::{Ros2Config, Ros2ServiceMapping};

/// A reliable profile, keeping the last `depth` samples; a full send
/// window fails at once (the bridge never blocks on a slow subscriber).
fn reliable(depth: usize) -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// Sensor data: best effort, the last `depth` (rclcpp's `SensorDataQoS`
/// keeps 5; the IMU at 500 Hz needs more between two polls).
fn sensor_data(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

/// tf2's static listener: reliable, transient local (the transforms
/// published before the bridge started), the last 100.
fn tf_static() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Fail)
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 100 })
}

/// A configured topic name, checked; the error names its key.
fn topic_name(key: &str, name: &str) -> Result<Name, String> {
    Name::parse(name).map_err(|e| format!("ros2.{key}: {name:?}: {e:?}"))
}

/// The ROS side: the node and its ports.
pub(super) struct RosPorts {
    pub(super) pose: ros2_client::Publisher<PoseWithCovarianceStamped>,
    pub(super) tf: Option<ros2_client::Publisher<TfMessage>>,
    pub(super) diagnostics: Option<ros2_client::Publisher<DiagnosticArray>>,
    pub(super) centroids: Option<ros2_client::Publisher<PoseArray>>,
    pub(super) pile: Option<ros2_client::Publisher<BoundedPoseArray>>,
    pub(super) initialpose: Option<ros2_client::Subscription<PoseWithCovarianceStamped>>,
    pub(super) relocalize: Option<ros2_client::Server<Empty, Empty>>,
    pub(super) markings: Option<ros2_client::Subscription<MarkingArray>>,
    pub(super) goalposts: Option<ros2_client::Subscription<GoalpostArray>>,
    pub(super) imu: Option<ros2_client::Subscription<Imu>>,
    pub(super) phase: Option<ros2_client::Subscription<Phase>>,
    pub(super) tf_in: Option<ros2_client::Subscription<TfMessage>>,
    pub(super) tf_static_in: Option<ros2_client::Subscription<TfMessage>>,
    // the node owns the DDS entities' registration; kept alive with them
    pub(super) _node: Node,
}

impl RosPorts {
    pub(super) fn open(c: &Ros2Config) -> Result<Self, String> {
        let context = Context::with_options(ContextOptions::new().domain_id(c.domain_id))
            .map_err(|e| format!("DDS domain {}: {e:?}", c.domain_id))?;
        let mut node = context
            .new_node(
                NodeName::new(&c.namespace, &c.node_name)
                    .map_err(|e| format!("ros2.node_name: {e:?}"))?,
                NodeOptions::new()
                    .enable_rosout(false)
                    .start_parameter_services(false),
            )
            .map_err(|e| format!("ROS node {:?}: {e:?}", c.node_name))?;
        macro_rules! publisher {
            ($t:ty, $key:literal, $name:expr, $qos:expr) => {{
                let topic = node
                    .create_topic(&topic_name($key, $name)?, <$t>::type_name(), &$qos)
                    .map_err(|e| format!("ros2.{}: {e:?}", $key))?;
                node.create_publisher::<$t>(&topic, None)
                    .map_err(|e| format!("ros2.{}: {e:?}", $key))?
            }};
        }
        macro_rules! subscription {
            ($t:ty, $key:literal, $name:expr, $qos:expr) => {{
                let topic = node
                    .create_topic(&topic_name($key, $name)?, <$t>::type_name(), &$qos)
                    .map_err(|e| format!("ros2.{}: {e:?}", $key))?;
                node.create_subscription::<$t>(&topic, None)
                    .map_err(|e| format!("ros2.{}: {e:?}", $key))?
            }};
        }
        let pose = publisher!(
            PoseWithCovarianceStamped,
            "pose_topic",
            &c.pose_topic,
            reliable(10)
        );
        // tf2's broadcaster and listener: reliable, volatile, the last 100;
        // one topic for the bridge's transforms out and the robot's in
        let feet = !c.support_phase_topic.is_empty();
        let tf_topic = if c.tf || c.odom_tf || feet {
            Some(
                node.create_topic(
                    &topic_name("tf", "/tf")?,
                    TfMessage::type_name(),
                    &reliable(100),
                )
                .map_err(|e| format!("/tf: {e:?}"))?,
            )
        } else {
            None
        };
        let tf = match &tf_topic {
            Some(t) if c.tf || c.odom_tf => Some(
                node.create_publisher::<TfMessage>(t, None)
                    .map_err(|e| format!("/tf: {e:?}"))?,
            ),
            _ => None,
        };
        let tf_in = match &tf_topic {
            Some(t) if feet => Some(
                node.create_subscription::<TfMessage>(t, None)
                    .map_err(|e| format!("/tf: {e:?}"))?,
            ),
            _ => None,
        };
        let tf_static_in = feet
            .then(|| -> Result<_, String> {
                Ok(subscription!(
                    TfMessage,
                    "tf_static",
                    "/tf_static",
                    tf_static()
                ))
            })
            .transpose()?;
        let phase = feet
            .then(|| -> Result<_, String> {
                Ok(subscription!(
                    Phase,
                    "support_phase_topic",
                    &c.support_phase_topic,
                    sensor_data(10)
                ))
            })
            .transpose()?;
        let imu = (!c.imu_topic.is_empty())
            .then(|| -> Result<_, String> {
                Ok(subscription!(
                    Imu,
                    "imu_topic",
                    &c.imu_topic,
                    sensor_data(100)
                ))
            })
            .transpose()?;
        let diagnostics = (!c.diagnostics_topic.is_empty())
            .then(|| -> Result<_, String> {
                Ok(publisher!(
                    DiagnosticArray,
                    "diagnostics_topic",
                    &c.diagnostics_topic,
                    reliable(10)
                ))
            })
            .transpose()?;
        let centroids = (!c.centroids_topic.is_empty())
            .then(|| -> Result<_, String> {
                Ok(publisher!(
                    PoseArray,
                    "centroids_topic",
                    &c.centroids_topic,
                    reliable(10)
                ))
            })
            .transpose()?;
        let pile = (!c.pile_topic.is_empty())
            .then(|| -> Result<_, String> {
                Ok(publisher!(
                    BoundedPoseArray,
                    "pile_topic",
                    &c.pile_topic,
                    reliable(10)
                ))
            })
            .transpose()?;
        // as nav2's AMCL and RViz: reliable
        let initialpose = (!c.initialpose_topic.is_empty())
            .then(|| -> Result<_, String> {
                Ok(subscription!(
                    PoseWithCovarianceStamped,
                    "initialpose_topic",
                    &c.initialpose_topic,
                    reliable(10)
                ))
            })
            .transpose()?;
        let markings = (!c.markings_topic.is_empty())
            .then(|| -> Result<_, String> {
                Ok(subscription!(
                    MarkingArray,
                    "markings_topic",
                    &c.markings_topic,
                    sensor_data(5)
                ))
            })
            .transpose()?;
        let goalposts = (!c.goalposts_topic.is_empty())
            .then(|| -> Result<_, String> {
                Ok(subscription!(
                    GoalpostArray,
                    "goalposts_topic",
                    &c.goalposts_topic,
                    sensor_data(5)
                ))
            })
            .transpose()?;
        let relocalize = if c.relocalize_service.is_empty() {
            None
        } else {
            let mapping = match c.service_mapping {
                Ros2ServiceMapping::Enhanced => ServiceMapping::Enhanced,
                Ros2ServiceMapping::Cyclone => ServiceMapping::Cyclone,
                Ros2ServiceMapping::Basic => ServiceMapping::Basic,
            };
            Some(
                node.create_server::<Empty, Empty>(
                    mapping,
                    &topic_name("relocalize_service", &c.relocalize_service)?,
                    &empty_service_type(),
                    reliable(10),
                    reliable(10),
                )
                .map_err(|e| format!("ros2.relocalize_service: {e:?}"))?,
            )
        };
        Ok(Self {
            pose,
            tf,
            diagnostics,
            centroids,
            pile,
            initialpose,
            relocalize,
            markings,
            goalposts,
            imu,
            phase,
            tf_in,
            tf_static_in,
            _node: node,
        })
    }

    /// Publishes `transforms` on `tf` (nothing when there are none).
    pub(super) fn tf_publish(
        &self,
        tf: &ros2_client::Publisher<TfMessage>,
        transforms: Vec<crate::msgs::TransformStamped>,
    ) -> Result<(), ()> {
        if transforms.is_empty() {
            return Ok(());
        }
        tf.publish(TfMessage { transforms }).map_err(|_| ())
    }
}
