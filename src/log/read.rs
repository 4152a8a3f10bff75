//! Linear MCAP reading with chunk-CRC validation and structured faults.
//!
//! The file is read from start to end with the `mcap` crate's sans-io
//! [`LinearReader`] (chunks emitted whole), which checks the magic, the data
//! section CRC and the summary section CRC. Every chunk is unpacked by
//! [`mcap::read::ChunkReader`], which always checks the chunk CRC (unless the
//! writer stored 0 = "not computed"); the records of a chunk reach the visitor
//! only after the whole chunk was read and its CRC matched. The summary is not
//! needed: [`read_summary`] reads it separately, only as an accelerator and a
//! cross-check.
//!
//! Damage never panics and never discards what was read before it: the
//! report lists [`Fault`]s, each with the byte offset of the record where it
//! happened and the number of messages delivered before it.
//! - A bad chunk CRC or an undecodable chunk (framing intact) drops that
//!   chunk's messages and reading goes on with the next record.
//! - A truncated file stops reading; if the last, unfinished record is an
//!   uncompressed chunk, its complete records are still delivered (they
//!   cannot be CRC-checked: [`Fault::recovered_unverified`] counts them).
//!   An unfinished compressed chunk is lost whole.
//! - A wrong end magic, data section CRC or summary CRC is reported after all
//!   messages were delivered.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;
use std::fs::File;
use std::io::{self, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use mcap::records::{op, MessageHeader, Record};
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use serde::Serialize;

use super::LogError;

/// Length of the MCAP magic at both ends of a file, in bytes.
const MAGIC_LEN: u64 = 8;
/// Opcode (1 byte) + record length (8 bytes).
const RECORD_PREFIX: u64 = 9;
/// Largest uncompressed chunk accepted, bytes (writers use 1–8 MiB).
const MAX_CHUNK_BYTES: u64 = 1 << 30;
/// Largest accepted compression ratio of a chunk; zstd on sensor logs gives
/// 3–30, on constant data a few hundred.
const MAX_CHUNK_RATIO: u64 = 1024;
/// Uncompressed sizes up to this are always accepted, bytes.
const MIN_CHUNK_LIMIT: u64 = 64 << 20;

/// A schema as first seen in the data section.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SchemaInfo {
    /// Schema id (≥ 1).
    pub id: u16,
    /// Schema name, e.g. `geometry_msgs/msg/PoseStamped`.
    pub name: String,
    /// Schema encoding, e.g. `ros2msg`, `jsonschema`.
    pub encoding: String,
    /// The schema data, byte for byte.
    #[serde(skip)]
    pub data: Vec<u8>,
}

/// A channel as first seen in the data section, with what the reader counted.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ChannelInfo {
    /// Channel id.
    pub id: u16,
    /// Topic name.
    pub topic: String,
    /// Message encoding, e.g. `cdr`, `json`.
    pub message_encoding: String,
    /// Schema id (0 = no schema).
    pub schema_id: u16,
    /// Channel metadata.
    pub metadata: BTreeMap<String, String>,
    /// Messages delivered on this channel.
    pub messages: u64,
    /// Smallest log time seen, nanoseconds.
    pub first_log_time: Option<u64>,
    /// Largest log time seen, nanoseconds.
    pub last_log_time: Option<u64>,
}

/// What went wrong in a damaged file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum FaultKind {
    /// The file ends inside a record, or before the data end record / footer.
    Truncated,
    /// A chunk's CRC does not match its records; its messages were dropped.
    BadChunkCrc {
        /// CRC stored in the chunk.
        saved: u32,
        /// CRC computed from the records.
        calculated: u32,
    },
    /// A chunk could not be unpacked (decompression or record framing error);
    /// its messages were dropped.
    BadChunk {
        /// What the decoder said.
        detail: String,
    },
    /// The data section CRC in the data end record does not match.
    BadDataCrc {
        /// CRC stored in the data end record.
        saved: u32,
        /// CRC computed from the file.
        calculated: u32,
    },
    /// The summary section CRC in the footer does not match.
    BadSummaryCrc {
        /// CRC stored in the footer.
        saved: u32,
        /// CRC computed from the summary section.
        calculated: u32,
    },
    /// The file does not end with the MCAP magic.
    BadEndMagic,
    /// A record is malformed or inconsistent (e.g. a message on an unknown
    /// channel, a redefined channel, an unparsable record).
    Malformed {
        /// What is wrong.
        detail: String,
    },
    /// Reading the file failed part way.
    Io {
        /// The I/O error.
        detail: String,
    },
}

