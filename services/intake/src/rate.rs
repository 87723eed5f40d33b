//! [`RateLimiter`]: at most `intake.max_rate_hz` frames published per
//! second, with bursts of up to `intake.max_burst` frames (a token bucket);
//! in a flood the newest frame wins.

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

/// A token bucket in host time: every `1 / max_rate_hz` earns one frame,
/// up to `burst` saved. Frames that a stall in the sender or the network
/// delivers together (a camera's frames arriving at once) pass up to the
/// burst; a sustained flood is held to the rate, the newest frame winning.
#[derive(Debug, Clone)]
pub struct RateLimiter {
    min_interval_ns: u64,
    /// Earned credit, ns (one frame costs `min_interval_ns`), at most
    /// `burst * min_interval_ns`.
    credit_ns: u64,
    cap_ns: u64,
    last_ns: Option<u64>,
    pending: Option<LandmarkFrame>,
}

impl RateLimiter {
    /// A limiter for `max_rate_hz` (> 0) frames per second and bursts of
    /// `burst` (at least 1) frames.
    pub fn new(max_rate_hz: f64, burst: u32) -> Self {
        let min_interval_ns = shared_types::stamp::Nanos::period(max_rate_hz.max(1e-3)).ns();
        let cap_ns = min_interval_ns.saturating_mul(u64::from(burst.max(1)));
        Self {
            min_interval_ns,
            credit_ns: cap_ns,
            cap_ns,
            last_ns: None,
            pending: None,
        }
    }

    /// The shortest interval between two published frames, ns.
    pub fn min_interval_ns(&self) -> u64 {
        self.min_interval_ns
    }

    /// Earns the credit up to `now_ns`; true when a frame may go.
    fn due(&mut self, now_ns: u64) -> bool {
        if let Some(t) = self.last_ns {
            self.credit_ns = self
                .credit_ns
                .saturating_add(now_ns.saturating_sub(t))
                .min(self.cap_ns);
        }
        self.last_ns = Some(self.last_ns.map_or(now_ns, |t| t.max(now_ns)));
        self.credit_ns >= self.min_interval_ns
    }

    fn spend(&mut self) {
        self.credit_ns -= self.min_interval_ns;
    }

    /// A validated frame arrived at `now_ns`. On [`Offer::Publish`] the
    /// caller publishes `frame` now (and the limiter counts it as published).
    pub fn offer(&mut self, frame: &LandmarkFrame, now_ns: u64) -> Offer {
        if self.due(now_ns) && self.pending.is_none() {
            self.spend();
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
        if self.due(now_ns) && self.pending.is_some() {
            self.spend();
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
        let mut r = RateLimiter::new(100.0, 1);
        assert_eq!(r.min_interval_ns(), 10 * MS);
        for k in 0..10 {
            assert_eq!(r.offer(&f(k), 1_000 * MS + k * 25 * MS), Offer::Publish);
        }
        assert!(!r.holding());
        assert_eq!(r.take_due(2_000 * MS), None);
    }

    #[test]
    fn a_flood_is_thinned_and_the_newest_wins() {
        let mut r = RateLimiter::new(100.0, 1);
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
    fn a_burst_passes_up_to_its_size_and_the_rate_holds_after_it() {
        let mut r = RateLimiter::new(100.0, 3);
        let t0 = 1_000 * MS;
        // three frames arriving together after a stall go out at once
        for k in 0..3 {
            assert_eq!(r.offer(&f(k), t0 + k * 100_000), Offer::Publish);
        }
        assert_eq!(r.offer(&f(3), t0 + 400_000), Offer::Held);
        assert_eq!(r.take_due(t0 + 5 * MS), None);
        assert_eq!(r.take_due(t0 + 10 * MS).map(|f| f.header.stamp_ns), Some(3));
        // a sustained flood at 1 kHz gets 100 per second through
        let mut published = 0;
        for k in 0..1000u64 {
            let now = t0 + 1_000 * MS + k * MS;
            if r.offer(&f(10 + k), now) == Offer::Publish || r.take_due(now).is_some() {
                published += 1;
            }
        }
        assert!((100..=103).contains(&published), "{published}");
    }

    #[test]
    fn a_held_frame_goes_before_a_newer_offer_can_overtake_it() {
        let mut r = RateLimiter::new(100.0, 1);
        let t0 = 1_000 * MS;
        assert_eq!(r.offer(&f(1), t0), Offer::Publish);
        assert_eq!(r.offer(&f(2), t0 + MS), Offer::Held);
        // long after: a new frame replaces the held one (the newest wins)
        // instead of both going out back to back
        assert_eq!(r.offer(&f(3), t0 + 50 * MS), Offer::Replaced);
        assert_eq!(r.take_due(t0 + 50 * MS).map(|f| f.header.stamp_ns), Some(3));
    }
}
