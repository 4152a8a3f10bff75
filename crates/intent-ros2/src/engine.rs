//! The live loop without the network: poses in, forces out, in the order of
//! the simulator's servo loop, with the recogniser fed on the recognition
//! grid of the header stamps ([`crate::grid`]).
//!
//! Per good pose (stamp `s_j`, previous `s_(j−1)`):
//! 1. with a scene: goal acquisition at the pose's position, and the task's
//!    progress to the arbiter (`advance_pending`), as the trial does;
//! 2. every grid point in `(s_(j−1), s_j]`: the position interpolated
//!    between the two poses (the pose's own at its stamp), the velocity from
//!    the message (interpolated) or, for `PoseStamped`, the backward
//!    difference of the grid positions (zero at a segment's first point);
//!    the reference (scene: task progress with the goals acquired as of
//!    that point; no scene: the heading), the scene context, one recogniser
//!    push;
//! 3. the arbiter for the pose, on the latest decision (stopping before
//!    the first), with the pose's position and velocity and the stamp step;
//! 4. the safety layer ([`crate::safety`]).
//!
//! A pose whose stamp is more than [`LiveConfig::max_gap_s`] after the
//! previous good one starts a new segment: recogniser, arbiter, heading and
//! grid restart (task progress is kept), as `intent replay` restarts at a
//! gap, so a recorded session replays to the same decisions. A pose that
//! moved faster than [`LiveConfig::max_speed`] from the previous good one
//! (a jump) is ignored like a stale one; if the device really is elsewhere,
//! the poses keep jumping until the gap restarts the loop there. Nothing
//! here allocates after construction.

use std::sync::Arc;

use intent_core::assist::{Arbiter, EffectorState};
use intent_core::recognizer::{Recognizer, RecognizerModel, UnknownRule};
use intent_core::{Intent, Vec2, Vector};
use intent_sim::assisted::{AssistGeometry, SceneContext, advance_pending, apply_context};
use intent_sim::operator::STOPPING;
use intent_sim::scene::Scene;
use intent_sim::system::System;
use intent_sim::trial::{ProgressTracker, TaskProgress};

use crate::grid::{Grid, lerp};
use crate::heading::Heading;
use crate::input::PoseSample;
use crate::safety::{Safety, SafetyConfig};

/// Step length given to the arbiter for a segment's first pose, s (the
/// simulator's servo period).
pub const FIRST_STEP_S: f64 = 0.001;

/// Settings of the loop (the model gives the rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveConfig {
    /// Averaging time of the heading reference, s (`intent replay`'s default).
    pub heading_window_s: f64,
    /// Longest stamp step inside a segment, s (`intent replay --max-gap`).
    pub max_gap_s: f64,
    /// Fastest believable stylus speed, m/s: a faster step is a jump.
    pub max_speed: f64,
    /// Oldest stamp accepted, s behind the wall clock (`f64::INFINITY`:
    /// any age, for drivers whose clock is not this machine's).
    pub max_age_s: f64,
}

impl Default for LiveConfig {
    fn default() -> Self {
        Self {
            heading_window_s: 0.25,
            max_gap_s: 0.1,
            max_speed: 3.0,
            max_age_s: 0.05,
        }
    }
}

/// What happened to a pose.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Used in the running segment.
    Used,
    /// Used as the first pose of a new segment (the first pose, a gap or a jump).
    Restarted,
    /// Stamp not newer than the previous pose's: ignored, watchdog ramps.
    NotNewer,
    /// Stamp older than [`LiveConfig::max_age_s`]: ignored, watchdog ramps.
    TooOld,
    /// Moved faster than [`LiveConfig::max_speed`]: ignored, watchdog ramps.
    Jumped,
}

/// One recognition sample (a grid point).
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Grid time, ns on the header stamps.
    pub t_ns: i64,
    /// Position, m.
    pub position: Vec2,
    /// Velocity fed to the recogniser, m/s.
    pub velocity: Vec2,
    /// Reference direction fed to the recogniser.
    pub reference: Vec2,
    /// Decision after the sample.
    pub decision: Option<usize>,
    /// Posteriors of the latest scored window.
    pub posteriors: &'a [f64],
    /// Log-likelihoods of the latest scored window (−∞ allowed).
    pub log_likelihoods: &'a [f64],
    /// With a scene: goals acquired as of this point and the progress along the path.
    pub task: Option<(usize, f64)>,
    /// With the model's unknown rule: the rule and its statistic at the
    /// latest scoring (NaN before the first).
    pub unknown: Option<(UnknownRule, f64)>,
}

/// One arbiter step (a pose).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The pose's stamp, ns.
    pub t_ns: i64,
    /// Stamp step handed to the arbiter, s.
    pub dt: f64,
    /// Position, m (zero for velocity-only messages).
    pub position: Vec2,
    /// Velocity, m/s.
    pub velocity: Vec2,
    /// Goals acquired before the step (0 without a scene).
    pub goals_acquired: usize,
    /// The arbiter's force, N.
    pub arbiter_force: Vec2,
    /// The force published, N (after the safety layer).
    pub force: Vec2,
    /// The class the arbiter acted on.
    pub label: usize,
    /// The pose started a segment (the first pose, or the first after a
    /// gap): recogniser, arbiter and heading restarted before it.
    pub segment_start: bool,
}

