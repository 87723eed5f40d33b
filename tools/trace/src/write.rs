//! Writing a trace as MCAP, one message at a time (the recorder) or whole.

use crate::Payload;
use crate::foxglove::{self, Input, Sources, VIEW_ENCODING, VIEW_SCHEMA_ENCODING};
use crate::{
    MAX_METADATA, MAX_PAYLOAD, MAX_SERVICES, MESSAGE_ENCODING, PROFILE, SCENARIO_METADATA,
    SCHEMA_ENCODING, ServiceEntry, payload::schema_data,
};
use rt_config::FieldDimensions;
use shared_types::{
    Calibration, FusedPose, GlobalEstimate, Health, Hypotheses, LandmarkFrame, LocalEstimate,
    Particles, ResetRequest, TruthPose, names,
};
use std::collections::BTreeMap;
use std::io::{Seek, Write};

/// Target uncompressed chunk size, bytes.
const CHUNK_SIZE: u64 = 1 << 20;

/// One channel being written.
struct Channel {
    id: u16,
    name: String,
    size: usize,
    sequence: u32,
}

/// Writes a trace file: the services' channels and schemas and the
/// metadata at once, then message after message; [`TraceWriter::finish`]
/// writes the summary (indexes, statistics) and the footer. A file not
/// finished (the writer was killed) lacks its footer: the reader takes
/// what is before the cut, the chunks written so far
/// ([`TraceWriter::flush`] writes the current one out).
pub struct TraceWriter<W: Write + Seek> {
    w: mcap::Writer<W>,
    channels: Vec<Channel>,
    view: Option<ViewOut>,
}

/// The Foxglove view being written: the view, its channels' MCAP ids,
/// their sequence numbers, and what each service feeds it.
struct ViewOut {
    view: foxglove::View,
    channels: Vec<u16>,
    sequences: Vec<u32>,
    /// Per service: the view's input kind, `None` for a service it ignores.
    feeds: Vec<Option<Feed>>,
    /// The services, to decode their messages.
    entries: Vec<ServiceEntry>,
    /// The field scene is written at the first message.
    scene_written: bool,
}

/// Which view input a service's messages are.
#[derive(Clone, Copy)]
enum Feed {
    Pose,
    Truth,
    Landmarks,
    Reset,
    Health,
    Hypotheses,
    Local,
    Global,
    Particles,
    Calibration,
}

/// The view's messages of one message of `T` (nothing when it does not
/// decode: the trace's own channel keeps it as it was).
fn feed<T: Payload>(
    view: &mut foxglove::View,
    entry: &ServiceEntry,
    payload: &[u8],
    ts: u64,
    out: &mut dyn FnMut(usize, Vec<u8>),
    input: impl Fn(&T) -> Input<'_>,
) {
    if let Ok(m) = crate::decode::<T>(entry, payload) {
        view.on(input(&m), ts, out);
    }
}

impl Feed {
    fn of(s: &ServiceEntry) -> Option<Feed> {
        Some(match s.name.as_str() {
            names::POSE if s.carries::<FusedPose>() => Feed::Pose,
            names::TRUTH if s.carries::<TruthPose>() => Feed::Truth,
            names::LANDMARKS if s.carries::<LandmarkFrame>() => Feed::Landmarks,
            names::RESET if s.carries::<ResetRequest>() => Feed::Reset,
            names::HEALTH if s.carries::<Health>() => Feed::Health,
            names::HYPOTHESES if s.carries::<Hypotheses>() => Feed::Hypotheses,
            names::LOCAL_ESTIMATE if s.carries::<LocalEstimate>() => Feed::Local,
            names::GLOBAL_ESTIMATE if s.carries::<GlobalEstimate>() => Feed::Global,
            names::PARTICLES if s.carries::<Particles>() => Feed::Particles,
            names::CALIBRATION if s.carries::<Calibration>() => Feed::Calibration,
            _ => return None,
        })
    }
}

