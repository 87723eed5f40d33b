//! claploc trace files: every message of chosen services, byte-exact with
//! its header, in a small versioned binary format.
//!
//! # Format, version 1 (all integers little-endian)
//!
//! ```text
//! file header
//!   magic          8 bytes  "CLAPTRC\0"
//!   version        u32      1
//!   service count  u16      1..=64
//!   reserved       u16      0
//!   metadata len   u32      <= 1 MiB
//!   metadata       bytes    UTF-8 (the scenario header line for imported traces, else empty)
//!   per service:
//!     name len     u16, name bytes        e.g. "claploc/imu"
//!     type len     u16, type name bytes   e.g. "claploc::ImuSampleV1" (layout version in the name)
//!     size         u32                    payload size, bytes
//!     align        u32                    payload alignment, bytes
//! records, until the end of the file
//!   service        u16      index into the table above
//!   reserved       u16      0
//!   size           u32      must equal the service's size
//!   timestamp      u64      ns: the message's own publish_ns (recorded) or stamp_ns (imported)
//!   payload        size bytes, the message exactly as it was in shared memory
//! ```
//!
//! Reading never panics: a truncated, corrupted or foreign file gives a
//! [`TraceError`] naming the byte offset and what was wrong there.
#![warn(missing_docs)]

mod convert;
mod payload;

pub use convert::{ImportLoss, from_scenario, to_scenario};
pub use payload::{Payload, decode, encode};

use std::fmt;

/// First bytes of every trace file.
pub const MAGIC: [u8; 8] = *b"CLAPTRC\0";
/// The version this crate writes and reads.
pub const VERSION: u32 = 1;
/// Most services one file may hold.
pub const MAX_SERVICES: usize = 64;
/// Largest metadata block.
pub const MAX_METADATA: usize = 1 << 20;
/// Largest payload (a `Hypotheses` message is 128 KiB).
pub const MAX_PAYLOAD: usize = 1 << 20;
/// Bytes of a record's header.
pub const RECORD_HEADER: usize = 16;

/// One service of a trace: what its payloads are.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceEntry {
    /// Service name (`claploc/imu`).
    pub name: String,
    /// iceoryx2 type name with layout version.
    pub type_name: String,
    /// Payload size, bytes.
    pub size: u32,
    /// Payload alignment, bytes.
    pub align: u32,
}

impl ServiceEntry {
    /// The entry of service `name` carrying `T`.
    pub fn of<T: Payload>(name: &str) -> Self {
        let l = shared_types::layout_of::<T>();
        Self {
            name: name.to_string(),
            type_name: l.type_name.to_string(),
            size: l.size as u32,
            align: l.align as u32,
        }
    }

    /// Whether this entry carries `T` (type name and size equal).
    pub fn carries<T: Payload>(&self) -> bool {
        let l = shared_types::layout_of::<T>();
        self.type_name == l.type_name
            && self.size as usize == l.size
            && self.align as usize == l.align
    }
}

/// One recorded message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TraceRecord {
    /// Index into [`Trace::services`].
    pub service: u16,
    /// ns, see the format.
    pub timestamp_ns: u64,
    /// The message's bytes.
    pub payload: Vec<u8>,
}

/// A whole trace in memory.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Trace {
    /// Free-form metadata (the scenario header line of imported traces).
    pub metadata: String,
    /// The services.
    pub services: Vec<ServiceEntry>,
    /// The records, in file order.
    pub records: Vec<TraceRecord>,
}

/// What is wrong with a trace file, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TraceError {
    /// Byte offset in the file.
    pub offset: u64,
    /// What was found there.
    pub what: String,
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "trace file, byte {}: {}", self.offset, self.what)
    }
}

impl std::error::Error for TraceError {}

struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    fn err(&self, at: usize, what: impl Into<String>) -> TraceError {
        TraceError {
            offset: at as u64,
            what: what.into(),
        }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], TraceError> {
        let left = self.bytes.len() - self.pos;
        if n > left {
            return Err(self.err(
                self.pos,
                format!("truncated: {what} needs {n} bytes, {left} left"),
            ));
        }
        let s = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }

    fn u16(&mut self, what: &str) -> Result<u16, TraceError> {
        let b = self.take(2, what)?;
        Ok(u16::from_le_bytes([b[0], b[1]]))
    }

    fn u32(&mut self, what: &str) -> Result<u32, TraceError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self, what: &str) -> Result<u64, TraceError> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    fn text(&mut self, n: usize, what: &str) -> Result<String, TraceError> {
        let at = self.pos;
        let b = self.take(n, what)?;
        String::from_utf8(b.to_vec()).map_err(|_| self.err(at, format!("{what} is not UTF-8")))
    }
}

