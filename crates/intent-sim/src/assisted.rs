//! Intent-aware assistance for the trial loop: the core's online recogniser
//! decides the intent at 100 Hz, the core's arbiter turns it into a force at
//! 1 kHz (paper §4).

use intent_core::assist::{Arbiter, ArbiterConfig, EffectorState};
use intent_core::recognizer::{Recognizer, RecognizerModel};
use intent_core::{Intent, Vec2, Vector};
use std::sync::Arc;

pub use intent_system::assist::{
    advance_pending, apply_context, AssistGeometry, FieldGate, SceneContext,
};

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

/// The deployed system ([`System`]) as a trial [`Assistance`]: its
/// recogniser decides at 100 Hz, with its scene context at the hand's
/// position, and its arbiter turns the decision into a force at 1 kHz.
pub struct IntentAssistance<'r, 'm> {
    model: &'r RecognizerModel<'m>,
    recognizer: Recognizer,
    context: Option<Arc<dyn SceneContext>>,
    arbiter: ArbiterAssistance,
    /// Every recognition sample since the last reset.
    pub log: Vec<RecognitionSample>,
}

impl<'r, 'm> IntentAssistance<'r, 'm> {
    /// The assistance of `system`, whose recogniser scores with `model`
    /// (the views of the same model file).
    ///
    /// # Errors
    /// The arbiter's settings errors.
    pub fn new(model: &'r RecognizerModel<'m>, system: System) -> Result<Self, intent_core::Error> {
        Ok(Self {
            model,
            recognizer: system.recognizer,
            context: system.context,
            arbiter: ArbiterAssistance::over(system.arbiter, system.geometry)?,
            log: Vec::new(),
        })
    }

    /// The recogniser's state.
    pub fn recognizer(&self) -> &Recognizer {
        &self.recognizer
    }

    /// Arbiter ticks that reported a fault (zero force was applied).
    pub fn faults(&self) -> usize {
        self.arbiter.faults
    }
}

impl Assistance for IntentAssistance<'_, '_> {
    fn reset(&mut self) {
        self.recognizer.reset();
        self.arbiter.reset();
        self.log.clear();
    }

    fn task_progress(&mut self, goals_acquired: usize) {
        self.arbiter.task_progress(goals_acquired);
    }

    fn observe(
        &mut self,
        t: f64,
        position: Vec2,
        velocity: Vec2,
        reference: Vec2,
    ) -> Option<usize> {
        if let Some(context) = &self.context {
            apply_context(
                &mut self.recognizer,
                context.as_ref(),
                position,
                self.arbiter.pending(),
            );
        }
        let (decision, rejected) = match self.recognizer.push(self.model, velocity, reference) {
            Ok(out) => (out.decision, false),
            Err(_) => (self.recognizer.decision(), true),
        };
        self.log.push(RecognitionSample {
            t,
            decision,
            posteriors: self.recognizer.posteriors().to_vec(),
            log_likelihoods: self.recognizer.log_likelihoods().to_vec(),
            rejected,
        });
        decision
    }

    fn force(&mut self, t: f64, position: Vec2, velocity: Vec2, label: usize, dt: f64) -> Vec2 {
        self.arbiter.force(t, position, velocity, label, dt)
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
