//! Forward scoring: ln P(O | model) by the scaled forward procedure (paper
//! eq. 5–6; Rabiner 1989 §V.A), and its log-space twin.
//!
//! # Impossible sequences
//! A sequence whose probability under the model is zero (a symbol a reachable
//! state cannot emit, a transition the topology forbids) scores
//! `f64::NEG_INFINITY`: a value, not an error, never NaN. Such a score is
//! exact up to one limit of `f64`: a product of per-stream emission
//! probabilities that underflows (below about 1e-308 for one step) counts as
//! zero. [`log_likelihood_log_space`] sums logarithms instead and has no such
//! limit.
//!
//! # How the scaled score is computed
//! The forward variables α_t(j) = P(O_0..O_t, q_t = j) shrink geometrically
//! with t, so they are kept scaled: α̂_t = α_t / Π_{τ≤t} c_τ and
//! ln P = Σ_t ln c_t (Rabiner's scaling). Any positive scale factors give the
//! same result; [`log_likelihood`] rescales only when Σ_j α̂_t(j) drops below
//! [`RESCALE_BELOW`] (every step's division and logarithm would otherwise sit
//! on the serial dependency chain from one step to the next) and falls back
//! to per-step normalisation, with logarithms of products of scales taken
//! before they underflow, if one step shrinks the sum below [`FALLBACK_BELOW`].
//!
//! Fast paths, chosen at run time and equal to the general recursion to
//! rounding: N = 5 uses fixed-size arrays and balanced sums; an upper
//! bidiagonal A (left-right with a maximum jump of one, the paper's model)
//! skips its exact-zero terms (bit-identical); the classifier advances runs
//! of four N = 5 models in lock-step so their independent chains overlap.

use super::model::HmmView;
use super::window::Window;
use super::workspace::{check_buffer, forward_workspace_len};
use crate::math::{exp, ln};
use crate::Error;

/// The lazy scorer rescales α̂ when its sum falls below this value (about
/// 2⁻²¹²): far above the smallest normal `f64` (2.2e-308), so a following step
/// would have to multiply the sum by less than 1e-216 to lose precision.
pub const RESCALE_BELOW: f64 = 1e-64;

/// If one step leaves Σ α̂ below this value, the lazy scorer recomputes the
/// sequence with per-step normalisation (states with α̂ near the subnormal
/// range would otherwise lose bits).
pub const FALLBACK_BELOW: f64 = 1e-280;

/// Products of scale factors are multiplied until they would fall below this
/// value, and only then is their logarithm added: one `ln` per many steps,
/// never an underflow.
const PRODUCT_FLUSH_BELOW: f64 = 1e-200;

/// Σ ln c_t, computed as ln of running products with an underflow guard.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LogAccumulator {
    sum: f64,
    product: f64,
}

impl LogAccumulator {
    pub(crate) fn new() -> Self {
        Self {
            sum: 0.0,
            product: 1.0,
        }
    }

    /// Adds ln c for a scale factor 0 < c ≤ about 1.
    #[inline]
    pub(crate) fn push(&mut self, c: f64) {
        let p = self.product * c;
        if p < PRODUCT_FLUSH_BELOW {
            self.sum += ln(self.product) + ln(c);
            self.product = 1.0;
        } else {
            self.product = p;
        }
    }

    pub(crate) fn total(&self) -> f64 {
        self.sum + ln(self.product)
    }
}

/// Checks a window against a model: non-empty, same streams, symbols in range.
pub(crate) fn check_window(model: &HmmView<'_>, window: &Window<'_>) -> Result<(), Error> {
    if window.is_empty() {
        return Err(Error::Empty {
            what: "observation sequence",
        });
    }
    window.check_symbols(model.shape.n_symbols())
}

