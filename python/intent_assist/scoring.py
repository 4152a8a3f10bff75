"""Scoring decisions on the samples file of ``intent eval --samples`` with
the Rust eval's definitions (``src/recordings/score.rs``,
``intent_sim::experiment::online``), so that the recogniser's own
``decision`` column and any other classifier's predictions are scored by
the same code.

- A sample **counts** when it has a label and a decision that is one of
  the classes (``unknown`` and empty are undecided, as in the Rust eval).
- **accuracy** = correct / counted samples, pooled; **per class** = the
  share of a class's counted samples decided as that class.
- **latency** (the eval's ``LatencyFeed`` over ``LatencyTally``): within
  each run of consecutive labelled samples of one recording and segment
  (an unlabelled sample or a segment start ends the run), every label
  change to class c at sample i is recognised at the first j ≥ i before
  the next change whose decision is c, latency (j − i)·dt; with none it is
  missed. Median and p90 are nearest-rank percentiles of the sorted
  latencies in ms, the mean their mean (0 when there is none).
- **switches per recording**: changes of decision between consecutive
  decided samples (``unknown`` counts as a decision; undecided samples
  are skipped) in each recording, the mean over recordings.
- **95 % intervals**: percentile bootstrap over *groups* (people),
  ``resamples`` draws of the groups with repetition, the pooled ratio of
  each draw, ends at ``values[int(q · m)]`` of the m sorted finite values
  (q = 0.025, 0.975) as the Rust ``bootstrap_ci95``; the per-class
  intervals use ``seed + 1 + class index``. (The Rust eval resamples
  recordings, 2000 draws: its intervals differ from these.)

numpy only.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__all__ = ["CLASSES", "Samples", "read_samples", "score", "latency_tally", "latency_summary",
           "bootstrap_ci95", "switches_per_recording"]

CLASSES: Tuple[str, ...] = ("following", "aligning", "avoiding", "stopping")
"""The model's classes, in the order of every per-class list."""

HEADER = ("recording,group,t_s,segment_start,x_m,y_m,vx_mps,vy_mps,ref_x,ref_y,"
          "goal_distance_m,label,decision").split(",")

StrArray = npt.NDArray[np.str_]
FloatArray = npt.NDArray[np.float64]


@dataclass
class Samples:
    """The rows of a samples file as arrays (units: s, m, m/s; empty
    numbers are NaN, empty labels and decisions ``""``)."""

    recording: StrArray
    group: StrArray
    t_s: FloatArray
    segment_start: npt.NDArray[np.bool_]
    x_m: FloatArray
    y_m: FloatArray
    vx_mps: FloatArray
    vy_mps: FloatArray
    ref_x: FloatArray
    ref_y: FloatArray
    goal_distance_m: FloatArray
    label: StrArray
    decision: StrArray

    def __len__(self) -> int:
        return len(self.t_s)

    def take(self, index: npt.ArrayLike) -> "Samples":
        """The rows at ``index`` (a mask or indices), in that order."""
        return Samples(**{k: v[index] for k, v in self.__dict__.items()})

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[str]]) -> "Samples":
        """From rows of text fields in the file's column order."""
        cols: List[Sequence[str]] = list(zip(*rows)) if rows else [()] * len(HEADER)
        num, text = _numbers, _texts
        return cls(text(cols[0]), text(cols[1]), num(cols[2]), np.array([v == "1" for v in cols[3]], bool),
                   num(cols[4]), num(cols[5]), num(cols[6]), num(cols[7]), num(cols[8]), num(cols[9]),
                   num(cols[10]), text(cols[11]), text(cols[12]))


def _numbers(fields: Sequence[str]) -> FloatArray:
    """Numbers of text fields, NaN for empty ones."""
    return np.array([float(v) if v else math.nan for v in fields], dtype=np.float64)


def _texts(fields: Sequence[str]) -> StrArray:
    """Text fields as an array."""
    return np.array(fields, dtype=str)


