"""The fixed labelling rule of the imported people's trials, per grid sample
(the grid of :func:`intent_assist.people.resample.resample`):

1. **stopping** while the speed stays below ``v_rest`` for at least
   ``t_rest``: every sample of such a run, from its first. A run is a
   maximal stretch of consecutive grid samples of one segment with speed
   ``sqrt(vx² + vy²) < v_rest``; it lasts ``t_last − t_first`` (exact, in
   ns), so at 100 Hz a 0.2 s rest is 21 samples or more. A run does not
   continue across a gap.
2. **aligning** within ``radius`` of the goal's centre (``<=``; the radius
   is the goal's own plus the margin);
3. **following** otherwise.

No goal is ever acquired: unlike the Rust scene labeller, which moves the
pending goal on (to home) once the hand enters a goal of dwell 0, this
rule keeps the one goal, so a hand resting on or hovering over its button
is aligning (or stopping) to the end of the trial.
"""

from __future__ import annotations

from typing import List, Sequence

import numpy as np

from .resample import Grid, rust_norm, rust_round

__all__ = ["rule_labels", "rest_mask"]


def rest_mask(grid: Grid, v_rest: float, t_rest_s: float) -> "np.ndarray":
    """True on every grid sample of a rest run (rule 1): speed below
    ``v_rest`` (m/s) for at least ``t_rest_s`` (s) within one segment."""
    speed = rust_norm(grid.velocity)
    slow = np.isfinite(speed) & (speed < v_rest)
    out = np.zeros(len(slow), dtype=bool)
    need = rust_round(t_rest_s * 1e9)
    i, n = 0, len(slow)
    while i < n:
        if not slow[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and slow[j + 1] and not grid.segment_start[j + 1]:
            j += 1
        if grid.t_ns[j] - grid.t_ns[i] >= need:
            out[i:j + 1] = True
        i = j + 1
    return out


def rule_labels(grid: Grid, goal: Sequence[float], radius_m: float, *, v_rest: float = 0.01,
                t_rest_s: float = 0.2) -> List[str]:
    """The label of every grid sample (module docs): stopping on rests of
    ``v_rest`` (m/s) lasting ``t_rest_s`` (s), else aligning within
    ``radius_m`` (m) of ``goal`` (m), else following."""
    d = grid.position - np.asarray(goal, dtype=np.float64)
    near = rust_norm(d) <= radius_m
    rest = rest_mask(grid, v_rest, t_rest_s)
    return ["stopping" if r else "aligning" if a else "following" for r, a in zip(rest, near)]
