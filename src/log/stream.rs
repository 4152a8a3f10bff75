//! A log's chosen channel → planar velocity (and position) segments at the
//! model rate, plus labels when the log has the project's label channel.
//!
//! Conventions (also in `docs/mcap.md`):
//! - Time base: for ROS 2 messages the header stamp when every message of the
//!   channel has a nonzero stamp, else the MCAP log time for all of them (a
//!   warning says so when only some stamps are zero). The project's own
//!   channels use the log time (which the recorder sets from the sample time).
//! - Order: samples are sorted by time; of samples with equal times the last
//!   in the file is kept (both are counted in the warnings).
//! - Units: values are multiplied by [`StreamOptions::scale`] (1 for metres,
//!   0.001 for millimetres) so the stream is in m and m/s.
//! - Projection: the models are planar, so only x and y of the log's frame
//!   are used; z is reported as its range (and a warning when it varies by
//!   more than 10 % of the x–y extent).
//! - Gaps: consecutive samples more than [`StreamOptions::max_gap_s`] apart
//!   end a segment; the recogniser is meant to be reset at each segment.
//! - Resampling: see [`super::resample`]. Positions are resampled, then
//!   differentiated on the grid; velocities are resampled directly.

use std::collections::HashMap;
use std::path::Path;

use intent_sim::record;
use serde::Serialize;

use super::cdr;
use super::own::{DeviceStateMsg, LabelMsg};
use super::plane::{Plane, PlaneFit, Projection};
use super::read::{read_log, ChannelInfo, LogVisitor, MessageRef, ReadReport, SchemaInfo};
use super::resample;
use super::source::{self, Candidate, SourceKind};
use super::LogError;

/// Length units of a log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Units {
    /// Metres (the default, and SI as used inside).
    #[default]
    Metres,
    /// Millimetres (scaled by 0.001).
    Millimetres,
}

impl Units {
    /// Factor from the log's unit to metres.
    pub fn scale(self) -> f64 {
        match self {
            Self::Metres => 1.0,
            Self::Millimetres => 1e-3,
        }
    }
}

/// How to turn a log into a stream.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamOptions {
    /// Topic to read; `None` chooses as described in [`super::source`].
    pub topic: Option<String>,
    /// Output rate in Hz (the model rate; default 100).
    pub rate_hz: f64,
    /// Longest time between samples inside one segment, s (default 0.1).
    pub max_gap_s: f64,
    /// Factor from the log's length unit to metres (default 1).
    pub scale: f64,
    /// The working plane of ROS 3-D positions and velocities (default
    /// x–y; [`super::plane`]). The project's own channels are planar.
    pub plane: Plane,
}

impl Default for StreamOptions {
    fn default() -> Self {
        Self {
            topic: None,
            rate_hz: 100.0,
            max_gap_s: 0.1,
            scale: 1.0,
            plane: Plane::Xy,
        }
    }
}

/// Which clock the stream's times come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeBase {
    /// The ROS 2 header stamps.
    HeaderStamp,
    /// The MCAP log time.
    LogTime,
}

/// A stretch without gaps, at the stream rate.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Segment {
    /// Time of the first sample, ns on the stream's time base.
    pub start_ns: i64,
    /// Time of the first sample, s after the stream's first sample.
    pub start_s: f64,
    /// Planar velocity per sample, m/s.
    pub velocity: Vec<[f64; 2]>,
    /// Planar position per sample, m (for position-carrying sources).
    pub position: Option<Vec<[f64; 2]>>,
    /// Label per sample (`None` before the first label) when the log has
    /// the project's label channel.
    pub labels: Option<Vec<Option<u8>>>,
    /// Source messages that fell into this segment.
    pub source_samples: usize,
}

impl Segment {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.velocity.len()
    }

    /// Whether the segment has no samples.
    pub fn is_empty(&self) -> bool {
        self.velocity.is_empty()
    }
}

/// A gap between two segments, s after the stream's first sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gap {
    /// Last sample before the gap.
    pub start_s: f64,
    /// First sample after the gap.
    pub end_s: f64,
}

