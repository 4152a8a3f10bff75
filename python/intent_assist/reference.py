"""A reference classifier for the HMM recogniser: a general-purpose
classifier on plain causal window statistics of the same samples, scored
on the same labels and folds (the samples file of ``intent eval --cv
--samples FILE.csv``).

Per sample, from the last ``window_s`` (0.24 s: 24 samples at 100 Hz, the
deployed model's window) of its recording and segment (fewer at a
segment's start; never a later sample): the velocity split against the
reference the recogniser used, ``v_p = v·r`` and ``v_o = v·n`` with ``n``
= r turned +90° (``n = (−r_y, r_x)``, the core's ``decompose_planar``;
with a zero reference ``v_p = 0``, ``v_o = |v|``), and

    mean and std of v_p, mean and std of v_o, mean |v_o|,
    mean, max and current speed, current v_p and v_o   (m/s)
    [+ the current distance to the pending goal (m), ``goal=True``]

:func:`cross_validate` leaves one group out (the groups of the samples
file: the folds of the HMM's ``--cv``), fits on the other groups'
labelled samples (default ``HistGradientBoostingClassifier(random_state=
seed)``, otherwise defaults) and predicts every sample of the held-out
group; the majority baseline predicts the most frequent label of the
training folds. The recogniser's own ``decision`` column, the reference
and the baseline are all scored by :func:`intent_assist.scoring.score`.

scikit-learn is optional (the ``reference`` extra): it is imported only
when the default classifier is needed. Command line::

    python -m intent_assist.reference SAMPLES.csv [--goal] [--json OUT] [--seed N]
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import importlib
import json
import sys
from collections import Counter
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from .scoring import CLASSES, Samples, read_samples, score

__all__ = ["FEATURES", "GOAL_FEATURE", "components", "features", "cross_validate", "default_classifier",
           "main"]

FEATURES: Tuple[str, ...] = ("mean_vp", "std_vp", "mean_vo", "std_vo", "mean_abs_vo", "mean_speed",
                             "max_speed", "speed", "vp", "vo")
"""Feature names (m/s), the columns of :func:`features`."""
GOAL_FEATURE = "goal_distance_m"
"""The extra column with ``goal=True`` (m)."""
ZERO_LENGTH = 1e-9
"""A reference shorter than this has no direction (the core's ``ZERO_LENGTH``)."""

FloatArray = npt.NDArray[np.float64]


def components(s: Samples) -> Tuple[FloatArray, FloatArray]:
    """``(v_p, v_o)`` of every sample (m/s), against its unit reference."""
    vx, vy, rx, ry = s.vx_mps, s.vy_mps, s.ref_x, s.ref_y
    speed = np.sqrt(vx * vx + vy * vy)
    no_ref = ~(np.sqrt(rx * rx + ry * ry) > ZERO_LENGTH)
    vp = np.where(no_ref, 0.0, vx * rx + vy * ry)
    vo = np.where(no_ref, speed, vx * (-ry) + vy * rx)
    return vp, vo


def _stream_ids(s: Samples) -> npt.NDArray[np.int64]:
    """A number per (recording, segment) stretch of consecutive samples."""
    n = len(s)
    new = s.segment_start.copy()
    if n:
        new[0] = True
        new[1:] |= s.recording[1:] != s.recording[:-1]
    return np.cumsum(new).astype(np.int64)


def features(s: Samples, *, window_s: float = 0.24, rate_hz: float = 100.0, goal: bool = False) -> FloatArray:
    """The causal window features of every sample (module docs), ``(n, 10)``
    (``(n, 11)`` with ``goal``: NaN where the file has no distance), m/s
    and m. Sample i sees samples i−w+1 … i of its own recording and
    segment only, ``w = round(window_s · rate_hz)``."""
    w = max(1, int(round(window_s * rate_hz)))
    vp, vo = components(s)
    speed = np.sqrt(s.vx_mps ** 2 + s.vy_mps ** 2)
    ids, n = _stream_ids(s), len(s)
    acc = {k: np.zeros(n) for k in ("vp", "vp2", "vo", "vo2", "avo", "sp")}
    mx, count = np.full(n, -np.inf), np.zeros(n)
    for lag in range(min(w, n)):
        ok = np.zeros(n, dtype=bool)
        ok[lag:] = ids[lag:] == ids[:n - lag]
        src = np.arange(n) - lag
        src[~ok] = 0
        for key, arr in (("vp", vp), ("vp2", vp * vp), ("vo", vo), ("vo2", vo * vo), ("avo", np.abs(vo)),
                         ("sp", speed)):
            acc[key] += np.where(ok, arr[src], 0.0)
        mx = np.where(ok, np.maximum(mx, speed[src]), mx)
        count += ok
    mean = {k: v / count for k, v in acc.items()}
    cols = [mean["vp"], _std(mean["vp"], mean["vp2"]), mean["vo"], _std(mean["vo"], mean["vo2"]), mean["avo"],
            mean["sp"], mx, speed, vp, vo]
    if goal:
        cols.append(s.goal_distance_m)
    return np.stack(cols, axis=1)


def _std(mean: FloatArray, mean_sq: FloatArray) -> FloatArray:
    """Standard deviation from the mean and the mean square (clipped at 0)."""
    return np.sqrt(np.maximum(mean_sq - mean * mean, 0.0))


def default_classifier(seed: int = 0) -> Any:
    """``HistGradientBoostingClassifier(random_state=seed)`` (scikit-learn,
    imported here: the optional ``reference`` extra)."""
    try:
        ensemble = importlib.import_module("sklearn.ensemble")
    except ImportError as e:
        raise ImportError(
            "intent_assist.reference needs scikit-learn for its default classifier: "
            "pip install 'intent-assist[reference]' (or scikit-learn), or pass classifier=") from e
    return ensemble.HistGradientBoostingClassifier(random_state=seed)


def _fresh(classifier: Any) -> Any:
    """An unfitted copy of ``classifier`` (``sklearn.base.clone`` when it
    is a scikit-learn estimator, else a deep copy)."""
    try:
        return importlib.import_module("sklearn.base").clone(classifier)
    except (ImportError, TypeError):
        return copy.deepcopy(classifier)


def _majority(labels: Sequence[str], classes: Sequence[str]) -> str:
    """The most frequent label (ties: the first in ``classes`` order)."""
    counts = Counter(labels)
    order = list(classes) + sorted(set(counts) - set(classes))
    return max(order, key=lambda c: (counts.get(c, 0), -order.index(c)))


def _thread_limit(threads: Optional[int]) -> Any:
    """A context limiting OpenMP/BLAS pools to ``threads`` (threadpoolctl,
    which scikit-learn installs); a no-op for None or without it."""
    if threads is not None:
        try:
            return importlib.import_module("threadpoolctl").threadpool_limits(limits=threads)
        except ImportError:  # pragma: no cover - depends on the environment
            pass
    return contextlib.nullcontext()


def cross_validate(s: Samples, *, goal: bool = False, classifier: Any = None, seed: int = 0,
                   classes: Sequence[str] = CLASSES, resamples: int = 1000,
                   threads: Optional[int] = 1) -> Dict[str, Any]:
    """Leave-one-group-out over the samples file's groups (module docs).

    ``threads``: OpenMP threads of the classifier (default 1: the same
    result on any machine, and no oversubscription slowdown on a busy one;
    None leaves the library's default).

    Returns ``reference``, ``recogniser`` (the file's ``decision`` column)
    and ``majority``, each the dict of :func:`intent_assist.scoring.score`
    (keys as ``intent eval --json``, intervals by bootstrap over groups with
    ``seed``), ``folds`` [{group, train_samples, test_samples, majority,
    accuracy (reference)}], ``groups``, ``features``, ``goal`` and
    ``classifier`` (its repr)."""
    groups = list(dict.fromkeys(s.group.tolist()))
    if len(groups) < 2:
        raise ValueError(f"cross-validation needs at least two groups (got {groups})")
    if goal and np.all(np.isnan(s.goal_distance_m)):
        raise ValueError("goal=True but the samples file has no goal distance (no scene)")
    x = features(s, goal=goal)
    labelled = np.isin(s.label, list(classes))
    base = classifier if classifier is not None else default_classifier(seed)
    with _thread_limit(threads):
        ref, maj, folds = _fit_folds(s, x, labelled, base, groups, classes)
    kw: Dict[str, Any] = dict(classes=classes, seed=seed, resamples=resamples)
    return {
        "reference": score(s, ref.astype(str), **kw),
        "recogniser": score(s, None, **kw),
        "majority": score(s, maj.astype(str), **kw),
        "folds": folds,
        "groups": groups,
        "features": list(FEATURES) + ([GOAL_FEATURE] if goal else []),
        "goal": goal,
        "classifier": repr(base),
    }


def _fit_folds(s: Samples, x: FloatArray, labelled: npt.NDArray[np.bool_], base: Any, groups: Sequence[str],
               classes: Sequence[str]) -> Tuple[npt.NDArray[Any], npt.NDArray[Any], List[Dict[str, Any]]]:
    """Fits a fresh ``base`` per held-out group on the other groups'
    labelled samples; the reference's and the majority's prediction of
    every sample, and the folds' records."""
    ref = np.full(len(s), "", dtype=object)
    maj = np.full(len(s), "", dtype=object)
    folds: List[Dict[str, Any]] = []
    for g in groups:
        test = s.group == g
        train = labelled & ~test
        if not np.any(train):
            raise ValueError(f"no labelled sample outside group {g!r}")
        model = _fresh(base).fit(x[train], s.label[train])
        ref[test] = model.predict(x[test])
        maj[test] = _majority(s.label[train].tolist(), classes)
        held = test & labelled
        acc = float(np.mean(ref[held] == s.label[held])) if np.any(held) else None
        folds.append({"group": g, "train_samples": int(train.sum()), "test_samples": int(test.sum()),
                      "majority": str(maj[test][0]), "accuracy": acc})
    return ref, maj, folds


def _pct(w: Dict[str, Any]) -> str:
    """``value [lo, hi]`` in %."""
    if w["value"] is None:
        return "-"
    ci = w["ci95"]
    return f"{100 * w['value']:.1f} %" + (f" [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]" if ci else "")


def table(result: Dict[str, Any], classes: Sequence[str] = CLASSES) -> str:
    """A short text table of :func:`cross_validate`'s methods: accuracy and
    per-class accuracy with 95 % intervals, median latency, switches per
    recording."""
    shown = [c for c in classes if any(result[m]["accuracy_by_class"][c]["value"] is not None
                                       for m in ("reference", "recogniser", "majority"))]
    head = ["method", "accuracy [95 % CI]"] + shown + ["latency median ms", "switches/rec"]
    rows = [head]
    for m in ("recogniser", "reference", "majority"):
        r = result[m]
        rows.append([m, _pct(r["accuracy"])] + [_pct(r["accuracy_by_class"][c]) for c in shown]
                    + [f"{r['latency_ms']['median']:.0f}", f"{r['switches_per_recording']:.1f}"])
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in rows)


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m intent_assist.reference``: cross-validates the reference
    on a samples file and prints the table (``--json OUT`` writes the dict)."""
    p = argparse.ArgumentParser(prog="python -m intent_assist.reference", description=(__doc__ or "").split("\n\n")[0])
    p.add_argument("samples", help="the CSV of `intent eval --cv --samples`")
    p.add_argument("--goal", action="store_true", help="add the distance to the pending goal (needs a scene)")
    p.add_argument("--json", metavar="OUT", help="write the results as JSON")
    p.add_argument("--seed", type=int, default=0, help="classifier and bootstrap seed (default 0)")
    a = p.parse_args(argv)
    result = cross_validate(read_samples(a.samples), goal=a.goal, seed=a.seed)
    print(f"{len(result['groups'])} groups, features: {', '.join(result['features'])}")
    print(table(result))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(result, f, indent=2)
            f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
