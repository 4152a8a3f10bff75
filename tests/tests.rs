//! Integration tests of the `intent` package: one binary, one module per subsystem.

mod util;

mod assist;
mod cli;
mod decompose;
mod hmm;
mod log;
mod model;
mod pipeline;
mod psd;
mod recognizer;
mod replay;
mod sim;
mod vq;
