"""A population of synthetic operators fitted to people's reaches
(docs/operator-vs-human.md, "The fitted population").

What is fitted, and how:

- **Data.** The tuning people of an imported mousetrap folder (subjects
  1–30: ``python -m intent_assist.people import mousetrap``; 0.27 mm per
  pixel, fixed by the importer before any fit), each reach from its first
  sample to the click, the clicked button the target and the other the
  competitor (:func:`intent_assist.kinematics.mousetrap_reaches`).
- **Between people.** Each person's statistic is the median over their
  reaches (the endpoint spread: the SD of their endpoints along the reach
  over the button's width, :func:`intent_assist.kinematics.endpoint_spread`).
  The population should spread like the people: its parameter ranges are
  set so that the simulated per-subject statistic has the people's 10th and
  90th percentiles.
- **Dimensionless.** Each fitted statistic is free of the speed scale
  (a share of the movement time, a ratio of speeds, a share of the target
  width) except the rest before onset, a time that no device rescales. The
  device's speed scale is kept beside the ranges (``provenance.devices``):
  the people's median peak speed and movement time with a mouse, the
  operator's with the simulated stylus, in the same geometry.
- **Method: quantile matching, one parameter per statistic**
  (:data:`FITTED`). For a parameter, a grid of values is simulated (the
  base subject with that value, the other fitted parameters at their
  current medians; one unassisted trial per seed in a two-button scene of
  the people's geometry, the goal and changes of mind drawn as the
  experiment draws them) and the median statistic at each value read off;
  the curve is inverted (linear between grid points, in the direction it
  runs) at the people's 10th and 90th percentiles, and the uniform range
  whose 10th and 90th percentiles those values are is the fitted range,
  clipped to what :func:`intent_assist.subject_parameters` accepts and to
  the grid. Coordinate-wise, :data:`PASSES` passes over the parameters.
  A percentile the curve never reaches is clipped to the nearest grid
  value and reported (``clipped``); when it reaches neither, the
  parameter is not fitted: the operator cannot show the people's spread of
  that statistic by that parameter, and the population keeps its default.

Nothing here scores a recogniser: the fit uses reach statistics alone, and
the population file is written before any recognition figure is computed
on it.
"""

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from . import kinematics as K
from ._intent import POPULATION_TRAINING_SUBJECTS, Scene, run_trial

__all__ = ["FITTED", "PASSES", "PERCENTILES", "TRIALS_PER_SUBJECT", "VALIDATED", "FitResult", "Geometry", "fit",
           "operator_statistics", "person_statistics", "people_geometry", "simulated_reaches", "TRAINING_SUBJECTS",
           "spectrum_names", "train_on_population", "validate", "validate_gofitts"]

FITTED = (
    ("drift_noise", "vo_vp_whole", (0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.45)),
    ("overlap", "time_to_peak", (0.3, 0.4, 0.5, 0.6, 0.7, 0.85, 1.0)),
    ("target_margin", "endpoint_spread", (0.1, 0.2, 0.3, 0.5, 0.7, 0.85, 1.0)),
    ("start_delay", "rest_before_onset_s", (0.88, 1.0, 1.25, 1.5, 2.0)),
    ("endpoint_noise", "corrections", (0.01, 0.03, 0.05, 0.1, 0.2, 0.3)),
)
"""(operator parameter, the reach statistic fitted by it, the grid of values
simulated). The time to peak is set by how early the next sub-movement
starts (``overlap``); the off-axis motion by the equilibrium's wander
(``drift_noise``: ``lateral_ratio``, the other candidate, moves the ratio
by less than 0.02 over 0.3–1.2); the endpoint spread by how far inside the
goal the operator wants to be (``target_margin``); the rest by the rest
(``start_delay``, at least the task's 0.88 s); the corrective sub-movements
by the sub-movements' endpoint errors (``endpoint_noise``)."""

PERCENTILES = (10.0, 90.0)
"""The percentiles of the people's per-person statistics matched."""

PASSES = 2
"""Coordinate-wise passes over :data:`FITTED`."""

SEEDS = 30
"""Unassisted trials per grid value (one reach each)."""


