//! Resets and merges as log entries and markers, and the services' health
//! to plot.

use super::estimates::{arrow, color, text};
use super::json::{entity, line, num, scene};
use super::json::{time, to_vec};
use super::pose::status_words;
use serde_json::{Value, json};
use shared_types::{
    Calibration, Health, Pose2d, ResetRequest, calibration_status, pose_status, reset_kind,
};

/// How long a reset's or merge's marker stays in the scene, s.
pub const EVENT_LIFETIME_S: u64 = 10;
/// A reset request this long (ns) before fusion's reset count goes up is
/// taken as its cause; without one, the verifier's answer is.
pub const REQUEST_WINDOW_NS: u64 = 1_000_000_000;

/// One step of fusion's reset count: a reset on request, or a merge (the
/// verifier's answer re-anchored the particles).
#[derive(Debug, Clone, Copy)]
pub(super) struct Jump {
    /// Fusion's reset count after it.
    pub resets: u32,
    /// The reset request that caused it (its kind), `None` for a merge.
    pub request: Option<u32>,
    /// The previous fused pose (the one before the jump), if any.
    pub from: Option<Pose2d>,
    /// The fused pose after it.
    pub to: Pose2d,
    /// The status bits before and after it.
    pub before: u32,
    pub after: u32,
}

impl Jump {
    /// `reset` or `merge`.
    pub fn word(&self) -> &'static str {
        if self.request.is_some() {
            "reset"
        } else {
            "merge"
        }
    }

    /// The log entry's text.
    pub fn text(&self) -> String {
        let why = match self.request {
            Some(kind) => format!(
                "on request ({})",
                reset_kind::name(kind).unwrap_or("unknown kind")
            ),
            None if self.before & pose_status::CANDIDATES != 0 => {
                "the verifier decided between the candidates".into()
            }
            None if self.before & pose_status::FALLEN != 0 => {
                "after a fall, on the verifier's centroid".into()
            }
            None => "the verifier's centroid replaced the pose".into(),
        };
        let to = &self.to;
        let mut t = format!(
            "{} (fusion's reset {}): {why}; now ({:.2}, {:.2}, {:.1} deg), {}",
            self.word(),
            self.resets,
            to.x,
            to.y,
            to.theta.to_degrees(),
            status_words(self.after)
        );
        if let Some(f) = self.from {
            let turn = (to.theta - f.theta + std::f64::consts::PI)
                .rem_euclid(std::f64::consts::TAU)
                - std::f64::consts::PI;
            t += &format!(
                "; moved {:.2} m and {:.1} deg from ({:.2}, {:.2})",
                (to.x - f.x).hypot(to.y - f.y),
                turn.to_degrees(),
                f.x,
                f.y
            );
        }
        t
    }

    /// Its marker (`foxglove.SceneUpdate`): the new pose as an arrow, a
    /// line from the pose before, and `reset N` or `merge N` above it, red
    /// for a reset, magenta for a merge, for [`EVENT_LIFETIME_S`]. Each
    /// has its own entity (`event-N`), so the markers of several coexist.
    pub fn scene(&self, ns: u64) -> Value {
        let c = if self.request.is_some() {
            color(0.95, 0.2, 0.15, 1.0)
        } else {
            color(0.9, 0.2, 0.9, 1.0)
        };
        let mut lines = Vec::new();
        if let Some(f) = self.from {
            lines.push(line(
                0,
                &[(f.x, f.y), (self.to.x, self.to.y)],
                0.08,
                0.03,
                &c,
            ));
        }
        let label = format!("{} {}", self.word(), self.resets);
        let mut e = entity(
            &format!("event-{}", self.resets),
            ns,
            json!({
                "arrows": [arrow(&self.to, 0.08, 0.8, &c)],
                "lines": lines,
                "texts": [text(&self.to, 0.9, &c, label)],
            }),
        );
        e["lifetime"] = time(EVENT_LIFETIME_S * 1_000_000_000);
        e["frame_locked"] = json!(false);
        scene(e)
    }
}

