"""Which button? Goal inference scored on the mousetrap people
(docs/goals.md).

Each trial of an imported mousetrap folder (:mod:`.mousetrap`) is one reach
from the start to one of two buttons; the click says which. The candidate
goals are always both buttons in the order (left, right), so nothing a
predictor sees depends on the outcome. Per sample, each predictor names
the most probable button from the positions and causal velocities
(backward differences of the 100 Hz positions) so far:

- ``inference``: :class:`intent_assist.GoalInference` with its defaults
  (the core's model);
- ``straight line``: the same model without lookahead (τ = 0): the
  maximum-entropy straight-line posterior, which depends on the current
  position alone;
- ``heading``: the cosine between the displacement over the last 100 ms
  and the direction to each button (a still cursor keeps its last one);
- ``side of start``: the button on the cursor's side of the start.

Scored: the share of trials whose prediction is right at fixed fractions
of each movement (onset, the cursor 10 px from its start, to the click,
the last sample), per condition (typical, atypical), with 95 % intervals
by a bootstrap over people; and the time from each trial's last crossing
of the vertical midline between the buttons (its last change of mind) to
the prediction becoming and staying right.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence

import numpy as np

from .._intent import GoalInference
from .mousetrap import PX_SIZE_M

__all__ = ["FRACTIONS", "PREDICTORS", "Trial", "read_trials", "score_goals", "format_goals", "changes_of_mind",
           "format_changes_of_mind"]

FRACTIONS = (0.25, 0.5, 0.75, 0.9)
"""Fractions of the movement (onset → click) at which predictions are scored."""
ONSET_M = 10 * PX_SIZE_M
"""Movement onset: the cursor this far from its start, m (10 px)."""
HEADING_WINDOW_S = 0.1
"""The heading predictor's displacement span, s."""


@dataclass
class Trial:
    """One reach: samples (s), positions (n, 2; m), both buttons (2, 2; m,
    left then right), the clicked one's index, the person and condition."""

    stem: str
    subject: int
    condition: str
    t: np.ndarray
    positions: np.ndarray
    goals: np.ndarray
    clicked: int

    @property
    def velocities(self) -> np.ndarray:
        """Backward differences, m/s (0 at the first sample)."""
        v = np.zeros_like(self.positions)
        dt = np.maximum(np.diff(self.t), 1e-6)[:, None]
        v[1:] = np.diff(self.positions, axis=0) / dt
        return v

    @property
    def onset(self) -> int:
        """Index of the first sample at least ``ONSET_M`` from the start
        (the last sample when the cursor never gets that far)."""
        far = np.hypot(*(self.positions - self.positions[0]).T) >= ONSET_M
        return int(np.argmax(far)) if far.any() else len(self.t) - 1


def read_trials(folder: Path) -> List[Trial]:
    """Every trial of an imported mousetrap folder."""
    trials = []
    with (Path(folder) / "trials.csv").open(newline="") as f:
        for row in csv.DictReader(f):
            data = np.loadtxt(Path(folder) / "recordings" / f"{row['stem']}.csv", delimiter=",", skiprows=1, ndmin=2)
            clicked = np.array([float(row["goal_x_m"]), float(row["goal_y_m"])])
            other = np.array([float(row["other_x_m"]), float(row["other_y_m"])])
            goals = np.stack(sorted([clicked, other], key=lambda g: g[0]))
            trials.append(Trial(row["stem"], int(row["subject"]), row["condition"].lower(), data[:, 0],
                                data[:, 1:3], goals, int(np.argmin(np.hypot(*(goals - clicked).T)))))
    return trials


def _inference(lookahead_s=None) -> Callable[[Trial], np.ndarray]:
    def predict(trial: Trial) -> np.ndarray:
        model = GoalInference(trial.goals, lookahead_s=lookahead_s)
        return np.argmax(model.run(trial.positions, trial.velocities), axis=1)
    return predict


