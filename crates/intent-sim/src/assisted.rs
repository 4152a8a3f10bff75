//! Intent-aware assistance for the trial loop: the core's online recogniser
//! decides the intent at 100 Hz, the core's arbiter turns it into a force at
//! 1 kHz (paper §4).

use intent_core::assist::{Arbiter, ArbiterConfig, EffectorState};
use intent_core::recognizer::{Recognizer, RecognizerModel};
use intent_core::{Intent, Vec2, Vector};

pub use intent_system::assist::{
    advance_pending, apply_context, AssistGeometry, FieldGate, SceneContext,
};

use intent_system::servo::ServoLoop;

use crate::scene::Scene;
use crate::system::System;
use crate::trial::Assistance;

/// What the recogniser said at one 100 Hz sample.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RecognitionSample {
    /// Time, s.
    pub t: f64,
    /// Decision after this sample (class index), if any.
    pub decision: Option<usize>,
    /// Class posteriors of the latest scored window.
    pub posteriors: Vec<f64>,
    /// Class log-likelihoods of the latest scored window (−∞ allowed).
    pub log_likelihoods: Vec<f64>,
    /// The recogniser rejected the sample (non-finite velocity) and kept its state.
    pub rejected: bool,
}

/// The arbiter alone as a trial [`Assistance`]: it never decides, so it
/// acts on the label the trial hands it (the oracle condition, with
/// [`crate::trial::TrialConfig::oracle_labels`]); [`IntentAssistance`]
/// puts a recogniser in front of it.
///
/// Once the trial reports the task's progress
/// ([`Assistance::task_progress`]), the arbiter sees only the pending goal
/// as a target, and the fixture only the path segment into it
/// ([`AssistGeometry::pending_view`]).
pub struct ArbiterAssistance {
    arbiter: Arbiter,
    geometry: AssistGeometry,
    /// The goal the task waits for, once the trial has said.
    pending: Option<usize>,
    /// Arbiter ticks that reported a fault (zero force was applied).
    pub faults: usize,
}

impl ArbiterAssistance {
    /// The arbiter of `config` over `scene`'s geometry.
    ///
    /// # Errors
    /// The arbiter's settings errors.
    pub fn new(config: ArbiterConfig, scene: &Scene) -> Result<Self, intent_core::Error> {
        Self::over(config, AssistGeometry::of(scene))
    }

    fn over(config: ArbiterConfig, geometry: AssistGeometry) -> Result<Self, intent_core::Error> {
        Ok(Self {
            arbiter: Arbiter::new(config)?,
            geometry,
            pending: None,
            faults: 0,
        })
    }

    /// The goal the task waits for (`None` until the trial has said).
    pub fn pending(&self) -> Option<usize> {
        self.pending
    }
}

impl Assistance for ArbiterAssistance {
    fn reset(&mut self) {
        self.arbiter.reset();
        self.faults = 0;
        self.pending = None;
    }

    fn task_progress(&mut self, goals_acquired: usize) {
        advance_pending(&mut self.pending, Some(goals_acquired), &mut self.arbiter);
    }

    fn observe(&mut self, _: f64, _: Vec2, _: Vec2, _: Vec2) -> Option<usize> {
        None
    }

    fn force(&mut self, _t: f64, position: Vec2, velocity: Vec2, label: usize, dt: f64) -> Vec2 {
        let state = EffectorState { position, velocity };
        let out = self.arbiter.update(
            Intent::from_index(label),
            &state,
            &self.geometry.pending_view(self.pending),
            dt,
        );
        if out.flags.fault.is_some() {
            self.faults += 1;
        }
        out.force
    }
}

/// The deployed system ([`System`]) as a trial [`Assistance`]: the one
/// servo loop ([`ServoLoop`]) on the trial's task, its recogniser deciding
/// at 100 Hz with its scene context at the hand's position, and its arbiter
/// turning the decision into a force at 1 kHz.
pub struct IntentAssistance<'r, 'm> {
    model: &'r RecognizerModel<'m>,
    servo: ServoLoop,
    /// Goals of the task the trial reports done.
    acquired: usize,
    /// Arbiter ticks that reported a fault (zero force was applied).
    faults: usize,
    /// Every recognition sample since the last reset.
    pub log: Vec<RecognitionSample>,
}

