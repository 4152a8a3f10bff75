//! Scoring a model on labelled recordings, with the experiment's own
//! online definitions: a sample counts when it has a label and a decision;
//! accuracy is correct / counted samples, pooled over recordings; latency
//! is the experiment's [`LatencyTally`] (time from a label change to the
//! first sample whose decision matches the new label, before the next
//! change; changes not recognised by then are missed). So on simulated
//! logs with their true labels the figures are those of the experiment's
//! online evaluation for the same model and trials.
//!
//! Per-class accuracy is the share of a class's counted samples decided
//! as that class (the confusion matrix's row-normalised diagonal). Its 95 %
//! interval is the percentile bootstrap over recordings
//! ([`bootstrap_ci95`], units = recordings, as the experiment resamples
//! trials).

use std::path::PathBuf;

use intent_core::{Vec2, Vector};
use intent_sim::experiment::stats::{bootstrap_ci95, percentile, pooled_ratio};
use intent_sim::experiment::{LatencySummary, LatencyTally};
use intent_sim::model::IntentModel;
use intent_sim::scene::Scene;
use intent_sim::system::System;
use intent_system::servo::recognise_sample;
use serde::Serialize;

use super::goal::{GoalSamples, GoalScore, FRACTIONS};
use super::{walk, Format, Input, RecordingError, WalkOptions};
use crate::labels::LabelSource;
use crate::replay::ReferenceMode;

/// Samples of a run held before a recognised run is handed to the tally
/// (bounds memory: only the current run since its last match is kept).
const LATENCY_CHUNK: usize = 4096;

/// Feeds [`LatencyTally::add`] run by run so that memory is bounded by
/// the longest not-yet-recognised run, with the same result as one call
/// over a whole segment (a change is counted in the call whose slice
/// holds the sample before it and its run).
#[derive(Default)]
struct LatencyFeed {
    labels: Vec<usize>,
    decisions: Vec<Option<usize>>,
    matched: bool,
}

impl LatencyFeed {
    fn flush(&mut self, tally: &mut LatencyTally, dt: f64) {
        if self.labels.len() >= 2 {
            tally.add(&self.labels, &self.decisions, dt);
        }
    }

    /// Keeps only the last sample (the one before a change, or the run's
    /// continuation).
    fn keep_last(&mut self) {
        let n = self.labels.len();
        if n > 1 {
            self.labels.drain(..n - 1);
            self.decisions.drain(..n - 1);
        }
        self.matched = false;
    }

    fn push(
        &mut self,
        tally: &mut LatencyTally,
        label: Option<usize>,
        decision: Option<usize>,
        segment_start: bool,
        dt: f64,
    ) {
        let Some(l) = label.filter(|_| !segment_start || self.labels.is_empty()) else {
            self.flush(tally, dt);
            self.labels.clear();
            self.decisions.clear();
            self.matched = false;
            if let Some(l) = label {
                self.labels.push(l);
                self.decisions.push(decision);
            }
            return;
        };
        if self.labels.last().is_some_and(|&last| last != l) {
            self.flush(tally, dt);
            self.keep_last();
        }
        self.labels.push(l);
        self.decisions.push(decision);
        self.matched |= self.labels.len() > 1 && decision == Some(l);
        if self.matched && self.labels.len() > LATENCY_CHUNK {
            self.flush(tally, dt);
            self.keep_last();
        }
    }
}

/// The score of one recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RecordingScore {
    /// The recording.
    pub path: PathBuf,
    /// Its group (cross-validation), or `""`.
    pub group: String,
    /// Samples walked.
    pub samples: u64,
    /// Samples with a label.
    pub labelled: u64,
    /// Counts of labelled samples with a decision: rows label, columns decision.
    pub confusion: Vec<Vec<u64>>,
    /// Labelled samples without a decision, per label.
    pub undecided: Vec<u64>,
    /// Time decided as each class over all samples, s.
    pub decided_time_s: Vec<f64>,
    /// Time without a decision, s.
    pub undecided_time_s: f64,
    /// Time labelled as each class, s.
    pub label_time_s: Vec<f64>,
    /// Recognised label changes: (new class, latency s).
    pub latencies: Vec<(usize, f64)>,
    /// Label changes not recognised before the next.
    pub missed: usize,
    /// The reference used.
    pub reference: ReferenceMode,
    /// Warnings of the reading.
    pub warnings: Vec<String>,
    /// Which goal was reached and when the inference knew it, in a scene
    /// of candidate goals ([`super::goal`]).
    pub goal: Option<GoalScore>,
}