def read_samples(path: Union[str, Path]) -> Samples:
    """Reads a samples file of ``intent eval --samples`` (header row exactly
    as ``HEADER``)."""
    with Path(path).open(newline="") as f:
        reader = csv.reader(f)
        head = next(reader, None)
        if head != HEADER:
            raise ValueError(f"{path}: not a samples file (header {head})")
        return Samples.from_rows(list(reader))


def _class_index(names: StrArray, classes: Sequence[str]) -> npt.NDArray[np.int64]:
    """Class index of each name, −1 for anything else (empty, ``unknown``)."""
    lookup = {c: i for i, c in enumerate(classes)}
    return np.array([lookup.get(str(v), -1) for v in names], dtype=np.int64)


def bootstrap_ci95(hits: npt.ArrayLike, totals: npt.ArrayLike, *, seed: int,
                   resamples: int = 1000) -> Optional[List[float]]:
    """Percentile-bootstrap 95 % interval of Σ hits / Σ totals over units
    (groups) drawn with repetition (module docs); None without a unit or
    a finite draw."""
    h, t = np.asarray(hits, dtype=np.float64), np.asarray(totals, dtype=np.float64)
    if len(h) == 0:
        return None
    draws = np.random.default_rng(seed).integers(0, len(h), size=(resamples, len(h)))
    hs, ts = h[draws].sum(axis=1), t[draws].sum(axis=1)
    values = np.sort(hs[ts > 0] / ts[ts > 0])
    if len(values) == 0:
        return None
    return [float(values[min(int(q * len(values)), len(values) - 1)]) for q in (0.025, 0.975)]


def _runs(s: Samples, labelled: npt.NDArray[np.bool_]) -> List[Tuple[int, int]]:
    """[start, end) of each run of consecutive labelled samples of one
    recording and segment."""
    n = len(s)
    new_rec = np.r_[True, s.recording[1:] != s.recording[:-1]] if n else np.zeros(0, bool)
    breaks = ~labelled | s.segment_start | new_rec
    runs, i = [], 0
    while i < n:
        if not labelled[i]:
            i += 1
            continue
        j = i + 1
        while j < n and labelled[j] and not breaks[j]:
            j += 1
        runs.append((i, j))
        i = j
    return runs


def latency_tally(labels: Sequence[int], decisions: Sequence[int], dt_s: float) -> Tuple[List[Tuple[int, float]], int]:
    """``LatencyTally::add`` over one run: (new class, latency s) of each
    recognised label change, and the number missed (decision −1: none)."""
    found: List[Tuple[int, float]] = []
    missed, i, n = 0, 1, len(labels)
    while i < n:
        if labels[i] == labels[i - 1]:
            i += 1
            continue
        c, end = labels[i], i
        while end < n and labels[end] == c:
            end += 1
        hit = next((j for j in range(i, end) if decisions[j] == c), None)
        if hit is None:
            missed += 1
        else:
            found.append((c, (hit - i) * dt_s))
        i = end
    return found, missed


def _percentile(sorted_ms: List[float], q: float) -> float:
    """Nearest-rank percentile (0 for none)."""
    if not sorted_ms:
        return 0.0
    rank = math.ceil(q * len(sorted_ms))
    return sorted_ms[min(max(rank, 1), len(sorted_ms)) - 1]


def latency_summary(found: List[Tuple[int, float]], missed: int, classes: Sequence[str]) -> Dict[str, Any]:
    """The eval's ``latency_ms`` dict: median, p90, mean (ms), detected,
    missed and the median per class (null when a class has none)."""
    every = sorted(x * 1e3 for _, x in found)
    by_class: Dict[str, Optional[float]] = {}
    for k, name in enumerate(classes):
        v = sorted(x * 1e3 for c, x in found if c == k)
        by_class[name] = _percentile(v, 0.5) if v else None
    mean = 0.0
    for x in every:
        mean += x
    return {"median": _percentile(every, 0.5), "p90": _percentile(every, 0.9),
            "mean": mean / len(every) if every else 0.0, "detected": len(every), "missed": missed,
            "median_by_class": by_class}


