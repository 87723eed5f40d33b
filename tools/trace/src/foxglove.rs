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
//!   `claploc/reset`, and each time fusion's reset count goes up;
//! - `/foxglove/health/<service>` (JSON): each service's (and the live
//!   view's own) `claploc/health` report (cycles, deadline misses, worst cycles, drops, rejects, memory).

use rt_config::{FieldDimensions, RuntimeConfig};
use serde_json::{Value, json};
use shared_types::{
    FusedPose, Health, Label, LandmarkFrame, Pose2d, ResetRequest, TruthPose, names, pose_status,
    reset_kind,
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
/// Resets as log entries.
pub const LOG_TOPIC: &str = "/foxglove/log";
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
/// Chi-square 95 % quantile of 2 degrees of freedom, square root: the
/// position ellipse's scale in standard deviations.
const ELLIPSE_SIGMAS: f64 = 2.447_746_830_680_816;
/// Points of the ellipse's line strip.
const ELLIPSE_POINTS: usize = 32;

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
}

impl Sources {
    /// Every input.
    pub const ALL: Sources = Sources {
        pose: true,
        truth: true,
        landmarks: true,
        reset: true,
        health: true,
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
    /// Fusion's reset count of the previous pose.
    resets: Option<u32>,
    /// Health reports of processes the view has no channel for (tools
    /// such as the recorder or the demo report health too).
    other_health: u64,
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
            other_health: 0,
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
                if let Some(id) = self.ids.log {
                    out(id, log(ns, 2, names::RESET, &reset_text(m)));
                }
            }
            Input::Health(m) => {
                let Some(first) = self.ids.health else { return };
                match health_sources().position(|s| s == m.service_name()) {
                    Some(i) => out(first + i, to_vec(&health_json(m))),
                    None => self.other_health += 1,
                }
            }
        }
    }

    fn on_pose(&mut self, m: &FusedPose, ns: u64, out: &mut dyn FnMut(usize, Vec<u8>)) {
        if finite(&m.pose) {
            self.poses[self.pose_count % POSE_HISTORY] = (m.header.stamp_ns, m.pose);
            self.pose_count += 1;
        }
        if let Some(prev) = self.resets.replace(m.resets)
            && m.resets > prev
            && let Some(id) = self.ids.log
        {
            let text = format!(
                "fusion reset the particles (reset {}), now {}",
                m.resets,
                status_words(m.status)
            );
            out(id, log(ns, 2, names::POSE, &text));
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

    /// The newest fused pose stamped at or before `stamp_ns`; the oldest
    /// kept when all are later; `None` before the first pose.
    fn pose_at(&self, stamp_ns: u64) -> Option<Pose2d> {
        let n = self.pose_count.min(POSE_HISTORY);
        let mut best: Option<(u64, Pose2d)> = None;
        let mut oldest: Option<(u64, Pose2d)> = None;
        for &(t, p) in &self.poses[..n] {
            if t <= stamp_ns && best.is_none_or(|(bt, _)| t > bt) {
                best = Some((t, p));
            }
            if oldest.is_none_or(|(ot, _)| t < ot) {
                oldest = Some((t, p));
            }
        }
        best.or(oldest).map(|(_, p)| p)
    }

    fn detections(&self, m: &LandmarkFrame, pose: &Pose2d, ns: u64) -> Vec<u8> {
        let (s, c) = pose.theta.sin_cos();
        let map = &self.field.landmark_map().landmarks;
        let mut spheres = Vec::new();
        let mut texts = Vec::new();
        for l in m.landmarks() {
            let (x, y) = (pose.x + c * l.x - s * l.y, pose.y + s * l.x + c * l.y);
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            let label = Label::from_code(l.label);
            let matched = label.is_some_and(|label| {
                map.iter()
                    .any(|k| k.label == label && (k.x - x).hypot(k.y - y) <= MATCH_RADIUS)
            });
            let mut color =
                label.map_or(json!({"r": 0.5, "g": 0.5, "b": 0.5, "a": 1.0}), label_color);
            let size = if matched { 0.18 } else { 0.12 };
            if !matched {
                color["a"] = json!(0.4);
            }
            spheres.push(json!({
                "pose": planar_pose(x, y, 0.05, 0.0),
                "size": {"x": size, "y": size, "z": size},
                "color": color,
            }));
            if !matched {
                texts.push(json!({
                    "pose": planar_pose(x, y, 0.3, 0.0),
                    "billboard": true, "font_size": 0.25, "scale_invariant": false,
                    "color": color,
                    "text": format!("{}?", label.map_or("", |l| l.name())),
                }));
            }
        }
        to_vec(&scene(entity(
            "detections",
            ns,
            json!({"spheres": spheres, "texts": texts}),
        )))
    }
}

fn channel(topic: &str, schema_name: &'static str) -> ViewChannel {
    ViewChannel {
        topic: topic.to_string(),
        schema_name,
        schema: schema(schema_name),
    }
}

fn to_vec(v: &Value) -> Vec<u8> {
    serde_json::to_vec(v).expect("a JSON value serialises")
}

fn finite(p: &Pose2d) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()
}

