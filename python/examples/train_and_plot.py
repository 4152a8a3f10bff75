"""Train one multi-stream HMM per intent class on simulated hand velocities,
classify held-out windows, and plot (a notebook-style walk through the API).

The velocities come from a small numpy generator of the four motions
(following a path, aligning with a target, avoiding an obstacle, stopping),
sampled at 100 Hz, already split into the components along (v_p) and
across (v_o) the reference direction. Run:

    python python/examples/train_and_plot.py [output.png]
"""

from __future__ import annotations

import sys

import numpy as np

import intent_assist as ia

RATE = 100.0  # Hz (paper §3.1)
WINDOW = 96  # samples per window: 11 PSD frames of 16 samples, hop 8
CODEBOOK_SIZE = 16


# %% Simulated motion: (v_p, v_o) windows per class, m/s.
def simulate(intent: str, rng: np.random.Generator) -> np.ndarray:
    t = np.arange(WINDOW) / RATE
    tremor = 0.002 * rng.normal(size=(WINDOW, 2))
    if intent == "following":  # steady speed along the path
        v = np.stack([0.06 + 0.01 * np.sin(2 * np.pi * 0.5 * t + rng.uniform(0, 6)), 0.004 * rng.normal(size=WINDOW)], 1)
    elif intent == "aligning":  # slow corrective sub-movements toward the target
        f = rng.uniform(1.5, 3.0)
        v = np.stack([0.015 * np.sin(2 * np.pi * f * t), 0.012 * np.cos(2 * np.pi * f * t + rng.uniform(0, 6))], 1)
    elif intent == "avoiding":  # a detour: large sideways bell
        centre = rng.uniform(0.3, 0.6)
        v = np.stack([0.04 + 0 * t, 0.05 * np.exp(-(((t - centre) / 0.15) ** 2))], 1)
    else:  # stopping: tremor only
        v = np.zeros((WINDOW, 2))
    return v + tremor


rng = np.random.default_rng(0)
train = {c: [simulate(c, rng) for _ in range(40)] for c in ia.INTENTS}
test = [(k, simulate(c, rng)) for k, c in enumerate(ia.INTENTS) for _ in range(25)]


# %% PSD frames of both components (paper §3.1), then one codebook per stream.
def frames(window: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return ia.psd_frames(window[:, 0]), ia.psd_frames(window[:, 1])


train_frames = {c: [frames(w) for w in ws] for c, ws in train.items()}
books = [
    ia.Codebook.train(np.concatenate([f[s] for fs in train_frames.values() for f in fs]), CODEBOOK_SIZE, seed=s)
    for s in (0, 1)
]


def symbols(psd_pair: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    return np.stack([books[0].encode(psd_pair[0]), books[1].encode(psd_pair[1])], axis=1)


# %% One left-right 5-state two-stream HMM per class (paper §3.2).
models = [
    ia.MultiStreamHmm(5, [CODEBOOK_SIZE, CODEBOOK_SIZE], seed=k).fit(
        [symbols(f) for f in train_frames[c]], n_iter=50, emission_floor=1e-2
    )
    for k, c in enumerate(ia.INTENTS)
]

# %% Classify held-out windows: the class whose model scores highest.
truth = np.array([k for k, _ in test])
scores = np.array([[m.score(symbols(frames(w))) for m in models] for _, w in test])
predicted = scores.argmax(axis=1)
confusion = np.zeros((4, 4), dtype=int)
np.add.at(confusion, (truth, predicted), 1)
accuracy = np.trace(confusion) / confusion.sum()
print(f"accuracy on {len(test)} held-out windows: {accuracy:.1%}")
print(confusion)

# %% Plots (a non-interactive backend is fine: the figure is saved).
if __name__ == "__main__":
    import matplotlib.pyplot as plt

    from intent_assist import plotting

    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    demo = np.concatenate([train[c][0] for c in ia.INTENTS])
    labels = np.repeat(np.arange(4), WINDOW)
    plotting.plot_velocity_components(np.arange(len(demo)) / RATE, demo[:, 0], demo[:, 1], labels, ax=axes[0, 0])
    plotting.plot_psd_frames(ia.psd_frames(demo[:, 1]), ax=axes[0, 1])
    plotting.plot_distortion_history(books[0], ax=axes[1, 0])
    plotting.plot_confusion_matrix(confusion, ax=axes[1, 1])
    fig.tight_layout()
    out = sys.argv[1] if len(sys.argv) > 1 else "train_and_plot.png"
    fig.savefig(out)
    print(f"wrote {out}")
