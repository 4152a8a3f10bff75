"""Native part of intent_assist (pyo3 over the Rust core ``intent-core``).

Import :mod:`intent_assist` instead; it re-exports everything here.

Array arguments
---------------
Real-valued arguments accept anything ``numpy.asarray`` turns into a real
array (bool, integer or float dtypes). A C-contiguous ``float32`` or
``float64`` array is borrowed without a copy; anything else (other dtypes,
lists, non-contiguous or byte-swapped arrays) is first converted with
``numpy.ascontiguousarray(x, dtype=numpy.float64)``. The PSD and VQ kernels
compute in ``float32``: ``float64`` data is narrowed inside the call (with
the GIL released), and a value beyond ``float32``'s range (about ±3.4e38)
is rejected like an infinity. Complex, string and object data are refused.

Symbol arguments (HMM observations) accept any integer dtype, borrowed when
C-contiguous, with values in ``0 .. n_symbols - 1`` of their stream; floats
are refused so a symbol is never silently truncated.

Every problem with an argument (dtype, shape, NaN or infinity, sizes that do
not match, values out of range) raises :class:`InputError`, which is also a
``ValueError``; the message names the argument and, for arrays, the index.
Every call that loops over data releases the GIL while it computes.

Units are SI throughout: m, m/s, N, N/m, N·s/m, s.
"""

import os
from typing import Any, Final, Iterable, Literal, Mapping, Optional, Sequence, TypedDict, Union, final, overload

import numpy as np
import numpy.typing as npt

__all__ = [
    "psd_frames",
    "PsdFramer",
    "Codebook",
    "MultiStreamHmm",
    "GoalInference",
    "attractive_field",
    "damping_force",
    "path_fixture_force",
    "repulsive_field",
    "Arbiter",
    "IntentError",
    "InputError",
    "IntentFileError",
    "velocity_components",
    "IntentModel",
    "Recognizer",
    "ServoLoop",
    "default_scene",
    "deploy_settings",
    "mcap_inspect",
    "mcap_replay",
    "LiveSession",
    "recordings_adapt",
    "recordings_adaptation_gain",
    "recordings_evaluate",
    "recordings_read_csv",
    "run_experiment",
    "population",
    "draw_subjects",
    "run_trial",
    "subject_parameters",
    "subjects",
    "Scene",
    "__version__",
    "ACTIVE_LAWS",
    "DEFAULT_PRIOR_WEIGHT",
    "HAS_LIVE",
    "INTENTS",
    "POPULATION_TRAINING_SUBJECTS",
]

__version__: Final[str]

INTENTS: Final[list[str]]
"""The intent classes in index order (paper Table 2):
``["following", "aligning", "avoiding", "stopping"]``."""

HAS_LIVE: Final[bool]
"""Whether this wheel holds the ROS 2 loop (:class:`LiveSession`, built with
``MATURIN_PEP517_ARGS="--features live" pip install .``); a default wheel
has no DDS."""

DEFAULT_PRIOR_WEIGHT: Final[float]
"""τ of ``intent adapt --prior-weight`` and of
:func:`intent_assist.eval.adapt`: the population model's weight against a
person's data, in frames of evidence per state (20)."""

POPULATION_TRAINING_SUBJECTS: Final[int]
"""Subjects drawn from a population to train a model on (``intent train
--sim --population``, :func:`intent_assist.operator_fit.train_on_population`):
as many as the paper's four."""

ACTIVE_LAWS: Final[list[str]]
"""Names of the arbiter's active-law codes, in code order: ``"none"``,
``"path_fixture"``, ``"fixture_suspended"``, ``"target_field"``,
``"obstacle_field"``, ``"damping"``, ``"custom"``."""

_ArrayLike = npt.ArrayLike
_Float32Array = npt.NDArray[np.float32]
_Float64Array = npt.NDArray[np.float64]
_IntentLike = Union[None, int, str]

class IntentError(Exception):
    """Base class of every error raised by intent_assist."""

class InputError(IntentError, ValueError):
    """An argument is invalid: wrong dtype or shape, a NaN or infinite value,
    sizes that do not match, a value out of range, or data a model cannot
    explain. Also a ValueError."""

class IntentFileError(IntentError, OSError):
    """A file cannot be read or written as asked: missing, unreadable,
    corrupt, truncated or of a foreign format. Also an OSError."""

# --- PSD framing (paper §3.1, eq. 3) ------------------------------------------

def psd_frames(
    x: _ArrayLike, k: int = 16, hop: int = 8, window: Literal["hamming", "hamming_periodic"] = "hamming"
) -> _Float32Array:
    """One-sided power spectral density of every whole frame of ``x``.

    Frames of ``k`` samples start every ``hop`` samples (the paper: k = 16,
    hop 8 on velocity sampled at 100 Hz); a frame exists only if all its
    samples do. Each frame is multiplied by a Hamming window h and
    transformed (z = FFT(h·x)); bin i of its PSD is ``|z_0|²/H`` for i = 0,
    ``2|z_i|²/H`` for 0 < i < k/2 and ``|z_{k/2}|²/H`` for i = k/2, with
    ``H = k·Σh²`` (paper eq. 3). This equals ``scipy.signal.spectrogram(x,
    fs=k, window=h, nperseg=k, noverlap=k-hop, detrend=False,
    scaling="density", mode="psd")[2].T``; multiply by ``k / fs`` for a
    density per hertz at a real sample rate ``fs``.

    Args:
        x: the signal, shape (n_samples,), any unit u (velocity: m/s).
        k: frame length in samples: 8, 16, 32, 64, 128 or 256.
        hop: samples between frame starts, 1 ≤ hop ≤ k.
        window: ``"hamming"``, the symmetric window of ``numpy.hamming(k)``
            (the default, as MATLAB's ``hamming``), or ``"hamming_periodic"``,
            the window of ``scipy.signal.get_window("hamming", k)``.

    Returns:
        float32 array of shape (n_frames, k // 2 + 1), in u² per bin, with
        ``n_frames = (n_samples - k) // hop + 1`` (0 if n_samples < k).

    Raises:
        InputError: bad ``k``, ``hop`` or ``window``; ``x`` not 1-D, not real,
            or holding a NaN or infinity (the message gives its index).
    """

@final
class PsdFramer:
    """Streaming form of :func:`psd_frames`: push samples, get the PSD of each
    frame as it completes, with values bit-identical to the batch function.

    A rejected (non-finite) sample is not consumed: the framer stays exactly
    as before the call.
    """

    def __new__(cls, k: int = 16, hop: int = 8, window: Literal["hamming", "hamming_periodic"] = "hamming") -> "PsdFramer":
        """A framer with an empty buffer; arguments as :func:`psd_frames`."""
    @property
    def k(self) -> int:
        """Frame length in samples."""
    @property
    def hop(self) -> int:
        """Samples between frame starts."""
    @property
    def window(self) -> str:
        """``"hamming"`` or ``"hamming_periodic"``."""
    @property
    def n_bins(self) -> int:
        """Bins per PSD: k // 2 + 1."""
    @property
    def buffered(self) -> int:
        """Samples held toward the next frame (0 .. k - 1)."""
    def reset(self) -> None:
        """Forgets the buffered samples; the next frame starts with the next sample."""
    def push(self, sample: float) -> Optional[_Float32Array]:
        """Pushes one sample; returns the PSD (shape (n_bins,)) of the frame it
        completes, or None.

        Raises:
            InputError: ``sample`` is NaN, infinite or beyond float32's range.
        """
    def push_many(self, x: _ArrayLike) -> _Float32Array:
        """Pushes many samples; returns the PSDs of the frames they complete,
        shape (n_frames, n_bins), oldest first.

        Raises:
            InputError: ``x`` is not 1-D or holds a NaN or infinity (nothing
                is consumed then).
        """

# --- vector quantisation (LBG) ----------------------------------------------

