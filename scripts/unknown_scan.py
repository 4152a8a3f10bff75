"""docs/unknown.md's horizon-and-filler table from the scan that
crates/intent-sim/src/experiment/unknown_scan.rs writes (tuning seeds only).

For each statistic and evidence horizon H (the mean of the statistic over
the last H windows, one window per 0.08 s hop), the threshold is calibrated
on one population of known windows at the target rate, each class weighted
equally (as intent_sim::unknown::calibrate does); the table gives the
class-balanced false-rejection rate on the unassisted and the assisted
known windows and the share of other-motion windows rejected (counted from
the motion's first whole window, as the experiment counts).

Statistics: best log-likelihood per frame (deployed model); posterior
margin (deployed model, without scene context); filler: best known
log-likelihood minus the filler class's, per frame (five-class model).

Usage: python3 scripts/unknown_scan.py SCAN.csv
"""

import sys

import numpy as np

OTHER_GROUPS = ("circle", "figure_eight", "scribble", "rest_tremor", "reposition")
HORIZONS = (1, 3, 6, 12)
RATES = (0.02, 0.05)


def load(path):
    rows = [line.rstrip("\n").split(",") for line in open(path)]
    key = np.array([(int(r[0]), r[1], int(r[2])) for r in rows], dtype=object)
    label = np.array([int(r[4]) for r in rows])
    num = np.array([[float(x) for x in r[5:]] for r in rows])
    ll, post, filler, frames = num[:, 0:4], num[:, 4:8], num[:, 8:13], num[:, 13]
    ps = np.sort(post, axis=1)
    stats = {
        "best log-likelihood per frame": ll.max(axis=1) / frames,
        "posterior margin": ps[:, -1] - ps[:, -2],
        "filler log-likelihood ratio per frame": (filler[:, :4].max(axis=1) - filler[:, 4]) / frames,
    }
    return key, label, stats


def moving_mean(values, key, horizon):
    out = np.empty_like(values)
    groups = {}
    for i, k in enumerate(map(tuple, key)):
        groups.setdefault(k, []).append(i)
    for idx in groups.values():
        x = values[idx]
        c = np.concatenate(([0.0], np.cumsum(x)))
        j = np.arange(len(x))
        lo = np.maximum(0, j + 1 - horizon)
        out[idx] = (c[j + 1] - c[lo]) / (j + 1 - lo)
    return out


def balanced_threshold(values, classes, rate):
    present = np.unique(classes)
    weight = np.array([1.0 / (len(present) * np.sum(classes == c)) for c in classes])
    order = np.argsort(values, kind="stable")
    below = np.concatenate(([0.0], np.cumsum(weight[order])))[:-1]
    feasible = np.nonzero(below <= rate + 1e-12)[0]
    return values[order][feasible[-1]]


def balanced_share(values, classes, threshold):
    return np.mean([np.mean(values[classes == c] < threshold) for c in np.unique(classes)])


def main():
    key, label, stats = load(sys.argv[1])
    group = np.array([k[1] for k in key])
    other = np.isin(group, OTHER_GROUPS)
    known = {g: (group == g) & (label < 4) for g in ("test", "assisted")}
    print("| statistic | H (windows) | calibrated on | target | FRR unassisted | FRR assisted | other rejected |")
    print("|---|---|---|---|---|---|---|")
    for name, values in stats.items():
        for h in HORIZONS:
            s = moving_mean(values, key, h)
            for on in ("test", "test+assisted"):
                cal = known["test"] | (known["assisted"] if on != "test" else False)
                for rate in RATES:
                    t = balanced_threshold(s[cal], label[cal], rate)
                    frr = {g: balanced_share(s[m], label[m], t) for g, m in known.items()}
                    rejected = np.mean(s[other] < t)
                    where = "unassisted" if on == "test" else "unassisted + assisted"
                    print(
                        f"| {name} | {h} | {where} | {100 * rate:.0f} % | {100 * frr['test']:.1f} % "
                        f"| {100 * frr['assisted']:.1f} % | {100 * rejected:.1f} % |"
                    )


if __name__ == "__main__":
    main()