def switches_per_recording(s: Samples, decisions: StrArray) -> Optional[float]:
    """Mean over recordings of the decision changes between consecutive
    decided samples (module docs); None without a recording."""
    counts: Dict[str, int] = {}
    last: Dict[str, str] = {}
    for rec, d in zip(s.recording.tolist(), np.asarray(decisions).tolist()):
        counts.setdefault(rec, 0)
        if d == "":
            continue
        if rec in last and last[rec] != d:
            counts[rec] += 1
        last[rec] = d
    return float(np.mean(list(counts.values()))) if counts else None


def _with_ci(h: FloatArray, t: FloatArray, seed: int, resamples: int) -> Dict[str, Any]:
    """``{value, ci95}`` of the pooled ratio over groups."""
    total = float(t.sum())
    return {"value": float(h.sum()) / total if total > 0 else None,
            "ci95": bootstrap_ci95(h, t, seed=seed, resamples=resamples)}


def score(s: Samples, decisions: Optional[npt.ArrayLike] = None, *, classes: Sequence[str] = CLASSES,
          seed: int = 0, resamples: int = 1000, rate_hz: float = 100.0) -> Dict[str, Any]:
    """Scores ``decisions`` (class names per sample; ``unknown`` or ``""``
    undecided; default the file's own ``decision`` column) against the
    samples' labels (module docs). Returns the keys of ``intent eval
    --json`` that apply (``recordings``, ``classes``, ``samples``,
    ``labelled``, ``decided``, ``accuracy``, ``accuracy_by_class``,
    ``confusion``, ``latency_ms``) plus ``switches_per_recording``,
    ``groups`` and ``accuracy_by_group`` (group: value or None)."""
    dec = np.asarray(s.decision if decisions is None else decisions).astype(str)
    if len(dec) != len(s):
        raise ValueError(f"{len(dec)} decisions for {len(s)} samples")
    lab, d = _class_index(s.label, classes), _class_index(dec, classes)
    k = len(classes)
    counted = (lab >= 0) & (d >= 0)
    confusion = np.zeros((k, k), dtype=np.int64)
    np.add.at(confusion, (lab[counted], d[counted]), 1)
    undecided = np.bincount(lab[(lab >= 0) & (d < 0)], minlength=k)
    groups = list(dict.fromkeys(s.group.tolist()))
    g_of = {g: i for i, g in enumerate(groups)}
    gi = np.array([g_of[g] for g in s.group.tolist()], dtype=np.int64)

    def per_group(mask: npt.NDArray[np.bool_]) -> FloatArray:
        return np.bincount(gi[mask], minlength=len(groups)).astype(np.float64)

    hits, tots = per_group(counted & (lab == d)), per_group(counted)
    by_class = {name: _with_ci(per_group(counted & (lab == c) & (d == c)), per_group(counted & (lab == c)),
                               seed + 1 + c, resamples) for c, name in enumerate(classes)}
    found: List[Tuple[int, float]] = []
    missed = 0
    for a, b in _runs(s, lab >= 0):
        f, m = latency_tally(lab[a:b].tolist(), d[a:b].tolist(), 1.0 / rate_hz)
        found += f
        missed += m
    return {
        "recordings": len(set(s.recording.tolist())), "classes": list(classes), "samples": len(s),
        "labelled": int((lab >= 0).sum()), "decided": int(counted.sum()),
        "accuracy": _with_ci(hits, tots, seed, resamples),
        "accuracy_by_class": by_class,
        "confusion": {"classes": list(classes), "counts": confusion.tolist(), "undecided": undecided.tolist()},
        "latency_ms": latency_summary(found, missed, classes),
        "switches_per_recording": switches_per_recording(s, dec),
        "groups": groups,
        "accuracy_by_group": {g: (float(hits[i] / tots[i]) if tots[i] > 0 else None) for i, g in enumerate(groups)},
    }
