"""The paper's pipeline on the simulator, notebook style: unassisted trials
of the four synthetic subjects give labelled windows; an IntentClassifier is
trained on them and tested on held-out trials; its model then drives the
online recogniser inside assisted trials, compared with unassisted ones
(paper Figs. 8-11 and Tables 1-3 in miniature). Run:

    python python/examples/simulated_trials.py [output.png]
"""

from __future__ import annotations

import sys

import numpy as np

import intent_assist as ia

WINDOW = 72  # samples: 8 PSD frames of 16 samples, hop 8 (the default W)
scene = ia.default_scene()


# %% Labelled windows of (v_p, v_o) from unassisted trials (no straddling windows).
def windows_of(trial):
    comp = ia.velocity_components(trial["velocity"], trial["reference"])
    out, labels = [], []
    for start in range(0, len(comp) - WINDOW, 8):
        lab = trial["label"][start : start + WINDOW]
        if (lab == lab[0]).all():
            out.append(comp[start : start + WINDOW])
            labels.append(ia.INTENTS[lab[0]])
    return out, labels


train_x, train_y, test_x, test_y = [], [], [], []
for subject in range(4):
    for seed in range(3):
        trial = ia.run_trial(scene, subject, "off", seed=seed, record_steps=False)
        x, y = windows_of(trial)
        (test_x if seed == 2 else train_x).extend(x)
        (test_y if seed == 2 else train_y).extend(y)
print(f"{len(train_x)} training and {len(test_x)} test windows")

# %% Train (PSD -> one codebook per component -> one HMM per class) and test.
clf = ia.IntentClassifier(codebook_size=32, n_iter=50).fit(train_x, train_y)
predicted = clf.predict(test_x)
print(f"accuracy on held-out trials: {clf.score(test_x, test_y):.1%} (a synthetic operator, not the paper's subjects)")
confusion = np.zeros((4, 4), dtype=int)
index = {c: i for i, c in enumerate(clf.classes_)}
for t, p in zip(test_y, predicted):
    confusion[index[t], index[p]] += 1
print(confusion)

# %% Assisted vs unassisted trials of subject 1 (same seed: same noise).
free = ia.run_trial(scene, 0, "off", seed=7)
assisted = ia.run_trial(scene, 0, "on", seed=7, model=clf.model_)
for name, r in (("off", free), ("on", assisted)):
    m = r["metrics"]
    print(f"assist {name:>3}: time {m['execution_time']:.2f} s, path error {m['path_error'] * 1e3:.2f} mm, "
          f"peak force {m['peak_assistance_force']:.2f} N, contacts {m['contacts']}")

# %% Figures: velocity components with labels, trajectories, confusion.
if __name__ == "__main__":
    import matplotlib.pyplot as plt

    from intent_assist import plotting

    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    comp = ia.velocity_components(free["velocity"], free["reference"])
    plotting.plot_velocity_components(free["time"], comp[:, 0], comp[:, 1], free["label"], ax=axes[0, 0])
    axes[0, 0].set_title("velocity components, unassisted (Fig. 8)")
    plotting.plot_trajectory(free["position"], scene.path, scene.targets, scene.obstacles, label="unassisted", ax=axes[0, 1])
    plotting.plot_trajectory(assisted["position"], label="assisted", ax=axes[0, 1])
    axes[0, 1].set_title("trajectories (Figs. 10-11)")
    plotting.plot_confusion_matrix(confusion, list(clf.classes_), ax=axes[1, 0])
    force = np.linalg.norm(assisted["steps"]["force"], axis=1)
    axes[1, 1].plot(assisted["steps"]["time"], force)
    axes[1, 1].set_xlabel("time (s)")
    axes[1, 1].set_ylabel("assistance force (N)")
    fig.tight_layout()
    out = sys.argv[1] if len(sys.argv) > 1 else "simulated_trials.png"
    fig.savefig(out)
    print(f"wrote {out}")
