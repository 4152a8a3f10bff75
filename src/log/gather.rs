//! A log's chosen channel gathered into a [`VelocityStream`] of planar
//! segments, from the samples [`super::scan`] streams.

use std::path::Path;

use super::scan::scan_log;
use super::stream::{Dims, Segment, StreamOptions, VelocityStream};
use super::LogError;

/// Reads the chosen channel of a log into a [`VelocityStream`]: the
/// samples of [`super::scan::scan_log`] gathered into segments (memory
/// grows with the log; [`super::scan::LogScan::for_each`] streams them).
/// Planar: `options.dims` must be [`Dims::Two`].
///
/// # Errors
/// [`LogError::InvalidOptions`]; the errors of [`super::read::read_log`]
/// and of [`super::source::choose`]. A damaged file is not an error: the stream
/// holds what was read before the fault, and the fault is in
/// `report.faults` and `warnings`.
pub fn read_stream(path: &Path, options: &StreamOptions) -> Result<VelocityStream, LogError> {
    read_stream_with_progress(path, options, &mut |_, _| {})
}

/// [`read_stream`], calling `progress(done, total)` (bytes) as the file is
/// read (twice: once per pass).
///
/// # Errors
/// As [`read_stream`].
pub fn read_stream_with_progress(
    path: &Path,
    options: &StreamOptions,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<VelocityStream, LogError> {
    if options.dims != Dims::Two {
        return Err(LogError::InvalidOptions(
            "a velocity stream is planar; stream 3-D samples with scan_log".into(),
        ));
    }
    let scan = scan_log(path, options, progress)?;
    let rel = |t: i64| (t - scan.origin_ns) as f64 * 1e-9;
    let positions = scan.has_positions();
    let mut segments: Vec<Segment> = Vec::new();
    let end = scan.for_each(progress, |s| {
        if segments.len() == s.segment {
            segments.push(Segment {
                start_ns: s.t_ns,
                start_s: rel(s.t_ns),
                velocity: Vec::new(),
                position: positions.then(Vec::new),
                labels: scan.has_labels.then(Vec::new),
                source_samples: 0,
            });
        }
        let seg = &mut segments[s.segment];
        seg.velocity.push([s.velocity[0], s.velocity[1]]);
        if let (Some(p), Some(q)) = (seg.position.as_mut(), s.position) {
            p.push([q[0], q[1]]);
        }
        if let Some(l) = seg.labels.as_mut() {
            l.push(s.label);
        }
        Ok(())
    })?;
    for (seg, n) in segments.iter_mut().zip(&end.source_samples) {
        seg.source_samples = *n;
    }
    let mut warnings = scan.warnings;
    warnings.extend(end.warnings);
    Ok(VelocityStream {
        report: scan.report,
        source: scan.source,
        time_base: scan.time_base,
        rate_hz: scan.rate_hz,
        origin_ns: scan.origin_ns,
        segments,
        gaps: end.gaps,
        messages_used: scan.messages_used,
        decode_errors: scan.decode_errors,
        z_range: scan.z_range,
        projection: scan.projection,
        warnings,
    })
}