@final
class Codebook:
    """A vector-quantisation codebook: ``size`` codewords of ``dim`` float32
    components, nearest-codeword encoding (Euclidean; ties go to the lowest
    index).

    Train one with :meth:`train` (Linde, Buzo & Gray 1980, splitting form) or
    wrap given codewords with ``Codebook(codewords)``. Picklable.
    """

    def __new__(cls, codewords: _ArrayLike) -> "Codebook":
        """A codebook holding ``codewords``, shape (size, dim), finite."""
    @staticmethod
    def train(
        vectors: _ArrayLike,
        size: int,
        *,
        seed: int = 0,
        tol: float = 1e-3,
        max_iter: int = 100,
        split: Literal["worst-half", "double"] = "worst-half",
        split_epsilon: float = 0.01,
    ) -> "Codebook":
        """Trains a codebook of ``size`` codewords on ``vectors`` by LBG.

        Starts from the global mean; each round splits codewords c into
        c ± ε·max(|c|, s) (s: the data's RMS spread, so zero components split
        too) and runs Lloyd iterations until the relative improvement
        (D_prev − D)/D ≤ ``tol`` or ``max_iter`` iterations. Empty cells are
        refilled from the most populated cell, never left dead. ``split``:
        ``"worst-half"`` splits the ⌈K/2⌉ cells of largest distortion per
        round (default), ``"double"`` splits every cell (HTK, SPTK). Any size
        ≥ 1 is reached exactly. Deterministic for a ``seed``.

        Args:
            vectors: training vectors, shape (n_vectors, dim), n_vectors ≥ size.
            size: number of codewords, 1 .. 65536.
            seed: seed of the generator that picks refill vectors.
            tol: relative-improvement threshold (≥ 0).
            max_iter: Lloyd iterations allowed per codebook size (≥ 1).
            split: the splitting schedule.
            split_epsilon: relative split perturbation ε, in (0, 1).

        Raises:
            InputError: bad shapes or settings, fewer vectors than codewords,
                a NaN or infinity.
        """
    @property
    def size(self) -> int:
        """Number of codewords."""
    @property
    def dim(self) -> int:
        """Components per codeword."""
    @property
    def codewords(self) -> _Float32Array:
        """The codewords, shape (size, dim), float32 (a copy)."""
    @property
    def distortion_history_(self) -> _Float64Array:
        """Mean squared distance (per vector) after every assignment of
        training: one entry for the mean, then per split round one entry per
        Lloyd iteration. Non-increasing within each codebook size. Empty for
        a codebook made from given codewords."""
    @property
    def history_sizes_(self) -> npt.NDArray[np.int64]:
        """Codebook size at every entry of :attr:`distortion_history_`."""
    @property
    def converged_(self) -> bool:
        """Whether every size reached ``tol`` within ``max_iter`` iterations."""
    @property
    def n_iter_(self) -> int:
        """Lloyd iterations run over all sizes."""
    @property
    def dead_codewords_(self) -> int:
        """Codewords no training vector was nearest to (0 unless the training
        set has fewer distinct vectors than ``size``)."""
    def encode(self, vectors: _ArrayLike) -> npt.NDArray[np.uint16]:
        """Index of the nearest codeword of every vector, shape (n_vectors,),
        uint16. ``vectors`` has shape (n_vectors, dim).

        Raises:
            InputError: wrong shape, a NaN or infinity.
        """
    def distortion(self, vectors: _ArrayLike) -> float:
        """Mean over ``vectors`` (shape (n_vectors, dim), at least one) of the
        squared Euclidean distance to the nearest codeword.

        Raises:
            InputError: wrong shape, no vectors, a NaN or infinity.
        """
    def __len__(self) -> int:
        """Number of codewords."""

# --- goal inference (docs/goals.md) -----------------------------------------

@final
class GoalInference:
    """Which of several candidate goals the hand is heading for: the
    maximum-entropy straight-line posterior (Dragan & Srinivasa 2013)
    evaluated at the position reached in ``lookahead_s`` at the current
    velocity, P(g) ∝ prior_g · exp(−β(|x + τv − g| − |S − g|)) with S the
    movement's start (the first position after construction or
    :meth:`reset`). Defaults: the core's (τ = 0.3 s, β = 5 /m, uniform
    prior), chosen on the mousetrap tuning people. At most 8 goals.
    """

    def __new__(
        cls,
        goals: _ArrayLike,
        prior: Optional[Sequence[float]] = None,
        lookahead_s: Optional[float] = None,
        rationality: Optional[float] = None,
    ) -> "GoalInference":
        """``goals``: (n_goals, 2) positions, m; ``prior``: non-negative
        weights (normalised), one per goal.

        Raises:
            InputError: no goal or more than 8, a prior of the wrong length,
                negative or all zero, or a setting out of range.
        """
    @property
    def lookahead_s(self) -> float:
        """τ, s."""
    @property
    def rationality(self) -> float:
        """ρ, dimensionless (β = ρ / the mean start-to-goal distance)."""
    @property
    def goals(self) -> npt.NDArray[np.float64]:
        """The goals, (n_goals, 2), m."""
    @property
    def posterior(self) -> npt.NDArray[np.float64]:
        """P(goal | motion so far), (n_goals,)."""
    def reset(self) -> None:
        """Starts a new movement (the posterior returns to the prior)."""
    def update(self, position: tuple[float, float], velocity: tuple[float, float]) -> npt.NDArray[np.float64]:
        """One update from a position (m) and a velocity (m/s); the posterior.

        Raises:
            InputError: a non-finite position or velocity.
        """
    def run(self, positions: _ArrayLike, velocities: _ArrayLike) -> npt.NDArray[np.float64]:
        """A whole movement: :meth:`reset`, then an update per row of
        ``positions`` (n, 2; m) and ``velocities`` (n, 2; m/s); the
        posteriors, (n, n_goals)."""

# --- multi-stream discrete HMM (paper §3.2) ----------------------------------

@final
class MultiStreamHmm:
    """A discrete HMM with N states and S independent observation streams,
    stream s with an alphabet of M_s symbols: b_j(O_t) = Π_s b_j^s(O_t^s)
    (paper eq. 7). Probabilities and log-likelihoods are float64; logs are
    natural.

    An observation sequence is an integer array of shape (T, S), or (T,)
    for a single stream. A set of sequences is any iterable of such arrays
    (a numpy array is iterated along its first axis: an (n, T) array is n
    one-stream sequences). Picklable.
    """

    def __new__(
        cls,
        n_states: int,
        n_symbols: Union[int, Sequence[int]],
        *,
        topology: Literal["left-right", "ergodic"] = "left-right",
        max_jump: int = 1,
        seed: int = 0,
    ) -> "MultiStreamHmm":
        """A model with deterministic random parameters drawn from ``seed``.

        ``n_symbols`` is one alphabet size per stream (an int for one
        stream). ``"left-right"`` (the paper's Bakis model) allows i → j only
        for i ≤ j ≤ i + ``max_jump`` and starts in state 0; ``"ergodic"``
        allows every transition. Every free entry starts at a uniform draw in
        [0.5, 1.5) normalised per row, so no free parameter starts near zero.

        Raises:
            InputError: zero states or symbols, an unknown topology.
        """
    @staticmethod
    def from_params(startprob: _ArrayLike, transmat: _ArrayLike, emissionprob: Union[_ArrayLike, Sequence[_ArrayLike]]) -> "MultiStreamHmm":
        """A model with the given parameters.

        Args:
            startprob: π, shape (N,).
            transmat: A, shape (N, N), ``transmat[i, j] = P(q_{t+1}=j | q_t=i)``.
            emissionprob: one (N, M_s) matrix per stream (a list), or one
                (N, M) array for a single stream.

        The topology is read from ``transmat``: left-right (with the largest
        forward jump) if no transition goes backward, else ergodic. Zeros in
        π and A are structural: training keeps them zero.

        Raises:
            InputError: a shape mismatch, a NaN or infinity, a negative entry
                or a row whose sum differs from 1 by more than 1e-6.
        """
    @property
    def n_states(self) -> int:
        """Number of hidden states N."""
    @property
    def n_symbols(self) -> list[int]:
        """Alphabet size M_s of every stream."""
    @property
    def n_streams(self) -> int:
        """Number of streams S."""
    @property
    def topology(self) -> str:
        """``"left-right"`` or ``"ergodic"``."""
    @property
    def max_jump(self) -> Optional[int]:
        """Largest forward jump of a left-right model; None if ergodic."""
    @property
    def startprob_(self) -> _Float64Array:
        """Initial state distribution π, shape (N,) (a copy)."""
    @property
    def transmat_(self) -> _Float64Array:
        """Transition matrix A, shape (N, N) (a copy)."""
    @property
    def emissionprob_(self) -> list[_Float64Array]:
        """One emission matrix per stream, shape (N, M_s) each (copies)."""
    @property
    def history_(self) -> _Float64Array:
        """Total log-likelihood of the training set at every E-step of the
        last :meth:`fit` (each entry scores the parameters before that
        iteration's update). Non-decreasing."""
    @property
    def converged_(self) -> bool:
        """Whether the last :meth:`fit` reached its tolerance before ``n_iter``."""
    @property
    def n_iter_(self) -> int:
        """Iterations run by the last :meth:`fit`."""
    def fit(
        self, sequences: Iterable[_ArrayLike], *, n_iter: int = 100, tol: float = 1e-4, emission_floor: float = 1e-6
    ) -> "MultiStreamHmm":
        """Baum–Welch (scaled forward-backward; Rabiner 1989 eq. 109-110 for
        several sequences) starting from the current parameters; returns self.

        Stops after iteration k ≥ 2 when ``L_k − L_{k−1} ≤ tol·|L_{k−1}|``
        (a relative gain; hmmlearn's ``tol`` is absolute), or after
        ``n_iter`` iterations; stopping at ``n_iter`` is not an error (see
        :attr:`converged_`). Structural zeros of π and A stay exactly zero.

        ``emission_floor`` is an additive pseudo-count ε ≥ 0 (expected
        observations per symbol and state) in the emission update:
        ``b_j^s(k) = (n_jk + ε) / (Σ_k' n_jk' + M_s·ε)``, where n_jk is the
        expected number of times state j emitted symbol k in stream s. Every
        emission probability after fitting is then ≥ ε / (n_j + M_s·ε) > 0,
        so a symbol unseen in training does not score −∞ later. For one
        stream this is hmmlearn's ``CategoricalHMM(emissionprob_prior=1 + ε)``;
        ε = 0 is pure maximum likelihood (hmmlearn's default).

        Raises:
            InputError: an empty set, a sequence of the wrong shape, a symbol
                outside its alphabet, bad settings, or a sequence with
                probability zero under the current model (the model is then
                left unchanged).
        """
    def score(self, seq: _ArrayLike) -> float:
        """Natural-log likelihood ln P(seq | model) by the scaled forward
        algorithm (paper eq. 5-6), exact for long sequences; ``-inf`` for a
        sequence the model cannot produce (hmmlearn raises instead).

        Raises:
            InputError: wrong shape, an empty sequence, a symbol out of range.
        """
    def score_samples(self, sequences: Iterable[_ArrayLike]) -> _Float64Array:
        """ln P(seq | model) of every sequence, shape (n_sequences,).

        Note: hmmlearn's ``score_samples`` returns posteriors instead; here
        it is the per-sequence form of :meth:`score`.
        """
    def viterbi(self, seq: _ArrayLike) -> tuple[float, npt.NDArray[np.int64]]:
        """The most likely state path and its log-probability: returns
        ``(ln P(seq, path | model), path)``, path of shape (T,), ties to the
        lowest state (Viterbi 1967; Rabiner 1989 eq. 32-35). For an
        impossible sequence: ``(-inf, zeros)``."""
    def posteriors(self, seq: _ArrayLike) -> _Float64Array:
        """State posteriors γ_t(i) = P(q_t = i | seq, model), shape (T, N),
        rows summing to one.

        Raises:
            InputError: as :meth:`score`, and for a sequence of probability zero.
        """

