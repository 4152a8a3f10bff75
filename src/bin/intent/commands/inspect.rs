//! `intent inspect LOG.mcap [--json]`: channels, schemas, encodings, message
//! counts, time range, faults, and what `replay` would use.
//!
//! Exit codes: 0 for an intact file, 3 when the file is damaged (what was
//! read before the fault is still shown, the faults go to stderr and into
//! the JSON `faults`/`warnings`), 1 when it is not an MCAP file or cannot be
//! read.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
use intent::log::{self, source, LogError, LogVisitor, MessageRef, ReadReport};
use serde_json::{json, Value};

use super::Outcome;

/// Files at least this large get a progress bar (on a terminal).
const PROGRESS_MIN_BYTES: u64 = 64 << 20;

/// Arguments of `intent inspect`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The MCAP log to inspect.
    #[arg(value_name = "LOG.mcap")]
    pub log: PathBuf,
    /// Print one JSON object on stdout instead of the text report.
    #[arg(long)]
    pub json: bool,
}

struct Progress(Option<ProgressBar>);

impl LogVisitor for Progress {
    fn message(&mut self, _m: MessageRef<'_>) -> Result<(), LogError> {
        Ok(())
    }

    fn progress(&mut self, done: u64, total: u64) {
        if let Some(bar) = &self.0 {
            bar.set_length(total);
            bar.set_position(done);
        }
    }
}

fn progress_bar(len: u64) -> Option<ProgressBar> {
    if len < PROGRESS_MIN_BYTES || !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template("{msg} {bar:40} {bytes}/{total_bytes} {eta}") {
        bar.set_style(style);
    }
    bar.set_message("reading");
    Some(bar)
}

/// What `replay` would do with this log.
fn replay_choice(report: &ReadReport) -> Value {
    let all = source::candidates(report);
    let list: Vec<Value> = all
        .iter()
        .map(|c| json!({"topic": c.topic, "kind": c.kind.name(), "messages": c.messages}))
        .collect();
    match source::choose(&report.path, report, None) {
        Ok(c) => json!({
            "status": "ok", "topic": c.topic, "kind": c.kind.name(),
            "messages": c.messages, "candidates": list,
        }),
        Err(LogError::Ambiguous { .. }) => json!({
            "status": "ambiguous", "topic": null, "kind": null, "messages": null, "candidates": list,
        }),
        Err(_) => json!({
            "status": "none", "topic": null, "kind": null, "messages": null, "candidates": list,
        }),
    }
}

fn seconds(ns: u64) -> f64 {
    ns as f64 * 1e-9
}

/// Builds the machine-readable report (stable keys, see docs/mcap.md).
fn to_json(report: &ReadReport) -> Value {
    let summary = log::read_summary(&report.path);
    let channels: Vec<Value> = report
        .channels
        .values()
        .map(|c| {
            let schema = report.schema_of(c);
            json!({
                "id": c.id,
                "topic": c.topic,
                "schema": schema.map(|s| s.name.as_str()),
                "schema_encoding": schema.map(|s| s.encoding.as_str()),
                "message_encoding": c.message_encoding,
                "messages": c.messages,
                "first_log_time_ns": c.first_log_time,
                "last_log_time_ns": c.last_log_time,
            })
        })
        .collect();
    let schemas: Vec<Value> = report
        .schemas
        .values()
        .map(|s| json!({"id": s.id, "name": s.name, "encoding": s.encoding, "bytes": s.data.len()}))
        .collect();
    let (start, end) = report
        .log_time_range
        .map_or((None, None), |(a, b)| (Some(a), Some(b)));
    let summary_json = summary.as_ref().map(|s| {
        json!({
            "messages": s.messages,
            "agrees": s.messages.is_none_or(|m| m == report.messages),
            "chunk_indexes": s.chunk_indexes,
        })
    });
    json!({
        "file": report.path.display().to_string(),
        "file_bytes": report.file_len,
        "profile": report.profile,
        "library": report.library,
        "chunks": report.chunks,
        "compressions": report.compressions,
        "attachments": report.attachments,
        "metadata": report.metadata,
        "messages": report.messages,
        "start_ns": start,
        "end_ns": end,
        "duration_s": report.log_time_range.map(|(a, b)| seconds(b - a)),
        "schemas": schemas,
        "channels": channels,
        "replay": replay_choice(report),
        "summary": summary_json,
        "faults": report.faults,
        "warnings": warnings(report, summary.as_ref()),
        "truncated": report.truncated(),
    })
}

fn warnings(report: &ReadReport, summary: Option<&log::SummaryInfo>) -> Vec<String> {
    let mut out: Vec<String> = report.faults.iter().map(|f| f.to_string()).collect();
    if let Some(total) = summary.and_then(|s| s.messages) {
        if total != report.messages {
            out.push(format!(
                "the summary counts {total} messages, the linear read delivered {}",
                report.messages
            ));
        }
    }
    out
}

