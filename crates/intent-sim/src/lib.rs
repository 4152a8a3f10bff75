//! `intent-sim`: the planar device simulator, the synthetic operator and the
//! paper's experiment (not built yet: see the README's status table).
#![forbid(unsafe_code)]

pub mod record;
