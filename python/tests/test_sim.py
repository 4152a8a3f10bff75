"""The simulator bindings: scenes, trials without, with and with perfect
assistance, determinism, and trials as training data for the classifier."""

from __future__ import annotations

import pickle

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
    with pytest.raises(ia.InputError, match="model"):
        ia.run_trial(None, 0, "on")
    with pytest.raises(ia.InputError, match="assist"):
        ia.run_trial(None, 0, "sometimes")
    with pytest.raises(ia.InputError, match="subject"):
        ia.run_trial(None, 9)
