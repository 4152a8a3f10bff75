//! `intent`: motion-intention recognition and haptic assistance for
//! teleoperation. This facade re-exports the no_std core and the simulator.
#![forbid(unsafe_code)]

pub use intent_core as core;
pub use intent_sim as sim;

pub mod labels;
pub mod log;
pub mod recordings;
pub mod replay;
