//! Workspace length queries: how many `f64` (or `usize`) elements each routine
//! needs from its caller, in the spirit of RustFFT's
//! `get_inplace_scratch_len`.
//!
//! Every routine accepts a longer buffer and uses its beginning.

use super::model::Shape;
use crate::Error;

/// Workspace of [`crate::hmm::log_likelihood`] and
/// [`crate::hmm::log_likelihood_log_space`]: 2·N.
pub fn forward_workspace_len(n_states: usize) -> usize {
    2 * n_states
}

/// Workspace of [`crate::hmm::posteriors`] for a window of `len` tuples:
/// `len` + 3·N.
pub fn posteriors_workspace_len(n_states: usize, len: usize) -> usize {
    len + 3 * n_states
}

/// Workspace of [`crate::hmm::accumulate_emission_counts`] for a window of
/// `len` tuples: the posteriors (`len` · N) and the workspace of
/// [`crate::hmm::posteriors`] (`len` + 3·N).
pub fn emission_counts_workspace_len(n_states: usize, len: usize) -> usize {
    len * n_states + posteriors_workspace_len(n_states, len)
}

/// Workspace of [`crate::hmm::backward_scaled`]: N.
pub fn backward_workspace_len(n_states: usize) -> usize {
    n_states
}

/// `f64` workspace of [`crate::hmm::viterbi`]: N² + 2·N.
pub fn viterbi_workspace_len(n_states: usize) -> usize {
    n_states * n_states + 2 * n_states
}

/// Back-pointer buffer of [`crate::hmm::viterbi`] for a window of `len`
/// tuples: `len` · N.
pub fn viterbi_backpointers_len(n_states: usize, len: usize) -> usize {
    len * n_states
}

/// Workspace of [`crate::hmm::baum_welch`] when the longest training sequence
/// has `max_len` tuples: the accumulators (N + N² + N·Σ M_s) followed by the
/// per-sequence lattices (`max_len` · (2·N + 1)) and 3·N rolling values.
///
/// [`crate::hmm::Sequences::max_len`] gives `max_len`.
pub fn baum_welch_workspace_len(shape: &Shape<'_>, max_len: usize) -> usize {
    let n = shape.n_states();
    n + n * n + shape.emission_len() + max_len * (2 * n + 1) + 3 * n
}

/// [`Error::BufferTooSmall`] unless `actual >= required`.
pub(crate) fn check_buffer(
    what: &'static str,
    required: usize,
    actual: usize,
) -> Result<(), Error> {
    if actual < required {
        Err(Error::BufferTooSmall {
            what,
            required,
            actual,
        })
    } else {
        Ok(())
    }
}
