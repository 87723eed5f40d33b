use super::*;

fn count(map: &LandmarkMap, label: Label) -> usize {
    map.of_label(label).count()
}

/// Adult size: 14 x 9, goal area 1 x 4, penalty area 3 x 6, penalty mark
/// 2.1 from the goal line, centre circle 3, goal 2.6 wide.
const ADULT_SIZE_MAP: [(Label, f64, f64); 31] = [
    // field corners
    (Label::L, 7.0, 4.5),
    (Label::L, 7.0, -4.5),
    (Label::L, -7.0, 4.5),
    (Label::L, -7.0, -4.5),
    // goal-area corners away from the goal line
    (Label::L, 6.0, 2.0),
    (Label::L, 6.0, -2.0),
    (Label::L, -6.0, 2.0),
    (Label::L, -6.0, -2.0),
    // penalty-area corners away from the goal line
    (Label::L, 4.0, 3.0),
    (Label::L, 4.0, -3.0),
    (Label::L, -4.0, 3.0),
    (Label::L, -4.0, -3.0),
    // goal-area lines meeting the goal lines
    (Label::T, 7.0, 2.0),
    (Label::T, 7.0, -2.0),
    (Label::T, -7.0, 2.0),
    (Label::T, -7.0, -2.0),
    // penalty-area lines meeting the goal lines
    (Label::T, 7.0, 3.0),
    (Label::T, 7.0, -3.0),
    (Label::T, -7.0, 3.0),
    (Label::T, -7.0, -3.0),
    // halfway line meeting the touchlines
    (Label::T, 0.0, 4.5),
    (Label::T, 0.0, -4.5),
    // centre mark, penalty marks
    (Label::X, 0.0, 0.0),
    (Label::X, 4.9, 0.0),
    (Label::X, -4.9, 0.0),
    // halfway line crossing the centre circle
    (Label::X, 0.0, 1.5),
    (Label::X, 0.0, -1.5),
    // goal posts
    (Label::G, 7.0, 1.3),
    (Label::G, 7.0, -1.3),
    (Label::G, -7.0, 1.3),
    (Label::G, -7.0, -1.3),
];

/// Kid size: 9 x 6, goal area 1 x 3, penalty area 2 x 5, penalty mark 1.5,
/// centre circle 1.5, goal 2.6 wide.
const KID_SIZE_MAP: [(Label, f64, f64); 31] = [
    // field corners
    (Label::L, 4.5, 3.0),
    (Label::L, 4.5, -3.0),
    (Label::L, -4.5, 3.0),
    (Label::L, -4.5, -3.0),
    // goal-area corners away from the goal line
    (Label::L, 3.5, 1.5),
    (Label::L, 3.5, -1.5),
    (Label::L, -3.5, 1.5),
    (Label::L, -3.5, -1.5),
    // penalty-area corners away from the goal line
    (Label::L, 2.5, 2.5),
    (Label::L, 2.5, -2.5),
    (Label::L, -2.5, 2.5),
    (Label::L, -2.5, -2.5),
    // goal-area lines meeting the goal lines
    (Label::T, 4.5, 1.5),
    (Label::T, 4.5, -1.5),
    (Label::T, -4.5, 1.5),
    (Label::T, -4.5, -1.5),
    // penalty-area lines meeting the goal lines
    (Label::T, 4.5, 2.5),
    (Label::T, 4.5, -2.5),
    (Label::T, -4.5, 2.5),
    (Label::T, -4.5, -2.5),
    // halfway line meeting the touchlines
    (Label::T, 0.0, 3.0),
    (Label::T, 0.0, -3.0),
    // centre mark, penalty marks
    (Label::X, 0.0, 0.0),
    (Label::X, 3.0, 0.0),
    (Label::X, -3.0, 0.0),
    // halfway line crossing the centre circle
    (Label::X, 0.0, 0.75),
    (Label::X, 0.0, -0.75),
    // goal posts
    (Label::G, 4.5, 1.3),
    (Label::G, 4.5, -1.3),
    (Label::G, -4.5, 1.3),
    (Label::G, -4.5, -1.3),
];

