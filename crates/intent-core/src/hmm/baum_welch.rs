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

use super::forward::LogAccumulator;
use super::model::{HmmMut, HmmView, Shape};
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
    check_settings(settings, shape.n_states())?;
    check_data(data, &shape)?;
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

/// The settings' errors of [`baum_welch`], for a model of `n_states` states.
fn check_settings(settings: &BaumWelchSettings, n_states: usize) -> Result<(), Error> {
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
        if k >= n_states {
            return Err(Error::OutOfRange {
                what: "fixed_start (not a state)",
            });
        }
    }
    Ok(())
}

/// The data's errors of [`baum_welch`] against the model's shape; a symbol
/// out of range is located by its tuple index over the concatenated
/// sequences, as the caller sees them.
fn check_data(data: &Sequences<'_>, shape: &Shape<'_>) -> Result<(), Error> {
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
    Ok(())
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

/// The accumulators of one E-step.
struct Accumulators<'w> {
    start: &'w mut [f64],
    transition: &'w mut [f64],
    emission: &'w mut [f64],
}

/// Per-sequence lattices: α̂ (T×N), b_j(O_t) (T×N), c_t (T).
struct Lattices<'w> {
    alpha: &'w mut [f64],
    emissions: &'w mut [f64],
    scales: &'w mut [f64],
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
    let mut acc = Accumulators {
        start: acc_start,
        transition: acc_trans,
        emission: acc_emis,
    };
    let t_max = data.max_len();
    let (alpha, rest) = scratch.split_at_mut(t_max * n);
    let (emissions, rest) = rest.split_at_mut(t_max * n);
    let (scales, rest) = rest.split_at_mut(t_max);
    let rolling = &mut rest[..3 * n];
    let mut total = 0.0;
    for (index, window) in data.iter().enumerate() {
        let t_len = window.len();
        let (symbols, _) = window.pieces();
        let lattices = Lattices {
            alpha: &mut alpha[..t_len * n],
            emissions: &mut emissions[..t_len * n],
            scales: &mut scales[..t_len],
        };
        let ll = if n == 5 {
            sequence_fixed::<5>(&view, symbols, lattices, &mut acc)
        } else {
            sequence_dynamic(&view, symbols, lattices, rolling, &mut acc)
        };
        if ll == f64::NEG_INFINITY {
            return Err(Error::ImpossibleSequence { index });
        }
        total += ll;
    }
    Ok(total)
}

/// Normalises `v` by its sum `c > 0` (multiplying by 1/c, as hmmlearn's
/// scaling does, unless c is so small that 1/c overflows).
#[inline(always)]
fn normalise_by(v: &mut [f64], c: f64) {
    let r = 1.0 / c;
    if r.is_finite() {
        v.iter_mut().for_each(|x| *x *= r);
    } else {
        v.iter_mut().for_each(|x| *x /= c);
    }
}

/// b_j(tuple) = Π_s b_j^s(tuple[s]) for every state, into `e` (N).
#[inline(always)]
fn emissions_of(view: &HmmView<'_>, tuple: &[u16], e: &mut [f64]) {
    let n = e.len();
    let mut offset = 0;
    for (s, (&o, &m)) in tuple.iter().zip(view.shape.n_symbols()).enumerate() {
        let column = &view.emission[offset + usize::from(o)..];
        for (j, ej) in e.iter_mut().enumerate() {
            let b = column[j * m];
            *ej = if s == 0 { b } else { *ej * b };
        }
        offset += n * m;
    }
}

/// Adds γ_t(j) to the emission counts of the symbols of `tuple`.
#[inline(always)]
fn count_emissions(view: &HmmView<'_>, tuple: &[u16], gamma: &[f64], acc: &mut [f64]) {
    let n = gamma.len();
    let mut offset = 0;
    for (&o, &m) in tuple.iter().zip(view.shape.n_symbols()) {
        let column = &mut acc[offset + usize::from(o)..];
        for (j, &g) in gamma.iter().enumerate() {
            column[j * m] += g;
        }
        offset += n * m;
    }
}

/// Σ_k x_k for a compile-time length, as a balanced tree for N = 5 (three
/// levels of additions instead of four on the serial chain).
#[inline(always)]
fn sum_fixed<const N: usize>(x: &[f64; N]) -> f64 {
    if N == 5 {
        ((x[0] + x[1]) + (x[2] + x[3])) + x[4]
    } else {
        x.iter().sum()
    }
}

