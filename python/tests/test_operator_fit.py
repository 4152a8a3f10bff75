"""The fitted population (``intent_assist.operator_fit``): the inversion of a
simulated curve, a fit that recovers a known parameter from statistics the
operator itself produced, and the frozen population file."""

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

import intent_assist as ia
from intent_assist import kinematics
from intent_assist import operator_fit as fit
from intent_assist.people import import_gofitts, import_mousetrap

from test_people import GOFITTS, MOUSETRAP

ROOT = Path(__file__).resolve().parents[2]
PEOPLE_FILE = ROOT / "crates" / "intent-sim" / "populations" / "people.json"


def test_the_inversion_is_linear_between_grid_points_either_way_and_says_when_it_clips():
    grid = np.array([0.0, 1.0, 2.0])
    assert fit._invert(grid, np.array([10.0, 20.0, 30.0]), 25.0) == (pytest.approx(1.5), False)
    assert fit._invert(grid, np.array([30.0, 20.0, 10.0]), 25.0) == (pytest.approx(0.5), False)
    assert fit._invert(grid, np.array([10.0, 20.0, 30.0]), 40.0) == (2.0, True)
    assert fit._invert(grid, np.array([10.0, 20.0, 30.0]), 5.0) == (0.0, True)


def _people_with_percentiles(p10, p90):
    """Values whose 10th and 90th percentiles are p10 and p90."""
    span = (p90 - p10) / 0.8
    return np.linspace(p10 - 0.1 * span, p90 + 0.1 * span, 81)


def test_a_fit_recovers_the_wander_that_made_the_statistics():
    geometry = fit.Geometry((0.12, 0.15), 0.02)
    seeds = range(6)
    grid = (0.08, 0.16, 0.32)
    curve = [fit._simulated_statistic({"drift_noise": g}, "vo_vp_whole", geometry, seeds) for g in grid]
    assert curve[0] < curve[1] < curve[2]  # more wander, more motion across the reach
    # People whose 10th and 90th percentiles lie midway between grid points:
    # the operator's at wander 0.12 and 0.24.
    people = _people_with_percentiles(0.5 * (curve[0] + curve[1]), 0.5 * (curve[1] + curve[2]))
    r = fit._fit_one("drift_noise", "vo_vp_whole", grid, people, {}, geometry, seeds)
    assert r.fitted and r.clipped == (False, False)
    # The uniform range whose 10th and 90th percentiles are 0.12 and 0.24.
    assert (r.lo, r.hi) == (pytest.approx(0.12 - 0.015), pytest.approx(0.24 + 0.015))
    # A statistic beyond the curve's reach at both ends is not fitted.
    far = fit._fit_one("drift_noise", "vo_vp_whole", grid, people + 10.0, {}, geometry, seeds)
    assert not far.fitted


def test_the_people_population_is_the_frozen_file_its_hash_in_the_readme():
    text = PEOPLE_FILE.read_bytes()
    readme = (ROOT / "README.md").read_text()
    frozen = re.search(r"people\.json`[^|]*SHA-256 `([0-9a-f]{64})`", readme)
    assert frozen, "the README gives the people population's SHA-256"
    assert hashlib.sha256(text).hexdigest() == frozen.group(1)
    assert ia.population("people") == json.loads(text)


def test_the_people_population_differs_from_the_default_only_where_it_was_fitted():
    people, default = ia.population("people"), ia.population("default")
    method = people.pop("provenance")["method"]
    changed = {k for k in people if people[k] != default.get(k)}
    for parameter, statistic, _ in fit.FITTED:
        assert f"{parameter} from the {statistic}" in method
        fitted = f"{parameter} from the {statistic} not fitted" not in method
        assert (parameter in changed) == fitted, parameter
    assert changed <= {p for p, _, _ in fit.FITTED}
    assert "mousetrap subjects 1-30" in method  # the tuning people only
    with pytest.raises(ia.InputError, match="no population"):
        ia.population("nobody")


def test_the_per_person_statistics_are_the_medians_of_each_persons_reaches(tmp_path):
    if not (MOUSETRAP / "KH2017_trials.csv").exists():
        pytest.skip(f"the real people's data are not at {MOUSETRAP}")
    import_mousetrap(MOUSETRAP, tmp_path, subjects=[1, 2])
    table = fit.person_statistics(tmp_path, [1, 2])
    one = kinematics.mousetrap_reaches(tmp_path, [1])
    assert table["time_to_peak"].shape == (2,)
    assert table["time_to_peak"][0] == pytest.approx(np.nanmedian([r.time_to_peak for r in one]))
    assert 0.0 < table["endpoint_spread"][0] < 1.0


