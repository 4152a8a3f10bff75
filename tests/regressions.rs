//! Regression tests, one per bug found by fuzzing, sweeps or review, each
//! named after what broke, with a header giving the cause and the fix.

use intent::core::hmm::Window;

/// `Window::ring` over an empty buffer with a non-zero `oldest`.
///
/// Cause: the capacity check `oldest < capacity` was skipped for an empty
/// buffer ("non-empty ring" only), and the head was then sliced as
/// `buffer[oldest * S..0]`, which panics for `oldest > 0`. Found by review of
/// the core's slicing sites while writing docs/errors.md (the panic-freedom
/// argument). Fix: an empty buffer gives the empty window whatever `oldest`.
#[test]
fn window_ring_over_an_empty_buffer_with_nonzero_oldest() {
    for n_streams in [1, 2, 3] {
        for oldest in [1, 7, usize::MAX] {
            let w = Window::ring(&[], n_streams, oldest, 0).unwrap();
            assert!(w.is_empty());
            assert_eq!(w.iter().count(), 0);
        }
    }
    // A non-empty buffer still refuses an `oldest` past its capacity.
    assert!(Window::ring(&[0, 0], 1, 2, 0).is_err());
    assert!(Window::ring(&[0, 0], 1, 0, 3).is_err());
}
