//! Baum–Welch re-estimation over many sequences of different lengths
//! (Rabiner 1989 §V.B–C, eq. 109–110 for multiple observation sequences, with
//! the scaled variables of §V.A), for multi-stream emissions (paper eq. 7):
//! each stream's emission matrix is re-estimated from the shared state
//! posteriors.
//!
//! One iteration:
//! - E-step, per sequence: the scaled forward lattice α̂, c and the rolling
//!   scaled backward β̂ give γ_t(i) = α̂_t(i) β̂_t(i) and
//!   ξ_t(i, j) = α̂_t(i) a_ij b_j(O_{t+1}) β̂_{t+1}(j) / c_{t+1}; the
//!   accumulators collect Σ γ_0 (start), Σ_t ξ_t (transitions) and, per
//!   stream, Σ_{t: O_t^s = k} γ_t (emissions); ln P(O) = Σ_t ln c_t.
//! - M-step: π = normalised start counts; each transition row = its counts
//!   divided by their sum (rows with no count keep their old values);
//!   b_j^s(k) = (count + ε) / (Σ_k count + M_s ε) with the pseudo-count
//!   ε = [`BaumWelchSettings::emission_pseudo_count`] (rows with a zero
//!   denominator keep their old values).
//!
//! With ε = 0 and no fixed start, one iteration is the maximum-likelihood
//! update of hmmlearn's `CategoricalHMM` (`implementation="scaling"`, default
//! priors) for one stream; with ε > 0 it equals `emissionprob_prior = 1 + ε`.
//!
//! Structural zeros: a zero in π or A stays exactly zero (its expected count
//! is a product with that zero, and the M-step also keeps zeros explicitly),
//! so left-right models stay left-right. Emission zeros become ε-positive when
//! ε > 0, which is the point of the pseudo-count.

use super::backward::forward_lattice;
use super::model::HmmMut;
use super::window::Window;
use super::workspace::{baum_welch_workspace_len, check_buffer};
use crate::Error;

/// Default emission pseudo-count ε: one hundredth of an observation per
/// symbol and state. It is negligible against the counts a trained state
/// collects (hundreds of frames), yet it keeps every symbol possible, so a
/// test window with a symbol never seen in training scores a finite
/// log-likelihood instead of −∞ (SPEC §3.4; NOTES: with pure maximum
/// likelihood at 256 symbols many test windows get −∞ under their own class).
pub const DEFAULT_EMISSION_PSEUDO_COUNT: f64 = 1e-2;

/// Default relative-gain tolerance of [`BaumWelchSettings::tol`].
pub const DEFAULT_TOL: f64 = 1e-6;

/// Default iteration cap of [`BaumWelchSettings::max_iterations`].
pub const DEFAULT_MAX_ITERATIONS: usize = 100;

/// Training sequences: one flat symbol slice (all sequences one after the
/// other, each T_i × S row-major) and their lengths in tuples, as hmmlearn's
/// `X, lengths`.
#[derive(Clone, Copy, Debug)]
pub struct Sequences<'a> {
    symbols: &'a [u16],
    lengths: &'a [usize],
    n_streams: usize,
    max_len: usize,
    total_len: usize,
}

impl<'a> Sequences<'a> {
    /// Sequences of `lengths[i]` tuples of `n_streams` symbols each, stored
    /// back to back in `symbols`.
    ///
    /// # Errors
    /// [`Error::ZeroSize`] if `n_streams` is 0; [`Error::Empty`] if `lengths`
    /// is empty (an empty training set) or holds a zero (a zero-length
    /// sequence); [`Error::LengthMismatch`] if `symbols.len()` is not
    /// Σ lengths × `n_streams`.
    pub fn new(symbols: &'a [u16], lengths: &'a [usize], n_streams: usize) -> Result<Self, Error> {
        if n_streams == 0 {
            return Err(Error::ZeroSize { what: "n_streams" });
        }
        if lengths.is_empty() {
            return Err(Error::Empty {
                what: "training set (lengths)",
            });
        }
        let mut total: usize = 0;
        let mut max_len = 0;
        for &l in lengths {
            if l == 0 {
                return Err(Error::Empty {
                    what: "training sequence (a zero entry in lengths)",
                });
            }
            max_len = max_len.max(l);
            total = total.checked_add(l).ok_or(Error::OutOfRange {
                what: "total sequence length",
            })?;
        }
        let expected = total.checked_mul(n_streams).ok_or(Error::OutOfRange {
            what: "total sequence length",
        })?;
        if symbols.len() != expected {
            return Err(Error::LengthMismatch {
                what: "symbols (sum of lengths × n_streams)",
                expected,
                actual: symbols.len(),
            });
        }
        Ok(Self {
            symbols,
            lengths,
            n_streams,
            max_len,
            total_len: total,
        })
    }

