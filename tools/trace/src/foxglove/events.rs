//! Resets as log entries, and the services' health to plot.

use super::json::{time, to_vec};
use serde_json::{Value, json};
use shared_types::{Health, ResetRequest, reset_kind};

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

pub(super) fn health_json(h: &Health) -> Value {
    let ms = |ns: u64| ns as f64 * 1e-6;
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
    })
}
