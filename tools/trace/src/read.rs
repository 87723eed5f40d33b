//! Reading a trace from MCAP bytes, record by record, every record checked.
//!
//! The records of the file, and of each chunk, are framed here (opcode,
//! length, body), so an error names the byte offset of the record (in a
//! chunk: of the chunk, and of the record in its uncompressed bytes); their
//! bodies are parsed by the `mcap` crate. Chunks are decompressed here, into
//! at most their declared size (at most [`MAX_CHUNK`]), and their CRC is
//! checked: a hostile length never makes the reader reserve more.

use crate::foxglove::{VIEW_ENCODING, VIEW_PREFIX, VIEW_SCHEMA_ENCODING};
use crate::{
    BYTE_ORDER, MAX_METADATA, MAX_PAYLOAD, MAX_SERVICES, MESSAGE_ENCODING, SCENARIO_METADATA,
    SCHEMA_ENCODING, ServiceEntry, Trace, TraceError, TraceRecord,
};
use mcap::records::{Record, op};
use std::collections::HashMap;

/// Largest chunk (uncompressed) read; a trace's are 1 MiB.
const MAX_CHUNK: u64 = 64 << 20;

/// A schema read: the type name, size and alignment it describes.
#[derive(PartialEq)]
struct Schema {
    name: String,
    size: u32,
    align: u32,
}

#[derive(Default)]
struct Reader {
    schemas: HashMap<u16, Schema>,
    /// The Foxglove view's schemas and channels: skipped.
    view_schemas: std::collections::HashSet<u16>,
    view_channels: std::collections::HashSet<u16>,
    /// Channel id -> (service index, schema id).
    channels: HashMap<u16, (usize, u16)>,
    services: Vec<ServiceEntry>,
    records: Vec<TraceRecord>,
    metadata: Option<String>,
}

fn schema(id: u16, name: &str, encoding: &str, data: &[u8]) -> Result<Schema, String> {
    let ctx = |what: String| format!("schema {id} ({name}): {what}");
    if id == 0 {
        return Err(ctx("id 0 is reserved".into()));
    }
    if name.is_empty() {
        return Err(ctx("no type name".into()));
    }
    if encoding != SCHEMA_ENCODING {
        return Err(ctx(format!(
            "encoding {encoding:?}, not a claploc message layout ({SCHEMA_ENCODING:?}): not a claploc trace"
        )));
    }
    let v: serde_json::Value =
        serde_json::from_slice(data).map_err(|e| ctx(format!("the layout is not JSON: {e}")))?;
    let field = |key: &str| {
        v.get(key)
            .ok_or_else(|| ctx(format!("the layout has no {key:?}")))
    };
    let number = |key: &str| -> Result<u32, String> {
        field(key)?
            .as_u64()
            .and_then(|n| u32::try_from(n).ok())
            .ok_or_else(|| ctx(format!("the layout's {key:?} is not a u32")))
    };
    if field("type_name")?.as_str() != Some(name) {
        return Err(ctx(format!(
            "the layout describes {}, not the schema's type",
            field("type_name")?
        )));
    }
    let order = field("byte_order")?;
    if order.as_str() != Some(BYTE_ORDER) {
        return Err(ctx(format!(
            "byte order {order}; this build's messages are {BYTE_ORDER}-endian"
        )));
    }
    let (size, align) = (number("size")?, number("align")?);
    if size == 0 || size as usize > MAX_PAYLOAD {
        return Err(ctx(format!(
            "payload size {size}, must be 1..={MAX_PAYLOAD}"
        )));
    }
    if !align.is_power_of_two() || align > 4096 {
        return Err(ctx(format!(
            "alignment {align} is not a power of two <= 4096"
        )));
    }
    Ok(Schema {
        name: name.to_string(),
        size,
        align,
    })
}