    /// Number of sequences.
    pub fn len(&self) -> usize {
        self.lengths.len()
    }

    /// Always false: a set holds at least one sequence.
    pub fn is_empty(&self) -> bool {
        self.lengths.is_empty()
    }

    /// Number of streams S.
    pub fn n_streams(&self) -> usize {
        self.n_streams
    }

    /// Length in tuples of the longest sequence (for
    /// [`baum_welch_workspace_len`]).
    pub fn max_len(&self) -> usize {
        self.max_len
    }

    /// Total number of tuples over all sequences.
    pub fn total_len(&self) -> usize {
        self.total_len
    }

    /// The sequences as windows, in order.
    pub fn iter(&self) -> impl Iterator<Item = Window<'a>> + 'a {
        let s = self.n_streams;
        let symbols = self.symbols;
        self.lengths.iter().scan(0usize, move |offset, &l| {
            let start = *offset;
            *offset += l * s;
            symbols
                .get(start..start + l * s)
                .and_then(|piece| Window::new(piece, s).ok())
        })
    }
}

/// Settings of [`baum_welch`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BaumWelchSettings {
    /// Largest number of iterations (E-step + M-step), at least 1.
    pub max_iterations: usize,
    /// Convergence threshold on the relative gain: training stops after
    /// iteration k ≥ 1 when L_k − L_{k−1} ≤ `tol` · |L_{k−1}|, L being the
    /// total log-likelihood of the E-step; 0 runs all iterations unless the
    /// likelihood stops changing exactly.
    pub tol: f64,
    /// Additive emission pseudo-count ε ≥ 0 (expected observations per symbol
    /// and state); 0 gives pure maximum likelihood.
    pub emission_pseudo_count: f64,
    /// If set, π is held at this state (π = e_k) before the first iteration
    /// and through training, as the paper's left-right models start in
    /// state 0; if `None`, π is re-estimated.
    pub fixed_start: Option<usize>,
}

impl Default for BaumWelchSettings {
    fn default() -> Self {
        Self {
            max_iterations: DEFAULT_MAX_ITERATIONS,
            tol: DEFAULT_TOL,
            emission_pseudo_count: DEFAULT_EMISSION_PSEUDO_COUNT,
            fixed_start: None,
        }
    }
}

/// What [`baum_welch`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaumWelchReport {
    /// Iterations run (entries written to the history).
    pub iterations: usize,
    /// Whether the relative gain fell to `tol` before `max_iterations`.
    pub converged: bool,
    /// Total log-likelihood (natural log, summed over sequences) of the model
    /// used in the last E-step, i.e. the last history entry; the returned
    /// parameters are one M-step further and score at least as high.
    pub log_likelihood: f64,
}

