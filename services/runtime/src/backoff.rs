//! The launcher's restart back-off, from `[runtime] restart_backoff_*`.
//!
//! Pure: the supervisor passes the times, so the policy is tested without
//! sleeping.

use rt_config::RuntimeConfig;
use std::time::Duration;

/// Delay before restarting a child that died: `initial`, doubled after
/// every death in a row up to `max`; a child that ran at least `reset`
/// since its last start starts over at `initial`.
#[derive(Debug, Clone, PartialEq)]
pub struct Backoff {
    initial: Duration,
    max: Duration,
    reset: Duration,
    next: Duration,
}

impl Backoff {
    /// The policy of `config`.
    pub fn new(config: &RuntimeConfig) -> Self {
        let initial = Duration::from_secs_f64(config.restart_backoff_initial_s);
        Self {
            initial,
            max: Duration::from_secs_f64(config.restart_backoff_max_s).max(initial),
            reset: Duration::from_secs_f64(config.restart_backoff_reset_s),
            next: initial,
        }
    }

    /// The child died after running `ran_for` since its last start: how long
    /// to wait before starting it again.
    pub fn after_death(&mut self, ran_for: Duration) -> Duration {
        if ran_for >= self.reset {
            self.next = self.initial;
        }
        let delay = self.next;
        self.next = (self.next * 2).min(self.max);
        delay
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn doubles_up_to_the_maximum_and_resets_after_a_good_run() {
        let config = RuntimeConfig {
            restart_backoff_initial_s: 0.1,
            restart_backoff_max_s: 0.5,
            restart_backoff_reset_s: 10.0,
            ..RuntimeConfig::default()
        };
        let mut b = Backoff::new(&config);
        let short = Duration::from_millis(50);
        let ms = |d: Duration| d.as_millis();
        assert_eq!(ms(b.after_death(short)), 100);
        assert_eq!(ms(b.after_death(short)), 200);
        assert_eq!(ms(b.after_death(short)), 400);
        assert_eq!(ms(b.after_death(short)), 500);
        assert_eq!(ms(b.after_death(short)), 500);
        assert_eq!(ms(b.after_death(Duration::from_secs(10))), 100);
        assert_eq!(ms(b.after_death(short)), 200);
    }
}
