//! The live loop of `intent`: a haptic device driver's pose topic in, the
//! assistance force out, over ROS 2 with the pure-Rust `ros2-client` (on
//! RustDDS; no ROS installation, no C DDS).
//!
//! The system is the model file's, built by
//! [`intent_sim::system::System::from_model`] as in every other front end.
//! The recogniser is fed on the 100 Hz grid of the poses' header stamps
//! ([`grid`]), the arbiter runs on every pose ([`engine`]), and a safety
//! layer (clamp, rate limit, watchdog) stands before the device
//! ([`safety`]). [`session::run`] is the whole session: node, match, loop,
//! final zero force; [`record`] writes it as an `intent sim`-style MCAP log
//! that `intent replay` reproduces.
//!
//! ROS 2 distribution: Jazzy by default (feature `jazzy`); Humble with
//! `default-features = false, features = ["humble"]` (their GID formats
//! differ).
//!
//! Networking: the participant uses only the addresses it is given
//! ([`node::Topics::networks`]; the command line's default is 127.0.0.1,
//! RustDDS `with_only_networks`), so by default nothing leaves the host.

#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod engine;
pub mod grid;
pub mod heading;
pub mod input;
pub mod msg;
pub mod node;
pub mod record;
pub mod safety;
pub mod session;

pub use engine::{LiveConfig, LiveLoop};
pub use input::{Frame, Plane, PoseKind, Units};
pub use node::{ForceKind, Topics};
pub use session::{Exit, LiveError, Report, SessionOptions, run};
