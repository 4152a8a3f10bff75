//! Replaying a log: the online recogniser and the arbiter over the velocity
//! stream of a log ([`crate::log::read_stream`]), with the decision timeline
//! and, where the log has labels, accuracy, confusion and latency.
//!
//! # What is fed to the recogniser
//! Each resampled sample's velocity (m/s) with a reference direction:
//! - [`ReferenceMode::Scene`]: the task-progress reference of the simulator
//!   ([`intent_sim::trial::ProgressTracker`]: unit vector from the
//!   end-effector to the end of the current nominal path segment). The
//!   segment is the number of goals acquired. When the log has the
//!   project's task channel (`/intent/task`, written by `intent sim`) the
//!   recorded segment is used, so a recorded trial replays with exactly the
//!   live recogniser input (same velocity, same position, same segment, same
//!   arithmetic). Otherwise acquisitions are detected from the positions at
//!   the stream rate with the trial's rule (the end-effector centre stays in
//!   the goal for its dwell time); this can be up to one sample late.
//!   Needs positions (own device state, PoseStamped or CSV sources). A
//!   scene with explicit `paths` gives the tangent of the nearest path
//!   instead while the hand is within
//!   [`intent_sim::scene::PATH_CAPTURE_RADIUS`] of it
//!   ([`Scene::path_reference`]).
//!   In a scene of candidate goals (`"order": "any"`) the reference
//!   points at the goal inferred from the motion so far
//!   ([`intent_system::goal::GoalTrack`]) and no goal is pending.
//! - [`ReferenceMode::Heading`]: the direction of recent motion, the mean
//!   velocity over the last [`ReplayOptions::heading_window_s`] (current
//!   sample included). An approximation: the reference of the paper is the
//!   task direction, which a log without a scene does not have; along the
//!   heading nearly all motion is "parallel". When the mean velocity is zero
//!   the recogniser keeps the last direction.
//!
//! # The arbiter
//! It acts on the latest decision (the class [`ReplayOptions::initial_label`]
//! before the first decision, as in a live trial) and the scene's geometry
//! as the simulator's assistance sees it: with the scene reference, the
//! pending goal is the only target and the path segment into it the
//! fixture's path ([`AssistGeometry::pending_view`]); with the heading
//! reference no task progress is known and the whole scene is used. Without
//! a scene (or without positions) the geometry is empty and only the
//! stopping law's damping acts. Decisions never depend on the forces.
//!
//! - **At the servo rate**, when the log has the project's servo channel
//!   (`/intent/servo`, [`ServoTrack`]) and the scene reference is in use: the
//!   arbiter runs at every recorded servo step, with that step's position,
//!   velocity and length, and the pending goal its goals-acquired count
//!   ([`ServoLoop::set_goals_acquired`] before the sample's recogniser push, the order of
//!   the trial loop). A sample's step is the first at or after its time and
//!   before the next sample's (the pose that completed the sample in a live
//!   loop, whose stamps need not fall on the grid): it runs after the
//!   sample's decision, the steps before it on the class before. A sample
//!   with no step of its own (the next step is at or after the next
//!   sample's time: poses stopped, or came slower than the grid) keeps the
//!   force of the last step; its step is the later sample's. So a replayed
//!   `intent sim` log gives the recorded forces bit for bit, and so does a
//!   recorded `intent live` session. The live arbiter blends and switches
//!   laws at 1 ms steps, which no 100 Hz run can follow. A channel that ends
//!   early or has a hole inside a stream segment (a damaged log) is used up
//!   to there; the rest runs at the stream rate
//!   ([`ReplayReport::servo_note`]).
//! - **At the stream rate** otherwise: once per sample (dt = 1 / rate) with
//!   the sample's position and velocity and the pending goal from the task
//!   channel or the detected acquisitions; forces then approximate the
//!   recorded ones. [`ReplayReport::force_rate_hz`] says which rate ran.
//!
//! # Unknown
//! With the model's unknown rule ([`UnknownRule`]) a decision may be
//! `unknown`, the class index C one past the last class: the arbiter then
//! gets no intent and fades its laws out, as the live loop does.
//! [`Step::unknown_statistic`] carries the rule's statistic of every sample,
//! and [`Timeline`] counts `unknown` apart from the classes and from
//! "undecided" (against a known label it is a wrong decision).
//!
//! # Gaps
//! At every segment start the recogniser, the arbiter and the heading are
//! reset; task progress is kept.

use intent_core::goal::GoalInferenceConfig;
use intent_core::recognizer::{RecognizerModel, UnknownRule, UnknownStatistic};
use intent_core::{Vec2, Vector};
use intent_sim::assisted::AssistGeometry;
use intent_sim::scene::Scene;
use intent_sim::system::System;
use intent_sim::trial::{ProgressTracker, TaskProgress};
use intent_system::goal::GoalTrack;
use intent_system::servo::ServoLoop;
use serde::Serialize;

use crate::log::own::{ServoMsg, TaskMsg};
use crate::log::resample;
use crate::log::{LogError, VelocityStream};

pub use intent_system::heading::DEFAULT_HEADING_WINDOW_S;

/// Where the reference direction comes from (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceMode {
    /// The task-progress reference along the scene's nominal path.
    Scene,
    /// The direction of recent motion (an approximation).
    Heading,
}

/// The recorded task progress of a log: segment per log time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TaskTrack {
    times_ns: Vec<i64>,
    segments: Vec<usize>,
}

