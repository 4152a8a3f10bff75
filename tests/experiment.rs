//! The paper's experiment and `intent demo`: determinism, the summary.json
//! schema, a `--quick` demo run as a process, label coverage.

use std::path::Path;
use std::process::Command;

use intent::sim::experiment::{paper, run_experiment, ExperimentConfig, Summary};
use serde_json::Value;

/// The summary of a `--quick` run with `seed`, in process.
fn quick_summary(seed: u64) -> Summary {
    let config = ExperimentConfig {
        seed,
        ..ExperimentConfig::quick()
    };
    run_experiment(&config, &|_| {}).unwrap().summary
}

/// Runs `intent demo --quick --seed <seed> --out <dir>`; returns stdout.
fn run_demo(dir: &Path, seed: u64) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_intent"))
        .args(["demo", "--quick", "--seed", &seed.to_string(), "--out"])
        .arg(dir)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "demo failed ({:?}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

fn is_number(v: &Value) -> bool {
    v.as_f64().is_some_and(f64::is_finite)
}

fn check_mean_std(v: &Value, what: &str) {
    for k in ["mean", "std"] {
        assert!(is_number(&v[k]), "{what}.{k} is not a finite number: {v}");
    }
}

/// The stable part of the schema (issue 5): keys and types.
fn check_schema(json: &Value, config: &ExperimentConfig) {
    assert!(json["seed"].is_u64(), "seed");
    let classes: Vec<&str> = json["classes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(classes, ["following", "aligning", "avoiding", "stopping"]);
    let recognition = json["recognition"].as_object().unwrap();
    let mut books: Vec<String> = config
        .codebook_sizes
        .iter()
        .map(|k| k.to_string())
        .collect();
    books.sort();
    assert_eq!(recognition.keys().cloned().collect::<Vec<_>>(), books);
    for (k, by_n) in recognition {
        let by_n = by_n.as_object().unwrap();
        for n in &config.train_sizes {
            let r = &by_n[&format!("train_{n}")];
            let acc = r["accuracy"].as_f64().unwrap();
            assert!((0.0..=1.0).contains(&acc), "{k}/train_{n} accuracy {acc}");
            let confusion = r["confusion"].as_array().unwrap();
            assert_eq!(confusion.len(), 4);
            let mut total = 0;
            for row in confusion {
                let row = row.as_array().unwrap();
                assert_eq!(row.len(), 4);
                for x in row {
                    total += x.as_u64().expect("confusion counts are integers");
                }
            }
            assert_eq!(total, 4 * config.test_per_class as u64, "{k}/train_{n}");
        }
    }
    let subjects = json["assistance"]["subjects"].as_array().unwrap();
    assert_eq!(subjects.len(), config.subjects.len());
    for (i, s) in subjects.iter().enumerate() {
        assert_eq!(s["id"].as_u64(), Some(i as u64 + 1));
        for cond in ["unassisted", "assisted", "oracle"] {
            let c = &s[cond];
            check_mean_std(&c["path_error_mm"], cond);
            check_mean_std(&c["time_s"], cond);
            assert!(is_number(&c["contacts"]), "{cond}.contacts");
        }
    }
    assert!(is_number(&json["latency_ms"]["median"]));
    assert!(is_number(&json["latency_ms"]["p90"]));
}

#[test]
fn quick_demo_writes_every_file_and_matches_the_library_run() {
    let dir = tempfile::tempdir().unwrap();
    let seed = 5;
    let stdout = run_demo(dir.path(), seed);
    assert!(
        stdout.contains("SYNTHETIC operator"),
        "the demo must say its numbers come from a synthetic operator"
    );
    assert!(stdout.contains("Table"), "paper tables are printed");
    for stem in [
        "fig8_velocity_unassisted",
        "fig9_trajectory_unassisted",
        "fig10_velocity_assisted",
        "fig11_trajectory_assisted",
        "latency_accuracy",
    ] {
        let png = std::fs::read(dir.path().join(format!("{stem}.png"))).unwrap();
        assert!(
            png.len() > 1000 && png.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{stem}.png"
        );
        let svg = std::fs::read_to_string(dir.path().join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("<text"), "{stem}.svg");
    }
    for name in ["trial_unassisted.mcap", "trial_assisted.mcap"] {
        let bytes = std::fs::read(dir.path().join(name)).unwrap();
        assert!(bytes.starts_with(b"\x89MCAP0\r\n"), "{name}");
    }
    let text = std::fs::read_to_string(dir.path().join("summary.json")).unwrap();
    let json: Value = serde_json::from_str(&text).unwrap();
    let config = ExperimentConfig::quick();
    check_schema(&json, &config);
    let parsed: Summary = serde_json::from_value(json).unwrap();
    assert_eq!(parsed.seed, seed);
    assert!(parsed.quick);
    // Determinism: the same seed in another process gives the same summary.
    assert_eq!(parsed, quick_summary(seed));
}

#[test]
fn the_default_experiment_has_the_papers_sets() {
    // The full run's keys are exactly the schema: "32"/"256",
    // "train_200"/"train_500"; at least 50 test windows per class.
    let config = ExperimentConfig::default();
    assert_eq!(config.codebook_sizes, [32, 256]);
    assert_eq!(config.train_sizes, [200, 500]);
    assert!(config.test_per_class >= 50);
    assert_eq!(config.subjects.len(), 4);
    assert!(config.assist_trials >= 10);
    config.validate().unwrap();
}

/// Means over the evaluation seeds 1000–1019 of `intent demo --seeds
/// 1000..1019` (README, "Results on the evaluation seeds"): table accuracy
/// at codebook 32 and 500 windows per class, online accuracy, in-loop
/// accuracy, and the four subjects' mean path error and time reductions (%).
const EVALUATION_MEANS: [(&str, f64); 5] = [
    ("table 32/500 %", 95.7),
    ("online %", 84.6),
    ("in the loop %", 78.8),
    ("path error reduction %", 66.5),
    ("time reduction %", 30.1),
];

/// How far one seed's figure may lie from the evaluation mean, points.
const BAND: f64 = 3.0;

#[test]
fn evaluation_seed_1000_lies_within_three_points_of_the_documented_means() {
    // The whole default run on the first evaluation seed (no setting was
    // chosen on it): each headline figure within ±3 points of the mean the
    // README documents for seeds 1000–1019, and the targets for
    // every subject (path error −40 %, time −25 %, fewer contacts).
    let config = ExperimentConfig {
        seed: 1000,
        ..ExperimentConfig::default()
    };
    let summary = run_experiment(&config, &|_| {}).unwrap().summary;
    let subjects = &summary.assistance.subjects;
    let mean = |f: &dyn Fn(&intent::sim::experiment::SubjectSummary) -> f64| {
        subjects.iter().map(f).sum::<f64>() / subjects.len() as f64
    };
    let measured = [
        100.0 * summary.recognition["32"]["train_500"].accuracy,
        100.0 * summary.online.accuracy,
        100.0 * mean(&|s| s.assisted.recognition_accuracy.unwrap()),
        mean(&|s| s.path_error_reduction_pct),
        mean(&|s| s.time_reduction_pct),
    ];
    for ((name, documented), got) in EVALUATION_MEANS.iter().zip(measured) {
        assert!(
            (got - documented).abs() <= BAND,
            "{name}: {got:.2} on seed 1000, documented mean {documented}"
        );
    }
    for (codebook, by_size) in &summary.recognition {
        assert!(
            by_size["train_200"].accuracy >= paper::ACCURACY_200,
            "{codebook}"
        );
        assert!(
            by_size["train_500"].accuracy >= paper::ACCURACY_500,
            "{codebook}"
        );
    }
    for s in subjects {
        let (u, a) = (&s.unassisted, &s.assisted);
        assert_eq!(u.completed, u.trials);
        assert_eq!(a.completed, a.trials);
        assert!(s.path_error_reduction_pct >= 40.0, "subject {}", s.id);
        assert!(s.time_reduction_pct >= 25.0, "subject {}", s.id);
        assert!(a.contacts < u.contacts, "subject {}", s.id);
    }
}

#[test]
fn labels_cover_all_four_classes_and_seeds_differ() {
    let a = quick_summary(11);
    for (c, &share) in a.data.label_share.iter().enumerate() {
        assert!(share > 0.0, "class {c} never labelled");
    }
    for (c, &n) in a.data.test_pool_per_class.iter().enumerate() {
        assert!(n >= a.data.test_per_class, "class {c}: {n} test windows");
    }
    // Every condition of every subject completed its trials.
    for s in &a.assistance.subjects {
        for c in [&s.unassisted, &s.assisted, &s.oracle] {
            assert_eq!(c.completed, c.trials, "subject {}", s.id);
        }
    }
    let b = quick_summary(12);
    assert_ne!(a, b, "another seed must give other trials");
}

#[test]
fn bad_settings_are_refused_with_the_field_named() {
    let mut config = ExperimentConfig::quick();
    config.train_sizes = vec![50, 20];
    let e = run_experiment(&config, &|_| {}).unwrap_err().to_string();
    assert!(e.contains("train_sizes"), "{e}");
    let mut config = ExperimentConfig::quick();
    config.deploy.unassisted_trials = 0;
    let e = run_experiment(&config, &|_| {}).unwrap_err().to_string();
    assert!(e.contains("deploy.unassisted_trials"), "{e}");
}

/// Deploy overrides (`intent demo --set`, Python's `run_experiment(deploy=)`,
/// the study grid's settings) merge onto the run's own settings by the
/// field paths of the settings JSON: dotted and nested keys are the same,
/// an empty object changes nothing, an enum changes variant by its value,
/// and a bad path, type or value is refused naming the field.
#[test]
fn deploy_overrides_merge_by_field_path_and_name_the_bad_field() {
    use intent::sim::deploy::{DeploySettings, DeployedContext};
    use intent::sim::experiment::ExperimentOptions;
    use serde_json::json;

    let quick = ExperimentConfig::quick().deploy;
    assert_eq!(quick.with_overrides(&json!({})).unwrap(), quick);
    // The serde form round-trips every number exactly.
    assert_eq!(
        serde_json::from_value::<DeploySettings>(quick.to_json_value()).unwrap(),
        quick
    );
    let dotted = quick
        .with_overrides(&json!({"assistance.fixture_stiffness": 300, "train.codebook_size": 16}))
        .unwrap();
    let nested = quick
        .with_overrides(
            &json!({"assistance": {"fixture_stiffness": 300.0}, "train": {"codebook_size": 16}}),
        )
        .unwrap();
    assert_eq!(dotted, nested);
    let mut by_hand = quick.clone();
    by_hand.assistance.fixture_stiffness = 300.0;
    by_hand.train.codebook_size = 16;
    assert_eq!(dotted, by_hand);
    let learned = quick
        .with_overrides(&json!({"context": "learned"}))
        .unwrap();
    assert_eq!(learned.context, DeployedContext::Learned);
    let gate = quick
        .with_overrides(&json!({"context.learned_and_gate.lead": 0.01}))
        .unwrap();
    let DeployedContext::LearnedAndGate(g) = gate.context else {
        panic!("the variant changed: {:?}", gate.context);
    };
    assert_eq!(g.lead, 0.01);
    let power = quick
        .with_overrides(&json!({"train.recognizer.features": "power"}))
        .unwrap();
    assert_eq!(
        power.train.recognizer.features,
        intent::core::recognizer::Features::Power
    );

    let refused = |o: serde_json::Value, want: &[&str]| {
        let e = quick.with_overrides(&o).unwrap_err().to_string();
        for w in want {
            assert!(e.contains(w), "{o}: {e:?} lacks {w:?}");
        }
    };
    refused(
        json!({"assistance.fixture_stifness": 1}),
        &[
            "no setting `assistance.fixture_stifness`",
            "damping, fixture_stiffness, force_limit",
        ],
    );
    refused(
        json!({"assistance": {"nope": 1}}),
        &["no setting `assistance.nope`"],
    );
    // Checked before any training: the goal settings too.
    refused(
        json!({"goals.confidence_threshold": 1.0}),
        &["goals:", "confidence threshold"],
    );
    let timid = quick
        .with_overrides(&json!({"goals.confidence_threshold": 0.4}))
        .unwrap();
    assert_eq!(timid.goals.confidence_threshold, 0.4);
    refused(
        json!({"stiffness": 1}),
        &["no setting `stiffness`", "assistance"],
    );
    refused(
        json!({"assistance.fixture_stiffness.x": 1}),
        &["`assistance.fixture_stiffness` is not an object"],
    );
    refused(
        json!({"assistance.fixture_stiffness": "stiff"}),
        &["assistance.fixture_stiffness", "invalid type"],
    );
    refused(
        json!({"assistance.target_field.margin": -0.01}),
        &["assistance.target_field.margin = -0.01 must be finite and > 0"],
    );
    refused(
        json!({"train.codebook_size": 0}),
        &["train.codebook_size must be >= 1"],
    );
    refused(json!({"train.recognizer.window": 0}), &["train.recognizer"]);
    refused(json!([1]), &["an object of field paths"]);

    // The front ends' options: merged onto the quick (or paper) settings.
    let options = ExperimentOptions {
        quick: true,
        deploy: Some(json!({"assistance.fixture_stiffness": 300})),
        ..ExperimentOptions::default()
    };
    let mut stiff = quick.clone();
    stiff.assistance.fixture_stiffness = 300.0;
    assert_eq!(options.config().unwrap().deploy, stiff);
    let paper = ExperimentOptions {
        paper: true,
        quick: true,
        deploy: Some(json!({"assistance.target_field.stiffness": 40})),
        ..ExperimentOptions::default()
    };
    let deploy = paper.config().unwrap().deploy;
    assert_eq!(deploy.assistance.target_field.stiffness, 40.0);
    assert_eq!(deploy.context, DeployedContext::None);
}

/// `--paper` runs the paper's system in the loop: the table's own model
/// (raw power, W = 10, uniform priors) deployed with no context, no
/// hysteresis and the paper's instant 20 N/m assistance, on the same trials.
#[test]
fn a_population_draws_the_new_subjects_twenty_unless_counted() {
    use intent::sim::experiment::ExperimentOptions;
    use intent::sim::experiment::POPULATION_SUBJECTS;
    use intent::sim::population::Population;
    let people = Population::named("people").unwrap();
    let options = |n, population: Option<Population>| ExperimentOptions {
        seed: 4,
        quick: true,
        new_subjects: n,
        population,
        ..ExperimentOptions::default()
    };
    let drawn = options(0, Some(people.clone()))
        .config()
        .unwrap()
        .new_subjects;
    assert_eq!(drawn, people.draw(4, POPULATION_SUBJECTS).unwrap());
    let three = options(3, Some(people.clone()))
        .config()
        .unwrap()
        .new_subjects;
    assert_eq!(three, people.draw(4, 3).unwrap());
    let default = options(3, None).config().unwrap().new_subjects;
    assert_eq!(default, Population::default().draw(4, 3).unwrap());
    assert_ne!(three, default);
    assert!(options(0, None).config().unwrap().new_subjects.is_empty());
}

#[test]
fn the_sample_velocity_and_reference_settings_reach_the_trials() {
    use intent::sim::experiment::ExperimentOptions;
    use intent::sim::trial::{SampleReference, SampleVelocity};
    let config = |deploy| {
        ExperimentOptions {
            quick: true,
            deploy,
            ..ExperimentOptions::default()
        }
        .config()
        .unwrap()
    };
    let positions = config(Some(serde_json::json!({"sample_velocity": "positions"})));
    assert_eq!(positions.deploy.sample_velocity, SampleVelocity::Positions);
    assert_eq!(positions.trial.sample_velocity, SampleVelocity::Positions);
    let json = serde_json::to_value(&positions.deploy).unwrap();
    assert_eq!(json["sample_velocity"], "positions");
    let heading = config(Some(serde_json::json!({"reference": "heading"})));
    assert_eq!(heading.trial.reference, SampleReference::Heading);
    assert_eq!(
        serde_json::to_value(&heading.deploy).unwrap()["reference"],
        "heading"
    );
    let device = config(None);
    assert_eq!(device.trial.sample_velocity, SampleVelocity::Device);
    assert_eq!(device.trial.reference, SampleReference::Scene);
    assert!(device.validate().is_ok() && heading.validate().is_ok());
    // A deploy setting the trials do not carry is refused, not reported.
    let mut mismatched = device.clone();
    mismatched.deploy.reference = SampleReference::Heading;
    assert!(mismatched.validate().is_err());
    let mut mismatched = device.clone();
    mismatched.trial.sample_velocity = SampleVelocity::Positions;
    assert!(mismatched.validate().is_err());
    assert_eq!(
        serde_json::to_value(&device.deploy).unwrap()["sample_velocity"],
        "device"
    );
}

#[test]
fn paper_mode_deploys_the_tables_model_with_the_papers_assistance() {
    use intent::core::assist::ArbiterConfig;
    use intent::core::recognizer::Features;
    let config = ExperimentConfig::paper(ExperimentConfig::quick());
    let out = run_experiment(&config, &|_| {}).unwrap();
    let m = &out.model;
    assert_eq!(m.recognizer.window, 10);
    assert_eq!(m.recognizer.features, Features::Power);
    assert_eq!(m.recognizer.hysteresis_s, 0.0);
    assert_eq!(m.assistance, ArbiterConfig::paper());
    assert!(!m.context.is_some());
    assert!(m.priors.iter().all(|p| (p - 0.25).abs() < 1e-12));
    assert_eq!(m.codebooks[0].size(), 32);
    let s = &out.summary;
    assert!(s.paper);
    assert_eq!(s.settings.arbiter.blend_time, 0.0);
    assert_eq!(s.settings.arbiter.target_field.stiffness, 20.0);
    // The same unassisted trials as the default mode: the same table.
    let ours = run_experiment(&ExperimentConfig::quick(), &|_| {}).unwrap();
    assert_eq!(
        ours.summary.assistance.subjects[0].unassisted.digests,
        s.assistance.subjects[0].unassisted.digests
    );
}

/// The smaller scene of the out-of-sample issue (targets 50 mm out, radius
/// 6 mm, obstacle radius 10 mm) runs: every class occurs, and the table
/// finds its windows.
#[test]
fn the_smaller_scene_runs_with_every_class() {
    use intent::sim::scene::Scene;
    let scene = Scene::from_json_file(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/scenes/small.json"),
    )
    .unwrap();
    let config = ExperimentConfig {
        scene,
        ..ExperimentConfig::quick()
    };
    let s = run_experiment(&config, &|_| {}).unwrap().summary;
    assert_eq!(s.data.classes_occur, vec![true; 4]);
    assert!(s.data.train_pool_per_class.iter().all(|&n| n >= 50));
    assert!(s
        .assistance
        .subjects
        .iter()
        .all(|x| x.assisted.completed == x.assisted.trials));
}

/// A scene whose obstacle lies clear of the path has no avoiding: the
/// experiment still runs, leaves avoiding out of the table, and the
/// deployed model gives it prior 0, so it is never decided online.
#[test]
fn a_class_that_cannot_occur_is_left_out_and_never_decided() {
    use intent::core::Vec2;
    use intent::sim::operator::{classes_that_occur, Subject, AVOIDING};
    use intent::sim::scene::Scene;
    let mut scene = Scene::paper_default();
    scene.obstacles[0].center = Vec2::new(0.0, -0.060);
    assert_eq!(
        classes_that_occur(&scene, &Subject::paper_subjects()),
        [true, true, false, true]
    );
    assert_eq!(
        classes_that_occur(&Scene::paper_default(), &Subject::paper_subjects()),
        [true; 4]
    );
    let config = ExperimentConfig {
        scene,
        ..ExperimentConfig::quick()
    };
    let out = run_experiment(&config, &|_| {}).unwrap();
    let s = &out.summary;
    assert_eq!(s.data.classes_occur, vec![true, true, false, true]);
    assert_eq!(out.model.priors[AVOIDING], 0.0);
    assert!(out.model.priors.iter().sum::<f64>() > 0.999);
    assert!(s.online.confusion.iter().all(|row| row[AVOIDING] == 0));
    for by_n in s.recognition.values() {
        for r in by_n.values() {
            assert_eq!(r.train_windows_per_class[AVOIDING], 0);
            assert!(r.confusion.iter().all(|row| row[AVOIDING] == 0));
        }
    }
}

/// With new subjects, every model is trained on the paper's four and every
/// held-out and assistance trial is run with the new ones.
#[test]
fn new_subjects_run_the_held_out_and_assistance_trials() {
    use intent::sim::population::Population;
    let new = Population::default().draw(7, 3).unwrap();
    let config = ExperimentConfig {
        new_subjects: new.clone(),
        ..ExperimentConfig::quick()
    };
    let s = run_experiment(&config, &|_| {}).unwrap().summary;
    assert_eq!(s.new_subjects, 3);
    let names: Vec<&str> = s
        .assistance
        .subjects
        .iter()
        .map(|x| x.name.as_str())
        .collect();
    let expected: Vec<&str> = new.iter().map(|x| x.name.as_str()).collect();
    assert_eq!(names, expected);
    assert_eq!(s.online.accuracy_by_subject.len(), 3);
    let text = intent::sim::experiment::report(&s);
    assert!(text.contains("3 new subjects"), "{text}");
    assert!(text.contains("meeting both targets"), "{text}");
}

/// A deployed model with an `unknown` rule: calibrated on held-out
/// training windows and stored in the model file; the experiment reports
/// the share of held-out known test windows it rejects, which stays near
/// the target, and runs its loop with `unknown` decisions in it.
#[test]
fn an_unknown_rule_is_calibrated_stored_and_its_false_rejection_measured() {
    use intent::core::recognizer::UnknownStatistic;
    use intent::sim::deploy::UnknownCalibration;
    let mut config = ExperimentConfig::quick();
    config.deploy.unknown = Some(UnknownCalibration {
        statistic: UnknownStatistic::BestLogLikelihoodPerFrame,
        false_rejection: 0.05,
    });
    let out = run_experiment(&config, &|_| {}).unwrap();
    let rule = out.model.recognizer.unknown.expect("a calibrated rule");
    assert_eq!(rule.statistic, UnknownStatistic::BestLogLikelihoodPerFrame);
    let reloaded = intent::sim::model::IntentModel::from_json(&out.model.to_json()).unwrap();
    assert_eq!(reloaded.recognizer.unknown, Some(rule));
    let rate = out.summary.online.unknown_false_rejection.unwrap();
    assert!((0.0..=0.15).contains(&rate), "{rate}");
    assert!(intent::sim::experiment::report(&out.summary).contains("false-rejection rate"));
    // Without a rule, nothing of it appears in the model file.
    let mut no_rule = ExperimentConfig::quick();
    no_rule.deploy.unknown = None;
    let plain = run_experiment(&no_rule, &|_| {}).unwrap();
    assert!(!plain.model.to_json().contains("unknown"));
    assert!(plain.summary.online.unknown_false_rejection.is_none());
}

/// The `other` section on a quick run with a rule: it counts the samples it
/// says it counts, its shares are shares, the system without the rule
/// pushes during other motion, and asking for no other-motion trial leaves
/// every other result bit for bit as it was.
#[test]
fn the_other_section_measures_both_systems_and_changes_nothing_else() {
    use intent::core::recognizer::UnknownStatistic;
    use intent::sim::deploy::UnknownCalibration;
    use intent::sim::other_motion::{OtherKind, OTHER_DURATION_S};
    let mut config = ExperimentConfig::quick();
    config.deploy.unknown = Some(UnknownCalibration {
        statistic: UnknownStatistic::BestLogLikelihoodPerFrame,
        false_rejection: 0.05,
    });
    let with = run_experiment(&config, &|_| {}).unwrap().summary;
    let other = with.other.as_ref().expect("the section ran");
    assert!(other.rule.is_some());
    assert_eq!(other.kinds.len(), OtherKind::ALL.len());
    let subjects = config.subjects.len();
    let per_trial = (OTHER_DURATION_S * 100.0).round() as usize - 24;
    for k in &other.kinds {
        assert_eq!(k.trials, subjects * config.other_trials, "{:?}", k.kind);
        assert_eq!(k.samples, k.trials * per_trial, "{:?}", k.kind);
        let share = k.unknown_share.unwrap();
        assert!((0.0..=1.0).contains(&share));
        let decided: f64 = k.decisions_without_rule.iter().sum();
        assert!(decided <= 1.0 + 1e-12, "{decided}");
    }
    assert!((other.counted_after_s - 0.24).abs() < 1e-9);
    // Without the rule the system pushes on these motions (the issue's
    // observation: about 2 N RMS).
    assert!(
        other.rms_force_without_rule_n > 0.3,
        "{}",
        other.rms_force_without_rule_n
    );
    let ratio = other.force_ratio.unwrap();
    assert!(ratio.is_finite() && ratio >= 0.0);
    let [lo, hi] = other.unknown_share_ci95.unwrap();
    assert!(lo <= other.unknown_share.unwrap() && other.unknown_share.unwrap() <= hi);
    assert_eq!(
        other
            .path_error_reduction_change_pts
            .as_ref()
            .unwrap()
            .len(),
        subjects
    );
    assert!(other.online_accuracy_drop_pts.unwrap().is_finite());
    assert!(intent::sim::experiment::report(&with).contains("none of the four"));

    let mut none = config.clone();
    none.other_trials = 0;
    let mut without = run_experiment(&none, &|_| {}).unwrap().summary;
    assert!(without.other.is_none());
    without.other = with.other.clone();
    assert_eq!(without, with);
}

/// With no rule the section measures the system as it is, and the
/// multi-seed summary carries its figures only when every run has them.
#[test]
fn without_a_rule_the_section_reports_the_system_alone() {
    let mut config = ExperimentConfig::quick();
    config.deploy.unknown = None;
    let s = run_experiment(&config, &|_| {}).unwrap().summary;
    let other = s.other.as_ref().unwrap();
    assert!(other.rule.is_none() && other.unknown_share.is_none());
    assert!(other.online_accuracy_drop_pts.is_none());
    assert_eq!(other.online_accuracy_without_rule, s.online.accuracy);
    let all = intent::sim::experiment::SeedsSummary::of(&[s]);
    assert!(!all.spread.contains_key("other_unknown_share"));
}

/// The chosen rule (`DEFAULT_UNKNOWN`) on a quick run of evaluation seed
/// 1000, with bands around what the full evaluation measured (README,
/// "Measured on the evaluation seeds"): the moving kinds of other motion
/// are decided unknown nearly throughout and the force during other
/// motion falls to a fraction, while the costs on the known classes stay
/// within the bounds. Rest tremor is stopping for every statistic
/// (README): no band on it.
#[test]
fn the_chosen_rule_on_an_evaluation_seed() {
    use intent::sim::deploy::DEFAULT_UNKNOWN;
    use intent::sim::other_motion::OtherKind;
    let mut config = ExperimentConfig::quick();
    config.seed = 1000;
    config.deploy.unknown = Some(DEFAULT_UNKNOWN);
    let s = run_experiment(&config, &|_| {}).unwrap().summary;
    let other = s.other.as_ref().unwrap();
    for k in &other.kinds {
        let share = k.unknown_share.unwrap();
        println!(
            "{:?}: unknown {share:.3}, force {:.2} N (without the rule {:.2} N)",
            k.kind,
            k.rms_force_n.unwrap(),
            k.rms_force_without_rule_n
        );
        if k.kind != OtherKind::RestTremor {
            assert!(share > 0.8, "{:?}: {share}", k.kind);
            assert!(k.rms_force_n.unwrap() < 0.4 * k.rms_force_without_rule_n);
        }
    }
    let ratio = other.force_ratio.unwrap();
    let drop = other.online_accuracy_drop_pts.unwrap();
    let frr = s.online.unknown_false_rejection.unwrap();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let pe = mean(other.path_error_reduction_change_pts.as_ref().unwrap());
    let time = mean(other.time_reduction_change_pts.as_ref().unwrap());
    println!(
        "unknown {:.3}, force ratio {ratio:.3}, accuracy fall {drop:.2}, path-error change {pe:.2}, \
         time change {time:.2}, false rejection {frr:.4}",
        other.unknown_share.unwrap()
    );
    assert!((0.6..0.95).contains(&other.unknown_share.unwrap()));
    assert!(ratio < 0.35, "{ratio}");
    // Most of the force left is the rule's latency at a motion's start.
    let before = other.force_share_before_unknown.unwrap();
    println!("force before the first unknown decision: {before:.3}");
    assert!((0.5..=1.0).contains(&before), "{before}");
    assert!(drop <= 3.0, "{drop}");
    assert!(pe.abs() <= 4.0 && time.abs() <= 3.0, "{pe} {time}");
    assert!((0.0..=0.03).contains(&frr), "{frr}");
}

/// Digests of the quick experiment of seed 3, assisted and oracle trials of
/// every subject, recorded before scenes of candidate goals existed (at
/// `bafb817`): the fixed-order experiment is unchanged bit for bit.
#[test]
fn assisted_trials_are_bit_identical_to_before_candidate_goals() {
    let golden = [
        (
            ["d0616fc3438206f5", "d32241036f529ca6"],
            ["2b817039bf7ebd6d", "a53905e7b428309b"],
        ),
        (
            ["c9e6eb17e4d62f55", "faf2c93875ac7970"],
            ["2521bfb44b76a9c8", "4b1bd201e0912805"],
        ),
        (
            ["194d58b7c448d7db", "6af6156172278683"],
            ["1cf86b2de249b5f5", "964dfe9fa30bf0be"],
        ),
        (
            ["359a1dd6b99815a5", "d493538b65f11f4d"],
            ["ec6ecfc48ef7a878", "ed3b71e5e531b062"],
        ),
    ];
    let summary = quick_summary(3);
    for (s, (assisted, oracle)) in summary.assistance.subjects.iter().zip(golden) {
        assert_eq!(s.assisted.digests, assisted);
        assert_eq!(s.oracle.digests, oracle);
    }
}

/// The still rule on a quick run of tuning seed 3, with the goal-progress
/// rule: rest tremor is decided stopping or unknown nearly throughout and
/// pushes next to nothing, where the same system without the still rule
/// pulls a resting hand near a target (docs/unknown.md, "Holding still").
/// The restated figures are what they say: shares, a time within the
/// motion, a finite ratio.
#[test]
fn a_still_rule_makes_rest_tremor_stopping_without_force() {
    use intent::sim::deploy::{DEFAULT_STILL, DEFAULT_UNKNOWN};
    use intent::sim::other_motion::OTHER_DURATION_S;
    let mut config = ExperimentConfig::quick();
    config.seed = 3;
    config.deploy.unknown = Some(DEFAULT_UNKNOWN);
    let plain = run_experiment(&config, &|_| {}).unwrap().summary;
    config.deploy.still = Some(DEFAULT_STILL);
    let still = run_experiment(&config, &|_| {}).unwrap().summary;
    let (p, s) = (plain.other.unwrap(), still.other.unwrap());
    println!(
        "rest tremor stopping or unknown {:.3} -> {:.3}, RMS force {:.3} -> {:.3} N",
        p.rest_still_share, s.rest_still_share, p.rest_rms_force_n, s.rest_rms_force_n
    );
    assert!(s.rest_still_share >= 0.95, "{}", s.rest_still_share);
    assert!(s.rest_rms_force_n <= 0.05, "{}", s.rest_rms_force_n);
    assert!(p.rest_rms_force_n > 2.0 * s.rest_rms_force_n);
    for x in [&p, &s] {
        let [lo, hi] = x.rest_still_share_ci95;
        assert!(lo <= x.rest_still_share && x.rest_still_share <= hi);
        assert!((0.0..=1.0).contains(&x.moving_unknown_share.unwrap()));
        let t = x.time_to_unknown_p90_s.unwrap();
        assert!((0.0..=OTHER_DURATION_S).contains(&t), "{t}");
        assert!(x.force_ratio_after_unknown.unwrap().is_finite());
    }
}
