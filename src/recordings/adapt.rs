//! Adapting a trained model to one person from a few of their recordings
//! ([`adapt_on_recordings`]; the math is [`intent_sim::adapt`]), and the
//! experiment that measures what it gains ([`adaptation_gain`]).
//!
//! The person's windows are cut as training cuts them ([`super::train`]):
//! the same walk (reference, labels, segments), the model's window length
//! and stride, windows inside runs of labelled samples that do not
//! straddle a label change, all of them (no cap per class). Without labels
//! (`unlabelled`) every window of every segment is taken, whatever labels
//! the recording has (starts 0, stride, 2·stride, … from the segment's
//! first sample, as [`cut_windows`] cuts a run), and counts for every class
//! weighted by its class posterior under the model (soft EM,
//! [`intent_sim::adapt`]).
//!
//! [`cut_windows`]: intent_sim::windows::cut_windows
//!
//! **The experiment.** For each group (a person): train the recipe on
//! every other group (leave one group out, as [`super::cv`] does), adapt
//! that model on the group's first `first` recordings (sorted by path),
//! and score both models on the group's other recordings. The gain of a
//! group is the adapted model's accuracy minus the population model's, on
//! the same samples; the mean gain over groups has a 95 % percentile
//! bootstrap interval over groups.

use std::collections::VecDeque;

use intent_core::decompose::{decompose_planar, Components};
use intent_core::recognizer::UnknownStatistic;
use intent_sim::adapt::{adapt, AdaptSettings, AdaptWindow};
use intent_sim::deploy::DeploySettings;
use intent_sim::experiment::stats::bootstrap_ci95;
use intent_sim::model::{AdaptationInfo, IntentModel};
use intent_sim::windows::{LabelledWindow, WindowLabels, WindowSpec};
use serde::Serialize;
use serde_json::{json, Value};

use super::cv::{Evaluation, Fold};
use super::score::{self, scene_of, RecordingScore, WithCi};
use super::train::{train_on_recordings, walk_labelled};
use super::{walk, Input, RecordingError, WalkInfo, WalkOptions};
use crate::labels::LabelSource;
use crate::log::Dims;

/// What an adaptation was given.
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptReport {
    /// Recordings read.
    pub recordings: usize,
    /// Windows per recording, in order.
    pub windows_per_recording: Vec<usize>,
    /// Whether the windows were labelled.
    pub labelled: bool,
    /// The record the model gained (`None`: returned unchanged: no window,
    /// or τ = ∞).
    pub record: Option<AdaptationInfo>,
}

impl AdaptReport {
    /// Windows over all recordings.
    pub fn windows(&self) -> usize {
        self.windows_per_recording.iter().sum()
    }
}

/// Every window of every segment of a recording, as
/// [`intent_sim::windows::cut_windows`] cuts a run (starts 0, stride, 2·stride, … from the segment's first sample),
/// holding one window of samples.
struct Cutter {
    spec: WindowSpec,
    parallel: VecDeque<f64>,
    orthogonal: VecDeque<f64>,
    count: usize,
}

impl Cutter {
    fn new(spec: WindowSpec) -> Self {
        Self {
            spec,
            parallel: VecDeque::new(),
            orthogonal: VecDeque::new(),
            count: 0,
        }
    }

    /// Adds a sample; the window that ends at it, if one does.
    fn push(&mut self, c: Components, segment_start: bool) -> Option<(Vec<f64>, Vec<f64>)> {
        if segment_start {
            self.parallel.clear();
            self.orthogonal.clear();
            self.count = 0;
        }
        let len = self.spec.samples();
        self.parallel.push_back(c.parallel);
        self.orthogonal.push_back(c.orthogonal);
        if self.parallel.len() > len {
            self.parallel.pop_front();
            self.orthogonal.pop_front();
        }
        self.count += 1;
        let ends = self.count >= len && (self.count - len) % self.spec.stride.max(1) == 0;
        ends.then(|| {
            (
                self.parallel.iter().copied().collect(),
                self.orthogonal.iter().copied().collect(),
            )
        })
    }
}

/// One cut window: the components and its label.
type Cut = (Vec<f64>, Vec<f64>, Option<usize>);

