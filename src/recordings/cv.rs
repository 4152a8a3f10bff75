//! Scoring on labelled recordings: a given model on all of them, or a
//! training recipe by leave-one-group-out cross-validation, where a
//! group (a person, a session) is taken from each recording's path by a
//! regular expression: its first capture group if it has one, else the
//! whole match. Each fold trains on every other group and scores on the
//! held-out one; the scores of all folds are pooled ([`score::pool`]).

use intent_sim::deploy::DeploySettings;
use intent_sim::model::IntentModel;
use regex::Regex;
use serde::Serialize;

use super::score::{self, Pooled, RecordingScore, ScoredSample};
use super::train::train_on_recordings;
use super::{Input, RecordingError, WalkOptions};

/// The group of `path` under `pattern` (module docs).
///
/// # Errors
/// [`RecordingError::Invalid`] when the pattern does not match the path.
pub fn group_of(pattern: &Regex, path: &std::path::Path) -> Result<String, RecordingError> {
    let text = path.to_string_lossy();
    let caps = pattern.captures(&text).ok_or_else(|| {
        RecordingError::Invalid(format!(
            "{text}: --group-by `{pattern}` does not match the path"
        ))
    })?;
    let m = caps.get(1).or_else(|| caps.get(0));
    Ok(m.map_or_else(String::new, |m| m.as_str().to_string()))
}

/// One fold of a cross-validation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fold {
    /// The held-out group.
    pub group: String,
    /// Recordings trained on.
    pub train_recordings: usize,
    /// Recordings scored.
    pub test_recordings: usize,
    /// Windows the fold's model was trained on.
    pub train_windows: usize,
    /// Pooled accuracy on the held-out group.
    pub accuracy: Option<f64>,
}

/// The outcome of an evaluation.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// Pooled over every scored recording.
    pub pooled: Pooled,
    /// Per recording.
    pub recordings: Vec<RecordingScore>,
    /// The folds (empty when a given model was scored).
    pub folds: Vec<Fold>,
}

impl Evaluation {
    /// Every recording's warnings, prefixed with its path.
    pub fn warnings(&self) -> Vec<String> {
        self.recordings
            .iter()
            .flat_map(|r| {
                r.warnings
                    .iter()
                    .map(move |w| format!("{}: {w}", r.path.display()))
            })
            .collect()
    }
}

/// Where each scored sample goes: with its recording and its group.
pub type SampleSink<'a> = &'a mut dyn FnMut(&Input, &str, &ScoredSample);

/// Scores `model` on every input; `samples` gets every scored sample.
///
/// # Errors
/// As [`score::score_recording`].
pub fn evaluate_model(
    model: &IntentModel,
    inputs: &[Input],
    groups: &[String],
    o: &WalkOptions,
    seed: u64,
    samples: SampleSink<'_>,
) -> Result<Evaluation, RecordingError> {
    let mut recordings = Vec::with_capacity(inputs.len());
    for (input, group) in inputs
        .iter()
        .zip(groups.iter().chain(std::iter::repeat(&String::new())))
    {
        let mut s = score::score_recording(input, model, o, &mut |x| samples(input, group, x))?;
        s.group.clone_from(group);
        recordings.push(s);
    }
    Ok(Evaluation {
        pooled: score::pool(&model.classes, &recordings, seed),
        recordings,
        folds: Vec::new(),
    })
}

/// Leave-one-group-out cross-validation of the recipe `settings`
/// (`seed` for training and the bootstrap); `groups[i]` is input i's;
/// `samples` gets every sample as scored in its held-out fold.
///
/// # Errors
/// [`RecordingError::Invalid`] for fewer than two groups; training and
/// scoring errors.
pub fn leave_one_group_out(
    inputs: &[Input],
    groups: &[String],
    settings: &DeploySettings,
    o: &WalkOptions,
    seed: u64,
    mut progress: impl FnMut(&str, usize, usize),
    samples: SampleSink<'_>,
) -> Result<Evaluation, RecordingError> {
    let mut distinct: Vec<&String> = groups.iter().collect();
    distinct.sort();
    distinct.dedup();
    if distinct.len() < 2 {
        return Err(RecordingError::Invalid(format!(
            "cross-validation needs at least two groups; --group-by found {} ({})",
            distinct.len(),
            distinct
                .iter()
                .map(|g| g.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        )));
    }
    let (mut recordings, mut folds) = (Vec::new(), Vec::new());
    let mut classes = Vec::new();
    for (k, held_out) in distinct.iter().enumerate() {
        progress(held_out, k, distinct.len());
        let (test, train): (Vec<_>, Vec<_>) =
            inputs.iter().zip(groups).partition(|(_, g)| g == held_out);
        let train: Vec<Input> = train.into_iter().map(|(i, _)| i.clone()).collect();
        let (model, info) =
            train_on_recordings(&train, settings, o, seed, &mut |_| {}).map_err(|e| {
                RecordingError::Invalid(format!("fold without `{held_out}`: training: {e}"))
            })?;
        let mut scores = Vec::with_capacity(test.len());
        for (input, group) in &test {
            let mut s =
                score::score_recording(input, &model, o, &mut |x| samples(input, group, x))?;
            s.group.clone_from(group);
            scores.push(s);
        }
        folds.push(Fold {
            group: (*held_out).clone(),
            train_recordings: train.len(),
            test_recordings: test.len(),
            train_windows: info.windows,
            accuracy: score::pool(&model.classes, &scores, seed).accuracy.value,
        });
        classes.clone_from(&model.classes);
        recordings.extend(scores);
    }
    Ok(Evaluation {
        pooled: score::pool(&classes, &recordings, seed),
        recordings,
        folds,
    })
}