/// Multiplies `v[j]` by b_j(tuple) = Π_s b_j^s(tuple[s]) (paper eq. 7).
#[inline]
pub(crate) fn mul_emission(model: &HmmView<'_>, tuple: &[u16], v: &mut [f64]) {
    let n = model.shape.n_states();
    let mut offset = 0;
    for (&o, &m) in tuple.iter().zip(model.shape.n_symbols()) {
        let column = &model.emission[offset + usize::from(o)..];
        for (j, vj) in v.iter_mut().enumerate().take(n) {
            *vj *= column[j * m];
        }
        offset += n * m;
    }
}

/// `v = u · A` (v_j = Σ_i u_i a_ij).
#[inline]
pub(crate) fn mul_transition(transition: &[f64], n: usize, u: &[f64], v: &mut [f64]) {
    v.fill(0.0);
    for (ui, row) in u.iter().zip(transition.chunks_exact(n)) {
        for (vj, aij) in v.iter_mut().zip(row) {
            *vj += ui * aij;
        }
    }
}

/// The natural-log likelihood ln P(O | model) of the window's tuples,
/// `f64::NEG_INFINITY` if the sequence is impossible under the model.
///
/// `work` needs [`forward_workspace_len`]`(N)` elements. For N = 5 a
/// fixed-size kernel is used (chosen at run time); it gives the same result
/// as the general one to rounding.
///
/// # Errors
/// [`Error::Empty`] for an empty window, [`Error::Mismatch`] if the window's
/// stream count differs from the model's, [`Error::SymbolOutOfRange`] for a
/// symbol outside its alphabet, [`Error::BufferTooSmall`] for a short `work`.
///
/// # Examples
/// ```
/// use intent_core::hmm::{log_likelihood, HmmView, Shape, Window};
/// let m = [2usize];
/// let shape = Shape::new(1, &m).unwrap();
/// let model = HmmView::new(shape, &[1.0], &[1.0], &[0.25, 0.75]).unwrap();
/// let obs = [1u16, 1, 0];
/// let mut work = [0.0; 2];
/// let ll = log_likelihood(&model, &Window::new(&obs, 1).unwrap(), &mut work).unwrap();
/// assert!((ll - (0.75f64 * 0.75 * 0.25).ln()).abs() < 1e-12);
/// ```
pub fn log_likelihood(
    model: &HmmView<'_>,
    window: &Window<'_>,
    work: &mut [f64],
) -> Result<f64, Error> {
    check_window(model, window)?;
    let n = model.n_states();
    check_buffer("work", forward_workspace_len(n), work.len())?;
    Ok(score_unchecked(model, window, work))
}

/// Scores a window already checked against the model, with `work` of at
/// least 2·N.
pub(crate) fn score_unchecked(model: &HmmView<'_>, window: &Window<'_>, work: &mut [f64]) -> f64 {
    let lazy = if model.n_states() == 5 {
        lazy5(model, window)
    } else {
        lazy_general(model, window, work)
    };
    match lazy {
        Some(ll) => ll,
        None => normalised(model, window, work),
    }
}

/// Σ of a slice, in a fixed order.
#[inline]
fn sum(v: &[f64]) -> f64 {
    v.iter().sum()
}

/// Lazily rescaled forward for any N; `None` asks for the per-step fallback.
fn lazy_general(model: &HmmView<'_>, window: &Window<'_>, work: &mut [f64]) -> Option<f64> {
    let n = model.n_states();
    let (u, rest) = work.split_at_mut(n);
    let mut u: &mut [f64] = u;
    let mut v: &mut [f64] = &mut rest[..n];
    let mut tuples = window.iter();
    let first = tuples.next()?;
    u.copy_from_slice(model.start);
    mul_emission(model, first, u);
    let mut log_scale = 0.0;
    let mut s = sum(u);
    if s < RESCALE_BELOW {
        if s < FALLBACK_BELOW {
            return None;
        }
        log_scale += ln(s);
        let r = 1.0 / s;
        u.iter_mut().for_each(|x| *x *= r);
    }
    for tuple in tuples {
        mul_transition(model.transition, n, u, v);
        mul_emission(model, tuple, v);
        core::mem::swap(&mut u, &mut v);
        s = sum(u);
        if s < RESCALE_BELOW {
            if s < FALLBACK_BELOW {
                return None;
            }
            log_scale += ln(s);
            let r = 1.0 / s;
            u.iter_mut().for_each(|x| *x *= r);
        }
    }
    Some(log_scale + ln(sum(u)))
}

