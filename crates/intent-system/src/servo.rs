//! The one servo loop: the deployed system ([`System`]) stepped in the order
//! of the simulator's 1 kHz trial, driven by the caller's time stamps.
//!
//! Per servo step (time `t`, position `p`, velocity `v`):
//! 1. with a scene: goal acquisition at `p` ([`TaskProgress`]) and the
//!    pending goal to the arbiter ([`advance_pending`]);
//! 2. when a recognition sample is due (the recogniser's own rate, by the
//!    stamps): the reference (scene: the task-progress tracker with the
//!    goals acquired; no scene: the heading), the scene context at `p`, one
//!    recogniser push; a decision replaces the one in force;
//! 3. the arbiter on the decision in force (stopping before the first),
//!    with `p`, `v` and the stamp step.
//!
//! [`ServoLoop::step`] does all three on the recognition grid "first step at
//! or after each sample time"; a front end whose recognition samples fall
//! between its steps (the live loop interpolates them onto the grid of the
//! pose stamps) calls the three parts, [`ServoLoop::task_update`],
//! [`ServoLoop::recognise`] and [`ServoLoop::arbitrate`], in that order.
//! The loop never reads a clock: time is passed in, so a replay is bit for
//! bit, and nothing allocates after [`ServoLoop::new`].

use std::sync::Arc;

use intent_core::assist::{Arbiter, ArbiterOutput, EffectorState};
use intent_core::recognizer::{Output, Recognizer, RecognizerModel};
use intent_core::{Intent, Vec2, Vector};

use crate::assist::{advance_pending, apply_context, AssistGeometry, SceneContext};
use crate::classes::STOPPING;
use crate::goal_assist::CandidateAssist;
use crate::heading::{heading_samples, Heading, DEFAULT_HEADING_WINDOW_S};
use crate::scene::Scene;
use crate::system::System;
use crate::task::{ProgressTracker, TaskProgress};

/// Nanoseconds per millisecond: the simulator's servo period, and the unit
/// of the whole part of the time conversion ([`seconds_since_start`]).
const NS_PER_MS: i64 = 1_000_000;

/// Step length of the first step after construction or reset, ns (the
/// simulator's servo period).
pub const FIRST_STEP_NS: i64 = NS_PER_MS;

/// Positions kept for the velocity estimate: 64 ms at 1 kHz, more than the
/// 10 ms recognition period the estimate spans (at servo rates above
/// 6.4 kHz the span shrinks to the ring).
const POSITION_RING: usize = 64;

/// Time since the first step, s, from `rel_ns` ≥ 0 ns: whole milliseconds
/// times 0.001 plus the remainder times 1e-9. A 1 kHz clock thus gives
/// k·0.001 s at step k, the simulator's clock bit for bit (so the dwell
/// rule acquires a goal at the same step); any other stamp is within an
/// ulp or two of the exact time.
pub fn seconds_since_start(rel_ns: i64) -> f64 {
    (rel_ns / NS_PER_MS) as f64 * 0.001 + (rel_ns % NS_PER_MS) as f64 * 1e-9
}

/// Step length, s, of a number of nanoseconds (correctly rounded: 1 000 000
/// ns gives exactly the simulator's 0.001 s).
pub fn seconds(ns: i64) -> f64 {
    ns as f64 / 1e9
}

/// One servo sample from the device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoSample {
    /// Time stamp, ns on the caller's clock (strictly increasing).
    pub time_ns: i64,
    /// End-effector position, m, in the scene's plane.
    pub position: Vec2,
    /// Measured velocity, m/s; `None`: estimated from the positions over
    /// one recognition period.
    pub velocity: Option<Vec2>,
}

/// Why [`ServoLoop::step`] rejected a sample; the loop's state is as it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServoError {
    /// A position or velocity is NaN or infinite.
    NonFinite,
    /// The stamp is not after the previous one, or the time since the first
    /// stamp overflows the nanosecond clock.
    Time,
}

/// What one accepted step produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoStep {
    /// Seconds since the first stamp.
    pub t: f64,
    /// Stamp step handed to the arbiter, s.
    pub dt: f64,
    /// The velocity the arbiter (and the recogniser, when due) saw, m/s.
    pub velocity: Vec2,
    /// The arbiter's force, N (zero on a fault).
    pub force: Vec2,
    /// The class the arbiter acted on (the recogniser's unknown index when
    /// the decision in force is unknown).
    pub label: usize,
    /// A recognition sample was taken at this step.
    pub recognised: bool,
    /// The arbiter reported a fault (its force is zero).
    pub fault: bool,
}

