//! The experiment in a scene of candidate goals (`"order": "any"`):
//! every subject × trial, the operator choosing its goal and changing its
//! mind ([`crate::choice`]), under four conditions on the same seeds:
//! unassisted; assisted with the goal inferred, once per arbitration
//! ([`GoalArbitration`]: the model's own and the other); and assisted
//! with the true goal (the oracle goal: the system in the scene of that
//! target alone, its recogniser still deciding).
//!
//! The deployed model is trained as in every experiment, on the scene's
//! targets visited in the listed order (the same geometry with a known
//! goal). Reported per condition: execution time, path error, the work
//! done against the hand's motion (∫ max(0, −F·v) dt), and for the
//! inferred goal how much of the goal-directed force (fixture and target
//! field while the first goal is pending) pulled toward a wrong goal: the
//! impulse ∫ (1 − w_true / Σ w)·‖F‖ dt as a share of ∫ ‖F‖ dt, and the
//! time per trial during which a wrong goal weighed most.

use rayon::prelude::*;
use serde::Serialize;

use intent_core::assist::GoalArbitration;
use intent_core::Vec2;

use crate::assisted::IntentAssistance;
use crate::choice::{realised, run_choice_trial, CandidateProgress, GoalChoice};
use crate::model::IntentModel;
use crate::operator::{ALIGNING, FOLLOWING};
use crate::scene::{GoalOrder, Scene};
use crate::system::System;
use crate::trial::{Assistance, NoAssistance, TrialMetrics};

use super::stats::{bootstrap_ci95, paired_reduction};
use super::*;

/// One condition's figures over every trial of a seed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChoiceCondition {
    /// Trials run.
    pub trials: usize,
    /// Trials completed before the time cap.
    pub completed: usize,
    /// Execution time, s.
    pub time_s: MeanStd,
    /// Path error, mm.
    pub path_error_mm: MeanStd,
    /// Work against the hand's motion per trial, mJ.
    pub resisting_work_mj: MeanStd,
    /// Mean RMS assistance force, N.
    pub rms_force_n: f64,
    /// Reduction of the mean execution time against unassisted, %, with
    /// its 95 % interval (trials resampled, paired).
    pub time_reduction_pct: Reduction,
    /// Reduction of the mean path error against unassisted, %.
    pub path_error_reduction_pct: Reduction,
    /// The two reductions (time, path error) over the trials in which
    /// the operator did not change its mind, %.
    pub decided_trials_reduction_pct: [Reduction; 2],
    /// Share of the goal-directed impulse toward a wrong goal (module
    /// docs); `None` for unassisted and the oracle goal.
    pub wrong_goal_impulse_share: Option<f64>,
    /// Time per trial during which a wrong goal weighed most while the
    /// goal-directed laws pushed, s; `None` as above.
    pub wrong_goal_time_s: Option<f64>,
}

/// A reduction, %, and its 95 % interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Reduction {
    /// Value, %.
    pub value: f64,
    /// 95 % bootstrap interval, %.
    pub ci95: [f64; 2],
}

/// The choice experiment of one seed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ChoiceSummary {
    /// Experiment seed.
    pub seed: u64,
    /// Candidate goals of the scene.
    pub goals: usize,
    /// The model's arbitration (the deployed system's).
    pub arbitration: GoalArbitration,
    /// Trials in which the operator changed its mind.
    pub changes_of_mind: usize,
    /// Unassisted.
    pub unassisted: ChoiceCondition,
    /// Assisted, goal inferred, the model's arbitration.
    pub inferred: ChoiceCondition,
    /// Assisted, goal inferred, the other arbitration.
    pub inferred_other: ChoiceCondition,
    /// The other arbitration.
    pub other_arbitration: GoalArbitration,
    /// Assisted with the true goal.
    pub oracle_goal: ChoiceCondition,
    /// Oracle-goal minus inferred-goal reduction, points, time and path
    /// error, with 95 % intervals (paired over trials).
    pub gap_to_oracle_points: [Reduction; 2],
}

/// One trial's metrics with the wrong-goal meter's (impulse toward a
/// wrong goal, goal-directed impulse, N·s; wrong-goal time, s).
#[derive(Clone, Copy, Debug, Default)]
struct Run {
    metrics: TrialMetrics,
    wrong: [f64; 3],
}

/// The system's assistance among candidate goals, metered (module docs).
struct Metered<'r, 'm> {
    inner: CandidateProgress<IntentAssistance<'r, 'm>>,
    /// The operator's goal, target index.
    goal: usize,
    /// Goals of the realised task acquired.
    acquired: usize,
    wrong: [f64; 3],
}

