#!/usr/bin/env python3
"""Where the reference classifier's goal-free accuracy comes from, and where
the HMM loses it: the reference refitted on parts of its window statistics
and on other window lengths, and the HMM's decisions by class and by speed,
on one samples file of `intent eval --cv --samples` (docs/people.md,
"Why the HMM loses goal-free"). A diagnostic, not a benchmark: folds are
5 `GroupKFold` groups of people (faster than leave one person out), so
compare its rows with each other, not with the benchmark's table. Run it on
tuning people only (mousetrap subjects 1-30).

    python scripts/people_ablation.py bench-tune/runs/mousetrap/goal-free-people-samples.csv
"""
import argparse

import numpy as np
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.model_selection import GroupKFold

from intent_assist import reference
from intent_assist.scoring import read_samples

CLASSES = ("following", "aligning", "stopping")
#: (window s, feature set) rows; window 0.01 s is the current sample alone.
ROWS = ((0.24, "all"), (0.10, "all"), (0.50, "all"), (0.01, "current"),
        (0.24, "scale-free"), (0.24, "shape"))
#: Speed bands of the HMM's following decisions, m/s.
SPEED_BANDS = ((0.0, 0.01), (0.01, 0.05), (0.05, 0.15), (0.15, 0.4), (0.4, np.inf))


def feature_set(samples, window_s, kind):
    """The reference's features over `window_s`, or a part of them: the
    current sample (speed, v_p, v_o), every statistic divided by the
    window's peak speed (scale-free), or only statistics of the speed's
    shape (standard deviations and speed over the window's peak)."""
    x = reference.features(samples, window_s=window_s)
    mean_vp, sd_vp, mean_vo, sd_vo, mean_abs_vo, mean_speed, peak, speed, vp, vo = x.T
    peak = np.maximum(peak, 1e-6)
    if kind == "current":
        return np.stack([speed, vp, vo], 1)
    if kind == "scale-free":
        return np.stack([mean_vp, sd_vp, mean_vo, sd_vo, mean_abs_vo, mean_speed, speed, vp, vo], 1) / peak[:, None]
    if kind == "shape":
        return np.stack([sd_vp, sd_vo, speed / peak, mean_speed / peak], 1)
    return x


def accuracy(samples, decided):
    """Overall and per-class accuracy (%) on the labelled samples."""
    labelled = np.isin(samples.label, CLASSES)
    overall = 100 * np.mean(decided[labelled] == samples.label[labelled])
    per_class = {c: 100 * np.mean(decided[samples.label == c] == c) for c in CLASSES}
    return overall, per_class


def refit(samples, x, seed):
    """Predictions of the reference refitted on `x`, 5 folds by group."""
    labelled = np.isin(samples.label, CLASSES)
    decided = np.full(len(samples), "", dtype=object)
    for train, test in GroupKFold(5).split(x, samples.label, samples.group):
        train = train[labelled[train]]
        model = HistGradientBoostingClassifier(random_state=seed).fit(x[train], samples.label[train])
        decided[test] = model.predict(x[test])
    return decided


def line(name, overall, per_class):
    classes = "  ".join(f"{c} {v:5.1f}" for c, v in per_class.items())
    return f"{name:32s} {overall:5.1f} %  {classes}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("samples", help="the CSV of `intent eval --cv --samples`")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    samples = read_samples(args.samples)
    for window_s, kind in ROWS:
        decided = refit(samples, feature_set(samples, window_s, kind), args.seed)
        print(line(f"reference, {window_s:.2f} s, {kind}", *accuracy(samples, decided)), flush=True)
    print(line("HMM (the file's decisions)", *accuracy(samples, samples.decision)))
    speed = np.hypot(samples.vx_mps, samples.vy_mps)
    following = samples.label == "following"
    for low, high in SPEED_BANDS:
        band = following & (speed >= low) & (speed < high)
        if np.any(band):
            share = 100 * np.mean(samples.decision[band] == "following")
            print(f"HMM following at {low:.2f}-{high:.2f} m/s: {share:5.1f} % of {band.sum()} samples")


if __name__ == "__main__":
    main()
