//! MAP re-estimation of the emission probabilities of a trained model
//! against itself as the prior (Gauvain & Lee 1994, the discrete case: a
//! Dirichlet prior on each emission row whose mode is the population's
//! row): adapting a population model to one person from a few of their
//! windows.
//!
//! - [`accumulate_emission_counts`]: the E-step of one window. With the
//!   state posteriors γ_t(j) = P(q_t = j | O, model) of [`posteriors`],
//!   it adds w · γ_t(j) to n^s_jk for every t with O_t^s = k, for every
//!   stream s (w ≥ 0: the window's weight, 1 for a labelled window, the
//!   class posterior for an unlabelled one). Over windows the counts are
//!   the expected number of times state j emitted symbol k, and
//!   N_j = Σ_k n^s_jk, the same for every stream, the expected occupancy
//!   of state j.
//! - [`map_emissions`]: the M-step,
//!   b̂^s_jk = (τ · b^s_jk + n^s_jk) / (τ + N^s_j),
//!   with τ > 0 the prior's weight in frames of evidence: τ → ∞ keeps the
//!   prior, τ → 0 gives the maximum-likelihood estimate n^s_jk / N^s_j of the
//!   data. A row without evidence (N^s_j = 0), and every row for τ = ∞, is
//!   copied bit for bit. b̂ > 0 wherever b > 0 (τ > 0), so no symbol the
//!   prior allows becomes impossible.
//!
//! Start and transition probabilities are not touched: with windows of a
//! few frames the transitions get too little evidence to move, and the
//! person's differences are in what the states emit.

use super::backward::posteriors;
use super::forward::check_window;
use super::model::HmmView;
use super::window::Window;
use super::workspace::{check_buffer, emission_counts_workspace_len};
use crate::Error;

/// Adds `weight` · γ_t(j) to `counts` (the emission layout of `model`:
/// stream by stream, each N×M_s row-major) at the symbol each stream
/// emitted at t, for every t of `window` (module docs), and returns
/// ln P(O | model).
///
/// For a window that is impossible under the model (probability zero),
/// nothing is added and the result is `f64::NEG_INFINITY`. A weight of 0
/// adds nothing. `work` needs
/// [`emission_counts_workspace_len`]`(N, T)` elements (the posteriors γ,
/// then the workspace of [`posteriors`]).
///
/// # Errors
/// As [`crate::hmm::log_likelihood`]; [`Error::OutOfRange`] for a weight
/// that is negative, NaN or infinite; [`Error::LengthMismatch`] if
/// `counts` does not hold one entry per emission parameter;
/// [`Error::BufferTooSmall`] for a short `work`.
///
/// # Examples
/// ```
/// use intent_core::hmm::*;
/// let m = [2usize];
/// let shape = Shape::new(1, &m).unwrap();
/// let model = HmmView::new(shape, &[1.0], &[1.0], &[0.5, 0.5]).unwrap();
/// let symbols = [0u16, 1, 1];
/// let window = Window::new(&symbols, 1).unwrap();
/// let mut work = [0.0; 16];
/// let mut counts = [0.0; 2];
/// accumulate_emission_counts(&model, &window, 1.0, &mut work, &mut counts).unwrap();
/// // One state: it emitted symbol 0 once and symbol 1 twice.
/// assert_eq!(counts, [1.0, 2.0]);
/// ```
pub fn accumulate_emission_counts(
    model: &HmmView<'_>,
    window: &Window<'_>,
    weight: f64,
    work: &mut [f64],
    counts: &mut [f64],
) -> Result<f64, Error> {
    check_window(model, window)?;
    if !(weight >= 0.0 && weight.is_finite()) {
        return Err(Error::OutOfRange {
            what: "weight (must be finite and >= 0)",
        });
    }
    let shape = model.shape();
    if counts.len() != shape.emission_len() {
        return Err(Error::LengthMismatch {
            what: "counts",
            expected: shape.emission_len(),
            actual: counts.len(),
        });
    }
    let n = shape.n_states();
    let t_len = window.len();
    check_buffer("work", emission_counts_workspace_len(n, t_len), work.len())?;
    let (gamma, rest) = work.split_at_mut(t_len * n);
    let ll = posteriors(model, window, rest, gamma)?;
    if ll == f64::NEG_INFINITY || weight == 0.0 {
        return Ok(ll);
    }
    for (tuple, g) in window.iter().zip(gamma.chunks_exact(n)) {
        let mut offset = 0;
        for (&o, &m) in tuple.iter().zip(shape.n_symbols()) {
            // Symbols were checked against the alphabets: o < m, so every
            // index is inside stream s's N×M_s block.
            let column = counts
                .get_mut(offset + usize::from(o)..offset + n * m)
                .unwrap_or(&mut []);
            for (c, &p) in column.iter_mut().step_by(m).zip(g) {
                *c += weight * p;
            }
            offset += n * m;
        }
    }
    Ok(ll)
}

