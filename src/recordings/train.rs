//! Training the deployed system on labelled recordings: the velocity
//! components against the reference [`walk`] gives, cut into windows
//! inside runs of labelled samples (windows that straddle a label change
//! are left out), at most `windows_per_class` per class spread evenly;
//! the recordings are read twice, so that only the kept windows are ever
//! held: the first pass counts each class's windows, the second keeps the
//! ones the cap picks ([`intent_sim::builtin::CapPerClass`]) and counts the
//! context table; priors are the classes' shares of the labelled samples (one
//! pseudo-sample each); the scene context is learned from the samples'
//! positions when the settings ask for it; the assistance is the
//! settings'. With the settings' `unknown` calibration, the windows beyond
//! the cap are held out (at most the cap per class again, spread evenly
//! over them) and the rule's threshold is calibrated on them, each class
//! weighted equally, as the simulated training calibrates on its windows
//! beyond the training set ([`intent_sim::unknown::calibrate`]).

use intent_core::decompose::{decompose_planar, Components};
use intent_core::progress::GoalProgress;
use intent_core::recognizer::{RecognizerConfig, UnknownRule};
use intent_core::Vec2;
use intent_sim::builtin::CapPerClass;
use intent_sim::deploy::{ContextSamples, DeploySettings, UnknownCalibration};
use intent_sim::model::IntentModel;
use intent_sim::model::{train_occurring, TrainingWindow};
use intent_sim::operator::{AVOIDING, CLASS_NAMES, NUM_CLASSES};
use intent_sim::scene::Scene;
use intent_sim::unknown::{calibrate, KnownWindow};
use intent_sim::windows::{cut_windows, LabelledWindow, WindowLabels, WindowSpec};

use super::score::scene_of;
use super::{walk, Input, RecordingError, WalkInfo, WalkOptions};

/// What was trained on.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrainInfo {
    /// Windows used, after the cap.
    pub windows: usize,
    /// Labelled samples per class.
    pub label_counts: [usize; NUM_CLASSES],
    /// Windows per class held out from training for the `unknown` rule's
    /// calibration (all zero without one).
    pub held_out: [usize; NUM_CLASSES],
}

/// What the first pass over the recordings finds.
#[derive(Default)]
struct Survey {
    /// The recordings with their scenes resolved.
    inputs: Vec<Input>,
    /// Windows per class that do not straddle a label change.
    windows: [usize; NUM_CLASSES],
    label_counts: [usize; NUM_CLASSES],
    /// The first recording's scene that has one: the learned context's.
    scene: Option<Scene>,
    /// Some recording has no scene, or a scene with an obstacle: avoiding
    /// can occur.
    avoiding_can_occur: bool,
}

/// The current run of labelled samples. It is cut as it grows, so a long
/// run holds at most [`Run::CHUNK`] samples beyond one window.
#[derive(Default)]
struct Run {
    parallel: Vec<f64>,
    orthogonal: Vec<f64>,
    labels: Vec<usize>,
    /// The recogniser's goal progress after each sample (its tracker runs
    /// over every sample of the segment, labelled or not).
    progress: Vec<f64>,
    /// Samples of the run already cut and dropped: window starts count
    /// from the run's first sample, as if it had been cut whole.
    dropped: usize,
    /// Which windows are handed out, with which label.
    labelling: WindowLabels,
}

impl Run {
    /// Samples held beyond one window before they are cut.
    const CHUNK: usize = 4096;

    fn push(
        &mut self,
        (c, progress): (Components, f64),
        label: usize,
        spec: &WindowSpec,
        out: &mut dyn FnMut(LabelledWindow),
    ) -> Result<(), RecordingError> {
        self.parallel.push(c.parallel);
        self.orthogonal.push(c.orthogonal);
        self.labels.push(label);
        self.progress.push(progress);
        if self.labels.len() >= spec.samples() + Self::CHUNK {
            self.cut(spec, out)?;
        }
        Ok(())
    }

