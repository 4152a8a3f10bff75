//! Classification over C class models (paper §3.2: one HMM per motion class,
//! the class of the most likely model): per-class log-likelihoods, log-priors,
//! posteriors by a stable softmax, the argmax, and a confusion matrix.

use super::forward::{
    check_window, lockstep5x4, normalised, pack_group5x4, score_unchecked, PACKED_BLOCK,
};
use super::model::HmmView;
use super::window::Window;
use super::workspace::{check_buffer, forward_workspace_len};
use crate::math::{exp, ln};
use crate::Error;

/// Names of the default classes, in their index order (paper Table 2).
pub const DEFAULT_CLASS_NAMES: [&str; 4] = ["following", "aligning", "avoiding", "stopping"];

/// Number of default classes.
pub const DEFAULT_CLASS_COUNT: usize = DEFAULT_CLASS_NAMES.len();

/// Writes −ln C into every entry of `log_priors` (equal priors).
pub fn uniform_log_priors(log_priors: &mut [f64]) {
    let value = -ln(log_priors.len() as f64);
    log_priors.fill(value);
}

/// Checks natural-log weights (log-priors, log-likelihoods, prior offsets):
/// no NaN or +∞; −∞ is allowed (a class that is never chosen).
///
/// # Errors
/// [`Error::NonFinite`] naming `what` and the index of the first bad entry.
pub fn check_log_weights(what: &'static str, values: &[f64]) -> Result<(), Error> {
    match values
        .iter()
        .position(|&p| p.is_nan() || p == f64::INFINITY)
    {
        Some(index) => Err(Error::NonFinite { what, index }),
        None => Ok(()),
    }
}

/// Checks log-priors: no NaN or +∞, at least one finite entry (−∞ = a class
/// that is never chosen).
fn check_log_priors(log_priors: &[f64]) -> Result<(), Error> {
    check_log_weights("log_priors", log_priors)?;
    if !log_priors.iter().any(|p| p.is_finite()) {
        return Err(Error::OutOfRange {
            what: "log_priors (every class has prior zero)",
        });
    }
    Ok(())
}

/// Posteriors P(class k | O) ∝ exp(ℓ_k + ln p_k) by a softmax shifted by its
/// maximum (no overflow, no NaN), written into `posteriors`; returns the
/// argmax class (ties to the lowest index), or `None` if every class has
/// ℓ_k + ln p_k = −∞, in which case `posteriors` is all zeros.
///
/// Log-priors need not be normalised (they act as additive log-weights).
///
/// # Errors
/// [`Error::LengthMismatch`] if the three slices differ in length,
/// [`Error::Empty`] if they are empty, [`Error::NonFinite`] for NaN or +∞ in
/// either input (−∞ is allowed: an impossible class or a zero prior).
pub fn posteriors_from_log_likelihoods(
    log_likelihoods: &[f64],
    log_priors: &[f64],
    posteriors: &mut [f64],
) -> Result<Option<usize>, Error> {
    let c = log_likelihoods.len();
    if c == 0 {
        return Err(Error::Empty {
            what: "log_likelihoods",
        });
    }
    for (what, len) in [
        ("log_priors", log_priors.len()),
        ("posteriors", posteriors.len()),
    ] {
        if len != c {
            return Err(Error::LengthMismatch {
                what,
                expected: c,
                actual: len,
            });
        }
    }
    check_log_weights("log_likelihoods", log_likelihoods)?;
    check_log_weights("log_priors", log_priors)?;
    Ok(softmax(log_likelihoods, log_priors, posteriors))
}

/// The softmax of checked inputs.
fn softmax(log_likelihoods: &[f64], log_priors: &[f64], posteriors: &mut [f64]) -> Option<usize> {
    let mut best = f64::NEG_INFINITY;
    let mut arg = None;
    for (k, (&l, &p)) in log_likelihoods.iter().zip(log_priors).enumerate() {
        let v = l + p;
        if v > best {
            best = v;
            arg = Some(k);
        }
    }
    if arg.is_none() {
        posteriors.fill(0.0);
        return None;
    }
    let mut sum = 0.0;
    for ((out, &l), &p) in posteriors.iter_mut().zip(log_likelihoods).zip(log_priors) {
        *out = exp(l + p - best);
        sum += *out;
    }
    // sum >= 1 (the maximum contributes exp(0)).
    posteriors.iter_mut().for_each(|x| *x /= sum);
    arg
}

/// C class models scoring the same observations, with log-priors.
///
/// The models must share their streams and alphabets; their state counts
/// may differ. Runs of four consecutive N = 5 models are scored in lock-step
/// (same results as one at a time, to rounding); [`Classifier::new_packed`]
/// also copies their emissions into a lane-major table in a caller buffer,
/// which makes each lock-step read contiguous (same results, bit for bit).
#[derive(Clone, Copy, Debug)]
pub struct Classifier<'m, 'a> {
    models: &'m [HmmView<'a>],
    log_priors: &'m [f64],
    max_states: usize,
    packed: Option<&'m [f64]>,
}

