//! The `other` section: motions that are none of the four
//! ([`crate::other_motion`]) run closed-loop with the deployed system, with
//! its `unknown` rule and without it (the same model file with
//! `recognizer.unknown` removed: the rule changes no trained parameter), and
//! the four measures of what the rule costs and buys:
//!
//! - **Unknown share**: of the `other` samples from one deployed window
//!   after the motion starts (the first sample at which a whole window of
//!   the motion has been seen), the share at which the decision in force
//!   is `unknown` (pooled over trials; 95 % bootstrap interval over trials).
//! - **Online accuracy on the known classes**: the online evaluation's
//!   accuracy (an `unknown` decision on a known sample counts as wrong)
//!   with the rule, against the same evaluation without it.
//! - **Assisted reductions**: the assisted condition of every assistance
//!   trial run again without the rule (same seeds); its path-error and
//!   time reductions against the same unassisted trials, per subject,
//!   beside the reductions with the rule.
//! - **Force during other motion**: the RMS assistance force over every
//!   servo step of the motions (pooled: the root of the mean square over
//!   trials of equal length) with the rule, as a share of the same without
//!   it (95 % paired bootstrap interval over trials).
//! - **Where that force comes from**, with the rule: the share of its mean
//!   square that came before each trial's first `unknown` decision (the
//!   rule's latency; the rest came after it, where the decision went back
//!   to a known class), and the median and mean time from the motion's
//!   start to that first decision.
//!
//! Trial `i` of kind `k` for subject `s` has the seed
//! [`crate::other_motion::other_trial_seed`]; both systems see the same
//! plan and the same operator noise (common random numbers).

use intent_core::geometry::Vector;
use intent_core::recognizer::UnknownRule;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::assisted::IntentAssistance;
use crate::deploy::UnknownCalibration;
use crate::model::IntentModel;
use crate::operator::NUM_CLASSES;
use crate::operator::{OTHER, STOPPING};
use crate::other_motion::{other_trial_seed, run_other_trial, trial_plan, OtherKind, OtherPlan};
use crate::pool::{mix, PoolTrial};
use crate::system::System;
use crate::trial::{TrialConfig, TrialResult};

use super::assistance::{condition_means, reduction, Condition};
use super::stats::{bootstrap_ci95, percentile, pooled_ratio};
use super::*;

/// The targets: at least this share of the moving kinds' `other` samples
/// (every kind but rest tremor) decided `unknown`.
pub const TARGET_MOVING_UNKNOWN_SHARE: f64 = 0.95;
/// At least this share of rest tremor's samples decided stopping or
/// `unknown` (holding still is stillness, whatever the task).
pub const TARGET_REST_STILL_SHARE: f64 = 0.95;
/// Largest RMS assistance force during rest tremor, N.
pub const TARGET_REST_RMS_FORCE_N: f64 = 0.05;
/// Largest p90 over the moving kinds' trials of the time from the start to
/// the first `unknown` decision, s.
pub const TARGET_TIME_TO_UNKNOWN_P90_S: f64 = 0.35;
/// Largest fall of the online accuracy on the known classes, points.
pub const TARGET_ACCURACY_DROP_PTS: f64 = 3.0;
/// Largest change of an assisted path-error or time reduction, points.
pub const TARGET_REDUCTION_CHANGE_PTS: f64 = 2.0;
/// Largest RMS assistance force during other motion after each trial's
/// first `unknown` decision, as a share of the system's without the rule
/// over the same steps.
pub const TARGET_FORCE_RATIO: f64 = 0.10;

/// Seed purpose of the section's bootstrap resamples.
const PURPOSE_OTHER_BOOTSTRAP: u64 = 21;

/// One kind of motion, all subjects pooled.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OtherKindSummary {
    /// The kind.
    pub kind: OtherKind,
    /// Trials run (per system).
    pub trials: usize,
    /// Samples counted (from one window after each motion's start).
    pub samples: usize,
    /// Share of them decided `unknown` with the rule (`None` without one).
    pub unknown_share: Option<f64>,
    /// Share of them at which each class (following, aligning, avoiding,
    /// stopping) was the decision in force without the rule; the rest had
    /// no decision yet.
    pub decisions_without_rule: Vec<f64>,
    /// The same with the rule (the four classes, then `unknown`; `None`
    /// without a rule).
    #[serde(default)]
    pub decisions_with_rule: Option<Vec<f64>>,
    /// RMS assistance force over the motions with the rule, N.
    pub rms_force_n: Option<f64>,
    /// The same without the rule, N.
    pub rms_force_without_rule_n: f64,
    /// With the rule: the share of the mean square assistance force that
    /// came before each trial's first `unknown` decision (pooled over
    /// trials), 0 to 1.
    pub force_share_before_unknown: Option<f64>,
    /// With the rule: the median over trials of the time from the motion's
    /// start to its first `unknown` decision, s (a trial that never reached
    /// one counts as the motion's duration).
    pub median_time_to_unknown_s: Option<f64>,
    /// The mean of the same times, s.
    pub mean_time_to_unknown_s: Option<f64>,
}

