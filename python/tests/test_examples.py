"""The examples run end to end with a non-interactive matplotlib backend."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize("script", sorted(EXAMPLES.glob("*.py")), ids=lambda p: p.name)
def test_example_runs_and_plots(script, tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "figure.png"
    env = dict(os.environ, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path))
    result = subprocess.run(
        [sys.executable, str(script), str(out)], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stderr
    assert out.is_file() and out.stat().st_size > 10_000
    assert "accuracy" in result.stdout


def test_plotting_helpers_draw_on_given_axes():
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    import intent_assist as ia
    from intent_assist import plotting

    fig, axes = plt.subplots(1, 3)
    t = np.arange(50) / 100
    assert plotting.plot_velocity_components(t, np.sin(t), np.cos(t), np.repeat([0, 3], 25), ax=axes[0]) is axes[0]
    path = np.array([[0.0, 0.0], [0.08, 0.05]])
    plotting.plot_trajectory(path, path=path, targets=[[0.08, 0.05, 0.008]], obstacles=[[0.0, 0.045, 0.015]], ax=axes[1])
    assert len(axes[1].patches) == 2
    plotting.plot_psd_frames(ia.psd_frames(np.sin(np.arange(200))), ax=axes[2])
    plt.close(fig)
    trial = ia.run_trial(seed=1, record_steps=False)
    drawn = plotting.plot_trial(trial)
    assert len(drawn) == 2 and drawn[1].lines
    plt.close("all")