impl TaskTrack {
    /// From the task channel's messages (log time ns, message), in any order.
    pub fn from_messages(messages: &[(u64, TaskMsg)]) -> Self {
        let mut pairs: Vec<(i64, usize)> = messages
            .iter()
            .map(|(t, m)| (i64::try_from(*t).unwrap_or(i64::MAX), m.segment))
            .collect();
        pairs.sort_by_key(|p| p.0);
        Self {
            times_ns: pairs.iter().map(|p| p.0).collect(),
            segments: pairs.iter().map(|p| p.1).collect(),
        }
    }

    /// Whether the track has no sample.
    pub fn is_empty(&self) -> bool {
        self.times_ns.is_empty()
    }
}

/// The recorded servo loop of a log (the `intent.ServoStep` channel): per
/// step its log time, its length and the arbiter's input.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ServoTrack {
    steps: Vec<ServoInput>,
    /// Why the track stops before the channel does (a message that does
    /// not decode, a non-finite value), for the warnings.
    pub note: Option<String>,
}

/// One recorded servo step as the arbiter takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ServoInput {
    t_ns: i64,
    dt: f64,
    position: Vec2,
    velocity: Vec2,
    goals_acquired: usize,
}

impl ServoTrack {
    /// From the servo channel's messages (log time ns, message), sorted by
    /// time; `note` says why the messages stopped early, if they did. The
    /// track ends before the first step with a non-finite value or a step
    /// length that is not positive (the note then says so).
    pub fn from_messages(messages: &[(u64, ServoMsg)], note: Option<String>) -> Self {
        let mut sorted: Vec<&(u64, ServoMsg)> = messages.iter().collect();
        sorted.sort_by_key(|m| m.0);
        let mut track = Self {
            steps: Vec::with_capacity(sorted.len()),
            note,
        };
        for (t, m) in sorted {
            let position = Vec2::new(m.position.x, m.position.y);
            let velocity = Vec2::new(m.velocity.x, m.velocity.y);
            if !(position.is_finite() && velocity.is_finite() && m.dt.is_finite() && m.dt > 0.0) {
                track.note.get_or_insert_with(|| {
                    format!(
                        "the servo step at {} s has a non-finite value or a step length that is not positive",
                        m.t
                    )
                });
                break;
            }
            track.steps.push(ServoInput {
                t_ns: i64::try_from(*t).unwrap_or(i64::MAX),
                dt: m.dt,
                position,
                velocity,
                goals_acquired: m.goals_acquired,
            });
        }
        track
    }

    /// Steps in the track.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// Whether the track has no step.
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// Whether step `i` follows step `i - 1` after about its length (half a
    /// step either way): no step was lost between them.
    fn follows(&self, i: usize) -> bool {
        let (Some(a), Some(b)) = (
            i.checked_sub(1).and_then(|j| self.steps.get(j)),
            self.steps.get(i),
        ) else {
            return false;
        };
        let gap = b.t_ns.saturating_sub(a.t_ns) as f64 * 1e-9;
        (gap - b.dt).abs() <= 0.5 * b.dt
    }
}

/// The scene a replay runs in, with the recorded task progress and servo
/// loop if any.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayScene {
    /// The task scene (path, goals, obstacles), m.
    pub scene: Scene,
    /// Recorded task progress on the stream's time base, if the log has it.
    pub task: Option<TaskTrack>,
    /// The recorded servo loop on the stream's time base, if the log has a
    /// servo channel (possibly empty, with a note, when it is damaged).
    pub servo: Option<ServoTrack>,
}

/// Settings of [`replay`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplayOptions {
    /// Where the reference direction comes from.
    pub reference: ReferenceMode,
    /// Averaging time of the heading reference, s (> 0).
    pub heading_window_s: f64,
    /// Class handed to the arbiter before the first decision (stopping, as
    /// in a live trial).
    pub initial_label: usize,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        Self {
            reference: ReferenceMode::Heading,
            heading_window_s: DEFAULT_HEADING_WINDOW_S,
            initial_label: intent_sim::operator::STOPPING,
        }
    }
}

/// One replayed sample, handed to the caller of [`replay`].
#[derive(Debug, Clone, Copy)]
pub struct Step<'a> {
    /// Time on the stream's time base, ns.
    pub t_ns: i64,
    /// Time since the stream's first sample, s.
    pub t_s: f64,
    /// Index of the stream segment.
    pub segment: usize,
    /// The first sample of its segment.
    pub segment_start: bool,
    /// Velocity fed to the recogniser, m/s.
    pub velocity: Vec2,
    /// Position, m (position-carrying sources).
    pub position: Option<Vec2>,
    /// Reference direction fed to the recogniser (zero: none here).
    pub reference: Vec2,
    /// Decision after this sample.
    pub decision: Option<usize>,
    /// Posteriors of the latest scored window.
    pub posteriors: &'a [f64],
    /// Log-likelihoods of the latest scored window (−∞ allowed).
    pub log_likelihoods: &'a [f64],
    /// The model's unknown rule, if it has one; a decision equal to the
    /// number of classes (`posteriors.len()`) is then `unknown`.
    pub unknown_rule: Option<UnknownRule>,
    /// The rule's statistic at the latest scoring (its units: nats per
    /// frame, a share 0 to 1, or −1 to 1 for the goal progress); NaN
    /// without a rule or before the first scoring.
    pub unknown_statistic: f64,
    /// P(goal | motion so far) per target in a scene of candidate goals
    /// (`"order": "any"`, positions); empty otherwise.
    pub goal_posterior: &'a [f64],
    /// The arbiter's force, N: with `servo_rate`, of the sample's own servo
    /// step, or of the last step when it has none (module docs).
    pub force: Vec2,
    /// The force came from the arbiter run at the recorded servo steps
    /// (module docs), not once per sample.
    pub servo_rate: bool,
    /// The log's label at this sample, if it has labels.
    pub label: Option<u8>,
}

