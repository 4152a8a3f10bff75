"""The simulator bindings: scenes, trials without, with and with perfect
assistance, determinism, trials as training data for the classifier, and the
paper's whole experiment (the summary.json of `intent demo`)."""

from __future__ import annotations

import json
import os
import pickle
import subprocess

import numpy as np
import pytest

import intent_assist as ia


@pytest.fixture(scope="module")
def free_trial():
    return ia.run_trial(ia.default_scene(), 0, "off", seed=3)


def test_default_scene_is_the_papers():
    scene = ia.default_scene()
    np.testing.assert_allclose(scene.targets, [[-0.08, 0.05, 0.008], [0.08, 0.05, 0.008]])
    np.testing.assert_allclose(scene.obstacles, [[0.0, 0.045, 0.015]])
    np.testing.assert_allclose(scene.path[[0, -1]], [[0.0, 0.0], [0.0, 0.0]])
    assert scene.end_effector_radius == pytest.approx(0.005)
    copy = pickle.loads(pickle.dumps(scene))
    np.testing.assert_array_equal(copy.targets, scene.targets)
    assert len(ia.subjects()) == 4


def test_scene_files(tmp_path):
    path = tmp_path / "scene.json"
    path.write_text(ia.default_scene().to_json("mm"))
    np.testing.assert_allclose(ia.Scene.from_file(str(path)).targets, ia.default_scene().targets, rtol=1e-12)
    path.write_text('{"units": "mm", "origin": [0, 0], "targets": []}')
    with pytest.raises(ia.IntentFileError, match="scene.json"):
        ia.Scene.from_file(str(path))
    with pytest.raises(OSError):
        ia.Scene.from_file(str(tmp_path / "absent.json"))
    with pytest.raises(ValueError):
        ia.Scene.from_json("{}")


def test_trial_arrays_are_consistent(free_trial):
    r = free_trial
    n = len(r["time"])
    assert n > 100 and r["position"].shape == r["velocity"].shape == (n, 2)
    np.testing.assert_allclose(np.diff(r["time"]), 0.01, rtol=1e-9)
    assert set(np.unique(r["label"])) <= {0, 1, 2, 3} and (r["decision"] == -1).all()
    m = r["metrics"]
    assert m["completed"] and m["execution_time"] > 0 and m["path_error"] > 0
    assert m["peak_assistance_force"] == 0.0
    steps = r["steps"]
    assert len(steps["time"]) >= 10 * (n - 1) and np.all(steps["force"] == 0.0)
    # The 100 Hz samples are every tenth 1 kHz step.
    np.testing.assert_allclose(steps["position"][::10][: n - 1], r["position"][: n - 1], atol=1e-12)


def test_trials_are_deterministic(free_trial):
    again = ia.run_trial(None, "subject 1", "off", seed=3)
    assert again["digest"] == free_trial["digest"]
    np.testing.assert_array_equal(again["position"], free_trial["position"])
    assert ia.run_trial(seed=4)["digest"] != free_trial["digest"]


def test_oracle_assistance_pushes_within_the_limit():
    r = ia.run_trial(ia.default_scene(), 1, "oracle", seed=3, arbiter=ia.Arbiter(force_limit=1.0))
    force = r["steps"]["force"]
    assert np.linalg.norm(force, axis=1).max() <= 1.0 and np.abs(force).max() > 0.0
    np.testing.assert_array_equal(r["steps"]["assist_label"], r["steps"]["label"])


