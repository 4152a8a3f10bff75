"""The Rust reader's resampling, in numpy, bit for bit (docs/recordings.md
"Resampling and gaps"; ``src/log/resample.rs`` and ``src/log/csv.rs``).

- A CSV time field in seconds becomes integer nanoseconds as the reader
  makes them: the decimal parsed to the nearest double, times 1e9,
  rounded half away from zero (Rust's ``f64::round``).
- Rows more than ``max_gap_s`` apart (``round(max_gap_s · 1e9)`` ns) end a
  segment.
- Each segment is put on a grid from its first row: point k at
  ``start + round(k · 1e9 / rate)`` ns, up to its last row.
- Positions are interpolated linearly, ``a + w·(b − a)`` with
  ``w = (t − t0) / (t1 − t0)`` in doubles from the integer ns differences.
- Velocity by central differences ``(p[k+1] − p[k−1]) / (2·dt)``,
  one-sided ``(p[1] − p[0]) / dt`` and ``(p[n−1] − p[n−2]) / dt`` at the
  segment's ends, ``dt = 1 / rate``; a segment of one grid point gives no
  sample (the reader drops it).

Also the interval-file writer whose boundaries lie half-way between grid
samples, so ``intent eval --labels`` labels every grid sample as computed
here. numpy only: nothing here needs the extension.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np
import numpy.typing as npt

__all__ = [
    "Grid",
    "rust_round",
    "seconds_text",
    "time_ns",
    "resample",
    "rust_norm",
    "intervals_text",
]

NS_PER_S = 1_000_000_000

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def rust_round(x: float) -> int:
    """``x`` rounded half away from zero, as Rust's ``f64::round`` (Python's
    ``round`` rounds half to even)."""
    r = math.floor(abs(x))
    if abs(x) - r >= 0.5:
        r += 1
    return int(r) if x >= 0 else -int(r)


def _round_array(x: FloatArray) -> IntArray:
    """:func:`rust_round` over an array of doubles (exact: ``x − floor(x)``
    is exact for |x| < 2**52)."""
    a = np.abs(x)
    r = np.floor(a)
    r = r + (a - r >= 0.5)
    return (np.sign(x) * r).astype(np.int64)


def time_ns(text: str, ns_per_unit: float = 1e9) -> int:
    """A CSV time field (default unit: seconds) as the Rust reader's integer
    nanoseconds: nearest double of the decimal, times ``ns_per_unit``,
    rounded half away from zero."""
    return rust_round(float(text) * ns_per_unit)


def seconds_text(ns: int) -> str:
    """Nanoseconds as a plain decimal of seconds that reads back (with
    :func:`time_ns`, or the Rust reader) as exactly ``ns``; trailing zeros
    trimmed, at least one decimal."""
    sign, ns = ("-", -ns) if ns < 0 else ("", ns)
    frac = f"{ns % NS_PER_S:09d}".rstrip("0") or "0"
    text = f"{sign}{ns // NS_PER_S}.{frac}"
    if time_ns(text) != (-ns if sign else ns):
        raise ValueError(f"{ns} ns does not round-trip through seconds text")
    return text


@dataclass(frozen=True)
class Grid:
    """A recording on the model's grid, as the Rust reader makes it.

    ``t_ns``: time of each grid sample, ns since the first grid sample
    (:func:`resample`); ``segment``:
    its segment (0-based; a gap starts the next, one-point segments are
    dropped as the reader drops them, so numbers may skip); ``segment_start``:
    True on each segment's first sample; ``position`` (m) and ``velocity``
    (m/s): ``(n, 2)``; ``gaps``: number of gaps longer than the limit.
    """

    t_ns: IntArray
    segment: IntArray
    segment_start: npt.NDArray[np.bool_]
    position: FloatArray
    velocity: FloatArray
    gaps: int

    @property
    def t_s(self) -> FloatArray:
        """Grid times, s since the first grid sample (``t_ns · 1e-9`` as
        the reader computes them)."""
        return self.t_ns.astype(np.float64) * 1e-9


def _split_at_gaps(t_ns: IntArray, max_gap_ns: int) -> List[range]:
    """Index ranges of the segments: a new one after every step longer
    than ``max_gap_ns``."""
    cuts = [0, *(np.nonzero(np.diff(t_ns) > max_gap_ns)[0] + 1).tolist(), len(t_ns)]
    return [range(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def _grid_points(start_ns: int, end_ns: int, rate_hz: float) -> IntArray:
    """``start + round(k · 1e9 / rate)`` for every k whose point is ≤ ``end_ns``."""
    step = 1e9 / rate_hz
    k = np.arange(int((end_ns - start_ns) / step) + 2, dtype=np.float64)
    g = start_ns + _round_array(k * step)
    return g[g <= end_ns]


def _interpolate(t_ns: IntArray, values: FloatArray, grid_ns: IntArray) -> FloatArray:
    """Linear interpolation at ``grid_ns`` inside ``[t[0], t[-1]]``, the
    reader's arithmetic (end values at and beyond the ends)."""
    i = np.searchsorted(t_ns, grid_ns, side="right") - 1
    i = np.clip(i, 0, len(t_ns) - 1)
    inner = (grid_ns > t_ns[0]) & (i + 1 < len(t_ns))
    j = np.minimum(i + 1, len(t_ns) - 1)
    t0, t1 = t_ns[i], t_ns[j]
    span = np.where(inner, t1 - t0, 1).astype(np.float64)
    w = (grid_ns - t0).astype(np.float64) / span
    a, b = values[i], values[j]
    out = a + w[:, None] * (b - a)
    out[~inner] = values[np.where(grid_ns <= t_ns[0], 0, len(t_ns) - 1)[~inner]]
    return out


