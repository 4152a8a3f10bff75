//! The goal the person is heading for in a scene whose targets are
//! candidates (`"order": "any"`): [`intent_core::goal`] over the targets'
//! centres, from the hand's positions and velocities since the movement
//! began.

use intent_core::assist::{
    check_confidence_threshold, GoalArbitration, DEFAULT_CONFIDENCE_THRESHOLD,
};
use intent_core::goal::{GoalInference, GoalInferenceConfig};
use intent_core::Vec2;
use serde::{Deserialize, Serialize};

use crate::scene::{GoalOrder, Scene};

/// The model file's goal settings: how the goal is inferred and how
/// assistance acts toward it, in scenes of candidate goals.
/// A file without a key loads that key's default.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct GoalSettings {
    /// The inference's look-ahead (s) and rationality (dimensionless); core
    /// defaults.
    pub inference: GoalInferenceConfig,
    /// How the posterior weights the fixture and the target field toward
    /// each candidate (default: the most probable goal's, by its
    /// confidence).
    pub arbitration: GoalArbitration,
    /// The confidence above chance at which the most probable goal's laws
    /// start to act, dimensionless in [0, 1) (core default
    /// [`DEFAULT_CONFIDENCE_THRESHOLD`]; the posterior arbitration ignores its
    /// value, but it is still checked).
    pub confidence_threshold: f64,
}

impl Default for GoalSettings {
    fn default() -> Self {
        Self {
            inference: GoalInferenceConfig::default(),
            arbitration: GoalArbitration::default(),
            confidence_threshold: DEFAULT_CONFIDENCE_THRESHOLD,
        }
    }
}

impl GoalSettings {
    /// Checks the settings.
    ///
    /// # Errors
    /// The inference config's errors; [`intent_core::Error::OutOfRange`]
    /// for a confidence threshold outside [0, 1).
    pub fn validate(&self) -> Result<(), intent_core::Error> {
        self.inference.validate()?;
        check_confidence_threshold(self.confidence_threshold)
    }
}

/// The posterior over a scene's candidate goals (module docs).
#[derive(Clone, Debug)]
pub struct GoalTrack {
    inference: GoalInference,
    centres: Vec<Vec2>,
}

impl GoalTrack {
    /// A track over `scene`'s targets with the inference settings `config`
    /// and a uniform prior, or `None` for a fixed-order scene (its goal is
    /// known: the next target in order).
    pub fn for_scene(scene: &Scene, config: GoalInferenceConfig) -> Option<Self> {
        if scene.order == GoalOrder::Fixed {
            return None;
        }
        // A validated scene of order "any" holds 1..=MAX_GOALS targets.
        let inference = GoalInference::uniform(config, scene.targets.len()).ok()?;
        Some(Self {
            inference,
            centres: scene.targets.iter().map(|t| t.center).collect(),
        })
    }

    /// Updates with the hand's position (m) and velocity (m/s); a
    /// non-finite sample leaves the posterior as it was (the core refuses
    /// it, and a stream goes on).
    pub fn update(&mut self, position: Vec2, velocity: Vec2) {
        let _ = self.inference.update(&self.centres, position, velocity);
    }

    /// The most probable goal's target index and its probability.
    pub fn most_probable(&self) -> (usize, f64) {
        self.inference.most_probable()
    }

    /// P(goal | motion so far) per target, in the scene's order.
    pub fn posterior(&self) -> &[f64] {
        self.inference.posterior()
    }

    /// Unit direction from `position` to the most probable goal's centre
    /// (`None` on it).
    pub fn direction(&self, position: Vec2) -> Option<Vec2> {
        let centre = self.centres[self.most_probable().0];
        intent_core::geometry::normalize(centre - position)
    }

    /// The inference's settings from now on (a validated config; an
    /// invalid one is ignored), starting a new movement.
    pub fn set_config(&mut self, config: GoalInferenceConfig) {
        if let Ok(inference) = GoalInference::uniform(config, self.inference.goal_count()) {
            self.inference = inference;
        }
    }

    /// A new movement starts at the next update's position.
    pub fn reset(&mut self) {
        self.inference.reset();
    }
}
