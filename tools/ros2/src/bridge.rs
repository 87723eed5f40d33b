//! The bridge's process: the services' topics on one side, the ROS 2 node
//! on the other, read on one timer (`ros2.poll_ms`).

use crate::Reason;
use crate::convert::{
    Clock, TfTree, check_age, check_header, check_stamp, diagnostic_status, goalpost_observations,
    header, imu_sample, initialpose_request, kinematics_sample, local_pile, map_to_odom,
    marking_observations, phase_contacts, planar_pose, pose_message, transform,
};
use crate::msgs::{
    BoundedPoseArray, DiagnosticArray, Empty, GoalpostArray, Imu, MarkingArray, Phase, PoseArray,
    PoseWithCovarianceStamped, TfMessage, TypeName, empty_service_type,
};
use claploc_geometry::{Pose as Pose2, PoseHistory, PoseMetric};
use claploc_runtime::{Publisher, Runtime, monotonic_ns, topics};
use intake::RejectLog;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{
    Context, ContextOptions, Name, Node, NodeName, NodeOptions, QosProfile, ServiceMapping,
};
use rt_config::{Config, Ros2Config, Ros2ServiceMapping};
use scenario::Observation;
use shared_types::stamp::seconds;
use shared_types::{
    FusedPose, Health, Hypotheses, ImuSample, LandmarkFrame, LegKinematics, LocalEstimate,
    ResetRequest, odometry_status, pose_status, reset_kind,
};
use std::ops::ControlFlow;
use std::time::Duration;

/// Odometry samples kept to look the odometry up at a fused pose's time
/// (2 s at 500 Hz).
const ODOMETRY_HISTORY: usize = 1024;
/// Services whose health the bridge keeps at once.
const MAX_SERVICES: usize = 32;
/// ROS messages read per topic and tick at most (a flood waits for the
/// next tick instead of holding the loop).
const MAX_TAKE: usize = 64;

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

fn topic_name(key: &str, name: &str) -> Result<Name, String> {
    Name::parse(name).map_err(|e| format!("ros2.{key}: {name:?}: {e:?}"))
}

/// The ROS side: the node and its ports.
struct RosPorts {
    pose: ros2_client::Publisher<PoseWithCovarianceStamped>,
    tf: Option<ros2_client::Publisher<TfMessage>>,
    diagnostics: Option<ros2_client::Publisher<DiagnosticArray>>,
    centroids: Option<ros2_client::Publisher<PoseArray>>,
    pile: Option<ros2_client::Publisher<BoundedPoseArray>>,
    initialpose: Option<ros2_client::Subscription<PoseWithCovarianceStamped>>,
    relocalize: Option<ros2_client::Server<Empty, Empty>>,
    markings: Option<ros2_client::Subscription<MarkingArray>>,
    goalposts: Option<ros2_client::Subscription<GoalpostArray>>,
    imu: Option<ros2_client::Subscription<Imu>>,
    phase: Option<ros2_client::Subscription<Phase>>,
    tf_in: Option<ros2_client::Subscription<TfMessage>>,
    tf_static_in: Option<ros2_client::Subscription<TfMessage>>,
    // the node owns the DDS entities' registration; kept alive with them
    _node: Node,
}

impl RosPorts {
    fn open(c: &Ros2Config) -> Result<Self, String> {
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
}

/// One service's latest health reports.
struct Seen {
    latest: Health,
    previous: Option<Health>,
    at_ns: u64,
}

/// A camera frame's detections waiting for its other half (markings for
/// goalposts, or the other way round).
struct Pending {
    stamp_ns: u64,
    origin_ns: u64,
    since_ns: u64,
    markings: bool,
    goalposts: bool,
}

/// Everything the loop keeps between ticks.
struct State<'a> {
    c: &'a Ros2Config,
    clock: Clock,
    rt: &'a Runtime,
    log: RejectLog<Reason>,
    odometry: PoseHistory,
    next_pose_ns: u64,
    pose_period_ns: u64,
    services: Vec<(String, Seen)>,
    next_diagnostics_ns: u64,
    pending: Option<Pending>,
    observations: Vec<Observation>,
    hardware_id: String,
    /// The robot's transforms (`/tf`, `/tf_static`).
    tree: TfTree,
    /// The feet in contact (left, right) from the newest support phase.
    contacts: Option<(bool, bool)>,
    /// The stamp of the newest kinematics published.
    last_kinematics_ns: u64,
    /// The newest local estimate (its frame's pile is published when the
    /// frame's hypotheses arrive: clap-local publishes the estimate first).
    local: Option<LocalEstimate>,
    /// clap-local's pose metric and final cluster window.
    pile_metric: PoseMetric,
    pile_radius: f64,
    /// The pile's message, filled in place.
    pile: Box<BoundedPoseArray>,
    next_pile_ns: u64,
    pile_period_ns: u64,
}

