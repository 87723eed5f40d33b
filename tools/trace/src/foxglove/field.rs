//! The field as a scene: its lines and its map's landmarks.

use super::json::{entity, label_color, line, planar_pose, scene, to_vec};
use rt_config::FieldDimensions;
use serde_json::{Value, json};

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