/// A recognition sample ([`ServoLoop::recognise`]): what the recogniser
/// was given and what it said.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recognition {
    /// The reference direction fed with the velocity (unit or zero).
    pub reference: Vec2,
    /// The decision after the sample, if any.
    pub decision: Option<usize>,
    /// The core refused the sample (non-finite velocity) and kept its state.
    pub rejected: bool,
}

/// The caller's clock as the loop reads it.
#[derive(Clone, Copy)]
struct Clock {
    /// Time stamp of the first step since construction or reset, ns.
    first_ns: i64,
    /// Time stamp of the previous step, ns.
    last_ns: i64,
    /// When the next recognition sample falls due, ns since `first_ns`.
    next_sample_ns: i64,
}

/// The task state of a scene: goal acquisition and the progress tracker of
/// the recogniser's reference.
#[derive(Clone)]
struct SceneTask {
    task: TaskProgress,
    tracker: ProgressTracker,
}

/// The deployed system's servo loop (module docs).
#[derive(Clone)]
pub struct ServoLoop {
    recognizer: Recognizer,
    context: Option<Arc<dyn SceneContext>>,
    arbiter: Arbiter,
    geometry: AssistGeometry,
    scene: Option<SceneTask>,
    /// The goal the arbiter and the context act for (`None` without a
    /// scene, or before the first step).
    pending: Option<usize>,
    /// The latest decision of the recogniser, as the trial hands it on.
    decided: Option<usize>,
    clock: Option<Clock>,
    /// Recognition period, ns (1 / the model's sample rate).
    sample_period_ns: i64,
    positions: PositionRing,
    heading: Heading<Vec2>,
    /// Assistance toward the inferred goal, in a scene of candidate goals.
    candidates: Option<CandidateAssist>,
}

impl ServoLoop {
    /// The loop of `system` (built by [`System::from_model`] in `scene`,
    /// the same scene here), with the heading reference over
    /// [`DEFAULT_HEADING_WINDOW_S`] when there is no scene.
    ///
    /// # Errors
    /// The arbiter's settings errors and a recognition rate whose period
    /// does not fit the nanosecond clock (1 ns to 292 years).
    pub fn new(system: System, scene: Option<&Scene>) -> Result<Self, intent_core::Error> {
        Self::with_heading_window(system, scene, DEFAULT_HEADING_WINDOW_S)
    }

    /// As [`ServoLoop::new`], with the heading reference averaging over
    /// `heading_window_s` seconds.
    ///
    /// # Errors
    /// As [`ServoLoop::new`].
    pub fn with_heading_window(
        system: System,
        scene: Option<&Scene>,
        heading_window_s: f64,
    ) -> Result<Self, intent_core::Error> {
        let rate = system.recognizer.config().sample_rate_hz;
        let period = (1e9 / rate).round();
        // A validated rate is finite and > 0; a rate above 1 GHz or below
        // 1e-9 Hz would not fit the nanosecond clock.
        if !(period >= 1.0 && period < i64::MAX as f64) {
            return Err(intent_core::Error::OutOfRange {
                what: "sample_rate_hz (the recognition period must be 1 ns to 292 years)",
            });
        }
        Ok(Self {
            recognizer: system.recognizer,
            context: system.context,
            arbiter: Arbiter::new(system.arbiter)?,
            geometry: system.geometry,
            scene: scene.map(|s| SceneTask {
                task: TaskProgress::new(s),
                tracker: ProgressTracker::new(s),
            }),
            pending: None,
            decided: None,
            clock: None,
            sample_period_ns: period as i64,
            positions: PositionRing::new(),
            heading: Heading::new(heading_samples(heading_window_s, rate)),
            candidates: scene.and_then(|s| CandidateAssist::for_scene(s, system.goals)),
        })
    }

    /// Back to the state after construction (no allocation).
    pub fn reset(&mut self) {
        self.restart();
        if let Some(s) = self.scene.as_mut() {
            s.task.reset();
            s.tracker.reset();
        }
        self.pending = None;
        self.clock = None;
        self.positions.clear();
        if let Some(c) = self.candidates.as_mut() {
            c.reset();
        }
    }

    /// A new stream segment (after a gap): recogniser, arbiter, heading and
    /// the decision in force restart; the task's progress is kept.
    pub fn restart(&mut self) {
        self.recognizer.reset();
        self.arbiter.reset();
        self.heading.reset();
        self.decided = None;
    }

