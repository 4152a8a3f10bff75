"""A port of the Rust scene labeller (``intent --label-from-scene``,
``src/labels/rule.rs`` with ``intent_sim::trial::TaskProgress``) for scenes
without obstacles, sample by sample with the same arithmetic:

1. **stopping** while the speed stays below ``v_rest`` for at least
   ``t_rest``: a slow run starts at its first sample's time ``since`` and is
   a stop once ``t_s − since >= t_rest`` in doubles, ``t_s = t_ns · 1e-9``;
   then every sample of the run from its first is stopping. A gap ends a
   run (task progress continues);
2. **aligning** within the pending goal's radius + ``target_margin``;
3. **following** otherwise.

The pending goal starts at the first target; a goal (the targets in order,
then home at the origin) is acquired once the hand has stayed within its
radius for its dwell (``t − entered >= dwell``; dwell 0: on entry), and the
next one is pending; after home nothing is pending.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .resample import Grid, rust_norm

__all__ = ["Goal", "scene_labels"]


@dataclass(frozen=True)
class Goal:
    """A goal of the task: centre (m), radius (m) and dwell (s)."""

    center: Tuple[float, float]
    radius: float
    dwell: float


class _Progress:
    """``TaskProgress``: which goal is pending."""

    def __init__(self, goals: Sequence[Goal]) -> None:
        self.goals = list(goals)
        self.acquired = 0
        self.inside_since: Optional[float] = None

    def pending(self) -> Optional[Goal]:
        """The pending goal, or None when all are acquired."""
        return self.goals[self.acquired] if self.acquired < len(self.goals) else None

    def update(self, t_s: float, dist: float) -> None:
        """The hand at distance ``dist`` (m) of the pending goal at ``t_s`` (s)."""
        goal = self.pending()
        if goal is None:
            return
        inside = dist <= goal.radius
        if inside and self.inside_since is None:
            self.inside_since = t_s
        elif not inside and self.inside_since is not None:
            self.inside_since = None
        if self.inside_since is not None and t_s - self.inside_since >= goal.dwell:
            self.acquired += 1
            self.inside_since = None


def _distance(p: np.ndarray, c: Tuple[float, float]) -> float:
    """``(p − c).norm()`` as the core computes it."""
    return float(rust_norm(np.array([[p[0] - c[0], p[1] - c[1]]]))[0])


def scene_labels(grid: Grid, goals: Sequence[Goal], *, target_margin: float, v_rest: float,
                 t_rest: float) -> List[str]:
    """The label of every grid sample by the scene labeller (module docs):
    ``goals`` in visiting order (targets, then home), ``target_margin`` (m),
    ``v_rest`` (m/s), ``t_rest`` (s)."""
    progress = _Progress(goals)
    speed = rust_norm(grid.velocity)
    labels: List[str] = [""] * len(grid.t_ns)
    queue: List[int] = []
    since: Optional[float] = None
    stopped = False
    for k, t in enumerate(grid.t_s.tolist()):
        if grid.segment_start[k]:
            queue, since, stopped = [], None, False  # the queued keep their place labels
        pending = progress.pending()
        progress.update(t, _distance(grid.position[k], pending.center) if pending else 0.0)
        goal = progress.pending()
        near = goal is not None and _distance(grid.position[k], goal.center) <= goal.radius + target_margin
        labels[k] = "aligning" if near else "following"
        if not (speed[k] < v_rest) or not np.isfinite(speed[k]):
            queue, since, stopped = [], None, False
            continue
        if since is None:
            since = t
        if stopped:
            labels[k] = "stopping"
            continue
        queue.append(k)
        if t - since >= t_rest:
            stopped = True
            for j in queue:
                labels[j] = "stopping"
            queue = []
    return labels
