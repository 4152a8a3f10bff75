//! The assistance trials: every subject × trial × condition (unassisted,
//! assisted by the deployed system, oracle), and their summaries.

use rayon::prelude::*;

use crate::assisted::{IntentAssistance, RecognitionSample};
use crate::model::IntentModel;
use crate::operator::NUM_CLASSES;
use crate::pool::{mix, PURPOSE_ASSIST};
use crate::scene::Scene;
use crate::trial::Event;
use intent_core::Vector;

use super::stats::{bootstrap_ci95, paired_reduction, pooled_ratio};
use crate::system::System;
use crate::trial::{run_trial, NoAssistance, TrialResult};

use super::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Condition {
    Unassisted,
    Assisted,
    Oracle,
}

/// One assistance trial's numbers.
pub(super) struct AssistRun {
    pub(super) result: TrialResult,
    /// Samples by (true label, decision in force), from the first decision on.
    pub(super) confusion: [[usize; NUM_CLASSES]; NUM_CLASSES],
    /// Samples of a known class decided `unknown` (wrong, with no column
    /// of the confusion).
    pub(super) unknown: usize,
    /// Samples at which the class the arbiter acted on (the decision in
    /// force, the initial class before the first) was the true intent.
    pub(super) appropriate: usize,
}

impl AssistRun {
    fn correct(&self) -> usize {
        (0..NUM_CLASSES).map(|c| self.confusion[c][c]).sum()
    }
    fn decided(&self) -> usize {
        self.confusion.iter().flatten().sum::<usize>() + self.unknown
    }
}

/// The deployed system as the assistance trials use it.
#[derive(Clone, Copy)]
pub(super) struct Deployed<'a, 'm> {
    pub(super) views: &'a intent_core::recognizer::RecognizerModel<'m>,
    pub(super) system: &'a System,
}

pub(super) fn assist_trial(
    config: &ExperimentConfig,
    deployed: Deployed<'_, '_>,
    subject: usize,
    condition: Condition,
    seed: u64,
    record_steps: bool,
) -> Result<(AssistRun, Vec<RecognitionSample>), ExperimentError> {
    let mut trial = config.trial.clone();
    trial.record_steps = record_steps;
    let subj = &config.evaluated_subjects()[subject];
    if condition == Condition::Unassisted {
        let result = run_trial(&config.scene, subj, &mut NoAssistance, &trial, seed)?;
        return Ok((
            AssistRun {
                result,
                confusion: [[0; NUM_CLASSES]; NUM_CLASSES],
                unknown: 0,
                appropriate: 0,
            },
            Vec::new(),
        ));
    }
    trial.oracle_labels = condition == Condition::Oracle;
    let mut a = IntentAssistance::new(deployed.views, deployed.system.clone(), &config.scene)?;
    let result = run_trial(&config.scene, subj, &mut a, &trial, seed)?;
    let mut confusion = [[0; NUM_CLASSES]; NUM_CLASSES];
    let mut unknown = 0;
    for (s, r) in result.trace.samples.iter().zip(&a.log) {
        if let (Some(d), true) = (r.decision, s.label < NUM_CLASSES) {
            match confusion[s.label].get_mut(d) {
                Some(cell) => *cell += 1,
                None => unknown += 1,
            }
        }
    }
    let appropriate = if trial.oracle_labels {
        result.trace.samples.len()
    } else {
        let mut in_force = trial.initial_label;
        result
            .trace
            .samples
            .iter()
            .filter(|s| {
                in_force = s.decision.unwrap_or(in_force);
                in_force == s.label
            })
            .count()
    };
    let log = std::mem::take(&mut a.log);
    Ok((
        AssistRun {
            result,
            confusion,
            unknown,
            appropriate,
        },
        log,
    ))
}