/// One fault found while reading, with where it happened.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Fault {
    /// What went wrong.
    #[serde(flatten)]
    pub kind: FaultKind,
    /// Byte offset of the record where it happened (the file length for a
    /// file that ends between records).
    pub offset: u64,
    /// Messages delivered before this fault (including recovered ones).
    pub messages_before: u64,
    /// Messages dropped because of this fault, where known (a bad chunk).
    pub messages_dropped: Option<u64>,
    /// Messages recovered from an unfinished uncompressed chunk, without a
    /// CRC check (only for [`FaultKind::Truncated`]).
    pub recovered_unverified: u64,
    /// Whether reading stopped here.
    pub stopped: bool,
    /// More about the fault, when there is more to say.
    pub note: Option<String>,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = self.offset;
        match &self.kind {
            FaultKind::Truncated => {
                write!(
                    f,
                    "truncated after {} messages (the file ends inside or before the record at byte {at})",
                    self.messages_before
                )?;
                if self.recovered_unverified > 0 {
                    write!(
                        f,
                        "; {} of them recovered from the unfinished chunk at byte {at} without a CRC check",
                        self.recovered_unverified
                    )?;
                }
                if let Some(note) = &self.note {
                    write!(f, "; {note}")?;
                }
                Ok(())
            }
            FaultKind::BadChunkCrc { saved, calculated } => write!(
                f,
                "bad CRC in chunk at byte {at} (stored {saved:08x}, computed {calculated:08x}): {} messages of that chunk dropped, {} messages before it kept",
                self.messages_dropped.unwrap_or(0),
                self.messages_before
            ),
            FaultKind::BadChunk { detail } => write!(
                f,
                "chunk at byte {at} cannot be read ({detail}): its messages dropped, {} messages before it kept",
                self.messages_before
            ),
            FaultKind::BadDataCrc { saved, calculated } => write!(
                f,
                "data section CRC mismatch in the data end record at byte {at} (stored {saved:08x}, computed {calculated:08x})"
            ),
            FaultKind::BadSummaryCrc { saved, calculated } => write!(
                f,
                "summary section CRC mismatch (stored {saved:08x}, computed {calculated:08x}); all {} messages were read",
                self.messages_before
            ),
            FaultKind::BadEndMagic => write!(
                f,
                "the file does not end with the MCAP magic (at byte {at}); all {} messages before it were read",
                self.messages_before
            ),
            FaultKind::Malformed { detail } => write!(
                f,
                "malformed record at byte {at}: {detail}; stopped after {} messages",
                self.messages_before
            ),
            FaultKind::Io { detail } => write!(
                f,
                "read error at byte {at}: {detail}; stopped after {} messages",
                self.messages_before
            ),
        }
    }
}

/// What a linear read found: header, schemas, channels, counts and faults.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ReadReport {
    /// The file read.
    pub path: PathBuf,
    /// File length in bytes.
    pub file_len: u64,
    /// Header profile (`ros2` for ROS 2 bags, empty for ours).
    pub profile: String,
    /// Header library string.
    pub library: String,
    /// Schemas by id.
    pub schemas: BTreeMap<u16, SchemaInfo>,
    /// Channels by id.
    pub channels: BTreeMap<u16, ChannelInfo>,
    /// Messages delivered.
    pub messages: u64,
    /// Chunks read (good and bad).
    pub chunks: u64,
    /// Chunk compressions seen (`""` = uncompressed).
    pub compressions: BTreeSet<String>,
    /// Attachments in the data section.
    pub attachments: u64,
    /// Metadata records in the data section.
    pub metadata: u64,
    /// Smallest and largest message log time, nanoseconds.
    pub log_time_range: Option<(u64, u64)>,
    /// Faults in file order; empty for an intact file.
    pub faults: Vec<Fault>,
}

impl ReadReport {
    /// Whether any fault was found.
    pub fn damaged(&self) -> bool {
        !self.faults.is_empty()
    }

    /// Whether the file was cut short.
    pub fn truncated(&self) -> bool {
        self.faults
            .iter()
            .any(|f| matches!(f.kind, FaultKind::Truncated))
    }

    /// The schema of a channel, if it has one.
    pub fn schema_of(&self, channel: &ChannelInfo) -> Option<&SchemaInfo> {
        self.schemas.get(&channel.schema_id)
    }
}

/// A message as handed to a [`LogVisitor`].
#[derive(Debug, Clone, Copy)]
pub struct MessageRef<'a> {
    /// The MCAP message header (channel id, sequence, log and publish time in ns).
    pub header: MessageHeader,
    /// The message payload, byte for byte.
    pub data: &'a [u8],
    /// The channel (always known: messages on unknown channels are a fault).
    pub channel: &'a ChannelInfo,
}