impl Step<'_> {
    /// Whether the decision is `unknown` (the model's rule found the
    /// window to be none of the classes).
    pub fn is_unknown(&self) -> bool {
        self.unknown_rule.is_some() && self.decision == Some(self.posteriors.len())
    }
}

/// Why a replay could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// Settings or model rejected by the core.
    #[error("replay: {0}")]
    Core(intent_core::Error),
    /// `--reference scene` without a scene.
    #[error(
        "the scene reference needs a scene (--scene FILE, or a log with an intent.Scene channel)"
    )]
    NoScene,
    /// Options out of range.
    #[error("replay: {0}")]
    Options(String),
    /// The per-sample callback failed (writing the annotated output).
    #[error(transparent)]
    Output(#[from] LogError),
}

/// Latency of recognising intent changes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Latency {
    /// Label changes inside segments.
    pub onsets: u64,
    /// Of those, recognised before the label changed again.
    pub recognised: u64,
    /// Mean time from a label change to the decision matching it, s.
    pub mean_s: Option<f64>,
    /// Median of the same, s.
    pub median_s: Option<f64>,
    /// Largest of the same, s.
    pub max_s: Option<f64>,
}

/// Agreement of the decisions with the log's labels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LabelScores {
    /// Samples with a label.
    pub labelled: u64,
    /// Samples with a label and a decision (`unknown` included).
    pub decided: u64,
    /// Correct decisions over samples with a label and a decision: an
    /// `unknown` decision on a labelled sample is wrong.
    pub accuracy: Option<f64>,
    /// Counts, rows true class, columns decided class.
    pub confusion: Vec<Vec<u64>>,
    /// Labelled samples without a decision, per true class.
    pub undecided: Vec<u64>,
    /// Labelled samples decided `unknown`, per true class (zeros for a
    /// model without an unknown rule).
    pub unknown: Vec<u64>,
    /// Latency of recognising label changes.
    pub latency: Latency,
}

/// The decision timeline of a replay.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TimelineSummary {
    /// Time per decided class, s (index = class).
    pub time_per_class_s: Vec<f64>,
    /// Time without a decision, s.
    pub undecided_s: f64,
    /// Time decided `unknown`, s (0 for a model without an unknown rule).
    pub unknown_s: f64,
    /// Changes of the decision from one class to another, `unknown`
    /// counting as one (the first decision and returns from "undecided" to
    /// the same class do not count).
    pub switches: u64,
    /// Against the labels, when the log has them.
    pub labels: Option<LabelScores>,
}

/// Accumulates the decision timeline sample by sample. A decision equal to
/// the number of classes is `unknown` ([`intent_core::recognizer::Recognizer::unknown_class`]),
/// counted apart from the classes and from "undecided".
#[derive(Debug, Clone)]
pub struct Timeline {
    dt: f64,
    per_class: Vec<u64>,
    undecided: u64,
    unknown: u64,
    switches: u64,
    last_decided: Option<usize>,
    has_labels: bool,
    labelled: u64,
    confusion: Vec<Vec<u64>>,
    undecided_by_label: Vec<u64>,
    unknown_by_label: Vec<u64>,
    prev_label: Option<u8>,
    onset: Option<(usize, i64)>,
    onsets: u64,
    latencies: Vec<f64>,
}

impl Timeline {
    /// A timeline of `n_classes` classes at `rate_hz` samples per second;
    /// `has_labels` when the stream carries labels.
    pub fn new(n_classes: usize, rate_hz: f64, has_labels: bool) -> Self {
        Self {
            dt: 1.0 / rate_hz,
            per_class: vec![0; n_classes],
            undecided: 0,
            unknown: 0,
            switches: 0,
            last_decided: None,
            has_labels,
            labelled: 0,
            confusion: vec![vec![0; n_classes]; n_classes],
            undecided_by_label: vec![0; n_classes],
            unknown_by_label: vec![0; n_classes],
            prev_label: None,
            onset: None,
            onsets: 0,
            latencies: Vec::new(),
        }
    }

    /// A new segment starts (after a gap): label changes are not tracked
    /// across it.
    pub fn segment_start(&mut self) {
        self.prev_label = None;
        self.onset = None;
    }

