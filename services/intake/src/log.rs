//! [`RejectLog`]: rejections logged at a limited rate.

use crate::Reason;

/// Decides when a rejection is worth a log line: the first of each reason at
/// once, then at most one line per reason per interval, with the count since
/// the previous line.
#[derive(Debug, Clone)]
pub struct RejectLog {
    interval_ns: u64,
    last_line_ns: [Option<u64>; Reason::COUNT],
    unlogged: [u64; Reason::COUNT],
}

impl RejectLog {
    /// At most one line per reason every `interval_ns`.
    pub fn new(interval_ns: u64) -> Self {
        Self {
            interval_ns,
            last_line_ns: [None; Reason::COUNT],
            unlogged: [0; Reason::COUNT],
        }
    }

    /// `n` rejections for `reason` at `now_ns`; `Some(count)` when a line
    /// should be written now, `count` the rejections it reports.
    pub fn note(&mut self, reason: Reason, n: u64, now_ns: u64) -> Option<u64> {
        let i = reason.code();
        self.unlogged[i] += n;
        let due = self.last_line_ns[i].is_none_or(|t| now_ns.saturating_sub(t) >= self.interval_ns);
        if !due || self.unlogged[i] == 0 {
            return None;
        }
        self.last_line_ns[i] = Some(now_ns);
        Some(core::mem::take(&mut self.unlogged[i]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_at_once_then_one_line_per_interval_with_the_count() {
        let s = 1_000_000_000;
        let mut log = RejectLog::new(s);
        assert_eq!(log.note(Reason::NonFinite, 1, 10 * s), Some(1));
        assert_eq!(log.note(Reason::NonFinite, 1, 10 * s + 1), None);
        assert_eq!(log.note(Reason::NonFinite, 3, 10 * s + 2), None);
        assert_eq!(
            log.note(Reason::Capped, 2, 10 * s + 3),
            Some(2),
            "per reason"
        );
        assert_eq!(log.note(Reason::NonFinite, 1, 11 * s), Some(5));
    }
}
