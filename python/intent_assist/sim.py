"""The simulator (paper §5): the task scene and closed-loop trials of the
synthetic operator on the simulated haptic device.

    from intent_assist import sim
    result = sim.run_trial(sim.default_scene(), subject=0, assist="off", seed=1)
"""

from ._intent import Scene, default_scene, run_trial, subjects

__all__ = ["Scene", "default_scene", "run_trial", "subjects"]
