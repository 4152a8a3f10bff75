"""Every call that loops over data releases the GIL while it computes.

Method: a worker thread runs the call a few times and records when each call
started and ended; meanwhile the main thread records timestamps as fast as
it can. A call that holds the GIL shuts the main thread out for its whole
duration; a call that releases the GIL lets the main thread run. The main
thread may still hold the GIL for a moment after the worker took its start
time (up to the switch interval, set small here, plus any time the OS
pre-empts it), so a call counts as releasing the GIL only if the main thread
ran in both the second and the third quarter of it: a single late burst at
the start cannot straddle the middle. Inputs are sized (by doubling) until
one call lasts at least MIN_CALL; nothing here asserts a duration.
"""

from __future__ import annotations

import sys
import threading
import time

import numpy as np
import pytest

import intent_assist as ia

SWITCH_INTERVAL = 0.0005  # s
MIN_CALL = 0.12  # s; inputs grow until one call lasts this long (long enough that
# the main thread gets the CPU within a quarter of it on a loaded machine)
MAX_SCALE = 1 << 14


def sized(factory):
    """Doubles the scale until one call takes MIN_CALL; returns the call."""
    scale = 1
    while True:
        call = factory(scale)
        t0 = time.perf_counter()
        call()
        if time.perf_counter() - t0 >= MIN_CALL or scale >= MAX_SCALE:
            return call
        scale *= 2


def main_thread_ran_inside(call) -> bool:
    intervals: list[tuple[float, float]] = []

    def worker():
        for _ in range(3):
            t0 = time.perf_counter()
            call()
            intervals.append((t0, time.perf_counter()))

    old = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL)
    try:
        thread = threading.Thread(target=worker)
        stamps = []
        thread.start()
        while thread.is_alive():
            stamps.append(time.perf_counter())
        thread.join()
    finally:
        sys.setswitchinterval(old)
    s = np.array(stamps)

    def ran_through_the_middle(a, b):
        q1, mid, q3 = a + 0.25 * (b - a), a + 0.5 * (b - a), a + 0.75 * (b - a)
        return ((s > q1) & (s < mid)).any() and ((s > mid) & (s < q3)).any()

    return any(ran_through_the_middle(a, b) for a, b in intervals)


def _rng():
    return np.random.default_rng(7)


def psd(scale):
    x = _rng().normal(size=200_000 * scale)
    return lambda: ia.psd_frames(x)


def framer(scale):
    x = _rng().normal(size=200_000 * scale).astype(np.float32)
    f = ia.PsdFramer()
    return lambda: f.push_many(x)


def vectors(scale):
    return _rng().normal(size=(2_000 * scale, 9)).astype(np.float32)


def train(scale):
    v = vectors(scale)
    return lambda: ia.Codebook.train(v, 32, max_iter=20)


def encode(scale):
    v = vectors(scale * 20)
    cb = ia.Codebook.train(v[:2000], 32)
    return lambda: cb.encode(v)


def distortion(scale):
    v = vectors(scale * 20)
    cb = ia.Codebook.train(v[:2000], 32)
    return lambda: cb.distortion(v)


def sequences(scale):
    rng = _rng()
    return [rng.integers(0, 32, size=(40, 2)) for _ in range(20 * scale)]


def fit(scale):
    seqs = sequences(scale)
    m = ia.MultiStreamHmm(5, [32, 32])
    return lambda: m.fit(seqs, n_iter=5, tol=0.0)


def score_samples(scale):
    seqs = sequences(scale * 10)
    m = ia.MultiStreamHmm(5, [32, 32])
    return lambda: m.score_samples(seqs)


def long_sequence(scale):
    return _rng().integers(0, 32, size=(20_000 * scale, 2))


def score(scale):
    s, m = long_sequence(scale), ia.MultiStreamHmm(5, [32, 32])
    return lambda: m.score(s)


def viterbi(scale):
    s, m = long_sequence(scale), ia.MultiStreamHmm(5, [32, 32])
    return lambda: m.viterbi(s)


def posteriors(scale):
    s, m = long_sequence(scale), ia.MultiStreamHmm(5, [32, 32])
    return lambda: m.posteriors(s)


def points(scale):
    return _rng().normal(size=(20_000 * scale, 2)) * 0.05


def fixture(scale):
    p, path = points(scale), np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.1]])
    return lambda: ia.path_fixture_force(p, path)


def field(scale):
    p = points(scale)
    return lambda: ia.attractive_field(p, [0.0, 0.0], 0.05)


def arbiter(scale):
    p = points(scale)
    v = np.zeros_like(p)
    intents = np.zeros(len(p), dtype=np.int64)
    a = ia.Arbiter()
    path = np.array([[0.0, 0.0], [0.1, 0.0]])
    return lambda: a.update_many(intents, p, v, 0.001, path=path)


def experiment(scale):
    # One quick run with one subject already lasts longer than MIN_CALL.
    return lambda: ia.sim.run_experiment(quick=True, subjects=[0])


@pytest.mark.parametrize(
    "factory",
    [psd, framer, train, encode, distortion, fit, score_samples, score, viterbi, posteriors, fixture, field, arbiter, experiment],
)
def test_call_releases_the_gil(factory):
    assert main_thread_ran_inside(sized(factory))


def test_the_check_detects_a_call_that_holds_the_gil():
    # sum() over a range runs in C without ever releasing the GIL.
    assert not main_thread_ran_inside(sized(lambda scale: lambda: sum(range(200_000 * scale))))


def test_concurrent_calls_give_the_same_results():
    rng = _rng()
    seqs = [rng.integers(0, 8, size=(30, 2)) for _ in range(200)]
    model = ia.MultiStreamHmm(5, [8, 8], seed=3)
    expected = model.score_samples(seqs)
    results = [None] * 4

    def run(i):
        results[i] = model.score_samples(seqs)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        np.testing.assert_array_equal(r, expected)
