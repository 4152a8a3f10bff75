"""A scikit-learn-style intent classifier: PSD framing → one LBG codebook per
velocity component → one multi-stream HMM per class (paper §3), over the
native :class:`IntentModel`.

The estimator follows scikit-learn's conventions (constructor arguments are
its parameters, :meth:`get_params` / :meth:`set_params`, ``fit`` returns
self, fitted attributes end in ``_``), so ``sklearn.base.clone``,
``cross_val_score`` and pipelines work, without depending on scikit-learn.
"""

from __future__ import annotations

import os
from typing import Any, Dict, Iterable, Optional, Sequence

import numpy as np
import numpy.typing as npt

from ._intent import INTENTS, IntentModel, Recognizer, velocity_components

__all__ = ["IntentClassifier"]

_PARAMS = (
    "codebook_size",
    "n_states",
    "topology",
    "max_jump",
    "n_iter",
    "tol",
    "emission_floor",
    "window",
    "features",
    "log_floor",
    "seed",
)


def _components(windows: Iterable[npt.ArrayLike], references: Optional[Iterable[npt.ArrayLike]]) -> list:
    """Windows as (T, 2) arrays of (v_parallel, v_orthogonal) components."""
    if references is None:
        return [np.asarray(w) for w in windows]
    windows = list(windows)
    references = list(references)
    if len(references) != len(windows):
        from ._intent import InputError

        raise InputError(f"`references` has {len(references)} entries for {len(windows)} windows")
    return [velocity_components(v, d) for v, d in zip(windows, references)]


