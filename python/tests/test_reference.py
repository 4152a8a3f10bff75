"""The reference classifier (intent_assist.reference) and the scoring of
samples files (intent_assist.scoring) on synthetic samples files: causal
features, folds = groups, bootstrap intervals over groups, the Rust eval's
latency definition, the majority baseline."""

from __future__ import annotations

import csv
import sys

import numpy as np
import pytest

from intent_assist import reference as ref
from intent_assist.scoring import HEADER, Samples, bootstrap_ci95, latency_tally, read_samples, score

CLASSES = ["following", "aligning", "avoiding", "stopping"]


def synthetic_rows(rng, groups=4, trials=3, n=120):
    """Rows of a samples file: per trial following (fast along the
    reference), aligning (slow, wobbling) and stopping (at rest) in turn;
    the decision copies the label 3 samples late, with some errors."""
    rows = []
    for g in range(groups):
        for k in range(trials):
            rec = f"data/p{g}-t{k}.csv"
            labels = np.repeat(["following", "aligning", "stopping"], n // 3)
            for i, lab in enumerate(labels):
                a = rng.uniform(0, 2 * np.pi)
                if lab == "following":
                    v = (0.1 + 0.02 * g + 0.01 * rng.normal(), 0.005 * rng.normal())
                elif lab == "aligning":
                    v = (0.02 * np.cos(a), 0.02 * np.sin(a))
                else:
                    v = (0.001 * rng.normal(), 0.001 * rng.normal())
                late = labels[max(i - 3, 0)]
                dec = "" if i < 5 else ("unknown" if rng.random() < 0.02 else
                                        (late if rng.random() < 0.8 else "following"))
                rows.append([rec, f"p{g}", repr(i * 0.01), "1" if i == 0 else "0", repr(0.001 * i), "0.0",
                             repr(float(v[0])), repr(float(v[1])), "1.0", "0.0", repr(0.3 - 0.002 * i), str(lab),
                             str(dec)])
    return rows


@pytest.fixture(scope="module")
def samples():
    return Samples.from_rows(synthetic_rows(np.random.default_rng(7)))


def test_samples_file_reads_back(tmp_path, samples):
    rows = synthetic_rows(np.random.default_rng(7))
    path = tmp_path / "samples.csv"
    with path.open("w", newline="") as f:
        csv.writer(f).writerows([HEADER, *rows])
    back = read_samples(path)
    assert len(back) == len(samples) == len(rows)
    assert np.array_equal(back.vx_mps, samples.vx_mps) and np.array_equal(back.decision, samples.decision)
    assert back.segment_start.sum() == 12 and set(back.group) == {"p0", "p1", "p2", "p3"}
    (tmp_path / "bad.csv").write_text("a,b\n")
    with pytest.raises(ValueError, match="not a samples file"):
        read_samples(tmp_path / "bad.csv")


def test_components_follow_the_cores_sign_convention():
    s = Samples.from_rows([["r", "g", "0", "1", "", "", "0.3", "0.4", "0.0", "1.0", "", "", ""],
                           ["r", "g", "0.01", "0", "", "", "0.3", "0.4", "0.0", "0.0", "", "", ""]])
    vp, vo = ref.components(s)
    # reference +y: n = (-1, 0), so v_o = -v_x; no reference: v_p = 0, v_o = |v|
    assert vp.tolist() == [0.4, 0.0] and vo.tolist() == [-0.3, 0.5]


def test_features_are_causal_and_stay_in_their_segment(samples):
    x0 = ref.features(samples, goal=True)
    assert x0.shape == (len(samples), len(ref.FEATURES) + 1) and np.all(np.isfinite(x0))
    k = 200
    changed = samples.take(np.arange(len(samples)))
    changed.vx_mps[k] += 0.5
    changed.goal_distance_m[k] += 1.0
    x1 = ref.features(changed, goal=True)
    assert np.array_equal(x0[:k], x1[:k]), "a future sample changed an earlier feature"
    assert not np.array_equal(x0[k], x1[k])
    assert not np.array_equal(x0[k + 23], x1[k + 23]) and np.array_equal(x0[k + 24:], x1[k + 24:])
    # a segment start: nothing before it reaches it
    start = int(np.nonzero(samples.segment_start)[0][1])
    changed.vx_mps[start - 5:start] += 1.0
    x2 = ref.features(changed, goal=True)
    assert np.array_equal(x1[start:], x2[start:]) and not np.array_equal(x1[start - 1], x2[start - 1])


def test_feature_values_by_hand(samples):
    x = ref.features(samples)
    vp, vo = ref.components(samples)
    speed = np.hypot(samples.vx_mps, samples.vy_mps)
    i = 30  # a full window: samples 7..30
    col = dict(zip(ref.FEATURES, x[i]))
    assert col["mean_vp"] == pytest.approx(vp[7:31].mean(), abs=1e-15)
    assert col["std_vp"] == pytest.approx(vp[7:31].std(), abs=1e-9)
    assert col["mean_abs_vo"] == pytest.approx(np.abs(vo[7:31]).mean(), abs=1e-15)
    assert col["max_speed"] == speed[7:31].max() and col["speed"] == pytest.approx(speed[30], abs=1e-15)
    assert col["vo"] == vo[30]
    # the first sample of a recording sees itself only
    first = dict(zip(ref.FEATURES, x[0]))
    assert first["std_vp"] == 0 and first["mean_speed"] == pytest.approx(speed[0])


class Spy:
    """A classifier that remembers what it was trained on and answers the
    most frequent training label; every fitted copy is recorded."""

    fitted: list = []

    def fit(self, x, y):
        self.rows = {r.tobytes() for r in np.asarray(x)}
        labels, counts = np.unique(y, return_counts=True)
        self.answer = labels[np.argmax(counts)]
        self.n = len(y)
        Spy.fitted.append(self)
        return self

    def predict(self, x):
        self.seen = sum(r.tobytes() in self.rows for r in np.asarray(x))
        return np.full(len(x), self.answer)


def test_folds_are_the_groups_and_test_rows_are_never_trained_on(samples):
    Spy.fitted = []
    r = ref.cross_validate(samples, classifier=Spy(), resamples=50)
    groups = ["p0", "p1", "p2", "p3"]
    assert r["groups"] == groups and [f["group"] for f in r["folds"]] == groups
    labelled = np.isin(samples.label, CLASSES)
    for f, spy in zip(r["folds"], Spy.fitted):
        outside = int((labelled & (samples.group != f["group"])).sum())
        assert f["train_samples"] == spy.n == outside
        assert f["test_samples"] == int((samples.group == f["group"]).sum())
        assert spy.seen == 0, "a held-out row was in its fold's training set"
    assert r["reference"]["decided"] == r["reference"]["labelled"] == len(samples)


def test_reference_separates_the_classes_and_beats_the_baseline(samples):
    r = ref.cross_validate(samples, seed=0, resamples=200)
    acc = r["reference"]["accuracy"]["value"]
    assert acc > 0.9, r["reference"]["accuracy_by_class"]
    assert r["majority"]["accuracy"]["value"] == pytest.approx(1 / 3, abs=0.01)
    assert r["reference"]["latency_ms"]["detected"] >= 20
    assert r["classifier"].startswith("HistGradientBoostingClassifier(random_state=0")
    again = ref.cross_validate(samples, seed=0, resamples=200)
    assert again["reference"]["confusion"] == r["reference"]["confusion"]


def test_majority_is_the_training_folds_most_frequent_label(samples):
    s = samples.take(np.arange(len(samples)))
    # group p0 is all aligning: it is the majority wherever p0 is trained on, not where it is held out
    s.label[s.group == "p0"] = "aligning"
    r = ref.cross_validate(s, classifier=Spy(), resamples=20)
    major = {f["group"]: f["majority"] for f in r["folds"]}
    assert major == {"p0": "following", "p1": "aligning", "p2": "aligning", "p3": "aligning"}


def test_score_of_the_decision_column_by_hand(samples):
    r = score(samples, resamples=200)
    lab, dec = samples.label, samples.decision
    counted = np.isin(dec, CLASSES)
    assert r["decided"] == counted.sum() and r["labelled"] == len(samples)
    assert r["accuracy"]["value"] == pytest.approx(np.mean(lab[counted] == dec[counted]))
    for c in ("following", "aligning", "stopping"):
        m = counted & (lab == c)
        assert r["accuracy_by_class"][c]["value"] == pytest.approx(np.mean(dec[m] == c))
    assert r["accuracy_by_class"]["avoiding"]["value"] is None
    assert sum(map(sum, r["confusion"]["counts"])) + sum(r["confusion"]["undecided"]) == len(samples)
    for g, v in r["accuracy_by_group"].items():
        m = counted & (samples.group == g)
        assert v == pytest.approx(np.mean(lab[m] == dec[m]))


def test_bootstrap_interval_over_groups():
    hits, totals = np.array([20, 50, 80, 35]), np.array([100, 100, 100, 100])
    ci = bootstrap_ci95(hits, totals, seed=3, resamples=1000)
    value = hits.sum() / totals.sum()
    assert ci[0] < value < ci[1] and 0.2 <= ci[0] and ci[1] <= 0.8
    assert ci == bootstrap_ci95(hits, totals, seed=3, resamples=1000)
    assert bootstrap_ci95([3, 6], [10, 20], seed=0) == [0.3, 0.3]  # equal ratios: no spread
    assert bootstrap_ci95([], [], seed=0) is None


def test_the_interval_of_score_contains_its_value(samples):
    r = score(samples, resamples=500, seed=11)
    for w in [r["accuracy"], *(v for v in r["accuracy_by_class"].values() if v["value"] is not None)]:
        assert w["ci95"][0] <= w["value"] <= w["ci95"][1]
    values = [v for v in r["accuracy_by_group"].values()]
    assert min(values) <= r["accuracy"]["ci95"][0] and r["accuracy"]["ci95"][1] <= max(values)


def run_rows(labels, decisions, starts=()):
    return [["r", "g", repr(i * 0.01), "1" if i == 0 or i in starts else "0", "", "", "0", "0", "1", "0", "",
             lab, dec] for i, (lab, dec) in enumerate(zip(labels, decisions))]


def test_latency_by_hand():
    f, a, s = "following", "aligning", "stopping"
    labels = [f, f, f, a, a, a, a, s, s, f, f]
    decisions = ["", f, f, f, f, a, a, "", s, "unknown", a]
    r = score(Samples.from_rows(run_rows(labels, decisions)), resamples=10)["latency_ms"]
    # → aligning at 3, first aligning decision at 5: 20 ms; → stopping at 7, at 8: 10 ms;
    # → following at 9: never decided following before the end: missed
    assert (r["detected"], r["missed"]) == (2, 1)
    assert (r["median"], r["p90"], r["mean"]) == (10.0, 20.0, 15.0)
    assert r["median_by_class"] == {"following": None, "aligning": 20.0, "avoiding": None, "stopping": 10.0}
    assert latency_tally([0, 0, 1, 1], [0, 0, -1, 1], 0.01) == ([(1, 0.01)], 0)


def test_latency_runs_end_at_unlabelled_samples_and_segment_starts():
    f, a = "following", "aligning"
    labels, decisions = [f, f, a, a], [f, f, a, a]
    assert score(Samples.from_rows(run_rows(labels, decisions)), resamples=10)["latency_ms"]["detected"] == 1
    # a segment start at the change: no change is counted
    r = score(Samples.from_rows(run_rows(labels, decisions, starts=(2,))), resamples=10)["latency_ms"]
    assert (r["detected"], r["missed"]) == (0, 0)
    r = score(Samples.from_rows(run_rows([f, "", a, a], decisions)), resamples=10)["latency_ms"]
    assert (r["detected"], r["missed"]) == (0, 0)


def test_switches_count_changes_between_decided_samples():
    f, a = "following", "aligning"
    rows = run_rows([f] * 6, ["", f, "", a, "unknown", a]) + [
        ["r2", "g", "0", "1", "", "", "0", "0", "1", "0", "", f, f]]
    # r: f -> a -> unknown -> a = 3 changes; r2: 0
    assert score(Samples.from_rows(rows), resamples=10)["switches_per_recording"] == 1.5


def test_one_group_is_refused_and_goal_needs_distances(samples):
    with pytest.raises(ValueError, match="two groups"):
        ref.cross_validate(samples.take(samples.group == "p0"), classifier=Spy())
    s = samples.take(np.arange(len(samples)))
    s.goal_distance_m[:] = np.nan
    with pytest.raises(ValueError, match="no goal distance"):
        ref.cross_validate(s, goal=True, classifier=Spy())


def test_without_scikit_learn_the_default_classifier_says_what_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "sklearn.ensemble", None)
    with pytest.raises(ImportError, match="scikit-learn"):
        ref.default_classifier()


def test_command_line_prints_the_table_and_writes_json(tmp_path):
    path = tmp_path / "samples.csv"
    with path.open("w", newline="") as f:
        csv.writer(f).writerows([HEADER, *synthetic_rows(np.random.default_rng(1), groups=3, trials=2)])
    out = tmp_path / "ref.json"
    assert ref.main([str(path), "--goal", "--json", str(out)]) == 0
    import json

    r = json.loads(out.read_text())
    assert r["goal"] is True and r["features"][-1] == "goal_distance_m" and len(r["folds"]) == 3


def test_recordings_shorter_than_the_window():
    rows = [["r", "g", repr(i * 0.01), "1" if i == 0 else "0", "", "", "0.1", "0.0", "1", "0", "", "following", ""]
            for i in range(5)]
    x = ref.features(Samples.from_rows(rows))
    assert x.shape == (5, 10) and np.allclose(x[:, ref.FEATURES.index("mean_speed")], 0.1)
    assert ref.features(Samples.from_rows([])).shape == (0, 10)
