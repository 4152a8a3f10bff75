//! A log's chosen channel streamed at the model rate in two passes, so that
//! memory does not grow with the log.
//!
//! [`scan_log`] reads the file once for what has to be known before the
//! first sample: which channel, the time base (a single zero stamp
//! switches every message to the log time), whether the messages are in
//! time order, the working plane (`fit` needs every position), the z range
//! and the changes of the project's label channel. [`LogScan::for_each`]
//! reads the file again and hands out one [`LogSample`] at a time: each
//! message is decoded, scaled, projected, resampled and differentiated as
//! it arrives ([`super::resample::StreamResampler`],
//! [`super::resample::Differentiator`]). The conventions are those of
//! [`super::stream`] (`docs/mcap.md`), and [`super::read_stream`] is this
//! stream gathered into segments.
//!
//! The exception: when the chosen channel has messages out of time order
//! or with repeated times (or the label channel is out of order), they must
//! be sorted, so the scan holds that channel's decoded messages (48 bytes
//! each) in memory and the stream comes from there.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use intent_sim::record;

use super::cdr;
use super::own::{DeviceStateMsg, LabelMsg};
use super::plane::{Plane, PlaneFit, Projection};
use super::read::{read_log, ChannelInfo, LogVisitor, MessageRef, ReadReport, SchemaInfo};
use super::resample::{Differentiator, GridPoint, StreamResampler};
use super::source::{self, Candidate, SourceKind};
use super::stream::{Dims, Gap, StreamOptions, TimeBase};
use super::LogError;

/// One decoded source message, in the log's units.
#[derive(Debug, Clone, Copy)]
struct Raw {
    log_ns: i64,
    /// Header stamp; 0 = not set (own channels: always 0).
    stamp_ns: i64,
    /// Position (pose, own) or velocity (twist, vector).
    a: [f64; 3],
    /// Own device state only: the recorded velocity.
    v: [f64; 2],
}

/// Log time as signed ns (saturating; log times past 2262 are not real).
fn signed(t: u64) -> i64 {
    i64::try_from(t).unwrap_or(i64::MAX)
}

fn decode(kind: Option<SourceKind>, data: &[u8]) -> Result<(i64, [f64; 3], [f64; 2]), String> {
    let e = |e: cdr::CdrError| e.to_string();
    match kind {
        Some(SourceKind::PoseStamped) => cdr::decode_pose_stamped(data)
            .map(|p| (p.header.stamp_ns(), p.position, [0.0; 2]))
            .map_err(e),
        Some(SourceKind::TwistStamped) => cdr::decode_twist_stamped(data)
            .map(|p| (p.header.stamp_ns(), p.linear, [0.0; 2]))
            .map_err(e),
        Some(SourceKind::Vector3Stamped) => cdr::decode_vector3_stamped(data)
            .map(|p| (p.header.stamp_ns(), p.vector, [0.0; 2]))
            .map_err(e),
        Some(SourceKind::Csv) => Err("not an MCAP source".to_string()),
        Some(SourceKind::DeviceState) | None => serde_json::from_slice::<DeviceStateMsg>(data)
            .map(|d| (0, [d.position.x, d.position.y, 0.0], d.velocity.into()))
            .map_err(|e| e.to_string()),
    }
}

/// Time order of one time base, message by message.
#[derive(Debug, Clone, Copy, Default)]
struct Order {
    first: Option<i64>,
    last: Option<i64>,
    /// Messages earlier than the one before.
    backwards: u64,
    /// Messages at the time of the one before.
    repeats: u64,
}

impl Order {
    fn push(&mut self, t: i64) {
        match self.last {
            Some(l) if t < l => self.backwards += 1,
            Some(l) if t == l => self.repeats += 1,
            _ => {}
        }
        self.first.get_or_insert(t);
        self.last = Some(t);
    }
}

/// What the plane, the z range and the z warning need, over the scaled
/// positions in time order.
#[derive(Debug, Clone)]
struct Moments {
    fit: PlaneFit,
    z: [f64; 2],
    /// Ranges of x and y (the x–y plane's coordinates).
    xy: [[f64; 2]; 2],
}

