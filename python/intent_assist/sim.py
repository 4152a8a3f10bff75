"""The simulator (paper §5): the task scene, closed-loop trials of the
synthetic operator on the simulated haptic device, and the paper's whole
experiment (what ``intent demo`` runs).

    from intent_assist import sim
    result = sim.run_trial(sim.default_scene(), subject=0, assist="on", seed=1)  # built-in model
    summary, model = sim.run_experiment(seed=0, quick=True, return_model=True)
    seed = summary["assistance"]["subjects"][0]["trial_seeds"][0]
    again = sim.run_trial(subject=0, seed=seed, assist="on", model=model)
    assert again["digest"] == summary["assistance"]["subjects"][0]["assisted"]["digests"][0]
    stiff = sim.run_experiment(seed=0, quick=True, deploy={"assistance.fixture_stiffness": 300.0})
    sim.deploy_settings()["assistance"]["fixture_stiffness"]   # 500.0 N/m: the names deploy takes
"""

from ._intent import Scene, default_scene, deploy_settings, draw_subjects, population, run_experiment, run_trial, subject_parameters, subjects

__all__ = ["Scene", "default_scene", "deploy_settings", "draw_subjects", "population", "run_experiment", "run_trial", "subject_parameters", "subjects"]
