//! The fused pose's status, standard deviations and covariance ellipse.

use super::json::{entity, line, num, planar_pose, scene, time};
use serde_json::{Value, json};
use shared_types::{FusedPose, pose_status};

/// Chi-square 95 % quantile of 2 degrees of freedom, square root: the
/// position ellipse's scale in standard deviations.
pub(super) const ELLIPSE_SIGMAS: f64 = 2.447_746_830_680_816;
/// Points of the ellipse's line strip.
const ELLIPSE_POINTS: usize = 32;

/// The status bits as words (`localized,reset`), `none` for no bit.
pub(super) fn status_words(status: u32) -> String {
    let w: Vec<&str> = pose_status::names(status).collect();
    if w.is_empty() {
        "none".to_string()
    } else {
        w.join(",")
    }
}

/// The standard deviations of a row-major 3x3 covariance's diagonal (NaN
/// for a negative or non-finite variance).
pub(super) fn std_devs(cov: &[f64; 9]) -> [f64; 3] {
    [cov[0], cov[4], cov[8]].map(|v| if v >= 0.0 { v.sqrt() } else { f64::NAN })
}

pub(super) fn status_json(m: &FusedPose, ns: u64) -> Value {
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
pub(super) fn status_color(status: u32) -> Value {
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
pub(super) fn ellipse(x: f64, y: f64, cov: &[f64; 9]) -> Option<Vec<(f64, f64)>> {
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

pub(super) fn uncertainty_scene(m: &FusedPose, ns: u64) -> Value {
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
