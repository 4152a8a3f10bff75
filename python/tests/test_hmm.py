"""MultiStreamHmm against hmmlearn's CategoricalHMM (one stream) and against
brute-force enumeration of every state path (several streams, tiny models)."""

from __future__ import annotations

import itertools
import pickle
import warnings

import numpy as np
import pytest
from conftest import left_right_mask, random_stochastic

import intent_assist as ia

hmmlearn_hmm = pytest.importorskip("hmmlearn.hmm")

# Both sides run the same scaled recursions in float64; they differ only in
# summation order, which moves a log-likelihood of ~1e2 by ~1e-13.
PARITY_RTOL = 1e-9
# Absolute slack for probabilities that are exactly zero on one side.
PROB_ATOL = 1e-12


def reference_model(start, trans, emis):
    """A hmmlearn CategoricalHMM holding exactly these parameters."""
    n, m = emis.shape
    ref = hmmlearn_hmm.CategoricalHMM(
        n_components=n, n_features=m, implementation="scaling", init_params="", params="ste", n_iter=1, tol=0.0
    )
    ref.startprob_ = start.copy()
    ref.transmat_ = trans.copy()
    ref.emissionprob_ = emis.copy()
    return ref


def random_case(rng, n, m, topology="ergodic"):
    mask = None if topology == "ergodic" else left_right_mask(n, 1)
    start = random_stochastic(rng, 1, n)[0] if topology == "ergodic" else np.eye(n)[0]
    return start, random_stochastic(rng, n, n, mask), random_stochastic(rng, n, m)


@pytest.mark.parametrize("n,m", [(2, 3), (3, 5), (5, 8), (7, 16)])
def test_score_equals_hmmlearn(rng, n, m):
    start, trans, emis = random_case(rng, n, m)
    model = ia.MultiStreamHmm.from_params(start, trans, [emis])
    ref = reference_model(start, trans, emis)
    for length in (1, 2, 17, 300):
        seq = rng.integers(0, m, size=length)
        ours = model.score(seq)
        theirs = ref.score(seq.reshape(-1, 1))
        assert ours == pytest.approx(theirs, rel=PARITY_RTOL)
        assert model.score(seq.reshape(-1, 1)) == ours