# --- assistance laws (paper §4) ----------------------------------------------

def path_fixture_force(positions: _ArrayLike, path: _ArrayLike, stiffness: float = 500.0) -> _Float64Array:
    """The virtual-fixture force of paper eq. 11 at every position:
    ``stiffness · (c − p)`` with c the closest point of the polyline ``path``
    (first segment extended backwards, last one forwards, so there is no
    tangential force past the ends), i.e. a spring orthogonal to the path.

    Args:
        positions: shape (2,) or (n, 2) (planar) or (3,) / (n, 3), m.
        path: waypoints, shape (n_vertices, d), at least two, m.
        stiffness: k_o, N/m (the paper: 0.5 N/mm = 500 N/m), ≥ 0.

    Returns:
        Forces in N, shaped like ``positions``. The obstacle switch-off of
        eq. 11 is applied by :class:`Arbiter`, not here.
    """

def attractive_field(
    positions: _ArrayLike, centre: _ArrayLike, radius: float, stiffness: float = 20.0, core_radius: float = 0.002
) -> _Float64Array:
    """The attractive field of paper eq. 12: toward ``centre`` with magnitude
    ``stiffness · (radius − d)`` for d = ‖centre − p‖ ≤ ``radius``, zero
    outside. Inside ``core_radius`` the force falls linearly to zero at the
    centre (eq. 12 has no direction there).

    Args:
        positions: shape (d,) or (n, d), d = 2 or 3, m.
        centre: shape (d,), m.
        radius: field radius (not the object's), m, ≥ 0.
        stiffness: N/m (the paper: 0.02 N/mm = 20 N/m), ≥ 0.
        core_radius: m, > 0.

    Returns:
        Forces in N, shaped like ``positions``.
    """

def repulsive_field(
    positions: _ArrayLike, centre: _ArrayLike, radius: float, stiffness: float = 20.0, core_radius: float = 0.002
) -> _Float64Array:
    """The repulsive field of paper eq. 13: the negative of
    :func:`attractive_field` (away from ``centre`` within ``radius``)."""

def damping_force(velocities: _ArrayLike, coefficient: float) -> _Float64Array:
    """Viscous damping ``−coefficient · v`` (coefficient in N·s/m, ≥ 0) for
    velocities of shape (d,) or (n, d) in m/s; forces in N."""

class _ArbiterTick(TypedDict):
    """What :meth:`Arbiter.update` returns."""

    force: _Float64Array
    active: str
    active_index: int
    blend: float
    saturated: bool
    rate_limited: bool
    blending: bool
    fault: Optional[str]

class _ArbiterTrace(TypedDict):
    """What :meth:`Arbiter.update_many` returns: one row per tick."""

    force: _Float64Array
    active: npt.NDArray[np.int8]
    active_index: npt.NDArray[np.int64]
    blend: _Float64Array
    saturated: npt.NDArray[np.bool_]
    rate_limited: npt.NDArray[np.bool_]
    blending: npt.NDArray[np.bool_]
    fault: npt.NDArray[np.bool_]

@final
class Arbiter:
    """Maps the decided intent to the active law and gives one safe planar
    force per servo tick (paper §4): following → path fixture (off within
    an obstacle's field radius, eq. 11), aligning → the nearest target's
    attractive field, avoiding → the nearest obstacle's repulsive field,
    stopping → ``stopping_damping`` (default none), None → no force.

    Every switch of law is blended linearly over ``blend_time`` (also the
    start-up ramp), ``damping`` adds viscous damping, the total is clamped
    to ``force_limit`` (keeping its direction) and, if set, its change is
    limited to ``rate_limit·dt`` per tick. The output is always finite with
    norm ≤ ``force_limit``: a NaN or infinite state, scene value or dt gives
    zero force and a fault flag, never an exception.

    The scene is passed with each call: ``path`` (n_vertices, 2) waypoints,
    ``targets`` and ``obstacles`` (n, 3) rows ``[x, y, radius]`` of the
    objects themselves (fields reach ``target_margin`` / ``obstacle_margin``
    beyond them); all in m.

    A model's deployed system has its own settings (the model file's
    ``assistance``): :meth:`from_model` gives that arbiter, the one
    :func:`run_trial` and :func:`mcap_replay` use.
    """

    def __new__(
        cls,
        *,
        fixture_stiffness: float = 500.0,
        target_stiffness: float = 20.0,
        target_margin: float = 0.012,
        obstacle_stiffness: float = 20.0,
        obstacle_margin: float = 0.015,
        target_core_radius: float = 0.002,
        obstacle_core_radius: float = 0.002,
        stopping_damping: float = 0.0,
        damping: float = 0.0,
        blend_time: float = 0.05,
        force_limit: float = 3.3,
        rate_limit: Optional[float] = None,
    ) -> "Arbiter":
        """An arbiter starting from zero force.

        Args:
            fixture_stiffness: path fixture k_o, N/m (paper: 500).
            target_stiffness: target field k, N/m (paper: 20).
            target_margin: target field radius minus the target's, m.
            obstacle_stiffness: obstacle field k, N/m (paper: 20).
            obstacle_margin: obstacle field radius minus the obstacle's, m;
                also where the fixture switches off.
            target_core_radius: radius of the target field's central ramp
                (the force falls linearly to zero at the centre), m.
            obstacle_core_radius: the same for the obstacle field, m.
            stopping_damping: damping while stopping, N·s/m.
            damping: viscous damping added to every law, N·s/m.
            blend_time: blend duration on every switch, s (0: instant).
            force_limit: limit on the force norm, N (a Geomagic Touch: 3.3).
            rate_limit: limit on the change of force, N/s, or None.

        Raises:
            InputError: a NaN, infinite or out-of-range setting.
        """
    @staticmethod
    def paper() -> "Arbiter":
        """The paper's assistance: default laws switched instantly (no
        blending), no damping, no rate limit; the force clamp stays."""
    @staticmethod
    def from_model(model: IntentModel, scene: Optional[Scene] = None) -> "Arbiter":
        """The arbiter of ``model``'s deployed system: its ``assistance``
        settings (:attr:`IntentModel.assistance`), as the one constructor of
        the system (intent-sim's ``System::from_model``) builds it in
        ``scene`` (the settings do not depend on the scene). Starts from zero
        force.

        Raises:
            InputError: the model's parts or its assistance settings are
                invalid (the message names the field).
        """
    @property
    def config(self) -> dict[str, Optional[float]]:
        """The settings, keyed as the constructor's arguments (SI units):
        ``fixture_stiffness``, ``target_stiffness`` (N/m),
        ``target_margin``, ``target_core_radius`` (m),
        ``obstacle_stiffness`` (N/m), ``obstacle_margin``,
        ``obstacle_core_radius`` (m), ``stopping_damping``, ``damping``
        (N·s/m), ``blend_time`` (s), ``force_limit`` (N), ``rate_limit``
        (N/s or None). ``Arbiter(**config)`` rebuilds these settings."""
    @property
    def force(self) -> _Float64Array:
        """The force of the last tick, N, shape (2,)."""
    def reset(self) -> None:
        """Back to zero force and no law; the next force ramps in."""
    def restart_blend(self) -> None:
        """Says the scene passed to ``update`` changed (a new path segment or
        target): the next ticks blend from the present force to the law's
        over ``blend_time``, as on a switch of law, instead of stepping."""
    def context_offsets(
        self,
        position: _ArrayLike,
        targets: Optional[_ArrayLike] = None,
        obstacles: Optional[_ArrayLike] = None,
        *,
        lead: float = 0.0,
        edge: float = 0.002,
        outside: float = 1e-6,
    ) -> _Float64Array:
        """Scene-context log-prior offsets for :meth:`Recognizer.set_context`,
        one per intent in index order (following, aligning, avoiding,
        stopping): aligning is plausible only within this arbiter's target
        field of a target in ``targets`` ((n, 3) rows ``[x, y, radius]``, m),
        avoiding only within its obstacle field of an obstacle; beyond the
        field radius plus ``lead`` (m) their prior falls over a logistic
        ``edge`` (m) to ``outside`` (0 < outside <= 1). Following and
        stopping get 0. Pass only the goal the task waits for as the target.

        Raises:
            InputError: a non-finite position, a negative radius, or a bad
                ``lead`` / ``edge`` / ``outside``.
        """
    def update(
        self,
        intent: _IntentLike,
        position: _ArrayLike,
        velocity: _ArrayLike,
        dt: float,
        *,
        path: Optional[_ArrayLike] = None,
        targets: Optional[_ArrayLike] = None,
        obstacles: Optional[_ArrayLike] = None,
    ) -> _ArbiterTick:
        """One servo tick.

        Args:
            intent: None (no decision), a name from :data:`INTENTS`, or its
                index (-1 = None).
            position: end-effector position, shape (2,), m.
            velocity: end-effector velocity, shape (2,), m/s.
            dt: time since the previous tick, s (> 0; 0.001 at 1 kHz).

        Returns:
            ``force`` (N, shape (2,)), ``active`` (a name from
            :data:`ACTIVE_LAWS`), ``active_index`` (target / obstacle index,
            -1 if none), ``blend`` progress (0-1), the ``saturated``,
            ``rate_limited`` and ``blending`` flags, and ``fault`` (None, or
            why the force is zero).

        Raises:
            InputError: an unknown intent, arrays of the wrong shape, a scene
                object with a negative radius.
        """
    def update_many(
        self,
        intents: Union[_ArrayLike, Sequence[_IntentLike]],
        positions: _ArrayLike,
        velocities: _ArrayLike,
        dt: float,
        *,
        path: Optional[_ArrayLike] = None,
        targets: Optional[_ArrayLike] = None,
        obstacles: Optional[_ArrayLike] = None,
    ) -> _ArbiterTrace:
        """:meth:`update` for n ticks in order, one per row (the state carries
        over from tick to tick, as n calls would).

        Args:
            intents: n intents: an integer array (-1 = None) or a sequence of
                names / None / indices.
            positions, velocities: shape (n, 2), m and m/s.

        Returns:
            Arrays of n rows: ``force`` (n, 2), ``active`` (int8 codes into
            :data:`ACTIVE_LAWS`), ``active_index``, ``blend``, and the bool
            flags ``saturated``, ``rate_limited``, ``blending``, ``fault``.
        """

