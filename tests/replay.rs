//! Replay (`intent::replay`): a recorded trial replays with exactly the live
//! recogniser input and decisions; the reference modes; the timeline
//! arithmetic against hand-counted cases; the built-in model regenerates.

use super::util::with_assistance;
use intent::core::Vec2;
use intent::log::{self, StreamOptions};
use intent::replay::{
    self, ReferenceMode, References, ReplayOptions, ReplayScene, SceneSource, Timeline,
};
use intent::sim::builtin::{self, BUILTIN_MODEL_JSON};
use intent::sim::deploy::{train_deployed, DeploySettings};
use intent::sim::experiment::ExperimentConfig;
use intent::sim::operator::{Subject, NUM_CLASSES};
use intent::sim::record;
use intent::sim::scene::Scene;
use intent::sim::to_log;
use intent::sim::trial::{run_trial, TrialConfig, TrialResult};

/// One assisted trial with the built-in model, and its recognition log.
fn live_trial(
    subject: usize,
    seed: u64,
) -> (TrialResult, Vec<intent::sim::assisted::RecognitionSample>) {
    let scene = Scene::paper_default();
    let model = builtin::builtin_model().unwrap();
    let config = TrialConfig::default();
    with_assistance(&model, &scene, |a| {
        let r = run_trial(
            &scene,
            &Subject::paper_subjects()[subject],
            a,
            &config,
            seed,
        )
        .unwrap();
        (r, std::mem::take(&mut a.log))
    })
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn recorded_trial_replays_with_the_live_input_and_decisions() {
    let (live, recognition) = live_trial(1, 11);
    let scene = Scene::paper_default();
    let log = to_log::trial_log(&scene, &live.trace, Some(&recognition), 10).unwrap();
    let task = to_log::task_samples(&live.trace);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trial.mcap");
    record::write_trial_file_with_task(&path, &log, &task).unwrap();

    let model = builtin::builtin_model().unwrap();
    let stream = log::read_stream(&path, &StreamOptions::default()).unwrap();
    assert!(stream.warnings.is_empty(), "{:?}", stream.warnings);
    assert_eq!(stream.segments.len(), 1);
    let (rs, source) = replay::scene_for_log(&path, &stream.report, None)
        .unwrap()
        .unwrap();
    assert_eq!(source, SceneSource::Log);
    assert_eq!(rs.scene.nominal_path(), scene.nominal_path());
    let options = ReplayOptions {
        reference: ReferenceMode::Scene,
        ..ReplayOptions::default()
    };
    let mut steps = Vec::new();
    let system = intent::sim::system::System::from_model(&model, Some(&rs.scene)).unwrap();
    let report = model
        .with_views(|rm| {
            replay::replay(&stream, rm, &system, Some(&rs), &options, |s| {
                steps.push((
                    s.velocity,
                    s.position,
                    s.reference,
                    s.decision,
                    s.posteriors.to_vec(),
                    s.log_likelihoods.to_vec(),
                ));
                Ok(())
            })
        })
        .unwrap()
        .unwrap();
    assert!(report.task_channel_used);
    assert_eq!(report.reference, ReferenceMode::Scene);
    assert_eq!(steps.len(), live.trace.samples.len());
    let mut decided = 0;
    for (i, ((v, p, r, d, post, ll), (s, rec))) in steps
        .iter()
        .zip(live.trace.samples.iter().zip(&recognition))
        .enumerate()
    {
        // The recogniser input, bit for bit.
        assert_eq!(
            (v.x.to_bits(), v.y.to_bits()),
            (s.velocity.x.to_bits(), s.velocity.y.to_bits()),
            "velocity at sample {i}"
        );
        let p = p.unwrap();
        assert_eq!((p.x, p.y), (s.position.x, s.position.y), "position {i}");
        assert_eq!(
            (r.x.to_bits(), r.y.to_bits()),
            (s.reference.x.to_bits(), s.reference.y.to_bits()),
            "reference at sample {i}"
        );
        // And its output.
        assert_eq!(*d, rec.decision, "decision at sample {i}");
        assert_eq!(bits(post), bits(&rec.posteriors), "posteriors {i}");
        assert_eq!(bits(ll), bits(&rec.log_likelihoods), "log-likelihoods {i}");
        decided += usize::from(d.is_some());
    }
    assert!(
        decided > steps.len() / 2,
        "the model decided on {decided} samples"
    );
    // The summary's accuracy is the live one.
    let labels = report.timeline.labels.unwrap();
    let live_correct = live
        .trace
        .samples
        .iter()
        .zip(&recognition)
        .filter(|(s, r)| r.decision == Some(s.label))
        .count();
    let live_decided = recognition.iter().filter(|r| r.decision.is_some()).count();
    assert_eq!(labels.decided as usize, live_decided);
    assert_eq!(
        labels.accuracy.unwrap(),
        live_correct as f64 / live_decided as f64
    );
}

/// A recorded assisted trial (built-in model, paper scene) written with
/// its task channel and, unless `servo` is false, its servo channel; and
/// its replay with the same model and the log's own scene: the report and
/// per sample (decision, posteriors, force, whether the force came from the
/// servo-rate arbiter).
struct Replayed {
    recorded: record::TrialLog,
    report: replay::ReplayReport,
    steps: Vec<(Option<usize>, Vec<f64>, Vec2, bool)>,
}

fn record_and_replay(
    subject: usize,
    seed: u64,
    edit_task: impl FnOnce(&mut Vec<record::TaskSample>),
) -> Replayed {
    let (live, recognition) = live_trial(subject, seed);
    assert!(live.metrics.completed, "the trial should complete");
    let scene = Scene::paper_default();
    let log = to_log::trial_log(&scene, &live.trace, Some(&recognition), 10).unwrap();
    let mut task = to_log::task_samples(&live.trace);
    edit_task(&mut task);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trial.mcap");
    record::write_trial_file_with_task(&path, &log, &task).unwrap();
    let (recorded, read) = log::own::read_trial_log(&path).unwrap();
    assert!(read.faults.is_empty());
    assert_eq!(recorded.samples.len(), live.trace.samples.len());

    let model = builtin::builtin_model().unwrap();
    let stream = log::read_stream(&path, &StreamOptions::default()).unwrap();
    let (rs, _) = replay::scene_for_log(&path, &stream.report, None)
        .unwrap()
        .unwrap();
    let system = intent::sim::system::System::from_model(&model, Some(&rs.scene)).unwrap();
    let options = ReplayOptions {
        reference: ReferenceMode::Scene,
        ..ReplayOptions::default()
    };
    let mut steps = Vec::new();
    let report = model
        .with_views(|rm| {
            replay::replay(&stream, rm, &system, Some(&rs), &options, |s| {
                steps.push((s.decision, s.posteriors.to_vec(), s.force, s.servo_rate));
                Ok(())
            })
        })
        .unwrap()
        .unwrap();
    assert_eq!(steps.len(), recorded.samples.len());
    Replayed {
        recorded,
        report,
        steps,
    }
}

fn force_bits(f: Vec2) -> [u64; 2] {
    [f.x.to_bits(), f.y.to_bits()]
}

/// Samples whose replayed force is not the recorded one to the bit.
fn force_mismatches(r: &Replayed) -> Vec<usize> {
    r.steps
        .iter()
        .zip(&r.recorded.samples)
        .enumerate()
        .filter(|(_, ((_, _, f, _), s))| force_bits(*f) != s.force.map(f64::to_bits))
        .map(|(i, _)| i)
        .collect()
}

#[test]
fn recorded_trial_replays_with_the_live_forces_at_the_servo_rate() {
    let r = record_and_replay(1, 11, |_| {});
    assert!(r.report.task_channel_used);
    assert_eq!(r.report.force_rate_hz, 1000.0);
    assert_eq!(r.report.servo_samples, r.report.samples);
    assert_eq!(r.report.servo_note, None);
    assert_eq!(r.report.arbiter_faults, 0);
    for (i, ((d, post, force, servo), s)) in r.steps.iter().zip(&r.recorded.samples).enumerate() {
        assert_eq!(*d, s.decision, "decision at sample {i}");
        assert_eq!(bits(post), bits(&s.posterior), "posteriors at sample {i}");
        assert!(*servo, "sample {i} not at the servo rate");
        assert_eq!(
            force_bits(*force),
            s.force.map(f64::to_bits),
            "force at sample {i}: replayed {force:?}, recorded {:?}",
            s.force
        );
    }
    // Not a vacuous match: the trial pushed, and without the servo steps
    // (the next test) the forces differ.
    let pushed = r
        .recorded
        .samples
        .iter()
        .filter(|s| s.force[0] != 0.0 || s.force[1] != 0.0)
        .count();
    assert!(pushed > r.steps.len() / 2, "{pushed} samples with a force");
}

#[test]
fn without_the_servo_channel_forces_are_computed_once_per_sample() {
    let r = record_and_replay(1, 11, |task| {
        for k in task.iter_mut() {
            k.servo.clear();
        }
    });
    assert_eq!(r.report.force_rate_hz, 100.0);
    assert_eq!(r.report.servo_samples, 0);
    // A log without the channel is not damaged: nothing to warn about.
    assert_eq!(r.report.servo_note, None);
    for (i, ((d, post, _, servo), s)) in r.steps.iter().zip(&r.recorded.samples).enumerate() {
        assert_eq!(*d, s.decision, "decision at sample {i}");
        assert_eq!(bits(post), bits(&s.posterior), "posteriors at sample {i}");
        assert!(!*servo);
    }
    // The 100 Hz arbiter cannot follow the live blends (restarted at the
    // 1 ms step a goal is acquired, and at every switch of law).
    assert!(!force_mismatches(&r).is_empty());
}

#[test]
fn a_servo_channel_that_loses_steps_is_used_up_to_the_loss() {
    // Sample 300's interval loses its fifth step: samples 0-300 have every
    // step before them, sample 301 does not.
    const LOSSY: usize = 300;
    let r = record_and_replay(2, 4, |task| {
        task[LOSSY].servo.remove(4);
    });
    assert_eq!(r.report.servo_samples, LOSSY + 1);
    assert_eq!(r.report.force_rate_hz, 1000.0);
    let note = r.report.servo_note.as_deref().unwrap();
    assert!(note.contains("lost steps"), "{note}");
    assert!(
        note.contains(&format!("({} samples)", r.steps.len() - LOSSY - 1)),
        "{note}"
    );
    let mismatches = force_mismatches(&r);
    assert!(mismatches.iter().all(|&i| i > LOSSY), "{mismatches:?}");
    for (i, (_, _, _, servo)) in r.steps.iter().enumerate() {
        assert_eq!(*servo, i <= LOSSY, "sample {i}");
    }
}

#[test]
fn truncated_trial_logs_replay_with_the_servo_steps_they_kept() {
    let (live, recognition) = live_trial(0, 3);
    let scene = Scene::paper_default();
    let log = to_log::trial_log(&scene, &live.trace, Some(&recognition), 10).unwrap();
    let task = to_log::task_samples(&live.trace);
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("trial.mcap");
    record::write_trial_file_with_task(&whole, &log, &task).unwrap();
    let bytes = std::fs::read(&whole).unwrap();
    let model = builtin::builtin_model().unwrap();
    let options = ReplayOptions {
        reference: ReferenceMode::Scene,
        ..ReplayOptions::default()
    };
    // Cuts at a few places through the data: each keeps the chunks before it.
    for percent in [15, 40, 55, 70, 90] {
        let path = dir.path().join(format!("cut{percent}.mcap"));
        std::fs::write(&path, &bytes[..bytes.len() * percent / 100]).unwrap();
        let stream = log::read_stream(&path, &StreamOptions::default()).unwrap();
        assert!(stream.report.truncated());
        let (rs, _) = replay::scene_for_log(&path, &stream.report, None)
            .unwrap()
            .unwrap();
        let system = intent::sim::system::System::from_model(&model, Some(&rs.scene)).unwrap();
        let mut forces = Vec::new();
        let report = model
            .with_views(|rm| {
                replay::replay(&stream, rm, &system, Some(&rs), &options, |s| {
                    forces.push((s.force, s.servo_rate));
                    Ok(())
                })
            })
            .unwrap()
            .unwrap();
        assert!(report.servo_samples > 0, "cut at {percent} %");
        // Every sample replayed from the servo steps has the recorded force;
        // a sample left without its step is said so.
        for (i, (f, servo)) in forces.iter().enumerate() {
            if *servo {
                assert_eq!(force_bits(*f), log.samples[i].force.map(f64::to_bits));
            }
        }
        assert_eq!(
            report.servo_note.is_some(),
            report.servo_samples < report.samples,
            "cut at {percent} %: {:?}",
            report.servo_note
        );
    }
}

#[test]
fn without_the_task_channel_acquisitions_come_from_the_positions() {
    let (live, recognition) = live_trial(2, 4);
    let scene = Scene::paper_default();
    let log = to_log::trial_log(&scene, &live.trace, Some(&recognition), 10).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trial.mcap");
    record::write_trial_file(&path, &log).unwrap();
    let stream = log::read_stream(&path, &StreamOptions::default()).unwrap();
    let (rs, _) = replay::scene_for_log(&path, &stream.report, None)
        .unwrap()
        .unwrap();
    assert!(rs.task.is_none());
    let seg = &stream.segments[0];
    let mut refs = References::new(ReferenceMode::Scene, Some(&rs), true, 100.0, 0.25).unwrap();
    assert!(!refs.task_used());
    let mut differ = 0;
    for (k, s) in live.trace.samples.iter().enumerate() {
        let t_ns = log::resample::grid_point(seg.start_ns, k as u64, 100.0);
        let p = seg.position.as_ref().unwrap()[k];
        let r = refs.next(
            t_ns,
            t_ns as f64 * 1e-9,
            Some(Vec2::new(p[0], p[1])),
            s.velocity,
        );
        differ += usize::from(r != s.reference);
    }
    // The live task sees every 1 kHz step; at 100 Hz an acquisition can be
    // detected one sample late (dwell clock starts at the first sample
    // inside), so at most one sample per goal differs (3 goals here).
    let goals = scene.goals().len();
    assert!(
        differ <= goals,
        "{differ} samples with another reference (goals: {goals})"
    );
}

#[test]
fn heading_reference_is_the_mean_recent_velocity() {
    // 0.25 s at 100 Hz = 25 samples.
    let mut refs = References::new(ReferenceMode::Heading, None, false, 100.0, 0.25).unwrap();
    assert_eq!(refs.mode(), ReferenceMode::Heading);
    let r = refs.next(0, 0.0, None, Vec2::new(0.0, 0.0));
    assert_eq!(r, Vec2::new(0.0, 0.0), "no motion: no direction");
    let r = refs.next(1, 0.01, None, Vec2::new(3.0, 4.0));
    assert!((r.x - 0.6).abs() < 1e-15 && (r.y - 0.8).abs() < 1e-15);
    // 24 more samples along -x.
    for k in 0..23 {
        refs.next(2 + k, 0.0, None, Vec2::new(-1.0, 0.0));
    }
    let r = refs.next(30, 0.0, None, Vec2::new(-1.0, 0.0));
    // 26 pushes: the zero sample left the window of 25, so the sum is
    // (3,4) + 24·(-1,0) = (-21, 4).
    let n = (21.0f64 * 21.0 + 16.0).sqrt();
    assert!((r.x + 21.0 / n).abs() < 1e-12 && (r.y - 4.0 / n).abs() < 1e-12);
    // A gap resets it.
    refs.segment_start();
    let r = refs.next(40, 0.0, None, Vec2::new(0.0, 2.0));
    assert_eq!(r, Vec2::new(0.0, 1.0));
}

#[test]
fn scene_reference_needs_a_scene_and_positions() {
    assert!(matches!(
        References::new(ReferenceMode::Scene, None, true, 100.0, 0.25),
        Err(replay::ReplayError::NoScene)
    ));
    let rs = ReplayScene {
        scene: Scene::paper_default(),
        task: None,
        servo: None,
    };
    let refs = References::new(ReferenceMode::Scene, Some(&rs), false, 100.0, 0.25).unwrap();
    assert_eq!(refs.mode(), ReferenceMode::Heading);
    assert!(References::new(ReferenceMode::Heading, None, true, 100.0, 0.0).is_err());
}

#[test]
fn timeline_counts_match_a_hand_worked_sequence() {
    // 10 Hz, two classes. Samples (decision, label):
    let seq: [(Option<usize>, Option<u8>); 8] = [
        (None, Some(0)),    // undecided, label 0
        (Some(0), Some(0)), // correct
        (Some(0), Some(1)), // onset of 1 at t=2, wrong
        (Some(1), Some(1)), // recognised at t=3: latency 0.1 s; switch 0->1
        (Some(0), Some(1)), // switch 1->0, wrong
        (None, Some(0)),    // onset of 0 at t=5, undecided
        (Some(0), Some(0)), // recognised at t=6: latency 0.1 s
        (Some(0), None),    // unlabelled
    ];
    let mut t = Timeline::new(2, 10.0, true);
    for (k, (d, l)) in seq.iter().enumerate() {
        t.push(k as i64 * 100_000_000, *d, *l);
    }
    let s = t.summary();
    assert_eq!(s.time_per_class_s, vec![0.5, 0.1]); // 5 and 1 samples of 0.1 s
    assert!((s.undecided_s - 0.2).abs() < 1e-15);
    assert_eq!(s.switches, 2);
    let l = s.labels.unwrap();
    assert_eq!(l.labelled, 7);
    assert_eq!(l.decided, 5);
    assert_eq!(l.confusion, vec![vec![2, 0], vec![2, 1]]);
    assert_eq!(l.undecided, vec![2, 0]);
    assert_eq!(l.accuracy, Some(3.0 / 5.0));
    assert_eq!(l.latency.onsets, 2);
    assert_eq!(l.latency.recognised, 2);
    assert!((l.latency.mean_s.unwrap() - 0.1).abs() < 1e-12);
    assert!((l.latency.max_s.unwrap() - 0.1).abs() < 1e-12);
    // A gap forgets the previous label: no onset across it.
    let mut t = Timeline::new(2, 10.0, true);
    t.push(0, Some(0), Some(0));
    t.segment_start();
    t.push(1, Some(1), Some(1));
    assert_eq!(t.summary().labels.unwrap().latency.onsets, 0);
    // Without labels there are no scores.
    let mut t = Timeline::new(2, 10.0, false);
    t.push(0, Some(1), None);
    assert!(t.summary().labels.is_none());
}

#[test]
fn recorded_scene_converts_back_to_the_scene() {
    let scene = Scene::paper_default();
    let back = to_log::scene_from_trial_scene(&to_log::trial_scene(&scene), 0.5).unwrap();
    assert_eq!(back.nominal_path(), scene.nominal_path());
    assert_eq!(back.obstacles, scene.obstacles);
    assert_eq!(back.targets, scene.targets);
    assert_eq!(back.home_radius, scene.targets[0].radius);
    assert!(to_log::scene_from_trial_scene(&record::TrialScene::default(), 0.5).is_err());
}

/// The built-in model file is the deployed system of the default
/// experiment for seed 0, what `intent train --sim` with its defaults
/// produces (the CLI's defaults are `DeploySettings::default()`, checked by
/// a unit test in src/bin/intent/commands/train.rs; the demo's model.json
/// equals it, tests/cli.rs).
#[test]
fn builtin_model_regenerates_identically() {
    let env = ExperimentConfig::default().pool_env();
    let model = train_deployed(&DeploySettings::default(), &env, &|_| {})
        .unwrap()
        .model;
    let text = model.to_json();
    assert!(
        text == BUILTIN_MODEL_JSON,
        "crates/intent-system/data/builtin_model.json is stale: regenerate it with `{}`",
        builtin::BUILTIN_MODEL_COMMAND
    );
    assert_eq!(builtin::builtin_model().unwrap(), model);
}

#[test]
fn cap_per_class_spreads_evenly() {
    let w = |label, start| intent::sim::windows::LabelledWindow {
        start,
        label,
        majority: 1.0,
        straddles: false,
        parallel: vec![],
        orthogonal: vec![],
        goal_progress: None,
    };
    let all: Vec<_> = (0..10).map(|i| w(0, i)).chain([w(1, 100)]).collect();
    let kept = builtin::cap_per_class(all.clone(), Some(4));
    let starts: Vec<usize> = kept.iter().map(|w| w.start).collect();
    assert_eq!(starts, vec![0, 2, 5, 7, 100]); // floor(j·10/4) = 0, 2, 5, 7
    assert_eq!(builtin::cap_per_class(all.clone(), None).len(), 11);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(128))]

    /// `cap_per_class` keeps, class by class, the windows at indices
    /// floor(j·n/cap) of each class's n (all when n ≤ cap), and drops a
    /// label that is not a class; `CapPerClass` fed the same windows after
    /// their counts keeps the same.
    #[test]
    fn cap_per_class_keeps_floor_j_n_over_cap(
        labels in proptest::collection::vec(0..=NUM_CLASSES, 0..400),
        cap in 0usize..60,
    ) {
        let all: Vec<_> = labels
            .iter()
            .enumerate()
            .map(|(start, &label)| intent::sim::windows::LabelledWindow {
                start,
                label,
                majority: 1.0,
                straddles: false,
                parallel: vec![],
                orthogonal: vec![],
                goal_progress: None,
            })
            .collect();
        let mut expected = Vec::new();
        for c in 0..NUM_CLASSES {
            let of_c: Vec<usize> = (0..labels.len()).filter(|&i| labels[i] == c).collect();
            let n = of_c.len();
            match n <= cap {
                true => expected.extend(&of_c),
                false => expected.extend((0..cap).map(|j| of_c[j * n / cap])),
            }
        }
        let starts = |w: Vec<intent::sim::windows::LabelledWindow>| -> Vec<usize> {
            w.iter().map(|w| w.start).collect()
        };
        proptest::prop_assert_eq!(starts(builtin::cap_per_class(all.clone(), Some(cap))), expected.clone());
        let mut counts = [0; NUM_CLASSES];
        for &l in labels.iter().filter(|&&l| l < NUM_CLASSES) {
            counts[l] += 1;
        }
        let mut capped = builtin::CapPerClass::new(counts, cap);
        all.into_iter().for_each(|w| {
            let _ = capped.offer(w);
        });
        proptest::prop_assert_eq!(starts(capped.into_windows()), expected);
    }
}