/// Trains `model` in place on `data` by Baum–Welch (algorithm in the [module
/// docs](self)), writing the total log-likelihood of each iteration's E-step
/// into `history[k]`.
///
/// Stopping at `max_iterations` is not an error: the report says whether
/// training converged. `workspace` needs
/// [`baum_welch_workspace_len`]`(shape, data.max_len())` elements; `history`
/// at least `settings.max_iterations`.
///
/// # Errors
/// [`Error::ZeroSize`] for `max_iterations` 0; [`Error::OutOfRange`] for a
/// negative or non-finite `tol` or pseudo-count, or a fixed start state
/// ≥ N; [`Error::Mismatch`] if the data's stream count differs from the
/// model's; [`Error::SymbolOutOfRange`] (position = tuple index over the
/// concatenated sequences); [`Error::BufferTooSmall`] for a short workspace
/// or history; [`Error::ImpossibleSequence`] if a sequence has probability
/// zero under the current model (the model then holds the parameters of the
/// last completed iteration).
pub fn baum_welch(
    model: &mut HmmMut<'_>,
    data: &Sequences<'_>,
    settings: &BaumWelchSettings,
    workspace: &mut [f64],
    history: &mut [f64],
) -> Result<BaumWelchReport, Error> {
    let shape = model.shape;
    let n = shape.n_states();
    if settings.max_iterations == 0 {
        return Err(Error::ZeroSize {
            what: "max_iterations",
        });
    }
    if !(settings.tol >= 0.0 && settings.tol.is_finite()) {
        return Err(Error::OutOfRange { what: "tol" });
    }
    let eps = settings.emission_pseudo_count;
    if !(eps >= 0.0 && eps.is_finite()) {
        return Err(Error::OutOfRange {
            what: "emission_pseudo_count",
        });
    }
    if let Some(k) = settings.fixed_start {
        if k >= n {
            return Err(Error::OutOfRange {
                what: "fixed_start (not a state)",
            });
        }
    }
    if data.n_streams() != shape.n_streams() {
        return Err(Error::Mismatch {
            what: "streams of the training data vs the model",
            expected: shape.n_streams(),
            actual: data.n_streams(),
        });
    }
    let mut position = 0;
    for window in data.iter() {
        window
            .check_symbols(shape.n_symbols())
            .map_err(|e| match e {
                Error::SymbolOutOfRange {
                    stream,
                    position: p,
                    symbol,
                    n_symbols,
                } => Error::SymbolOutOfRange {
                    stream,
                    position: position + p,
                    symbol,
                    n_symbols,
                },
                other => other,
            })?;
        position += window.len();
    }
    check_buffer(
        "workspace",
        baum_welch_workspace_len(&shape, data.max_len()),
        workspace.len(),
    )?;
    check_buffer("history", settings.max_iterations, history.len())?;

    if let Some(k) = settings.fixed_start {
        model.start.fill(0.0);
        model.start[k] = 1.0;
    }

    let mut report = BaumWelchReport {
        iterations: 0,
        converged: false,
        log_likelihood: f64::NEG_INFINITY,
    };
    for iteration in 0..settings.max_iterations {
        let total = e_step(model, data, workspace)?;
        m_step(model, settings, workspace);
        history[iteration] = total;
        report.iterations = iteration + 1;
        report.log_likelihood = total;
        if iteration > 0 {
            let previous = history[iteration - 1];
            if total - previous <= settings.tol * previous.abs() {
                report.converged = true;
                break;
            }
        }
    }
    Ok(report)
}

/// Splits the workspace into (start, transition, emission) accumulators and
/// the per-sequence scratch.
#[allow(clippy::type_complexity)]
fn split_accumulators(
    n: usize,
    emission_len: usize,
    workspace: &mut [f64],
) -> (&mut [f64], &mut [f64], &mut [f64], &mut [f64]) {
    let (start, rest) = workspace.split_at_mut(n);
    let (transition, rest) = rest.split_at_mut(n * n);
    let (emission, rest) = rest.split_at_mut(emission_len);
    (start, transition, emission, rest)
}

