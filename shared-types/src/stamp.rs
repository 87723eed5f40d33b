//! Message time: [`seconds`] and [`stamp_ns`], the one conversion between a
//! header's nanosecond stamps and the seconds the algorithms compute with;
//! [`Nanos`], a span of time (a period, an age, a timeout) made from the
//! config's seconds and rates; and [`StampGate`], one input's guard against
//! measurement times going backwards, with a resync for a source that
//! restarted its clock.

/// A stamp in seconds: the correctly rounded quotient, so a time with at
/// most nine decimals (as scenario files write them) comes back as the
/// `f64` it was read as, and a live process and the offline run compute
/// with the same times.
pub fn seconds(stamp_ns: u64) -> f64 {
    stamp_ns as f64 / 1e9
}

/// Seconds as a stamp, ns: rounded to the nearest nanosecond; a negative or
/// NaN time gives 0.
pub fn stamp_ns(t: f64) -> u64 {
    round_ns(t.max(0.0) * 1e9)
}

/// A non-negative number of nanoseconds, rounded (halves up); NaN gives 0,
/// beyond `u64::MAX` saturates.
fn round_ns(x: f64) -> u64 {
    // `f64::round` without std: halves away from zero (the fraction of a
    // non-negative value below 2^52 is exact)
    let x = x.max(0.0);
    let whole = x as u64;
    if x - whole as f64 >= 0.5 {
        whole.saturating_add(1)
    } else {
        whole
    }
}

/// A span of time, ns: a period, an age, a timeout. Made from the config's
/// seconds ([`Nanos::from_secs`]) and rates ([`Nanos::period`]) in one
/// place, so every process rounds them the same way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Nanos(pub u64);

impl Nanos {
    /// No time.
    pub const ZERO: Nanos = Nanos(0);
    /// One second.
    pub const SECOND: Nanos = Nanos(1_000_000_000);

    /// `s` seconds, rounded to the nanosecond; negative or NaN give 0.
    pub fn from_secs(s: f64) -> Nanos {
        Nanos(stamp_ns(s))
    }

    /// `ms` milliseconds, rounded to the nanosecond; negative or NaN give 0.
    pub fn from_millis(ms: f64) -> Nanos {
        Nanos(round_ns(ms * 1e6))
    }

    /// The period of a rate, `1 / hz`, rounded to the nanosecond; zero for
    /// a rate that is not positive and finite (the config's "never").
    pub fn period(hz: f64) -> Nanos {
        if hz.is_finite() && hz > 0.0 {
            Nanos(round_ns(1e9 / hz))
        } else {
            Nanos::ZERO
        }
    }

    /// Nanoseconds.
    pub fn ns(self) -> u64 {
        self.0
    }

    /// Nanoseconds as a signed number (for ages that may be negative),
    /// saturating at `i64::MAX`.
    pub fn signed(self) -> i64 {
        i64::try_from(self.0).unwrap_or(i64::MAX)
    }

    /// Seconds (correctly rounded, as [`seconds`]).
    pub fn secs(self) -> f64 {
        seconds(self.0)
    }
}

/// What [`StampGate::check`] decided about a message's `stamp_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StampVerdict {
    /// Newer than the previous accepted stamp: use the message.
    Newer,
    /// Older than the previous one, but the source has sent only such
    /// messages for the gate's `resync_after` checks: it restarted its
    /// clock, this stamp is the new time base. Use the message (and forget
    /// what depends on the old time base).
    Resynced,
    /// Older than the previous accepted stamp: reject it.
    Backwards,
    /// Equal to the previous accepted stamp (a resend): reject it.
    Duplicate,
}

impl StampVerdict {
    /// True for [`StampVerdict::Newer`] and [`StampVerdict::Resynced`].
    pub fn accepted(self) -> bool {
        matches!(self, StampVerdict::Newer | StampVerdict::Resynced)
    }
}

/// Accepts stamps that increase; after `resync_after` backward stamps in a
/// row the next one starts a new time base (a single stray old message is
/// only rejected, a restarted source is followed).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StampGate {
    last: Option<u64>,
    backwards_in_row: u32,
    resync_after: u32,
    allow_equal: bool,
}

impl StampGate {
    /// A gate that resyncs after `resync_after` (at least 1) backward stamps in a row.
    pub fn new(resync_after: u32) -> Self {
        Self {
            last: None,
            backwards_in_row: 0,
            resync_after: resync_after.max(1),
            allow_equal: false,
        }
    }

