//! The annotated copy of a log: every original schema, channel, message,
//! attachment and metadata record copied byte for byte (ids, sequence
//! numbers and times kept), plus new channels, written atomically.
//!
//! The output is written to a temporary file in the output's folder and
//! renamed over the output only by [`AnnotatedWriter::commit`]; dropping the
//! writer (or any error) removes the temporary file, so a partial output is
//! never left behind. The input is opened read-only and an output that names
//! the input file is refused. New messages are appended after the copied
//! ones (MCAP readers order by log time through the indexes).

use std::fs;
use std::io::{self, BufWriter, Read};
use std::path::{Path, PathBuf};

use intent_sim::record::{self, ChannelSpec};
use mcap::records::{MessageHeader, Record};
use tempfile::NamedTempFile;

use super::read::{read_log, ChannelInfo, LogVisitor, MessageRef, ReadReport, SchemaInfo};
use super::LogError;

/// Uncompressed chunk size of an annotated copy, bytes. The copy goes to a
/// temporary file renamed at the end, so small chunks (the trial logs'
/// [`record::CHUNK_SIZE`], which bound what a crash loses) buy nothing here;
/// the MCAP writer keeps one chunk index entry per chunk until the file is
/// closed, and 1 MiB chunks keep that 16 times smaller than 64 KiB ones.
pub const ANNOTATED_CHUNK_SIZE: u64 = 1024 * 1024;

type Inner = mcap::Writer<BufWriter<NamedTempFile>>;

/// Writes an annotated copy of an MCAP log; see the module docs.
pub struct AnnotatedWriter {
    output: PathBuf,
    writer: Inner,
    report: ReadReport,
    sequences: std::collections::BTreeMap<u16, u32>,
}

impl std::fmt::Debug for AnnotatedWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AnnotatedWriter")
            .field("output", &self.output)
            .finish_non_exhaustive()
    }
}

struct Copier<'w> {
    writer: &'w mut Inner,
    output: &'w Path,
}

impl Copier<'_> {
    fn err(&self, e: mcap::McapError) -> LogError {
        LogError::Write {
            path: self.output.to_path_buf(),
            detail: e.to_string(),
        }
    }
}

impl LogVisitor for Copier<'_> {
    fn schema(&mut self, s: &SchemaInfo) -> Result<(), LogError> {
        self.writer
            .add_schema_with_id(s.id, &s.name, &s.encoding, &s.data)
            .map(drop)
            .map_err(|e| self.err(e))
    }

    fn channel(&mut self, c: &ChannelInfo) -> Result<(), LogError> {
        self.writer
            .add_channel_with_id(
                c.id,
                c.schema_id,
                &c.topic,
                &c.message_encoding,
                &c.metadata,
            )
            .map(drop)
            .map_err(|e| self.err(e))
    }

    fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
        self.writer
            .write_to_known_channel(&m.header, m.data)
            .map_err(|e| self.err(e))
    }

    fn other(&mut self, record: &Record<'_>) -> Result<(), LogError> {
        let result = match record {
            Record::Attachment { header, data, .. } => self.writer.attach(&mcap::Attachment {
                log_time: header.log_time,
                create_time: header.create_time,
                name: header.name.clone(),
                media_type: header.media_type.clone(),
                data: std::borrow::Cow::Borrowed(data),
            }),
            Record::Metadata(m) => self.writer.write_metadata(m),
            _ => Ok(()),
        };
        result.map_err(|e| self.err(e))
    }
}

/// The header's profile, if the file starts with a readable header record.
fn input_profile(path: &Path) -> Option<String> {
    let mut head = vec![0u8; 8 + 9];
    let mut file = fs::File::open(path).ok()?;
    file.read_exact(&mut head).ok()?;
    if head[8] != mcap::records::op::HEADER {
        return None;
    }
    let len = usize::try_from(u64::from_le_bytes(head[9..17].try_into().ok()?)).ok()?;
    if len > 1 << 20 {
        return None;
    }
    let mut body = vec![0u8; len];
    file.read_exact(&mut body).ok()?;
    // Length-checked first: the mcap crate reserves declared string lengths.
    match super::read::parse_record(mcap::records::op::HEADER, &body).ok()? {
        Record::Header(h) => Some(h.profile),
        _ => None,
    }
}

/// Whether `output` names the existing file `input`: the same path after
/// resolving links and `.`/`..`, or (on Unix) the same device and inode, as
/// for a hard link. `output` need not exist yet (then only its folder is
/// resolved).
///
/// # Errors
/// The I/O error of resolving `input` (for example, it does not exist).
pub fn same_file(input: &Path, output: &Path) -> io::Result<bool> {
    let input_c = fs::canonicalize(input)?;
    let output_c = match fs::canonicalize(output) {
        Ok(p) => p,
        Err(_) => {
            let parent = match output.parent() {
                Some(p) if !p.as_os_str().is_empty() => p,
                _ => Path::new("."),
            };
            match (fs::canonicalize(parent), output.file_name()) {
                (Ok(dir), Some(name)) => dir.join(name),
                _ => return Ok(false),
            }
        }
    };
    if input_c == output_c {
        return Ok(true);
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(a), Ok(b)) = (fs::metadata(input), fs::metadata(output)) {
            return Ok(a.dev() == b.dev() && a.ino() == b.ino());
        }
    }
    Ok(false)
}

