"""Studies: experiment sweeps and batch replay/eval on a ``dask.distributed``
cluster (``intent study``). Needs the ``[study]`` extra
(``pip install 'intent-assist[study]'``: dask[distributed], bokeh for the
dashboard, pandas, pyarrow;
matplotlib for the figures, tqdm for a nicer progress bar).

    from intent_assist import study
    df = study.run({"seeds": [3, 4], "quick": True})        # two rows
    df = study.run("grid.json", out="results.parquet")       # resumable
    python -m intent_assist.study grid.json --out results.parquet [--scheduler tcp://host:8786] [--workers N]

Grid schema (a dict, or a ``.json`` / ``.yaml`` / ``.yml`` file holding one;
YAML needs PyYAML). Every axis takes one value or a list; the runs are the
cross product, in the order seeds x scenes x subjects x quick x settings:

``seeds``
    experiment seeds (int, or ``"A-B"`` for the inclusive range); default ``[0]``.
``scenes``
    ``"paper"`` (the paper's task, the default), a scene file path (relative
    paths are resolved against the grid file's folder, else the current
    one), ``"random:S"`` (the random scene of scene seed S, as one run of
    ``intent demo --random-scenes``) or ``"random:A-B"`` (scene seeds A..B).
``subjects``
    ``"paper"`` (the four subjects, the default) or ``"new:N"`` (train on
    the four, test and assist with N new subjects drawn with the seed,
    ``--new-subjects N``).
``quick``
    bool (default ``False``): ``intent demo --quick``.
``settings``
    ``{name: value or [values]}``, crossed like the axes. ``paper`` (bool,
    the paper's own system in the loop, ``intent demo --paper``), or the
    field path of a deployed-system setting in the settings JSON of
    :func:`sim.deploy_settings <intent_assist.sim.deploy_settings>`, e.g.
    ``"assistance.fixture_stiffness": [200, 500]`` (N/m),
    ``"train.recognizer.hysteresis_s"`` (s), ``"train.codebook_size"``,
    ``"context": ["learned", "none"]``; each run passes its values to
    ``run_experiment(deploy=...)`` (``intent demo --set PATH=VALUE``).
    Values are numbers, strings, bools or null. A name that is no setting,
    or a value of the wrong type or out of range, is refused when the grid
    is expanded, naming the field.

Each run is keyed by a stable hash (:func:`run_key`) of its settings (plus
the content digest of a scene file), so a re-run with ``out`` skips the runs
already in the Parquet file with ``status == "ok"``; failed runs are retried
(``retry_failed=False`` keeps them). A run that raises is recorded with
``status="error"`` and its ``error``; it never aborts the study. Rows are
flushed to ``<out>.parts/`` as they finish, so a killed worker, a
``client.restart()`` or a killed driver loses no finished run; the next
:func:`run` folds the parts into ``out``.

The result is one pandas DataFrame, one row per run: ``key``, the settings
(``seed``, ``scene``, ``subjects``, ``quick``, each setting), ``status``,
``error``, ``wall_s``, ``worker``, the headline metrics (see
:func:`headline`: online accuracy with its 95 % CI, latency, the mean over
subjects of the path-error and time reductions and each subject's with CI,
the recognition-table accuracies) and ``summary_json``, the full summary of
``sim.run_experiment`` (``json.loads`` gives it back). With ``out`` it is
written as Parquet, and a figure per axis with more than one value
(``<out stem>.<axis>.png``: each headline reduction and the online accuracy
against the axis) beside it. The figures plot :func:`summarize`: per axis
value, the mean over the runs with a 95 % Student-t interval of that mean
(over the runs, n - 1 degrees of freedom), or the run's own 95 % interval
where a value has a single run.

Scaling: each run is one task on a worker with one Dask thread; the
experiment's own rayon pool is sized by ``RAYON_NUM_THREADS`` to the
worker's share of the cores (cores // workers, at least 1). The default
cluster has one worker per core, so with more runs than cores every core
runs one run at a time and the wall time is about runs x (one
single-threaded run) / cores. With more cores than runs, use fewer workers
(``workers=runs``) so each run's rayon pool gets several cores; a run's
inner parallelism is bounded by its trials, so the speed-up per run is
below linear. On a remote cluster start the workers with
``--nthreads 1`` and ``RAYON_NUM_THREADS`` set to cores per worker.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import math
import os
import socket
import sys
import time
import warnings
from pathlib import Path
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

__all__ = [
    "load_grid",
    "expand",
    "run_key",
    "headline",
    "summarize",
    "t_quantile_975",
    "deploy_overrides",
    "run",
    "replay_many",
    "eval_many",
    "make_client",
    "main",
]

GridLike = Union[Mapping[str, Any], str, "os.PathLike[str]"]

#: Settings of the ``settings`` axis that are ``sim.run_experiment``
#: keywords; every other name is a deploy setting's field path.
SETTINGS = {"paper": bool}

_AXES = ("seeds", "scenes", "subjects", "quick", "settings")

#: The spec entries that are not settings.
_FIXED = ("seed", "scene", "subjects", "quick", "key")

#: z of a two-sided 95 % normal interval.
_Z95 = 1.959963984540054


# --- grid --------------------------------------------------------------------


def load_grid(grid: GridLike) -> Tuple[Dict[str, Any], Path]:
    """The grid dict and the folder relative scene paths resolve against."""
    if isinstance(grid, Mapping):
        return dict(grid), Path.cwd()
    path = Path(grid)
    text = path.read_text()
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            import yaml  # type: ignore
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("a YAML grid needs PyYAML (pip install pyyaml); or use JSON") from e
        data = yaml.safe_load(text)
    else:
        data = json.loads(text)
    if not isinstance(data, dict):
        raise ValueError(f"{path}: a grid is an object of axes, not {type(data).__name__}")
    return data, path.resolve().parent


def _as_list(v: Any) -> List[Any]:
    return list(v) if isinstance(v, (list, tuple)) else [v]


def _range(text: str, what: str) -> List[int]:
    a, sep, b = text.partition("-")
    try:
        lo = int(a)
        hi = int(b) if sep else lo
    except ValueError:
        raise ValueError(f"{what}: `{text}` is not an integer or an A-B range") from None
    if hi < lo:
        raise ValueError(f"{what}: empty range `{text}`")
    return list(range(lo, hi + 1))


def _seeds(v: Any) -> List[int]:
    out: List[int] = []
    for s in _as_list(v):
        if isinstance(s, bool):
            raise ValueError(f"seeds: `{s}` is not an integer")
        if isinstance(s, int):
            out.append(s)
        elif isinstance(s, str):
            out.extend(_range(s, "seeds"))
        else:
            raise ValueError(f"seeds: `{s!r}` is not an integer")
    return out


def _scenes(v: Any, base: Path) -> List[str]:
    out: List[str] = []
    for s in _as_list(v):
        if not isinstance(s, str):
            raise ValueError(f"scenes: `{s!r}` is not a string")
        if s in ("paper", "default"):
            out.append("paper")
        elif s.startswith("random:"):
            out.extend(f"random:{k}" for k in _range(s[len("random:"):], "scenes"))
        else:
            p = Path(s)
            out.append(str(p if p.is_absolute() else (base / p)))
    return out


def _subjects(v: Any) -> List[str]:
    out: List[str] = []
    for s in _as_list(v):
        if s == "paper":
            out.append("paper")
        elif isinstance(s, str) and s.startswith("new:") and s[4:].isdigit() and int(s[4:]) > 0:
            out.append(f"new:{int(s[4:])}")
        else:
            raise ValueError(f'subjects: `{s!r}` is neither "paper" nor "new:N" (N > 0)')
    return out


def expand(grid: GridLike) -> List[Dict[str, Any]]:
    """The runs of a grid, in order, each a dict of its settings and ``key``."""
    g, base = load_grid(grid)
    unknown = sorted(set(g) - set(_AXES))
    if unknown:
        raise ValueError(f"unknown grid axis {unknown}; the axes are {list(_AXES)}")
    seeds = _seeds(g.get("seeds", [0]))
    scenes = _scenes(g.get("scenes", ["paper"]), base)
    subjects = _subjects(g.get("subjects", ["paper"]))
    quick = _as_list(g.get("quick", False))
    if not all(isinstance(q, bool) for q in quick):
        raise ValueError(f"quick: {quick!r} is not a bool or a list of bools")
    settings = g.get("settings", {}) or {}
    if not isinstance(settings, Mapping):
        raise ValueError("settings: an object of {name: value or [values]}")
    names = sorted(settings)
    for n in names:
        if not isinstance(n, str) or not n or n in _FIXED:
            raise ValueError(f"settings: `{n!r}` is not a setting name (`paper` or a deploy setting's field path)")
        for val in _as_list(settings[n]):
            if n in SETTINGS:
                if not isinstance(val, SETTINGS[n]):
                    raise ValueError(f"settings.{n}: `{val!r}` is not a {SETTINGS[n].__name__}")
            elif not (val is None or isinstance(val, (bool, int, float, str))):
                raise ValueError(
                    f"settings.{n}: `{val!r}` is not a number, string, bool or null; give an object's "
                    f"fields by their own paths (e.g. assistance.target_field.stiffness)")
    combos = list(itertools.product(*[_as_list(settings[n]) for n in names])) or [()]
    runs = []
    for seed, scene, subj, q, combo in itertools.product(seeds, scenes, subjects, quick, combos):
        spec: Dict[str, Any] = {"seed": seed, "scene": scene, "subjects": subj, "quick": q}
        spec.update(dict(zip(names, combo)))
        spec["key"] = run_key(spec)
        runs.append(spec)
    _check_deploy(runs)
    return runs


def deploy_overrides(spec: Mapping[str, Any]) -> Dict[str, Any]:
    """The deploy settings of a run (its settings other than ``paper``), by field path."""
    return {k: v for k, v in spec.items() if k not in _FIXED and k not in SETTINGS}


def _check_deploy(runs: List[Dict[str, Any]]) -> None:
    """Each distinct set of deploy overrides, merged by the extension as the
    run will merge it, so that a bad name or value fails before anything runs."""
    seen = set()
    for spec in runs:
        deploy = deploy_overrides(spec)
        if not deploy:
            continue
        probe = (bool(spec["quick"]), bool(spec.get("paper", False)), json.dumps(deploy, sort_keys=True))
        if probe in seen:
            continue
        seen.add(probe)
        from . import sim

        try:
            sim.deploy_settings(deploy, quick=probe[0], paper=probe[1])
        except ValueError as e:
            raise ValueError(f"settings {deploy}: {e}") from None


def _file_digest(path: str) -> Optional[str]:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def run_key(spec: Mapping[str, Any]) -> str:
    """Stable hash (16 hex digits) of a run's settings: sha256 of their
    canonical JSON, with a scene file's content digest (``None`` while the
    file cannot be read, so a run re-keys once the file appears)."""
    s = {k: v for k, v in spec.items() if k != "key"}
    scene = s.get("scene", "paper")
    if scene != "paper" and not str(scene).startswith("random:"):
        s["scene_sha256"] = _file_digest(scene)
    text = json.dumps(s, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def experiment_kwargs(spec: Mapping[str, Any]) -> Dict[str, Any]:
    """The ``sim.run_experiment`` keyword arguments of a run (the serial equivalent)."""
    from . import sim

    kw: Dict[str, Any] = {"seed": int(spec["seed"]), "quick": bool(spec["quick"])}
    scene = spec["scene"]
    if scene.startswith("random:"):
        kw["random_scene"] = int(scene[len("random:"):])
    elif scene != "paper":
        kw["scene"] = sim.Scene.from_file(scene)
    if spec["subjects"] != "paper":
        kw["new_subjects"] = int(spec["subjects"][4:])
    for n in SETTINGS:
        if n in spec:
            kw[n] = spec[n]
    deploy = deploy_overrides(spec)
    if deploy:
        kw["deploy"] = deploy
    return kw


# --- metrics -----------------------------------------------------------------


def _num(v: Any) -> float:
    return float("nan") if v is None else float(v)


def _ci(prefix: str, ci: Any, row: Dict[str, float]) -> None:
    lo, hi = (ci if isinstance(ci, (list, tuple)) and len(ci) == 2 else (None, None))
    row[prefix + "_ci_lo"] = _num(lo)
    row[prefix + "_ci_hi"] = _num(hi)


def _mean_ci(m: str, cis: List[Any], row: Dict[str, float]) -> None:
    """``<m>_ci_lo``/``_ci_hi`` of the mean over subjects ``row[m]``: each
    subject's 95 % bootstrap interval read as a normal one (standard error
    half-width / 1.96), the subjects' trials being independent, so the
    mean's standard error is sqrt(sum se^2) / n; one subject keeps its own
    interval. NaN when a subject has none (the oracle's path error)."""
    ok = [c for c in cis if isinstance(c, (list, tuple)) and len(c) == 2 and None not in c]
    if not cis or len(ok) != len(cis) or math.isnan(row[m]):
        row[m + "_ci_lo"] = row[m + "_ci_hi"] = float("nan")
        return
    if len(ok) == 1:
        _ci(m, ok[0], row)
        return
    se = math.sqrt(sum(((hi - lo) / (2 * _Z95)) ** 2 for lo, hi in ok)) / len(ok)
    row[m + "_ci_lo"] = row[m] - _Z95 * se
    row[m + "_ci_hi"] = row[m] + _Z95 * se


def headline(summary: Mapping[str, Any]) -> Dict[str, float]:
    """The headline numbers of a ``run_experiment`` summary, flat:
    ``online_accuracy`` (+ ``_ci_lo``/``_ci_hi``), ``latency_median_ms``,
    ``latency_p90_ms``, ``path_error_reduction_pct``, ``time_reduction_pct``
    and the oracle's (means over subjects, with ``_ci_lo``/``_ci_hi``: the
    subjects' intervals combined, see ``_mean_ci``), per subject
    ``s<id>_...`` with the CIs the summary has, and
    ``table_<codebook>_<train>_accuracy``."""
    row: Dict[str, float] = {}
    online = summary.get("online") or {}
    row["online_accuracy"] = _num(online.get("accuracy"))
    _ci("online_accuracy", online.get("accuracy_ci95"), row)
    lat = summary.get("latency_ms") or {}
    row["latency_median_ms"] = _num(lat.get("median"))
    row["latency_p90_ms"] = _num(lat.get("p90"))
    subjects = (summary.get("assistance") or {}).get("subjects") or []
    metrics = ("path_error_reduction_pct", "time_reduction_pct",
               "oracle_path_error_reduction_pct", "oracle_time_reduction_pct")
    for m in metrics:
        vals = [s.get(m) for s in subjects if s.get(m) is not None]
        row[m] = float(sum(vals) / len(vals)) if vals else float("nan")
        _mean_ci(m, [s.get(m.replace("_pct", "_ci95")) for s in subjects], row)
    for s in subjects:
        p = f"s{s.get('id')}_"
        for m in metrics:
            row[p + m] = _num(s.get(m))
            ci_name = m.replace("_pct", "_ci95")
            if ci_name in s:
                _ci(p + m, s.get(ci_name), row)
        assisted = s.get("assisted") or {}
        row[p + "assisted_recognition_accuracy"] = _num(assisted.get("recognition_accuracy"))
    for cb, by_train in sorted((summary.get("recognition") or {}).items()):
        for train, r in sorted(by_train.items()):
            row[f"table_{cb}_{train}_accuracy"] = _num(r.get("accuracy"))
    return row


# --- tasks (run on the workers) ----------------------------------------------


def _jsonable(o: Any) -> Any:
    """numpy arrays and scalars (replay results hold arrays) as lists and numbers."""
    if hasattr(o, "tolist"):
        return o.tolist()
    raise TypeError(f"Object of type {type(o).__name__} is not JSON serializable")


def dumps(obj: Any) -> str:
    """The ``summary_json`` text of a result: sorted keys, arrays as lists,
    floats as their shortest round-trip repr (``json.loads`` gives back the
    same numbers, bit for bit)."""
    return json.dumps(obj, sort_keys=True, default=_jsonable)


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _run_one(spec: Dict[str, Any]) -> Dict[str, Any]:
    """One experiment run; never raises (an error becomes the row's ``error``)."""
    row: Dict[str, Any] = dict(spec)
    row.update(status="ok", error=None, worker=_worker_name(),
               rayon_threads=os.environ.get("RAYON_NUM_THREADS"))
    t0 = time.perf_counter()
    try:
        from . import sim

        summary = sim.run_experiment(**experiment_kwargs(spec))
        row.update(headline(summary))
        row["summary_json"] = dumps(summary)
    except Exception as e:  # noqa: BLE001 - recorded, not raised
        row.update(status="error", error=f"{type(e).__name__}: {e}", summary_json=None)
    row["wall_s"] = time.perf_counter() - t0
    return row


def _load_model(model: Any) -> Any:
    from ._intent import IntentModel

    if model is None or isinstance(model, IntentModel):
        return model
    if isinstance(model, dict) and "model_json" in model:
        return IntentModel(model["model_json"])
    return IntentModel.load(str(model))


def _load_scene(scene: Any) -> Any:
    from ._intent import Scene

    if scene is None or isinstance(scene, Scene):
        return scene
    if isinstance(scene, dict) and "scene_json" in scene:
        return Scene.from_json(scene["scene_json"])
    return Scene.from_file(str(scene))


def _portable(kind: str, obj: Any) -> Any:
    """Models and scenes go to the workers as JSON text (or their path)."""
    if obj is None or isinstance(obj, (str, os.PathLike)):
        return None if obj is None else str(obj)
    return {f"{kind}_json": obj.to_json()}


def _replay_one(path: str, options: Dict[str, Any]) -> Dict[str, Any]:
    row: Dict[str, Any] = {"path": path, "status": "ok", "error": None, "worker": _worker_name()}
    t0 = time.perf_counter()
    try:
        from . import mcap

        opts = dict(options)
        opts["model"] = _load_model(opts.get("model"))
        opts["scene"] = _load_scene(opts.get("scene"))
        r = mcap.replay(path, **opts)
        for k in ("samples", "duration_s", "switches", "accuracy", "messages_read"):
            v = r.get(k)
            row[k] = _num(v) if not isinstance(v, (dict, list)) else float("nan")
        row["summary_json"] = dumps(r)
    except Exception as e:  # noqa: BLE001
        row.update(status="error", error=f"{type(e).__name__}: {e}", summary_json=None)
    row["wall_s"] = time.perf_counter() - t0
    return row


def _eval_one(paths: List[str], options: Dict[str, Any]) -> Dict[str, Any]:
    row: Dict[str, Any] = {"paths": json.dumps(paths), "status": "ok", "error": None, "worker": _worker_name()}
    t0 = time.perf_counter()
    try:
        from . import eval as ev

        opts = dict(options)
        model = _load_model(opts.pop("model", None))
        if model is None and opts.get("group_by"):
            r = ev.cross_validate(paths, **opts)
        else:
            r = ev.evaluate(paths, model=model, **opts)
        acc = r.get("accuracy") or {}
        row["accuracy"] = _num(acc.get("value") if isinstance(acc, dict) else acc)
        ci = acc.get("ci95") if isinstance(acc, dict) else None
        _ci("accuracy", ci, row)
        row["summary_json"] = dumps(r)
    except Exception as e:  # noqa: BLE001
        row.update(status="error", error=f"{type(e).__name__}: {e}", summary_json=None)
    row["wall_s"] = time.perf_counter() - t0
    return row


# --- cluster -----------------------------------------------------------------


def make_client(workers: Optional[int] = None, scheduler: Optional[str] = None, *, quiet: bool = False) -> Any:
    """A ``dask.distributed`` Client: to ``scheduler`` if given, else a
    ``LocalCluster`` of ``workers`` processes (default one per core) on
    127.0.0.1 with one thread each, each worker's rayon pool sized to its
    share of the cores through ``RAYON_NUM_THREADS`` (set in the worker's
    environment before it imports the extension)."""
    from dask.distributed import Client, LocalCluster  # type: ignore

    if scheduler:
        client = Client(scheduler)
    else:
        cores = os.cpu_count() or 1
        n = workers or cores
        share = str(max(1, cores // n))
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
            dashboard_address="127.0.0.1:0", env={"RAYON_NUM_THREADS": share},
        )
        client = Client(cluster)
        client._intent_owns_cluster = True  # type: ignore[attr-defined]
    if not quiet:
        print(f"dask dashboard: {client.dashboard_link}", file=sys.stderr)
    return client


def _close(client: Any) -> None:
    if getattr(client, "_intent_owns_cluster", False):
        cluster = client.cluster
        client.close()
        cluster.close()


class _Progress:
    """tqdm when installed, else a one-line bar with ETA on stderr."""

    def __init__(self, total: int, desc: str, enabled: bool) -> None:
        self.total, self.n, self.t0, self.enabled = total, 0, time.monotonic(), enabled
        self.bar = None
        if enabled:
            try:
                from tqdm import tqdm  # type: ignore

                self.bar = tqdm(total=total, desc=desc, unit="run", file=sys.stderr)
            except ImportError:
                self._draw()

    def _draw(self) -> None:
        el = time.monotonic() - self.t0
        eta = el / self.n * (self.total - self.n) if self.n else float("nan")
        w = 30
        fill = int(w * self.n / self.total) if self.total else w
        eta_s = "?" if math.isnan(eta) else f"{eta:.0f}s"
        print(f"\r[{'#' * fill}{'.' * (w - fill)}] {self.n}/{self.total} elapsed {el:.0f}s eta {eta_s}",
              end="", file=sys.stderr, flush=True)

    def update(self) -> None:
        self.n += 1
        if self.bar is not None:
            self.bar.update(1)
        elif self.enabled:
            self._draw()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr)


# --- persistence -------------------------------------------------------------


def _parts_dir(out: Path) -> Path:
    return out.with_name(out.name + ".parts")


def _read_existing(out: Optional[Path]) -> Any:
    """The rows in ``out`` and its unfolded parts (later parts win per key)."""
    import pandas as pd  # type: ignore

    frames = []
    if out is not None:
        if out.exists():
            frames.append(pd.read_parquet(out))
        parts = _parts_dir(out)
        if parts.is_dir():
            for p in sorted(parts.glob("*.parquet"), key=lambda p: p.stat().st_mtime):
                try:
                    frames.append(pd.read_parquet(p))
                except Exception:  # a part cut short by a killed driver
                    warnings.warn(f"skipping unreadable part {p}")
    if not frames:
        return pd.DataFrame()
    df = pd.concat(frames, ignore_index=True)
    key = "key" if "key" in df.columns else None
    return df.drop_duplicates(subset=key, keep="last") if key else df


def _write_parquet(df: Any, path: Path) -> None:
    tmp = path.with_name(path.name + ".tmp")
    df.to_parquet(tmp, index=False)
    os.replace(tmp, path)


def _fold(out: Path, df: Any) -> None:
    _write_parquet(df, out)
    parts = _parts_dir(out)
    if parts.is_dir():
        for p in parts.glob("*"):
            p.unlink()
        parts.rmdir()


def _gather(client: Any, fn: Any, items: List[Tuple[str, tuple]], out: Optional[Path], desc: str,
            progress: bool) -> Tuple[List[Dict[str, Any]], int]:
    """Runs ``fn(*args)`` for each ``(key, args)``; rows as they finish, each
    flushed to ``<out>.parts/``; returns the rows and how many did not finish."""
    import pandas as pd  # type: ignore
    from dask.distributed import as_completed  # type: ignore

    if not items:
        return [], 0
    # Task keys name the run (the dashboard shows them) and this call, so that
    # a retried run is computed again rather than taken from an older future.
    token = os.urandom(4).hex()
    futures = [client.submit(fn, *args, key=f"intent-{desc}-{key}-{token}", pure=False) for key, args in items]
    by_task = {f.key: (key, args) for f, (key, args) in zip(futures, items)}
    parts = _parts_dir(out) if out is not None else None
    if parts is not None:
        parts.mkdir(parents=True, exist_ok=True)
    bar = _Progress(len(futures), desc, progress)
    rows: List[Dict[str, Any]] = []
    lost = 0
    try:
        for fut in as_completed(futures):
            try:
                row = fut.result()
            except Exception as e:  # noqa: BLE001
                name = type(e).__name__
                if name in ("CancelledError", "FutureCancelledError") or fut.status == "cancelled":
                    lost += 1
                    continue
                key, args = by_task[fut.key]
                row = {"key": key, "status": "error", "error": f"{name}: {e}", "summary_json": None}
                spec = args[0]
                if isinstance(spec, dict):
                    row = {**spec, **row}
            rows.append(row)
            if parts is not None:
                _write_parquet(pd.DataFrame([row]), parts / f"{row.get('key', len(rows))}.parquet")
            bar.update()
    finally:
        bar.close()
    return rows, lost


# --- studies -----------------------------------------------------------------


def run(grid: GridLike, client: Any = None, out: Optional[Union[str, "os.PathLike[str]"]] = None, *,
        workers: Optional[int] = None, scheduler: Optional[str] = None, retry_failed: bool = True,
        progress: bool = True, figures: bool = True) -> Any:
    """Runs a grid (see the module docs) on ``client`` (default: a
    :func:`make_client` cluster, closed afterwards) and returns the
    DataFrame of its runs, in grid order. With ``out`` (a ``.parquet``
    path) the runs already there are skipped, new rows are flushed as they
    finish and the table and the figures are written. Runs cut off by a
    restarted or lost cluster are left out with a warning: re-run to finish them."""
    import pandas as pd  # type: ignore

    specs = expand(grid)
    outp = Path(out) if out is not None else None
    if outp is not None:
        outp.parent.mkdir(parents=True, exist_ok=True)
    done = _read_existing(outp)
    skip = set()
    if len(done) and "key" in done.columns:
        ok = done["status"] == "ok" if retry_failed else done["status"].notna()
        skip = set(done.loc[ok, "key"])
    todo = [s for s in specs if s["key"] not in skip]
    if skip and progress:
        print(f"{len(specs) - len(todo)} of {len(specs)} runs already in {outp}; running {len(todo)}",
              file=sys.stderr)
    rows: List[Dict[str, Any]] = []
    lost = 0
    if todo:
        own = client is None
        if own:
            client = make_client(workers, scheduler, quiet=not progress)
        elif progress:
            print(f"dask dashboard: {client.dashboard_link}", file=sys.stderr)
        try:
            rows, lost = _gather(client, _run_one, [(s["key"], (s,)) for s in todo], outp, "run", progress)
        finally:
            if own:
                _close(client)
    new = pd.DataFrame(rows)
    allrows = pd.concat([d for d in (done, new) if len(d)], ignore_index=True) if (len(done) or len(new)) \
        else pd.DataFrame()
    if len(allrows):
        allrows = allrows.drop_duplicates(subset="key", keep="last")
    if outp is not None and len(allrows):
        order = {s["key"]: i for i, s in enumerate(specs)}
        allrows = allrows.assign(_o=allrows["key"].map(order).fillna(len(order))).sort_values("_o", kind="stable")
        allrows = allrows.drop(columns="_o").reset_index(drop=True)
        _fold(outp, allrows)
    if lost:
        warnings.warn(f"{lost} run(s) did not finish (cluster restarted or lost); run the study again to finish them")
    result = _in_grid_order(allrows, specs)
    if outp is not None and figures and len(result):
        write_figures(result, specs, outp)
    return result


def _in_grid_order(df: Any, specs: List[Dict[str, Any]]) -> Any:
    import pandas as pd  # type: ignore

    if not len(df):
        return pd.DataFrame(columns=["key", "seed", "scene", "subjects", "quick", "status", "error"])
    by_key = df.set_index("key", drop=False)
    keys = [s["key"] for s in specs if s["key"] in by_key.index]
    return by_key.loc[keys].reset_index(drop=True)


_FIG_METRICS = (("time_reduction_pct", "time reduction (%)"),
                ("path_error_reduction_pct", "path-error reduction (%)"),
                ("online_accuracy", "online accuracy"))


def _t_mass(t: float, nu: int) -> float:
    """P(|T| < t) for Student's t with ``nu`` degrees of freedom, by the
    finite series of Abramowitz & Stegun 26.7.3 (odd nu) and 26.7.4 (even)."""
    theta = math.atan(t / math.sqrt(nu))
    c2, sin = math.cos(theta) ** 2, math.sin(theta)
    if nu % 2 == 1:
        term = total = 0.0
        if nu > 1:
            term = total = math.cos(theta)
            for k in range(1, (nu - 1) // 2):
                term *= c2 * (2 * k) / (2 * k + 1)
                total += term
        return 2 / math.pi * (theta + sin * total)
    term = total = 1.0
    for k in range(1, nu // 2):
        term *= c2 * (2 * k - 1) / (2 * k)
        total += term
    return sin * total


def t_quantile_975(nu: int) -> float:
    """The 0.975 quantile of Student's t with ``nu`` >= 1 degrees of
    freedom (the half-width factor of a two-sided 95 % interval), by
    bisection on :func:`_t_mass` to 1e-12."""
    if nu < 1:
        raise ValueError(f"degrees of freedom {nu} < 1")
    lo, hi = 0.0, 64.0  # t(0.975, 1) = 12.7
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _t_mass(mid, nu) < 0.95 else (lo, mid)
    return 0.5 * (lo + hi)


def _is(col: Any, v: Any) -> Any:
    """Rows of a column equal to an axis value (None matches missing values)."""
    return col.isna() if v is None else col == v


def summarize(df: Any, axis: str, metrics: Optional[Sequence[str]] = None,
              values: Optional[Sequence[Any]] = None) -> Any:
    """Per value of ``axis`` (``values``, default in order of appearance),
    over the rows with ``status == "ok"``: ``runs`` and, per metric
    (default the figures': time and path-error reduction, online accuracy),
    its mean over the runs with ``_ci_lo``/``_ci_hi``, a 95 % interval:
    Student's t of the mean, mean ± t(0.975, n-1) s / sqrt(n), over the n >= 2
    runs with a value (``<metric>_ci`` = ``"t over runs"``), or with one run
    that run's own 95 % interval (``"run"``: the bootstrap of the summary,
    or for a mean over subjects their combined one) where the row has it.
    The averages run over every other axis, so the interval is across
    seeds, scenes, ... alike."""
    import pandas as pd  # type: ignore

    metrics = list(metrics) if metrics is not None else [m for m, _ in _FIG_METRICS]
    ok = df[df["status"] == "ok"] if "status" in df else df
    if values is None:
        values = list(dict.fromkeys(df[axis].tolist())) if axis in df else []
    out = []
    for v in values:
        sel = ok[_is(ok[axis], v)] if axis in ok else ok.iloc[0:0]
        rec: Dict[str, Any] = {axis: v, "runs": len(sel)}
        for m in metrics:
            vals = sel[m].astype(float).dropna() if m in sel else pd.Series([], dtype=float)
            n = len(vals)
            mu = float(vals.mean()) if n else float("nan")
            lo = hi = float("nan")
            how = None
            if n >= 2:
                half = t_quantile_975(n - 1) * float(vals.std(ddof=1)) / math.sqrt(n)
                lo, hi, how = mu - half, mu + half, "t over runs"
            elif n == 1 and m + "_ci_lo" in sel:
                r = sel.loc[vals.index[0]]
                lo, hi = float(r[m + "_ci_lo"]), float(r[m + "_ci_hi"])
                how = None if math.isnan(lo) or math.isnan(hi) else "run"
            rec.update({m: mu, m + "_ci_lo": lo, m + "_ci_hi": hi, m + "_ci": how})
        out.append(rec)
    return pd.DataFrame(out)


def write_figures(df: Any, specs: List[Dict[str, Any]], out: Path) -> List[Path]:
    """One figure per axis with more than one value: each headline metric
    against the axis, the :func:`summarize` means with their 95 % interval
    (Student's t over the runs; the run's own where a value has one run).
    A numeric setting is drawn at its values, other axes as categories.
    Skipped with a message when matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no study figures (pip install matplotlib)", file=sys.stderr)
        return []
    ok = df[df["status"] == "ok"]
    axes = [c for c in specs[0] if c != "key"] if specs else []
    written = []
    for axis in axes:
        values = list(dict.fromkeys(s[axis] for s in specs))
        if len(values) < 2 or not len(ok):
            continue
        table = summarize(df, axis, values=values)
        numeric = axis not in _FIXED and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                             for v in values)
        x = [float(v) for v in values] if numeric else list(range(len(values)))
        labels = [str(v) if axis != "scene" or str(v).startswith(("random:", "paper")) else Path(str(v)).stem
                  for v in values]
        fig, axs = plt.subplots(1, len(_FIG_METRICS), figsize=(4 * len(_FIG_METRICS), 3.2))
        for ax, (m, name) in zip(axs, _FIG_METRICS):
            mu = table[m].to_numpy(dtype=float)
            lo = (mu - table[m + "_ci_lo"].to_numpy(dtype=float))
            hi = (table[m + "_ci_hi"].to_numpy(dtype=float) - mu)
            yerr = [[0.0 if math.isnan(e) else max(0.0, e) for e in lo],
                    [0.0 if math.isnan(e) else max(0.0, e) for e in hi]]
            ax.errorbar(x, mu, yerr=yerr, fmt="o-", capsize=3)
            if not numeric:
                ax.set_xticks(x)
                ax.set_xticklabels(labels, rotation=30 if len(values) > 4 else 0, fontsize=8)
            ax.set_xlabel(axis)
            ax.set_ylabel(name)
        fig.suptitle(f"{out.stem}: metrics vs {axis} (mean, 95 % t interval over runs)", fontsize=9)
        fig.tight_layout()
        path = out.with_name(f"{out.stem}.{axis}.png")
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


# --- batch replay / eval -----------------------------------------------------


def _batch(fn: Any, desc: str, items: List[Tuple[str, tuple]], client: Any, out: Any, workers: Optional[int],
           scheduler: Optional[str], progress: bool) -> Any:
    import pandas as pd  # type: ignore

    own = client is None
    if own:
        client = make_client(workers, scheduler, quiet=not progress)
    try:
        rows, lost = _gather(client, fn, items, None, desc, progress)
    finally:
        if own:
            _close(client)
    if lost:
        warnings.warn(f"{lost} task(s) did not finish (cluster restarted or lost)")
    order = {k: i for i, (k, _) in enumerate(items)}
    df = pd.DataFrame(rows)
    if len(df):
        df = df.assign(_o=df["key"].map(order)).sort_values("_o").drop(columns="_o").reset_index(drop=True)
    if out is not None:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        _write_parquet(df, Path(out))
    return df


def replay_many(paths: Iterable[Union[str, "os.PathLike[str]"]], *, client: Any = None, out: Any = None,
                model: Any = None, scene: Any = None, workers: Optional[int] = None,
                scheduler: Optional[str] = None, progress: bool = True, **options: Any) -> Any:
    """``mcap.replay`` of every MCAP log on the cluster: a DataFrame, one row
    per path in order (``path``, ``status``, ``error``, ``samples``,
    ``duration_s``, ``switches``, ``accuracy``, ``summary_json`` equal to the
    serial ``mcap.replay`` result). ``model``/``scene``: an object or a file
    path (sent as JSON); ``options`` as ``mcap.replay``. A log that fails
    is recorded with its error."""
    opts = dict(options, model=_portable("model", model), scene=_portable("scene", scene))
    items = []
    for i, p in enumerate(paths):
        key = hashlib.sha256(json.dumps([i, str(p), opts], sort_keys=True).encode()).hexdigest()[:16]
        items.append((key, (str(p), opts)))
    df = _batch(_replay_many_task, "replay", [(k, (k,) + a) for k, a in items], client, out, workers, scheduler,
                progress)
    return df


def _replay_many_task(key: str, path: str, options: Dict[str, Any]) -> Dict[str, Any]:
    return {"key": key, **_replay_one(path, options)}


def eval_many(recording_sets: Iterable[Union[str, Sequence[str]]], *, client: Any = None, out: Any = None,
              model: Any = None, workers: Optional[int] = None, scheduler: Optional[str] = None,
              progress: bool = True, **options: Any) -> Any:
    """``eval.evaluate`` (or ``eval.cross_validate`` when ``group_by`` is
    given without a model) of each recording set on the cluster: one row per
    set (a path, scored alone, or a list of paths) with ``paths``,
    ``status``, ``error``, ``accuracy`` and its CI, and ``summary_json``
    equal to the serial call's result. ``options`` as ``eval.evaluate``."""
    m = _portable("model", model)
    items = []
    for i, s in enumerate(recording_sets):
        paths = [str(s)] if isinstance(s, (str, os.PathLike)) else [str(p) for p in s]
        opts = dict(options, model=m)
        key = hashlib.sha256(json.dumps([i, paths, opts], sort_keys=True).encode()).hexdigest()[:16]
        items.append((key, (key, paths, opts)))
    return _batch(_eval_many_task, "eval", items, client, out, workers, scheduler, progress)


def _eval_many_task(key: str, paths: List[str], options: Dict[str, Any]) -> Dict[str, Any]:
    return {"key": key, **_eval_one(paths, options)}


# --- command line ------------------------------------------------------------


def main(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m intent_assist.study GRID --out results.parquet [--scheduler ADDR] [--workers N]``
    (what ``intent study`` runs). Exit 0 when every run succeeded, 1 when
    some failed or did not finish, 2 on a bad grid."""
    ap = argparse.ArgumentParser(prog="intent study", description="Run an experiment grid on Dask.")
    ap.add_argument("grid", help="grid file (.json, .yaml)")
    ap.add_argument("--out", required=True, help="Parquet table (re-runs skip the rows in it)")
    ap.add_argument("--scheduler", help="dask scheduler address (default: a local cluster)")
    ap.add_argument("--workers", type=int, help="local workers (default: one per core)")
    ap.add_argument("--no-figures", action="store_true", help="do not write the figures")
    ap.add_argument("--keep-failed", action="store_true", help="do not retry runs recorded as failed")
    a = ap.parse_args(argv)
    try:
        expand(a.grid)
    except (OSError, ValueError) as e:
        print(f"error: {a.grid}: {e}", file=sys.stderr)
        return 2
    df = run(a.grid, out=a.out, workers=a.workers, scheduler=a.scheduler,
             retry_failed=not a.keep_failed, figures=not a.no_figures)
    n = len(expand(a.grid))
    ok = int((df["status"] == "ok").sum()) if len(df) else 0
    failed = df[df["status"] != "ok"] if len(df) else df
    print(f"{ok} of {n} runs ok; {len(failed)} failed; table {a.out}")
    for _, r in failed.iterrows():
        print(f"  failed {r['key']} seed={r['seed']} scene={r['scene']}: {r['error']}")
    return 0 if ok == n else 1


if __name__ == "__main__":
    sys.exit(main())
