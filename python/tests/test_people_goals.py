"""Goal inference on real people (intent_assist.people.goals): the trials
read with both buttons in a fixed order, the native inference against its
formula computed here, the scoring's timing rule on a made-up trial, and
bands on tuning people 1-3 that a wrong model fails."""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

import intent_assist as ia
from intent_assist.people import import_mousetrap
from intent_assist.people.goals import (FRACTIONS, Trial, format_goals, last_midline_crossing, read_trials,
                                        score_goals, time_to_stay_right_s)

from test_people import MOUSETRAP, TUNING, intent_binary, pytestmark  # noqa: F401  (the same data and skip rule)


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    out = tmp_path_factory.mktemp("mousetrap-goals")
    import_mousetrap(MOUSETRAP, out, subjects=TUNING)
    return out


@pytest.fixture(scope="module")
def trials(imported):
    return read_trials(imported)


def test_every_trial_has_both_buttons_left_first_and_the_clicked_one(trials):
    with (MOUSETRAP / "KH2017_trials.csv").open(newline="") as f:
        rows = [r for r in csv.DictReader(f) if int(r["subject"]) in TUNING]
    assert len(trials) == len(rows) == 19 * len(TUNING)
    for t, row in zip(sorted(trials, key=lambda t: (t.subject, t.stem)), rows):
        assert (t.subject, t.condition) == (int(row["subject"]), row["condition"].lower())
        assert t.goals[0, 0] < 0 < t.goals[1, 0] and t.goals[0, 1] == t.goals[1, 1]
        assert t.clicked == int(row["response"] == row["category_right"]), t.stem
        assert t.positions.shape == (len(t.t), 2) and 0 < t.onset < len(t.t)


def test_every_label_file_names_the_clicked_button_as_its_goal(imported):
    for t in read_trials(imported):
        scene = json.loads((imported / "goal-scenes" / f"{t.stem}.json").read_text())
        with (imported / "labels" / f"{t.stem}.csv").open(newline="") as f:
            rows = list(csv.DictReader(f))
        assert {r["goal"] for r in rows} == {scene["targets"][t.clicked]["name"]}, t.stem


def by_formula(trial: Trial, lookahead_s: float, rationality: float) -> np.ndarray:
    """P(g) ∝ exp(−β(|x + τv − g| − |S − g|)), β = ρ / mean |S − g|
    (uniform prior), written out."""
    ahead = trial.positions + lookahead_s * trial.velocities
    now = np.linalg.norm(ahead[:, None, :] - trial.goals[None], axis=2)
    start = np.linalg.norm(trial.positions[0][None, :] - trial.goals, axis=1)
    w = np.exp(-rationality / start.mean() * (now - start[None, :]))
    return w / w.sum(axis=1, keepdims=True)


