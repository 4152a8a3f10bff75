//! A CSV recording → samples at the model rate, streamed: rows are read,
//! mapped to the working plane (or kept in 3-D), split at gaps, resampled
//! and differentiated one at a time, so memory does not grow with the
//! recording's length. The `fit` plane reads the file twice (once for the
//! fit). The same conventions as MCAP logs (`docs/mcap.md`): gaps longer
//! than `max_gap_s` end a segment, the grid starts at each segment's first
//! row, positions are interpolated linearly and differentiated by central
//! differences ([`super::resample`]).

use std::path::Path;

use serde::Serialize;

use super::csv::{for_each_row, CsvOptions, CsvSummary};
use super::plane::{Plane, PlaneFit, Projection};
use super::read::ReadReport;
use super::resample::{Differentiator, GridPoint, StreamResampler};
use super::source::{Candidate, SourceKind};
use super::stream::{Dims, Gap, Segment, TimeBase, VelocityStream};
use super::LogError;

/// How to read a CSV recording into samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingOptions {
    /// The CSV layout and units.
    pub csv: CsvOptions,
    /// The working plane of 3-D rows (2-D rows lie in x–y).
    pub plane: Plane,
    /// Planar or 3-D samples.
    pub dims: Dims,
    /// Sample rate of the output, Hz (the model's; default 100).
    pub rate_hz: f64,
    /// Longest time between rows inside one segment, s (default 0.1).
    pub max_gap_s: f64,
}

impl Default for RecordingOptions {
    fn default() -> Self {
        Self {
            csv: CsvOptions::default(),
            plane: Plane::Xy,
            dims: Dims::Two,
            rate_hz: 100.0,
            max_gap_s: 0.1,
        }
    }
}

/// One sample at the output rate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Segment index.
    pub segment: usize,
    /// Index in the segment.
    pub k: u64,
    /// Time, ns on the recording's clock.
    pub t_ns: i64,
    /// Position, m: plane coordinates (u, v, 0) in 2-D, x, y, z in 3-D.
    pub position: [f64; 3],
    /// Velocity, m/s, in the same coordinates.
    pub velocity: [f64; 3],
}

/// What reading a recording found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingInfo {
    /// The rows and columns read.
    pub csv: CsvSummary,
    /// The plane used, with its normal and residual (2-D output).
    pub projection: Option<Projection>,
    /// Output samples.
    pub samples: u64,
    /// Segments with at least one sample.
    pub segments: usize,
    /// Gaps between segments, s after the first row.
    pub gaps: Vec<Gap>,
    /// Segments of a single row (no velocity), dropped.
    pub dropped_segments: usize,
    /// Time of the first row, ns.
    pub origin_ns: i64,
    /// Output rate, Hz.
    pub rate_hz: f64,
    /// Everything a user should know about (gaps, a poor plane).
    pub warnings: Vec<String>,
}

fn check(o: &RecordingOptions) -> Result<(), LogError> {
    if !(o.rate_hz.is_finite() && o.rate_hz > 0.0 && o.rate_hz <= 1e6) {
        return Err(LogError::InvalidOptions(format!(
            "rate {} Hz must be in (0, 1e6]",
            o.rate_hz
        )));
    }
    if !(o.max_gap_s.is_finite() && o.max_gap_s > 0.0) {
        return Err(LogError::InvalidOptions(format!(
            "maximum gap {} s must be positive",
            o.max_gap_s
        )));
    }
    Ok(())
}

/// The projection of `path`'s rows for `plane`: a first pass for `fit`.
fn projection_for(
    path: &Path,
    o: &RecordingOptions,
) -> Result<(Projection, Option<CsvSummary>), LogError> {
    if o.plane != Plane::Fit {
        return Ok((Projection::fixed(o.plane), None));
    }
    let mut fit = PlaneFit::default();
    let summary = for_each_row::<LogError>(path, &o.csv, |r| {
        fit.push(r.p);
        Ok(())
    })?;
    let projection = fit
        .finish()
        .map_err(|e| LogError::InvalidOptions(format!("{}: --plane fit: {e}", path.display())))?;
    Ok((projection, Some(summary)))
}

