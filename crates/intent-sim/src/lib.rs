//! `intent-sim`: the planar device simulator, the synthetic operator and the
//! closed-loop trial of the paper's experiment (Yu, Dubey & Pernalete, ICRA
//! 2005, §5), all in SI units.
//!
//! - [`random_scene`]: random completable scenes from documented ranges.
//! - [`device`]: the end-effector as a rapier2d body at 1 kHz, contacts.
//! - [`operator`]: the synthetic operator (sub-movements, hand impedance,
//!   noise, tremor, speed–accuracy governor) and its subjects.
//! - [`other_motion`]: motions that are none of the four (circles,
//!   figure-eights, scribbles, rest tremor, repositioning), labelled other.
//! - [`population`]: new subjects drawn from documented ranges.
//! - [`system`], [`model`], [`scene`], [`context`], [`unknown`], [`adapt`]:
//!   the deployed system's parts, from `intent-system` (re-exported so the
//!   simulator's paths stay whole).
//! - [`deploy`]: how the deployed model is trained, with its defaults.
//! - [`pool`]: pools of simulated trials and their labelled windows.
//! - [`trial`]: one closed loop operator → device ← assistance, its trace and
//!   metrics, and the pluggable [`trial::Assistance`] hook.
//! - [`windows`]: labelled windows of velocity components for recognition.
//! - [`to_log`]: a trial's trace → the recorder's trial log and task channel.
//! - [`builtin`]: training data from simulated trials, the built-in model.
//! - [`experiment`]: the paper's experiment (recognition tables, online
//!   accuracy and latency, assistance trials, window-length curve).
//! - [`plots`]: the figures (PNG and SVG).
//! - [`run`]: progress reports and errors of long runs.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub use intent_system::{adapt, context, model, scene, system, unknown};

pub mod assisted;
pub mod builtin;
pub mod choice;
pub mod deploy;
pub mod device;
pub mod experiment;
pub mod operator;
pub mod other_motion;
pub mod plots;
pub mod pool;
pub mod population;
pub mod random_scene;
/// MCAP recording of trials (JSON channels, Foxglove scene and pose).
pub mod record;
pub mod run;
pub mod to_log;
pub mod trial;
pub mod windows;