/// A JSON Schema naming a Foxglove type (or a claploc JSON message), with
/// the fields this view fills.
pub(crate) fn schema(name: &str) -> Vec<u8> {
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer"}, "nsec": {"type": "integer"}}});
    let vec3 = json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
    let quat = json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"},
        "w": {"type": "number"}}});
    let pose = json!({"type": "object", "properties": {"position": vec3, "orientation": quat}});
    let number = json!({"type": "number"});
    let integer = json!({"type": "integer"});
    let properties = match name {
        "foxglove.PoseInFrame" => json!({
            "timestamp": time, "frame_id": {"type": "string"}, "pose": pose}),
        "foxglove.Log" => json!({
            "timestamp": time, "level": integer, "message": {"type": "string"},
            "name": {"type": "string"}, "file": {"type": "string"}, "line": integer}),
        "claploc.PoseStatus" => json!({
            "timestamp": time, "status": {"type": "string"}, "bits": integer,
            "localized": integer, "odometry_only": integer, "resets": integer,
            "x": number, "y": number, "theta": number,
            "std_x": number, "std_y": number, "std_theta": number}),
        "claploc.Health" => json!({
            "timestamp": time, "service": {"type": "string"}, "cycles": integer,
            "deadline_misses": integer, "worst_cycle_ms": number,
            "recent_worst_cycle_ms": number, "period_ms": number, "drops": integer,
            "rejected": integer, "rss_mb": number}),
        _ => json!({
            "deletions": {"type": "array"},
            "entities": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": time, "frame_locked": {"type": "boolean"},
                "lines": {"type": "array"}, "texts": {"type": "array"},
                "cubes": {"type": "array"}, "spheres": {"type": "array"}}}}}),
    };
    let v = json!({"title": name, "type": "object", "properties": properties});
    to_vec(&v)
}

