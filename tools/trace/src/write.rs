//! Writing a trace as MCAP, one message at a time (the recorder) or whole.

use crate::foxglove::{self, VIEW_ENCODING, VIEW_HZ, VIEW_SCHEMA_ENCODING};
use crate::{
    MAX_METADATA, MAX_PAYLOAD, MAX_SERVICES, MESSAGE_ENCODING, PROFILE, SCENARIO_METADATA,
    SCHEMA_ENCODING, ServiceEntry, payload::schema_data,
};
use rt_config::FieldDimensions;
use shared_types::{FusedPose, Pose2d, TruthPose, names};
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
/// finished (the writer was killed) lacks its footer and is refused by the
/// reader.
pub struct TraceWriter<W: Write + Seek> {
    w: mcap::Writer<W>,
    channels: Vec<Channel>,
    view: Option<View>,
}

/// One pose channel of the view: the service it follows, its channel, and
/// the time of its newest message.
struct PoseView {
    service: u16,
    channel: u16,
    pick: Pick,
    entry: ServiceEntry,
    last_ns: Option<u64>,
    sequence: u32,
}

/// The pose of a message of a service, if it has a finite one.
type Pick = fn(&ServiceEntry, &[u8]) -> Option<Pose2d>;

/// The Foxglove view being written.
struct View {
    field: FieldDimensions,
    /// The field scene's channel, until the scene is written.
    scene: Option<u16>,
    poses: Vec<PoseView>,
}

fn fused(e: &ServiceEntry, b: &[u8]) -> Option<Pose2d> {
    crate::decode::<FusedPose>(e, b).ok().map(|m| m.pose)
}

fn truth(e: &ServiceEntry, b: &[u8]) -> Option<Pose2d> {
    crate::decode::<TruthPose>(e, b).ok().map(|m| m.pose)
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
                let mut add = |topic: &str, schema: &str| -> Result<u16, String> {
                    let id = w
                        .add_schema(schema, VIEW_SCHEMA_ENCODING, &foxglove::schema(schema))
                        .map_err(e)?;
                    w.add_channel(id, topic, VIEW_ENCODING, &BTreeMap::new())
                        .map_err(e)
                };
                let scene = Some(add(foxglove::FIELD_TOPIC, "foxglove.SceneUpdate")?);
                let mut poses = Vec::new();
                for (i, s) in services.iter().enumerate() {
                    let (topic, pick): (&str, Pick) = match s.name.as_str() {
                        names::POSE if s.carries::<FusedPose>() => (foxglove::POSE_TOPIC, fused),
                        names::TRUTH if s.carries::<TruthPose>() => (foxglove::TRUTH_TOPIC, truth),
                        _ => continue,
                    };
                    poses.push(PoseView {
                        service: i as u16,
                        channel: add(topic, "foxglove.PoseInFrame")?,
                        pick,
                        entry: s.clone(),
                        last_ns: None,
                        sequence: 0,
                    });
                }
                Some(View {
                    field: *field,
                    scene,
                    poses,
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
        let Some(view) = self.view.as_mut() else {
            return Ok(());
        };
        let e = |e: mcap::McapError| format!("writing the trace: {e}");
        let header = |channel_id, sequence| mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time: timestamp_ns,
            publish_time: timestamp_ns,
        };
        if let Some(channel) = view.scene.take() {
            let scene = foxglove::field_scene(&view.field, timestamp_ns);
            self.w
                .write_to_known_channel(&header(channel, 0), &scene)
                .map_err(e)?;
        }
        for p in view.poses.iter_mut().filter(|p| p.service == service) {
            let due = p
                .last_ns
                .is_none_or(|t| timestamp_ns >= t.saturating_add(1_000_000_000 / VIEW_HZ));
            let Some(json) = due
                .then(|| (p.pick)(&p.entry, payload))
                .flatten()
                .and_then(|pose| foxglove::pose_in_frame(&pose, timestamp_ns))
            else {
                continue;
            };
            self.w
                .write_to_known_channel(&header(p.channel, p.sequence), &json)
                .map_err(e)?;
            p.last_ns = Some(timestamp_ns);
            p.sequence = p.sequence.wrapping_add(1);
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

    /// Writes the summary and the footer; the writer back.
    pub fn finish(mut self) -> Result<W, String> {
        self.w
            .finish()
            .map_err(|e| format!("finishing the trace: {e}"))?;
        Ok(self.w.into_inner())
    }
}
