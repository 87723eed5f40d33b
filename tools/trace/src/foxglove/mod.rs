//! The Foxglove view of the pipeline: channels in Foxglove's own message
//! types (and plain JSON for numbers to plot), JSON encoded, made from the
//! claploc messages by one [`View`]. A trace carries it (written with the
//! trace, skipped when it is read: the trace's own channels stay the
//! record), and `claploc view` serves the same channels live over the
//! Foxglove WebSocket protocol.
//!
//! Everything is in the frame [`FRAME`] (the field frame):
//!
//! - `/foxglove/field` (`foxglove.SceneUpdate`), once: the field's lines and
//!   its map's landmarks with their labels;
//! - `/foxglove/pose` and `/foxglove/truth` (`foxglove.PoseInFrame`): the
//!   fused pose (`claploc/pose`) and the true pose (`claploc/truth`), at
//!   most [`VIEW_HZ`] a second each;
//! - `/foxglove/pose_uncertainty` (`foxglove.SceneUpdate`, at most
//!   [`STATUS_HZ`] a second): the fused pose's 95 % position ellipse, its
//!   heading's +-2 sigma, and its status as a text, coloured by the status;
//! - `/foxglove/pose_status` (JSON, [`STATUS_HZ`]): status words and bits,
//!   standard deviations, reset count, to plot;
//! - `/foxglove/detections` (`foxglove.SceneUpdate`, every landmark frame
//!   of `claploc/landmarks`): the frame's detections placed under the fused
//!   pose of the frame's time, coloured by label; one with no map landmark
//!   of its label within [`MATCH_RADIUS`] is drawn faint with a `?`;
//! - `/foxglove/log` (`foxglove.Log`): every reset request of
//!   `claploc/reset`, and each time fusion's reset count goes up: a reset
//!   (a request within [`REQUEST_WINDOW_NS`] before) or a merge (none: the
//!   verifier's answer re-anchored the particles);
//! - `/foxglove/events` (`foxglove.SceneUpdate`): each of those resets and
//!   merges as a marker at the new pose, with a line from the pose before,
//!   for [`EVENT_LIFETIME_S`];
//! - `/foxglove/hypotheses` (`foxglove.PointCloud`, at most [`STATUS_HZ`]):
//!   CLAP's pair hypotheses of the frame (`claploc/hypotheses`), each a
//!   point with its heading and weight as fields to colour by;
//! - `/foxglove/local_estimate` (`foxglove.SceneUpdate`, every frame) and
//!   `/foxglove/local_support` (JSON): the local cluster's pile
//!   (`claploc/local-estimate`): its pose, 95 % ellipse and support of the
//!   total, and the prior it was centred on;
//! - `/foxglove/global_estimate` (`foxglove.SceneUpdate`) and
//!   `/foxglove/global_support` (JSON): the verifier's two centroids
//!   (`claploc/global-estimate`) with their support, the chosen one bright;
//! - `/foxglove/particles` (`foxglove.PointCloud`, as fusion publishes
//!   them, `fusion.particles_hz`): a subsample of fusion's particles
//!   (`claploc/particles`), heading and weight as fields;
//! - `/foxglove/calibration` (JSON, as clap-local publishes it): the
//!   camera's online calibration (`claploc/calibration`): range scale,
//!   bearing offset and latency applied, their standard deviations, the
//!   data's own estimates, to plot;
//! - `/foxglove/health/<service>` (JSON): each service's (and the live
//!   view's own) `claploc/health` report (cycles, deadline misses, worst
//!   cycles, drops, rejects, memory, CPU time and its share since the
//!   previous report, in % of one core), with the service's latency
//!   percentiles since its previous report ([`latency`]).

mod detections;
mod estimates;
mod events;
mod field;
mod json;
mod latency;
mod pose;
#[cfg(test)]
mod tests;

pub(crate) use field::field_scene;
pub(crate) use json::pose_in_frame;
pub use json::schema;