/// Receives the content of a log in file order. Every method but
/// [`message`](Self::message) has a default that ignores the item.
pub trait LogVisitor {
    /// A schema seen for the first time.
    ///
    /// # Errors
    /// Any error aborts the read with it.
    fn schema(&mut self, _schema: &SchemaInfo) -> Result<(), LogError> {
        Ok(())
    }
    /// A channel seen for the first time (its schema was visited before).
    ///
    /// # Errors
    /// Any error aborts the read with it.
    fn channel(&mut self, _channel: &ChannelInfo) -> Result<(), LogError> {
        Ok(())
    }
    /// A message.
    ///
    /// # Errors
    /// Any error aborts the read with it.
    fn message(&mut self, message: MessageRef<'_>) -> Result<(), LogError>;
    /// An attachment or metadata record of the data section, parsed.
    ///
    /// # Errors
    /// Any error aborts the read with it.
    fn other(&mut self, _record: &Record<'_>) -> Result<(), LogError> {
        Ok(())
    }
    /// Progress: `done` of `total` bytes read.
    fn progress(&mut self, _done: u64, _total: u64) {}
}

/// A visitor that only counts (the report does the counting).
#[derive(Debug, Default, Clone, Copy)]
pub struct CountOnly;

impl LogVisitor for CountOnly {
    fn message(&mut self, _message: MessageRef<'_>) -> Result<(), LogError> {
        Ok(())
    }
}

/// Why processing a record stopped the walk.
enum Stop {
    /// A fault ends reading.
    Fault(FaultKind),
    /// The visitor failed.
    Visitor(LogError),
}

struct Walk<'v, V: LogVisitor> {
    report: ReadReport,
    visitor: &'v mut V,
    past_data_end: bool,
}