#[path = "pose_fixture.rs"]
#[allow(dead_code)]
pub(super) mod pose_fixture;

/// Runs the `intent` binary with `args` under `/usr/bin/time -v`; its exit
/// code, its stderr and its peak resident memory in bytes.
fn peak_rss_of_intent(args: &[&str]) -> (Option<i32>, String, u64) {
    let o = std::process::Command::new("/usr/bin/time")
        .arg("-v")
        .arg(env!("CARGO_BIN_EXE_intent"))
        .args(args)
        .output()
        .expect("/usr/bin/time (GNU time) runs the intent binary");
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    let kb: u64 = stderr
        .lines()
        .find_map(|l| l.trim().strip_prefix("Maximum resident set size (kbytes):"))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or_else(|| panic!("no peak memory in the output of time -v: {stderr}"));
    (o.status.code(), stderr, kb * 1024)
}

/// `intent replay` (with an annotated copy) and `intent eval` of ROS 2
/// PoseStamped bags at 1 kHz of 5 min, 20 min, 1 h and 10 h (the lengths
/// in minutes from `INTENT_RSS_MINUTES`, comma-separated): the peak
/// resident memory of each run stays below 100 MB, whatever the length.
/// Slow (the 10 h bag is 36 M messages, about 2 GB, and its annotated copy
/// as much again) and disk-hungry, so not in the default suite:
/// `cargo test --release --test tests -- --ignored long_bags --nocapture`.
#[test]
#[ignore]
fn long_bags_are_replayed_and_evaluated_in_bounded_memory() {
    /// The bound on the peak resident memory, bytes.
    const PEAK_LIMIT: u64 = 100 * 1024 * 1024;
    let minutes: Vec<u64> = std::env::var("INTENT_RSS_MINUTES")
        .unwrap_or_else(|_| "5,20,60,600".into())
        .split(',')
        .map(|m| m.trim().parse().expect("minutes"))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |p: &std::path::Path| p.to_str().unwrap().to_string();
    for m in minutes {
        let (bag, out, json) = (d.join("bag.mcap"), d.join("out.mcap"), d.join("s.json"));
        let labels = d.join("labels.csv");
        let started = std::time::Instant::now();
        pose_fixture::write_pose_bag(&bag, m * 60_000, 0.0);
        std::fs::write(&labels, format!("0,{},following\n", m * 60 + 1)).unwrap();
        let written = started.elapsed().as_secs_f64();
        let started = std::time::Instant::now();
        let (code, stderr, replay_peak) =
            peak_rss_of_intent(&["replay", &p(&bag), "--out", &p(&out), "--json", &p(&json)]);
        let replay_s = started.elapsed().as_secs_f64();
        assert!(matches!(code, Some(0 | 3)), "{stderr}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        let samples = summary["samples"].as_u64().unwrap();
        assert!(samples.abs_diff(m * 6000) <= 1, "{summary}");
        let out_len = std::fs::metadata(&out).unwrap().len();
        std::fs::remove_file(&out).unwrap();
        let started = std::time::Instant::now();
        let (code, stderr, eval_peak) = peak_rss_of_intent(&[
            "eval",
            &p(&bag),
            "--labels",
            &p(&labels),
            "--json",
            &p(&json),
        ]);
        let eval_s = started.elapsed().as_secs_f64();
        assert!(matches!(code, Some(0 | 3)), "{stderr}");
        println!(
            "{m} min at 1 kHz ({} MB bag, written in {written:.1} s): replay --out ({} MB) {replay_s:.1} s, peak RSS {:.1} MB; eval {eval_s:.1} s, peak RSS {:.1} MB",
            std::fs::metadata(&bag).unwrap().len() / 1_000_000,
            out_len / 1_000_000,
            replay_peak as f64 / 1048576.0,
            eval_peak as f64 / 1048576.0
        );
        std::fs::remove_file(&bag).unwrap();
        assert!(
            replay_peak < PEAK_LIMIT,
            "replay of {m} min: peak {replay_peak} bytes"
        );
        assert!(
            eval_peak < PEAK_LIMIT,
            "eval of {m} min: peak {eval_peak} bytes"
        );
    }
}

/// `intent train` on a ROS 2 PoseStamped bag at 1 kHz of 5 min, 20 min,
/// 1 h and 10 h (the lengths in minutes from `INTENT_RSS_MINUTES`), labelled
/// 10 s per class in turn, in the small test scene (so the learned context
/// table is counted too): the peak resident memory stays below 100 MB,
/// whatever the length. Slow and disk-hungry, so not in the default suite:
/// `cargo test --release --test tests -- --ignored long_bags --nocapture`.
#[test]
#[ignore]
fn long_bags_are_trained_on_in_bounded_memory() {
    /// The bound on the peak resident memory, bytes.
    const PEAK_LIMIT: u64 = 100 * 1024 * 1024;
    /// Length of each labelled interval, s.
    const INTERVAL_S: u64 = 10;
    let minutes: Vec<u64> = std::env::var("INTENT_RSS_MINUTES")
        .unwrap_or_else(|_| "5,20,60,600".into())
        .split(',')
        .map(|m| m.trim().parse().expect("minutes"))
        .collect();
    let scene =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/scenes/small.json");
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let p = |p: &std::path::Path| p.to_str().unwrap().to_string();
    for m in minutes {
        let (bag, labels, model) = (d.join("bag.mcap"), d.join("labels.csv"), d.join("m.json"));
        pose_fixture::write_pose_bag(&bag, m * 60_000, 0.0);
        let intervals: String = (0..m * 60 / INTERVAL_S)
            .map(|k| {
                let class = intent::sim::operator::CLASS_NAMES[k as usize % 4];
                format!("{},{},{class}\n", k * INTERVAL_S, (k + 1) * INTERVAL_S)
            })
            .collect();
        std::fs::write(&labels, intervals).unwrap();
        let started = std::time::Instant::now();
        let (code, stderr, peak) = peak_rss_of_intent(&[
            "train",
            &p(&bag),
            "--labels",
            &p(&labels),
            "--scene",
            &p(&scene),
            "--out",
            &p(&model),
        ]);
        let train_s = started.elapsed().as_secs_f64();
        assert_eq!(code, Some(0), "{stderr}");
        let trained = intent::sim::model::IntentModel::load(&model).unwrap();
        assert!(trained.context.learned.is_some());
        println!(
            "{m} min at 1 kHz ({} MB bag): train {train_s:.1} s, peak RSS {:.1} MB",
            std::fs::metadata(&bag).unwrap().len() / 1_000_000,
            peak as f64 / 1048576.0
        );
        std::fs::remove_file(&bag).unwrap();
        assert!(peak < PEAK_LIMIT, "train on {m} min: peak {peak} bytes");
    }
}

/// The built-in model with `rule` as its unknown rule (`None`: without one,
/// whatever the built-in file holds).
fn builtin_with_rule(
    rule: Option<intent::core::recognizer::UnknownRule>,
) -> intent::sim::model::IntentModel {
    let mut model = builtin::builtin_model().unwrap();
    model.recognizer.unknown = rule;
    model
}

/// A posterior-margin rule whose threshold is high enough that some
/// windows of a paper trial are unknown and low enough that most are not
/// (measured on subject 2, seed 11: a few per cent of the samples).
const MARGIN_RULE: intent::core::recognizer::UnknownRule = intent::core::recognizer::UnknownRule {
    statistic: intent::core::recognizer::UnknownStatistic::PosteriorMargin,
    threshold: 0.9,
};

/// Per replayed sample: decision, whether it is unknown, the statistic,
/// posteriors, label.
type UnknownStep = (Option<usize>, bool, f64, Vec<f64>, Option<u8>);

/// A recorded assisted trial replayed with `model` and the log's scene.
fn replay_with(
    model: &intent::sim::model::IntentModel,
) -> (replay::ReplayReport, Vec<UnknownStep>) {
    let (live, recognition) = live_trial(1, 11);
    let scene = Scene::paper_default();
    let log = to_log::trial_log(&scene, &live.trace, Some(&recognition), 10).unwrap();
    let task = to_log::task_samples(&live.trace);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trial.mcap");
    record::write_trial_file_with_task(&path, &log, &task).unwrap();
    let stream = log::read_stream(&path, &StreamOptions::default()).unwrap();
    let (rs, _) = replay::scene_for_log(&path, &stream.report, None)
        .unwrap()
        .unwrap();
    let system = intent::sim::system::System::from_model(model, Some(&rs.scene)).unwrap();
    let options = ReplayOptions {
        reference: ReferenceMode::Scene,
        ..ReplayOptions::default()
    };
    let mut steps = Vec::new();
    let report = model
        .with_views(|rm| {
            replay::replay(&stream, rm, &system, Some(&rs), &options, |s| {
                assert_eq!(s.unknown_rule, model.recognizer.unknown);
                steps.push((
                    s.decision,
                    s.is_unknown(),
                    s.unknown_statistic,
                    s.posteriors.to_vec(),
                    s.label,
                ));
                Ok(())
            })
        })
        .unwrap()
        .unwrap();
    (report, steps)
}

/// With a rule, `unknown` decisions are counted apart from the classes and
/// from "undecided", score as wrong against a known label, and every
/// sample carries the rule's statistic (the posterior margin, recomputed
/// here from the sample's posteriors); without one nothing is unknown.
#[test]
fn an_unknown_rule_is_counted_apart_and_its_statistic_reported() {
    use intent::core::recognizer::{UnknownRule, UnknownStatistic};
    const DT_S: f64 = 0.01;
    // Sums of up to ~2000 steps of 0.01 s.
    const TIME_TOL_S: f64 = 1e-9;

    let (plain, plain_steps) = replay_with(&builtin_with_rule(None));
    assert!(plain_steps
        .iter()
        .all(|(d, u, stat, _, _)| !u && stat.is_nan() && d.is_none_or(|d| d < 4)));
    assert_eq!(plain.timeline.unknown_s, 0.0);
    let plain_labels = plain.timeline.labels.as_ref().unwrap();
    assert_eq!(plain_labels.unknown, vec![0; 4]);

    let (report, steps) = replay_with(&builtin_with_rule(Some(MARGIN_RULE)));
    let n = steps.len();
    let unknown = steps.iter().filter(|s| s.1).count();
    assert!(unknown > 0 && unknown < n / 2, "{unknown} of {n} unknown");
    for (i, (d, u, stat, posts, _)) in steps.iter().enumerate() {
        assert_eq!(*u, *d == Some(4), "sample {i}");
        if posts.iter().all(|&p| p == 0.0) {
            assert!(stat.is_nan(), "statistic before the first scoring at {i}");
        } else {
            let want =
                UnknownRule::statistic_of(UnknownStatistic::PosteriorMargin, &[], posts, 0, 1.0);
            assert_eq!(stat.to_bits(), want.to_bits(), "statistic at {i}");
        }
    }
    // An unknown decision follows a window below the threshold (through
    // the hysteresis), so some sample before it scored below.
    let first = steps.iter().position(|s| s.1).unwrap();
    assert!(steps[..=first].iter().any(|s| s.2 < MARGIN_RULE.threshold));

    let t = &report.timeline;
    assert!((t.unknown_s - unknown as f64 * DT_S).abs() < TIME_TOL_S);
    let undecided = steps.iter().filter(|s| s.0.is_none()).count();
    assert!((t.undecided_s - undecided as f64 * DT_S).abs() < TIME_TOL_S);
    let total = t.time_per_class_s.iter().sum::<f64>() + t.undecided_s + t.unknown_s;
    assert!((total - n as f64 * DT_S).abs() < TIME_TOL_S);

    let l = t.labels.as_ref().unwrap();
    let labelled_unknown = steps
        .iter()
        .filter(|s| s.1 && s.4.is_some_and(|l| l < 4))
        .count() as u64;
    assert_eq!(l.unknown.iter().sum::<u64>(), labelled_unknown);
    let in_matrix: u64 = l.confusion.iter().flatten().sum();
    assert_eq!(l.decided, in_matrix + labelled_unknown);
    let correct: u64 = (0..4).map(|c| l.confusion[c][c]).sum();
    let want = correct as f64 / l.decided as f64;
    assert_eq!(l.accuracy, Some(want));
    let correct_by_hand = steps
        .iter()
        .filter(|s| s.4.is_some() && s.0 == s.4.map(usize::from))
        .count() as u64;
    assert_eq!(correct, correct_by_hand);
}

#[test]
fn timeline_counts_unknown_apart_from_classes_and_undecided() {
    // 10 Hz, two classes, so decision 2 is unknown. Samples (decision, label):
    let seq: [(Option<usize>, Option<u8>); 7] = [
        (None, Some(0)),    // undecided
        (Some(0), Some(0)), // correct
        (Some(2), Some(0)), // unknown on a known label: wrong; switch 0 -> unknown
        (Some(2), Some(1)), // onset of 1, unknown: wrong
        (None, Some(1)),    // undecided
        (Some(1), Some(1)), // recognised 0.2 s after the onset; switch unknown -> 1
        (Some(2), None),    // unknown, unlabelled; switch 1 -> unknown
    ];
    let mut t = Timeline::new(2, 10.0, true);
    for (k, (d, l)) in seq.iter().enumerate() {
        t.push(k as i64 * 100_000_000, *d, *l);
    }
    let s = t.summary();
    assert_eq!(s.time_per_class_s, vec![0.1, 0.1]);
    assert!((s.undecided_s - 0.2).abs() < 1e-15);
    assert!((s.unknown_s - 0.3).abs() < 1e-15);
    assert_eq!(s.switches, 3);
    let l = s.labels.unwrap();
    assert_eq!(l.labelled, 6);
    assert_eq!(l.decided, 4);
    assert_eq!(l.confusion, vec![vec![1, 0], vec![0, 1]]);
    assert_eq!(l.unknown, vec![1, 1]);
    assert_eq!(l.undecided, vec![1, 1]);
    assert_eq!(l.accuracy, Some(2.0 / 4.0));
    assert_eq!(l.latency.onsets, 1);
    assert!((l.latency.mean_s.unwrap() - 0.2).abs() < 1e-12);
}

/// The recogniser message: without a rule no unknown fields; with one it
/// names decision 4 `unknown` and carries the statistic (null while
/// undefined) and the threshold; the one schema describes both.
#[test]
fn recogniser_message_carries_the_unknown_decision_statistic_and_threshold() {
    let post = [0.1, 0.2, 0.3, 0.4];
    let ll = [-1.0, f64::NEG_INFINITY, -3.0, -4.0];
    let parse = |b: Vec<u8>| -> serde_json::Value { serde_json::from_slice(&b).unwrap() };
    for d in [None, Some(0), Some(3)] {
        let m = parse(record::recogniser_message(0.5, d, &post, &ll, None));
        assert!(m.get("unknown_statistic").is_none() && m.get("unknown_threshold").is_none());
    }
    let m = parse(record::recogniser_message(
        0.5,
        Some(4),
        &post,
        &ll,
        Some((MARGIN_RULE, 0.25)),
    ));
    assert_eq!(m["decision"], 4);
    assert_eq!(m["decision_name"], replay::UNKNOWN_NAME);
    assert_eq!(m["unknown_statistic"], 0.25);
    assert_eq!(m["unknown_threshold"], MARGIN_RULE.threshold);
    assert_eq!(m["log_likelihood"][1], serde_json::Value::Null);
    let m = parse(record::recogniser_message(
        0.0,
        None,
        &[0.0; 4],
        &[0.0; 4],
        Some((MARGIN_RULE, f64::NAN)),
    ));
    assert_eq!(m["unknown_statistic"], serde_json::Value::Null);
    assert_eq!(m["decision_name"], serde_json::Value::Null);
    let m = parse(record::recogniser_message(
        0.0,
        Some(1),
        &post,
        &ll,
        Some((MARGIN_RULE, 0.95)),
    ));
    assert_eq!(m["decision_name"], "aligning");
    let schema: serde_json::Value = serde_json::from_str(replay::REPLAY_RECOGNISER.schema).unwrap();
    assert_eq!(schema["properties"]["decision"]["maximum"], 4);
    assert!(schema["properties"]["unknown_threshold"].is_object());
    assert!(schema["properties"]["unknown_statistic"].is_object());
}

/// The timeline figure names every series it draws (SVG text), draws the
/// lower panel only with a rule, and refuses an unknown file type.
#[test]
fn timeline_figure_draws_posterior_bands_decisions_and_the_threshold() {
    use intent::sim::plots::{save_to, TimelineFigure, UnknownTrace};
    let n = 300;
    let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
    let posteriors: Vec<[f64; 4]> = (0..n)
        .map(|i| match i {
            0..=49 => [0.0; 4],
            50..=199 => [0.7, 0.2, 0.05, 0.05],
            _ => [0.4, 0.35, 0.15, 0.1],
        })
        .collect();
    let decisions: Vec<Option<usize>> = (0..n)
        .map(|i| match i {
            0..=49 => None,
            50..=219 => Some(0),
            _ => Some(4),
        })
        .collect();
    let margin: Vec<f64> = posteriors
        .iter()
        .map(|p| if p[0] == 0.0 { f64::NAN } else { p[0] - p[1] })
        .collect();
    let figure = TimelineFigure {
        title: "test timeline".into(),
        t,
        posteriors,
        decisions,
        labels: Some(vec![Some(0); n]),
        unknown: Some(UnknownTrace {
            statistic_name: "posterior margin".into(),
            unit: "share 0 to 1".into(),
            values: margin,
            threshold: 0.3,
        }),
    };
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("timeline.svg");
    save_to(&figure, &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    for want in [
        "test timeline",
        "posterior following",
        "posterior aligning",
        "posterior avoiding",
        "posterior stopping",
        "decision unknown",
        "unknown statistic: posterior margin",
        "threshold 0.3000",
        "ground-truth label",
    ] {
        assert!(text.contains(want), "the SVG lacks {want:?}");
    }
    let png = dir.path().join("timeline.PNG");
    save_to(&figure, &png).unwrap();
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    let plain = TimelineFigure {
        unknown: None,
        labels: None,
        ..figure.clone()
    };
    save_to(&plain, &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("posterior following") && text.contains("no unknown rule"));
    assert!(!text.contains("threshold"));
    let err = save_to(&figure, &dir.path().join("timeline.pdf")).unwrap_err();
    assert!(err.to_string().contains(".svg or .png"), "{err}");
}

/// The velocity figure draws an `unknown` decision in the unknown grey and
/// names it in the legend (only when one occurs).
#[test]
fn velocity_figure_draws_unknown_decisions() {
    use intent::sim::plots::{decision_color, save_to, VelocityFigure, DECISION_COLORS};
    let n = 200;
    let figure = VelocityFigure {
        title: "velocity figure".into(),
        t: (0..n).map(|i| i as f64 * 0.01).collect(),
        parallel: (0..n).map(|i| (i as f64 * 0.05).sin() * 0.1).collect(),
        orthogonal: vec![0.01; n],
        labels: vec![0; n],
        decisions: Some((0..n).map(|i| Some(if i < 100 { 0 } else { 4 })).collect()),
    };
    let dir = tempfile::tempdir().unwrap();
    let svg = dir.path().join("velocity.svg");
    save_to(&figure, &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    let grey = DECISION_COLORS[4];
    let hex = format!("#{:02X}{:02X}{:02X}", grey.0, grey.1, grey.2);
    assert!(text.contains("unknown"), "no unknown in the legend");
    assert!(text.to_uppercase().contains(&hex), "no {hex} strip");
    assert_eq!(decision_color(9), grey);
    let known = VelocityFigure {
        decisions: Some(vec![Some(1); n]),
        ..figure
    };
    save_to(&known, &svg).unwrap();
    assert!(!std::fs::read_to_string(&svg).unwrap().contains("unknown"));
}
