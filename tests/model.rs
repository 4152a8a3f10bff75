//! The model file: training on synthetic signals, JSON round trip, and clear
//! errors for a wrong version, a corrupt file and bad parameters.

use intent::sim::model::{train, IntentModel, ModelError, TrainSettings, TrainingWindow};
use rand::Rng;

use crate::util::rng;

/// Class c: a tone at PSD bin 2c+1 (6.25·(2c+1) Hz at 100 Hz sampling) along the path, with a
/// little noise across it; distinct spectra, so even a small model separates them.
fn synthetic_windows(
    n_per_class: usize,
    len: usize,
    seed: u64,
) -> Vec<(Vec<f64>, Vec<f64>, usize)> {
    let mut r = rng(seed);
    let mut out = Vec::new();
    for c in 0..4 {
        for _ in 0..n_per_class {
            let phase: f64 = r.random_range(0.0..std::f64::consts::TAU);
            let amp: f64 = r.random_range(0.05..0.15);
            let p = (0..len)
                .map(|i| {
                    amp * (2.0 * std::f64::consts::PI * 6.25 * (2 * c + 1) as f64 * i as f64
                        / 100.0
                        + phase)
                        .sin()
                })
                .collect();
            let o = (0..len).map(|_| r.random_range(-0.01..0.01)).collect();
            out.push((p, o, c));
        }
    }
    out
}

fn small_settings() -> TrainSettings {
    let mut s = TrainSettings {
        codebook_size: 8,
        n_states: 3,
        ..TrainSettings::default()
    };
    s.baum_welch.max_iterations = 20;
    s
}

fn trained() -> IntentModel {
    let data = synthetic_windows(30, 72, 1);
    let windows: Vec<TrainingWindow> = data
        .iter()
        .map(|(p, o, c)| TrainingWindow {
            parallel: p,
            orthogonal: o,
            label: *c,
        })
        .collect();
    train(
        &windows,
        &["following", "aligning", "avoiding", "stopping"],
        &small_settings(),
    )
    .unwrap()
}

#[test]
fn trained_model_separates_distinct_spectra_and_round_trips() {
    let model = trained();
    let test = synthetic_windows(10, 72, 99);
    let pairs: Vec<(&[f64], &[f64])> = test.iter().map(|(p, o, _)| (&p[..], &o[..])).collect();
    let scores = model.classify_windows(&pairs).unwrap();
    let correct = scores
        .iter()
        .zip(&test)
        .filter(|(s, t)| s.class == Some(t.2))
        .count();
    assert!(correct >= 36, "{correct}/40 held-out windows right");
    let back = IntentModel::from_json(&model.to_json()).unwrap();
    assert_eq!(back, model);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("m.json");
    model.save(&path).unwrap();
    assert_eq!(IntentModel::load(&path).unwrap(), model);
}

#[test]
fn wrong_version_and_format_are_named() {
    let model = trained();
    let mut value: serde_json::Value = serde_json::from_str(&model.to_json()).unwrap();
    value["version"] = 3.into();
    let e = IntentModel::from_json(&value.to_string()).unwrap_err();
    assert!(matches!(e, ModelError::Format(_)));
    assert!(e.to_string().contains("version 3 is not supported"), "{e}");
    value["format"] = "something-else".into();
    let e = IntentModel::from_json(&value.to_string()).unwrap_err();
    assert!(e.to_string().contains("not an intent model"), "{e}");
}

#[test]
fn corrupt_files_get_clear_errors() {
    let model = trained();
    let text = model.to_json();
    let e = IntentModel::from_json(&text[..text.len() / 2]).unwrap_err();
    assert!(matches!(e, ModelError::Format(_)), "{e}");
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["hmms"][1]["transition"][0] = "x".into();
    let e = IntentModel::from_json(&value.to_string()).unwrap_err();
    assert!(e.to_string().contains("hmms[1].transition[0]"), "{e}");
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["hmms"][2]["start"][0] = 0.3.into();
    let e = IntentModel::from_json(&value.to_string()).unwrap_err();
    assert!(
        matches!(e, ModelError::Invalid(_)) && e.to_string().contains("hmms[2]"),
        "{e}"
    );
    let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
    value["codebooks"][0]["codewords"]
        .as_array_mut()
        .unwrap()
        .pop();
    assert!(IntentModel::from_json(&value.to_string()).is_err());
    let missing = std::path::Path::new("/nonexistent/model.json");
    let e = IntentModel::load(missing).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/model.json"), "{e}");
}

#[test]
fn training_refuses_what_it_cannot_use() {
    let data = synthetic_windows(3, 72, 5);
    let some: Vec<TrainingWindow> = data
        .iter()
        .filter(|d| d.2 != 3)
        .map(|(p, o, c)| TrainingWindow {
            parallel: p,
            orthogonal: o,
            label: *c,
        })
        .collect();
    let names = ["following", "aligning", "avoiding", "stopping"];
    let e = train(&some, &names, &small_settings()).unwrap_err();
    assert!(
        e.to_string()
            .contains("class 3 (stopping) has no training window"),
        "{e}"
    );
    let short = [TrainingWindow {
        parallel: &[0.0; 4],
        orthogonal: &[0.0; 4],
        label: 0,
    }];
    assert!(train(&short, &names[..1], &small_settings()).is_err());
    let bad = [TrainingWindow {
        parallel: &[f64::NAN; 72],
        orthogonal: &[0.0; 72],
        label: 0,
    }];
    assert!(train(&bad, &names[..1], &small_settings()).is_err());
}

