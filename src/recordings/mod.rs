//! Users' own recordings, CSV or MCAP, walked sample by sample with what
//! the recogniser is fed and their labels; training on them ([`train`])
//! and scoring a model on them, with leave-one-group-out
//! cross-validation ([`score`], [`cv`]).
//!
//! [`walk`] is the one pipeline every consumer uses: the stream at the
//! model rate, streamed ([`crate::log::stream_csv`] for CSV,
//! [`crate::log::scan_log`] for MCAP), the reference direction
//! ([`crate::replay::References`]: the scene's task progress or explicit
//! paths, else the heading; in 3-D the 3-D heading and
//! [`intent_core::decompose::decompose_spatial`]), and the labels
//! ([`crate::labels`]).

pub mod adapt;
pub mod cv;
pub mod goal;
pub mod report;
pub mod score;
pub mod train;

use std::path::{Path, PathBuf};

use intent_core::decompose::decompose_spatial;
use intent_core::{Vec2, Vec3, Vector};
use intent_sim::scene::Scene;

use crate::labels::{IntervalError, LabelSource, SceneLabeller};
use crate::log::plane::Projection;
use crate::log::{self, Dims, LogError, RecordingOptions, StreamOptions};
use crate::replay::{self, Heading, ReferenceMode, References, ReplayError, ReplayScene};

/// File format of a recording, by its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// `.csv` (any case).
    Csv,
    /// Anything else: an MCAP log.
    Mcap,
}

impl Format {
    /// The format of `path` by its extension.
    pub fn of(path: &Path) -> Self {
        match path.extension().and_then(|e| e.to_str()) {
            Some(e) if e.eq_ignore_ascii_case("csv") => Self::Csv,
            _ => Self::Mcap,
        }
    }
}

/// Why a recording could not be walked, trained on or scored.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordingError {
    /// Reading the recording failed (a bad CSV row names its line and column).
    #[error(transparent)]
    Log(#[from] LogError),
    /// The reference or the replay settings.
    #[error(transparent)]
    Replay(#[from] ReplayError),
    /// A bad interval file (names the line).
    #[error(transparent)]
    Labels(#[from] IntervalError),
    /// The model or training failed.
    #[error(transparent)]
    Model(#[from] intent_sim::model::ModelError),
    /// The core refused a sample or a setting.
    #[error("{0}")]
    Core(#[from] intent_core::Error),
    /// Settings that do not fit together, naming the recording.
    #[error("{0}")]
    Invalid(String),
}

/// One recording with its labels and scene.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// The file (CSV by extension, else MCAP).
    pub path: PathBuf,
    /// Where its labels come from.
    pub labels: LabelSource,
    /// Its scene (for an MCAP log, `None` uses the log's own, if any).
    pub scene: Option<Scene>,
}

/// How recordings are read.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkOptions {
    /// CSV layout, units, plane, dimensions, rate and gap limit (the rate,
    /// gap and plane apply to MCAP logs too).
    pub recording: RecordingOptions,
    /// MCAP topic (`None`: chosen as `replay` does).
    pub topic: Option<String>,
    /// MCAP length unit, metres per unit.
    pub mcap_scale: f64,
    /// Reference direction; `None`: the scene's when there is a scene,
    /// else the heading.
    pub reference: Option<ReferenceMode>,
    /// Averaging time of the heading reference, s.
    pub heading_window_s: f64,
    /// The goal inference in a scene of candidate goals (the evaluated
    /// model's `goals.inference`).
    pub goal_inference: intent_core::goal::GoalInferenceConfig,
}

impl Default for WalkOptions {
    fn default() -> Self {
        Self {
            recording: RecordingOptions::default(),
            topic: None,
            mcap_scale: 1.0,
            reference: None,
            heading_window_s: replay::DEFAULT_HEADING_WINDOW_S,
            goal_inference: Default::default(),
        }
    }
}

impl WalkOptions {
    /// These options with the goal inference of the evaluated `model`, or
    /// of the recipe's `settings` when a recipe is cross-validated
    /// instead (`model` none): what `intent eval` and Python's
    /// `recordings_evaluate` score goals with.
    pub fn with_goals_of(
        mut self,
        model: Option<&intent_sim::model::IntentModel>,
        settings: &intent_sim::deploy::DeploySettings,
    ) -> Self {
        self.goal_inference = model.map_or(settings.goals.inference, |m| m.goals.inference);
        self
    }
}

/// One sample as the recogniser gets it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walked {
    /// Time since the recording's first sample, ns.
    pub t_ns: i64,
    /// The same, s.
    pub t_s: f64,
    /// First sample of a segment (after a gap, or the first).
    pub segment_start: bool,
    /// Position in the working plane, m (2-D with positions).
    pub position: Option<Vec2>,
    /// Velocity fed to the recogniser, m/s (in 3-D: (v_p, v_o)).
    pub velocity: Vec2,
    /// Reference fed to the recogniser (in 3-D: (1, 0)).
    pub reference: Vec2,
    /// Goals acquired so far, while the scene reference runs.
    pub pending: Option<usize>,
    /// The most probable of a scene's candidate goals (`"order": "any"`,
    /// target index) after this sample, from the positions so far.
    pub goal: Option<usize>,
}

/// An item with its label, in sample order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Labelled<T> {
    /// What the first stage made of the sample.
    pub item: T,
    /// The sample's label (`None`: unlabelled).
    pub label: Option<u8>,
    /// First sample of a segment.
    pub segment_start: bool,
}