/// Every window of `input` (its scene resolved), whatever its labels.
fn walk_unlabelled(
    input: &Input,
    o: &WalkOptions,
    spec: WindowSpec,
    out: &mut Vec<Cut>,
) -> Result<WalkInfo, RecordingError> {
    let mut cutter = Cutter::new(spec);
    walk(
        input,
        o,
        |w| Ok(decompose_planar(w.velocity, w.reference)),
        |l| {
            if let Some((p, q)) = cutter.push(l.item, l.segment_start) {
                out.push((p, q, None));
            }
            Ok(())
        },
    )
}

/// The windows of the person in `inputs`, encoded by `model` (module
/// docs), per recording.
///
/// # Errors
/// Reading or labelling errors naming the recording.
pub fn person_windows(
    model: &IntentModel,
    inputs: &[Input],
    o: &WalkOptions,
    unlabelled: bool,
    warn: &mut dyn FnMut(String),
) -> Result<Vec<Vec<AdaptWindow>>, RecordingError> {
    let mut o = o.clone();
    o.recording.rate_hz = model.recognizer.sample_rate_hz;
    let config = &model.recognizer;
    let spec = WindowSpec::for_recognizer(config);
    let mut out = Vec::with_capacity(inputs.len());
    for input in inputs {
        let input = Input {
            scene: scene_of(input)?,
            labels: match unlabelled {
                true => LabelSource::None,
                false => input.labels.clone(),
            },
            path: input.path.clone(),
        };
        let mut cut: Vec<Cut> = Vec::new();
        let info = match unlabelled {
            true => walk_unlabelled(&input, &o, spec, &mut cut)?,
            false => walk_labelled(
                &input,
                (&o, config),
                // Each window is evidence for one class: a window that
                // straddles a change holds frames of two.
                (&spec, WindowLabels::Pure),
                &mut |w: LabelledWindow| cut.push((w.parallel, w.orthogonal, Some(w.label))),
                &mut |_, _, _| {},
            )?,
        };
        let name = input.path.display();
        info.warnings
            .iter()
            .for_each(|w| warn(format!("{name}: {w}")));
        if input.scene.is_none() && o.recording.dims == Dims::Two {
            warn(format!(
                "{name}: no scene: velocity components taken against the heading (an approximation)"
            ));
        }
        if cut.is_empty() {
            warn(format!(
                "{name}: no window of {} samples{}: nothing to adapt on",
                spec.samples(),
                if unlabelled {
                    ""
                } else {
                    " inside a run of labelled samples"
                }
            ));
        }
        let pairs: Vec<(&[f64], &[f64])> = cut
            .iter()
            .map(|(p, q, _)| (p.as_slice(), q.as_slice()))
            .collect();
        let symbols = model
            .encode_windows(&pairs)
            .map_err(|e| RecordingError::Invalid(format!("{name}: {e}")))?;
        out.push(
            symbols
                .into_iter()
                .zip(cut)
                .map(|(symbols, (_, _, label))| AdaptWindow { symbols, label })
                .collect(),
        );
    }
    Ok(out)
}

/// `model` adapted to the person of `inputs` (module docs,
/// [`intent_sim::adapt`]): labelled windows with each recording's label
/// source, or every window without labels (`unlabelled`); `warn` gets each
/// recording's warnings, prefixed with its path, and a warning when the
/// model's `unknown` rule thresholds a likelihood or posterior statistic
/// (its threshold was calibrated on the population model).
///
/// # Errors
/// Reading or labelling errors naming the recording; settings
/// [`AdaptSettings::validate`] refuses.
pub fn adapt_on_recordings(
    model: &IntentModel,
    inputs: &[Input],
    o: &WalkOptions,
    settings: &AdaptSettings,
    unlabelled: bool,
    warn: &mut dyn FnMut(String),
) -> Result<(IntentModel, AdaptReport), RecordingError> {
    settings.validate()?;
    let per_recording = person_windows(model, inputs, o, unlabelled, warn)?;
    let windows_per_recording = per_recording.iter().map(Vec::len).collect();
    let windows: Vec<AdaptWindow> = per_recording.into_iter().flatten().collect();
    let (adapted, record) = adapt(model, &windows, settings)?;
    if let (Some(rule), Some(_)) = (model.recognizer.unknown, &record) {
        if rule.statistic != UnknownStatistic::GoalProgress {
            warn(format!(
                "the unknown rule's threshold ({} < {}) was calibrated on the population model and is kept: \
                 recalibrate it for the adapted model (intent train --unknown-rate)",
                crate::replay::statistic_name(rule.statistic),
                rule.threshold
            ));
        }
    }
    Ok((
        adapted,
        AdaptReport {
            recordings: inputs.len(),
            windows_per_recording,
            labelled: !unlabelled,
            record,
        },
    ))
}

