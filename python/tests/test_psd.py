"""PSD framing against scipy.signal.spectrogram, batch against streaming."""

from __future__ import annotations

import numpy as np
import pytest

import intent_assist as ia

signal = pytest.importorskip("scipy.signal")

# float32 kernel (FFT and powers) against scipy's float64: a few ulps of
# float32 (6e-8) accumulated over 16 points, relative to each bin.
PSD_RTOL = 1e-5
# A bin far below the frame's largest (white noise puts some 1e-5 below it)
# carries the FFT's float32 cancellation error, which scales with the peak:
# such bins are compared absolutely, against 1e-7 of the frame's peak.
PSD_ATOL_OF_PEAK = 1e-7


def scipy_psd(x, k=16, hop=8, window=None):
    window = np.hamming(k) if window is None else window
    _, _, sxx = signal.spectrogram(
        x, fs=k, window=window, nperseg=k, noverlap=k - hop, detrend=False, scaling="density", mode="psd"
    )
    return sxx.T


@pytest.mark.parametrize("k,hop", [(16, 8), (8, 4), (32, 8), (64, 64), (256, 100)])
def test_equals_scipy_spectrogram(rng, k, hop):
    x = rng.normal(size=40 * k) * 0.05 + 0.02 * np.sin(np.arange(40 * k) * 0.3)
    ours = ia.psd_frames(x, k=k, hop=hop)
    theirs = scipy_psd(x.astype(np.float32).astype(np.float64), k, hop)
    assert ours.dtype == np.float32 and ours.shape == theirs.shape == ((len(x) - k) // hop + 1, k // 2 + 1)
    atol = PSD_ATOL_OF_PEAK * theirs.max(axis=1, keepdims=True)
    assert np.all(np.abs(ours - theirs) <= PSD_RTOL * np.abs(theirs) + atol)


def test_periodic_window_equals_scipy_hamming_string(rng):
    x = rng.normal(size=400)
    ours = ia.psd_frames(x, window="hamming_periodic")
    theirs = scipy_psd(x.astype(np.float32).astype(np.float64), window=signal.get_window("hamming", 16))
    np.testing.assert_allclose(ours, theirs, rtol=PSD_RTOL)
    # And the two windows really differ (scipy's string default is periodic).
    assert not np.allclose(ia.psd_frames(x), ours, rtol=1e-2)


def test_float32_input_is_used_as_is(rng):
    x = rng.normal(size=1000).astype(np.float32)
    np.testing.assert_array_equal(ia.psd_frames(x), ia.psd_frames(x.astype(np.float64)))
    np.testing.assert_array_equal(ia.psd_frames(list(x)), ia.psd_frames(x))
    np.testing.assert_array_equal(ia.psd_frames(x[::-1].copy()[::-1]), ia.psd_frames(x))


def test_framer_equals_batch_bit_for_bit(rng):
    x = rng.normal(size=1003)
    batch = ia.psd_frames(x)
    framer = ia.PsdFramer()
    one_by_one = [p for p in (framer.push(v) for v in x) if p is not None]
    np.testing.assert_array_equal(np.array(one_by_one), batch)
    framer = ia.PsdFramer()
    pieces = [framer.push_many(part) for part in np.array_split(x, [5, 17, 18, 400, 999])]
    np.testing.assert_array_equal(np.concatenate(pieces), batch)
    assert framer.buffered == (len(x) - 16) % 8 + 8
    framer.reset()
    assert framer.buffered == 0 and framer.push_many(x[:15]).shape == (0, 9)


def test_short_signal_gives_no_frames():
    assert ia.psd_frames(np.zeros(15)).shape == (0, 9)
    assert ia.psd_frames(np.zeros(0)).shape == (0, 9)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(k=20), "frame length 20"),
        (dict(hop=0), "hop 0"),
        (dict(hop=17), "hop 17"),
        (dict(k=-16), "`k` must be >= 0"),
        (dict(window="hann"), "`window`"),
    ],
)
def test_bad_framing_raises(kwargs, match):
    with pytest.raises(ia.InputError, match=match):
        ia.psd_frames(np.zeros(64), **kwargs)
    with pytest.raises(ValueError, match=match):
        ia.PsdFramer(**kwargs)


@pytest.mark.parametrize(
    "x,match",
    [
        (np.array([0.0, np.nan, 1.0] * 10), r"NaN or infinite value at index \(1,\)"),
        (np.array([0.0] * 20 + [1e39]), r"beyond float32's range \(about ±3.4e38\) at index \(20,\)"),
        (np.zeros((4, 16)), r"shape \(n_samples,\)"),
        (np.zeros(20, dtype=complex), "real numbers"),
        ("abc", "real numbers"),
        ([[1.0], [1.0, 2.0]], "cannot be read as an array"),
    ],
)
def test_bad_signal_raises(x, match):
    with pytest.raises(ia.InputError, match=match):
        ia.psd_frames(x)


def test_framer_rejects_bad_samples_and_keeps_its_state():
    framer = ia.PsdFramer()
    framer.push_many(np.ones(10))
    with pytest.raises(ValueError, match="sample"):
        framer.push(float("nan"))
    with pytest.raises(ValueError, match=r"index \(2,\)"):
        framer.push_many([1.0, 2.0, np.inf])
    assert framer.buffered == 10
    assert repr(framer) == 'PsdFramer(k=16, hop=8, window="hamming")'
    assert (framer.k, framer.hop, framer.n_bins, framer.window) == (16, 8, 9, "hamming")