    /// One sample at `t_ns` with its decision (`unknown`: the number of
    /// classes) and label (labels past the classes are not scored).
    pub fn push(&mut self, t_ns: i64, decision: Option<usize>, label: Option<u8>) {
        let n_classes = self.per_class.len();
        let decision = decision.filter(|&d| d <= n_classes);
        match decision {
            Some(d) => {
                match self.per_class.get_mut(d) {
                    Some(n) => *n += 1,
                    None => self.unknown += 1,
                }
                if self.last_decided.is_some_and(|l| l != d) {
                    self.switches += 1;
                }
                self.last_decided = Some(d);
            }
            None => self.undecided += 1,
        }
        let Some(l) = label.map(usize::from).filter(|&l| l < n_classes) else {
            return;
        };
        self.labelled += 1;
        match decision {
            Some(d) if d < n_classes => self.confusion[l][d] += 1,
            Some(_) => self.unknown_by_label[l] += 1,
            None => self.undecided_by_label[l] += 1,
        }
        if self.prev_label.is_some_and(|p| usize::from(p) != l) {
            self.onsets += 1;
            self.onset = Some((l, t_ns));
        }
        self.prev_label = label;
        if let Some((c, t0)) = self.onset {
            if c != l {
                self.onset = None;
            } else if decision == Some(c) {
                self.latencies.push((t_ns - t0) as f64 * 1e-9);
                self.onset = None;
            }
        }
    }

    /// The summary so far.
    pub fn summary(&self) -> TimelineSummary {
        let labels = self.has_labels.then(|| {
            let decided: u64 = self.confusion.iter().flatten().sum::<u64>()
                + self.unknown_by_label.iter().sum::<u64>();
            let correct: u64 = (0..self.confusion.len())
                .map(|c| self.confusion[c][c])
                .sum();
            let mut sorted = self.latencies.clone();
            sorted.sort_by(f64::total_cmp);
            let n = sorted.len();
            let median = match n {
                0 => None,
                _ if n % 2 == 1 => Some(sorted[n / 2]),
                _ => Some(0.5 * (sorted[n / 2 - 1] + sorted[n / 2])),
            };
            LabelScores {
                labelled: self.labelled,
                decided,
                accuracy: (decided > 0).then(|| correct as f64 / decided as f64),
                confusion: self.confusion.clone(),
                undecided: self.undecided_by_label.clone(),
                unknown: self.unknown_by_label.clone(),
                latency: Latency {
                    onsets: self.onsets,
                    recognised: n as u64,
                    mean_s: (n > 0).then(|| sorted.iter().sum::<f64>() / n as f64),
                    median_s: median,
                    max_s: sorted.last().copied(),
                },
            }
        });
        TimelineSummary {
            time_per_class_s: self.per_class.iter().map(|&n| n as f64 * self.dt).collect(),
            undecided_s: self.undecided as f64 * self.dt,
            unknown_s: self.unknown as f64 * self.dt,
            switches: self.switches,
            labels,
        }
    }
}

/// What a replay did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// Samples replayed.
    pub samples: usize,
    /// Segments (1 + gaps).
    pub segments: usize,
    /// The reference actually used.
    pub reference: ReferenceMode,
    /// Whether the recorded task progress gave the path segment.
    pub task_channel_used: bool,
    /// Samples the recogniser rejected (non-finite velocity).
    pub rejected: usize,
    /// Arbiter ticks that reported a fault (zero force).
    pub arbiter_faults: usize,
    /// Rate the arbiter ran at, Hz: the servo rate (1 / the recorded step
    /// length) when forces came from the servo channel, else the stream
    /// rate (module docs).
    pub force_rate_hz: f64,
    /// Samples whose force came from the servo-rate arbiter (all of them
    /// when the servo channel covers the stream).
    pub servo_samples: usize,
    /// Why the log's servo channel was not used, or not to the end (a
    /// damaged log), for the warnings; `None` when it was used throughout,
    /// or when the log has none or the heading reference is in use.
    pub servo_note: Option<String>,
    /// The decision timeline.
    pub timeline: TimelineSummary,
}

pub use intent_system::heading::Heading;

/// The reference direction per sample (module docs), shared by [`replay`]
/// and training from logs.
pub struct References<'s> {
    mode: ReferenceMode,
    tracker: Option<ProgressTracker>,
    task: Option<&'s TaskTrack>,
    task_next: usize,
    acquisition: Option<TaskProgress>,
    heading: Heading<Vec2>,
    /// Goals acquired at the last sample, while the scene reference runs.
    acquired: Option<usize>,
    /// The scene, when it has explicit paths ([`Scene::path_reference`]).
    paths: Option<&'s Scene>,
    /// The inferred goal of a scene of candidate goals (order `any`), with
    /// positions, whatever the reference mode.
    goals: Option<GoalTrack>,
}

impl<'s> References<'s> {
    /// References of `mode` for a stream at `rate_hz`; a scene reference
    /// without positions (`has_positions` false) falls back to the heading.
    ///
    /// # Errors
    /// [`ReplayError::NoScene`] for a scene reference without a scene;
    /// [`ReplayError::Options`] for a heading window that is not positive.
    pub fn new(
        mode: ReferenceMode,
        scene: Option<&'s ReplayScene>,
        has_positions: bool,
        rate_hz: f64,
        heading_window_s: f64,
    ) -> Result<Self, ReplayError> {
        if !(heading_window_s.is_finite() && heading_window_s > 0.0) {
            return Err(ReplayError::Options(format!(
                "heading window {heading_window_s} s must be positive"
            )));
        }
        if mode == ReferenceMode::Scene && scene.is_none() {
            return Err(ReplayError::NoScene);
        }
        let mode = if has_positions {
            mode
        } else {
            ReferenceMode::Heading
        };
        let goals = scene
            .filter(|_| has_positions)
            .and_then(|s| GoalTrack::for_scene(&s.scene, GoalInferenceConfig::default()));
        let scene = scene.filter(|_| mode == ReferenceMode::Scene);
        let heading_n = intent_system::heading::heading_samples(heading_window_s, rate_hz);
        Ok(Self {
            mode,
            tracker: scene.map(|s| ProgressTracker::new(&s.scene)),
            task: scene
                .and_then(|s| s.task.as_ref())
                .filter(|t| !t.is_empty()),
            task_next: 0,
            acquisition: scene.map(|s| TaskProgress::new(&s.scene)),
            heading: Heading::new(heading_n),
            acquired: None,
            paths: scene.map(|s| &s.scene).filter(|s| !s.paths.is_empty()),
            goals,
        })
    }

