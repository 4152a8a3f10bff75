//! Integration tests of the `intent` package: one binary, one module per subsystem.

mod util;

mod assist;
mod cli;
mod damaged;
mod decompose;
mod errors;
mod hmm;
mod log;
mod pipeline;
mod psd;
mod regressions;
mod safety;
mod sim;
mod vq;
