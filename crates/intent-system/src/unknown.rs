//! Calibrating the recogniser's `unknown` decision
//! ([`intent_core::recognizer::UnknownRule`]) on known windows: the
//! threshold is the statistic's quantile at the target false-rejection
//! rate, so that share of the calibration windows (known motion) is
//! rejected. The windows must be held out of the model's own training
//! (the deployed model uses the training trials' windows beyond
//! `intent_sim::deploy::DeploySettings::windows_per_class`).
//!
//! The statistics are computed as the recogniser computes them: from the
//! window's class log-likelihoods and its posteriors under the model's
//! priors (without scene context, which shifts the posteriors online but
//! not the likelihoods), or, for the goal progress, from every sample of
//! the window's trial up to its end ([`KnownWindow`]). The components are
//! those of each sample against its own reference; the recogniser holds
//! the last non-zero reference, which differs only where the reference
//! vanishes (at a goal's centre).

use intent_core::progress::GoalProgress;
use intent_core::recognizer::{UnknownRule, UnknownStatistic};

/// Name of the `unknown` decision (class index = the number of classes) in
/// every output that names decisions: replay's text and JSON, Python, and
/// `intent live`'s decision topic.
pub const UNKNOWN_NAME: &str = "unknown";

/// The name of decision `decision` of the four-class system: the class's
/// name, [`UNKNOWN_NAME`] for index C, `None` beyond.
pub fn decision_name(decision: usize) -> Option<&'static str> {
    use crate::classes::{CLASS_NAMES, NUM_CLASSES};
    match decision {
        NUM_CLASSES => Some(UNKNOWN_NAME),
        d => CLASS_NAMES.get(d).copied(),
    }
}

use crate::model::{IntentModel, ModelError};

/// A known window to calibrate on or to measure a rule with.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KnownWindow<'a> {
    /// v_p over the window, m/s.
    pub parallel: &'a [f64],
    /// v_o over the window, m/s.
    pub orthogonal: &'a [f64],
    /// The recogniser's goal progress at the window's last sample, with
    /// every sample of its trial before it ([`goal_progress_after`]).
    pub goal_progress: f64,
}

/// The recogniser's [`GoalProgress`] under `model`'s framing after each
/// sample of the velocity components `parallel`, `orthogonal` (m/s) of a
/// trial from its start (where the recogniser starts or resets).
fn goal_progress_track<'a>(
    model: &IntentModel,
    parallel: &'a [f64],
    orthogonal: &'a [f64],
) -> impl Iterator<Item = f64> + 'a {
    let mut progress = GoalProgress::for_recognizer(&model.recognizer);
    parallel.iter().zip(orthogonal).map(move |(&p, &o)| {
        progress.push(p, o);
        progress.value()
    })
}

/// [`goal_progress_track`] collected: the goal progress after each sample.
pub fn goal_progress_series(model: &IntentModel, parallel: &[f64], orthogonal: &[f64]) -> Vec<f64> {
    goal_progress_track(model, parallel, orthogonal).collect()
}

/// The last value of [`goal_progress_series`]: the goal progress at a
/// window's last sample, given its trial's samples up to it (1 for none).
pub fn goal_progress_after(model: &IntentModel, parallel: &[f64], orthogonal: &[f64]) -> f64 {
    goal_progress_track(model, parallel, orthogonal)
        .last()
        .unwrap_or(1.0)
}

