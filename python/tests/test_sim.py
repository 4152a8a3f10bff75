"""The simulator bindings: scenes, trials of a model's deployed system
without, with and with perfect assistance, determinism, trials as training
data for the classifier, the deployed system trained from simulated trials,
and the paper's whole experiment (the summary.json of `intent demo`), whose
assisted trials rerun from Python with the same digests."""

from __future__ import annotations

import json
import os
import pickle
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import intent_assist as ia

BUILTIN_MODEL = Path(__file__).resolve().parents[2] / "crates/intent-system/data/builtin_model.json"
# Unit tolerance of the arbiter's force: the output clamp keeps the norm
# at most force_limit, up to the last bits of a rescaled vector.
FORCE_SLACK = 1e-9


def edited_builtin(edit):
    """The built-in model with its JSON dict changed by `edit`."""
    data = json.loads(BUILTIN_MODEL.read_text())
    edit(data)
    return ia.IntentModel(json.dumps(data))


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
    assert set(np.unique(r["label"])) <= {0, 1, 2, 3}
    # Without assistance the built-in system's recogniser still runs.
    assert set(np.unique(r["decision"])) <= {-1, 0, 1, 2, 3} and (r["decision"] >= 0).mean() > 0.9
    assert r["posteriors"].shape == (n, 4)
    decided = r["decision"] >= 0
    np.testing.assert_allclose(r["posteriors"][decided].sum(axis=1), 1.0, atol=1e-9)
    # The segment is the pending goal: it starts at 0, never falls, and is
    # the integer part of the progress along the path.
    assert r["segment"][0] == 0 and (np.diff(r["segment"]) >= 0).all() and r["segment"][-1] == 2
    assert ((r["segment"] <= r["progress"]) & (r["progress"] <= r["segment"] + 1)).all()
    m = r["metrics"]
    assert m["completed"] and m["execution_time"] > 0 and m["path_error"] > 0
    assert m["peak_assistance_force"] == 0.0
    steps = r["steps"]
    assert len(steps["time"]) >= 10 * (n - 1) and np.all(steps["force"] == 0.0)
    # The 100 Hz samples are every tenth 1 kHz step.
    np.testing.assert_allclose(steps["position"][::10][: n - 1], r["position"][: n - 1], atol=1e-12)


def test_trials_are_deterministic(free_trial):
    again = ia.run_trial(None, "subject 1", "off", seed=3, record_steps=False)
    assert re.fullmatch("[0-9a-f]{16}", free_trial["digest"])
    # The digest leaves out the 1 kHz steps.
    assert again["digest"] == free_trial["digest"]
    np.testing.assert_array_equal(again["position"], free_trial["position"])
    assert ia.run_trial(seed=4)["digest"] != free_trial["digest"]


@pytest.fixture(scope="module")
def builtin_trials():
    return {assist: ia.run_trial(None, 1, assist, seed=3) for assist in ("off", "on", "oracle")}


def test_builtin_system_trials_are_sane(builtin_trials):
    """Without a model, run_trial runs the built-in deployed system: off
    pushes nothing, on pushes the law of its decision, oracle the law of the
    true intent, all within the model's force limit."""
    limit = ia.IntentModel.builtin().assistance["force_limit"]
    times = {}
    for assist, r in builtin_trials.items():
        n = len(r["time"])
        steps = r["steps"]
        force = np.linalg.norm(steps["force"], axis=1)
        assert r["metrics"]["completed"], assist
        assert r["posteriors"].shape == (n, 4) and (r["decision"] >= 0).mean() > 0.9, assist
        assert force.max() <= limit + FORCE_SLACK, assist
        assert r["metrics"]["peak_assistance_force"] == pytest.approx(force.max(), abs=FORCE_SLACK)
        times[assist] = r["metrics"]["execution_time"]
        if assist == "off":
            assert force.max() == 0.0
        else:
            assert force.max() > 0.5 and r["metrics"]["path_error"] < builtin_trials["off"]["metrics"]["path_error"]
        if assist == "oracle":
            np.testing.assert_array_equal(steps["assist_label"], steps["label"])
        if assist == "on":
            # Every 1 kHz step hands the arbiter the latest decision (the
            # stopping law before the first one).
            held = np.full(n, ia.INTENTS.index("stopping"))
            last = ia.INTENTS.index("stopping")
            for i, d in enumerate(r["decision"]):
                last = d if d >= 0 else last
                held[i] = last
            sampled = steps["assist_label"][::10][: n - 1]
            np.testing.assert_array_equal(sampled, held[: n - 1])
    assert times["oracle"] < times["off"] and times["on"] < times["off"]