/// A version-1 model file (committed with a log it replayed and what it
/// decided then, tests/data/model_v1/README.md) still loads and replays
/// with the same decisions and forces: no context, the core's default
/// arbiter.
#[test]
fn version_1_model_replays_as_before() {
    use intent::log::{self, StreamOptions};
    use intent::replay::{self, ReferenceMode, ReplayOptions};
    use intent::sim::system::System;

    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/model_v1");
    let model = IntentModel::load(&dir.join("model_v1.json")).unwrap();
    assert_eq!(model.version, intent::sim::model::MODEL_VERSION);
    assert!(!model.context.is_some());
    let expected: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("expected_v1.json")).unwrap())
            .unwrap();
    let log_path = dir.join("trial.mcap");
    let stream = log::read_stream(&log_path, &StreamOptions::default()).unwrap();
    let (scene, _) = replay::scene_for_log(&log_path, &stream.report, None)
        .unwrap()
        .unwrap();
    let system = System::from_model(&model, Some(&scene.scene)).unwrap();
    let options = ReplayOptions {
        reference: ReferenceMode::Scene,
        ..ReplayOptions::default()
    };
    let mut decisions = Vec::new();
    let mut forces = Vec::new();
    model
        .with_views(|rm| {
            replay::replay(&stream, rm, &system, Some(&scene), &options, |s| {
                decisions.push(s.decision);
                forces.push([s.force.x, s.force.y]);
                Ok(())
            })
        })
        .unwrap()
        .unwrap();
    let want_decisions: Vec<Option<usize>> =
        serde_json::from_value(expected["decisions"].clone()).unwrap();
    assert_eq!(decisions, want_decisions);
    let want_forces: Vec<[f64; 2]> = expected["force"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| [f["x"].as_f64().unwrap(), f["y"].as_f64().unwrap()])
        .collect();
    assert_eq!(forces.len(), want_forces.len());
    for (k, (got, want)) in forces.iter().zip(&want_forces).enumerate() {
        assert_eq!(
            [got[0].to_bits(), got[1].to_bits()],
            [want[0].to_bits(), want[1].to_bits()],
            "sample {k}: {got:?} vs {want:?}"
        );
    }
}

/// A class that cannot occur: `train_occurring` trains the others as
/// `train` does on them alone, gives the absent class a placeholder with
/// prior 0, and that class is never decided, even on its own windows. With
/// every class occurring it is `train` bit for bit.
#[test]
fn a_class_that_cannot_occur_gets_prior_zero_and_is_never_decided() {
    use intent::sim::model::train_occurring;
    let names = ["following", "aligning", "avoiding", "stopping"];
    let data = synthetic_windows(30, 72, 1);
    let all: Vec<TrainingWindow> = data
        .iter()
        .map(|(p, o, c)| TrainingWindow {
            parallel: p,
            orthogonal: o,
            label: *c,
        })
        .collect();
    let same = train_occurring(&all, &names, &[true; 4], &small_settings()).unwrap();
    assert_eq!(same.to_json(), trained().to_json());

    let without: Vec<TrainingWindow> = all.iter().filter(|w| w.label != 2).copied().collect();
    let occurs = [true, true, false, true];
    let model = train_occurring(&without, &names, &occurs, &small_settings()).unwrap();
    model.validate().unwrap();
    assert_eq!(model.n_classes(), 4);
    assert_eq!(model.priors[2], 0.0);
    assert!((model.priors[0] - 1.0 / 3.0).abs() < 1e-12);
    assert_eq!(model.training.as_ref().unwrap().windows_per_class[2], 0);
    let three = train(
        &without
            .iter()
            .map(|w| TrainingWindow {
                label: [0, 1, 9, 2][w.label],
                ..*w
            })
            .collect::<Vec<_>>(),
        &["following", "aligning", "stopping"],
        &small_settings(),
    )
    .unwrap();
    assert_eq!(model.hmms[3], three.hmms[2]);
    let pairs: Vec<(&[f64], &[f64])> = all.iter().map(|w| (w.parallel, w.orthogonal)).collect();
    let scores = model.classify_windows(&pairs).unwrap();
    assert!(scores.iter().all(|s| s.class != Some(2)));
    assert!(scores.iter().all(|s| s.posteriors[2] == 0.0));
    // A window of the absent class is an error, not silently dropped.
    assert!(train_occurring(&all, &names, &occurs, &small_settings()).is_err());
}

