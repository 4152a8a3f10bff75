"""Importer of the mousetrap data set (Kieslich & Henninger 2017: 60 people,
19 two-choice mouse reaches each; ``shared/data/human/mousetrap/``, GPL-3)
into the files a lab would bring to ``intent train`` / ``intent eval``.

Per trial, stem ``s{subject:02d}-t{trial:02d}``:

- ``recordings/STEM.csv``: ``t,x,y``; ``t`` in s since the trial's first
  row (``(t_ms − first t_ms) / 1000``, exact decimals; the experiment
  clock of the first row is ``t0_ms`` in ``trials.csv``), ``x``, ``y`` in
  m: ``x = x_px · px``, ``y = −y_px · px`` (y up; the source's y grows
  downward), ``px`` = ``px_size_m`` (0.27 mm assumed: not recorded).
  Every source row is written except a repeated time stamp: when two rows
  of a trial share a time, the earlier row is dropped and the later
  position kept (as ``tests/gofitts.rs`` does; the Rust reader needs
  strictly increasing time). In the data 134 of 235 261 rows are such
  repeats, one in each of 134 trials: 133 are the trial's last row
  repeated (the click), 1 inside a trial; 124 repeat the position, 10 move
  it by 1 px. Each is counted (``trials.csv`` ``repeated_dropped``; the
  returned dict), so ``rows + repeated_dropped == samples``.
- ``scenes/STEM.json`` (units m): origin = the trial's first position; the
  clicked button as the one pending target, a disc of 120 px radius
  centred on (±665, −440) px (y down; so (±665, +440) px up), dwell
  ``BUTTON_DWELL_S`` (60 s: the button stays pending until the click);
  home zone 120 px, dwell 0; no obstacles. The scene format has no place
  for a goal that is not pending, so the other button is not in the
  scene: it is in ``trials.csv`` (``other_x_m``, ``other_y_m``).
- ``goal-scenes/STEM.json``: the same with both buttons as candidate
  goals (``"order": "any"``, left then right), each a disc of
  ``BUTTON_COVER_RADIUS_PX`` (195 px, covering the whole button, so the
  click is the last target entered), for goal inference: which
  button was clicked is not in it (``intent eval --scene
  goal-scenes/{stem}.json`` reports the ``goal`` metrics).
- ``labels/STEM.csv``: intervals ``start_s,end_s,label,goal`` (``goal``
  the clicked button, ``left button`` or ``right button``: the target of
  ``goal-scenes/`` the reach went to) by the fixed rule
  of :mod:`intent_assist.people.labels` on the Rust reader's 100 Hz grid
  (:mod:`intent_assist.people.resample`; gap limit ``MAX_GAP_S`` = 0.5 s,
  the GoFitts mouse's: the largest step between rows in the data is
  40 ms, so every trial is one segment): **stopping** while the speed
  stays below 0.01 m/s for at least 0.2 s; else **aligning** within the
  clicked button's radius (120 px) + 30 mm of its centre; else
  **following**. Boundaries lie half-way between grid samples, so
  ``intent eval --labels 'labels/{stem}.csv' --max-gap 0.5`` labels every
  grid sample exactly as computed here.
- ``trials.csv``: one row per trial (stem, subject, trial, condition,
  side, samples, rows written, repeats dropped, the true goal: side,
  ``goal_index`` 0 left / 1 right, both buttons' centres in m, label
  counts); ``SOURCES.md`` (the source's, with what the importer did) and
  ``LICENSE`` (GPL-3, the data's) copied beside.

Rule for real people: subjects 1–30 are for tuning, 31–60 for evaluation.
"""

from __future__ import annotations

import csv
from collections import Counter
from pathlib import Path
from typing import Any, Dict, Iterable, List, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import _files
from .labels import rule_labels
from .resample import intervals_text, resample

__all__ = ["import_mousetrap", "BUTTONS_PX", "BUTTON_RADIUS_PX", "TARGET_MARGIN_M", "MAX_GAP_S",
           "PX_SIZE_M", "read_source", "button_m", "stem"]