# --- trained model, window classification, online recogniser (paper §3) -------

def velocity_components(velocities: _ArrayLike, references: _ArrayLike) -> _Float64Array:
    """Splits planar velocities against reference directions (paper eq.
    8-10): returns rows ``[v_p, v_o]`` with v_p = v·d and v_o the part across
    d, signed along d's left normal (d normalised here). A zero-length or
    non-finite reference gives ``[0, |v|]``.

    Args:
        velocities: shape (n, 2), m/s, finite.
        references: shape (n, 2), any length (toward the target, or the path
            tangent).

    Returns:
        shape (n, 2), m/s.
    """

@final
class IntentModel:
    """A trained intent model, the whole deployed system: two codebooks
    (velocity along and across the reference), one multi-stream HMM per
    class, the recogniser settings, the scene context of the decision
    (:attr:`context`) and the arbiter's settings (:attr:`assistance`); the
    content of the versioned JSON model file (``format = "intent-model"``,
    ``version = 2``, documented in docs/model.md; version-1 files load with
    no context and the default ``Arbiter()`` settings). Immutable and
    picklable. :class:`Recognizer`, :meth:`Arbiter.from_model`,
    :func:`run_trial` and :func:`mcap_replay` build their recogniser and
    arbiter from it through one constructor (intent-sim's
    ``System::from_model``). :class:`IntentClassifier` is the
    scikit-learn-style front end.
    """

    def __new__(cls, text: str) -> "IntentModel":
        """A model from the JSON text of a model file.

        Raises:
            InputError: not a model file, another version, a bad field (the
                message names its JSON path) or invalid probabilities.
        """
    @staticmethod
    def train(
        windows: Iterable[_ArrayLike],
        labels: _ArrayLike,
        classes: Sequence[str],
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
        k: int = 16,
        hop: int = 8,
        sample_rate: float = 100.0,
        hysteresis: float = 0.16,
        lbg_tol: float = 1e-4,
        lbg_max_iter: int = 100,
        seed: int = 0,
        context: Literal["none", "gate"] = "none",
        assistance: Optional[dict[str, Optional[float]]] = None,
    ) -> "IntentModel":
        """Trains a model (paper §3): every window's two components are
        framed into PSD vectors (``k``, ``hop``, symmetric Hamming) and
        turned into features; one LBG codebook per stream is trained on all
        frames; each window becomes a sequence of symbol pairs; one HMM per
        class is trained by Baum–Welch (left-right models held to start in
        state 0) from a seeded random start (class c uses seed + 1 + c).
        Priors are uniform. :meth:`train_sim` trains the deployed system
        from simulated trials instead.

        Args:
            windows: (T, 2) arrays of (v_p, v_o), m/s, at least one frame each.
            labels: one class index per window, into ``classes``.
            classes: class names, in model order.
            window: W, frames of the online recogniser's window (≤ 64).
            hysteresis: time a new class must lead before the online
                decision switches, s.
            context: the scene context stored in the model: ``"none"``
                (velocity alone decides, the paper's HMMs) or ``"gate"``
                (aligning only within the pending goal's target field,
                avoiding only within an obstacle's field, with the default
                gate ``lead`` 0 m, ``edge`` 0.002 m, ``outside`` 1e-6). The
                learned table needs positions in a scene: see
                :meth:`train_sim`.
            assistance: the arbiter's settings stored in the model, as
                overrides of ``Arbiter()``'s defaults keyed as
                :attr:`Arbiter.config` (SI units), e.g.
                ``{"target_stiffness": 100.0}``.
            Other arguments as :class:`IntentClassifier` and
            :meth:`Codebook.train` (``lbg_tol``, ``lbg_max_iter``).

        Raises:
            InputError: a class without windows, a window shorter than one
                frame, fewer frames than codewords, bad settings, a NaN, an
                unknown ``context``, an unknown or invalid ``assistance``
                setting (the message names it).
        """
    @staticmethod
    def train_sim(
        seed: int = 0,
        scene: Optional[Scene] = None,
        *,
        features: Literal["power", "log_power"] = "log_power",
        log_floor: float = 1e-8,
        window: int = 2,
        hysteresis: float = 0.08,
        codebook: int = 32,
        states: int = 5,
        context: Literal["none", "gate", "learned", "learned_and_gate"] = "learned_and_gate",
        unassisted_trials: int = 256,
        assisted_trials: int = 32,
        windows_per_class: int = 500,
        assistance: Optional[dict[str, Optional[float]]] = None,
    ) -> "IntentModel":
        """Trains the deployed system from simulated trials, as ``intent
        train --sim`` and ``intent demo`` do (intent-sim's
        ``deploy::train_deployed``): ``unassisted_trials`` unassisted and
        ``assisted_trials`` oracle-assisted trials of the four subjects in
        ``scene`` (default: the paper's), their windows cut to at most
        ``windows_per_class`` per class, class priors from the trials'
        label shares, and the scene context counted from the same samples.
        The defaults are the deployed system's (``DeploySettings``): with
        no keyword, ``train_sim(seed).to_json()`` is the ``model.json`` of
        ``intent demo --seed N``, and ``train_sim(0)`` is
        :meth:`builtin`. Deterministic for a seed; the GIL is released
        (seconds in a release build).

        Args:
            seed: the experiment seed (trial seeds, the window split and the
                training seed derive from it).
            features: ``"log_power"`` (ln of the PSD with ``log_floor``) or
                ``"power"``.
            log_floor: floor added before the logarithm, (m/s)²/Hz.
            window: W, frames of the recogniser's window (also its
                ``min_frames``; 2 frames = 0.24 s).
            hysteresis: time a new class must lead before the decision
                switches, s.
            codebook: codewords per codebook.
            states: HMM states per class.
            context: ``"none"``, ``"gate"`` (the field gate),
                ``"learned"`` (the distance-to-target × distance-to-obstacle
                table counted from the training trials) or
                ``"learned_and_gate"`` (both; their offsets add).
            assistance: overrides of the deployed arbiter's settings
                (fixture 500 N/m, target field 100 N/m with a 30 mm margin
                and an 8 mm ramp, obstacle field 200 N/m with a 20 mm
                margin, 0.05 s blend, 3.3 N limit), keyed as
                :attr:`Arbiter.config` (SI units).

        Raises:
            InputError: bad settings (the message names the argument or
                setting), or training that cannot run (e.g. a class without
                windows in ``scene``).
        """
    @staticmethod
    def builtin() -> "IntentModel":
        """The built-in model: the deployed system of the default ``intent
        demo`` for seed 0 (:meth:`train_sim` with no keyword); the default
        model of :func:`run_trial` and :func:`mcap_replay`."""
    @staticmethod
    def load(path: str) -> "IntentModel":
        """Reads a model file.

        Raises:
            IntentFileError: missing or unreadable, not a model file, another
                version, a bad field or invalid probabilities (the message
                names the file).
        """
    def save(self, path: str) -> None:
        """Writes the model file (pretty JSON) atomically: a temporary file in
        the same folder, then a rename.

        Raises:
            IntentFileError: the file cannot be written.
        """
    def to_json(self) -> str:
        """The JSON text of the model file."""
    @property
    def classes(self) -> list[str]:
        """Class names, in model order."""
    @property
    def priors(self) -> _Float64Array:
        """Class priors, in model order (sum 1)."""
    @property
    def unknown_rule(self) -> Optional[dict[str, Union[str, float]]]:
        """The unknown rule stored in the model (as
        :attr:`Recognizer.unknown_rule`), or None."""
    @property
    def settings(self) -> dict[str, Union[int, float, str]]:
        """The recogniser settings: k, hop, features (and log_floor), window,
        min_frames, sample_rate (Hz), hysteresis (s), window_samples."""
    @property
    def context(self) -> dict[str, Optional[dict]]:
        """The scene context of the decision: ``{"gate": ..., "learned":
        ...}``, each None when absent (both None: velocity alone decides).
        ``gate``: ``lead`` (m), ``edge`` (m), ``outside`` (prior weight far
        from every field). ``learned``: ``cell`` (m), ``cells`` per
        distance, ``shrinkage``, ``weight``, ``offsets`` (shape (cells²,
        n_classes), natural-log offsets, target-distance cell major)."""
    @property
    def assistance(self) -> dict[str, Optional[float]]:
        """The arbiter's settings of the deployed system, keyed as
        :attr:`Arbiter.config` (SI units); :meth:`Arbiter.from_model` builds
        that arbiter."""
    @property
    def adaptations(self) -> list[dict[str, Any]]:
        """The adaptations of the emissions to a person, oldest first (the
        model file's ``adaptations``, docs/model.md): per adaptation
        ``prior_weight``, ``iterations``, ``labelled_windows``,
        ``unlabelled_windows``, ``windows_per_class``,
        ``frames_per_class``; empty for a model as trained."""
    @property
    def codebooks(self) -> list[Codebook]:
        """The two codebooks (parallel stream, then orthogonal), as copies."""
    @property
    def hmms(self) -> list[MultiStreamHmm]:
        """The class models, in class order, as copies."""
    def classify(
        self, windows: Iterable[_ArrayLike]
    ) -> tuple[_Float64Array, _Float64Array, npt.NDArray[np.int64]]:
        """Scores whole windows ((T, 2) arrays of v_p, v_o) under every class:
        returns ``(log_likelihoods, posteriors, predicted)``, the first two of
        shape (n_windows, n_classes), ``predicted`` the argmax class index
        (-1 when the window is impossible under every class)."""

