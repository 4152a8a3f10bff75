//! The online evaluation: the deployed system run sample by sample over
//! whole held-out trials (accuracy, confusion, decision latency).

use rayon::prelude::*;

use crate::assisted::RecognitionSample;
use crate::model::IntentModel;
use crate::operator::NUM_CLASSES;
use crate::pool::PoolTrial;
use crate::scene::Scene;
use crate::system::System;
use crate::trial::TrialResult;
use intent_system::servo::recognise_sample;

use super::stats::{bootstrap_ci95, percentile, pooled_ratio};
use super::*;

/// Decisions of the online recogniser of `system` (built from `model`)
/// over one trial's samples, with its scene context at each sample's
/// position.
pub(super) fn online_decisions(
    model: &IntentModel,
    system: &System,
    trial: &PoolTrial,
) -> Result<Vec<Option<usize>>, ExperimentError> {
    let mut recognizer = system.recognizer.clone();
    let context = system.context.as_deref();
    let decisions = model.with_views(|rm| {
        trial
            .position
            .iter()
            .zip(&trial.pending)
            .zip(&trial.velocity)
            .zip(&trial.reference)
            .map(|(((&p, &k), &v), &r)| {
                recognise_sample(&mut recognizer, context, rm, Some(p), Some(k), v, r)
                    .map(|out| out.decision)
            })
            .collect::<Result<Vec<_>, _>>()
    })??;
    Ok(decisions)
}

/// Per-change latencies (s) and misses, per class of the new label.
#[derive(Default)]
pub struct LatencyTally {
    /// (class of the new label, latency s) of every recognised change.
    pub latencies: Vec<(usize, f64)>,
    /// Changes not recognised before the next change.
    pub missed: usize,
}

impl LatencyTally {
    /// Adds the label changes of one run of samples `dt` s apart.
    pub fn add(&mut self, labels: &[usize], decisions: &[Option<usize>], dt: f64) {
        let n = labels.len().min(decisions.len());
        let mut i = 1;
        while i < n {
            if labels[i] == labels[i - 1] {
                i += 1;
                continue;
            }
            let c = labels[i];
            let end = (i..n).find(|&j| labels[j] != c).unwrap_or(n);
            match (i..end).find(|&j| decisions[j] == Some(c)) {
                Some(j) => self.latencies.push((c, (j - i) as f64 * dt)),
                None => self.missed += 1,
            }
            i = end;
        }
    }

    /// Median, p90 and mean latency (ms), detected and missed changes.
    pub fn summary(&self) -> LatencySummary {
        let ms = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v.iter_mut().for_each(|x| *x *= 1e3);
        };
        let mut all: Vec<f64> = self.latencies.iter().map(|&(_, l)| l).collect();
        ms(&mut all);
        let median_by_class = (0..NUM_CLASSES)
            .map(|c| {
                let mut v: Vec<f64> = self
                    .latencies
                    .iter()
                    .filter(|&&(k, _)| k == c)
                    .map(|&(_, l)| l)
                    .collect();
                ms(&mut v);
                (!v.is_empty()).then(|| percentile(&v, 0.5))
            })
            .collect();
        LatencySummary {
            median: percentile(&all, 0.5),
            p90: percentile(&all, 0.9),
            mean: if all.is_empty() {
                0.0
            } else {
                all.iter().sum::<f64>() / all.len() as f64
            },
            detected: all.len(),
            missed: self.missed,
            median_by_class,
        }
    }
}

/// Online accuracy, confusion and latency of `model`'s system in `scene`
/// over the trials.
///
/// # Errors
/// [`ExperimentError::Model`] when the model's system cannot be built.
pub fn online_eval(
    model: &IntentModel,
    scene: &Scene,
    trials: &[PoolTrial],
    n_subjects: usize,
    dt: f64,
    seed: u64,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<(OnlineSummary, LatencySummary), ExperimentError> {
    let system = System::from_model(model, Some(scene))?;
    let decisions: Result<Vec<Vec<Option<usize>>>, ExperimentError> = trials
        .par_iter()
        .map(|t| {
            let d = online_decisions(model, &system, t);
            progress(Progress::Advance(1));
            d
        })
        .collect();
    let decisions = decisions?;
    let mut confusion = vec![vec![0usize; NUM_CLASSES]; NUM_CLASSES];
    let mut by_subject = vec![(0usize, 0usize); n_subjects];
    let mut tally = LatencyTally::default();
    // Known samples decided `unknown`: wrong, with no confusion column.
    let mut unknown = 0usize;
    let mut hits = vec![0usize; trials.len()];
    let mut totals = vec![0usize; trials.len()];
    for (k, (t, d)) in trials.iter().zip(&decisions).enumerate() {
        for (&l, &dec) in t.labels.iter().zip(d) {
            if let Some(dec) = dec {
                totals[k] += 1;
                hits[k] += usize::from(dec == l);
            }
        }
        for (&l, &dec) in t.labels.iter().zip(d) {
            if let Some(dec) = dec {
                // An `unknown` decision (class C) has no column of its own.
                match confusion.get_mut(l).and_then(|row| row.get_mut(dec)) {
                    Some(cell) => *cell += 1,
                    None => unknown += 1,
                }
                by_subject[t.subject].1 += 1;
                if dec == l {
                    by_subject[t.subject].0 += 1;
                }
            }
        }
        tally.add(&t.labels, d, dt);
    }
    let total: usize = confusion.iter().flatten().sum::<usize>() + unknown;
    let correct: usize = (0..NUM_CLASSES).map(|c| confusion[c][c]).sum();
    Ok((
        OnlineSummary {
            accuracy: correct as f64 / total.max(1) as f64,
            accuracy_ci95: bootstrap_ci95(trials.len(), seed, |idx| {
                pooled_ratio(&hits, &totals, idx)
            }),
            deployed_window_accuracy: None,
            unknown_false_rejection: None,
            confusion,
            trials: trials.len(),
            accuracy_by_subject: by_subject
                .iter()
                .map(|&(c, n)| c as f64 / n.max(1) as f64)
                .collect(),
        },
        tally.summary(),
    ))
}

/// Runs the recogniser of `model`'s system in `scene` over a recorded
/// trial's samples and returns its log (what it would have decided; the
/// trial itself is unchanged).
///
/// # Errors
/// [`ExperimentError::Model`] if the model's views cannot be built.
pub fn replay_log(
    model: &IntentModel,
    scene: &Scene,
    result: &TrialResult,
) -> Result<Vec<RecognitionSample>, ExperimentError> {
    let system = System::from_model(model, Some(scene))?;
    let mut recognizer = system.recognizer;
    let context = system.context.as_deref();
    let log = model.with_views(|rm| {
        result
            .trace
            .samples
            .iter()
            .map(|s| {
                let (decision, rejected) = match recognise_sample(
                    &mut recognizer,
                    context,
                    rm,
                    Some(s.position),
                    Some(s.segment),
                    s.velocity,
                    s.reference,
                ) {
                    Ok(out) => (out.decision, false),
                    Err(_) => (recognizer.decision(), true),
                };
                RecognitionSample {
                    t: s.t,
                    decision,
                    posteriors: recognizer.posteriors().to_vec(),
                    log_likelihoods: recognizer.log_likelihoods().to_vec(),
                    rejected,
                }
            })
            .collect()
    })?;
    Ok(log)
}