PX_SIZE_M = 0.27e-3
"""Metres per pixel assumed (a desktop monitor; the source does not record it)."""
BUTTONS_PX = {"left": (-665.0, -440.0), "right": (665.0, -440.0)}
"""Button centres, screen px, (0, 0) at the centre, y down (SOURCES.md)."""
BUTTON_RADIUS_PX = 120.0
"""Radius of the disc standing for a button (about 350 × 170 px), px."""
BUTTON_COVER_RADIUS_PX = 195.0
"""Radius of the disc that covers a whole button (half its 350 × 170 px
diagonal), px: every click lies in it, so in ``goal-scenes/`` the button
clicked is the last target entered."""
TARGET_MARGIN_M = 0.030
"""The aligning rule's margin beyond the button radius, m (the deployed target-field margin)."""
V_REST, T_REST_S = 0.01, 0.2
"""The stopping rule: speed below 0.01 m/s for at least 0.2 s."""
MAX_GAP_S = 0.5
"""Gap limit of the reader (``--max-gap``), s: a trial stays one segment."""
BUTTON_DWELL_S = 60.0
"""Dwell of the clicked button in the scene, s: longer than any trial, so
the button stays the pending goal until the click ends the reach (with a
dwell of 0 the task would move on to the home zone on entry, and the scene
reference and the goal distance would point back to the start while the
person is still aiming inside the button)."""
RATE_HZ = 100.0

SIDES = ("left", "right")

_Path = Union[str, Path]
Trial = Tuple[Dict[str, str], npt.NDArray[np.int64]]


def stem(subject: int, trial: int) -> str:
    """File stem of a trial: ``s01-t05``."""
    return f"s{subject:02d}-t{trial:02d}"


def button_m(side: str, px_size_m: float = PX_SIZE_M) -> Tuple[float, float]:
    """Centre of the ``left`` or ``right`` button, m, y up."""
    x, y = BUTTONS_PX[side]
    return x * px_size_m, -y * px_size_m


def read_source(source_dir: _Path, subjects: Optional[Iterable[int]] = None) -> List[Trial]:
    """The trials of ``subjects`` (default all), in file order: each its
    ``KH2017_trials.csv`` row and its ``(samples, 3)`` rows ``t_ms, x_px,
    y_px`` (integers) of ``KH2017_trajectories.csv``."""
    src = Path(source_dir)
    keep = None if subjects is None else {int(s) for s in subjects}
    with (src / "KH2017_trials.csv").open(newline="") as f:
        meta = [r for r in csv.DictReader(f) if keep is None or int(r["subject"]) in keep]
    data = np.loadtxt(src / "KH2017_trajectories.csv", delimiter=",", skiprows=1, dtype=np.int64)
    key = data[:, 0] * 1000 + data[:, 1]
    order = np.argsort(key, kind="stable")
    bounds = np.searchsorted(key[order], [int(r["subject"]) * 1000 + int(r["trial"]) for r in meta],
                             side="left")
    out: List[Trial] = []
    for r, b in zip(meta, bounds):
        n = int(r["samples"])
        rows = data[order[b:b + n]]
        want = np.array([int(r["subject"]), int(r["trial"])])
        if len(rows) != n or np.any(rows[:, :2] != want):
            raise ValueError(f"subject {r['subject']} trial {r['trial']}: not {n} rows in the trajectories")
        out.append((r, rows[:, 2:5]))
    return out


def drop_repeats(rows: npt.NDArray[np.int64]) -> Tuple[npt.NDArray[np.int64], int, int]:
    """Rows with strictly increasing time: of rows sharing a time the last
    is kept (its position). Returns the rows, the repeats dropped and how
    many of those had another position than the row kept."""
    t = rows[:, 0]
    if np.any(np.diff(t) < 0):
        raise ValueError("time goes back inside a trial")
    dropped = np.r_[t[1:] == t[:-1], False]
    moved = dropped & np.r_[np.any(rows[1:, 1:] != rows[:-1, 1:], axis=1), False]
    return rows[~dropped], int(dropped.sum()), int(moved.sum())


