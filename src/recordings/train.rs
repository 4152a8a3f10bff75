//! Training the deployed system on labelled recordings: the velocity
//! components against the reference [`walk`] gives, cut into windows
//! inside runs of labelled samples (windows that straddle a label change
//! are left out), at most `windows_per_class` per class spread evenly;
//! priors are the classes' shares of the labelled samples (one
//! pseudo-sample each); the scene context is learned from the samples'
//! positions when the settings ask for it; the assistance is the
//! settings'.

use intent_core::decompose::decompose_planar;
use intent_core::Vec2;
use intent_sim::builtin;
use intent_sim::deploy::{self, DeploySettings};
use intent_sim::model::IntentModel;
use intent_sim::model::{train_occurring, TrainingWindow};
use intent_sim::operator::{AVOIDING, CLASS_NAMES, NUM_CLASSES};
use intent_sim::scene::Scene;
use intent_sim::windows::{cut_windows, LabelledWindow, WindowSpec};

use super::score::scene_of;
use super::{walk, Input, RecordingError, WalkOptions};

/// What was trained on.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrainInfo {
    /// Windows used, after the cap.
    pub windows: usize,
    /// Labelled samples per class.
    pub label_counts: [usize; NUM_CLASSES],
}

/// Windows and context samples gathered from the recordings.
#[derive(Default)]
struct Gathered {
    windows: Vec<LabelledWindow>,
    /// (position, label, pending goal) of every labelled sample with a position.
    samples: Vec<(Vec2, usize, Option<usize>)>,
    label_counts: [usize; NUM_CLASSES],
    scene: Option<Scene>,
    /// Some recording has no scene, or a scene with an obstacle: avoiding
    /// can occur.
    avoiding_can_occur: bool,
}

/// The current run of labelled samples.
#[derive(Default)]
struct Run {
    parallel: Vec<f64>,
    orthogonal: Vec<f64>,
    labels: Vec<usize>,
}

impl Run {
    fn flush(
        &mut self,
        spec: &WindowSpec,
        out: &mut Vec<LabelledWindow>,
    ) -> Result<(), RecordingError> {
        let w = cut_windows(&self.parallel, &self.orthogonal, &self.labels, spec)
            .map_err(|e| RecordingError::Invalid(format!("cutting windows: {e}")))?;
        out.extend(w.into_iter().filter(|w| !w.straddles));
        self.parallel.clear();
        self.orthogonal.clear();
        self.labels.clear();
        Ok(())
    }
}

fn gather(
    input: &Input,
    o: &WalkOptions,
    spec: &WindowSpec,
    g: &mut Gathered,
    warn: &mut dyn FnMut(String),
) -> Result<(), RecordingError> {
    let scene = scene_of(input)?;
    g.avoiding_can_occur |= scene.as_ref().is_none_or(|s| !s.obstacles.is_empty());
    if g.scene.is_none() {
        g.scene.clone_from(&scene);
    }
    let input = Input {
        scene,
        ..input.clone()
    };
    let mut run = Run::default();
    let info = walk(
        &input,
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
                run.flush(spec, &mut g.windows)?;
            }
            match l.label.map(usize::from).filter(|&c| c < NUM_CLASSES) {
                Some(label) => {
                    run.parallel.push(c.parallel);
                    run.orthogonal.push(c.orthogonal);
                    run.labels.push(label);
                    g.label_counts[label] += 1;
                    if let Some(p) = position {
                        g.samples.push((p, label, pending));
                    }
                }
                None => run.flush(spec, &mut g.windows)?,
            }
            Ok(())
        },
    )?;
    run.flush(spec, &mut g.windows)?;
    let name = input.path.display();
    info.warnings
        .iter()
        .for_each(|w| warn(format!("{name}: {w}")));
    if input.scene.is_none() && o.recording.dims == crate::log::Dims::Two {
        warn(format!(
            "{name}: no scene: velocity components taken against the heading (an approximation)"
        ));
    }
    Ok(())
}

/// The class models of `windows`, and which classes can occur: every
/// class but avoiding always, avoiding when `avoiding_can_occur` (some
/// recording has an obstacle in its scene, or no scene). A class that can
/// occur must have a window; one that cannot gets the placeholder of
/// [`intent_sim::model::train_occurring`] and prior 0 (never decided).
fn train_present(
    windows: &[LabelledWindow],
    settings: &DeploySettings,
    seed: u64,
    avoiding_can_occur: bool,
) -> Result<(IntentModel, [bool; NUM_CLASSES]), RecordingError> {
    let mut present = [true; NUM_CLASSES];
    present[AVOIDING] = avoiding_can_occur;
    let views: Vec<TrainingWindow<'_>> = windows
        .iter()
        .map(|w| TrainingWindow {
            parallel: &w.parallel,
            orthogonal: &w.orthogonal,
            label: w.label,
        })
        .collect();
    let model = train_occurring(
        &views,
        &CLASS_NAMES,
        &present,
        &settings.train_settings(seed),
    )?;
    Ok((model, present))
}

/// Trains the deployed system of `settings` on labelled `inputs` (module
/// docs), with `seed` for the codebooks and HMMs; `warn` gets each
/// recording's warnings (prefixed with its path) as it is read.
///
/// # Errors
/// Reading or labelling errors naming the recording; no window for a
/// class; the model's own checks.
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
    let mut g = Gathered::default();
    for input in inputs {
        gather(input, &o, &spec, &mut g, warn)?;
    }
    let windows = builtin::cap_per_class(g.windows, Some(settings.windows_per_class));
    let (mut model, present) = train_present(&windows, settings, seed, g.avoiding_can_occur)?;
    // Priors: the classes' shares of the labelled samples, one
    // pseudo-sample each; 0 for a class that cannot occur (never decided).
    let share = |c: usize| {
        if present[c] {
            (g.label_counts[c] + 1) as f64
        } else {
            0.0
        }
    };
    let total: f64 = (0..NUM_CLASSES).map(share).sum();
    model.priors = (0..NUM_CLASSES).map(|c| share(c) / total).collect();
    model.assistance = settings.assistance;
    model.context = deploy::context_settings(
        settings.context,
        &settings.train.recognizer,
        g.scene.as_ref(),
        g.samples.into_iter(),
    )
    .map_err(|e| RecordingError::Invalid(format!("context: {e}")))?;
    model.validate()?;
    Ok((
        model,
        TrainInfo {
            windows: windows.len(),
            label_counts: g.label_counts,
        },
    ))
}
