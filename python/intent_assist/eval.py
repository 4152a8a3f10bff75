"""Scoring on labelled recordings, as ``intent eval`` does:
:func:`cross_validate` trains the recipe on all groups but one and scores
the held-out group, for every group (a person or a session, taken from each
path by a regular expression); :func:`evaluate` scores one model. Both
return the dict of ``intent eval --json`` (keys in docs/recordings.md):
per-class accuracy with 95 % bootstrap intervals, the confusion matrix,
latency and the time per class. :func:`adapt` adapts a model to one person
from a few of their recordings (``intent adapt``), and
:func:`adaptation_gain` measures what that gains, person by person
(``intent eval --adapt-first``; docs/recordings.md, "Adapting to a
person").

    from intent_assist import eval as ev
    r = ev.cross_validate(["p1-a.csv", "p2-a.csv"], group_by=r"(p\\d+)",
                          labels="labels/{stem}.csv", scene="scene.json")
    r["accuracy"]["value"], r["accuracy_by_class"]["aligning"]["ci95"]
"""

import json
from os import PathLike
from typing import Any, Dict, Optional, Sequence, Union

from ._intent import (
    DEFAULT_PRIOR_WEIGHT,
    IntentModel,
    recordings_adapt,
    recordings_adaptation_gain,
    recordings_evaluate,
)

__all__ = ["DEFAULT_PRIOR_WEIGHT", "PEOPLE_RECIPE", "adapt", "adaptation_gain", "cross_validate", "evaluate"]

_Path = Union[str, "PathLike[str]"]


PEOPLE_RECIPE: Dict[str, Any] = {
    "train.recognizer.framing": {"frame_len": 8, "hop": 2, "window": "symmetric"},
    "train.recognizer.window": 2,
    "train.recognizer.min_frames": 2,
    "train.recognizer.hysteresis_s": 0.0,
    "window_labels": "last",
}
"""The training recipe chosen on the tuning people (docs/people.md) as
``deploy`` overrides: ``intent eval --frame-len 8 --hop 2 --window 2
--hysteresis 0 --window-labels last``."""


def cross_validate(recordings: Sequence[_Path], *, group_by: str, **options: Any) -> Dict[str, Any]:
    """Leave-one-group-out cross-validation of the training recipe.

    ``group_by``: regular expression over each path; its first capture
    group (else the whole match) names the group. ``options``: ``labels``
    (interval file, ``{stem}`` for each recording's file stem),
    ``label_from_scene``, ``scene`` (scene file, ``{stem}`` allowed),
    ``v_rest``, ``t_rest``, the recipe (``codebook``, ``states``,
    ``window``, ``windows_per_class``, ``seed``; ``deploy``: any other
    setting as overrides by field path, as ``sim.run_experiment`` takes
    them, e.g. :data:`PEOPLE_RECIPE`; ``reference`` and ``sample_velocity``,
    which shape simulated samples only, are refused), ``reference`` (``"scene"`` or
    ``"heading"``; default the scene's when there is one), ``bootstrap_seed`` and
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
        model = IntentModel.builtin()
    return json.loads(
        recordings_evaluate([str(p) for p in recordings], model=model, group_by=group_by, **options)
    )


def adapt(model: Optional[IntentModel], recordings: Sequence[_Path], *,
          prior_weight: float = DEFAULT_PRIOR_WEIGHT, unlabelled: bool = False,
          **options: Any) -> IntentModel:
    """``model`` (an ``IntentModel``; None: the built-in one) adapted to the
    person of ``recordings``, as ``intent adapt`` does: every class model's
    emissions re-estimated by MAP with the model as the prior,
    b = (τ·b_model + n) / (τ + N), n the person's expected symbol counts per
    state, N the state's expected frames, τ = ``prior_weight`` (frames of
    evidence; ``float("inf")`` returns the model unchanged). Labelled
    windows (an MCAP log's labels, ``labels``, ``label_from_scene``) count
    for their class; with ``unlabelled=True`` every window counts for every
    class by its class posterior (soft EM). ``options``: ``iterations``
    (MAP-EM iterations, default 1), ``scene``, ``v_rest``, ``t_rest`` and
    the CSV units (``time``, ``units``, ``px_size``, ``plane``,
    ``max_gap``). The result's ``adaptations`` records what it was adapted
    on. Raises ``InputError`` naming the file (and line) of a bad recording
    or label file."""
    return recordings_adapt([str(p) for p in recordings], model=model, prior_weight=prior_weight,
                            unlabelled=unlabelled, **options)


def adaptation_gain(recordings: Sequence[_Path], *, group_by: str, first: int = 5,
                    prior_weight: float = DEFAULT_PRIOR_WEIGHT, unlabelled: bool = False,
                    **options: Any) -> Dict[str, Any]:
    """What adapting to a person gains, person by person (``intent eval
    --adapt-first``): for each ``group_by`` group, the training recipe is
    trained on every other group (leave one group out), adapted on the
    group's ``first`` recordings (sorted by path; :func:`adapt`'s
    ``prior_weight``, ``unlabelled``, ``iterations``), and both models score
    the group's other recordings. Returns a dict: ``groups`` (per group
    ``population_accuracy``, ``adapted_accuracy``, ``gain``, the recordings
    and windows used), ``mean_gain`` (``value`` and ``ci95``, a bootstrap
    interval over groups), ``population`` and ``adapted`` (the keys of
    :func:`cross_validate` over the scored recordings), ``skipped`` (groups
    with no recording left to score) and ``warnings``. ``options`` as
    :func:`cross_validate`."""
    return json.loads(recordings_adaptation_gain(
        [str(p) for p in recordings], group_by=group_by, first=first, prior_weight=prior_weight,
        unlabelled=unlabelled, **options))
