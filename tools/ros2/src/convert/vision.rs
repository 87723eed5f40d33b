//! The ros-sports detections as claploc's observations.

use crate::Reason;
use crate::msgs::{GoalpostArray, MarkingArray, MarkingIntersection};
use claploc_geometry::angle_diff;
use scenario::Observation;
use shared_types::Label;

/// A detector's confidence: unknown (-1) as 1, else as it is (the
/// intake rejects one outside [0, 1]).
fn confidence(c: f32) -> Option<f64> {
    Some(if c == crate::msgs::Confidence::UNKNOWN {
        1.0
    } else {
        c as f64
    })
}

/// Whether angle `a` is within `tol` of `want` (rad, both in [0, pi]).
fn near(a: f64, want: f64, tol: f64) -> bool {
    (a - want).abs() <= tol
}

/// The label of an intersection from its number of rays, checked against
/// the rays' headings when given (projected on the ground plane): an L has
/// two rays at 90 deg, a T three with two opposite and the third at 90 deg
/// to them, an X four in two opposite pairs at 90 deg; `tol` rad.
pub fn intersection_label(i: &MarkingIntersection, tol: f64) -> Result<Label, Reason> {
    let label = match i.num_rays {
        2 => Label::L,
        3 => Label::T,
        4 => Label::X,
        _ => return Err(Reason::UnknownIntersection),
    };
    if i.rays.is_empty() {
        return Ok(label);
    }
    if i.rays.len() != i.num_rays as usize {
        return Err(Reason::RaysMismatch);
    }
    let mut headings = [0.0f64; 4];
    for (h, r) in headings.iter_mut().zip(&i.rays) {
        if !(r.x.is_finite() && r.y.is_finite()) || r.x.hypot(r.y) < 1e-9 {
            return Err(Reason::RaysInconsistent);
        }
        *h = r.y.atan2(r.x);
    }
    let h = &headings[..i.rays.len()];
    let between = |a: usize, b: usize| angle_diff(h[a], h[b]).abs();
    let half = std::f64::consts::FRAC_PI_2;
    let pi = std::f64::consts::PI;
    let ok = match label {
        Label::L => near(between(0, 1), half, tol),
        Label::T => (0..3).any(|k| {
            let (a, b, c) = (k, (k + 1) % 3, (k + 2) % 3);
            near(between(a, b), pi, tol)
                && near(between(a, c), half, tol)
                && near(between(b, c), half, tol)
        }),
        // every ray has one opposite and two at 90 deg
        _ => (0..4).all(|a| {
            let (mut opposite, mut square) = (0, 0);
            for b in (0..4).filter(|b| *b != a) {
                if near(between(a, b), pi, tol) {
                    opposite += 1;
                } else if near(between(a, b), half, tol) {
                    square += 1;
                }
            }
            opposite == 1 && square == 2
        }),
    };
    if ok {
        Ok(label)
    } else {
        Err(Reason::RaysInconsistent)
    }
}

/// The intersections of a marking message as observations (appended to
/// `out`); those that are no L, T or X are counted in `dropped` by reason.
pub fn marking_observations(
    m: &MarkingArray,
    tol: f64,
    out: &mut Vec<Observation>,
    mut dropped: impl FnMut(Reason),
) {
    for i in &m.intersections {
        match intersection_label(i, tol) {
            Ok(label) => out.push(Observation {
                label,
                x: i.center.x,
                y: i.center.y,
                confidence: confidence(i.confidence.confidence),
            }),
            Err(r) => dropped(r),
        }
    }
}

/// The posts of a goalpost message as `G` observations (the centre of the
/// bounding box on the ground), appended to `out`.
pub fn goalpost_observations(m: &GoalpostArray, out: &mut Vec<Observation>) {
    for p in &m.posts {
        out.push(Observation {
            label: Label::G,
            x: p.bb.center.position.x,
            y: p.bb.center.position.y,
            confidence: confidence(p.confidence.confidence),
        });
    }
}
