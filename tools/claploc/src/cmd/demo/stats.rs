//! What the demo measures while it runs: latency from the headers, the
//! services' health reports, and CPU and memory of their processes from
//! `/proc`.

use hdrhistogram::Histogram;
use shared_types::Health;
use std::collections::VecDeque;

/// Origins (`origin_ns`) of the samples the demo published recently, per
/// kind, to tell which input started a fused pose's chain. Only the first
/// pose of an origin reflects it (later ones with the same origin continue
/// the chain: the verifier's answer carries the newest frame it pooled),
/// and a frame is reflected only when clap-local made a valid estimate of
/// it (a frame without one changes no pose at once).
#[derive(Debug, Default)]
pub struct Origins {
    /// (origin, already reflected by a pose).
    imu: VecDeque<(u64, bool)>,
    /// (origin, valid local estimate seen, already reflected by a pose).
    frames: VecDeque<(u64, bool, bool)>,
}

/// Which input a fused pose came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// An IMU sample (through inekf's odometry).
    Imu,
    /// A landmark frame (through intake, clap-local and the local estimate).
    Landmarks,
}

/// IMU origins kept (4 s at 500 Hz: longer than any chain takes).
const KEEP_IMU: usize = 2048;
/// Frame origins kept.
const KEEP_FRAMES: usize = 256;

impl Origins {
    /// Notes an IMU sample's origin.
    pub fn imu(&mut self, origin_ns: u64) {
        if self.imu.len() == KEEP_IMU {
            self.imu.pop_front();
        }
        self.imu.push_back((origin_ns, false));
    }

    /// Notes a detections frame's origin.
    pub fn frame(&mut self, origin_ns: u64) {
        if self.frames.len() == KEEP_FRAMES {
            self.frames.pop_front();
        }
        self.frames.push_back((origin_ns, false, false));
    }

    /// Notes a valid local estimate made from the frame of `origin_ns`.
    pub fn estimated(&mut self, origin_ns: u64) {
        if let Ok(i) = self.frames.binary_search_by_key(&origin_ns, |f| f.0) {
            self.frames[i].1 = true;
        }
    }

    /// The kind of input whose sample `origin_ns` a pose reflects first;
    /// `None` for a later pose of the same origin, a frame without a valid
    /// estimate, or an origin that is not one of ours.
    pub fn classify(&mut self, origin_ns: u64) -> Option<Source> {
        // Published in increasing monotonic time: sorted, binary search.
        if let Ok(i) = self.frames.binary_search_by_key(&origin_ns, |f| f.0) {
            let f = &mut self.frames[i];
            let first = f.1 && !f.2;
            f.2 = true;
            first.then_some(Source::Landmarks)
        } else if let Ok(i) = self.imu.binary_search_by_key(&origin_ns, |f| f.0) {
            let first = !self.imu[i].1;
            self.imu[i].1 = true;
            first.then_some(Source::Imu)
        } else {
            None
        }
    }
}

/// Latency percentiles, ns.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Percentiles {
    /// Samples.
    pub count: u64,
    /// Median.
    pub p50: u64,
    /// 90th percentile.
    pub p90: u64,
    /// 99th percentile.
    pub p99: u64,
    /// Largest.
    pub max: u64,
}

/// A latency histogram, 1 ns .. 60 s, 3 significant digits.
pub struct Latency {
    hist: Histogram<u64>,
}

impl Latency {
    /// An empty histogram.
    pub fn new() -> Self {
        Self {
            // Constant bounds hdrhistogram accepts (low >= 1, high >= 2 low).
            hist: Histogram::new_with_bounds(1, 60_000_000_000, 3)
                .expect("valid constant histogram bounds"),
        }
    }

    /// Records one latency, ns (saturating at the upper bound).
    pub fn record(&mut self, ns: u64) {
        self.hist.saturating_record(ns.max(1));
    }

    /// Forgets every sample.
    pub fn clear(&mut self) {
        self.hist.reset();
    }

