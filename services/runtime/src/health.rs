//! Health accounting: cycles, deadline misses, cycle times, rejections by
//! reason, drops and resident memory, reported as [`shared_types::Health`].

use core::cell::Cell;
use shared_types::{Health, MAX_REJECT_REASONS};
use std::fs::File;
use std::os::unix::fs::FileExt;

/// Counters of one service, updated by the event loop and the service.
/// All methods take `&self`, so the service's callback can count rejections
/// while the loop holds the runtime.
#[derive(Debug)]
pub struct HealthCounters {
    period_ns: Cell<u64>,
    cycles: Cell<u64>,
    deadline_misses: Cell<u64>,
    worst_cycle_ns: Cell<u64>,
    recent_worst_cycle_ns: Cell<u64>,
    rejected: Cell<[u64; MAX_REJECT_REASONS]>,
    /// Inputs lost outside the ports (datagrams the kernel dropped).
    lost: Cell<u64>,
}

impl HealthCounters {
    /// Counters for a service with nominal period `period_ns` (0: event
    /// driven without a deadline).
    pub fn new(period_ns: u64) -> Self {
        Self {
            period_ns: Cell::new(period_ns),
            cycles: Cell::new(0),
            deadline_misses: Cell::new(0),
            worst_cycle_ns: Cell::new(0),
            recent_worst_cycle_ns: Cell::new(0),
            rejected: Cell::new([0; MAX_REJECT_REASONS]),
            lost: Cell::new(0),
        }
    }

    /// Counts `n` inputs lost before the service could read them, outside
    /// its ports (a socket's datagrams the kernel dropped); reported in
    /// `Health::drops` with the ports' own.
    pub fn lost(&self, n: u64) {
        self.lost.set(self.lost.get() + n);
    }

    /// The nominal period, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns.get()
    }

    /// Changes the nominal period, ns.
    pub fn set_period_ns(&self, period_ns: u64) {
        self.period_ns.set(period_ns);
    }

    /// Records one cycle that took `duration_ns`; a cycle longer than the
    /// period is a deadline miss.
    pub fn cycle(&self, duration_ns: u64) {
        self.cycles.set(self.cycles.get() + 1);
        if self.period_ns.get() > 0 && duration_ns > self.period_ns.get() {
            self.deadline_misses.set(self.deadline_misses.get() + 1);
        }
        self.worst_cycle_ns
            .set(self.worst_cycle_ns.get().max(duration_ns));
        self.recent_worst_cycle_ns
            .set(self.recent_worst_cycle_ns.get().max(duration_ns));
    }

    /// Adds `n` deadline misses (periodic ticks that passed unserved).
    pub fn missed(&self, n: u64) {
        self.deadline_misses.set(self.deadline_misses.get() + n);
    }

    /// Counts one rejected input under `reason`: a reason of the service's
    /// [`shared_types::reject_reasons!`] enum, or a raw code
    /// (`0..MAX_REJECT_REASONS`; larger codes count under the last).
    pub fn reject(&self, reason: impl Into<usize>) {
        let mut r = self.rejected.get();
        r[reason.into().min(MAX_REJECT_REASONS - 1)] += 1;
        self.rejected.set(r);
    }

    /// Brings the rejections up to a node's own counters: `now[i]` is the
    /// node's count for code `base + i`, `seen` what was taken over before
    /// (the same length, kept by the caller). Nodes count their rejections
    /// themselves (they know no runtime); the service calls this after
    /// each step.
    pub fn take_counts(&self, base: usize, now: &[u64], seen: &mut [u64]) {
        let mut r = self.rejected.get();
        for (i, (n, s)) in now.iter().zip(seen.iter_mut()).enumerate() {
            r[(base + i).min(MAX_REJECT_REASONS - 1)] += n.saturating_sub(*s);
            *s = *n;
        }
        self.rejected.set(r);
    }

    /// Cycles so far.
    pub fn cycles(&self) -> u64 {
        self.cycles.get()
    }

    /// Deadline misses so far.
    pub fn deadline_misses(&self) -> u64 {
        self.deadline_misses.get()
    }

    /// Rejections so far, by reason.
    pub fn rejected(&self) -> [u64; MAX_REJECT_REASONS] {
        self.rejected.get()
    }

    /// Fills a report (everything but the header, which the publisher
    /// stamps) and starts a new interval for the recent worst cycle.
    pub fn report(&self, service: &str, drops: u64, rss_bytes: u64, stamp_ns: u64) -> Health {
        let mut h = Health::default();
        h.set_service(service);
        h.header.stamp_ns = stamp_ns;
        h.cycles = self.cycles.get();
        h.deadline_misses = self.deadline_misses.get();
        h.worst_cycle_ns = self.worst_cycle_ns.get();
        h.recent_worst_cycle_ns = self.recent_worst_cycle_ns.replace(0);
        h.period_ns = self.period_ns.get();
        h.drops = drops + self.lost.get();
        h.rejected = self.rejected.get();
        h.rss_bytes = rss_bytes;
        h
    }
}

