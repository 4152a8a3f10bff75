//! Pools of simulated trials and the labelled windows cut from them: the
//! training and test data of the experiment and of the deployed model.
//!
//! Trial `k` of a pool is by subject `k mod n` and has the seed
//! `mix(seed, purpose, k)`, so a pool grows deterministically and two pools
//! of different purposes never share a trial.

use intent_core::Vec2;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::assisted::ArbiterAssistance;
use crate::model::TrainingWindow;
use crate::operator::{Subject, CLASS_NAMES, NUM_CLASSES};
use crate::run::{ExperimentError, Progress};
use crate::scene::Scene;
use crate::trial::{run_trial, NoAssistance, TrialConfig, TrialError, TrialResult};
use crate::windows::{cut_windows, WindowSpec};
use intent_core::assist::ArbiterConfig;

/// splitmix64 finaliser: a well-mixed seed from a few words.
pub fn mix(words: &[u64]) -> u64 {
    let mut z: u64 = 0x9e37_79b9_7f4a_7c15;
    for &w in words {
        z = z.wrapping_add(w).wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
    }
    z
}

/// Seed purpose of the unassisted training trials.
pub const PURPOSE_TRAIN: u64 = 1;
/// Seed purpose of the unassisted test trials.
pub const PURPOSE_TEST: u64 = 2;
/// Seed purpose of the assistance trials.
pub const PURPOSE_ASSIST: u64 = 3;
/// Seed purpose of the window shuffles.
pub const PURPOSE_SPLIT: u64 = 4;
/// Seed purpose of a model's training settings.
pub const PURPOSE_MODEL: u64 = 5;
/// Seed purpose of the oracle-assisted training trials.
pub const PURPOSE_DEPLOY: u64 = 6;
/// Seed purpose of the operator's choice of goal in a scene of candidates.
pub const PURPOSE_CHOICE: u64 = 7;

/// What every trial of a pool shares.
#[derive(Clone, Debug)]
pub struct PoolEnv {
    /// The task scene.
    pub scene: Scene,
    /// The subjects, in turn.
    pub subjects: Vec<Subject>,
    /// Trial settings.
    pub trial: TrialConfig,
    /// The seed every trial seed derives from.
    pub seed: u64,
    /// Trials simulated per batch while collecting windows.
    pub batch: usize,
    /// Most trials to simulate in one pool.
    pub max_trials: usize,
    /// Which classes can occur in the scene, by class
    /// ([`crate::operator::classes_that_occur`]); a pool waits for windows
    /// of those only.
    pub occurs: [bool; NUM_CLASSES],
}

/// One trial kept for windows and the online evaluation.
#[derive(Clone, Debug)]
pub struct PoolTrial {
    /// Subject index.
    pub subject: usize,
    /// End-effector position per sample, m.
    pub position: Vec<Vec2>,
    /// The goal the task waits for at each sample (goals acquired so far).
    pub pending: Vec<usize>,
    /// Velocity per sample, m/s.
    pub velocity: Vec<Vec2>,
    /// Reference direction per sample.
    pub reference: Vec<Vec2>,
    /// v_p per sample, m/s.
    pub parallel: Vec<f64>,
    /// v_o per sample, m/s.
    pub orthogonal: Vec<f64>,
    /// Ground-truth class per sample.
    pub labels: Vec<usize>,
}

impl PoolTrial {
    /// The samples of trial result `r` by `subject`.
    pub fn of(subject: usize, r: &TrialResult) -> Self {
        let (parallel, orthogonal) = r.trace.velocity_components();
        PoolTrial {
            subject,
            position: r.trace.samples.iter().map(|s| s.position).collect(),
            pending: r.trace.samples.iter().map(|s| s.segment).collect(),
            velocity: r.trace.samples.iter().map(|s| s.velocity).collect(),
            reference: r.trace.samples.iter().map(|s| s.reference).collect(),
            parallel,
            orthogonal,
            labels: r.trace.sample_labels(),
        }
    }

    /// (position, label, pending goal) per sample, as the learned context counts them.
    pub fn context_samples(&self) -> impl Iterator<Item = (Vec2, usize, Option<usize>)> + '_ {
        self.position
            .iter()
            .zip(&self.labels)
            .zip(&self.pending)
            .map(|((&p, &l), &k)| (p, l, Some(k)))
    }
}

/// Share of samples per class over `trials`, each count starting at `floor`
/// (1 keeps every share > 0, as a prior must be).
pub fn label_share<'a>(trials: impl Iterator<Item = &'a PoolTrial>, floor: usize) -> Vec<f64> {
    let mut count = [floor; NUM_CLASSES];
    for t in trials {
        for &l in &t.labels {
            if let Some(c) = count.get_mut(l) {
                *c += 1;
            }
        }
    }
    let total = count.iter().sum::<usize>().max(1) as f64;
    count.iter().map(|&c| c as f64 / total).collect()
}

/// A growing set of trials (training, test, or oracle-assisted training).
#[derive(Clone, Debug)]
pub struct Pool {
    purpose: u64,
    /// The trials, in index order.
    pub trials: Vec<PoolTrial>,
}

/// (trial index, window start) of a non-straddling window, per class.
pub type WindowIndex = Vec<Vec<(usize, usize)>>;

impl Pool {
    /// An empty pool whose trial seeds derive from `purpose`.
    pub fn new(purpose: u64) -> Self {
        Self {
            purpose,
            trials: Vec::new(),
        }
    }