/// Writes the MAP estimate b̂^s_jk = (τ · b^s_jk + n^s_jk) / (τ + N^s_j) of
/// every emission row of `prior` into `out` (the same layout; module docs),
/// τ = `prior_weight`, from the expected counts `counts` of
/// [`accumulate_emission_counts`].
///
/// Rows without evidence (N^s_j = 0) and every row for τ = +∞ are copied
/// from the prior bit for bit. Every other row sums to one within a few
/// roundings, and an entry is positive wherever the prior's is (should
/// the quotient underflow, it is the smallest positive `f64`).
///
/// # Errors
/// [`Error::OutOfRange`] for τ NaN or ≤ 0, or a count that is negative;
/// [`Error::NonFinite`] for a count that is NaN or infinite;
/// [`Error::LengthMismatch`] if `counts` or `out` does not hold one entry
/// per emission parameter.
///
/// # Examples
/// ```
/// use intent_core::hmm::*;
/// let m = [2usize];
/// let shape = Shape::new(1, &m).unwrap();
/// let prior = HmmView::new(shape, &[1.0], &[1.0], &[0.5, 0.5]).unwrap();
/// let mut out = [0.0; 2];
/// // Ten frames of evidence, all symbol 1, against a prior worth ten.
/// map_emissions(&prior, &[0.0, 10.0], 10.0, &mut out).unwrap();
/// assert_eq!(out, [0.25, 0.75]);
/// ```
pub fn map_emissions(
    prior: &HmmView<'_>,
    counts: &[f64],
    prior_weight: f64,
    out: &mut [f64],
) -> Result<(), Error> {
    let tau = prior_weight;
    if tau.is_nan() || tau <= 0.0 {
        return Err(Error::OutOfRange {
            what: "prior_weight (must be > 0; +infinity keeps the prior)",
        });
    }
    let shape = prior.shape();
    let len = shape.emission_len();
    for (what, actual) in [("counts", counts.len()), ("out", out.len())] {
        if actual != len {
            return Err(Error::LengthMismatch {
                what,
                expected: len,
                actual,
            });
        }
    }
    if let Some(index) = counts.iter().position(|c| !c.is_finite()) {
        return Err(Error::NonFinite {
            what: "counts",
            index,
        });
    }
    if counts.iter().any(|&c| c < 0.0) {
        return Err(Error::OutOfRange {
            what: "counts (must be >= 0)",
        });
    }
    let b = prior.emission();
    out.copy_from_slice(b);
    if tau == f64::INFINITY {
        return Ok(());
    }
    let n = shape.n_states();
    let mut offset = 0;
    for &m in shape.n_symbols() {
        let block = offset..offset + n * m;
        let rows = b[block.clone()]
            .chunks_exact(m)
            .zip(counts[block.clone()].chunks_exact(m))
            .zip(out[block].chunks_exact_mut(m));
        for ((b_row, n_row), out_row) in rows {
            let occupancy: f64 = n_row.iter().sum();
            let denominator = tau + occupancy;
            // No evidence, or so much prior weight that the sum is not a
            // number: the prior's row, as it is.
            if occupancy == 0.0 || !denominator.is_finite() {
                continue;
            }
            for ((o, &bk), &nk) in out_row.iter_mut().zip(b_row).zip(n_row) {
                let v = (tau * bk + nk) / denominator;
                *o = if v == 0.0 && bk > 0.0 {
                    f64::from_bits(1)
                } else {
                    v
                };
            }
        }
        offset += n * m;
    }
    Ok(())
}