/// Per-state emission for N = 5: `v[j] *= b_j(tuple)`.
#[inline(always)]
fn mul_emission5(model: &HmmView<'_>, tuple: &[u16], v: &mut [f64; 5]) {
    let mut offset = 0;
    for (&o, &m) in tuple.iter().zip(model.shape.n_symbols()) {
        let start = offset + usize::from(o);
        let column = &model.emission[start..start + 4 * m + 1];
        v[0] *= column[0];
        v[1] *= column[m];
        v[2] *= column[2 * m];
        v[3] *= column[3 * m];
        v[4] *= column[4 * m];
        offset += 5 * m;
    }
}

/// The 5×5 transition matrix as an array.
#[inline]
pub(crate) fn transition5(model: &HmmView<'_>) -> [[f64; 5]; 5] {
    let mut a = [[0.0; 5]; 5];
    for (row, src) in a.iter_mut().zip(model.transition.chunks_exact(5)) {
        row.copy_from_slice(src);
    }
    a
}

/// Whether a 5-state transition matrix is upper bidiagonal (left-right with
/// a maximum jump of one, the paper's topology): a_ij = 0 unless j ∈ {i, i+1}.
pub(crate) fn is_bidiagonal5(transition: &[f64]) -> bool {
    transition
        .iter()
        .enumerate()
        .all(|(k, &a)| a == 0.0 || matches!((k % 5).wrapping_sub(k / 5), 0 | 1))
}

/// `u · A` for N = 5, each sum as a balanced tree (shorter dependency chain).
/// With `BAND` (A upper bidiagonal) the known zero terms are skipped; the
/// result is bit-identical, since adding an exact zero changes nothing.
#[inline(always)]
fn step5<const BAND: bool>(u: &[f64; 5], a: &[[f64; 5]; 5]) -> [f64; 5] {
    let mut v = [0.0; 5];
    if BAND {
        v[0] = u[0] * a[0][0];
        for j in 1..5 {
            v[j] = u[j - 1] * a[j - 1][j] + u[j] * a[j][j];
        }
    } else {
        for (j, vj) in v.iter_mut().enumerate() {
            *vj = (u[0] * a[0][j] + u[1] * a[1][j])
                + (u[2] * a[2][j] + u[3] * a[3][j])
                + u[4] * a[4][j];
        }
    }
    v
}

#[inline(always)]
fn sum5(u: &[f64; 5]) -> f64 {
    (u[0] + u[1]) + (u[2] + u[3]) + u[4]
}

/// Lazily rescaled forward for N = 5; `None` asks for the per-step fallback.
fn lazy5(model: &HmmView<'_>, window: &Window<'_>) -> Option<f64> {
    if is_bidiagonal5(model.transition) {
        lazy5_kernel::<true>(model, window)
    } else {
        lazy5_kernel::<false>(model, window)
    }
}

fn lazy5_kernel<const BAND: bool>(model: &HmmView<'_>, window: &Window<'_>) -> Option<f64> {
    let a = transition5(model);
    let mut tuples = window.iter();
    let first = tuples.next()?;
    let mut u = [0.0; 5];
    u.copy_from_slice(model.start.get(..5)?);
    mul_emission5(model, first, &mut u);
    let mut log_scale = 0.0;
    let s = sum5(&u);
    if s < RESCALE_BELOW {
        if s < FALLBACK_BELOW {
            return None;
        }
        log_scale += ln(s);
        let r = 1.0 / s;
        u.iter_mut().for_each(|x| *x *= r);
    }
    for tuple in tuples {
        let mut v = step5::<BAND>(&u, &a);
        mul_emission5(model, tuple, &mut v);
        u = v;
        let s = sum5(&u);
        if s < RESCALE_BELOW {
            if s < FALLBACK_BELOW {
                return None;
            }
            log_scale += ln(s);
            let r = 1.0 / s;
            u.iter_mut().for_each(|x| *x *= r);
        }
    }
    Some(log_scale + ln(sum5(&u)))
}