/// The scene to score `input` in: its own, else an MCAP log's recorded one.
///
/// # Errors
/// Reading the log's scene channel.
pub fn scene_of(input: &Input) -> Result<Option<Scene>, RecordingError> {
    if input.scene.is_some() || Format::of(&input.path) == Format::Csv {
        return Ok(input.scene.clone());
    }
    let channels = crate::log::own::read_scene_channels(&input.path)?;
    match channels.scene {
        Some(recorded) => Ok(Some(
            intent_sim::to_log::scene_from_trial_scene(&recorded, intent_sim::scene::PAPER_DWELL)
                .map_err(|e| {
                RecordingError::Invalid(format!("{}: recorded scene: {e}", input.path.display()))
            })?,
        )),
        None => Ok(None),
    }
}

/// One scored sample as the recogniser saw it, with its label and the
/// decision (what `intent eval --samples` writes, so that another
/// classifier can be scored on the same samples).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoredSample {
    /// Time since the recording's first sample, s.
    pub t_s: f64,
    /// First sample of a segment.
    pub segment_start: bool,
    /// Position in the working plane, m (none for velocity-only sources).
    pub position: Option<Vec2>,
    /// Velocity fed to the recogniser, m/s.
    pub velocity: Vec2,
    /// Unit reference direction fed to the recogniser.
    pub reference: Vec2,
    /// Distance from the position to the pending goal's centre, m (none
    /// without a scene or positions).
    pub goal_distance_m: Option<f64>,
    /// The label's class index (none: unlabelled).
    pub label: Option<usize>,
    /// The decision's class index, the unknown index for `unknown`, or
    /// none (undecided).
    pub decision: Option<usize>,
}

impl RecordingScore {
    /// Nothing counted yet for the recording at `path`, of `n` classes.
    fn empty(path: PathBuf, n: usize) -> Self {
        Self {
            path,
            group: String::new(),
            samples: 0,
            labelled: 0,
            confusion: vec![vec![0; n]; n],
            undecided: vec![0; n],
            decided_time_s: vec![0.0; n],
            undecided_time_s: 0.0,
            label_time_s: vec![0.0; n],
            latencies: Vec::new(),
            missed: 0,
            reference: ReferenceMode::Heading,
            warnings: Vec::new(),
            goal: None,
        }
    }

    /// Counts one sample of `dt` s, with its class `label` and `decision`
    /// (both `None` when absent or out of range).
    fn count(&mut self, label: Option<usize>, decision: Option<usize>, dt: f64) {
        match decision {
            Some(d) => self.decided_time_s[d] += dt,
            None => self.undecided_time_s += dt,
        }
        self.samples += 1;
        if let Some(c) = label {
            self.labelled += 1;
            self.label_time_s[c] += dt;
            match decision {
                Some(d) => self.confusion[c][d] += 1,
                None => self.undecided[c] += 1,
            }
        }
    }
}