impl<V: LogVisitor> Walk<'_, V> {
    fn malformed(detail: impl Into<String>) -> Stop {
        Stop::Fault(FaultKind::Malformed {
            detail: detail.into(),
        })
    }

    fn add_fault(&mut self, kind: FaultKind, offset: u64, dropped: Option<u64>, stopped: bool) {
        self.report.faults.push(Fault {
            kind,
            offset,
            messages_before: self.report.messages,
            messages_dropped: dropped,
            recovered_unverified: 0,
            stopped,
            note: None,
        });
    }

    /// Handles a schema, channel, message or other data record (top level or
    /// from a verified chunk).
    fn record(&mut self, record: Record<'_>) -> Result<(), Stop> {
        match record {
            Record::Header(h) => {
                self.report.profile = h.profile;
                self.report.library = h.library;
            }
            Record::Schema { header, data } => {
                if header.id == 0 {
                    return Err(Self::malformed("schema with id 0"));
                }
                self.schema(SchemaInfo {
                    id: header.id,
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                })?;
            }
            Record::Channel(c) => {
                if c.schema_id != 0 && !self.report.schemas.contains_key(&c.schema_id) {
                    return Err(Self::malformed(format!(
                        "channel {} (`{}`) refers to unknown schema {}",
                        c.id, c.topic, c.schema_id
                    )));
                }
                self.channel(ChannelInfo {
                    id: c.id,
                    topic: c.topic,
                    message_encoding: c.message_encoding,
                    schema_id: c.schema_id,
                    metadata: c.metadata,
                    messages: 0,
                    first_log_time: None,
                    last_log_time: None,
                })?;
            }
            Record::Message { header, data } => self.message(header, &data)?,
            r @ (Record::Attachment { .. } | Record::Metadata(_)) => {
                if matches!(r, Record::Attachment { .. }) {
                    self.report.attachments += 1;
                } else {
                    self.report.metadata += 1;
                }
                self.visitor.other(&r).map_err(Stop::Visitor)?;
            }
            // Indexes and statistics carry nothing the linear read needs.
            _ => {}
        }
        Ok(())
    }

    /// A schema: new ones go to the visitor; one redefined with other
    /// content is malformed.
    fn schema(&mut self, info: SchemaInfo) -> Result<(), Stop> {
        match self.report.schemas.get(&info.id) {
            Some(old) if *old == info => Ok(()),
            Some(_) => Err(Self::malformed(format!(
                "schema {} redefined with different content",
                info.id
            ))),
            None => {
                self.visitor.schema(&info).map_err(Stop::Visitor)?;
                self.report.schemas.insert(info.id, info);
                Ok(())
            }
        }
    }

    /// A channel: new ones go to the visitor; one redefined with other
    /// content is malformed.
    fn channel(&mut self, info: ChannelInfo) -> Result<(), Stop> {
        match self.report.channels.get(&info.id) {
            Some(old)
                if old.topic == info.topic
                    && old.message_encoding == info.message_encoding
                    && old.schema_id == info.schema_id
                    && old.metadata == info.metadata =>
            {
                Ok(())
            }
            Some(_) => Err(Self::malformed(format!(
                "channel {} redefined with different content",
                info.id
            ))),
            None => {
                self.visitor.channel(&info).map_err(Stop::Visitor)?;
                self.report.channels.insert(info.id, info);
                Ok(())
            }
        }
    }

    /// A message: counted on its channel and in the log's time range, then
    /// handed to the visitor; one on an unknown channel is malformed.
    fn message(&mut self, header: MessageHeader, data: &[u8]) -> Result<(), Stop> {
        let Some(channel) = self.report.channels.get_mut(&header.channel_id) else {
            return Err(Self::malformed(format!(
                "message {} on unknown channel {}",
                header.sequence, header.channel_id
            )));
        };
        let t = header.log_time;
        channel.messages += 1;
        channel.first_log_time = Some(channel.first_log_time.map_or(t, |v| v.min(t)));
        channel.last_log_time = Some(channel.last_log_time.map_or(t, |v| v.max(t)));
        self.report.messages += 1;
        self.report.log_time_range = Some(match self.report.log_time_range {
            None => (t, t),
            Some((a, b)) => (a.min(t), b.max(t)),
        });
        let channel = &self.report.channels[&header.channel_id];
        self.visitor
            .message(MessageRef {
                header,
                data,
                channel,
            })
            .map_err(Stop::Visitor)
    }

    /// Handles one top-level record at `offset`. A bad chunk is recorded as
    /// a fault here and does not stop the walk.
    fn top_level(&mut self, opcode: u8, body: &[u8], offset: u64) -> Result<(), Stop> {
        if opcode == op::DATA_END {
            self.past_data_end = true;
            return Ok(());
        }
        // The summary repeats schemas and channels; it is not re-checked.
        if self.past_data_end {
            return Ok(());
        }
        let record = parse_record(opcode, body).map_err(Self::malformed)?;
        let Record::Chunk { header, data } = record else {
            return self.record(record);
        };
        self.report.chunks += 1;
        self.report.compressions.insert(header.compression.clone());
        // The chunk reader allocates the stated uncompressed size up front:
        // refuse sizes a corrupt header could claim (see MAX_CHUNK_RATIO).
        let compressed = data.len() as u64;
        let plausible = if header.compression.is_empty() {
            header.uncompressed_size <= compressed
        } else {
            header.uncompressed_size
                <= MAX_CHUNK_BYTES.min(
                    compressed
                        .saturating_mul(MAX_CHUNK_RATIO)
                        .max(MIN_CHUNK_LIMIT),
                )
        };
        if !plausible {
            self.add_fault(
                FaultKind::BadChunk {
                    detail: format!(
                        "stated uncompressed size {} bytes is implausible for {compressed} bytes of {} data",
                        header.uncompressed_size,
                        if header.compression.is_empty() { "uncompressed" } else { &header.compression }
                    ),
                },
                offset,
                None,
                false,
            );
            return Ok(());
        }
        // Bounded by the (plausible) stated size: a corrupt record length
        // inside the chunk is an error, not a huge allocation. The whole
        // chunk record (not only its compressed data) must fit: the reader
        // buffers it, and zstd makes a chunk of a few short records larger
        // than its content (tests/regressions.rs).
        let limit =
            usize::try_from(header.uncompressed_size.max(body.len() as u64)).unwrap_or(usize::MAX);
        let records = match unpack_chunk(body, limit, true) {
            Ok(records) => records,
            Err(e) => {
                let kind = match e {
                    ChunkError::Mcap(McapError::BadChunkCrc { saved, calculated }) => {
                        FaultKind::BadChunkCrc { saved, calculated }
                    }
                    ChunkError::Mcap(e) => FaultKind::BadChunk {
                        detail: e.to_string(),
                    },
                    ChunkError::Record(detail) => FaultKind::BadChunk { detail },
                };
                // How many messages are lost, from an unchecked second look.
                let dropped = unpack_chunk(body, limit, false).ok().map(|r| {
                    r.iter()
                        .filter(|r| matches!(r, Record::Message { .. }))
                        .count() as u64
                });
                self.add_fault(kind, offset, dropped, false);
                return Ok(());
            }
        };
        for r in records {
            self.record(r)?;
        }
        Ok(())
    }
}

