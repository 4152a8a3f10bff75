//! The accuracy / latency trade-off over the window length W.

use crate::model::{train_occurring, IntentModel};
use crate::operator::CLASS_NAMES;
use crate::pool::{mix, shuffled, take, windows_of, PoolEnv, WindowIndex, PURPOSE_SPLIT};
use crate::windows::WindowSpec;

use super::online::online_eval;
use super::table::{evaluate_windows, settings_for, Table};
use super::*;

/// The accuracy / latency trade-off over W (velocity only, the table's
/// unassisted windows).
pub(super) fn window_curve(
    config: &ExperimentConfig,
    env: &PoolEnv,
    table: &mut Table,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<Vec<CurvePoint>, ExperimentError> {
    let sample_dt = config.trial.device.dt * config.trial.sample_every as f64;
    progress(Progress::Begin {
        stage: Stage::Curve,
        total: config.window_lengths.len() as u64,
    });
    let mut curve = Vec::with_capacity(config.window_lengths.len());
    for &frames in &config.window_lengths {
        if let Some(point) = curve_point(config, env, table, frames, sample_dt)? {
            curve.push(point);
        }
        progress(Progress::Advance(1));
    }
    progress(Progress::End);
    Ok(curve)
}

/// The curve's point at W = `frames` (samples `sample_dt` s apart), or
/// `None` when a class that occurs has no training or no test window of
/// that length within the trial budget.
fn curve_point(
    config: &ExperimentConfig,
    env: &PoolEnv,
    table: &mut Table,
    frames: usize,
    sample_dt: f64,
) -> Result<Option<CurvePoint>, ExperimentError> {
    let spec = WindowSpec {
        frames,
        ..WindowSpec::for_recognizer(&config.train.recognizer)
    };
    let Some(windows) = curve_windows(config, env, table, &spec)? else {
        return Ok(None);
    };
    let len = spec.samples();
    let model = curve_model(config, env, table, &windows, spec)?;
    let te = shuffled(
        &windows.test_index,
        mix(&[config.seed, PURPOSE_SPLIT, 3, frames as u64]),
    );
    let test_w = windows_of(
        &table.test_pool,
        &take(&te, config.test_per_class.min(windows.test_n)),
        len,
    );
    let (window_accuracy, _, _) = evaluate_windows(&model, &test_w)?;
    let (on, lat) = online_eval(
        &model,
        &config.scene,
        &table.test_pool.trials,
        config.evaluated_subjects().len(),
        sample_dt,
        mix(&[config.seed, PURPOSE_SPLIT, 8, frames as u64]),
        &|_| {},
    )?;
    Ok(Some(CurvePoint {
        frames,
        window_s: len as f64 * sample_dt,
        train_per_class: windows.per_class,
        window_accuracy,
        online_accuracy: on.accuracy,
        latency_ms: lat,
    }))
}

/// The table's pools indexed for one point of the curve.
struct CurveWindows {
    train_index: WindowIndex,
    test_index: WindowIndex,
    /// Training windows per class: the fewest of a class that occurs, at
    /// most [`ExperimentConfig::curve_train_per_class`].
    per_class: usize,
    /// Test windows of the class that occurs with the fewest.
    test_n: usize,
}

/// Indexes (and grows) the table's pools for windows of `spec`; `None`
/// when a class that occurs has none in either.
fn curve_windows(
    config: &ExperimentConfig,
    env: &PoolEnv,
    table: &mut Table,
    spec: &WindowSpec,
) -> Result<Option<CurveWindows>, ExperimentError> {
    let train_index =
        table
            .train_pool
            .ensure(env, spec, config.curve_train_per_class, 0, &|_| {})?;
    let test_index = table.test_pool.ensure(
        &table.test_env,
        spec,
        config.test_per_class,
        config.min_test_trials,
        &|_| {},
    )?;
    let fewest = |index: &WindowIndex| {
        index
            .iter()
            .zip(env.occurs)
            .filter(|(_, occurs)| *occurs)
            .map(|(c, _)| c.len())
            .min()
            .unwrap_or(0)
    };
    let per_class = fewest(&train_index).min(config.curve_train_per_class);
    let test_n = fewest(&test_index);
    Ok((per_class > 0 && test_n > 0).then_some(CurveWindows {
        train_index,
        test_index,
        per_class,
        test_n,
    }))
}

/// The curve's model at the W of `spec`: trained on `windows.per_class`
/// shuffled training windows per class, with the deployed codebook size
/// and assistance.
fn curve_model(
    config: &ExperimentConfig,
    env: &PoolEnv,
    table: &Table,
    windows: &CurveWindows,
    spec: WindowSpec,
) -> Result<IntentModel, ExperimentError> {
    let frames = spec.frames;
    let tr = shuffled(
        &windows.train_index,
        mix(&[config.seed, PURPOSE_SPLIT, 2, frames as u64]),
    );
    let tw = windows_of(
        &table.train_pool,
        &take(&tr, windows.per_class),
        spec.samples(),
    );
    let mut model = train_occurring(
        &tw,
        &CLASS_NAMES,
        &env.occurs,
        &settings_for(config, frames, config.deploy.train.codebook_size),
    )?;
    model.assistance = config.deploy.assistance;
    Ok(model)
}
