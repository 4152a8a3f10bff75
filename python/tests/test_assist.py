"""Assistance laws against numpy formulas of paper eq. 11-13; the Arbiter's
batch form against its one-tick form and its safety contract."""

from __future__ import annotations

import numpy as np
import pytest

import intent_assist as ia

# The laws are a few float64 operations; numpy evaluates them in another order.
LAW_RTOL = 1e-12
LAW_ATOL = 1e-15
# The fixture force k·(c − p) cancels c against p (|p| ~ 0.1 m): one ulp of p
# times k = 500 N/m is ~1e-14 N, so a component near zero is compared absolutely.
FIXTURE_ATOL = 1e-12


def closest_on_polyline(p, path):
    """Closest point with the first segment extended backwards and the last
    forwards as rays (zero tangential stiffness past the ends, paper §4.1)."""
    best, best_d = None, np.inf
    last = len(path) - 2
    for i, (a, b) in enumerate(zip(path[:-1], path[1:])):
        ab = b - a
        t = np.dot(p - a, ab) / np.dot(ab, ab)
        t = t if i == 0 else max(t, 0.0)
        t = t if i == last else min(t, 1.0)
        c = a + t * ab
        d = np.linalg.norm(p - c)
        if d < best_d:
            best, best_d = c, d
    return best


