"""Writing an imported data set: the folders, a trial's CSV recording and
scene, the index and the source's provenance files. SI units in, text
out."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path
from typing import Any, Dict, Iterable, Mapping, Sequence, Tuple

import numpy as np
import numpy.typing as npt

from .resample import seconds_text

__all__ = ["prepare", "write_recording", "write_scene", "write_index", "write_provenance", "summary"]

SUBDIRS = ("recordings", "scenes", "labels")
"""The folders of every import; mousetrap adds ``goal-scenes/``."""


def prepare(out_dir: Path) -> None:
    """Creates ``out_dir`` with its ``recordings/``, ``scenes/`` and ``labels/``."""
    for sub in SUBDIRS:
        (out_dir / sub).mkdir(parents=True, exist_ok=True)


def write_recording(path: Path, t_ns: npt.ArrayLike, xy: npt.NDArray[np.float64]) -> None:
    """A CSV recording ``t,x,y``: ``t`` in s (exact decimals of the ns
    times), ``x``, ``y`` in m written as the shortest decimal that reads
    back as the same double."""
    rows = [f"{seconds_text(int(t))},{float(x)!r},{float(y)!r}" for t, (x, y) in zip(np.asarray(t_ns, dtype=np.int64), xy)]
    path.write_text("t,x,y\n" + "\n".join(rows) + "\n")


def write_scene(path: Path, *, origin: Sequence[float], target: Sequence[float], radius_m: float,
                home_radius_m: float, name: str = "target", dwell_s: float = 0.0,
                candidates: Sequence[Tuple[str, Sequence[float]]] = ()) -> None:
    """A scene file (format of ``intent_sim::scene``, units m): start at
    ``origin``, one pending goal ``target`` (a disc of ``radius_m`` with
    dwell ``dwell_s``, s; 0: acquired on entry), home zone
    ``home_radius_m`` with dwell 0, end-effector radius 0.5 mm, no
    obstacles. With ``candidates`` ((name, centre) pairs) instead of
    ``target``/``name``, the targets are those discs, candidate goals of
    the person's choice (``"order": "any"``)."""
    targets = [(name, target)] if not candidates else list(candidates)
    scene: Dict[str, Any] = {
        "units": "m",
        "origin": [float(origin[0]), float(origin[1])],
        "home_radius": float(home_radius_m),
        "home_dwell": 0.0,
        "end_effector_radius": 0.5e-3,
        "targets": [{"name": n, "center": [float(c[0]), float(c[1])], "radius": float(radius_m),
                     "dwell": float(dwell_s)} for n, c in targets],
        "obstacles": [],
    }
    if candidates:
        scene["order"] = "any"
    path.write_text(json.dumps(scene, indent=2) + "\n")


def write_index(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    """The ``trials.csv`` index: one row per trial, the keys of the first row
    as the header."""
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)


def write_provenance(source_dir: Path, out_dir: Path, paragraphs: Iterable[str]) -> None:
    """Copies the source's ``SOURCES.md`` with a section on the import
    appended, and its ``LICENSE`` unchanged (the data's own licence)."""
    text = (source_dir / "SOURCES.md").read_text().rstrip("\n")
    body = "\n\n".join(p.strip("\n") for p in paragraphs)
    (out_dir / "SOURCES.md").write_text(f"{text}\n\n## What the importer did\n\n{body}\n")
    shutil.copyfile(source_dir / "LICENSE", out_dir / "LICENSE")


def summary(data_set: str, out_dir: Path, index: Sequence[Mapping[str, Any]], *, px_size_m: float,
            max_gap_s: float, rate_hz: float) -> Dict[str, Any]:
    """The import summary every importer returns, from its ``trials.csv``
    rows: trials, source rows and rows written, repeats dropped, the
    largest step (s), trials split by gaps, grid samples, label counts and
    the settings (m per pixel, gap limit s, rate Hz); an importer adds its
    own keys."""
    return {
        "data_set": data_set,
        "out_dir": str(out_dir),
        "trials": len(index),
        "rows_source": sum(r["samples"] for r in index),
        "rows_written": sum(r["rows"] for r in index),
        "repeated_stamps_dropped": sum(r["repeated_dropped"] for r in index),
        "largest_step_s": max(r["largest_step_s"] for r in index),
        "trials_split_by_gaps": sum(1 for r in index if r["segments"] > 1),
        "grid_samples": sum(r["grid_samples"] for r in index),
        "labels": {c: sum(r[f"n_{c}"] for r in index) for c in ("following", "aligning", "stopping")},
        "px_size_m": px_size_m, "max_gap_s": max_gap_s, "rate_hz": rate_hz,
    }