impl Reader {
    /// Takes one record of the data section (or of a chunk in it).
    fn take(&mut self, record: Record<'_>) -> Result<(), String> {
        match record {
            Record::Schema { header, .. } if header.encoding == VIEW_SCHEMA_ENCODING => {
                if header.id == 0 || self.schemas.contains_key(&header.id) {
                    return Err(format!(
                        "schema {} ({}): id 0 or taken by a message layout",
                        header.id, header.name
                    ));
                }
                self.view_schemas.insert(header.id);
            }
            Record::Channel(c) if self.view_schemas.contains(&c.schema_id) => {
                if c.message_encoding != VIEW_ENCODING || !c.topic.starts_with(VIEW_PREFIX) {
                    return Err(format!(
                        "channel {} ({}): a {VIEW_SCHEMA_ENCODING} schema outside the view (topics {VIEW_PREFIX}..., encoding {VIEW_ENCODING:?})",
                        c.id, c.topic
                    ));
                }
                if self.channels.contains_key(&c.id) {
                    return Err(format!(
                        "channel {} ({}): id taken by a service",
                        c.id, c.topic
                    ));
                }
                self.view_channels.insert(c.id);
            }
            Record::Message { header, .. } if self.view_channels.contains(&header.channel_id) => {}
            Record::Schema { header, data } => {
                if self.view_schemas.contains(&header.id) {
                    return Err(format!(
                        "schema {} ({}): id taken by a view schema",
                        header.id, header.name
                    ));
                }
                let s = schema(header.id, &header.name, &header.encoding, &data)?;
                match self.schemas.get(&header.id) {
                    Some(old) if *old != s => {
                        return Err(format!(
                            "schema {} ({}) redefined differently",
                            header.id, header.name
                        ));
                    }
                    Some(_) => {}
                    None => {
                        self.schemas.insert(header.id, s);
                    }
                }
            }
            Record::Channel(c) => {
                if self.view_channels.contains(&c.id) {
                    return Err(format!(
                        "channel {} ({}): id taken by the view",
                        c.id, c.topic
                    ));
                }
                let ctx = |what: String| format!("channel {} ({}): {what}", c.id, c.topic);
                if let Some(&(_, schema_id)) = self.channels.get(&c.id) {
                    let service = &self.services[self.channels[&c.id].0];
                    if service.name != c.topic || schema_id != c.schema_id {
                        return Err(ctx(format!(
                            "redefined differently (it was {} with schema {schema_id})",
                            service.name
                        )));
                    }
                    return Ok(());
                }
                if c.message_encoding != MESSAGE_ENCODING {
                    return Err(ctx(format!(
                        "message encoding {:?}, not claploc's ({MESSAGE_ENCODING:?})",
                        c.message_encoding
                    )));
                }
                let Some(s) = self.schemas.get(&c.schema_id) else {
                    return Err(ctx(format!(
                        "schema {} is not defined before it",
                        c.schema_id
                    )));
                };
                if c.topic.is_empty() {
                    return Err(ctx("empty topic".into()));
                }
                if self.services.iter().any(|e| e.name == c.topic) {
                    return Err(ctx("a second channel of this service".into()));
                }
                if self.services.len() == MAX_SERVICES {
                    return Err(ctx(format!("more than {MAX_SERVICES} services")));
                }
                self.channels
                    .insert(c.id, (self.services.len(), c.schema_id));
                self.services.push(ServiceEntry {
                    name: c.topic.clone(),
                    type_name: s.name.clone(),
                    size: s.size,
                    align: s.align,
                });
            }
            Record::Message { header, data } => {
                let Some(&(service, _)) = self.channels.get(&header.channel_id) else {
                    return Err(format!(
                        "message on channel {}, which no channel record defines before it",
                        header.channel_id
                    ));
                };
                let entry = &self.services[service];
                if data.len() != entry.size as usize {
                    return Err(format!(
                        "message {} on {}: {} bytes, its type {} is {}",
                        header.sequence,
                        entry.name,
                        data.len(),
                        entry.type_name,
                        entry.size
                    ));
                }
                self.records.push(TraceRecord {
                    service: service as u16,
                    timestamp_ns: header.log_time,
                    payload: data.into_owned(),
                });
            }
            Record::Metadata(m) if m.name == SCENARIO_METADATA => {
                if self.metadata.is_some() {
                    return Err(format!("a second {SCENARIO_METADATA} metadata record"));
                }
                let Some(h) = m.metadata.get("header") else {
                    return Err(format!(
                        "the {SCENARIO_METADATA} metadata has no \"header\""
                    ));
                };
                if h.len() > MAX_METADATA {
                    return Err(format!(
                        "scenario header of {} bytes, over {MAX_METADATA}",
                        h.len()
                    ));
                }
                self.metadata = Some(h.clone());
            }
            Record::Header(_) => return Err("a second header record".into()),
            Record::Footer(_) => return Err("a footer record inside a chunk".into()),
            Record::Chunk { .. } => return Err("a chunk inside a chunk".into()),
            // indexes, statistics, attachments, other metadata, unknown records
            _ => {}
        }
        Ok(())
    }
}

/// One record's place: offset, opcode, body.
type Frame<'a> = (usize, u8, &'a [u8]);

/// Where the bytes end inside a record (its offset) and what was cut.
type Cut = (usize, String);

/// The records of `bytes` from `pos` on, up to the end or (when
/// `until_footer`) the footer, and where the last one ends. The bytes
/// ending inside a record is a [`Cut`]: an error in a chunk's records
/// (their size is checked, so it is corruption), and in the file the
/// records before it are kept (a recorder killed before it finished).
fn frames(
    bytes: &[u8],
    mut pos: usize,
    until_footer: bool,
) -> Result<(Vec<Frame<'_>>, usize, Option<Cut>), Cut> {
    let mut out = Vec::new();
    loop {
        let at = pos;
        let left = bytes.len() - pos;
        if left == 0 && !until_footer {
            return Ok((out, pos, None));
        }
        let cut = if left < 9 {
            Some(format!(
                "truncated: a record needs 9 bytes of opcode and length, {left} left{}",
                if until_footer {
                    " (no footer: the recording was not finished)"
                } else {
                    ""
                }
            ))
        } else {
            let opcode = bytes[pos];
            let mut len = [0u8; 8];
            len.copy_from_slice(&bytes[pos + 1..pos + 9]);
            let len = u64::from_le_bytes(len);
            let left = (left - 9) as u64;
            if len > left {
                Some(format!(
                    "truncated: a record (opcode {opcode:#04x}) of {len} bytes, {left} left"
                ))
            } else {
                pos += 9;
                out.push((at, opcode, &bytes[pos..pos + len as usize]));
                pos += len as usize;
                if until_footer && opcode == op::FOOTER {
                    return Ok((out, pos, None));
                }
                None
            }
        };
        if let Some(what) = cut {
            return if until_footer {
                Ok((out, at, Some((at, what))))
            } else {
                Err((at, what))
            };
        }
    }
}

