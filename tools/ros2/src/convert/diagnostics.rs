//! Every service's health as a `diagnostic_msgs/DiagnosticStatus`.

use crate::Reason;
use crate::msgs::{DiagnosticStatus, KeyValue, level};
use shared_types::Health;
use shared_types::reject::RejectCode;

/// The name of rejection `code` in the health of `service` (its
/// `reject_reasons!` enum), `None` for a service or code the bridge does
/// not know.
pub fn reason_name(service: &str, code: usize) -> Option<&'static str> {
    match service {
        "intake" => intake::Reason::name_of_code(code),
        "inekf" => claploc_inekf::RejectReason::name_of_code(code),
        "clap-local" => clap_local::RejectReason::name_of_code(code),
        "global-verifier" => global_verifier::node::RejectReason::name_of_code(code),
        "fusion" => fusion::node::RejectReason::name_of_code(code),
        "gamecontroller" => gamecontroller::DropReason::name_of_code(code),
        "ros2" => Reason::name_of_code(code),
        _ => None,
    }
}

/// One service's diagnostic status from its latest health report, seen
/// `age_ns` ago, and the report before it (for what changed); stale after
/// `stale_ns`.
pub fn diagnostic_status(
    h: &Health,
    previous: Option<&Health>,
    age_ns: u64,
    stale_ns: u64,
    hardware_id: &str,
) -> DiagnosticStatus {
    let name = h.service_name();
    let rejected: u64 = h.rejected.iter().sum();
    let grew = |f: fn(&Health) -> u64| previous.is_some_and(|p| f(h) > f(p));
    let (level, message) = if age_ns > stale_ns {
        (
            level::STALE,
            format!("no health report for {:.1} s", age_ns as f64 * 1e-9),
        )
    } else if h.period_ns > 0 && h.recent_worst_cycle_ns > h.period_ns {
        (
            level::WARN,
            format!(
                "a cycle of {:.2} ms overran the {:.2} ms period",
                h.recent_worst_cycle_ns as f64 * 1e-6,
                h.period_ns as f64 * 1e-6
            ),
        )
    } else if grew(|h| h.drops) {
        (level::WARN, "inputs lost (sequence gaps)".to_string())
    } else if grew(|h| h.rejected.iter().sum()) {
        (level::OK, "running; inputs rejected".to_string())
    } else {
        (level::OK, "running".to_string())
    };
    let us = |ns: u64| format!("{:.1}", ns as f64 * 1e-3);
    let mut values = vec![
        KeyValue {
            key: "cycles".into(),
            value: h.cycles.to_string(),
        },
        KeyValue {
            key: "deadline_misses".into(),
            value: h.deadline_misses.to_string(),
        },
        KeyValue {
            key: "worst_cycle_us".into(),
            value: us(h.worst_cycle_ns),
        },
        KeyValue {
            key: "recent_worst_cycle_us".into(),
            value: us(h.recent_worst_cycle_ns),
        },
        KeyValue {
            key: "period_us".into(),
            value: us(h.period_ns),
        },
        KeyValue {
            key: "drops".into(),
            value: h.drops.to_string(),
        },
        KeyValue {
            key: "rejected".into(),
            value: rejected.to_string(),
        },
    ];
    for (code, n) in h.rejected.iter().enumerate().filter(|(_, n)| **n > 0) {
        values.push(KeyValue {
            key: match reason_name(name, code) {
                Some(reason) => format!("rejected_{reason}"),
                None => format!("rejected_code_{code}"),
            },
            value: n.to_string(),
        });
    }
    values.push(KeyValue {
        key: "rss_mb".into(),
        value: format!("{:.1}", h.rss_bytes as f64 / (1024.0 * 1024.0)),
    });
    DiagnosticStatus {
        level,
        name: format!("claploc: {name}"),
        message,
        hardware_id: hardware_id.to_string(),
        values,
    }
}