/// Time from leaving the home zone (goal 0) or acquiring the previous goal
/// to acquiring each goal, s, per trial (`None` for a goal not acquired).
fn goal_times(scene: &Scene, result: &TrialResult) -> Vec<Option<f64>> {
    let n_goals = scene.goals().len();
    let left = result
        .trace
        .samples
        .iter()
        .find(|s| (s.position - scene.origin).norm() > scene.home_radius)
        .map(|s| s.t);
    let mut since = left;
    let mut out = vec![None; n_goals];
    for e in &result.trace.events {
        if let (Event::Acquired { t, goal }, Some(t0)) = (e, since) {
            if let Some(slot) = out.get_mut(*goal) {
                *slot = Some(t - t0);
            }
            since = Some(*t);
        }
    }
    out
}

pub(super) fn condition_summary(
    runs: &[&AssistRun],
    with_accuracy: bool,
    dt: f64,
    scene: &Scene,
    seed: u64,
) -> ConditionSummary {
    let n = runs.len().max(1) as f64;
    let pe: Vec<f64> = runs
        .iter()
        .map(|r| r.result.metrics.path_error * 1e3)
        .collect();
    let ts: Vec<f64> = runs
        .iter()
        .map(|r| r.result.metrics.execution_time)
        .collect();
    let m = |f: &dyn Fn(&AssistRun) -> f64| runs.iter().map(|r| f(r)).sum::<f64>() / n;
    let (c, d) = runs
        .iter()
        .fold((0, 0), |(c, d), r| (c + r.correct(), d + r.decided()));
    ConditionSummary {
        path_error_mm: MeanStd::of(&pe),
        time_s: MeanStd::of(&ts),
        contacts: m(&|r| r.result.metrics.contacts as f64),
        trials: runs.len(),
        completed: runs.iter().filter(|r| r.result.metrics.completed).count(),
        contact_ms: m(&|r| r.result.metrics.contact_steps as f64 * dt * 1e3),
        goal_entries: m(&|r| r.result.metrics.goal_entries as f64),
        rms_force_n: m(&|r| r.result.metrics.rms_assistance_force),
        peak_force_n: runs
            .iter()
            .map(|r| r.result.metrics.peak_assistance_force)
            .fold(0.0, f64::max),
        recognition_accuracy: with_accuracy.then(|| c as f64 / d.max(1) as f64),
        recognition_accuracy_ci95: with_accuracy.then(|| {
            let hits: Vec<usize> = runs.iter().map(|r| r.correct()).collect();
            let totals: Vec<usize> = runs.iter().map(|r| r.decided()).collect();
            bootstrap_ci95(runs.len(), seed, |idx| pooled_ratio(&hits, &totals, idx))
        }),
        appropriate_assistance: with_accuracy.then(|| {
            let hits: usize = runs.iter().map(|r| r.appropriate).sum();
            let total: usize = runs.iter().map(|r| r.result.trace.samples.len()).sum();
            hits as f64 / total.max(1) as f64
        }),
        goal_time_s: (0..scene.goals().len())
            .map(|g| {
                let t: Vec<f64> = runs
                    .iter()
                    .filter_map(|r| goal_times(scene, &r.result)[g])
                    .collect();
                MeanStd::of(&t)
            })
            .collect(),
        digests: runs.iter().map(|r| r.result.trace.digest_hex()).collect(),
    }
}

pub(super) fn reduction(before: f64, after: f64) -> f64 {
    if before > 0.0 {
        100.0 * (before - after) / before
    } else {
        0.0
    }
}

