//! Field dimensions (presets and custom) and the landmark map derived from them.

use crate::error::{ConfigError, Validator};
use serde::{Deserialize, Serialize};
use shared_types::Label;

/// Dimensions of a soccer field, m. Field frame: origin at the centre mark,
/// +x towards the opponent goal, +y left.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldDimensions {
    /// Touchline length (goal line to goal line), m.
    pub length: f64,
    /// Goal line length (touchline to touchline), m.
    pub width: f64,
    /// Goal area depth from the goal line, m.
    pub goal_area_length: f64,
    /// Goal area width along the goal line, m.
    pub goal_area_width: f64,
    /// Penalty area depth from the goal line, m.
    pub penalty_area_length: f64,
    /// Penalty area width along the goal line, m.
    pub penalty_area_width: f64,
    /// Penalty mark distance from the goal line, m.
    pub penalty_mark_distance: f64,
    /// Centre circle diameter, m.
    pub centre_circle_diameter: f64,
    /// Distance between the goal posts (centre to centre), m.
    pub goal_width: f64,
    /// Border strip outside the lines, m.
    pub border: f64,
}

impl FieldDimensions {
    /// RoboCup Humanoid League adult-size field.
    pub const ADULT_SIZE: FieldDimensions = FieldDimensions {
        length: 14.0,
        width: 9.0,
        goal_area_length: 1.0,
        goal_area_width: 4.0,
        penalty_area_length: 3.0,
        penalty_area_width: 6.0,
        penalty_mark_distance: 2.1,
        centre_circle_diameter: 3.0,
        goal_width: 2.6,
        border: 1.0,
    };

    /// RoboCup Humanoid League kid-size field.
    pub const KID_SIZE: FieldDimensions = FieldDimensions {
        length: 9.0,
        width: 6.0,
        goal_area_length: 1.0,
        goal_area_width: 3.0,
        penalty_area_length: 2.0,
        penalty_area_width: 5.0,
        penalty_mark_distance: 1.5,
        centre_circle_diameter: 1.5,
        goal_width: 2.6,
        border: 1.0,
    };

    /// RoboCup Standard Platform League field.
    pub const SPL: FieldDimensions = FieldDimensions {
        length: 9.0,
        width: 6.0,
        goal_area_length: 0.6,
        goal_area_width: 2.2,
        penalty_area_length: 1.65,
        penalty_area_width: 4.0,
        penalty_mark_distance: 1.3,
        centre_circle_diameter: 1.5,
        goal_width: 1.6,
        border: 0.7,
    };

