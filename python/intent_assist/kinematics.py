"""Kinematic statistics of one reach, computed one way for people and for
the synthetic operator (docs/operator-vs-human.md).

A reach is a time series of planar positions (m, at a fixed rate, 100 Hz
for both the recordings and the simulator's samples) from its start to
its end (a click, or a target's acquisition), with the target it went to
and, where there was one, the competing goal it did not take. Velocity is
taken from the positions (central differences), for people and operator
alike: that is what a device reports.

Definitions (the doc comments of :class:`ReachStatistics` give units):

- the **speed** is smoothed by a centred moving average of
  :data:`SMOOTHING_SAMPLES` samples; **onset** and **offset** are the first
  and last samples whose smoothed speed exceeds :data:`ONSET_SHARE` of its
  peak;
- **time to peak**: (peak time − onset) / (offset − onset), 0.5 for a
  symmetric profile;
- **skew** of the speed profile: the third standardised moment of time
  weighted by the smoothed speed between onset and offset (0 for a
  symmetric profile, > 0 when the peak comes early);
- **corrective sub-movements**: the speed peaks after the primary one; a
  local maximum of the smoothed speed counts when it exceeds
  :data:`ONSET_SHARE` of the peak and the speed fell below
  :data:`DIP_SHARE` of the smaller of it and the previous counted maximum in
  between;
- **v_o / v_p**: the velocity against the direction from the hand to the
  target (paper eq. 8–10, :func:`intent_assist.velocity_components`); RMS
  v_o over RMS v_p in the fast phase (smoothed speed above half the peak),
  and mean |v_o| over mean |v_p| from onset to offset;
- **rest before onset**: its duration, and the RMS speed over it up to
  :data:`REST_GUARD_S` before onset (the jitter of a hand at rest; the last
  tenth of a second is the movement's own start: a minimum-jerk reach of
  1 s takes 87 ms to reach a tenth of its peak speed);
- **deviation toward the competing goal**: the largest distance of the
  path from the straight line start → end, signed positive on the
  competing goal's side, over that line's length (the maximum absolute
  deviation of mouse-tracking, normalised); without a competitor, unsigned;
- **spectrum**: the mean over frames of the recogniser's PSD
  (:func:`intent_assist.psd_frames`, 16-sample frames, hop 8) of v_p and
  of v_o between onset and offset, m²/s² per bin.
"""

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import numpy.typing as npt

from ._intent import psd_frames, velocity_components

__all__ = ["DIP_SHARE", "FIELDS", "ONSET_SHARE", "REST_GUARD_S", "SHAPE_FIELDS", "SMOOTHING_SAMPLES", "ReachStatistics",
           "FEATURE_SETS", "compare", "endpoint_spread", "gofitts_reaches", "mousetrap_reaches", "operator_reaches", "reach_features", "reach_statistics",
           "trial_reach",
           "summarise", "two_sample_auc"]

SMOOTHING_SAMPLES = 5
"""Centred moving average of the speed, samples (50 ms at 100 Hz): a mouse
moves in whole pixels, which at 100 Hz quantises speed in steps of about
25 mm/s."""

ONSET_SHARE = 0.10
"""Onset and offset: the smoothed speed above this share of its peak."""

DIP_SHARE = 0.70
"""A further speed peak is a correction when the speed fell below this share
of the smaller of it and the previous counted peak in between."""

REST_GUARD_S = 0.1
"""The end of the rest left out of its jitter, s."""

PSD_FRAME = (16, 8)
"""The recogniser's framing (k, hop) for the spectrum."""


@dataclass(frozen=True)
class ReachStatistics:
    """The statistics of one reach (module docs)."""

    distance_m: float
    """Straight-line distance from the start to the target, m."""
    peak_speed_mps: float
    """Peak of the smoothed speed, m/s."""
    movement_time_s: float
    """Offset − onset, s."""
    time_to_peak: float
    """(Peak − onset) / (offset − onset), 0 to 1."""
    skew: float
    """Third standardised moment of the speed profile over time (no unit)."""
    corrections: int
    """Corrective sub-movements after the primary one."""
    vo_vp_fast: float
    """RMS v_o / RMS v_p where the smoothed speed is above half its peak."""
    vo_vp_whole: float
    """Mean |v_o| / mean |v_p| from onset to offset."""
    rest_before_onset_s: float
    """Time from the first sample to onset, s."""
    rest_jitter_mps: float
    """RMS speed from the first sample to :data:`REST_GUARD_S` before
    onset, m/s (NaN when the rest is shorter)."""
    deviation: float
    """Largest deviation from the straight start → end line over its
    length; signed toward the competing goal when there is one."""
    endpoint_m: np.ndarray
    """The last position, m, shape (2,)."""
    spectrum_parallel: np.ndarray
    """Mean PSD of v_p from onset to offset, m²/s² per bin, shape (k/2 + 1,);
    NaN when the movement is shorter than one frame."""
    spectrum_orthogonal: np.ndarray
    """The same of v_o."""