fn time(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

fn planar_pose(x: f64, y: f64, z: f64, theta: f64) -> Value {
    let (s, c) = (theta / 2.0).sin_cos();
    json!({"position": {"x": x, "y": y, "z": z},
           "orientation": {"x": 0.0, "y": 0.0, "z": s, "w": c}})
}

/// `foxglove.PoseInFrame` of a field-frame pose at `ns`; `None` for a
/// pose that is not finite (JSON has no NaN).
pub(crate) fn pose_in_frame(p: &Pose2d, ns: u64) -> Option<Vec<u8>> {
    if !finite(p) {
        return None;
    }
    let v = json!({"timestamp": time(ns), "frame_id": FRAME,
                   "pose": planar_pose(p.x, p.y, 0.0, p.theta)});
    Some(to_vec(&v))
}

fn label_color(l: Label) -> Value {
    let (r, g, b) = match l {
        Label::L => (0.12, 0.47, 0.71),
        Label::T => (0.84, 0.15, 0.16),
        Label::X => (1.0, 0.5, 0.05),
        Label::G => (0.58, 0.4, 0.74),
    };
    json!({"r": r, "g": g, "b": b, "a": 1.0})
}

/// One scene entity `id` at `ns` in the field frame, with the primitives
/// of `parts` (`{"lines": [...], ...}`) and empty lists for the rest.
fn entity(id: &str, ns: u64, parts: Value) -> Value {
    let mut e = json!({
        "timestamp": time(ns),
        "frame_id": FRAME,
        "id": id,
        "lifetime": time(0),
        "frame_locked": true,
        "metadata": [],
        "arrows": [], "cubes": [], "spheres": [], "cylinders": [],
        "lines": [], "triangles": [], "texts": [], "models": [],
    });
    if let Value::Object(parts) = parts {
        for (k, v) in parts {
            e[k] = v;
        }
    }
    e
}

fn scene(entity: Value) -> Value {
    json!({"deletions": [], "entities": [entity]})
}

fn line(kind: u8, points: &[(f64, f64)], z: f64, thickness: f64, color: &Value) -> Value {
    json!({
        "type": kind, // 0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST
        "pose": planar_pose(0.0, 0.0, 0.0, 0.0),
        "thickness": thickness,
        "scale_invariant": false,
        "points": points.iter().map(|(x, y)| json!({"x": x, "y": y, "z": z})).collect::<Vec<_>>(),
        "color": color,
        "colors": [],
        "indices": [],
    })
}

/// `foxglove.SceneUpdate` of the field at `ns`: a green ground, the lines
/// (white, 5 cm), and each landmark of the map as its label.
pub(crate) fn field_scene(field: &FieldDimensions, ns: u64) -> Vec<u8> {
    let white = json!({"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0});
    let lines: Vec<Value> = field
        .line_paths()
        .iter()
        .map(|path| line(0, path, 0.0, 0.05, &white))
        .collect();
    let texts: Vec<Value> = field
        .landmark_map()
        .landmarks
        .iter()
        .map(|l| {
            json!({
                "pose": planar_pose(l.x, l.y, 0.15, 0.0),
                "billboard": true,
                "font_size": 0.3,
                "scale_invariant": false,
                "color": label_color(l.label),
                "text": l.label.name(),
            })
        })
        .collect();
    let ground = json!({
        "pose": planar_pose(0.0, 0.0, -0.01, 0.0),
        "size": {"x": field.length + 2.0 * field.border,
                 "y": field.width + 2.0 * field.border, "z": 0.01},
        "color": {"r": 0.2, "g": 0.55, "b": 0.25, "a": 1.0},
    });
    to_vec(&scene(entity(
        "field",
        ns,
        json!({"cubes": [ground], "lines": lines, "texts": texts}),
    )))
}

/// The status bits as words (`localized,reset`), `none` for no bit.
fn status_words(status: u32) -> String {
    let w: Vec<&str> = pose_status::names(status).collect();
    if w.is_empty() {
        "none".to_string()
    } else {
        w.join(",")
    }
}

/// The standard deviations of a row-major 3x3 covariance's diagonal (NaN
/// for a negative or non-finite variance).
fn std_devs(cov: &[f64; 9]) -> [f64; 3] {
    [cov[0], cov[4], cov[8]].map(|v| if v >= 0.0 { v.sqrt() } else { f64::NAN })
}

/// A JSON number, or null for NaN and infinities.
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn status_json(m: &FusedPose, ns: u64) -> Value {
    let [sx, sy, st] = std_devs(&m.cov);
    let bit = |b: u32| u32::from(m.status & b != 0);
    json!({
        "timestamp": time(ns),
        "status": status_words(m.status),
        "bits": m.status,
        "localized": bit(pose_status::LOCALIZED),
        "odometry_only": bit(pose_status::ODOMETRY_ONLY),
        "resets": m.resets,
        "x": num(m.pose.x), "y": num(m.pose.y), "theta": num(m.pose.theta),
        "std_x": num(sx), "std_y": num(sy), "std_theta": num(st),
    })
}

/// The colour of a status: green localized, yellow on odometry alone,
/// orange for undecided candidates, red when fallen, grey when not
/// localized.
fn status_color(status: u32) -> Value {
    let (r, g, b) = if status & pose_status::FALLEN != 0 {
        (0.9, 0.1, 0.1)
    } else if status & pose_status::CANDIDATES != 0 {
        (1.0, 0.55, 0.0)
    } else if status & pose_status::ODOMETRY_ONLY != 0 {
        (1.0, 0.9, 0.1)
    } else if status & pose_status::LOCALIZED != 0 {
        (0.2, 0.9, 1.0)
    } else {
        (0.6, 0.6, 0.6)
    };
    json!({"r": r, "g": g, "b": b, "a": 1.0})
}

/// The 95 % ellipse of the position covariance around `(x, y)`, as a
/// closed line strip; `None` for a covariance that is not finite.
fn ellipse(x: f64, y: f64, cov: &[f64; 9]) -> Option<Vec<(f64, f64)>> {
    let (a, b, d) = (cov[0], cov[1], cov[4]);
    if !(a.is_finite() && b.is_finite() && d.is_finite()) {
        return None;
    }
    let mean = 0.5 * (a + d);
    let r = (0.25 * (a - d).powi(2) + b * b).sqrt();
    let (l1, l2) = ((mean + r).max(0.0), (mean - r).max(0.0));
    let angle = 0.5 * (2.0 * b).atan2(a - d);
    let (s, c) = angle.sin_cos();
    let (r1, r2) = (ELLIPSE_SIGMAS * l1.sqrt(), ELLIPSE_SIGMAS * l2.sqrt());
    Some(
        (0..=ELLIPSE_POINTS)
            .map(|i| {
                let t = std::f64::consts::TAU * i as f64 / ELLIPSE_POINTS as f64;
                let (u, v) = (r1 * t.cos(), r2 * t.sin());
                (x + c * u - s * v, y + s * u + c * v)
            })
            .collect(),
    )
}

fn uncertainty_scene(m: &FusedPose, ns: u64) -> Value {
    let p = m.pose;
    let color = status_color(m.status);
    let mut lines = Vec::new();
    if let Some(e) = ellipse(p.x, p.y, &m.cov) {
        lines.push(line(0, &e, 0.02, 0.03, &color));
    }
    let st = std_devs(&m.cov)[2];
    if st.is_finite() {
        // the heading's +-2 sigma: two rays of 0.6 m
        let ray = |a: f64| (p.x + 0.6 * a.cos(), p.y + 0.6 * a.sin());
        let spread = (2.0 * st).min(std::f64::consts::PI);
        let pts = [
            (p.x, p.y),
            ray(p.theta - spread),
            (p.x, p.y),
            ray(p.theta + spread),
        ];
        lines.push(line(2, &pts, 0.02, 0.02, &color));
    }
    let text = json!({
        "pose": planar_pose(p.x, p.y, 0.6, 0.0),
        "billboard": true, "font_size": 0.25, "scale_invariant": false,
        "color": color,
        "text": status_words(m.status),
    });
    scene(entity(
        "pose_uncertainty",
        ns,
        json!({"lines": lines, "texts": [text]}),
    ))
}

/// `foxglove.Log` at `ns`: `level` 1 debug, 2 info, 3 warning, 4 error.
fn log(ns: u64, level: u8, name: &str, message: &str) -> Vec<u8> {
    to_vec(&json!({
        "timestamp": time(ns), "level": level, "message": message,
        "name": name, "file": "", "line": 0,
    }))
}

fn reset_text(m: &ResetRequest) -> String {
    let kind = reset_kind::name(m.kind).unwrap_or("unknown kind");
    let mut t = format!("reset request: {kind}");
    if m.kind == reset_kind::SET_POSE {
        let poses: Vec<String> = m
            .poses()
            .iter()
            .map(|p| format!("({:.2}, {:.2}, {:.1} deg)", p.x, p.y, p.theta.to_degrees()))
            .collect();
        t += &format!(" to {}", poses.join(" or "));
    }
    t
}

fn health_json(h: &Health) -> Value {
    let ms = |ns: u64| ns as f64 * 1e-6;
    json!({
        "timestamp": time(h.header.stamp_ns),
        "service": h.service_name(),
        "cycles": h.cycles,
        "deadline_misses": h.deadline_misses,
        "worst_cycle_ms": ms(h.worst_cycle_ns),
        "recent_worst_cycle_ms": ms(h.recent_worst_cycle_ns),
        "period_ms": ms(h.period_ns),
        "drops": h.drops,
        "rejected": h.rejected.iter().fold(0u64, |a, r| a.saturating_add(*r)),
        "rss_mb": h.rss_bytes as f64 / (1024.0 * 1024.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::{Landmark, MAX_LANDMARKS};

    fn json_of(b: &[u8]) -> Value {
        serde_json::from_slice(b).unwrap()
    }

    fn field() -> FieldDimensions {
        rt_config::Config::default().field_dimensions().unwrap()
    }

    fn fused(stamp: u64, x: f64, y: f64, theta: f64) -> FusedPose {
        let mut m = FusedPose::default();
        m.header.stamp_ns = stamp;
        m.pose = Pose2d { x, y, theta };
        m.cov = [0.04, 0.0, 0.0, 0.0, 0.01, 0.0, 0.0, 0.0, 0.0025];
        m.status = pose_status::LOCALIZED;
        m
    }

    fn collect(view: &mut View, input: Input<'_>, ns: u64) -> Vec<(String, Value)> {
        let mut out = Vec::new();
        let topics: Vec<String> = view.channels().iter().map(|c| c.topic.clone()).collect();
        view.on(input, ns, &mut |id, b| {
            out.push((topics[id].clone(), json_of(&b)))
        });
        out
    }

    #[test]
    fn channels_follow_the_sources() {
        let all = View::new(&field(), Sources::ALL);
        let topics: Vec<&str> = all.channels().iter().map(|c| c.topic.as_str()).collect();
        assert_eq!(topics[0], FIELD_TOPIC);
        for t in [
            POSE_TOPIC,
            TRUTH_TOPIC,
            UNCERTAINTY_TOPIC,
            STATUS_TOPIC,
            DETECTIONS_TOPIC,
            LOG_TOPIC,
        ] {
            assert!(topics.contains(&t), "{t}");
        }
        assert!(topics.contains(&"/foxglove/health/fusion"));
        assert!(topics.iter().all(|t| t.starts_with(VIEW_PREFIX)));
        let truth_only = View::new(
            &field(),
            Sources::of_services(["claploc/truth", "claploc/imu"]),
        );
        let t: Vec<&str> = truth_only
            .channels()
            .iter()
            .map(|c| c.topic.as_str())
            .collect();
        assert_eq!(t, [FIELD_TOPIC, TRUTH_TOPIC]);
    }

    #[test]
    fn a_pose_gives_pose_status_and_ellipse_at_their_rates() {
        let mut v = View::new(&field(), Sources::ALL);
        let mut topics = Vec::new();
        // 1 s of poses at 500 Hz
        for k in 0..500u64 {
            let ns = 1_000_000_000 + k * 2_000_000;
            for (t, _) in collect(&mut v, Input::Pose(&fused(ns, 1.0, 2.0, 0.5)), ns) {
                topics.push(t);
            }
        }
        let n = |t: &str| topics.iter().filter(|x| *x == t).count();
        assert_eq!(n(POSE_TOPIC), 50);
        assert_eq!(n(STATUS_TOPIC), 10);
        assert_eq!(n(UNCERTAINTY_TOPIC), 10);
        let out = collect(
            &mut v,
            Input::Pose(&fused(3_000_000_000, 1.0, 2.0, 0.5)),
            3_000_000_000,
        );
        let status = &out.iter().find(|(t, _)| t == STATUS_TOPIC).unwrap().1;
        assert_eq!(status["status"], "localized");
        assert!((status["std_x"].as_f64().unwrap() - 0.2).abs() < 1e-12);
        let scene = &out.iter().find(|(t, _)| t == UNCERTAINTY_TOPIC).unwrap().1;
        let pts = scene["entities"][0]["lines"][0]["points"]
            .as_array()
            .unwrap();
        // the ellipse's x half-axis: 2.45 sigma of 0.2 m around x = 1
        let max_x = pts
            .iter()
            .map(|p| p["x"].as_f64().unwrap())
            .fold(f64::MIN, f64::max);
        assert!(
            (max_x - (1.0 + ELLIPSE_SIGMAS * 0.2)).abs() < 1e-9,
            "{max_x}"
        );
        assert_eq!(scene["entities"][0]["texts"][0]["text"], "localized");
    }

    #[test]
    fn detections_sit_under_the_pose_of_their_frame() {
        let f = field();
        let mut v = View::new(&f, Sources::ALL);
        // no pose yet: nothing
        let mut frame = LandmarkFrame::default();
        let target = f
            .landmark_map()
            .landmarks
            .iter()
            .find(|l| l.label == Label::X)
            .copied()
            .unwrap();
        // the robot at (tx - 1, ty) facing +x sees the X one metre ahead,
        // and a false T two metres to its left
        frame.push(Landmark {
            label: Label::X as u8,
            confidence: 1.0,
            x: 1.0,
            y: 0.0,
            ..Default::default()
        });
        frame.push(Landmark {
            label: Label::T as u8,
            confidence: 1.0,
            x: 0.0,
            y: 2.0,
            ..Default::default()
        });
        frame.header.stamp_ns = 5_000;
        assert!(collect(&mut v, Input::Landmarks(&frame), 6_000).is_empty());
        let _ = collect(
            &mut v,
            Input::Pose(&fused(4_000, target.x - 1.0, target.y, 0.0)),
            4_000,
        );
        // a later pose far away must not be used for the frame
        let _ = collect(&mut v, Input::Pose(&fused(9_000, 0.0, 0.0, 2.0)), 9_000);
        let out = collect(&mut v, Input::Landmarks(&frame), 9_500);
        assert_eq!(out.len(), 1);
        let e = &out[0].1["entities"][0];
        assert_eq!(out[0].0, DETECTIONS_TOPIC);
        let s = e["spheres"].as_array().unwrap();
        assert_eq!(s.len(), 2);
        let x = s[0]["pose"]["position"]["x"].as_f64().unwrap();
        assert!((x - target.x).abs() < 1e-9);
        assert_eq!(s[0]["color"]["a"], 1.0, "the X matches the map");
        assert_eq!(s[1]["color"]["a"], 0.4, "the false T does not");
        assert_eq!(e["texts"][0]["text"], "T?");
        // a full frame of garbage never panics
        let mut bad = LandmarkFrame {
            count: u32::MAX,
            ..Default::default()
        };
        for l in &mut bad.landmarks[..MAX_LANDMARKS] {
            *l = Landmark {
                label: 200,
                x: f64::NAN,
                y: 1e308,
                ..Default::default()
            };
        }
        let out = collect(&mut v, Input::Landmarks(&bad), 10_000);
        assert_eq!(
            out[0].1["entities"][0]["spheres"].as_array().unwrap().len(),
            0
        );
    }

    #[test]
    fn resets_and_health_are_logged_and_plotted() {
        let mut v = View::new(&field(), Sources::ALL);
        let r = ResetRequest::candidates(
            &[
                Pose2d {
                    x: -3.0,
                    y: 2.0,
                    theta: 0.0,
                },
                Pose2d {
                    x: -3.0,
                    y: -2.0,
                    theta: 0.0,
                },
            ],
            [0.0; 3],
        );
        let out = collect(&mut v, Input::Reset(&r), 7);
        assert_eq!(out[0].0, LOG_TOPIC);
        let m = out[0].1["message"].as_str().unwrap();
        assert!(m.contains("set_pose") && m.contains(" or "), "{m}");
        let mut p = fused(1, 0.0, 0.0, 0.0);
        let _ = collect(&mut v, Input::Pose(&p), 1);
        p.resets = 1;
        let out = collect(&mut v, Input::Pose(&p), 2);
        assert!(
            out.iter()
                .any(|(t, j)| t == LOG_TOPIC && j["message"].as_str().unwrap().contains("reset 1"))
        );
        let mut h = Health::default();
        h.set_service("clap-local");
        h.rejected[0] = 2;
        h.rejected[3] = 3;
        h.worst_cycle_ns = 1_500_000;
        let out = collect(&mut v, Input::Health(&h), 3);
        assert_eq!(out[0].0, "/foxglove/health/clap-local");
        assert_eq!(out[0].1["rejected"], 5);
        assert_eq!(out[0].1["worst_cycle_ms"], 1.5);
        h.set_service("intruder");
        assert!(collect(&mut v, Input::Health(&h), 4).is_empty());
        assert_eq!(v.other_health(), 1);
    }

    #[test]
    fn a_pose_that_is_not_finite_writes_no_number_json_cannot_hold() {
        let mut v = View::new(&field(), Sources::ALL);
        let mut p = fused(1, f64::NAN, 0.0, 0.0);
        p.cov[0] = f64::INFINITY;
        let out = collect(&mut v, Input::Pose(&p), 1);
        let topics: Vec<&str> = out.iter().map(|(t, _)| t.as_str()).collect();
        assert_eq!(topics, [STATUS_TOPIC]);
        assert!(out[0].1["x"].is_null() && out[0].1["std_x"].is_null());
    }
}
