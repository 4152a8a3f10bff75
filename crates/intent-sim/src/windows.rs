//! Labelled windows of the 100 Hz velocity components, for training and
//! testing the recogniser.
//!
//! A window spans the samples of `frames` PSD frames of `frame_len` samples
//! with hop `frame_hop` (paper §3.1: 16 samples, 50 % overlap), i.e.
//! `(frames − 1)·frame_hop + frame_len` samples. Windows start every
//! `stride` samples. Each window's label is the ground-truth class covering
//! most of its samples (ties go to the lower class index); a window holding
//! more than one class is flagged `straddles`. Following SPEC §4, straddling
//! windows belong in the online evaluation, not in the balanced training set.

use crate::operator::NUM_CLASSES;

/// Shape of the windows to cut.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct WindowSpec {
    /// Samples per PSD frame (paper: 16).
    pub frame_len: usize,
    /// Samples between frame starts (paper: 8).
    pub frame_hop: usize,
    /// Frames per window (W).
    pub frames: usize,
    /// Samples between window starts.
    pub stride: usize,
}

impl WindowSpec {
    /// Windows of `frames` paper frames (16 samples, hop 8), one window
    /// every frame hop.
    pub fn paper(frames: usize) -> Self {
        WindowSpec {
            frame_len: 16,
            frame_hop: 8,
            frames,
            stride: 8,
        }
    }

    /// The windows a recogniser of `config` scores: W frames of its
    /// framing, one window every frame hop. Every window of training and
    /// evaluation is cut with this shape.
    pub fn for_recognizer(config: &intent_core::recognizer::RecognizerConfig) -> Self {
        WindowSpec {
            frame_len: config.framing.frame_len(),
            frame_hop: config.framing.hop(),
            frames: config.window,
            stride: config.framing.hop(),
        }
    }

    /// Samples covered by one window.
    pub fn samples(&self) -> usize {
        self.frames.saturating_sub(1) * self.frame_hop + self.frame_len
    }
}

/// Which windows train the class models, and the label each trains.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WindowLabels {
    /// Only windows of one class, with that class (SPEC §4: the balanced
    /// training set of the paper's table; straddling windows are left out).
    #[default]
    Pure,
    /// Every window, with the label of its last sample: the label the
    /// online decision at that sample is scored against. A window that
    /// straddles a change trains the class being entered, so the models
    /// learn how the start of a phase looks behind the end of the last one.
    Last,
}

impl WindowLabels {
    /// The training label of window `w` cut from `labels` (the labels of
    /// the samples it was cut from, indexed as `w.start`), or `None` when
    /// it is not trained on.
    pub fn label_of(self, w: &LabelledWindow, labels: &[usize]) -> Option<usize> {
        match self {
            WindowLabels::Pure => (!w.straddles).then_some(w.label),
            WindowLabels::Last => labels
                .get(w.start + w.parallel.len().checked_sub(1)?)
                .copied(),
        }
    }
}

/// Why windows could not be cut.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum WindowError {
    /// A size in the spec is zero.
    #[error("window spec: {0} must be >= 1")]
    ZeroSize(&'static str),
    /// The input slices differ in length.
    #[error("length mismatch: {what} has {actual} samples, labels have {expected}")]
    LengthMismatch {
        /// Which slice.
        what: &'static str,
        /// Its length.
        actual: usize,
        /// The labels' length.
        expected: usize,
    },
    /// A label is not a class index.
    #[error("labels[{index}] = {label} is not a class index (< {NUM_CLASSES})")]
    BadLabel {
        /// Position of the label.
        index: usize,
        /// Its value.
        label: usize,
    },
}

/// One labelled window.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct LabelledWindow {
    /// Index of its first sample.
    pub start: usize,
    /// The majority class.
    pub label: usize,
    /// Fraction of its samples in the majority class.
    pub majority: f64,
    /// It holds samples of more than one class.
    pub straddles: bool,
    /// v_p over the window, m/s.
    pub parallel: Vec<f64>,
    /// v_o over the window, m/s.
    pub orthogonal: Vec<f64>,
    /// The recogniser's goal progress at the window's last sample
    /// ([`intent_core::progress::GoalProgress`]), when the cutter saw the
    /// samples before the window ([`cut_windows`] did not: `None`).
    pub goal_progress: Option<f64>,
}