@final
class ServoLoop:
    """The deployed system's one servo loop with its safety layer: what the
    C ABI's ``intent_servo_step`` does, per sample at the caller's stamps.

    Per step: goal acquisition and the pending goal (with a scene), the
    100 Hz recogniser when its sample falls due by the stamps, the arbiter
    on the decision in force; then the safety layer: the force clamped to
    the model's ``force_limit`` (lowered by ``max_force``) and rate
    limited, then held under the device's rating (the Touch's 3.3 N peak,
    falling toward its 0.88 N continuous rating under sustained force); a
    rejected sample (NaN, a repeated or backward stamp) leaves the loop
    unchanged and holds the last force for 3 steps, then ramps it to zero
    over 25 ms; ``enable="released"`` gives zero force at once.

    Args:
        model: the deployed system (default: :meth:`IntentModel.builtin`).
        scene: the task scene (default: none, the heading reference, no
            assistance geometry).
        max_force: the operator's force cap, N (it only lowers the model's
            limit; None or inf: the model's).
        device: the device's force rating: None or ``"touch"`` (the
            default), ``"none"`` (no device clamp: an ideal device, as the
            simulator's), or ``(peak N, continuous N)``.

    Raises:
        InputError: a negative or NaN ``max_force``; a device rating
            outside 0 < continuous <= peak < inf; a model the loop cannot
            run.
    """

    def __new__(
        cls,
        model: Optional[IntentModel] = None,
        scene: Optional[Scene] = None,
        *,
        max_force: Optional[float] = None,
        device: Union[None, str, tuple[float, float]] = None,
    ) -> "ServoLoop":
        """Builds the loop (arguments as for the class)."""
    def run(
        self,
        times_ns: _ArrayLike,
        positions: _ArrayLike,
        velocities: Optional[_ArrayLike] = None,
        enable: Optional[str] = None,
    ) -> dict[str, np.ndarray]:
        """Steps the loop at every row: ``times_ns`` (int, strictly
        increasing, any epoch), ``positions`` (m, (n, 2)), optionally
        ``velocities`` (m/s, (n, 2); default: estimated from the positions
        over one recognition period) and ``enable`` (None or ``"none"``: no
        enable source; ``"held"``; ``"released"``) for every row. Returns
        ``force`` (N, (n, 2): what the device gets), ``label`` (the class
        the arbiter acted on, -1 for a rejected row), ``recognised`` (a
        recognition sample was taken) and ``status`` (0 ran, 1 rejected as
        non-finite, 2 rejected as not after the previous stamp). Releases
        the GIL."""
    def step(
        self,
        time_ns: int,
        position: _ArrayLike,
        velocity: Optional[_ArrayLike] = None,
        enable: Optional[str] = None,
    ) -> tuple[tuple[float, float], int]:
        """One step (arguments as one row of :meth:`run`): the force (fx,
        fy) in N and the status."""
    def set_max_force(self, max_force: Optional[float]) -> None:
        """Sets the operator's force cap, N (None or inf: the model's limit)."""
    def reset(self) -> None:
        """Back to the state after construction (the cap kept)."""
    @property
    def decision(self) -> Optional[str]:
        """The latest decision's class name (None before the first,
        ``"unknown"`` past the model's classes)."""
    @property
    def pending_goal(self) -> Optional[int]:
        """The goal the arbiter acts for (index into the scene's goals; None
        without a scene or before the first step)."""
    @property
    def goal_posterior(self) -> Optional[np.ndarray]:
        """In a scene of candidate goals (``"order": "any"``): P(goal |
        motion so far) per target, in the scene's order (None otherwise)."""
    @property
    def goal_weights(self) -> Optional[np.ndarray]:
        """In a scene of candidate goals: the weight of each target's
        fixture and field in the force (the model's ``goals.arbitration``
        and ``goals.confidence_threshold``; None otherwise)."""
    @property
    def posteriors(self) -> np.ndarray:
        """Posteriors of the latest scored window, in model class order."""