@pytest.mark.parametrize("topology", ["ergodic", "left-right"])
def test_one_fit_iteration_equals_hmmlearn(rng, topology):
    n, m = 4, 6
    start, trans, emis = random_case(rng, n, m, topology)
    seqs = [rng.integers(0, m, size=int(t)) for t in rng.integers(5, 60, size=12)]
    model = ia.MultiStreamHmm.from_params(start, trans, [emis])
    model.fit(seqs, n_iter=1, emission_floor=0.0)
    ref = reference_model(start, trans, emis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref.fit(np.concatenate(seqs).reshape(-1, 1), [len(s) for s in seqs])
    np.testing.assert_allclose(model.startprob_, ref.startprob_, rtol=PARITY_RTOL, atol=PROB_ATOL)
    np.testing.assert_allclose(model.transmat_, ref.transmat_, rtol=PARITY_RTOL, atol=PROB_ATOL)
    np.testing.assert_allclose(model.emissionprob_[0], ref.emissionprob_, rtol=PARITY_RTOL, atol=PROB_ATOL)
    assert model.n_iter_ == 1 and len(model.history_) == 1
    # The recorded log-likelihood is the E-step's, i.e. of the starting model.
    total = sum(reference_model(start, trans, emis).score(s.reshape(-1, 1)) for s in seqs)
    assert model.history_[0] == pytest.approx(total, rel=PARITY_RTOL)


def test_emission_floor_is_hmmlearns_prior_minus_one(rng):
    """emission_floor = eps gives the update of emissionprob_prior = 1 + eps."""
    n, m, eps = 3, 5, 0.25
    start, trans, emis = random_case(rng, n, m)
    seqs = [rng.integers(0, m - 1, size=30) for _ in range(4)]  # symbol m-1 unseen
    model = ia.MultiStreamHmm.from_params(start, trans, [emis]).fit(seqs, n_iter=1, emission_floor=eps)
    ref = reference_model(start, trans, emis)
    ref.emissionprob_prior = 1.0 + eps
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref.fit(np.concatenate(seqs).reshape(-1, 1), [len(s) for s in seqs])
    np.testing.assert_allclose(model.emissionprob_[0], ref.emissionprob_, rtol=PARITY_RTOL)
    assert np.all(model.emissionprob_[0][:, m - 1] > 0)


def test_left_right_zeros_stay_zero(rng):
    n, m = 5, 8
    model = ia.MultiStreamHmm(n, m, topology="left-right", max_jump=1, seed=3)
    zeros = model.transmat_ == 0.0
    assert zeros.sum() == n * n - (2 * n - 1)
    seqs = [rng.integers(0, m, size=40) for _ in range(10)]
    model.fit(seqs, n_iter=20)
    assert np.all(model.transmat_[zeros] == 0.0)
    assert np.all(model.startprob_[1:] == 0.0)
    assert model.topology == "left-right" and model.max_jump == 1


def test_history_never_decreases_and_fit_continues(rng):
    m = [6, 4]
    seqs = [np.stack([rng.integers(0, 6, 50), rng.integers(0, 4, 50)], axis=1) for _ in range(8)]
    a = ia.MultiStreamHmm(4, m, topology="ergodic", seed=1).fit(seqs, n_iter=30, tol=0.0)
    assert np.all(np.diff(a.history_) >= -1e-9 * np.abs(a.history_[:-1]))
    # Fitting starts from the current parameters: 1 + 1 iterations = 2 iterations.
    b = ia.MultiStreamHmm(4, m, topology="ergodic", seed=1).fit(seqs, n_iter=1).fit(seqs, n_iter=1)
    c = ia.MultiStreamHmm(4, m, topology="ergodic", seed=1).fit(seqs, n_iter=2, tol=0.0)
    np.testing.assert_array_equal(b.transmat_, c.transmat_)
    np.testing.assert_array_equal(b.emissionprob_[1], c.emissionprob_[1])


def test_converged_flag(rng):
    seqs = [rng.integers(0, 3, 20) for _ in range(5)]
    model = ia.MultiStreamHmm(2, 3, topology="ergodic").fit(seqs, n_iter=500, tol=1e-3)
    assert model.converged_ and model.n_iter_ < 500
    model = ia.MultiStreamHmm(2, 3, topology="ergodic").fit(seqs, n_iter=2, tol=0.0)
    assert not model.converged_ and model.n_iter_ == 2


# --- brute force over every state path, for several streams ---------------


def joint_probabilities(start, trans, emis_list, seq):
    """P(O, q) for every path q of length T (dict path -> probability)."""
    n = len(start)
    t_len = len(seq)
    out = {}
    for path in itertools.product(range(n), repeat=t_len):
        p = start[path[0]]
        for t in range(1, t_len):
            p *= trans[path[t - 1], path[t]]
        for t in range(t_len):
            for s, b in enumerate(emis_list):
                p *= b[path[t], seq[t, s]]
        out[path] = p
    return out


def brute_force_update(start, trans, emis_list, seqs, eps):
    """One Baum-Welch update from enumerated posteriors (Rabiner eq. 109-110)."""
    n = len(start)
    start_acc = np.zeros(n)
    trans_acc = np.zeros((n, n))
    emis_acc = [np.zeros_like(b) for b in emis_list]
    for seq in seqs:
        joint = joint_probabilities(start, trans, emis_list, seq)
        total = sum(joint.values())
        for path, p in joint.items():
            w = p / total
            start_acc[path[0]] += w
            for t in range(1, len(seq)):
                trans_acc[path[t - 1], path[t]] += w
            for t in range(len(seq)):
                for s in range(len(emis_list)):
                    emis_acc[s][path[t], seq[t, s]] += w
    new_start = start_acc / start_acc.sum()
    new_trans = trans_acc / trans_acc.sum(axis=1, keepdims=True)
    new_emis = [(acc + eps) / (acc.sum(axis=1, keepdims=True) + acc.shape[1] * eps) for acc in emis_acc]
    return new_start, new_trans, new_emis


def tiny_two_stream(rng):
    n, m = 3, (2, 3)
    start = random_stochastic(rng, 1, n)[0]
    trans = random_stochastic(rng, n, n)
    emis = [random_stochastic(rng, n, mm) for mm in m]
    seqs = [np.stack([rng.integers(0, m[0], t), rng.integers(0, m[1], t)], axis=1) for t in (1, 3, 5, 4)]
    return start, trans, emis, seqs


def test_two_stream_score_viterbi_posteriors_brute_force(rng):
    start, trans, emis, seqs = tiny_two_stream(rng)
    model = ia.MultiStreamHmm.from_params(start, trans, emis)
    assert model.n_streams == 2 and model.n_symbols == [2, 3]
    for seq in seqs:
        joint = joint_probabilities(start, trans, emis, seq)
        total = sum(joint.values())
        assert model.score(seq) == pytest.approx(np.log(total), rel=1e-12)
        best_path = max(joint, key=joint.get)
        log_prob, states = model.viterbi(seq)
        assert log_prob == pytest.approx(np.log(joint[best_path]), rel=1e-12)
        assert tuple(states) == best_path
        gamma = np.zeros((len(seq), len(start)))
        for path, p in joint.items():
            gamma[np.arange(len(seq)), path] += p / total
        np.testing.assert_allclose(model.posteriors(seq), gamma, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(
        model.score_samples(seqs), [model.score(s) for s in seqs], rtol=0, atol=0
    )


@pytest.mark.parametrize("eps", [0.0, 0.5])
def test_two_stream_fit_brute_force(rng, eps):
    start, trans, emis, seqs = tiny_two_stream(rng)
    model = ia.MultiStreamHmm.from_params(start, trans, emis).fit(seqs, n_iter=1, emission_floor=eps)
    new_start, new_trans, new_emis = brute_force_update(start, trans, emis, seqs, eps)
    np.testing.assert_allclose(model.startprob_, new_start, rtol=1e-10)
    np.testing.assert_allclose(model.transmat_, new_trans, rtol=1e-10)
    for ours, theirs in zip(model.emissionprob_, new_emis):
        np.testing.assert_allclose(ours, theirs, rtol=1e-10)


# --- construction, errors, pickling ----------------------------------------


def test_constructor_is_deterministic_and_valid():
    a = ia.MultiStreamHmm(5, [32, 32], seed=7)
    b = ia.MultiStreamHmm(5, [32, 32], seed=7)
    np.testing.assert_array_equal(a.emissionprob_[1], b.emissionprob_[1])
    assert not np.array_equal(a.emissionprob_[1], ia.MultiStreamHmm(5, [32, 32], seed=8).emissionprob_[1])
    np.testing.assert_allclose(a.transmat_.sum(axis=1), 1.0)
    assert [e.shape for e in a.emissionprob_] == [(5, 32), (5, 32)]
    e = ia.MultiStreamHmm(3, 4, topology="ergodic")
    assert e.topology == "ergodic" and e.max_jump is None and np.all(e.transmat_ > 0)


def test_impossible_sequence_scores_minus_inf_and_fit_keeps_the_model():
    start = np.array([1.0, 0.0])
    trans = np.array([[0.5, 0.5], [0.0, 1.0]])
    emis = np.array([[1.0, 0.0], [0.0, 1.0]])
    model = ia.MultiStreamHmm.from_params(start, trans, emis)
    assert model.score([1]) == -np.inf
    before = model.transmat_
    with pytest.raises(ia.InputError, match=r"sequences\[1\]"):
        model.fit([np.array([0, 1]), np.array([1, 0])], emission_floor=0.0)
    np.testing.assert_array_equal(model.transmat_, before)
    with pytest.raises(ValueError, match="probability zero"):
        model.posteriors([1, 1])


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda m: m.score(np.array([0, 9])), r"symbol 9 at step 1, stream 0"),
        (lambda m: m.score(np.array([0, -1])), r"-1 at index \(1,\)"),
        (lambda m: m.score(np.array([0.0, 1.0])), "integers"),
        (lambda m: m.score(np.zeros((3, 2), int)), r"shape \(T,\)"),
        (lambda m: m.score(np.array([], int)), "empty"),
        (lambda m: m.fit([]), "empty"),
        (lambda m: m.fit([[0, 1]], n_iter=0), "n_iter"),
        (lambda m: m.fit([[0, 1]], emission_floor=-1.0), "emission_floor"),
        (lambda m: m.fit([[0, 1]], tol=float("nan")), "tol"),
        (lambda m: m.score_samples([[0, 1], [0, 7]]), r"sequences\[1\]"),
        (lambda m: m.score("abc"), "integers"),
    ],
)
def test_bad_input_raises_input_error(call, match):
    model = ia.MultiStreamHmm(3, 4)
    with pytest.raises(ia.InputError, match=match):
        call(model)


