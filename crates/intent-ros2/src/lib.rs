//! The live loop of `intent`: a haptic device driver's pose topic in, the
//! assistance force out, over ROS 2 with the pure-Rust `ros2-client` (on
//! RustDDS; no ROS installation, no C DDS).
//!
//! The system is the model file's, built by
//! [`intent_system::system::System::from_model`] as in every other front
//! end, and stepped by the one servo loop's parts
//! ([`intent_system::servo::ServoLoop`]). The recogniser is fed on the
//! 100 Hz grid of the poses' header stamps ([`grid`]), the arbiter runs on
//! every pose ([`engine`]), and a safety layer (clamp, rate limit,
//! watchdog, [`intent_system::safety`]) stands before the device, on this
//! host's monotonic clock; the poses' stamps are judged by their offset to
//! it ([`clock`]). [`session::run`] is the
//! whole session: node, match, loop, final zero force; a
//! [`session::Recording`] hears every sample and step (the root package's
//! `live_record` writes them as an `intent sim`-style MCAP log that `intent
//! replay` reproduces). The crate links neither the simulator nor MCAP.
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

pub mod clock;
pub mod engine;
pub mod final_zero;
pub mod grid;
pub mod input;
pub mod msg;
pub mod node;
pub mod session;

pub use engine::{LiveConfig, LiveLoop};
pub use input::{Frame, Plane, PoseKind, Units};
pub use node::{ForceKind, Topics};
pub use session::{Exit, LiveError, Recording, Report, SessionOptions, run};