def test_assisted_trial_with_a_model_trained_on_simulated_windows(free_trial):
    """Windows cut from unassisted trials train the classifier; its model
    then drives the online recogniser inside an assisted trial."""
    windows, labels = [], []
    for seed in range(3):
        r = free_trial if seed == 0 else ia.run_trial(None, seed % 4, "off", seed=seed, record_steps=False)
        comp = ia.velocity_components(r["velocity"], r["reference"])
        for start in range(0, len(comp) - 72, 8):
            lab = r["label"][start : start + 72]
            if (lab == lab[0]).all():
                windows.append(comp[start : start + 72])
                labels.append(ia.INTENTS[lab[0]])
    assert len(set(labels)) == 4
    clf = ia.IntentClassifier(codebook_size=16, n_iter=20).fit(windows, labels)
    model = clf.model_
    r = ia.run_trial(None, 0, "on", seed=5, model=model, record_steps=True)
    assert (r["decision"] >= 0).any() and r["posteriors"].shape == (len(r["time"]), 4)
    assert np.linalg.norm(r["steps"]["force"], axis=1).max() <= 3.3
    # The scene gate: far from the obstacle (beyond its 30 mm field and the
    # 2 mm edge) "avoiding" is vetoed, so it is decided there less often.
    gated = ia.run_trial(None, 0, "on", seed=5, model=model, context="gate", record_steps=False)
    obstacle = np.array([0.0, 0.045])

    def far_avoiding(result):
        far = np.linalg.norm(result["position"] - obstacle, axis=1) > 0.040
        return int(((result["decision"] == ia.INTENTS.index("avoiding")) & far).sum())

    assert far_avoiding(gated) <= far_avoiding(r)
    assert gated["digest"] != r["digest"] or far_avoiding(r) == 0
    with pytest.raises(ia.InputError, match="context"):
        ia.run_trial(None, 0, "on", seed=5, model=model, context="everywhere")
    with pytest.raises(ia.InputError, match="model"):
        ia.run_trial(None, 0, "on")
    with pytest.raises(ia.InputError, match="assist"):
        ia.run_trial(None, 0, "sometimes")
    with pytest.raises(ia.InputError, match="subject"):
        ia.run_trial(None, 9)


# --- the paper's whole experiment (what `intent demo` runs) -------------------

QUICK_SEED = 5


@pytest.fixture(scope="module")
def quick_summary():
    return ia.sim.run_experiment(seed=QUICK_SEED, quick=True)


def test_run_experiment_returns_the_summary_json_schema(quick_summary):
    s = quick_summary
    assert s["seed"] == QUICK_SEED and s["quick"] is True
    assert s["classes"] == ia.INTENTS
    # Codebook sizes 32 and 256 x the quick run's 20 and 50 training windows per class.
    assert set(s["recognition"]) == {"32", "256"}
    for by_size in s["recognition"].values():
        assert set(by_size) == {"train_20", "train_50"}
        for r in by_size.values():
            assert 0.0 <= r["accuracy"] <= 1.0
            confusion = np.array(r["confusion"])
            assert confusion.shape == (4, 4) and confusion.sum() > 0
    subjects = s["assistance"]["subjects"]
    assert [x["id"] for x in subjects] == [1, 2, 3, 4]
    assert [x["name"] for x in subjects] == ia.subjects()
    for x in subjects:
        for condition in ("unassisted", "assisted", "oracle"):
            c = x[condition]
            for key in ("path_error_mm", "time_s"):
                assert set(c[key]) == {"mean", "std"} and c[key]["mean"] > 0, (condition, key)
            assert c["contacts"] >= 0
    latency = s["latency_ms"]
    assert 0 < latency["median"] <= latency["p90"]


def test_run_experiment_equals_the_summary_json_of_intent_demo(quick_summary, tmp_path):
    binary = os.environ.get("INTENT_BIN")
    if not binary:
        pytest.skip("INTENT_BIN is not set to the built `intent` binary (scripts/test-all.sh sets it)")
    subprocess.run(
        [binary, "demo", "--quick", "--seed", str(QUICK_SEED), "--out", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    assert json.loads((tmp_path / "summary.json").read_text()) == quick_summary


def test_run_experiment_is_deterministic_and_takes_a_scene_and_subjects(quick_summary):
    assert ia.sim.run_experiment(seed=QUICK_SEED, quick=True, scene=ia.default_scene()) == quick_summary
    two = ia.sim.run_experiment(seed=QUICK_SEED, quick=True, subjects=[2, "subject 4"])
    assert [(x["id"], x["name"]) for x in two["assistance"]["subjects"]] == [(1, "subject 3"), (2, "subject 4")]
    assert ia.sim.run_experiment(seed=QUICK_SEED, quick=True, subjects=[2, "subject 4"]) == two
    assert ia.sim.run_experiment(seed=QUICK_SEED + 1, quick=True, subjects=[0]) != two