def _import_trial(meta: Dict[str, str], rows: npt.NDArray[np.int64], out: Path,
                  px: float) -> Dict[str, Any]:
    """Writes one trial's recording, scene and labels; its ``trials.csv`` row."""
    subject, trial, side = int(meta["subject"]), int(meta["trial"]), meta["side"]
    kept, dropped, moved = drop_repeats(rows)
    t_ns = (kept[:, 0] - kept[0, 0]) * 1_000_000
    xy = np.stack([kept[:, 1] * px, -kept[:, 2] * px], axis=1).astype(np.float64)
    name = stem(subject, trial)
    _files.write_recording(out / "recordings" / f"{name}.csv", t_ns, xy)
    goal, other = button_m(side, px), button_m(SIDES[1 - SIDES.index(side)], px)
    radius = BUTTON_RADIUS_PX * px
    _files.write_scene(out / "scenes" / f"{name}.json", origin=xy[0], target=goal, radius_m=radius,
                       home_radius_m=radius, name=f"{side} button", dwell_s=BUTTON_DWELL_S)
    (out / "goal-scenes").mkdir(exist_ok=True)
    _files.write_scene(out / "goal-scenes" / f"{name}.json", origin=xy[0], target=goal,
                       radius_m=BUTTON_COVER_RADIUS_PX * px, home_radius_m=radius, dwell_s=BUTTON_DWELL_S,
                       candidates=[(f"{s} button", button_m(s, px)) for s in SIDES])
    grid = resample(t_ns, xy, rate_hz=RATE_HZ, max_gap_s=MAX_GAP_S)
    labels = rule_labels(grid, goal, radius + TARGET_MARGIN_M, v_rest=V_REST, t_rest_s=T_REST_S)
    (out / "labels" / f"{name}.csv").write_text(
        intervals_text(grid.t_ns, labels, rate_hz=RATE_HZ, goal=f"{side} button"))
    counts = Counter(labels)
    return {
        "stem": name, "subject": subject, "trial": trial, "condition": meta["condition"],
        "side": side, "samples": int(meta["samples"]), "rows": len(kept), "repeated_dropped": dropped,
        "repeated_moved": moved, "t0_ms": int(kept[0, 0]),
        "largest_step_s": float(np.diff(kept[:, 0]).max(initial=0)) / 1000.0,
        "segments": int(grid.gaps) + 1, "grid_samples": len(grid.t_ns),
        "goal_side": side, "goal_index": SIDES.index(side), "goal_x_m": goal[0], "goal_y_m": goal[1],
        "other_x_m": other[0], "other_y_m": other[1],
        **{f"n_{c}": counts.get(c, 0) for c in ("following", "aligning", "stopping")},
    }


def _provenance(px: float, summary: Dict[str, Any]) -> List[str]:
    """The paragraphs appended to the copied SOURCES.md."""
    return [
        "Written by `python -m intent_assist.people import mousetrap` (module "
        "`intent_assist.people.mousetrap`, whose docstring is the full description). "
        f"Subjects: {summary['subjects']}. Per trial `s{{subject:02d}}-t{{trial:02d}}`: "
        "`recordings/` (t s since the trial's first row; x, y in m = px × "
        f"{px:g} m, y flipped to point up), `scenes/` (origin = first position, the clicked "
        "button as the one pending goal: a disc of 120 px radius at (±665, −440) px screen "
        "coordinates, dwell 60 s so that it stays pending until the click; the other button is only in `trials.csv`), "
        "`goal-scenes/` (both buttons as candidate goals, `\"order\": \"any\"`), `labels/` "
        "(intervals by a fixed rule on the 100 Hz grid: stopping while the speed stays below "
        "0.01 m/s for at least 0.2 s, else aligning within 120 px + 30 mm of the clicked "
        "button's centre, else following), `trials.csv` (index, true goal).",
        f"Rows: {summary['rows_source']} in the source, {summary['rows_written']} written; "
        f"{summary['repeated_stamps_dropped']} repeated time stamps dropped (the earlier of "
        f"two rows with the same time; {summary['repeated_stamps_moved']} of them had another "
        "position, 1 px away). No other row was dropped, added or smoothed. Largest step "
        f"between rows: {summary['largest_step_s'] * 1e3:.0f} ms (read with `--max-gap "
        f"{MAX_GAP_S}`: every trial is one segment).",
        "The data stay under their own licence (GPL-3, `LICENSE` here); this folder is not "
        "part of the `intent` repository.",
    ]


def import_mousetrap(source_dir: _Path, out_dir: _Path, *, subjects: Optional[Iterable[int]] = None,
                     px_size_m: float = PX_SIZE_M) -> Dict[str, Any]:
    """Imports the trials of ``subjects`` (default all 60) from ``source_dir``
    into ``out_dir`` (module docs; ``px_size_m``: metres per pixel).
    Returns a summary: trials, subjects, rows in the source and written,
    repeated stamps dropped (and how many moved the position), the largest
    step between rows (s), trials split by a gap, grid samples and label
    counts, the settings used."""
    out = Path(out_dir)
    _files.prepare(out)
    trials = read_source(source_dir, subjects)
    if not trials:
        raise ValueError(f"no trial of subjects {subjects} in {source_dir}")
    index = [_import_trial(meta, rows, out, px_size_m) for meta, rows in trials]
    _files.write_index(out / "trials.csv", index)
    summary = _files.summary("mousetrap", out, index, px_size_m=px_size_m, max_gap_s=MAX_GAP_S, rate_hz=RATE_HZ)
    summary.update(subjects=sorted({r["subject"] for r in index}),
                   repeated_stamps_moved=sum(r["repeated_moved"] for r in index),
                   trials_with_repeats=sum(1 for r in index if r["repeated_dropped"]))
    _files.write_provenance(Path(source_dir), out, _provenance(px_size_m, summary))
    return summary
