//! claploc trace files: every message of chosen services, byte-exact with
//! its header, in an MCAP file (<https://mcap.dev>) that any MCAP reader
//! opens.
//!
//! # Layout of a trace in MCAP
//!
//! - One channel per service: the topic is the service name
//!   (`claploc/imu`), the message encoding [`MESSAGE_ENCODING`] (the
//!   message's bytes exactly as they were in shared memory: `#[repr(C)]`,
//!   the byte order of the machine, little-endian on every supported
//!   target).
//! - The channel's schema is named by the message's versioned type name
//!   (`claploc::ImuSampleV1`; the layout version is part of the name), with
//!   encoding [`SCHEMA_ENCODING`]: a JSON object with the type name, `size`,
//!   `align`, `byte_order`, and, for the types of this build, `fields`
//!   (name, offset, size, type of each) and `types` (the same for the
//!   nested types the fields name).
//! - Each message's log and publish time is the trace timestamp: the
//!   message's own `publish_ns` (recorded) or `stamp_ns` (imported); its
//!   MCAP sequence number counts the channel's messages from 0.
//! - The scenario header line of an imported scenario is the metadata
//!   record [`SCENARIO_METADATA`], key `header`.
//! - Chunked (1 MiB), zstd-compressed, with message and chunk indexes and
//!   statistics in the summary.
//! - When the field is known (an imported scenario's header, or the
//!   recorder's config): the Foxglove view ([`foxglove`]), channels under
//!   `/foxglove/` in Foxglove's own types, derived from the trace on
//!   writing and skipped on reading.
//!
//! A file that ends early (its recorder was killed: no footer, a record
//! cut) is read up to the last complete record, and [`Trace::cut`] says
//! where it ends and what was cut.
//!
//! Reading never panics: a corrupted or foreign file gives a
//! [`TraceError`] naming the byte offset of the record (and, inside a
//! chunk, the record's offset in the chunk's uncompressed records and its
//! channel) and what was wrong.
#![warn(missing_docs)]

mod convert;
pub mod foxglove;
mod payload;
mod read;
mod write;

pub use convert::{ImportLoss, from_scenario, to_scenario};
pub use payload::{BYTE_ORDER, Field, Payload, decode, encode, layouts};
pub use write::TraceWriter;

use std::fmt;

/// Schema encoding of a trace's channels: the layout description (JSON).
pub const SCHEMA_ENCODING: &str = "claploc-layout";
/// Message encoding of a trace's channels: the `#[repr(C)]` bytes.
pub const MESSAGE_ENCODING: &str = "claploc-repr-c";
/// Name of the metadata record holding the scenario header line.
pub const SCENARIO_METADATA: &str = "claploc.scenario";
/// The MCAP profile of a trace file.
pub const PROFILE: &str = "claploc";
/// Most services one file may hold.
pub const MAX_SERVICES: usize = 64;
/// Largest scenario header.
pub const MAX_METADATA: usize = 1 << 20;
/// Largest payload (a `Hypotheses` message is 128 KiB).
pub const MAX_PAYLOAD: usize = 1 << 20;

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
    /// Where the file ends early, when it does (its writer was killed before
    /// it finished: no footer, or a record cut): the offset of the record
    /// the bytes end in. `records` are those of every complete record
    /// before it (a recorder writes its chunks out every second).
    pub cut: Option<TraceError>,
}

/// What is wrong with a trace file, and where.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TraceError {
    /// Byte offset in the file (of the record that is wrong, or holds the
    /// wrong one: a chunk).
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

impl Trace {
    /// An empty trace of these services.
    pub fn new(metadata: String, services: Vec<ServiceEntry>) -> Self {
        Self {
            metadata,
            services,
            records: Vec::new(),
            cut: None,
        }
    }

    /// Index of the service named `name`.
    pub fn service_index(&self, name: &str) -> Option<u16> {
        self.services
            .iter()
            .position(|s| s.name == name)
            .map(|i| i as u16)
    }

    /// The field of the trace's scenario header, if it has one.
    pub fn field(&self) -> Option<rt_config::FieldDimensions> {
        if self.metadata.trim().is_empty() {
            return None;
        }
        scenario::Scenario::from_reader(self.metadata.as_bytes(), "trace metadata")
            .ok()
            .map(|s| s.header.field)
    }

    /// Writes the trace as MCAP to `w`, with the Foxglove view when the
    /// metadata names the field.
    pub fn write_to<W: std::io::Write + std::io::Seek>(&self, w: W) -> Result<W, String> {
        let field = self.field();
        let mut t = TraceWriter::new(w, &self.metadata, &self.services, field.as_ref())?;
        for r in &self.records {
            t.write(r.service, r.timestamp_ns, &r.payload)?;
        }
        t.finish()
    }

