//! [`RateLimiter`]: at most `intake.max_rate_hz` frames published per
//! second; in a flood the newest frame wins.

use shared_types::LandmarkFrame;

/// What [`RateLimiter::offer`] decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offer {
    /// Publish the frame now.
    Publish,
    /// Too soon after the previous one: the frame is held and goes out with
    /// [`RateLimiter::take_due`].
    Held,
    /// Held, and it replaced an older held frame (count that one as
    /// rate-limited).
    Replaced,
}

/// Spaces published frames at least `1 / max_rate_hz` apart (host time).
#[derive(Debug, Clone)]
pub struct RateLimiter {
    min_interval_ns: u64,
    last_published_ns: Option<u64>,
    pending: Option<LandmarkFrame>,
}

impl RateLimiter {
    /// A limiter for `max_rate_hz` (> 0) frames per second.
    pub fn new(max_rate_hz: f64) -> Self {
        Self {
            min_interval_ns: (1e9 / max_rate_hz.max(1e-3)) as u64,
            last_published_ns: None,
            pending: None,
        }
    }

    /// The shortest interval between two published frames, ns.
    pub fn min_interval_ns(&self) -> u64 {
        self.min_interval_ns
    }

    fn due(&self, now_ns: u64) -> bool {
        self.last_published_ns
            .is_none_or(|t| now_ns.saturating_sub(t) >= self.min_interval_ns)
    }

    /// A validated frame arrived at `now_ns`. On [`Offer::Publish`] the
    /// caller publishes `frame` now (and the limiter counts it as published).
    pub fn offer(&mut self, frame: &LandmarkFrame, now_ns: u64) -> Offer {
        if self.pending.is_none() && self.due(now_ns) {
            self.last_published_ns = Some(now_ns);
            return Offer::Publish;
        }
        match self.pending.replace(*frame) {
            Some(_) => Offer::Replaced,
            None => Offer::Held,
        }
    }

    /// The held frame, when its time has come at `now_ns` (the caller
    /// publishes it); `None` otherwise.
    pub fn take_due(&mut self, now_ns: u64) -> Option<LandmarkFrame> {
        if self.pending.is_some() && self.due(now_ns) {
            self.last_published_ns = Some(now_ns);
            return self.pending.take();
        }
        None
    }

    /// True while a frame is held.
    pub fn holding(&self) -> bool {
        self.pending.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn f(stamp: u64) -> LandmarkFrame {
        let mut f = LandmarkFrame::default();
        f.header.stamp_ns = stamp;
        f
    }

    #[test]
    fn frames_at_or_below_the_rate_pass_at_once() {
        let mut r = RateLimiter::new(100.0);
        assert_eq!(r.min_interval_ns(), 10 * MS);
        for k in 0..10 {
            assert_eq!(r.offer(&f(k), 1_000 * MS + k * 25 * MS), Offer::Publish);
        }
        assert!(!r.holding());
        assert_eq!(r.take_due(2_000 * MS), None);
    }

    #[test]
    fn a_flood_is_thinned_and_the_newest_wins() {
        let mut r = RateLimiter::new(100.0);
        let t0 = 1_000 * MS;
        assert_eq!(r.offer(&f(1), t0), Offer::Publish);
        assert_eq!(r.offer(&f(2), t0 + MS), Offer::Held);
        assert_eq!(r.offer(&f(3), t0 + 2 * MS), Offer::Replaced);
        assert_eq!(r.offer(&f(4), t0 + 3 * MS), Offer::Replaced);
        assert_eq!(r.take_due(t0 + 9 * MS), None, "not yet");
        assert_eq!(r.take_due(t0 + 10 * MS).map(|f| f.header.stamp_ns), Some(4));
        assert!(!r.holding());
        // a frame right after the released one is held again
        assert_eq!(r.offer(&f(5), t0 + 11 * MS), Offer::Held);
        assert_eq!(r.take_due(t0 + 20 * MS).map(|f| f.header.stamp_ns), Some(5));
    }

    #[test]
    fn a_held_frame_goes_before_a_newer_offer_can_overtake_it() {
        let mut r = RateLimiter::new(100.0);
        let t0 = 1_000 * MS;
        assert_eq!(r.offer(&f(1), t0), Offer::Publish);
        assert_eq!(r.offer(&f(2), t0 + MS), Offer::Held);
        // long after: a new frame replaces the held one (the newest wins)
        // instead of both going out back to back
        assert_eq!(r.offer(&f(3), t0 + 50 * MS), Offer::Replaced);
        assert_eq!(r.take_due(t0 + 50 * MS).map(|f| f.header.stamp_ns), Some(3));
    }
}