def test_builtin_system_trials_equal_intent_sim(builtin_trials, tmp_path):
    binary = os.environ.get("INTENT_BIN")
    if not binary:
        pytest.skip("INTENT_BIN is not set to the built `intent` binary (scripts/test-all.sh sets it)")
    for assist, r in builtin_trials.items():
        out = subprocess.run(
            [binary, "sim", "--subject", "2", "--seed", "3", "--assist", assist, "--out", str(tmp_path / f"{assist}.mcap")],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        assert f"trace digest:     {r['digest']}" in out, (assist, out)


def test_recognizer_in_a_scene_reproduces_the_trials_decisions(builtin_trials):
    """The Recognizer of the same model in the same scene, fed the trial's
    velocity, reference, position and pending goal, decides exactly as the
    assisted trial's recogniser did (the scene context included)."""
    model, scene = ia.IntentModel.builtin(), ia.default_scene()
    r = builtin_trials["on"]
    rec = ia.Recognizer(model, scene)
    assert rec.has_context
    decisions, _ = rec.push_many(r["velocity"], r["reference"], r["position"], r["segment"])
    np.testing.assert_array_equal(decisions, r["decision"])
    np.testing.assert_array_equal(rec.posteriors_, r["posteriors"][-1])
    one = ia.Recognizer(model, scene)
    for i in range(50):
        name, _ = one.push(r["velocity"][i], r["reference"][i], r["position"][i], int(r["segment"][i]))
        assert (name is None and r["decision"][i] == -1) or name == ia.INTENTS[r["decision"][i]]
    # Without a scene there is no context: velocity alone decides, differently.
    plain = ia.Recognizer(model)
    assert not plain.has_context
    alone, _ = plain.push_many(r["velocity"], r["reference"])
    assert (alone != r["decision"]).any()
    with pytest.raises(ia.InputError, match="`position` applies the model's scene context"):
        plain.push(r["velocity"][0], r["reference"][0], r["position"][0])
    with pytest.raises(ia.InputError, match="`pending` needs `positions`"):
        rec.push_many(r["velocity"], r["reference"], pending=r["segment"])
    with pytest.raises(ia.InputError, match=r"`pending\[0\]` must be a goal index"):
        rec.push_many(r["velocity"][:2], r["reference"][:2], r["position"][:2], [-2, 0])
    with pytest.raises(ia.InputError, match=r"`positions` must have shape \(3, 2\)"):
        rec.push_many(r["velocity"][:3], r["reference"][:3], r["position"][:2])


def test_oracle_assistance_pushes_within_the_models_limit():
    def limit(data):
        data["assistance"]["force_limit"] = 1.0

    model = edited_builtin(limit)
    assert model.assistance["force_limit"] == 1.0
    r = ia.run_trial(ia.default_scene(), 1, "oracle", seed=3, model=model)
    force = r["steps"]["force"]
    assert np.linalg.norm(force, axis=1).max() <= 1.0 + FORCE_SLACK and np.abs(force).max() > 0.0
    np.testing.assert_array_equal(r["steps"]["assist_label"], r["steps"]["label"])


def test_arbiter_from_model_has_the_models_settings():
    model = ia.IntentModel.builtin()
    file = json.loads(BUILTIN_MODEL.read_text())["assistance"]
    arbiter = ia.Arbiter.from_model(model, ia.default_scene())
    c = arbiter.config
    assert c == model.assistance == ia.Arbiter.from_model(model).config == ia.Arbiter(**model.assistance).config
    assert c["fixture_stiffness"] == file["fixture_stiffness"] == 500.0
    assert c["target_stiffness"] == file["target_field"]["stiffness"] == 100.0
    assert c["obstacle_stiffness"] == file["obstacle_field"]["stiffness"] == 200.0
    assert c["target_margin"] == file["target_field"]["margin"]
    assert c["target_core_radius"] == file["target_field"]["core_radius"]
    assert c["obstacle_core_radius"] == file["obstacle_field"]["core_radius"]
    assert c != ia.Arbiter().config
    # The force it gives is the attractive law (eq. 12) with the model's
    # stiffness: past the blend, aligning 20 mm from the centre of a target
    # whose field reaches 38 mm is k·(r − d) = 100 N/m · 18 mm = 1.8 N.
    target = np.array([[0.08, 0.05, 0.008]])
    p = np.tile([0.08 - 0.020, 0.05], (100, 1))
    out = arbiter.update_many(["aligning"] * 100, p, np.zeros((100, 2)), 0.001, targets=target)
    field_radius = 0.008 + c["target_margin"]
    expected = ia.attractive_field(p[-1], target[0, :2], field_radius, stiffness=100.0, core_radius=c["target_core_radius"])
    np.testing.assert_allclose(out["force"][-1], expected, rtol=1e-12)
    np.testing.assert_allclose(out["force"][-1], [1.8, 0.0], rtol=1e-9)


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
    assert model.context == {"gate": None, "learned": None}
    assert model.assistance == ia.Arbiter().config
    r = ia.run_trial(None, 0, "on", seed=5, model=model, record_steps=True)
    assert (r["decision"] >= 0).any() and r["posteriors"].shape == (len(r["time"]), 4)
    assert np.linalg.norm(r["steps"]["force"], axis=1).max() <= 3.3 + FORCE_SLACK
    # The same training with the scene gate in the model file: far from the
    # obstacle (beyond its 30 mm field and the 2 mm edge) "avoiding" is
    # vetoed, so it is decided there less often.
    index = np.array([ia.INTENTS.index(x) for x in labels], dtype=np.int64)
    gated_model = ia.IntentModel.train(windows, index, ia.INTENTS, codebook_size=16, n_iter=20, context="gate")
    assert json.loads(gated_model.to_json())["hmms"] == json.loads(model.to_json())["hmms"]
    assert gated_model.context["gate"] == {"lead": 0.0, "edge": 0.002, "outside": 1e-6}
    gated = ia.run_trial(None, 0, "on", seed=5, model=gated_model, record_steps=False)
    obstacle = np.array([0.0, 0.045])

    def far_avoiding(result):
        far = np.linalg.norm(result["position"] - obstacle, axis=1) > 0.040
        return int(((result["decision"] == ia.INTENTS.index("avoiding")) & far).sum())

    assert far_avoiding(gated) <= far_avoiding(r)
    assert gated["digest"] != r["digest"] or far_avoiding(r) == 0

    def rename(data):
        data["classes"] = ["a", "b", "c", "d"]

    with pytest.raises(ia.InputError, match="must be the intents in the paper's order"):
        ia.run_trial(None, 0, "on", model=edited_builtin(rename))
    with pytest.raises(ia.InputError, match="assist"):
        ia.run_trial(None, 0, "sometimes")
    with pytest.raises(ia.InputError, match="subject"):
        ia.run_trial(None, 9)


def test_train_settings_context_and_assistance(free_trial):
    comp = ia.velocity_components(free_trial["velocity"], free_trial["reference"])
    windows = [comp[i : i + 72] for i in range(0, 8 * 72, 72)]
    labels = np.arange(8) % 2
    model = ia.IntentModel.train(
        windows, labels, ["x", "y"], codebook_size=4, n_iter=2, assistance={"target_stiffness": 50.0, "rate_limit": 40.0}
    )
    expected = dict(ia.Arbiter().config, target_stiffness=50.0, rate_limit=40.0)
    assert model.assistance == expected
    assert json.loads(model.to_json())["assistance"]["target_field"]["stiffness"] == 50.0
    for kwargs, match in (
        (dict(context="learned"), "`context` \"learned\" is learned from positions in a scene"),
        (dict(context="sometimes"), '`context` must be "none" or "gate", got "sometimes"'),
        (dict(assistance={"stiffness": 1.0}), '`assistance` has no setting "stiffness"; valid: fixture_stiffness'),
        (dict(assistance={"force_limit": "big"}), '`assistance\\["force_limit"\\]` must be a number'),
        (dict(assistance={"force_limit": -1.0}), "assistance: `force limit` is out of its allowed range"),
        (dict(assistance=[1.0]), "`assistance` must be a dict of arbiter settings"),
    ):
        with pytest.raises(ia.InputError, match=match):
            ia.IntentModel.train(windows, labels, ["x", "y"], codebook_size=4, n_iter=2, **kwargs)


def test_builtin_model_is_the_file_and_has_context():
    model = ia.IntentModel.builtin()
    assert model.to_json() == BUILTIN_MODEL.read_text()
    file = json.loads(BUILTIN_MODEL.read_text())["context"]
    assert model.context["gate"] == file["gate"]
    learned = model.context["learned"]
    assert {k: learned[k] for k in ("cell", "cells", "shrinkage", "weight")} == {
        k: file["learned"][k] for k in ("cell", "cells", "shrinkage", "weight")
    }
    assert learned["offsets"].shape == (learned["cells"] ** 2, 4)
    np.testing.assert_array_equal(learned["offsets"], np.array(file["learned"]["offsets"]))


def test_train_sim_with_no_keyword_is_the_builtin_model():
    """`intent train --sim` (and `intent demo`) wrote the built-in file with
    the deployed defaults; train_sim's defaults must be the same ones."""
    assert ia.IntentModel.train_sim().to_json() == BUILTIN_MODEL.read_text()


def test_train_sim_settings_and_errors():
    small = dict(unassisted_trials=8, assisted_trials=2, windows_per_class=20)
    model = ia.IntentModel.train_sim(
        3, ia.default_scene(), context="gate", hysteresis=0.12, window=3, assistance={"fixture_stiffness": 300.0}, **small
    )
    assert model.context["gate"] is not None and model.context["learned"] is None
    assert model.assistance["fixture_stiffness"] == 300.0 and model.assistance["target_stiffness"] == 100.0
    assert model.settings["hysteresis"] == 0.12 and model.settings["window"] == model.settings["min_frames"] == 3
    assert model.settings["features"] == "log_power"
    assert ia.IntentModel.train_sim(3, context="none", **small).context == {"gate": None, "learned": None}
    for kwargs, match in (
        (dict(context="sometimes"), '`context` must be "none", "gate", "learned" or "learned_and_gate"'),
        (dict(features="loud"), '`features` must be "power" or "log_power"'),
        (dict(window=0), "recogniser settings"),
        (dict(unassisted_trials=-1), "`unassisted_trials` must be >= 0"),
        (dict(assistance={"damping": -1.0}), "assistance: `damping` is out of its allowed range"),
    ):
        with pytest.raises(ia.InputError, match=match):
            ia.IntentModel.train_sim(**dict(small, **kwargs))


# --- the paper's whole experiment (what `intent demo` runs) -------------------

QUICK_SEED = 5
# The quick run's deployed system (ExperimentConfig::quick's DeploySettings).
QUICK_DEPLOY = dict(unassisted_trials=32, assisted_trials=4, windows_per_class=50)


@pytest.fixture(scope="module")
def quick_run():
    return ia.sim.run_experiment(seed=QUICK_SEED, quick=True, return_model=True)


@pytest.fixture(scope="module")
def quick_summary(quick_run):
    return quick_run[0]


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


def test_run_experiment_equals_the_summary_json_of_intent_demo(quick_run, quick_summary, tmp_path):
    binary = os.environ.get("INTENT_BIN")
    if not binary:
        pytest.skip("INTENT_BIN is not set to the built `intent` binary (scripts/test-all.sh sets it)")
    subprocess.run(
        [binary, "demo", "--quick", "--seed", str(QUICK_SEED), "--out", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    assert json.loads((tmp_path / "summary.json").read_text()) == quick_summary
    assert (tmp_path / "model.json").read_text() == quick_run[1].to_json()


def test_run_experiment_is_deterministic_and_takes_a_scene_and_subjects(quick_summary):
    assert ia.sim.run_experiment(seed=QUICK_SEED, quick=True, scene=ia.default_scene()) == quick_summary
    assert ia.sim.run_experiment(seed=QUICK_SEED, quick=True, return_model=False) == quick_summary
    two = ia.sim.run_experiment(seed=QUICK_SEED, quick=True, subjects=[2, "subject 4"])
    assert [(x["id"], x["name"]) for x in two["assistance"]["subjects"]] == [(1, "subject 3"), (2, "subject 4")]
    assert ia.sim.run_experiment(seed=QUICK_SEED, quick=True, subjects=[2, "subject 4"]) == two
    assert ia.sim.run_experiment(seed=QUICK_SEED + 1, quick=True, subjects=[0]) != two


def test_run_experiment_takes_the_demo_flags_and_equals_intent_demo(tmp_path):
    """`random_scene` and `new_subjects` are `intent demo`'s
    `--random-scenes` (one run) and `--new-subjects`: the same summary."""
    binary = os.environ.get("INTENT_BIN")
    if not binary:
        pytest.skip("INTENT_BIN is not set to the built `intent` binary (scripts/test-all.sh sets it)")
    ours = ia.sim.run_experiment(seed=3, quick=True, random_scene=3, new_subjects=2)
    assert ours["new_subjects"] == 2
    assert len(ours["assistance"]["subjects"]) == 2
    assert len(ours["data"]["classes_occur"]) == 4
    subprocess.run(
        [binary, "demo", "--quick", "--random-scenes", "1", "--scene-seed", "3",
         "--new-subjects", "2", "--out", str(tmp_path)],
        check=True,
        capture_output=True,
    )
    assert json.loads((tmp_path / "scene-3" / "summary.json").read_text()) == ours
    with pytest.raises(ia.InputError, match="not both"):
        ia.sim.run_experiment(quick=True, scene=ia.default_scene(), random_scene=1)


def test_experiment_trials_rerun_from_python_with_the_same_digests():
    """Round trip: the deployed model of `run_experiment(seed=0,
    quick=True)` and a trial seed from its summary give, through
    run_trial, the summary's digest of that trial, for the assisted and the
    oracle condition; the same model comes from train_sim with the quick
    run's deploy settings."""
    summary, model = ia.sim.run_experiment(seed=0, quick=True, return_model=True)
    assert isinstance(model, ia.IntentModel)
    subject = summary["assistance"]["subjects"][0]
    seed = subject["trial_seeds"][0]
    assert len(subject["assisted"]["digests"]) == len(subject["trial_seeds"]) == 2
    on = ia.run_trial(subject=0, seed=seed, assist="on", model=model, record_steps=False)
    assert on["digest"] == subject["assisted"]["digests"][0]
    oracle = ia.run_trial(subject=0, seed=seed, assist="oracle", model=model, record_steps=False)
    assert oracle["digest"] == subject["oracle"]["digests"][0]
    assert on["digest"] != oracle["digest"]
    # A different model (the built-in one) is a different system.
    assert ia.run_trial(subject=0, seed=seed, assist="on", record_steps=False)["digest"] != on["digest"]
    assert ia.IntentModel.train_sim(0, **QUICK_DEPLOY).to_json() == model.to_json()
