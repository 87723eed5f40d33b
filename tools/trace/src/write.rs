//! Writing a trace as MCAP, one message at a time (the recorder) or whole.

use crate::{
    MAX_METADATA, MAX_PAYLOAD, MAX_SERVICES, MESSAGE_ENCODING, PROFILE, SCENARIO_METADATA,
    SCHEMA_ENCODING, ServiceEntry, payload::schema_data,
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
/// finished (the writer was killed) lacks its footer and is refused by the
/// reader.
pub struct TraceWriter<W: Write + Seek> {
    w: mcap::Writer<W>,
    channels: Vec<Channel>,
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
    /// header line, or empty).
    pub fn new(w: W, metadata: &str, services: &[ServiceEntry]) -> Result<Self, String> {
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
        Ok(Self { w, channels })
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
            .map_err(|e| format!("writing the trace: {e}"))
    }

    /// Writes the summary and the footer; the writer back.
    pub fn finish(mut self) -> Result<W, String> {
        self.w
            .finish()
            .map_err(|e| format!("finishing the trace: {e}"))?;
        Ok(self.w.into_inner())
    }
}
