"""Side-by-side timings of intent_assist against the reference libraries on
the same data, in one run: hmmlearn (fit, per-sequence score, batched
score), scipy (spectrogram, vq), scikit-learn (KMeans). Run by hand from a
venv with the package installed in release mode and the test requirements:

    pip install -r python/requirements-test.txt && pip install .
    python benches/python_vs_reference.py

Each figure is the best of several repeats (wall clock, one process; the
extension releases the GIL but runs single-threaded). Ratios > 1 mean
intent_assist is faster. The targets are issue 7's.
"""

from __future__ import annotations

import platform
import time
import warnings

import numpy as np
import scipy
import scipy.cluster.vq
import scipy.signal
import sklearn
from hmmlearn import hmm as hmmlearn_hmm
from sklearn.cluster import KMeans

import intent_assist as ia

RNG = np.random.default_rng(2005)


def best(fn, repeats=7):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


rows = []


def report(name, ours, theirs, target, unit_count=None, unit=""):
    ratio = theirs / ours
    rows.append((name, ours, theirs, ratio, target))
    per = f"  ({unit_count / ours:,.0f} {unit}/s ours)" if unit_count else ""
    ok = "ok" if target is None or ratio >= target else "BELOW TARGET"
    tgt = f">= {target}x" if target else "-"
    print(f"{name:<38} ours {ours * 1e3:9.3f} ms   ref {theirs * 1e3:9.3f} ms   ratio {ratio:8.1f}x  target {tgt:<7} {ok}{per}")


print(f"intent_assist {ia.__version__}, numpy {np.__version__}, scipy {scipy.__version__}, "
      f"scikit-learn {sklearn.__version__}, hmmlearn {hmmlearn_hmm.__name__ and __import__('hmmlearn').__version__}, "
      f"Python {platform.python_version()}, {platform.machine()}")

# --- HMM: 5-state left-right, one stream of 32 symbols (hmmlearn has no streams)
N, M, T, N_SEQ = 5, 32, 40, 500
model = ia.MultiStreamHmm(N, M, topology="left-right", seed=1)
ref = hmmlearn_hmm.CategoricalHMM(n_components=N, n_features=M, implementation="scaling", init_params="", params="ste")
ref.startprob_, ref.transmat_, ref.emissionprob_ = model.startprob_, model.transmat_, model.emissionprob_[0]
seqs = [RNG.integers(0, M, size=T) for _ in range(N_SEQ)]
cols = [s.reshape(-1, 1) for s in seqs]
X, lengths = np.concatenate(cols), [T] * N_SEQ
assert np.isclose(sum(model.score(s) for s in seqs), ref.score(X, lengths), rtol=1e-9)

report("HMM score, per sequence (T=40)", best(lambda: [model.score(s) for s in seqs]) / N_SEQ,
       best(lambda: [ref.score(c) for c in cols], 3) / N_SEQ, 50)
stacked = np.stack(seqs)  # (500, 40): one array, one borrow
report("HMM score, batched (500 x T=40)", best(lambda: model.score_samples(stacked)),
       best(lambda: ref.score(X, lengths)), 10, N_SEQ * T, "symbols")
t_list = best(lambda: model.score_samples(seqs))
print(f"{'(same, as a list of 500 arrays)':<38} ours {t_list * 1e3:9.3f} ms   ratio {best(lambda: ref.score(X, lengths)) / t_list:8.1f}x")


def fit_ours():
    ia.MultiStreamHmm.from_params(ref.startprob_, ref.transmat_, [ref.emissionprob_]).fit(
        stacked, n_iter=10, tol=0.0, emission_floor=0.0)


def fit_ref():
    r = hmmlearn_hmm.CategoricalHMM(n_components=N, n_features=M, implementation="scaling", init_params="",
                                    params="ste", n_iter=10, tol=-np.inf)
    r.startprob_, r.transmat_, r.emissionprob_ = model.startprob_, model.transmat_, model.emissionprob_[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r.fit(X, lengths)


report("HMM fit, 10 iterations (500 x T=40)", best(fit_ours, 3), best(fit_ref, 3), 10, 10 * N_SEQ * T, "symbol-iters")
two = ia.MultiStreamHmm(N, [M, M], seed=1)
seqs2 = [RNG.integers(0, M, size=(T, 2)) for _ in range(N_SEQ)]
t2 = best(lambda: two.score_samples(seqs2))
print(f"{'(two streams, batched score)':<38} ours {t2 * 1e3:9.3f} ms   ({N_SEQ * T / t2:,.0f} symbol pairs/s)")

# --- PSD: 1e6 samples (2.8 h at 100 Hz), k = 16, hop 8
x = RNG.normal(size=1_000_000)
window = np.hamming(16)
spectrogram = lambda: scipy.signal.spectrogram(x, fs=16, window=window, nperseg=16, noverlap=8, detrend=False,
                                               scaling="density", mode="psd")
report("PSD frames, 1e6 float64 samples", best(lambda: ia.psd_frames(x)), best(spectrogram), 4, len(x), "samples")
x32 = x.astype(np.float32)
t32 = best(lambda: ia.psd_frames(x32))
print(f"{'(float32 input, no narrowing)':<38} ours {t32 * 1e3:9.3f} ms   ({len(x) / t32:,.0f} samples/s)")

# --- VQ: encode 1e5 9-D float32 vectors: PSD frames of a velocity-like
# signal (the workload: a random walk whose speed scale changes every 10 s),
# and, for contrast, isotropic Gaussian vectors (no norm structure to prune on)
walk = np.cumsum(RNG.normal(size=900_000)) * 1e-3 * np.repeat(RNG.uniform(0.1, 3.0, 900), 1000)
psd_vectors = np.ascontiguousarray(ia.psd_frames(walk)[:100_000])
gauss = (RNG.normal(size=(100_000, 9)) * RNG.uniform(0.1, 2.0, size=9)).astype(np.float32)
for label, vectors, target in (("PSD", psd_vectors, 15), ("Gaussian", gauss, None)):
    for k in (32, 256):
        cb = ia.Codebook.train(vectors[:20_000], k, seed=0, max_iter=20)
        cw = cb.codewords
        assert np.mean(cb.encode(vectors) == scipy.cluster.vq.vq(vectors, cw)[0]) > 0.999
        report(f"VQ encode, 1e5 {label} vectors, K={k}", best(lambda: cb.encode(vectors)),
               best(lambda: scipy.cluster.vq.vq(vectors, cw), 3), target, len(vectors), "vectors")

# --- Codebook training: 20 000 9-D vectors of a 24-cluster mixture, 32 codewords
centres = RNG.normal(size=(24, 9)) * 2.0
train_set = (centres[RNG.integers(0, 24, 20_000)] + RNG.normal(scale=0.3, size=(20_000, 9))).astype(np.float32)
t_ours = best(lambda: ia.Codebook.train(train_set, 32, seed=0), 3)
t_ref = best(lambda: KMeans(n_clusters=32, n_init=1, random_state=0).fit(train_set), 3)
report("Codebook train (LBG vs KMeans), K=32", t_ours, t_ref, None)
d_ours = ia.Codebook.train(train_set, 32, seed=0).distortion(train_set)
d_ref = KMeans(n_clusters=32, n_init=1, random_state=0).fit(train_set).inertia_ / len(train_set)
print(f"{'(distortion: LBG / KMeans)':<38} {d_ours:.4f} / {d_ref:.4f} = {d_ours / d_ref:.3f}")

below = [r[0] for r in rows if r[4] is not None and r[3] < r[4]]
print("all targets met" if not below else f"below target: {', '.join(below)}")
