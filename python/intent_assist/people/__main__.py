"""``python -m intent_assist.people``: import the real people's data sets, or
run the benchmark (see :mod:`intent_assist.people` and
:mod:`intent_assist.people.bench`)::

    python -m intent_assist.people import mousetrap SRC OUT [--subjects 1-30] [--px-size M]
    python -m intent_assist.people import gofitts SRC OUT
    python -m intent_assist.people bench --data DIR --out OUT [--subjects 1-30|31-60|all] [--intent BIN]
    python -m intent_assist.people goals --data DIR --out OUT [--subjects 1-30|31-60|all]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import List, Optional, Sequence

from .bench import ensure_mousetrap, format_table, parse_subjects, run_bench
from .goals import changes_of_mind, format_changes_of_mind, format_goals, read_trials, score_goals
from .gofitts import import_gofitts
from .mousetrap import PX_SIZE_M, import_mousetrap


def _subjects(spec: str) -> List[int]:
    """``--subjects`` as subject numbers (an argparse type)."""
    try:
        return parse_subjects(spec)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from e


def _parser() -> argparse.ArgumentParser:
    """The command line."""
    p = argparse.ArgumentParser(prog="python -m intent_assist.people", description=(__doc__ or "").split("\n\n")[0])
    sub = p.add_subparsers(dest="command", required=True)
    imp = sub.add_parser("import", help="import a data set into the files of `intent eval`")
    imp.add_argument("data_set", choices=["mousetrap", "gofitts"])
    imp.add_argument("source", type=Path, help="the data set's folder (shared/data/human/NAME)")
    imp.add_argument("out", type=Path, help="output folder")
    imp.add_argument("--subjects", type=_subjects, default="all", help="mousetrap people: 1-30 (tuning), 31-60, all, or a list")
    imp.add_argument("--px-size", type=float, default=None, metavar="M", help="metres per pixel")
    b = sub.add_parser("bench", help="HMM vs the reference classifier vs majority on real people")
    b.add_argument("--data", type=Path, required=True, help="folder holding mousetrap/ and gofitts/")
    b.add_argument("--out", type=Path, required=True, help="output folder (imports, runs, bench.json)")
    b.add_argument("--subjects", type=_subjects, default="1-30", help="mousetrap people (default 1-30, the tuning people)")
    b.add_argument("--intent", default=None, metavar="BIN", help="the intent binary (default $INTENT_BIN, PATH)")
    b.add_argument("--seed", type=int, default=0, help="recipe, classifier and bootstrap seed")
    b.add_argument("--resamples", type=int, default=1000, help="bootstrap resamples over people")
    b.add_argument("--no-gofitts", action="store_true", help="leave out the GoFitts smoke test")
    g = sub.add_parser("goals", help="goal inference on the mousetrap people: which button, how early")
    g.add_argument("--data", type=Path, required=True, help="folder holding mousetrap/")
    g.add_argument("--out", type=Path, required=True, help="output folder (the import, goals.json)")
    g.add_argument("--subjects", type=_subjects, default="1-30", help="mousetrap people (default 1-30, the tuning people)")
    g.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    g.add_argument("--resamples", type=int, default=1000, help="bootstrap resamples over people")
    return p


def _goals(a: argparse.Namespace) -> int:
    folder = a.out / "mousetrap"
    ensure_mousetrap(a.data / "mousetrap", folder, a.subjects)
    trials = [t for t in read_trials(folder) if t.subject in set(a.subjects)]
    scores = score_goals(trials, seed=a.seed, resamples=a.resamples)
    print(format_goals(scores))
    (a.out / "goals.json").write_text(json.dumps(scores, indent=2) + "\n")
    rates = changes_of_mind(trials)
    print("\n" + format_changes_of_mind(rates))
    (a.out / "changes_of_mind.json").write_text(json.dumps(rates, indent=2) + "\n")
    print(f"\nwritten: {a.out / 'goals.json'}, {a.out / 'changes_of_mind.json'}")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Runs the command line; returns the exit code."""
    a = _parser().parse_args(argv)
    if a.command == "import":
        if a.data_set == "mousetrap":
            summary = import_mousetrap(a.source, a.out, subjects=a.subjects,
                                       px_size_m=a.px_size or PX_SIZE_M)
        else:
            summary = import_gofitts(a.source, a.out, **({"px_size_m": a.px_size} if a.px_size else {}))
        print(json.dumps(summary, indent=2))
        return 0
    subjects = a.subjects
    if any(s > 30 for s in subjects):
        print("note: subjects 31-60 are evaluation people: tune nothing on these figures", file=sys.stderr)
    if a.command == "goals":
        return _goals(a)
    bench = run_bench(a.data, a.out, subjects=subjects, intent=a.intent, seed=a.seed, resamples=a.resamples,
                      gofitts_too=not a.no_gofitts)
    for name, data in bench["data_sets"].items():
        print()
        print(format_table(name, data))
    print(f"\nwritten: {a.out / 'bench.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
