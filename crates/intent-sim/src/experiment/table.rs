//! The recognition table (paper §5.3, Table 2): models trained on unassisted
//! windows of the table's W, scored on the same held-out windows.

use std::collections::BTreeMap;

use rayon::prelude::*;

use crate::deploy::model_seed;
use crate::model::{train_occurring, IntentModel, TrainSettings, TrainingWindow};
use crate::operator::{CLASS_NAMES, NUM_CLASSES};
use crate::pool::{
    check_enough, mix, shuffled, take, windows_of, Pool, PoolEnv, WindowIndex, PURPOSE_SPLIT,
    PURPOSE_TEST,
};
use crate::windows::WindowSpec;

use super::stats::{bootstrap_ci95, pooled_ratio};
use super::*;

pub(super) fn settings_for(
    config: &ExperimentConfig,
    frames: usize,
    codebook: usize,
) -> TrainSettings {
    let mut s = config.train;
    s.recognizer.window = frames;
    s.recognizer.min_frames = frames;
    s.codebook_size = codebook;
    s.seed = model_seed(config.seed, frames, codebook);
    s
}

/// Accuracy, confusion (true × decided) and whether each window was right.
pub(super) type WindowScores = (f64, Vec<Vec<usize>>, Vec<bool>);

/// Accuracy and confusion of `model` on `test` (velocity alone), and
/// whether each window was right.
pub(super) fn evaluate_windows(
    model: &IntentModel,
    test: &[TrainingWindow<'_>],
) -> Result<WindowScores, ExperimentError> {
    let pairs: Vec<(&[f64], &[f64])> = test.iter().map(|w| (w.parallel, w.orthogonal)).collect();
    let scores = model.classify_windows(&pairs)?;
    let mut confusion = vec![vec![0usize; NUM_CLASSES]; NUM_CLASSES];
    let mut right = Vec::with_capacity(test.len());
    for (w, s) in test.iter().zip(&scores) {
        // An impossible window gives no force: count it as stopping.
        let decided = s.class.unwrap_or(NUM_CLASSES - 1);
        confusion[w.label][decided] += 1;
        right.push(decided == w.label);
    }
    let correct: usize = (0..NUM_CLASSES).map(|c| confusion[c][c]).sum();
    Ok((correct as f64 / test.len().max(1) as f64, confusion, right))
}

/// 95 % bootstrap interval of a window accuracy, resampling the test trials
/// the windows come from (windows of one trial are not independent):
/// `chosen` (class, trial, start) and `right` in the same order.
pub(super) fn window_accuracy_ci95(
    chosen: &[(usize, usize, usize)],
    right: &[bool],
    seed: u64,
) -> [f64; 2] {
    let mut trials: Vec<usize> = chosen.iter().map(|c| c.1).collect();
    trials.sort_unstable();
    trials.dedup();
    let mut hits = vec![0usize; trials.len()];
    let mut totals = vec![0usize; trials.len()];
    for (c, &r) in chosen.iter().zip(right) {
        if let Ok(k) = trials.binary_search(&c.1) {
            totals[k] += 1;
            hits[k] += usize::from(r);
        }
    }
    bootstrap_ci95(trials.len(), seed, |idx| pooled_ratio(&hits, &totals, idx))
}

/// The recognition table's data and results.
pub(super) struct Table {
    pub(super) train_pool: Pool,
    pub(super) test_pool: Pool,
    /// The held-out trials' settings (the new subjects', if any).
    pub(super) test_env: PoolEnv,
    /// W of the table, frames ([`table_window`]).
    pub(super) window: usize,
    pub(super) train_pool_per_class: Vec<usize>,
    pub(super) test_pool_per_class: Vec<usize>,
    pub(super) recognition: BTreeMap<String, BTreeMap<String, RecognitionResult>>,
    /// The table's model of the deployed codebook size and the largest
    /// training set (the paper mode's deployed model).
    pub(super) largest: Option<IntentModel>,
}

/// The table's pools and the window they are indexed with.
struct TablePools {
    spec: WindowSpec,
    train_pool: Pool,
    train_index: WindowIndex,
    test_pool: Pool,
    test_index: WindowIndex,
}

/// Simulates the table's training and test trials and picks its W
/// ([`TABLE_WINDOWS`]): the longest candidate, not above the configured W,
/// at which every class that can occur has its training and test windows
/// within the trial budget. The pools are simulated once for the first
/// candidate and re-indexed for the shorter ones, so the rule costs no
/// extra trials.
fn table_pools(
    config: &ExperimentConfig,
    env: &PoolEnv,
    test_env: &PoolEnv,
    mut train_pool: Pool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<TablePools, ExperimentError> {
    let max_train = *config.train_sizes.last().unwrap_or(&0);
    let configured = WindowSpec::for_recognizer(&config.train.recognizer);
    let mut candidates: Vec<usize> = std::iter::once(configured.frames)
        .chain(
            TABLE_WINDOWS
                .iter()
                .copied()
                .filter(|&w| w < configured.frames),
        )
        .collect();
    candidates.dedup();
    let mut test_pool = Pool::new(PURPOSE_TEST);
    let mut last_error = None;
    for frames in candidates {
        let spec = WindowSpec {
            frames,
            ..configured
        };
        let train_index = train_pool.ensure(env, &spec, max_train, 0, progress)?;
        let test_index = test_pool.ensure(
            test_env,
            &spec,
            config.test_per_class,
            config.min_test_trials.max(test_env.subjects.len()),
            progress,
        )?;
        let checks = check_enough(
            &train_index,
            &env.occurs,
            max_train,
            frames,
            train_pool.trials.len(),
        )
        .and_then(|()| {
            check_enough(
                &test_index,
                &env.occurs,
                config.test_per_class,
                frames,
                test_pool.trials.len(),
            )
        });
        match checks {
            Ok(()) => {
                return Ok(TablePools {
                    spec,
                    train_pool,
                    train_index,
                    test_pool,
                    test_index,
                })
            }
            Err(e) => last_error = Some(e),
        }
    }
    Err(last_error.unwrap_or_else(|| ExperimentError::Config("no table window".into())))
}

/// The recognition table (paper §5.3): every (codebook, training size)
/// trained on unassisted windows of the table's W, scored on the same
/// held-out test windows. `train_pool` already holds the deployed model's
/// unassisted trials and grows if the table needs more.
pub(super) fn recognition_table(
    config: &ExperimentConfig,
    env: &PoolEnv,
    train_pool: Pool,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Table, ExperimentError> {
    let test_env = config.test_env();
    progress(Progress::Begin {
        stage: Stage::Pool,
        total: 0,
    });
    let pools = table_pools(config, env, &test_env, train_pool, progress)?;
    progress(Progress::End);

    let train_order = shuffled(&pools.train_index, mix(&[config.seed, PURPOSE_SPLIT, 0]));
    let test_order = shuffled(&pools.test_index, mix(&[config.seed, PURPOSE_SPLIT, 1]));
    let test_chosen = take(&test_order, config.test_per_class);
    let test_windows = windows_of(&pools.test_pool, &test_chosen, pools.spec.samples());
    let test = TestWindows {
        chosen: &test_chosen,
        windows: &test_windows,
    };
    let trained = train_table_models(config, env, &pools, &train_order, &test, progress)?;
    let (recognition, largest) = tabulate(config, trained);
    drop(test_windows);
    Ok(Table {
        test_env,
        window: pools.spec.frames,
        train_pool_per_class: pools.train_index.iter().map(Vec::len).collect(),
        test_pool_per_class: pools.test_index.iter().map(Vec::len).collect(),
        train_pool: pools.train_pool,
        test_pool: pools.test_pool,
        recognition,
        largest,
    })
}

/// The held-out windows every model of the table is scored on.
struct TestWindows<'a> {
    /// (class, trial, start) of each window, for the interval over trials.
    chosen: &'a [(usize, usize, usize)],
    /// The windows, in the same order.
    windows: &'a [TrainingWindow<'a>],
}

/// A model of the table: its codebook size, training windows per class,
/// scores and the model itself.
type Trained = (usize, usize, RecognitionResult, IntentModel);

/// Trains every (codebook, training size) of the table in parallel on the
/// first windows of `train_order` and scores each on `test`.
fn train_table_models(
    config: &ExperimentConfig,
    env: &PoolEnv,
    pools: &TablePools,
    train_order: &WindowIndex,
    test: &TestWindows<'_>,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Vec<Trained>, ExperimentError> {
    let (w, len) = (pools.spec.frames, pools.spec.samples());
    let jobs: Vec<(usize, usize)> = config
        .codebook_sizes
        .iter()
        .flat_map(|&k| config.train_sizes.iter().map(move |&n| (k, n)))
        .collect();
    progress(Progress::Begin {
        stage: Stage::Training,
        total: jobs.len() as u64,
    });
    let trained: Result<Vec<Trained>, ExperimentError> = jobs
        .par_iter()
        .map(|&(k, n)| {
            let tw = windows_of(&pools.train_pool, &take(train_order, n), len);
            let model =
                train_occurring(&tw, &CLASS_NAMES, &env.occurs, &settings_for(config, w, k))?;
            let (accuracy, confusion, right) = evaluate_windows(&model, test.windows)?;
            let ci_seed = mix(&[config.seed, PURPOSE_SPLIT, 7, k as u64, n as u64]);
            progress(Progress::Advance(1));
            Ok((
                k,
                n,
                RecognitionResult {
                    accuracy,
                    accuracy_ci95: window_accuracy_ci95(test.chosen, &right, ci_seed),
                    confusion,
                    train_windows_per_class: env
                        .occurs
                        .iter()
                        .map(|&o| if o { n } else { 0 })
                        .collect(),
                },
                model,
            ))
        })
        .collect();
    progress(Progress::End);
    trained
}

/// The table's results by codebook size and training size, and the model
/// of the deployed codebook size with the largest training set.
fn tabulate(
    config: &ExperimentConfig,
    trained: Vec<Trained>,
) -> (
    BTreeMap<String, BTreeMap<String, RecognitionResult>>,
    Option<IntentModel>,
) {
    let mut recognition: BTreeMap<String, BTreeMap<String, RecognitionResult>> = BTreeMap::new();
    let max_train = config.train_sizes.last().copied().unwrap_or(0);
    let mut largest = None;
    for (k, n, result, model) in trained {
        if k == config.deploy.train.codebook_size && n == max_train {
            largest = Some(model);
        }
        recognition
            .entry(k.to_string())
            .or_default()
            .insert(format!("train_{n}"), result);
    }
    (recognition, largest)
}

/// The deployed model on `test_per_class` held-out windows per class of
/// its own W from the test trials (velocity alone): its accuracy with its
/// 95 % interval over test trials, and, with an `unknown` rule, the share
/// of those known windows the rule rejects (its false-rejection rate).
pub(super) fn deployed_windows(
    config: &ExperimentConfig,
    model: &IntentModel,
    table: &mut Table,
) -> Result<(f64, [f64; 2], Option<f64>), ExperimentError> {
    let spec = config.deploy.window_spec();
    let index = table.test_pool.ensure(
        &table.test_env,
        &spec,
        config.test_per_class,
        config.min_test_trials,
        &|_| {},
    )?;
    let order = shuffled(&index, mix(&[config.seed, PURPOSE_SPLIT, 10]));
    let chosen = take(&order, config.test_per_class);
    let windows = windows_of(&table.test_pool, &chosen, spec.samples());
    let (accuracy, _, right) = evaluate_windows(model, &windows)?;
    let ci = window_accuracy_ci95(&chosen, &right, mix(&[config.seed, PURPOSE_SPLIT, 11]));
    let false_rejection = match &model.recognizer.unknown {
        Some(rule) => {
            let known =
                crate::deploy::known_windows(model, &table.test_pool, &chosen, spec.samples());
            let classes: Vec<usize> = windows.iter().map(|w| w.label).collect();
            Some(crate::unknown::balanced_rejection_rate(
                model, rule, &known, &classes,
            )?)
        }
        None => None,
    };
    Ok((accuracy, ci, false_rejection))
}
