//! JSON helpers: the schemas, times, poses and scene primitives of the view.

use super::FRAME;
use serde_json::{Value, json};
use shared_types::{Label, Pose2d};

pub(super) fn to_vec(v: &Value) -> Vec<u8> {
    serde_json::to_vec(v).expect("a JSON value serialises")
}

pub(super) fn finite(p: &Pose2d) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()
}

/// A JSON Schema naming a Foxglove type (or a claploc JSON message), with
/// the fields this view fills (any other name: a `foxglove.SceneUpdate`).
pub fn schema(name: &str) -> Vec<u8> {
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
            "rejected": integer, "rss_mb": number, "cpu_s": number, "cpu_percent": number,
            "latency_count": integer, "latency_p50_ms": number, "latency_p90_ms": number,
            "latency_p99_ms": number, "latency_max_ms": number}),
        "claploc.Calibration" => json!({
            "timestamp": time, "status": {"type": "string"}, "bits": integer,
            "range_scale": number, "bearing_offset_deg": number, "latency_ms": number,
            "range_scale_std": number, "bearing_offset_std_deg": number,
            "latency_std_ms": number, "estimate_range_scale": number,
            "estimate_bearing_offset_deg": number, "estimate_latency_ms": number,
            "tilt_per_m": number, "tilt_std_per_m": number, "estimate_tilt_per_m": number,
            "sigma_factor": number, "frames_used": integer}),
        "claploc.LocalEstimate" => json!({
            "timestamp": time, "valid": integer, "support": integer, "total": integer,
            "observations": integer, "fitting": integer,
            "x": number, "y": number, "theta": number}),
        "claploc.GlobalEstimate" => json!({
            "timestamp": time, "valid": integer, "chosen": integer, "support_0": integer,
            "support_1": integer, "pooled": integer, "prior_support": integer}),
        "claploc.ViewStats" => json!({
            "read": integer, "topic_drops": integer, "published": integer,
            "channels": integer, "clients": integer, "connections": integer,
            "subscriptions": integer, "bad_client_messages": integer, "refused": integer}),
        "foxglove.PointCloud" => json!({
            "timestamp": time, "frame_id": {"type": "string"}, "pose": pose,
            "point_stride": integer,
            "fields": {"type": "array", "items": {"type": "object", "properties": {
                "name": {"type": "string"}, "offset": integer, "type": integer}}},
            "data": {"type": "string", "contentEncoding": "base64"}}),
        _ => json!({
            "deletions": {"type": "array"},
            "entities": {"type": "array", "items": {"type": "object", "properties": {
                "timestamp": time, "frame_id": {"type": "string"}, "id": {"type": "string"},
                "lifetime": time, "frame_locked": {"type": "boolean"},
                "lines": {"type": "array"}, "texts": {"type": "array"},
                "arrows": {"type": "array"},
                "cubes": {"type": "array"}, "spheres": {"type": "array"}}}}}),
    };
    let v = json!({"title": name, "type": "object", "properties": properties});
    to_vec(&v)
}

pub(super) fn time(ns: u64) -> Value {
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

pub(super) fn planar_pose(x: f64, y: f64, z: f64, theta: f64) -> Value {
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

pub(super) fn label_color(l: Label) -> Value {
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
pub(super) fn entity(id: &str, ns: u64, parts: Value) -> Value {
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

pub(super) fn scene(entity: Value) -> Value {
    json!({"deletions": [], "entities": [entity]})
}

pub(super) fn line(
    kind: u8,
    points: &[(f64, f64)],
    z: f64,
    thickness: f64,
    color: &Value,
) -> Value {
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

/// A JSON number, or null for NaN and infinities.
pub(super) fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// Standard base64 (RFC 4648, with padding): how JSON carries a bytes field.
pub(super) fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                out.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// `foxglove.PointCloud` in the field frame at `ns` of `points`, each the
/// float32 values of `fields` in order (little-endian, packed).
pub(super) fn point_cloud<const N: usize>(
    fields: &[&str; N],
    points: impl Iterator<Item = [f32; N]>,
    ns: u64,
) -> Value {
    let mut data = Vec::new();
    for p in points {
        for v in p {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    let fields: Vec<Value> = fields
        .iter()
        .enumerate()
        // type 7: FLOAT32
        .map(|(i, f)| json!({"name": f, "offset": 4 * i, "type": 7}))
        .collect();
    json!({
        "timestamp": time(ns),
        "frame_id": FRAME,
        "pose": planar_pose(0.0, 0.0, 0.0, 0.0),
        "point_stride": 4 * N,
        "fields": fields,
        "data": base64(&data),
    })
}
