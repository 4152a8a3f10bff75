"""intent_assist.eval: scoring and cross-validation on labelled recordings,
with the keys of ``intent eval --json`` (docs/recordings.md)."""

import numpy as np
import pytest

import intent_assist as ia
from intent_assist import eval as ev

KEYS = {
    "mode", "model", "group_by", "recordings", "classes", "samples", "labelled", "decided",
    "accuracy", "accuracy_by_class", "confusion", "latency_ms", "time_per_decided_class_s",
    "time_per_label_s", "goal", "folds", "per_recording", "warnings",
}


def simulated_recordings(tmp_path, n):
    """Unassisted simulated trials exported as CSV with their true labels as intervals."""
    scene = ia.default_scene()
    (tmp_path / "labels").mkdir()
    paths = []
    for i in range(n):
        trial = ia.sim.run_trial(subject=i % 4, seed=3 + i, assist="off")
        t, p, labels = trial["time"], trial["position"], trial["label"]
        path = tmp_path / f"person{i % 2}-trial{i}.csv"
        rows = "\n".join(f"{a - t[0]},{x},{y}" for a, (x, y) in zip(t, p))
        path.write_text("t,x,y\n" + rows + "\n")
        lines = ["start_s,end_s,label"]
        start = 0
        for k in range(1, len(labels) + 1):
            if k == len(labels) or labels[k] != labels[start]:
                lines.append(f"{max(start - 0.5, 0) / 100},{(k - 0.5) / 100},{ia.INTENTS[labels[start]]}")
                start = k
        (tmp_path / "labels" / f"{path.stem}.csv").write_text("\n".join(lines) + "\n")
        paths.append(path)
    scene_file = tmp_path / "scene.json"
    scene_file.write_text(scene.to_json())
    return paths, str(tmp_path / "labels" / "{stem}.csv"), str(scene_file)


def test_evaluate_and_cross_validate_simulated_csv_recordings(tmp_path):
    paths, labels, scene = simulated_recordings(tmp_path, 4)
    scored = ev.evaluate(paths, labels=labels, scene=scene)
    assert set(scored) == KEYS and scored["mode"] == "model"
    assert scored["goal"] is None  # a fixed-order scene: no goal to infer
    assert scored["labelled"] > 0 and 0.5 < scored["accuracy"]["value"] <= 1.0
    lo, hi = scored["accuracy"]["ci95"]
    assert lo <= scored["accuracy"]["value"] <= hi
    counts = np.array(scored["confusion"]["counts"])
    assert counts.sum() == scored["decided"]
    cv = ev.cross_validate(paths, group_by=r"(person\d)", labels=labels, scene=scene, codebook=8)
    assert cv["mode"] == "cv" and [f["group"] for f in cv["folds"]] == ["person0", "person1"]
    assert sum(f["test_recordings"] for f in cv["folds"]) == len(paths)


def test_bad_inputs_raise_naming_the_problem(tmp_path):
    paths, labels, scene = simulated_recordings(tmp_path, 1)
    with pytest.raises(ia.InputError, match="at least two groups"):
        ev.cross_validate(paths, group_by=r"(person\d)", labels=labels, scene=scene)
    bad = tmp_path / "labels" / "bad.csv"
    bad.write_text("0,1,walking\n")
    with pytest.raises(ia.InputError, match=r"bad.csv:1: unknown label `walking`"):
        ev.evaluate(paths, labels=str(bad), scene=scene)


def test_adapt_a_model_to_a_person(tmp_path):
    paths, labels, scene = simulated_recordings(tmp_path, 2)
    builtin = ia.IntentModel.builtin()
    adapted = ev.adapt(None, paths, labels=labels, scene=scene)
    assert isinstance(adapted, ia.IntentModel)
    (record,) = adapted.adaptations
    assert record["prior_weight"] == ev.DEFAULT_PRIOR_WEIGHT == 20.0
    assert record["labelled_windows"] > 0 and record["unlabelled_windows"] == 0
    assert record["iterations"] == 1 and len(record["windows_per_class"]) == 4
    assert adapted.to_json() == ev.adapt(builtin, paths, labels=labels, scene=scene).to_json()
    assert adapted.to_json() != builtin.to_json()
    np.testing.assert_array_equal(adapted.priors, builtin.priors)
    for a, b in zip(adapted.hmms, builtin.hmms):
        assert all((e > 0).all() for e in a.emissionprob_)
        np.testing.assert_array_equal(a.transmat_, b.transmat_)
        np.testing.assert_array_equal(a.startprob_, b.startprob_)
    assert builtin.adaptations == []
    same = ev.adapt(builtin, paths, labels=labels, scene=scene, prior_weight=float("inf"))
    assert same.to_json() == builtin.to_json()
    soft = ev.adapt(builtin, paths, unlabelled=True, scene=scene, iterations=2)
    assert soft.adaptations[0]["unlabelled_windows"] > 0 and soft.adaptations[0]["iterations"] == 2
    path = tmp_path / "adapted.json"
    adapted.save(path)
    assert ia.IntentModel.load(path).adaptations == adapted.adaptations
    with pytest.raises(ia.InputError, match="unlabelled"):
        ev.adapt(builtin, paths, scene=scene)
    with pytest.raises(ia.InputError, match="unlabelled"):
        ev.adapt(builtin, paths, labels=labels, unlabelled=True)
    with pytest.raises(ia.InputError, match="prior"):
        ev.adapt(builtin, paths, labels=labels, prior_weight=0.0)


def test_adaptation_gain_person_by_person(tmp_path):
    paths, labels, scene = simulated_recordings(tmp_path, 4)
    g = ev.adaptation_gain(paths, group_by=r"(person\d)", first=1, labels=labels, scene=scene,
                           codebook=8, windows_per_class=60)
    assert g["mode"] == "adaptation_gain" and g["first"] == 1 and g["labelled"]
    assert [x["group"] for x in g["groups"]] == ["person0", "person1"]
    for x in g["groups"]:
        assert x["adapt_recordings"] == 1 and x["test_recordings"] == 1
        assert x["gain"] == pytest.approx(x["adapted_accuracy"] - x["population_accuracy"])
    gains = [x["gain"] for x in g["groups"]]
    assert g["mean_gain"]["value"] == pytest.approx(sum(gains) / 2)
    assert set(g["population"]) == KEYS and set(g["adapted"]) == KEYS
    assert g["population"]["labelled"] == g["adapted"]["labelled"] > 0
    assert g["skipped"] == []
    with pytest.raises(ia.InputError, match="none is left to score"):
        ev.adaptation_gain(paths, group_by=r"(person\d)", first=2, labels=labels, scene=scene)
