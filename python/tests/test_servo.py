"""intent_assist.ServoLoop: the deployed system's one servo loop with its
safety layer, against the simulator's own assisted trial."""

import json
from pathlib import Path

import numpy as np
import pytest

import intent_assist as ia


@pytest.fixture(scope="module")
def trial():
    return ia.run_trial(ia.default_scene(), 0, "on", seed=7)


def _samples(trial):
    steps = trial["steps"]
    n = len(steps["time"])
    return np.arange(n, dtype=np.int64) * 1_000_000, steps["position"], steps["velocity"]


def _ideal(**kwargs):
    """The loop on an ideal device, as the simulator's (no device rating)."""
    return ia.ServoLoop(scene=ia.default_scene(), device="none", **kwargs)


def test_a_recorded_trial_gives_the_simulators_forces_bit_for_bit(trial):
    times, positions, velocities = _samples(trial)
    loop = _ideal()
    out = loop.run(times, positions, velocities)
    assert out["force"].shape == positions.shape
    assert (out["status"] == 0).all()
    np.testing.assert_array_equal(out["force"].view(np.uint64), trial["steps"]["force"].view(np.uint64))
    np.testing.assert_array_equal(out["label"], trial["steps"]["assist_label"])
    assert out["recognised"].sum() == len(trial["time"])
    assert np.abs(out["force"]).max() > 0.5, "the comparison covered real assistance"


def test_one_step_at_a_time_is_the_batch(trial):
    times, positions, velocities = _samples(trial)
    batch = ia.ServoLoop(scene=ia.default_scene()).run(times[:500], positions[:500], velocities[:500])
    loop = ia.ServoLoop(scene=ia.default_scene())
    for k in range(500):
        force, status = loop.step(int(times[k]), positions[k], velocities[k])
        assert status == 0 and force == tuple(batch["force"][k])
    assert loop.pending_goal == 0 and loop.posteriors.shape == (4,)


def test_rejections_hold_the_force_and_release_zeroes_it(trial):
    times, positions, velocities = _samples(trial)
    loop = ia.ServoLoop(scene=ia.default_scene())
    out = loop.run(times[:3000], positions[:3000], velocities[:3000])
    k = int(np.argmax(np.hypot(*out["force"].T) > 0.5))
    assert k > 0
    loop.reset()
    loop.run(times[: k + 1], positions[: k + 1], velocities[: k + 1])
    held, status = loop.step(int(times[k]), positions[k], velocities[k])  # a repeated stamp
    assert status == 2 and held == tuple(out["force"][k])
    force, status = loop.step(int(times[k + 1]), positions[k + 1], velocities[k + 1], enable="released")
    assert status == 0 and force == (0.0, 0.0)


def test_the_operators_cap_only_lowers_the_limit(trial):
    times, positions, velocities = _samples(trial)
    free = _ideal().run(times, positions, velocities)["force"]
    peak = np.hypot(*free.T).max()
    capped = _ideal(max_force=peak / 2).run(times, positions, velocities)
    assert np.hypot(*capped["force"].T).max() <= peak / 2 + 1e-12
    loose = _ideal(max_force=1e3).run(times, positions, velocities)
    np.testing.assert_array_equal(loose["force"], free)
    with pytest.raises(ia.InputError, match="max_force"):
        ia.ServoLoop(max_force=-1.0)
    with pytest.raises(ia.InputError, match="enable"):
        ia.ServoLoop().step(0, (0.0, 0.0), enable="sometimes")


def test_the_touchs_rating_lowers_sustained_force_and_never_raises_one(trial):
    times, positions, velocities = _samples(trial)
    ideal = np.hypot(*_ideal().run(times, positions, velocities)["force"].T)
    touch = np.hypot(*ia.ServoLoop(scene=ia.default_scene()).run(times, positions, velocities)["force"].T)
    assert (touch <= ideal + 1e-9).all() and touch.max() <= 3.3 + 1e-12
    assert (touch < ideal - 1e-9).any(), "the default rating never bound on this trial"
    low = ia.ServoLoop(scene=ia.default_scene(), device=(3.3, 0.3)).run(times, positions, velocities)
    assert np.hypot(*low["force"].T).sum() < touch.sum()
    for bad in [(1.0, 2.0), (float("nan"), 0.5), "falcon", 3]:
        with pytest.raises(ia.InputError, match="device"):
            ia.ServoLoop(device=bad)



THREE_GOALS = Path(__file__).resolve().parents[2] / "examples" / "scenes" / "three-goals.json"


def test_among_candidate_goals_the_loop_reports_the_posterior_of_the_native_inference():
    scene = ia.Scene.from_file(str(THREE_GOALS))
    loop = ia.ServoLoop(scene=scene, device="none")
    goal = np.array([0.08, 0.06])
    s = np.minimum(np.arange(900) / 800.0, 1.0)
    positions = goal[None, :] * (s * s * (3 - 2 * s))[:, None]
    times = np.arange(900, dtype=np.int64) * 1_000_000
    posteriors = []
    for k in range(900):
        loop.step(int(times[k]), positions[k])
        posteriors.append(loop.goal_posterior)
    # A recognition sample every 10 ms updates the posterior with the
    # loop's velocity estimate (the position change over one period): the
    # inference alone on those samples gives the same numbers.
    inference = ia.GoalInference(np.array([[-0.08, 0.06], [0.0, 0.1], [0.08, 0.06]]))
    for k in range(0, 900, 10):
        v = (positions[k] - positions[k - 10]) / 0.01 if k else np.zeros(2)
        inference.update(tuple(positions[k]), tuple(v))
        np.testing.assert_allclose(posteriors[k], inference.posterior, rtol=1e-12, atol=1e-15)
    assert all(abs(p.sum() - 1) < 1e-12 for p in posteriors)
    assert int(np.argmax(posteriors[-1])) == 2
    # The most probable goal's confidence above chance, ramped from the
    # model file's threshold.
    threshold = json.loads(ia.IntentModel.builtin().to_json())["goals"]["confidence_threshold"]
    above_chance = (posteriors[-1].max() - 1 / 3) * 1.5
    weight = max(0.0, (above_chance - threshold) / (1 - threshold))
    assert weight > 0
    np.testing.assert_allclose(loop.goal_weights, np.where(np.arange(3) == 2, weight, 0.0), rtol=1e-12)
    assert ia.ServoLoop(scene=ia.default_scene()).goal_posterior is None