class IntentClassifier:
    """Classifies windows of hand velocity into intent classes (paper §3).

    Each window is a (T, 2) array of the velocity components along and
    across the reference direction (v_p, v_o; m/s, sampled at 100 Hz), or,
    when ``references`` is given to a method, raw planar velocities (T, 2)
    with one reference direction per sample (T, 2) that are split here
    (paper eq. 8-10). Windows should span the samples of ``window`` PSD
    frames: 16 + (window − 1)·8 samples (72 for the default 8).

    Parameters:
        codebook_size: codewords per stream (the paper: 32 and 256).
        n_states: states per class model (the paper: 5).
        topology: ``"left-right"`` (the paper) or ``"ergodic"``.
        max_jump: largest forward jump of a left-right model.
        n_iter: Baum–Welch iteration cap.
        tol: Baum–Welch relative-gain tolerance.
        emission_floor: emission pseudo-count ε (see
            :meth:`MultiStreamHmm.fit`); > 0 keeps unseen symbols finite.
        window: W, frames per scored window of the online recogniser.
        features: ``"power"`` (the paper) or ``"log_power"`` (ln(P + log_floor)).
        log_floor: floor of the log features, (m/s)².
        seed: seed of the codebook refills and the class models' initialisation.

    Fitted attributes: ``classes_`` and ``model_`` (the
    :class:`IntentModel`). ``classes_`` holds the labels seen in ``fit``:
    intent names (from :data:`INTENTS`) keep the paper's order (following,
    aligning, avoiding, stopping), so class k is intent k for the
    :class:`Recognizer` and for ``run_trial(assist="on")``; any other labels
    are sorted as ``numpy.unique`` sorts them (the scikit-learn convention).
    """

    def __init__(
        self,
        *,
        codebook_size: int = 32,
        n_states: int = 5,
        topology: str = "left-right",
        max_jump: int = 1,
        n_iter: int = 50,
        tol: float = 1e-4,
        emission_floor: float = 1e-2,
        window: int = 8,
        features: str = "power",
        log_floor: float = 1e-6,
        seed: int = 0,
    ) -> None:
        self.codebook_size = codebook_size
        self.n_states = n_states
        self.topology = topology
        self.max_jump = max_jump
        self.n_iter = n_iter
        self.tol = tol
        self.emission_floor = emission_floor
        self.window = window
        self.features = features
        self.log_floor = log_floor
        self.seed = seed

    def get_params(self, deep: bool = True) -> Dict[str, Any]:
        """The constructor parameters as a dict (scikit-learn convention)."""
        return {name: getattr(self, name) for name in _PARAMS}

    def set_params(self, **params: Any) -> "IntentClassifier":
        """Sets constructor parameters; returns self. Unknown names raise ValueError."""
        for name, value in params.items():
            if name not in _PARAMS:
                from ._intent import InputError

                raise InputError(f"unknown parameter {name!r} for IntentClassifier; valid: {', '.join(_PARAMS)}")
            setattr(self, name, value)
        return self

    def __repr__(self) -> str:
        changed = {k: v for k, v in self.get_params().items() if v != type(self)().get_params()[k]}
        return "IntentClassifier(" + ", ".join(f"{k}={v!r}" for k, v in changed.items()) + ")"

    def fit(
        self, windows: Iterable[npt.ArrayLike], labels: npt.ArrayLike, references: Optional[Iterable[npt.ArrayLike]] = None
    ) -> "IntentClassifier":
        """Trains the codebooks and one HMM per class on labelled windows;
        returns self.

        Raises:
            InputError: bad windows or labels, a class without windows, fewer
                frames than codewords, a NaN or infinity.
        """
        x = _components(windows, references)
        y = np.asarray(labels)
        if y.ndim != 1 or len(y) != len(x):
            from ._intent import InputError

            raise InputError(f"`labels` must have one entry per window ({len(x)}), got shape {y.shape}")
        present = set(y.tolist())
        if y.dtype.kind in "US" and present <= set(INTENTS):
            # Intent names keep the paper's class order (Table 2), so that
            # class index k is intent k for the recogniser and the arbiter.
            classes = np.array([c for c in INTENTS if c in present])
            order = {c: i for i, c in enumerate(classes.tolist())}
            index = np.array([order[v] for v in y.tolist()], dtype=np.int64)
        else:
            classes, index = np.unique(y, return_inverse=True)
        self.model_ = IntentModel.train(
            x,
            index.astype(np.int64),
            [str(c) for c in classes],
            codebook_size=self.codebook_size,
            n_states=self.n_states,
            topology=self.topology,
            max_jump=self.max_jump,
            n_iter=self.n_iter,
            tol=self.tol,
            emission_floor=self.emission_floor,
            window=self.window,
            features=self.features,
            log_floor=self.log_floor,
            seed=self.seed,
        )
        self.classes_ = classes
        return self

    def _fitted(self) -> IntentModel:
        model = getattr(self, "model_", None)
        if model is None:
            from ._intent import InputError

            raise InputError("this IntentClassifier is not fitted yet; call fit() or load() first")
        return model

    def predict_log_likelihoods(
        self, windows: Iterable[npt.ArrayLike], references: Optional[Iterable[npt.ArrayLike]] = None
    ) -> npt.NDArray[np.float64]:
        """ln P(window | class model), shape (n_windows, n_classes)."""
        return self._fitted().classify(_components(windows, references))[0]

    def predict_proba(
        self, windows: Iterable[npt.ArrayLike], references: Optional[Iterable[npt.ArrayLike]] = None
    ) -> npt.NDArray[np.float64]:
        """Class posteriors (softmax of log-likelihood + log-prior), shape
        (n_windows, n_classes), columns in ``classes_`` order. A window
        impossible under every class gets a row of zeros."""
        return self._fitted().classify(_components(windows, references))[1]

    def predict(
        self, windows: Iterable[npt.ArrayLike], references: Optional[Iterable[npt.ArrayLike]] = None
    ) -> np.ndarray:
        """The most probable class of every window (from ``classes_``). A
        window impossible under every class gets ``classes_[0]``."""
        index = self._fitted().classify(_components(windows, references))[2]
        return self.classes_[np.maximum(index, 0)]

    def score(
        self,
        windows: Iterable[npt.ArrayLike],
        labels: npt.ArrayLike,
        references: Optional[Iterable[npt.ArrayLike]] = None,
    ) -> float:
        """Mean accuracy of :meth:`predict` on the given windows and labels."""
        return float(np.mean(self.predict(windows, references) == np.asarray(labels)))

    def recognizer(self) -> Recognizer:
        """A fresh online :class:`Recognizer` for the fitted model."""
        return Recognizer(self._fitted())

    def save(self, path: "str | os.PathLike[str]") -> None:
        """Writes the model file (versioned JSON, atomically). Class labels
        are stored as strings; :meth:`load` gives them back as strings."""
        self._fitted().save(os.fspath(path))

    @classmethod
    def load(cls, path: "str | os.PathLike[str]", **params: Any) -> "IntentClassifier":
        """A fitted classifier from a model file written by :meth:`save` (or
        ``intent train``); ``params`` set the constructor parameters (they
        matter only for a later ``fit``).

        Raises:
            IntentFileError: missing, unreadable, corrupt or foreign file.
        """
        model = IntentModel.load(os.fspath(path))
        clf = cls(**params)
        clf.model_ = model
        clf.classes_ = np.array(model.classes)
        return clf

    def __getstate__(self) -> Dict[str, Any]:
        return dict(self.__dict__)

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self.__dict__.update(state)