/// Why a chunk could not be unpacked.
enum ChunkError {
    /// The reader failed (CRC, decompression, framing).
    Mcap(McapError),
    /// A record inside declares a length it does not have.
    Record(String),
}

/// Unpacks one chunk record `body`: decompresses it (zstd, lz4 or none),
/// checks its CRC before anything is returned when `validate` (unless the
/// writer stored 0), and returns its records. Every inner record and the
/// decompressed size are bounded by `limit` bytes.
fn unpack_chunk(
    body: &[u8],
    limit: usize,
    validate: bool,
) -> Result<Vec<Record<'static>>, ChunkError> {
    let options = LinearReaderOptions::default()
        .with_skip_start_magic(true)
        .with_skip_end_magic(true)
        .with_validate_chunk_crcs(validate)
        .with_prevalidate_chunk_crcs(validate)
        .with_record_length_limit(limit);
    let mut reader = LinearReader::new_with_options(options);
    // The reader reads a stream of records: give it this one chunk record.
    let mut prefix = [0u8; RECORD_PREFIX as usize];
    prefix[0] = op::CHUNK;
    prefix[1..].copy_from_slice(&(body.len() as u64).to_le_bytes());
    let mut source = (&prefix[..]).chain(body);
    let mut out = Vec::new();
    while let Some(event) = reader.next_event() {
        match event.map_err(ChunkError::Mcap)? {
            LinearReadEvent::ReadRequest(need) => {
                let n = source
                    .read(reader.insert(need))
                    .map_err(|e| ChunkError::Mcap(e.into()))?;
                reader.notify_read(n);
            }
            LinearReadEvent::Record { opcode, data } => {
                let record = parse_record(opcode, data).map_err(ChunkError::Record)?;
                out.push(record.into_owned());
            }
        }
    }
    Ok(out)
}

/// [`mcap::parse_record`] after checking that every length-prefixed string,
/// byte array and map the record declares fits in its body. The `mcap`
/// crate (through binrw) reserves a declared length before reading it, so a
/// corrupt u32 length in a 600-byte file asked for 2.9 GB (found by the
/// `mcap_read` fuzz target; tests/regressions.rs).
pub(super) fn parse_record(opcode: u8, body: &[u8]) -> Result<Record<'_>, String> {
    check_lengths(opcode, body)?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

/// A record body and the offset read up to.
struct Cur<'a>(&'a [u8], usize);

impl Cur<'_> {
    fn skip(&mut self, n: usize) -> Result<(), String> {
        match self.1.checked_add(n) {
            Some(end) if end <= self.0.len() => {
                self.1 = end;
                Ok(())
            }
            _ => Err(format!(
                "a field of {n} bytes at record byte {} runs past the record's {} bytes",
                self.1,
                self.0.len()
            )),
        }
    }
    fn len<const N: usize>(&mut self) -> Result<usize, String> {
        let at = self.1;
        self.skip(N)?;
        let mut b = [0u8; 8];
        b[..N].copy_from_slice(&self.0[at..at + N]);
        usize::try_from(u64::from_le_bytes(b)).map_err(|e| e.to_string())
    }
    /// A u32-length-prefixed string or byte array.
    fn string(&mut self) -> Result<(), String> {
        let n = self.len::<4>()?;
        self.skip(n)
    }
    /// A u32 byte-length-prefixed map of string pairs.
    fn map(&mut self) -> Result<(), String> {
        let n = self.len::<4>()?;
        let end = self.1.checked_add(n).filter(|e| *e <= self.0.len());
        let Some(end) = end else {
            return Err(format!("a map of {n} bytes runs past the record"));
        };
        let mut inner = Cur(&self.0[..end], self.1);
        while inner.1 < end {
            inner.string()?;
            inner.string()?;
        }
        self.1 = end;
        Ok(())
    }
}

