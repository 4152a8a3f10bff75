//! The scaled forward lattice, the scaled backward pass and state posteriors
//! (Rabiner 1989 §V.A, eq. 91–93 with the scaling of §V.A).
//!
//! With c_t = Σ_j (Σ_i α̂_{t−1}(i) a_ij) b_j(O_t) (c_0 = Σ_j π_j b_j(O_0)),
//! α̂_t = α_t / (c_0 ⋯ c_t) sums to one over the states, β̂_{T−1} = 1 and
//! β̂_t(i) = Σ_j a_ij b_j(O_{t+1}) β̂_{t+1}(j) / c_{t+1}; then
//! γ_t(i) = P(q_t = i | O) = α̂_t(i) β̂_t(i) and ln P(O) = Σ_t ln c_t.

use super::forward::{check_window, mul_emission, mul_transition, LogAccumulator};
use super::model::HmmView;
use super::window::Window;
use super::workspace::{backward_workspace_len, check_buffer, posteriors_workspace_len};
use crate::Error;

/// Fills α̂ (`alpha`, T×N row-major) and the scale factors c_t (`scales`, T)
/// and returns ln P(O | model).
///
/// For an impossible sequence the first step whose scale is zero and every
/// later one are written as zeros (α̂ and c), and the result is
/// `f64::NEG_INFINITY`.
///
/// # Errors
/// As [`crate::hmm::log_likelihood`], and [`Error::BufferTooSmall`] if
/// `alpha` holds fewer than T·N or `scales` fewer than T elements.
pub fn forward_scaled(
    model: &HmmView<'_>,
    window: &Window<'_>,
    alpha: &mut [f64],
    scales: &mut [f64],
) -> Result<f64, Error> {
    check_window(model, window)?;
    let n = model.n_states();
    let t_len = window.len();
    check_buffer("alpha", t_len * n, alpha.len())?;
    check_buffer("scales", t_len, scales.len())?;
    Ok(forward_lattice(
        model,
        window,
        &mut alpha[..t_len * n],
        &mut scales[..t_len],
    ))
}

/// The scaled forward pass over a checked window.
fn forward_lattice(
    model: &HmmView<'_>,
    window: &Window<'_>,
    alpha: &mut [f64],
    scales: &mut [f64],
) -> f64 {
    let n = model.n_states();
    let mut acc = LogAccumulator::new();
    let mut impossible = false;
    for (t, tuple) in window.iter().enumerate() {
        let (done, rest) = alpha.split_at_mut(t * n);
        let v = &mut rest[..n];
        if impossible {
            v.fill(0.0);
            scales[t] = 0.0;
            continue;
        }
        if t == 0 {
            v.copy_from_slice(model.start);
        } else {
            mul_transition(model.transition, n, &done[(t - 1) * n..], v);
        }
        mul_emission(model, tuple, v);
        let c: f64 = v.iter().sum();
        if c <= 0.0 {
            impossible = true;
            v.fill(0.0);
            scales[t] = 0.0;
            continue;
        }
        let r = 1.0 / c;
        if r.is_finite() {
            v.iter_mut().for_each(|x| *x *= r);
        } else {
            v.iter_mut().for_each(|x| *x /= c);
        }
        scales[t] = c;
        acc.push(c);
    }
    if impossible {
        f64::NEG_INFINITY
    } else {
        acc.total()
    }
}

/// Fills β̂ (`beta`, T×N row-major) from the scale factors `scales` that
/// [`forward_scaled`] returned for the same model and window.
///
/// `work` needs [`backward_workspace_len`]`(N)` elements.
///
/// # Errors
/// As [`crate::hmm::log_likelihood`]; [`Error::BufferTooSmall`] for short
/// buffers; [`Error::OutOfRange`] if a scale is not positive and finite (the
/// sequence is impossible: it has no posterior).
pub fn backward_scaled(
    model: &HmmView<'_>,
    window: &Window<'_>,
    scales: &[f64],
    beta: &mut [f64],
    work: &mut [f64],
) -> Result<(), Error> {
    check_window(model, window)?;
    let n = model.n_states();
    let t_len = window.len();
    check_buffer("scales", t_len, scales.len())?;
    check_buffer("beta", t_len * n, beta.len())?;
    check_buffer("work", backward_workspace_len(n), work.len())?;
    if scales[..t_len].iter().any(|&c| !(c > 0.0 && c.is_finite())) {
        return Err(Error::OutOfRange {
            what:
                "scales (must be the positive scales of forward_scaled; the sequence is impossible)",
        });
    }
    let w = &mut work[..n];
    beta[(t_len - 1) * n..t_len * n].fill(1.0);
    for t in (1..t_len).rev() {
        let (before, after) = beta.split_at_mut(t * n);
        let next = &after[..n];
        let Some(tuple) = window.tuple(t) else {
            break;
        };
        // w_j = b_j(O_t) β̂_t(j) / c_t
        w.copy_from_slice(next);
        mul_emission(model, tuple, w);
        let r = scales[t];
        w.iter_mut().for_each(|x| *x /= r);
        let out = &mut before[(t - 1) * n..];
        for (i, row) in model.transition.chunks_exact(n).enumerate() {
            out[i] = row.iter().zip(w.iter()).map(|(a, x)| a * x).sum();
        }
    }
    Ok(())
}

/// Writes the state posteriors γ_t(i) = P(q_t = i | O, model) into `gamma`
/// (T×N row-major; each row sums to one) and returns ln P(O | model).
///
/// For an impossible sequence `gamma` is all zeros and the result is
/// `f64::NEG_INFINITY`. `work` needs
/// [`posteriors_workspace_len`]`(N, T)` elements.
///
/// # Errors
/// As [`crate::hmm::log_likelihood`]; [`Error::BufferTooSmall`] for short
/// buffers.
pub fn posteriors(
    model: &HmmView<'_>,
    window: &Window<'_>,
    work: &mut [f64],
    gamma: &mut [f64],
) -> Result<f64, Error> {
    check_window(model, window)?;
    let n = model.n_states();
    let t_len = window.len();
    check_buffer("work", posteriors_workspace_len(n, t_len), work.len())?;
    check_buffer("gamma", t_len * n, gamma.len())?;
    let gamma = &mut gamma[..t_len * n];
    let (scales, rest) = work.split_at_mut(t_len);
    let (beta, rest) = rest.split_at_mut(n);
    let (beta_prev, rest) = rest.split_at_mut(n);
    let w = &mut rest[..n];
    // α̂ goes straight into `gamma`; the backward pass multiplies β̂ in.
    let ll = forward_lattice(model, window, gamma, scales);
    if ll == f64::NEG_INFINITY {
        gamma.fill(0.0);
        return Ok(ll);
    }
    beta.fill(1.0);
    for t in (0..t_len).rev() {
        if t + 1 < t_len {
            let Some(tuple) = window.tuple(t + 1) else {
                break;
            };
            w.copy_from_slice(beta);
            mul_emission(model, tuple, w);
            let c = scales[t + 1];
            w.iter_mut().for_each(|x| *x /= c);
            for (i, row) in model.transition.chunks_exact(n).enumerate() {
                beta_prev[i] = row.iter().zip(w.iter()).map(|(a, x)| a * x).sum();
            }
            beta.copy_from_slice(beta_prev);
        }
        gamma[t * n..(t + 1) * n]
            .iter_mut()
            .zip(beta.iter())
            .for_each(|(g, b)| *g *= b);
    }
    Ok(ll)
}
