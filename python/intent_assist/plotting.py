"""Optional matplotlib helpers for the paper's figures (``pip install
intent-assist[plot]``).

Every function takes plain arrays (for example the arrays of a simulated
trial or of a replayed log), draws on ``ax`` (a new figure's axes when
None) and returns the axes. matplotlib is imported only when a function is
called, so ``import intent_assist.plotting`` works without it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np
import numpy.typing as npt

from ._intent import INTENTS, Codebook

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes

__all__ = [
    "plot_replay_timeline",
    "plot_trial",
    "plot_confusion_matrix",
    "plot_distortion_history",
    "plot_psd_frames",
    "plot_trajectory",
    "plot_velocity_components",
]

# One colour per decision, in INTENTS order, then the unknown decision
# (index len(INTENTS)) in grey: the colours of the Rust figures
# (intent_sim::plots::DECISION_COLORS).
DECISION_COLOURS = ("#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#aaaaaa")


def _axes(ax: Optional["Axes"]) -> "Axes":
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, new = plt.subplots()
    return new


def plot_velocity_components(
    time: npt.ArrayLike,
    v_parallel: npt.ArrayLike,
    v_orthogonal: npt.ArrayLike,
    labels: Optional[npt.ArrayLike] = None,
    ax: Optional["Axes"] = None,
) -> "Axes":
    """The velocity components along and across the reference direction over
    time (paper Figs. 8-9), with the intent label of each sample (indices
    into :data:`intent_assist.INTENTS`, -1 for none) shaded behind them.

    Args:
        time: sample times, s, shape (n,).
        v_parallel: v_p, m/s, shape (n,).
        v_orthogonal: v_o, m/s, shape (n,).
        labels: optional intent index per sample, shape (n,).
    """
    ax = _axes(ax)
    t = np.asarray(time, dtype=float)
    ax.plot(t, np.asarray(v_parallel, dtype=float), label="$v_p$ (along)")
    ax.plot(t, np.asarray(v_orthogonal, dtype=float), label="$v_o$ (across)")
    if labels is not None:
        lab = np.asarray(labels)
        edges = np.flatnonzero(np.diff(lab)) + 1
        starts = np.concatenate([[0], edges])
        ends = np.concatenate([edges, [len(lab)]])
        for s, e in zip(starts, ends):
            k = int(lab[s])
            if 0 <= k < len(INTENTS):
                ax.axvspan(t[s], t[min(e, len(t) - 1)], color=DECISION_COLOURS[min(k, 4)], alpha=0.12, lw=0)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("velocity (m/s)")
    ax.legend(loc="upper right")
    return ax


def plot_trajectory(
    positions: npt.ArrayLike,
    path: Optional[npt.ArrayLike] = None,
    targets: Optional[npt.ArrayLike] = None,
    obstacles: Optional[npt.ArrayLike] = None,
    label: Optional[str] = None,
    ax: Optional["Axes"] = None,
) -> "Axes":
    """A planar trajectory with the nominal path, targets and obstacles
    (paper Figs. 10-11), drawn in millimetres.

    Args:
        positions: end-effector positions, m, shape (n, 2).
        path: waypoints, m, shape (k, 2).
        targets, obstacles: rows ``[x, y, radius]``, m.
        label: legend entry of the trajectory.
    """
    import matplotlib.patches as patches

    ax = _axes(ax)
    p = np.asarray(positions, dtype=float) * 1e3
    ax.plot(p[:, 0], p[:, 1], label=label)
    if path is not None:
        w = np.asarray(path, dtype=float) * 1e3
        ax.plot(w[:, 0], w[:, 1], "k--", lw=0.8, label="path")
    for spheres, colour in ((targets, "tab:green"), (obstacles, "tab:red")):
        if spheres is not None:
            for x, y, r in np.asarray(spheres, dtype=float).reshape(-1, 3) * 1e3:
                ax.add_patch(patches.Circle((x, y), r, color=colour, alpha=0.3))
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    if label is not None or path is not None:
        ax.legend(loc="best")
    return ax


def plot_psd_frames(psd: npt.ArrayLike, hop_seconds: float = 0.08, ax: Optional["Axes"] = None) -> "Axes":
    """PSD frames (the output of :func:`intent_assist.psd_frames`) as an
    image: frame index (times ``hop_seconds``) across, bin up, log power."""
    ax = _axes(ax)
    p = np.asarray(psd, dtype=float)
    image = np.log10(np.maximum(p.T, np.finfo(float).tiny))
    ax.imshow(image, aspect="auto", origin="lower", extent=(0.0, len(p) * hop_seconds, -0.5, p.shape[1] - 0.5))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("bin")
    return ax


def plot_distortion_history(codebook: Codebook, ax: Optional["Axes"] = None) -> "Axes":
    """The LBG distortion after every assignment, split rounds marked."""
    ax = _axes(ax)
    d = codebook.distortion_history_
    sizes = codebook.history_sizes_
    ax.semilogy(np.arange(len(d)), d, marker=".")
    for i in np.flatnonzero(np.diff(sizes)) + 1:
        ax.axvline(float(i), color="gray", lw=0.5)
    ax.set_xlabel("assignment")
    ax.set_ylabel("mean distortion")
    return ax


def plot_confusion_matrix(
    matrix: npt.ArrayLike, class_names: Sequence[str] = tuple(INTENTS), ax: Optional["Axes"] = None
) -> "Axes":
    """A confusion matrix (rows: true class, columns: predicted), each row
    shown as percentages (paper Table 2)."""
    ax = _axes(ax)
    m = np.asarray(matrix, dtype=float)
    rows = np.maximum(m.sum(axis=1, keepdims=True), 1.0)
    pct = 100.0 * m / rows
    ax.imshow(pct, cmap="Blues", vmin=0, vmax=100)
    for (i, j), v in np.ndenumerate(pct):
        ax.text(j, i, f"{v:.0f}%", ha="center", va="center")
    names: Any = list(class_names)[: m.shape[0]]
    ax.set_xticks(range(m.shape[1]), names[: m.shape[1]], rotation=30)
    ax.set_yticks(range(m.shape[0]), names)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    return ax


def plot_trial(result: dict, scene: Any = None, axes: Optional[Sequence["Axes"]] = None) -> Sequence["Axes"]:
    """The paper's two views of one trial (:func:`intent_assist.run_trial`'s
    result): the velocity components over time with the ground-truth intent
    shaded (Figs. 8-9), and the trajectory over the scene (Figs. 10-11).

    Args:
        result: the dict returned by ``run_trial``.
        scene: the trial's :class:`intent_assist.Scene` (default: the paper's).
        axes: two axes to draw on (default: a new figure with two).
    """
    from ._intent import default_scene, velocity_components

    if axes is None:
        import matplotlib.pyplot as plt

        _, new = plt.subplots(1, 2, figsize=(11, 4))
        axes = list(new)
    scene = default_scene() if scene is None else scene
    comp = velocity_components(result["velocity"], result["reference"])
    plot_velocity_components(result["time"], comp[:, 0], comp[:, 1], result["label"], ax=axes[0])
    plot_trajectory(result["position"], scene.path, scene.targets, scene.obstacles, label="trajectory", ax=axes[1])
    return axes


def plot_replay_timeline(result: dict, axes: Optional[Sequence["Axes"]] = None) -> Sequence["Axes"]:
    """A replayed log's confidence over time (:func:`intent_assist.mcap.replay`'s
    result), as ``intent replay --timeline-figure`` draws it: the posterior
    per class as stacked bands with the decision as a strip under them
    (``unknown`` in grey, nothing while undecided), and, when the model has
    an unknown rule, its statistic per sample against the threshold.

    Args:
        result: the dict returned by ``mcap.replay``.
        axes: two axes to draw on, upper and lower (default: a new figure
            with two; the lower one is left empty without a rule).
    """
    if axes is None:
        import matplotlib.pyplot as plt

        _, new = plt.subplots(2, 1, figsize=(10, 6), sharex=True, gridspec_kw={"height_ratios": [2, 1]})
        axes = list(new)
    t = np.asarray(result["time"], dtype=float)
    post = np.asarray(result["posteriors"], dtype=float)
    classes = list(result["classes"])
    top = axes[0]
    lower = np.zeros(len(t))
    for c, name in enumerate(classes):
        upper = lower + post[:, c]
        top.fill_between(t, lower, upper, step="post", color=DECISION_COLOURS[c % 4], alpha=0.55, lw=0,
                         label=f"posterior {name}")
        lower = upper
    decision = np.asarray(result["decision"])
    strip = (-0.12, -0.02)
    for k in range(len(classes) + 1):
        on = decision == k
        if on.any():
            top.fill_between(t, strip[0], strip[1], where=on, step="post", color=DECISION_COLOURS[min(k, 4)],
                             lw=0, label="decision unknown" if k == len(classes) else None)
    top.set_ylim(strip[0] - 0.02, 1.0)
    top.set_ylabel("posterior")
    top.legend(loc="upper right", fontsize="small")
    rule = result.get("unknown_rule")
    bottom = axes[1]
    if rule is not None:
        stat = np.asarray(result["unknown_statistic"], dtype=float)
        bottom.plot(t, stat, drawstyle="steps-post", lw=1, label=f"unknown statistic: {rule['statistic']}")
        bottom.axhline(rule["threshold"], color="k", ls="--", lw=1, label=f"threshold {rule['threshold']:.4g} (below: unknown)")
        bottom.set_ylabel(rule["unit"])
        bottom.legend(loc="upper right", fontsize="small")
    bottom.set_xlabel("time (s)")
    return axes