impl Trace {
    /// An empty trace of these services.
    pub fn new(metadata: String, services: Vec<ServiceEntry>) -> Self {
        Self {
            metadata,
            services,
            records: Vec::new(),
        }
    }

    /// Index of the service named `name`.
    pub fn service_index(&self, name: &str) -> Option<u16> {
        self.services
            .iter()
            .position(|s| s.name == name)
            .map(|i| i as u16)
    }

    /// The file header's bytes.
    pub fn header_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&VERSION.to_le_bytes());
        out.extend_from_slice(&(self.services.len() as u16).to_le_bytes());
        out.extend_from_slice(&0u16.to_le_bytes());
        out.extend_from_slice(&(self.metadata.len() as u32).to_le_bytes());
        out.extend_from_slice(self.metadata.as_bytes());
        for s in &self.services {
            out.extend_from_slice(&(s.name.len() as u16).to_le_bytes());
            out.extend_from_slice(s.name.as_bytes());
            out.extend_from_slice(&(s.type_name.len() as u16).to_le_bytes());
            out.extend_from_slice(s.type_name.as_bytes());
            out.extend_from_slice(&s.size.to_le_bytes());
            out.extend_from_slice(&s.align.to_le_bytes());
        }
        out
    }

    /// The whole file's bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut out = self.header_bytes();
        for r in &self.records {
            append_record(&mut out, r.service, r.timestamp_ns, &r.payload);
        }
        out
    }

    /// Parses a whole file.
    pub fn from_bytes(bytes: &[u8]) -> Result<Trace, TraceError> {
        let mut c = Cursor { bytes, pos: 0 };
        let magic = c.take(8, "magic")?;
        if magic != MAGIC {
            return Err(c.err(0, "not a claploc trace file (magic is not \"CLAPTRC\\0\")"));
        }
        let at = c.pos;
        let version = c.u32("version")?;
        if version != VERSION {
            return Err(c.err(
                at,
                format!("format version {version}; this build reads version {VERSION}"),
            ));
        }
        let at = c.pos;
        let count = c.u16("service count")? as usize;
        if count == 0 || count > MAX_SERVICES {
            return Err(c.err(
                at,
                format!("service count {count}, must be 1..={MAX_SERVICES}"),
            ));
        }
        let at = c.pos;
        if c.u16("reserved")? != 0 {
            return Err(c.err(at, "reserved header field is not 0"));
        }
        let at = c.pos;
        let meta_len = c.u32("metadata length")? as usize;
        if meta_len > MAX_METADATA {
            return Err(c.err(
                at,
                format!("metadata length {meta_len} over {MAX_METADATA}"),
            ));
        }
        let metadata = c.text(meta_len, "metadata")?;
        let mut services = Vec::with_capacity(count);
        for i in 0..count {
            let at = c.pos;
            let n = c.u16("service name length")? as usize;
            if n == 0 {
                return Err(c.err(at, format!("service {i}: empty name")));
            }
            let name = c.text(n, "service name")?;
            let at = c.pos;
            let n = c.u16("type name length")? as usize;
            if n == 0 {
                return Err(c.err(at, format!("service {i} ({name}): empty type name")));
            }
            let type_name = c.text(n, "type name")?;
            let at = c.pos;
            let size = c.u32("payload size")?;
            if size == 0 || size as usize > MAX_PAYLOAD {
                return Err(c.err(
                    at,
                    format!("service {name}: payload size {size}, must be 1..={MAX_PAYLOAD}"),
                ));
            }
            let at = c.pos;
            let align = c.u32("payload alignment")?;
            if !align.is_power_of_two() || align > 4096 {
                return Err(c.err(
                    at,
                    format!("service {name}: alignment {align} is not a power of two <= 4096"),
                ));
            }
            if services.iter().any(|s: &ServiceEntry| s.name == name) {
                return Err(c.err(at, format!("service {name} listed twice")));
            }
            services.push(ServiceEntry {
                name,
                type_name,
                size,
                align,
            });
        }
        let mut records = Vec::new();
        while c.pos < bytes.len() {
            let start = c.pos;
            let service = c.u16("record service index")?;
            let Some(entry) = services.get(service as usize) else {
                return Err(c.err(
                    start,
                    format!("record: service index {service}, the file has {count} services"),
                ));
            };
            if c.u16("record reserved")? != 0 {
                return Err(c.err(start + 2, "record: reserved field is not 0"));
            }
            let size = c.u32("record size")?;
            if size != entry.size {
                return Err(c.err(
                    start + 4,
                    format!(
                        "record of {}: size {size}, the service's payload is {}",
                        entry.name, entry.size
                    ),
                ));
            }
            let timestamp_ns = c.u64("record timestamp")?;
            let payload = c.take(size as usize, "record payload")?.to_vec();
            records.push(TraceRecord {
                service,
                timestamp_ns,
                payload,
            });
        }
        Ok(Trace {
            metadata,
            services,
            records,
        })
    }

    /// Reads a file.
    pub fn load(path: &std::path::Path) -> Result<Trace, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Trace::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Writes a file.
    pub fn save(&self, path: &std::path::Path) -> Result<(), String> {
        std::fs::write(path, self.to_bytes()).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Counts, rates and gaps per service.
    pub fn info(&self) -> Vec<ServiceInfo> {
        self.services
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let ts: Vec<u64> = self
                    .records
                    .iter()
                    .filter(|r| r.service as usize == i)
                    .map(|r| r.timestamp_ns)
                    .collect();
                ServiceInfo::of(s, &ts)
            })
            .collect()
    }
}