    /// The same references with the goal inferred by `config` (a model's
    /// [`intent_system::goal::GoalSettings::inference`]) instead of the
    /// core's defaults.
    pub fn with_goal_inference(mut self, config: GoalInferenceConfig) -> Self {
        if let Some(track) = self.goals.as_mut() {
            track.set_config(config);
        }
        self
    }

    /// The most probable goal (target index) and its probability at the
    /// last sample with a position, in a scene of candidate goals.
    pub fn goal(&self) -> Option<(usize, f64)> {
        self.goals.as_ref().map(GoalTrack::most_probable)
    }

    /// The goal posterior behind [`References::goal`] (empty without
    /// candidate goals).
    pub fn goal_posterior(&self) -> &[f64] {
        self.goals.as_ref().map_or(&[], GoalTrack::posterior)
    }

    /// The goal the task waits for at the last sample (the number of goals
    /// acquired), or `None` when no task progress is known (heading
    /// reference, or a sample without a position).
    pub fn pending(&self) -> Option<usize> {
        self.acquired
    }

    /// The reference actually used.
    pub fn mode(&self) -> ReferenceMode {
        self.mode
    }

    /// Whether the recorded task progress gives the path segment.
    pub fn task_used(&self) -> bool {
        self.task.is_some()
    }

    /// A new segment starts (after a gap): the heading forgets; task
    /// progress is kept.
    pub fn segment_start(&mut self) {
        self.heading.reset();
    }

    /// The reference for the sample at `t_ns` (stream time base) / `t_s`
    /// (s since the stream start), in time order.
    pub fn next(&mut self, t_ns: i64, t_s: f64, position: Option<Vec2>, velocity: Vec2) -> Vec2 {
        if let (Some(p), Some(goals)) = (position, self.goals.as_mut()) {
            goals.update(p, velocity);
            if self.tracker.is_some() {
                // Candidate goals: the reference points at the inferred one;
                // no goal is pending (there is no order to progress along),
                // so the context and the arbiter see every target.
                self.acquired = None;
                let toward_goal = goals.direction(p).unwrap_or(Vec2::ZERO);
                return self
                    .paths
                    .and_then(|s| s.path_reference(p))
                    .unwrap_or(toward_goal);
            }
        }
        match (position, self.tracker.as_mut()) {
            (Some(p), Some(tracker)) => {
                let acquired = match self.task {
                    Some(track) => {
                        while self.task_next < track.times_ns.len()
                            && track.times_ns[self.task_next] <= t_ns
                        {
                            self.task_next += 1;
                        }
                        self.task_next
                            .checked_sub(1)
                            .map_or(0, |i| track.segments[i])
                    }
                    None => self.acquisition.as_mut().map_or(0, |a| {
                        a.update(t_s, p);
                        a.acquired()
                    }),
                };
                self.acquired = Some(acquired);
                let toward_goal = tracker.update(p, acquired);
                self.paths
                    .and_then(|s| s.path_reference(p))
                    .unwrap_or(toward_goal)
            }
            _ => {
                self.acquired = None;
                self.heading.push(velocity)
            }
        }
    }
}

/// The deployed servo loop, stepped part by part with the recording's
/// reference and task progress, with the replay's fault count.
struct ForceLoop {
    servo: ServoLoop,
    faults: usize,
    /// The force of the latest tick, N (zero before the first).
    last: Vec2,
}

impl ForceLoop {
    /// The task's progress before a tick (`None`: unknown), as the trial
    /// reports it to its assistance.
    fn task_progress(&mut self, goals_acquired: Option<usize>) {
        self.servo.set_goals_acquired(goals_acquired);
    }

    /// One arbiter tick of length `dt` (s) for the decided `class` at
    /// `position` (m) and `velocity` (m/s); the force, N.
    fn tick(&mut self, class: usize, position: Vec2, velocity: Vec2, dt: f64) -> Vec2 {
        let out = self.servo.arbitrate_on(class, position, velocity, dt);
        if out.flags.fault.is_some() {
            self.faults += 1;
        }
        self.last = out.force;
        out.force
    }

    /// The recorded servo step `step` in the trial loop's order: task
    /// progress, then the force.
    fn servo_tick(&mut self, class: usize, step: &ServoInput) -> Vec2 {
        self.task_progress(Some(step.goals_acquired));
        self.tick(class, step.position, step.velocity, step.dt)
    }
}

/// Where a replay is in the servo track.
struct ServoCursor<'t> {
    track: &'t ServoTrack,
    next: usize,
    /// The last step run in the current stream segment (`None` at its start).
    last: Option<usize>,
    /// When (s since the stream start) and why the track stopped being used.
    ended: Option<(f64, String)>,
}