def spring_field(p, c, r, k, core):
    u = c - p
    d = np.linalg.norm(u, axis=-1, keepdims=True)
    return np.where(d <= r, k * np.maximum(r - d, 0.0) * u / np.maximum(d, core), 0.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_path_fixture_force_matches_projection(rng, dim):
    path = rng.normal(size=(5, dim)) * 0.05
    p = rng.normal(size=(200, dim)) * 0.05
    ours = ia.path_fixture_force(p, path, stiffness=500.0)
    theirs = np.array([500.0 * (closest_on_polyline(x, path) - x) for x in p])
    np.testing.assert_allclose(ours, theirs, rtol=LAW_RTOL, atol=FIXTURE_ATOL)
    single = ia.path_fixture_force(p[0], path)
    assert single.shape == (dim,)
    np.testing.assert_array_equal(single, ours[0])


@pytest.mark.parametrize("dim", [2, 3])
def test_fields_match_eq_12_and_13(rng, dim):
    c = rng.normal(size=dim) * 0.01
    p = c + rng.normal(size=(500, dim)) * 0.015
    p[0] = c  # the centre itself
    r, k, core = 0.02, 20.0, 0.002
    attract = ia.attractive_field(p, c, r, stiffness=k, core_radius=core)
    np.testing.assert_allclose(attract, spring_field(p, c, r, k, core), rtol=LAW_RTOL, atol=LAW_ATOL)
    np.testing.assert_array_equal(ia.repulsive_field(p, c, r, stiffness=k, core_radius=core), -attract)
    assert np.all(attract[0] == 0.0)
    outside = np.linalg.norm(p - c, axis=1) > r
    assert outside.any() and np.all(attract[outside] == 0.0)


def test_damping_force(rng):
    v = rng.normal(size=(10, 2))
    np.testing.assert_array_equal(ia.damping_force(v, 2.5), -2.5 * v)


@pytest.mark.parametrize(
    "call,match",
    [
        (lambda: ia.path_fixture_force(np.zeros((3, 4)), np.zeros((2, 4))), r"shape \(2,\), \(n, 2\)"),
        (lambda: ia.path_fixture_force(np.zeros((3, 2)), np.zeros((2, 3))), r"`path` must have shape \(n_vertices, 2\)"),
        (lambda: ia.path_fixture_force([[np.nan, 0.0]], [[0, 0], [1, 0]]), r"`positions` holds a NaN.*\(0, 0\)"),
        (lambda: ia.path_fixture_force([[0.0, 0.0]], [[0, 0], [1, 0]], stiffness=-1.0), "fixture stiffness"),
        (lambda: ia.attractive_field([0.0, 0.0], [0.0], 0.02), r"`centre` must have shape \(2,\)"),
        (lambda: ia.attractive_field([0.0, 0.0], [0.0, 0.0], -0.02), "field radius"),
        (lambda: ia.repulsive_field([0.0, 0.0], [0.0, 0.0], 0.02, core_radius=0.0), "core radius"),
        (lambda: ia.damping_force([0.0, 0.0], -1.0), "damping"),
    ],
)
def test_bad_law_input_raises(call, match):
    with pytest.raises(ia.InputError, match=match):
        call()


SCENE = dict(
    path=np.array([[0.0, 0.0], [-0.08, 0.05], [0.08, 0.05], [0.0, 0.0]]),
    targets=np.array([[-0.08, 0.05, 0.008], [0.08, 0.05, 0.008]]),
    obstacles=np.array([[0.0, 0.045, 0.015]]),
)


def random_ticks(rng, n):
    positions = rng.uniform([-0.1, -0.01], [0.1, 0.07], size=(n, 2))
    velocities = rng.normal(scale=0.05, size=(n, 2))
    intents = rng.integers(-1, 4, size=n)
    return intents, positions, velocities


def test_update_many_equals_update_loop(rng):
    intents, positions, velocities = random_ticks(rng, 300)
    batch = ia.Arbiter(damping=1.0, rate_limit=200.0).update_many(intents, positions, velocities, 0.001, **SCENE)
    single = ia.Arbiter(damping=1.0, rate_limit=200.0)
    for i in range(300):
        intent = None if intents[i] < 0 else ia.INTENTS[intents[i]]
        out = single.update(intent, positions[i], velocities[i], 0.001, **SCENE)
        np.testing.assert_array_equal(out["force"], batch["force"][i])
        assert out["active"] == ia.ACTIVE_LAWS[batch["active"][i]]
        assert out["active_index"] == batch["active_index"][i]
        assert out["blend"] == batch["blend"][i]
        for flag in ("saturated", "rate_limited", "blending"):
            assert out[flag] == batch[flag][i]
    np.testing.assert_array_equal(single.force, batch["force"][-1])


def test_force_is_bounded_and_nan_gives_zero_and_a_flag(rng):
    intents, positions, velocities = random_ticks(rng, 500)
    positions[::37] = np.nan
    velocities[5] = np.inf
    out = ia.Arbiter(force_limit=1.0, fixture_stiffness=5000.0).update_many(intents, positions, velocities, 0.001, **SCENE)
    norms = np.linalg.norm(out["force"], axis=1)
    assert np.all(np.isfinite(out["force"])) and np.all(norms <= 1.0)
    bad = ~np.isfinite(positions).all(axis=1) | ~np.isfinite(velocities).all(axis=1)
    np.testing.assert_array_equal(out["fault"], bad)
    assert np.all(out["force"][bad] == 0.0) and np.all(out["active"][bad] == 0)
    assert out["saturated"].any()
    one = ia.Arbiter().update("following", [np.nan, 0.0], [0.0, 0.0], 0.001, **SCENE)
    assert one["fault"] is not None and "position" in one["fault"] and np.all(one["force"] == 0.0)


def test_paper_arbiter_applies_the_law_at_once_and_default_blends():
    path = [[0.0, 0.0], [0.1, 0.0]]
    p, v = [0.05, 0.004], [0.0, 0.0]
    out = ia.Arbiter.paper().update("following", p, v, 0.001, path=path)
    np.testing.assert_allclose(out["force"], ia.path_fixture_force(p, path), rtol=1e-15)
    assert out["active"] == "path_fixture" and out["blend"] == 1.0
    blended = ia.Arbiter(blend_time=0.01).update(0, p, v, 0.001, path=path)
    np.testing.assert_allclose(blended["force"], 0.1 * ia.path_fixture_force(p, path), rtol=1e-12)
    assert blended["blending"]


def test_restart_blend_spreads_a_change_of_path():
    first, second = [[0.0, 0.0], [0.1, 0.0]], [[0.0, 0.004], [0.1, 0.004]]
    p, v = [0.05, 0.002], [0.0, 0.0]
    for restart in (False, True):
        arbiter = ia.Arbiter(blend_time=0.01)
        for _ in range(20):
            arbiter.update("following", p, v, 0.001, path=first)
        np.testing.assert_allclose(arbiter.force, [0.0, -1.0], atol=1e-12)
        if restart:
            arbiter.restart_blend()
        out = arbiter.update("following", p, v, 0.001, path=second)
        # 1 N down to 1 N up: at once, or a tenth of the way after one tick.
        expected = [0.0, 1.0] if not restart else [0.0, -0.8]
        np.testing.assert_allclose(out["force"], expected, atol=1e-9)
        assert out["blending"] == restart


def test_arbiter_input_errors():
    with pytest.raises(ia.InputError, match="force limit"):
        ia.Arbiter(force_limit=0.0)
    arbiter = ia.Arbiter()
    with pytest.raises(ia.InputError, match="intent"):
        arbiter.update("flying", [0, 0], [0, 0], 0.001)
    with pytest.raises(ia.InputError, match=r"intents` holds 4"):
        arbiter.update_many(np.array([0, 4]), np.zeros((2, 2)), np.zeros((2, 2)), 0.001)
    with pytest.raises(ia.InputError, match="2 entries, expected 3"):
        arbiter.update_many(["following", None], np.zeros((3, 2)), np.zeros((3, 2)), 0.001)
    with pytest.raises(ia.InputError, match="negative radius"):
        arbiter.update(None, [0, 0], [0, 0], 0.001, targets=[[0.0, 0.0, -1.0]])
    assert arbiter.config["force_limit"] == 3.3 and arbiter.config["rate_limit"] is None
    names = arbiter.update_many(["stopping", "aligning", None], np.zeros((3, 2)), np.zeros((3, 2)), 0.001, **SCENE)
    assert list(names["active"]) == [0, 3, 0]


def test_context_offsets_by_the_formula(rng):
    """The field gate against its definition in numpy: log of
    outside + (1 - outside) * logistic(-(d - r - lead) / edge) for the
    nearest target (aligning) and obstacle (avoiding); 0 for the others."""
    arbiter = ia.Arbiter(target_margin=0.03, obstacle_margin=0.02)
    targets = np.array([[-0.08, 0.05, 0.008], [0.08, 0.05, 0.008]])
    obstacles = np.array([[0.0, 0.045, 0.015]])
    lead, edge, outside = 0.004, 0.003, 1e-3

    def expected(p, spheres, margin):
        beyond = np.min(np.linalg.norm(spheres[:, :2] - p, axis=1) - spheres[:, 2] - margin)
        return np.log(outside + (1 - outside) / (1 + np.exp((beyond - lead) / edge)))

    for p in rng.uniform([-0.15, -0.05], [0.15, 0.12], size=(200, 2)):
        o = arbiter.context_offsets(p, targets, obstacles, lead=lead, edge=edge, outside=outside)
        assert o.shape == (4,) and o[0] == 0.0 and o[3] == 0.0
        np.testing.assert_allclose(o[1], expected(p, targets, 0.03), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(o[2], expected(p, obstacles, 0.02), rtol=1e-9, atol=1e-12)
    # No targets or obstacles: both field intents at the outside weight.
    np.testing.assert_allclose(arbiter.context_offsets([0.0, 0.0]), [0.0, np.log(1e-6), np.log(1e-6), 0.0])
    for kwargs, match in (({"edge": 0.0}, "edge"), ({"outside": 2.0}, "outside"), ({"lead": np.nan}, "lead")):
        with pytest.raises(ia.InputError, match=match):
            arbiter.context_offsets([0.0, 0.0], targets, obstacles, **kwargs)
    with pytest.raises(ia.InputError, match="position"):
        arbiter.context_offsets([np.nan, 0.0], targets, obstacles)
