//! Training data from simulated unassisted trials, and the built-in model.
//!
//! # Simulated training data
//! [`simulated_windows`] runs `trials` unassisted trials in a scene (trial
//! `i` by subject `i mod 4` of [`Subject::paper_subjects`], operator seed
//! `seed + i`), takes the 100 Hz velocity components against the trial's
//! reference direction and cuts labelled windows of the recogniser's length
//! (one every frame hop, [`crate::windows`]); windows that straddle an
//! intent change are left out of the training set (SPEC §4).
//! [`train_on_simulation`] trains a model on them with
//! [`crate::model::train`].
//!
//! # The built-in model
//! `intent replay` and `intent sim` use the model in
//! `crates/intent-sim/data/builtin_model.json` when no `--model` is given. It
//! is the output of [`BUILTIN_MODEL_COMMAND`] (the defaults of `intent train
//! --sim`: the paper's scene, [`DEFAULT_SIM_TRIALS`] trials, seed 0,
//! [`crate::model::TrainSettings::default`]); a test regenerates it and
//! checks the file is identical byte for byte.

use crate::model::{train, IntentModel, ModelError, TrainSettings, TrainingWindow};
use crate::operator::{Subject, CLASS_NAMES, NUM_CLASSES};
use crate::scene::Scene;
use crate::trial::{run_trial, NoAssistance, TrialConfig, TrialError};
use crate::windows::{cut_windows, LabelledWindow, WindowSpec};

/// Simulated trials behind the built-in model (and `intent train --sim`'s default).
pub const DEFAULT_SIM_TRIALS: usize = 32;

/// The command that regenerates the built-in model file, from the repository root.
pub const BUILTIN_MODEL_COMMAND: &str =
    "cargo run --release -- train --sim --out crates/intent-sim/data/builtin_model.json";

/// The built-in model file's text.
pub const BUILTIN_MODEL_JSON: &str = include_str!("../data/builtin_model.json");

/// The built-in model (see the module docs).
///
/// # Errors
/// Only if the embedded file were invalid ([`ModelError`]); a test reads it.
pub fn builtin_model() -> Result<IntentModel, ModelError> {
    IntentModel::from_json(BUILTIN_MODEL_JSON)
}

/// The window shape the recogniser of `settings` scores: W frames of its
/// framing, one window every frame hop.
pub fn window_spec(settings: &TrainSettings) -> WindowSpec {
    let framing = settings.recognizer.framing;
    WindowSpec {
        frame_len: framing.frame_len(),
        frame_hop: framing.hop(),
        frames: settings.recognizer.window,
        stride: framing.hop(),
    }
}

/// Labelled, non-straddling windows of `trials` simulated unassisted trials
/// (module docs); `progress(i)` is called after trial `i` finished.
///
/// # Errors
/// [`TrialError`] from a trial (an invalid scene).
pub fn simulated_windows(
    scene: &Scene,
    trials: usize,
    seed: u64,
    spec: &WindowSpec,
    progress: &mut dyn FnMut(usize),
) -> Result<Vec<LabelledWindow>, TrialError> {
    let subjects = Subject::paper_subjects();
    let config = TrialConfig {
        record_steps: false,
        ..TrialConfig::default()
    };
    let mut out = Vec::new();
    for i in 0..trials {
        let subject = &subjects[i % subjects.len()];
        let result = run_trial(
            scene,
            subject,
            &mut NoAssistance,
            &config,
            seed.wrapping_add(i as u64),
        )?;
        let (p, o) = result.trace.velocity_components();
        let labels = result.trace.sample_labels();
        let windows = cut_windows(&p, &o, &labels, spec)
            .map_err(|e| TrialError::Config(format!("windows: {e}")))?;
        out.extend(windows.into_iter().filter(|w| !w.straddles));
        progress(i);
    }
    Ok(out)
}

/// At most `cap` windows per class, spread evenly over each class's windows
/// in order (deterministic); `None` keeps all.
pub fn cap_per_class(windows: Vec<LabelledWindow>, cap: Option<usize>) -> Vec<LabelledWindow> {
    let Some(cap) = cap else {
        return windows;
    };
    let mut by_class: Vec<Vec<LabelledWindow>> = vec![Vec::new(); NUM_CLASSES];
    for w in windows {
        if let Some(list) = by_class.get_mut(w.label) {
            list.push(w);
        }
    }
    let mut out = Vec::new();
    for list in by_class {
        let n = list.len();
        if n <= cap {
            out.extend(list);
            continue;
        }
        // Indices floor(j·n/cap), j < cap: strictly increasing since n > cap.
        let keep: Vec<usize> = (0..cap).map(|j| j * n / cap).collect();
        let mut next = keep.iter().peekable();
        for (i, w) in list.into_iter().enumerate() {
            if next.peek() == Some(&&i) {
                next.next();
                out.push(w);
            }
        }
    }
    out
}

/// Trains a model on labelled windows (the four intent classes).
///
/// # Errors
/// As [`crate::model::train`].
pub fn train_on_windows(
    windows: &[LabelledWindow],
    settings: &TrainSettings,
) -> Result<IntentModel, ModelError> {
    let views: Vec<TrainingWindow<'_>> = windows
        .iter()
        .map(|w| TrainingWindow {
            parallel: &w.parallel,
            orthogonal: &w.orthogonal,
            label: w.label,
        })
        .collect();
    train(&views, &CLASS_NAMES, settings)
}

/// Simulates `trials` unassisted trials and trains a model on their windows
/// (module docs); `progress(i)` after each trial.
///
/// # Errors
/// [`ModelError::Training`] for a trial that cannot run, else as
/// [`crate::model::train`].
pub fn train_on_simulation(
    scene: &Scene,
    trials: usize,
    seed: u64,
    settings: &TrainSettings,
    progress: &mut dyn FnMut(usize),
) -> Result<IntentModel, ModelError> {
    let windows = simulated_windows(scene, trials, seed, &window_spec(settings), progress)
        .map_err(|e| ModelError::Training(e.to_string()))?;
    train_on_windows(&windows, settings)
}
