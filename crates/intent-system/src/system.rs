//! The deployed system: the one constructor that turns a model file
//! ([`IntentModel`], version 2) into the recogniser, the scene context of
//! its decision and the arbiter's settings over a scene's geometry.
//!
//! Every front end builds its system here and nowhere else: the
//! experiment's assisted condition, `intent sim`, `intent replay`, `intent
//! train`'s check, and Python. What the model file says is what runs.
//!
//! # Scene context
//! [`IntentModel::context`] holds up to two terms; their per-class
//! log-prior offsets add:
//! - `gate`: the core's field gate ([`intent_core::assist::ContextPrior`]),
//!   with the model's own field radii ([`IntentModel::assistance`]):
//!   aligning only within the pending goal's field, avoiding only within an
//!   obstacle's field;
//! - `learned`: the learned table ([`LearnedTable`]), measured to the
//!   scene's pending goal and obstacles.
//!
//! Both need the scene: without one ([`System::from_model`] with `None`,
//! a replay of a log without a scene) the decision reads velocity alone and
//! the arbiter has no geometry.

use std::sync::Arc;

use intent_core::assist::ArbiterConfig;
use intent_core::recognizer::Recognizer;
use intent_core::Vec2;

use crate::assist::{AssistGeometry, FieldGate, SceneContext};
use crate::classes::NUM_CLASSES;
use crate::context::{LearnedContext, LearnedTable};
use crate::goal::GoalSettings;
use crate::model::{ContextSettings, IntentModel, ModelError};
use crate::scene::Scene;

/// The deployed system of one model file in one scene.
#[derive(Clone)]
pub struct System {
    /// A fresh recogniser of the model's settings.
    pub recognizer: Recognizer,
    /// The scene context of its decision (`None`: velocity alone decides).
    pub context: Option<Arc<dyn SceneContext>>,
    /// The arbiter's settings (the model's `assistance`), SI.
    pub arbiter: ArbiterConfig,
    /// The scene's geometry as the arbiter sees it (empty without a scene).
    pub geometry: AssistGeometry,
    /// Goal inference and assistance toward the inferred goal (the model's
    /// `goals`), used in a scene of candidate goals.
    pub goals: GoalSettings,
}

impl System {
    /// The system `model` describes, in `scene` (`None`: no scene, so no
    /// context and no geometry; module docs).
    ///
    /// # Errors
    /// [`ModelError::Invalid`] when the model's parts do not fit together
    /// (as [`IntentModel::with_views`]) or its assistance is invalid.
    pub fn from_model(model: &IntentModel, scene: Option<&Scene>) -> Result<Self, ModelError> {
        let recognizer = model.recognizer()?;
        let arbiter = model.assistance;
        arbiter
            .validate()
            .map_err(|e| ModelError::Invalid(format!("assistance: {e}")))?;
        model
            .goals
            .validate()
            .map_err(|e| ModelError::Invalid(format!("goals: {e}")))?;
        let (geometry, context) = match scene {
            Some(scene) => (
                AssistGeometry::of(scene),
                context_of(&model.context, arbiter, scene),
            ),
            None => (AssistGeometry::empty(), None),
        };
        Ok(Self {
            recognizer,
            context,
            arbiter,
            geometry,
            goals: model.goals,
        })
    }
}

/// The context terms of `settings` over `scene` (module docs).
fn context_of(
    settings: &ContextSettings,
    arbiter: ArbiterConfig,
    scene: &Scene,
) -> Option<Arc<dyn SceneContext>> {
    let gate = settings
        .gate
        .map(|prior| Box::new(FieldGate::new(prior, arbiter, scene)) as Box<dyn SceneContext>);
    let learned = settings
        .learned
        .clone()
        .map(|table| Box::new(learned_in(table, scene)) as Box<dyn SceneContext>);
    match (learned, gate) {
        (Some(a), Some(b)) => Some(Arc::new(Combined(a, b))),
        (Some(a), None) | (None, Some(a)) => Some(Arc::from(a)),
        (None, None) => None,
    }
}

/// A learned table measured in `scene`.
pub fn learned_in(table: LearnedTable, scene: &Scene) -> LearnedContext {
    LearnedContext {
        table,
        geometry: AssistGeometry::of(scene),
    }
}

/// Two contexts at once: their offsets add.
struct Combined(Box<dyn SceneContext>, Box<dyn SceneContext>);

impl SceneContext for Combined {
    fn log_offsets(&self, position: Vec2, pending: Option<usize>) -> [f64; NUM_CLASSES] {
        let (a, b) = (
            self.0.log_offsets(position, pending),
            self.1.log_offsets(position, pending),
        );
        std::array::from_fn(|k| a[k] + b[k])
    }
}
