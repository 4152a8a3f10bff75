//! Assistance in a scene of candidate goals (`"order": "any"`): until the
//! hand has acquired a target, the goal posterior ([`GoalTrack`]) weights
//! the fixture (along the straight path from the origin to each candidate)
//! and the target field of every candidate ([`GoalDirected`], by the model's
//! [`GoalArbitration`]), and the recogniser's reference points at the most
//! probable candidate. Once a target is acquired (the scene's task then
//! waits for home, goal index = the number of targets), the fixture runs
//! from that target to the origin and home's field attracts, as in a
//! fixed-order scene.

use intent_core::assist::{
    Arbiter, ArbiterOutput, EffectorState, GoalArbitration, GoalDirected, LawSet, Scene as View,
    Sphere,
};
use intent_core::geometry::{normalize, Vector};
use intent_core::goal::MAX_GOALS;
use intent_core::{Intent, Vec2};

use crate::assist::AssistGeometry;
use crate::goal::{GoalSettings, GoalTrack};
use crate::scene::Scene;

/// The goal-directed assistance of one scene of candidate goals (module
/// docs).
#[derive(Clone, Debug)]
pub struct CandidateAssist {
    track: GoalTrack,
    arbitration: GoalArbitration,
    /// The most probable goal's confidence threshold (validated).
    confidence_threshold: f64,
    candidates: Vec<Sphere>,
    obstacles: Vec<Sphere>,
    origin: Vec2,
    home: [Sphere; 1],
    /// The weight of each candidate's laws (the first `candidates.len()`).
    weights: [f64; MAX_GOALS],
    /// The candidate whose laws weigh most at the last observation; `None`
    /// while every weight is zero.
    heaviest: Option<usize>,
    /// From the acquired candidate to the origin, once one is acquired.
    return_path: Option<[Vec2; 2]>,
}

impl CandidateAssist {
    /// The assistance of `scene` with the model's goal `settings`, or
    /// `None` for a fixed-order scene.
    pub fn for_scene(scene: &Scene, settings: GoalSettings) -> Option<Self> {
        let track = GoalTrack::for_scene(scene, settings.inference)?;
        // The geometry's targets are the scene's goals: the candidates, then home.
        let AssistGeometry {
            mut targets,
            obstacles,
            ..
        } = AssistGeometry::of(scene);
        let home = targets.pop()?;
        let mut assist = Self {
            track,
            arbitration: settings.arbitration,
            confidence_threshold: settings.confidence_threshold,
            candidates: targets,
            obstacles,
            origin: scene.origin,
            home: [home],
            // Set by `reweigh` below.
            weights: [0.0; MAX_GOALS],
            heaviest: None,
            return_path: None,
        };
        assist.reweigh();
        Some(assist)
    }

    /// Whether the task is still choosing among the candidates while goal
    /// `pending` (the number acquired; `None`: unknown) is to be reached.
    fn choosing(&self, pending: Option<usize>) -> bool {
        pending.is_none_or(|k| k < self.candidates.len())
    }

    /// One recognition sample at `position` (m) with `velocity` (m/s)
    /// while goal `pending` is to be reached: the posterior moves while the
    /// task is choosing; the first sample after a candidate is acquired
    /// fixes the return path from the most probable one. Returns whether
    /// the goal whose laws weigh most changed, to or from none included
    /// (the caller then restarts the arbiter's blend: a fixture on another
    /// segment would step).
    pub fn observe(&mut self, position: Vec2, velocity: Vec2, pending: Option<usize>) -> bool {
        if self.choosing(pending) {
            self.track.update(position, velocity);
            let before = self.heaviest;
            self.reweigh();
            return self.arbitration == GoalArbitration::MostProbable && before != self.heaviest;
        }
        if self.return_path.is_none() {
            let reached = self.candidates[self.track.most_probable().0].centre;
            self.return_path = Some([reached, self.origin]);
        }
        false
    }

    /// The recogniser's reference at `position` (m): toward the most
    /// probable candidate while choosing, toward home after (unit, or zero
    /// on the point).
    pub fn reference(&self, position: Vec2, pending: Option<usize>) -> Vec2 {
        let toward = if self.choosing(pending) {
            self.track.direction(position)
        } else {
            normalize(self.origin - position)
        };
        toward.unwrap_or(Vec2::ZERO)
    }

    /// The pending goal the scene context measures to: none while choosing
    /// (every target counts), else `pending`.
    pub fn context_pending(&self, pending: Option<usize>) -> Option<usize> {
        pending.filter(|_| !self.choosing(pending))
    }

    /// One tick of `arbiter` on `intent` at `state` over `dt` s while goal
    /// `pending` is to be reached (module docs).
    pub fn arbitrate(
        &self,
        arbiter: &mut Arbiter,
        intent: Option<Intent>,
        state: &EffectorState,
        pending: Option<usize>,
        dt: f64,
    ) -> ArbiterOutput {
        let config = *arbiter.config();
        if !self.choosing(pending) {
            let path = self.return_path.unwrap_or([self.origin; 2]);
            let view = View::new(&path, &self.home, &self.obstacles);
            return arbiter.update(intent, state, &view, dt);
        }
        let weights = self.weights();
        let (fixture, field) = (config.path_fixture(), config.target_field_law());
        let following = GoalDirected {
            law: &fixture,
            start: self.origin,
            goals: &self.candidates,
            weights,
        };
        let aligning = GoalDirected {
            law: &field,
            ..following
        };
        let (avoiding, stopping) = (config.obstacle_field_law(), config.stopping_law());
        let laws = LawSet {
            following: &following,
            aligning: &aligning,
            avoiding: &avoiding,
            stopping: &stopping,
        };
        let view = View::new(&[], &[], &self.obstacles);
        arbiter.update_with(&laws, intent, state, &view, dt)
    }

    /// P(goal | motion so far) per candidate, in the scene's order.
    pub fn posterior(&self) -> &[f64] {
        self.track.posterior()
    }

    /// The weight of each candidate's laws now (by the arbitration).
    pub fn weights(&self) -> &[f64] {
        &self.weights[..self.candidates.len()]
    }

    /// The candidate acquired, once the return path is fixed.
    pub fn reached(&self) -> Option<usize> {
        self.return_path.map(|_| self.track.most_probable().0)
    }

    /// A new movement: uniform posterior, no target acquired.
    pub fn reset(&mut self) {
        self.track.reset();
        self.return_path = None;
        self.heaviest = None;
        self.reweigh();
    }

    fn reweigh(&mut self) {
        let n = self.candidates.len();
        if self
            .arbitration
            .weights(
                self.track.posterior(),
                self.confidence_threshold,
                &mut self.weights[..n],
            )
            .is_ok()
        {
            // All weights zero (below the confidence threshold): no goal pulls.
            let (best, weight) = intent_core::goal::most_probable(self.weights());
            self.heaviest = (weight > 0.0).then_some(best);
        }
    }
}