    /// Hands the windows held so far that do not straddle to `out`, and
    /// drops the samples before the next window's start.
    fn cut(
        &mut self,
        spec: &WindowSpec,
        out: &mut dyn FnMut(LabelledWindow),
    ) -> Result<(), RecordingError> {
        let windows = cut_windows(&self.parallel, &self.orthogonal, &self.labels, spec)
            .map_err(|e| RecordingError::Invalid(format!("cutting windows: {e}")))?;
        let labelling = self.labelling;
        // The next window starts one stride after the last cut; a stride
        // (the hop) is at most a frame, so that start is among the samples
        // held.
        let next = (windows.len() * spec.stride).min(self.labels.len());
        for mut w in windows {
            let Some(label) = labelling.label_of(&w, &self.labels) else {
                continue;
            };
            w.label = label;
            w.goal_progress = self.progress.get(w.start + spec.samples() - 1).copied();
            w.start += self.dropped;
            out(w);
        }
        self.parallel.drain(..next);
        self.orthogonal.drain(..next);
        self.labels.drain(..next);
        self.progress.drain(..next);
        self.dropped += next;
        Ok(())
    }

    /// Cuts what is left and starts a new run.
    fn flush(
        &mut self,
        spec: &WindowSpec,
        out: &mut dyn FnMut(LabelledWindow),
    ) -> Result<(), RecordingError> {
        self.cut(spec, out)?;
        *self = Self {
            labelling: self.labelling,
            ..Self::default()
        };
        Ok(())
    }
}

/// Walks `input` (its scene resolved): each window of its runs of labelled
/// samples that does not straddle a label change goes to `window` (with
/// the goal progress a recogniser of `config` holds at its last sample:
/// that of its latest whole block, counted from where the recording's
/// segment starts), and each labelled sample's (class,
/// position m, pending goal) to `sample`.
pub(super) fn walk_labelled(
    input: &Input,
    (o, config): (&WalkOptions, &RecognizerConfig),
    (spec, labelling): (&WindowSpec, WindowLabels),
    window: &mut dyn FnMut(LabelledWindow),
    sample: &mut dyn FnMut(usize, Option<Vec2>, Option<usize>),
) -> Result<WalkInfo, RecordingError> {
    let mut run = Run {
        labelling,
        ..Run::default()
    };
    let mut progress = GoalProgress::for_recognizer(config);
    let info = walk(
        input,
        o,
        |w| {
            Ok((
                decompose_planar(w.velocity, w.reference),
                w.position,
                w.pending,
            ))
        },
        |l| {
            let (c, position, pending) = l.item;
            if l.segment_start {
                run.flush(spec, window)?;
                progress.reset();
            }
            progress.push(c.parallel, c.orthogonal);
            match l.label.map(usize::from).filter(|&c| c < NUM_CLASSES) {
                Some(label) => {
                    run.push((c, progress.value()), label, spec, window)?;
                    sample(label, position, pending);
                }
                None => run.flush(spec, window)?,
            }
            Ok(())
        },
    )?;
    run.flush(spec, window)?;
    Ok(info)
}

/// The first pass: each recording's scene, its warnings (to `warn`), the
/// labelled samples and surviving windows per class.
fn survey(
    inputs: &[Input],
    (o, config): (&WalkOptions, &RecognizerConfig),
    spec: (&WindowSpec, WindowLabels),
    warn: &mut dyn FnMut(String),
) -> Result<Survey, RecordingError> {
    let mut s = Survey::default();
    for input in inputs {
        let scene = scene_of(input)?;
        s.avoiding_can_occur |= scene.as_ref().is_none_or(|s| !s.obstacles.is_empty());
        if s.scene.is_none() {
            s.scene.clone_from(&scene);
        }
        let input = Input {
            scene,
            ..input.clone()
        };
        let (windows, labels) = (&mut s.windows, &mut s.label_counts);
        let info = walk_labelled(
            &input,
            (o, config),
            spec,
            &mut |w| windows[w.label] += 1,
            &mut |label, _, _| labels[label] += 1,
        )?;
        let name = input.path.display();
        info.warnings
            .iter()
            .for_each(|w| warn(format!("{name}: {w}")));
        if input.scene.is_none() && o.recording.dims == crate::log::Dims::Two {
            warn(format!(
                "{name}: no scene: velocity components taken against the heading (an approximation)"
            ));
        }
        s.inputs.push(input);
    }
    Ok(s)
}

/// The windows of the second pass: those to train on, and those held out.
struct Kept {
    /// What [`intent_sim::builtin::cap_per_class`] keeps, class by class.
    training: Vec<LabelledWindow>,
    /// Of the windows beyond the cap, at most `held_out_cap` per class
    /// spread evenly over them (the same rule), class by class.
    held_out: Vec<LabelledWindow>,
}

/// The choice of [`Kept`] among windows offered one at a time, with each
/// class's number of windows known beforehand.
struct Split {
    training: CapPerClass,
    held_out: CapPerClass,
}

