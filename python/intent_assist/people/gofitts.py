"""Importer of the GoFitts trace (one person, 81 mouse aiming trials, MIT;
``shared/data/human/gofitts/``): the Python port of ``tests/gofitts.rs``,
writing the same layout as :mod:`intent_assist.people.mousetrap`.

- Parsing: after the ``TRACE DATA`` line and the header, three lines per
  trial (``t=``, ``x=``, ``y=``) whose first 16 fields are the trial's keys
  (A, W, sequence, trial, from and to are fields 9, 10, 8, 11, 12–15).
  A sample whose time is not after the previous one overwrites the
  previous one's position and keeps its time (tests/gofitts.rs; the trace
  has one such repeat). Stem ``A{A}-W{W}-s{sequence}-t{trial:02d}``; the
  group (``--group-by '(A\\d+-W\\d+)'``) is the condition A × W.
- ``recordings/STEM.csv``: ``t`` s since the trial's first sample, ``x``,
  ``y`` in m at 0.25 mm per pixel, y flipped to point up (tests/gofitts.rs
  keeps screen pixels, y down, and reads them with ``--time ms --units px
  --px-size 0.00025``; mirroring changes no label).
- ``scenes/STEM.json`` (units m): origin = the trial's start point
  (from_x, from_y), the target a disc of diameter W at (to_x, to_y),
  dwell 0, home zone of the target's size, dwell 0, end-effector 0.5 mm.
- ``labels/STEM.csv``: the scene labeller (port in
  :mod:`intent_assist.people.scene_labeller`) on the reader's 100 Hz grid
  with gap limit 0.5 s: aligning within the target radius + A/4 of its
  centre (the final approach = the last quarter of the amplitude),
  stopping while the pointer rests below 1 cm/s for 0.1 s, following
  otherwise. One difference from tests/gofitts.rs: its interval file
  (``runs_as_intervals``) places the labels as if the grid ran on from
  the first sample without gaps, which shifts the labels after a gap in
  the 2 trials that have one (steps of 513 and 584 ms); here every
  interval is placed at its grid samples' own times.
- ``trials.csv``, ``SOURCES.md`` (with what the importer did) and
  ``LICENSE`` (MIT, the trace's) as for mousetrap.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Tuple, Union

import numpy as np

from . import _files
from .resample import intervals_text, resample
from .scene_labeller import Goal, scene_labels

__all__ = ["import_gofitts", "read_trace", "TRACE_FILE", "PX_SIZE_M", "MAX_GAP_S", "GofittsTrial"]

TRACE_FILE = "FittsTask-P50-C00-S00-G00-2D-MB-B02.sd3"
PX_SIZE_M = 0.25e-3
"""Metres per screen pixel assumed (not recorded)."""
V_REST, T_REST_S = 0.01, 0.1
"""The labeller's rest: below 1 cm/s for 0.1 s (a click follows a short rest)."""
MAX_GAP_S = 0.5
"""Gap limit, s: a mouse reports only when it moves; longer gaps split a trial."""
RATE_HZ = 100.0

_Path = Union[str, Path]


@dataclass
class GofittsTrial:
    """One aiming trial: amplitude ``a`` and width ``w`` (px), sequence and
    trial number, start and target centre (px, y down), samples
    ``[t ms, x px, y px]`` with strictly increasing time, repeats merged."""

    a: float
    w: float
    sequence: int
    trial: int
    start: Tuple[float, float]
    target: Tuple[float, float]
    samples: List[List[float]]
    repeats: int

    @property
    def condition(self) -> str:
        """The group: ``A400-W40``."""
        return f"A{_num(self.a)}-W{_num(self.w)}"

    @property
    def stem(self) -> str:
        """File stem: condition, sequence and trial."""
        return f"{self.condition}-s{self.sequence}-t{self.trial:02d}"


def _num(v: float) -> str:
    """A number as Rust's ``Display`` for f64 prints it (400.0 -> ``400``)."""
    return str(int(v)) if float(v).is_integer() else repr(v)


def _numbers(fields: List[str]) -> List[float]:
    """The non-empty fields as numbers."""
    return [float(f) for f in fields if f.strip()]


def _merge(t: List[float], x: List[float], y: List[float]) -> Tuple[List[List[float]], int]:
    """Samples with strictly increasing time: a sample not after the
    previous one overwrites its position (keeping its time)."""
    out: List[List[float]] = []
    repeats = 0
    for ti, xi, yi in zip(t, x, y):
        if out and out[-1][0] >= ti:
            out[-1] = [out[-1][0], xi, yi]
            repeats += 1
        else:
            out.append([ti, xi, yi])
    return out, repeats