@pytest.mark.parametrize(
    "start,trans,emis,match",
    [
        ([0.5, 0.6], np.eye(2), [np.full((2, 2), 0.5)], r"`startprob` row 0 sums"),
        ([1.0, 0.0], [[1.0, 0.0]], [np.full((2, 2), 0.5)], r"`transmat` must have shape \(2, 2\)"),
        ([1.0, 0.0], np.eye(2), [np.full((2, 2), 0.5), [[0.5, 0.5], [1.5, -0.5]]], r"emissionprob\[1\]"),
        ([1.0, np.nan], np.eye(2), [np.full((2, 2), 0.5)], r"`startprob` holds a NaN"),
        ([1.0, 0.0], np.eye(2), [], "at least one stream"),
        ([1.0, 0.0], np.eye(2), [np.full((3, 2), 0.5)], r"emissionprob\[0\]` must have shape"),
    ],
)
def test_from_params_validates(start, trans, emis, match):
    with pytest.raises(ia.InputError, match=match):
        ia.MultiStreamHmm.from_params(start, trans, emis)


def test_constructor_validates():
    with pytest.raises(ValueError):
        ia.MultiStreamHmm(0, 4)
    with pytest.raises(ValueError):
        ia.MultiStreamHmm(3, [4, 0])
    with pytest.raises(ValueError):
        ia.MultiStreamHmm(3, 4, topology="circular")
    with pytest.raises(ValueError):
        ia.MultiStreamHmm(-2, 4)


def test_pickle_round_trip(rng):
    model = ia.MultiStreamHmm(4, [5, 3], seed=2)
    seqs = [np.stack([rng.integers(0, 5, 20), rng.integers(0, 3, 20)], axis=1) for _ in range(3)]
    model.fit(seqs, n_iter=3)
    for protocol in range(2, pickle.HIGHEST_PROTOCOL + 1):
        copy = pickle.loads(pickle.dumps(model, protocol=protocol))
        assert copy.score(seqs[0]) == model.score(seqs[0])
        np.testing.assert_array_equal(copy.history_, model.history_)
        assert copy.converged_ == model.converged_ and copy.n_iter_ == model.n_iter_
        assert repr(copy) == repr(model)


def test_symbols_of_every_integer_dtype_are_accepted(rng):
    model = ia.MultiStreamHmm(3, 4, topology="ergodic")
    seq = rng.integers(0, 4, 25)
    expected = model.score(seq)
    for dtype in (np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16, np.uint32, np.uint64):
        assert model.score(seq.astype(dtype)) == expected
    assert model.score(seq[::-1].copy()[::-1]) == expected  # non-contiguous view
    assert model.score(list(seq)) == expected