/// Appends one record (the recorder's streaming write).
pub fn append_record(out: &mut Vec<u8>, service: u16, timestamp_ns: u64, payload: &[u8]) {
    out.extend_from_slice(&service.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u32).to_le_bytes());
    out.extend_from_slice(&timestamp_ns.to_le_bytes());
    out.extend_from_slice(payload);
}

/// What `claploc trace info` says about one service.
#[derive(Debug, Clone, PartialEq)]
pub struct ServiceInfo {
    /// The service.
    pub entry: ServiceEntry,
    /// Records.
    pub count: usize,
    /// First and last timestamp, ns.
    pub span_ns: Option<(u64, u64)>,
    /// Mean rate over the span, Hz.
    pub rate_hz: f64,
    /// Median interval, ns.
    pub median_interval_ns: u64,
    /// Longest interval, ns.
    pub max_gap_ns: u64,
    /// Intervals longer than 1.5 median intervals (a sample or more missing).
    pub gaps: usize,
    /// Timestamps going backwards.
    pub backwards: usize,
}

impl ServiceInfo {
    fn of(entry: &ServiceEntry, ts: &[u64]) -> Self {
        let mut d: Vec<u64> = ts.windows(2).map(|w| w[1].saturating_sub(w[0])).collect();
        let backwards = ts.windows(2).filter(|w| w[1] < w[0]).count();
        let max_gap_ns = d.iter().copied().max().unwrap_or(0);
        d.sort_unstable();
        let median = d.get(d.len() / 2).copied().unwrap_or(0);
        let gaps = d
            .iter()
            .filter(|&&x| median > 0 && 2 * x > 3 * median)
            .count();
        let span_ns = ts.first().zip(ts.last()).map(|(a, b)| (*a, *b));
        let rate_hz = match span_ns {
            Some((a, b)) if b > a => (ts.len() - 1) as f64 / ((b - a) as f64 * 1e-9),
            _ => 0.0,
        };
        Self {
            entry: entry.clone(),
            count: ts.len(),
            span_ns,
            rate_hz,
            median_interval_ns: median,
            max_gap_ns,
            gaps,
            backwards,
        }
    }
}

/// Restamps replayed messages: loop `k` shifts `stamp_ns` by
/// `k * period_ns` (a constant per loop, so the time base stays
/// continuous and increasing); `seq` and `publish_ns` are the replaying
/// publisher's own (new `seq` continues across loops), `origin_ns` is
/// cleared so the publisher stamps it as the sensor's.
pub fn restamp(h: &mut shared_types::Header, loop_index: u64, period_ns: u64) {
    h.stamp_ns = h
        .stamp_ns
        .saturating_add(loop_index.saturating_mul(period_ns));
    h.origin_ns = 0;
    h.publish_ns = 0;
}