@dataclass(frozen=True)
class Geometry:
    """The two-button geometry of the fit: the target at ``offset_m`` from the
    start (m), its mirror image across the vertical the other button, both
    of ``radius_m`` (m)."""

    offset_m: tuple
    radius_m: float

    def scene(self) -> Scene:
        """The scene of candidate goals the operator chooses from."""
        x, y = self.offset_m
        button = lambda name, cx: {"name": name, "center": [cx, y], "radius": self.radius_m, "dwell": 0.5}  # noqa: E731
        return Scene.from_json(json.dumps({
            "units": "m", "origin": [0.0, 0.0], "home_radius": self.radius_m, "home_dwell": 0.5,
            "end_effector_radius": 0.005, "obstacles": [], "order": "any",
            "targets": [button("right", x), button("left", -x)]}))


def people_geometry(folder: "str | Path", subjects: Sequence[int]) -> Geometry:
    """The median start-to-button offset (mirrored to the right) and the
    button radius of ``subjects``' trials in an imported mousetrap folder."""
    import csv

    folder = Path(folder)
    with open(folder / "trials.csv", newline="") as f:
        stems = [r["stem"] for r in csv.DictReader(f) if int(r["subject"]) in set(subjects)]
    scenes = [json.loads((folder / "scenes" / f"{stem}.json").read_text()) for stem in stems]
    d = np.array([np.subtract(sc["targets"][0]["center"], sc["origin"]) for sc in scenes])
    return Geometry((float(np.median(np.abs(d[:, 0]))), float(np.median(d[:, 1]))),
                    float(scenes[0]["targets"][0]["radius"]))


SPECTRUM_BIN_HZ = 100.0 / 16
"""Width of one bin of the recogniser's PSD (16-sample frames at 100 Hz), Hz."""


def spectrum_names() -> list:
    """The spectral statistics: each stream's share of its PSD in each bin
    (``v_p PSD share at 12.5 Hz``), the spectrum's shape."""
    bins = 16 // 2 + 1
    return [f"{stream} PSD share at {k * SPECTRUM_BIN_HZ:g} Hz" for stream in ("v_p", "v_o") for k in range(bins)]