impl Split {
    /// At most `cap` of each class's `counts[c]` windows to train on, and
    /// at most `held_out_cap` of the rest held out.
    fn new(counts: [usize; NUM_CLASSES], cap: usize, held_out_cap: usize) -> Self {
        Self {
            training: CapPerClass::new(counts, cap),
            held_out: CapPerClass::new(counts.map(|n| n.saturating_sub(cap)), held_out_cap),
        }
    }

    fn offer(&mut self, w: LabelledWindow) {
        if let Some(beyond) = self.training.offer(w) {
            // Beyond the held-out cap as well: not wanted.
            let _ = self.held_out.offer(beyond);
        }
    }

    /// Windows offered so far per class.
    fn offered(&self) -> [usize; NUM_CLASSES] {
        self.training.offered()
    }

    fn into_kept(self) -> Kept {
        Kept {
            training: self.training.into_windows(),
            held_out: self.held_out.into_windows(),
        }
    }
}

/// The second pass: the windows [`intent_sim::builtin::cap_per_class`]
/// keeps of the ones `s` counted, the held-out windows ([`Kept`]; none for
/// a `held_out_cap` of 0), and the samples counted into `context`.
fn keep(
    s: &Survey,
    (o, config): (&WalkOptions, &RecognizerConfig),
    spec: (&WindowSpec, WindowLabels),
    (cap, held_out_cap): (usize, usize),
    context: &mut ContextSamples,
) -> Result<Kept, RecordingError> {
    let mut split = Split::new(s.windows, cap, held_out_cap);
    for input in &s.inputs {
        walk_labelled(
            input,
            (o, config),
            spec,
            &mut |w| split.offer(w),
            &mut |label, position, pending| {
                if let Some(p) = position {
                    context.add(p, label, pending);
                }
            },
        )?;
    }
    if split.offered() != s.windows {
        return Err(RecordingError::Invalid(
            "the recordings changed while they were read for training".into(),
        ));
    }
    Ok(split.into_kept())
}

/// The `unknown` rule of `calibration` for `model`, calibrated on
/// `held_out` (module docs).
fn calibrated_rule(
    model: &IntentModel,
    calibration: UnknownCalibration,
    held_out: &[LabelledWindow],
) -> Result<UnknownRule, RecordingError> {
    if held_out.is_empty() {
        return Err(RecordingError::Invalid(
            "unknown: no window is left beyond --windows-per-class to calibrate the rule on; \
             lower --windows-per-class below the smallest class's windows, or record more"
                .into(),
        ));
    }
    let views: Vec<KnownWindow<'_>> = held_out
        .iter()
        .map(|w| KnownWindow {
            parallel: &w.parallel,
            orthogonal: &w.orthogonal,
            // Every window of the second pass has it; NaN is left out.
            goal_progress: w.goal_progress.unwrap_or(f64::NAN),
        })
        .collect();
    let classes: Vec<usize> = held_out.iter().map(|w| w.label).collect();
    Ok(calibrate(
        model,
        calibration.statistic,
        &views,
        &classes,
        calibration.false_rejection,
    )?)
}

/// Which classes are trained: those with a window, avoiding only where it
/// can occur (`avoiding_can_occur`: some recording has an obstacle in its
/// scene, or no scene). Every other class gets the placeholder of
/// [`intent_sim::model::train_occurring`] and prior 0 (never decided); one
/// that could occur but has no window is named to `warn`.
///
/// # Errors
/// [`RecordingError::Invalid`] when fewer than two classes have a window.
fn trained_classes(
    windows: &[usize; NUM_CLASSES],
    avoiding_can_occur: bool,
    warn: &mut dyn FnMut(String),
) -> Result<[bool; NUM_CLASSES], RecordingError> {
    let mut present = [false; NUM_CLASSES];
    for (c, name) in CLASS_NAMES.iter().enumerate() {
        let can_occur = c != AVOIDING || avoiding_can_occur;
        present[c] = can_occur && windows[c] > 0;
        if can_occur && !present[c] {
            warn(format!(
                "class {c} ({name}) has no training window: it is left out (a placeholder of prior 0, never decided)"
            ));
        }
    }
    let trained: Vec<&str> = (0..NUM_CLASSES)
        .filter(|&c| present[c])
        .map(|c| CLASS_NAMES[c])
        .collect();
    if trained.len() < 2 {
        return Err(RecordingError::Invalid(format!(
            "training needs windows of at least two classes; the labels give {} ({})",
            trained.len(),
            if trained.is_empty() {
                "none".to_string()
            } else {
                trained.join(", ")
            }
        )));
    }
    Ok(present)
}