/// One sequence's E-step for a compile-time N (the N = 5 fast path): the
/// recursions of [`sequence_dynamic`] with the per-step vectors in registers,
/// balanced sums, and the forward normalisation applied one step late
/// (ũ_t = ((ũ_{t−1} A) ∘ b(O_t)) / c_{t−1}, so the division leaves the serial
/// chain; α̂_t = ũ_t / c_t is stored off the chain). Equal to the dynamic path
/// to rounding.
fn sequence_fixed<const N: usize>(
    view: &HmmView<'_>,
    symbols: &[u16],
    mut lat: Lattices<'_>,
    acc: &mut Accumulators<'_>,
) -> f64 {
    let (a, at) = transition_arrays::<N>(view.transition);
    fill_emissions(view, symbols, N, lat.emissions);
    let Some(log_p) = forward_fixed::<N>(view.start, &at, &mut lat) else {
        return f64::NEG_INFINITY;
    };
    backward_fixed::<N>(view, &a, symbols, &lat, acc);
    log_p
}

/// A (row i = a_i·) and its transpose (row j = a_·j, for the forward dot
/// products) as register arrays.
// Index loops: (i, j) address the transpose.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn transition_arrays<const N: usize>(transition: &[f64]) -> ([[f64; N]; N], [[f64; N]; N]) {
    let mut a = [[0.0; N]; N];
    let mut at = [[0.0; N]; N];
    for (i, (row, src)) in a.iter_mut().zip(transition.chunks_exact(N)).enumerate() {
        row.copy_from_slice(src);
        for j in 0..N {
            at[j][i] = src[j];
        }
    }
    (a, at)
}

/// b_j(O_t) for every step t and state j, into the T×`n` lattice.
#[inline(always)]
fn fill_emissions(view: &HmmView<'_>, symbols: &[u16], n: usize, emissions: &mut [f64]) {
    for (tuple, e) in symbols
        .chunks_exact(view.shape.n_streams())
        .zip(emissions.chunks_exact_mut(n))
    {
        emissions_of(view, tuple, e);
    }
}

/// The forward pass of [`sequence_fixed`] (Rabiner's scaling, normalisation
/// deferred by one step), filling α̂ and c; returns ln P(O), or `None` when
/// some c_t is not positive (an impossible sequence).
// Index loops: (i, j) address the transpose and the flat lattices.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn forward_fixed<const N: usize>(
    start: &[f64],
    at: &[[f64; N]; N],
    lat: &mut Lattices<'_>,
) -> Option<f64> {
    let mut log_p = LogAccumulator::new();
    let mut u = [0.0; N];
    let mut r_prev = 1.0;
    for t in 0..lat.scales.len() {
        let e = &lat.emissions[t * N..(t + 1) * N];
        let mut v = [0.0; N];
        for j in 0..N {
            let into = if t == 0 {
                start[j]
            } else {
                let mut terms = [0.0; N];
                for i in 0..N {
                    terms[i] = u[i] * at[j][i];
                }
                sum_fixed(&terms)
            };
            v[j] = into * e[j] * r_prev;
        }
        let c = sum_fixed(&v);
        if c.partial_cmp(&0.0) != Some(core::cmp::Ordering::Greater) {
            return None;
        }
        let r = 1.0 / c;
        let alpha_t = &mut lat.alpha[t * N..(t + 1) * N];
        if r.is_finite() {
            for j in 0..N {
                alpha_t[j] = v[j] * r;
            }
            u = v;
            r_prev = r;
        } else {
            // c is subnormal: normalise now (u ≤ 1 keeps the next step finite).
            for j in 0..N {
                alpha_t[j] = v[j] / c;
            }
            u.copy_from_slice(alpha_t);
            r_prev = 1.0;
        }
        lat.scales[t] = c;
        log_p.push(c);
    }
    Some(log_p.total())
}

/// The backward pass of [`sequence_fixed`] over the lattices of a possible
/// sequence: the rolling β̂, accumulating γ and ξ.
// Index loops: (i, j) address the transition array and the flat lattices.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn backward_fixed<const N: usize>(
    view: &HmmView<'_>,
    a: &[[f64; N]; N],
    symbols: &[u16],
    lat: &Lattices<'_>,
    acc: &mut Accumulators<'_>,
) {
    let s_count = view.shape.n_streams();
    let mut beta = [1.0; N];
    for t in (0..lat.scales.len()).rev() {
        let alpha_t = &lat.alpha[t * N..(t + 1) * N];
        let mut gamma = [0.0; N];
        for j in 0..N {
            gamma[j] = alpha_t[j] * beta[j];
        }
        count_emissions(
            view,
            &symbols[t * s_count..(t + 1) * s_count],
            &gamma,
            acc.emission,
        );
        if t == 0 {
            for j in 0..N {
                acc.start[j] += gamma[j];
            }
            break;
        }
        // f_j = b_j(O_t) / c_t does not depend on β: off the serial chain.
        let mut f = [0.0; N];
        f.copy_from_slice(&lat.emissions[t * N..(t + 1) * N]);
        normalise_by(&mut f, lat.scales[t]);
        let mut w = [0.0; N];
        for j in 0..N {
            w[j] = f[j] * beta[j];
        }
        let alpha_prev = &lat.alpha[(t - 1) * N..t * N];
        for i in 0..N {
            let acc_row = &mut acc.transition[i * N..(i + 1) * N];
            let mut aw = [0.0; N];
            for j in 0..N {
                aw[j] = a[i][j] * w[j];
                acc_row[j] += alpha_prev[i] * aw[j];
            }
            beta[i] = sum_fixed(&aw);
        }
    }
}