/// The stream read from a log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VelocityStream {
    /// What the linear read found (channels, counts, faults).
    pub report: ReadReport,
    /// The topic used.
    pub source: Candidate,
    /// Which clock the times come from.
    pub time_base: TimeBase,
    /// Samples per second.
    pub rate_hz: f64,
    /// Time of the first source sample, ns on the time base.
    pub origin_ns: i64,
    /// Segments in time order.
    pub segments: Vec<Segment>,
    /// Gaps between segments.
    pub gaps: Vec<Gap>,
    /// Messages of the source topic decoded.
    pub messages_used: u64,
    /// Messages of the source topic that could not be decoded (skipped).
    pub decode_errors: u64,
    /// Range of z over the source messages, in metres (ROS sources).
    pub z_range: Option<[f64; 2]>,
    /// The working plane of a 3-D source, with its normal and residual
    /// (ROS and CSV sources).
    pub projection: Option<Projection>,
    /// Everything a user should know about (fault, gaps, skipped messages...).
    pub warnings: Vec<String>,
}

impl VelocityStream {
    /// Total samples over all segments.
    pub fn samples(&self) -> usize {
        self.segments.iter().map(Segment::len).sum()
    }

    /// Whether the stream carries labels.
    pub fn has_labels(&self) -> bool {
        self.segments.iter().any(|s| s.labels.is_some())
    }

    /// The stream of a CSV recording read by
    /// [`super::recording::read_csv_stream`]: its report lists no channel
    /// and counts the rows as messages; the source is the file itself.
    pub fn from_csv(
        path: &Path,
        info: super::recording::RecordingInfo,
        segments: Vec<Segment>,
        time_base: TimeBase,
    ) -> Self {
        let file_len = std::fs::metadata(path).map_or(0, |m| m.len());
        let t = |ns: i64| u64::try_from(ns).unwrap_or(0);
        let report = ReadReport {
            path: path.to_path_buf(),
            file_len,
            profile: String::new(),
            library: "csv".into(),
            schemas: Default::default(),
            channels: Default::default(),
            messages: info.csv.rows,
            chunks: 0,
            compressions: Default::default(),
            attachments: 0,
            metadata: 0,
            log_time_range: Some((t(info.csv.first_ns), t(info.csv.last_ns))),
            faults: Vec::new(),
        };
        Self {
            report,
            source: Candidate {
                topic: path.display().to_string(),
                kind: SourceKind::Csv,
                channel_ids: Vec::new(),
                messages: info.csv.rows,
            },
            time_base,
            rate_hz: info.rate_hz,
            origin_ns: info.origin_ns,
            segments,
            gaps: info.gaps,
            messages_used: info.csv.rows,
            decode_errors: 0,
            z_range: None,
            projection: info.projection,
            warnings: info.warnings,
        }
    }
}

/// One decoded source message.
#[derive(Debug, Clone, Copy)]
struct Raw {
    log_ns: i64,
    /// Header stamp; 0 = not set (own channels: always 0).
    stamp_ns: i64,
    /// Position (pose, own) or velocity (twist, vector).
    a: [f64; 3],
}

#[derive(Default)]
struct Collected {
    kind: Option<SourceKind>,
    raw: Vec<Raw>,
    /// Own device state only: velocity per message.
    own_velocity: Vec<[f64; 2]>,
    decode_errors: u64,
    first_error: Option<String>,
}

struct Collector<'o> {
    progress: &'o mut dyn FnMut(u64, u64),
    topic: Option<&'o str>,
    schemas: HashMap<u16, (String, String)>,
    /// Channel id → index into `by_topic`.
    route: HashMap<u16, usize>,
    by_topic: Vec<(String, Collected)>,
    label_channels: Vec<u16>,
    labels: Vec<(i64, u8)>,
    label_errors: u64,
}

/// Log time as signed ns (saturating; log times past 2262 are not real).
fn signed(t: u64) -> i64 {
    i64::try_from(t).unwrap_or(i64::MAX)
}