/// `writeln!` into a `String` (cannot fail).
macro_rules! say {
    ($out:expr, $($arg:tt)*) => {{
        use std::fmt::Write as _;
        let _ = writeln!($out, $($arg)*);
    }};
}

fn print_text(report: &ReadReport, value: &Value) -> String {
    let mut out = String::new();
    say!(
        out,
        "file:      {} ({} bytes)",
        report.path.display(),
        report.file_len
    );
    say!(
        out,
        "profile:   {}   library: {}",
        if report.profile.is_empty() {
            "(none)"
        } else {
            &report.profile
        },
        report.library
    );
    let compressions: Vec<&str> = report
        .compressions
        .iter()
        .map(|c| if c.is_empty() { "none" } else { c.as_str() })
        .collect();
    say!(
        out,
        "chunks:    {} (compression: {})   attachments: {}   metadata: {}",
        report.chunks,
        if compressions.is_empty() {
            "-".to_string()
        } else {
            compressions.join(", ")
        },
        report.attachments,
        report.metadata
    );
    match report.log_time_range {
        Some((a, b)) => say!(
            out,
            "messages:  {}   log time {:.9} .. {:.9} s ({:.3} s)",
            report.messages,
            seconds(a),
            seconds(b),
            seconds(b - a)
        ),
        None => say!(out, "messages:  0"),
    }
    say_channels(&mut out, report);
    say_replay_and_summary(&mut out, value);
    out
}

/// The channel table: id, topic, messages, encoding and schema.
fn say_channels(out: &mut String, report: &ReadReport) {
    say!(out, "channels:");
    let topic_w = report
        .channels
        .values()
        .map(|c| c.topic.len())
        .max()
        .unwrap_or(5)
        .max(5);
    say!(
        out,
        "  {:>5}  {:<topic_w$}  {:>8}  {:<10}  schema",
        "id",
        "topic",
        "messages",
        "encoding"
    );
    for c in report.channels.values() {
        let schema = report.schema_of(c).map_or_else(
            || "(none)".to_string(),
            |s| format!("{} ({})", s.name, s.encoding),
        );
        say!(
            out,
            "  {:>5}  {:<topic_w$}  {:>8}  {:<10}  {schema}",
            c.id,
            c.topic,
            c.messages,
            c.message_encoding
        );
    }
}

/// Which source a replay would use, and whether the file's summary agrees
/// with the linear read.
fn say_replay_and_summary(out: &mut String, value: &Value) {
    let replay = &value["replay"];
    let candidates = replay["candidates"]
        .as_array()
        .map(|l| {
            l.iter()
                .map(|c| {
                    format!(
                        "{} ({})",
                        c["topic"].as_str().unwrap_or(""),
                        c["kind"].as_str().unwrap_or("")
                    )
                })
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default();
    match replay["status"].as_str() {
        Some("ok") => say!(
            out,
            "replay:    would use {} ({}, {} messages)",
            replay["topic"].as_str().unwrap_or(""),
            replay["kind"].as_str().unwrap_or(""),
            replay["messages"]
        ),
        Some("ambiguous") => {
            say!(
                out,
                "replay:    ambiguous, choose one with --topic: {candidates}"
            )
        }
        _ => say!(
            out,
            "replay:    no supported topic ({})",
            log::SourceKind::SUPPORTED
        ),
    }
    match &value["summary"] {
        Value::Null => {
            say!(
                out,
                "summary:   absent or unreadable (not needed: the file was read linearly)"
            )
        }
        s => say!(
            out,
            "summary:   {} messages{}",
            s["messages"],
            if s["agrees"] == Value::Bool(true) {
                " (agrees)"
            } else {
                " (DISAGREES with the linear read)"
            }
        ),
    }
}

/// Runs `intent inspect`.
pub fn run(args: &Args) -> Result<Outcome> {
    let len = std::fs::metadata(&args.log).map(|m| m.len()).unwrap_or(0);
    let mut progress = Progress(progress_bar(len));
    let report = log::read_log(&args.log, &mut progress)?;
    if let Some(bar) = &progress.0 {
        bar.finish_and_clear();
    }
    let value = to_json(&report);
    // A closed stdout (`| head`) is not an error.
    if args.json {
        super::common::emit(&format!("{}\n", serde_json::to_string_pretty(&value)?))?;
    } else {
        super::common::emit(&print_text(&report, &value))?;
    }
    let warnings = value["warnings"].as_array().cloned().unwrap_or_default();
    for w in &warnings {
        eprintln!(
            "intent: warning: {}: {}",
            args.log.display(),
            w.as_str().unwrap_or_default()
        );
    }
    Ok(Outcome::from_warnings(!warnings.is_empty()))
}