use estimates::{
    global_json, global_scene, hypotheses_cloud, local_json, local_scene, particles_cloud,
};
pub use events::{EVENT_LIFETIME_S, REQUEST_WINDOW_NS};
use events::{Jump, calibration_json, health_json, log, reset_text};
use json::{finite, to_vec};
use latency::LatencyWindow;
use pose::{status_json, uncertainty_scene};
use rt_config::{FieldDimensions, RuntimeConfig};
use shared_types::{
    Calibration, FusedPose, GlobalEstimate, Health, Hypotheses, LandmarkFrame, LocalEstimate,
    Particles, Pose2d, ResetRequest, TruthPose, names,
};

/// Message encoding of the view's channels.
pub const VIEW_ENCODING: &str = "json";
/// Schema encoding of the view's channels.
pub const VIEW_SCHEMA_ENCODING: &str = "jsonschema";
/// The view's topics start with this.
pub const VIEW_PREFIX: &str = "/foxglove/";
/// The field as a scene.
pub const FIELD_TOPIC: &str = "/foxglove/field";
/// The fused pose.
pub const POSE_TOPIC: &str = "/foxglove/pose";
/// The true pose (simulated runs).
pub const TRUTH_TOPIC: &str = "/foxglove/truth";
/// The fused pose's covariance ellipse and status.
pub const UNCERTAINTY_TOPIC: &str = "/foxglove/pose_uncertainty";
/// The fused pose's status and standard deviations, to plot.
pub const STATUS_TOPIC: &str = "/foxglove/pose_status";
/// The landmark frame's detections under the fused pose.
pub const DETECTIONS_TOPIC: &str = "/foxglove/detections";
/// Resets and merges as log entries.
pub const LOG_TOPIC: &str = "/foxglove/log";
/// Resets and merges as markers in the field.
pub const EVENTS_TOPIC: &str = "/foxglove/events";
/// The frame's pair hypotheses.
pub const HYPOTHESES_TOPIC: &str = "/foxglove/hypotheses";
/// The local cluster's pile.
pub const LOCAL_TOPIC: &str = "/foxglove/local_estimate";
/// The local estimate's support, to plot.
pub const LOCAL_SUPPORT_TOPIC: &str = "/foxglove/local_support";
/// The verifier's centroids.
pub const GLOBAL_TOPIC: &str = "/foxglove/global_estimate";
/// The verifier's supports, to plot.
pub const GLOBAL_SUPPORT_TOPIC: &str = "/foxglove/global_support";
/// The camera's online calibration, to plot.
pub const CALIBRATION_TOPIC: &str = "/foxglove/calibration";
/// Fusion's particles.
pub const PARTICLES_TOPIC: &str = "/foxglove/particles";
/// Each service's health: this + the service name.
pub const HEALTH_TOPIC_PREFIX: &str = "/foxglove/health/";
/// The coordinate frame of everything in the view: the field frame.
pub const FRAME: &str = "field";
/// Most poses a second per pose channel.
pub const VIEW_HZ: u64 = 50;
/// Most uncertainty scenes and status messages a second.
pub const STATUS_HZ: u64 = 10;
/// A detection with no map landmark of its label this close (m) is drawn
/// as unmatched (a false detection, or the pose is off).
pub const MATCH_RADIUS: f64 = 0.75;
/// The health reporters with a channel each: the services and the live
/// view itself.
pub fn health_sources() -> impl Iterator<Item = &'static str> {
    RuntimeConfig::SERVICE_NAMES.into_iter().chain(["view"])
}
/// Fused poses kept to place a landmark frame under the pose of its time
/// (0.5 s at 500 Hz).
const POSE_HISTORY: usize = 256;