impl LogVisitor for Collector<'_> {
    fn schema(&mut self, s: &SchemaInfo) -> Result<(), LogError> {
        self.schemas
            .insert(s.id, (s.name.clone(), s.encoding.clone()));
        Ok(())
    }

    fn channel(&mut self, c: &ChannelInfo) -> Result<(), LogError> {
        let Some((name, encoding)) = self.schemas.get(&c.schema_id) else {
            return Ok(());
        };
        if name == record::LABEL.schema_name && c.message_encoding == record::MESSAGE_ENCODING {
            self.label_channels.push(c.id);
            return Ok(());
        }
        let Some(kind) = SourceKind::classify(name, encoding, &c.message_encoding) else {
            return Ok(());
        };
        if self.topic.is_some_and(|t| t != c.topic) {
            return Ok(());
        }
        let index = match self.by_topic.iter().position(|(t, _)| *t == c.topic) {
            Some(i) => i,
            None => {
                self.by_topic.push((c.topic.clone(), Collected::default()));
                self.by_topic.len() - 1
            }
        };
        self.by_topic[index].1.kind.get_or_insert(kind);
        self.route.insert(c.id, index);
        Ok(())
    }

    fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
        let log_ns = signed(m.header.log_time);
        if let Some(&i) = self.route.get(&m.header.channel_id) {
            let col = &mut self.by_topic[i].1;
            let decoded = match col.kind {
                Some(SourceKind::PoseStamped) => cdr::decode_pose_stamped(m.data)
                    .map(|p| (p.header.stamp_ns(), p.position))
                    .map_err(|e| e.to_string()),
                Some(SourceKind::TwistStamped) => cdr::decode_twist_stamped(m.data)
                    .map(|p| (p.header.stamp_ns(), p.linear))
                    .map_err(|e| e.to_string()),
                Some(SourceKind::Vector3Stamped) => cdr::decode_vector3_stamped(m.data)
                    .map(|p| (p.header.stamp_ns(), p.vector))
                    .map_err(|e| e.to_string()),
                Some(SourceKind::Csv) => Err("not an MCAP source".to_string()),
                Some(SourceKind::DeviceState) | None => {
                    serde_json::from_slice::<DeviceStateMsg>(m.data)
                        .map(|d| {
                            col.own_velocity.push(d.velocity.into());
                            (0, [d.position.x, d.position.y, 0.0])
                        })
                        .map_err(|e| e.to_string())
                }
            };
            match decoded {
                Ok((stamp_ns, a)) => col.raw.push(Raw {
                    log_ns,
                    stamp_ns,
                    a,
                }),
                Err(e) => {
                    col.decode_errors += 1;
                    col.first_error.get_or_insert(e);
                }
            }
        } else if self.label_channels.contains(&m.header.channel_id) {
            match serde_json::from_slice::<LabelMsg>(m.data) {
                Ok(l) => self.labels.push((log_ns, l.class)),
                Err(_) => self.label_errors += 1,
            }
        }
        Ok(())
    }

    fn progress(&mut self, done: u64, total: u64) {
        (self.progress)(done, total);
    }
}

fn check_options(o: &StreamOptions) -> Result<(), LogError> {
    let bad = |what: String| Err(LogError::InvalidOptions(what));
    if !(o.rate_hz.is_finite() && o.rate_hz > 0.0 && o.rate_hz <= 1e6) {
        return bad(format!("rate {} Hz must be in (0, 1e6]", o.rate_hz));
    }
    if !(o.max_gap_s.is_finite() && o.max_gap_s > 0.0) {
        return bad(format!("maximum gap {} s must be positive", o.max_gap_s));
    }
    if !(o.scale.is_finite() && o.scale > 0.0) {
        return bad(format!("unit scale {} must be positive", o.scale));
    }
    Ok(())
}

/// Reads the chosen channel of a log into a [`VelocityStream`].
///
/// # Errors
/// [`LogError::InvalidOptions`]; the errors of [`read_log`] and of
/// [`source::choose`]. A damaged file is not an error: the stream holds what
/// was read before the fault, and the fault is in `report.faults` and
/// `warnings`.
pub fn read_stream(path: &Path, options: &StreamOptions) -> Result<VelocityStream, LogError> {
    read_stream_with_progress(path, options, &mut |_, _| {})
}

