//! MCAP log input and output for `replay`, `train` and `inspect`.
//!
//! - [`read`]: linear reading with chunk-CRC validation; damaged files give
//!   everything before the fault plus structured [`Fault`]s, never a panic.
//! - [`cdr`]: the hand CDR decoder for the ROS 2 geometry messages.
//! - [`source`]: which channels can feed the recogniser, and choosing one.
//! - [`scan`]: a chosen channel streamed at the model rate in two passes
//!   (planar or 3-D samples, labels from the project's label channel), so
//!   memory does not grow with the log; [`gather`]: the same gathered into
//!   planar velocity (and position) segments of a [`stream`].
//! - [`resample`]: the resampling and gap-splitting primitives.
//! - [`own`]: the project's own JSON channels (written by
//!   `intent_sim::record`), including reading a whole trial log back.
//! - [`annotate`]: the atomic writer of annotated copies of a log.
//! - [`csv`]: CSV recordings (rows of time and position), with errors that
//!   name the line and column; [`plane`]: the working plane of 3-D poses;
//!   [`recording`]: a CSV recording streamed as samples at the model rate.
//!
//! Every channel, time base and unit convention is documented in
//! `docs/mcap.md`.

pub mod annotate;
pub mod cdr;
pub mod csv;
pub mod gather;
pub mod own;
pub mod plane;
pub mod read;
pub mod recording;
pub mod resample;
pub mod scan;
pub mod source;
pub mod stream;

use std::path::PathBuf;

pub use annotate::{same_file, AnnotatedWriter};
pub use gather::{read_stream, read_stream_with_progress};
pub use read::{
    read_log, read_summary, ChannelInfo, CountOnly, Fault, FaultKind, LogVisitor, MessageRef,
    ReadReport, SchemaInfo, SummaryInfo,
};
pub use recording::{read_csv_stream, stream_csv, RecordingInfo, RecordingOptions, Sample};
pub use scan::{scan_log, LogSample, LogScan, StreamEnd};
pub use source::{candidates, Candidate, SourceKind};
pub use stream::{Dims, Gap, Segment, StreamOptions, TimeBase, Units, VelocityStream};

/// Errors of the log layer. Damage inside an MCAP file is not an error but
/// a [`Fault`] in the [`ReadReport`]; these are the cases where nothing
/// useful can be returned.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// The file cannot be opened or read at all.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file does not start with the MCAP magic.
    #[error("{}: not an MCAP file ({reason})", path.display())]
    NotMcap {
        /// The file.
        path: PathBuf,
        /// What it looks like instead.
        reason: String,
    },
    /// No channel of a supported type; lists what the log has.
    #[error("{}: no channel with a supported message type (intent.DeviceState JSON, or ROS 2 geometry_msgs/msg/PoseStamped, TwistStamped, Vector3Stamped in CDR); the log has: {}", path.display(), list_or_none(available))]
    NoSource {
        /// The file.
        path: PathBuf,
        /// `topic (schema, encoding)` of every channel.
        available: Vec<String>,
    },
    /// Several channels could be used and none was named.
    #[error("{}: several topics could be replayed: {}; choose one by name (--topic)", path.display(), list_or_none(candidates))]
    Ambiguous {
        /// The file.
        path: PathBuf,
        /// `topic (kind, N messages)` of every candidate.
        candidates: Vec<String>,
    },
    /// The named topic is not in the log.
    #[error("{}: no topic `{topic}`; the log has: {}", path.display(), list_or_none(available))]
    TopicNotFound {
        /// The file.
        path: PathBuf,
        /// The topic asked for.
        topic: String,
        /// Every topic of the log.
        available: Vec<String>,
    },
    /// The named topic has a type the reader does not decode.
    #[error("{}: topic `{topic}` has schema `{schema}` (encoding {encoding}), which cannot be replayed; supported: {}", path.display(), SourceKind::SUPPORTED)]
    UnsupportedTopic {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Its schema name.
        schema: String,
        /// Its message encoding.
        encoding: String,
    },
    /// A message of the project's own channels is not what its schema says.
    #[error("{}: message {index} on `{topic}` cannot be decoded: {detail}", path.display())]
    Decode {
        /// The file.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// Index of the message on that topic (0-based).
        index: u64,
        /// What is wrong.
        detail: String,
    },
    /// Options out of range (rate, gap, scale).
    #[error("invalid option: {0}")]
    InvalidOptions(String),
    /// The output of an annotated copy would overwrite its input.
    #[error("{}: the output is the input file; choose another output path", path.display())]
    OutputIsInput {
        /// The path given for both.
        path: PathBuf,
    },
    /// A CSV recording has a bad row (the error names the line and column).
    #[error(transparent)]
    Csv(#[from] csv::CsvError),
    /// Writing an output MCAP failed.
    #[error("{}: writing failed: {detail}", path.display())]
    Write {
        /// The output file.
        path: PathBuf,
        /// What failed.
        detail: String,
    },
}

fn list_or_none(items: &[String]) -> String {
    if items.is_empty() {
        "(nothing)".to_string()
    } else {
        items.join(", ")
    }
}
