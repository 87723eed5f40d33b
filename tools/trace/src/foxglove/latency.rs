//! Each service's latency percentiles over the interval between two of its
//! health reports: a bounded histogram that allocates nothing.
//!
//! A service's latency is the time from the input that started its
//! output's chain (the header's `origin_ns`) to the output's publication
//! (`publish_ns`), read from the output the view already gets: intake's
//! landmark frames, clap-local's local estimates, the verifier's global
//! estimates, fusion's poses. (inekf's odometry is not read by the view:
//! fusion's poses carry its latency.)

use serde_json::{Value, json};
use shared_types::Header;

/// Exact buckets of 1 us below this, then 8 per octave.
const LINEAR: usize = 8;
/// Buckets: 8 exact, then 8 per octave up to 2^34 us (about 4.8 h).
pub(super) const BUCKETS: usize = LINEAR + 8 * 31;

/// Latencies (us) in log-linear buckets of at most 1/8 of their value.
#[derive(Debug, Clone)]
pub(super) struct LatencyWindow {
    counts: [u32; BUCKETS],
    count: u64,
    max_ns: u64,
}

impl Default for LatencyWindow {
    fn default() -> Self {
        Self {
            counts: [0; BUCKETS],
            count: 0,
            max_ns: 0,
        }
    }
}

/// The bucket of `us` microseconds.
fn bucket(us: u64) -> usize {
    if us < LINEAR as u64 {
        return us as usize;
    }
    let e = 63 - us.leading_zeros() as usize; // >= 3
    let sub = ((us >> (e - 3)) & 7) as usize;
    (LINEAR + (e - 3) * 8 + sub).min(BUCKETS - 1)
}

/// The upper edge (us, exclusive) of bucket `b`.
fn upper_us(b: usize) -> u64 {
    if b < LINEAR {
        return b as u64 + 1;
    }
    let (e, sub) = ((b - LINEAR) / 8 + 3, ((b - LINEAR) % 8) as u64);
    (9 + sub) << (e - 3)
}

impl LatencyWindow {
    /// Records the latency of a message with `header` (nothing when it has
    /// no origin or publication time, or was published before its origin).
    pub fn record(&mut self, header: &Header) {
        let (o, p) = (header.origin_ns, header.publish_ns);
        if o == 0 || p == 0 || p < o {
            return;
        }
        let ns = p - o;
        let b = bucket(ns / 1000);
        self.counts[b] = self.counts[b].saturating_add(1);
        self.count += 1;
        self.max_ns = self.max_ns.max(ns);
    }

    /// The `q` quantile (0 to 1) in ms: the upper edge of its bucket, at
    /// most the largest latency recorded; `None` without a latency.
    pub fn quantile_ms(&self, q: f64) -> Option<f64> {
        if self.count == 0 {
            return None;
        }
        let rank = ((q * self.count as f64).ceil() as u64).clamp(1, self.count);
        let mut seen = 0u64;
        for (b, &n) in self.counts.iter().enumerate() {
            seen += u64::from(n);
            if seen >= rank {
                let ns = (upper_us(b) * 1000).min(self.max_ns);
                return Some(ns as f64 * 1e-6);
            }
        }
        Some(self.max_ns as f64 * 1e-6)
    }

    /// The window's fields of a health report (`latency_count`,
    /// `latency_p50_ms`, `latency_p90_ms`, `latency_p99_ms`,
    /// `latency_max_ms`; the times null when it is empty), then empties it.
    pub fn take_json(&mut self, into: &mut Value) {
        let ms = |q: f64| self.quantile_ms(q).map_or(Value::Null, |v| json!(v));
        into["latency_count"] = json!(self.count);
        into["latency_p50_ms"] = ms(0.5);
        into["latency_p90_ms"] = ms(0.9);
        into["latency_p99_ms"] = ms(0.99);
        into["latency_max_ms"] = if self.count == 0 {
            Value::Null
        } else {
            json!(self.max_ns as f64 * 1e-6)
        };
        self.counts = [0; BUCKETS];
        self.count = 0;
        self.max_ns = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(origin: u64, latency_ns: u64) -> Header {
        Header {
            origin_ns: origin,
            publish_ns: origin + latency_ns,
            ..Header::default()
        }
    }

    #[test]
    fn buckets_are_ordered_and_at_most_an_eighth_wide() {
        let mut prev = 0;
        for us in 1..(1u64 << 20) {
            let b = bucket(us);
            assert!(b >= prev, "{us}");
            assert!(us < upper_us(b), "{us} in {b}");
            assert!(upper_us(b) as f64 <= us as f64 * 1.125 + 1.0, "{us}");
            prev = b;
        }
        assert_eq!(bucket(u64::MAX), BUCKETS - 1);
    }

    #[test]
    fn percentiles_of_a_known_spread() {
        let mut w = LatencyWindow::default();
        // 1..=100 ms, one each
        for ms in 1..=100u64 {
            w.record(&header(1_000, ms * 1_000_000));
        }
        let p50 = w.quantile_ms(0.5).unwrap();
        let p99 = w.quantile_ms(0.99).unwrap();
        assert!((50.0..=50.0 * 1.125).contains(&p50), "{p50}");
        assert!((99.0..=100.0).contains(&p99), "{p99}");
        let mut v = json!({});
        w.take_json(&mut v);
        assert_eq!(v["latency_count"], 100);
        assert_eq!(v["latency_max_ms"], 100.0);
        // emptied: the next window starts over
        let mut v = json!({});
        w.take_json(&mut v);
        assert_eq!(v["latency_count"], 0);
        assert!(v["latency_p50_ms"].is_null() && v["latency_max_ms"].is_null());
    }

    #[test]
    fn messages_without_times_are_not_latencies() {
        let mut w = LatencyWindow::default();
        w.record(&Header::default());
        w.record(&Header {
            origin_ns: 10,
            publish_ns: 5,
            ..Header::default()
        });
        assert_eq!(w.quantile_ms(0.5), None);
    }
}