/// Receives what the loop computes, in time order: the samples of a pose,
/// then its step.
pub trait Observer {
    /// A recognition sample.
    fn sample(&mut self, _sample: &Sample<'_>) {}
    /// An arbiter step.
    fn step(&mut self, _step: &Step) {}
}

/// An observer that keeps nothing.
pub struct Discard;
impl Observer for Discard {}

struct SceneTask {
    task: TaskProgress,
    tracker: ProgressTracker,
}

/// The running segment.
#[derive(Clone, Copy)]
struct Segment {
    grid: Grid,
    stamp_ns: i64,
    position: Option<[f64; 2]>,
    velocity: Option<[f64; 2]>,
    /// Position at the previous grid point (for the backward difference).
    grid_position: Option<Vec2>,
    /// Velocity at the latest grid point, m/s.
    grid_velocity: Vec2,
}

/// The deployed system run pose by pose (module docs).
pub struct LiveLoop<'v, 'm> {
    views: &'v RecognizerModel<'m>,
    recognizer: Recognizer,
    context: Option<Arc<dyn SceneContext>>,
    arbiter: Arbiter,
    geometry: AssistGeometry,
    scene: Option<SceneTask>,
    pending: Option<usize>,
    decided: Option<usize>,
    first_ns: Option<i64>,
    segment: Option<Segment>,
    heading: Heading,
    config: LiveConfig,
    rate_hz: f64,
    safety: Safety,
}

/// Why a loop cannot be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum EngineError {
    /// The model's arbiter settings or recogniser rate are rejected.
    #[error("the model's system is rejected: {0}")]
    Core(intent_core::Error),
}

impl<'v, 'm> LiveLoop<'v, 'm> {
    /// The loop of `system` (from [`System::from_model`] in `scene`),
    /// scoring with `views` (the same model's views).
    ///
    /// # Errors
    /// [`EngineError::Core`] when the arbiter settings are invalid.
    pub fn new(
        views: &'v RecognizerModel<'m>,
        system: System,
        scene: Option<&Scene>,
        config: LiveConfig,
    ) -> Result<Self, EngineError> {
        let rate_hz = system.recognizer.config().sample_rate_hz;
        let safety = Safety::new(SafetyConfig::of(&system.arbiter));
        Ok(Self {
            views,
            arbiter: Arbiter::new(system.arbiter).map_err(EngineError::Core)?,
            recognizer: system.recognizer,
            context: system.context,
            geometry: system.geometry,
            scene: scene.map(|s| SceneTask {
                task: TaskProgress::new(s),
                tracker: ProgressTracker::new(s),
            }),
            pending: None,
            decided: None,
            first_ns: None,
            segment: None,
            heading: Heading::new(config.heading_window_s, rate_hz),
            config,
            rate_hz,
            safety,
        })
    }

    /// The safety layer (watchdog ticks, the final zero).
    pub fn safety_mut(&mut self) -> &mut Safety {
        &mut self.safety
    }

    /// The recogniser's rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The decision in force (the latest), if any.
    pub fn decided(&self) -> Option<usize> {
        self.decided
    }

    /// Classifies a pose against the running segment.
    fn verdict(&self, pose: &PoseSample, now_ns: i64) -> Verdict {
        let age_s = now_ns.saturating_sub(pose.stamp_ns) as f64 * 1e-9;
        if age_s > self.config.max_age_s {
            return Verdict::TooOld;
        }
        let Some(seg) = &self.segment else {
            return Verdict::Restarted;
        };
        if pose.stamp_ns <= seg.stamp_ns {
            return Verdict::NotNewer;
        }
        let dt = (pose.stamp_ns - seg.stamp_ns) as f64 * 1e-9;
        let jumped = match (pose.position, seg.position) {
            (Some(p), Some(q)) => {
                let d = Vec2::new(p[0] - q[0], p[1] - q[1]).norm();
                d > self.config.max_speed * dt
            }
            _ => false,
        };
        if dt > self.config.max_gap_s {
            Verdict::Restarted
        } else if jumped {
            Verdict::Jumped
        } else {
            Verdict::Used
        }
    }