    /// One servo step (module docs); `views` are the model's
    /// ([`crate::model::IntentModel::with_views`]).
    ///
    /// # Errors
    /// [`ServoError`]: the sample is rejected and the state is as it was.
    pub fn step(
        &mut self,
        views: &RecognizerModel<'_>,
        sample: &ServoSample,
    ) -> Result<ServoStep, ServoError> {
        let position = sample.position;
        if !position.is_finite() || !sample.velocity.is_none_or(|v| v.is_finite()) {
            return Err(ServoError::NonFinite);
        }
        let now = sample.time_ns;
        let clock = match self.clock {
            None => Clock {
                first_ns: now,
                last_ns: now,
                next_sample_ns: 0,
            },
            Some(c) if now <= c.last_ns => return Err(ServoError::Time),
            Some(c) => c,
        };
        let rel = now.checked_sub(clock.first_ns).ok_or(ServoError::Time)?;
        let dt_ns = match self.clock {
            None => FIRST_STEP_NS,
            Some(c) => now.checked_sub(c.last_ns).ok_or(ServoError::Time)?,
        };
        let velocity = sample.velocity.unwrap_or_else(|| {
            self.positions
                .velocity(now, position, self.sample_period_ns)
        });
        if !velocity.is_finite() {
            return Err(ServoError::NonFinite);
        }
        let due = rel >= clock.next_sample_ns;
        let next_sample_ns = if due {
            // The next multiple of the period after `rel`: samples missed
            // by a late call are not made up.
            ((rel - clock.next_sample_ns) / self.sample_period_ns)
                .checked_add(1)
                .and_then(|periods| periods.checked_mul(self.sample_period_ns))
                .and_then(|d| clock.next_sample_ns.checked_add(d))
                .ok_or(ServoError::Time)?
        } else {
            clock.next_sample_ns
        };

        // Accepted: from here on the state changes.
        self.clock = Some(Clock {
            first_ns: clock.first_ns,
            last_ns: now,
            next_sample_ns,
        });
        self.positions.push(now, position);
        let t = seconds_since_start(rel);
        let dt = seconds(dt_ns);
        let acquired = self.task_update(t, position);
        if due {
            self.recognise(views, position, velocity, acquired);
        }
        let out = self.arbitrate(position, velocity, dt);
        Ok(ServoStep {
            t,
            dt,
            velocity,
            force: out.force,
            label: self.label(),
            recognised: due,
            fault: out.flags.fault.is_some(),
        })
    }

    /// Step 1: goal acquisition at `position` (m) at `t` (s since the first
    /// stamp, in order) and the pending goal to the arbiter; the goals
    /// acquired after it (0 without a scene).
    pub fn task_update(&mut self, t: f64, position: Vec2) -> usize {
        let Some(s) = self.scene.as_mut() else {
            return 0;
        };
        s.task.update(t, position);
        let acquired = s.task.acquired();
        advance_pending(&mut self.pending, Some(acquired), &mut self.arbiter);
        acquired
    }

    /// Step 2: one recognition sample at `position` (m) with `velocity`
    /// (m/s), the reference for `acquired` goals acquired (ignored without
    /// a scene: the heading), the scene context for that pending goal. A
    /// rejected sample (the core refuses it) keeps the decision.
    pub fn recognise(
        &mut self,
        views: &RecognizerModel<'_>,
        position: Vec2,
        velocity: Vec2,
        acquired: usize,
    ) -> Recognition {
        self.observe_goals(position, velocity);
        if let Some(c) = self.candidates.as_ref() {
            let reference = c.reference(position, self.pending);
            let pending = c.context_pending(self.pending);
            return self.push(views, Some(position), velocity, reference, pending);
        }
        let reference = match self.scene.as_mut() {
            Some(s) => s.tracker.update(position, acquired),
            None => self.heading.push(velocity),
        };
        let pending = self.scene.as_ref().map(|_| acquired);
        self.recognise_with(views, Some(position), velocity, reference, pending)
    }

    /// Step 2 with the reference and the pending goal given by the caller
    /// (a replay takes them from the recording): in a scene of candidate
    /// goals the goal posterior moves with `position`; the scene context
    /// at `position` (m; none without one) for goal `pending`, then one
    /// recogniser push of `velocity` (m/s) against `reference` (unit or
    /// zero). A decision replaces the one in force.
    pub fn recognise_with(
        &mut self,
        views: &RecognizerModel<'_>,
        position: Option<Vec2>,
        velocity: Vec2,
        reference: Vec2,
        pending: Option<usize>,
    ) -> Recognition {
        if let Some(p) = position {
            self.observe_goals(p, velocity);
        }
        self.push(views, position, velocity, reference, pending)
    }