impl Default for Moments {
    fn default() -> Self {
        let empty = [f64::INFINITY, f64::NEG_INFINITY];
        Self {
            fit: PlaneFit::default(),
            z: empty,
            xy: [empty; 2],
        }
    }
}

impl Moments {
    fn push(&mut self, a: [f64; 3]) {
        self.fit.push(a);
        self.z = [self.z[0].min(a[2]), self.z[1].max(a[2])];
        let uv = Projection::fixed(Plane::Xy).project(a);
        for (r, c) in self.xy.iter_mut().zip(uv) {
            *r = [r[0].min(c), r[1].max(c)];
        }
    }
}

/// The first pass over one candidate topic.
#[derive(Default)]
struct TopicScan {
    kind: Option<SourceKind>,
    n: u64,
    zero_stamps: u64,
    stamp: Order,
    log: Order,
    moments: Moments,
    decode_errors: u64,
    first_error: Option<String>,
}

/// Label changes: the held label of every grid point from far fewer
/// entries (a label equal to the one before changes nothing).
#[derive(Debug, Clone, Default)]
struct LabelRuns {
    times: Vec<i64>,
    values: Vec<u8>,
    /// Every label so far came at or after the one before.
    ordered: bool,
}

impl LabelRuns {
    fn new() -> Self {
        Self {
            ordered: true,
            ..Self::default()
        }
    }

    fn push(&mut self, t: i64, l: u8) {
        if !self.ordered {
            return;
        }
        match (self.times.last(), self.values.last()) {
            (Some(&last), _) if t < last => {
                self.ordered = false;
                self.times.clear();
                self.values.clear();
            }
            (Some(_), Some(&v)) if v == l => {}
            _ => {
                self.times.push(t);
                self.values.push(l);
            }
        }
    }

    /// From every label, sorted by time (stable: of equal times the last
    /// in the file wins, as with the held labels of [`super::resample::hold`]).
    fn from_all(mut all: Vec<(i64, u8)>) -> Self {
        all.sort_by_key(|l| l.0);
        let mut runs = Self::new();
        all.into_iter().for_each(|(t, l)| runs.push(t, l));
        runs
    }

    fn is_empty(&self) -> bool {
        self.times.is_empty()
    }
}

struct Scanner<'o> {
    progress: &'o mut dyn FnMut(u64, u64),
    topic: Option<&'o str>,
    scale: f64,
    schemas: HashMap<u16, (String, String)>,
    /// Channel id → index into `by_topic`.
    route: HashMap<u16, usize>,
    by_topic: Vec<(String, TopicScan)>,
    label_channels: Vec<u16>,
    labels: LabelRuns,
    label_errors: u64,
}

impl LogVisitor for Scanner<'_> {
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
                self.by_topic.push((c.topic.clone(), TopicScan::default()));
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
            let s = &mut self.by_topic[i].1;
            match decode(s.kind, m.data) {
                Ok((stamp_ns, a, _)) => {
                    s.n += 1;
                    s.zero_stamps += u64::from(stamp_ns == 0);
                    s.stamp.push(stamp_ns);
                    s.log.push(log_ns);
                    s.moments.push(a.map(|c| c * self.scale));
                }
                Err(e) => {
                    s.decode_errors += 1;
                    s.first_error.get_or_insert(e);
                }
            }
        } else if self.label_channels.contains(&m.header.channel_id) {
            match serde_json::from_slice::<LabelMsg>(m.data) {
                Ok(l) => self.labels.push(log_ns, l.class),
                Err(_) => self.label_errors += 1,
            }
        }
        Ok(())
    }

    fn progress(&mut self, done: u64, total: u64) {
        (self.progress)(done, total);
    }
}

/// The chosen channel's messages (and every label) gathered for sorting.
struct Holder<'o> {
    channels: &'o [u16],
    kind: SourceKind,
    labels_too: bool,
    label_channels: &'o [u16],
    raw: Vec<Raw>,
    labels: Vec<(i64, u8)>,
}

