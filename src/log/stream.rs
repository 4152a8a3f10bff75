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
//! - Projection: the models are planar, so positions are mapped to the
//!   working plane ([`StreamOptions::plane`], x–y by default); z is
//!   reported as its range (and, in x–y, a warning when it varies by more
//!   than 10 % of the x–y extent). [`Dims::Three`] keeps x, y and z as they
//!   are ([`super::scan`] only).
//! - Gaps: consecutive samples more than [`StreamOptions::max_gap_s`] apart
//!   end a segment; the recogniser is meant to be reset at each segment.
//! - Resampling: see [`super::resample`]. Positions are resampled, then
//!   differentiated on the grid; velocities are resampled directly.

use serde::Serialize;

use super::plane::{Plane, Projection};
use super::read::ReadReport;
use super::source::Candidate;

/// How many coordinates the models see.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Dims {
    /// Positions mapped to the working plane (the paper's planar models).
    #[default]
    Two,
    /// The 3-D positions as they are; the velocity is split against a 3-D
    /// reference ([`intent_core::decompose::decompose_spatial`]).
    Three,
}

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
    /// Planar samples in the working plane, or 3-D positions and
    /// velocities as they are (default planar; [`super::scan`] only).
    pub dims: Dims,
}

impl Default for StreamOptions {
    fn default() -> Self {
        Self {
            topic: None,
            rate_hz: 100.0,
            max_gap_s: 0.1,
            scale: 1.0,
            plane: Plane::Xy,
            dims: Dims::Two,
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
}
