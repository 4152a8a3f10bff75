//! One closed-loop trial at 1 kHz: operator → device ← assistance.
//!
//! Each servo step (1 ms): the task checks goal acquisition; every
//! [`TrialConfig::sample_every`] steps (100 Hz) the assistance observes the
//! end-effector ([`Assistance::observe`]) and may return a decided class;
//! the operator computes its hand force from what it senses; the assistance
//! computes its force ([`Assistance::force`]); the device integrates the sum.
//!
//! # Reference direction
//! The recogniser's reference is the task-progress tracker's
//! ([`intent_system::task`]): toward the end of the path segment into the
//! pending goal.
//!
//! # Metrics
//! - Execution time: from the first step outside the home zone (leaving the
//!   origin) to the step the end-effector entered the home zone for the stay
//!   that completed the trial (the return). A trial not completed by
//!   [`TrialConfig::time_cap`] reports the time up to the cap and
//!   `completed = false`.
//! - Path error: mean distance from the end-effector centre to the nominal
//!   path over the 1 kHz steps of the execution interval whose true intent
//!   is following, leaving out steps within
//!   [`TrialConfig::exclusion_radius`] of an obstacle centre (the detour,
//!   where the straight path is not where the hand should be). Both rules
//!   come from the task alone (the operator's labels and the scene's
//!   geometry), never from the assistance's settings or decisions, so no
//!   recognition error can improve the metric: reading aligning as
//!   following keeps the fixture on near a goal, but those steps are not
//!   following and do not count.
//! - Peak and RMS norm of the assistance force over the execution interval.
//! - Contacts: contact starts and steps in contact with an obstacle (see
//!   [`crate::device`]).

use intent_core::Vec2;
use intent_core::Vector;
use intent_system::heading::{heading_samples, Heading, DEFAULT_HEADING_WINDOW_S};

use crate::device::{Device, DeviceParams, StepContacts};
use crate::operator::{Operator, OperatorStats, Sensed, Subject, FOLLOWING, STOPPING};
use crate::scene::{Scene, SceneError};
pub use intent_system::task::{ProgressTracker, TaskProgress, TaskStep};

/// An assistance policy plugged into the trial loop.
///
/// The trial calls [`observe`](Assistance::observe) at the recognition rate
/// (100 Hz) and [`force`](Assistance::force) at every servo step (1 kHz).
pub trait Assistance {
    /// Forget all state; called once before a trial starts.
    fn reset(&mut self);
    /// One recognition sample at time `t` (s): end-effector `position` (m),
    /// `velocity` (m/s) and the unit `reference` direction of the task (zero
    /// when undefined). Returns the decided intent class when a decision is
    /// made (or re-confirmed) at this sample, else `None`.
    fn observe(&mut self, t: f64, position: Vec2, velocity: Vec2, reference: Vec2)
        -> Option<usize>;
    /// The task's progress before the servo step: how many goals have been
    /// acquired (so goal `goals_acquired` of [`Scene::goals`] is the one
    /// pending). Called at every step, before [`observe`](Assistance::observe)
    /// and [`force`](Assistance::force); the default ignores it.
    fn task_progress(&mut self, goals_acquired: usize) {
        let _ = goals_acquired;
    }
    /// The assistance force (N) for the servo step at time `t` (s) of length
    /// `dt` (s), given the current intent class `label` (the last decision,
    /// or the ground truth when [`TrialConfig::oracle_labels`] is set).
    fn force(&mut self, t: f64, position: Vec2, velocity: Vec2, label: usize, dt: f64) -> Vec2;
}

/// No assistance: never decides, never pushes.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoAssistance;

impl Assistance for NoAssistance {
    fn reset(&mut self) {}
    fn observe(&mut self, _: f64, _: Vec2, _: Vec2, _: Vec2) -> Option<usize> {
        None
    }
    fn force(&mut self, _: f64, _: Vec2, _: Vec2, _: usize, _: f64) -> Vec2 {
        Vec2::ZERO
    }
}