/// Walks the fixed layout of the records that hold strings, maps or byte
/// arrays (MCAP spec), checking each declared length against what is left.
fn check_lengths(opcode: u8, body: &[u8]) -> Result<(), String> {
    let mut c = Cur(body, 0);
    match opcode {
        op::HEADER => {
            c.string()?;
            c.string()
        }
        op::SCHEMA => {
            c.skip(2)?;
            c.string()?;
            c.string()?;
            c.string()
        }
        op::CHANNEL => {
            c.skip(4)?;
            c.string()?;
            c.string()?;
            c.map()
        }
        op::CHUNK => {
            c.skip(8 + 8 + 8 + 4)?;
            c.string()?;
            let n = c.len::<8>()?;
            c.skip(n)
        }
        op::ATTACHMENT => {
            c.skip(8 + 8)?;
            c.string()?;
            c.string()?;
            let n = c.len::<8>()?;
            c.skip(n)
        }
        op::METADATA => {
            c.string()?;
            c.map()
        }
        op::CHUNK_INDEX => {
            c.skip(8 * 4)?;
            let n = c.len::<4>()?;
            c.skip(n)?;
            c.skip(8)?;
            c.string()
        }
        op::STATISTICS => {
            c.skip(8 + 2 + 4 + 4 + 4 + 4 + 8 + 8)?;
            let n = c.len::<4>()?;
            c.skip(n)
        }
        op::METADATA_INDEX => {
            c.skip(8 + 8)?;
            c.string()
        }
        op::ATTACHMENT_INDEX => {
            c.skip(8 * 5)?;
            c.string()?;
            c.string()
        }
        _ => Ok(()),
    }
}

/// Whether every record of the summary section declares only lengths that
/// fit in it (footer → summary start → records up to the footer). False for
/// a file without a readable footer too (then there is no summary to read).
fn summary_lengths_fit(file: &mut File, len: u64) -> bool {
    // Footer: opcode, u64 length, u64 summary start, u64 summary offset
    // start, u32 CRC; then the end magic.
    const FOOTER: u64 = 1 + 8 + 8 + 8 + 4;
    let Some(footer_at) = len.checked_sub(FOOTER + MAGIC_LEN) else {
        return false;
    };
    let mut footer = [0u8; FOOTER as usize];
    if file.seek(SeekFrom::Start(footer_at)).is_err()
        || read_full(file, &mut footer).ok() != Some(footer.len())
    {
        return false;
    }
    let mut start = [0u8; 8];
    start.copy_from_slice(&footer[9..17]);
    let start = u64::from_le_bytes(start);
    if footer[0] != op::FOOTER || start == 0 {
        // No footer (the reader will say so) or no summary: nothing to parse.
        return true;
    }
    if start > footer_at || file.seek(SeekFrom::Start(start)).is_err() {
        return false;
    }
    let mut summary = Vec::new();
    if file
        .take(footer_at - start)
        .read_to_end(&mut summary)
        .is_err()
    {
        return false;
    }
    let mut rest = &summary[..];
    while let Some((&opcode, after)) = rest.split_first() {
        let Some(n) = after
            .get(..8)
            .and_then(|b| <[u8; 8]>::try_from(b).ok())
            .and_then(|b| usize::try_from(u64::from_le_bytes(b)).ok())
        else {
            return false;
        };
        let Some(body) = n.checked_add(8).and_then(|end| after.get(8..end)) else {
            return false;
        };
        if check_lengths(opcode, body).is_err() {
            return false;
        }
        rest = &after[8 + n..];
    }
    true
}