/// SPL: 9 x 6, goal area 0.6 x 2.2, penalty area 1.65 x 4, penalty mark 1.3,
/// centre circle 1.5, goal 1.6 wide (posts at y = +-0.8).
const SPL_MAP: [(Label, f64, f64); 31] = [
    // field corners
    (Label::L, 4.5, 3.0),
    (Label::L, 4.5, -3.0),
    (Label::L, -4.5, 3.0),
    (Label::L, -4.5, -3.0),
    // goal-area corners away from the goal line
    (Label::L, 3.9, 1.1),
    (Label::L, 3.9, -1.1),
    (Label::L, -3.9, 1.1),
    (Label::L, -3.9, -1.1),
    // penalty-area corners away from the goal line
    (Label::L, 2.85, 2.0),
    (Label::L, 2.85, -2.0),
    (Label::L, -2.85, 2.0),
    (Label::L, -2.85, -2.0),
    // goal-area lines meeting the goal lines
    (Label::T, 4.5, 1.1),
    (Label::T, 4.5, -1.1),
    (Label::T, -4.5, 1.1),
    (Label::T, -4.5, -1.1),
    // penalty-area lines meeting the goal lines
    (Label::T, 4.5, 2.0),
    (Label::T, 4.5, -2.0),
    (Label::T, -4.5, 2.0),
    (Label::T, -4.5, -2.0),
    // halfway line meeting the touchlines
    (Label::T, 0.0, 3.0),
    (Label::T, 0.0, -3.0),
    // centre mark, penalty marks
    (Label::X, 0.0, 0.0),
    (Label::X, 3.2, 0.0),
    (Label::X, -3.2, 0.0),
    // halfway line crossing the centre circle
    (Label::X, 0.0, 0.75),
    (Label::X, 0.0, -0.75),
    // goal posts
    (Label::G, 4.5, 0.8),
    (Label::G, 4.5, -0.8),
    (Label::G, -4.5, 0.8),
    (Label::G, -4.5, -0.8),
];

/// `(label, x, y)` sorted by label, then x, then y.
fn sorted(mut v: Vec<(Label, f64, f64)>) -> Vec<(Label, f64, f64)> {
    v.sort_by(|a, b| {
        (a.0 as u8)
            .cmp(&(b.0 as u8))
            .then(a.1.total_cmp(&b.1))
            .then(a.2.total_cmp(&b.2))
    });
    v
}

/// The preset's map is exactly `expected` (in any order), with no two
/// landmarks at one place.
fn assert_map(name: &str, expected: &[(Label, f64, f64); 31]) {
    let map = FieldDimensions::preset(name).unwrap().landmark_map();
    let got = sorted(map.landmarks.iter().map(|l| (l.label, l.x, l.y)).collect());
    let want = sorted(expected.to_vec());
    assert_eq!(got.len(), want.len(), "{name}");
    for (g, w) in got.iter().zip(&want) {
        assert!(
            g.0 == w.0 && (g.1 - w.1).abs() < 1e-12 && (g.2 - w.2).abs() < 1e-12,
            "{name}: {g:?}, expected {w:?}"
        );
    }
    for (i, a) in map.landmarks.iter().enumerate() {
        for b in &map.landmarks[i + 1..] {
            assert!(
                (a.x - b.x).abs() > 1e-9 || (a.y - b.y).abs() > 1e-9,
                "{name}: {a:?} and {b:?} at one place"
            );
        }
    }
    for (label, n) in [(Label::L, 12), (Label::T, 10), (Label::X, 5), (Label::G, 4)] {
        assert_eq!(count(&map, label), n, "{name}: {label:?}");
    }
}

#[test]
fn adult_size_map_is_pinned() {
    assert_map("adult-size", &ADULT_SIZE_MAP);
}

#[test]
fn kid_size_map_is_pinned() {
    assert_map("kid-size", &KID_SIZE_MAP);
}

#[test]
fn spl_map_is_pinned() {
    assert_map("spl", &SPL_MAP);
}

#[test]
fn every_preset_map_is_point_symmetric() {
    for name in FieldDimensions::PRESET_NAMES {
        let map = FieldDimensions::preset(name).unwrap().landmark_map();
        assert_eq!(map.len(), 31, "{name}");
        for l in &map.landmarks {
            assert!(
                map.landmarks.iter().any(|m| m.label == l.label
                    && (m.x + l.x).abs() < 1e-12
                    && (m.y + l.y).abs() < 1e-12),
                "{name}: mirror of {l:?}"
            );
        }
    }
}

#[test]
fn custom_requires_every_dimension() {
    let mut c = FieldConfig::from_preset("custom");
    c.length = Some(10.0);
    let e = c.resolve("field").unwrap_err().to_string();
    assert!(e.contains("field.width"), "{e}");
    let full = FieldConfig::from_dimensions(&FieldDimensions::KID_SIZE);
    assert_eq!(full.resolve("field").unwrap(), FieldDimensions::KID_SIZE);
}

#[test]
fn inconsistent_dimensions_are_rejected() {
    let mut c = FieldConfig::from_preset("adult-size");
    c.goal_area_width = Some(7.0);
    let e = c.resolve("field").unwrap_err().to_string();
    assert!(e.contains("field.goal_area_width"), "{e}");
    let mut c = FieldConfig::from_preset("adult-size");
    c.width = Some(f64::NAN);
    let e = c.resolve("field").unwrap_err().to_string();
    assert!(e.contains("field.width") && e.contains("finite"), "{e}");
    let c = FieldConfig::from_preset("mini");
    let e = c.resolve("field").unwrap_err().to_string();
    assert!(e.contains("unknown preset"), "{e}");
}