/// Reads the resident set size from `/proc/self/statm` through a file kept
/// open, into a stack buffer: no allocation per reading.
#[derive(Debug)]
pub struct RssReader {
    statm: Option<File>,
    page_size: u64,
}

impl RssReader {
    /// Opens `/proc/self/statm` (absent /proc: every reading is 0).
    pub fn new() -> Self {
        // SAFETY: plain sysconf query.
        let page = unsafe { libc::sysconf(libc::_SC_PAGESIZE) };
        Self {
            statm: File::open("/proc/self/statm").ok(),
            page_size: if page > 0 { page as u64 } else { 4096 },
        }
    }

    /// Resident bytes now, 0 when unreadable.
    pub fn rss_bytes(&self) -> u64 {
        let Some(f) = &self.statm else { return 0 };
        let mut buf = [0u8; 128];
        let Ok(n) = f.read_at(&mut buf, 0) else {
            return 0;
        };
        parse_statm_resident(&buf[..n]).map_or(0, |pages| pages * self.page_size)
    }
}

impl Default for RssReader {
    fn default() -> Self {
        Self::new()
    }
}

/// The second field of `statm` (resident pages).
fn parse_statm_resident(text: &[u8]) -> Option<u64> {
    let s = core::str::from_utf8(text).ok()?;
    s.split_ascii_whitespace().nth(1)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycles_misses_and_worst() {
        let h = HealthCounters::new(2_000_000);
        h.cycle(1_000_000);
        h.cycle(3_000_000);
        h.cycle(500_000);
        h.missed(2);
        let r = h.report("inekf", 7, 1234, 99);
        assert_eq!(r.service_name(), "inekf");
        assert_eq!(r.cycles, 3);
        assert_eq!(r.deadline_misses, 3);
        assert_eq!(r.worst_cycle_ns, 3_000_000);
        assert_eq!(r.recent_worst_cycle_ns, 3_000_000);
        assert_eq!((r.drops, r.rss_bytes, r.period_ns), (7, 1234, 2_000_000));
        h.cycle(100);
        let r = h.report("inekf", 7, 1234, 100);
        assert_eq!(r.recent_worst_cycle_ns, 100, "a new interval");
        assert_eq!(r.worst_cycle_ns, 3_000_000);
    }

    #[test]
    fn event_driven_service_has_no_deadline() {
        let h = HealthCounters::new(0);
        h.cycle(u64::MAX / 2);
        assert_eq!(h.deadline_misses(), 0);
    }

    #[test]
    fn rejections_by_reason_with_out_of_range_codes_clamped() {
        let h = HealthCounters::new(0);
        h.reject(0usize);
        h.reject(3usize);
        h.reject(3usize);
        h.reject(10_000usize);
        let r = h.rejected();
        assert_eq!((r[0], r[3], r[MAX_REJECT_REASONS - 1]), (1, 2, 1));
    }

    #[test]
    fn statm_parsing() {
        assert_eq!(parse_statm_resident(b"1000 250 30 1 0 80 0\n"), Some(250));
        assert_eq!(parse_statm_resident(b"1000"), None);
        assert_eq!(parse_statm_resident(b"\xff\xfe"), None);
        assert!(RssReader::new().rss_bytes() > 0, "this process has pages");
    }
}