/// Reads `buf.len()` bytes or up to end of file; retries on `Interrupted`.
fn read_full(file: &mut File, buf: &mut [u8]) -> io::Result<usize> {
    let mut done = 0;
    while done < buf.len() {
        match file.read(&mut buf[done..]) {
            Ok(0) => break,
            Ok(n) => done += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(done)
}

/// Checks the start magic; the error names what the file looks like.
fn check_magic(path: &Path, file: &mut File, file_len: u64) -> Result<(), LogError> {
    let mut head = [0u8; MAGIC_LEN as usize];
    let n = read_full(file, &mut head).map_err(|source| LogError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if n == head.len() && head == mcap::MAGIC {
        return Ok(());
    }
    let reason = if file_len == 0 {
        "the file is empty".to_string()
    } else if n < head.len() {
        format!("only {file_len} bytes, shorter than the MCAP magic")
    } else {
        format!(
            "it starts with bytes {:02x?}, not the MCAP magic 89 4d 43 41 50 30 0d 0a",
            head
        )
    };
    Err(LogError::NotMcap {
        path: path.to_path_buf(),
        reason,
    })
}

/// Reads an MCAP file linearly and hands its content to `visitor`.
///
/// # Errors
/// [`LogError::Io`] if the file cannot be opened, [`LogError::NotMcap`] if it
/// does not start with the MCAP magic, and whatever the visitor returns.
/// Damage after the start magic is not an error: it is listed in
/// [`ReadReport::faults`] and everything before it is delivered.
pub fn read_log<V: LogVisitor>(path: &Path, visitor: &mut V) -> Result<ReadReport, LogError> {
    let io_err = |source| LogError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = File::open(path).map_err(io_err)?;
    let file_len = file.metadata().map_err(io_err)?.len();
    check_magic(path, &mut file, file_len)?;
    // The data section CRC covers the start magic: let the reader see it.
    file.seek(SeekFrom::Start(0)).map_err(io_err)?;

    let options = LinearReaderOptions::default()
        .with_emit_chunks(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_record_length_limit(usize::try_from(file_len).unwrap_or(usize::MAX));
    let mut reader = LinearReader::new_with_options(options);
    let mut walk = Walk {
        report: ReadReport::empty(path, file_len),
        visitor,
        past_data_end: false,
    };
    let mut offset = MAGIC_LEN;
    let mut read = ReadProgress::default();
    loop {
        let event = match reader.next_event() {
            None => break,
            Some(Ok(event)) => event,
            Some(Err(e)) => {
                let kind = fault_of(&e, offset, file_len);
                let at = match kind {
                    FaultKind::BadEndMagic => file_len.saturating_sub(MAGIC_LEN),
                    _ => offset,
                };
                let truncated = matches!(kind, FaultKind::Truncated);
                walk.add_fault(kind, at, None, true);
                if truncated {
                    recover_unfinished_chunk(path, offset, &mut walk)?;
                }
                break;
            }
        };
        match event {
            LinearReadEvent::ReadRequest(need) => {
                let buf = reader.insert(need);
                match read_full(&mut file, buf) {
                    Ok(n) => {
                        reader.notify_read(n);
                        read.advance(n, walk.visitor, file_len);
                    }
                    Err(e) => {
                        let detail = e.to_string();
                        walk.add_fault(FaultKind::Io { detail }, offset, None, true);
                        break;
                    }
                }
            }
            LinearReadEvent::Record { opcode, data } => {
                let len = data.len() as u64;
                match walk.top_level(opcode, data, offset) {
                    Ok(()) => {}
                    Err(Stop::Visitor(e)) => return Err(e),
                    Err(Stop::Fault(kind)) => {
                        walk.add_fault(kind, offset, None, true);
                        break;
                    }
                }
                offset += RECORD_PREFIX + len;
            }
        }
    }
    walk.visitor.progress(file_len, file_len);
    Ok(walk.report)
}

/// Bytes read so far, and when the visitor next hears of it (every 4 MiB).
#[derive(Default)]
struct ReadProgress {
    bytes: u64,
    next: u64,
}

impl ReadProgress {
    const STEP: u64 = 1 << 22;

    fn advance<V: LogVisitor>(&mut self, n: usize, visitor: &mut V, file_len: u64) {
        self.bytes += n as u64;
        if self.bytes >= self.next {
            visitor.progress(self.bytes, file_len);
            self.next = self.bytes + Self::STEP;
        }
    }
}

/// The fault a reader error at `offset` of a file of `file_len` bytes
/// stands for.
fn fault_of(e: &McapError, offset: u64, file_len: u64) -> FaultKind {
    match e {
        // A record that claims more bytes than the file has is a
        // truncation only if it runs past the end.
        McapError::RecordTooLarge { len, .. }
            if offset.saturating_add(RECORD_PREFIX).saturating_add(*len) <= file_len =>
        {
            FaultKind::Malformed {
                detail: e.to_string(),
            }
        }
        McapError::UnexpectedEof | McapError::RecordTooLarge { .. } => FaultKind::Truncated,
        McapError::BadMagic => FaultKind::BadEndMagic,
        McapError::BadDataCrc { saved, calculated } => FaultKind::BadDataCrc {
            saved: *saved,
            calculated: *calculated,
        },
        McapError::BadSummaryCrc { saved, calculated } => FaultKind::BadSummaryCrc {
            saved: *saved,
            calculated: *calculated,
        },
        e => FaultKind::Malformed {
            detail: e.to_string(),
        },
    }
}

impl ReadReport {
    /// Nothing read yet of the file at `path` of `file_len` bytes.
    fn empty(path: &Path, file_len: u64) -> Self {
        Self {
            path: path.to_path_buf(),
            file_len,
            profile: String::new(),
            library: String::new(),
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            messages: 0,
            chunks: 0,
            compressions: BTreeSet::new(),
            attachments: 0,
            metadata: 0,
            log_time_range: None,
            faults: Vec::new(),
        }
    }
}

/// After a truncation at `offset`: if the unfinished record is an
/// uncompressed chunk, delivers its complete records (not CRC-checked) and
/// notes how many messages were recovered in the last fault.
fn recover_unfinished_chunk<V: LogVisitor>(
    path: &Path,
    offset: u64,
    walk: &mut Walk<'_, V>,
) -> Result<(), LogError> {
    let Ok(mut file) = File::open(path) else {
        return Ok(());
    };
    let mut tail = Vec::new();
    if file.seek(SeekFrom::Start(offset)).is_err() || file.read_to_end(&mut tail).is_err() {
        return Ok(());
    }
    // Chunk record: opcode, u64 length, then start/end time (u64 each),
    // uncompressed size (u64), CRC (u32), compression (u32 length + bytes),
    // records length (u64), records.
    const FIXED: usize = 9 + 8 + 8 + 8 + 4;
    if tail.first() != Some(&op::CHUNK) || tail.len() < FIXED + 4 {
        return Ok(());
    }
    let mut len4 = [0u8; 4];
    len4.copy_from_slice(&tail[FIXED..FIXED + 4]);
    let compression_len = u32::from_le_bytes(len4) as usize;
    let records_start = FIXED + 4 + compression_len + 8;
    if compression_len != 0 {
        let name = tail
            .get(FIXED + 4..FIXED + 4 + compression_len)
            .map(String::from_utf8_lossy)
            .unwrap_or_default();
        if let Some(fault) = walk.report.faults.last_mut() {
            fault.note = Some(format!(
                "the unfinished {name}-compressed chunk there ({} bytes present) cannot be recovered",
                tail.len()
            ));
        }
        return Ok(());
    }
    if tail.len() < records_start {
        return Ok(());
    }
    let before = walk.report.messages;
    // Walk the complete records by hand so that each is length-checked
    // before the `mcap` crate parses it (see `parse_record`).
    let mut rest = tail.get(records_start..).unwrap_or_default();
    while let Some((&opcode, after)) = rest.split_first() {
        let Some(len) = after
            .get(..8)
            .and_then(|b| <[u8; 8]>::try_from(b).ok())
            .and_then(|b| usize::try_from(u64::from_le_bytes(b)).ok())
        else {
            break;
        };
        let Some(body) = len.checked_add(8).and_then(|end| after.get(8..end)) else {
            break;
        };
        rest = after.get(8 + len..).unwrap_or_default();
        let Ok(record) = parse_record(opcode, body) else {
            break;
        };
        match walk.record(record) {
            Ok(()) => {}
            Err(Stop::Visitor(e)) => return Err(e),
            Err(Stop::Fault(_)) => break,
        }
    }
    let recovered = walk.report.messages - before;
    if let Some(fault) = walk.report.faults.last_mut() {
        fault.recovered_unverified = recovered;
        fault.messages_before = walk.report.messages;
    }
    Ok(())
}

/// Counts from the summary section, used only to speed up and cross-check.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct SummaryInfo {
    /// Total messages according to the statistics record.
    pub messages: Option<u64>,
    /// Messages per channel id according to the statistics record.
    pub channel_messages: BTreeMap<u16, u64>,
    /// Number of chunk index records.
    pub chunk_indexes: usize,
}

/// Reads the summary section (footer → summary) if the file has an intact
/// one; `None` for files without a summary, whose end is damaged, or whose
/// summary records declare lengths they do not have.
pub fn read_summary(path: &Path) -> Option<SummaryInfo> {
    use mcap::sans_io::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    let mut file = File::open(path).ok()?;
    let len = file.metadata().ok()?.len();
    // The summary reader parses inside the `mcap` crate, which reserves
    // declared lengths up front (see `parse_record`): check them first.
    if !summary_lengths_fit(&mut file, len) {
        return None;
    }
    file.seek(SeekFrom::Start(0)).ok()?;
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default()
            .with_file_size(len)
            .with_record_length_limit(usize::try_from(len).unwrap_or(usize::MAX)),
    );
    while let Some(event) = reader.next_event() {
        match event.ok()? {
            SummaryReadEvent::ReadRequest(n) => {
                let got = read_full(&mut file, reader.insert(n)).ok()?;
                reader.notify_read(got);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = file.seek(to).ok()?;
                reader.notify_seeked(pos);
            }
        }
    }
    let summary = reader.finish()?;
    Some(SummaryInfo {
        messages: summary.stats.as_ref().map(|s| s.message_count),
        channel_messages: summary
            .stats
            .map(|s| s.channel_message_counts)
            .unwrap_or_default(),
        chunk_indexes: summary.chunk_indexes.len(),
    })
}