@final
class Recognizer:
    """The online recogniser of a model's deployed system (SPEC §3.5): push
    one velocity sample with its reference direction at the model's sample
    rate (100 Hz); every hop a frame completes, the last W frames are scored
    under every class, and the decision switches only when a new class has
    led for the model's hysteresis time.

    With a ``scene`` and a model that has a context section
    (:attr:`IntentModel.context`), :meth:`push` also takes the end-effector
    position and the pending goal and applies the model's scene context
    there before scoring, exactly as the assisted trial does: the decisions
    of ``push_many(r["velocity"], r["reference"], r["position"],
    r["segment"])`` over a :func:`run_trial` result ``r`` of the same model
    and scene are ``r["decision"]``.
    """

    def __new__(cls, model: IntentModel, scene: Optional[Scene] = None) -> "Recognizer":
        """A fresh recogniser of ``model``'s deployed system in ``scene``
        (intent-sim's ``System::from_model``; without a scene there is no
        context and velocity alone decides).

        Raises:
            InputError: the model's parts do not fit together.
        """
    @property
    def has_context(self) -> bool:
        """Whether a scene context applies (a ``scene`` and a model with a
        context section), so :meth:`push` takes a ``position``."""
    @property
    def classes(self) -> list[str]:
        """Class names, in model order."""
    @property
    def decision(self) -> Optional[str]:
        """The current decision: a name from :attr:`classes`, ``"unknown"``
        (the model's unknown rule found the window to be none of them), or
        None before the window first fills."""
    @property
    def is_unknown(self) -> bool:
        """Whether the current decision is ``"unknown"``."""
    @property
    def unknown_rule(self) -> Optional[dict[str, Union[str, float]]]:
        """The model's unknown rule: ``statistic``
        (``"best_log_likelihood_per_frame"``, ``"posterior_margin"``,
        ``"posterior_certainty"`` or ``"goal_progress"``), ``threshold``
        (windows whose statistic is below it are unknown) and ``unit``
        (``"nats per frame"``, ``"share 0 to 1"`` or ``"share -1 to 1"``);
        None when the model has none."""
    @property
    def unknown_statistic(self) -> float:
        """The unknown rule's statistic at the latest scoring (its unit);
        NaN without a rule or before the first scoring."""
    @property
    def posteriors_(self) -> _Float64Array:
        """Class posteriors of the latest scored window."""
    @property
    def log_likelihoods_(self) -> _Float64Array:
        """Class log-likelihoods of the latest scored window."""
    @property
    def samples(self) -> int:
        """Samples pushed since construction or the last reset."""
    @property
    def context_(self) -> _Float64Array:
        """Per-class log-prior offsets in use (zeros without scene context)."""
    def set_context(self, offsets: _ArrayLike) -> None:
        """Sets per-class log-prior offsets (natural log, one per class in
        :attr:`classes` order; ``-inf`` rules a class out; an empty array
        clears them). From the next scoring on, the posteriors read
        P(class | window, context) ∝ P(window | class)·P(class)·e^offset.
        :meth:`reset` clears them too.

        Raises:
            InputError: a wrong count, NaN or +inf (the offsets in use are kept).
        """
    def reset(self) -> None:
        """Forgets everything heard so far (call it across a gap in the data)."""
    def push(
        self,
        velocity: _ArrayLike,
        reference: _ArrayLike,
        position: Optional[_ArrayLike] = None,
        pending: Optional[int] = None,
    ) -> tuple[Optional[str], float]:
        """Pushes one sample: velocity (2,) in m/s, reference direction (2,)
        (any length; zero or non-finite holds the last valid direction).
        With ``position`` (2,) in m, the scene context's offsets at that
        position, while goal ``pending`` (index into the scene's goals,
        home last; None or -1: unknown, every goal counts) is the one to
        reach, replace the offsets in use before scoring (see
        :meth:`set_context`). Returns ``(decision, posterior of the
        decision)`` (None, 0.0 before the first decision; ``"unknown"``,
        0.0 while the decision is unknown).

        Raises:
            InputError: a non-finite velocity or position (nothing is
                consumed); a ``position`` without a scene context
                (:attr:`has_context`); a ``pending`` without a position or
                below -1.
        """
    def push_many(
        self,
        velocities: _ArrayLike,
        references: _ArrayLike,
        positions: Optional[_ArrayLike] = None,
        pending: Optional[_ArrayLike] = None,
    ) -> tuple[npt.NDArray[np.int64], _Float64Array]:
        """:meth:`push` for n samples (rows of (n, 2) arrays; ``positions``
        (n, 2) in m and ``pending`` n goal indices, -1 for unknown), exactly
        as n calls would: returns the decision index after each sample (-1
        for none; names in :attr:`classes`; ``len(classes)`` for
        ``"unknown"``) and its posterior.

        Raises:
            InputError: as :meth:`push` (checked before anything is
                consumed), or arrays of different lengths.
        """

# --- the simulator (paper §5; SPEC §4) -------------------------------------------

@final
class Scene:
    """A validated planar task scene, SI units: the origin (start and end),
    targets visited in order (each acquired after a dwell inside it),
    obstacles, and the nominal path origin → targets → origin. The JSON file
    format is documented in intent-sim's ``scene`` module (``"units"``:
    ``"m"`` or ``"mm"``). Immutable and picklable.
    """

    @staticmethod
    def default() -> "Scene":
        """The paper's scene (§5.1): object at (−80, 50) mm, destination at
        (80, 50) mm (8 mm radius), obstacle at (0, 45) mm (15 mm radius),
        end-effector 5 mm."""
    @staticmethod
    def from_file(path: str) -> "Scene":
        """Reads a scene file (JSON).

        Raises:
            IntentFileError: unreadable, not JSON, a missing or unknown field,
                or an invalid value (the message names the file and field).
        """
    @staticmethod
    def from_json(text: str) -> "Scene":
        """A scene from JSON text.

        Raises:
            InputError: as :meth:`from_file`, for text.
        """
    def to_json(self, units: Literal["m", "mm"] = "m") -> str:
        """The scene as JSON text with lengths in ``units``."""
    @property
    def origin(self) -> _Float64Array:
        """Start and end point, m, shape (2,)."""
    @property
    def targets(self) -> _Float64Array:
        """Targets in visiting order, rows ``[x, y, radius]``, m."""
    @property
    def obstacles(self) -> _Float64Array:
        """Obstacles, rows ``[x, y, radius]``, m."""
    @property
    def path(self) -> _Float64Array:
        """The nominal path origin → targets → origin, m, shape (k, 2)."""
    @property
    def end_effector_radius(self) -> float:
        """Radius of the end-effector sphere, m."""

def default_scene() -> Scene:
    """The paper's scene; the same as :meth:`Scene.default`."""

def subjects() -> list[str]:
    """Names of the four simulated subjects (different speed, noise and
    tremor), in index order."""

def population(name: str = "default") -> dict:
    """A population of new subjects (``intent demo --new-subjects N
    --population NAME``) as the dict of its file: ``"default"`` (ranges
    around the four paper subjects) or ``"people"`` (fitted to the mousetrap
    tuning people). Per drawn parameter a range ``{"lo", "hi", "spread"}``
    in the parameter's unit (:func:`subject_parameters`), and for a fitted
    one its ``provenance``: the method and each device's speed scale
    (median peak speed m/s and movement time s).

    Raises:
        InputError: no population has this name.
    """

def draw_subjects(population: Union[None, str, dict] = None, *, seed: int = 0, n: int = 20) -> list[dict]:
    """``n`` new subjects drawn from ``population`` (a name of
    :func:`population` or a population dict; default ``"default"``) with
    ``seed``, as ``intent demo --new-subjects n --population ... --seed
    seed`` draws them: subject dicts (:func:`subject_parameters`), each one
    for :func:`run_trial`.

    Raises:
        InputError: no population of that name, or one that cannot be drawn.
    """

def subject_parameters(subject: Union[None, int, str, dict] = None) -> dict:
    """The parameters of a simulated subject (an index into
    :func:`subjects`, a name, or a dict as :func:`run_trial` takes it;
    default subject 1), SI units: Fitts ``fitts_a`` (s) and ``fitts_b``
    (s/bit), ``hand_mass`` (kg), ``hand_stiffness`` (N/m), delays (s),
    ``tremor_amplitude`` (m), ``target_margin`` (fraction of a goal's
    radius), ... (``intent_sim::operator::Subject``).

    Raises:
        InputError: an unknown subject, parameter or an invalid value.
    """

def run_trial(
    scene: Optional[Scene] = None,
    subject: Union[None, int, str, dict] = None,
    assist: Literal["off", "on", "oracle"] = "off",
    seed: int = 0,
    *,
    model: Optional[IntentModel] = None,
    time_cap: float = 60.0,
    record_steps: bool = True,
    record: Optional[str] = None,
) -> dict:
    """Runs one closed-loop trial of ``model``'s deployed system, as ``intent
    sim`` does: the synthetic operator moves the simulated device
    (rapier2d, 1 kHz) through the scene's task; the system's recogniser
    (with the model's scene context at the hand's position) decides at
    100 Hz and its arbiter (the model's ``assistance`` settings) pushes at
    1 kHz. The trial settings are the experiment's. Deterministic for a
    seed: the ``digest`` is what ``intent sim`` prints, and with the
    ``model.json`` of ``intent demo`` and a seed from its summary
    (``assistance.subjects[i].trial_seeds``), ``"on"`` and ``"oracle"``
    reproduce the summary's ``assisted`` / ``oracle`` digests.

    Args:
        scene: the task (default: the paper's).
        subject: index into :func:`subjects`, a name, or a dict of
            parameters (:func:`subject_parameters`' keys; those not given
            are the base subject's) (default: subject 1).
        assist: ``"off"`` (no force; the recogniser still runs and its
            decisions are recorded), ``"on"`` (the recogniser decides the
            intent, the arbiter applies its law) or ``"oracle"`` (the
            arbiter applies the law of the ground-truth intent: perfect
            recognition; the recogniser still runs and is recorded).
        seed: seed of the operator's noise.
        model: the deployed system (default: :meth:`IntentModel.builtin`).
            For ``"on"`` its classes must be the intents in the paper's
            order.
        time_cap: longest simulated time, s.
        record_steps: also return the 1 kHz steps.
        record: write the trial to this MCAP file (as ``intent sim`` does:
            the project's JSON channels, Foxglove scene and pose, the task
            channel; atomically).

    Returns:
        A dict of numpy arrays at 100 Hz: ``time`` (s), ``position`` (m,
        (n, 2)), ``velocity`` (m/s), ``reference`` (unit direction),
        ``label`` (ground-truth intent index), ``decision`` (recogniser's
        decision, -1 for none), ``segment`` (nominal path segment, i.e. the
        pending goal: goals acquired so far), ``progress`` along the path
        (segment + fraction), ``posteriors`` ((n, C) of the latest scored
        window); ``steps``: a dict of 1 kHz
        arrays ``time``, ``position``, ``velocity``, ``force`` (assistance,
        N), ``operator_force``, ``label``, ``assist_label``, ``in_contact``
        (empty without ``record_steps``); ``metrics``: ``completed``,
        ``execution_time`` (s), ``path_error`` (m), peak and RMS assistance
        force (N), contacts, goal entries, sub-movement counts; ``digest``: a
        16-digit hex hash of the 100 Hz samples including the decisions
        (equal for equal trials, with or without ``record_steps``). In a
        scene of candidate goals (``"order": "any"``, ``assist="off"``
        only) the operator chooses its goal from the seed as the
        experiment does, at times heading for another one first: ``goal``
        (target index), ``first_goal`` and ``turn_fraction`` (the change of
        mind, or ``None``); the task and labels are those of the chosen
        target alone.

    Raises:
        InputError: an unknown subject or mode, a model whose classes are
            not the intents in the paper's order (``"on"``), whose sample
            rate is not the simulator's 100 Hz, or without 4 classes
            (``record``); bad settings.
        IntentFileError: ``record`` cannot be written.
    """