/// How [`adaptation_gain`] adapts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainOptions {
    /// Recordings of each group to adapt on (the first by path); the
    /// group's others are scored.
    pub first: usize,
    /// The adaptation's settings.
    pub adapt: AdaptSettings,
    /// Adapt without the labels of the first recordings (soft EM).
    pub unlabelled: bool,
}

impl Default for GainOptions {
    fn default() -> Self {
        Self {
            first: 5,
            adapt: AdaptSettings::default(),
            unlabelled: false,
        }
    }
}

/// One group of the experiment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupGain {
    /// The group (a person).
    pub group: String,
    /// Recordings of the other groups the population model was trained on.
    pub train_recordings: usize,
    /// Windows it was trained on.
    pub train_windows: usize,
    /// Recordings adapted on (the group's first by path).
    pub adapt_recordings: usize,
    /// Windows adapted on.
    pub adapt_windows: usize,
    /// Recordings scored (the group's others).
    pub test_recordings: usize,
    /// The population model's pooled accuracy on them.
    pub population_accuracy: Option<f64>,
    /// The adapted model's.
    pub adapted_accuracy: Option<f64>,
    /// Adapted minus population (a share; `None` when nothing counted).
    pub gain: Option<f64>,
}

/// The outcome of [`adaptation_gain`].
#[derive(Debug, Clone, PartialEq)]
pub struct AdaptationGain {
    /// The settings used.
    pub options: GainOptions,
    /// Per group, in the groups' sorted order (groups with too few
    /// recordings are left out: [`AdaptationGain::skipped`]).
    pub groups: Vec<GroupGain>,
    /// Mean gain over the groups with one, and its 95 % bootstrap
    /// interval over groups.
    pub mean_gain: WithCi,
    /// The population models scored on every group's test recordings
    /// (folds: one per group).
    pub population: Evaluation,
    /// The adapted models on the same recordings.
    pub adapted: Evaluation,
    /// Groups left out (no recording left to score after the first).
    pub skipped: Vec<String>,
    /// Warnings of training, adapting and scoring.
    pub warnings: Vec<String>,
}

/// The experiment of the module docs over `inputs` grouped by `groups`
/// (`groups[i]` is input i's), training with `settings` and `seed`,
/// bootstrap intervals from `bootstrap_seed`; `progress(group, k, of)`
/// before each group.
///
/// # Errors
/// [`RecordingError::Invalid`] for fewer than two groups, `first` = 0, or
/// no group with a recording left to score; training, adapting and scoring
/// errors (naming the group).
#[allow(clippy::too_many_arguments)]
pub fn adaptation_gain(
    inputs: &[Input],
    groups: &[String],
    settings: &DeploySettings,
    o: &WalkOptions,
    seed: u64,
    options: &GainOptions,
    bootstrap_seed: u64,
    mut progress: impl FnMut(&str, usize, usize),
) -> Result<AdaptationGain, RecordingError> {
    let distinct = distinct_groups(inputs, groups, options)?;
    let mut out = AdaptationGain {
        options: *options,
        groups: Vec::new(),
        mean_gain: WithCi {
            value: None,
            ci95: None,
        },
        population: empty_evaluation(),
        adapted: empty_evaluation(),
        skipped: Vec::new(),
        warnings: Vec::new(),
    };
    let run = GainRun {
        settings,
        o,
        seed,
        options,
        bootstrap_seed,
    };
    let mut classes = Vec::new();
    for (k, held_out) in distinct.iter().enumerate() {
        progress(held_out, k, distinct.len());
        if let Some(c) = run.group(held_out, inputs, groups, &mut out)? {
            classes = c;
        }
    }
    if out.groups.is_empty() {
        return Err(RecordingError::Invalid(format!(
            "adaptation gain: no group has more than {} recordings, so none is left to score",
            options.first
        )));
    }
    for e in [&mut out.population, &mut out.adapted] {
        e.pooled = score::pool(&classes, &e.recordings, bootstrap_seed);
    }
    let gains: Vec<f64> = out.groups.iter().filter_map(|g| g.gain).collect();
    out.mean_gain = mean_with_ci(&gains, bootstrap_seed);
    let recording_warnings = out.population.warnings();
    out.warnings.extend(recording_warnings);
    Ok(out)
}

