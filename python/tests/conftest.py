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