impl LogVisitor for Holder<'_> {
    fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
        let log_ns = signed(m.header.log_time);
        if self.channels.contains(&m.header.channel_id) {
            if let Ok((stamp_ns, a, v)) = decode(Some(self.kind), m.data) {
                self.raw.push(Raw {
                    log_ns,
                    stamp_ns,
                    a,
                    v,
                });
            }
        } else if self.labels_too && self.label_channels.contains(&m.header.channel_id) {
            if let Ok(l) = serde_json::from_slice::<LabelMsg>(m.data) {
                self.labels.push((log_ns, l.class));
            }
        }
        Ok(())
    }
}

/// Where the second pass gets its messages.
#[derive(Debug, Clone)]
enum Messages {
    /// From the file, read again.
    File,
    /// Held, sorted and without repeated times.
    Held(Vec<Raw>),
}

/// One sample of a log at the model rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogSample {
    /// Segment index (0-based; a gap starts the next).
    pub segment: usize,
    /// Index of the sample in its segment.
    pub k: u64,
    /// Time on the stream's time base, ns.
    pub t_ns: i64,
    /// Position, m, for position-carrying sources: working-plane
    /// coordinates (u, v, 0) in 2-D, x, y, z in 3-D (the project's own
    /// planar channels: x, y, 0).
    pub position: Option<[f64; 3]>,
    /// Velocity, m/s, in the same coordinates.
    pub velocity: [f64; 3],
    /// The log's label at this sample, when it has the label channel.
    pub label: Option<u8>,
}

/// What the second pass found besides the samples.
#[derive(Debug, Clone, PartialEq)]
pub struct StreamEnd {
    /// Samples handed out.
    pub samples: u64,
    /// Segments with at least one sample.
    pub segments: usize,
    /// Source messages per segment (of those with samples).
    pub source_samples: Vec<usize>,
    /// Gaps between segments, s after the stream's first sample.
    pub gaps: Vec<Gap>,
    /// Segments too short to give a velocity, dropped.
    pub dropped_segments: usize,
    /// The warnings of the second pass (gaps, dropped segments), to follow
    /// [`LogScan::warnings`].
    pub warnings: Vec<String>,
}

/// The first pass over a log: everything about its stream but the samples
/// ([`Self::for_each`] hands those out).
#[derive(Debug, Clone)]
pub struct LogScan {
    /// What the linear read found (channels, counts, faults).
    pub report: ReadReport,
    /// The topic used.
    pub source: Candidate,
    /// Which clock the times come from.
    pub time_base: TimeBase,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Time of the first message used, ns on the time base (stream time 0).
    pub origin_ns: i64,
    /// Messages of the topic that were decoded and used.
    pub messages_used: u64,
    /// Messages of the topic that could not be decoded.
    pub decode_errors: u64,
    /// Range of z of the positions (or velocities) in metres (ROS sources).
    pub z_range: Option<[f64; 2]>,
    /// The working plane used for ROS sources (planar output).
    pub projection: Option<Projection>,
    /// Planar or 3-D samples.
    pub dims: Dims,
    /// Whether the samples carry the log's own labels.
    pub has_labels: bool,
    /// Whether the chosen channel's messages had to be held in memory to
    /// be sorted (module docs).
    pub held: bool,
    /// What the user should know so far (faults, skipped messages, the
    /// time base, the plane).
    pub warnings: Vec<String>,
    path: PathBuf,
    options: StreamOptions,
    labels: LabelRuns,
    messages: Messages,
}