impl<'r, 'm> IntentAssistance<'r, 'm> {
    /// The assistance of `system` in `scene` (the scene `system` was built
    /// in), whose recogniser scores with `model` (the views of the same
    /// model file).
    ///
    /// # Errors
    /// The arbiter's settings errors.
    pub fn new(
        model: &'r RecognizerModel<'m>,
        system: System,
        scene: &Scene,
    ) -> Result<Self, intent_core::Error> {
        Ok(Self {
            model,
            servo: ServoLoop::new(system, Some(scene))?,
            acquired: 0,
            faults: 0,
            log: Vec::new(),
        })
    }

    /// The recogniser's state.
    pub fn recognizer(&self) -> &Recognizer {
        self.servo.recognizer()
    }

    /// Arbiter ticks that reported a fault (zero force was applied).
    pub fn faults(&self) -> usize {
        self.faults
    }

    /// In a scene of candidate goals, the weight of each target's laws in
    /// the force now ([`ServoLoop::goals`]).
    pub fn goal_weights(&self) -> Option<&[f64]> {
        self.servo.goals().map(|(_, weights)| weights)
    }
}

impl Assistance for IntentAssistance<'_, '_> {
    fn reset(&mut self) {
        self.servo.reset();
        self.acquired = 0;
        self.faults = 0;
        self.log.clear();
    }

    fn task_progress(&mut self, goals_acquired: usize) {
        self.acquired = goals_acquired;
        self.servo.set_goals_acquired(Some(goals_acquired));
    }

    fn observe(
        &mut self,
        t: f64,
        position: Vec2,
        velocity: Vec2,
        reference: Vec2,
    ) -> Option<usize> {
        // In a fixed-order scene the trial's reference is the loop's own
        // (the same tracker over the same path, positions and goals): hand
        // it over rather than compute it twice. Among candidate goals the
        // trial's points at the goal the operator chose, which the system
        // does not know: the loop infers its own.
        let r = if self.servo.goals().is_some() {
            self.servo
                .recognise(self.model, position, velocity, self.acquired)
        } else {
            let pending = Some(self.acquired);
            self.servo
                .recognise_with(self.model, Some(position), velocity, reference, pending)
        };
        let recognizer = self.servo.recognizer();
        self.log.push(RecognitionSample {
            t,
            decision: r.decision,
            posteriors: recognizer.posteriors().to_vec(),
            log_likelihoods: recognizer.log_likelihoods().to_vec(),
            rejected: r.rejected,
        });
        r.decision
    }

    fn force(&mut self, _t: f64, position: Vec2, velocity: Vec2, label: usize, dt: f64) -> Vec2 {
        let out = self.servo.arbitrate_on(label, position, velocity, dt);
        if out.flags.fault.is_some() {
            self.faults += 1;
        }
        out.force
    }
}

/// An assistance that lets `A` observe (so its recogniser runs and logs) but
/// never pushes: the trial is the unassisted one, with recognition recorded.
pub struct ObserveOnly<A>(pub A);

impl<A: Assistance> Assistance for ObserveOnly<A> {
    fn reset(&mut self) {
        self.0.reset();
    }

    fn task_progress(&mut self, goals_acquired: usize) {
        self.0.task_progress(goals_acquired);
    }

    fn observe(
        &mut self,
        t: f64,
        position: Vec2,
        velocity: Vec2,
        reference: Vec2,
    ) -> Option<usize> {
        self.0.observe(t, position, velocity, reference)
    }

    fn force(&mut self, _: f64, _: Vec2, _: Vec2, _: usize, _: f64) -> Vec2 {
        Vec2::ZERO
    }
}