def _spectrum_shares(reaches: Sequence[K.ReachStatistics]) -> list:
    out: list = []
    for attr in ("spectrum_parallel", "spectrum_orthogonal"):
        x = np.array([getattr(r, attr) for r in reaches], dtype=np.float64)
        total = np.sum(x, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"), warnings.catch_warnings():
            # A reach shorter than one frame has no spectrum (NaN).
            warnings.simplefilter("ignore", RuntimeWarning)
            share = np.where(total > 0, x / total, np.nan)
            out.extend(float(v) for v in np.nanmedian(share, axis=0))
    return out


def _person_row(reaches: Sequence[K.ReachStatistics], starts: np.ndarray, targets: np.ndarray,
                width_m: float) -> dict:
    row = {name: float(np.nanmedian([getattr(r, name) for r in reaches])) for name in K.FIELDS}
    row["endpoint_spread"] = K.endpoint_spread(reaches, starts, targets, width_m)
    row.update(zip(spectrum_names(), _spectrum_shares(reaches)))
    return row


def person_statistics(folder: "str | Path", subjects: Sequence[int]) -> dict:
    """Per statistic (:data:`intent_assist.kinematics.FIELDS`,
    ``endpoint_spread`` and :func:`spectrum_names`), one value per person of
    ``subjects``: the median over their reaches (the spread over them)."""
    return _people(folder, subjects)[0]


def _people(folder: "str | Path", subjects: Sequence[int]) -> tuple:
    """``(person_statistics(...), every reach)``: the recordings read once."""
    import csv

    folder = Path(folder)
    with open(folder / "trials.csv", newline="") as f:
        rows = [r for r in csv.DictReader(f) if int(r["subject"]) in set(subjects)]
    reaches = K.mousetrap_reaches(folder, subjects)
    subject = np.array([int(r["subject"]) for r in rows])
    starts = np.zeros((len(rows), 2))
    targets = np.array([(float(r["goal_x_m"]), float(r["goal_y_m"])) for r in rows])
    scene = json.loads((folder / "scenes" / f"{rows[0]['stem']}.json").read_text())
    width = 2.0 * float(scene["targets"][0]["radius"])
    starts[:] = scene["origin"]
    table: dict = {}
    for s in sorted(set(subject)):
        keep = np.flatnonzero(subject == s)
        row = _person_row([reaches[i] for i in keep], starts[keep], targets[keep], width)
        for k, v in row.items():
            table.setdefault(k, []).append(v)
    return {k: np.asarray(v) for k, v in table.items()}, reaches


def simulated_reaches(subject: dict, geometry: Geometry, seeds: Sequence[int]) -> tuple:
    """``(reaches, starts, targets)``: one unassisted reach of ``subject`` (a
    dict of operator parameters) per seed in ``geometry``, from the start to
    the chosen button's acquisition."""
    scene = geometry.scene()
    x, y = geometry.offset_m
    buttons = [(x, y), (-x, y)]
    reaches, targets = [], []
    for seed in seeds:
        r = run_trial(scene, subject, "off", int(seed), record_steps=False)
        goal = int(r["goal"])
        reaches.append(K.trial_reach(r, buttons[goal], buttons[1 - goal]))
        targets.append(buttons[goal])
    return reaches, np.zeros((len(reaches), 2)), np.asarray(targets)


def _simulated_statistic(subject: dict, statistic: str, geometry: Geometry, seeds: Sequence[int]) -> float:
    reaches, starts, targets = simulated_reaches(subject, geometry, seeds)
    return _person_row(reaches, starts, targets, 2.0 * geometry.radius_m)[statistic]


def _invert(grid: np.ndarray, curve: np.ndarray, value: float) -> tuple:
    """The grid value where the curve first takes ``value`` (linear between
    grid points), and whether it never does: then the grid value whose
    curve value is nearest."""
    for i in range(len(grid) - 1):
        a, b = curve[i] - value, curve[i + 1] - value
        if a == 0.0 or a * b < 0.0 or (b == 0.0 and i == len(grid) - 2):
            return float(grid[i] + (grid[i + 1] - grid[i]) * a / (a - b)), False
    return float(grid[int(np.argmin(np.abs(curve - value)))]), True


@dataclass
class FitResult:
    """One fitted parameter."""

    parameter: str
    statistic: str
    people_percentiles: tuple
    grid: tuple
    curve: tuple
    lo: float
    hi: float
    clipped: tuple
    """Whether each percentile lies beyond the curve's reach."""

    @property
    def fitted(self) -> bool:
        """Whether the curve reaches at least one of the people's
        percentiles; otherwise the parameter is left as it was."""
        return not all(self.clipped)


def _fit_one(parameter: str, statistic: str, grid: Sequence[float], people: np.ndarray, fixed: dict,
             geometry: Geometry, seeds: Sequence[int]) -> FitResult:
    g = np.asarray(grid, dtype=np.float64)
    curve = np.array([_simulated_statistic({**fixed, parameter: float(v)}, statistic, geometry, seeds) for v in g])
    targets = np.nanpercentile(people, PERCENTILES)
    (p10, c10), (p90, c90) = (_invert(g, curve, float(t)) for t in targets)
    p10, p90 = min(p10, p90), max(p10, p90)
    # A uniform range whose 10th and 90th percentiles are p10 and p90.
    pad = (p90 - p10) / 8.0
    lo, hi = max(p10 - pad, g.min()), min(p90 + pad, g.max())
    return FitResult(parameter, statistic, tuple(float(t) for t in targets), tuple(g.tolist()), tuple(curve.tolist()),
                     float(lo), float(hi), (c10, c90))


def fit(folder: "str | Path", subjects: Sequence[int] = range(1, 31), *, seeds: Sequence[int] = range(SEEDS),
        log=None) -> tuple:
    """``(population, results)``: the population file's dict (the default
    population's ranges with :data:`FITTED`'s replaced, and the
    ``provenance``) and the :class:`FitResult` of the last pass."""
    from ._intent import subject_parameters

    people = person_statistics(folder, subjects)
    geometry = people_geometry(folder, subjects)
    fixed: dict = {}
    results: list = []
    for n in range(PASSES):
        results = []
        for parameter, statistic, grid in FITTED:
            r = _fit_one(parameter, statistic, grid, people[statistic], fixed, geometry, seeds)
            if r.fitted:
                fixed[parameter] = 0.5 * (r.lo + r.hi)
            else:
                fixed.pop(parameter, None)
            results.append(r)
            if log:
                log(f"pass {n + 1}: {parameter} [{r.lo:.4f}, {r.hi:.4f}] from {statistic} "
                    f"people p10/p90 {r.people_percentiles[0]:.4f}/{r.people_percentiles[1]:.4f}, "
                    f"curve {np.round(r.curve, 3).tolist()}{'' if r.fitted else ': beyond reach, not fitted'}")
    base = {**subject_parameters(None), **fixed}
    operator, _, _ = simulated_reaches(base, geometry, seeds)
    population = _population_dict(results, people, operator, geometry, subjects)
    return population, results


def _clip_note(r: FitResult) -> str:
    if not r.fitted:
        return (f" not fitted (people's p10-p90 {r.people_percentiles[0]:.3g}-{r.people_percentiles[1]:.3g}, "
                f"operator {min(r.curve):.3g}-{max(r.curve):.3g} over the grid)")
    ends = [name for name, c in zip(("p10", "p90"), r.clipped) if c]
    return f" ({' and '.join(ends)} beyond reach, clipped to the grid)" if ends else ""


def _median(reaches: Sequence[K.ReachStatistics], name: str) -> float:
    return float(np.nanmedian([getattr(r, name) for r in reaches]))


def _population_dict(results: Sequence[FitResult], people: dict, operator: Sequence[K.ReachStatistics],
                     geometry: Geometry, subjects: Sequence[int]) -> dict:
    from ._intent import population as named_population

    population = named_population("default")
    for r in results:
        if r.fitted:
            population[r.parameter] = {"lo": round(r.lo, 6), "hi": round(r.hi, 6), "spread": "Uniform"}
    who = f"mousetrap subjects {min(subjects)}-{max(subjects)}"
    fitted = "; ".join(f"{r.parameter} from the {r.statistic}" + _clip_note(r) for r in results)
    population["provenance"] = {
        "method": (f"intent_assist.operator_fit: quantile matching of per-person medians (p10, p90) on {who}, "
                   f"0.27 mm/px, two-button geometry offset ({geometry.offset_m[0]:.4f}, {geometry.offset_m[1]:.4f}) m, "
                   f"radius {geometry.radius_m:.4f} m; {fitted}; {PASSES} coordinate passes, {SEEDS} trials per grid value"),
        "devices": [
            {"name": "stylus", "peak_speed_mps": round(_median(operator, "peak_speed_mps"), 4),
             "movement_time_s": round(_median(operator, "movement_time_s"), 4),
             "source": "the fitted operator at the ranges' midpoints on the simulated haptic device, same geometry"},
            {"name": "mouse", "peak_speed_mps": round(float(np.median(people["peak_speed_mps"])), 4),
             "movement_time_s": round(float(np.median(people["movement_time_s"])), 4),
             "source": f"{who} (medians of per-person medians), cursor at 0.27 mm/px, 5-sample smoothing"},
        ],
    }
    return population


VALIDATED = K.FIELDS + ("endpoint_spread",) + tuple(spectrum_names())
"""The statistics compared in :func:`validate`: every scalar statistic of a
reach, the endpoint spread, and the spectrum's share in each PSD bin of
each stream (:func:`spectrum_names`)."""

TRIALS_PER_SUBJECT = 19
"""Reaches per simulated subject in :func:`validate`: as many as each
mousetrap person made."""


def _bootstrap_median(x: np.ndarray, rng: np.random.Generator, n: int) -> tuple:
    x = x[np.isfinite(x)]
    draws = np.median(rng.choice(x, size=(n, len(x))), axis=1)
    return float(np.median(x)), float(np.percentile(draws, 2.5)), float(np.percentile(draws, 97.5))


def operator_statistics(population, geometry: Geometry, *, n_subjects: int = 30, seed: int = 0,
                        trials: int = TRIALS_PER_SUBJECT) -> tuple:
    """``(table, reaches)``: per statistic of :data:`VALIDATED` one value per
    subject drawn from ``population`` (a name or a population dict) with
    ``seed``, as :func:`person_statistics` gives one per person, over
    ``trials`` unassisted reaches each (trial seeds 0..trials-1) in
    ``geometry``; and every reach."""
    from ._intent import draw_subjects

    table: dict = {}
    every: list = []
    for subject in draw_subjects(population, seed=seed, n=n_subjects):
        reaches, starts, targets = simulated_reaches(subject, geometry, range(trials))
        every.extend(reaches)
        for k, v in _person_row(reaches, starts, targets, 2.0 * geometry.radius_m).items():
            table.setdefault(k, []).append(v)
    return {k: np.asarray(v) for k, v in table.items()}, every


def validate(folder: "str | Path", subjects: Sequence[int], populations: Sequence[str] = ("people", "default"), *,
             n_subjects: int = 30, seed: int = 0, bootstrap: int = 2000) -> dict:
    """The people of ``subjects`` against subjects drawn from each of
    ``populations`` in the people's geometry, statistic by statistic: per
    statistic the people's median over persons with its 95 % bootstrap
    interval (resampling persons) and the 95 % range of the persons' values
    (2.5th to 97.5th percentile); per population the same over its drawn
    subjects, whether its median lies inside the people's range, and the
    two-sample ROC AUC of telling its reaches from the people's
    (:func:`intent_assist.kinematics.two_sample_auc`, every feature set)."""
    rng = np.random.default_rng(seed)
    people, people_reaches = _people(folder, subjects)
    geometry = people_geometry(folder, subjects)
    out: dict = {"subjects": list(subjects), "people": {}, "populations": {}}
    for name in VALIDATED:
        x = people[name]
        lo, hi = np.nanpercentile(x, [2.5, 97.5])
        m, mlo, mhi = _bootstrap_median(x, rng, bootstrap)
        out["people"][name] = {"median": m, "ci": [mlo, mhi], "range95": [float(lo), float(hi)]}
    for name in populations:
        # A name of intent_assist.population, or a population file.
        population = json.loads(Path(name).read_text()) if Path(name).is_file() else name
        table, reaches = operator_statistics(population, geometry, n_subjects=n_subjects, seed=seed)
        rows = {}
        for stat in VALIDATED:
            m, mlo, mhi = _bootstrap_median(table[stat], rng, bootstrap)
            lo, hi = out["people"][stat]["range95"]
            rows[stat] = {"median": m, "ci": [mlo, mhi], "inside": bool(lo <= m <= hi)}
        auc = {f: K.two_sample_auc(people_reaches, reaches, features=f) for f in K.FEATURE_SETS}
        out["populations"][name] = {"statistics": rows, "auc": auc}
    return out


def _one_target_scene(distance_m: float, radius_m: float) -> Scene:
    return Scene.from_json(json.dumps({
        "units": "m", "origin": [0.0, 0.0], "home_radius": radius_m, "home_dwell": 0.5,
        "end_effector_radius": 0.0005, "obstacles": [],
        "targets": [{"name": "target", "center": [distance_m, 0.0], "radius": radius_m, "dwell": 0.5}]}))


def validate_gofitts(folder: "str | Path", populations: Sequence[str] = ("people", "default"), *,
                     n_subjects: int = 12, seed: int = 0, bootstrap: int = 2000) -> dict:
    """The GoFitts person (one person, not fitted: a check of the fit on
    another task) against subjects drawn from each of ``populations``: each
    drawn subject reaches once in every amplitude × width condition of the
    trace (a target at the amplitude, of the width's radius, the 0.5 s
    dwell; trial seed = its index), at the trace's 0.25 mm per pixel. Per
    statistic the person's median over reaches with a 95 % bootstrap
    interval (resampling reaches) and the 95 % range of their reaches; per
    population the same and whether its median lies inside; the endpoint
    spread (SD / W along the reach) per width; the two-sample AUC."""
    from .people.gofitts import PX_SIZE_M
    from ._intent import draw_subjects

    rng = np.random.default_rng(seed)
    person, rows = K.gofitts_reaches(folder)
    conditions = sorted({(float(r["a_px"]), float(r["w_px"])) for r in rows})
    widths = sorted({w for _, w in conditions})

    def table(reaches: Sequence[K.ReachStatistics]) -> dict:
        return {name: np.array([getattr(r, name) for r in reaches], dtype=np.float64) for name in K.FIELDS}

    def spread(reaches: Sequence[K.ReachStatistics], starts: np.ndarray, targets: np.ndarray, w: np.ndarray) -> dict:
        return {f"{wpx * PX_SIZE_M * 1e3:g} mm": K.endpoint_spread([r for r, k in zip(reaches, w == wpx) if k],
                                                                 starts[w == wpx], targets[w == wpx], wpx * PX_SIZE_M)
                for wpx in widths}

    starts = np.array([json.loads((Path(folder) / "scenes" / f"{r['stem']}.json").read_text())["origin"] for r in rows])
    targets = np.array([(float(r["goal_x_m"]), float(r["goal_y_m"])) for r in rows])
    w = np.array([float(r["w_px"]) for r in rows])
    p = table(person)
    out: dict = {"person": {}, "person_spread": spread(person, starts, targets, w), "populations": {}}
    for name in K.FIELDS:
        lo, hi = np.nanpercentile(p[name], [2.5, 97.5])
        m, mlo, mhi = _bootstrap_median(p[name], rng, bootstrap)
        out["person"][name] = {"median": m, "ci": [mlo, mhi], "range95": [float(lo), float(hi)]}
    for pop in populations:
        population = json.loads(Path(pop).read_text()) if Path(pop).is_file() else pop
        reaches, ws = [], []
        for subject in draw_subjects(population, seed=seed, n=n_subjects):
            for k, (a_px, w_px) in enumerate(conditions):
                scene = _one_target_scene(a_px * PX_SIZE_M, 0.5 * w_px * PX_SIZE_M)
                r = run_trial(scene, subject, "off", k, record_steps=False)
                reaches.append(K.trial_reach(r, (a_px * PX_SIZE_M, 0.0)))
                ws.append(w_px)
        o = table(reaches)
        rows_out = {}
        for stat in K.FIELDS:
            m, mlo, mhi = _bootstrap_median(o[stat], rng, bootstrap)
            lo, hi = out["person"][stat]["range95"]
            rows_out[stat] = {"median": m, "ci": [mlo, mhi], "inside": bool(lo <= m <= hi)}
        ws_a = np.asarray(ws)
        op_targets = np.array([(a * PX_SIZE_M, 0.0) for _ in range(n_subjects) for a, _ in conditions])
        out["populations"][pop] = {
            "statistics": rows_out,
            "spread": spread(reaches, np.zeros((len(reaches), 2)), op_targets, ws_a),
            "auc": {f: K.two_sample_auc(person, reaches, features=f) for f in K.FEATURE_SETS},
        }
    return out


TRAINING_SUBJECTS = POPULATION_TRAINING_SUBJECTS
"""Subjects drawn for :func:`train_on_population`: as many as the paper's
(the one default, ``intent_sim::experiment::POPULATION_TRAINING_SUBJECTS``)."""


def train_on_population(population="people", *, seed: int = 0, n_subjects: int = TRAINING_SUBJECTS,
                        quick: bool = False, sample_velocity: str = "device"):
    """``(summary, model)``: the experiment of ``seed`` (``intent demo``'s,
    :func:`intent_assist.run_experiment`) with its training subjects drawn
    from ``population`` (``n_subjects`` with ``seed``) in place of the four
    paper subjects, and the deployed model it trains: a model trained in
    simulation on the population, to score on people without retraining
    (``quick``: the reduced run of ``intent demo --quick``;
    ``sample_velocity``: the deploy setting, ``"positions"`` to train on the
    velocity differentiated from the positions, as a device reporting poses
    gives it). With the device's velocity it trains the model of ``intent
    train --sim --population POPULATION --seed SEED`` (the same file)."""
    from ._intent import draw_subjects, run_experiment

    subjects = draw_subjects(population, seed=seed, n=n_subjects)
    return run_experiment(seed=seed, quick=quick, subjects=subjects, return_model=True,
                          deploy={"sample_velocity": sample_velocity})


def _print_validation(v: dict, statistics: Sequence[str] = VALIDATED) -> None:
    names = list(v["populations"])
    head = f"{'statistic':<22} {'people: median [95 % CI], range':>46}"
    print(head + "".join(f" {n + ': median [95 % CI]':>34}" for n in names))
    for stat in statistics:
        p = v["people"][stat]
        cell = f"{p['median']:.3f} [{p['ci'][0]:.3f}, {p['ci'][1]:.3f}], {p['range95'][0]:.3f}-{p['range95'][1]:.3f}"
        line = f"{stat:<22} {cell:>46}"
        for n in names:
            o = v["populations"][n]["statistics"][stat]
            mark = "inside" if o["inside"] else "OUT"
            line += f" {o['median']:10.3f} [{o['ci'][0]:.3f}, {o['ci'][1]:.3f}] {mark:>6}"
        print(line)
    for n in names:
        aucs = ", ".join(f"{a:.3f} on {f}" for f, a in v["populations"][n]["auc"].items())
        print(f"{n}: telling its reaches from the people's (ROC AUC, 0.5 = indistinguishable): {aucs}")


def _main(argv: Optional[Sequence[str]] = None) -> None:
    import argparse
    import sys

    from .people.bench import parse_subjects

    ap = argparse.ArgumentParser(prog="python -m intent_assist.operator_fit", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    f = sub.add_parser("fit", help="fit the population to people and write its file")
    f.add_argument("mousetrap", help="an imported mousetrap folder (python -m intent_assist.people import mousetrap)")
    f.add_argument("--subjects", default="1-30", help="people fitted to (default the tuning people 1-30)")
    f.add_argument("--out", required=True, help="the population file to write (JSON)")
    v = sub.add_parser("validate", help="compare populations with people, statistic by statistic")
    v.add_argument("mousetrap", help="an imported mousetrap folder")
    v.add_argument("--subjects", default="31-60", help="people compared with (default the evaluation people 31-60)")
    v.add_argument("--populations", default="people,default", help="comma-separated population names or files")
    v.add_argument("--gofitts", help="also an imported GoFitts folder (python -m intent_assist.people import gofitts)")
    v.add_argument("--json", help="also write the figures here")
    t = sub.add_parser("train", help="train the deployed model in simulation on subjects of a population")
    t.add_argument("--population", default="people", help="a population name or file (default people)")
    t.add_argument("--seed", type=int, default=0, help="experiment seed (default 0, a tuning seed)")
    t.add_argument("--sample-velocity", choices=("device", "positions"), default="device",
                   help="the recognition samples' velocity: the simulator's, or differentiated positions")
    t.add_argument("--out", required=True, help="the model file to write")
    a = ap.parse_args(argv)
    if a.command == "train":
        pop = json.loads(Path(a.population).read_text()) if Path(a.population).is_file() else a.population
        summary, model = train_on_population(pop, seed=a.seed, sample_velocity=a.sample_velocity)
        model.save(a.out)
        print(f"online accuracy of the trained system on its own subjects' held-out trials: "
              f"{summary['online']['accuracy']:.3f}")
        return
    if a.command == "fit":
        population, _ = fit(a.mousetrap, parse_subjects(a.subjects), log=lambda m: print(m, file=sys.stderr, flush=True))
        Path(a.out).write_text(json.dumps(population, indent=2) + "\n")
        print(json.dumps(population["provenance"], indent=2))
        return
    result = validate(a.mousetrap, parse_subjects(a.subjects), a.populations.split(","))
    _print_validation(result)
    if a.gofitts:
        result["gofitts"] = validate_gofitts(a.gofitts, a.populations.split(","))
        print("\nGoFitts (one person, not fitted; reaches pooled over the 9 conditions):")
        _print_validation({**result["gofitts"], "people": result["gofitts"]["person"]}, K.FIELDS)
        for name, entry in [("person", result["gofitts"]["person_spread"])] + [
                (n, e["spread"]) for n, e in result["gofitts"]["populations"].items()]:
            print(f"endpoint SD / W, {name}: " + ", ".join(f"{v:.2f} at W = {k}" for k, v in entry.items()))
    if a.json:
        Path(a.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    _main()
