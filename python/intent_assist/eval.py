"""Scoring on labelled recordings, as ``intent eval`` does:
:func:`cross_validate` trains the recipe on all groups but one and scores
the held-out group, for every group (a person or a session, taken from each
path by a regular expression); :func:`evaluate` scores one model. Both
return the dict of ``intent eval --json`` (keys in docs/recordings.md):
per-class accuracy with 95 % bootstrap intervals, the confusion matrix,
latency and the time per class.

    from intent_assist import eval as ev
    r = ev.cross_validate(["p1-a.csv", "p2-a.csv"], group_by=r"(p\\d+)",
                          labels="labels/{stem}.csv", scene="scene.json")
    r["accuracy"]["value"], r["accuracy_by_class"]["aligning"]["ci95"]
"""

import json
from os import PathLike
from typing import Any, Dict, Optional, Sequence, Union

from ._intent import recordings_evaluate

__all__ = ["cross_validate", "evaluate"]

_Path = Union[str, "PathLike[str]"]


def cross_validate(recordings: Sequence[_Path], *, group_by: str, **options: Any) -> Dict[str, Any]:
    """Leave-one-group-out cross-validation of the training recipe.

    ``group_by``: regular expression over each path; its first capture
    group (else the whole match) names the group. ``options``: ``labels``
    (interval file, ``{stem}`` for each recording's file stem),
    ``label_from_scene``, ``scene`` (scene file, ``{stem}`` allowed),
    ``v_rest``, ``t_rest``, the recipe (``codebook``, ``states``,
    ``window``, ``windows_per_class``, ``seed``), ``bootstrap_seed`` and
    the CSV units (``time``, ``units``, ``px_size``, ``plane``,
    ``max_gap``). Raises ``InputError`` naming the file (and line) of a bad
    recording, label file or pattern.
    """
    return json.loads(recordings_evaluate([str(p) for p in recordings], group_by=group_by, **options))


def evaluate(recordings: Sequence[_Path], *, model: Optional[Any] = None, group_by: Optional[str] = None,
             **options: Any) -> Dict[str, Any]:
    """Scores ``model`` (an ``IntentModel``; default the built-in one) on the
    labelled recordings; ``group_by`` only labels each recording's group.
    Options as :func:`cross_validate`."""
    if model is None:
        from ._intent import IntentModel

        model = IntentModel.builtin()
    return json.loads(
        recordings_evaluate([str(p) for p in recordings], model=model, group_by=group_by, **options)
    )