def _smoothed(x: np.ndarray, n: int = SMOOTHING_SAMPLES) -> np.ndarray:
    """Centred moving average of ``n`` samples, shorter at the ends."""
    kernel = np.ones(n)
    total = np.convolve(x, kernel, mode="same")
    count = np.convolve(np.ones_like(x), kernel, mode="same")
    return total / count


def _corrections(speed: np.ndarray, peak_index: int, floor: float) -> int:
    """Speed maxima after the primary one that count as corrections."""
    count, last_peak, low = 0, speed[peak_index], speed[peak_index]
    for i in range(peak_index + 1, len(speed) - 1):
        low = min(low, speed[i])
        if not (speed[i] >= speed[i - 1] and speed[i] > speed[i + 1] and speed[i] > floor):
            continue
        if low < DIP_SHARE * min(speed[i], last_peak):
            count, last_peak, low = count + 1, speed[i], speed[i]
    return count


def _skew(t: np.ndarray, weight: np.ndarray) -> float:
    w = weight / weight.sum()
    mean = float(np.sum(w * t))
    var = float(np.sum(w * (t - mean) ** 2))
    return float(np.sum(w * (t - mean) ** 3) / var ** 1.5) if var > 0 else 0.0


def _deviation(positions: np.ndarray, competitor: Optional[np.ndarray]) -> float:
    start, end = positions[0], positions[-1]
    axis = end - start
    length = float(np.hypot(*axis))
    if length == 0.0:
        return 0.0
    normal = np.array([-axis[1], axis[0]]) / length
    offsets = (positions - start) @ normal
    if competitor is None:
        return float(np.max(np.abs(offsets)) / length)
    side = np.sign((np.asarray(competitor, float) - start) @ normal) or 1.0
    signed = side * offsets
    return float(signed[np.argmax(np.abs(signed))] / length)


def _jitter(t: np.ndarray, velocity: np.ndarray, onset: int) -> float:
    rest = t < t[onset] - REST_GUARD_S - 1e-9
    if not rest.any():
        return float("nan")
    return float(np.sqrt(np.mean(np.sum(velocity[rest] ** 2, axis=1))))


