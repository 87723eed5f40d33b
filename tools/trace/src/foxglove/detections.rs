//! The landmark frame's detections, placed under the fused pose of the
//! frame's time.

use super::json::{entity, label_color, planar_pose, scene, to_vec};
use super::{MATCH_RADIUS, POSE_HISTORY, View};
use serde_json::json;
use shared_types::{Label, LandmarkFrame, Pose2d};

impl View {
    /// The newest fused pose stamped at or before `stamp_ns`; the oldest
    /// kept when all are later; `None` before the first pose.
    pub(super) fn pose_at(&self, stamp_ns: u64) -> Option<Pose2d> {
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

    pub(super) fn detections(&self, m: &LandmarkFrame, pose: &Pose2d, ns: u64) -> Vec<u8> {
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