/// Lanes of the lock-step scorer: models advanced together.
const LANES: usize = 4;

/// `v[j][k] *= b_j^{(k)}(tuple)` for the four lock-step models.
#[inline(always)]
fn mul_emission5x4(models: &[&HmmView<'_>; LANES], tuple: &[u16], v: &mut [[f64; LANES]; 5]) {
    let mut offset = 0;
    for (&o, &m) in tuple.iter().zip(models[0].shape.n_symbols()) {
        let start = offset + usize::from(o);
        for (k, model) in models.iter().enumerate() {
            let column = &model.emission[start..start + 4 * m + 1];
            v[0][k] *= column[0];
            v[1][k] *= column[m];
            v[2][k] *= column[2 * m];
            v[3][k] *= column[3 * m];
            v[4][k] *= column[4 * m];
        }
        offset += 5 * m;
    }
}

/// Elements per (stream, symbol) in a packed lock-step emission table: one
/// value per state and lane.
pub(crate) const PACKED_BLOCK: usize = 5 * LANES;

/// Writes the lane-major emission table of a lock-step group of four N = 5
/// models sharing alphabets: entry `((Σ_{r<s} M_r + o) · 5 + j) · 4 + k` =
/// b_j^s(o) of model k, so one step reads 20 contiguous values per stream.
/// `out` holds at least Σ_s M_s · 20 elements.
pub(crate) fn pack_group5x4(models: [&HmmView<'_>; LANES], out: &mut [f64]) {
    let mut offset = 0;
    let mut symbol_base = 0;
    for &m in models[0].shape.n_symbols() {
        for o in 0..m {
            let block = &mut out[(symbol_base + o) * PACKED_BLOCK..][..PACKED_BLOCK];
            for j in 0..5 {
                for (k, model) in models.iter().enumerate() {
                    block[j * LANES + k] = model.emission[offset + j * m + o];
                }
            }
        }
        offset += 5 * m;
        symbol_base += m;
    }
}

/// `v[j][k] *= b_j^{(k)}(tuple)` from a packed table ([`pack_group5x4`]);
/// the same products in the same order as [`mul_emission5x4`].
#[inline(always)]
fn mul_emission5x4_packed(
    table: &[f64],
    n_symbols: &[usize],
    tuple: &[u16],
    v: &mut [[f64; LANES]; 5],
) {
    let mut symbol_base = 0;
    for (&o, &m) in tuple.iter().zip(n_symbols) {
        let start = (symbol_base + usize::from(o)) * PACKED_BLOCK;
        let block = &table[start..start + PACKED_BLOCK];
        for (j, row) in v.iter_mut().enumerate() {
            for (k, x) in row.iter_mut().enumerate() {
                *x *= block[j * LANES + k];
            }
        }
        symbol_base += m;
    }
}

/// The emission gather of the lock-step kernel, from the models or a packed table.
#[inline(always)]
fn emit5x4<const PACKED: bool>(
    models: &[&HmmView<'_>; LANES],
    table: &[f64],
    n_symbols: &[usize],
    tuple: &[u16],
    v: &mut [[f64; LANES]; 5],
) {
    if PACKED {
        mul_emission5x4_packed(table, n_symbols, tuple, v);
    } else {
        mul_emission5x4(models, tuple, v);
    }
}

/// Rescales the lanes whose sum fell below [`RESCALE_BELOW`]; marks as
/// failed (and resets) those below [`FALLBACK_BELOW`].
#[inline(always)]
fn rescale5x4(u: &mut [[f64; LANES]; 5], log_scale: &mut [f64; LANES], failed: &mut [bool; LANES]) {
    let mut s = [0.0; LANES];
    for (k, sk) in s.iter_mut().enumerate() {
        *sk = (u[0][k] + u[1][k]) + (u[2][k] + u[3][k]) + u[4][k];
    }
    if s.iter().any(|&x| x < RESCALE_BELOW) {
        for (k, &sk) in s.iter().enumerate() {
            if sk < RESCALE_BELOW {
                if sk < FALLBACK_BELOW {
                    failed[k] = true;
                    // Keep the lane finite; its result is discarded.
                    u.iter_mut().for_each(|row| row[k] = 0.2);
                } else {
                    log_scale[k] += ln(sk);
                    let r = 1.0 / sk;
                    u.iter_mut().for_each(|row| row[k] *= r);
                }
            }
        }
    }
}

/// Four N = 5 models advanced in lock-step over the same window (their
/// independent dependency chains interleave); `None` for a model that needs
/// the per-step fallback.
/// `packed`, if given, is the group's table from [`pack_group5x4`].
pub(crate) fn lockstep5x4(
    models: [&HmmView<'_>; LANES],
    packed: Option<&[f64]>,
    window: &Window<'_>,
) -> [Option<f64>; LANES] {
    let band = models.iter().all(|m| is_bidiagonal5(m.transition));
    match (band, packed) {
        (true, Some(table)) => lockstep5x4_kernel::<true, true>(models, table, window),
        (false, Some(table)) => lockstep5x4_kernel::<false, true>(models, table, window),
        (true, None) => lockstep5x4_kernel::<true, false>(models, &[], window),
        (false, None) => lockstep5x4_kernel::<false, false>(models, &[], window),
    }
}

// Index loops: the same (i, j, k) addresses differently shaped arrays.
#[allow(clippy::needless_range_loop)]
fn lockstep5x4_kernel<const BAND: bool, const PACKED: bool>(
    models: [&HmmView<'_>; LANES],
    table: &[f64],
    window: &Window<'_>,
) -> [Option<f64>; LANES] {
    let n_symbols = models[0].shape.n_symbols();
    // at[i][j][k] = a_ij of model k: the innermost index runs over models.
    let mut at = [[[0.0; LANES]; 5]; 5];
    let mut u = [[0.0; LANES]; 5];
    for (k, model) in models.iter().enumerate() {
        for (i, (row, src)) in at
            .iter_mut()
            .zip(model.transition.chunks_exact(5))
            .enumerate()
        {
            for (cell, &a) in row.iter_mut().zip(src) {
                cell[k] = a;
            }
            u[i][k] = model.start[i];
        }
    }
    let mut log_scale = [0.0; LANES];
    let mut failed = [false; LANES];
    let mut tuples = window.iter();
    let Some(first) = tuples.next() else {
        return [None; LANES];
    };
    emit5x4::<PACKED>(&models, table, n_symbols, first, &mut u);
    rescale5x4(&mut u, &mut log_scale, &mut failed);
    // Σ α̂ never grows (c_t ≤ 1), so checking it every other step sees every
    // fall below the thresholds that a per-step check would, one step later
    // at most, and the thresholds leave room for two steps.
    let mut odd = false;
    for tuple in tuples {
        // Gather the emissions first so the product below stays vectorised.
        let mut e = [[1.0; LANES]; 5];
        emit5x4::<PACKED>(&models, table, n_symbols, tuple, &mut e);
        let mut v = [[0.0; LANES]; 5];
        if BAND {
            for k in 0..LANES {
                v[0][k] = u[0][k] * at[0][0][k] * e[0][k];
            }
            for j in 1..5 {
                for k in 0..LANES {
                    v[j][k] = (u[j - 1][k] * at[j - 1][j][k] + u[j][k] * at[j][j][k]) * e[j][k];
                }
            }
        } else {
            for j in 0..5 {
                for k in 0..LANES {
                    v[j][k] = ((u[0][k] * at[0][j][k] + u[1][k] * at[1][j][k])
                        + (u[2][k] * at[2][j][k] + u[3][k] * at[3][j][k])
                        + u[4][k] * at[4][j][k])
                        * e[j][k];
                }
            }
        }
        u = v;
        if odd {
            rescale5x4(&mut u, &mut log_scale, &mut failed);
        }
        odd = !odd;
    }
    rescale5x4(&mut u, &mut log_scale, &mut failed);
    let mut out = [None; LANES];
    for (k, o) in out.iter_mut().enumerate() {
        if !failed[k] {
            let s = (u[0][k] + u[1][k]) + (u[2][k] + u[3][k]) + u[4][k];
            *o = Some(log_scale[k] + ln(s));
        }
    }
    out
}

/// Rabiner's per-step normalised forward with rolling buffers (`work` ≥ 2·N).
pub(crate) fn normalised(model: &HmmView<'_>, window: &Window<'_>, work: &mut [f64]) -> f64 {
    let n = model.n_states();
    let (u, rest) = work.split_at_mut(n);
    let mut u: &mut [f64] = u;
    let mut v: &mut [f64] = &mut rest[..n];
    let mut acc = LogAccumulator::new();
    for (t, tuple) in window.iter().enumerate() {
        if t == 0 {
            v.copy_from_slice(model.start);
        } else {
            mul_transition(model.transition, n, u, v);
        }
        mul_emission(model, tuple, v);
        let c = sum(v);
        if c <= 0.0 {
            return f64::NEG_INFINITY;
        }
        let r = 1.0 / c;
        if r.is_finite() {
            v.iter_mut().for_each(|x| *x *= r);
        } else {
            // c is subnormal: dividing keeps every entry at most one.
            v.iter_mut().for_each(|x| *x /= c);
        }
        acc.push(c);
        core::mem::swap(&mut u, &mut v);
    }
    acc.total()
}

/// ln(Σ_i exp(x_i)) without overflow; −∞ if every x_i is −∞.
#[inline]
pub(crate) fn log_sum_exp(x: impl Iterator<Item = f64> + Clone) -> f64 {
    let max = x.clone().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY {
        return f64::NEG_INFINITY;
    }
    max + ln(x.map(|v| exp(v - max)).sum::<f64>())
}

/// ln b_j(tuple) = Σ_s ln b_j^s(tuple[s]), −∞ for a zero factor.
#[inline]
pub(crate) fn ln_emission(model: &HmmView<'_>, tuple: &[u16], j: usize) -> f64 {
    let n = model.n_states();
    let mut offset = 0;
    let mut total = 0.0;
    for (&o, &m) in tuple.iter().zip(model.shape.n_symbols()) {
        total += ln(model.emission[offset + j * m + usize::from(o)]);
        offset += n * m;
    }
    total
}

/// The same ln P(O | model) as [`log_likelihood`], computed entirely in log
/// space (ln α_t(j) = ln b_j(O_t) + ln Σ_i exp(ln α_{t−1}(i) + ln a_ij), with
/// the log-sum-exp shifted by its maximum): slower, but independent of the
/// scaling, which makes it the reference twin of the tests.
///
/// `work` needs [`forward_workspace_len`]`(N)` elements; impossible sequences
/// give `f64::NEG_INFINITY`.
///
/// # Errors
/// As [`log_likelihood`].
pub fn log_likelihood_log_space(
    model: &HmmView<'_>,
    window: &Window<'_>,
    work: &mut [f64],
) -> Result<f64, Error> {
    check_window(model, window)?;
    let n = model.n_states();
    check_buffer("work", forward_workspace_len(n), work.len())?;
    let (u, rest) = work.split_at_mut(n);
    let mut u: &mut [f64] = u;
    let mut v: &mut [f64] = &mut rest[..n];
    let a = model.transition;
    for (t, tuple) in window.iter().enumerate() {
        for (j, vj) in v.iter_mut().enumerate() {
            let into_j = if t == 0 {
                ln(model.start[j])
            } else {
                let prev: &[f64] = u;
                log_sum_exp((0..n).map(|i| prev[i] + ln(a[i * n + j])))
            };
            *vj = into_j + ln_emission(model, tuple, j);
        }
        core::mem::swap(&mut u, &mut v);
    }
    let last: &[f64] = u;
    Ok(log_sum_exp(last.iter().copied()))
}
