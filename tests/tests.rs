//! Integration tests of the `intent` package: one binary, one module per subsystem.

mod util;

mod adapt;
mod assist;
mod choice;
mod cli;
mod context;
mod damaged;
mod decompose;
mod deps;
mod errors;
mod experiment;
mod goal;
mod goal_assist;
mod goal_directed;
mod goal_eval;
mod gofitts;
mod hmm;
mod log;
mod model;
mod pipeline;
mod population;
mod progress;
mod psd;
mod random_scene;
mod reaches;
mod recognizer;
mod recordings;
mod regressions;
mod replay;
mod safety;
mod sim;
mod stillness;
mod structure;
mod vq;