def _heading(trial: Trial) -> np.ndarray:
    lag = max(1, int(round(HEADING_WINDOW_S / np.median(np.diff(trial.t))))) if len(trial.t) > 1 else 1
    p = trial.positions
    back = p[np.maximum(np.arange(len(p)) - lag, 0)]
    moved = p - back
    to_goal = trial.goals[None, :, :] - p[:, None, :]
    cos = np.einsum("nk,ngk->ng", moved, to_goal) / np.maximum(
        np.hypot(*moved.T)[:, None] * np.linalg.norm(to_goal, axis=2), 1e-12)
    predicted = np.argmax(cos, axis=1)
    # A still cursor has no heading: it keeps the last one it had.
    still = np.hypot(*moved.T) == 0
    for i in np.nonzero(still)[0]:
        if i > 0:
            predicted[i] = predicted[i - 1]
    return predicted


def _side(trial: Trial) -> np.ndarray:
    middle = trial.goals[:, 0].mean()
    right = int(np.argmax(trial.goals[:, 0]))
    on_right = (trial.positions[:, 0] - trial.positions[0, 0]) * (trial.goals[right, 0] - middle) > 0
    return np.where(on_right, right, 1 - right)


PREDICTORS: Dict[str, Callable[[Trial], np.ndarray]] = {
    "inference": _inference(),
    "straight line": _inference(lookahead_s=0.0),
    "heading": _heading,
    "side of start": _side,
}
"""Name → per-sample predicted button index of a trial."""


def last_midline_crossing(trial: Trial) -> int:
    """Index of the first sample of the cursor's last side of the midline
    between the buttons after onset, or -1 when it never crosses then."""
    side = np.sign(trial.positions[:, 0] - trial.goals[:, 0].mean())
    for i in range(1, len(side)):
        if side[i] == 0:
            side[i] = side[i - 1]
    changes = np.nonzero(side[1:] != side[:-1])[0] + 1
    changes = changes[changes > trial.onset]
    return int(changes[-1]) if len(changes) else -1


def time_to_stay_right_s(trial: Trial, predicted: np.ndarray, start: int) -> float:
    """From sample ``start`` to the first sample after which every
    prediction is right, s (0 when right from ``start`` on)."""
    wrong = np.nonzero(predicted[start:] != trial.clicked)[0]
    if not len(wrong):
        return 0.0
    settle = start + wrong[-1] + 1
    end = min(settle, len(trial.t) - 1)
    return float(trial.t[end] - trial.t[start])


def _bootstrap(per_person: Dict[int, List[float]], rng: np.random.Generator, resamples: int) -> Dict[str, Any]:
    """Pooled mean and its 95 % interval, resampling people."""
    people = sorted(per_person)
    pooled = [v for p in people for v in per_person[p]]
    means = []
    for _ in range(resamples):
        drawn = rng.choice(len(people), len(people))
        values = [v for i in drawn for v in per_person[people[i]]]
        means.append(np.mean(values))
    return {"value": float(np.mean(pooled)), "ci95": [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]}


def _score_predictor(trials: Sequence[Trial], predict, rng, resamples) -> Dict[str, Any]:
    out: Dict[str, Any] = {}
    for condition in sorted({t.condition for t in trials}):
        hits: Dict[float, Dict[int, List[float]]] = {f: {} for f in FRACTIONS}
        settle: List[float] = []
        for trial in (t for t in trials if t.condition == condition):
            predicted = predict(trial)
            onset, end = trial.onset, len(trial.t) - 1
            for f in FRACTIONS:
                i = int(round(onset + f * (end - onset)))
                hits[f].setdefault(trial.subject, []).append(float(predicted[i] == trial.clicked))
            crossing = last_midline_crossing(trial)
            if crossing >= 0:
                settle.append(time_to_stay_right_s(trial, predicted, crossing))
        out[condition] = {
            "trials": sum(len(v) for v in hits[FRACTIONS[0]].values()),
            "accuracy_at_fraction": {str(f): _bootstrap(hits[f], rng, resamples) for f in FRACTIONS},
            "time_to_stay_right_ms": {
                "trials": len(settle),
                "median": float(np.median(settle) * 1000) if settle else None,
                "p90": float(np.percentile(settle, 90) * 1000) if settle else None,
            },
        }
    return out


