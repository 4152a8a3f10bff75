//! `intent-system`: the deployed system of `intent`, everything a front end
//! needs between a device and a person, and nothing of the simulator (no
//! physics engine, plotting, MCAP or thread pool).
//!
//! - [`model`]: the model file (recogniser, scene context, assistance),
//!   its versioned JSON format, and training from labelled windows.
//! - [`builtin`]: the built-in model file.
//! - [`scene`]: the task scene (JSON format, validation, the paper's default).
//! - [`classes`]: the four intent classes.
//! - [`assist`]: the scene's geometry as the arbiter sees it, and the
//!   scene context of the decision.
//! - [`context`]: the learned scene-context table.
//! - [`heading`]: the heading reference of a stream without a scene.
//! - [`goal`]: the goal the person is heading for in a scene of candidate goals.
//! - [`system`]: the one constructor of the deployed system from a model file.
//! - [`task`]: goal acquisition and the recogniser's reference direction.
//! - [`unknown`]: calibrating the `unknown` decision.
//! - [`adapt`]: a trained model adapted to one person.
//! - [`servo`]: the one servo loop every front end steps.
//! - [`safety`]: what stands between the arbiter and the device (clamp,
//!   rate limit, hold, watchdog, enable).
//! - [`device`]: the servo loop and the safety layer on the caller's
//!   clock, as a device front end (C, Python) steps them.
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod adapt;
pub mod assist;
pub mod builtin;
pub mod classes;
pub mod context;
pub mod device;
pub mod goal;
pub mod goal_assist;
pub mod heading;
pub mod model;
pub mod rating;
pub mod safety;
pub mod scene;
pub mod servo;
pub mod system;
pub mod task;
pub mod unknown;