/// The unknown rule's threshold is the statistic's quantile at the target
/// rate: it rejects that share of its calibration windows (known motion)
/// and a similar share of fresh known windows, and far more of a motion
/// none of the classes explain (broadband noise on both streams).
#[test]
fn the_unknown_threshold_rejects_its_target_share_of_known_windows() {
    use intent::core::recognizer::UnknownStatistic;
    use intent::sim::unknown::{
        balanced_rejection_rate, calibrate, goal_progress_after, rejection_rate, KnownWindow,
    };
    let model = trained();
    let as_pairs = |d: &[(Vec<f64>, Vec<f64>, usize)]| -> Vec<(Vec<f64>, Vec<f64>)> {
        d.iter().map(|(p, o, _)| (p.clone(), o.clone())).collect()
    };
    let calibration_windows = synthetic_windows(100, 72, 2);
    let classes: Vec<usize> = calibration_windows.iter().map(|w| w.2).collect();
    let calibration = as_pairs(&calibration_windows);
    let fresh = as_pairs(&synthetic_windows(100, 72, 3));
    let mut r = rng(4);
    let noise: Vec<(Vec<f64>, Vec<f64>)> = (0..200)
        .map(|_| {
            let p = (0..72).map(|_| r.random_range(-0.3..0.3)).collect();
            let o = (0..72).map(|_| r.random_range(-0.3..0.3)).collect();
            (p, o)
        })
        .collect();
    fn view<'a>(model: &IntentModel, v: &'a [(Vec<f64>, Vec<f64>)]) -> Vec<KnownWindow<'a>> {
        v.iter()
            .map(|(p, o)| KnownWindow {
                parallel: p,
                orthogonal: o,
                goal_progress: goal_progress_after(model, p, o),
            })
            .collect()
    }
    let rule = calibrate(
        &model,
        UnknownStatistic::BestLogLikelihoodPerFrame,
        &view(&model, &calibration),
        &classes,
        0.05,
    )
    .unwrap();
    let own =
        balanced_rejection_rate(&model, &rule, &view(&model, &calibration), &classes).unwrap();
    assert!((0.03..=0.05).contains(&own), "{own}");
    let held_out = rejection_rate(&model, &rule, &view(&model, &fresh)).unwrap();
    assert!(held_out < 0.12, "{held_out}");
    let other = rejection_rate(&model, &rule, &view(&model, &noise)).unwrap();
    assert!(other > 0.5, "{other}");
    assert!(calibrate(
        &model,
        rule.statistic,
        &view(&model, &calibration),
        &classes,
        1.0
    )
    .is_err());
    assert!(calibrate(&model, rule.statistic, &[], &[], 0.02).is_err());
    assert!(calibrate(
        &model,
        rule.statistic,
        &view(&model, &calibration),
        &classes[1..],
        0.02
    )
    .is_err());
}

/// The class-balanced threshold against brute force: over every candidate
/// threshold (each value, and above the largest), the chosen one rejects
/// the largest balanced share not above the rate.
mod balanced_threshold {
    use intent::sim::unknown::balanced_threshold;
    use proptest::prelude::*;

    fn balanced_share(values: &[(f64, usize)], threshold: f64) -> f64 {
        let classes: std::collections::BTreeSet<usize> = values.iter().map(|v| v.1).collect();
        let per: Vec<f64> = classes
            .iter()
            .map(|&c| {
                let of: Vec<f64> = values.iter().filter(|v| v.1 == c).map(|v| v.0).collect();
                of.iter().filter(|&&v| v < threshold).count() as f64 / of.len() as f64
            })
            .collect();
        per.iter().sum::<f64>() / per.len() as f64
    }

    #[test]
    fn equal_weights_are_the_rank_rule_and_classes_weigh_equally() {
        let one: Vec<(f64, usize)> = (0..100).map(|i| (i as f64, 0)).collect();
        assert_eq!(balanced_threshold(&one, 0.05), Some(5.0));
        assert_eq!(balanced_threshold(&one, 0.0), Some(0.0));
        // 100 windows of class 0 below 10 windows of class 1: a quarter
        // overall is half of class 0 and none of class 1.
        let mut two = one.clone();
        two.extend((0..10).map(|i| (1000.0 + i as f64, 1)));
        assert_eq!(balanced_threshold(&two, 0.25), Some(50.0));
        assert_eq!(balanced_threshold(&[], 0.1), None);
    }

    proptest! {
        #[test]
        fn the_threshold_is_the_best_feasible_one(
            values in proptest::collection::vec((-50i32..50, 0usize..3), 1..60),
            rate in 0.0f64..0.99,
        ) {
            let values: Vec<(f64, usize)> =
                values.into_iter().map(|(v, c)| (f64::from(v), c)).collect();
            let t = balanced_threshold(&values, rate).unwrap();
            let share = balanced_share(&values, t);
            prop_assert!(share <= rate + 1e-9, "share {share} above rate {rate}");
            let best = values
                .iter()
                .map(|v| balanced_share(&values, v.0))
                .filter(|&s| s <= rate + 1e-9)
                .fold(0.0f64, f64::max);
            prop_assert!((share - best).abs() < 1e-9, "share {share}, best feasible {best}");
        }
    }
}
