"""LBG codebooks against scikit-learn's KMeans, encoding against brute force."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import intent_assist as ia

cluster = pytest.importorskip("sklearn.cluster")

# LBG (splitting) and k-means (k-means++ seeding) find different local optima;
# the issue's bar is "within 20 %" of KMeans(n_init=1)'s inertia.
KMEANS_SLACK = 1.20


def mixture(rng, n=4000, dim=9, clusters=24):
    centres = rng.normal(size=(clusters, dim)) * 2.0
    labels = rng.integers(0, clusters, n)
    return (centres[labels] + rng.normal(scale=0.3, size=(n, dim))).astype(np.float32)


def brute_force(codewords, vectors):
    d = ((vectors[:, None, :].astype(np.float64) - codewords[None, :, :]) ** 2).sum(axis=2)
    return d.argmin(axis=1), d.min(axis=1), d


@pytest.mark.parametrize("size", [8, 32, 64])
def test_distortion_within_20_percent_of_kmeans(rng, size):
    x = mixture(rng)
    cb = ia.Codebook.train(x, size, seed=1)
    km = cluster.KMeans(n_clusters=size, n_init=1, random_state=0).fit(x.astype(np.float64))
    ours = cb.distortion(x)
    theirs = km.inertia_ / len(x)
    assert ours <= KMEANS_SLACK * theirs, (ours, theirs)
    assert cb.codewords.shape == (size, 9) and cb.codewords.dtype == np.float32
    assert cb.dead_codewords_ == 0


def test_encode_is_the_nearest_codeword(rng):
    x = mixture(rng, n=3000)
    cb = ia.Codebook.train(x, 32, seed=4)
    symbols = cb.encode(x)
    assert symbols.dtype == np.uint16 and symbols.shape == (3000,)
    best, dmin, d = brute_force(cb.codewords, x)
    chosen = d[np.arange(len(x)), symbols]
    # Equal to the brute-force minimum up to float32 rounding of the distance.
    np.testing.assert_allclose(chosen, dmin, rtol=1e-5, atol=1e-6)
    assert np.mean(symbols == best) > 0.999
    assert cb.distortion(x) == pytest.approx(dmin.mean(), rel=1e-5)
    np.testing.assert_array_equal(cb.encode(x.astype(np.float64)), symbols)


def test_history_is_monotone_within_each_size(rng):
    x = mixture(rng, n=2000)
    cb = ia.Codebook.train(x, 32, tol=1e-6, max_iter=200)
    history, sizes = cb.distortion_history_, cb.history_sizes_
    assert len(history) == len(sizes) >= 2 and sizes[0] == 1 and sizes[-1] == 32
    for k in np.unique(sizes):
        run = history[sizes == k]
        assert np.all(np.diff(run) <= 0.0)
    assert history[-1] == pytest.approx(cb.distortion(x), rel=1e-6)
    assert cb.converged_ and cb.n_iter_ >= 1


def test_training_is_deterministic_and_any_size_works(rng):
    x = mixture(rng, n=500)
    a = ia.Codebook.train(x, 13, seed=5, split="double")
    b = ia.Codebook.train(x, 13, seed=5, split="double")
    np.testing.assert_array_equal(a.codewords, b.codewords)
    assert len(a) == a.size == 13 and a.dim == 9


def test_given_codewords_and_pickle(rng):
    cw = rng.normal(size=(4, 3))
    cb = ia.Codebook(cw)
    np.testing.assert_array_equal(cb.codewords, cw.astype(np.float32))
    x = rng.normal(size=(50, 3))
    np.testing.assert_array_equal(cb.encode(x), brute_force(cw.astype(np.float32), x.astype(np.float32))[0])
    trained = ia.Codebook.train(mixture(rng, n=300, dim=3), 8)
    for obj in (cb, trained):
        copy = pickle.loads(pickle.dumps(obj))
        np.testing.assert_array_equal(copy.codewords, obj.codewords)
        np.testing.assert_array_equal(copy.distortion_history_, obj.distortion_history_)
        assert copy.converged_ == obj.converged_ and repr(copy) == repr(obj)


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda x: ia.Codebook.train(x[:5], 8), "5 training vectors cannot train 8"),
        (lambda x: ia.Codebook.train(x, 0), "size"),
        (lambda x: ia.Codebook.train(x, -3), ">= 0"),
        (lambda x: ia.Codebook.train(x[:, 0], 4), r"shape \(n_vectors, dim\)"),
        (lambda x: ia.Codebook.train(np.where(x > 1.5, np.nan, x), 4), r"NaN or infinite value at index \(\d+, \d\)"),
        (lambda x: ia.Codebook.train(x, 4, tol=-1.0), "tol"),
        (lambda x: ia.Codebook.train(x, 4, split="triple"), "split"),
        (lambda x: ia.Codebook.train(x, 4).encode(x[:, :2]), r"shape \(n_vectors, 9\)"),
        (lambda x: ia.Codebook.train(x, 4).distortion(x[:0]), "empty"),
        (lambda x: ia.Codebook(np.zeros((0, 3))), "codewords"),
    ],
)
def test_bad_input_raises(rng, call, match):
    with pytest.raises(ia.InputError, match=match):
        call(mixture(rng, n=100))
