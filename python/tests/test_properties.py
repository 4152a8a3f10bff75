"""Property tests: any float (or integer) input either works or raises a
ValueError (InputError) - never another exception, never a crash."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import intent_assist as ia

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

float_dtypes = st.sampled_from([np.float16, np.float32, np.float64])
any_floats = hnp.arrays(
    dtype=float_dtypes,
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=40),
    elements=st.floats(allow_nan=True, allow_infinity=True, width=16),
)
wide_floats = hnp.arrays(
    dtype=np.float64,
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=40),
    elements=st.floats(allow_nan=True, allow_infinity=True),
)
inputs = st.one_of(any_floats, wide_floats)
any_ints = hnp.arrays(
    dtype=st.sampled_from([np.int8, np.int32, np.int64, np.uint8, np.uint16, np.uint64]),
    shape=hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=30),
)


def works_or_value_error(call):
    try:
        return call()
    except ValueError as error:
        assert isinstance(error, ia.InputError), type(error)
        assert str(error)
        return None


@SETTINGS
@given(x=inputs, k=st.sampled_from([8, 16, 20]), hop=st.integers(-2, 20))
def test_psd_frames(x, k, hop):
    out = works_or_value_error(lambda: ia.psd_frames(x, k=k, hop=hop))
    if out is not None:
        assert out.dtype == np.float32 and out.ndim == 2 and out.shape[1] == k // 2 + 1
        assert np.all(out >= 0) or np.isinf(out).any()


@SETTINGS
@given(x=inputs)
def test_framer(x):
    framer = ia.PsdFramer()
    before = framer.buffered
    out = works_or_value_error(lambda: framer.push_many(x))
    if out is None:
        assert framer.buffered == before


@SETTINGS
@given(x=inputs, size=st.integers(-1, 6))
def test_codebook(x, size):
    cb = works_or_value_error(lambda: ia.Codebook.train(x, size, max_iter=5))
    if cb is not None:
        assert np.all(np.isfinite(cb.codewords))
        works_or_value_error(lambda: cb.encode(x))
        works_or_value_error(lambda: cb.distortion(x))


@SETTINGS
@given(start=inputs, trans=inputs, emis=inputs)
def test_from_params(start, trans, emis):
    works_or_value_error(lambda: ia.MultiStreamHmm.from_params(start, trans, [emis]))


@SETTINGS
@given(seq=any_ints, other=any_ints)
def test_hmm_with_any_integers(seq, other):
    model = ia.MultiStreamHmm(3, [4, 5] if seq.ndim == 2 and seq.shape[-1] == 2 else 4, topology="ergodic")
    ll = works_or_value_error(lambda: model.score(seq))
    if ll is not None:
        assert ll <= 0.0
    works_or_value_error(lambda: model.viterbi(seq))
    works_or_value_error(lambda: model.score_samples([seq, other]))
    works_or_value_error(lambda: model.fit([seq, other], n_iter=2))


@SETTINGS
@given(p=inputs, c=inputs, r=st.floats(), k=st.floats())
def test_laws(p, c, r, k):
    works_or_value_error(lambda: ia.attractive_field(p, c, r, stiffness=k))
    works_or_value_error(lambda: ia.repulsive_field(p, c, r))
    works_or_value_error(lambda: ia.path_fixture_force(p, c, stiffness=k))
    works_or_value_error(lambda: ia.damping_force(p, k))


@SETTINGS
@given(
    data=hnp.arrays(np.float64, st.tuples(st.integers(0, 30), st.just(4)), elements=st.floats()),
    intents=st.integers(-1, 3),
    dt=st.floats(),
)
def test_arbiter_output_is_always_safe(data, intents, dt):
    """Any state, any dt: finite force within the limit, never an exception."""
    n = len(data)
    out = ia.Arbiter().update_many(
        np.full(n, intents), data[:, :2], data[:, 2:], dt, path=[[0.0, 0.0], [0.1, 0.0]], obstacles=[[0.05, 0.0, 0.01]]
    )
    assert np.all(np.isfinite(out["force"]))
    assert np.all(np.linalg.norm(out["force"], axis=1) <= 3.3)


@pytest.mark.parametrize("bad", [None, "x", object(), [[1, 2], [3]], np.zeros(3, dtype=complex), {"a": 1}])
def test_non_numeric_input_is_a_value_error(bad):
    for call in (
        lambda: ia.psd_frames(bad),
        lambda: ia.Codebook.train(bad, 2),
        lambda: ia.MultiStreamHmm(2, 3).score(bad),
        lambda: ia.attractive_field(bad, [0.0, 0.0], 1.0),
    ):
        with pytest.raises(ValueError):
            call()
