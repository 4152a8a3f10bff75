//! Adapting a trained (population) model to one person from a few of their
//! windows: MAP re-estimation of every class model's emission
//! probabilities with the population model as the prior (the core's
//! [`accumulate_emission_counts`] and [`map_emissions`]):
//!
//! b̂_jk = (τ · b_pop,jk + n_jk) / (τ + N_j)
//!
//! for each class, state j, stream and symbol k; n_jk is the expected
//! number of frames in which state j emitted symbol k over the person's
//! windows (forward–backward state posteriors), N_j = Σ_k n_jk the state's
//! expected occupancy, and τ ([`AdaptSettings::prior_weight`]) the
//! population's weight in frames of evidence. Codebooks, start and
//! transition probabilities, priors, the scene context, the `unknown`
//! rule and the assistance stay as they are.
//!
//! - A **labelled** window counts for its class's model only (weight 1).
//! - An **unlabelled** window counts for every class's model, weighted by
//!   its class posterior under the current model: the classifier's
//!   posterior from the class likelihoods and the model's priors
//!   ([`intent_core::hmm::Classifier::classify`], as the recogniser scores
//!   a window), without the scene context's offsets (soft EM; why not
//!   with them: docs/recordings.md, "Adapting to a person"). Hard
//!   self-labelling by the argmax would give a weak class none of the
//!   windows it narrowly loses, and those windows to its rivals; the soft
//!   weights give it its posterior share of each.
//!
//! One E-step by default ([`DEFAULT_ITERATIONS`]): the counts under the
//! population model, then the MAP estimate. With more iterations each
//! E-step runs under the previous iteration's estimate (and recomputes the
//! unlabelled windows' class posteriors under it), while the prior stays
//! the population model's: MAP-EM. Everything is deterministic (windows in
//! the order given, no randomness): the same input gives the same output
//! bit for bit.
//!
//! **τ.** [`DEFAULT_PRIOR_WEIGHT`] = 20 frames: a state's emissions move
//! halfway to the person's own frequencies once 20 frames of their
//! evidence fall in it. At the deployed W = 2 frames a window puts its
//! first frame into state 0 and its second into state 0 or 1, so a class's
//! state 0 is halfway after ten to twenty of its windows, a minute of
//! recording (hundreds of windows) leaves the population a small share,
//! and a class or state the person hardly shows keeps nearly the
//! population's row. The scan that chose it (gains flat from τ = 2 to 20,
//! falling beyond) is in docs/recordings.md, "Adapting to a person". τ = ∞
//! returns the model unchanged, as does an empty set of windows.
//!
//! The adapted model carries one more [`AdaptationInfo`] record
//! ([`IntentModel::adaptations`]); a model returned unchanged gets none.

use intent_core::hmm::{
    accumulate_emission_counts, emission_counts_workspace_len, map_emissions, HmmView, Shape,
    Window,
};

use crate::model::{AdaptationInfo, IntentModel, ModelError};

/// τ of [`AdaptSettings::default`], frames of evidence (module docs); the
/// default of `intent adapt --prior-weight` and of Python's `prior_weight`.
pub const DEFAULT_PRIOR_WEIGHT: f64 = 20.0;

/// MAP-EM iterations of [`AdaptSettings::default`]: one E-step under the
/// population model, then the MAP estimate.
pub const DEFAULT_ITERATIONS: usize = 1;

/// Settings of [`adapt`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptSettings {
    /// τ > 0, the population model's weight in frames of evidence; +∞
    /// keeps the model as it is.
    pub prior_weight: f64,
    /// MAP-EM iterations, ≥ 1.
    pub iterations: usize,
}

impl Default for AdaptSettings {
    fn default() -> Self {
        Self {
            prior_weight: DEFAULT_PRIOR_WEIGHT,
            iterations: DEFAULT_ITERATIONS,
        }
    }
}

impl AdaptSettings {
    /// Checks τ (> 0, not NaN; +∞ allowed) and the iterations (≥ 1).
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming the setting.
    pub fn validate(&self) -> Result<(), ModelError> {
        if self.prior_weight.is_nan() || self.prior_weight <= 0.0 {
            return Err(ModelError::Invalid(format!(
                "prior weight {} must be > 0 (frames of evidence; infinity keeps the model)",
                self.prior_weight
            )));
        }
        if self.iterations == 0 {
            return Err(ModelError::Invalid(
                "adaptation iterations must be >= 1".into(),
            ));
        }
        Ok(())
    }
}

/// One window of the person: the symbol pairs the model's codebooks give
/// it ([`IntentModel::encode_windows`]; T × streams, row-major) and its
/// class, if it is labelled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct AdaptWindow {
    /// Symbols, one tuple per frame.
    pub symbols: Vec<u16>,
    /// Class index; `None`: unlabelled (soft EM over the classes).
    pub label: Option<usize>,
}

/// The emission views of `model`'s class models.
fn emission_views(model: &IntentModel) -> Result<Vec<(Shape<'_>, HmmView<'_>)>, ModelError> {
    model
        .hmms
        .iter()
        .enumerate()
        .map(|(c, h)| {
            let shape = Shape::new(h.n_states, &h.n_symbols)
                .map_err(|e| ModelError::Invalid(format!("hmms[{c}]: {e}")))?;
            let view = HmmView::new(shape, &h.start, &h.transition, &h.emission)
                .map_err(|e| ModelError::Invalid(format!("hmms[{c}]: {e}")))?;
            Ok((shape, view))
        })
        .collect()
}