def test_a_subject_is_given_by_its_parameters_and_a_choice_scene_draws_the_goal():
    base = ia.subject_parameters(None)
    assert ia.subject_parameters({"drift_noise": 0.3})["drift_noise"] == 0.3
    assert ia.subject_parameters({"drift_noise": 0.3})["fitts_b"] == base["fitts_b"]
    with pytest.raises(ia.InputError, match="unknown parameter"):
        ia.subject_parameters({"speed": 1.0})
    with pytest.raises(ia.InputError, match="start_delay"):
        ia.subject_parameters({"start_delay": 0.1})
    scene = fit.Geometry((0.1, 0.15), 0.02).scene()
    goals = {ia.run_trial(scene, base, "off", s, record_steps=False)["goal"] for s in range(8)}
    assert goals == {0, 1}
    with pytest.raises(ia.InputError, match="assist=\"off\""):
        ia.run_trial(scene, base, "on", 0)


def test_validation_sets_each_population_beside_the_people_statistic_by_statistic(tmp_path):
    if not (MOUSETRAP / "KH2017_trials.csv").exists():
        pytest.skip(f"the real people's data are not at {MOUSETRAP}")
    import_mousetrap(MOUSETRAP, tmp_path, subjects=[1, 2, 3])
    v = fit.validate(tmp_path, [1, 2, 3], ["people", "default"], n_subjects=3, bootstrap=50)
    people = fit.person_statistics(tmp_path, [1, 2, 3])
    for stat in fit.VALIDATED:
        p = v["people"][stat]
        assert p["median"] == pytest.approx(np.nanmedian(people[stat]))
        assert p["ci"][0] <= p["median"] <= p["ci"][1]
        assert p["range95"][0] <= p["median"] <= p["range95"][1]
    table, reaches = fit.operator_statistics("people", fit.people_geometry(tmp_path, [1, 2, 3]), n_subjects=3)
    assert len(reaches) == 3 * fit.TRIALS_PER_SUBJECT
    for name in ("people", "default"):
        rows = v["populations"][name]["statistics"]
        assert set(rows) == set(fit.VALIDATED)
        lo, hi = v["people"]["peak_speed_mps"]["range95"]
        # A stylus is not a mouse: the operator's speed is outside the people's.
        assert rows["peak_speed_mps"]["inside"] is False and rows["peak_speed_mps"]["median"] < lo
        assert set(v["populations"][name]["auc"]) == set(kinematics.FEATURE_SETS)
    assert v["populations"]["people"]["statistics"]["vo_vp_whole"]["median"] == pytest.approx(
        np.median(table["vo_vp_whole"]))


def test_training_on_a_population_uses_its_drawn_subjects():
    summary, model = fit.train_on_population("people", seed=2, n_subjects=2, quick=True)
    drawn = ia.draw_subjects("people", seed=2, n=2)
    names = [s["name"] for s in summary["assistance"]["subjects"]]
    assert names == [s["name"] for s in drawn] == ["new subject 1", "new subject 2"]
    assert model.classes == list(ia.INTENTS)
    assert fit.TRAINING_SUBJECTS == len(ia.subjects())  # as many as the paper's


def test_the_gofitts_validation_reaches_once_per_condition_and_spreads_by_width(tmp_path):
    if not GOFITTS.exists():
        pytest.skip(f"the real people's data are not at {GOFITTS}")
    import_gofitts(GOFITTS, tmp_path)
    person, rows = kinematics.gofitts_reaches(tmp_path)
    assert len(person) == len(rows) == 81
    assert all(r.movement_time_s > 0 for r in person)
    v = fit.validate_gofitts(tmp_path, ["people"], n_subjects=1, bootstrap=50)
    assert set(v["person_spread"]) == {"5 mm", "10 mm", "20 mm"}  # at 0.25 mm per pixel
    entry = v["populations"]["people"]
    assert set(entry["spread"]) == set(v["person_spread"]) and set(entry["statistics"]) == set(kinematics.FIELDS)
    assert v["person"]["time_to_peak"]["median"] == pytest.approx(np.nanmedian([r.time_to_peak for r in person]))