/// The settings of one adaptation-gain experiment.
struct GainRun<'a> {
    settings: &'a DeploySettings,
    o: &'a WalkOptions,
    seed: u64,
    options: &'a GainOptions,
    bootstrap_seed: u64,
}

impl GainRun<'_> {
    /// Group `held_out`: trains on the other groups, adapts on its first
    /// recordings, scores both models on the rest, and adds the results to
    /// `out`; the model's classes, or `None` when the group has no
    /// recording left to score (left out with a warning).
    fn group(
        &self,
        held_out: &String,
        inputs: &[Input],
        groups: &[String],
        out: &mut AdaptationGain,
    ) -> Result<Option<Vec<String>>, RecordingError> {
        let (options, o) = (self.options, self.o);
        let mut own: Vec<&Input> = Vec::new();
        let mut train = Vec::new();
        for (input, g) in inputs.iter().zip(groups) {
            match g == held_out {
                true => own.push(input),
                false => train.push(input.clone()),
            }
        }
        own.sort_by(|a, b| a.path.cmp(&b.path));
        if own.len() <= options.first {
            out.skipped.push(held_out.clone());
            out.warnings.push(format!(
                "group `{held_out}`: {} recordings, none left to score after the first {}: left out",
                own.len(),
                options.first
            ));
            return Ok(None);
        }
        let (adapt_set, test) = own.split_at(options.first);
        let adapt_set: Vec<Input> = adapt_set.iter().map(|i| (*i).clone()).collect();
        let in_group = |what: &str, e: &dyn std::fmt::Display| {
            RecordingError::Invalid(format!("group `{held_out}`: {what}: {e}"))
        };
        let (population, info) =
            train_on_recordings(&train, self.settings, o, self.seed, &mut |_| {})
                .map_err(|e| in_group("training on the other groups", &e))?;
        let warnings = &mut out.warnings;
        let (adapted, report) = adapt_on_recordings(
            &population,
            &adapt_set,
            o,
            &options.adapt,
            options.unlabelled,
            &mut |w| warnings.push(w),
        )
        .map_err(|e| in_group("adapting", &e))?;
        let [pop_scores, adapted_scores] = score_both(test, [&population, &adapted], o, held_out)?;
        let accuracy = |classes: &[String], scores: &[RecordingScore]| {
            score::pool(classes, scores, self.bootstrap_seed)
                .accuracy
                .value
        };
        let pop_acc = accuracy(&population.classes, &pop_scores);
        let adapted_acc = accuracy(&adapted.classes, &adapted_scores);
        let fold = |accuracy| Fold {
            group: held_out.clone(),
            train_recordings: train.len(),
            test_recordings: test.len(),
            train_windows: info.windows,
            accuracy,
        };
        out.population.folds.push(fold(pop_acc));
        out.adapted.folds.push(fold(adapted_acc));
        out.population.recordings.extend(pop_scores);
        out.adapted.recordings.extend(adapted_scores);
        out.groups.push(GroupGain {
            group: held_out.clone(),
            train_recordings: train.len(),
            train_windows: info.windows,
            adapt_recordings: adapt_set.len(),
            adapt_windows: report.windows(),
            test_recordings: test.len(),
            population_accuracy: pop_acc,
            adapted_accuracy: adapted_acc,
            gain: pop_acc.zip(adapted_acc).map(|(p, a)| a - p),
        });
        Ok(Some(population.classes))
    }
}

