//! What a soak accounts: health spans, loop-to-loop determinism, latency
//! lines.

use crate::cmd::probe::hops::{Hop, HopStats};
use crate::cmd::probe::us;
use shared_types::{FusedPose, Health, pose_status};
use std::collections::HashMap;

/// Health of one service: the first report after warm-up and the latest.
#[derive(Clone, Copy)]
pub(super) struct HealthSpan {
    pub(super) first: Health,
    pub(super) last: Health,
}

/// Poses of loop 0 by relative stamp, and the largest deviation of later loops.
#[derive(Default)]
pub(super) struct Determinism {
    pub(super) first_stamp: Option<u64>,
    /// The loop whose start placement (`SET_POSE`) was sent last: poses
    /// stamped in an earlier loop that arrive after it were computed across
    /// the placement (in flight when it came) and are not compared.
    pub(super) placed: u64,
    pub(super) loop0: HashMap<u64, (f64, f64, f64)>,
    pub(super) compared: u64,
    pub(super) max_pos: f64,
    pub(super) max_heading: f64,
    /// Loop and time into the loop (s) of the largest position difference.
    pub(super) max_pos_at: (u64, f64),
    /// Time into a loop (ns) after which it counts as settled.
    pub(super) settle_ns: u64,
    /// The largest differences of settled poses (m, rad).
    pub(super) settled_pos: f64,
    pub(super) settled_heading: f64,
}

impl Determinism {
    pub(super) fn pose(&mut self, p: &FusedPose, period_ns: u64) {
        // an unlocalized pose is a placeholder: comparing those says nothing
        if p.status & pose_status::LOCALIZED == 0 {
            return;
        }
        let s = p.header.stamp_ns;
        let first = *self.first_stamp.get_or_insert(s);
        if period_ns == 0 || s < first {
            return;
        }
        let k = (s - first) / period_ns;
        if k < self.placed {
            return;
        }
        let rel = s - k * period_ns;
        let v = (p.pose.x, p.pose.y, p.pose.theta);
        if k == 0 {
            // the newest pose of one stamp wins (estimates repeat the stamp)
            self.loop0.insert(rel, v);
        } else if let Some(a) = self.loop0.get(&rel) {
            self.compared += 1;
            let d = (a.0 - v.0).hypot(a.1 - v.1);
            if d > self.max_pos {
                self.max_pos = d;
                self.max_pos_at = (k + 1, (rel - first) as f64 * 1e-9);
            }
            let dh = claploc_geometry::angle_diff(a.2, v.2).abs();
            self.max_heading = self.max_heading.max(dh);
            if rel - first >= self.settle_ns {
                self.settled_pos = self.settled_pos.max(d);
                self.settled_heading = self.settled_heading.max(dh);
            }
        }
    }
}

pub(super) fn hop_lines(h: &HopStats, interval: bool) -> String {
    let mut out = String::new();
    for hop in Hop::ALL {
        let s = if interval {
            h.interval(hop)
        } else {
            h.total(hop)
        };
        out += &format!(
            "  {:<20} n {:>8}  p50 {:>9.1}  p99 {:>9.1}  p99.9 {:>9.1}  max {:>9.1} us\n",
            hop.label(),
            s.count,
            us(s.p50_ns),
            us(s.p99_ns),
            us(s.p999_ns),
            us(s.max_ns)
        );
    }
    out
}
