"""The unknown decision where people read it: the Recognizer names it
"unknown" and reports the rule's statistic; mcap.replay counts it apart
from the classes and from undecided, and returns the statistic per
sample with the threshold."""

from __future__ import annotations

import json

import numpy as np
import pytest

import intent_assist as ia
from intent_assist import mcap

# High enough that some windows of a paper trial fall below it, low enough
# that most do not (posterior margin, a share 0 to 1).
THRESHOLD = 0.9
DT_S = 0.01  # the model's 100 Hz samples


def with_rule(rule):
    data = json.loads(ia.IntentModel.builtin().to_json())
    if rule is None:
        data["recognizer"].pop("unknown", None)
    else:
        data["recognizer"]["unknown"] = rule
    return ia.IntentModel(json.dumps(data))


@pytest.fixture(scope="module")
def models():
    rule = with_rule({"statistic": "posterior_margin", "threshold": THRESHOLD})
    return rule, with_rule(None)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "trial.mcap"
    result = ia.run_trial(ia.default_scene(), 0, "off", seed=2, record=str(path))
    return path, result


def margin(posteriors):
    top = np.sort(posteriors, axis=-1)
    return top[..., -1] - top[..., -2]


def test_recognizer_names_unknown_and_reports_the_statistic(models, recorded):
    rule_model, plain_model = models
    _, r = recorded
    rec = ia.Recognizer(rule_model)
    assert rec.unknown_rule == {"statistic": "posterior_margin", "threshold": THRESHOLD, "unit": "share 0 to 1"}
    assert rule_model.unknown_rule == rec.unknown_rule
    assert np.isnan(rec.unknown_statistic)
    unknown = len(rec.classes)
    seen_unknown = seen_known = False
    for v, d in zip(r["velocity"], r["reference"]):
        name, posterior = rec.push(v, d)
        if rec.posteriors_.any():
            assert rec.unknown_statistic == pytest.approx(margin(rec.posteriors_), abs=1e-15)
        if rec.is_unknown:
            assert name == rec.decision == "unknown" and posterior == 0.0
            seen_unknown = True
        elif name is not None:
            assert name in rec.classes
            seen_known = True
    assert seen_unknown and seen_known
    decisions, _ = ia.Recognizer(rule_model).push_many(r["velocity"], r["reference"])
    assert (decisions == unknown).any() and (decisions < unknown).any()

    plain = ia.Recognizer(plain_model)
    assert plain.unknown_rule is None and plain_model.unknown_rule is None
    decisions, _ = plain.push_many(r["velocity"], r["reference"])
    assert not (decisions == unknown).any() and not plain.is_unknown
    assert np.isnan(plain.unknown_statistic)


def test_replay_counts_unknown_apart_and_returns_the_statistic(models, recorded):
    rule_model, plain_model = models
    path, _ = recorded
    out = mcap.replay(str(path), model=rule_model)
    n, unknown = out["samples"], len(out["classes"])
    assert out["unknown_rule"]["statistic"] == "posterior_margin"
    assert out["unknown_threshold"] == THRESHOLD
    stat = out["unknown_statistic"]
    assert stat.shape == (n,)
    scored = out["posteriors"].any(axis=1)
    assert np.isnan(stat[~scored]).all()
    np.testing.assert_allclose(stat[scored], margin(out["posteriors"][scored]), atol=1e-15)
    is_unknown = out["decision"] == unknown
    assert 0 < is_unknown.sum() < n / 2
    per_class = out["time_per_class_s"]
    assert per_class["unknown"] == pytest.approx(is_unknown.sum() * DT_S, abs=1e-9)
    assert per_class["undecided"] == pytest.approx((out["decision"] == -1).sum() * DT_S, abs=1e-9)
    assert sum(per_class.values()) == pytest.approx(out["duration_s"], rel=1e-9)
    # An unknown decision on a labelled sample is wrong.
    labelled = out["label"] >= 0
    counts = np.array(out["confusion"]["counts"])
    assert out["confusion"]["unknown"] == [
        int((is_unknown & (out["label"] == c)).sum()) for c in range(unknown)
    ]
    decided = counts.sum() + sum(out["confusion"]["unknown"])
    assert decided == int((labelled & (out["decision"] >= 0)).sum())
    assert out["accuracy"] == pytest.approx(np.trace(counts) / decided, rel=1e-12)

    plain = mcap.replay(str(path), model=plain_model)
    assert plain["unknown_rule"] is None and plain["unknown_threshold"] is None
    assert np.isnan(plain["unknown_statistic"]).all()
    assert plain["time_per_class_s"]["unknown"] == 0.0
    assert plain["confusion"]["unknown"] == [0] * unknown
    assert not (plain["decision"] == unknown).any()