/// Settings of a trial.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrialConfig {
    /// Device mechanics and servo period.
    pub device: DeviceParams,
    /// Servo steps per recognition sample (10 at 1 kHz = 100 Hz, the paper's rate).
    pub sample_every: usize,
    /// Longest simulated time, s; a trial not done by then is not completed.
    pub time_cap: f64,
    /// Clearance beyond contact (obstacle radius + end-effector radius)
    /// within which the path error leaves steps out, m (default
    /// [`PATH_ERROR_MARGIN`]; see [`TrialConfig::exclusion_radius`]).
    pub path_error_margin: f64,
    /// Keep the per-step (1 kHz) trace; the 100 Hz samples are always kept.
    pub record_steps: bool,
    /// Hand the assistance the operator's ground-truth label instead of its
    /// own last decision (perfect recognition, to study the laws alone).
    pub oracle_labels: bool,
    /// Class handed to [`Assistance::force`] before the first decision.
    pub initial_label: usize,
    /// The velocity of each recognition sample: the device's own, or the
    /// positions differentiated as a device that reports poses alone gives
    /// it ([`SampleVelocity`]).
    #[serde(default)]
    pub sample_velocity: SampleVelocity,
    /// The direction the recognition samples' velocity components are
    /// taken against ([`SampleReference`]).
    #[serde(default)]
    pub reference: SampleReference,
}

/// The direction a recognition sample's velocity is decomposed against.
/// The assistance's laws keep the scene's geometry either way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleReference {
    /// Along the scene's nominal path (the task-progress tracker), as the
    /// paper takes it.
    #[default]
    Scene,
    /// The direction of the mean sample velocity over the last
    /// [`intent_system::heading::DEFAULT_HEADING_WINDOW_S`] (0.25 s): what
    /// `intent eval --reference heading` and the servo loop without a
    /// scene take from a recording, so that a model trained this way reads
    /// motion without knowing the task.
    Heading,
}

/// Where a recognition sample's velocity comes from. The arbiter's damping
/// always has the device's velocity, as a device's servo loop has its own
/// encoder rate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SampleVelocity {
    /// The simulated device's velocity: exact, as a log of the simulator
    /// holds it.
    #[default]
    Device,
    /// The backward difference of the positions over one recognition
    /// period, (p(t) − p(t − period)) / period, zero at the first sample:
    /// what the servo loop estimates from poses alone
    /// (`intent_system::servo`, no measured velocity) and `intent live`
    /// from PoseStamped.
    Positions,
}

/// Default [`TrialConfig::path_error_margin`], m: 15 mm beyond contact,
/// which covers the operator's detour (it keeps a clearance of
/// [`crate::operator::Subject::obstacle_margin`], 10 mm, plus its wander) so
/// that the arc around an obstacle, where the straight path is not the
/// intended one, is left out; 35 mm from the paper obstacle's centre.
pub const PATH_ERROR_MARGIN: f64 = 0.015;

impl TrialConfig {
    /// A positive servo period and time cap, and a sampling interval of at
    /// least one step.
    ///
    /// # Errors
    /// [`TrialError::Config`] naming the setting.
    pub fn check(&self) -> Result<(), TrialError> {
        self.check_loop()?;
        if !(self.time_cap.is_finite() && self.time_cap > 0.0) {
            return Err(TrialError::Config(format!(
                "time_cap must be > 0 (got {})",
                self.time_cap
            )));
        }
        Ok(())
    }

    /// A positive servo period and a sampling interval of at least one
    /// step: what every loop of this configuration needs, with or without
    /// a time cap ([`crate::other_motion::run_other_trial`] runs for its
    /// plan's duration).
    ///
    /// # Errors
    /// [`TrialError::Config`] naming the setting.
    pub fn check_loop(&self) -> Result<(), TrialError> {
        let dt = self.device.dt;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(TrialError::Config(format!(
                "device.dt must be > 0 (got {dt})"
            )));
        }
        if self.sample_every == 0 {
            return Err(TrialError::Config("sample_every must be >= 1".into()));
        }
        Ok(())
    }

    /// The radius around `obstacle`'s centre left out of the path error in
    /// `scene`, m: obstacle radius + end-effector radius +
    /// [`TrialConfig::path_error_margin`] (geometry alone).
    pub fn exclusion_radius(&self, scene: &Scene, obstacle: &crate::scene::Obstacle) -> f64 {
        obstacle.radius + scene.end_effector_radius + self.path_error_margin
    }
}