impl<'t> ServoCursor<'t> {
    fn new(track: &'t ServoTrack) -> Self {
        Self {
            track,
            next: 0,
            last: None,
            ended: None,
        }
    }

    /// A stream segment starts: the steps of the gap before it are skipped.
    fn segment_start(&mut self) {
        self.last = None;
    }

    /// For the sample at `t_ns` (`t_s` s since the stream start; the next
    /// sample of the segment at `next_ns`): hands `between` the steps
    /// before the sample since the segment's previous one (those in a gap
    /// before the segment's first sample are skipped) and returns the
    /// sample's own step (module docs).
    fn at_sample(
        &mut self,
        t_ns: i64,
        next_ns: i64,
        t_s: f64,
        mut between: impl FnMut(&ServoInput),
    ) -> AtSample {
        if self.ended.is_some() {
            return AtSample::Off;
        }
        loop {
            let Some(&step) = self.track.steps.get(self.next) else {
                return self.end(t_s, "the servo channel ends before this sample");
            };
            if step.t_ns >= next_ns && self.last.is_some() {
                return AtSample::Held;
            }
            if step.t_ns > t_ns && self.last.is_none() {
                // A segment starts at a step (the live loop's grid starts
                // at the segment's first pose).
                return self.end(t_s, "the servo channel has no step at this segment's start");
            }
            if self.last.is_some() && !self.track.follows(self.next) {
                return self.end(t_s, "the servo channel lost steps before this sample");
            }
            let i = self.next;
            self.next += 1;
            if step.t_ns >= t_ns {
                self.last = Some(i);
                return AtSample::Step(step);
            }
            if self.last.is_some() {
                between(&step);
                self.last = Some(i);
            }
        }
    }

    fn end(&mut self, t_s: f64, why: &str) -> AtSample {
        self.ended = Some((t_s, why.to_string()));
        AtSample::Off
    }
}

/// What the servo track gives a sample ([`ServoCursor::at_sample`]).
enum AtSample {
    /// The sample's own step, to run after its decision.
    Step(ServoInput),
    /// No step of its own: the force of the last step holds.
    Held,
    /// The track is not (or no longer) in use: the stream rate.
    Off,
}

/// One sample as [`Replayer::push`] takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplaySample {
    /// Index of the stream segment (a change resets the recogniser, the
    /// arbiter and the heading).
    pub segment: usize,
    /// Time on the stream's time base, ns.
    pub t_ns: i64,
    /// Velocity, m/s.
    pub velocity: Vec2,
    /// Position, m (position-carrying sources).
    pub position: Option<Vec2>,
    /// The label known at this sample, if any (handed back in the step).
    pub label: Option<u8>,
}

/// The replay of one stream, sample by sample: what [`replay`] runs over a
/// whole [`VelocityStream`], for callers that stream their samples.
/// Scoring against labels is the caller's [`Timeline`] (labels may become
/// known only after the sample, see [`crate::labels::SceneLabeller`]).
pub struct Replayer<'a> {
    model: &'a RecognizerModel<'a>,
    options: ReplayOptions,
    references: References<'a>,
    forces: ForceLoop,
    servo: Option<ServoCursor<'a>>,
    servo_rate_hz: Option<f64>,
    rate_hz: f64,
    origin_ns: i64,
    segment: Option<usize>,
    segments: usize,
    /// Time of the current segment's first sample, ns, and the samples of
    /// the segment so far: where its next sample falls on the grid.
    segment_first_ns: i64,
    segment_samples: u64,
    samples: usize,
    rejected: usize,
    servo_samples: usize,
}

impl<'a> Replayer<'a> {
    /// A replay at `rate_hz` of a stream whose time 0 is `origin_ns`, with
    /// or without positions; the arguments otherwise as for [`replay`].
    ///
    /// # Errors
    /// As [`replay`].
    pub fn new(
        model: &'a RecognizerModel<'a>,
        system: &'a System,
        scene: Option<&'a ReplayScene>,
        options: &ReplayOptions,
        rate_hz: f64,
        origin_ns: i64,
        has_positions: bool,
    ) -> Result<Self, ReplayError> {
        let references = References::new(
            options.reference,
            scene,
            has_positions,
            rate_hz,
            options.heading_window_s,
        )?
        .with_goal_inference(system.goals.inference);
        let mut system = system.clone();
        if !has_positions {
            system.context = None;
        }
        if scene.is_none() || !has_positions {
            system.geometry = AssistGeometry::empty();
        }
        // Among candidate goals the loop needs the scene to act toward the
        // inferred one; in a fixed order the replay drives the task itself.
        let candidates = scene
            .map(|s| &s.scene)
            .filter(|s| has_positions && !s.order.is_fixed());
        let forces = ForceLoop {
            servo: ServoLoop::new(system, candidates).map_err(ReplayError::Core)?,
            faults: 0,
            last: Vec2::ZERO,
        };
        // The servo steps carry the task progress the scene reference stands
        // for; with the heading reference there is none to act in.
        let track = scene
            .and_then(|s| s.servo.as_ref())
            .filter(|_| references.mode() == ReferenceMode::Scene);
        Ok(Self {
            model,
            options: *options,
            references,
            forces,
            servo: track.map(ServoCursor::new),
            servo_rate_hz: None,
            rate_hz,
            origin_ns,
            segment: None,
            segments: 0,
            segment_first_ns: origin_ns,
            segment_samples: 0,
            samples: 0,
            rejected: 0,
            servo_samples: 0,
        })
    }