    /// Names of the presets, for help texts and errors.
    pub const PRESET_NAMES: [&'static str; 3] = ["adult-size", "kid-size", "spl"];

    /// A preset by name.
    pub fn preset(name: &str) -> Option<FieldDimensions> {
        match name {
            "adult-size" => Some(Self::ADULT_SIZE),
            "kid-size" => Some(Self::KID_SIZE),
            "spl" => Some(Self::SPL),
            _ => None,
        }
    }

    /// Every dimension with its key (in the config and in a scenario
    /// header), in the order of the struct; `border` last.
    pub fn named(&self) -> [(&'static str, f64); 10] {
        let d = self;
        [
            ("length", d.length),
            ("width", d.width),
            ("goal_area_length", d.goal_area_length),
            ("goal_area_width", d.goal_area_width),
            ("penalty_area_length", d.penalty_area_length),
            ("penalty_area_width", d.penalty_area_width),
            ("penalty_mark_distance", d.penalty_mark_distance),
            ("centre_circle_diameter", d.centre_circle_diameter),
            ("goal_width", d.goal_width),
            ("border", d.border),
        ]
    }

    /// Checks that the dimensions describe a field whose lines do not cross.
    pub fn validate(&self, v: &mut Validator, key: &str) {
        let d = self;
        for (name, value) in d.named() {
            if name == "border" {
                v.non_negative(&format!("{key}.{name}"), value);
            } else {
                v.positive(&format!("{key}.{name}"), value);
            }
        }
        if !v.ok() {
            return;
        }
        v.check(
            d.goal_area_length < d.penalty_area_length,
            &format!("{key}.goal_area_length"),
            "must be less than penalty_area_length",
        );
        v.check(
            d.goal_area_width < d.penalty_area_width,
            &format!("{key}.goal_area_width"),
            "must be less than penalty_area_width",
        );
        v.check(
            d.penalty_area_width < d.width,
            &format!("{key}.penalty_area_width"),
            "must be less than the field width",
        );
        v.check(
            d.penalty_area_length + d.centre_circle_diameter / 2.0 < d.length / 2.0,
            &format!("{key}.penalty_area_length"),
            "penalty area and centre circle overlap",
        );
        v.check(
            d.penalty_mark_distance < d.length / 2.0,
            &format!("{key}.penalty_mark_distance"),
            "must be less than half the field length",
        );
        v.check(
            d.centre_circle_diameter < d.width,
            &format!("{key}.centre_circle_diameter"),
            "must be less than the field width",
        );
        v.check(
            d.goal_width < d.width,
            &format!("{key}.goal_width"),
            "must be less than the field width",
        );
    }

    /// The landmark map of this field (see [`LandmarkMap`]).
    pub fn landmark_map(&self) -> LandmarkMap {
        LandmarkMap::from_dimensions(self)
    }

    /// The field's markings as polylines, field frame (m): the outer
    /// lines, the halfway line, both penalty and goal areas, the goal
    /// mouths on the goal lines, and the centre circle (72 segments).
    pub fn line_paths(&self) -> Vec<Vec<(f64, f64)>> {
        let d = self;
        let (hl, hw) = (d.length / 2.0, d.width / 2.0);
        let rect = |x0: f64, x1: f64, y: f64| vec![(x0, -y), (x1, -y), (x1, y), (x0, y), (x0, -y)];
        let mut v = vec![rect(-hl, hl, hw), vec![(0.0, -hw), (0.0, hw)]];
        for s in [1.0, -1.0] {
            v.push(rect(
                s * hl,
                s * (hl - d.penalty_area_length),
                d.penalty_area_width / 2.0,
            ));
            v.push(rect(
                s * hl,
                s * (hl - d.goal_area_length),
                d.goal_area_width / 2.0,
            ));
            v.push(vec![
                (s * hl, -d.goal_width / 2.0),
                (s * hl, d.goal_width / 2.0),
            ]);
        }
        let r = d.centre_circle_diameter / 2.0;
        v.push(
            (0..=72)
                .map(|i| {
                    let a = f64::from(i) * std::f64::consts::TAU / 72.0;
                    (r * a.cos(), r * a.sin())
                })
                .collect(),
        );
        v
    }
}

/// The `[field]` section: a preset or custom dimensions.
///
/// `preset = "adult-size" | "kid-size" | "spl"` takes the preset; any
/// dimension given beside it overrides the preset's value. `preset =
/// "custom"` requires every dimension.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldConfig {
    /// Preset name or `"custom"`.
    #[serde(default = "default_preset")]
    pub preset: String,
    /// Override of [`FieldDimensions::length`], m.
    pub length: Option<f64>,
    /// Override of [`FieldDimensions::width`], m.
    pub width: Option<f64>,
    /// Override of [`FieldDimensions::goal_area_length`], m.
    pub goal_area_length: Option<f64>,
    /// Override of [`FieldDimensions::goal_area_width`], m.
    pub goal_area_width: Option<f64>,
    /// Override of [`FieldDimensions::penalty_area_length`], m.
    pub penalty_area_length: Option<f64>,
    /// Override of [`FieldDimensions::penalty_area_width`], m.
    pub penalty_area_width: Option<f64>,
    /// Override of [`FieldDimensions::penalty_mark_distance`], m.
    pub penalty_mark_distance: Option<f64>,
    /// Override of [`FieldDimensions::centre_circle_diameter`], m.
    pub centre_circle_diameter: Option<f64>,
    /// Override of [`FieldDimensions::goal_width`], m.
    pub goal_width: Option<f64>,
    /// Override of [`FieldDimensions::border`], m.
    pub border: Option<f64>,
}

fn default_preset() -> String {
    "adult-size".to_string()
}

impl Default for FieldConfig {
    fn default() -> Self {
        Self::from_preset("adult-size")
    }
}

impl FieldConfig {
    /// A config naming a preset, no overrides.
    pub fn from_preset(name: &str) -> Self {
        Self {
            preset: name.to_string(),
            length: None,
            width: None,
            goal_area_length: None,
            goal_area_width: None,
            penalty_area_length: None,
            penalty_area_width: None,
            penalty_mark_distance: None,
            centre_circle_diameter: None,
            goal_width: None,
            border: None,
        }
    }

    /// A custom config with every dimension given.
    pub fn from_dimensions(d: &FieldDimensions) -> Self {
        Self {
            preset: "custom".to_string(),
            length: Some(d.length),
            width: Some(d.width),
            goal_area_length: Some(d.goal_area_length),
            goal_area_width: Some(d.goal_area_width),
            penalty_area_length: Some(d.penalty_area_length),
            penalty_area_width: Some(d.penalty_area_width),
            penalty_mark_distance: Some(d.penalty_mark_distance),
            centre_circle_diameter: Some(d.centre_circle_diameter),
            goal_width: Some(d.goal_width),
            border: Some(d.border),
        }
    }

