//! The Foxglove view of a trace: channels in Foxglove's own message types,
//! JSON encoded, so a trace opened in Foxglove shows the field and the
//! poses in its 3D panel at once. Derived from the trace when it is
//! written, skipped when it is read: the trace's own channels stay the
//! record.
//!
//! - `/foxglove/field` (`foxglove.SceneUpdate`), once at the first message:
//!   the field's lines and its map's landmarks with their labels, in the
//!   frame `field`;
//! - `/foxglove/pose` and `/foxglove/truth` (`foxglove.PoseInFrame`): the
//!   fused pose (`claploc/pose`) and the true pose (`claploc/truth`), at
//!   most [`VIEW_HZ`] a second each.

use rt_config::FieldDimensions;
use serde_json::{Value, json};
use shared_types::{Label, Pose2d};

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
/// The coordinate frame of everything in the view: the field frame.
pub const FRAME: &str = "field";
/// Most poses a second per view channel.
pub const VIEW_HZ: u64 = 50;

/// A JSON Schema naming a Foxglove type, with the fields this view fills.
pub(crate) fn schema(name: &str) -> Vec<u8> {
    let time = json!({"type": "object", "properties": {
        "sec": {"type": "integer"}, "nsec": {"type": "integer"}}});
    let vec3 = json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}});
    let quat = json!({"type": "object", "properties": {
        "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"},
        "w": {"type": "number"}}});
    let pose = json!({"type": "object", "properties": {"position": vec3, "orientation": quat}});
    let properties = match name {
        "foxglove.PoseInFrame" => json!({
            "timestamp": time, "frame_id": {"type": "string"}, "pose": pose}),
        _ => json!({
            "deletions": {"type": "array"},
            "entities": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": time, "frame_locked": {"type": "boolean"},
                "lines": {"type": "array"}, "texts": {"type": "array"},
                "cubes": {"type": "array"}}}}}),
    };
    let v = json!({"title": name, "type": "object", "properties": properties});
    serde_json::to_vec(&v).expect("a JSON value serialises")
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
    if !(p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()) {
        return None;
    }
    let v = json!({"timestamp": time(ns), "frame_id": FRAME,
                   "pose": planar_pose(p.x, p.y, 0.0, p.theta)});
    Some(serde_json::to_vec(&v).expect("a JSON value serialises"))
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

/// `foxglove.SceneUpdate` of the field at `ns`: a green ground, the lines
/// (white, 5 cm), and each landmark of the map as its label.
pub(crate) fn field_scene(field: &FieldDimensions, ns: u64) -> Vec<u8> {
    let identity = planar_pose(0.0, 0.0, 0.0, 0.0);
    let lines: Vec<Value> = field
        .line_paths()
        .iter()
        .map(|path| {
            json!({
                "type": 0, // LINE_STRIP
                "pose": identity,
                "thickness": 0.05,
                "scale_invariant": false,
                "points": path.iter().map(|(x, y)| json!({"x": x, "y": y, "z": 0.0})).collect::<Vec<_>>(),
                "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
                "colors": [],
                "indices": [],
            })
        })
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
    let v = json!({
        "deletions": [],
        "entities": [{
            "timestamp": time(ns),
            "frame_id": FRAME,
            "id": "field",
            "lifetime": time(0),
            "frame_locked": true,
            "metadata": [],
            "arrows": [], "cubes": [ground], "spheres": [], "cylinders": [],
            "lines": lines, "triangles": [], "texts": texts, "models": [],
        }],
    });
    serde_json::to_vec(&v).expect("a JSON value serialises")
}