/// The stamp period of one loop of `trace`'s services `services`: the span
/// of their `stamp_ns` plus the median step, so loop `k + 1`'s first sample
/// follows loop `k`'s last by one ordinary sample interval.
pub fn loop_period_ns(stamps: &[u64]) -> u64 {
    let (Some(min), Some(max)) = (stamps.iter().min(), stamps.iter().max()) else {
        return 0;
    };
    let mut sorted = stamps.to_vec();
    sorted.sort_unstable();
    let mut d: Vec<u64> = sorted
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|&x| x > 0)
        .collect();
    d.sort_unstable();
    let step = d.get(d.len() / 2).copied().unwrap_or(1_000_000);
    max - min + step
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::{ImuSample, LandmarkFrame};

    fn sample() -> Trace {
        let mut t = Trace::new(
            "meta".into(),
            vec![
                ServiceEntry::of::<ImuSample>("claploc/imu"),
                ServiceEntry::of::<LandmarkFrame>("claploc/detections"),
            ],
        );
        for k in 0..10u64 {
            let mut m = ImuSample::default();
            m.header.seq = k;
            m.header.stamp_ns = k * 2_000_000;
            m.gyro = [k as f64, -1.5, f64::MIN_POSITIVE];
            t.records.push(TraceRecord {
                service: 0,
                timestamp_ns: m.header.stamp_ns,
                payload: encode(&m),
            });
        }
        let mut f = LandmarkFrame::default();
        f.header.stamp_ns = 5;
        t.records.push(TraceRecord {
            service: 1,
            timestamp_ns: 5,
            payload: encode(&f),
        });
        t
    }

    #[test]
    fn bytes_round_trip_and_decode() {
        let t = sample();
        let bytes = t.to_bytes();
        let back = Trace::from_bytes(&bytes).unwrap();
        assert_eq!(back, t);
        let m: ImuSample = decode(&back.services[0], &back.records[3].payload).unwrap();
        assert_eq!(m.header.seq, 3);
        assert_eq!(m.gyro, [3.0, -1.5, f64::MIN_POSITIVE]);
        // the wrong type for the service is refused
        let e = decode::<LandmarkFrame>(&back.services[0], &back.records[3].payload).unwrap_err();
        assert!(e.contains("claploc::ImuSampleV1"), "{e}");
    }

    #[test]
    fn errors_name_the_offset() {
        let bytes = sample().to_bytes();
        let e = Trace::from_bytes(&bytes[..bytes.len() - 3]).unwrap_err();
        assert!(e.what.contains("truncated: record payload"), "{e}");
        let header = sample().header_bytes().len();
        let rec = RECORD_HEADER + 80;
        assert_eq!(e.offset as usize, header + 10 * rec + RECORD_HEADER);

        let e = Trace::from_bytes(b"PK\x03\x04 a zip file").unwrap_err();
        assert_eq!(e.offset, 0);
        assert!(e.what.contains("not a claploc trace"));

        let mut v = bytes.clone();
        v[8] = 2;
        let e = Trace::from_bytes(&v).unwrap_err();
        assert_eq!((e.offset, e.what.contains("version 2")), (8, true), "{e}");

        // a record claiming service 7
        let mut v = bytes.clone();
        v[header] = 7;
        let e = Trace::from_bytes(&v).unwrap_err();
        assert_eq!(e.offset as usize, header);
        assert!(e.what.contains("service index 7"), "{e}");

        // a record whose size disagrees with its service
        let mut v = bytes;
        v[header + 4] = 81;
        let e = Trace::from_bytes(&v).unwrap_err();
        assert_eq!(e.offset as usize, header + 4);
        assert!(e.what.contains("size 81"), "{e}");
    }

    #[test]
    fn info_counts_rates_and_gaps() {
        let mut t = sample();
        // a 20 ms hole in the IMU stream
        t.records
            .retain(|r| r.service != 0 || r.timestamp_ns != 6_000_000);
        let info = t.info();
        assert_eq!(info[0].count, 9);
        assert_eq!(info[0].median_interval_ns, 2_000_000);
        assert_eq!(info[0].max_gap_ns, 4_000_000);
        assert_eq!(info[0].gaps, 1);
        assert!((info[0].rate_hz - 8.0 / 0.018).abs() < 1e-9);
        assert_eq!(info[1].count, 1);
        assert_eq!(info[1].rate_hz, 0.0);
    }

    #[test]
    fn restamping_shifts_by_whole_loops() {
        let stamps = [0, 2_000_000, 4_000_000, 6_000_000];
        let p = loop_period_ns(&stamps);
        assert_eq!(p, 8_000_000);
        let mut h = shared_types::Header {
            seq: 9,
            stamp_ns: 6_000_000,
            origin_ns: 1,
            publish_ns: 2,
        };
        restamp(&mut h, 2, p);
        assert_eq!(h.stamp_ns, 22_000_000);
        assert_eq!((h.origin_ns, h.publish_ns), (0, 0));
        assert_eq!(loop_period_ns(&[]), 0);
    }
}