impl State<'_> {
    fn reject(&mut self, reason: Reason, what: &str, detail: &str) {
        self.rt.reject(reason);
        if let Some(n) = self.log.note(reason, 1, monotonic_ns()) {
            eprintln!(
                "claploc ros2: {what}: rejected ({}): {detail} ({n} since the last line; counted in the health of service ros2)",
                reason.name()
            );
        }
    }

    fn ros_now_ns(&self) -> i64 {
        (monotonic_ns() as i64).saturating_add(self.clock.offset_ns)
    }

    fn odometry(&mut self, o: &shared_types::Odometry) {
        if o.status & odometry_status::REINITIALISED != 0 {
            self.odometry.clear();
        }
        let p = Pose2::new(o.planar.x, o.planar.y, o.planar.theta);
        // an older or non-finite sample is left out of the history
        self.odometry.push(seconds(o.header.stamp_ns), p);
    }

    fn pose(&mut self, p: &FusedPose, ros: &RosPorts) {
        if p.status & pose_status::NOT_LOCALIZED != 0 {
            return;
        }
        let stamp = p.header.stamp_ns;
        let reset = p.status & pose_status::RESET != 0;
        if self.pose_period_ns > 0 && stamp < self.next_pose_ns && !reset {
            return;
        }
        self.next_pose_ns = stamp.saturating_add(self.pose_period_ns);
        let m = pose_message(&self.clock, p, &self.c.map_frame);
        if ros.pose.publish(m).is_err() {
            self.reject(
                Reason::PublishFailed,
                &self.c.pose_topic.clone(),
                "send window full",
            );
        }
        let Some(tf) = &ros.tf else { return };
        // the odometry at the pose's time (the pose is at an odometry sample)
        let Some(odom) = self.odometry.at(seconds(stamp)) else {
            return;
        };
        let mut transforms = Vec::with_capacity(2);
        if self.c.tf {
            let fused = Pose2::new(p.pose.x, p.pose.y, p.pose.theta);
            transforms.push(transform(
                &self.clock,
                stamp,
                &self.c.map_frame,
                &self.c.odom_frame,
                &map_to_odom(&fused, &odom),
            ));
        }
        if self.c.odom_tf {
            transforms.push(transform(
                &self.clock,
                stamp,
                &self.c.odom_frame,
                &self.c.base_frame,
                &odom,
            ));
        }
        if ros.tf_publish(tf, transforms).is_err() {
            self.reject(Reason::PublishFailed, "/tf", "send window full");
        }
    }

    fn health(&mut self, h: &Health) {
        let name = h.service_name().to_string();
        let now = monotonic_ns();
        if let Some((_, s)) = self.services.iter_mut().find(|(n, _)| *n == name) {
            s.previous = Some(s.latest);
            s.latest = *h;
            s.at_ns = now;
        } else if self.services.len() < MAX_SERVICES {
            self.services.push((
                name,
                Seen {
                    latest: *h,
                    previous: None,
                    at_ns: now,
                },
            ));
        }
    }

    fn diagnostics(&mut self, ros: &RosPorts) {
        let Some(p) = &ros.diagnostics else { return };
        let now = monotonic_ns();
        if now < self.next_diagnostics_ns {
            return;
        }
        self.next_diagnostics_ns = now + (1e9 / self.c.diagnostics_hz) as u64;
        // stale after three missed reports at the services' 1 Hz
        let stale_ns = 3_000_000_000;
        let status = self
            .services
            .iter()
            .map(|(_, s)| {
                diagnostic_status(
                    &s.latest,
                    s.previous.as_ref(),
                    now.saturating_sub(s.at_ns),
                    stale_ns,
                    &self.hardware_id,
                )
            })
            .collect();
        let m = DiagnosticArray {
            header: header(&self.clock, now, ""),
            status,
        };
        if p.publish(m).is_err() {
            let topic = self.c.diagnostics_topic.clone();
            self.reject(Reason::PublishFailed, &topic, "send window full");
        }
    }

    fn centroids(&mut self, g: &shared_types::GlobalEstimate, ros: &RosPorts) {
        let Some(p) = &ros.centroids else { return };
        if g.valid != 1 {
            return;
        }
        let m = PoseArray {
            header: header(&self.clock, g.header.stamp_ns, &self.c.map_frame),
            poses: g.centroids.iter().map(planar_pose).collect(),
        };
        if p.publish(m).is_err() {
            let topic = self.c.centroids_topic.clone();
            self.reject(Reason::PublishFailed, &topic, "send window full");
        }
    }

    /// The local pile of a frame of hypotheses, when its local estimate
    /// was seen and a pile is due.
    fn pile(&mut self, h: &Hypotheses, ros: &RosPorts) {
        let Some(p) = &ros.pile else { return };
        let Some(local) = self.local.filter(|l| l.frame_seq == h.frame_seq) else {
            return;
        };
        let stamp = h.header.stamp_ns;
        if stamp < self.next_pile_ns {
            return;
        }
        let left_out = local_pile(
            h,
            &local,
            &self.pile_metric,
            self.pile_radius,
            &mut self.pile,
        );
        if self.pile.poses().is_empty() {
            return;
        }
        self.next_pile_ns = stamp.saturating_add(self.pile_period_ns);
        self.pile.header.stamp = self.clock.to_ros(stamp);
        if left_out > 0 {
            let topic = self.c.pile_topic.clone();
            self.reject(
                Reason::PileTruncated,
                &topic,
                &format!(
                    "{left_out} hypotheses in the window left out (a message holds {})",
                    crate::msgs::BOUNDED_POSES
                ),
            );
        }
        if p.publish((*self.pile).clone()).is_err() {
            let topic = self.c.pile_topic.clone();
            self.reject(Reason::PublishFailed, &topic, "send window full");
        }
    }

    fn reset(&mut self, mut r: ResetRequest, resets: &Publisher<ResetRequest>, what: &str) {
        r.header.origin_ns = monotonic_ns();
        match resets.publish(&r) {
            Ok(_) => eprintln!(
                "claploc ros2: {what}: {} sent",
                reset_kind::name(r.kind).unwrap_or("?")
            ),
            Err(e) => self.reject(Reason::PublishFailed, what, &e.to_string()),
        }
    }

    /// Publishes the pending frame (when there is one).
    fn flush(&mut self, detections: &Publisher<LandmarkFrame>) {
        let Some(p) = self.pending.take() else { return };
        let mut f = scenario::messages::landmark_frame(0.0, &self.observations);
        self.observations.clear();
        f.header.stamp_ns = p.stamp_ns;
        f.header.origin_ns = p.origin_ns;
        if let Err(e) = detections.publish(&f) {
            self.reject(Reason::PublishFailed, "claploc/detections", &e.to_string());
        }
    }

    /// One detection message's part of a frame: checked, merged with the
    /// other part of the same stamp, published when complete.
    fn detections(
        &mut self,
        h: &crate::msgs::Header,
        what: &str,
        is_markings: bool,
        fill: impl FnOnce(&mut Self),
        detections: &Publisher<LandmarkFrame>,
    ) {
        let now_ros = self.ros_now_ns();
        let stamp = match check_header(
            h,
            &self.clock,
            &self.c.base_frame,
            now_ros,
            (self.c.max_age_s * 1e9) as i64,
        ) {
            Ok(s) => s,
            Err((reason, detail)) => return self.reject(reason, what, &detail),
        };
        if self.pending.as_ref().is_some_and(|p| {
            p.stamp_ns != stamp || (is_markings && p.markings) || (!is_markings && p.goalposts)
        }) {
            // another frame's (or a resent half): the waiting one goes alone
            self.flush(detections);
        }
        let now = monotonic_ns();
        let p = self.pending.get_or_insert(Pending {
            stamp_ns: stamp,
            origin_ns: now,
            since_ns: now,
            markings: false,
            goalposts: false,
        });
        if is_markings {
            p.markings = true;
        } else {
            p.goalposts = true;
        }
        let complete = (p.markings || self.c.markings_topic.is_empty())
            && (p.goalposts || self.c.goalposts_topic.is_empty());
        fill(self);
        if complete {
            self.flush(detections);
        }
    }

    /// An `Imu` onto `claploc/imu`.
    fn imu(&mut self, m: &Imu, out: &Publisher<ImuSample>) {
        let now_ros = self.ros_now_ns();
        let max_age = (self.c.max_age_s * 1e9) as i64;
        match imu_sample(m, &self.clock, &self.c.imu_frame, now_ros, max_age) {
            Ok(mut sample) => {
                sample.header.origin_ns = monotonic_ns();
                if let Err(e) = out.publish(&sample) {
                    self.reject(Reason::PublishFailed, "claploc/imu", &e.to_string());
                }
            }
            Err((reason, detail)) => {
                let topic = self.c.imu_topic.clone();
                self.reject(reason, &topic, &detail);
            }
        }
    }

    /// A support phase: the contacts of the kinematics from now on.
    fn phase(&mut self, m: &Phase) {
        let r = check_stamp(m.header.stamp, &self.clock).and_then(|_| phase_contacts(m));
        match r {
            Ok(c) => self.contacts = Some(c),
            Err((reason, detail)) => {
                let topic = self.c.support_phase_topic.clone();
                self.reject(reason, &topic, &detail);
            }
        }
    }

    /// The transforms of a `/tf` (`is_static` false) or `/tf_static`
    /// message into the tree.
    fn transforms(&mut self, m: &TfMessage, is_static: bool) {
        let what = if is_static { "/tf_static" } else { "/tf" };
        for t in &m.transforms {
            let stamp = if is_static {
                0
            } else {
                match check_stamp(t.header.stamp, &self.clock) {
                    Ok(s) => s,
                    Err((reason, detail)) => {
                        let d = format!("{} -> {}: {detail}", t.header.frame_id, t.child_frame_id);
                        self.reject(reason, what, &d);
                        continue;
                    }
                }
            };
            if let Err((reason, detail)) = self.tree.update(t, stamp) {
                self.reject(reason, what, &detail);
            }
        }
    }

    /// The soles in the IMU frame at the newest transforms' stamp, with
    /// the support phase's contacts, onto `claploc/kinematics` (once per
    /// stamp, once a phase has arrived).
    fn feet(&mut self, out: &Publisher<LegKinematics>) {
        let Some(contacts) = self.contacts else {
            return;
        };
        let c = self.c;
        let mut soles = [[0.0; 3]; 2];
        let mut stamp = 0;
        for (i, sole) in [&c.left_sole_frame, &c.right_sole_frame].iter().enumerate() {
            match self.tree.lookup(&c.imu_frame, sole) {
                Some((p, s)) => {
                    soles[i] = p;
                    stamp = stamp.max(s);
                }
                None => {
                    let d = format!(
                        "{sole} is not connected to {} by the transforms so far",
                        c.imu_frame
                    );
                    return self.reject(Reason::NoTransform, "/tf", &d);
                }
            }
        }
        // nothing moved since the last (or static transforms only)
        if stamp <= self.last_kinematics_ns {
            return;
        }
        self.last_kinematics_ns = stamp;
        let max_age = (c.max_age_s * 1e9) as i64;
        let r = check_age(self.clock.to_ros(stamp), self.ros_now_ns(), max_age)
            .and_then(|_| kinematics_sample(stamp, soles, contacts));
        match r {
            Ok(mut k) => {
                k.header.origin_ns = monotonic_ns();
                if let Err(e) = out.publish(&k) {
                    self.reject(Reason::PublishFailed, "claploc/kinematics", &e.to_string());
                }
            }
            Err((reason, detail)) => self.reject(reason, "/tf", &format!("the soles: {detail}")),
        }
    }

    /// A half frame that waited `merge_wait_ms` goes alone.
    fn flush_if_waited(&mut self, detections: &Publisher<LandmarkFrame>) {
        let wait = (self.c.merge_wait_ms * 1e6) as u64;
        if self
            .pending
            .as_ref()
            .is_some_and(|p| monotonic_ns().saturating_sub(p.since_ns) >= wait)
        {
            self.flush(detections);
        }
    }
}

impl RosPorts {
    fn tf_publish(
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
    let realtime_ns = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as i64);
    let clock = Clock::new(c.stamps, realtime_ns, monotonic_ns());
    let mut s = State {
        c,
        clock,
        rt: &rt,
        log: RejectLog::new(1_000_000_000),
        odometry: PoseHistory::new(ODOMETRY_HISTORY),
        next_pose_ns: 0,
        pose_period_ns: if c.pose_rate_hz > 0.0 {
            (1e9 / c.pose_rate_hz) as u64
        } else {
            0
        },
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
        pile_period_ns: (1e9 / c.pile_rate_hz) as u64,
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