/// `foxglove.Log` at `ns`: `level` 1 debug, 2 info, 3 warning, 4 error.
pub(super) fn log(ns: u64, level: u8, name: &str, message: &str) -> Vec<u8> {
    to_vec(&json!({
        "timestamp": time(ns), "level": level, "message": message,
        "name": name, "file": "", "line": 0,
    }))
}

pub(super) fn reset_text(m: &ResetRequest) -> String {
    let kind = reset_kind::name(m.kind).unwrap_or("unknown kind");
    let mut t = format!("reset request: {kind}");
    if m.kind == reset_kind::SET_POSE {
        let poses: Vec<String> = m
            .poses()
            .iter()
            .map(|p| format!("({:.2}, {:.2}, {:.1} deg)", p.x, p.y, p.theta.to_degrees()))
            .collect();
        t += &format!(" to {}", poses.join(" or "));
    }
    t
}

/// The health report as JSON; `previous` is the same process's previous
/// report's (stamp, CPU time), for its CPU share since then (null without
/// one, or when the process restarted).
pub(super) fn health_json(h: &Health, previous: Option<(u64, u64)>) -> Value {
    let ms = |ns: u64| ns as f64 * 1e-6;
    let cpu_percent = previous
        .filter(|&(t, c)| h.header.stamp_ns > t && h.cpu_ns >= c)
        .map(|(t, c)| 100.0 * (h.cpu_ns - c) as f64 / (h.header.stamp_ns - t) as f64);
    json!({
        "timestamp": time(h.header.stamp_ns),
        "service": h.service_name(),
        "cycles": h.cycles,
        "deadline_misses": h.deadline_misses,
        "worst_cycle_ms": ms(h.worst_cycle_ns),
        "recent_worst_cycle_ms": ms(h.recent_worst_cycle_ns),
        "period_ms": ms(h.period_ns),
        "drops": h.drops,
        "rejected": h.rejected.iter().fold(0u64, |a, r| a.saturating_add(*r)),
        "rss_mb": h.rss_bytes as f64 / (1024.0 * 1024.0),
        "cpu_s": h.cpu_ns as f64 / 1e9,
        "cpu_percent": cpu_percent,
    })
}

/// The camera's online calibration, to plot: the applied range scale,
/// bearing offset (deg), frame latency (ms) and ground-projection tilt
/// (1/m) with their standard
/// deviations, the data's own estimates (null where not learned), the
/// sigma factor, the frames used and the status in words.
pub(super) fn calibration_json(c: &Calibration) -> Value {
    let learned = [
        calibration_status::SCALE_LEARNED,
        calibration_status::BEARING_LEARNED,
        calibration_status::LATENCY_LEARNED,
        calibration_status::TILT_LEARNED,
    ];
    // scale as it is, bearing in degrees, latency in ms, tilt in 1/m
    let unit = [1.0, 180.0 / std::f64::consts::PI, 1e3, 1.0];
    let est = |i: usize| {
        if c.status & learned[i] != 0 {
            num(c.estimate[i] * unit[i])
        } else {
            Value::Null
        }
    };
    let words: Vec<&str> = calibration_status::NAMES
        .iter()
        .filter(|(bit, _)| c.status & bit != 0)
        .map(|(_, n)| *n)
        .collect();
    json!({
        "timestamp": time(c.header.stamp_ns),
        "status": words.join(","),
        "bits": c.status,
        "range_scale": num(c.applied[0]),
        "bearing_offset_deg": num(c.applied[1] * unit[1]),
        "latency_ms": num(c.applied[2] * unit[2]),
        "tilt_per_m": num(c.applied[3]),
        "range_scale_std": num(c.applied_std[0]),
        "bearing_offset_std_deg": num(c.applied_std[1] * unit[1]),
        "latency_std_ms": num(c.applied_std[2] * unit[2]),
        "tilt_std_per_m": num(c.applied_std[3]),
        "estimate_range_scale": est(0),
        "estimate_bearing_offset_deg": est(1),
        "estimate_latency_ms": est(2),
        "estimate_tilt_per_m": est(3),
        "sigma_factor": num(c.sigma_factor),
        "frames_used": c.frames_used,
    })
}