/// A chunk's records, uncompressed, their size and CRC checked.
fn uncompress(h: &mcap::records::ChunkHeader, data: &[u8]) -> Result<Vec<u8>, String> {
    // (the decompressors reserve what the header says)
    if h.uncompressed_size > MAX_CHUNK {
        return Err(format!(
            "{} bytes uncompressed, over the {MAX_CHUNK} this reader takes",
            h.uncompressed_size
        ));
    }
    let size = h.uncompressed_size as usize;
    let out = match h.compression.as_str() {
        "" => data.to_vec(),
        "zstd" => zstd::bulk::decompress(data, size).map_err(|e| format!("zstd: {e}"))?,
        "lz4" => {
            use std::io::Read;
            let mut out = Vec::with_capacity(size);
            lz4::Decoder::new(data)
                .and_then(|d| d.take(size as u64 + 1).read_to_end(&mut out))
                .map_err(|e| format!("lz4: {e}"))?;
            out
        }
        other => {
            return Err(format!(
                "compression {other:?}: this reader takes zstd, lz4 or none"
            ));
        }
    };
    if out.len() != size {
        return Err(format!(
            "{} bytes uncompressed, the chunk's header says {size}",
            out.len()
        ));
    }
    if h.uncompressed_crc != 0 && crc32fast::hash(&out) != h.uncompressed_crc {
        return Err(format!(
            "CRC {:08x} of the uncompressed records, the chunk's header says {:08x}",
            crc32fast::hash(&out),
            h.uncompressed_crc
        ));
    }
    Ok(out)
}

pub(crate) fn parse(bytes: &[u8]) -> Result<Trace, TraceError> {
    let err = |at: usize, what: String| TraceError {
        offset: at as u64,
        what,
    };
    let magic = mcap::MAGIC.len();
    if bytes.len() < magic || bytes[..magic] != *mcap::MAGIC {
        return Err(err(
            0,
            "not a trace file: no MCAP magic (\\x89MCAP0\\r\\n)".into(),
        ));
    }
    let (records, end, mut cut) = frames(bytes, magic, true).map_err(|(at, e)| err(at, e))?;
    if cut.is_none() {
        let rest = &bytes[end..];
        if rest.len() < magic && mcap::MAGIC.starts_with(rest) {
            cut = Some((
                end,
                "truncated: the end magic after the footer is cut".into(),
            ));
        } else if rest.len() < magic || rest[..magic] != *mcap::MAGIC {
            return Err(err(end, "no MCAP magic after the footer".into()));
        } else if rest.len() > magic {
            return Err(err(
                end + magic,
                format!("{} bytes after the end magic", rest.len() - magic),
            ));
        }
    }
    let mut r = Reader::default();
    for (i, &(at, opcode, body)) in records.iter().enumerate() {
        if i == 0 && opcode != op::HEADER {
            return Err(err(
                at,
                format!("the first record (opcode {opcode:#04x}) is not a header"),
            ));
        }
        // the summary section repeats what the data section has: framed only
        if opcode == op::DATA_END {
            break;
        }
        let record = mcap::parse_record(opcode, body)
            .map_err(|e| err(at, format!("record (opcode {opcode:#04x}): {e}")))?;
        match record {
            Record::Header(_) if i == 0 => {}
            Record::Chunk { header, data } => {
                let inner =
                    uncompress(&header, &data).map_err(|e| err(at, format!("chunk: {e}")))?;
                let (chunk, _, _) = frames(&inner, 0, false)
                    .map_err(|(k, e)| err(at, format!("chunk, at byte {k} of its records: {e}")))?;
                for (k, opcode, body) in chunk {
                    mcap::parse_record(opcode, body)
                        .map_err(|e| format!("record (opcode {opcode:#04x}): {e}"))
                        .and_then(|rec| r.take(rec))
                        .map_err(|e| err(at, format!("chunk, at byte {k} of its records: {e}")))?;
                }
            }
            other => r.take(other).map_err(|e| err(at, e))?,
        }
    }
    if r.services.is_empty() {
        return Err(match cut {
            Some((at, what)) => err(at, format!("{what}; no channel before it")),
            None => err(bytes.len(), "no channel: the trace holds no service".into()),
        });
    }
    Ok(Trace {
        metadata: r.metadata.unwrap_or_default(),
        services: r.services,
        records: r.records,
        cut: cut.map(|(at, what)| TraceError {
            offset: at as u64,
            what,
        }),
    })
}