def read_trace(path: _Path) -> List[GofittsTrial]:
    """Parses a GoFitts trace file (module docs)."""
    lines = [ln for ln in Path(path).read_text().splitlines()[2:] if ln.strip()]
    trials = []
    for i in range(0, len(lines) - 2, 3):
        f = [ln.split(",") for ln in lines[i:i + 3]]
        if (f[0][16], f[1][16], f[2][16]) != ("t=", "x=", "y="):
            raise ValueError(f"{path}: trial at line {i + 3} lacks its t=, x=, y= lines")
        key = [float(v) for v in f[0][:16][8:16]]
        t, x, y = (_numbers(g[17:]) for g in f)
        if not len(t) == len(x) == len(y):
            raise ValueError(f"{path}: trial at line {i + 3}: t, x, y differ in length")
        samples, repeats = _merge(t, x, y)
        trials.append(GofittsTrial(a=key[1], w=key[2], sequence=int(key[0]), trial=int(key[3]),
                                   start=(key[4], key[5]), target=(key[6], key[7]),
                                   samples=samples, repeats=repeats))
    return trials


def _m(p: Tuple[float, float], px: float) -> Tuple[float, float]:
    """Screen px (y down) to m (y up)."""
    return p[0] * px, -p[1] * px


def _import_trial(tr: GofittsTrial, out: Path, px: float) -> Dict[str, Any]:
    """Writes one trial's recording, scene and labels; its ``trials.csv`` row."""
    s = np.asarray(tr.samples, dtype=np.float64)
    if np.any(s[:, 0] != np.round(s[:, 0])):
        raise ValueError(f"{tr.stem}: times are not whole milliseconds")
    t_ns = (s[:, 0].astype(np.int64) - int(s[0, 0])) * 1_000_000
    xy = np.stack([s[:, 1] * px, -s[:, 2] * px], axis=1)
    _files.write_recording(out / "recordings" / f"{tr.stem}.csv", t_ns, xy)
    origin, target, r = _m(tr.start, px), _m(tr.target, px), 0.5 * tr.w * px
    _files.write_scene(out / "scenes" / f"{tr.stem}.json", origin=origin, target=target, radius_m=r,
                       home_radius_m=r)
    grid = resample(t_ns, xy, rate_hz=RATE_HZ, max_gap_s=MAX_GAP_S)
    labels = scene_labels(grid, [Goal(target, r, 0.0), Goal(origin, r, 0.0)],
                          target_margin=0.25 * tr.a * px, v_rest=V_REST, t_rest=T_REST_S)
    (out / "labels" / f"{tr.stem}.csv").write_text(intervals_text(grid.t_ns, labels, rate_hz=RATE_HZ))
    counts = Counter(labels)
    return {
        "stem": tr.stem, "condition": tr.condition, "a_px": tr.a, "w_px": tr.w,
        "sequence": tr.sequence, "trial": tr.trial, "samples": len(tr.samples) + tr.repeats,
        "rows": len(tr.samples), "repeated_dropped": tr.repeats,
        "largest_step_s": float(np.diff(s[:, 0]).max(initial=0)) / 1000.0,
        "segments": int(grid.gaps) + 1, "grid_samples": len(grid.t_ns), "goal_index": 0,
        "goal_x_m": target[0], "goal_y_m": target[1],
        **{f"n_{c}": counts.get(c, 0) for c in ("following", "aligning", "stopping")},
    }


def import_gofitts(source_dir: _Path, out_dir: _Path, *, px_size_m: float = PX_SIZE_M) -> Dict[str, Any]:
    """Imports the trace in ``source_dir`` into ``out_dir`` (module docs;
    ``px_size_m``: metres per pixel). Returns a summary: trials, conditions,
    samples in the source and rows written, repeats merged, trials split by
    gaps, grid samples, label counts, the settings."""
    out = Path(out_dir)
    _files.prepare(out)
    trials = read_trace(Path(source_dir) / TRACE_FILE)
    index = [_import_trial(tr, out, px_size_m) for tr in trials]
    _files.write_index(out / "trials.csv", index)
    summary = _files.summary("gofitts", out, index, px_size_m=px_size_m, max_gap_s=MAX_GAP_S, rate_hz=RATE_HZ)
    summary["conditions"] = sorted({r["condition"] for r in index})
    _files.write_provenance(Path(source_dir), out, [
        "Written by `python -m intent_assist.people import gofitts` (module "
        "`intent_assist.people.gofitts`, a port of the repository's `tests/gofitts.rs`). Per "
        "trial `A{A}-W{W}-s{sequence}-t{trial}`: `recordings/` (t s since the trial's first "
        f"sample; x, y in m = px × {px_size_m:g} m, y flipped to point up), `scenes/` (start as "
        "the origin, the target a disc of diameter W, dwell 0), `labels/` (the scene labeller: "
        "aligning within the target radius + A/4, stopping below 1 cm/s for 0.1 s, following "
        "otherwise, on the 100 Hz grid with gaps over 0.5 s splitting a trial), `trials.csv`.",
        f"Samples: {summary['rows_source']} in the trace, {summary['rows_written']} written; "
        f"{summary['repeated_stamps_dropped']} with a repeated time merged into the previous "
        f"sample (its position kept). {summary['trials_split_by_gaps']} trials have a gap over "
        f"{MAX_GAP_S} s (largest step {summary['largest_step_s'] * 1e3:.0f} ms).",
        "The trace stays under its own licence (MIT, `LICENSE` here).",
    ])
    return summary