/// `condition` of every subject × assistance trial with `model`'s system
/// (the seeds of [`assist_trial_seed`]): per subject, the mean path error
/// (mm) and the mean execution time (s).
pub(super) fn condition_means(
    config: &ExperimentConfig,
    model: &IntentModel,
    condition: Condition,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Vec<(f64, f64)>, ExperimentError> {
    let n_subjects = config.evaluated_subjects().len();
    let tasks: Vec<(usize, usize)> = (0..n_subjects)
        .flat_map(|s| (0..config.assist_trials).map(move |i| (s, i)))
        .collect();
    let system = System::from_model(model, Some(&config.scene))?;
    let runs = model.with_views(|views| {
        let deployed = Deployed {
            views,
            system: &system,
        };
        tasks
            .par_iter()
            .map(|&(s, i)| {
                let seed = assist_trial_seed(config.seed, s, i);
                let r = assist_trial(config, deployed, s, condition, seed, false);
                progress(Progress::Advance(1));
                r.map(|(r, _)| r.result.metrics)
            })
            .collect::<Result<Vec<_>, ExperimentError>>()
    })??;
    Ok((0..n_subjects)
        .map(|s| {
            let mine: Vec<_> = tasks
                .iter()
                .zip(&runs)
                .filter(|((ts, _), _)| *ts == s)
                .map(|(_, m)| m)
                .collect();
            let pe: Vec<f64> = mine.iter().map(|m| m.path_error * 1e3).collect();
            let t: Vec<f64> = mine.iter().map(|m| m.execution_time).collect();
            (MeanStd::of(&pe).mean, MeanStd::of(&t).mean)
        })
        .collect())
}

/// The seed of assistance trial `i` of subject `subject` (0-based) in the
/// experiment of seed `seed`: the seed `intent sim --seed` takes to rerun
/// that trial.
pub fn assist_trial_seed(seed: u64, subject: usize, i: usize) -> u64 {
    // PURPOSE_BOOTSTRAP (below) seeds the intervals, never a trial.
    mix(&[seed, PURPOSE_ASSIST, subject as u64, i as u64])
}

/// Seed purpose of the bootstrap resamples.
const PURPOSE_BOOTSTRAP: u64 = 7;

/// The assistance trials' results.
pub(super) struct AssistanceRuns {
    pub(super) summary: AssistanceSummary,
    pub(super) examples: Vec<Example>,
}

/// Every subject × trial × condition, plus the two recorded example trials
/// (subject 0, trial 0: unassisted, assisted).
pub(super) fn assistance_trials(
    config: &ExperimentConfig,
    model: &IntentModel,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<AssistanceRuns, ExperimentError> {
    let tasks = assistance_tasks(config);
    let (runs, examples) = run_assistance_trials(config, model, &tasks, progress)?;
    let by_task = RunsByTask {
        tasks: &tasks,
        runs: &runs,
    };
    let subjects = (0..config.evaluated_subjects().len())
        .map(|s| subject_summary(config, &by_task, s))
        .collect();
    Ok(AssistanceRuns {
        summary: AssistanceSummary {
            subjects,
            in_loop_confusion: by_task.in_loop_confusion(),
        },
        examples,
    })
}

/// One assistance trial to run: subject (0-based), trial, condition.
type Task = (usize, usize, Condition);

/// A recorded example trial and its decisions.
pub(super) type Example = (AssistRun, Vec<RecognitionSample>);

/// Every subject × assistance trial × condition, in the order their
/// results are kept.
fn assistance_tasks(config: &ExperimentConfig) -> Vec<Task> {
    let conditions = [
        Condition::Unassisted,
        Condition::Assisted,
        Condition::Oracle,
    ];
    (0..config.evaluated_subjects().len())
        .flat_map(|s| {
            (0..config.assist_trials)
                .flat_map(move |i| conditions.into_iter().map(move |c| (s, i, c)))
        })
        .collect()
}

/// Runs `tasks` and the two example trials with `model`'s system, in
/// parallel (results in input order), as the assistance stage of
/// `progress`.
fn run_assistance_trials(
    config: &ExperimentConfig,
    model: &IntentModel,
    tasks: &[Task],
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(Vec<AssistRun>, Vec<Example>), ExperimentError> {
    progress(Progress::Begin {
        stage: Stage::Assistance,
        total: tasks.len() as u64 + 2,
    });
    let system = System::from_model(model, Some(&config.scene))?;
    let (runs, examples) = model.with_views(|views| {
        let deployed = Deployed {
            views,
            system: &system,
        };
        let runs: Result<Vec<AssistRun>, ExperimentError> = tasks
            .par_iter()
            .map(|&(s, i, c)| {
                let seed = assist_trial_seed(config.seed, s, i);
                let r = assist_trial(config, deployed, s, c, seed, false).map(|(r, _)| r);
                progress(Progress::Advance(1));
                r
            })
            .collect();
        let ex = [Condition::Unassisted, Condition::Assisted]
            .par_iter()
            .map(|&c| {
                let seed = assist_trial_seed(config.seed, 0, 0);
                let r = assist_trial(config, deployed, 0, c, seed, true);
                progress(Progress::Advance(1));
                r
            })
            .collect::<Result<Vec<_>, ExperimentError>>();
        (runs, ex)
    })?;
    let runs = runs?;
    progress(Progress::End);
    Ok((runs, examples?))
}

/// The assistance trials run, each result beside its task.
struct RunsByTask<'a> {
    tasks: &'a [Task],
    runs: &'a [AssistRun],
}

impl RunsByTask<'_> {
    /// The runs of subject `s` in condition `c`, in trial order.
    fn pick(&self, s: usize, c: Condition) -> Vec<&AssistRun> {
        self.tasks
            .iter()
            .zip(self.runs)
            .filter(|((ts, _, tc), _)| *ts == s && *tc == c)
            .map(|(_, r)| r)
            .collect()
    }

    /// Samples by (true label, decision in force) over every assisted run.
    fn in_loop_confusion(&self) -> Vec<Vec<usize>> {
        let mut confusion = vec![vec![0usize; NUM_CLASSES]; NUM_CLASSES];
        for ((_, _, c), r) in self.tasks.iter().zip(self.runs) {
            if *c == Condition::Assisted {
                for (row, counts) in confusion.iter_mut().zip(&r.confusion) {
                    for (cell, n) in row.iter_mut().zip(counts) {
                        *cell += n;
                    }
                }
            }
        }
        confusion
    }
}

/// Subject `s`'s three conditions and the reductions assistance and the
/// oracle give, with their bootstrap intervals.
fn subject_summary(config: &ExperimentConfig, runs: &RunsByTask<'_>, s: usize) -> SubjectSummary {
    let step_dt = config.trial.device.dt;
    let boot = |k: u64| mix(&[config.seed, PURPOSE_BOOTSTRAP, s as u64, k]);
    let summary =
        |c, acc, k| condition_summary(&runs.pick(s, c), acc, step_dt, &config.scene, boot(k));
    let unassisted = summary(Condition::Unassisted, false, 0);
    let assisted = summary(Condition::Assisted, true, 1);
    let oracle = summary(Condition::Oracle, false, 2);
    let metric = |c, f: fn(&TrialResult) -> f64| -> Vec<f64> {
        runs.pick(s, c).iter().map(|r| f(&r.result)).collect()
    };
    let error = |r: &TrialResult| r.metrics.path_error;
    let time = |r: &TrialResult| r.metrics.execution_time;
    let n = config.assist_trials;
    let ci = |c, f: fn(&TrialResult) -> f64, k| {
        let (before, after) = (metric(Condition::Unassisted, f), metric(c, f));
        bootstrap_ci95(n, boot(k), |idx| paired_reduction(&before, &after, idx))
    };
    SubjectSummary {
        id: s + 1,
        name: config.evaluated_subjects()[s].name.clone(),
        path_error_reduction_pct: reduction(
            unassisted.path_error_mm.mean,
            assisted.path_error_mm.mean,
        ),
        time_reduction_pct: reduction(unassisted.time_s.mean, assisted.time_s.mean),
        path_error_reduction_ci95: ci(Condition::Assisted, error, 3),
        time_reduction_ci95: ci(Condition::Assisted, time, 4),
        oracle_path_error_reduction_pct: reduction(
            unassisted.path_error_mm.mean,
            oracle.path_error_mm.mean,
        ),
        oracle_time_reduction_pct: reduction(unassisted.time_s.mean, oracle.time_s.mean),
        oracle_time_reduction_ci95: ci(Condition::Oracle, time, 5),
        trial_seeds: (0..config.assist_trials)
            .map(|i| assist_trial_seed(config.seed, s, i))
            .collect(),
        unassisted,
        assisted,
        oracle,
    }
}