def _central_difference(p: FloatArray, dt_s: float) -> FloatArray:
    """Central differences inside, one-sided at the ends (≥ 2 points)."""
    v = np.empty_like(p)
    v[0] = (p[1] - p[0]) / dt_s
    v[-1] = (p[-1] - p[-2]) / dt_s
    if len(p) > 2:
        v[1:-1] = (p[2:] - p[:-2]) / (2.0 * dt_s)
    return v


def resample(t_ns: npt.ArrayLike, xy: npt.ArrayLike, *, rate_hz: float = 100.0,
             max_gap_s: float = 0.1) -> Grid:
    """The grid of a recording with strictly increasing row times ``t_ns``
    (ns, any origin) and positions ``xy`` (m, ``(n, 2)``), exactly as the
    Rust reader resamples it at ``rate_hz`` (Hz) with gap limit
    ``max_gap_s`` (s). Times in the result count from the first grid
    sample, which is the first row unless the first segment has a single
    grid point and is dropped: the origin ``intent eval`` measures label
    times and ``t_s`` from (the first sample it walks)."""
    t = np.asarray(t_ns, dtype=np.int64)
    p = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    if len(t) != len(p) or len(t) == 0:
        raise ValueError("need as many positions as times, at least one")
    if np.any(np.diff(t) <= 0):
        raise ValueError("times must increase strictly")
    ranges = _split_at_gaps(t, rust_round(max_gap_s * 1e9))
    parts: List[Tuple[IntArray, IntArray, FloatArray, FloatArray]] = []
    for s, r in enumerate(ranges):
        seg_t, seg_p = t[r.start:r.stop], p[r.start:r.stop]
        g = _grid_points(int(seg_t[0]), int(seg_t[-1]), rate_hz)
        if len(g) < 2:
            continue  # no velocity: the reader drops the segment
        pos = _interpolate(seg_t, seg_p, g)
        parts.append((g, np.full(len(g), s), pos, _central_difference(pos, 1.0 / rate_hz)))
    if not parts:
        empty = np.zeros((0, 2))
        return Grid(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, bool), empty, empty,
                    len(ranges) - 1)
    seg = np.concatenate([q[1] for q in parts]).astype(np.int64)
    start = np.r_[True, seg[1:] != seg[:-1]]
    g_ns = np.concatenate([q[0] for q in parts]).astype(np.int64)
    return Grid(g_ns - g_ns[0], seg, start,
                np.concatenate([q[2] for q in parts]), np.concatenate([q[3] for q in parts]),
                len(ranges) - 1)


def rust_norm(v: FloatArray) -> FloatArray:
    """Row norms of ``(n, 2)`` vectors as the core's ``Vec2::norm``:
    ``sqrt(x² + y²)``, ``hypot`` where the square over- or underflows."""
    n2 = v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1]
    ok = np.isfinite(n2) & (n2 > 1e-300)
    return np.where(ok, np.sqrt(np.where(ok, n2, 0.0)), np.hypot(v[:, 0], v[:, 1]))


def intervals_text(t_ns: npt.ArrayLike, labels: Sequence[Optional[str]], *,
                   rate_hz: float = 100.0, goal: Optional[str] = None) -> str:
    """An interval file (``start_s,end_s,label`` with a header; with
    ``goal``, a fourth field ``goal`` naming the target the recording went to
    on every row, its truth for ``intent eval``'s goal metrics) of the maximal
    runs of equal labels over grid samples at ``t_ns`` (ns since the first
    grid sample, increasing). Boundaries lie half-way between consecutive grid
    samples (half a grid step before the first, clamped at 0, and after the
    last), so every sample falls inside its own run's interval whatever the
    reader's rounding; ``None`` samples are left out (unlabelled)."""
    t = [int(x) for x in np.asarray(t_ns, dtype=np.int64)]
    half = rust_round(0.5e9 / rate_hz)
    lines = ["start_s,end_s,label" + (",goal" if goal is not None else "")]
    tail = "" if goal is None else f",{goal}"
    i = 0
    while i < len(t):
        if labels[i] is None:
            i += 1
            continue
        j = i
        while j + 1 < len(t) and labels[j + 1] == labels[i]:
            j += 1
        a = max(0, t[i] - half) if i == 0 or labels[i - 1] is None else (t[i - 1] + t[i]) // 2
        b = t[j] + half if j + 1 == len(t) or labels[j + 1] is None else (t[j] + t[j + 1]) // 2
        lines.append(f"{seconds_text(a)},{seconds_text(b)},{labels[i]}{tail}")
        i = j + 1
    return "\n".join(lines) + "\n"