fn check_services(services: &[ServiceEntry]) -> Result<(), String> {
    if services.is_empty() || services.len() > MAX_SERVICES {
        return Err(format!(
            "{} services; a trace holds 1..={MAX_SERVICES}",
            services.len()
        ));
    }
    for (i, s) in services.iter().enumerate() {
        if s.name.is_empty() || s.type_name.is_empty() {
            return Err(format!("service {i}: empty name or type name"));
        }
        if s.size == 0 || s.size as usize > MAX_PAYLOAD {
            return Err(format!(
                "service {}: payload size {}, must be 1..={MAX_PAYLOAD}",
                s.name, s.size
            ));
        }
        if !s.align.is_power_of_two() || s.align > 4096 {
            return Err(format!(
                "service {}: alignment {} is not a power of two <= 4096",
                s.name, s.align
            ));
        }
        if services[..i].iter().any(|o| o.name == s.name) {
            return Err(format!("service {} listed twice", s.name));
        }
    }
    Ok(())
}

impl<W: Write + Seek> TraceWriter<W> {
    /// Starts a trace of `services` on `w`, with `metadata` (a scenario
    /// header line, or empty), and with the Foxglove view of `field` when
    /// it is given.
    pub fn new(
        w: W,
        metadata: &str,
        services: &[ServiceEntry],
        field: Option<&FieldDimensions>,
    ) -> Result<Self, String> {
        check_services(services)?;
        if metadata.len() > MAX_METADATA {
            return Err(format!(
                "scenario header of {} bytes, over {MAX_METADATA}",
                metadata.len()
            ));
        }
        let e = |e: mcap::McapError| format!("writing the trace: {e}");
        let mut w = mcap::WriteOptions::new()
            .profile(PROFILE)
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            // compressed on this thread: a recorder stays one thread
            .compression_threads(0)
            .create(w)
            .map_err(e)?;
        // first: a metadata record ends the chunk being written
        if !metadata.is_empty() {
            w.write_metadata(&mcap::records::Metadata {
                name: SCENARIO_METADATA.to_string(),
                metadata: BTreeMap::from([("header".to_string(), metadata.to_string())]),
            })
            .map_err(e)?;
        }
        let mut channels = Vec::with_capacity(services.len());
        for s in services {
            let schema = w
                .add_schema(&s.type_name, SCHEMA_ENCODING, &schema_data(s))
                .map_err(e)?;
            let id = w
                .add_channel(schema, &s.name, MESSAGE_ENCODING, &BTreeMap::new())
                .map_err(e)?;
            channels.push(Channel {
                id,
                name: s.name.clone(),
                size: s.size as usize,
                sequence: 0,
            });
        }
        let view = match field {
            None => None,
            Some(field) => {
                let feeds: Vec<Option<Feed>> = services.iter().map(Feed::of).collect();
                let present = services
                    .iter()
                    .zip(&feeds)
                    .filter(|(_, f)| f.is_some())
                    .map(|(s, _)| s.name.as_str());
                let view = foxglove::View::new(field, Sources::of_services(present));
                let mut ids = Vec::with_capacity(view.channels().len());
                for c in view.channels() {
                    let schema = w
                        .add_schema(c.schema_name, VIEW_SCHEMA_ENCODING, &c.schema)
                        .map_err(e)?;
                    ids.push(
                        w.add_channel(schema, &c.topic, VIEW_ENCODING, &BTreeMap::new())
                            .map_err(e)?,
                    );
                }
                Some(ViewOut {
                    sequences: vec![0; ids.len()],
                    channels: ids,
                    view,
                    feeds,
                    entries: services.to_vec(),
                    scene_written: false,
                })
            }
        };
        Ok(Self { w, channels, view })
    }

