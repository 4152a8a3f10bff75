//! The built-in model, and helpers for training on labelled windows.
//!
//! # The built-in model
//! `intent replay`, `intent sim` and Python use the model in
//! `crates/intent-system/data/builtin_model.json` when no model is given. It
//! is the deployed system of `intent demo` for seed 0
//! (`demo-out/model.json` of the default run), made by
//! [`BUILTIN_MODEL_COMMAND`] ([`crate::deploy::train_deployed`] with
//! [`crate::deploy::DeploySettings::default`] on the paper's scene); a test
//! regenerates it and checks the file is identical byte for byte.

use crate::model::{train, IntentModel, ModelError, TrainSettings, TrainingWindow};
use crate::operator::{CLASS_NAMES, NUM_CLASSES};
use crate::windows::LabelledWindow;

pub use intent_system::builtin::{builtin_model, BUILTIN_MODEL_COMMAND, BUILTIN_MODEL_JSON};

/// At most `cap` windows per class, spread evenly over each class's windows
/// in order (deterministic, as [`EvenSpread`] picks them), class by class;
/// `None` keeps all, in their order.
pub fn cap_per_class(windows: Vec<LabelledWindow>, cap: Option<usize>) -> Vec<LabelledWindow> {
    let Some(cap) = cap else {
        return windows;
    };
    let mut counts = [0; NUM_CLASSES];
    for w in &windows {
        if let Some(n) = counts.get_mut(w.label) {
            *n += 1;
        }
    }
    let mut capped = CapPerClass::new(counts, cap);
    for w in windows {
        // The windows beyond the cap are not wanted here.
        let _ = capped.offer(w);
    }
    capped.into_windows()
}

/// Which of a class's `n` windows [`cap_per_class`] keeps, decided one
/// window at a time in their order: all when `n <= cap`, else those at the
/// indices floor(j·n/cap), j < cap (strictly increasing since n > cap).
///
/// # Examples
/// ```
/// use intent_sim::builtin::EvenSpread;
/// let mut s = EvenSpread::new(10, 4);
/// let kept: Vec<usize> = (0..10).filter(|_| s.keep_next()).collect();
/// assert_eq!(kept, [0, 2, 5, 7]);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvenSpread {
    n: usize,
    cap: usize,
    seen: usize,
    kept: usize,
}

impl EvenSpread {
    /// The choice among `n` windows with at most `cap` kept.
    pub fn new(n: usize, cap: usize) -> Self {
        Self {
            n,
            cap,
            seen: 0,
            kept: 0,
        }
    }

    /// Whether the next window is kept.
    pub fn keep_next(&mut self) -> bool {
        let i = self.seen;
        self.seen += 1;
        let keep =
            self.n <= self.cap || (self.kept < self.cap && i == self.kept * self.n / self.cap);
        self.kept += usize::from(keep);
        keep
    }

    /// Windows told so far.
    pub fn seen(&self) -> usize {
        self.seen
    }
}

/// [`cap_per_class`] over windows offered one at a time, with each class's
/// number of windows known beforehand (from a first pass over the same
/// windows): only the kept windows are held.
#[derive(Clone, Debug)]
pub struct CapPerClass {
    spread: [EvenSpread; NUM_CLASSES],
    kept: [Vec<LabelledWindow>; NUM_CLASSES],
}

impl CapPerClass {
    /// At most `cap` of the `counts[c]` windows of each class c.
    pub fn new(counts: [usize; NUM_CLASSES], cap: usize) -> Self {
        Self {
            spread: counts.map(|n| EvenSpread::new(n, cap)),
            kept: Default::default(),
        }
    }

    /// Keeps `w` if it is one [`cap_per_class`] picks, else hands it back
    /// (the windows beyond the cap, for a calibration held out from
    /// training); a label that is not a class is dropped.
    pub fn offer(&mut self, w: LabelledWindow) -> Option<LabelledWindow> {
        let (Some(spread), Some(kept)) = (self.spread.get_mut(w.label), self.kept.get_mut(w.label))
        else {
            return None;
        };
        if spread.keep_next() {
            kept.push(w);
            None
        } else {
            Some(w)
        }
    }

    /// Windows offered so far per class.
    pub fn offered(&self) -> [usize; NUM_CLASSES] {
        self.spread.map(|s| s.seen())
    }

    /// The kept windows, class by class, each class's in the order offered.
    pub fn into_windows(self) -> Vec<LabelledWindow> {
        self.kept.into_iter().flatten().collect()
    }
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