/// Accumulates the expected counts of every sequence under the current model
/// and returns the total log-likelihood.
fn e_step(model: &HmmMut<'_>, data: &Sequences<'_>, workspace: &mut [f64]) -> Result<f64, Error> {
    let view = model.view();
    let shape = view.shape;
    let n = shape.n_states();
    let (acc_start, acc_trans, acc_emis, scratch) =
        split_accumulators(n, shape.emission_len(), workspace);
    acc_start.fill(0.0);
    acc_trans.fill(0.0);
    acc_emis.fill(0.0);
    let t_max = data.max_len();
    let (alpha, rest) = scratch.split_at_mut(t_max * n);
    let (emissions, rest) = rest.split_at_mut(t_max * n);
    let (scales, rest) = rest.split_at_mut(t_max);
    let (beta, rest) = rest.split_at_mut(n);
    let (beta_prev, rest) = rest.split_at_mut(n);
    let w = &mut rest[..n];
    let a = view.transition;
    let mut total = 0.0;
    for (index, window) in data.iter().enumerate() {
        let t_len = window.len();
        let alpha = &mut alpha[..t_len * n];
        let emissions = &mut emissions[..t_len * n];
        let scales = &mut scales[..t_len];
        let ll = forward_lattice(&view, &window, alpha, scales, Some(emissions));
        if ll == f64::NEG_INFINITY {
            return Err(Error::ImpossibleSequence { index });
        }
        total += ll;
        let (pieces, _) = window.pieces();
        let s_count = shape.n_streams();
        beta.fill(1.0);
        for t in (0..t_len).rev() {
            let alpha_t = &alpha[t * n..(t + 1) * n];
            // γ_t(j) = α̂_t(j) β̂_t(j) into the emission counts of each stream.
            let tuple = &pieces[t * s_count..(t + 1) * s_count];
            let mut offset = 0;
            for (&o, &m) in tuple.iter().zip(shape.n_symbols()) {
                let column = &mut acc_emis[offset + usize::from(o)..];
                for j in 0..n {
                    column[j * m] += alpha_t[j] * beta[j];
                }
                offset += n * m;
            }
            if t == 0 {
                for j in 0..n {
                    acc_start[j] += alpha_t[j] * beta[j];
                }
                break;
            }
            // w_j = b_j(O_t) β̂_t(j) / c_t; ξ_{t−1}(i, j) = α̂_{t−1}(i) a_ij w_j;
            // β̂_{t−1}(i) = Σ_j a_ij w_j.
            let c = scales[t];
            let e_t = &emissions[t * n..(t + 1) * n];
            for j in 0..n {
                w[j] = e_t[j] * beta[j] / c;
            }
            let alpha_prev = &alpha[(t - 1) * n..t * n];
            for i in 0..n {
                let row = &a[i * n..(i + 1) * n];
                let acc_row = &mut acc_trans[i * n..(i + 1) * n];
                let ai = alpha_prev[i];
                let mut b = 0.0;
                for j in 0..n {
                    let aw = row[j] * w[j];
                    acc_row[j] += ai * aw;
                    b += aw;
                }
                beta_prev[i] = b;
            }
            beta.copy_from_slice(beta_prev);
        }
    }
    Ok(total)
}

/// Divides a count row by its sum (plus `eps` per entry), keeping zeros of
/// the old row if `keep_zeros`; a row with a zero denominator is left as is.
fn normalise_row(params: &mut [f64], counts: &[f64], eps: f64, keep_zeros: bool) {
    let mask = |p: f64, c: f64| if keep_zeros && p == 0.0 { 0.0 } else { c + eps };
    let denominator: f64 = params.iter().zip(counts).map(|(&p, &c)| mask(p, c)).sum();
    if denominator > 0.0 && denominator.is_finite() {
        for (p, &c) in params.iter_mut().zip(counts) {
            *p = mask(*p, c) / denominator;
        }
    }
}

/// Replaces the parameters by the re-estimates from the accumulators.
fn m_step(model: &mut HmmMut<'_>, settings: &BaumWelchSettings, workspace: &mut [f64]) {
    let shape = model.shape;
    let n = shape.n_states();
    let (acc_start, acc_trans, acc_emis, _) =
        split_accumulators(n, shape.emission_len(), workspace);
    if settings.fixed_start.is_none() {
        normalise_row(model.start, acc_start, 0.0, true);
    }
    for (row, counts) in model
        .transition
        .chunks_exact_mut(n)
        .zip(acc_trans.chunks_exact(n))
    {
        normalise_row(row, counts, 0.0, true);
    }
    let mut offset = 0;
    for &m in shape.n_symbols() {
        let len = n * m;
        let params = &mut model.emission[offset..offset + len];
        let counts = &acc_emis[offset..offset + len];
        for (row, c) in params.chunks_exact_mut(m).zip(counts.chunks_exact(m)) {
            normalise_row(row, c, settings.emission_pseudo_count, false);
        }
        offset += len;
    }
}
