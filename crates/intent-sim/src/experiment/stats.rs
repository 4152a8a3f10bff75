//! Confidence intervals: the percentile bootstrap (Efron & Tibshirani 1993,
//! ch. 13) over independent units (trials, or the test trials whose
//! windows or samples are scored), seeded so a run is reproducible.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Resamples per interval: the percentile interval's ends move by well
/// under 0.5 points between runs of 2000 for the statistics reported here.
pub const BOOTSTRAP_RESAMPLES: usize = 2000;

/// The two-sided 95 % percentile-bootstrap interval of `statistic` over
/// `n` units: `statistic(indices)` gets a resample of unit indices (with
/// repetition). `[NaN, NaN]` for no unit; a single unit gives its value twice.
pub fn bootstrap_ci95(n: usize, seed: u64, statistic: impl Fn(&[usize]) -> f64) -> [f64; 2] {
    if n == 0 {
        return [f64::NAN; 2];
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut sample = vec![0usize; n];
    let mut values: Vec<f64> = (0..BOOTSTRAP_RESAMPLES)
        .map(|_| {
            for s in sample.iter_mut() {
                *s = rng.random_range(0..n);
            }
            statistic(&sample)
        })
        .filter(|v| v.is_finite())
        .collect();
    if values.is_empty() {
        return [f64::NAN; 2];
    }
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((q * values.len() as f64) as usize).min(values.len() - 1)];
    [at(0.025), at(0.975)]
}

/// Reduction of the mean of `after` relative to the mean of `before` over
/// the units `idx`, % (paired: unit i is measured in both).
pub fn paired_reduction(before: &[f64], after: &[f64], idx: &[usize]) -> f64 {
    let (b, a) = idx
        .iter()
        .fold((0.0, 0.0), |(b, a), &i| (b + before[i], a + after[i]));
    if b > 0.0 {
        100.0 * (b - a) / b
    } else {
        f64::NAN
    }
}

/// Pooled ratio Σ hits / Σ totals over the units `idx` (an accuracy over
/// trials of different lengths).
pub fn pooled_ratio(hits: &[usize], totals: &[usize], idx: &[usize]) -> f64 {
    let (h, t) = idx
        .iter()
        .fold((0usize, 0usize), |(h, t), &i| (h + hits[i], t + totals[i]));
    if t > 0 {
        h as f64 / t as f64
    } else {
        f64::NAN
    }
}

/// Nearest-rank percentile of sorted values (0 for none).
pub fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}
