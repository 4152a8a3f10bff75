"""Shared helpers: seeded random models and sequences."""

from __future__ import annotations

import numpy as np
import pytest


def random_stochastic(rng: np.random.Generator, rows: int, cols: int, mask: np.ndarray | None = None) -> np.ndarray:
    """Rows of positive random probabilities (zero where ``mask`` is False)."""
    m = rng.uniform(0.2, 1.0, size=(rows, cols))
    if mask is not None:
        m = np.where(mask, m, 0.0)
    return m / m.sum(axis=1, keepdims=True)


def left_right_mask(n: int, max_jump: int) -> np.ndarray:
    i, j = np.indices((n, n))
    return (j >= i) & (j - i <= max_jump)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20050418)


RATE = 100.0  # Hz
WINDOW_SAMPLES = 72  # 8 PSD frames of 16 samples, hop 8


def simulated_window(intent: str, rng: np.random.Generator, n: int = WINDOW_SAMPLES) -> np.ndarray:
    """(n, 2) velocity components (v_p, v_o), m/s, of a crude motion of each class."""
    t = np.arange(n) / RATE
    tremor = 0.002 * rng.normal(size=(n, 2))
    if intent == "following":
        v = np.stack([0.06 + 0.01 * np.sin(2 * np.pi * 0.5 * t + rng.uniform(0, 6)), 0.004 * rng.normal(size=n)], 1)
    elif intent == "aligning":
        f = rng.uniform(1.5, 3.0)
        v = np.stack([0.015 * np.sin(2 * np.pi * f * t), 0.012 * np.cos(2 * np.pi * f * t + rng.uniform(0, 6))], 1)
    elif intent == "avoiding":
        centre = rng.uniform(0.2, 0.5)
        v = np.stack([0.04 + 0 * t, 0.05 * np.exp(-(((t - centre) / 0.15) ** 2))], 1)
    else:
        v = np.zeros((n, 2))
    return v + tremor


def simulated_set(rng: np.random.Generator, per_class: int):
    import intent_assist as ia

    windows, labels = [], []
    for c in ia.INTENTS:
        for _ in range(per_class):
            windows.append(simulated_window(c, rng))
            labels.append(c)
    return windows, np.array(labels)