/// The distinct groups, sorted, after checking the experiment's settings
/// and that there are at least two groups.
fn distinct_groups<'g>(
    inputs: &[Input],
    groups: &'g [String],
    options: &GainOptions,
) -> Result<Vec<&'g String>, RecordingError> {
    options.adapt.validate()?;
    if options.first == 0 {
        return Err(RecordingError::Invalid(
            "adaptation gain: adapt on at least one recording per group (first >= 1)".into(),
        ));
    }
    if groups.len() != inputs.len() {
        return Err(RecordingError::Invalid(format!(
            "adaptation gain: {} groups for {} recordings",
            groups.len(),
            inputs.len()
        )));
    }
    let mut distinct: Vec<&String> = groups.iter().collect();
    distinct.sort();
    distinct.dedup();
    if distinct.len() < 2 {
        return Err(RecordingError::Invalid(format!(
            "adaptation gain needs at least two groups (one is left out at a time); --group-by found {}",
            distinct.len()
        )));
    }
    Ok(distinct)
}

/// Scores every `test` recording under both `models` (population,
/// adapted), each score marked as of `group`.
fn score_both(
    test: &[&Input],
    models: [&IntentModel; 2],
    o: &WalkOptions,
    group: &str,
) -> Result<[Vec<RecordingScore>; 2], RecordingError> {
    let mut scores: [Vec<RecordingScore>; 2] = [Vec::new(), Vec::new()];
    for input in test {
        for (model, s) in models.into_iter().zip(scores.iter_mut()) {
            let mut r = score::score_recording(input, model, o, &mut |_| {})?;
            r.group = group.to_string();
            s.push(r);
        }
    }
    Ok(scores)
}

/// The mean of `gains` with its 95 % bootstrap interval over them (none
/// without gains; no interval when it is not finite).
fn mean_with_ci(gains: &[f64], bootstrap_seed: u64) -> WithCi {
    if gains.is_empty() {
        return WithCi {
            value: None,
            ci95: None,
        };
    }
    let mean = |idx: &[usize]| idx.iter().map(|&i| gains[i]).sum::<f64>() / idx.len() as f64;
    let all: Vec<usize> = (0..gains.len()).collect();
    let ci = bootstrap_ci95(gains.len(), bootstrap_seed, mean);
    WithCi {
        value: Some(mean(&all)),
        ci95: ci.iter().all(|v| v.is_finite()).then_some(ci),
    }
}

fn empty_evaluation() -> Evaluation {
    Evaluation {
        pooled: score::pool(&[], &[], 0),
        recordings: Vec::new(),
        folds: Vec::new(),
    }
}

/// The experiment as JSON (keys in docs/recordings.md, "Adapting to a
/// person"), for Python and `intent eval --adapt-first`.
pub fn gain_to_json(g: &AdaptationGain, group_by: Option<&str>) -> Value {
    let o = &g.options;
    json!({
        "mode": "adaptation_gain",
        "group_by": group_by,
        "first": o.first,
        "prior_weight": o.adapt.prior_weight,
        "iterations": o.adapt.iterations,
        "labelled": !o.unlabelled,
        "groups": g.groups,
        "mean_gain": {"value": g.mean_gain.value, "ci95": g.mean_gain.ci95},
        "population": super::report::to_json(&g.population, None, group_by, &[]),
        "adapted": super::report::to_json(&g.adapted, None, group_by, &[]),
        "skipped": g.skipped,
        "warnings": g.warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use intent_sim::windows::cut_windows;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// The unlabelled cutter gives, segment by segment, the windows
        /// [`cut_windows`] cuts from the whole segment as one run.
        #[test]
        fn the_cutter_cuts_each_segment_as_cut_windows_cuts_a_run(
            segments in prop::collection::vec(0usize..200, 1..6),
            frames in 1usize..5,
        ) {
            let spec = WindowSpec::paper(frames);
            let mut cutter = Cutter::new(spec);
            let (mut got, mut want) = (Vec::new(), Vec::new());
            let mut i = 0;
            for &len in &segments {
                let (p, q): (Vec<f64>, Vec<f64>) =
                    (i..i + len).map(|k| (k as f64, -(k as f64))).unzip();
                for k in 0..len {
                    let c = Components { parallel: p[k], orthogonal: q[k] };
                    if let Some(w) = cutter.push(c, k == 0) {
                        got.push(w);
                    }
                }
                for w in cut_windows(&p, &q, &vec![0; len], &spec).unwrap() {
                    want.push((w.parallel, w.orthogonal));
                }
                i += len;
            }
            prop_assert_eq!(got, want);
        }
    }
}
