//! The host's monotonic clock, shared by every process of a machine.

/// `CLOCK_MONOTONIC` in nanoseconds: the time base of
/// [`Header::origin_ns`](shared_types::Header::origin_ns) and
/// [`Header::publish_ns`](shared_types::Header::publish_ns). Every process of
/// one machine reads the same clock, so a difference of two stamps from two
/// processes is a latency.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always
    // exists on Linux, so the call cannot fail.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The realtime clock (`CLOCK_REALTIME`, ns since the Unix epoch) and
/// [`monotonic_ns`] read at one instant, as `(realtime, monotonic)`: of a
/// few reads of the realtime clock each between two of the monotonic, the
/// one whose two monotonic reads lie closest, against their middle. A
/// single pair of reads can be split by a preemption (milliseconds on a
/// loaded machine); its difference would be off by as much.
pub fn realtime_and_monotonic_ns() -> (i64, u64) {
    let mut best = (0, 0, u64::MAX);
    for _ in 0..8 {
        let before = monotonic_ns();
        let real = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as i64);
        let after = monotonic_ns();
        let width = after.saturating_sub(before);
        if width < best.2 {
            best = (real, before + width / 2, width);
        }
    }
    (best.0, best.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_two_clocks_are_read_at_one_instant() {
        let (real, mono) = realtime_and_monotonic_ns();
        let (real2, mono2) = realtime_and_monotonic_ns();
        assert!(real > 1_600_000_000_000_000_000, "{real}");
        assert!(mono2 >= mono);
        // the offset between the clocks is the same either time, to well
        // under a millisecond (no step of the realtime clock in between)
        let d = (real2 - mono2 as i64) - (real - mono as i64);
        assert!(d.abs() < 1_000_000, "{d}");
    }

    #[test]
    fn monotonic_never_goes_back() {
        let mut last = monotonic_ns();
        assert!(last > 0);
        for _ in 0..1000 {
            let now = monotonic_ns();
            assert!(now >= last);
            last = now;
        }
    }
}
