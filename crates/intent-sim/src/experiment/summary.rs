//! What `summary.json` holds: the experiment's results as plain data.

use std::collections::BTreeMap;

use intent_core::assist::ArbiterConfig;
use intent_core::recognizer::Features;
use serde::{Deserialize, Serialize};

use crate::assisted::RecognitionSample;
use crate::model::IntentModel;
use crate::trial::TrialResult;

use super::*;

/// Mean and sample standard deviation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeanStd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (n − 1; 0 for a single value).
    pub std: f64,
}

impl MeanStd {
    /// Of `values` (0, 0 for none).
    pub fn of(values: &[f64]) -> Self {
        let n = values.len();
        if n == 0 {
            return Self::default();
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        Self {
            mean,
            std: var.sqrt(),
        }
    }
}

/// Accuracy and confusion of one model on the held-out test windows.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RecognitionResult {
    /// Fraction of test windows classified correctly.
    pub accuracy: f64,
    /// 95 % bootstrap interval of the accuracy, resampling test trials.
    pub accuracy_ci95: [f64; 2],
    /// confusion\[true\]\[decided\] counts (a window impossible under every class
    /// counts as stopping, the arbiter's no-force class).
    pub confusion: Vec<Vec<usize>>,
    /// Training windows per class actually used.
    pub train_windows_per_class: Vec<usize>,
}

/// Results of one condition for one subject.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ConditionSummary {
    /// Path error, mm.
    pub path_error_mm: MeanStd,
    /// Execution time, s.
    pub time_s: MeanStd,
    /// Mean obstacle contact starts per trial.
    pub contacts: f64,
    /// Trials run.
    pub trials: usize,
    /// Trials completed before the time cap.
    pub completed: usize,
    /// Mean steps in contact per trial, ms.
    pub contact_ms: f64,
    /// Mean goal entries per trial (3 = no re-entry).
    pub goal_entries: f64,
    /// Mean RMS assistance force, N.
    pub rms_force_n: f64,
    /// Largest assistance force over the trials, N.
    pub peak_force_n: f64,
    /// Online recognition accuracy over the trials (assisted condition
    /// only: the decisions that drove the arbiter), else `None`.
    pub recognition_accuracy: Option<f64>,
    /// 95 % bootstrap interval of [`ConditionSummary::recognition_accuracy`]
    /// over trials.
    pub recognition_accuracy_ci95: Option<[f64; 2]>,
    /// Share of the 100 Hz samples at which the class the arbiter acted on
    /// (the decision in force; stopping before the first) was the true
    /// intent: "appropriate assistance" (assisted condition only).
    pub appropriate_assistance: Option<f64>,
    /// Time to acquire each goal (targets in order, then home), from
    /// leaving home or acquiring the previous goal, s, over the trials that
    /// acquired it.
    pub goal_time_s: Vec<MeanStd>,
    /// [`crate::trial::Trace::digest_hex`] of each trial, in trial order
    /// (`intent sim` prints the same digest for the same trial).
    pub digests: Vec<String>,
}

/// One subject's three conditions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SubjectSummary {
    /// 1-based subject number (as in the paper's tables).
    pub id: usize,
    /// Subject name.
    pub name: String,
    /// Without assistance.
    pub unassisted: ConditionSummary,
    /// Recogniser + arbiter.
    pub assisted: ConditionSummary,
    /// Ground-truth intent to the arbiter.
    pub oracle: ConditionSummary,
    /// Reduction of the mean path error by assistance, % of unassisted.
    pub path_error_reduction_pct: f64,
    /// Reduction of the mean execution time by assistance, % of unassisted.
    pub time_reduction_pct: f64,
    /// 95 % paired bootstrap interval over trials of the path error
    /// reduction, %.
    pub path_error_reduction_ci95: [f64; 2],
    /// 95 % paired bootstrap interval over trials of the time reduction, %.
    pub time_reduction_ci95: [f64; 2],
    /// Reduction of the mean path error by the oracle, % of unassisted.
    pub oracle_path_error_reduction_pct: f64,
    /// Reduction of the mean execution time by the oracle, % of unassisted.
    pub oracle_time_reduction_pct: f64,
    /// 95 % paired bootstrap interval of the oracle's time reduction, %.
    pub oracle_time_reduction_ci95: [f64; 2],
    /// Seed of each assistance trial (`intent sim --subject <id> --seed
    /// <seed>` reruns it; the three conditions share it).
    pub trial_seeds: Vec<u64>,
}

/// The assistance part of the summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AssistanceSummary {
    /// Per subject.
    pub subjects: Vec<SubjectSummary>,
    /// The deployed recogniser in the assisted loop, all subjects pooled:
    /// samples by true label (row) and the decision in force (column), from
    /// the first decision on.
    pub in_loop_confusion: Vec<Vec<usize>>,
}

/// Decision latency after motion changes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Median latency of the detected changes, ms.
    pub median: f64,
    /// 90th percentile, ms.
    pub p90: f64,
    /// Mean, ms.
    pub mean: f64,
    /// Changes whose new class was decided before the next change.
    pub detected: usize,
    /// Changes that ended before the decision caught up.
    pub missed: usize,
    /// Median per class of the new label (ms; `None` when none detected).
    pub median_by_class: Vec<Option<f64>>,
}