    /// The goal posterior's sample at `position` (m) with `velocity` (m/s),
    /// in a scene of candidate goals; a jump of the weights to another
    /// goal restarts the arbiter's blend.
    fn observe_goals(&mut self, position: Vec2, velocity: Vec2) {
        if let Some(c) = self.candidates.as_mut() {
            if c.observe(position, velocity, self.pending) {
                self.arbiter.restart_blend();
            }
        }
    }

    /// The context and the recogniser push of [`ServoLoop::recognise_with`].
    fn push(
        &mut self,
        views: &RecognizerModel<'_>,
        position: Option<Vec2>,
        velocity: Vec2,
        reference: Vec2,
        pending: Option<usize>,
    ) -> Recognition {
        let context = self.context.as_deref();
        let (decision, rejected) = match recognise_sample(
            &mut self.recognizer,
            context,
            views,
            position,
            pending,
            velocity,
            reference,
        ) {
            Ok(out) => (out.decision, false),
            Err(_) => (self.recognizer.decision(), true),
        };
        if decision.is_some() {
            self.decided = decision;
        }
        Recognition {
            reference,
            decision,
            rejected,
        }
    }

    /// Step 1 for a front end that runs the task itself (the simulator's
    /// trial, a replay of a recorded task): `acquired` goals are done, so
    /// goal `acquired` is pending for the arbiter ([`advance_pending`]);
    /// `None`: the task's progress is unknown (no goal is pending).
    pub fn set_goals_acquired(&mut self, acquired: Option<usize>) {
        advance_pending(&mut self.pending, acquired, &mut self.arbiter);
    }

    /// Step 3: the arbiter on the decision in force, at `position` (m) with
    /// `velocity` (m/s), over `dt` s, in the pending goal's view.
    pub fn arbitrate(&mut self, position: Vec2, velocity: Vec2, dt: f64) -> ArbiterOutput {
        self.arbitrate_on(self.label(), position, velocity, dt)
    }

    /// Step 3 on class `label` instead of the decision in force (the
    /// simulator's oracle condition hands the true label).
    pub fn arbitrate_on(
        &mut self,
        label: usize,
        position: Vec2,
        velocity: Vec2,
        dt: f64,
    ) -> ArbiterOutput {
        let intent = Intent::from_index(label);
        let state = EffectorState { position, velocity };
        match &self.candidates {
            Some(c) => c.arbitrate(&mut self.arbiter, intent, &state, self.pending, dt),
            None => self.arbiter.update(
                intent,
                &state,
                &self.geometry.pending_view(self.pending),
                dt,
            ),
        }
    }

    /// The class the arbiter acts on: the latest decision, stopping before
    /// the first (the simulator's initial label).
    pub fn label(&self) -> usize {
        self.decided.unwrap_or(STOPPING)
    }

    /// The latest decision, if any.
    pub fn decided(&self) -> Option<usize> {
        self.decided
    }

    /// The goal the arbiter and the context act for (`None` without a
    /// scene, or before the first step).
    pub fn pending(&self) -> Option<usize> {
        self.pending
    }

    /// With a scene: goals acquired so far and the progress along the path
    /// (segment + s).
    pub fn task(&self) -> Option<(usize, f64)> {
        self.scene
            .as_ref()
            .map(|s| (s.task.acquired(), s.tracker.progress()))
    }

    /// The recogniser's state (decision, posteriors, log-likelihoods,
    /// unknown statistic).
    pub fn recognizer(&self) -> &Recognizer {
        &self.recognizer
    }

    /// In a scene of candidate goals: P(goal | motion so far) per target
    /// and the weight of each target's laws in the force (`None` in a
    /// fixed-order scene or without one).
    pub fn goals(&self) -> Option<(&[f64], &[f64])> {
        self.candidates
            .as_ref()
            .map(|c| (c.posterior(), c.weights()))
    }

    /// Recognition period, ns.
    pub fn sample_period_ns(&self) -> i64 {
        self.sample_period_ns
    }
}

