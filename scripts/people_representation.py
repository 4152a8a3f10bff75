#!/usr/bin/env python3
"""Where between the spectra and the decision the HMM loses to the
reference classifier, goal-free (docs/people.md, "Why the HMM loses
goal-free"): the reference refitted on exactly the features the HMM sees
(the log-PSD of its two 8-sample frames of v_p and v_o, hop 2), then on
those frames' codebook symbols, then a generative replica of the HMM
(one k-means codebook per stream, class-conditional symbol counts, streams
and frames independent given the class: a one-state HMM) with and without
a joint codebook over both streams, and with its scores recalibrated
(posterior ∝ exp(γ·log-likelihood + β_c), γ and β fitted on the training
folds). A diagnostic on one samples file of `intent eval --cv --samples`:
5 `GroupKFold` folds of people; run it on tuning people only (mousetrap
subjects 1-30).

    python scripts/people_representation.py bench-tune/runs/mousetrap/goal-free-people-samples.csv
"""
import argparse

import numpy as np
from scipy.optimize import minimize
from scipy.special import logsumexp
from sklearn.cluster import KMeans
from sklearn.ensemble import HistGradientBoostingClassifier
from sklearn.model_selection import GroupKFold

from intent_assist.scoring import read_samples
from people_ablation import refit  # the same script folder

CLASSES = ("following", "aligning", "stopping")
FRAME_LEN, HOP, LOG_FLOOR, CODEWORDS = 8, 2, 1e-8, 32


class Frames:
    """Per sample, the Hamming-windowed log-PSD of the frames the HMM
    scores at it (frames are cut from each recording's own samples; one
    that would start before the recording repeats its first sample)."""

    def __init__(self, samples):
        n = np.hypot(samples.ref_x, samples.ref_y)
        n[n == 0] = 1
        self.vp = (samples.vx_mps * samples.ref_x + samples.vy_mps * samples.ref_y) / n
        self.vo = (samples.vy_mps * samples.ref_x - samples.vx_mps * samples.ref_y) / n
        rec = np.asarray(samples.recording)
        self.index = np.arange(len(rec))
        starts = np.r_[True, rec[1:] != rec[:-1]]
        self.first = np.maximum.accumulate(np.where(starts, self.index, 0))
        self.window = np.hamming(FRAME_LEN)

    def log_psd(self, x, back):
        """The frame of `x` ending `back` samples before each sample."""
        offsets = np.arange(FRAME_LEN) - (FRAME_LEN - 1) - back
        taken = np.maximum(self.index[:, None] + offsets[None, :], self.first[:, None])
        power = np.abs(np.fft.rfft(x[taken] * self.window, axis=1)) ** 2 / np.sum(self.window**2)
        power[:, 1:-1] *= 2
        return np.log(power + LOG_FLOOR)

    def streams(self, window):
        """[frames of v_p, frames of v_o], oldest frame first."""
        backs = [(window - 1 - w) * HOP for w in range(window)]
        return [[self.log_psd(x, b) for b in backs] for x in (self.vp, self.vo)]


def codebook(frames, train, seed):
    """A k-means codebook fitted on every 7th training frame of a stream."""
    data = np.vstack([f[train] for f in frames])[::7]
    return KMeans(CODEWORDS, n_init=1, random_state=seed).fit(data)


def generative_scores(streams, y, train, seed):
    """Log-likelihood of every sample under each class: the sum over
    streams and frames of ln b_c(symbol), b_c counted on the training
    samples with one added to every count."""
    scores = np.zeros((len(y), len(CLASSES)))
    for frames in streams:
        book = codebook(frames, train, seed)
        for f in frames:
            symbols = book.predict(f)
            counts = np.ones((len(CLASSES), CODEWORDS))
            for c in range(len(CLASSES)):
                np.add.at(counts[c], symbols[train][y[train] == c], 1)
            scores += np.log(counts / counts.sum(1, keepdims=True))[:, symbols].T
    return scores


def calibration(scores, y):
    """(γ, β): maximum-likelihood temperature and class offsets (β_0 = 0)."""
    def loss(p):
        z = p[0] * scores + np.r_[0, p[1:]]
        return -np.mean(z[np.arange(len(y)), y] - logsumexp(z, 1))
    return minimize(loss, np.r_[1.0, np.zeros(scores.shape[1] - 1)], method="L-BFGS-B").x


def folds(samples, y):
    """(train, test) index pairs: 5 folds of people, labelled training samples."""
    labelled = y >= 0
    for train, test in GroupKFold(5).split(y, y, np.asarray(samples.group)):
        yield train[labelled[train]], test


def reference_on(x, samples, y, seed):
    """The reference refitted on `x` (people_ablation's folds), as class indices."""
    return np.array([CLASSES.index(d) if d in CLASSES else -1 for d in refit(samples, x, seed)])


def reference_on_symbols(streams, samples, y, seed):
    decided = np.full(len(y), -1)
    for train, test in folds(samples, y):
        symbols = [codebook(fr, train, seed).predict(f) for fr in streams for f in fr]
        x = np.stack(symbols, 1)
        model = HistGradientBoostingClassifier(random_state=seed, categorical_features=list(range(x.shape[1])))
        decided[test] = model.fit(x[train], y[train]).predict(x[test])
    return decided


def replica(streams, samples, y, seed):
    """(decisions with the training shares as priors, recalibrated ones)."""
    plain, calibrated = np.full(len(y), -1), np.full(len(y), -1)
    for train, test in folds(samples, y):
        scores = generative_scores(streams, y, train, seed)
        log_prior = np.log(np.bincount(y[train], minlength=len(CLASSES)) / len(train))
        plain[test] = np.argmax(scores[test] + log_prior, 1)
        gamma, *beta = calibration(scores[train], y[train])
        calibrated[test] = np.argmax(gamma * scores[test] + np.r_[0, beta], 1)
    return plain, calibrated


def line(name, decided, y):
    labelled = y >= 0
    per_class = "  ".join(f"{c} {100 * np.mean(decided[y == i] == i):5.1f}" for i, c in enumerate(CLASSES))
    return f"{name:44s} {100 * np.mean(decided[labelled] == y[labelled]):5.1f} %  {per_class}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("samples", help="the CSV of `intent eval --cv --samples` (goal-free)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    samples = read_samples(args.samples)
    y = np.array([CLASSES.index(label) if label in CLASSES else -1 for label in samples.label])
    frames = Frames(samples)
    for window in (2, 8):
        streams = frames.streams(window)
        spectra = np.hstack([f for fr in streams for f in fr])
        print(line(f"W={window}: reference on the HMM's log spectra", reference_on(spectra, samples, y, args.seed), y))
        print(line(f"W={window}: reference on their symbols", reference_on_symbols(streams, samples, y, args.seed), y))
        joint = [[np.hstack(pair) for pair in zip(*streams)]]
        for name, s in (("two codebooks", streams), ("one joint codebook", joint)):
            plain, calibrated = replica(s, samples, y, args.seed)
            print(line(f"W={window}: replica, {name}", plain, y))
            print(line(f"W={window}: replica, {name}, recalibrated", calibrated, y), flush=True)
    hmm = np.array([CLASSES.index(d) if d in CLASSES else -1 for d in samples.decision])
    print(line("HMM (the file's decisions, undecided wrong)", hmm, y))


if __name__ == "__main__":
    main()