def test_plot_replay_timeline_draws_bands_strip_and_threshold(models, recorded):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from intent_assist import plotting

    rule_model, plain_model = models
    path, _ = recorded
    out = mcap.replay(str(path), model=rule_model)
    top, bottom = plotting.plot_replay_timeline(out)
    labels = [t.get_text() for t in top.get_legend().get_texts()]
    assert labels[:4] == [f"posterior {c}" for c in out["classes"]]
    assert "decision unknown" in labels
    lower = [t.get_text() for t in bottom.get_legend().get_texts()]
    assert lower == ["unknown statistic: posterior_margin", f"threshold {THRESHOLD:.4g} (below: unknown)"]
    assert bottom.lines[-1].get_ydata()[0] == THRESHOLD
    plt.close("all")
    _, axes = plt.subplots(2, 1)
    plain = mcap.replay(str(path), model=plain_model)
    assert plotting.plot_replay_timeline(plain, axes=axes) is axes
    assert axes[1].get_legend() is None and not axes[1].lines
    plt.close("all")


def goal_progress(velocity, reference, hop=8, tau_s=1.5, slack_m=0.005):
    """The documented formula (intent_core::progress) in numpy: the
    components against the reference (the last non-zero one held), block
    means over one hop, two exponential moving averages, the ratio; the
    value after each sample."""
    ref = np.array(reference, dtype=float)
    norm = np.linalg.norm(ref, axis=1)
    held = np.zeros_like(ref)
    last = np.zeros(2)
    for i, (r, n) in enumerate(zip(ref, norm)):
        if n > 0:
            last = r / n
        held[i] = last
    v = np.asarray(velocity, dtype=float)
    par = np.sum(v * held, axis=1)
    orth = held[:, 0] * v[:, 1] - held[:, 1] * v[:, 0]
    # No direction yet: everything is across it.
    none = ~held.any(axis=1)
    orth[none] = np.linalg.norm(v[none], axis=1)
    keep = np.exp(-(hop * DT_S) / tau_s)
    toward = path = 0.0
    value, out = 1.0, np.empty(len(v))
    for i in range(len(v)):
        if i % hop == hop - 1:
            p, o = par[i - hop + 1 : i + 1].mean(), orth[i - hop + 1 : i + 1].mean()
            toward = keep * toward + (1 - keep) * p
            path = keep * path + (1 - keep) * np.hypot(p, o)
            value = (tau_s * toward + slack_m) / (tau_s * path + slack_m)
        out[i] = value
    return out


def test_goal_progress_is_the_documented_formula(recorded):
    _, r = recorded
    model = with_rule({"statistic": "goal_progress", "threshold": 0.3})
    rec = ia.Recognizer(model)
    assert rec.unknown_rule == {"statistic": "goal_progress", "threshold": 0.3, "unit": "share -1 to 1"}
    want = goal_progress(r["velocity"], r["reference"])
    got = []
    for v, d in zip(r["velocity"], r["reference"]):
        rec.push(v, d)
        got.append(rec.unknown_statistic)
    got = np.array(got)
    scored = ~np.isnan(got)
    assert scored.sum() > 100
    # The statistic is read at each scoring: it is the formula's value there.
    np.testing.assert_allclose(got[scored], want[scored], rtol=0, atol=1e-9)
    assert ((got[scored] >= -1) & (got[scored] <= 1)).all()
