"""How the goal progress's time constant and slack were chosen, from the
per-sample file that crates/intent-sim/src/experiment/unknown_scan.rs
writes (tuning seeds only).

For each time constant tau and slack d0, the goal progress of every
sample (intent_core::progress: block means of the velocity components
over one frame hop, two exponential moving averages, (tau*A + d0) /
(tau*S + d0)) is thresholded at the target rate of the held-out
unassisted known samples (each class weighted equally); the table gives
the class-balanced false rejection of the unassisted and of the assisted
known samples and the share of other-motion samples rejected (counted
from one 0.24 s window after each motion starts), per kind.

Usage:
    INTENT_SCAN_OUT=/tmp/scan.csv INTENT_SCAN_SAMPLES=/tmp/samples.csv \\
      INTENT_SCAN_SEEDS=0,1 cargo test --release -p intent-sim --lib unknown_scan -- --ignored
    python3 scripts/goal_progress_scan.py /tmp/samples.csv
"""

import sys

import numpy as np

OTHER = ("circle", "figure_eight", "scribble", "rest_tremor", "reposition")
RATE_HZ = 100.0
BLOCK = 8
WINDOW = 24
TAUS = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
SLACKS = (0.005, 0.01)
RATES = (0.01, 0.02, 0.05)


def load(path):
    group, trial, label, par, orth = [], [], [], [], []
    for line in open(path):
        seed, g, t, lab, p, o = line.rstrip("\n").split(",")
        group.append(g)
        trial.append(f"{seed}|{g}|{t}")
        label.append(int(lab))
        par.append(float(p))
        orth.append(float(o))
    trial = np.array(trial)
    starts = np.r_[0, np.nonzero(trial[1:] != trial[:-1])[0] + 1, len(trial)]
    return np.array(group), np.array(label), np.array(par), np.array(orth), starts


def goal_progress(par, orth, starts, tau, d0):
    out = np.ones(len(par))
    keep = np.exp(-(BLOCK / RATE_HZ) / tau)
    for s, e in zip(starts[:-1], starts[1:]):
        toward = path = 0.0
        value = 1.0
        for i in range(s, e):
            if (i - s) % BLOCK == BLOCK - 1:
                p = par[i - BLOCK + 1 : i + 1].mean()
                o = orth[i - BLOCK + 1 : i + 1].mean()
                toward = keep * toward + (1 - keep) * p
                path = keep * path + (1 - keep) * np.hypot(p, o)
                value = (tau * toward + d0) / (tau * path + d0)
            out[i] = value
    return out


def balanced_share(values, mask, label, threshold):
    shares = [np.mean(values[mask & (label == c)] < threshold) for c in range(4) if np.any(mask & (label == c))]
    return float(np.mean(shares))


def threshold_at(values, mask, label, rate):
    candidates = np.unique(values[mask & (label < 4)])
    lo, hi = 0, len(candidates) - 1
    while lo < hi:
        mid = (lo + hi + 1) // 2
        if balanced_share(values, mask, label, candidates[mid]) <= rate:
            lo = mid
        else:
            hi = mid - 1
    return candidates[lo]


def main():
    group, label, par, orth, starts = load(sys.argv[1])
    counted = np.zeros(len(par), bool)
    for s, e in zip(starts[:-1], starts[1:]):
        if group[s] in OTHER:
            first = np.nonzero(label[s:e] == 4)[0]
            if len(first):
                counted[s + first[0] + WINDOW : e] = True
    test = (group == "test") & (label < 4)
    assisted = (group == "assisted") & (label < 4)
    kinds = " | ".join(OTHER)
    print(f"| tau (s) | d0 (mm) | target | FRR unassisted | FRR assisted | other rejected | {kinds} |")
    print("|---" * (6 + len(OTHER)) + "|")
    for tau in TAUS:
        for d0 in SLACKS:
            values = goal_progress(par, orth, starts, tau, d0)
            for rate in RATES:
                t = threshold_at(values, test, label, rate)
                per_kind = " | ".join(f"{np.mean(values[counted & (group == k)] < t):.1%}" for k in OTHER)
                print(
                    f"| {tau} | {d0 * 1000:g} | {rate:.0%} | {balanced_share(values, test, label, t):.1%} "
                    f"| {balanced_share(values, assisted, label, t):.1%} | {np.mean(values[counted] < t):.1%} | {per_kind} |"
                )


if __name__ == "__main__":
    main()
