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
//! 4. the safety layer ([`intent_system::safety`]), on this host's
//!    monotonic clock.
//!
//! A pose whose stamp is more than [`LiveConfig::max_gap_s`] after the
//! previous good one starts a new segment: recogniser, arbiter, heading and
//! grid restart (task progress is kept), as `intent replay` restarts at a
//! gap, so a recorded session replays to the same decisions. A pose that
//! moved faster than [`LiveConfig::max_speed`] from the previous good one
//! (a jump) is ignored like a stale one; if the device really is elsewhere,
//! the poses keep jumping until the gap restarts the loop there. Nothing
//! here allocates after construction.

use intent_core::recognizer::{RecognizerModel, UnknownRule};
use intent_core::{Vec2, Vector};
use intent_system::heading::DEFAULT_HEADING_WINDOW_S;
use intent_system::rating::{DEFAULT_DEVICE, DeviceRating};
use intent_system::scene::Scene;
use intent_system::servo::{FIRST_STEP_NS, ServoLoop, seconds};
use intent_system::system::System;

use intent_system::safety::{Safety, SafetyConfig};

use crate::clock::{StampCheck, StampClock};
use crate::grid::{Grid, lerp};
use crate::input::PoseSample;

/// Step length given to the arbiter for a segment's first pose, s (the
/// simulator's servo period, as the servo loop's first step).
pub const FIRST_STEP_S: f64 = FIRST_STEP_NS as f64 * 1e-9;

/// Settings of the loop (the model gives the rest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveConfig {
    /// Averaging time of the heading reference, s (`intent replay`'s default).
    pub heading_window_s: f64,
    /// Longest stamp step inside a segment, s (`intent replay --max-gap`).
    pub max_gap_s: f64,
    /// Fastest believable stylus speed, m/s: a faster step is a jump.
    pub max_speed: f64,
    /// Oldest stamp accepted, s behind the freshest stamp-to-receive
    /// offset of the session ([`crate::clock`]; `f64::INFINITY`: any age).
    pub max_age_s: f64,
    /// Furthest a stamp may run ahead of that offset, s: a pose stamped
    /// further in the future is refused ([`Verdict::Ahead`]).
    pub max_lead_s: f64,
    /// The operator's force cap, N: lowers the model's limit, never raises
    /// it (`None`: the model's limit).
    pub max_force: Option<f64>,
    /// The device's force rating (`None`: no device clamp); the Touch's by
    /// default ([`DEFAULT_DEVICE`]).
    pub device: Option<DeviceRating>,
}

impl Default for LiveConfig {
    fn default() -> Self {
        Self {
            heading_window_s: DEFAULT_HEADING_WINDOW_S,
            max_gap_s: 0.1,
            max_speed: 3.0,
            max_age_s: 0.05,
            max_lead_s: 0.05,
            max_force: None,
            device: DEFAULT_DEVICE,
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
    /// Stamp further ahead than [`LiveConfig::max_lead_s`]: ignored,
    /// watchdog ramps.
    Ahead,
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
    /// In a scene of candidate goals: P(goal | motion so far) per target
    /// (empty otherwise).
    pub goal_posterior: &'a [f64],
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
    servo: ServoLoop,
    first_ns: Option<i64>,
    segment: Option<Segment>,
    config: LiveConfig,
    rate_hz: f64,
    safety: Safety,
    clock: StampClock,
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
        let safety = Safety::new(
            SafetyConfig::of(&system.arbiter)
                .capped(config.max_force)
                .rated(config.device),
        );
        Ok(Self {
            views,
            servo: ServoLoop::with_heading_window(system, scene, config.heading_window_s)
                .map_err(EngineError::Core)?,
            first_ns: None,
            segment: None,
            config,
            rate_hz,
            safety,
            clock: StampClock::new(),
        })
    }

    /// The enable (deadman) input: `false` (released) zeroes the force at
    /// once and keeps it zero; `true` lets it ramp back in
    /// ([`Safety::set_enabled`]). The recogniser runs on either way.
    pub fn set_enabled(&mut self, enabled: bool) {
        if enabled != self.safety.enabled() {
            self.safety.set_enabled(enabled);
        }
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
        self.servo.decided()
    }

    /// Classifies a pose received at `now_ns` (monotonic) against the
    /// stamp clock and the running segment.
    fn verdict(&mut self, pose: &PoseSample, now_ns: i64) -> Verdict {
        let check = self.clock.check(
            pose.stamp_ns,
            now_ns,
            self.config.max_age_s,
            self.config.max_lead_s,
        );
        match check {
            StampCheck::Old => return Verdict::TooOld,
            StampCheck::Ahead => return Verdict::Ahead,
            StampCheck::Fresh => {}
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

    /// One pose received at `now_ns` (ns on this host's monotonic clock,
    /// any epoch): its verdict and the force to publish (for an ignored
    /// pose, the safety layer's hold or ramp).
    pub fn on_pose(
        &mut self,
        pose: &PoseSample,
        now_ns: i64,
        observer: &mut impl Observer,
    ) -> (Verdict, Vec2) {
        let verdict = self.verdict(pose, now_ns);
        match verdict {
            Verdict::NotNewer | Verdict::TooOld | Verdict::Ahead | Verdict::Jumped => {
                return (verdict, self.safety.on_missed(now_ns));
            }
            Verdict::Restarted => self.restart(pose),
            Verdict::Used => {}
        }
        let first_ns = *self.first_ns.get_or_insert(pose.stamp_ns);
        let Some(mut seg) = self.segment else {
            return (verdict, self.safety.published());
        };
        let position = pose.position.map_or(Vec2::ZERO, |p| Vec2::new(p[0], p[1]));
        let before = self.servo.task().map_or(0, |(acquired, _)| acquired);
        let t = seconds(pose.stamp_ns.saturating_sub(first_ns));
        let after = self.servo.task_update(t, position);
        self.recognise(&mut seg, pose, before, after, observer);
        let dt = if seg.stamp_ns < pose.stamp_ns {
            seconds(pose.stamp_ns - seg.stamp_ns)
        } else {
            FIRST_STEP_S
        };
        let velocity = pose
            .velocity
            .map_or(seg.grid_velocity, |v| Vec2::new(v[0], v[1]));
        let label = self.servo.label();
        let out = self.servo.arbitrate(position, velocity, dt);
        let force = self.safety.on_good(out.force, dt, now_ns);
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
            self.servo.restart();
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
            let recognition = self.servo.recognise(self.views, p, v, acquired);
            let (reference, decision) = (recognition.reference, recognition.decision);
            let task = self.servo.task().map(|(_, progress)| (acquired, progress));
            let recognizer = self.servo.recognizer();
            observer.sample(&Sample {
                t_ns: point.t_ns,
                position: p,
                velocity: v,
                reference,
                decision,
                posteriors: recognizer.posteriors(),
                log_likelihoods: recognizer.log_likelihoods(),
                task,
                unknown: recognizer
                    .config()
                    .unknown
                    .map(|rule| (rule, recognizer.unknown_statistic())),
                goal_posterior: self.servo.goals().map_or(&[], |(posterior, _)| posterior),
            });
        }
    }
}