/// What walking a recording found.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkInfo {
    /// Samples walked.
    pub samples: u64,
    /// Rows (CSV) or messages (MCAP) read.
    pub rows: u64,
    /// The reference actually used.
    pub reference: ReferenceMode,
    /// The plane of a CSV recording (2-D).
    pub projection: Option<Projection>,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Warnings (gaps, fallbacks, a damaged log).
    pub warnings: Vec<String>,
}

/// A recording's raw sample before the reference: absolute time, segment,
/// position and velocity (3-D; z = 0 for planar sources), the log's label.
struct Raw {
    t_ns: i64,
    segment: usize,
    position: Option<[f64; 3]>,
    velocity: [f64; 3],
    log_label: Option<u8>,
}

/// The per-sample state of [`walk`].
struct Walker<'s, T, F, G> {
    refs: References<'s>,
    heading3: Option<Heading<Vec3>>,
    labels: &'s LabelSource,
    cursor: Option<crate::labels::IntervalCursor<'s>>,
    labeller: Option<SceneLabeller<'s, (T, bool)>>,
    origin_ns: Option<i64>,
    last_segment: Option<usize>,
    samples: u64,
    first: F,
    then: G,
    failed: Option<RecordingError>,
}

impl<T, F, G> Walker<'_, T, F, G>
where
    F: FnMut(&Walked) -> Result<T, RecordingError>,
    G: FnMut(Labelled<T>) -> Result<(), RecordingError>,
{
    fn deliver(then: &mut G, failed: &mut Option<RecordingError>, l: Labelled<T>) {
        if failed.is_none() {
            if let Err(e) = then(l) {
                *failed = Some(e);
            }
        }
    }

    /// The velocity fed to the recogniser at `t_ns` (stream time; `t_s`
    /// since the start), its reference and the pending goal: in 3-D the
    /// components against the 3-D heading (reference +x), in the plane the
    /// velocity against the replay's reference.
    fn components(
        (refs, heading3): (&mut References<'_>, &mut Option<Heading<Vec3>>),
        t_ns: i64,
        t_s: f64,
        position: Option<Vec2>,
        v: [f64; 3],
    ) -> (Vec2, Vec2, Option<usize>) {
        match heading3.as_mut() {
            Some(h) => {
                let v3 = Vec3::new(v[0], v[1], v[2]);
                let c = decompose_spatial(v3, h.push(v3));
                (
                    Vec2::new(c.parallel, c.orthogonal),
                    Vec2::new(1.0, 0.0),
                    None,
                )
            }
            None => {
                let v2 = Vec2::new(v[0], v[1]);
                let r = refs.next(t_ns, t_s, position, v2);
                (v2, r, refs.pending())
            }
        }
    }

    fn sample(&mut self, raw: Raw) {
        if self.failed.is_some() {
            return;
        }
        let origin = *self.origin_ns.get_or_insert(raw.t_ns);
        let segment_start = self.last_segment != Some(raw.segment);
        self.last_segment = Some(raw.segment);
        let (then, failed) = (&mut self.then, &mut self.failed);
        let mut out = |(item, start): (T, bool), l: u8| {
            let l = Labelled {
                item,
                label: Some(l),
                segment_start: start,
            };
            Self::deliver(then, failed, l);
        };
        if segment_start {
            self.refs.segment_start();
            if let Some(h) = self.heading3.as_mut() {
                h.reset();
            }
            if let Some(lab) = self.labeller.as_mut() {
                lab.segment_start(&mut out);
            }
        }
        let t_ns = raw.t_ns - origin;
        let t_s = t_ns as f64 * 1e-9;
        let v = raw.velocity;
        let position = raw.position.map(|p| Vec2::new(p[0], p[1]));
        let refs = (&mut self.refs, &mut self.heading3);
        let (velocity, reference, pending) = Self::components(refs, raw.t_ns, t_s, position, v);
        // The 3-D heading path does not step the planar references.
        let goal = (self.heading3.is_none() && position.is_some())
            .then(|| self.refs.goal().map(|(g, _)| g))
            .flatten();
        let walked = Walked {
            t_ns,
            t_s,
            segment_start,
            position,
            velocity,
            reference,
            pending,
            goal,
        };
        self.samples += 1;
        let item = match (self.first)(&walked) {
            Ok(item) => item,
            Err(e) => {
                self.failed = Some(e);
                return;
            }
        };
        let label = match (self.labels, self.cursor.as_mut(), self.labeller.as_mut()) {
            (_, _, Some(lab)) => {
                let p = position.unwrap_or(Vec2::ZERO);
                lab.push(t_s, p, velocity, (item, segment_start), &mut out);
                return;
            }
            (_, Some(c), None) => c.at(t_ns),
            (LabelSource::Log, None, None) => raw.log_label,
            _ => None,
        };
        Self::deliver(
            then,
            failed,
            Labelled {
                item,
                label,
                segment_start,
            },
        );
    }

    fn finish(mut self) -> Result<u64, RecordingError> {
        let (then, failed) = (&mut self.then, &mut self.failed);
        if let Some(lab) = self.labeller.as_mut() {
            lab.finish(&mut |(item, start): (T, bool), l: u8| {
                let l = Labelled {
                    item,
                    label: Some(l),
                    segment_start: start,
                };
                Self::deliver(then, failed, l);
            });
        }
        match self.failed {
            Some(e) => Err(e),
            None => Ok(self.samples),
        }
    }
}

/// Walks `input` sample by sample: `first` makes an item of each sample
/// as the recogniser gets it (in time order, at once); `then` gets the
/// items with their labels, in the same order (with the scene labeller up
/// to its `t_rest` later).
///
/// # Errors
/// Reading errors (a bad CSV row names its line and column), a scene
/// labeller or scene reference without a scene or without positions,
/// `--dims 3` with a scene or the scene labeller, and the closures' own
/// errors.
pub fn walk<T>(
    input: &Input,
    o: &WalkOptions,
    first: impl FnMut(&Walked) -> Result<T, RecordingError>,
    then: impl FnMut(Labelled<T>) -> Result<(), RecordingError>,
) -> Result<WalkInfo, RecordingError> {
    let name = input.path.display();
    let three = o.recording.dims == Dims::Three;
    match Format::of(&input.path) {
        Format::Csv => {
            let scene = input.scene.clone().map(|scene| ReplayScene {
                scene,
                task: None,
                servo: None,
            });
            if three && (scene.is_some() || matches!(input.labels, LabelSource::Scene(_))) {
                return Err(RecordingError::Invalid(format!(
                    "{name}: --dims 3 scores against the 3-D heading; scenes are planar (leave out --scene and --label-from-scene)"
                )));
            }
            if matches!(input.labels, LabelSource::Log) {
                return Err(RecordingError::Invalid(format!(
                    "{name}: a CSV recording has no label channel: give --labels FILE or --label-from-scene"
                )));
            }
            let mut w = walker(input, o, scene.as_ref(), true, three, first, then)?;
            let info = log::stream_csv(&input.path, &o.recording, |s| {
                w.sample(Raw {
                    t_ns: s.t_ns,
                    segment: s.segment,
                    position: Some(s.position),
                    velocity: s.velocity,
                    log_label: None,
                });
                Ok(())
            })?;
            let reference = w.refs.mode();
            w.finish()?;
            Ok(WalkInfo {
                samples: info.samples,
                rows: info.csv.rows,
                reference: if three {
                    ReferenceMode::Heading
                } else {
                    reference
                },
                projection: info.projection,
                rate_hz: info.rate_hz,
                warnings: info.warnings,
            })
        }
        Format::Mcap => walk_mcap(input, o, first, then),
    }
}

/// The walker for a recording with (optionally) a scene.
fn walker<'s, T, F, G>(
    input: &'s Input,
    o: &WalkOptions,
    scene: Option<&'s ReplayScene>,
    has_positions: bool,
    three: bool,
    first: F,
    then: G,
) -> Result<Walker<'s, T, F, G>, RecordingError> {
    let mode = o.reference.unwrap_or(if scene.is_some() {
        ReferenceMode::Scene
    } else {
        ReferenceMode::Heading
    });
    let rate = o.recording.rate_hz;
    let refs = References::new(mode, scene, has_positions, rate, o.heading_window_s)?
        .with_goal_inference(o.goal_inference);
    let labeller = match &input.labels {
        LabelSource::Scene(rules) => {
            rules.validate().map_err(RecordingError::Invalid)?;
            let scene = scene.ok_or_else(|| {
                RecordingError::Invalid(format!(
                    "{}: --label-from-scene needs a scene (--scene FILE, or a log with an intent.Scene channel)",
                    input.path.display()
                ))
            })?;
            if !has_positions {
                return Err(RecordingError::Invalid(format!(
                    "{}: --label-from-scene needs positions; this source carries velocities only",
                    input.path.display()
                )));
            }
            Some(SceneLabeller::new(&scene.scene, *rules))
        }
        _ => None,
    };
    let heading_n = intent_system::heading::heading_samples(o.heading_window_s, rate);
    Ok(Walker {
        refs,
        heading3: three.then(|| Heading::new(heading_n)),
        labels: &input.labels,
        cursor: match &input.labels {
            LabelSource::Intervals(i) => Some(i.cursor()),
            _ => None,
        },
        labeller,
        origin_ns: None,
        last_segment: None,
        samples: 0,
        first,
        then,
        failed: None,
    })
}