    /// Adds `count` unassisted trials.
    ///
    /// # Errors
    /// [`ExperimentError::Trial`] for a trial that cannot run.
    pub fn simulate(
        &mut self,
        env: &PoolEnv,
        count: usize,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<(), ExperimentError> {
        let first = self.trials.len();
        let n_subjects = env.subjects.len();
        let new: Result<Vec<PoolTrial>, TrialError> = (first..first + count)
            .into_par_iter()
            .map(|k| {
                let subject = k % n_subjects;
                let seed = mix(&[env.seed, self.purpose, k as u64]);
                let r = run_trial(
                    &env.scene,
                    &env.subjects[subject],
                    &mut NoAssistance,
                    &env.trial,
                    seed,
                )?;
                progress(Progress::Advance(1));
                Ok(PoolTrial::of(subject, &r))
            })
            .collect();
        self.trials.extend(new?);
        Ok(())
    }

    /// Adds `count` trials assisted by `arbiter` fed the ground-truth label
    /// (oracle): true labels, assisted motion.
    ///
    /// # Errors
    /// [`ExperimentError::Trial`] for a trial that cannot run, or the
    /// arbiter's settings error.
    pub fn simulate_oracle(
        &mut self,
        env: &PoolEnv,
        arbiter: &ArbiterConfig,
        count: usize,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<(), ExperimentError> {
        let first = self.trials.len();
        let n_subjects = env.subjects.len();
        let mut trial = env.trial.clone();
        trial.oracle_labels = true;
        let new = (first..first + count)
            .into_par_iter()
            .map(|k| {
                let subject = k % n_subjects;
                let seed = mix(&[env.seed, self.purpose, k as u64]);
                let mut a = ArbiterAssistance::new(*arbiter, &env.scene)?;
                let r = run_trial(&env.scene, &env.subjects[subject], &mut a, &trial, seed)?;
                progress(Progress::Advance(1));
                Ok(PoolTrial::of(subject, &r))
            })
            .collect::<Result<Vec<PoolTrial>, ExperimentError>>()?;
        self.trials.extend(new);
        Ok(())
    }

    /// The non-straddling windows of `spec` per class.
    ///
    /// # Errors
    /// [`ExperimentError::Window`] for a spec the cutter rejects.
    pub fn index(&self, spec: &WindowSpec) -> Result<WindowIndex, ExperimentError> {
        let mut out = vec![Vec::new(); NUM_CLASSES];
        for (i, t) in self.trials.iter().enumerate() {
            for w in cut_windows(&t.parallel, &t.orthogonal, &t.labels, spec)? {
                if !w.straddles {
                    out[w.label].push((i, w.start));
                }
            }
        }
        Ok(out)
    }

    /// Simulates batches until every class has `need` windows of `spec` and
    /// the pool has `min_trials` trials, or the budget is spent; returns the
    /// index.
    ///
    /// # Errors
    /// As [`Pool::simulate`] and [`Pool::index`].
    pub fn ensure(
        &mut self,
        env: &PoolEnv,
        spec: &WindowSpec,
        need: usize,
        min_trials: usize,
        progress: &(dyn Fn(Progress) + Sync),
    ) -> Result<WindowIndex, ExperimentError> {
        loop {
            let index = self.index(spec)?;
            let short = index
                .iter()
                .zip(env.occurs)
                .any(|(c, occurs)| occurs && c.len() < need);
            let n = self.trials.len();
            if (!short && n >= min_trials) || n >= env.max_trials {
                return Ok(index);
            }
            let batch = env.batch.min(env.max_trials - n).max(1);
            progress(Progress::Grow {
                total: (n + batch) as u64,
            });
            self.simulate(env, batch, progress)?;
        }
    }
}

/// Fails with [`ExperimentError::NotEnoughWindows`] when a class of
/// `index` that `occurs` has fewer than `need` windows.
///
/// # Errors
/// As above.
pub fn check_enough(
    index: &WindowIndex,
    occurs: &[bool; NUM_CLASSES],
    need: usize,
    frames: usize,
    trials: usize,
) -> Result<(), ExperimentError> {
    for (c, v) in index.iter().enumerate() {
        if occurs[c] && v.len() < need {
            return Err(ExperimentError::NotEnoughWindows {
                class: CLASS_NAMES[c],
                have: v.len(),
                need,
                frames,
                trials,
            });
        }
    }
    Ok(())
}

/// Shuffles each class's windows with a generator seeded from `seed`.
pub fn shuffled(index: &WindowIndex, seed: u64) -> WindowIndex {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    index
        .iter()
        .map(|v| {
            let mut v = v.clone();
            v.shuffle(&mut rng);
            v
        })
        .collect()
}

/// The training windows of `chosen` (class, trial, start) of `len` samples.
pub fn windows_of<'p>(
    pool: &'p Pool,
    chosen: &[(usize, usize, usize)],
    len: usize,
) -> Vec<TrainingWindow<'p>> {
    chosen
        .iter()
        .map(|&(class, trial, start)| {
            let t = &pool.trials[trial];
            TrainingWindow {
                parallel: &t.parallel[start..start + len],
                orthogonal: &t.orthogonal[start..start + len],
                label: class,
            }
        })
        .collect()
}

/// The first `n` windows of every class (class, trial, start).
pub fn take(index: &WindowIndex, n: usize) -> Vec<(usize, usize, usize)> {
    index
        .iter()
        .enumerate()
        .flat_map(|(c, v)| v.iter().take(n).map(move |&(t, s)| (c, t, s)))
        .collect()
}