/// One recognition sample in the deployed order, for every front end that
/// recognises without the arbiter (scoring, the experiment's online
/// evaluation, Python's recogniser) and for [`ServoLoop`]: the scene
/// `context` at `position` (m) for goal `pending` when both a context and a
/// position are given, then the push of `velocity` (m/s) against
/// `reference` (unit or zero).
///
/// # Errors
/// The core's refusal of the sample (a non-finite input; the recogniser's
/// state is kept): [`ServoLoop`] and a replay keep the decision in force.
pub fn recognise_sample(
    recognizer: &mut Recognizer,
    context: Option<&dyn SceneContext>,
    views: &RecognizerModel<'_>,
    position: Option<Vec2>,
    pending: Option<usize>,
    velocity: Vec2,
    reference: Vec2,
) -> Result<Output, intent_core::Error> {
    if let (Some(context), Some(position)) = (context, position) {
        apply_context(recognizer, context, position, pending);
    }
    recognizer.push(views, velocity, reference)
}

/// Position samples for the velocity estimate (module docs).
#[derive(Clone)]
struct PositionRing {
    times: [i64; POSITION_RING],
    positions: [Vec2; POSITION_RING],
    /// Slot of the newest entry.
    newest: usize,
    len: usize,
}

impl PositionRing {
    const fn new() -> Self {
        Self {
            times: [0; POSITION_RING],
            positions: [Vec2::ZERO; POSITION_RING],
            newest: 0,
            len: 0,
        }
    }

    fn clear(&mut self) {
        self.len = 0;
    }

    fn push(&mut self, t_ns: i64, p: Vec2) {
        self.newest = (self.newest + 1) % POSITION_RING;
        if let (Some(t), Some(slot)) = (
            self.times.get_mut(self.newest),
            self.positions.get_mut(self.newest),
        ) {
            *t = t_ns;
            *slot = p;
        }
        self.len = (self.len + 1).min(POSITION_RING);
    }

    /// The velocity (m/s) at `t_ns` and position `p`: the position change
    /// since the newest kept sample at least `span_ns` older, over the time
    /// between them (the oldest kept sample when none is that old); zero
    /// before any sample.
    fn velocity(&self, t_ns: i64, p: Vec2, span_ns: i64) -> Vec2 {
        let mut chosen = None;
        for back in 0..self.len {
            let slot = (self.newest + POSITION_RING - back) % POSITION_RING;
            let (Some(&t), Some(&q)) = (self.times.get(slot), self.positions.get(slot)) else {
                break;
            };
            chosen = Some((t, q));
            if t_ns.saturating_sub(t) >= span_ns {
                break;
            }
        }
        match chosen {
            Some((t, q)) if t < t_ns => (p - q) * (1.0 / seconds(t_ns.saturating_sub(t))),
            _ => Vec2::ZERO,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_1khz_clock_gives_the_simulators_times() {
        let dt = 0.001;
        for k in 0..120_000i64 {
            assert_eq!(
                seconds_since_start(k * NS_PER_MS).to_bits(),
                (k as f64 * dt).to_bits(),
                "step {k}"
            );
        }
        assert_eq!(seconds(NS_PER_MS).to_bits(), dt.to_bits());
    }

    #[test]
    fn other_stamps_are_within_two_ulps_of_the_exact_time() {
        for rel in [1i64, 999_999, 1_000_001, 123_456_789, 86_400_000_000_123] {
            let exact = rel as f64 / 1e9;
            let got = seconds_since_start(rel);
            let ulps = (got.to_bits() as i64 - exact.to_bits() as i64).abs();
            assert!(ulps <= 2, "{rel} ns: {got} vs {exact} ({ulps} ulps)");
        }
    }

    #[test]
    fn the_velocity_estimate_spans_one_recognition_period() {
        let mut ring = PositionRing::new();
        assert_eq!(ring.velocity(0, Vec2::new(1.0, 0.0), 10), Vec2::ZERO);
        // x = 0.002·t (t in ns): 2e6 m/s whatever the span.
        for t in 0..30i64 {
            ring.push(t, Vec2::new(0.002 * t as f64, 0.0));
        }
        let v = ring.velocity(30, Vec2::new(0.06, 0.0), 10);
        assert!((v.x - 2e6).abs() < 1e-3, "{v:?}");
        // A different position now: the span reaches back exactly one
        // period (to t = 20), not to the oldest sample.
        let v = ring.velocity(30, Vec2::new(0.05, 0.0), 10);
        assert!((v.x - (0.05 - 0.04) * 1e8).abs() < 1e-3, "{v:?}");
    }
}