fn walk_mcap<T>(
    input: &Input,
    o: &WalkOptions,
    first: impl FnMut(&Walked) -> Result<T, RecordingError>,
    then: impl FnMut(Labelled<T>) -> Result<(), RecordingError>,
) -> Result<WalkInfo, RecordingError> {
    let name = input.path.display();
    let three = o.recording.dims == Dims::Three;
    if three && (input.scene.is_some() || matches!(input.labels, LabelSource::Scene(_))) {
        return Err(RecordingError::Invalid(format!(
            "{name}: --dims 3 scores against the 3-D heading; scenes are planar (leave out --scene and --label-from-scene)"
        )));
    }
    let options = StreamOptions {
        topic: o.topic.clone(),
        rate_hz: o.recording.rate_hz,
        max_gap_s: o.recording.max_gap_s,
        scale: o.mcap_scale,
        plane: o.recording.plane,
        dims: o.recording.dims,
    };
    let scan = log::scan_log(&input.path, &options, &mut |_, _| {})?;
    if matches!(input.labels, LabelSource::Log) && !scan.has_labels {
        return Err(RecordingError::Invalid(format!(
            "{name}: no labels (the log has no intent.Label channel): give --labels FILE or --label-from-scene"
        )));
    }
    // A 3-D walk has no scene: the reference is the 3-D heading.
    let scene = match three {
        true => None,
        false => replay::scene_for_log(&input.path, &scan.report, input.scene.clone())?,
    };
    let scene = scene.map(|s| s.0);
    let has_positions = scan.has_positions();
    let mut w = walker(input, o, scene.as_ref(), has_positions, three, first, then)?;
    let end = scan.for_each(&mut |_, _| {}, |s| {
        w.sample(Raw {
            t_ns: s.t_ns,
            segment: s.segment,
            position: s.position,
            velocity: s.velocity,
            log_label: s.label,
        });
        Ok(())
    })?;
    let reference = if three {
        ReferenceMode::Heading
    } else {
        w.refs.mode()
    };
    let samples = w.finish()?;
    let mut warnings = scan.warnings;
    warnings.extend(end.warnings);
    Ok(WalkInfo {
        samples,
        rows: scan.messages_used,
        reference,
        projection: scan.projection,
        rate_hz: scan.rate_hz,
        warnings,
    })
}

/// `pattern` with `{stem}` replaced by the file stem of `recording`
/// (per-recording label and scene files: `labels/{stem}.csv`).
pub fn per_recording(pattern: &str, recording: &Path) -> PathBuf {
    let stem = recording
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    PathBuf::from(pattern.replace("{stem}", &stem))
}