impl Default for TrialConfig {
    fn default() -> Self {
        TrialConfig {
            device: DeviceParams::default(),
            sample_every: 10,
            time_cap: 60.0,
            path_error_margin: PATH_ERROR_MARGIN,
            record_steps: true,
            oracle_labels: false,
            initial_label: STOPPING,
            sample_velocity: SampleVelocity::Device,
            reference: SampleReference::Scene,
        }
    }
}

/// Why a trial could not run.
#[derive(Debug, thiserror::Error)]
pub enum TrialError {
    /// The scene is invalid.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A setting is out of range.
    #[error("trial config: {0}")]
    Config(String),
}

/// One servo step of the trace.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct StepRecord {
    /// Time at the start of the step, s.
    pub t: f64,
    /// End-effector position before the step, m.
    pub position: Vec2,
    /// End-effector velocity before the step, m/s.
    pub velocity: Vec2,
    /// Goals acquired before the step: what the trial passed to
    /// [`Assistance::task_progress`] (goal `goals_acquired` is pending).
    pub goals_acquired: usize,
    /// Hand force applied during the step, N.
    pub operator_force: Vec2,
    /// Assistance force applied during the step, N.
    pub assistance_force: Vec2,
    /// Ground-truth intent class.
    pub label: u8,
    /// Class handed to the assistance.
    pub assist_label: u8,
    /// Touching an obstacle after the step.
    pub in_contact: bool,
}

/// One 100 Hz recognition sample.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct SampleRecord {
    /// Time, s.
    pub t: f64,
    /// End-effector position, m.
    pub position: Vec2,
    /// End-effector velocity, m/s.
    pub velocity: Vec2,
    /// Unit reference direction (zero when undefined).
    pub reference: Vec2,
    /// Current nominal path segment (segment i ends at goal i).
    pub segment: usize,
    /// Progress along the path, segment + s (monotone).
    pub progress: f64,
    /// Ground-truth intent class at this sample.
    pub label: usize,
    /// The class the assistance decided at this sample, if any.
    pub decision: Option<usize>,
}

/// A task event.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub enum Event {
    /// The end-effector centre entered goal `goal`.
    Entered {
        /// Time, s.
        t: f64,
        /// Goal index (targets in order, then home).
        goal: usize,
    },
    /// Goal `goal` was acquired (dwell completed).
    Acquired {
        /// Time, s.
        t: f64,
        /// Goal index.
        goal: usize,
    },
    /// A contact with an obstacle started.
    Contact {
        /// Time, s.
        t: f64,
    },
}

/// Everything recorded in a trial.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Trace {
    /// Per servo step (empty unless [`TrialConfig::record_steps`]).
    pub steps: Vec<StepRecord>,
    /// Per recognition sample (100 Hz).
    pub samples: Vec<SampleRecord>,
    /// Task events in time order.
    pub events: Vec<Event>,
}