impl AnnotatedWriter {
    /// Creates the temporary output next to `output` and copies all of
    /// `input` into it. A damaged input is copied up to its fault (see
    /// [`Self::copied`] for the faults).
    ///
    /// # Errors
    /// [`LogError::OutputIsInput`]; the errors of [`read_log`] on the input;
    /// [`LogError::Write`] / [`LogError::Io`] for the output.
    pub fn create(input: &Path, output: &Path) -> Result<Self, LogError> {
        if same_file(input, output).map_err(|source| LogError::Io {
            path: input.to_path_buf(),
            source,
        })? {
            return Err(LogError::OutputIsInput {
                path: output.to_path_buf(),
            });
        }
        let mut writer = Self::open(output, input_profile(input).unwrap_or_default())?;
        let report = read_log(
            input,
            &mut Copier {
                writer: &mut writer,
                output,
            },
        )?;
        Ok(Self {
            output: output.to_path_buf(),
            writer,
            report,
            sequences: Default::default(),
        })
    }

    /// What was read from the input (channels, counts, faults).
    pub fn copied(&self) -> &ReadReport {
        &self.report
    }

    fn err(&self, e: impl std::fmt::Display) -> LogError {
        LogError::Write {
            path: self.output.clone(),
            detail: e.to_string(),
        }
    }

    /// Adds a channel with its schema; returns its id (never one of the
    /// input's ids).
    ///
    /// # Errors
    /// [`LogError::Write`].
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Result<u16, LogError> {
        let schema_id = self
            .writer
            .add_schema(schema_name, schema_encoding, schema)
            .map_err(|e| self.err(e))?;
        self.writer
            .add_channel(schema_id, topic, message_encoding, &Default::default())
            .map_err(|e| self.err(e))
    }

    /// Adds one of the project's JSON channels (see `intent_sim::record`).
    ///
    /// # Errors
    /// [`LogError::Write`].
    pub fn add_json_channel(&mut self, spec: &ChannelSpec) -> Result<u16, LogError> {
        self.add_channel(
            spec.topic,
            spec.schema_name,
            record::SCHEMA_ENCODING,
            spec.schema.as_bytes(),
            record::MESSAGE_ENCODING,
        )
    }

    /// Writes a message on a channel added with [`Self::add_channel`];
    /// `log_time_ns` is used as log and publish time.
    ///
    /// # Errors
    /// [`LogError::Write`].
    pub fn write(&mut self, channel: u16, log_time_ns: u64, data: &[u8]) -> Result<(), LogError> {
        let seq = self.sequences.entry(channel).or_insert(0);
        let header = MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        *seq = seq.wrapping_add(1);
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(|e| self.err(e))
    }

    /// The temporary output next to `output`, with an MCAP writer of `profile`.
    fn open(output: &Path, profile: String) -> Result<Inner, LogError> {
        let io_out = |source| LogError::Io {
            path: output.to_path_buf(),
            source,
        };
        let dir = match output.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".intent-annotated-")
            .suffix(".mcap.tmp")
            .tempfile_in(&dir)
            .map_err(io_out)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            fs::set_permissions(tmp.path(), fs::Permissions::from_mode(0o644)).map_err(io_out)?;
        }
        let options = record::write_options()
            .profile(profile)
            .chunk_size(Some(ANNOTATED_CHUNK_SIZE));
        options
            .create(BufWriter::new(tmp))
            .map_err(|e| LogError::Write {
                path: output.to_path_buf(),
                detail: e.to_string(),
            })
    }

    /// A new log with no input to copy (the annotated form of a CSV
    /// recording): atomic as [`Self::create`]; its report is `report`
    /// (the recording's, as the caller read it).
    ///
    /// # Errors
    /// [`LogError::Io`] / [`LogError::Write`].
    pub fn create_new(output: &Path, report: ReadReport) -> Result<Self, LogError> {
        Ok(Self {
            output: output.to_path_buf(),
            writer: Self::open(output, String::new())?,
            report,
            sequences: Default::default(),
        })
    }

    /// Finishes the file, syncs it and renames it over the output path.
    /// Returns what was read from the input.
    ///
    /// # Errors
    /// [`LogError::Write`] / [`LogError::Io`]; the output is then untouched.
    pub fn commit(mut self) -> Result<ReadReport, LogError> {
        self.writer.finish().map_err(|e| self.err(e))?;
        let buf = self.writer.into_inner();
        let tmp = buf.into_inner().map_err(|e| LogError::Io {
            path: self.output.clone(),
            source: e.into_error(),
        })?;
        tmp.as_file().sync_all().map_err(|source| LogError::Io {
            path: self.output.clone(),
            source,
        })?;
        tmp.persist(&self.output).map_err(|e| LogError::Io {
            path: self.output.clone(),
            source: e.error,
        })?;
        Ok(self.report)
    }
}