def test_the_native_inference_is_its_formula_with_the_cores_defaults(trials):
    for trial in trials[:5]:
        model = ia.GoalInference(trial.goals)
        assert (model.lookahead_s, model.rationality) == (0.3, 1.46)
        got = model.run(trial.positions, trial.velocities)
        np.testing.assert_allclose(got, by_formula(trial, 0.3, 1.46), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(model.posterior, got[-1])
    with pytest.raises(ia.InputError):
        ia.GoalInference(np.zeros((9, 2)))
    with pytest.raises(ia.InputError):
        ia.GoalInference([[0.0, 0.0]], prior=[0.0])
    with pytest.raises(ia.InputError):
        ia.GoalInference([[0.0, 0.0], [1.0, 0.0]]).update((np.nan, 0.0), (0.0, 0.0))


def test_staying_right_is_timed_from_the_last_midline_crossing():
    t = np.arange(8) * 0.01
    x = np.array([0.0, 0.005, 0.01, -0.01, -0.02, 0.01, 0.02, 0.03])
    trial = Trial("made-up", 1, "atypical", t, np.stack([x, t], 1), np.array([[-0.2, 0.1], [0.2, 0.1]]), 1)
    crossing = last_midline_crossing(trial)
    assert crossing == 5  # the cursor's last side (right) starts at sample 5
    predicted = np.array([1, 1, 1, 0, 0, 0, 0, 1])
    assert time_to_stay_right_s(trial, predicted, crossing) == pytest.approx(0.02)
    assert time_to_stay_right_s(trial, np.ones(8, int), crossing) == 0.0


def test_inference_beats_the_position_alone_on_three_tuning_people(trials):
    scores = score_goals(trials, resamples=100)
    text = format_goals(scores)
    assert "typical trials" in text and "inference" in text
    for condition in ("typical", "atypical"):
        ours = scores["inference"][condition]["accuracy_at_fraction"]
        line = scores["straight line"][condition]["accuracy_at_fraction"]
        for f in map(str, FRACTIONS):
            lo, hi = ours[f]["ci95"]
            assert lo <= ours[f]["value"] <= hi
            # measured on subjects 1-3: the lookahead is never worse than
            # the position alone at any fraction
            assert ours[f]["value"] >= line[f]["value"] - 1e-12, (condition, f)
    typical = scores["inference"]["typical"]["accuracy_at_fraction"]
    # measured on subjects 1-3 (39 typical trials): 89.7 % at half the
    # movement, 100 % at 90 %; the other button's model scores ~10-30 %
    assert typical["0.5"]["value"] >= 0.85 and typical["0.9"]["value"] >= 0.95


def recomputed_goal_score(rows, scene):
    """docs/recordings.md's goal rule on one recording's `--samples` rows,
    with the native inference over the scene's targets."""
    t = np.array([float(r["t_s"]) for r in rows])
    p = np.array([[float(r["x_m"]), float(r["y_m"])] for r in rows])
    v = np.array([[float(r["vx_mps"]), float(r["vy_mps"])] for r in rows])
    centres = np.array([g["center"] for g in scene["targets"]])
    radii = np.array([g["radius"] for g in scene["targets"]])
    predicted = np.argmax(ia.GoalInference(centres).run(p, v), axis=1)
    inside = [np.nonzero(np.hypot(*(centres - q).T) <= radii)[0] for q in p]
    reached = next(int(i[0]) for i in reversed(inside) if len(i))
    onset = int(np.argmax(np.hypot(*(p - p[0]).T) >= 0.0027))
    end = len(p) - 1
    right = [bool(predicted[onset + int(round(f * (end - onset)))] == reached) for f in FRACTIONS]
    wrong = np.nonzero(predicted[onset:] != reached)[0]
    settle = 0.0 if not len(wrong) else (None if onset + wrong[-1] == end else t[onset + wrong[-1] + 1] - t[onset])
    return reached, right, settle


def test_intent_eval_goal_metrics_are_recomputed_from_its_samples(imported, tmp_path):
    binary = intent_binary()
    recordings = sorted((imported / "recordings").glob("*.csv"))
    out_json, out_samples = tmp_path / "eval.json", tmp_path / "samples.csv"
    r = subprocess.run([binary, "eval", *map(str, recordings), "--scene", str(imported / "goal-scenes" / "{stem}.json"),
                        "--labels", str(imported / "labels" / "{stem}.csv"), "--max-gap", "0.5",
                        "--json", str(out_json), "--samples", str(out_samples)], capture_output=True, text=True)
    assert r.returncode in (0, 3), r.stderr
    report = json.loads(out_json.read_text())
    with out_samples.open(newline="") as f:
        rows = list(csv.DictReader(f))
    by_recording = {}
    for row in rows:
        by_recording.setdefault(row["recording"], []).append(row)
    assert report["goal"]["recordings"] == len(recordings)
    clicked = {t.stem: t.clicked for t in read_trials(imported)}
    hits = np.zeros(len(FRACTIONS))
    for entry in report["per_recording"]:
        scene = json.loads((imported / "goal-scenes" / (Path(entry["file"]).stem + ".json")).read_text())
        reached, right, settle = recomputed_goal_score(by_recording[entry["file"]], scene)
        assert entry["goal"]["reached"] == reached == clicked[Path(entry["file"]).stem], entry["file"]
        assert entry["goal"]["right_at_fraction"] == right, entry["file"]
        if settle is None:
            assert entry["goal"]["time_to_stay_right_s"] is None
        else:
            assert entry["goal"]["time_to_stay_right_s"] == pytest.approx(settle, abs=1e-9)
        hits += right
    for k, f in enumerate(FRACTIONS):
        assert report["goal"]["accuracy_at_fraction"][str(f)]["value"] == pytest.approx(hits[k] / len(recordings))


def test_python_and_intent_eval_score_goals_with_the_models_inference(imported, tmp_path):
    """`intent_assist.eval.evaluate` and `intent eval` score goals with the
    evaluated model's `goals.inference`: a model with another look-ahead
    gives other figures, the same from both (the rationality would not do:
    it scales every goal's evidence alike and leaves the most probable
    goal, which the figures score, as it is)."""
    from intent_assist import eval as ev

    binary = intent_binary()
    recordings = sorted((imported / "recordings").glob("*.csv"))[:19]
    data = json.loads(ia.IntentModel.builtin().to_json())
    data["goals"]["inference"]["lookahead_s"] = 0.0
    model_path = tmp_path / "model.json"
    model_path.write_text(json.dumps(data))
    common = ["--scene", str(imported / "goal-scenes" / "{stem}.json"), "--labels",
              str(imported / "labels" / "{stem}.csv"), "--max-gap", "0.5"]
    goals = []
    for model in (None, model_path):
        out = tmp_path / f"eval-{len(goals)}.json"
        extra = ["--model", str(model)] if model else []
        r = subprocess.run([binary, "eval", *map(str, recordings), *common, *extra, "--json", str(out)],
                           capture_output=True, text=True)
        assert r.returncode in (0, 3), r.stderr
        cli = json.loads(out.read_text())["goal"]
        py = ev.evaluate(recordings, model=ia.IntentModel.load(str(model)) if model else None,
                         scene=str(imported / "goal-scenes" / "{stem}.json"),
                         labels=str(imported / "labels" / "{stem}.csv"), max_gap=0.5)["goal"]
        assert py == cli
        goals.append(cli)
    assert goals[0] != goals[1]
