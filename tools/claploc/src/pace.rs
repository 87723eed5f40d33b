//! The pacing of a loop that feeds live services at a fixed tick.

use std::time::{Duration, Instant};

/// How far behind its schedule a loop may fall before it starts again from
/// now instead of catching up tick by tick.
const MAX_LAG: Duration = Duration::from_millis(100);

/// Moves `next_tick` on by `tick` and sleeps until then; when the loop is
/// more than [`MAX_LAG`] behind (the machine was busy), the schedule starts
/// again from now.
pub fn sleep_to_next_tick(next_tick: &mut Instant, tick: Duration) {
    *next_tick += tick;
    let now = Instant::now();
    if *next_tick > now {
        std::thread::sleep(*next_tick - now);
    } else if now - *next_tick > MAX_LAG {
        *next_tick = now;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loop_far_behind_starts_again_from_now() {
        let start = Instant::now();
        let mut next = start - Duration::from_secs(1);
        sleep_to_next_tick(&mut next, Duration::from_millis(2));
        assert!(next >= start, "rescheduled from now");
        let before = next;
        sleep_to_next_tick(&mut next, Duration::from_millis(2));
        assert_eq!(next, before + Duration::from_millis(2));
        assert!(Instant::now() >= next, "slept until the tick");
    }
}