/// A scoring unit: four consecutive N = 5 models in lock-step, or one model.
#[derive(Clone, Copy)]
enum Unit {
    /// Models k..k+4 in lock-step.
    Group(usize),
    /// Model k alone.
    Single(usize),
}

/// The scoring units of `models`, in order.
fn units<'s>(models: &'s [HmmView<'_>]) -> impl Iterator<Item = Unit> + 's {
    let mut k = 0;
    core::iter::from_fn(move || {
        if k >= models.len() {
            return None;
        }
        if k + 4 <= models.len() && models[k..k + 4].iter().all(|m| m.n_states() == 5) {
            k += 4;
            Some(Unit::Group(k - 4))
        } else {
            k += 1;
            Some(Unit::Single(k - 1))
        }
    })
}

/// Number of lock-step groups of `models`.
fn group_count(models: &[HmmView<'_>]) -> usize {
    units(models)
        .filter(|u| matches!(u, Unit::Group(_)))
        .count()
}

impl<'m, 'a> Classifier<'m, 'a> {
    /// A classifier over `models` (class k = `models[k]`) with log-priors
    /// `log_priors[k]` = ln P(class k) (unnormalised log-weights are fine;
    /// [`uniform_log_priors`] gives equal priors).
    ///
    /// # Errors
    /// [`Error::Empty`] without models; [`Error::LengthMismatch`] if
    /// `log_priors` has not one entry per model; [`Error::Mismatch`] if a
    /// model's stream count or an alphabet size differs from model 0's;
    /// [`Error::NonFinite`] for NaN or +∞ in `log_priors`;
    /// [`Error::OutOfRange`] if every prior is zero (all −∞).
    pub fn new(models: &'m [HmmView<'a>], log_priors: &'m [f64]) -> Result<Self, Error> {
        let first = models.first().ok_or(Error::Empty { what: "models" })?;
        if log_priors.len() != models.len() {
            return Err(Error::LengthMismatch {
                what: "log_priors",
                expected: models.len(),
                actual: log_priors.len(),
            });
        }
        check_log_priors(log_priors)?;
        let reference = first.shape.n_symbols();
        let mut max_states = 0;
        for model in models {
            let symbols = model.shape.n_symbols();
            if symbols.len() != reference.len() {
                return Err(Error::Mismatch {
                    what: "streams of a class model vs model 0",
                    expected: reference.len(),
                    actual: symbols.len(),
                });
            }
            for (&m0, &m) in reference.iter().zip(symbols) {
                if m0 != m {
                    return Err(Error::Mismatch {
                        what: "symbols of a stream of a class model vs model 0",
                        expected: m0,
                        actual: m,
                    });
                }
            }
            max_states = max_states.max(model.n_states());
        }
        Ok(Self {
            models,
            log_priors,
            max_states,
            packed: None,
        })
    }

    /// Length of the buffer [`Classifier::new_packed`] needs for `models`:
    /// Σ_s M_s · 20 per lock-step group of four consecutive N = 5 models
    /// (0 if there is none).
    pub fn packed_len(models: &[HmmView<'_>]) -> usize {
        let Some(first) = models.first() else {
            return 0;
        };
        let symbols: usize = first.shape.n_symbols().iter().sum();
        group_count(models) * symbols * PACKED_BLOCK
    }

    /// As [`Classifier::new`], and packs the lock-step groups' emissions into
    /// `buffer` (at least [`Classifier::packed_len`] elements), which the
    /// classifier then reads instead of the models' emission slices.
    ///
    /// # Errors
    /// As [`Classifier::new`]; [`Error::BufferTooSmall`] for a short buffer.
    pub fn new_packed(
        models: &'m [HmmView<'a>],
        log_priors: &'m [f64],
        buffer: &'m mut [f64],
    ) -> Result<Self, Error> {
        let mut classifier = Self::new(models, log_priors)?;
        let len = Self::packed_len(models);
        check_buffer("buffer", len, buffer.len())?;
        let per_group = len / group_count(models).max(1);
        let mut chunks = buffer.chunks_exact_mut(per_group.max(1));
        for unit in units(models) {
            if let (Unit::Group(k), Some(chunk)) = (unit, chunks.next()) {
                let group = [&models[k], &models[k + 1], &models[k + 2], &models[k + 3]];
                pack_group5x4(group, chunk);
            }
        }
        let packed: &'m [f64] = buffer;
        classifier.packed = Some(&packed[..len]);
        Ok(classifier)
    }

    /// Number of classes C.
    pub fn n_classes(&self) -> usize {
        self.models.len()
    }

    /// The class models.
    pub fn models(&self) -> &'m [HmmView<'a>] {
        self.models
    }

    /// The log-priors.
    pub fn log_priors(&self) -> &'m [f64] {
        self.log_priors
    }

    /// Workspace of [`Classifier::score`] and [`Classifier::classify`]:
    /// 2 · (largest N).
    pub fn workspace_len(&self) -> usize {
        forward_workspace_len(self.max_states)
    }

    /// Writes ℓ_k = ln P(O | model k) into `log_likelihoods` (C entries;
    /// −∞ for a class under which the window is impossible).
    ///
    /// # Errors
    /// As [`crate::hmm::log_likelihood`]; [`Error::LengthMismatch`] if
    /// `log_likelihoods` has not C entries.
    pub fn score(
        &self,
        window: &Window<'_>,
        work: &mut [f64],
        log_likelihoods: &mut [f64],
    ) -> Result<(), Error> {
        let c = self.models.len();
        if log_likelihoods.len() != c {
            return Err(Error::LengthMismatch {
                what: "log_likelihoods",
                expected: c,
                actual: log_likelihoods.len(),
            });
        }
        // All models share model 0's alphabets, so one check covers them.
        check_window(&self.models[0], window)?;
        check_buffer("work", self.workspace_len(), work.len())?;
        let models = self.models;
        let per_group = self
            .packed
            .map_or(0, |p| p.len() / group_count(models).max(1));
        let mut g = 0;
        for unit in units(models) {
            match unit {
                Unit::Group(k) => {
                    let group = [&models[k], &models[k + 1], &models[k + 2], &models[k + 3]];
                    let table = self
                        .packed
                        .and_then(|p| p.get(g * per_group..(g + 1) * per_group));
                    g += 1;
                    let results = lockstep5x4(group, table, window);
                    for (lane, result) in results.iter().enumerate() {
                        log_likelihoods[k + lane] = match result {
                            Some(value) => *value,
                            None => normalised(group[lane], window, work),
                        };
                    }
                }
                Unit::Single(k) => {
                    log_likelihoods[k] = score_unchecked(&models[k], window, work);
                }
            }
        }
        Ok(())
    }

    /// Scores the window ([`Classifier::score`]), writes the class
    /// posteriors ([`posteriors_from_log_likelihoods`]) and returns the most
    /// probable class, or `None` if the window is impossible under every
    /// class with a non-zero prior (then `posteriors` is all zeros).
    ///
    /// # Errors
    /// As [`Classifier::score`]; [`Error::LengthMismatch`] if `posteriors`
    /// has not C entries.
    pub fn classify(
        &self,
        window: &Window<'_>,
        work: &mut [f64],
        log_likelihoods: &mut [f64],
        posteriors: &mut [f64],
    ) -> Result<Option<usize>, Error> {
        if posteriors.len() != self.models.len() {
            return Err(Error::LengthMismatch {
                what: "posteriors",
                expected: self.models.len(),
                actual: posteriors.len(),
            });
        }
        self.score(window, work, log_likelihoods)?;
        Ok(softmax(log_likelihoods, self.log_priors, posteriors))
    }
}