/// Cuts windows from the per-sample components `parallel`, `orthogonal`
/// (m/s) and class `labels`, all of one length. A signal shorter than one
/// window gives none.
///
/// # Errors
/// [`WindowError`] for a zero size in `spec`, slices of different lengths or
/// a label ≥ [`NUM_CLASSES`].
pub fn cut_windows(
    parallel: &[f64],
    orthogonal: &[f64],
    labels: &[usize],
    spec: &WindowSpec,
) -> Result<Vec<LabelledWindow>, WindowError> {
    for (name, v) in [
        ("frame_len", spec.frame_len),
        ("frame_hop", spec.frame_hop),
        ("frames", spec.frames),
        ("stride", spec.stride),
    ] {
        if v == 0 {
            return Err(WindowError::ZeroSize(name));
        }
    }
    for (what, v) in [
        ("parallel", parallel.len()),
        ("orthogonal", orthogonal.len()),
    ] {
        if v != labels.len() {
            return Err(WindowError::LengthMismatch {
                what,
                actual: v,
                expected: labels.len(),
            });
        }
    }
    if let Some((index, &label)) = labels.iter().enumerate().find(|(_, &l)| l >= NUM_CLASSES) {
        return Err(WindowError::BadLabel { index, label });
    }
    let len = spec.samples();
    let mut out = Vec::new();
    let mut start = 0;
    while start + len <= labels.len() {
        let mut counts = [0usize; NUM_CLASSES];
        for &l in &labels[start..start + len] {
            counts[l] += 1;
        }
        let (label, &count) = counts
            .iter()
            .enumerate()
            .rev()
            .max_by_key(|(_, &c)| c)
            .unwrap_or((0, &0));
        out.push(LabelledWindow {
            start,
            label,
            majority: count as f64 / len as f64,
            straddles: count < len,
            parallel: parallel[start..start + len].to_vec(),
            orthogonal: orthogonal[start..start + len].to_vec(),
            goal_progress: None,
        });
        start += spec.stride;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Following for 20 samples, then aligning for 20, cut into windows of
    /// 10 samples every 2.
    fn cut() -> (Vec<usize>, Vec<LabelledWindow>) {
        let labels: Vec<usize> = (0..40).map(|i| usize::from(i >= 20)).collect();
        let v: Vec<f64> = (0..40).map(f64::from).collect();
        let spec = WindowSpec {
            frame_len: 8,
            frame_hop: 2,
            frames: 2,
            stride: 2,
        };
        let windows = cut_windows(&v, &v, &labels, &spec).unwrap();
        (labels, windows)
    }

    #[test]
    fn pure_windows_leave_out_those_that_straddle_a_change() {
        let (labels, windows) = cut();
        let kept: Vec<(usize, usize)> = windows
            .iter()
            .filter_map(|w| {
                WindowLabels::Pure
                    .label_of(w, &labels)
                    .map(|l| (w.start, l))
            })
            .collect();
        // Starts 0..=10 lie in following, 20..=30 in aligning.
        let expected: Vec<(usize, usize)> = (0..=10)
            .step_by(2)
            .map(|s| (s, 0))
            .chain((20..=30).step_by(2).map(|s| (s, 1)))
            .collect();
        assert_eq!(kept, expected);
    }

    #[test]
    fn last_sample_labels_keep_every_window_with_the_class_it_ends_in() {
        let (labels, windows) = cut();
        let kept: Vec<(usize, usize)> = windows
            .iter()
            .filter_map(|w| {
                WindowLabels::Last
                    .label_of(w, &labels)
                    .map(|l| (w.start, l))
            })
            .collect();
        assert_eq!(kept.len(), windows.len());
        for (start, label) in kept {
            // The last sample is start + 9: aligning from sample 20 on.
            assert_eq!(label, usize::from(start + 9 >= 20), "window at {start}");
        }
        // A straddling window ending in aligning trains aligning, where its
        // majority is following.
        let w = windows.iter().find(|w| w.start == 12).unwrap();
        assert!(w.straddles && w.label == 0);
        assert_eq!(WindowLabels::Last.label_of(w, &labels), Some(1));
    }
}