impl Trace {
    /// FNV-1a digest of the bit patterns of every 100 Hz sample's time,
    /// position, velocity, reference, segment, label and decision: equal
    /// digests mean identical trajectories and decisions. The per-step
    /// trace is left out, so a trial gives the same digest whether it
    /// recorded steps or not.
    pub fn digest(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= u64::from(b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        for s in &self.samples {
            for v in [
                s.t,
                s.position.x,
                s.position.y,
                s.velocity.x,
                s.velocity.y,
                s.reference.x,
                s.reference.y,
            ] {
                eat(v.to_bits());
            }
            eat(s.segment as u64);
            eat(s.label as u64);
            eat(s.decision.map_or(u64::MAX, |d| d as u64));
        }
        h
    }

    /// [`Trace::digest`] as 16 hexadecimal digits (what `intent sim`
    /// prints and `summary.json` lists).
    pub fn digest_hex(&self) -> String {
        format!("{:016x}", self.digest())
    }

    /// Ground-truth labels of the 100 Hz samples.
    pub fn sample_labels(&self) -> Vec<usize> {
        self.samples.iter().map(|s| s.label).collect()
    }

    /// The 100 Hz velocity components against the reference direction
    /// (paper eq. 9–10, via [`intent_core::decompose::decompose_planar`]):
    /// (v_p, v_o) in m/s.
    pub fn velocity_components(&self) -> (Vec<f64>, Vec<f64>) {
        self.samples
            .iter()
            .map(|s| {
                let c = intent_core::decompose::decompose_planar(s.velocity, s.reference);
                (c.parallel, c.orthogonal)
            })
            .unzip()
    }
}

/// Summary measures of a trial (module docs give the definitions).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct TrialMetrics {
    /// The operator returned home and stopped before the time cap.
    pub completed: bool,
    /// Leaving the origin to returning, s.
    pub execution_time: f64,
    /// Mean distance to the nominal path outside the obstacle fields, m.
    pub path_error: f64,
    /// Largest assistance force norm, N.
    pub peak_assistance_force: f64,
    /// RMS assistance force norm, N.
    pub rms_assistance_force: f64,
    /// Work the assistance did against the hand's motion over the
    /// execution interval, ∫ max(0, −F·v) dt, J: the harm of assistance
    /// that pulls where the person is not going.
    pub resisting_work: f64,
    /// Contact starts with obstacles.
    pub contacts: usize,
    /// Steps (ms) spent in contact with an obstacle.
    pub contact_steps: usize,
    /// Entries into goals (one per goal at best; more mean re-entries).
    pub goal_entries: usize,
    /// Steps whose assistance force was not finite (replaced by zero).
    pub nonfinite_assistance_steps: usize,
    /// Simulated time, s.
    pub simulated_time: f64,
}

/// A finished trial.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TrialResult {
    /// The recorded trace.
    pub trace: Trace,
    /// Its summary measures.
    pub metrics: TrialMetrics,
    /// What the operator did.
    pub operator: OperatorStats,
}

/// The parts of the 1 kHz loop every trial shares ([`run_trial`], and the
/// other-motion trials of [`crate::other_motion`]): the device, the
/// operator, the recogniser's reference, the assistance, the trace, the
/// decision in force and the count of non-finite assistance forces.
pub(crate) struct TrialLoop<'a> {
    pub(crate) device: Device,
    pub(crate) operator: Operator,
    pub(crate) tracker: ProgressTracker,
    pub(crate) assistance: &'a mut dyn Assistance,
    pub(crate) config: &'a TrialConfig,
    pub(crate) trace: Trace,
    pub(crate) decided: usize,
    pub(crate) nonfinite: usize,
    /// The position at the last recognition sample, m.
    pub(crate) last_sample_position: Option<Vec2>,
    /// The recent sample velocities, for [`SampleReference::Heading`].
    pub(crate) heading: Heading<Vec2>,
}

/// What one servo step applied.
pub(crate) struct AppliedStep {
    /// The operator's label of the step.
    pub(crate) label: usize,
    /// The assistance force, N (zero when the assistance gave a non-finite one).
    pub(crate) assistance_force: Vec2,
    /// The device's contacts during the step.
    pub(crate) contacts: StepContacts,
}

