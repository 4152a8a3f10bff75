//! Loading, outside the servo path: the model and scene texts parsed and
//! checked, and the deployed system built by
//! [`System::from_model`] (the one constructor of every front end).

use intent_system::model::{IntentModel, ModelError};
use intent_system::scene::Scene;
use intent_system::system::System;

use crate::servo::ServoSystem;
use crate::status::{
    INTENT_ERR_MODEL_FORMAT, INTENT_ERR_MODEL_INVALID, INTENT_ERR_MODEL_VERSION, INTENT_ERR_SCENE,
};

/// Why loading failed: a status code and the message naming the cause.
pub(crate) type LoadError = (i32, String);

/// A loaded system: the model (whose views the handle keeps) and its servo
/// loop.
pub(crate) struct Loaded {
    /// The parsed model file.
    pub model: IntentModel,
    /// The servo loop of its system in the scene.
    pub servo: ServoSystem,
}

/// The status of a model error. The model reader reports a version it does
/// not read as a format error whose message starts with `version:`
/// (`docs/model.md`); a test pins that.
fn model_status(e: &ModelError) -> i32 {
    match e {
        ModelError::Format(m) if m.starts_with("version:") => INTENT_ERR_MODEL_VERSION,
        ModelError::Format(_) => INTENT_ERR_MODEL_FORMAT,
        _ => INTENT_ERR_MODEL_INVALID,
    }
}

/// Parses `model_text` (a model file) and `scene_text` (a scene file, or
/// none) and builds the system's servo loop.
pub(crate) fn load(model_text: &[u8], scene_text: Option<&[u8]>) -> Result<Loaded, LoadError> {
    let model_text = std::str::from_utf8(model_text).map_err(|e| {
        (
            INTENT_ERR_MODEL_FORMAT,
            format!("the model text is not UTF-8: {e}"),
        )
    })?;
    let model =
        IntentModel::from_json(model_text).map_err(|e| (model_status(&e), e.to_string()))?;
    load_model(model, scene_text)
}

/// Builds the servo loop of a checked `model` in the scene of `scene_text`
/// (a scene file, or none): the rest of [`load`], shared by the model's
/// arrays (`intent_system_init_arrays`).
pub(crate) fn load_model(
    model: IntentModel,
    scene_text: Option<&[u8]>,
) -> Result<Loaded, LoadError> {
    let scene = match scene_text {
        None => None,
        Some(text) => {
            let text = std::str::from_utf8(text).map_err(|e| {
                (
                    INTENT_ERR_SCENE,
                    format!("the scene text is not UTF-8: {e}"),
                )
            })?;
            Some(Scene::from_json_str(text).map_err(|e| (INTENT_ERR_SCENE, e.to_string()))?)
        }
    };
    let system = System::from_model(&model, scene.as_ref())
        .map_err(|e| (INTENT_ERR_MODEL_INVALID, e.to_string()))?;
    let servo = ServoSystem::new(system, scene.as_ref())
        .map_err(|e| (INTENT_ERR_MODEL_INVALID, format!("recognizer: {e}")))?;
    Ok(Loaded { model, servo })
}