    /// The whole file's bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, String> {
        self.write_to(std::io::Cursor::new(Vec::new()))
            .map(std::io::Cursor::into_inner)
    }

    /// Parses a whole file; one its writer did not finish gives the
    /// records before the cut, and says where it is ([`Trace::cut`]).
    pub fn from_bytes(bytes: &[u8]) -> Result<Trace, TraceError> {
        read::parse(bytes)
    }

    /// Reads a file.
    pub fn load(path: &std::path::Path) -> Result<Trace, String> {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Trace::from_bytes(&bytes).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Writes a file.
    pub fn save(&self, path: &std::path::Path) -> Result<(), String> {
        let file = std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let w = self
            .write_to(std::io::BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        w.into_inner()
            .map_err(|e| format!("{}: {}", path.display(), e.error()))?
            .sync_all()
            .map_err(|e| format!("{}: {e}", path.display()))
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
    use std::collections::BTreeMap;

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

    /// (offset, opcode) of every top-level record.
    fn records(bytes: &[u8]) -> Vec<(usize, u8)> {
        let mut out = Vec::new();
        let mut pos = 8;
        while pos + 9 <= bytes.len() {
            let mut len = [0u8; 8];
            len.copy_from_slice(&bytes[pos + 1..pos + 9]);
            out.push((pos, bytes[pos]));
            pos += 9 + u64::from_le_bytes(len) as usize;
        }
        out
    }

    #[test]
    fn bytes_round_trip_and_decode() {
        let t = sample();
        let bytes = t.to_bytes().unwrap();
        assert_eq!(&bytes[..8], mcap::MAGIC);
        let back = Trace::from_bytes(&bytes).unwrap();
        assert_eq!(back, t);
        let m: ImuSample = decode(&back.services[0], &back.records[3].payload).unwrap();
        assert_eq!(m.header.seq, 3);
        assert_eq!(m.gyro, [3.0, -1.5, f64::MIN_POSITIVE]);
        // the wrong type for the service is refused
        let e = decode::<LandmarkFrame>(&back.services[0], &back.records[3].payload).unwrap_err();
        assert!(e.contains("claploc::ImuSampleV1"), "{e}");
        // chunked and compressed: the messages are in a zstd chunk
        let chunks: Vec<_> = records(&bytes)
            .into_iter()
            .filter(|r| r.1 == mcap::records::op::CHUNK)
            .collect();
        assert_eq!(chunks.len(), 1);
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
        assert_eq!(summary.chunk_indexes[0].compression, "zstd");
        let stats = summary.stats.expect("statistics");
        assert_eq!((stats.message_count, stats.channel_count), (11, 2));
        // indexed: the other readers find the messages through the summary
        let n = summary.chunk_indexes[0].message_index_offsets.len();
        assert_eq!(n, 2, "a message index per channel");
    }

    #[test]
    fn errors_name_the_offset() {
        let bytes = sample().to_bytes().unwrap();
        let recs = records(&bytes);
        // the end magic cut: every record is there, the cut is named
        let t = Trace::from_bytes(&bytes[..bytes.len() - 3]).unwrap();
        assert_eq!(t.records, sample().records);
        let cut = t.cut.unwrap();
        assert!(cut.what.contains("end magic"), "{cut}");
        assert_eq!(cut.offset as usize, bytes.len() - 8);
        let mut v = bytes.clone();
        let n = v.len();
        v[n - 2] ^= 1;
        let e = Trace::from_bytes(&v).unwrap_err();
        assert!(e.what.contains("no MCAP magic after the footer"), "{e}");
        assert_eq!(e.offset as usize, bytes.len() - 8);

        // cut inside the chunk
        let (chunk, _) = recs
            .iter()
            .copied()
            .find(|r| r.1 == mcap::records::op::CHUNK)
            .unwrap();
        let e = Trace::from_bytes(&bytes[..chunk + 40]).unwrap_err();
        assert_eq!(e.offset as usize, chunk, "{e}");
        assert!(
            e.what.starts_with("truncated: a record (opcode 0x06)"),
            "{e}"
        );

        let e = Trace::from_bytes(b"PK\x03\x04 a zip file").unwrap_err();
        assert_eq!(e.offset, 0);
        assert!(e.what.contains("no MCAP magic"), "{e}");

        // a flipped byte in the compressed chunk: named by the chunk's offset
        let mut v = bytes.clone();
        let at = recs.iter().position(|r| r.0 == chunk).unwrap();
        let end = recs[at + 1].0;
        v[end - 5] ^= 0x55;
        let e = Trace::from_bytes(&v).unwrap_err();
        assert_eq!(e.offset as usize, chunk, "{e}");
        assert!(e.what.starts_with("chunk"), "{e}");
    }

    /// A trace written chunk by chunk (a flush after every 3 messages, as
    /// a recorder's every second), cut anywhere: the records read are the
    /// first ones of the whole, every complete chunk's, and the cut is
    /// named at or before the end; before the first chunk is complete
    /// there is no channel: an error at the cut.
    #[test]
    fn a_cut_file_gives_every_complete_chunk_before_the_cut() {
        let t = sample();
        let mut w =
            TraceWriter::new(std::io::Cursor::new(Vec::new()), "", &t.services, None).unwrap();
        let mut ends = Vec::new();
        for (k, r) in t.records.iter().enumerate() {
            w.write(r.service, r.timestamp_ns, &r.payload).unwrap();
            if k % 3 == 2 {
                w.flush().unwrap();
                ends.push(k + 1);
            }
        }
        let bytes = w.finish().unwrap().into_inner();
        let chunks: Vec<usize> = records(&bytes)
            .into_iter()
            .filter(|r| r.1 == mcap::records::op::CHUNK)
            .map(|r| r.0)
            .collect();
        assert_eq!(chunks.len(), 4, "3 flushed and the last");
        let whole = Trace::from_bytes(&bytes).unwrap();
        assert_eq!((whole.records.len(), whole.cut), (11, None));
        let mut seen = std::collections::BTreeSet::new();
        for len in 8..bytes.len() {
            match Trace::from_bytes(&bytes[..len]) {
                Ok(part) => {
                    let cut = part.cut.expect("a cut file says so");
                    assert!(cut.offset as usize <= len, "{len}: {cut}");
                    assert!(cut.what.starts_with("truncated"), "{cut}");
                    let n = part.records.len();
                    assert_eq!(part.records[..], whole.records[..n], "{len}");
                    // as many as the complete chunks before the cut hold
                    let complete = chunks.iter().filter(|&&c| c < cut.offset as usize).count();
                    let want = if complete > ends.len() {
                        11
                    } else if complete == 0 {
                        0
                    } else {
                        ends[complete - 1]
                    };
                    assert_eq!(n, want, "{len}: {cut}");
                    seen.insert(n);
                }
                Err(e) => {
                    // only before the first chunk (with the channels) is complete
                    assert!(e.offset as usize <= chunks[0], "{len}: {e}");
                    assert!(e.what.contains("no channel before it"), "{e}");
                }
            }
        }
        assert_eq!(seen.into_iter().collect::<Vec<_>>(), [3, 6, 9, 11]);
    }

    /// An MCAP file of one channel, written by the `mcap` crate directly.
    fn foreign(schema_encoding: &str, layout: &str, message: &[u8]) -> Vec<u8> {
        let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
        let s = w
            .add_schema("claploc::ImuSampleV1", schema_encoding, layout.as_bytes())
            .unwrap();
        let c = w
            .add_channel(s, "claploc/imu", MESSAGE_ENCODING, &BTreeMap::new())
            .unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: c,
            sequence: 4,
            log_time: 1,
            publish_time: 1,
        };
        w.write_to_known_channel(&header, message).unwrap();
        w.finish().unwrap();
        w.into_inner().into_inner()
    }

    #[test]
    fn foreign_and_inconsistent_files_are_refused_with_the_channel_named() {
        let layout = |size: u32| {
            format!(
                r#"{{"type_name": "claploc::ImuSampleV1", "size": {size}, "align": 8, "byte_order": "{BYTE_ORDER}"}}"#
            )
        };
        let ok = foreign(SCHEMA_ENCODING, &layout(80), &[0; 80]);
        let t = Trace::from_bytes(&ok).unwrap();
        assert_eq!(t.services[0], ServiceEntry::of::<ImuSample>("claploc/imu"));
        assert_eq!(t.records.len(), 1);

        let e = Trace::from_bytes(&foreign(SCHEMA_ENCODING, &layout(80), &[0; 79])).unwrap_err();
        assert!(e.what.contains("message 4 on claploc/imu: 79 bytes"), "{e}");
        assert!(e.what.contains("claploc::ImuSampleV1 is 80"), "{e}");

        let e = Trace::from_bytes(&foreign("ros2msg", "float64 x", &[0; 80])).unwrap_err();
        assert!(e.what.contains("encoding \"ros2msg\""), "{e}");
        assert!(e.what.contains("schema 1 (claploc::ImuSampleV1)"), "{e}");

        let e = Trace::from_bytes(&foreign(SCHEMA_ENCODING, "{", &[0; 80])).unwrap_err();
        assert!(e.what.contains("not JSON"), "{e}");
    }

    #[test]
    fn the_writer_refuses_what_the_reader_would() {
        let imu = ServiceEntry::of::<ImuSample>("claploc/imu");
        let w = || std::io::Cursor::new(Vec::new());
        let e = TraceWriter::new(w(), "", &[imu.clone(), imu.clone()], None)
            .err()
            .unwrap();
        assert!(e.contains("listed twice"), "{e}");
        let mut t = TraceWriter::new(w(), "", std::slice::from_ref(&imu), None).unwrap();
        let e = t.write(0, 0, &[0; 79]).unwrap_err();
        assert!(e.contains("79 bytes, the service's payload is 80"), "{e}");
        assert!(t.write(1, 0, &[0; 80]).unwrap_err().contains("index 1"));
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
