"""The real-people benchmark: the HMM recogniser (``intent eval --cv``, run
as a subprocess) against the reference classifier
(:mod:`intent_assist.reference`) and the majority baseline on the same
samples, labels and folds.

Mousetrap (people = groups, ``--group-by '(s\\d+)-'``), two settings:

- **goal-free**: ``--reference heading --context none``, no scene; the
  reference classifier without the goal distance;
- **goal known**: ``--scene 'OUT/scenes/{stem}.json'`` (the scene
  reference toward the pending goal, the deployed scene context); the
  reference classifier with the goal distance;

each with the importer's rule labels (``--labels``); and the scene
labeller's labels (``--label-from-scene``, its defaults) as a second
labelling, for the HMM only. GoFitts (conditions = groups), both settings
with its importer's labels, as a smoke test. Every method is scored by
:func:`intent_assist.scoring.score` on the samples file (so the HMM's
figures equal its own eval's; only the intervals differ: here bootstrap
over people, there over recordings). Everything goes to ``OUT/bench.json``.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from .. import reference
from ..scoring import CLASSES, read_samples, score
from . import gofitts, mousetrap

__all__ = ["ensure_mousetrap", "find_intent", "parse_subjects", "run_bench", "HmmRun", "format_table"]

MAX_GAP = str(mousetrap.MAX_GAP_S)

RECIPES: Dict[str, List[str]] = {
    # The deployed system's training recipe (`intent train`'s defaults:
    # k = 16, hop 8, W = 2, hysteresis 0.08 s, pure windows), tuned on the
    # simulated stylus operator.
    "deployed": [],
    # The recipe chosen on the tuning people (mousetrap subjects 1-30 only;
    # docs/people.md): decisions every 20 ms from 8-sample frames, no
    # hysteresis, and windows labelled by their last sample. People's
    # phases on a mouse last a few hundred ms, shorter than the deployed
    # recogniser's 0.24 s window plus its 0.08 s hysteresis.
    "people": ["--frame-len", "8", "--hop", "2", "--window", "2", "--hysteresis", "0",
               "--window-labels", "last"],
}
"""The HMM training recipes the benchmark cross-validates: extra
``intent eval --cv`` flags."""


def parse_subjects(spec: str) -> List[int]:
    """``"1-30"``, ``"31-60"``, ``"all"`` (1–60) or a comma list of numbers
    and ranges (``"1,3,5-7"``), as sorted subject numbers."""
    if spec.strip() == "all":
        return list(range(1, 61))
    out: set[int] = set()
    for part in spec.split(","):
        m = re.fullmatch(r"\s*(\d+)\s*(?:-\s*(\d+)\s*)?", part)
        if not m:
            raise ValueError(f"`{part}` is not a subject number or a range A-B")
        a, b = int(m[1]), int(m[2] or m[1])
        out.update(range(min(a, b), max(a, b) + 1))
    return sorted(out)


def find_intent(explicit: Optional[str] = None) -> str:
    """The ``intent`` binary: ``explicit``, else ``$INTENT_BIN``, else
    ``intent`` on PATH; it must have ``intent eval --samples``."""
    binary = explicit or os.environ.get("INTENT_BIN") or shutil.which("intent")
    if not binary or not Path(binary).exists() and not shutil.which(binary):
        raise FileNotFoundError("no `intent` binary: pass --intent BIN, set INTENT_BIN, or put it on PATH "
                                "(cargo build --release: target/release/intent)")
    help_text = subprocess.run([binary, "eval", "--help"], capture_output=True, text=True).stdout
    if "--samples" not in help_text:
        raise RuntimeError(f"{binary}: `intent eval` has no --samples flag (an older build)")
    return binary


class HmmRun:
    """One ``intent eval --cv`` run writing ``--json`` and ``--samples``."""

    def __init__(self, binary: str, name: str, recordings: Sequence[Path], flags: Sequence[str], out: Path):
        self.binary, self.name, self.recordings, self.flags = binary, name, list(recordings), list(flags)
        self.json_path, self.samples_path = out / f"{name}.json", out / f"{name}-samples.csv"

    @property
    def command(self) -> List[str]:
        """The argument list (recordings listed one by one)."""
        return [self.binary, "eval", *map(str, self.recordings), "--cv", *self.flags,
                "--json", str(self.json_path), "--samples", str(self.samples_path)]

    def run(self) -> Dict[str, Any]:
        """Runs it (exit 0, or 3 with warnings) and returns its ``--json`` dict."""
        for p in (self.json_path, self.samples_path):
            p.unlink(missing_ok=True)
        r = subprocess.run(self.command, capture_output=True, text=True)
        if r.returncode not in (0, 3):
            raise RuntimeError(f"intent eval ({self.name}) exited {r.returncode}:\n{r.stderr}")
        result: Dict[str, Any] = json.loads(self.json_path.read_text())
        return result


def _recordings(folder: Path, stems: Sequence[str]) -> List[Path]:
    """The CSV recordings of ``stems`` in ``folder/recordings``."""
    return [folder / "recordings" / f"{s}.csv" for s in stems]


def _index(folder: Path) -> List[Dict[str, str]]:
    """The rows of ``folder/trials.csv``."""
    with (folder / "trials.csv").open(newline="") as f:
        return list(csv.DictReader(f))


def ensure_mousetrap(src: Path, folder: Path, subjects: Sequence[int]) -> Optional[Dict[str, Any]]:
    """Imports the people missing from ``folder`` (with those already there);
    the import summary, or None when nothing was missing."""
    have = {int(r["subject"]) for r in _index(folder)} if (folder / "trials.csv").exists() else set()
    if set(subjects) <= have:
        return None
    return mousetrap.import_mousetrap(src, folder, subjects=sorted(have | set(subjects)))


def _settings(folder: Path, common: Sequence[str]) -> Dict[str, List[str]]:
    """The eval flags of each (setting, labelling) of a data set."""
    labels = ["--labels", str(folder / "labels" / "{stem}.csv")]
    scene = ["--scene", str(folder / "scenes" / "{stem}.json")]
    free = ["--reference", "heading", "--context", "none"]
    return {
        "goal-free": [*common, *free, *labels],
        "goal-known": [*common, *scene, "--reference", "scene", *labels],
        "goal-free/scene-labels": [*common, *scene, *free, "--label-from-scene"],
        "goal-known/scene-labels": [*common, *scene, "--reference", "scene", "--label-from-scene"],
    }


def _evaluate(binary: str, name: str, recs: List[Path], flags: List[str], out: Path, *, reference_on: bool,
              goal: bool, seed: int, resamples: int, log: Callable[[str], None]) -> Dict[str, Any]:
    """One setting: the HMM's eval for every recipe, then the reference
    classifier and the majority baseline on the first recipe's samples (the
    samples, labels and folds do not depend on the recipe)."""
    entry: Dict[str, Any] = {"recordings": len(recs), "recipes": {}}
    for k, (recipe, extra) in enumerate(RECIPES.items()):
        run = HmmRun(binary, f"{name.replace('/', '-')}-{recipe}", recs, [*flags, *extra], out)
        log(f"  {name}, {recipe} recipe: intent eval --cv ({len(recs)} recordings)")
        rust = run.run()
        samples = read_samples(run.samples_path)
        entry["recipes"][recipe] = {
            "command": run.command[:2] + ["<recordings>"] + run.command[2 + len(recs):],
            "hmm_eval_json": rust, "samples_file": str(run.samples_path),
            "hmm": score(samples, None, seed=seed, resamples=resamples)}
        if k == 0 and reference_on:
            log(f"  {name}: reference classifier (goal={goal})")
            cv = reference.cross_validate(samples, goal=goal, seed=seed, resamples=resamples)
            entry.update(reference=cv["reference"], majority=cv["majority"], folds=cv["folds"],
                         features=cv["features"], classifier=cv["classifier"])
    return entry


def _methods(e: Dict[str, Any]) -> List[Tuple[str, Dict[str, Any]]]:
    """(name, scores) of every method of one setting: the HMM per recipe,
    the reference, the majority baseline."""
    out = [(f"hmm ({r})", v["hmm"]) for r, v in e["recipes"].items()]
    return out + [(m, e[m]) for m in ("reference", "majority") if m in e]


def _run_set(binary: str, folder: Path, stems: Sequence[str], group_by: str, out: Path, *, scene_labels: bool,
             seed: int, resamples: int, log: Callable[[str], None]) -> Dict[str, Any]:
    """Every setting of one imported data set."""
    out.mkdir(parents=True, exist_ok=True)
    recs = _recordings(folder, stems)
    common = ["--group-by", group_by, "--max-gap", MAX_GAP, "--seed", str(seed), "--bootstrap-seed", str(seed)]
    results = {}
    for name, flags in _settings(folder, common).items():
        if "scene-labels" in name and not scene_labels:
            continue
        results[name] = _evaluate(binary, name, recs, flags, out, reference_on="scene-labels" not in name,
                                  goal=name.startswith("goal-known"), seed=seed, resamples=resamples, log=log)
    return results


def run_bench(data_dir: Path, out_dir: Path, *, subjects: Sequence[int], intent: Optional[str] = None,
              seed: int = 0, resamples: int = 1000, gofitts_too: bool = True,
              log: Callable[[str], None] = print) -> Dict[str, Any]:
    """Imports (what is missing), runs every setting and writes
    ``out_dir/bench.json``; returns its dict (module docs)."""
    binary = find_intent(intent)
    data_dir, out_dir = Path(data_dir), Path(out_dir)
    mt = out_dir / "mousetrap"
    log(f"mousetrap: subjects {subjects[0]}-{subjects[-1]} ({len(subjects)} people)")
    imported = ensure_mousetrap(data_dir / "mousetrap", mt, subjects)
    stems = [r["stem"] for r in _index(mt) if int(r["subject"]) in set(subjects)]
    bench: Dict[str, Any] = {"intent": binary, "seed": seed, "bootstrap_resamples": resamples, "data_sets": {}}
    bench["data_sets"]["mousetrap"] = {
        "subjects": list(subjects), "trials": len(stems), "import": imported,
        "settings": _run_set(binary, mt, stems, r"(s\d+)-", out_dir / "runs" / "mousetrap", scene_labels=True,
                             seed=seed, resamples=resamples, log=log)}
    if gofitts_too:
        gf = out_dir / "gofitts"
        imported = None if (gf / "trials.csv").exists() else gofitts.import_gofitts(data_dir / "gofitts", gf)
        log("gofitts: 81 trials, leave one condition out")
        gstems = [r["stem"] for r in _index(gf)]
        bench["data_sets"]["gofitts"] = {
            "trials": len(gstems), "import": imported,
            "settings": _run_set(binary, gf, gstems, r"(A\d+-W\d+)", out_dir / "runs" / "gofitts",
                                 scene_labels=False, seed=seed, resamples=resamples, log=log)}
    (out_dir / "bench.json").write_text(json.dumps(bench, indent=2) + "\n")
    return bench


def _pct(w: Dict[str, Any]) -> str:
    """``value [lo, hi]`` in %."""
    if w["value"] is None:
        return "-"
    ci = w["ci95"]
    return f"{100 * w['value']:.1f} [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]" if ci else f"{100 * w['value']:.1f}"


def format_table(name: str, data: Dict[str, Any]) -> str:
    """One data set's table: rows setting × method, columns accuracy and
    per-class accuracy (% [95 % CI]), median latency (ms), switches per
    trial."""
    rows: List[List[str]] = []
    shown = set()
    for e in data["settings"].values():
        for _, r in _methods(e):
            shown |= {c for c in CLASSES if r["accuracy_by_class"][c]["value"] is not None}
    classes = [c for c in CLASSES if c in shown]
    rows.append(["setting", "method", "accuracy % [95 % CI]", *classes, "latency ms", "switches/trial"])
    for setting, e in data["settings"].items():
        for method, r in _methods(e):
            rows.append([setting, method, _pct(r["accuracy"]), *[_pct(r["accuracy_by_class"][c]) for c in classes],
                         f"{r['latency_ms']['median']:.0f}", f"{r['switches_per_recording']:.2f}"])
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(v.ljust(w) for v, w in zip(row, widths)).rstrip() for row in rows]
    return f"== {name} ==\n" + "\n".join(lines)
