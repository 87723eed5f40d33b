//! The routes of the trajectory kinds, as legs: walks along polylines and turns in place.

use crate::options::{KidnapTarget, TrajectoryKind};
use claploc_geometry::wrap_angle;
use rt_config::FieldDimensions;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Corners turning more than this are a stop and a turn in place; gentler ones are rounded.
pub(crate) const SHARP_CORNER: f64 = 135.0 * PI / 180.0;

/// One leg of a route.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Leg {
    /// Walk along a polyline (corners no sharper than [`SHARP_CORNER`]).
    Walk(Vec<[f64; 2]>),
    /// Turn in place by this signed angle, rad.
    Turn(f64),
}

/// The legs of `laps` laps of a trajectory kind (kidnap: its box part).
pub(crate) fn route(kind: TrajectoryKind, d: &FieldDimensions, laps: u32) -> Vec<Leg> {
    match kind {
        TrajectoryKind::Spin => spin(d, laps),
        // scripted in the timeline
        TrajectoryKind::Game => Vec::new(),
        _ => split_sharp(&repeat(&lap_points(kind, d), laps)),
    }
}

/// The rectangle a kidnapped robot walks after being put down.
pub(crate) fn kidnap_route(target: KidnapTarget, d: &FieldDimensions, laps: u32) -> Vec<Leg> {
    let hl = d.length / 2.0;
    let hw = d.width / 2.0;
    let (x0, x1) = match target {
        KidnapTarget::SameHalf => (0.15 * hl, 0.5 * hl),
        KidnapTarget::OtherHalf => (-0.5 * hl, -0.15 * hl),
    };
    let y = 0.5 * hw;
    split_sharp(&repeat(&rectangle(x0, x1, y), laps))
}

/// A closed rectangle x in [x0, x1], y in [-y, y], counter-clockwise from the
/// middle of its bottom side (so that laps join without a corner).
fn rectangle(x0: f64, x1: f64, y: f64) -> Vec<[f64; 2]> {
    let xm = 0.5 * (x0 + x1);
    vec![[xm, -y], [x1, -y], [x1, y], [x0, y], [x0, -y], [xm, -y]]
}

fn lap_points(kind: TrajectoryKind, d: &FieldDimensions) -> Vec<[f64; 2]> {
    let hl = d.length / 2.0;
    let hw = d.width / 2.0;
    // the paper's mocap square in the right half
    let (xa, xb, ya) = (0.25 * hl, 0.8 * hl, 0.45 * hw);
    match kind {
        // the right penalty area's corners (the paper's simulation)
        TrajectoryKind::Box | TrajectoryKind::Kidnap => {
            rectangle(hl - d.penalty_area_length, hl, d.penalty_area_width / 2.0)
        }
        TrajectoryKind::C => there_and_back(&[[xb, ya], [xa, ya], [xa, -ya], [xb, -ya]]),
        TrajectoryKind::X => vec![
            [xa, 0.0],
            [xa, -ya],
            [xb, ya],
            [xb, -ya],
            [xa, ya],
            [xa, 0.0],
        ],
        TrajectoryKind::Zigzag => {
            let y = 0.3 * hw;
            let dx = (xb - xa) / 3.0;
            there_and_back(&[[xa, -y], [xa + dx, y], [xa + 2.0 * dx, -y], [xb, y]])
        }
        TrajectoryKind::Tour => {
            let (xs, ys) = (0.8 * hl, 0.75 * hw);
            vec![
                [0.0, -ys],
                [xs, -ys],
                [xs, ys],
                [0.2 * hl, ys],
                [0.0, 0.2 * hw],
                [-0.2 * hl, ys],
                [-xs, ys],
                [-xs, -ys],
                [0.0, -ys],
            ]
        }
        TrajectoryKind::Spin | TrajectoryKind::Game => Vec::new(),
    }
}

fn there_and_back(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v = points.to_vec();
    v.extend(points.iter().rev().skip(1));
    v
}

/// `laps` copies of a lap that starts and ends at the same point.
fn repeat(lap: &[[f64; 2]], laps: u32) -> Vec<[f64; 2]> {
    let mut v = lap.to_vec();
    for _ in 1..laps {
        v.extend(lap.iter().skip(1));
    }
    v
}

/// A square in the right half with a full turn in place plus the corner at every corner.
fn spin(d: &FieldDimensions, laps: u32) -> Vec<Leg> {
    let hl = d.length / 2.0;
    let hw = d.width / 2.0;
    let (x0, x1, y) = (0.3 * hl, 0.75 * hl, 0.4 * hw);
    let corners = [[x0, -y], [x1, -y], [x1, y], [x0, y]];
    let mut legs = Vec::new();
    for _ in 0..laps {
        for i in 0..4 {
            legs.push(Leg::Walk(vec![corners[i], corners[(i + 1) % 4]]));
            legs.push(Leg::Turn(FRAC_PI_2 + TAU));
        }
    }
    legs
}

/// Splits a polyline at its sharp corners into walks and turns in place.
fn split_sharp(points: &[[f64; 2]]) -> Vec<Leg> {
    let mut legs = Vec::new();
    let mut current = vec![points[0]];
    let heading = |a: &[f64; 2], b: &[f64; 2]| (b[1] - a[1]).atan2(b[0] - a[0]);
    for i in 1..points.len() {
        current.push(points[i]);
        if i + 1 < points.len() {
            let turn = wrap_angle(
                heading(&points[i], &points[i + 1]) - heading(&points[i - 1], &points[i]),
            );
            if turn.abs() > SHARP_CORNER {
                legs.push(Leg::Walk(std::mem::replace(&mut current, vec![points[i]])));
                legs.push(Leg::Turn(turn));
            }
        }
    }
    if current.len() > 1 {
        legs.push(Leg::Walk(current));
    }
    legs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_is_the_right_penalty_area() {
        let legs = route(TrajectoryKind::Box, &FieldDimensions::ADULT_SIZE, 2);
        assert_eq!(legs.len(), 1, "{legs:?}");
        let Leg::Walk(p) = &legs[0] else {
            panic!("not a walk")
        };
        for c in [[7.0, -3.0], [7.0, 3.0], [4.0, 3.0], [4.0, -3.0]] {
            assert_eq!(p.iter().filter(|q| **q == c).count(), 2, "{c:?}");
        }
    }

    #[test]
    fn reversals_become_turns_in_place() {
        let legs = route(TrajectoryKind::C, &FieldDimensions::ADULT_SIZE, 2);
        let turns: Vec<f64> = legs
            .iter()
            .filter_map(|l| match l {
                Leg::Turn(a) => Some(*a),
                Leg::Walk(_) => None,
            })
            .collect();
        assert_eq!(turns.len(), 3, "{legs:?}");
        assert!(turns.iter().all(|a| (a.abs() - PI).abs() < 1e-9));
    }
}
