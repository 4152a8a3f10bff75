//! `intent-sim`: the planar device simulator, the synthetic operator and the
//! closed-loop trial of the paper's experiment (Yu, Dubey & Pernalete, ICRA
//! 2005, §5), all in SI units.
//!
//! - [`scene`]: the task scene (JSON format, validation, the paper's default).
//! - [`random_scene`]: random completable scenes from documented ranges.
//! - [`device`]: the end-effector as a rapier2d body at 1 kHz, contacts.
//! - [`operator`]: the synthetic operator (sub-movements, hand impedance,
//!   noise, tremor, speed–accuracy governor) and its subjects.
//! - [`other_motion`]: motions that are none of the four (circles,
//!   figure-eights, scribbles, rest tremor, repositioning), labelled other.
//! - [`population`]: new subjects drawn from documented ranges.
//! - [`context`]: a scene-context class prior learned from labelled trials.
//! - [`system`]: the one constructor of the deployed system (recogniser,
//!   scene context, arbiter) from a model file.
//! - [`deploy`]: how the deployed model is trained, with its defaults.
//! - [`adapt`]: a trained model adapted to one person (MAP re-estimation of
//!   the emissions against the population model).
//! - [`pool`]: pools of simulated trials and their labelled windows.
//! - [`trial`]: one closed loop operator → device ← assistance, its trace and
//!   metrics, and the pluggable [`trial::Assistance`] hook.
//! - [`windows`]: labelled windows of velocity components for recognition.
//! - [`to_log`]: a trial's trace → the recorder's trial log and task channel.
//! - [`builtin`]: training data from simulated trials, the built-in model.
//! - [`experiment`]: the paper's experiment (recognition tables, online
//!   accuracy and latency, assistance trials, window-length curve).
//! - [`plots`]: the figures (PNG and SVG).
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod adapt;
pub mod assisted;
pub mod builtin;
pub mod context;
pub mod deploy;
pub mod device;
pub mod experiment;
pub mod model;
pub mod operator;
pub mod other_motion;
pub mod plots;
pub mod pool;
pub mod population;
pub mod random_scene;
/// MCAP recording of trials (JSON channels, Foxglove scene and pose).
pub mod record;
pub mod scene;
pub mod system;
pub mod to_log;
pub mod trial;
pub mod unknown;
pub mod windows;
