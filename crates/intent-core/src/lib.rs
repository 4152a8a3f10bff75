//! `intent-core`: recognise a teleoperator's motion intention from hand
//! velocity and turn it into haptic assistance, with no `std`, no allocation
//! and no `unsafe`.
//!
//! The pipeline (Yu, Dubey & Pernalete, "Telemanipulation assistance based on
//! motion intention recognition", ICRA 2005):
//! velocity → [`decompose`] (along / across the reference direction) →
//! [`psd`] framing (one-sided power spectra of overlapping Hamming-windowed
//! frames) → [`vq`] (LBG codebooks, one per stream) → [`hmm`] (multi-stream
//! discrete HMMs, one per intent class) → [`recognizer`] (online decision with
//! hysteresis) → [`assist`] (path fixture, target and obstacle fields, arbiter).
//!
//! Every function works on caller-provided slices with sizes chosen at run
//! time, checks them at entry and returns an [`Error`] instead of panicking.
//! All physical quantities are SI (m, m/s, N, N/m, s).
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod assist;
pub mod block_mean;
pub mod decompose;
mod error;
pub mod geometry;
pub mod goal;
pub mod hmm;
pub mod math;
pub mod progress;
pub mod psd;
pub mod recognizer;
pub mod rng;
pub mod stillness;
pub mod vq;

pub use assist::Intent;
pub use error::Error;
pub use geometry::{Vec2, Vec3, Vector};
