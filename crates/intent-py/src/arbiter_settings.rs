//! An arbiter's settings between Python dicts and [`ArbiterConfig`]: the
//! keyword names, the dict of a configuration, and a configuration with a
//! dict's overrides, checked.

use intent_core::assist::ArbiterConfig;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{input_error, Failure};

/// The names of an arbiter's settings, as [`config_dict`] keys them (the
/// constructor's keyword arguments).
pub const SETTING_NAMES: [&str; 12] = [
    "fixture_stiffness",
    "target_stiffness",
    "target_margin",
    "target_core_radius",
    "obstacle_stiffness",
    "obstacle_margin",
    "obstacle_core_radius",
    "stopping_damping",
    "damping",
    "blend_time",
    "force_limit",
    "rate_limit",
];

/// The settings `c` as a dict keyed by [`SETTING_NAMES`] (SI units).
pub fn config_dict<'py>(py: Python<'py>, c: &ArbiterConfig) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("fixture_stiffness", c.fixture_stiffness)?;
    d.set_item("target_stiffness", c.target_field.stiffness)?;
    d.set_item("target_margin", c.target_field.margin)?;
    d.set_item("target_core_radius", c.target_field.core_radius)?;
    d.set_item("obstacle_stiffness", c.obstacle_field.stiffness)?;
    d.set_item("obstacle_margin", c.obstacle_field.margin)?;
    d.set_item("obstacle_core_radius", c.obstacle_field.core_radius)?;
    d.set_item("stopping_damping", c.stopping_damping)?;
    d.set_item("damping", c.damping)?;
    d.set_item("blend_time", c.blend_time)?;
    d.set_item("force_limit", c.force_limit)?;
    d.set_item("rate_limit", c.rate_limit)?;
    Ok(d)
}

/// `base` with the settings of the dict `overrides` (keys from
/// [`SETTING_NAMES`], SI units) replaced, checked; `name` is the argument's
/// name in messages.
///
/// # Errors
/// `InputError` for something that is not a dict, an unknown key, a value
/// that is not a number (or None for `rate_limit`), or settings the core
/// rejects.
pub fn config_with(
    base: ArbiterConfig,
    overrides: &Bound<'_, PyAny>,
    name: &str,
) -> PyResult<ArbiterConfig> {
    let dict = overrides.cast::<PyDict>().map_err(|_| {
        input_error(format!(
            "`{name}` must be a dict of arbiter settings ({})",
            SETTING_NAMES.join(", ")
        ))
    })?;
    let mut c = base;
    for (key, value) in dict.iter() {
        let key: String = key
            .extract()
            .map_err(|_| input_error(format!("`{name}` keys must be setting names (str)")))?;
        let number = |v: &Bound<'_, PyAny>| -> PyResult<f64> {
            v.extract::<f64>()
                .map_err(|_| input_error(format!("`{name}[{key:?}]` must be a number (SI units)")))
        };
        match key.as_str() {
            "fixture_stiffness" => c.fixture_stiffness = number(&value)?,
            "target_stiffness" => c.target_field.stiffness = number(&value)?,
            "target_margin" => c.target_field.margin = number(&value)?,
            "target_core_radius" => c.target_field.core_radius = number(&value)?,
            "obstacle_stiffness" => c.obstacle_field.stiffness = number(&value)?,
            "obstacle_margin" => c.obstacle_field.margin = number(&value)?,
            "obstacle_core_radius" => c.obstacle_field.core_radius = number(&value)?,
            "stopping_damping" => c.stopping_damping = number(&value)?,
            "damping" => c.damping = number(&value)?,
            "blend_time" => c.blend_time = number(&value)?,
            "force_limit" => c.force_limit = number(&value)?,
            "rate_limit" => {
                c.rate_limit = if value.is_none() {
                    None
                } else {
                    Some(number(&value)?)
                }
            }
            other => {
                return Err(input_error(format!(
                    "`{name}` has no setting {other:?}; valid: {}",
                    SETTING_NAMES.join(", ")
                )))
            }
        }
    }
    c.validate().map_err(|e| Failure::core(name, e))?;
    Ok(c)
}
