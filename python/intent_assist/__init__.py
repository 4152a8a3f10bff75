"""intent_assist: motion-intention recognition with multi-stream discrete HMMs
and haptic assistance for teleoperation (Yu, Dubey & Pernalete, ICRA 2005).

numpy in, numpy out, over the Rust core ``intent-core``:

- PSD framing of a velocity component: :func:`psd_frames`, :class:`PsdFramer`;
- vector quantisation (LBG): :class:`Codebook`;
- multi-stream discrete HMMs (Baum-Welch, scoring, Viterbi): :class:`MultiStreamHmm`;
- goal inference: :class:`GoalInference`, the posterior over candidate
  goals from the hand's positions and velocities;
- the intent classifier (PSD → codebooks → one HMM per class, scikit-learn
  conventions, JSON model file): :class:`IntentClassifier` over
  :class:`IntentModel`, and the online :class:`Recognizer`;
  :func:`velocity_components` splits velocities against reference directions;
- the deployed system: an :class:`IntentModel` file holds the recogniser,
  its scene context and the arbiter's settings (:meth:`IntentModel.train_sim`
  trains it as ``intent demo`` does, :meth:`IntentModel.builtin` is the
  built-in one); :class:`Recognizer`, :meth:`Arbiter.from_model`,
  :func:`run_trial` and :func:`mcap.replay <intent_assist.mcap.replay>`
  build theirs from it; :class:`ServoLoop` is the deployed system's one
  servo loop with its safety layer (the C ABI's step), for a device driven
  from Python;
- the simulator: :func:`run_trial` of the synthetic operator in a
  :class:`Scene` (:func:`default_scene` is the paper's), :func:`subjects`,
  and the paper's whole experiment, :func:`run_experiment` (the
  ``summary.json`` of ``intent demo`` as a dict, and its deployed model;
  :func:`deploy_settings` shows the deployed system's settings it can override);
- MCAP logs: :mod:`intent_assist.mcap` (``inspect``, ``replay``);
- assistance laws and the arbiter: :func:`path_fixture_force`,
  :func:`attractive_field`, :func:`repulsive_field`, :func:`damping_force`,
  :class:`Arbiter`;
- errors: :class:`IntentError` (base), :class:`InputError` (also a
  ``ValueError``), :class:`IntentFileError` (also an ``OSError``).

Units are SI throughout (m, m/s, N, N/m, s). Heavy calls release the GIL.
"""

from ._intent import (
    ACTIVE_LAWS,
    INTENTS,
    Arbiter,
    Codebook,
    GoalInference,
    InputError,
    IntentError,
    IntentFileError,
    IntentModel,
    MultiStreamHmm,
    PsdFramer,
    Recognizer,
    Scene,
    ServoLoop,
    __version__,
    attractive_field,
    damping_force,
    default_scene,
    deploy_settings,
    path_fixture_force,
    psd_frames,
    repulsive_field,
    run_experiment,
    draw_subjects,
    population,
    run_trial,
    subject_parameters,
    subjects,
    velocity_components,
)
from . import mcap, sim
from .classifier import IntentClassifier

__all__ = [
    "ACTIVE_LAWS",
    "INTENTS",
    "Arbiter",
    "Codebook",
    "GoalInference",
    "InputError",
    "IntentError",
    "IntentClassifier",
    "IntentFileError",
    "IntentModel",
    "MultiStreamHmm",
    "PsdFramer",
    "Recognizer",
    "Scene",
    "ServoLoop",
    "__version__",
    "attractive_field",
    "mcap",
    "sim",
    "damping_force",
    "default_scene",
    "deploy_settings",
    "path_fixture_force",
    "psd_frames",
    "repulsive_field",
    "run_experiment",
    "draw_subjects",
    "population",
    "run_trial",
    "subject_parameters",
    "subjects",
    "velocity_components",
]
