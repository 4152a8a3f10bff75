//! The built-in model: `crates/intent-system/data/builtin_model.json`, used
//! when no model is given. It is the deployed system of `intent demo` for
//! seed 0, made by [`BUILTIN_MODEL_COMMAND`]; a test regenerates it and
//! checks the file is identical byte for byte.

use crate::model::{IntentModel, ModelError};

/// The command that regenerates the built-in model file, from the repository root.
pub const BUILTIN_MODEL_COMMAND: &str =
    "cargo run --release -- train --sim --out crates/intent-system/data/builtin_model.json";

/// The built-in model file's text.
pub const BUILTIN_MODEL_JSON: &str = include_str!("../data/builtin_model.json");

/// The built-in model (see the module docs).
///
/// # Errors
/// Only if the embedded file were invalid ([`ModelError`]); a test reads it.
pub fn builtin_model() -> Result<IntentModel, ModelError> {
    IntentModel::from_json(BUILTIN_MODEL_JSON)
}
