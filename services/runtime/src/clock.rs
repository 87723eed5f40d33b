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

#[cfg(test)]
mod tests {
    use super::*;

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