/// One sequence's E-step for any N (module docs give the recursions);
/// `rolling` holds 3·N scratch values. Returns ln P(O), or −∞ (nothing
/// accumulated) for an impossible sequence.
fn sequence_dynamic(
    view: &HmmView<'_>,
    symbols: &[u16],
    mut lat: Lattices<'_>,
    rolling: &mut [f64],
    acc: &mut Accumulators<'_>,
) -> f64 {
    fill_emissions(view, symbols, view.shape.n_states(), lat.emissions);
    let Some(log_p) = forward_dynamic(view, &mut lat) else {
        return f64::NEG_INFINITY;
    };
    backward_dynamic(view, symbols, &lat, rolling, acc);
    log_p
}

/// The scaled forward pass of [`sequence_dynamic`], filling α̂ and c;
/// returns ln P(O), or `None` when some c_t is not positive (an impossible
/// sequence).
// Index loops: (i, j) address the transition matrix and the flat lattices.
#[allow(clippy::needless_range_loop)]
fn forward_dynamic(view: &HmmView<'_>, lat: &mut Lattices<'_>) -> Option<f64> {
    let n = view.shape.n_states();
    let a = view.transition;
    let mut log_p = LogAccumulator::new();
    for t in 0..lat.scales.len() {
        let (done, rest) = lat.alpha.split_at_mut(t * n);
        let v = &mut rest[..n];
        let e = &lat.emissions[t * n..(t + 1) * n];
        for j in 0..n {
            let into = if t == 0 {
                view.start[j]
            } else {
                let u = &done[(t - 1) * n..];
                let mut x = 0.0;
                for i in 0..n {
                    x += u[i] * a[i * n + j];
                }
                x
            };
            v[j] = into * e[j];
        }
        let c: f64 = v.iter().sum();
        if c.partial_cmp(&0.0) != Some(core::cmp::Ordering::Greater) {
            return None;
        }
        normalise_by(v, c);
        lat.scales[t] = c;
        log_p.push(c);
    }
    Some(log_p.total())
}

/// The backward pass of [`sequence_dynamic`] over the lattices of a possible
/// sequence: the rolling β̂ (in `rolling`, 3·N scratch values), accumulating
/// γ and ξ.
// Index loops: (i, j) address the transition matrix and the flat lattices.
#[allow(clippy::needless_range_loop)]
fn backward_dynamic(
    view: &HmmView<'_>,
    symbols: &[u16],
    lat: &Lattices<'_>,
    rolling: &mut [f64],
    acc: &mut Accumulators<'_>,
) {
    let n = view.shape.n_states();
    let s_count = view.shape.n_streams();
    let a = view.transition;
    let (beta, rest) = rolling.split_at_mut(n);
    let (w, rest) = rest.split_at_mut(n);
    let gamma = &mut rest[..n];
    beta.fill(1.0);
    for t in (0..lat.scales.len()).rev() {
        let alpha_t = &lat.alpha[t * n..(t + 1) * n];
        for j in 0..n {
            gamma[j] = alpha_t[j] * beta[j];
        }
        count_emissions(
            view,
            &symbols[t * s_count..(t + 1) * s_count],
            gamma,
            acc.emission,
        );
        if t == 0 {
            for j in 0..n {
                acc.start[j] += gamma[j];
            }
            break;
        }
        let e = &lat.emissions[t * n..(t + 1) * n];
        for j in 0..n {
            w[j] = e[j] * beta[j];
        }
        normalise_by(w, lat.scales[t]);
        let alpha_prev = &lat.alpha[(t - 1) * n..t * n];
        for i in 0..n {
            let row = &a[i * n..(i + 1) * n];
            let acc_row = &mut acc.transition[i * n..(i + 1) * n];
            let mut b = 0.0;
            for j in 0..n {
                let aw = row[j] * w[j];
                acc_row[j] += alpha_prev[i] * aw;
                b += aw;
            }
            beta[i] = b;
        }
    }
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
