"""intent_assist.eval: scoring and cross-validation on labelled recordings,
with the keys of ``intent eval --json`` (docs/recordings.md)."""

import numpy as np
import pytest

import intent_assist as ia
from intent_assist import eval as ev

KEYS = {
    "mode", "model", "group_by", "recordings", "classes", "samples", "labelled", "decided",
    "accuracy", "accuracy_by_class", "confusion", "latency_ms", "time_per_decided_class_s",
    "time_per_label_s", "folds", "per_recording", "warnings",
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
