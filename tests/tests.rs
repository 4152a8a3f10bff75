//! Integration tests of the `intent` package: one binary, one module per subsystem.

mod util;

mod assist;
mod decompose;
mod hmm;
mod psd;
mod sim;
mod vq;