    /// The next sample, in time order: the recogniser's decision and the
    /// arbiter's force.
    pub fn push(&mut self, s: &ReplaySample) -> Step<'_> {
        let segment_start = self.segment != Some(s.segment);
        if segment_start {
            self.segment = Some(s.segment);
            self.segments += 1;
            self.forces.servo.restart();
            self.references.segment_start();
            if let Some(c) = self.servo.as_mut() {
                c.segment_start();
            }
        }
        let (t_ns, velocity, position) = (s.t_ns, s.velocity, s.position);
        let t_s = (t_ns - self.origin_ns) as f64 * 1e-9;
        let initial = self.options.initial_label;
        let class_before = self.forces.servo.decided().unwrap_or(initial);
        if segment_start {
            self.segment_first_ns = t_ns;
            self.segment_samples = 0;
        }
        self.segment_samples += 1;
        let forces = &mut self.forces;
        let at_sample = match self.servo.as_mut() {
            Some(c) => {
                let next_ns =
                    resample::grid_point(self.segment_first_ns, self.segment_samples, self.rate_hz);
                c.at_sample(t_ns, next_ns, t_s, |step| {
                    forces.servo_tick(class_before, step);
                })
            }
            None => AtSample::Off,
        };
        if let AtSample::Step(step) = &at_sample {
            forces.task_progress(Some(step.goals_acquired));
        }
        let reference = self.references.next(t_ns, t_s, position, velocity);
        let pending = self.references.pending();
        let recognition = forces
            .servo
            .recognise_with(self.model, position, velocity, reference, pending);
        self.rejected += usize::from(recognition.rejected);
        let decision = recognition.decision;
        let class = forces.servo.decided().unwrap_or(initial);
        let force = match &at_sample {
            AtSample::Step(step) => {
                self.servo_samples += 1;
                self.servo_rate_hz.get_or_insert(1.0 / step.dt);
                forces.tick(class, step.position, step.velocity, step.dt)
            }
            AtSample::Held => {
                self.servo_samples += 1;
                forces.last
            }
            AtSample::Off => {
                forces.task_progress(self.references.pending());
                let p = position.unwrap_or(Vec2::ZERO);
                forces.tick(class, p, velocity, 1.0 / self.rate_hz)
            }
        };
        self.samples += 1;
        Step {
            t_ns,
            t_s,
            segment: self.segments - 1,
            segment_start,
            velocity,
            position,
            reference,
            decision,
            posteriors: self.forces.servo.recognizer().posteriors(),
            log_likelihoods: self.forces.servo.recognizer().log_likelihoods(),
            unknown_rule: self.forces.servo.recognizer().config().unknown,
            unknown_statistic: self.forces.servo.recognizer().unknown_statistic(),
            goal_posterior: self.references.goal_posterior(),
            force,
            servo_rate: !matches!(at_sample, AtSample::Off),
            label: s.label,
        }
    }

    /// What the replay did, with the caller's `timeline`.
    pub fn finish(self, timeline: TimelineSummary) -> ReplayReport {
        let at_stream_rate = self.samples - self.servo_samples;
        let servo_note = self
            .servo
            .and_then(|c| servo_note(c, at_stream_rate, self.rate_hz));
        ReplayReport {
            samples: self.samples,
            segments: self.segments,
            reference: self.references.mode(),
            task_channel_used: self.references.task_used(),
            rejected: self.rejected,
            arbiter_faults: self.forces.faults,
            force_rate_hz: self.servo_rate_hz.unwrap_or(self.rate_hz),
            servo_samples: self.servo_samples,
            servo_note,
            timeline,
        }
    }
}

/// Replays `stream` through `system` (built by [`System::from_model`] from
/// the model whose views are `model`, in the replay's scene), calling
/// `each` for every sample in time order.
///
/// `scene` gives the reference with [`ReferenceMode::Scene`], the pending
/// goal and, with the scene reference, the recorded servo loop the arbiter
/// then runs at (module docs); a scene reference on a source without
/// positions falls back to the heading (the report says which was used).
/// The system's scene context is applied at every sample with a position.
/// [`Replayer`] is the same, sample by sample.
///
/// # Errors
/// [`ReplayError::NoScene`] for a scene reference without a scene;
/// [`ReplayError::Core`] when the core rejects the settings or the model;
/// [`ReplayError::Options`] for a heading window that is not positive;
/// [`ReplayError::Output`] from `each`.
pub fn replay(
    stream: &VelocityStream,
    model: &RecognizerModel<'_>,
    system: &System,
    scene: Option<&ReplayScene>,
    options: &ReplayOptions,
    mut each: impl FnMut(&Step<'_>) -> Result<(), LogError>,
) -> Result<ReplayReport, ReplayError> {
    let has_positions = stream.segments.iter().all(|s| s.position.is_some());
    let rate = stream.rate_hz;
    let mut replayer = Replayer::new(
        model,
        system,
        scene,
        options,
        rate,
        stream.origin_ns,
        has_positions,
    )?;
    let mut timeline = Timeline::new(model.n_classes(), rate, stream.has_labels());
    for (si, seg) in stream.segments.iter().enumerate() {
        timeline.segment_start();
        for (k, &v) in seg.velocity.iter().enumerate() {
            let sample = ReplaySample {
                segment: si,
                t_ns: resample::grid_point(seg.start_ns, k as u64, rate),
                velocity: Vec2::new(v[0], v[1]),
                position: seg
                    .position
                    .as_ref()
                    .and_then(|p| p.get(k))
                    .map(|p| Vec2::new(p[0], p[1])),
                label: seg
                    .labels
                    .as_ref()
                    .and_then(|l| l.get(k).copied().flatten()),
            };
            let step = replayer.push(&sample);
            timeline.push(step.t_ns, step.decision, step.label);
            each(&step)?;
        }
    }
    Ok(replayer.finish(timeline.summary()))
}

/// What to warn about a servo track that did not give every force: where
/// and why it stopped, and what the reader found wrong with the channel.
fn servo_note(cursor: ServoCursor<'_>, at_stream_rate: usize, rate_hz: f64) -> Option<String> {
    let (t, why) = cursor.ended?;
    let read = cursor
        .track
        .note
        .as_ref()
        .map_or_else(String::new, |n| format!(" ({n})"));
    let plural = if at_stream_rate == 1 { "" } else { "s" };
    Some(format!(
        "{why} at {t:.3} s{read}: from there on ({at_stream_rate} sample{plural}) forces were computed once per sample at {rate_hz} Hz, not at the servo rate"
    ))
}

/// Where the scene of a replay came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneSource {
    /// A scene file given by the caller.
    File,
    /// The log's `intent.Scene` channel.
    Log,
}