pub(super) fn check_options(o: &StreamOptions) -> Result<(), LogError> {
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

/// The first pass over the log at `path` (module docs), calling
/// `progress(done, total)` (bytes) as the file is read.
///
/// # Errors
/// [`LogError::InvalidOptions`] (also for `--plane fit` on degenerate
/// positions); the errors of [`read_log`] and of [`source::choose`]. A
/// damaged file is not an error: the stream holds what was read before the
/// fault, and the fault is in `report.faults` and `warnings`.
pub fn scan_log(
    path: &Path,
    options: &StreamOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<LogScan, LogError> {
    check_options(options)?;
    let mut scanner = Scanner::new(progress, options);
    let report = read_log(path, &mut scanner)?;
    let source = source::choose(path, &report, options.topic.as_deref())?;
    let scan = scanner.take_topic(&source.topic);
    let mut warnings = first_pass_warnings(&report, &scan, &source.topic, scanner.label_errors);
    let kind = source.kind;
    let own = kind == SourceKind::DeviceState;
    let n = scan.n;
    let (time_base, stamp_warning) = time_base_of(&scan, own, &source.topic);
    warnings.extend(stamp_warning);
    let order = match time_base {
        TimeBase::HeaderStamp => scan.stamp,
        TimeBase::LogTime => scan.log,
    };
    let labels_unordered = own && !scanner.labels.ordered;
    let mut moments = scan.moments;
    let mut labels = scanner.labels;
    let mut origin_ns = order.first.unwrap_or(0);
    let messages = if order.backwards == 0 && order.repeats == 0 && !labels_unordered {
        Messages::File
    } else {
        let mut holder = Holder {
            channels: &source.channel_ids,
            kind,
            labels_too: labels_unordered,
            label_channels: &scanner.label_channels,
            raw: Vec::with_capacity(usize::try_from(n).unwrap_or(0)),
            labels: Vec::new(),
        };
        read_log(path, &mut holder)?;
        if labels_unordered {
            labels = LabelRuns::from_all(std::mem::take(&mut holder.labels));
        }
        let (raw, first_ns, ordering) =
            held_in_order(holder.raw, time_base, order.backwards, &source.topic);
        warnings.extend(ordering);
        moments = Moments::default();
        raw.iter()
            .for_each(|r| moments.push(r.a.map(|c| c * options.scale)));
        origin_ns = first_ns;
        Messages::Held(raw)
    };
    let z_range = (!own && n > 0).then_some(moments.z);
    let projection = if own || options.dims == Dims::Three {
        None
    } else {
        Some(projection_of(&moments, options.plane, &report.path)?)
    };
    warnings.extend(z_range.and_then(|z| flat_z_warning(z, &moments, options)));
    let has_labels = own && !labels.is_empty();
    Ok(LogScan {
        report,
        source,
        time_base,
        rate_hz: options.rate_hz,
        origin_ns,
        messages_used: n,
        decode_errors: scan.decode_errors,
        z_range,
        projection,
        dims: options.dims,
        has_labels,
        held: matches!(messages, Messages::Held(_)),
        warnings,
        path: path.to_path_buf(),
        options: options.clone(),
        labels,
        messages,
    })
}

/// The second pass's warnings: the gaps that split the stream, and the
/// segments too short for a velocity.
fn second_pass_warnings(gaps: &[Gap], max_gap_s: f64, dropped: usize) -> Vec<String> {
    let mut warnings = Vec::new();
    if let Some(first) = gaps.first() {
        warnings.push(format!(
            "{} gaps longer than {max_gap_s} s split the stream into segments (first at {:.3} s)",
            gaps.len(),
            first.start_s
        ));
    }
    if dropped > 0 {
        warnings.push(format!(
            "{dropped} segments were too short to give a velocity and were dropped"
        ));
    }
    warnings
}

/// The held messages in time order ([`into_time_order`] on the
/// `time_base`'s times), with the first one's time (0 for none) and the
/// warnings.
fn held_in_order(
    mut raw: Vec<Raw>,
    time_base: TimeBase,
    backwards: u64,
    topic: &str,
) -> (Vec<Raw>, i64, Vec<String>) {
    let time = |r: &Raw| match time_base {
        TimeBase::HeaderStamp => r.stamp_ns,
        TimeBase::LogTime => r.log_ns,
    };
    let warnings = into_time_order(&mut raw, time, backwards, topic);
    let first = raw.first().map_or(0, time);
    (raw, first, warnings)
}

/// The time base of the source's samples: header stamps unless the
/// source is the project's own device state, empty, or has messages with a
/// zero stamp (then log time, with a warning when only some are zero).
fn time_base_of(scan: &TopicScan, own: bool, topic: &str) -> (TimeBase, Option<String>) {
    let (n, zero_stamps) = (scan.n, scan.zero_stamps);
    let time_base = if own || n == 0 || zero_stamps > 0 {
        TimeBase::LogTime
    } else {
        TimeBase::HeaderStamp
    };
    let warning = (!own && zero_stamps > 0 && zero_stamps < n).then(|| {
        format!("{zero_stamps} of {n} messages on {topic} have a zero header stamp: log time used for all")
    });
    (time_base, warning)
}

/// The projection onto the working `plane` (fitted to the positions'
/// moments for `--plane fit`).
fn projection_of(moments: &Moments, plane: Plane, path: &Path) -> Result<Projection, LogError> {
    Ok(match plane {
        Plane::Fit => moments.fit.finish().map_err(|e| {
            LogError::InvalidOptions(format!("{}: --plane fit: {e}", path.display()))
        })?,
        plane => moments.fit.report_fixed(plane),
    })
}

impl<'o> Scanner<'o> {
    /// What the first pass gathered of `topic` (nothing when it has no
    /// message).
    fn take_topic(&mut self, topic: &str) -> TopicScan {
        self.by_topic
            .iter()
            .position(|(t, _)| t == topic)
            .map(|i| self.by_topic.swap_remove(i).1)
            .unwrap_or_default()
    }

    fn new(progress: &'o mut dyn FnMut(u64, u64), options: &'o StreamOptions) -> Self {
        Self {
            progress,
            topic: options.topic.as_deref(),
            scale: options.scale,
            schemas: HashMap::new(),
            route: HashMap::new(),
            by_topic: Vec::new(),
            label_channels: Vec::new(),
            labels: LabelRuns::new(),
            label_errors: 0,
        }
    }
}

/// The first pass's warnings: the file's faults, the source's messages
/// that did not decode, the label messages that did not.
fn first_pass_warnings(
    report: &ReadReport,
    scan: &TopicScan,
    topic: &str,
    label_errors: u64,
) -> Vec<String> {
    let mut warnings: Vec<String> = report.faults.iter().map(|f| f.to_string()).collect();
    if scan.decode_errors > 0 {
        warnings.push(format!(
            "{} messages on {topic} could not be decoded and were skipped (first: {})",
            scan.decode_errors,
            scan.first_error.as_deref().unwrap_or("?")
        ));
    }
    if label_errors > 0 {
        warnings.push(format!(
            "{label_errors} label messages could not be decoded and were skipped"
        ));
    }
    warnings
}

/// Puts held messages in time order (`time` of each; sorted when
/// `backwards` of them ran back in time) and keeps the last of messages
/// with equal times; what was done, as warnings.
fn into_time_order(
    raw: &mut Vec<Raw>,
    time: impl Fn(&Raw) -> i64,
    backwards: u64,
    topic: &str,
) -> Vec<String> {
    let mut warnings = Vec::new();
    if backwards > 0 {
        warnings.push(format!(
            "{backwards} messages on {topic} were out of time order and were sorted"
        ));
        raw.sort_by_key(&time);
    }
    let before = raw.len();
    raw.reverse();
    raw.dedup_by_key(|r| time(r));
    raw.reverse();
    if raw.len() < before {
        warnings.push(format!(
            "{} messages on {topic} repeated an earlier timestamp; the last of each was kept",
            before - raw.len()
        ));
    }
    warnings
}

/// With the x-y plane of 2-D positions, a warning when z varies by more
/// than a tenth of the x-y extent (another plane may be the working one).
fn flat_z_warning(
    [lo, hi]: [f64; 2],
    moments: &Moments,
    options: &StreamOptions,
) -> Option<String> {
    if options.plane != Plane::Xy || options.dims != Dims::Two {
        return None;
    }
    let extent = |k: usize| moments.xy[k][1] - moments.xy[k][0];
    let xy = extent(0).max(extent(1));
    (hi - lo > 0.1 * xy && hi > lo).then(|| {
        format!(
            "z varies by {:.3} (x-y extent {:.3}); only x and y are used (--plane yz|xz|fit chooses another plane, --dims 3 keeps all three)",
            hi - lo,
            xy
        )
    })
}

/// The second pass: messages in, samples out.
struct Pipeline<'a, F> {
    kind: SourceKind,
    scale: f64,
    projection: Option<Projection>,
    time_base: TimeBase,
    resampler: StreamResampler<4>,
    diff: Differentiator<4>,
    labels: Option<(&'a LabelRuns, usize)>,
    grid: Vec<GridPoint<4>>,
    differentiated: Vec<(GridPoint<4>, [f64; 4])>,
    /// Resampler segment of the last sample handed out, and segments out.
    last_segment: Option<usize>,
    segments: usize,
    /// Messages per resampler segment, and the resampler segment of each
    /// segment handed out.
    raw_counts: Vec<usize>,
    segment_of: Vec<usize>,
    gaps_ns: Vec<(i64, i64)>,
    samples: u64,
    failure: Option<LogError>,
    each: F,
}

impl<F: FnMut(&LogSample) -> Result<(), LogError>> Pipeline<'_, F> {
    fn message(&mut self, r: &Raw) {
        if self.failure.is_some() {
            return;
        }
        let t = match self.time_base {
            TimeBase::HeaderStamp => r.stamp_ns,
            TimeBase::LogTime => r.log_ns,
        };
        let s = self.scale;
        let a = r.a.map(|c| c * s);
        let value = match (self.kind, self.projection) {
            (SourceKind::DeviceState, _) => [a[0], a[1], r.v[0] * s, r.v[1] * s],
            (_, Some(p)) => {
                let [u, v] = p.project(a);
                [u, v, 0.0, 0.0]
            }
            (_, None) => [a[0], a[1], a[2], 0.0],
        };
        let grid = &mut self.grid;
        if let Some(g) = self.resampler.push(t, value, &mut |g| grid.push(g)) {
            self.gaps_ns.push(g);
        }
        let segment = self.gaps_ns.len();
        if self.raw_counts.len() <= segment {
            self.raw_counts.resize(segment + 1, 0);
        }
        self.raw_counts[segment] += 1;
        self.drain();
    }

    fn finish(&mut self) {
        let grid = &mut self.grid;
        self.resampler.finish(&mut |g| grid.push(g));
        self.drain();
        let out = &mut self.differentiated;
        self.diff.finish(&mut |p, v| out.push((p, v)));
        self.emit_differentiated();
    }

    fn drain(&mut self) {
        let mut grid = std::mem::take(&mut self.grid);
        for g in grid.drain(..) {
            match self.kind {
                SourceKind::DeviceState => {
                    let v = g.value;
                    self.emit(g, Some([v[0], v[1], 0.0]), [v[2], v[3], 0.0]);
                }
                SourceKind::TwistStamped | SourceKind::Vector3Stamped => {
                    let v = g.value;
                    self.emit(g, None, [v[0], v[1], v[2]]);
                }
                SourceKind::PoseStamped | SourceKind::Csv => {
                    let out = &mut self.differentiated;
                    self.diff.push(g, &mut |p, v| out.push((p, v)));
                    self.emit_differentiated();
                }
            }
        }
        self.grid = grid;
    }

    fn emit_differentiated(&mut self) {
        let mut d = std::mem::take(&mut self.differentiated);
        for (p, v) in d.drain(..) {
            let q = p.value;
            self.emit(p, Some([q[0], q[1], q[2]]), [v[0], v[1], v[2]]);
        }
        self.differentiated = d;
    }

    fn emit(&mut self, g: GridPoint<4>, position: Option<[f64; 3]>, velocity: [f64; 3]) {
        if self.failure.is_some() {
            return;
        }
        if self.last_segment != Some(g.segment) {
            self.last_segment = Some(g.segment);
            self.segments += 1;
            self.segment_of.push(g.segment);
        }
        let label = self.labels.as_mut().and_then(|(runs, next)| {
            while *next < runs.times.len() && runs.times[*next] <= g.t_ns {
                *next += 1;
            }
            next.checked_sub(1).map(|i| runs.values[i])
        });
        let sample = LogSample {
            segment: self.segments - 1,
            k: g.k,
            t_ns: g.t_ns,
            position,
            velocity,
            label,
        };
        self.samples += 1;
        if let Err(e) = (self.each)(&sample) {
            self.failure = Some(e);
        }
    }
}

struct Feed<'p, 'a, F> {
    channels: &'p [u16],
    pipeline: &'p mut Pipeline<'a, F>,
    progress: &'p mut dyn FnMut(u64, u64),
}

impl<F: FnMut(&LogSample) -> Result<(), LogError>> LogVisitor for Feed<'_, '_, F> {
    fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
        if self.channels.contains(&m.header.channel_id) {
            if let Ok((stamp_ns, a, v)) = decode(Some(self.pipeline.kind), m.data) {
                self.pipeline.message(&Raw {
                    log_ns: signed(m.header.log_time),
                    stamp_ns,
                    a,
                    v,
                });
            }
            if let Some(e) = self.pipeline.failure.take() {
                return Err(e);
            }
        }
        Ok(())
    }

    fn progress(&mut self, done: u64, total: u64) {
        (self.progress)(done, total);
    }
}