impl Assistance for Metered<'_, '_> {
    fn reset(&mut self) {
        self.inner.reset();
        self.acquired = 0;
        self.wrong = [0.0; 3];
    }

    fn task_progress(&mut self, goals_acquired: usize) {
        self.acquired = goals_acquired;
        self.inner.task_progress(goals_acquired);
    }

    fn observe(&mut self, t: f64, p: Vec2, v: Vec2, reference: Vec2) -> Option<usize> {
        self.inner.observe(t, p, v, reference)
    }

    fn force(&mut self, t: f64, p: Vec2, v: Vec2, label: usize, dt: f64) -> Vec2 {
        let force = self.inner.force(t, p, v, label, dt);
        let directed = self.acquired == 0 && (label == FOLLOWING || label == ALIGNING);
        if let (true, Some(w)) = (directed, self.inner.inner.goal_weights()) {
            let sum: f64 = w.iter().sum();
            let impulse = intent_core::Vector::norm(force) * dt;
            if sum > 0.0 && impulse > 0.0 {
                let right = w.get(self.goal).copied().unwrap_or(0.0) / sum;
                self.wrong[0] += impulse * (1.0 - right);
                self.wrong[1] += impulse;
                if intent_core::goal::most_probable(w).0 != self.goal {
                    self.wrong[2] += dt;
                }
            }
        }
        force
    }
}

/// The conditions of one trial, in [`ChoiceSummary`]'s order.
#[derive(Clone, Copy)]
enum Arm {
    Unassisted,
    /// Goal inferred, by [`Systems::inferred`]'s entry of this index.
    Inferred(usize),
    OracleGoal,
}

/// The deployed systems the trials run, built once: in the scene of
/// candidates under each arbitration (the model's first), and in the scene
/// of each target alone (with that scene).
struct Systems {
    inferred: [System; 2],
    oracle: Vec<(Scene, System)>,
}

impl Systems {
    fn of(model: &IntentModel, scene: &Scene) -> Result<Self, ExperimentError> {
        let with = |arbitration| {
            let mut m = model.clone();
            m.goals.arbitration = arbitration;
            System::from_model(&m, Some(scene))
        };
        let own = model.goals.arbitration;
        let oracle = (0..scene.targets.len())
            .map(|g| {
                let task = realised(scene, g);
                let system = System::from_model(model, Some(&task))?;
                Ok((task, system))
            })
            .collect::<Result<_, ExperimentError>>()?;
        Ok(Self {
            inferred: [with(own)?, with(other(own))?],
            oracle,
        })
    }
}

/// The other arbitration than `a`.
fn other(a: GoalArbitration) -> GoalArbitration {
    match a {
        GoalArbitration::Posterior => GoalArbitration::MostProbable,
        GoalArbitration::MostProbable => GoalArbitration::Posterior,
    }
}

