//! Integration tests of the `intent` package: one binary, one module per subsystem.

mod util;

mod assist;
mod cli;
mod decompose;
mod experiment;
mod hmm;
mod log;
mod pipeline;
mod psd;
mod sim;
mod vq;
