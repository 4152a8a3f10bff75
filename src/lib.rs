//! `intent`: motion-intention recognition and haptic assistance for
//! teleoperation. This facade re-exports the no_std core, the deployed
//! system and the simulator.
#![forbid(unsafe_code)]

pub use intent_core as core;
pub use intent_sim as sim;
pub use intent_system as system;

pub mod labels;
#[cfg(feature = "live")]
pub mod live_record;
pub mod log;
pub mod recordings;
pub mod replay;

/// The README's Rust example, compiled and run as a doc test.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeExample;
