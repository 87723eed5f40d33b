//! CLAP's pair hypotheses of a frame, the local cluster's pile, the
//! verifier's two centroids with their support, and fusion's particles.

use super::json::{entity, line, num, planar_pose, point_cloud, scene, time};
use super::pose::ellipse;
use serde_json::{Value, json};
use shared_types::{GlobalEstimate, Hypotheses, Hypothesis, LocalEstimate, Particles, Pose2d};

/// Height of the hypotheses' points over the field, m.
const HYPOTHESES_Z: f32 = 0.03;
/// Height of the particles' points over the field, m.
const PARTICLES_Z: f32 = 0.06;

fn finite(p: &Pose2d) -> bool {
    p.x.is_finite() && p.y.is_finite() && p.theta.is_finite()
}

/// `foxglove.PointCloud` of weighted poses at height `z`: fields `x`, `y`,
/// `z`, `theta` (rad) and `weight`, float32; poses that are not finite left
/// out.
fn poses_cloud(poses: &[Hypothesis], z: f32, ns: u64) -> Value {
    let points = poses.iter().filter(|h| finite(&h.pose)).map(|h| {
        [
            h.pose.x as f32,
            h.pose.y as f32,
            z,
            h.pose.theta as f32,
            h.weight as f32,
        ]
    });
    point_cloud(&["x", "y", "z", "theta", "weight"], points, ns)
}

/// The frame's pair hypotheses as a point cloud.
pub(super) fn hypotheses_cloud(m: &Hypotheses, ns: u64) -> Value {
    poses_cloud(m.poses(), HYPOTHESES_Z, ns)
}

/// Fusion's particles (its subsample) as a point cloud.
pub(super) fn particles_cloud(m: &Particles, ns: u64) -> Value {
    poses_cloud(m.samples(), PARTICLES_Z, ns)
}

pub(super) fn color(r: f64, g: f64, b: f64, a: f64) -> Value {
    json!({"r": r, "g": g, "b": b, "a": a})
}

pub(super) fn arrow(p: &Pose2d, z: f64, length: f64, color: &Value) -> Value {
    json!({
        "pose": planar_pose(p.x, p.y, z, p.theta),
        "shaft_length": 0.7 * length, "shaft_diameter": 0.04,
        "head_length": 0.3 * length, "head_diameter": 0.1,
        "color": color,
    })
}

pub(super) fn text(p: &Pose2d, z: f64, color: &Value, text: String) -> Value {
    json!({
        "pose": planar_pose(p.x, p.y, z, 0.0),
        "billboard": true, "font_size": 0.2, "scale_invariant": false,
        "color": color, "text": text,
    })
}

/// `foxglove.SceneUpdate` of a local estimate: the pile's pose as a green
/// arrow with its 95 % ellipse and `support/total`, the prior it was
/// centred on as a grey arrow; only the prior and the count when it is no
/// estimate (`valid = 0`).
pub(super) fn local_scene(m: &LocalEstimate, ns: u64) -> Value {
    let green = color(0.1, 0.85, 0.3, 1.0);
    let grey = color(0.7, 0.7, 0.7, 0.8);
    let mut arrows = Vec::new();
    let mut lines = Vec::new();
    let mut texts = Vec::new();
    if finite(&m.prior) {
        arrows.push(arrow(&m.prior, 0.04, 0.4, &grey));
    }
    let at = if m.valid == 1 && finite(&m.pose) {
        arrows.push(arrow(&m.pose, 0.05, 0.6, &green));
        if let Some(e) = ellipse(m.pose.x, m.pose.y, &m.cov) {
            lines.push(line(0, &e, 0.03, 0.02, &green));
        }
        Some(m.pose)
    } else {
        finite(&m.prior).then_some(m.prior)
    };
    if let Some(p) = at {
        let what = if m.valid == 1 { "pile" } else { "no pile" };
        texts.push(text(
            &p,
            0.45,
            &green,
            format!("{what} {}/{}", m.support, m.total),
        ));
    }
    scene(entity(
        "local_estimate",
        ns,
        json!({"arrows": arrows, "lines": lines, "texts": texts}),
    ))
}

/// The local estimate's numbers, to plot.
pub(super) fn local_json(m: &LocalEstimate, ns: u64) -> Value {
    json!({
        "timestamp": time(ns),
        "valid": m.valid,
        "support": m.support,
        "total": m.total,
        "observations": m.observations,
        "fitting": m.fitting,
        "x": num(m.pose.x), "y": num(m.pose.y), "theta": num(m.pose.theta),
    })
}

/// `foxglove.SceneUpdate` of a global estimate: both centroids as arrows
/// with their support, the chosen one bright, the other faint; nothing
/// but the pooled count when it is no answer (`valid = 0`).
pub(super) fn global_scene(m: &GlobalEstimate, ns: u64) -> Value {
    let mut arrows = Vec::new();
    let mut texts = Vec::new();
    if m.valid == 1 {
        for (i, c) in m.centroids.iter().enumerate() {
            if !finite(c) {
                continue;
            }
            let chosen = i as u32 == m.chosen;
            let col = if chosen {
                color(1.0, 0.2, 0.8, 1.0)
            } else {
                color(1.0, 0.2, 0.8, 0.35)
            };
            arrows.push(arrow(c, 0.07, 0.8, &col));
            let mark = if chosen { " (chosen)" } else { "" };
            texts.push(text(
                c,
                0.7,
                &col,
                format!("centroid {i}: {}{mark}", m.support[i]),
            ));
        }
    }
    scene(entity(
        "global_estimate",
        ns,
        json!({"arrows": arrows, "texts": texts}),
    ))
}

/// The global estimate's numbers, to plot.
pub(super) fn global_json(m: &GlobalEstimate, ns: u64) -> Value {
    json!({
        "timestamp": time(ns),
        "valid": m.valid,
        "chosen": m.chosen,
        "support_0": m.support[0],
        "support_1": m.support[1],
        "pooled": m.pooled,
        "prior_support": m.prior_support,
    })
}