/// The scene for replaying the log at `path` (whose linear read is
/// `report`): `file_scene` when given, else the log's `intent.Scene` channel
/// (dwell times assumed [`intent_sim::scene::PAPER_DWELL`], see
/// [`intent_sim::to_log::scene_from_trial_scene`]); plus the log's task
/// and servo channels when it has them (a damaged servo channel gives the
/// steps before the damage and a [`ServoTrack::note`]). `None` when there is
/// no scene at all.
///
/// # Errors
/// As [`crate::log::own::read_scene_channels`]; [`LogError::Decode`] for a
/// recorded scene that is not a valid scene.
pub fn scene_for_log(
    path: &std::path::Path,
    report: &crate::log::ReadReport,
    file_scene: Option<Scene>,
) -> Result<Option<(ReplayScene, SceneSource)>, LogError> {
    use intent_sim::record;
    let has = |name: &str| report.schemas.values().any(|s| s.name == name);
    let channels = if [record::SCENE, record::TASK, record::SERVO]
        .iter()
        .any(|c| has(c.schema_name))
    {
        crate::log::own::read_scene_channels(path)?
    } else {
        Default::default()
    };
    let task = (!channels.task.is_empty()).then(|| TaskTrack::from_messages(&channels.task));
    let servo = (!channels.servo.is_empty() || channels.servo_fault.is_some())
        .then(|| ServoTrack::from_messages(&channels.servo, channels.servo_fault));
    if let Some(scene) = file_scene {
        return Ok(Some((
            ReplayScene { scene, task, servo },
            SceneSource::File,
        )));
    }
    let Some(recorded) = channels.scene else {
        return Ok(None);
    };
    let scene =
        intent_sim::to_log::scene_from_trial_scene(&recorded, intent_sim::scene::PAPER_DWELL)
            .map_err(|e| LogError::Decode {
                path: path.to_path_buf(),
                topic: record::SCENE.topic.to_string(),
                index: 0,
                detail: e.to_string(),
            })?;
    Ok(Some((ReplayScene { scene, task, servo }, SceneSource::Log)))
}

/// The recogniser channel an annotated copy gets (schema
/// `intent.RecogniserOutput`, as the simulator's; with an unknown rule its
/// messages carry the rule's statistic and threshold).
pub const REPLAY_RECOGNISER: intent_sim::record::ChannelSpec = intent_sim::record::ChannelSpec {
    topic: "/intent/replay/recogniser",
    ..intent_sim::record::RECOGNISER_OUTPUT
};

/// Name of the `unknown` decision in outputs (JSON, text, Python), the
/// one all front ends use.
pub use intent_sim::unknown::UNKNOWN_NAME;

/// The name of an unknown statistic as the model file spells it
/// (`posterior_margin`, ...).
pub fn statistic_name(statistic: UnknownStatistic) -> &'static str {
    match statistic {
        UnknownStatistic::BestLogLikelihoodPerFrame => "best_log_likelihood_per_frame",
        UnknownStatistic::PosteriorMargin => "posterior_margin",
        UnknownStatistic::PosteriorCertainty => "posterior_certainty",
        UnknownStatistic::GoalProgress => "goal_progress",
    }
}

/// The unit of an unknown statistic, for text and axes.
pub fn statistic_unit(statistic: UnknownStatistic) -> &'static str {
    match statistic {
        UnknownStatistic::BestLogLikelihoodPerFrame => "nats per frame",
        UnknownStatistic::PosteriorMargin | UnknownStatistic::PosteriorCertainty => "share 0 to 1",
        UnknownStatistic::GoalProgress => "share -1 to 1",
    }
}

/// The force channel an annotated copy gets (schema `intent.AssistanceForce`).
pub const REPLAY_FORCE: intent_sim::record::ChannelSpec = intent_sim::record::ChannelSpec {
    topic: "/intent/replay/force",
    ..intent_sim::record::ASSISTANCE_FORCE
};