impl TrialLoop<'_> {
    /// An empty heading of the trial's recognition rate.
    pub(crate) fn heading(config: &TrialConfig) -> Heading<Vec2> {
        let rate_hz = 1.0 / (config.sample_every as f64 * config.device.dt);
        Heading::new(heading_samples(DEFAULT_HEADING_WINDOW_S, rate_hz))
    }

    /// The velocity of the recognition sample at `position` (m), m/s
    /// ([`TrialConfig::sample_velocity`]), given the device's.
    fn sample_velocity(&mut self, position: Vec2) -> Option<Vec2> {
        let last = self.last_sample_position.replace(position);
        match self.config.sample_velocity {
            SampleVelocity::Device => None,
            SampleVelocity::Positions => {
                let period = self.config.sample_every as f64 * self.config.device.dt;
                Some(last.map_or(Vec2::ZERO, |q| (position - q) * (1.0 / period)))
            }
        }
    }

    /// Servo step `k` at the hand's `position` (m) and `velocity` (m/s)
    /// with `goals_acquired` goals of the task done: the operator's
    /// command, the recognition sample when due (recorded), the assistance
    /// force on the decided (or, with oracle labels, the true) label, the
    /// device step, and the step's record when asked for.
    pub(crate) fn step(
        &mut self,
        k: usize,
        position: Vec2,
        velocity: Vec2,
        goals_acquired: usize,
    ) -> AppliedStep {
        let config = self.config;
        let dt = config.device.dt;
        let t = k as f64 * dt;
        let cmd = self.operator.step(
            t,
            Sensed {
                position,
                velocity,
                goals_acquired,
            },
        );
        self.assistance.task_progress(goals_acquired);
        if k % config.sample_every == 0 {
            let along_path = self.tracker.update(position, goals_acquired);
            let velocity = self.sample_velocity(position).unwrap_or(velocity);
            let reference = match config.reference {
                SampleReference::Scene => along_path,
                SampleReference::Heading => self.heading.push(velocity),
            };
            let decision = self.assistance.observe(t, position, velocity, reference);
            if let Some(d) = decision {
                self.decided = d;
            }
            self.trace.samples.push(SampleRecord {
                t,
                position,
                velocity,
                reference,
                segment: self.tracker.segment(),
                progress: self.tracker.progress(),
                label: cmd.label,
                decision,
            });
        }
        let assist_label = if config.oracle_labels {
            cmd.label
        } else {
            self.decided
        };
        let mut f_assist = self
            .assistance
            .force(t, position, velocity, assist_label, dt);
        if !f_assist.is_finite() {
            f_assist = Vec2::ZERO;
            self.nonfinite += 1;
        }
        let contacts = self.device.step(cmd.force + f_assist);
        if config.record_steps {
            self.trace.steps.push(StepRecord {
                t,
                position,
                velocity,
                goals_acquired,
                operator_force: cmd.force,
                assistance_force: f_assist,
                label: cmd.label as u8,
                assist_label: assist_label as u8,
                in_contact: contacts.in_contact,
            });
        }
        AppliedStep {
            label: cmd.label,
            assistance_force: f_assist,
            contacts,
        }
    }
}

impl Trace {
    /// An empty trace with room for a trial of up to `max_steps` steps
    /// (at most 30 s of them reserved).
    fn for_trial(config: &TrialConfig, max_steps: usize) -> Self {
        let steps = max_steps.min(30_000);
        Self {
            steps: Vec::with_capacity(if config.record_steps { steps } else { 0 }),
            samples: Vec::with_capacity(steps / config.sample_every + 1),
            events: Vec::new(),
        }
    }
}

/// Runs one closed-loop trial of `subject` in `scene` with `assistance`,
/// seeded by `seed` (the operator's noise; the rest is deterministic).
///
/// # Errors
/// [`TrialError::Scene`] for an invalid scene, [`TrialError::Config`] for
/// a non-positive period, sampling interval or time cap.
pub fn run_trial(
    scene: &Scene,
    subject: &Subject,
    assistance: &mut dyn Assistance,
    config: &TrialConfig,
    seed: u64,
) -> Result<TrialResult, TrialError> {
    scene.validate()?;
    if !scene.order.is_fixed() {
        return Err(TrialError::Config(
            "scene order \"any\": the goal is the operator's choice, so run it with \
             intent_sim::choice::run_choice_trial"
                .into(),
        ));
    }
    config.check()?;
    let operator = Operator::new(scene, subject, config.device.dt, seed);
    Ok(run_with(scene, operator, subject, assistance, config))
}