/// [`read_stream`], calling `progress(done, total)` (bytes) as the file is read.
///
/// # Errors
/// As [`read_stream`].
pub fn read_stream_with_progress(
    path: &Path,
    options: &StreamOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<VelocityStream, LogError> {
    check_options(options)?;
    let mut collector = Collector {
        progress,
        topic: options.topic.as_deref(),
        schemas: HashMap::new(),
        route: HashMap::new(),
        by_topic: Vec::new(),
        label_channels: Vec::new(),
        labels: Vec::new(),
        label_errors: 0,
    };
    let report = read_log(path, &mut collector)?;
    let source = source::choose(path, &report, options.topic.as_deref())?;
    let collected = collector
        .by_topic
        .into_iter()
        .find(|(t, _)| *t == source.topic)
        .map(|(_, c)| c)
        .unwrap_or_default();
    let mut warnings: Vec<String> = report.faults.iter().map(|f| f.to_string()).collect();
    if collected.decode_errors > 0 {
        warnings.push(format!(
            "{} messages on {} could not be decoded and were skipped (first: {})",
            collected.decode_errors,
            source.topic,
            collected.first_error.as_deref().unwrap_or("?")
        ));
    }
    if collector.label_errors > 0 {
        warnings.push(format!(
            "{} label messages could not be decoded and were skipped",
            collector.label_errors
        ));
    }
    build(
        report,
        source,
        collected,
        collector.labels,
        options,
        warnings,
    )
}

fn build(
    report: ReadReport,
    source: Candidate,
    c: Collected,
    mut labels: Vec<(i64, u8)>,
    o: &StreamOptions,
    mut warnings: Vec<String>,
) -> Result<VelocityStream, LogError> {
    let kind = source.kind;
    let own = kind == SourceKind::DeviceState;
    let n = c.raw.len();
    let zero_stamps = c.raw.iter().filter(|r| r.stamp_ns == 0).count();
    let time_base = if own || n == 0 || zero_stamps > 0 {
        TimeBase::LogTime
    } else {
        TimeBase::HeaderStamp
    };
    if !own && zero_stamps > 0 && zero_stamps < n {
        warnings.push(format!(
            "{zero_stamps} of {n} messages on {} have a zero header stamp: log time used for all",
            source.topic
        ));
    }
    // (time, position-or-velocity xyz, own velocity)
    let mut samples: Vec<(i64, [f64; 3], [f64; 2])> = c
        .raw
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let t = match time_base {
                TimeBase::HeaderStamp => r.stamp_ns,
                TimeBase::LogTime => r.log_ns,
            };
            let s = o.scale;
            let v = c.own_velocity.get(i).copied().unwrap_or([0.0; 2]);
            (
                t,
                [r.a[0] * s, r.a[1] * s, r.a[2] * s],
                [v[0] * s, v[1] * s],
            )
        })
        .collect();
    let out_of_order = samples.windows(2).filter(|w| w[1].0 < w[0].0).count();
    if out_of_order > 0 {
        warnings.push(format!(
            "{out_of_order} messages on {} were out of time order and were sorted",
            source.topic
        ));
        samples.sort_by_key(|s| s.0);
    }
    // Keep the last of samples with equal times.
    let before = samples.len();
    samples.reverse();
    samples.dedup_by_key(|s| s.0);
    samples.reverse();
    if samples.len() < before {
        warnings.push(format!(
            "{} messages on {} repeated an earlier timestamp; the last of each was kept",
            before - samples.len(),
            source.topic
        ));
    }
    let z_range = (!own && !samples.is_empty()).then(|| {
        samples
            .iter()
            .fold([f64::INFINITY, f64::NEG_INFINITY], |r, s| {
                [r[0].min(s.1[2]), r[1].max(s.1[2])]
            })
    });
    let projection = if own {
        None
    } else {
        let mut fit = PlaneFit::default();
        samples.iter().for_each(|s| fit.push(s.1));
        let p = match o.plane {
            Plane::Fit => fit.finish().map_err(|e| {
                LogError::InvalidOptions(format!("{}: --plane fit: {e}", report.path.display()))
            })?,
            plane => fit.report_fixed(plane),
        };
        for s in &mut samples {
            let [u, v] = p.project(s.1);
            s.1 = [u, v, s.1[2]];
        }
        Some(p)
    };
    if let Some([lo, hi]) = z_range.filter(|_| o.plane == Plane::Xy) {
        let extent = |k: usize| {
            let (a, b) = samples
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |r, s| {
                    (r.0.min(s.1[k]), r.1.max(s.1[k]))
                });
            b - a
        };
        let xy = extent(0).max(extent(1));
        if hi - lo > 0.1 * xy && hi > lo {
            warnings.push(format!(
                "z varies by {:.3} (x-y extent {:.3}); only x and y are used (--plane yz|xz|fit chooses another plane)",
                hi - lo,
                xy
            ));
        }
    }
    labels.sort_by_key(|l| l.0);
    let has_labels = own && !labels.is_empty();

    let times: Vec<i64> = samples.iter().map(|s| s.0).collect();
    let origin_ns = times.first().copied().unwrap_or(0);
    let max_gap_ns = (o.max_gap_s * 1e9).round() as i64;
    let dt = 1.0 / o.rate_hz;
    let mut segments = Vec::new();
    let mut gaps = Vec::new();
    let mut too_short = 0usize;
    let label_times: Vec<i64> = labels.iter().map(|l| l.0).collect();
    let label_values: Vec<u8> = labels.iter().map(|l| l.1).collect();
    let rel = |t: i64| (t - origin_ns) as f64 * 1e-9;
    let ranges = resample::split_at_gaps(&times, max_gap_ns);
    for w in ranges.windows(2) {
        gaps.push(Gap {
            start_s: rel(times[w[0].end - 1]),
            end_s: rel(times[w[1].start]),
        });
    }
    for range in ranges {
        let t = &times[range.clone()];
        let grid = resample::grid(t[0], t[t.len() - 1], o.rate_hz);
        let xy: Vec<[f64; 2]> = samples[range.clone()]
            .iter()
            .map(|s| [s.1[0], s.1[1]])
            .collect();
        let (velocity, position) = match kind {
            SourceKind::PoseStamped | SourceKind::Csv => {
                let p = resample::interpolate(t, &xy, &grid);
                (resample::central_difference(&p, dt), Some(p))
            }
            SourceKind::DeviceState => {
                let v: Vec<[f64; 2]> = samples[range.clone()].iter().map(|s| s.2).collect();
                (
                    resample::interpolate(t, &v, &grid),
                    Some(resample::interpolate(t, &xy, &grid)),
                )
            }
            SourceKind::TwistStamped | SourceKind::Vector3Stamped => {
                (resample::interpolate(t, &xy, &grid), None)
            }
        };
        if velocity.is_empty() {
            too_short += 1;
            continue;
        }
        segments.push(Segment {
            start_ns: t[0],
            start_s: rel(t[0]),
            labels: has_labels.then(|| resample::hold(&label_times, &label_values, &grid)),
            velocity,
            position,
            source_samples: range.len(),
        });
    }
    if !gaps.is_empty() {
        warnings.push(format!(
            "{} gaps longer than {} s split the stream into segments (first at {:.3} s)",
            gaps.len(),
            o.max_gap_s,
            gaps[0].start_s
        ));
    }
    if too_short > 0 {
        warnings.push(format!(
            "{too_short} segments were too short to give a velocity and were dropped"
        ));
    }
    Ok(VelocityStream {
        messages_used: n as u64,
        decode_errors: c.decode_errors,
        report,
        source,
        time_base,
        rate_hz: o.rate_hz,
        origin_ns,
        segments,
        gaps,
        z_range,
        projection,
        warnings,
    })
}