/// What the section measured (module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OtherSummary {
    /// Trials per kind and subject.
    pub trials_per_kind: usize,
    /// Duration of each motion, s.
    pub duration_s: f64,
    /// Samples are counted from this long after a motion starts (one
    /// deployed window), s.
    pub counted_after_s: f64,
    /// The deployed rule (`None`: the system has none, and only the
    /// without-rule figures are measured).
    pub rule: Option<UnknownRule>,
    /// Per kind.
    pub kinds: Vec<OtherKindSummary>,
    /// Share of counted `other` samples decided `unknown`, all kinds.
    pub unknown_share: Option<f64>,
    /// Its 95 % bootstrap interval over trials.
    pub unknown_share_ci95: Option<[f64; 2]>,
    /// RMS assistance force over the motions with the rule, N.
    pub rms_force_n: Option<f64>,
    /// The same without the rule, N.
    pub rms_force_without_rule_n: f64,
    /// `rms_force_n / rms_force_without_rule_n`.
    pub force_ratio: Option<f64>,
    /// Its 95 % paired bootstrap interval over trials.
    pub force_ratio_ci95: Option<[f64; 2]>,
    /// With the rule: the share of the mean square assistance force over
    /// all kinds that came before each trial's first `unknown` decision,
    /// 0 to 1.
    pub force_share_before_unknown: Option<f64>,
    /// With the rule: the share of the moving kinds' counted samples (every
    /// kind but rest tremor) decided `unknown`.
    #[serde(default)]
    pub moving_unknown_share: Option<f64>,
    /// Its 95 % bootstrap interval over trials.
    #[serde(default)]
    pub moving_unknown_share_ci95: Option<[f64; 2]>,
    /// With the rule: the p90 over the moving kinds' trials of the time
    /// from the start to the first `unknown` decision, s (a trial without
    /// one counts as the motion's duration).
    #[serde(default)]
    pub time_to_unknown_p90_s: Option<f64>,
    /// With the rule: the RMS force over every step from each trial's
    /// first `unknown` decision on, as a share of the system's without the
    /// rule over the same steps (all kinds pooled).
    #[serde(default)]
    pub force_ratio_after_unknown: Option<f64>,
    /// Its 95 % paired bootstrap interval over trials.
    #[serde(default)]
    pub force_ratio_after_unknown_ci95: Option<[f64; 2]>,
    /// Rest tremor's counted samples decided stopping or `unknown` (with
    /// the rule when there is one).
    #[serde(default)]
    pub rest_still_share: f64,
    /// Its 95 % bootstrap interval over trials.
    #[serde(default)]
    pub rest_still_share_ci95: [f64; 2],
    /// RMS assistance force during rest tremor (with the rule when there
    /// is one), N.
    #[serde(default)]
    pub rest_rms_force_n: f64,
    /// Online accuracy on the held-out known trials without the rule.
    pub online_accuracy_without_rule: f64,
    /// The online accuracy without the rule minus with it, points.
    pub online_accuracy_drop_pts: Option<f64>,
    /// Per subject: the assisted path-error reduction without the rule, %.
    pub path_error_reduction_without_rule_pct: Vec<f64>,
    /// Per subject: the assisted time reduction without the rule, %.
    pub time_reduction_without_rule_pct: Vec<f64>,
    /// Per subject: path-error reduction with the rule minus without, points.
    pub path_error_reduction_change_pts: Option<Vec<f64>>,
    /// Per subject: time reduction with the rule minus without, points.
    pub time_reduction_change_pts: Option<Vec<f64>>,
}

/// One other-motion trial's counts.
struct OtherRun {
    kind: usize,
    /// Counted samples.
    counted: usize,
    /// Counted samples whose decision in force was each label (the four
    /// classes, then `unknown`).
    decided: [usize; NUM_CLASSES + 1],
    /// Mean square assistance force over the motion, N².
    force_sq: f64,
    /// The part of `force_sq` from the steps before the first `unknown`
    /// decision, N².
    force_sq_before_unknown: f64,
    /// Time from the start to the first `unknown` decision (the motion's
    /// duration when there was none), s.
    time_to_unknown_s: f64,
    /// The squared assistance force of every servo step, N².
    step_force_sq: Vec<f64>,
    /// The first step at or after the first `unknown` decision (the step
    /// count when there was none).
    first_unknown_step: usize,
}

/// The counts of one finished other-motion trial (its steps recorded),
/// from sample `from` on.
fn counts(kind: usize, result: &TrialResult, from: usize) -> OtherRun {
    let mut decided = [0; NUM_CLASSES + 1];
    let mut in_force: Option<usize> = None;
    let mut counted = 0;
    for (i, s) in result.trace.samples.iter().enumerate() {
        in_force = s.decision.or(in_force);
        if i < from || s.label != OTHER {
            continue;
        }
        counted += 1;
        if let Some(slot) = in_force.and_then(|d| decided.get_mut(d)) {
            *slot += 1;
        }
    }
    let rms = result.metrics.rms_assistance_force;
    let steps = &result.trace.steps;
    let first_unknown = result
        .trace
        .samples
        .iter()
        .find(|s| s.decision == Some(NUM_CLASSES))
        .map_or(f64::INFINITY, |s| s.t);
    let step_force_sq: Vec<f64> = steps
        .iter()
        .map(|s| s.assistance_force.norm_squared())
        .collect();
    let first_unknown_step = steps.iter().take_while(|s| s.t < first_unknown).count();
    let before_sq: f64 = step_force_sq.iter().take(first_unknown_step).sum();
    OtherRun {
        kind,
        counted,
        decided,
        force_sq: rms * rms,
        force_sq_before_unknown: before_sq / steps.len().max(1) as f64,
        time_to_unknown_s: first_unknown.min(result.metrics.execution_time),
        step_force_sq,
        first_unknown_step,
    }
}