    /// The percentiles (zeros when empty).
    pub fn percentiles(&self) -> Percentiles {
        if self.hist.is_empty() {
            return Percentiles::default();
        }
        Percentiles {
            count: self.hist.len(),
            p50: self.hist.value_at_quantile(0.5),
            p90: self.hist.value_at_quantile(0.9),
            p99: self.hist.value_at_quantile(0.99),
            max: self.hist.max(),
        }
    }
}

impl Default for Latency {
    fn default() -> Self {
        Self::new()
    }
}

/// Health of one service over the whole run, across its restarts (a
/// restarted process counts from zero again; what its predecessors counted
/// is kept).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ServiceHealth {
    /// Reports received.
    pub reports: u64,
    /// Cycles, all processes of this service.
    pub cycles: u64,
    /// Deadline misses, all processes.
    pub deadline_misses: u64,
    /// Longest cycle seen, ns.
    pub worst_cycle_ns: u64,
    /// Inputs lost (sequence gaps), all processes.
    pub drops: u64,
    /// Inputs rejected, all reasons, all processes.
    pub rejected: u64,
    /// Resident memory in the last report, bytes.
    pub rss_bytes: u64,
    /// Nominal period, ns.
    pub period_ns: u64,
    last: Option<(u64, u64, u64, u64)>,
    base: (u64, u64, u64, u64),
}

impl ServiceHealth {
    /// Takes one report.
    pub fn update(&mut self, h: &Health) {
        let now = (
            h.cycles,
            h.deadline_misses,
            h.drops,
            h.rejected.iter().sum::<u64>(),
        );
        if let Some(last) = self.last
            && now.0 < last.0
        {
            // a new process: its predecessor's counts stay
            self.base = (
                self.base.0 + last.0,
                self.base.1 + last.1,
                self.base.2 + last.2,
                self.base.3 + last.3,
            );
        }
        self.last = Some(now);
        self.reports += 1;
        self.cycles = self.base.0 + now.0;
        self.deadline_misses = self.base.1 + now.1;
        self.drops = self.base.2 + now.2;
        self.rejected = self.base.3 + now.3;
        self.worst_cycle_ns = self.worst_cycle_ns.max(h.worst_cycle_ns);
        self.rss_bytes = h.rss_bytes;
        self.period_ns = h.period_ns;
    }
}

/// CPU time of a process (user + system), clock ticks, from
/// `/proc/<pid>/stat`; `None` when it is gone.
pub fn cpu_ticks(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    parse_stat_cpu(&text)
}

/// utime + stime of a `/proc/<pid>/stat` line (fields 14 and 15; the
/// command name in field 2 may contain spaces and parentheses, so fields
/// are counted after its closing parenthesis).
fn parse_stat_cpu(text: &str) -> Option<u64> {
    let rest = &text[text.rfind(')')? + 1..];
    let mut fields = rest.split_ascii_whitespace();
    // rest starts at field 3 (state): utime is field 14, index 11
    let utime: u64 = fields.nth(11)?.parse().ok()?;
    let stime: u64 = fields.next()?.parse().ok()?;
    Some(utime + stime)
}

/// Clock ticks per second of `/proc` CPU times.
pub fn ticks_per_second() -> f64 {
    // SAFETY: plain sysconf query.
    let t = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if t > 0 { t as f64 } else { 100.0 }
}

/// Resident and peak resident memory of a process, bytes (`VmRSS`,
/// `VmHWM` of `/proc/<pid>/status`).
pub fn memory(pid: u32) -> Option<(u64, u64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    parse_status_memory(&text)
}

fn parse_status_memory(text: &str) -> Option<(u64, u64)> {
    let kb = |key: &str| -> Option<u64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        line[key.len()..]
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()
    };
    Some((kb("VmRSS:")? * 1024, kb("VmHWM:")? * 1024))
}

/// CPU and memory of one service over the measurement, across restarts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ProcessUsage {
    /// CPU ticks of earlier processes of this service (up to their last sample).
    done_ticks: u64,
    /// The current process: pid, ticks at its first sample, ticks at the last.
    current: Option<(u32, u64, u64)>,
    /// Largest resident memory seen, bytes.
    pub peak_rss: u64,
    /// Resident memory at the last sample, bytes.
    pub rss: u64,
    sampled: bool,
}