def deploy_settings(
    deploy: Union[None, dict, str] = None, *, quick: bool = False, paper: bool = False
) -> dict:
    """The deployed system's settings of an experiment run (``quick``,
    ``paper`` as :func:`run_experiment`) with the ``deploy`` overrides
    merged in, as the dict of their settings JSON: ``train`` (the model
    file's ``training.settings``: ``recognizer`` with ``hysteresis_s`` s,
    ``window`` frames, ``features``; ``codebook_size``, ``n_states``, ...),
    ``unassisted_trials``, ``assisted_trials``, ``windows_per_class``,
    ``context``, ``assistance`` (the model file's: ``fixture_stiffness``
    N/m, ``target_field.stiffness`` N/m, ``target_field.margin`` m, ...)
    and ``unknown``. Its field paths are what ``deploy`` and the study
    grid's ``settings`` take.

    Raises:
        InputError: an override naming no setting (the message lists the
            fields there are), of the wrong type or out of range, naming
            the field.
    """

@overload
def run_experiment(
    *,
    seed: int = 0,
    quick: bool = False,
    paper: bool = False,
    scene: Optional[Scene] = None,
    random_scene: Optional[int] = None,
    new_subjects: int = 0,
    population: Union[None, str, dict] = None,
    subjects: Optional[Sequence[Union[int, str, dict]]] = None,
    deploy: Union[None, dict, str] = None,
    return_model: Literal[False] = False,
) -> dict:
    """Runs the paper's whole experiment in simulation, as ``intent demo``
    does: unassisted trials for training and test, the recognition table
    (codebook sizes 32 and 256 × two training-set sizes), online recognition
    and latency of the deployed model, assistance trials of every subject
    without, with and with perfect (oracle) assistance, and the window-length
    curve. Deterministic for a seed; the GIL is released while it runs.

    Args:
        seed: the experiment seed (every trial seed, the split and the
            training derive from it).
        quick: the small run of ``intent demo --quick`` (20/50 training
            windows per class, 2 assistance trials per subject and
            condition; about a second in a release build) instead of the
            full one (minutes).
        paper: the paper's own system in the loop (``intent demo --paper``).
        scene: the task (default: the paper's, as ``intent demo``; ``--scene``).
            The table's window adapts to it, and a class that cannot occur
            in it (avoiding, when no obstacle blocks the path) is left out
            and never decided (``data["classes_occur"]``).
        random_scene: the random scene of this scene seed instead (each run
            of ``intent demo --random-scenes``); not with ``scene``.
        new_subjects: train on the four subjects, run the held-out and
            assistance trials with this many new subjects drawn from the
            documented population with ``seed`` (``--new-subjects``).
        population: the population they are drawn from (``--population``):
            a name of :func:`population` or a population dict; given
            alone, 20 new subjects.
        subjects: the subjects to simulate, as indices into
            :func:`subjects`, names or subject dicts
            (:func:`subject_parameters`, :func:`draw_subjects`), each once
            (default: all four). In the
            result ``assistance["subjects"][i]["id"]`` numbers the chosen
            subjects 1..n in the order given; ``name`` says which one it is.
        deploy: overrides of the deployed system's settings (``intent demo
            --set``), a dict (or its JSON text) by field path of the
            settings JSON of :func:`deploy_settings`, dotted
            (``{"assistance.fixture_stiffness": 300}``, N/m) or nested
            (``{"assistance": {"fixture_stiffness": 300}}``), merged onto
            the run's own settings (``quick``, ``paper``).
        return_model: also return the deployed model.

    Returns:
        The dict of the ``summary.json`` that ``intent demo --seed N``
        (``--quick``) writes, equal to it for the same arguments:
        ``seed``; ``classes`` (the four intents); ``recognition``
        (``{"<codebook size>": {"train_<n>": {"accuracy", "confusion",
        "train_windows_per_class"}}}``); ``assistance`` (``{"subjects":
        [{"id", "name", "unassisted", "assisted", "oracle", ...}],
        "in_loop_confusion": [[int]]}``, the latter the assisted loop's
        samples by true label and decision, all subjects pooled; each
        condition with ``path_error_mm`` and ``time_s`` as ``{"mean",
        "std"}``, ``contacts`` and more); ``latency_ms`` (``median``,
        ``p90``, ``mean``, ...); ``online``, ``window_curve``, ``data``,
        ``settings``, ``quick``. Numbers that are undefined are ``None``.

        With ``return_model=True``: the tuple ``(summary, model)``, the
        model being the deployed system the assisted and oracle conditions
        ran (the ``model.json`` of ``intent demo``; pass it to
        :func:`run_trial` to rerun one of those trials).

    Raises:
        InputError: ``subjects`` empty, not a list, naming an unknown
            subject or one twice; ``scene`` and ``random_scene`` together;
            a ``deploy`` override naming no setting (the message lists the
            fields there are), of the wrong type or out of range;
            an experiment that cannot run in the given scene (a class that
            occurs but gets too few windows even at W = 4 frames).
    """
@overload
def run_experiment(
    *,
    seed: int = 0,
    quick: bool = False,
    paper: bool = False,
    scene: Optional[Scene] = None,
    random_scene: Optional[int] = None,
    new_subjects: int = 0,
    population: Union[None, str, dict] = None,
    subjects: Optional[Sequence[Union[int, str, dict]]] = None,
    deploy: Union[None, dict, str] = None,
    return_model: Literal[True],
) -> tuple[dict, IntentModel]:
    """:func:`run_experiment` with ``return_model=True``: returns
    ``(summary, model)``, the summary dict and the deployed model."""

# --- MCAP logs (exposed as intent_assist.mcap.inspect / .replay) ----------------

def mcap_inspect(path: str) -> dict:
    """Reads an MCAP file linearly (chunk CRCs checked) and describes it:
    ``file``, ``file_len``, ``profile``, ``library``, ``messages``,
    ``chunks``, ``compressions``, ``attachments``, ``metadata``,
    ``duration_s``, ``channels`` (per channel: ``id``, ``topic``,
    ``schema``, ``schema_encoding``, ``message_encoding``, ``messages``,
    first and last log time in ns), ``faults`` (one message each, with the
    byte offset), ``damaged``, ``truncated``. A damaged file is described up
    to its fault, not refused.

    Raises:
        IntentFileError: missing, unreadable or not an MCAP file.
    """

def mcap_replay(
    path: str,
    model: Optional[IntentModel] = None,
    scene: Optional[Scene] = None,
    topic: Optional[str] = None,
    *,
    reference: Optional[Literal["scene", "heading"]] = None,
    heading_window: float = 0.25,
    max_gap: float = 0.1,
    units: Literal["m", "mm"] = "m",
) -> dict:
    """Replays a log through ``model``'s deployed system, as ``intent
    replay`` does: the velocity stream of ``topic`` (found by schema when
    None: the project's device state, or ROS 2 PoseStamped / TwistStamped /
    Vector3Stamped) resampled to the model rate, split at gaps longer than
    ``max_gap`` s; the reference is the scene's task direction (``scene``,
    or the log's scene channel) or the recent heading. The recogniser (with
    the model's scene context where there is a scene) and the arbiter (the
    model's ``assistance`` settings) come from one constructor
    (intent-sim's ``System::from_model``).

    Args:
        model: the deployed system (default: :meth:`IntentModel.builtin`).
        units: length unit of the log's positions/velocities.

    Returns:
        The summary of ``intent replay --json`` (``file``, ``topic``,
        ``messages_read``, ``samples``, ``duration_s``, ``time_per_class_s``,
        ``switches``, ``accuracy``, ``confusion``, ``warnings``,
        ``truncated``) plus ``latency`` (where the log has labels),
        ``reference``, ``scene_source``, ``segments``, ``classes``, the
        per-sample arrays ``time`` (s), ``segment``, ``velocity`` (m/s),
        ``position`` (m, NaN without positions), ``reference_direction``,
        ``decision`` (-1 for none, ``len(classes)`` for unknown),
        ``posteriors``, ``unknown_statistic`` (the model's unknown rule's
        statistic per sample, NaN without a rule or before the first
        scoring), ``force`` (N), ``label`` (-1 for none), the rule as
        ``unknown_rule`` (as :attr:`Recognizer.unknown_rule`, None without)
        and ``unknown_threshold`` (None without), and ``log`` (what
        :func:`mcap_inspect` reports). ``time_per_class_s`` has the classes,
        ``undecided`` and ``unknown`` (0 without a rule); ``confusion`` has
        ``unknown`` per true class beside ``undecided``: an unknown decision
        on a labelled sample counts as wrong in ``accuracy``.

    Raises:
        IntentFileError: unreadable, not MCAP, or no replayable channel.
        InputError: an unknown or ambiguous topic, bad options, a scene
            reference without a scene.
    """