/// Every subject × kind × trial of `config` with `model`'s system; the
/// plans are drawn once per task and shared by every model.
fn other_runs(
    config: &ExperimentConfig,
    models: &[&IntentModel],
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Vec<Vec<OtherRun>>, ExperimentError> {
    let subjects = config.evaluated_subjects();
    let dt = config.trial.device.dt;
    let tasks: Vec<(usize, usize, usize)> = (0..subjects.len())
        .flat_map(|s| {
            (0..OtherKind::ALL.len())
                .flat_map(move |k| (0..config.other_trials).map(move |i| (s, k, i)))
        })
        .collect();
    let from = config.deploy.window_spec().samples();
    let trial = TrialConfig {
        record_steps: true,
        ..config.trial.clone()
    };
    let plans: Result<Vec<(OtherPlan, u64)>, ExperimentError> = tasks
        .par_iter()
        .map(|&(s, k, i)| {
            let seed = other_trial_seed(config.seed, s, OtherKind::ALL[k], i);
            Ok(trial_plan(
                OtherKind::ALL[k],
                &config.scene,
                &subjects[s],
                dt,
                seed,
            )?)
        })
        .collect();
    let plans = plans?;
    models
        .iter()
        .map(|model| {
            let system = System::from_model(model, Some(&config.scene))?;
            model.with_views(|views| {
                tasks
                    .par_iter()
                    .zip(&plans)
                    .map(|(&(s, k, _), (plan, seed))| {
                        let mut a = IntentAssistance::new(views, system.clone(), &config.scene)?;
                        let r = run_other_trial(
                            &config.scene,
                            &subjects[s],
                            plan,
                            &mut a,
                            &trial,
                            *seed,
                        )?;
                        progress(Progress::Advance(1));
                        Ok(counts(k, &r, from))
                    })
                    .collect::<Result<Vec<_>, ExperimentError>>()
            })?
        })
        .collect()
}

/// `model` with its `unknown` rule removed.
pub(super) fn without_rule(model: &IntentModel) -> IntentModel {
    let mut m = model.clone();
    m.recognizer.unknown = None;
    m
}

/// Pooled share of counted samples decided `unknown` over `runs`
/// (indices `idx`).
fn unknown_share(runs: &[OtherRun], idx: &[usize]) -> f64 {
    let hits: Vec<usize> = runs.iter().map(|r| r.decided[NUM_CLASSES]).collect();
    let totals: Vec<usize> = runs.iter().map(|r| r.counted).collect();
    pooled_ratio(&hits, &totals, idx)
}

/// Pooled RMS force over `runs` (indices `idx`), N.
fn rms(runs: &[OtherRun], idx: &[usize]) -> f64 {
    (idx.iter().map(|&i| runs[i].force_sq).sum::<f64>() / idx.len().max(1) as f64).sqrt()
}

/// Share of the pooled mean square force over `runs` (indices `idx`) that
/// came before each run's first `unknown` decision (0 without any force).
fn share_before_unknown(runs: &[OtherRun], idx: &[usize]) -> f64 {
    let before: f64 = idx.iter().map(|&i| runs[i].force_sq_before_unknown).sum();
    let all: f64 = idx.iter().map(|&i| runs[i].force_sq).sum();
    if all > 0.0 {
        before / all
    } else {
        0.0
    }
}

/// The times to the first `unknown` decision of `runs` (indices `idx`), s.
fn times_to_unknown(runs: &[OtherRun], idx: &[usize]) -> Vec<f64> {
    idx.iter().map(|&i| runs[i].time_to_unknown_s).collect()
}

/// The section (module docs): `model` is the deployed system, `test` the
/// held-out known trials, `online` and `assistance` the main evaluation's
/// results with `model`.
pub(super) fn other_section(
    config: &ExperimentConfig,
    model: &IntentModel,
    test: &[PoolTrial],
    online: &OnlineSummary,
    assistance: &AssistanceSummary,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<OtherSummary, ExperimentError> {
    let rule = model.recognizer.unknown;
    let plain = without_rule(model);
    let sample_dt = config.trial.device.dt * config.trial.sample_every as f64;
    let with_rule = rule.is_some();
    progress(Progress::Begin {
        stage: Stage::Other,
        total: section_work(config, test.len(), with_rule),
    });
    let (unruled, ruled) = runs_without_and_with(config, model, &plain, progress)?;
    let kinds = OtherKind::ALL
        .iter()
        .enumerate()
        .map(|(k, &kind)| kind_summary(k, kind, &unruled, ruled.as_deref()))
        .collect();
    let pooled = pooled(config, &unruled, ruled.as_deref());
    let restated = restated(config, &unruled, ruled.as_deref());

    let plain = with_rule.then_some(&plain);
    let (online_without, assisted_without) =
        known_without_rule(config, plain, test, online, assistance, progress)?;
    progress(Progress::End);
    let (pe_without, time_without) = reductions_without_rule(assistance, &assisted_without);
    let change = |with: fn(&SubjectSummary) -> f64, without: &[f64]| {
        with_rule.then(|| reduction_changes(assistance, with, without))
    };
    Ok(OtherSummary {
        trials_per_kind: config.other_trials,
        duration_s: crate::other_motion::OTHER_DURATION_S,
        counted_after_s: config.deploy.window_spec().samples() as f64 * sample_dt,
        rule,
        kinds,
        unknown_share: pooled.unknown_share,
        unknown_share_ci95: pooled.unknown_share_ci95,
        rms_force_n: pooled.rms_force_n,
        rms_force_without_rule_n: pooled.rms_force_without_rule_n,
        force_ratio: pooled.force_ratio,
        force_ratio_ci95: pooled.force_ratio_ci95,
        force_share_before_unknown: pooled.force_share_before_unknown,
        moving_unknown_share: restated.moving_unknown_share,
        moving_unknown_share_ci95: restated.moving_unknown_share_ci95,
        time_to_unknown_p90_s: restated.time_to_unknown_p90_s,
        force_ratio_after_unknown: restated.force_ratio_after_unknown,
        force_ratio_after_unknown_ci95: restated.force_ratio_after_unknown_ci95,
        rest_still_share: restated.rest_still_share,
        rest_still_share_ci95: restated.rest_still_share_ci95,
        rest_rms_force_n: restated.rest_rms_force_n,
        online_accuracy_without_rule: online_without,
        online_accuracy_drop_pts: with_rule.then_some(100.0 * (online_without - online.accuracy)),
        path_error_reduction_change_pts: change(|s| s.path_error_reduction_pct, &pe_without),
        time_reduction_change_pts: change(|s| s.time_reduction_pct, &time_without),
        path_error_reduction_without_rule_pct: pe_without,
        time_reduction_without_rule_pct: time_without,
    })
}

/// The section's figures over every kind pooled ([`OtherSummary`]'s fields
/// of the same names): with the rule only when there are `ruled` runs.
struct Pooled {
    unknown_share: Option<f64>,
    unknown_share_ci95: Option<[f64; 2]>,
    rms_force_n: Option<f64>,
    rms_force_without_rule_n: f64,
    force_ratio: Option<f64>,
    force_ratio_ci95: Option<[f64; 2]>,
    force_share_before_unknown: Option<f64>,
}

/// The section's figures for the restated targets ([`OtherSummary`]'s
/// fields of the same names): the moving kinds' unknown share and time to
/// it, the force after the first `unknown` decision, rest tremor.
struct Restated {
    moving_unknown_share: Option<f64>,
    moving_unknown_share_ci95: Option<[f64; 2]>,
    time_to_unknown_p90_s: Option<f64>,
    force_ratio_after_unknown: Option<f64>,
    force_ratio_after_unknown_ci95: Option<[f64; 2]>,
    rest_still_share: f64,
    rest_still_share_ci95: [f64; 2],
    rest_rms_force_n: f64,
}

/// [`Pooled`] of the runs without the rule (`unruled`) and with it
/// (`ruled`), the intervals over trials.
fn pooled(config: &ExperimentConfig, unruled: &[OtherRun], ruled: Option<&[OtherRun]>) -> Pooled {
    let boot = |k: u64| mix(&[config.seed, PURPOSE_OTHER_BOOTSTRAP, k]);
    let all: Vec<usize> = (0..unruled.len()).collect();
    let rms_without = rms(unruled, &all);
    Pooled {
        unknown_share: ruled.map(|r| unknown_share(r, &all)),
        unknown_share_ci95: ruled
            .map(|r| bootstrap_ci95(r.len(), boot(0), |idx| unknown_share(r, idx))),
        rms_force_n: ruled.map(|r| rms(r, &all)),
        rms_force_without_rule_n: rms_without,
        force_ratio: ruled.map(|r| rms(r, &all) / rms_without),
        force_ratio_ci95: ruled
            .map(|r| bootstrap_ci95(r.len(), boot(1), |idx| rms(r, idx) / rms(unruled, idx))),
        force_share_before_unknown: ruled.map(|r| share_before_unknown(r, &all)),
    }
}

/// [`Restated`] of the runs without the rule (`unruled`) and with it
/// (`ruled`; rest tremor is scored on the system as it is when there is no
/// rule), the intervals over trials.
fn restated(
    config: &ExperimentConfig,
    unruled: &[OtherRun],
    ruled: Option<&[OtherRun]>,
) -> Restated {
    let boot = |k: u64| mix(&[config.seed, PURPOSE_OTHER_BOOTSTRAP, k]);
    let all: Vec<usize> = (0..unruled.len()).collect();
    let rest = kind_runs(unruled, OtherKind::RestTremor);
    let moving: Vec<usize> = all.iter().copied().filter(|i| !rest.contains(i)).collect();
    let system = ruled.unwrap_or(unruled);
    let rest_share = |idx: &[usize]| still_share(system, &pick(&rest, idx));
    let moving_share = |r: &[OtherRun], idx: &[usize]| unknown_share(r, &pick(&moving, idx));
    let after = |r: &[OtherRun], idx: &[usize]| force_ratio_after(r, unruled, &pick(&all, idx));
    Restated {
        moving_unknown_share: ruled.map(|r| moving_share(r, &index(&moving))),
        moving_unknown_share_ci95: ruled
            .map(|r| bootstrap_ci95(moving.len(), boot(2), |idx| moving_share(r, idx))),
        time_to_unknown_p90_s: ruled.map(|r| {
            let mut t = times_to_unknown(r, &moving);
            t.sort_by(f64::total_cmp);
            percentile(&t, 0.9)
        }),
        force_ratio_after_unknown: ruled.map(|r| after(r, &index(&all))),
        force_ratio_after_unknown_ci95: ruled
            .map(|r| bootstrap_ci95(all.len(), boot(3), |idx| after(r, idx))),
        rest_still_share: rest_share(&index(&rest)),
        rest_still_share_ci95: bootstrap_ci95(rest.len(), boot(4), rest_share),
        rest_rms_force_n: rms(system, &rest),
    }
}

/// The indices of the runs of `kind`.
fn kind_runs(runs: &[OtherRun], kind: OtherKind) -> Vec<usize> {
    let k = OtherKind::ALL.iter().position(|&x| x == kind);
    (0..runs.len())
        .filter(|&i| Some(runs[i].kind) == k)
        .collect()
}

/// `0..of.len()`: the positions of a subset, for resampling it.
fn index(of: &[usize]) -> Vec<usize> {
    (0..of.len()).collect()
}

/// The subset's run indices at the resampled positions `idx`.
fn pick(subset: &[usize], idx: &[usize]) -> Vec<usize> {
    idx.iter().map(|&j| subset[j]).collect()
}

/// Pooled share of counted samples of `runs` (indices `idx`) decided
/// stopping or `unknown`.
fn still_share(runs: &[OtherRun], idx: &[usize]) -> f64 {
    let hits: Vec<usize> = runs
        .iter()
        .map(|r| r.decided[STOPPING] + r.decided[NUM_CLASSES])
        .collect();
    let totals: Vec<usize> = runs.iter().map(|r| r.counted).collect();
    pooled_ratio(&hits, &totals, idx)
}

/// The RMS force of `ruled` (indices `idx`) over the steps from each run's
/// first `unknown` decision on, over that of the same steps of `unruled`
/// (0 when neither pushed there; infinite when only `ruled` did).
fn force_ratio_after(ruled: &[OtherRun], unruled: &[OtherRun], idx: &[usize]) -> f64 {
    let (mut with, mut without) = (0.0, 0.0);
    for &i in idx {
        let from = ruled[i].first_unknown_step;
        with += ruled[i].step_force_sq.iter().skip(from).sum::<f64>();
        without += unruled[i].step_force_sq.iter().skip(from).sum::<f64>();
    }
    if without > 0.0 {
        (with / without).sqrt()
    } else if with > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

/// Per subject, `with` (a reduction with the rule, %) minus the same
/// without it (`without`), points.
fn reduction_changes(
    assistance: &AssistanceSummary,
    with: fn(&SubjectSummary) -> f64,
    without: &[f64],
) -> Vec<f64> {
    assistance
        .subjects
        .iter()
        .zip(without)
        .map(|(s, w)| with(s) - w)
        .collect()
}

/// The other-motion runs of the deployed system without its rule
/// (`plain`) and, if it has one, with it (`model`).
fn runs_without_and_with(
    config: &ExperimentConfig,
    model: &IntentModel,
    plain: &IntentModel,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Vec<OtherRun>, Option<Vec<OtherRun>>), ExperimentError> {
    let with_rule = model.recognizer.unknown.is_some();
    let models: Vec<&IntentModel> = if with_rule {
        vec![plain, model]
    } else {
        vec![model]
    };
    let mut runs = other_runs(config, &models, progress)?;
    let ruled = if with_rule { runs.pop() } else { None };
    let unruled = runs.pop().unwrap_or_default();
    Ok((unruled, ruled))
}

/// The section's units of work for its progress stage: the other-motion
/// trials of each system, and with a rule the known trials run again
/// without it (the assisted trials and the `test_trials` held-out ones).
fn section_work(config: &ExperimentConfig, test_trials: usize, with_rule: bool) -> u64 {
    let n_subjects = config.evaluated_subjects().len();
    let per_model = (n_subjects * OtherKind::ALL.len() * config.other_trials) as u64;
    per_model * (1 + u64::from(with_rule))
        + if with_rule {
            (n_subjects * config.assist_trials + test_trials) as u64
        } else {
            0
        }
}

/// Kind `k`'s figures from the runs without the rule (`unruled`) and, if
/// the system has one, with it (`ruled`).
fn kind_summary(
    k: usize,
    kind: OtherKind,
    unruled: &[OtherRun],
    ruled: Option<&[OtherRun]>,
) -> OtherKindSummary {
    let pick = |runs: &[OtherRun]| -> Vec<usize> {
        (0..runs.len()).filter(|&i| runs[i].kind == k).collect()
    };
    let idx = pick(unruled);
    let samples: usize = idx.iter().map(|&i| unruled[i].counted).sum();
    let ruled = ruled.map(|r| (r, pick(r)));
    let times = ruled.as_ref().map(|(r, i)| times_to_unknown(r, i));
    OtherKindSummary {
        kind,
        trials: idx.len(),
        samples,
        unknown_share: ruled.as_ref().map(|(r, i)| unknown_share(r, i)),
        decisions_without_rule: (0..NUM_CLASSES)
            .map(|c| {
                idx.iter().map(|&i| unruled[i].decided[c]).sum::<usize>() as f64
                    / samples.max(1) as f64
            })
            .collect(),
        decisions_with_rule: ruled.as_ref().map(|(r, i)| {
            let samples: usize = i.iter().map(|&j| r[j].counted).sum();
            (0..=NUM_CLASSES)
                .map(|c| {
                    i.iter().map(|&j| r[j].decided[c]).sum::<usize>() as f64 / samples.max(1) as f64
                })
                .collect()
        }),
        rms_force_n: ruled.as_ref().map(|(r, i)| rms(r, i)),
        rms_force_without_rule_n: rms(unruled, &idx),
        force_share_before_unknown: ruled.as_ref().map(|(r, i)| share_before_unknown(r, i)),
        median_time_to_unknown_s: times.as_deref().map(super::report::median),
        mean_time_to_unknown_s: times
            .as_deref()
            .map(|t| t.iter().sum::<f64>() / t.len().max(1) as f64),
    }
}

/// The known trials without the rule: the online accuracy on `test` and,
/// per subject, the assisted mean path error (mm) and time (s). With
/// `plain` (the deployed model without its rule) they are run again; a
/// system without a rule has them already in `online` and `assistance`.
fn known_without_rule(
    config: &ExperimentConfig,
    plain: Option<&IntentModel>,
    test: &[PoolTrial],
    online: &OnlineSummary,
    assistance: &AssistanceSummary,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(f64, Vec<(f64, f64)>), ExperimentError> {
    let Some(plain) = plain else {
        let means = assistance
            .subjects
            .iter()
            .map(|s| (s.assisted.path_error_mm.mean, s.assisted.time_s.mean))
            .collect();
        return Ok((online.accuracy, means));
    };
    let sample_dt = config.trial.device.dt * config.trial.sample_every as f64;
    let (o, _) = online_eval(
        plain,
        &config.scene,
        test,
        config.evaluated_subjects().len(),
        sample_dt,
        mix(&[config.seed, PURPOSE_SPLIT, 9]),
        progress,
    )?;
    Ok((
        o.accuracy,
        condition_means(config, plain, Condition::Assisted, progress)?,
    ))
}

/// Per subject, the assisted path-error and time reductions (%) of
/// `assisted_without` (mean path error mm, time s, without the rule)
/// against the unassisted trials of `assistance`.
fn reductions_without_rule(
    assistance: &AssistanceSummary,
    assisted_without: &[(f64, f64)],
) -> (Vec<f64>, Vec<f64>) {
    assistance
        .subjects
        .iter()
        .zip(assisted_without)
        .map(|(s, &(pe, t))| {
            (
                reduction(s.unassisted.path_error_mm.mean, pe),
                reduction(s.unassisted.time_s.mean, t),
            )
        })
        .unzip()
}

/// One candidate `unknown` rule measured on one tuning seed
/// ([`tune_unknown`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TuningRow {
    /// The experiment seed (a tuning seed, 0–19).
    pub seed: u64,
    /// The candidate's statistic and false-rejection target.
    pub calibration: UnknownCalibration,
    /// Its calibrated threshold.
    pub threshold: f64,
    /// Share of counted `other` samples decided `unknown`.
    pub unknown_share: f64,
    /// RMS assistance force during other motion, as a share of the
    /// system's without a rule.
    pub force_ratio: f64,
    /// Online accuracy without a rule minus with it, points.
    pub accuracy_drop_pts: f64,
    /// Per subject: assisted path-error reduction with the rule minus
    /// without, points.
    pub path_error_change_pts: Vec<f64>,
    /// Per subject: assisted time reduction with the rule minus without,
    /// points.
    pub time_change_pts: Vec<f64>,
}

/// Measures every candidate rule in `candidates` on the experiment of
/// `config` (meant for the tuning seeds only): the deployed model is
/// trained once (a rule changes no trained parameter) and each candidate
/// is calibrated on its held-out training windows; then the section's
/// measures (module docs) over `test_trials` held-out known trials,
/// `config.other_trials` other-motion trials per kind and subject and
/// `config.assist_trials` assistance trials per subject.
///
/// # Errors
/// As [`run_experiment`].
pub fn tune_unknown(
    config: &ExperimentConfig,
    candidates: &[UnknownCalibration],
    test_trials: usize,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Vec<TuningRow>, ExperimentError> {
    config.validate()?;
    let env = config.pool_env();
    let mut settings = config.deploy.clone();
    settings.unknown = None;
    let deployed = crate::deploy::train_deployed(&settings, &env, progress)?;
    let plain = deployed.model.clone();
    let models: Vec<IntentModel> = candidates
        .iter()
        .map(|&c| {
            let mut m = plain.clone();
            m.recognizer.unknown = Some(deployed.calibrate(c)?);
            Ok(m)
        })
        .collect::<Result<_, ModelError>>()?;
    let mut test = crate::pool::Pool::new(crate::pool::PURPOSE_TEST);
    test.simulate(&config.test_env(), test_trials, progress)?;
    let n_subjects = config.evaluated_subjects().len();
    let sample_dt = config.trial.device.dt * config.trial.sample_every as f64;
    let online = |m: &IntentModel| {
        online_eval(
            m,
            &config.scene,
            &test.trials,
            n_subjects,
            sample_dt,
            0,
            progress,
        )
        .map(|(o, _)| o.accuracy)
    };
    let base_accuracy = online(&plain)?;
    let all: Vec<&IntentModel> = std::iter::once(&plain).chain(&models).collect();
    let runs = other_runs(config, &all, progress)?;
    let unassisted = condition_means(config, &plain, Condition::Unassisted, progress)?;
    let reductions = |m: &IntentModel| -> Result<(Vec<f64>, Vec<f64>), ExperimentError> {
        Ok(condition_means(config, m, Condition::Assisted, progress)?
            .iter()
            .zip(&unassisted)
            .map(|(&(pe, t), &(pe0, t0))| (reduction(pe0, pe), reduction(t0, t)))
            .unzip())
    };
    let (base_pe, base_t) = reductions(&plain)?;
    let every: Vec<usize> = (0..runs[0].len()).collect();
    let base_force = rms(&runs[0], &every);
    candidates
        .iter()
        .zip(&models)
        .zip(runs.iter().skip(1))
        .map(|((c, m), r)| {
            let (pe, t) = reductions(m)?;
            Ok(TuningRow {
                seed: config.seed,
                calibration: *c,
                threshold: m.recognizer.unknown.map_or(f64::NAN, |u| u.threshold),
                unknown_share: unknown_share(r, &every),
                force_ratio: rms(r, &every) / base_force,
                accuracy_drop_pts: 100.0 * (base_accuracy - online(m)?),
                path_error_change_pts: pe.iter().zip(&base_pe).map(|(a, b)| a - b).collect(),
                time_change_pts: t.iter().zip(&base_t).map(|(a, b)| a - b).collect(),
            })
        })
        .collect()
}

/// The candidate rules [`tune_unknown`] tries by default: each statistic
/// at false-rejection targets of 1, 2, 5 and 10 %.
pub fn tuning_candidates() -> Vec<UnknownCalibration> {
    use intent_core::recognizer::UnknownStatistic as S;
    [
        S::BestLogLikelihoodPerFrame,
        S::PosteriorMargin,
        S::PosteriorCertainty,
        S::GoalProgress,
    ]
    .into_iter()
    .flat_map(|statistic| {
        [0.01, 0.02, 0.05, 0.10]
            .into_iter()
            .map(move |false_rejection| UnknownCalibration {
                statistic,
                false_rejection,
            })
    })
    .collect()
}

/// The tuning rows of many seeds as a table: per candidate, the mean over
/// seeds of each measure and the largest |change| of an assisted
/// reduction over seeds and subjects.
pub fn tuning_report(rows: &[TuningRow]) -> String {
    use std::fmt::Write;
    let mut seeds: Vec<u64> = rows.iter().map(|r| r.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let mut o = String::new();
    let _ = writeln!(
        o,
        "Unknown rule candidates over seeds {seeds:?} (means over seeds; changes are with the rule minus without, points)"
    );
    let _ = writeln!(
        o,
        "  {:<28} {:>6} {:>9} {:>9} {:>10} {:>11} {:>11} {:>10}",
        "statistic",
        "rate",
        "unknown",
        "force",
        "acc. fall",
        "|error ch.|",
        "|time ch.|",
        "worst |ch|"
    );
    let mut keys: Vec<UnknownCalibration> = Vec::new();
    for r in rows {
        if !keys.contains(&r.calibration) {
            keys.push(r.calibration);
        }
    }
    for key in keys {
        let mine: Vec<&TuningRow> = rows.iter().filter(|r| r.calibration == key).collect();
        let n = mine.len().max(1) as f64;
        let mean = |f: &dyn Fn(&TuningRow) -> f64| mine.iter().map(|r| f(r)).sum::<f64>() / n;
        let mean_abs = |v: &[f64]| v.iter().map(|x| x.abs()).sum::<f64>() / v.len().max(1) as f64;
        let worst = mine
            .iter()
            .flat_map(|r| r.path_error_change_pts.iter().chain(&r.time_change_pts))
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let _ = writeln!(
            o,
            "  {:<28} {:>5.1}% {:>8.1}% {:>8.1}% {:>10.2} {:>11.2} {:>11.2} {:>10.2}",
            format!("{:?}", key.statistic),
            100.0 * key.false_rejection,
            100.0 * mean(&|r| r.unknown_share),
            100.0 * mean(&|r| r.force_ratio),
            mean(&|r| r.accuracy_drop_pts),
            mean(&|r| mean_abs(&r.path_error_change_pts)),
            mean(&|r| mean_abs(&r.time_change_pts)),
            worst
        );
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::operator::Subject;
    use crate::scene::Scene;
    use crate::trial::Assistance;
    use intent_core::Vec2;

    /// Decides following before `unknown_from_s` and `unknown` from it on;
    /// pushes 3 N under a known class and 1 N under `unknown`.
    struct SwitchesToUnknown {
        unknown_from_s: f64,
    }

    impl Assistance for SwitchesToUnknown {
        fn reset(&mut self) {}
        fn observe(&mut self, t: f64, _: Vec2, _: Vec2, _: Vec2) -> Option<usize> {
            Some(if t >= self.unknown_from_s {
                NUM_CLASSES
            } else {
                0
            })
        }
        fn force(&mut self, _: f64, _: Vec2, _: Vec2, label: usize, _: f64) -> Vec2 {
            Vec2::new(0.0, if label == NUM_CLASSES { 1.0 } else { 3.0 })
        }
    }

    #[test]
    fn the_force_before_the_first_unknown_decision_is_split_at_its_step() {
        let scene = Scene::paper_default();
        let subject = &Subject::paper_subjects()[0];
        let config = TrialConfig::default();
        let dt = config.device.dt;
        let plan = OtherPlan::draw(OtherKind::RestTremor, &scene, subject, dt, 3).unwrap();
        let unknown_from_s = 1.0;
        let mut a = SwitchesToUnknown { unknown_from_s };
        let r = run_other_trial(&scene, subject, &plan, &mut a, &config, 3).unwrap();
        let run = counts(2, &r, 24);
        let steps = r.trace.steps.len();
        // The decision at a sample is in force from that sample's own step.
        let before = (unknown_from_s / dt).round() as usize;
        assert_eq!(
            r.trace.steps.iter().filter(|s| s.assist_label == 0).count(),
            before
        );
        let whole = (9.0 * before as f64 + (steps - before) as f64) / steps as f64;
        assert!(
            (run.force_sq - whole).abs() < 1e-9,
            "{} {whole}",
            run.force_sq
        );
        let want = 9.0 * before as f64 / steps as f64;
        assert!(
            (run.force_sq_before_unknown - want).abs() < 1e-12,
            "{} {want}",
            run.force_sq_before_unknown
        );
        assert!((run.time_to_unknown_s - unknown_from_s).abs() < 1e-12);
        // Counted samples (from 24 on) are following before 1 s, then unknown.
        assert_eq!(run.counted, r.trace.samples.len() - 24);
        assert_eq!(run.decided[0], 100 - 24);
        assert_eq!(run.decided[NUM_CLASSES], run.counted - (100 - 24));
        let runs = [run];
        assert!((share_before_unknown(&runs, &[0]) - want / whole).abs() < 1e-9);
        let times = times_to_unknown(&runs, &[0]);
        assert_eq!(super::super::report::median(&times), unknown_from_s);
    }

    #[test]
    fn a_trial_that_never_reaches_unknown_counts_its_whole_force_and_duration() {
        let scene = Scene::paper_default();
        let subject = &Subject::paper_subjects()[0];
        let config = TrialConfig::default();
        let plan =
            OtherPlan::draw(OtherKind::Circle, &scene, subject, config.device.dt, 4).unwrap();
        let mut a = SwitchesToUnknown {
            unknown_from_s: f64::INFINITY,
        };
        let r = run_other_trial(&scene, subject, &plan, &mut a, &config, 4).unwrap();
        let run = counts(0, &r, 24);
        assert!((run.force_sq - 9.0).abs() < 1e-9);
        assert_eq!(run.force_sq_before_unknown, run.force_sq);
        assert_eq!(run.time_to_unknown_s, r.metrics.execution_time);
        assert_eq!(share_before_unknown(&[run], &[0]), 1.0);
    }

    /// The force after the first `unknown` decision is compared with the
    /// system without the rule on the same steps: 1 N against 3 N is a
    /// third; the still share counts `unknown` (and stopping) samples.
    #[test]
    fn the_force_after_the_first_unknown_decision_is_paired_step_by_step() {
        let scene = Scene::paper_default();
        let subject = &Subject::paper_subjects()[0];
        let config = TrialConfig {
            record_steps: true,
            ..TrialConfig::default()
        };
        let plan =
            OtherPlan::draw(OtherKind::RestTremor, &scene, subject, config.device.dt, 5).unwrap();
        let run = |unknown_from_s: f64| {
            let mut a = SwitchesToUnknown { unknown_from_s };
            let r = run_other_trial(&scene, subject, &plan, &mut a, &config, 5).unwrap();
            counts(3, &r, 24)
        };
        let (ruled, unruled) = ([run(2.0)], [run(f64::INFINITY)]);
        let ratio = force_ratio_after(&ruled, &unruled, &[0]);
        assert!((ratio - 1.0 / 3.0).abs() < 1e-12, "{ratio}");
        assert_eq!(force_ratio_after(&unruled, &unruled, &[0]), 0.0);
        let unknown = ruled[0].decided[NUM_CLASSES];
        assert_eq!(unknown, ruled[0].counted - (200 - 24));
        let share = still_share(&ruled, &[0]);
        assert!((share - unknown as f64 / ruled[0].counted as f64).abs() < 1e-12);
        assert_eq!(still_share(&unruled, &[0]), 0.0);
        assert_eq!(kind_runs(&ruled, OtherKind::RestTremor), vec![0]);
    }
}