/// The trial of `operator` in the (validated) `scene` with a checked
/// `config`.
pub(crate) fn run_with(
    scene: &Scene,
    operator: Operator,
    subject: &Subject,
    assistance: &mut dyn Assistance,
    config: &TrialConfig,
) -> TrialResult {
    let dt = config.device.dt;
    let max_steps = (config.time_cap / dt).ceil() as usize;
    let mut task = TaskProgress::new(scene);
    assistance.reset();
    let mut lp = TrialLoop {
        device: Device::new(scene, &config.device, subject.hand_mass, scene.origin),
        operator,
        tracker: ProgressTracker::new(scene),
        assistance,
        config,
        trace: Trace::for_trial(config, max_steps),
        decided: config.initial_label,
        nonfinite: 0,
        last_sample_position: None,
        heading: TrialLoop::heading(config),
    };
    let num_goals = task.goals().len();
    // Per-step scratch for the metrics.
    let mut positions: Vec<StepSample> = Vec::with_capacity(max_steps.min(30_000));
    let mut left_home: Option<usize> = None;
    let mut completed_at: Option<usize> = None;

    for k in 0..max_steps {
        let t = k as f64 * dt;
        let position = lp.device.position();
        let velocity = lp.device.velocity();
        let task_step = task.update(t, position);
        if let Some(goal) = task_step.entered {
            lp.trace.events.push(Event::Entered { t, goal });
        }
        if let Some(goal) = task_step.acquired {
            lp.trace.events.push(Event::Acquired { t, goal });
        }
        if left_home.is_none() && (position - scene.origin).norm() > scene.home_radius {
            left_home = Some(k);
        }
        if task.acquired() >= num_goals {
            completed_at = Some(k);
            break;
        }
        let applied = lp.step(k, position, velocity, task.acquired());
        if applied.contacts.started > 0 {
            lp.trace.events.push(Event::Contact { t: t + dt });
        }
        positions.push(StepSample {
            position,
            force: applied.assistance_force.norm(),
            resisting_power: (-applied.assistance_force.dot(velocity)).max(0.0),
            label: applied.label,
        });
    }

    let metrics = TrialMetrics {
        contacts: lp.device.contact_starts(),
        contact_steps: lp.device.steps_in_contact(),
        goal_entries: task.entries(),
        nonfinite_assistance_steps: lp.nonfinite,
        ..measure(
            scene,
            config,
            &positions,
            &lp.trace.events,
            (left_home, completed_at, num_goals - 1),
        )
    };
    TrialResult {
        trace: lp.trace,
        metrics,
        operator: lp.operator.stats(),
    }
}

/// What the metrics read of one servo step.
struct StepSample {
    /// The hand's position, m.
    position: Vec2,
    /// The assistance force's norm, N.
    force: f64,
    /// The power of the assistance against the hand's velocity, max(0,
    /// −F·v), W.
    resisting_power: f64,
    /// The operator's label.
    label: usize,
}

/// The metrics of the samples `positions` between leaving home and the stay that completed
/// the trial (`left_home`, `completed_at`: steps; `home`: the last goal's
/// index); the device's and the task's counts are zero here, for the caller
/// to fill in.
fn measure(
    scene: &Scene,
    config: &TrialConfig,
    positions: &[StepSample],
    events: &[Event],
    (left_home, completed_at, home): (Option<usize>, Option<usize>, usize),
) -> TrialMetrics {
    let dt = config.device.dt;
    let steps_run = positions.len();
    let end = match completed_at {
        // The stay that completed the trial began at the last entry home.
        Some(k) => events
            .iter()
            .rev()
            .find_map(|e| match *e {
                Event::Entered { t, goal } if goal == home => Some((t / dt).round() as usize),
                _ => None,
            })
            .unwrap_or(k),
        None => steps_run,
    };
    let start = left_home.unwrap_or(end).min(end);
    let mut error_sum = 0.0;
    let mut error_n = 0usize;
    let mut force_sq = 0.0;
    let mut force_peak: f64 = 0.0;
    let mut resisting_work = 0.0;
    let path = scene.nominal_path();
    for step in positions.get(start..end.min(steps_run)).unwrap_or(&[]) {
        let (p, f, label) = (step.position, step.force, step.label);
        force_sq += f * f;
        resisting_work += step.resisting_power * dt;
        force_peak = force_peak.max(f);
        let excluded = scene
            .obstacles
            .iter()
            .any(|o| (p - o.center).norm() <= config.exclusion_radius(scene, o));
        if label == FOLLOWING && !excluded {
            error_sum += crate::scene::distance_to_polyline(p, &path);
            error_n += 1;
        }
    }
    let interval = end.saturating_sub(start).max(1) as f64;
    TrialMetrics {
        completed: completed_at.is_some(),
        execution_time: end.saturating_sub(start) as f64 * dt,
        path_error: if error_n > 0 {
            error_sum / error_n as f64
        } else {
            0.0
        },
        peak_assistance_force: force_peak,
        rms_assistance_force: (force_sq / interval).sqrt(),
        resisting_work,
        contacts: 0,
        contact_steps: 0,
        goal_entries: 0,
        nonfinite_assistance_steps: 0,
        simulated_time: steps_run as f64 * dt,
    }
}