/// The expected emission counts of every class model of `model` over
/// `windows` (one E-step), with the windows and frames each class got.
struct Counts {
    emission: Vec<Vec<f64>>,
    windows: Vec<f64>,
    frames: Vec<f64>,
}

fn e_step(model: &IntentModel, windows: &[AdaptWindow]) -> Result<Counts, ModelError> {
    let n_classes = model.n_classes();
    let streams = model.hmms.first().map_or(0, |h| h.n_symbols.len());
    let max_states = model.hmms.iter().map(|h| h.n_states).max().unwrap_or(0);
    let max_len = windows
        .iter()
        .map(|w| w.symbols.len() / streams.max(1))
        .max()
        .unwrap_or(0);
    let mut counts = Counts {
        emission: model
            .hmms
            .iter()
            .map(|h| vec![0.0; h.emission.len()])
            .collect(),
        windows: vec![0.0; n_classes],
        frames: vec![0.0; n_classes],
    };
    model.with_views(|rm| -> Result<(), ModelError> {
        let classifier = rm.classifier();
        let views = classifier.models();
        let mut work = vec![0.0; emission_counts_workspace_len(max_states, max_len)];
        let mut score_work = vec![0.0; classifier.workspace_len()];
        let mut lls = vec![0.0; n_classes];
        let mut weights = vec![0.0; n_classes];
        for (i, w) in windows.iter().enumerate() {
            let bad = |e: intent_core::Error| ModelError::Invalid(format!("window {i}: {e}"));
            let window = Window::new(&w.symbols, streams).map_err(bad)?;
            match w.label {
                Some(c) => {
                    weights.fill(0.0);
                    weights[c] = 1.0;
                }
                // Impossible under every class: the posteriors are all zero.
                None => {
                    classifier
                        .classify(&window, &mut score_work, &mut lls, &mut weights)
                        .map_err(bad)?;
                }
            }
            for (c, &weight) in weights.iter().enumerate() {
                if weight == 0.0 {
                    continue;
                }
                let ll = accumulate_emission_counts(
                    &views[c],
                    &window,
                    weight,
                    &mut work,
                    &mut counts.emission[c],
                )
                .map_err(bad)?;
                if ll > f64::NEG_INFINITY {
                    counts.windows[c] += weight;
                    counts.frames[c] += weight * window.len() as f64;
                }
            }
        }
        Ok(())
    })??;
    Ok(counts)
}

/// `model` adapted to the person of `windows` (module docs), with the
/// record it gained; `model` itself, bit for bit, and `None` when there is
/// no window or τ = +∞.
///
/// # Errors
/// [`ModelError::Invalid`] for settings [`AdaptSettings::validate`]
/// refuses, a label that is not a class, or a window the model cannot read
/// (naming the window: no frame, a symbol beyond a codebook); the model's
/// own checks.
pub fn adapt(
    model: &IntentModel,
    windows: &[AdaptWindow],
    settings: &AdaptSettings,
) -> Result<(IntentModel, Option<AdaptationInfo>), ModelError> {
    settings.validate()?;
    model.validate()?;
    let n_classes = model.n_classes();
    if let Some((i, c)) = windows
        .iter()
        .enumerate()
        .find_map(|(i, w)| w.label.filter(|&c| c >= n_classes).map(|c| (i, c)))
    {
        return Err(ModelError::Invalid(format!(
            "window {i}: label {c} is not a class (the model has {n_classes})"
        )));
    }
    let tau = settings.prior_weight;
    if windows.is_empty() || tau == f64::INFINITY {
        return Ok((model.clone(), None));
    }
    let population = emission_views(model)?;
    let mut current = model.clone();
    let mut last = None;
    for _ in 0..settings.iterations {
        let counts = e_step(&current, windows)?;
        for (c, (_, prior)) in population.iter().enumerate() {
            let mut emission = vec![0.0; prior.emission().len()];
            map_emissions(prior, &counts.emission[c], tau, &mut emission)
                .map_err(|e| ModelError::Invalid(format!("hmms[{c}]: adaptation: {e}")))?;
            current.hmms[c].emission = emission;
        }
        last = Some(counts);
    }
    let labelled = windows.iter().filter(|w| w.label.is_some()).count();
    let counts = last.unwrap_or(Counts {
        emission: Vec::new(),
        windows: vec![0.0; n_classes],
        frames: vec![0.0; n_classes],
    });
    let info = AdaptationInfo {
        prior_weight: tau,
        iterations: settings.iterations,
        labelled_windows: labelled,
        unlabelled_windows: windows.len() - labelled,
        windows_per_class: counts.windows,
        frames_per_class: counts.frames,
    };
    current.adaptations.push(info.clone());
    current.validate()?;
    Ok((current, Some(info)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_are_checked() {
        for tau in [0.0, -1.0, f64::NAN, f64::NEG_INFINITY] {
            let s = AdaptSettings {
                prior_weight: tau,
                ..AdaptSettings::default()
            };
            assert!(s.validate().is_err(), "{tau}");
        }
        let s = AdaptSettings {
            iterations: 0,
            ..AdaptSettings::default()
        };
        assert!(s.validate().is_err());
        let s = AdaptSettings {
            prior_weight: f64::INFINITY,
            ..AdaptSettings::default()
        };
        assert!(s.validate().is_ok());
    }
}
