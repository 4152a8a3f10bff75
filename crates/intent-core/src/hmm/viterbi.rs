//! Viterbi decoding: the most likely state path and its log-probability (the
//! paper's problem 2; Viterbi 1967, Rabiner 1989 §III.B eq. 32–35, in log
//! space).

use super::forward::{check_window, ln_emission};
use super::model::HmmView;
use super::window::Window;
use super::workspace::{check_buffer, viterbi_backpointers_len, viterbi_workspace_len};
use crate::math::ln;
use crate::Error;

/// Writes the most likely state sequence q*_0..q*_{T−1} into `path` (exactly
/// T entries) and returns ln P(O, q* | model).
///
/// δ_0(j) = ln π_j + ln b_j(O_0); δ_t(j) = max_i [δ_{t−1}(i) + ln a_ij] +
/// ln b_j(O_t), ψ_t(j) the maximising i; q*_{T−1} = argmax_j δ_{T−1}(j),
/// q*_t = ψ_{t+1}(q*_{t+1}). Ties go to the lowest state index. If the
/// sequence is impossible the result is `f64::NEG_INFINITY` and `path` is all
/// zeros.
///
/// `work` needs [`viterbi_workspace_len`]`(N)` elements and `backpointers`
/// [`viterbi_backpointers_len`]`(N, T)`.
///
/// # Errors
/// As [`crate::hmm::log_likelihood`]; [`Error::LengthMismatch`] if `path`
/// does not hold T entries; [`Error::BufferTooSmall`] for short buffers.
pub fn viterbi(
    model: &HmmView<'_>,
    window: &Window<'_>,
    work: &mut [f64],
    backpointers: &mut [usize],
    path: &mut [usize],
) -> Result<f64, Error> {
    check_window(model, window)?;
    let n = model.n_states();
    let t_len = window.len();
    check_buffer("work", viterbi_workspace_len(n), work.len())?;
    check_buffer(
        "backpointers",
        viterbi_backpointers_len(n, t_len),
        backpointers.len(),
    )?;
    if path.len() != t_len {
        return Err(Error::LengthMismatch {
            what: "path",
            expected: t_len,
            actual: path.len(),
        });
    }
    let (ln_a, rest) = work.split_at_mut(n * n);
    let (delta, rest) = rest.split_at_mut(n);
    let next = &mut rest[..n];
    for (l, &a) in ln_a.iter_mut().zip(model.transition) {
        *l = ln(a);
    }
    for (t, tuple) in window.iter().enumerate() {
        if t == 0 {
            for (j, d) in delta.iter_mut().enumerate() {
                *d = ln(model.start[j]) + ln_emission(model, tuple, j);
            }
            continue;
        }
        let psi = &mut backpointers[t * n..(t + 1) * n];
        for j in 0..n {
            let mut best = f64::NEG_INFINITY;
            let mut arg = 0;
            for i in 0..n {
                let v = delta[i] + ln_a[i * n + j];
                if v > best {
                    best = v;
                    arg = i;
                }
            }
            psi[j] = arg;
            next[j] = best + ln_emission(model, tuple, j);
        }
        delta.copy_from_slice(next);
    }
    let mut best = f64::NEG_INFINITY;
    let mut state = 0;
    for (j, &d) in delta.iter().enumerate() {
        if d > best {
            best = d;
            state = j;
        }
    }
    if best == f64::NEG_INFINITY {
        path.fill(0);
        return Ok(best);
    }
    path[t_len - 1] = state;
    for t in (1..t_len).rev() {
        state = backpointers[t * n + state];
        path[t - 1] = state;
    }
    Ok(best)
}