def _spectrum(x: np.ndarray) -> np.ndarray:
    k, hop = PSD_FRAME
    frames = psd_frames(np.ascontiguousarray(x, dtype=np.float64), k=k, hop=hop)
    if len(frames) == 0:
        return np.full(k // 2 + 1, np.nan)
    return frames.astype(np.float64).mean(axis=0)


def reach_statistics(t: npt.ArrayLike, positions: npt.ArrayLike, target: npt.ArrayLike,
                     competitor: Optional[npt.ArrayLike] = None) -> ReachStatistics:
    """The statistics of one reach (module docs): times ``t`` (s, evenly
    spaced), ``positions`` (m, shape (n, 2), n ≥ 3), the ``target`` centre (m)
    and the competing goal's centre (m) if there was one. Raises
    ``ValueError`` for fewer than 3 samples, uneven times or a reach that
    never moves."""
    time = np.asarray(t, dtype=np.float64)
    p = np.asarray(positions, dtype=np.float64)
    goal = np.asarray(target, dtype=np.float64)
    if len(time) < 3 or p.shape != (len(time), 2):
        raise ValueError(f"a reach needs n >= 3 times and positions of shape (n, 2), got {len(time)} and {p.shape}")
    dt = np.diff(time)
    if not np.allclose(dt, dt[0], rtol=1e-6, atol=1e-9) or dt[0] <= 0:
        raise ValueError("a reach needs evenly spaced, increasing times")
    velocity = np.gradient(p, dt[0], axis=0)
    speed = _smoothed(np.hypot(velocity[:, 0], velocity[:, 1]))
    peak_index = int(np.argmax(speed))
    peak = float(speed[peak_index])
    if peak <= 0.0:
        raise ValueError("the reach never moves")
    moving = np.flatnonzero(speed > ONSET_SHARE * peak)
    on, off = int(moving[0]), int(moving[-1])
    components = velocity_components(velocity, goal - p)
    vp, vo = components[:, 0], components[:, 1]
    span = slice(on, off + 1)
    fast = speed > 0.5 * peak
    rms = lambda x: float(np.sqrt(np.mean(x ** 2)))  # noqa: E731
    mean_vp = float(np.mean(np.abs(vp[span])))
    return ReachStatistics(
        distance_m=float(np.hypot(*(goal - p[0]))),
        peak_speed_mps=peak,
        movement_time_s=float(time[off] - time[on]),
        time_to_peak=float((time[peak_index] - time[on]) / (time[off] - time[on])) if off > on else 0.5,
        skew=_skew(time[span], speed[span]),
        corrections=_corrections(speed, peak_index, ONSET_SHARE * peak),
        vo_vp_fast=rms(vo[fast]) / rms(vp[fast]) if rms(vp[fast]) > 0 else float("inf"),
        vo_vp_whole=float(np.mean(np.abs(vo[span]))) / mean_vp if mean_vp > 0 else float("inf"),
        rest_before_onset_s=float(time[on] - time[0]),
        rest_jitter_mps=_jitter(time, velocity, on),
        deviation=_deviation(p, None if competitor is None else np.asarray(competitor, float)),
        endpoint_m=p[-1].copy(),
        spectrum_parallel=_spectrum(vp[span]),
        spectrum_orthogonal=_spectrum(vo[span]),
    )


def endpoint_spread(reaches: Sequence[ReachStatistics], starts: npt.ArrayLike, targets: npt.ArrayLike,
                    width_m: float) -> float:
    """The standard deviation of the end positions along each reach's
    start → target axis (m, sample SD), over the target width ``width_m``
    (m): 0.242 is the spread at which Fitts' effective width 4.133·SD equals
    the width."""
    along = []
    for r, a, b in zip(reaches, np.asarray(starts, float).reshape(-1, 2), np.asarray(targets, float).reshape(-1, 2)):
        axis = (b - a) / np.hypot(*(b - a))
        along.append(float((r.endpoint_m - b) @ axis))
    if len(along) < 2:
        raise ValueError("an endpoint spread needs at least two reaches")
    return float(np.std(along, ddof=1) / width_m)


FIELDS = ("peak_speed_mps", "movement_time_s", "time_to_peak", "skew", "corrections", "vo_vp_fast",
          "vo_vp_whole", "rest_before_onset_s", "rest_jitter_mps", "deviation")
"""The per-reach statistics summarised by :func:`summarise` (every scalar
field of :class:`ReachStatistics`)."""


def mousetrap_reaches(folder: "str | Path", subjects: Optional[Sequence[int]] = None) -> list:
    """The reaches of an imported mousetrap folder (``python -m
    intent_assist.people import mousetrap``): each trial's recording on the
    reader's 100 Hz grid from its first row to its click (the last row),
    to the clicked button, the other button the competitor. ``subjects``:
    those to keep (default all imported)."""
    import csv

    from .people.mousetrap import MAX_GAP_S as MOUSETRAP_MAX_GAP_S
    from .people.resample import resample

    folder = Path(folder)
    with open(folder / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    keep = None if subjects is None else set(subjects)
    out = []
    for r in rows:
        if keep is not None and int(r["subject"]) not in keep:
            continue
        data = np.loadtxt(folder / "recordings" / f"{r['stem']}.csv", delimiter=",", skiprows=1, ndmin=2)
        # On the reader's 100 Hz grid, as `intent eval` sees the recording.
        grid = resample(np.round(data[:, 0] * 1e9).astype(np.int64), data[:, 1:3], max_gap_s=MOUSETRAP_MAX_GAP_S)
        target = (float(r["goal_x_m"]), float(r["goal_y_m"]))
        other = (float(r["other_x_m"]), float(r["other_y_m"]))
        out.append(reach_statistics(grid.t_s, grid.position, target, other))
    return out


def gofitts_reaches(folder: "str | Path") -> tuple:
    """``(reaches, rows)``: the reaches of an imported GoFitts folder
    (``python -m intent_assist.people import gofitts``), each trial's
    recording on the reader's 100 Hz grid from its first row to its click
    (of a trial split by a gap, its longest segment), to its
    target (no competitor); ``rows`` are the trials' rows of
    ``trials.csv`` (amplitude ``a_px`` and width ``w_px`` of each)."""
    import csv

    from .people.gofitts import MAX_GAP_S as GOFITTS_MAX_GAP_S
    from .people.resample import resample

    folder = Path(folder)
    with open(folder / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        data = np.loadtxt(folder / "recordings" / f"{r['stem']}.csv", delimiter=",", skiprows=1, ndmin=2)
        grid = resample(np.round(data[:, 0] * 1e9).astype(np.int64), data[:, 1:3], max_gap_s=GOFITTS_MAX_GAP_S)
        # A trial split by a gap: its longest segment (the reach; the other
        # is a pause at one end).
        ids, counts = np.unique(grid.segment, return_counts=True)
        keep = grid.segment == ids[np.argmax(counts)]
        out.append(reach_statistics(grid.t_s[keep], grid.position[keep], (float(r["goal_x_m"]), float(r["goal_y_m"]))))
    return out, rows


def trial_reach(trial: dict, target: Sequence[float], competitor: Optional[Sequence[float]] = None) -> ReachStatistics:
    """The reach of a simulated trial (a :func:`intent_assist.run_trial`
    result): its 100 Hz positions from the start to the first goal's
    acquisition (the whole trial when it never acquires it), to
    ``target`` (m), ``competitor`` the goal not taken."""
    done = np.flatnonzero(trial["segment"] >= 1)
    end = int(done[0]) if len(done) else len(trial["time"])
    return reach_statistics(trial["time"][:end], trial["position"][:end], target, competitor)


def operator_reaches(offset_m: Sequence[float], radius_m: float, *, seeds: Sequence[int] = range(5),
                     mirrored: bool = True) -> list:
    """The synthetic operator's reaches in a two-button geometry: a target of
    ``radius_m`` at ``offset_m`` from the start (m) and its mirror image
    across the vertical axis as the competitor (and the other way round
    with ``mirrored``), every paper subject, one unassisted trial per seed
    (:func:`intent_assist.sim`'s ``run_trial``), each reach from the start
    to the target's acquisition (its 0.5 s dwell), positions at 100 Hz."""
    from ._intent import Scene, run_trial, subjects

    out = []
    sides = (1.0, -1.0) if mirrored else (1.0,)
    for side in sides:
        target = (side * float(offset_m[0]), float(offset_m[1]))
        competitor = (-target[0], target[1])
        scene = Scene.from_json(json.dumps({
            "units": "m", "origin": [0.0, 0.0], "home_radius": radius_m, "home_dwell": 0.5,
            "end_effector_radius": 0.005, "obstacles": [],
            "targets": [{"name": "button", "center": list(target), "radius": radius_m, "dwell": 0.5}]}))
        for subject in range(len(subjects())):
            for seed in seeds:
                r = run_trial(scene, subject, "off", int(seed), record_steps=False)
                out.append(trial_reach(r, target, competitor))
    return out


def summarise(reaches: Sequence[ReachStatistics]) -> dict:
    """Per statistic of :data:`FIELDS`: the median and the quartiles over
    ``reaches`` (NaNs left out), and the reaches counted."""
    out = {}
    for name in FIELDS:
        x = np.array([getattr(r, name) for r in reaches], dtype=np.float64)
        x = x[np.isfinite(x)]
        q = np.percentile(x, [25, 50, 75]) if len(x) else [np.nan] * 3
        out[name] = {"median": float(q[1]), "q25": float(q[0]), "q75": float(q[2]), "n": int(len(x))}
    return out


SHAPE_FIELDS = ("time_to_peak", "skew", "corrections", "vo_vp_fast", "vo_vp_whole", "deviation")
"""The dimensionless scalar statistics: a reach's shape whatever its speed
scale (a mouse's pointer acceleration, a stylus's inertia)."""


FEATURE_SETS = ("shape", "shape+spectrum", "all")
"""What :func:`reach_features` puts in a row: the :data:`SHAPE_FIELDS`
(dimensionless, time normalised per reach); those and each stream's
spectrum over its total (the spectrum's shape, in the recogniser's bins of
absolute frequency, so it keeps the movement's time scale); or every
statistic of :data:`FIELDS` and the spectra's shape."""


def reach_features(reaches: Sequence[ReachStatistics], features: str = "shape") -> np.ndarray:
    """One row per reach of the ``features`` set of :data:`FEATURE_SETS`. A
    non-finite value is NaN (the default classifier takes NaN)."""
    if features not in FEATURE_SETS:
        raise ValueError(f"features = {features!r} is none of {FEATURE_SETS}")
    names = SHAPE_FIELDS if features != "all" else FIELDS
    rows = []
    for r in reaches:
        row = [float(getattr(r, n)) for n in names]
        if features != "shape":
            for x in (r.spectrum_parallel, r.spectrum_orthogonal):
                total = float(np.sum(x))
                row.extend(x / total if np.isfinite(total) and total > 0 else np.full(len(x), np.nan))
        rows.append(row)
    out = np.asarray(rows, dtype=np.float64).reshape(len(rows), -1)
    out[~np.isfinite(out)] = np.nan
    return out


def two_sample_auc(people: Sequence[ReachStatistics], operator: Sequence[ReachStatistics], *,
                   features: str = "shape", folds: int = 5, seed: int = 0) -> float:
    """How well a default classifier tells the operator's reaches from the
    people's: ``HistGradientBoostingClassifier(random_state=seed)`` on
    :func:`reach_features`, ``folds``-fold stratified cross-validation
    (shuffled with ``seed``), ROC AUC of the held-out probabilities pooled
    over the folds. 0.5: indistinguishable; 1: always told apart."""
    import importlib

    from .reference import _thread_limit, default_classifier

    # Imported by name, as `reference` does: scikit-learn is the optional
    # `reference` extra and has no type stubs.
    roc_auc_score = importlib.import_module("sklearn.metrics").roc_auc_score
    StratifiedKFold = importlib.import_module("sklearn.model_selection").StratifiedKFold

    x = np.vstack([reach_features(people, features), reach_features(operator, features)])
    y = np.r_[np.zeros(len(people)), np.ones(len(operator))]
    score = np.zeros(len(y))
    split = StratifiedKFold(n_splits=folds, shuffle=True, random_state=seed)
    with _thread_limit(1):
        for train, test in split.split(x, y):
            model = default_classifier(seed).fit(x[train], y[train])
            score[test] = model.predict_proba(x[test])[:, 1]
    return float(roc_auc_score(y, score))


def compare(mousetrap_folder: "str | Path", subjects: Sequence[int], *, seeds: Sequence[int] = range(5)) -> dict:
    """The statistics of the people of an imported mousetrap folder
    (``subjects``) beside the operator's in the same geometry (the median
    over their trials of the start-to-button offset, the button's radius,
    mirrored for the other button): ``{"people": summarise(...), "operator": ...}``, and the
    two-sample AUC of :func:`two_sample_auc` for each of
    :data:`FEATURE_SETS` (``auc``)."""
    import csv

    folder = Path(mousetrap_folder)
    with open(folder / "trials.csv", newline="") as f:
        stems = [r["stem"] for r in csv.DictReader(f) if int(r["subject"]) in set(subjects)]
    scenes = [json.loads((folder / "scenes" / f"{stem}.json").read_text()) for stem in stems]
    d = np.array([np.subtract(sc["targets"][0]["center"], sc["origin"]) for sc in scenes])
    offset = (float(np.median(np.abs(d[:, 0]))), float(np.median(d[:, 1])))
    radius = float(scenes[0]["targets"][0]["radius"])
    people = mousetrap_reaches(folder, subjects)
    operator = operator_reaches(offset, radius, seeds=seeds)
    return {"subjects": list(subjects), "offset_m": list(offset), "people": summarise(people),
            "operator": summarise(operator),
            "auc": {f: two_sample_auc(people, operator, features=f) for f in FEATURE_SETS}}


def _main(argv: Optional[Sequence[str]] = None) -> None:
    import argparse

    from .people.bench import parse_subjects

    ap = argparse.ArgumentParser(prog="python -m intent_assist.kinematics", description=__doc__.splitlines()[0])
    ap.add_argument("mousetrap", help="an imported mousetrap folder (python -m intent_assist.people import mousetrap)")
    ap.add_argument("--subjects", default="1-30", help="people to summarise (default the tuning people 1-30)")
    ap.add_argument("--seeds", type=int, default=5, help="operator trials per subject and button (seeds 0..N-1)")
    ap.add_argument("--json", help="also write the figures here")
    a = ap.parse_args(argv)
    result = compare(a.mousetrap, parse_subjects(a.subjects), seeds=range(a.seeds))
    p, o = result["people"], result["operator"]
    print(f"{'statistic':<22} {'people: median [quartiles]':>34} {'operator: median [quartiles]':>34}")
    for name in FIELDS:
        cell = lambda s: f"{s['median']:9.4f} [{s['q25']:9.4f}, {s['q75']:9.4f}]"  # noqa: E731
        print(f"{name:<22} {cell(p[name]):>34} {cell(o[name]):>34}")
    print(f"reaches: people {p['peak_speed_mps']['n']}, operator {o['peak_speed_mps']['n']}")
    aucs = ", ".join(f"{v:.3f} on {k}" for k, v in result["auc"].items())
    print(f"telling the operator from the people (ROC AUC, 0.5 = indistinguishable): {aucs}")
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    _main()