    /// Resolves preset and overrides into dimensions; `key` prefixes error keys.
    pub fn resolve(&self, key: &str) -> Result<FieldDimensions, ConfigError> {
        let mut v = Validator::new();
        let base = if self.preset == "custom" {
            None
        } else {
            match FieldDimensions::preset(&self.preset) {
                Some(d) => Some(d),
                None => {
                    return Err(ConfigError::key(
                        format!("{key}.preset"),
                        format!(
                            "unknown preset {:?} (expected one of {}, or \"custom\")",
                            self.preset,
                            FieldDimensions::PRESET_NAMES.join(", ")
                        ),
                    ));
                }
            }
        };
        let pick = |name: &str, value: Option<f64>, preset: Option<f64>| match (value, preset) {
            (Some(x), _) => Ok(x),
            (None, Some(p)) => Ok(p),
            (None, None) => Err(ConfigError::key(
                format!("{key}.{name}"),
                "missing (required with preset = \"custom\")",
            )),
        };
        let d = FieldDimensions {
            length: pick("length", self.length, base.map(|b| b.length))?,
            width: pick("width", self.width, base.map(|b| b.width))?,
            goal_area_length: pick(
                "goal_area_length",
                self.goal_area_length,
                base.map(|b| b.goal_area_length),
            )?,
            goal_area_width: pick(
                "goal_area_width",
                self.goal_area_width,
                base.map(|b| b.goal_area_width),
            )?,
            penalty_area_length: pick(
                "penalty_area_length",
                self.penalty_area_length,
                base.map(|b| b.penalty_area_length),
            )?,
            penalty_area_width: pick(
                "penalty_area_width",
                self.penalty_area_width,
                base.map(|b| b.penalty_area_width),
            )?,
            penalty_mark_distance: pick(
                "penalty_mark_distance",
                self.penalty_mark_distance,
                base.map(|b| b.penalty_mark_distance),
            )?,
            centre_circle_diameter: pick(
                "centre_circle_diameter",
                self.centre_circle_diameter,
                base.map(|b| b.centre_circle_diameter),
            )?,
            goal_width: pick("goal_width", self.goal_width, base.map(|b| b.goal_width))?,
            border: pick("border", self.border, base.map(|b| b.border))?,
        };
        d.validate(&mut v, key);
        v.finish()?;
        Ok(d)
    }
}

/// One landmark of the map, field frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapLandmark {
    /// Class.
    pub label: Label,
    /// x, m, field frame.
    pub x: f64,
    /// y, m, field frame.
    pub y: f64,
}

/// The a-priori landmark map of a field.
///
/// * L: 4 field corners, 4 goal-area corners and 4 penalty-area corners (the
///   corners away from the goal line);
/// * T: goal-area and penalty-area lines meeting the goal lines (8), the
///   halfway line meeting the touchlines (2);
/// * X: centre mark, 2 penalty marks, 2 crossings of the halfway line with
///   the centre circle;
/// * G: 4 goal posts.
///
/// 31 landmarks on every preset. The map is symmetric under the point mirror
/// (x, y) -> (-x, -y) with labels kept: the two-fold symmetry CLAP resolves.
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkMap {
    /// The landmarks, in the order listed above.
    pub landmarks: Vec<MapLandmark>,
    /// The dimensions the map was built from.
    pub dimensions: FieldDimensions,
}

impl LandmarkMap {
    /// Builds the map from field dimensions.
    pub fn from_dimensions(d: &FieldDimensions) -> Self {
        let hl = d.length / 2.0;
        let hw = d.width / 2.0;
        let mut v = Vec::with_capacity(31);
        let mut push = |label, x, y| v.push(MapLandmark { label, x, y });
        let signs = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)];
        for (sx, sy) in signs {
            push(Label::L, sx * hl, sy * hw);
        }
        for (sx, sy) in signs {
            push(
                Label::L,
                sx * (hl - d.goal_area_length),
                sy * d.goal_area_width / 2.0,
            );
        }
        for (sx, sy) in signs {
            push(
                Label::L,
                sx * (hl - d.penalty_area_length),
                sy * d.penalty_area_width / 2.0,
            );
        }
        for (sx, sy) in signs {
            push(Label::T, sx * hl, sy * d.goal_area_width / 2.0);
        }
        for (sx, sy) in signs {
            push(Label::T, sx * hl, sy * d.penalty_area_width / 2.0);
        }
        push(Label::T, 0.0, hw);
        push(Label::T, 0.0, -hw);
        push(Label::X, 0.0, 0.0);
        push(Label::X, hl - d.penalty_mark_distance, 0.0);
        push(Label::X, -(hl - d.penalty_mark_distance), 0.0);
        push(Label::X, 0.0, d.centre_circle_diameter / 2.0);
        push(Label::X, 0.0, -d.centre_circle_diameter / 2.0);
        for (sx, sy) in signs {
            push(Label::G, sx * hl, sy * d.goal_width / 2.0);
        }
        Self {
            landmarks: v,
            dimensions: *d,
        }
    }

    /// Number of landmarks.
    pub fn len(&self) -> usize {
        self.landmarks.len()
    }

    /// True when the map has no landmarks.
    pub fn is_empty(&self) -> bool {
        self.landmarks.is_empty()
    }

    /// The landmarks of one class.
    pub fn of_label(&self, label: Label) -> impl Iterator<Item = &MapLandmark> {
        self.landmarks.iter().filter(move |l| l.label == label)
    }

    /// True when (x, y) is inside the field lines plus the border.
    pub fn in_playing_area(&self, x: f64, y: f64) -> bool {
        let d = &self.dimensions;
        x.abs() <= d.length / 2.0 + d.border && y.abs() <= d.width / 2.0 + d.border
    }
}

#[cfg(test)]
mod tests;