impl ProcessUsage {
    /// Samples the service's process `pid` (its current one, or `None`
    /// while it is down). The first sample of a process is its baseline,
    /// so CPU used before the measurement started does not count.
    pub fn sample(&mut self, pid: Option<u32>) {
        let Some(pid) = pid else { return };
        if let Some((cur, first, last)) = self.current
            && cur != pid
        {
            self.done_ticks += last - first;
            self.current = None;
        }
        if let Some(ticks) = cpu_ticks(pid) {
            match &mut self.current {
                Some((_, _, last)) => *last = ticks.max(*last),
                None => {
                    // the measurement starts at the first sample; a process
                    // started later (a restart) counts from its start
                    let base = if self.sampled { 0 } else { ticks };
                    self.current = Some((pid, base, ticks));
                }
            }
        }
        self.sampled = true;
        if let Some((rss, hwm)) = memory(pid) {
            self.rss = rss;
            self.peak_rss = self.peak_rss.max(hwm);
        }
    }

    /// CPU ticks used since the first sample.
    pub fn ticks(&self) -> u64 {
        self.done_ticks + self.current.map_or(0, |(_, first, last)| last - first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn origins_tell_frames_from_imu() {
        let mut o = Origins::default();
        for k in 0..3000 {
            o.imu(1000 + 2 * k);
        }
        o.frame(1001);
        o.frame(5001);
        o.frame(5003);
        o.estimated(5001);
        assert_eq!(o.classify(5001), Some(Source::Landmarks));
        assert_eq!(o.classify(5001), None, "only the first pose of an origin");
        assert_eq!(o.classify(5003), None, "no valid estimate of that frame");
        o.estimated(5003);
        assert_eq!(o.classify(5003), None, "a later pose does not reflect it");
        assert_eq!(o.classify(1000 + 2 * 2999), Some(Source::Imu));
        assert_eq!(o.classify(1000 + 2 * 2999), None);
        assert_eq!(o.classify(1000), None, "forgotten: older than KEEP_IMU");
        assert_eq!(o.classify(7), None);
    }

    #[test]
    fn latency_percentiles() {
        let mut l = Latency::new();
        assert_eq!(l.percentiles(), Percentiles::default());
        for us in 1..=100u64 {
            l.record(us * 1000);
        }
        let p = l.percentiles();
        assert_eq!(p.count, 100);
        assert!((49_900..=50_100).contains(&p.p50), "{p:?}");
        assert!((98_900..=99_100).contains(&p.p99), "{p:?}");
        assert!((99_900..=100_100).contains(&p.max), "{p:?}");
        l.clear();
        assert_eq!(l.percentiles().count, 0);
    }

    #[test]
    fn health_accumulates_across_a_restart() {
        let mut s = ServiceHealth::default();
        let h = |cycles, misses, worst| {
            let mut rejected = [0; shared_types::MAX_REJECT_REASONS];
            rejected[2] = 1;
            Health {
                cycles,
                deadline_misses: misses,
                worst_cycle_ns: worst,
                rejected,
                ..Health::default()
            }
        };
        s.update(&h(100, 1, 5_000));
        s.update(&h(600, 2, 4_000));
        s.update(&h(50, 0, 9_000)); // restarted
        assert_eq!((s.cycles, s.deadline_misses, s.rejected), (650, 2, 2));
        assert_eq!(s.worst_cycle_ns, 9_000);
        assert_eq!(s.reports, 3);
    }

    #[test]
    fn proc_parsing() {
        let stat = "4242 (claploc-fu (x)) S 1 2 3 4 5 6 7 8 9 10 111 22 0 0 20 0 1 0";
        assert_eq!(parse_stat_cpu(stat), Some(133));
        assert_eq!(parse_stat_cpu("garbage"), None);
        let status = "Name:\tx\nVmHWM:\t    2048 kB\nVmRSS:\t    1024 kB\n";
        assert_eq!(
            parse_status_memory(status),
            Some((1024 * 1024, 2048 * 1024))
        );
        let me = std::process::id();
        assert!(cpu_ticks(me).is_some());
        let (rss, hwm) = memory(me).unwrap();
        assert!(rss > 0 && hwm >= rss);
    }
}
