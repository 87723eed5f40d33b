//! [`RejectLog`]: rejections logged at a limited rate.

use crate::Reason;
use core::marker::PhantomData;
use shared_types::MAX_REJECT_REASONS;
use shared_types::reject::RejectCode;

/// Decides when a rejection is worth a log line: the first of each reason at
/// once, then at most one line per reason per interval, with the count since
/// the previous line. For the intake's [`Reason`]s by default, or another
/// process's (the ROS 2 bridge's).
#[derive(Debug, Clone)]
pub struct RejectLog<R: RejectCode = Reason> {
    interval_ns: u64,
    last_line_ns: [Option<u64>; MAX_REJECT_REASONS],
    unlogged: [u64; MAX_REJECT_REASONS],
    _reasons: PhantomData<R>,
}

impl<R: RejectCode> RejectLog<R> {
    /// At most one line per reason every `interval_ns`.
    pub fn new(interval_ns: u64) -> Self {
        Self {
            interval_ns,
            last_line_ns: [None; MAX_REJECT_REASONS],
            unlogged: [0; MAX_REJECT_REASONS],
            _reasons: PhantomData,
        }
    }

    /// `n` rejections for `reason` at `now_ns`; `Some(count)` when a line
    /// should be written now, `count` the rejections it reports.
    pub fn note(&mut self, reason: R, n: u64, now_ns: u64) -> Option<u64> {
        let i = reason.code().min(MAX_REJECT_REASONS - 1);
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
        let mut log = RejectLog::<Reason>::new(s);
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
