//! Calibrating the recogniser's `unknown` decision
//! ([`intent_core::recognizer::UnknownRule`]) on known windows: the
//! threshold is the statistic's quantile at the target false-rejection
//! rate, so that share of the calibration windows (known motion) is
//! rejected. The windows must be held out of the model's own training
//! (the deployed model uses the training trials' windows beyond
//! [`crate::deploy::DeploySettings::windows_per_class`]).
//!
//! The statistics are computed as the recogniser computes them, from the
//! window's class log-likelihoods and its posteriors under the model's
//! priors (without scene context, which shifts the posteriors online but
//! not the likelihoods).

use intent_core::recognizer::{UnknownRule, UnknownStatistic};

/// Name of the `unknown` decision (class index = the number of classes) in
/// every output that names decisions: replay's text and JSON, Python, and
/// `intent live`'s decision topic.
pub const UNKNOWN_NAME: &str = "unknown";

/// The name of decision `decision` of the four-class system: the class's
/// name, [`UNKNOWN_NAME`] for index C, `None` beyond.
pub fn decision_name(decision: usize) -> Option<&'static str> {
    use crate::operator::{CLASS_NAMES, NUM_CLASSES};
    match decision {
        NUM_CLASSES => Some(UNKNOWN_NAME),
        d => CLASS_NAMES.get(d).copied(),
    }
}

use crate::model::{IntentModel, ModelError};

/// The statistic of every window of (parallel, orthogonal) velocities
/// (m/s) under `model`.
///
/// # Errors
/// As [`IntentModel::classify_windows`].
pub fn statistics(
    model: &IntentModel,
    statistic: UnknownStatistic,
    windows: &[(&[f64], &[f64])],
) -> Result<Vec<f64>, ModelError> {
    Ok(model
        .classify_windows(windows)?
        .iter()
        .map(|s| UnknownRule::statistic_of(statistic, &s.log_likelihoods, &s.posteriors, s.frames))
        .collect())
}

/// The rule of `statistic` whose threshold rejects the share
/// `false_rejection` (0 to 1) of `windows`: the statistic's value at rank
/// ⌊share · n⌋ in ascending order (windows strictly below it are
/// rejected; ties can only lower the share).
///
/// # Errors
/// [`ModelError::Invalid`] for no window, a share outside [0, 1), or no
/// finite statistic; as [`statistics`].
pub fn calibrate(
    model: &IntentModel,
    statistic: UnknownStatistic,
    windows: &[(&[f64], &[f64])],
    false_rejection: f64,
) -> Result<UnknownRule, ModelError> {
    if !(0.0..1.0).contains(&false_rejection) {
        return Err(ModelError::Invalid(format!(
            "unknown: false-rejection rate {false_rejection} is not in [0, 1)"
        )));
    }
    let mut values: Vec<f64> = statistics(model, statistic, windows)?
        .into_iter()
        .filter(|v| v.is_finite())
        .collect();
    if values.is_empty() {
        return Err(ModelError::Invalid(
            "unknown: no calibration window with a finite statistic".into(),
        ));
    }
    values.sort_by(f64::total_cmp);
    let rank = ((false_rejection * values.len() as f64).floor() as usize).min(values.len() - 1);
    Ok(UnknownRule {
        statistic,
        threshold: values[rank],
    })
}

/// The share of `windows` that `rule` rejects under `model`.
///
/// # Errors
/// As [`statistics`].
pub fn rejection_rate(
    model: &IntentModel,
    rule: &UnknownRule,
    windows: &[(&[f64], &[f64])],
) -> Result<f64, ModelError> {
    let values = statistics(model, rule.statistic, windows)?;
    let rejected = values.iter().filter(|&&v| v < rule.threshold).count();
    Ok(rejected as f64 / values.len().max(1) as f64)
}