impl LogScan {
    /// Whether the samples carry positions (own device state, PoseStamped).
    pub fn has_positions(&self) -> bool {
        self.source.kind.is_position() || self.source.kind == SourceKind::DeviceState
    }

    /// The second pass: reads the log again (or the held messages) and
    /// calls `each` for every sample in time order, `progress(done, total)`
    /// (bytes) as the file is read.
    ///
    /// # Errors
    /// The errors of [`read_log`] on the file, and `each`'s own.
    pub fn for_each(
        &self,
        progress: &mut dyn FnMut(u64, u64),
        each: impl FnMut(&LogSample) -> Result<(), LogError>,
    ) -> Result<StreamEnd, LogError> {
        let o = &self.options;
        let max_gap_ns = (o.max_gap_s * 1e9).round() as i64;
        let mut pipeline = Pipeline {
            kind: self.source.kind,
            scale: o.scale,
            projection: self.projection,
            time_base: self.time_base,
            resampler: StreamResampler::new(o.rate_hz, max_gap_ns),
            diff: Differentiator::new(1.0 / o.rate_hz),
            labels: self.has_labels.then_some((&self.labels, 0)),
            grid: Vec::new(),
            differentiated: Vec::new(),
            last_segment: None,
            segments: 0,
            raw_counts: Vec::new(),
            segment_of: Vec::new(),
            gaps_ns: Vec::new(),
            samples: 0,
            failure: None,
            each,
        };
        match &self.messages {
            Messages::File => {
                let mut feed = Feed {
                    channels: &self.source.channel_ids,
                    pipeline: &mut pipeline,
                    progress,
                };
                read_log(&self.path, &mut feed)?;
            }
            Messages::Held(raw) => {
                for r in raw {
                    pipeline.message(r);
                    if let Some(e) = pipeline.failure.take() {
                        return Err(e);
                    }
                }
            }
        }
        pipeline.finish();
        if let Some(e) = pipeline.failure.take() {
            return Err(e);
        }
        let rel = |t: i64| (t - self.origin_ns) as f64 * 1e-9;
        let gaps: Vec<Gap> = pipeline
            .gaps_ns
            .iter()
            .map(|&(a, b)| Gap {
                start_s: rel(a),
                end_s: rel(b),
            })
            .collect();
        let dropped = pipeline.diff.dropped;
        let warnings = second_pass_warnings(&gaps, o.max_gap_s, dropped);
        Ok(StreamEnd {
            samples: pipeline.samples,
            segments: pipeline.segments,
            source_samples: pipeline
                .segment_of
                .iter()
                .map(|&s| pipeline.raw_counts.get(s).copied().unwrap_or(0))
                .collect(),
            gaps,
            dropped_segments: dropped,
            warnings,
        })
    }
}