/// Counts (true class, predicted class) pairs into `matrix` (C×C row-major:
/// row = true class, column = predicted), after zeroing it.
///
/// # Errors
/// [`Error::LengthMismatch`] if `predicted` and `truth` differ in length or
/// `matrix` is not C×C; [`Error::ZeroSize`] for C = 0;
/// [`Error::OutOfRange`] for a label ≥ C.
pub fn confusion_matrix(
    truth: &[usize],
    predicted: &[usize],
    n_classes: usize,
    matrix: &mut [u64],
) -> Result<(), Error> {
    if n_classes == 0 {
        return Err(Error::ZeroSize { what: "n_classes" });
    }
    if predicted.len() != truth.len() {
        return Err(Error::LengthMismatch {
            what: "predicted",
            expected: truth.len(),
            actual: predicted.len(),
        });
    }
    if matrix.len() != n_classes * n_classes {
        return Err(Error::LengthMismatch {
            what: "matrix",
            expected: n_classes * n_classes,
            actual: matrix.len(),
        });
    }
    if truth.iter().chain(predicted).any(|&l| l >= n_classes) {
        return Err(Error::OutOfRange {
            what: "class label (not below n_classes)",
        });
    }
    matrix.fill(0);
    for (&t, &p) in truth.iter().zip(predicted) {
        matrix[t * n_classes + p] += 1;
    }
    Ok(())
}

/// Fraction of correct decisions in a C×C confusion matrix: trace / total.
///
/// # Errors
/// [`Error::LengthMismatch`] if `matrix` is not C×C, [`Error::ZeroSize`] for
/// C = 0, [`Error::Empty`] if the matrix counts nothing.
pub fn accuracy(matrix: &[u64], n_classes: usize) -> Result<f64, Error> {
    if n_classes == 0 {
        return Err(Error::ZeroSize { what: "n_classes" });
    }
    if matrix.len() != n_classes * n_classes {
        return Err(Error::LengthMismatch {
            what: "matrix",
            expected: n_classes * n_classes,
            actual: matrix.len(),
        });
    }
    let total: u64 = matrix.iter().sum();
    if total == 0 {
        return Err(Error::Empty {
            what: "confusion matrix",
        });
    }
    let correct: u64 = (0..n_classes).map(|k| matrix[k * n_classes + k]).sum();
    Ok(correct as f64 / total as f64)
}