/// Streams the recording at `path` as samples at `o.rate_hz` (module docs),
/// calling `each` in time order.
///
/// # Errors
/// [`LogError::InvalidOptions`]; [`LogError::Csv`] naming the line and
/// column of a bad row (the samples before it were already handed to
/// `each`); `each`'s own errors.
pub fn stream_csv(
    path: &Path,
    o: &RecordingOptions,
    mut each: impl FnMut(&Sample) -> Result<(), LogError>,
) -> Result<RecordingInfo, LogError> {
    check(o)?;
    let (mut projection, _) = projection_for(path, o)?;
    let three = o.dims == Dims::Three;
    let max_gap_ns = (o.max_gap_s * 1e9).round() as i64;
    let mut resampler = StreamResampler::<3>::new(o.rate_hz, max_gap_ns);
    let mut diff = Differentiator::<3>::new(1.0 / o.rate_hz);
    let mut moments = PlaneFit::default();
    let (mut samples, mut segments_seen) = (0u64, None::<usize>);
    let mut gaps_ns = Vec::new();
    let mut failure: Option<LogError> = None;
    let mut sink = |p: GridPoint<3>, v: [f64; 3]| {
        if failure.is_some() {
            return;
        }
        samples += 1;
        segments_seen = Some(p.segment);
        let s = Sample {
            segment: p.segment,
            k: p.k,
            t_ns: p.t_ns,
            position: p.value,
            velocity: v,
        };
        if let Err(e) = each(&s) {
            failure = Some(e);
        }
    };
    let summary = for_each_row::<LogError>(path, &o.csv, |r| {
        moments.push(r.p);
        let value = if three {
            r.p
        } else {
            let [u, v] = projection.project(r.p);
            [u, v, 0.0]
        };
        if let Some(g) = resampler.push(r.t_ns, value, &mut |g| diff.push(g, &mut sink)) {
            gaps_ns.push(g);
        }
        Ok(())
    })?;
    resampler.finish(&mut |g| diff.push(g, &mut sink));
    diff.finish(&mut sink);
    if let Some(e) = failure {
        return Err(e);
    }
    if o.plane != Plane::Fit {
        projection = moments.report_fixed(o.plane);
    }
    let origin_ns = summary.first_ns;
    let gaps: Vec<Gap> = gaps_ns
        .iter()
        .map(|&(a, b)| Gap {
            start_s: (a - origin_ns) as f64 * 1e-9,
            end_s: (b - origin_ns) as f64 * 1e-9,
        })
        .collect();
    let segments = segments_seen.map_or(0, |_| gaps.len() + 1 - diff.dropped);
    let warnings = warnings(o, &summary, &projection, &moments, &gaps, diff.dropped);
    Ok(RecordingInfo {
        projection: (!three).then_some(projection),
        csv: summary,
        samples,
        segments,
        gaps,
        dropped_segments: diff.dropped,
        origin_ns,
        rate_hz: o.rate_hz,
        warnings,
    })
}

fn warnings(
    o: &RecordingOptions,
    summary: &CsvSummary,
    projection: &Projection,
    moments: &PlaneFit,
    gaps: &[Gap],
    dropped: usize,
) -> Vec<String> {
    let mut w = Vec::new();
    if !gaps.is_empty() {
        w.push(format!(
            "{} gaps longer than {} s split the recording into segments (first at {:.3} s)",
            gaps.len(),
            o.max_gap_s,
            gaps[0].start_s
        ));
    }
    if dropped > 0 {
        w.push(format!(
            "{dropped} segments of a single row give no velocity and were dropped"
        ));
    }
    if summary.has_z && o.dims == Dims::Two {
        let residual = projection.rms_residual_m.unwrap_or(0.0);
        let spread = moments.in_plane_rms(projection);
        if residual > 0.1 * spread && residual > 0.0 {
            w.push(format!(
                "the positions leave the {:?} plane by {:.4} m RMS ({:.4} m RMS within it): consider --plane fit or --dims 3",
                o.plane, residual, spread
            ));
        }
    }
    w
}

/// The time of the first data row of the CSV recording at `path`, ns (the
/// stream's time 0), reading no further than that row.
///
/// # Errors
/// [`LogError::Csv`] for a bad header or first row (an empty file is
/// `Ok(None)`: the full read reports it).
pub fn first_row_ns(path: &Path, csv: &CsvOptions) -> Result<Option<i64>, LogError> {
    enum Stop {
        Csv(super::csv::CsvError),
        First(i64),
    }
    impl From<super::csv::CsvError> for Stop {
        fn from(e: super::csv::CsvError) -> Self {
            Self::Csv(e)
        }
    }
    match for_each_row::<Stop>(path, csv, |r| Err(Stop::First(r.t_ns))) {
        Err(Stop::First(t)) => Ok(Some(t)),
        Err(Stop::Csv(e)) if matches!(e.problem, super::csv::CsvProblem::Empty) => Ok(None),
        Err(Stop::Csv(e)) => Err(e.into()),
        Ok(s) => Ok(Some(s.first_ns)),
    }
}

/// Reads a CSV recording whole into a [`VelocityStream`] (planar), for
/// `replay` and the other consumers of MCAP streams. Memory grows with the
/// length; [`stream_csv`] does not.
///
/// # Errors
/// As [`stream_csv`].
pub fn read_csv_stream(path: &Path, o: &RecordingOptions) -> Result<VelocityStream, LogError> {
    let mut o = o.clone();
    o.dims = Dims::Two;
    let mut segments: Vec<Segment> = Vec::new();
    let mut current = None;
    let info = stream_csv(path, &o, |s| {
        if current != Some(s.segment) {
            current = Some(s.segment);
            segments.push(Segment {
                start_ns: s.t_ns,
                start_s: 0.0,
                velocity: Vec::new(),
                position: Some(Vec::new()),
                labels: None,
                source_samples: 0,
            });
        }
        if let Some(seg) = segments.last_mut() {
            seg.velocity.push([s.velocity[0], s.velocity[1]]);
            if let Some(p) = seg.position.as_mut() {
                p.push([s.position[0], s.position[1]]);
            }
        }
        Ok(())
    })?;
    for seg in &mut segments {
        seg.start_s = (seg.start_ns - info.origin_ns) as f64 * 1e-9;
    }
    Ok(VelocityStream::from_csv(
        path,
        info,
        segments,
        TimeBase::LogTime,
    ))
}

impl VelocityStream {
    /// The stream of a CSV recording read by
    /// [`read_csv_stream`]: its report lists no channel
    /// and counts the rows as messages; the source is the file itself.
    pub fn from_csv(
        path: &Path,
        info: RecordingInfo,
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
