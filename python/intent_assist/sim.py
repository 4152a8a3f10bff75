"""The simulator (paper §5): the task scene, closed-loop trials of the
synthetic operator on the simulated haptic device, and the paper's whole
experiment (what ``intent demo`` runs).

    from intent_assist import sim
    result = sim.run_trial(sim.default_scene(), subject=0, assist="off", seed=1)
    summary = sim.run_experiment(seed=0, quick=True)   # summary.json as a dict
"""

from ._intent import Scene, default_scene, run_experiment, run_trial, subjects

__all__ = ["Scene", "default_scene", "run_experiment", "run_trial", "subjects"]