/// Scores `model` on one labelled recording; `sample` gets every sample
/// in order.
///
/// # Errors
/// As [`walk`]; the model's system cannot be built.
pub fn score_recording(
    input: &Input,
    model: &IntentModel,
    o: &WalkOptions,
    sample: &mut dyn FnMut(&ScoredSample),
) -> Result<RecordingScore, RecordingError> {
    let scene = scene_of(input)?;
    let goals = scene.as_ref().map(Scene::goals).unwrap_or_default();
    let system = System::from_model(model, scene.as_ref())?;
    let n = model.classes.len();
    let dt = 1.0 / o.recording.rate_hz;
    let mut recognizer = system.recognizer.clone();
    let context = system.context.as_deref();
    let mut s = RecordingScore::empty(input.path.clone(), n);
    let mut tally = LatencyTally::default();
    let mut feed = LatencyFeed::default();
    let goal_scene = scene.as_ref().filter(|s| !s.order.is_fixed()).cloned();
    let mut goal_samples = GoalSamples::default();
    let input = Input {
        scene,
        ..input.clone()
    };
    let info = model.with_views(|rm| {
        walk(
            &input,
            o,
            |w| {
                if w.segment_start {
                    recognizer.reset();
                }
                let decision = match recognise_sample(
                    &mut recognizer,
                    context,
                    rm,
                    w.position,
                    w.pending,
                    w.velocity,
                    w.reference,
                ) {
                    Ok(out) => out.decision,
                    Err(_) => recognizer.decision(),
                };
                if let (Some(p), Some(g)) = (w.position, w.goal) {
                    goal_samples.push(w.t_s, p, g);
                }
                let goal = w.pending.and_then(|k| goals.get(k));
                Ok(ScoredSample {
                    t_s: w.t_s,
                    segment_start: w.segment_start,
                    position: w.position,
                    velocity: w.velocity,
                    reference: w.reference,
                    goal_distance_m: w.position.zip(goal).map(|(p, g)| (g.center - p).norm()),
                    label: None,
                    decision,
                })
            },
            |l| {
                let d = l.item.decision.filter(|&d| d < n);
                let label = l.label.map(usize::from).filter(|&c| c < n);
                s.count(label, d, dt);
                feed.push(&mut tally, label, d, l.segment_start, dt);
                sample(&ScoredSample { label, ..l.item });
                Ok(())
            },
        )
    })??;
    feed.flush(&mut tally, dt);
    s.latencies = tally.latencies;
    s.missed = tally.missed;
    s.reference = info.reference;
    s.warnings = info.warnings;
    if let Some(scene) = goal_scene {
        match labelled_goal(&input.labels, &scene) {
            Ok(truth) => s.goal = goal_samples.score(&scene, truth),
            Err(warning) => s.warnings.push(warning),
        }
    }
    Ok(s)
}

/// The target index the labels name as the recording's goal (`None`: they
/// name none), or a warning when the scene has no target of that name.
fn labelled_goal(labels: &LabelSource, scene: &Scene) -> Result<Option<usize>, String> {
    let LabelSource::Intervals(intervals) = labels else {
        return Ok(None);
    };
    let Some(name) = intervals.goal() else {
        return Ok(None);
    };
    match scene.targets.iter().position(|t| t.name == name) {
        Some(k) => Ok(Some(k)),
        None => Err(format!(
            "the labels' goal `{name}` is no target of the scene; goal inference not scored"
        )),
    }
}

/// A figure with its 95 % bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WithCi {
    /// The pooled value (`null` in JSON when nothing was counted).
    pub value: Option<f64>,
    /// The interval's ends (`null` when it has none).
    pub ci95: Option<[f64; 2]>,
}

/// Scores pooled over recordings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Pooled {
    /// Class names, in the model's order.
    pub classes: Vec<String>,
    /// Recordings pooled.
    pub recordings: usize,
    /// Samples, labelled samples, labelled samples with a decision.
    pub samples: u64,
    /// Samples with a label.
    pub labelled: u64,
    /// Labelled samples with a decision.
    pub decided: u64,
    /// Correct / labelled-and-decided samples.
    pub accuracy: WithCi,
    /// Per class (label): decided as that class / its decided samples.
    pub accuracy_by_class: Vec<WithCi>,
    /// Rows label, columns decision.
    pub confusion: Vec<Vec<u64>>,
    /// Labelled samples without a decision, per label.
    pub undecided: Vec<u64>,
    /// The experiment's latency summary (ms).
    pub latency: LatencySummary,
    /// Time decided as each class, s.
    pub decided_time_s: Vec<f64>,
    /// Time without a decision, s.
    pub undecided_time_s: f64,
    /// Time labelled as each class, s.
    pub label_time_s: Vec<f64>,
    /// Goal inference pooled over the recordings in scenes of candidate
    /// goals (none without such recordings).
    pub goal: Option<GoalPooled>,
}

fn ratio(h: u64, t: u64) -> Option<f64> {
    (t > 0).then(|| h as f64 / t as f64)
}

fn with_ci(h: &[usize], t: &[usize], seed: u64) -> WithCi {
    let (hs, ts) = (h.iter().sum::<usize>(), t.iter().sum::<usize>());
    let ci = bootstrap_ci95(h.len(), seed, |idx| pooled_ratio(h, t, idx));
    WithCi {
        value: ratio(hs as u64, ts as u64),
        ci95: ci.iter().all(|v| v.is_finite()).then_some(ci),
    }
}

