//! The accuracy / latency trade-off over the window length W.

use crate::model::train_occurring;
use crate::operator::CLASS_NAMES;
use crate::pool::{mix, shuffled, take, windows_of, PoolEnv, PURPOSE_SPLIT};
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
        let cspec = WindowSpec {
            frames,
            ..WindowSpec::for_recognizer(&config.train.recognizer)
        };
        let clen = cspec.samples();
        let tr_index =
            table
                .train_pool
                .ensure(env, &cspec, config.curve_train_per_class, 0, &|_| {})?;
        let te_index = table.test_pool.ensure(
            &table.test_env,
            &cspec,
            config.test_per_class,
            config.min_test_trials,
            &|_| {},
        )?;
        let fewest = |index: &crate::pool::WindowIndex| {
            index
                .iter()
                .zip(env.occurs)
                .filter(|(_, occurs)| *occurs)
                .map(|(c, _)| c.len())
                .min()
                .unwrap_or(0)
        };
        let per_class = fewest(&tr_index).min(config.curve_train_per_class);
        let test_n = fewest(&te_index);
        if per_class == 0 || test_n == 0 {
            progress(Progress::Advance(1));
            continue;
        }
        let tr = shuffled(
            &tr_index,
            mix(&[config.seed, PURPOSE_SPLIT, 2, frames as u64]),
        );
        let te = shuffled(
            &te_index,
            mix(&[config.seed, PURPOSE_SPLIT, 3, frames as u64]),
        );
        let tw = windows_of(&table.train_pool, &take(&tr, per_class), clen);
        let mut cmodel = train_occurring(
            &tw,
            &CLASS_NAMES,
            &env.occurs,
            &settings_for(config, frames, config.deploy.train.codebook_size),
        )?;
        cmodel.assistance = config.deploy.assistance;
        let test_w = windows_of(
            &table.test_pool,
            &take(&te, config.test_per_class.min(test_n)),
            clen,
        );
        let (window_accuracy, _, _) = evaluate_windows(&cmodel, &test_w)?;
        let (on, lat) = online_eval(
            &cmodel,
            &config.scene,
            &table.test_pool.trials,
            config.evaluated_subjects().len(),
            sample_dt,
            mix(&[config.seed, PURPOSE_SPLIT, 8, frames as u64]),
            &|_| {},
        )?;
        curve.push(CurvePoint {
            frames,
            window_s: clen as f64 * sample_dt,
            train_per_class: per_class,
            window_accuracy,
            online_accuracy: on.accuracy,
            latency_ms: lat,
        });
        progress(Progress::Advance(1));
    }
    progress(Progress::End);
    Ok(curve)
}