    /// The view's messages after a message of `service` at `timestamp_ns`.
    fn write_view(
        &mut self,
        service: u16,
        timestamp_ns: u64,
        payload: &[u8],
    ) -> Result<(), String> {
        let Some(v) = self.view.as_mut() else {
            return Ok(());
        };
        let mut pending: Vec<(usize, Vec<u8>)> = Vec::new();
        if !v.scene_written {
            v.scene_written = true;
            pending.push((0, v.view.field_scene(timestamp_ns)));
        }
        let entry = &v.entries[service as usize];
        let mut out = |id: usize, json: Vec<u8>| pending.push((id, json));
        let ts = timestamp_ns;
        let view = &mut v.view;
        match v.feeds[service as usize] {
            None => {}
            Some(Feed::Pose) => feed(view, entry, payload, ts, &mut out, |m| Input::Pose(m)),
            Some(Feed::Truth) => feed(view, entry, payload, ts, &mut out, |m| Input::Truth(m)),
            Some(Feed::Landmarks) => {
                feed(view, entry, payload, ts, &mut out, |m| Input::Landmarks(m))
            }
            Some(Feed::Reset) => feed(view, entry, payload, ts, &mut out, |m| Input::Reset(m)),
            Some(Feed::Health) => feed(view, entry, payload, ts, &mut out, |m| Input::Health(m)),
            Some(Feed::Hypotheses) => {
                feed(view, entry, payload, ts, &mut out, |m| Input::Hypotheses(m))
            }
            Some(Feed::Local) => feed(view, entry, payload, ts, &mut out, |m| Input::Local(m)),
            Some(Feed::Global) => feed(view, entry, payload, ts, &mut out, |m| Input::Global(m)),
            Some(Feed::Particles) => {
                feed(view, entry, payload, ts, &mut out, |m| Input::Particles(m))
            }
            Some(Feed::Calibration) => feed(view, entry, payload, ts, &mut out, |m| {
                Input::Calibration(m)
            }),
        }
        for (id, json) in pending {
            let header = mcap::records::MessageHeader {
                channel_id: v.channels[id],
                sequence: v.sequences[id],
                log_time: timestamp_ns,
                publish_time: timestamp_ns,
            };
            v.sequences[id] = v.sequences[id].wrapping_add(1);
            self.w
                .write_to_known_channel(&header, &json)
                .map_err(|e| format!("writing the trace: {e}"))?;
        }
        Ok(())
    }

    /// Appends one message of service `service` (an index into the
    /// services given to [`TraceWriter::new`]).
    pub fn write(&mut self, service: u16, timestamp_ns: u64, payload: &[u8]) -> Result<(), String> {
        let Some(c) = self.channels.get_mut(service as usize) else {
            return Err(format!(
                "service index {service}, the trace has {} services",
                self.channels.len()
            ));
        };
        if payload.len() != c.size {
            return Err(format!(
                "message of {}: {} bytes, the service's payload is {}",
                c.name,
                payload.len(),
                c.size
            ));
        }
        let header = mcap::records::MessageHeader {
            channel_id: c.id,
            sequence: c.sequence,
            log_time: timestamp_ns,
            publish_time: timestamp_ns,
        };
        c.sequence = c.sequence.wrapping_add(1);
        self.w
            .write_to_known_channel(&header, payload)
            .map_err(|e| format!("writing the trace: {e}"))?;
        self.write_view(service, timestamp_ns, payload)
    }

    /// Ends the chunk being written and flushes it to the writer: a file
    /// cut after this (the recorder killed) keeps every message so far
    /// ([`crate::Trace::cut`]).
    pub fn flush(&mut self) -> Result<(), String> {
        self.w
            .flush()
            .map_err(|e| format!("flushing the trace: {e}"))
    }

    /// Writes the summary and the footer; the writer back.
    pub fn finish(mut self) -> Result<W, String> {
        self.w
            .finish()
            .map_err(|e| format!("finishing the trace: {e}"))?;
        Ok(self.w.into_inner())
    }
}