/// Pools recording scores (module docs); `seed` seeds the bootstrap.
pub fn pool(classes: &[String], scores: &[RecordingScore], seed: u64) -> Pooled {
    let n = classes.len();
    let mut confusion = vec![vec![0u64; n]; n];
    let mut undecided = vec![0u64; n];
    let (mut decided_time_s, mut label_time_s) = (vec![0.0; n], vec![0.0; n]);
    let mut tally = LatencyTally::default();
    let (mut samples, mut labelled, mut undecided_time_s) = (0, 0, 0.0);
    for s in scores {
        for (c, row) in confusion.iter_mut().enumerate() {
            for (total, add) in row.iter_mut().zip(&s.confusion[c]) {
                *total += add;
            }
            undecided[c] += s.undecided[c];
            decided_time_s[c] += s.decided_time_s[c];
            label_time_s[c] += s.label_time_s[c];
        }
        samples += s.samples;
        labelled += s.labelled;
        undecided_time_s += s.undecided_time_s;
        tally.latencies.extend_from_slice(&s.latencies);
        tally.missed += s.missed;
    }
    let per = |f: &dyn Fn(&RecordingScore) -> (u64, u64)| -> (Vec<usize>, Vec<usize>) {
        scores
            .iter()
            .map(f)
            .map(|(h, t)| (h as usize, t as usize))
            .unzip()
    };
    let (h, t) = per(&|s| {
        let t: u64 = s.confusion.iter().flatten().sum();
        ((0..n).map(|c| s.confusion[c][c]).sum(), t)
    });
    let accuracy = with_ci(&h, &t, seed);
    let accuracy_by_class = (0..n)
        .map(|c| {
            let (h, t) = per(&|s| (s.confusion[c][c], s.confusion[c].iter().sum()));
            with_ci(&h, &t, seed.wrapping_add(1 + c as u64))
        })
        .collect();
    Pooled {
        classes: classes.to_vec(),
        recordings: scores.len(),
        samples,
        labelled,
        decided: confusion.iter().flatten().sum(),
        accuracy,
        accuracy_by_class,
        confusion,
        undecided,
        latency: tally.summary(),
        decided_time_s,
        undecided_time_s,
        label_time_s,
        goal: pool_goals(scores.iter().filter_map(|s| s.goal.as_ref()), seed),
    }
}

/// Goal scores pooled over recordings ([`super::goal`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GoalPooled {
    /// Recordings scored.
    pub recordings: usize,
    /// Share right at each of [`FRACTIONS`], in order.
    pub accuracy_at_fraction: Vec<WithCi>,
    /// Median time from onset to staying right, ms (none: no recording stays right).
    pub time_to_stay_right_median_ms: Option<f64>,
    /// 90th percentile of the same, ms.
    pub time_to_stay_right_p90_ms: Option<f64>,
    /// Recordings whose prediction is wrong at the end.
    pub never_right: usize,
}

/// Pools the recordings' goal scores (`None` when none was scored);
/// `seed` seeds the bootstrap.
pub fn pool_goals<'a>(
    scores: impl Iterator<Item = &'a GoalScore>,
    seed: u64,
) -> Option<GoalPooled> {
    let scores: Vec<&GoalScore> = scores.collect();
    if scores.is_empty() {
        return None;
    }
    let accuracy_at_fraction = (0..FRACTIONS.len())
        .map(|k| {
            let hits: Vec<usize> = scores
                .iter()
                .map(|s| s.right_at_fraction[k] as usize)
                .collect();
            let totals = vec![1; hits.len()];
            let ci = bootstrap_ci95(hits.len(), seed.wrapping_add(k as u64), |idx| {
                pooled_ratio(&hits, &totals, idx)
            });
            WithCi {
                value: Some(hits.iter().sum::<usize>() as f64 / hits.len() as f64),
                ci95: ci.iter().all(|v| v.is_finite()).then_some(ci),
            }
        })
        .collect();
    let mut times: Vec<f64> = scores
        .iter()
        .filter_map(|s| s.time_to_stay_right_s)
        .map(|t| t * 1e3)
        .collect();
    times.sort_by(f64::total_cmp);
    let any = !times.is_empty();
    Some(GoalPooled {
        recordings: scores.len(),
        accuracy_at_fraction,
        time_to_stay_right_median_ms: any.then(|| percentile(&times, 0.5)),
        time_to_stay_right_p90_ms: any.then(|| percentile(&times, 0.9)),
        never_right: scores.len() - times.len(),
    })
}