/// Trains the deployed model and runs the choice experiment of `config`,
/// whose scene is of order "any" (module docs).
///
/// # Errors
/// [`ExperimentError`] from the settings, the training or a trial.
pub fn run_choice_experiment(
    config: &ExperimentConfig,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(ChoiceSummary, IntentModel), ExperimentError> {
    if config.scene.order.is_fixed() {
        return Err(ExperimentError::Config(
            "the choice experiment needs a scene of order \"any\"".into(),
        ));
    }
    let mut listed = config.clone();
    listed.scene.order = GoalOrder::Fixed;
    listed.validate()?;
    progress(Progress::Begin {
        stage: Stage::Deploy,
        total: (config.deploy.unassisted_trials + config.deploy.assisted_trials) as u64,
    });
    let model = train_deployed(&config.deploy, &listed.pool_env(), progress)?.model;
    progress(Progress::End);
    let summary = choice_trials(config, &model, progress)?;
    Ok((summary, model))
}

/// Every subject × trial × condition with `model` (module docs).
fn choice_trials(
    config: &ExperimentConfig,
    model: &IntentModel,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<ChoiceSummary, ExperimentError> {
    let n_subjects = config.evaluated_subjects().len();
    let tasks: Vec<(usize, usize)> = (0..n_subjects)
        .flat_map(|s| (0..config.assist_trials).map(move |i| (s, i)))
        .collect();
    let own = model.goals.arbitration;
    let arms = [
        Arm::Unassisted,
        Arm::Inferred(0),
        Arm::Inferred(1),
        Arm::OracleGoal,
    ];
    let systems = Systems::of(model, &config.scene)?;
    progress(Progress::Begin {
        stage: Stage::Assistance,
        total: (tasks.len() * arms.len()) as u64,
    });
    let runs = model.with_views(|views| {
        tasks
            .par_iter()
            .map(|&(s, i)| {
                let seed = assistance::assist_trial_seed(config.seed, s, i);
                let choice = GoalChoice::draw(config.scene.targets.len(), seed);
                let row = arms
                    .iter()
                    .map(|&arm| {
                        let r = choice_trial(config, &systems, views, s, arm, &choice, seed);
                        progress(Progress::Advance(1));
                        r
                    })
                    .collect::<Result<Vec<_>, ExperimentError>>()?;
                Ok((choice, row))
            })
            .collect::<Result<Vec<_>, ExperimentError>>()
    })??;
    progress(Progress::End);
    let column = |k: usize| runs.iter().map(|(_, row)| row[k]).collect::<Vec<Run>>();
    let base = column(0);
    let decided: Vec<bool> = runs.iter().map(|(c, _)| c.first.is_none()).collect();
    let condition =
        |k: usize, metered: bool| summarise(&base, &column(k), &decided, metered, config.seed);
    let (inferred, oracle) = (column(1), column(3));
    Ok(ChoiceSummary {
        seed: config.seed,
        goals: config.scene.targets.len(),
        arbitration: own,
        changes_of_mind: runs.iter().filter(|(c, _)| c.first.is_some()).count(),
        unassisted: condition(0, false),
        inferred: condition(1, true),
        inferred_other: condition(2, true),
        other_arbitration: other(own),
        oracle_goal: condition(3, false),
        gap_to_oracle_points: gaps(&base, &inferred, &oracle, config.seed),
    })
}

/// One trial of subject `subject` under `arm`.
fn choice_trial(
    config: &ExperimentConfig,
    systems: &Systems,
    views: &intent_core::recognizer::RecognizerModel<'_>,
    subject: usize,
    arm: Arm,
    choice: &GoalChoice,
    seed: u64,
) -> Result<Run, ExperimentError> {
    let scene = &config.scene;
    let subj = &config.evaluated_subjects()[subject];
    let trial = &config.trial;
    let run = |assistance: &mut dyn Assistance| {
        run_choice_trial(scene, choice, subj, assistance, trial, seed)
    };
    Ok(match arm {
        Arm::Unassisted => Run {
            metrics: run(&mut NoAssistance)?.metrics,
            wrong: [0.0; 3],
        },
        Arm::Inferred(k) => {
            let system = systems.inferred[k].clone();
            let mut metered = Metered {
                inner: CandidateProgress {
                    inner: IntentAssistance::new(views, system, scene)?,
                    candidates: scene.targets.len(),
                },
                goal: choice.goal,
                acquired: 0,
                wrong: [0.0; 3],
            };
            let metrics = run(&mut metered)?.metrics;
            Run {
                metrics,
                wrong: metered.wrong,
            }
        }
        Arm::OracleGoal => {
            let (task, system) = &systems.oracle[choice.goal];
            let mut a = IntentAssistance::new(views, system.clone(), task)?;
            Run {
                metrics: run(&mut a)?.metrics,
                wrong: [0.0; 3],
            }
        }
    })
}

/// The figures of `runs` against the unassisted `base` (same trials).
fn summarise(
    base: &[Run],
    runs: &[Run],
    decided: &[bool],
    metered: bool,
    seed: u64,
) -> ChoiceCondition {
    let pick = |rs: &[Run]| -> Vec<Run> {
        rs.iter()
            .zip(decided)
            .filter(|(_, &d)| d)
            .map(|(r, _)| *r)
            .collect()
    };
    let (base_decided, runs_decided) = (pick(base), pick(runs));
    let of = |f: fn(&TrialMetrics) -> f64| runs.iter().map(|r| f(&r.metrics)).collect::<Vec<_>>();
    let (time, error) = (of(|m| m.execution_time), of(|m| m.path_error * 1e3));
    let n = runs.len().max(1) as f64;
    let (wrong, directed, wrong_time) = runs.iter().fold((0.0, 0.0, 0.0), |a, r| {
        (a.0 + r.wrong[0], a.1 + r.wrong[1], a.2 + r.wrong[2])
    });
    ChoiceCondition {
        trials: runs.len(),
        completed: runs.iter().filter(|r| r.metrics.completed).count(),
        time_s: MeanStd::of(&time),
        path_error_mm: MeanStd::of(&error),
        resisting_work_mj: MeanStd::of(&of(|m| m.resisting_work * 1e3)),
        rms_force_n: runs
            .iter()
            .map(|r| r.metrics.rms_assistance_force)
            .sum::<f64>()
            / n,
        time_reduction_pct: reduction(base, runs, |m| m.execution_time, seed),
        path_error_reduction_pct: reduction(base, runs, |m| m.path_error, seed),
        decided_trials_reduction_pct: [
            reduction(&base_decided, &runs_decided, |m| m.execution_time, seed),
            reduction(&base_decided, &runs_decided, |m| m.path_error, seed),
        ],
        wrong_goal_impulse_share: metered.then(|| {
            if directed > 0.0 {
                wrong / directed
            } else {
                0.0
            }
        }),
        wrong_goal_time_s: metered.then(|| wrong_time / n),
    }
}

/// The reduction of `metric`'s mean from `base` to `runs`, %, with its
/// paired bootstrap interval over trials.
fn reduction(base: &[Run], runs: &[Run], metric: fn(&TrialMetrics) -> f64, seed: u64) -> Reduction {
    let before: Vec<f64> = base.iter().map(|r| metric(&r.metrics)).collect();
    let after: Vec<f64> = runs.iter().map(|r| metric(&r.metrics)).collect();
    let all: Vec<usize> = (0..before.len()).collect();
    Reduction {
        value: paired_reduction(&before, &after, &all),
        ci95: bootstrap_ci95(before.len(), mix(&[seed, PURPOSE_GAP]), |idx| {
            paired_reduction(&before, &after, idx)
        }),
    }
}

/// Seed purpose of the intervals of this module.
const PURPOSE_GAP: u64 = 11;

/// Oracle-goal minus inferred-goal reduction, points, of time and path
/// error, each with its paired interval.
fn gaps(base: &[Run], inferred: &[Run], oracle: &[Run], seed: u64) -> [Reduction; 2] {
    let metrics: [fn(&TrialMetrics) -> f64; 2] = [|m| m.execution_time, |m| m.path_error];
    metrics.map(|metric| {
        let b: Vec<f64> = base.iter().map(|r| metric(&r.metrics)).collect();
        let i: Vec<f64> = inferred.iter().map(|r| metric(&r.metrics)).collect();
        let o: Vec<f64> = oracle.iter().map(|r| metric(&r.metrics)).collect();
        let gap = |idx: &[usize]| paired_reduction(&b, &o, idx) - paired_reduction(&b, &i, idx);
        let all: Vec<usize> = (0..b.len()).collect();
        Reduction {
            value: gap(&all),
            ci95: bootstrap_ci95(b.len(), mix(&[seed, PURPOSE_GAP, 1]), gap),
        }
    })
}

/// The summary as text.
pub fn choice_report(s: &ChoiceSummary) -> String {
    let mut out = format!(
        "Candidate goals: {} targets, the goal the operator's choice; seed {}, {} trials, \
         {} with a change of mind\n\n",
        s.goals, s.seed, s.unassisted.trials, s.changes_of_mind
    );
    out += "condition                     time s   reduction %           path error mm  reduction %            \
            against motion mJ  wrong-goal impulse  wrong-goal s\n";
    let rows = [
        ("unassisted".to_string(), &s.unassisted),
        (
            format!("inferred goal ({})", name(s.arbitration)),
            &s.inferred,
        ),
        (
            format!("inferred goal ({})", name(s.other_arbitration)),
            &s.inferred_other,
        ),
        ("true goal (oracle)".to_string(), &s.oracle_goal),
    ];
    for (label, c) in rows {
        out += &format!(
            "{label:29} {:6.2}   {:5.1} [{:5.1}, {:5.1}]   {:6.2}         {:5.1} [{:5.1}, {:5.1}]   {:8.2}          {:>8}            {:>6}\n",
            c.time_s.mean,
            c.time_reduction_pct.value,
            c.time_reduction_pct.ci95[0],
            c.time_reduction_pct.ci95[1],
            c.path_error_mm.mean,
            c.path_error_reduction_pct.value,
            c.path_error_reduction_pct.ci95[0],
            c.path_error_reduction_pct.ci95[1],
            c.resisting_work_mj.mean,
            c.wrong_goal_impulse_share.map_or("-".into(), |w| format!("{:.1} %", 100.0 * w)),
            c.wrong_goal_time_s.map_or("-".into(), |w| format!("{w:.3}")),
        );
    }
    let [time, error] = s.gap_to_oracle_points;
    out += &format!(
        "\nOracle goal minus inferred goal ({}): time {:.1} [{:.1}, {:.1}] points, path error {:.1} [{:.1}, {:.1}] points\n",
        name(s.arbitration),
        time.value,
        time.ci95[0],
        time.ci95[1],
        error.value,
        error.ci95[0],
        error.ci95[1]
    );
    out
}

/// The arbitration's name as the model file spells it.
pub fn name(a: GoalArbitration) -> &'static str {
    match a {
        GoalArbitration::Posterior => "posterior",
        GoalArbitration::MostProbable => "most_probable",
    }
}