    /// The same gate, but a stamp equal to the previous one is [`StampVerdict::Newer`]
    /// (for answers that may repeat the time they refer to).
    pub fn allowing_equal(mut self) -> Self {
        self.allow_equal = true;
        self
    }

    /// Checks a message's stamp; accepted stamps become the reference.
    pub fn check(&mut self, stamp_ns: u64) -> StampVerdict {
        let verdict = match self.last {
            None => StampVerdict::Newer,
            Some(last) if stamp_ns > last || (self.allow_equal && stamp_ns == last) => {
                StampVerdict::Newer
            }
            Some(last) if stamp_ns == last => return StampVerdict::Duplicate,
            Some(_) if self.backwards_in_row + 1 >= self.resync_after => StampVerdict::Resynced,
            Some(_) => {
                self.backwards_in_row += 1;
                return StampVerdict::Backwards;
            }
        };
        self.backwards_in_row = 0;
        self.last = Some(stamp_ns);
        verdict
    }

    /// Forgets the reference: the next stamp is accepted whatever it is.
    pub fn reset(&mut self) {
        self.last = None;
        self.backwards_in_row = 0;
    }

    /// The last accepted stamp.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_with_nine_decimals_survive_a_stamp() {
        for t in [0.0, 0.002, 0.018, 0.1, 1.234_567_891, 59.998, 3600.002] {
            assert_eq!(seconds(stamp_ns(t)), t, "{t}");
        }
        // the product with 1e-9 is not correctly rounded: 18 ms is not 0.018
        assert_ne!(18_000_000_f64 * 1e-9, 0.018);
        assert_eq!(stamp_ns(-1.0), 0);
        assert_eq!(stamp_ns(f64::NAN), 0);
        assert_eq!(stamp_ns(0.000_000_000_4), 0);
        assert_eq!(stamp_ns(0.000_000_000_6), 1);
    }

    #[test]
    fn spans_from_seconds_and_rates_round_to_the_nanosecond() {
        assert_eq!(Nanos::period(40.0), Nanos(25_000_000));
        assert_eq!(Nanos::period(3.0), Nanos(333_333_333));
        assert_eq!(Nanos::period(0.0), Nanos::ZERO);
        assert_eq!(Nanos::period(-1.0), Nanos::ZERO);
        assert_eq!(Nanos::period(f64::NAN), Nanos::ZERO);
        assert_eq!(Nanos::from_secs(0.5), Nanos(500_000_000));
        assert_eq!(Nanos::from_secs(-0.5), Nanos::ZERO);
        assert_eq!(Nanos::from_millis(2.5), Nanos(2_500_000));
        assert_eq!(Nanos::from_secs(1e300).signed(), i64::MAX);
        assert_eq!(Nanos::from_secs(0.018).secs(), 0.018);
        assert_eq!(Nanos::SECOND.ns(), 1_000_000_000);
    }

    #[test]
    fn increasing_stamps_pass_and_old_ones_are_rejected() {
        let mut g = StampGate::new(3);
        assert_eq!(g.check(10), StampVerdict::Newer);
        assert_eq!(g.check(20), StampVerdict::Newer);
        assert_eq!(g.check(20), StampVerdict::Duplicate);
        assert_eq!(g.check(15), StampVerdict::Backwards);
        assert_eq!(
            g.check(30),
            StampVerdict::Newer,
            "a stray old one is only rejected"
        );
        assert_eq!(g.last(), Some(30));
        assert!(!StampVerdict::Backwards.accepted() && StampVerdict::Resynced.accepted());
    }

    #[test]
    fn a_restarted_source_is_followed_after_enough_backward_stamps() {
        let mut g = StampGate::new(3);
        g.check(1_000);
        assert_eq!(g.check(1), StampVerdict::Backwards);
        assert_eq!(g.check(2), StampVerdict::Backwards);
        assert_eq!(g.check(3), StampVerdict::Resynced);
        assert_eq!(g.check(4), StampVerdict::Newer);
        assert_eq!(g.last(), Some(4));
    }

    #[test]
    fn equal_stamps_can_be_allowed_and_reset_forgets() {
        let mut g = StampGate::new(1).allowing_equal();
        g.check(5);
        assert_eq!(g.check(5), StampVerdict::Newer);
        assert_eq!(g.check(4), StampVerdict::Resynced, "resync_after 1");
        g.reset();
        assert_eq!(g.last(), None);
        assert_eq!(g.check(0), StampVerdict::Newer);
    }
}