@final
class LiveSession:
    """``intent live``'s loop on a Rust thread that never holds the GIL
    (use :class:`intent_assist.live.Live`).

    Starts at construction: a ROS 2 node (ros2-client on RustDDS, 127.0.0.1
    only unless ``networks`` names other local addresses) subscribes to the
    pose, waits up to ``match_timeout`` s for the driver, then answers every
    pose with a force (N) until :meth:`stop`, ending with a zero force.

    Args:
        model: the deployed system (default: :meth:`IntentModel.builtin`).
        scene: the task scene (default: none, the heading reference).
        pose_topic: pose topic. pose_msg: ``"pose"`` (PoseStamped),
            ``"twist"`` (TwistStamped) or ``"omni-state"`` (OmniState).
        force_topic: force topic. force_msg: ``"wrench"`` (WrenchStamped)
            or ``"omni-feedback"`` (OmniFeedback).
        decision_topic, posterior_topic: std_msgs/String and
            Float64MultiArray outputs.
        unknown_topic: std_msgs/Float64MultiArray [statistic, threshold]
            of the model's unknown rule, published only with a rule
            (default ``/intent/unknown``).
        goal_topic: std_msgs/Float64MultiArray, P(goal | motion so far)
            per target, published only in a scene of candidate goals
            (``"order": "any"``; default ``/intent/goal``).
        units: ``"m"`` or ``"mm"`` (default: m, mm for OmniState).
        plane: ``"xy"``, ``"xz"`` or ``"yz"``: the device axes of the model's plane.
        domain: DDS domain id (default: ``ROS_DOMAIN_ID``, else 0).
        networks: extra local addresses for DDS.
        max_pose_age: oldest stamp accepted, s behind the freshest offset
            between the driver's stamps and this host's monotonic clock.
        match_timeout: longest wait for the driver, s.
        record: path of an MCAP recording (replays with ``intent replay``).
        max_force: the operator's force cap, N; lowers the model's
            ``force_limit``, never raises it.
        enable: the enable (deadman) input: ``None`` (no enable source:
            assistance acts throughout) or ``"button"``: assistance only
            while a stylus button is held (``button_topic``,
            omni_msgs/OmniButtonEvent), zero force before the first event
            and whenever released.
        device: the device's force rating, as for :class:`ServoLoop`
            (None or ``"touch"``, the default; ``"none"``; or
            ``(peak N, continuous N)``).

    Raises:
        InputError: an unknown option value.
    """

    def __new__(
        cls,
        model: Optional[IntentModel] = None,
        scene: Optional[Scene] = None,
        *,
        pose_topic: str = "/phantom/pose",
        pose_msg: str = "pose",
        force_topic: str = "/phantom/force_feedback",
        force_msg: str = "omni-feedback",
        decision_topic: str = "/intent/decision",
        posterior_topic: str = "/intent/posterior",
        unknown_topic: Optional[str] = None,
        goal_topic: Optional[str] = None,
        units: Optional[str] = None,
        plane: str = "xy",
        domain: Optional[int] = None,
        networks: Optional[Sequence[str]] = None,
        max_pose_age: float = 0.05,
        match_timeout: float = 60.0,
        record: Optional[str] = None,
        max_force: Optional[float] = None,
        enable: Optional[str] = None,
        button_topic: str = "/phantom/button",
        device: Union[None, str, tuple[float, float]] = None,
    ) -> "LiveSession":
        """Starts the session thread (arguments as for the class)."""
    @property
    def status(self) -> str:
        """What the session is doing ("waiting for ...", "matched; running")."""
    @property
    def running(self) -> bool:
        """Whether the session thread is still running."""
    def stop(self) -> dict[str, object]:
        """Stops the session (final zero force); its report: ``poses``,
        ``used``, ``ignored``, ``ahead`` (of the ignored, stamped ahead of
        the driver's clock offset), ``restarts``, ``forces``, ``samples``,
        ``latency_p50_us``, ``latency_p99_us``, ``latency_max_us``,
        ``recorded``, ``exit``.

        Raises:
            InputError: the session could not run (no match in time, ...)
                or was already stopped.
        """
    def wait(self) -> dict[str, object]:
        """Waits for the session to end by itself; its report (as :meth:`stop`)."""


def recordings_read_csv(
    path: Union[str, "os.PathLike[str]"],
    *,
    columns: Optional[Sequence[str]] = None,
    header: bool = True,
    delimiter: str = ",",
    time: Literal["s", "ms", "ns"] = "s",
    units: Literal["m", "mm", "px"] = "m",
    px_size: Optional[float] = None,
    plane: Literal["xy", "yz", "xz", "fit"] = "xy",
    dims: int = 2,
    rate: float = 100.0,
    max_gap: float = 0.1,
) -> dict[str, Any]:
    """Reads a CSV recording (docs/recordings.md) at ``rate`` Hz: ``t`` (s
    since the first row), ``segment``, ``position`` (m) and ``velocity``
    (m/s) as ``(n, 2)`` arrays (``(n, 3)`` with ``dims=3``), ``rows``,
    ``columns``, ``rate_hz``, ``gaps`` [(start s, end s)], ``projection``
    (``u``, ``v``, ``normal``, ``rms_residual_m``; None in 3-D) and
    ``warnings``. A bad row raises ``IntentFileError`` naming the line and
    column. Exposed as ``intent_assist.io.read_csv``."""

def recordings_evaluate(
    paths: Sequence[str],
    *,
    group_by: Optional[str] = None,
    model: Optional["IntentModel"] = None,
    labels: Optional[str] = None,
    label_from_scene: bool = False,
    scene: Optional[str] = None,
    v_rest: Optional[float] = None,
    t_rest: Optional[float] = None,
    codebook: Optional[int] = None,
    states: Optional[int] = None,
    window: Optional[int] = None,
    windows_per_class: Optional[int] = None,
    deploy: Optional[Union[Mapping[str, Any], str]] = None,
    reference: Optional[Literal["scene", "heading"]] = None,
    seed: int = 0,
    bootstrap_seed: int = 0,
    time: Literal["s", "ms", "ns"] = "s",
    units: Literal["m", "mm", "px"] = "m",
    px_size: Optional[float] = None,
    plane: Literal["xy", "yz", "xz", "fit"] = "xy",
    max_gap: float = 0.1,
) -> str:
    """Scores ``model`` (default: the built-in one) on labelled recordings,
    or with ``group_by`` and no model cross-validates the training recipe
    leaving one group out; the JSON text of ``intent eval --json``. Used by
    ``intent_assist.eval``."""

def recordings_adapt(
    paths: Sequence[str],
    *,
    model: Optional["IntentModel"] = None,
    prior_weight: Optional[float] = None,
    iterations: Optional[int] = None,
    unlabelled: bool = False,
    labels: Optional[str] = None,
    label_from_scene: bool = False,
    scene: Optional[str] = None,
    v_rest: Optional[float] = None,
    t_rest: Optional[float] = None,
    time: Literal["s", "ms", "ns"] = "s",
    units: Literal["m", "mm", "px"] = "m",
    px_size: Optional[float] = None,
    plane: Literal["xy", "yz", "xz", "fit"] = "xy",
    max_gap: float = 0.1,
) -> "IntentModel":
    """``model`` (default: the built-in one) adapted to the person of the
    recordings, as ``intent adapt`` does: MAP re-estimation of the
    emissions with the model as the prior (``prior_weight`` τ, default
    :data:`DEFAULT_PRIOR_WEIGHT`; ``iterations``, default 1), from labelled
    windows or, with ``unlabelled``, by soft EM over the class posteriors.
    Exposed as ``intent_assist.eval.adapt``."""

def recordings_adaptation_gain(
    paths: Sequence[str],
    *,
    group_by: str,
    first: int = 5,
    prior_weight: Optional[float] = None,
    iterations: Optional[int] = None,
    unlabelled: bool = False,
    labels: Optional[str] = None,
    label_from_scene: bool = False,
    scene: Optional[str] = None,
    v_rest: Optional[float] = None,
    t_rest: Optional[float] = None,
    codebook: Optional[int] = None,
    states: Optional[int] = None,
    window: Optional[int] = None,
    windows_per_class: Optional[int] = None,
    deploy: Optional[Union[Mapping[str, Any], str]] = None,
    reference: Optional[Literal["scene", "heading"]] = None,
    seed: int = 0,
    bootstrap_seed: int = 0,
    time: Literal["s", "ms", "ns"] = "s",
    units: Literal["m", "mm", "px"] = "m",
    px_size: Optional[float] = None,
    plane: Literal["xy", "yz", "xz", "fit"] = "xy",
    max_gap: float = 0.1,
) -> str:
    """The adaptation experiment of ``intent eval --adapt-first``: per
    ``group_by`` group, the recipe trained on the other groups, adapted on
    the group's ``first`` recordings (sorted by path), both models scored on
    its other recordings; the JSON text (keys in docs/recordings.md).
    Exposed as ``intent_assist.eval.adaptation_gain``."""
