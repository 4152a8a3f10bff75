//! `intent_assist._intent`: the Python extension module of `intent`
//! (pyo3 + the `numpy` crate, abi3 for CPython ≥ 3.9).
//!
//! Thin wrappers over `intent-core`: arguments are read as numpy arrays
//! (borrowed when their memory can be, see [`convert`]), checked with
//! messages that name the argument, and every loop over data runs with the
//! GIL released (`Python::detach`). Failures become the exception tree of
//! [`errors`]. The Python package `intent_assist` re-exports everything;
//! its `_intent.pyi` stubs document the API.

mod arbiter_settings;
mod assist;
mod convert;
mod errors;
mod goal;
mod hmm;
#[cfg(feature = "live")]
mod live;
mod mcap;
mod model;
mod psd;
mod recordings;
mod scene;
mod servo;
mod sim;
mod vq;

use pyo3::prelude::*;

/// Native part of intent_assist; import intent_assist instead.
#[pymodule]
mod _intent {
    use super::*;

    #[pymodule_export]
    use crate::psd::{psd_frames, PsdFramer};

    #[pymodule_export]
    use crate::vq::Codebook;

    #[pymodule_export]
    use crate::hmm::MultiStreamHmm;

    #[pymodule_export]
    use crate::goal::GoalInference;

    #[pymodule_export]
    use crate::assist::{
        attractive_field, damping_force, path_fixture_force, repulsive_field, Arbiter,
    };

    #[pymodule_export]
    use crate::model::{velocity_components, PyIntentModel, Recognizer};

    #[pymodule_export]
    use crate::scene::{default_scene, PyScene};

    #[pymodule_export]
    use crate::sim::{
        deploy_settings, draw_subjects, population, run_experiment, run_trial, subject_parameters,
        subjects,
    };

    #[pymodule_export]
    use crate::servo::ServoLoop;

    #[pymodule_export]
    use crate::mcap::{mcap_inspect, mcap_replay};

    #[pymodule_export]
    use crate::recordings::{
        recordings_adapt, recordings_adaptation_gain, recordings_evaluate, recordings_read_csv,
    };

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        errors::register(m)?;
        #[cfg(feature = "live")]
        m.add_class::<crate::live::LiveSession>()?;
        m.add("HAS_LIVE", cfg!(feature = "live"))?;
        m.add("__version__", env!("CARGO_PKG_VERSION"))?;
        m.add("ACTIVE_LAWS", assist::ACTIVE_LAWS.to_vec())?;
        m.add(
            "DEFAULT_PRIOR_WEIGHT",
            intent_sim::adapt::DEFAULT_PRIOR_WEIGHT,
        )?;
        m.add(
            "POPULATION_TRAINING_SUBJECTS",
            intent_sim::experiment::POPULATION_TRAINING_SUBJECTS,
        )?;
        m.add(
            "INTENTS",
            intent_core::Intent::ALL
                .iter()
                .map(|i| i.name())
                .collect::<Vec<_>>(),
        )?;
        Ok(())
    }
}