def score_goals(trials: Sequence[Trial], *, seed: int = 0, resamples: int = 1000) -> Dict[str, Any]:
    """Every predictor's scores (module docs), keyed by predictor, then
    condition; the same bootstrap draws for every predictor."""
    return {name: _score_predictor(trials, predict, np.random.default_rng(seed), resamples)
            for name, predict in PREDICTORS.items()}


def format_goals(scores: Dict[str, Any]) -> str:
    """The scores as a text table: % right at each fraction [95 % interval],
    and the median / p90 time from the last midline crossing to staying right."""
    lines = []
    for condition in next(iter(scores.values())):
        lines.append(f"{condition} trials: % right at {' / '.join(f'{int(f * 100)}' for f in FRACTIONS)} % of the "
                     f"movement; ms from the last midline crossing to staying right (median, p90)")
        for name, by_condition in scores.items():
            s = by_condition[condition]
            cells = []
            for f in FRACTIONS:
                a = s["accuracy_at_fraction"][str(f)]
                cells.append(f"{100 * a['value']:5.1f} [{100 * a['ci95'][0]:.1f}, {100 * a['ci95'][1]:.1f}]")
            settle = s["time_to_stay_right_ms"]
            timing = "-" if settle["median"] is None else f"{settle['median']:.0f}, {settle['p90']:.0f}"
            lines.append(f"  {name:14s} {'  '.join(cells)}   {timing} ({settle['trials']} crossings)")
    return "\n".join(lines)


COMMITTED_SHARE = 0.25
"""A change of mind: the cursor got this share of the way from the midline
to the button not clicked (a quarter of the lateral distance, 45 mm on
the mousetrap screen) before it reached the clicked one."""
DECILES = tuple(range(0, 101, 10))
"""The percentiles of the turning point reported (0, 10, …, 100)."""


def _turn_fraction(trial: Trial) -> Optional[float]:
    """For a change of mind (:data:`COMMITTED_SHARE`), the fraction of the
    movement (onset → click) at the cursor's farthest point on the wrong
    side, where its lateral velocity turns toward the clicked button;
    ``None`` for a trial without one."""
    middle = trial.goals[:, 0].mean()
    half = abs(trial.goals[1, 0] - trial.goals[0, 0]) / 2
    toward_final = np.sign(trial.goals[trial.clicked, 0] - middle)
    wrong_side = (middle - trial.positions[:, 0]) * toward_final
    onset, end = trial.onset, len(trial.t) - 1
    if end <= onset or wrong_side[onset:].max() < COMMITTED_SHARE * half:
        return None
    turn = onset + int(np.argmax(wrong_side[onset:]))
    return float((trial.t[turn] - trial.t[onset]) / (trial.t[end] - trial.t[onset]))


def changes_of_mind(trials: Sequence[Trial]) -> Dict[str, Any]:
    """How often people head for the other button first, and when they
    turn (:func:`_turn_fraction`), per condition and pooled: the rate and
    the deciles of the turning point as a fraction of the movement. The
    simulator's operator changes its mind at the pooled figures of the
    tuning people (``intent_sim::choice``)."""
    out: Dict[str, Any] = {}
    groups = {c: [t for t in trials if t.condition == c] for c in sorted({t.condition for t in trials})}
    groups["all"] = list(trials)
    for name, group in groups.items():
        turns = [f for f in map(_turn_fraction, group) if f is not None]
        out[name] = {
            "trials": len(group),
            "rate": len(turns) / len(group) if group else None,
            "turn_fraction_deciles": [float(np.percentile(turns, q)) for q in DECILES] if turns else None,
        }
    return out


def format_changes_of_mind(rates: Dict[str, Any]) -> str:
    """The change-of-mind figures as text."""
    lines = [f"changes of mind (the cursor {int(COMMITTED_SHARE * 100)} % of the way to the other button first); "
             "turning point as a fraction of the movement, deciles"]
    for name, r in rates.items():
        deciles = "-" if r["turn_fraction_deciles"] is None else " ".join(f"{d:.2f}" for d in r["turn_fraction_deciles"])
        lines.append(f"  {name:9s} {100 * r['rate']:5.1f} % of {r['trials']} trials   {deciles}")
    return "\n".join(lines)
