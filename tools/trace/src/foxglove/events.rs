//! Resets as log entries, and the services' health to plot.

use super::json::num;
use super::json::{time, to_vec};
use serde_json::{Value, json};
use shared_types::{Calibration, Health, ResetRequest, calibration_status, reset_kind};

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
/// bearing offset (deg) and frame latency (ms) with their standard
/// deviations, the data's own estimates (null where not learned), the
/// sigma factor, the frames used and the status in words.
pub(super) fn calibration_json(c: &Calibration) -> Value {
    let learned = [
        calibration_status::SCALE_LEARNED,
        calibration_status::BEARING_LEARNED,
        calibration_status::LATENCY_LEARNED,
    ];
    // scale as it is, bearing in degrees, latency in ms
    let unit = [1.0, 180.0 / std::f64::consts::PI, 1e3];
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
        "range_scale_std": num(c.applied_std[0]),
        "bearing_offset_std_deg": num(c.applied_std[1] * unit[1]),
        "latency_std_ms": num(c.applied_std[2] * unit[2]),
        "estimate_range_scale": est(0),
        "estimate_bearing_offset_deg": est(1),
        "estimate_latency_ms": est(2),
        "sigma_factor": num(c.sigma_factor),
        "frames_used": c.frames_used,
    })
}