/// The claploc messages a view is made of.
#[derive(Debug, Clone, Copy)]
pub enum Input<'a> {
    /// `claploc/pose`.
    Pose(&'a FusedPose),
    /// `claploc/truth`.
    Truth(&'a TruthPose),
    /// `claploc/landmarks` (or `claploc/detections`).
    Landmarks(&'a LandmarkFrame),
    /// `claploc/reset`.
    Reset(&'a ResetRequest),
    /// `claploc/health`.
    Health(&'a Health),
    /// `claploc/hypotheses`.
    Hypotheses(&'a Hypotheses),
    /// `claploc/local-estimate`.
    Local(&'a LocalEstimate),
    /// `claploc/global-estimate`.
    Global(&'a GlobalEstimate),
    /// `claploc/particles`.
    Particles(&'a Particles),
    /// `claploc/calibration`.
    Calibration(&'a Calibration),
}

/// Which inputs a view gets (a trace's view: the services it records).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Sources {
    /// Fused poses: the pose, uncertainty and status channels.
    pub pose: bool,
    /// True poses.
    pub truth: bool,
    /// Landmark frames (placed under the fused pose: need `pose`).
    pub landmarks: bool,
    /// Reset requests (the log also has fusion's resets, from `pose`).
    pub reset: bool,
    /// Health reports.
    pub health: bool,
    /// Pair hypotheses.
    pub hypotheses: bool,
    /// Local estimates.
    pub local: bool,
    /// Global estimates.
    pub global: bool,
    /// Fusion's particles.
    pub particles: bool,
    /// The camera's calibration.
    pub calibration: bool,
}

impl Sources {
    /// Every input.
    pub const ALL: Sources = Sources {
        pose: true,
        truth: true,
        landmarks: true,
        reset: true,
        health: true,
        hypotheses: true,
        local: true,
        global: true,
        particles: true,
        calibration: true,
    };

    /// The inputs among the services `names` (`claploc/pose`, ...).
    pub fn of_services<'a>(names: impl IntoIterator<Item = &'a str>) -> Self {
        let mut s = Sources::default();
        for n in names {
            match n {
                names::POSE => s.pose = true,
                names::TRUTH => s.truth = true,
                names::LANDMARKS => s.landmarks = true,
                names::RESET => s.reset = true,
                names::HEALTH => s.health = true,
                names::HYPOTHESES => s.hypotheses = true,
                names::LOCAL_ESTIMATE => s.local = true,
                names::GLOBAL_ESTIMATE => s.global = true,
                names::PARTICLES => s.particles = true,
                names::CALIBRATION => s.calibration = true,
                _ => {}
            }
        }
        s
    }
}

/// One channel of the view.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ViewChannel {
    /// Topic (under [`VIEW_PREFIX`]).
    pub topic: String,
    /// Schema name (`foxglove.SceneUpdate`, ...).
    pub schema_name: &'static str,
    /// The JSON Schema ([`VIEW_SCHEMA_ENCODING`]).
    pub schema: Vec<u8>,
}

/// The channel index of each output, `None` when its input is not there.
#[derive(Debug, Clone, Copy, Default)]
struct Ids {
    pose: Option<usize>,
    truth: Option<usize>,
    uncertainty: Option<usize>,
    status: Option<usize>,
    detections: Option<usize>,
    log: Option<usize>,
    events: Option<usize>,
    hypotheses: Option<usize>,
    local: Option<usize>,
    local_support: Option<usize>,
    global: Option<usize>,
    global_support: Option<usize>,
    particles: Option<usize>,
    calibration: Option<usize>,
    /// The first health channel; one per [`health_sources`].
    health: Option<usize>,
}

/// Makes the view's messages from the claploc messages, one at a time, in
/// publication order. Channel 0 is the field ([`View::field_scene`]).
/// Deterministic: the same inputs at the same times give the same bytes.
pub struct View {
    field: FieldDimensions,
    channels: Vec<ViewChannel>,
    ids: Ids,
    /// Time of the newest message of each channel.
    last_ns: Vec<Option<u64>>,
    /// The newest fused poses (stamp, pose), a ring.
    poses: [(u64, Pose2d); POSE_HISTORY],
    pose_count: usize,
    /// Fusion's reset count and status of the previous pose.
    resets: Option<(u32, u32)>,
    /// The newest reset request not yet seen applied: (time, kind).
    request: Option<(u64, u32)>,
    /// Health reports of processes the view has no channel for (tools
    /// such as the recorder or the demo report health too).
    other_health: u64,
    /// Per health channel: the previous report's (stamp, CPU time).
    last_cpu: Vec<Option<(u64, u64)>>,
    /// Per health channel: its service's latencies since its previous
    /// report.
    latency: Vec<LatencyWindow>,
}

/// The health channel (index among [`health_sources`]) whose service
/// publishes `input`, for its latency.
fn latency_source(input: &Input<'_>) -> Option<(usize, shared_types::Header)> {
    let (service, header) = match input {
        Input::Landmarks(m) => ("intake", m.header),
        Input::Local(m) => ("clap-local", m.header),
        Input::Global(m) => ("global-verifier", m.header),
        Input::Pose(m) => ("fusion", m.header),
        _ => return None,
    };
    Some((health_sources().position(|s| s == service)?, header))
}

impl View {
    /// A view of `field` with the channels of `sources`.
    pub fn new(field: &FieldDimensions, sources: Sources) -> Self {
        let mut channels = vec![channel(FIELD_TOPIC, "foxglove.SceneUpdate")];
        let mut ids = Ids::default();
        let mut add = |on: bool, topic: &str, schema: &'static str| {
            on.then(|| {
                channels.push(channel(topic, schema));
                channels.len() - 1
            })
        };
        ids.pose = add(sources.pose, POSE_TOPIC, "foxglove.PoseInFrame");
        ids.truth = add(sources.truth, TRUTH_TOPIC, "foxglove.PoseInFrame");
        ids.uncertainty = add(sources.pose, UNCERTAINTY_TOPIC, "foxglove.SceneUpdate");
        ids.status = add(sources.pose, STATUS_TOPIC, "claploc.PoseStatus");
        ids.detections = add(
            sources.landmarks && sources.pose,
            DETECTIONS_TOPIC,
            "foxglove.SceneUpdate",
        );
        ids.log = add(sources.reset || sources.pose, LOG_TOPIC, "foxglove.Log");
        ids.events = add(sources.pose, EVENTS_TOPIC, "foxglove.SceneUpdate");
        ids.hypotheses = add(sources.hypotheses, HYPOTHESES_TOPIC, "foxglove.PointCloud");
        ids.local = add(sources.local, LOCAL_TOPIC, "foxglove.SceneUpdate");
        ids.local_support = add(sources.local, LOCAL_SUPPORT_TOPIC, "claploc.LocalEstimate");
        ids.global = add(sources.global, GLOBAL_TOPIC, "foxglove.SceneUpdate");
        ids.global_support = add(
            sources.global,
            GLOBAL_SUPPORT_TOPIC,
            "claploc.GlobalEstimate",
        );
        ids.particles = add(sources.particles, PARTICLES_TOPIC, "foxglove.PointCloud");
        ids.calibration = add(
            sources.calibration,
            CALIBRATION_TOPIC,
            "claploc.Calibration",
        );
        if sources.health {
            ids.health = Some(channels.len());
            for s in health_sources() {
                channels.push(channel(
                    &format!("{HEALTH_TOPIC_PREFIX}{s}"),
                    "claploc.Health",
                ));
            }
        }
        Self {
            field: *field,
            last_ns: vec![None; channels.len()],
            channels,
            ids,
            poses: [(0, Pose2d::default()); POSE_HISTORY],
            pose_count: 0,
            resets: None,
            request: None,
            other_health: 0,
            last_cpu: vec![None; health_sources().count()],
            latency: vec![LatencyWindow::default(); health_sources().count()],
        }
    }

    /// The channels, in the order of their indexes.
    pub fn channels(&self) -> &[ViewChannel] {
        &self.channels
    }

    /// Health reports of a process the view has no channel for.
    pub fn other_health(&self) -> u64 {
        self.other_health
    }

    /// The field scene (channel 0) at `ns`.
    pub fn field_scene(&self, ns: u64) -> Vec<u8> {
        field_scene(&self.field, ns)
    }

    /// Whether channel `id`'s rate limit lets a message at `ns` out (and
    /// takes the slot when it does).
    fn due(&mut self, id: usize, ns: u64, hz: u64) -> bool {
        let due = self.last_ns[id].is_none_or(|t| ns >= t.saturating_add(1_000_000_000 / hz));
        if due {
            self.last_ns[id] = Some(ns);
        }
        due
    }

    /// The messages `input` (published at `ns`) makes: `out(channel, json)`.
    pub fn on(&mut self, input: Input<'_>, ns: u64, out: &mut dyn FnMut(usize, Vec<u8>)) {
        if self.ids.health.is_some()
            && let Some((i, header)) = latency_source(&input)
        {
            self.latency[i].record(&header);
        }
        match input {
            Input::Pose(m) => self.on_pose(m, ns, out),
            Input::Truth(m) => {
                if let Some(id) = self.ids.truth
                    && finite(&m.pose)
                    && self.due(id, ns, VIEW_HZ)
                    && let Some(j) = pose_in_frame(&m.pose, ns)
                {
                    out(id, j);
                }
            }
            Input::Landmarks(m) => {
                if let Some(id) = self.ids.detections
                    && let Some(pose) = self.pose_at(m.header.stamp_ns)
                {
                    out(id, self.detections(m, &pose, ns));
                }
            }
            Input::Reset(m) => {
                self.request = Some((ns, m.kind));
                if let Some(id) = self.ids.log {
                    out(id, log(ns, 2, names::RESET, &reset_text(m)));
                }
            }
            Input::Health(m) => {
                let Some(first) = self.ids.health else { return };
                match health_sources().position(|s| s == m.service_name()) {
                    Some(i) => {
                        let previous = self.last_cpu[i].replace((m.header.stamp_ns, m.cpu_ns));
                        let mut j = health_json(m, previous);
                        self.latency[i].take_json(&mut j);
                        out(first + i, to_vec(&j));
                    }
                    None => self.other_health += 1,
                }
            }
            Input::Hypotheses(m) => {
                if let Some(id) = self.ids.hypotheses
                    && self.due(id, ns, STATUS_HZ)
                {
                    out(id, to_vec(&hypotheses_cloud(m, ns)));
                }
            }
            Input::Local(m) => {
                if let Some(id) = self.ids.local {
                    out(id, to_vec(&local_scene(m, ns)));
                }
                if let Some(id) = self.ids.local_support {
                    out(id, to_vec(&local_json(m, ns)));
                }
            }
            Input::Global(m) => {
                if let Some(id) = self.ids.global {
                    out(id, to_vec(&global_scene(m, ns)));
                }
                if let Some(id) = self.ids.global_support {
                    out(id, to_vec(&global_json(m, ns)));
                }
            }
            Input::Particles(m) => {
                if let Some(id) = self.ids.particles {
                    out(id, to_vec(&particles_cloud(m, ns)));
                }
            }
            Input::Calibration(m) => {
                if let Some(id) = self.ids.calibration {
                    out(id, to_vec(&calibration_json(m)));
                }
            }
        }
    }

    fn on_pose(&mut self, m: &FusedPose, ns: u64, out: &mut dyn FnMut(usize, Vec<u8>)) {
        let from =
            (self.pose_count > 0).then(|| self.poses[(self.pose_count - 1) % POSE_HISTORY].1);
        if finite(&m.pose) {
            self.poses[self.pose_count % POSE_HISTORY] = (m.header.stamp_ns, m.pose);
            self.pose_count += 1;
        }
        if let Some((prev, before)) = self.resets.replace((m.resets, m.status))
            && m.resets > prev
        {
            let request = self
                .request
                .take()
                .filter(|&(t, _)| t <= ns && ns - t <= REQUEST_WINDOW_NS)
                .map(|(_, kind)| kind);
            let jump = Jump {
                resets: m.resets,
                request,
                from,
                to: m.pose,
                before,
                after: m.status,
            };
            if let Some(id) = self.ids.log {
                out(id, log(ns, 2, names::POSE, &jump.text()));
            }
            if let Some(id) = self.ids.events
                && finite(&m.pose)
            {
                out(id, to_vec(&jump.scene(ns)));
            }
        }
        if let Some(id) = self.ids.pose
            && finite(&m.pose)
            && self.due(id, ns, VIEW_HZ)
            && let Some(j) = pose_in_frame(&m.pose, ns)
        {
            out(id, j);
        }
        if let Some(id) = self.ids.status
            && self.due(id, ns, STATUS_HZ)
        {
            out(id, to_vec(&status_json(m, ns)));
            if let Some(u) = self.ids.uncertainty
                && finite(&m.pose)
            {
                out(u, to_vec(&uncertainty_scene(m, ns)));
            }
        }
    }
}

fn channel(topic: &str, schema_name: &'static str) -> ViewChannel {
    ViewChannel {
        topic: topic.to_string(),
        schema_name,
        schema: schema(schema_name),
    }
}