/// The online evaluation on whole held-out trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OnlineSummary {
    /// Fraction of samples (from the first decision on) decided correctly.
    pub accuracy: f64,
    /// 95 % bootstrap interval of the accuracy, resampling test trials.
    pub accuracy_ci95: [f64; 2],
    /// The deployed model's own accuracy on held-out windows of its W from
    /// the test trials (velocity alone; `test_per_class` per class), with its
    /// 95 % interval over test trials: next to the table's.
    pub deployed_window_accuracy: Option<(f64, [f64; 2])>,
    /// With an `unknown` rule: the share of those held-out known windows it
    /// rejects (its false-rejection rate; the calibration target is in
    /// the deploy settings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub unknown_false_rejection: Option<f64>,
    /// confusion\[label\]\[decision\] in samples.
    pub confusion: Vec<Vec<usize>>,
    /// Trials evaluated.
    pub trials: usize,
    /// Accuracy per subject (index = subject − 1).
    pub accuracy_by_subject: Vec<f64>,
}

/// One point of the window-length curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// W, frames.
    pub frames: usize,
    /// Window duration, s.
    pub window_s: f64,
    /// Training windows per class used.
    pub train_per_class: usize,
    /// Held-out window accuracy.
    pub window_accuracy: f64,
    /// Online accuracy on the test trials.
    pub online_accuracy: f64,
    /// Online decision latency.
    pub latency_ms: LatencySummary,
}

/// Counts of the simulated data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DataSummary {
    /// Unassisted training trials simulated.
    pub train_trials: usize,
    /// Unassisted test trials simulated.
    pub test_trials: usize,
    /// Non-straddling windows per class in the training trials (the table's W).
    pub train_pool_per_class: Vec<usize>,
    /// Non-straddling windows per class in the test trials (the table's W).
    pub test_pool_per_class: Vec<usize>,
    /// Test windows per class used.
    pub test_per_class: usize,
    /// Share of samples per class over the test trials.
    pub label_share: Vec<f64>,
    /// Which classes can occur in the scene
    /// ([`crate::operator::classes_that_occur`]); a class that cannot is
    /// left out of the table and never decided.
    #[serde(default)]
    pub classes_occur: Vec<bool>,
}

/// The settings that shaped the numbers, for the record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SettingsSummary {
    /// Window of the recognition table, frames.
    pub table_window_frames: usize,
    /// Deployed window, frames.
    pub window_frames: usize,
    /// Feature transform.
    pub features: Features,
    /// Hysteresis of the deployed recogniser, s.
    pub hysteresis_s: f64,
    /// Training windows per class of the deployed model (unassisted and
    /// oracle-assisted together).
    pub deployed_train_per_class: Vec<usize>,
    /// Oracle-assisted trials in the deployed model's training data.
    pub deployed_assisted_trials: usize,
    /// Scene context of the deployed recogniser's decision.
    pub deployed_context: DeployedContext,
    /// Assistance trials per subject and condition.
    pub assist_trials: usize,
    /// Recognition sample period, s.
    pub sample_period_s: f64,
    /// HMM states.
    pub n_states: usize,
    /// Emission pseudo-count.
    pub emission_pseudo_count: f64,
    /// Deployed codebook size.
    pub deployed_codebook: usize,
    /// Arbiter settings.
    pub arbiter: ArbiterConfig,
}

/// Everything `summary.json` holds. The first five keys are the stable
/// schema of the issue; the rest are extras.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The experiment seed.
    pub seed: u64,
    /// Class names in index order.
    pub classes: Vec<String>,
    /// recognition\[codebook size\]\[`train_<n>`\].
    pub recognition: BTreeMap<String, BTreeMap<String, RecognitionResult>>,
    /// Assistance trials.
    pub assistance: AssistanceSummary,
    /// Online decision latency of the deployed model.
    pub latency_ms: LatencySummary,
    /// Online accuracy of the deployed model.
    pub online: OnlineSummary,
    /// Window-length trade-off.
    pub window_curve: Vec<CurvePoint>,
    /// Data counts.
    pub data: DataSummary,
    /// Settings.
    pub settings: SettingsSummary,
    /// True for a `--quick` run (smaller sets than the paper's).
    pub quick: bool,
    /// True for a `--paper` run (the paper's system in the loop).
    pub paper: bool,
    /// New subjects the held-out and assistance trials were run with (0:
    /// the training subjects themselves).
    #[serde(default)]
    pub new_subjects: usize,
    /// Motions that are none of the four, with and without the `unknown`
    /// rule ([`super::other`]); absent when none were run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other: Option<super::other::OtherSummary>,
}

impl Summary {
    /// The summary as pretty JSON.
    pub fn to_json(&self) -> String {
        // Plain data, finite numbers: cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

/// The example trials the demo plots and records.
#[derive(Clone, Debug)]
pub struct ExampleTrials {
    /// Subject of the examples (index).
    pub subject: usize,
    /// Seed of the examples.
    pub seed: u64,
    /// Unassisted, with per-step recording.
    pub unassisted: TrialResult,
    /// Assisted, with per-step recording.
    pub assisted: TrialResult,
    /// The recogniser's log of the assisted trial (per 100 Hz sample).
    pub assisted_log: Vec<RecognitionSample>,
    /// The deployed recogniser run over the unassisted trial.
    pub unassisted_log: Vec<RecognitionSample>,
}

/// What [`run_experiment`] returns.
#[derive(Clone, Debug)]
pub struct ExperimentOutput {
    /// The summary (`summary.json`).
    pub summary: Summary,
    /// The deployed model.
    pub model: IntentModel,
    /// Example trials for figures and MCAP.
    pub examples: ExampleTrials,
}