/// The statistic of every window under `model`, as the online recogniser
/// computes it at the window's last sample.
///
/// # Errors
/// As [`IntentModel::classify_windows`].
pub fn statistics(
    model: &IntentModel,
    statistic: UnknownStatistic,
    windows: &[KnownWindow<'_>],
) -> Result<Vec<f64>, ModelError> {
    if statistic == UnknownStatistic::GoalProgress {
        return Ok(windows.iter().map(|w| w.goal_progress).collect());
    }
    let pairs: Vec<(&[f64], &[f64])> = windows.iter().map(|w| (w.parallel, w.orthogonal)).collect();
    Ok(model
        .classify_windows(&pairs)?
        .iter()
        .zip(windows)
        .map(|(s, w)| {
            UnknownRule::statistic_of(
                statistic,
                &s.log_likelihoods,
                &s.posteriors,
                s.frames,
                w.goal_progress,
            )
        })
        .collect())
}

/// The rule of `statistic` whose threshold rejects the share
/// `false_rejection` (0 to 1) of `windows`, each class weighted equally:
/// `classes[i]` is window i's class, and the rate is the mean over the
/// classes that have windows of the share of each class's windows rejected
/// ([`balanced_threshold`]). Windows whose statistic is not finite are left
/// out.
///
/// # Errors
/// [`ModelError::Invalid`] for no window, a share outside [0, 1), classes
/// and windows of different lengths, or no finite statistic; as
/// [`statistics`].
pub fn calibrate(
    model: &IntentModel,
    statistic: UnknownStatistic,
    windows: &[KnownWindow<'_>],
    classes: &[usize],
    false_rejection: f64,
) -> Result<UnknownRule, ModelError> {
    if !(0.0..1.0).contains(&false_rejection) {
        return Err(ModelError::Invalid(format!(
            "unknown: false-rejection rate {false_rejection} is not in [0, 1)"
        )));
    }
    check_classes(windows, classes)?;
    let values: Vec<(f64, usize)> = statistics(model, statistic, windows)?
        .into_iter()
        .zip(classes.iter().copied())
        .filter(|(v, _)| v.is_finite())
        .collect();
    let threshold = balanced_threshold(&values, false_rejection).ok_or_else(|| {
        ModelError::Invalid("unknown: no calibration window with a finite statistic".into())
    })?;
    Ok(UnknownRule {
        statistic,
        threshold,
    })
}

/// One class per window, or [`ModelError::Invalid`].
fn check_classes(windows: &[KnownWindow<'_>], classes: &[usize]) -> Result<(), ModelError> {
    if classes.len() == windows.len() {
        Ok(())
    } else {
        Err(ModelError::Invalid(format!(
            "unknown: {} windows but {} classes",
            windows.len(),
            classes.len()
        )))
    }
}

/// The threshold that rejects (strictly below it) the largest share of
/// `values` (statistic, class) not above `rate`, where a value of class c
/// weighs 1/(K·n_c) (K classes present, n_c values of class c): the mean
/// over the classes of each class's rejected share. With one class this is
/// the value at rank ⌊rate · n⌋ in ascending order. Ties can only lower the
/// share. `None` for no value.
pub fn balanced_threshold(values: &[(f64, usize)], rate: f64) -> Option<f64> {
    let mut counts = std::collections::BTreeMap::<usize, usize>::new();
    for &(_, c) in values {
        *counts.entry(c).or_default() += 1;
    }
    let present = counts.len() as f64;
    let mut sorted = values.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    // Rounding slack: k equal weights of 1/n must reach k/n exactly.
    let limit = rate + 1e-12;
    let mut below = 0.0;
    let mut pick = sorted.first()?.0;
    for &(v, c) in &sorted {
        if below > limit {
            break;
        }
        pick = v;
        below += 1.0 / (present * counts[&c] as f64);
    }
    Some(pick)
}

/// The mean over the classes present in `classes` of the share of their
/// windows that `rule` rejects under `model` (the rate [`calibrate`]
/// targets).
///
/// # Errors
/// As [`statistics`]; [`ModelError::Invalid`] for classes and windows of
/// different lengths.
pub fn balanced_rejection_rate(
    model: &IntentModel,
    rule: &UnknownRule,
    windows: &[KnownWindow<'_>],
    classes: &[usize],
) -> Result<f64, ModelError> {
    check_classes(windows, classes)?;
    let values = statistics(model, rule.statistic, windows)?;
    let mut per_class = std::collections::BTreeMap::<usize, (usize, usize)>::new();
    for (v, &c) in values.iter().zip(classes) {
        let e = per_class.entry(c).or_default();
        e.0 += usize::from(*v < rule.threshold);
        e.1 += 1;
    }
    let shares: Vec<f64> = per_class
        .values()
        .map(|&(r, n)| r as f64 / n as f64)
        .collect();
    Ok(shares.iter().sum::<f64>() / shares.len().max(1) as f64)
}

/// The share of `windows` that `rule` rejects under `model`.
///
/// # Errors
/// As [`statistics`].
pub fn rejection_rate(
    model: &IntentModel,
    rule: &UnknownRule,
    windows: &[KnownWindow<'_>],
) -> Result<f64, ModelError> {
    let values = statistics(model, rule.statistic, windows)?;
    let rejected = values.iter().filter(|&&v| v < rule.threshold).count();
    Ok(rejected as f64 / values.len().max(1) as f64)
}
