//! What a long run reports as it goes ([`Progress`] of a [`Stage`]) and
//! why it fails ([`ExperimentError`]): shared by the experiment and the
//! parts it is built from (the trial pools, the deployed model's training),
//! which therefore need not import the experiment.

use crate::model::ModelError;
use crate::trial::TrialError;
use crate::windows::WindowError;

/// Why the experiment could not run.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// A trial failed to run.
    #[error("trial: {0}")]
    Trial(#[from] TrialError),
    /// Windows could not be cut.
    #[error("windows: {0}")]
    Window(#[from] WindowError),
    /// Training or using a model failed.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A class did not get enough windows within the trial budget.
    #[error("class {class} has {have} windows of {frames} frames after {trials} trials; {need} needed (raise max_pool_trials or lower the window)")]
    NotEnoughWindows {
        /// Class name.
        class: &'static str,
        /// Windows found.
        have: usize,
        /// Windows needed.
        need: usize,
        /// Window length, frames.
        frames: usize,
        /// Trials simulated.
        trials: usize,
    },
    /// A setting is out of range.
    #[error("experiment config: {0}")]
    Config(String),
    /// The core rejected a setting.
    #[error("core: {0}")]
    Core(#[from] intent_core::Error),
}

/// A stage of the experiment, for progress display.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Simulating unassisted training and test trials.
    Pool,
    /// Training the models of the recognition table.
    Training,
    /// Oracle-assisted trials and the deployed model's training.
    Deploy,
    /// Running the recogniser over held-out trials.
    Online,
    /// Assistance trials (three conditions per seed).
    Assistance,
    /// The window-length curve.
    Curve,
    /// Motions that are none of the four, with and without the `unknown` rule.
    Other,
}

impl Stage {
    /// A short human-readable name.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Pool => "unassisted trials for training and test",
            Stage::Training => "training models",
            Stage::Deploy => "deployed model (unassisted + oracle-assisted windows)",
            Stage::Online => "online recognition",
            Stage::Assistance => "assistance trials",
            Stage::Curve => "window-length curve",
            Stage::Other => "motions that are none of the four",
        }
    }
}

/// A progress report; the callback may be called from several threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Progress {
    /// A stage begins with `total` units of work (a lower bound for the pool).
    Begin {
        /// The stage.
        stage: Stage,
        /// Units of work expected.
        total: u64,
    },
    /// The expected total of the current stage grew to `total`.
    Grow {
        /// New total.
        total: u64,
    },
    /// `n` more units are done.
    Advance(u64),
    /// The current stage is done.
    End,
}