/// The class models of `windows` over the classes `present`.
fn train_present(
    windows: &[LabelledWindow],
    settings: &DeploySettings,
    seed: u64,
    present: &[bool; NUM_CLASSES],
) -> Result<IntentModel, RecordingError> {
    let views: Vec<TrainingWindow<'_>> = windows
        .iter()
        .map(|w| TrainingWindow {
            parallel: &w.parallel,
            orthogonal: &w.orthogonal,
            label: w.label,
        })
        .collect();
    Ok(train_occurring(
        &views,
        &CLASS_NAMES,
        present,
        &settings.train_settings(seed),
    )?)
}

/// Trains the deployed system of `settings` on labelled `inputs` (module
/// docs), with `seed` for the codebooks and HMMs; `warn` gets each
/// recording's warnings (prefixed with its path) as it is read.
///
/// # Errors
/// Reading or labelling errors naming the recording; fewer than two
/// classes with a window; the model's own checks.
pub fn train_on_recordings(
    inputs: &[Input],
    settings: &DeploySettings,
    o: &WalkOptions,
    seed: u64,
    warn: &mut dyn FnMut(String),
) -> Result<(IntentModel, TrainInfo), RecordingError> {
    let mut o = o.clone();
    o.recording.rate_hz = settings.train.recognizer.sample_rate_hz;
    let spec = WindowSpec::for_recognizer(&settings.train.recognizer);
    let recognizer = &settings.train.recognizer;
    let spec = (&spec, settings.window_labels);
    let s = survey(inputs, (&o, recognizer), spec, warn)?;
    let present = trained_classes(&s.windows, s.avoiding_can_occur, warn)?;
    let mut context = ContextSamples::new(settings.context, s.scene.as_ref());
    let cap = settings.windows_per_class;
    let held_out_cap = if settings.unknown.is_some() { cap } else { 0 };
    let kept = keep(
        &s,
        (&o, recognizer),
        spec,
        (cap, held_out_cap),
        &mut context,
    )?;
    let windows = kept.training;
    let mut model = train_present(&windows, settings, seed, &present)?;
    // Priors: the classes' shares of the labelled samples, one
    // pseudo-sample each; 0 for a class that cannot occur (never decided).
    let share = |c: usize| {
        if present[c] {
            (s.label_counts[c] + 1) as f64
        } else {
            0.0
        }
    };
    let total: f64 = (0..NUM_CLASSES).map(share).sum();
    model.priors = (0..NUM_CLASSES).map(|c| share(c) / total).collect();
    model.assistance = settings.assistance;
    model.context = context
        .settings(&settings.train.recognizer)
        .map_err(|e| RecordingError::Invalid(format!("context: {e}")))?;
    let mut held_out = [0; NUM_CLASSES];
    for w in &kept.held_out {
        held_out[w.label] += 1;
    }
    model.recognizer.still = settings.still;
    if let Some(calibration) = settings.unknown {
        model.recognizer.unknown = Some(calibrated_rule(&model, calibration, &kept.held_out)?);
        for (c, name) in CLASS_NAMES.iter().enumerate() {
            if held_out[c] == 0 && s.windows[c] > 0 {
                warn(format!(
                    "unknown: no {name} window is left beyond --windows-per-class ({cap}): \
                     the rule is calibrated without {name}"
                ));
            }
        }
    }
    model.validate()?;
    Ok((
        model,
        TrainInfo {
            windows: windows.len(),
            label_counts: s.label_counts,
            held_out,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use intent_sim::builtin::cap_per_class;
    use proptest::prelude::*;

    /// Components of sample `i`: distinct per sample, so a window taken
    /// from the wrong place shows.
    fn components(i: usize) -> Components {
        Components {
            parallel: i as f64,
            orthogonal: -(i as f64) * 0.5,
        }
    }

    /// The windows of one run of `labels`, cut whole and capped by
    /// [`cap_per_class`].
    fn cut_whole(labels: &[usize], spec: &WindowSpec, cap: usize) -> Vec<LabelledWindow> {
        let (parallel, orthogonal): (Vec<f64>, Vec<f64>) = (0..labels.len())
            .map(|i| (components(i).parallel, components(i).orthogonal))
            .unzip();
        let all = cut_windows(&parallel, &orthogonal, labels, spec).unwrap();
        cap_per_class(
            all.into_iter().filter(|w| !w.straddles).collect(),
            Some(cap),
        )
    }

    /// The windows of one run of `labels`, cut whole: those the cap keeps,
    /// and of the rest what `cap_per_class` keeps at `held_out_cap`.
    fn cut_whole_split(
        labels: &[usize],
        spec: &WindowSpec,
        cap: usize,
        held_out_cap: usize,
    ) -> (Vec<LabelledWindow>, Vec<LabelledWindow>) {
        let (parallel, orthogonal): (Vec<f64>, Vec<f64>) = (0..labels.len())
            .map(|i| (components(i).parallel, components(i).orthogonal))
            .unzip();
        let all: Vec<LabelledWindow> = cut_windows(&parallel, &orthogonal, labels, spec)
            .unwrap()
            .into_iter()
            .filter(|w| !w.straddles)
            .collect();
        let training = cap_per_class(all.clone(), Some(cap));
        let rest: Vec<LabelledWindow> = all
            .into_iter()
            .filter(|w| !training.iter().any(|t| t.start == w.start))
            .collect();
        (training, cap_per_class(rest, Some(held_out_cap)))
    }

    /// The same run through [`Run`] twice: counting, then keeping
    /// (training windows, held-out windows). Each sample's goal progress
    /// is its index, so every window must carry its last sample's (checked,
    /// then cleared to compare with [`cut_windows`]).
    fn two_passes(
        labels: &[usize],
        spec: &WindowSpec,
        cap: usize,
        held_out_cap: usize,
    ) -> (Vec<LabelledWindow>, Vec<LabelledWindow>) {
        let feed = |out: &mut dyn FnMut(LabelledWindow)| {
            let mut checked = |mut w: LabelledWindow| {
                let last = w.start + spec.samples() - 1;
                assert_eq!(w.goal_progress, Some(last as f64));
                w.goal_progress = None;
                out(w);
            };
            let mut run = Run::default();
            for (i, &label) in labels.iter().enumerate() {
                run.push((components(i), i as f64), label, spec, &mut checked)
                    .unwrap();
            }
            run.flush(spec, &mut checked).unwrap();
        };
        let mut counts = [0; NUM_CLASSES];
        feed(&mut |w| counts[w.label] += 1);
        let mut split = Split::new(counts, cap, held_out_cap);
        feed(&mut |w| split.offer(w));
        assert_eq!(split.offered(), counts);
        let kept = split.into_kept();
        (kept.training, kept.held_out)
    }

    /// The labels of consecutive stretches of (class, samples).
    fn labels_of(stretches: &[(usize, usize)]) -> Vec<usize> {
        stretches
            .iter()
            .flat_map(|&(c, n)| std::iter::repeat_n(c, n))
            .collect()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]

        /// Runs long enough to be cut in several chunks, with caps below,
        /// at and above the classes' counts.
        #[test]
        fn two_passes_keep_what_cap_per_class_keeps(
            stretches in prop::collection::vec((0..NUM_CLASSES, 1usize..3000), 1..10),
            cap in 0usize..600,
            frames in 1usize..5,
        ) {
            let labels = labels_of(&stretches);
            let spec = WindowSpec::paper(frames);
            let (training, held_out) = two_passes(&labels, &spec, cap, 0);
            prop_assert_eq!(training, cut_whole(&labels, &spec, cap));
            prop_assert!(held_out.is_empty());
        }

        /// The held-out windows are the cap's rule applied to the windows
        /// the training cap leaves, none of them a training window.
        #[test]
        fn held_out_windows_are_the_even_spread_of_those_beyond_the_cap(
            stretches in prop::collection::vec((0..NUM_CLASSES, 1usize..2000), 1..8),
            cap in 0usize..300,
            held_out_cap in 1usize..300,
            frames in 1usize..5,
        ) {
            let labels = labels_of(&stretches);
            let spec = WindowSpec::paper(frames);
            let (training, held_out) = two_passes(&labels, &spec, cap, held_out_cap);
            let (want_training, want_held_out) = cut_whole_split(&labels, &spec, cap, held_out_cap);
            prop_assert!(held_out.iter().all(|h| !training.iter().any(|t| t.start == h.start)));
            prop_assert_eq!(training, want_training);
            prop_assert_eq!(held_out, want_held_out);
        }
    }
}