    /// One pose at wall time `now_ns` (ns since the epoch): its verdict
    /// and the force to publish (for an ignored pose, the watchdog's).
    pub fn on_pose(
        &mut self,
        pose: &PoseSample,
        now_ns: i64,
        observer: &mut impl Observer,
    ) -> (Verdict, Vec2) {
        let verdict = self.verdict(pose, now_ns);
        match verdict {
            Verdict::NotNewer | Verdict::TooOld | Verdict::Jumped => {
                self.safety.on_stale();
                let f = self.safety.on_idle(now_ns);
                return (verdict, f.unwrap_or_else(|| self.safety.published()));
            }
            Verdict::Restarted => self.restart(pose),
            Verdict::Used => {}
        }
        let first_ns = *self.first_ns.get_or_insert(pose.stamp_ns);
        let Some(mut seg) = self.segment else {
            return (verdict, self.safety.published());
        };
        let position = pose.position.map_or(Vec2::ZERO, |p| Vec2::new(p[0], p[1]));
        let before = self.scene.as_ref().map_or(0, |s| s.task.acquired());
        let after = self.task_progress(pose, first_ns, position);
        self.recognise(&mut seg, pose, before, after, observer);
        let dt = if seg.stamp_ns < pose.stamp_ns {
            (pose.stamp_ns - seg.stamp_ns) as f64 / 1e9
        } else {
            FIRST_STEP_S
        };
        let velocity = pose
            .velocity
            .map_or(seg.grid_velocity, |v| Vec2::new(v[0], v[1]));
        let label = self.decided.unwrap_or(STOPPING);
        let out = self.arbiter.update(
            Intent::from_index(label),
            &EffectorState { position, velocity },
            &self.geometry.pending_view(self.pending),
            dt,
        );
        let force = self.safety.on_pose(out.force, dt, now_ns);
        seg.stamp_ns = pose.stamp_ns;
        seg.position = pose.position;
        seg.velocity = pose.velocity;
        self.segment = Some(seg);
        observer.step(&Step {
            t_ns: pose.stamp_ns,
            dt,
            position,
            velocity,
            goals_acquired: after,
            arbiter_force: out.force,
            force,
            label,
            segment_start: verdict == Verdict::Restarted,
        });
        (verdict, force)
    }

    /// A new segment starting at `pose`.
    fn restart(&mut self, pose: &PoseSample) {
        if self.segment.is_some() {
            self.recognizer.reset();
            self.arbiter.reset();
            self.heading.reset();
            self.decided = None;
        }
        self.segment = Some(Segment {
            grid: Grid::new(pose.stamp_ns, self.rate_hz),
            stamp_ns: pose.stamp_ns,
            position: pose.position,
            velocity: pose.velocity,
            grid_position: None,
            grid_velocity: Vec2::ZERO,
        });
    }

    /// Goal acquisition at the pose and the pending goal to the arbiter;
    /// the goals acquired after it (0 without a scene).
    fn task_progress(&mut self, pose: &PoseSample, first_ns: i64, position: Vec2) -> usize {
        let Some(s) = self.scene.as_mut() else {
            return 0;
        };
        let t = pose.stamp_ns.saturating_sub(first_ns) as f64 / 1e9;
        s.task.update(t, position);
        let acquired = s.task.acquired();
        advance_pending(&mut self.pending, Some(acquired), &mut self.arbiter);
        acquired
    }

    /// The grid points up to the pose (module docs, step 2).
    fn recognise(
        &mut self,
        seg: &mut Segment,
        pose: &PoseSample,
        before: usize,
        after: usize,
        observer: &mut impl Observer,
    ) {
        let dt_grid = 1.0 / self.rate_hz;
        while let Some(point) = seg.grid.next_in(seg.stamp_ns, pose.stamp_ns) {
            let at = |new: Option<[f64; 2]>, old: Option<[f64; 2]>| match (new, old) {
                (Some(b), _) if point.at_pose => Some(b),
                (Some(b), Some(a)) => Some(lerp(a, b, point.weight)),
                (b, _) => b,
            };
            let p = at(pose.position, seg.position).map_or(Vec2::ZERO, |p| Vec2::new(p[0], p[1]));
            let v = match at(pose.velocity, seg.velocity) {
                Some(v) => Vec2::new(v[0], v[1]),
                None => seg
                    .grid_position
                    .map_or(Vec2::ZERO, |q| (p - q) * (1.0 / dt_grid)),
            };
            // −0.0 and +0.0 are the same speed; the recording writes one.
            let v = Vec2::new(v.x + 0.0, v.y + 0.0);
            seg.grid_position = Some(p);
            seg.grid_velocity = v;
            let acquired = if point.at_pose { after } else { before };
            let (reference, task) = match self.scene.as_mut() {
                Some(s) => {
                    let r = s.tracker.update(p, acquired);
                    (r, Some((acquired, s.tracker.progress())))
                }
                None => (self.heading.push(v), None),
            };
            if let Some(context) = &self.context {
                apply_context(&mut self.recognizer, context.as_ref(), p, Some(acquired));
            }
            // A rejected sample keeps the decision, as replay does.
            let decision = match self.recognizer.push(self.views, v, reference) {
                Ok(out) => out.decision,
                Err(_) => self.recognizer.decision(),
            };
            if decision.is_some() {
                self.decided = decision;
            }
            observer.sample(&Sample {
                t_ns: point.t_ns,
                position: p,
                velocity: v,
                reference,
                decision,
                posteriors: self.recognizer.posteriors(),
                log_likelihoods: self.recognizer.log_likelihoods(),
                task,
                unknown: self
                    .recognizer
                    .config()
                    .unknown
                    .map(|rule| (rule, self.recognizer.unknown_statistic())),
            });
        }
    }
}
