//! Users' own recordings (`intent::recordings`): scoring simulated logs
//! with their true labels gives the experiment's own online accuracy and
//! latency; CSV recordings read back what was written; the labeller's
//! agreement with the operator's labels; scene paths; interval files.

use std::path::{Path, PathBuf};

use intent::labels::{LabelRules, LabelSource};
use intent::log::csv::{CsvOptions, LengthUnit, TimeUnit};
use intent::log::{self, RecordingOptions};
use intent::recordings::cv::evaluate_model;
use intent::recordings::{Input, WalkOptions};
use intent::sim::builtin;
use intent::sim::experiment::online_eval;
use intent::sim::operator::{Subject, CLASS_NAMES, NUM_CLASSES};
use intent::sim::pool::PoolTrial;
use intent::sim::record;
use intent::sim::scene::Scene;
use intent::sim::to_log;
use intent::sim::trial::{run_trial, NoAssistance, TrialConfig, TrialResult};

/// Tuning seeds only (0–19): the trials these tests simulate.
const SEEDS: [u64; 4] = [3, 4, 5, 6];

/// Unassisted trials of the paper's scene, one per subject.
fn trials() -> Vec<(usize, TrialResult)> {
    trials_of(&SEEDS)
}

/// An unassisted trial of the paper's scene per seed, the subjects in turn.
fn trials_of(seeds: &[u64]) -> Vec<(usize, TrialResult)> {
    let scene = Scene::paper_default();
    let subjects = Subject::paper_subjects();
    seeds
        .iter()
        .enumerate()
        .map(|(i, &seed)| {
            let s = i % subjects.len();
            let r = run_trial(
                &scene,
                &subjects[s],
                &mut NoAssistance,
                &TrialConfig::default(),
                seed,
            )
            .unwrap();
            (s, r)
        })
        .collect()
}

/// Each trial as the MCAP log `intent sim` writes (labels and task channel).
fn write_logs(dir: &Path, trials: &[(usize, TrialResult)]) -> Vec<PathBuf> {
    let scene = Scene::paper_default();
    trials
        .iter()
        .enumerate()
        .map(|(i, (_, r))| {
            let log = to_log::trial_log(&scene, &r.trace, None, 10).unwrap();
            let task = to_log::task_samples(&r.trace);
            let path = dir.join(format!("subject{i}-trial.mcap"));
            record::write_trial_file_with_task(&path, &log, &task).unwrap();
            path
        })
        .collect()
}

#[test]
fn eval_of_simulated_logs_with_true_labels_is_the_experiments_online_evaluation() {
    let model = builtin::builtin_model().unwrap();
    let trials = trials();
    let dir = tempfile::tempdir().unwrap();
    let paths = write_logs(dir.path(), &trials);
    let pool: Vec<PoolTrial> = trials.iter().map(|(s, r)| PoolTrial::of(*s, r)).collect();
    let dt = 1.0 / model.recognizer.sample_rate_hz;
    let (online, latency) =
        online_eval(&model, &Scene::paper_default(), &pool, 4, dt, 0, &|_| {}).unwrap();

    let inputs: Vec<Input> = paths
        .iter()
        .map(|p| Input {
            path: p.clone(),
            labels: LabelSource::Log,
            scene: None,
        })
        .collect();
    let eval = evaluate_model(
        &model,
        &inputs,
        &[],
        &WalkOptions::default(),
        0,
        &mut |_, _, _| {},
    )
    .unwrap();
    let p = &eval.pooled;
    let confusion: Vec<Vec<usize>> = p
        .confusion
        .iter()
        .map(|r| r.iter().map(|&c| c as usize).collect())
        .collect();
    assert_eq!(confusion, online.confusion);
    assert_eq!(p.accuracy.value, Some(online.accuracy));
    assert_eq!(p.latency, latency);
    // The same bootstrap over the same units with the same seed.
    assert_eq!(p.accuracy.ci95, Some(online.accuracy_ci95));
}

/// The labeller against the operator's own labels on simulated logs:
/// agreement per class (a measurement of the labeller, printed; the test
/// asserts only that it labels every class and agrees far above chance).
#[test]
fn scene_labeller_agreement_with_the_operators_labels() {
    let trials = trials();
    let dir = tempfile::tempdir().unwrap();
    let paths = write_logs(dir.path(), &trials);
    let mut agree = [[0u64; NUM_CLASSES]; NUM_CLASSES];
    for path in &paths {
        let input = Input {
            path: path.clone(),
            labels: LabelSource::Scene(LabelRules::default()),
            scene: Some(Scene::paper_default()),
        };
        let stream = log::read_stream(path, &Default::default()).unwrap();
        let truth: Vec<Option<u8>> = stream
            .segments
            .iter()
            .flat_map(|s| s.labels.clone().unwrap_or_default())
            .collect();
        let mut k = 0;
        intent::recordings::walk(
            &input,
            &WalkOptions::default(),
            |_| Ok(()),
            |l| {
                if let (Some(t), Some(r)) = (truth.get(k).copied().flatten(), l.label) {
                    agree[usize::from(t)][usize::from(r)] += 1;
                }
                k += 1;
                Ok(())
            },
        )
        .unwrap();
        assert_eq!(k, truth.len());
    }
    let total: u64 = agree.iter().flatten().sum();
    let diag: u64 = (0..NUM_CLASSES).map(|c| agree[c][c]).sum();
    for (c, name) in CLASS_NAMES.iter().enumerate() {
        let row: u64 = agree[c].iter().sum();
        println!(
            "labeller vs operator, {name}: {:.1} % of {row} samples",
            100.0 * agree[c][c] as f64 / row.max(1) as f64
        );
        assert!(row > 0 && agree[c][c] > 0, "{name}: {:?}", agree[c]);
    }
    println!(
        "labeller vs operator, all: {:.1} % of {total}",
        100.0 * diag as f64 / total as f64
    );
    assert!(diag as f64 > 0.5 * total as f64, "{agree:?}");
}

/// A simulated trial exported as CSV (t, x, y) with an interval file of
/// its labels reads back at the same positions, and scores.
#[test]
fn a_trial_exported_as_csv_with_intervals_reads_back_and_scores() {
    let trials = trials();
    let (_, r) = &trials[0];
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("trial.csv");
    let mut text = String::from("t,x,y\n");
    let t0 = r.trace.samples[0].t;
    for s in &r.trace.samples {
        text.push_str(&format!("{},{},{}\n", s.t - t0, s.position.x, s.position.y));
    }
    std::fs::write(&csv, text).unwrap();
    let labels: Vec<Option<u8>> = r
        .trace
        .samples
        .iter()
        .map(|s| Some(s.label as u8))
        .collect();
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    let intervals = dir.path().join("trial.labels.csv");
    std::fs::write(
        &intervals,
        intent::labels::intervals::runs_as_intervals(&labels, 100.0, &classes),
    )
    .unwrap();

    let stream = log::read_csv_stream(&csv, &RecordingOptions::default()).unwrap();
    assert_eq!(stream.samples(), r.trace.samples.len());
    let p = stream.segments[0].position.as_ref().unwrap();
    for (got, s) in p.iter().zip(&r.trace.samples) {
        // The times went through decimal text: the grid lands within a
        // nanosecond of each row, so positions agree to rounding.
        assert!((got[0] - s.position.x).abs() < 1e-9 && (got[1] - s.position.y).abs() < 1e-9);
    }
    let input = Input {
        path: csv,
        labels: LabelSource::Intervals(
            intent::labels::Intervals::load(&intervals, &classes).unwrap(),
        ),
        scene: Some(Scene::paper_default()),
    };
    let model = builtin::builtin_model().unwrap();
    let eval = evaluate_model(
        &model,
        &[input],
        &[],
        &WalkOptions::default(),
        0,
        &mut |_, _, _| {},
    )
    .unwrap();
    assert_eq!(eval.pooled.labelled as usize, labels.len());
    assert!(eval.pooled.accuracy.value.unwrap() > 0.5);
}

#[test]
fn streaming_resampler_equals_the_batch_resampling() {
    use intent::log::resample::{self, Differentiator, StreamResampler};
    // Irregular stamps with a gap: 8 ms ± 3 ms, a 0.3 s hole at row 60.
    let mut t = 0i64;
    let mut times = Vec::new();
    for i in 0..150 {
        t += 8_000_000 + ((i * 7919) % 7 - 3) * 1_000_000;
        if i == 60 {
            t += 300_000_000;
        }
        times.push(t);
    }
    let values: Vec<[f64; 2]> = times
        .iter()
        .map(|&t| [(t as f64 * 1e-9).sin(), 0.1 * t as f64 * 1e-9])
        .collect();
    let mut streamed = Vec::new();
    let mut rs = StreamResampler::<2>::new(100.0, 100_000_000);
    let mut diff = Differentiator::<2>::new(0.01);
    let mut out =
        |p: resample::GridPoint<2>, v: [f64; 2]| streamed.push((p.segment, p.t_ns, p.value, v));
    for (&t, &v) in times.iter().zip(&values) {
        rs.push(t, v, &mut |g| diff.push(g, &mut out));
    }
    rs.finish(&mut |g| diff.push(g, &mut out));
    diff.finish(&mut out);
    let mut batch = Vec::new();
    for (si, r) in resample::split_at_gaps(&times, 100_000_000)
        .into_iter()
        .enumerate()
    {
        let grid = resample::grid(times[r.start], times[r.end - 1], 100.0);
        let p = resample::interpolate(&times[r.clone()], &values[r.clone()], &grid);
        let v = resample::central_difference(&p, 0.01);
        for i in 0..v.len() {
            batch.push((si, grid[i], p[i], v[i]));
        }
    }
    assert_eq!(streamed, batch);
}

#[test]
fn csv_units_columns_and_3d_planes() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.csv");
    // No header, ms, mm, columns in another order, a z column; the hand
    // moves in the y–z plane.
    let mut text = String::new();
    for i in 0..200 {
        let t = i as f64 * 10.0;
        text.push_str(&format!("{},{},{},7\n", 0.5 * i as f64, 3.0, t));
    }
    std::fs::write(&path, text).unwrap();
    let o = RecordingOptions {
        csv: CsvOptions {
            header: false,
            columns: Some([
                log::csv::Column::Index(2),
                log::csv::Column::Index(3),
                log::csv::Column::Index(0),
            ]),
            z: Some(log::csv::Column::Index(1)),
            time: TimeUnit::Ms,
            length: LengthUnit::Mm,
            ..CsvOptions::default()
        },
        plane: log::plane::Plane::Yz,
        ..RecordingOptions::default()
    };
    let s = log::read_csv_stream(&path, &o).unwrap();
    // 0.5 mm per 10 ms along y = 0.05 m/s; z constant.
    let v = s.segments[0].velocity[100];
    assert!((v[0] - 0.05).abs() < 1e-12 && v[1].abs() < 1e-12, "{v:?}");
    let fit = log::read_csv_stream(
        &path,
        &RecordingOptions {
            plane: log::plane::Plane::Fit,
            ..o.clone()
        },
    );
    // On a line the least-squares plane is not defined: an error, not a guess.
    assert!(fit.is_err());
}

#[test]
fn scene_paths_validate_and_give_the_tangent_reference() {
    use intent::core::Vec2;
    let text = r#"{"units": "mm", "origin": [0, 0], "home_radius": 8, "home_dwell": 0.5,
        "end_effector_radius": 5, "targets": [{"center": [100, 0], "radius": 8, "dwell": 0}],
        "paths": [{"name": "arc", "points": [[0, 0], [50, 30], [100, 0]]}]}"#;
    let scene = Scene::from_json_str(text).unwrap();
    assert_eq!(scene.paths[0].name, "arc");
    assert_eq!(scene.targets[0].dwell, 0.0);
    let t = scene.path_reference(Vec2::new(0.02, 0.013)).unwrap();
    let expect = Vec2::new(50.0, 30.0) * (1.0 / (50f64.hypot(30.0)));
    assert!((t.x - expect.x).abs() < 1e-12 && (t.y - expect.y).abs() < 1e-12);
    assert!(scene.path_reference(Vec2::new(0.05, -0.05)).is_none());
    let round = Scene::from_json_str(&scene.to_json_string(intent::sim::scene::Units::Millimetres))
        .unwrap();
    assert_eq!(round.paths.len(), 1);
    for (bad, field) in [
        (r#"[{"points": [[0, 0]]}]"#, "paths[0].points"),
        (r#"[{"points": [[0, 0], [0, 0]]}]"#, "paths[0].points[1]"),
    ] {
        let t = text.replace(
            r#"[{"name": "arc", "points": [[0, 0], [50, 30], [100, 0]]}]"#,
            bad,
        );
        let e = Scene::from_json_str(&t).unwrap_err().to_string();
        assert!(e.starts_with(field), "{e}");
    }
}

/// The error of reading `text` as a CSV recording with default options.
fn csv_error(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.csv");
    std::fs::write(&path, text).unwrap();
    let e = log::read_csv_stream(&path, &RecordingOptions::default()).unwrap_err();
    e.to_string()
        .replace(&dir.path().display().to_string(), "DIR")
}

/// Reading `text` fails with a message starting with `prefix`.
fn expect_csv(text: &str, prefix: &str) {
    let e = csv_error(text);
    assert!(e.starts_with(prefix), "{e}");
}

#[test]
fn e_csv_1_missing_column_or_field_names_the_line_and_column() {
    expect_csv(
        "t,x\n0,1\n",
        "DIR/bad.csv:1: no column `y`; the header has: t, x",
    );
    expect_csv(
        "t,x,y\n0,0,0\n0.01,0\n",
        "DIR/bad.csv:3, column `y`: missing field 2",
    );
}

#[test]
fn e_csv_2_time_that_does_not_increase_names_the_line() {
    expect_csv(
        "t,x,y\n0,0,0\n0.01,0,0\n0.01,0,0\n",
        "DIR/bad.csv:4, column `t`: time 0.01 does not increase",
    );
}

#[test]
fn e_csv_3_nan_or_text_names_the_line_and_column() {
    expect_csv(
        "t,x,y\n0,0,0\n0.01,NaN,0\n",
        "DIR/bad.csv:3, column `x`: `NaN` is not finite",
    );
    expect_csv(
        "t,x,y\n0,0,abc\n",
        "DIR/bad.csv:2, column `y`: `abc` is not a number",
    );
}

#[test]
fn e_csv_4_wrong_units_name_the_line_and_column() {
    // Millimetres read as metres: 80 m is beyond any hand's reach.
    expect_csv(
        "t,x,y\n0,0,0\n0.01,80,0\n",
        "DIR/bad.csv:3, column `x`: 80 m is beyond 10 m: wrong units?",
    );
}

#[test]
fn e_csv_5_empty_file_or_header_only() {
    assert!(csv_error("").starts_with("DIR/bad.csv:1: no data row"));
    assert!(csv_error("t,x,y\n").starts_with("DIR/bad.csv:2: no data row"));
    assert!(csv_error("# only a comment\n").contains("no data row"));
}

#[test]
fn e_csv_6_a_line_longer_than_the_limit_names_it() {
    let long = "9".repeat(log::csv::MAX_LINE_BYTES + 10);
    expect_csv(
        &format!("t,x,y\n0,0,0\n0.01,0,{long}\n"),
        "DIR/bad.csv:3: the line is longer than 4096 bytes",
    );
    // No line end at all: refused before the whole file is buffered.
    expect_csv(
        &"1".repeat(3 * log::csv::MAX_LINE_BYTES),
        "DIR/bad.csv:1: the line is longer",
    );
}

#[test]
fn e_csv_7_cli_exits_1_naming_the_line_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csv = d.join("rec.csv");
    std::fs::write(&csv, "t,x,y\n0,0,0\n0.01,0,0\n0.005,0,0\n").unwrap();
    let labels = d.join("labels.csv");
    std::fs::write(&labels, "start_s,end_s,label\n0,1,following\n").unwrap();
    let (json, out) = (d.join("eval.json"), d.join("annotated.mcap"));
    let p = |p: &Path| p.to_str().unwrap().to_string();
    let eval = super::cli::intent(&[
        "eval",
        &p(&csv),
        "--labels",
        &p(&labels),
        "--json",
        &p(&json),
    ]);
    let err = String::from_utf8_lossy(&eval.stderr);
    assert_eq!(eval.status.code(), Some(1), "{err}");
    assert!(
        err.contains("rec.csv:4, column `t`: time 0.005 does not increase"),
        "{err}"
    );
    let replay = super::cli::intent(&["replay", &p(&csv), "--out", &p(&out), "--json", &p(&json)]);
    assert_eq!(replay.status.code(), Some(1));
    let train = super::cli::intent(&[
        "train",
        &p(&csv),
        "--labels",
        &p(&labels),
        "--out",
        &p(&json),
    ]);
    assert_eq!(train.status.code(), Some(1));
    let px = super::cli::intent(&["replay", &p(&csv), "--units", "px"]);
    assert!(String::from_utf8_lossy(&px.stderr).contains("--units px needs --px-size"));
    let left: Vec<_> = std::fs::read_dir(d)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
}

fn interval_error(text: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("l.csv");
    std::fs::write(&path, text).unwrap();
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    let e = intent::labels::Intervals::load(&path, &classes).unwrap_err();
    e.to_string()
        .replace(&dir.path().display().to_string(), "DIR")
}

#[test]
fn e_label_1_overlapping_intervals_name_the_later_line() {
    let e = interval_error("start_s,end_s,label\n0,1,following\n2,3,stopping\n0.5,1.5,aligning\n");
    assert_eq!(e, "DIR/l.csv:4: overlaps the interval of line 2");
}

#[test]
fn e_label_2_unknown_label_names_the_line() {
    let e = interval_error("0,1,following\n1,2,walking\n");
    let expected =
        "DIR/l.csv:2: unknown label `walking`; the model's classes are following, aligning";
    assert!(e.starts_with(expected), "{e}");
}

#[test]
fn e_label_3_bad_times_or_fields_name_the_line() {
    assert_eq!(
        interval_error("0,1,following\n2,1,stopping\n"),
        "DIR/l.csv:2: end 1 s is not after start 2 s"
    );
    assert_eq!(
        interval_error("0,x,following\n"),
        "DIR/l.csv:1: end_s `x` is not a number"
    );
    assert_eq!(
        interval_error("0,1\n"),
        "DIR/l.csv:1: missing field 3 (label)"
    );
    assert_eq!(
        interval_error("0,NaN,stopping\n"),
        "DIR/l.csv:1: times 0, NaN must be finite"
    );
    assert_eq!(
        interval_error("start_s,end_s,label\n"),
        "DIR/l.csv:0: holds no interval"
    );
}

#[test]
fn e_label_4_scene_labels_without_a_scene_or_with_bad_thresholds() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("r.csv");
    std::fs::write(&csv, "t,x,y\n0,0,0\n0.01,0,0\n0.02,0,0\n").unwrap();
    let walk = |labels: LabelSource, scene: Option<Scene>| {
        let input = Input {
            path: csv.clone(),
            labels,
            scene,
        };
        intent::recordings::walk(&input, &WalkOptions::default(), |_| Ok(()), |_| Ok(()))
            .unwrap_err()
            .to_string()
    };
    assert!(walk(LabelSource::Scene(LabelRules::default()), None)
        .contains("--label-from-scene needs a scene"));
    let bad = LabelRules {
        t_rest: -1.0,
        ..LabelRules::default()
    };
    let e = walk(LabelSource::Scene(bad), Some(Scene::paper_default()));
    assert_eq!(e, "label rule t_rest = -1 must be finite and >= 0");
    assert!(walk(LabelSource::Log, None).contains("a CSV recording has no label channel"));
}

#[test]
fn e_eval_1_groups_that_do_not_match_or_too_few_for_cross_validation() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csv = d.join("person1-a.csv");
    std::fs::write(&csv, "t,x,y\n0,0,0\n0.01,0,0\n").unwrap();
    let p = csv.to_str().unwrap();
    let o = super::cli::intent(&["eval", p, "--cv", "--group-by", "subject(\\d+)"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        err.contains("person1-a.csv: --group-by `subject(\\d+)` does not match the path"),
        "{err}"
    );
    let o = super::cli::intent(&[
        "eval",
        p,
        "--cv",
        "--group-by",
        "(person\\d)",
        "--label-from-scene",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("cross-validation needs at least two groups; --group-by found 1 (person1)"),
        "{err}"
    );
    // A CSV recording without any label source: nothing to score.
    let o = super::cli::intent(&["eval", p]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no recording has a labelled sample"), "{err}");
    let o = super::cli::intent(&["eval", "--cv", p]);
    assert_eq!(o.status.code(), Some(2), "--cv requires --group-by");
}

#[path = "recording_fixture.rs"]
mod recording_fixture;

/// Peak resident memory of this process so far, bytes (Linux `VmHWM`).
fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Ten hours at 1 kHz (36 M rows, about 1 GB of CSV) imported, labelled
/// and evaluated in a stream: the peak memory stays below 100 MB. Slow
/// and disk-hungry, so not in the default suite: run it alone with
/// `cargo test --release --test tests -- --ignored ten_hours --nocapture`.
#[test]
#[ignore]
fn ten_hours_at_1khz_are_evaluated_in_bounded_memory() {
    use recording_fixture::{write_labels, write_recording, HOUR_ROWS};
    /// The issue's bound on the peak resident memory, bytes.
    const PEAK_LIMIT: u64 = 100 * 1024 * 1024;
    let dir = tempfile::tempdir().unwrap();
    let (csv, labels) = (
        dir.path().join("10h.csv"),
        dir.path().join("10h.labels.csv"),
    );
    write_recording(&csv, 10 * HOUR_ROWS);
    write_labels(&labels, 10 * HOUR_ROWS / 1000);
    let model = builtin::builtin_model().unwrap();
    let input = Input {
        path: csv.clone(),
        labels: LabelSource::Intervals(
            intent::labels::Intervals::load(&labels, &model.classes).unwrap(),
        ),
        scene: None,
    };
    let start = std::time::Instant::now();
    let e = evaluate_model(
        &model,
        &[input],
        &[],
        &WalkOptions::default(),
        0,
        &mut |_, _, _| {},
    )
    .unwrap();
    let peak = peak_rss_bytes().unwrap();
    println!(
        "10 h at 1 kHz ({} MB of CSV): {} samples at 100 Hz, accuracy {:?}, {:.1} s, peak RSS {:.1} MB",
        std::fs::metadata(&csv).unwrap().len() / 1_000_000,
        e.pooled.samples,
        e.pooled.accuracy.value,
        start.elapsed().as_secs_f64(),
        peak as f64 / 1048576.0
    );
    assert_eq!(e.pooled.samples, HOUR_ROWS);
    assert!(peak < PEAK_LIMIT, "peak {peak} bytes");
}

/// `intent replay` of a CSV recording with interval labels, and of an MCAP
/// log with scene labels: the labels are scored and written into the
/// annotated log as `/intent/replay/label`, beside the decisions.
#[test]
fn replay_writes_the_labels_into_the_annotated_log() {
    let trials = trials();
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (_, r) = &trials[1];
    let csv = d.join("trial.csv");
    let t0 = r.trace.samples[0].t;
    let rows: String = r
        .trace
        .samples
        .iter()
        .map(|s| format!("{},{},{}\n", s.t - t0, s.position.x, s.position.y))
        .collect();
    std::fs::write(&csv, format!("t,x,y\n{rows}")).unwrap();
    let labels: Vec<Option<u8>> = r
        .trace
        .samples
        .iter()
        .map(|s| Some(s.label as u8))
        .collect();
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    let intervals = d.join("labels.csv");
    let text = intent::labels::intervals::runs_as_intervals(&labels, 100.0, &classes);
    std::fs::write(&intervals, text).unwrap();
    let scene = d.join("scene.json");
    let units = intent::sim::scene::Units::Millimetres;
    std::fs::write(&scene, Scene::paper_default().to_json_string(units)).unwrap();
    let mcap = write_logs(d, &trials[1..2]).remove(0);
    let p = |p: &Path| p.to_str().unwrap().to_string();
    for (input, flags) in [
        (
            &csv,
            vec![
                "--labels".to_string(),
                p(&intervals),
                "--scene".into(),
                p(&scene),
            ],
        ),
        (&mcap, vec!["--label-from-scene".to_string()]),
    ] {
        let (out, json) = (d.join("annotated.mcap"), d.join("summary.json"));
        let mut args = vec![
            "replay".to_string(),
            p(input),
            "--out".into(),
            p(&out),
            "--json".into(),
            p(&json),
        ];
        args.extend(flags);
        let o = super::cli::intent(&args.iter().map(String::as_str).collect::<Vec<_>>());
        assert!(
            matches!(o.status.code(), Some(0 | 3)),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert!(summary["accuracy"].as_f64().unwrap() > 0.3, "{summary}");
        let report = log::read_log(&out, &mut log::CountOnly).unwrap();
        let count = |topic: &str| {
            report
                .channels
                .values()
                .find(|c| c.topic == topic)
                .map(|c| c.messages)
        };
        let samples = summary["samples"].as_u64().unwrap();
        assert_eq!(count("/intent/replay/label"), Some(samples), "{input:?}");
        assert_eq!(count("/intent/replay/recogniser"), Some(samples));
        std::fs::remove_file(&out).unwrap();
    }
}

/// ROS 2 poses mapped to another plane: `--plane xz` gives the messages'
/// x and z, sample for sample (stamps on the 10 ms grid); `fit` reports
/// a unit normal and a residual.
#[test]
fn ros2_poses_are_mapped_to_the_chosen_plane() {
    use intent::log::plane::Plane;
    let path = super::log::data_dir().join("synthetic/synthetic_device_ros2_lz4.mcap");
    let read = |plane| {
        let o = log::StreamOptions {
            topic: Some("/device/pose".into()),
            plane,
            ..log::StreamOptions::default()
        };
        log::read_stream(&path, &o).unwrap()
    };
    let (xy, xz) = (read(Plane::Xy), read(Plane::Xz));
    let raw = super::log::decoded(&path, "/device/pose");
    let p = xz.segments[0].position.as_ref().unwrap();
    for (got, r) in p.iter().zip(&raw) {
        assert_eq!(*got, [r.1[0], r.1[2]]);
    }
    assert_eq!(xy.projection.unwrap().plane, Plane::Xy);
    let fit = read(Plane::Fit).projection.unwrap();
    let n = fit.normal;
    assert!(((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-12);
    assert!(fit.rms_residual_m.unwrap().is_finite());
}

/// `--dims 3`: the velocity split against the 3-D heading, so a straight
/// 3-D motion is all along it (v_o = 0) and still scores.
#[test]
fn three_d_recordings_score_against_the_3d_heading() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("r.csv");
    let rows: String = (0..300)
        .map(|i| {
            let t = i as f64 * 0.01;
            format!("{t},{},{},{}\n", 0.02 * t, 0.01 * t, 0.03 * t)
        })
        .collect();
    std::fs::write(&csv, format!("t,x,y,z\n{rows}")).unwrap();
    let intervals = dir.path().join("l.csv");
    std::fs::write(&intervals, "0,3,following\n").unwrap();
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    let input = Input {
        path: csv,
        labels: LabelSource::Intervals(
            intent::labels::Intervals::load(&intervals, &classes).unwrap(),
        ),
        scene: None,
    };
    let o = WalkOptions {
        recording: RecordingOptions {
            dims: log::Dims::Three,
            ..RecordingOptions::default()
        },
        ..WalkOptions::default()
    };
    let speed = (0.02f64.powi(2) + 0.01f64.powi(2) + 0.03f64.powi(2)).sqrt();
    let mut fed = Vec::new();
    intent::recordings::walk(
        &input,
        &o,
        |w| Ok(w.velocity),
        |l| {
            fed.push(l.item);
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(fed.len(), 300);
    for v in &fed[1..] {
        assert!((v.x - speed).abs() < 1e-12 && v.y.abs() < 1e-12, "{v:?}");
    }
    let model = builtin::builtin_model().unwrap();
    let e = evaluate_model(&model, &[input], &[], &o, 0, &mut |_, _, _| {}).unwrap();
    assert_eq!(e.pooled.labelled, 300);
}

/// The CSV reader's own decimal parsing gives `str::parse`'s value bit for
/// bit: plain decimals of every length and sign, with signed zeros, and
/// the forms it leaves to `str::parse` (exponents, many digits).
#[test]
fn csv_numbers_are_read_as_str_parse_reads_them() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(17);
    let mut fields: Vec<String> = [
        "-0.000000",
        "0",
        "-0",
        "+1.5",
        ".5",
        "1.",
        "9007199254740993",
        "123456789.123456789",
        "1e-3",
        "-2.5E2",
        "0.30000000000000004",
        "00000000000000000000001.25",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for _ in 0..20_000 {
        let digits = rng.random_range(1..=20);
        let point = rng.random_range(0..=digits);
        let mut f: String = (0..digits)
            .map(|_| char::from(b'0' + rng.random_range(0..10u8)))
            .collect();
        f.insert(point, '.');
        if rng.random_bool(0.5) {
            f.insert(0, '-');
        }
        // Keep the coordinates below the 10 m bound by scaling in the test.
        fields.push(f);
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("numbers.csv");
    let rows: String = fields
        .iter()
        .enumerate()
        .map(|(i, f)| format!("{i},{f},0\n"))
        .collect();
    std::fs::write(&path, format!("t,x,y\n{rows}")).unwrap();
    let opts = log::csv::CsvOptions {
        length: log::csv::LengthUnit::Px(1e-30),
        ..Default::default()
    };
    let mut got = Vec::new();
    log::csv::for_each_row::<log::LogError>(&path, &opts, |r| {
        got.push(r.p[0]);
        Ok(())
    })
    .unwrap();
    for (f, v) in fields.iter().zip(&got) {
        let want = f.parse::<f64>().unwrap() * 1e-30;
        assert_eq!(v.to_bits(), want.to_bits(), "{f}");
    }
    assert_eq!(got.len(), fields.len());
}

/// `--dims 3` on a ROS 2 PoseStamped bag: the 3-D positions as they are,
/// so a straight 3-D motion is all along the 3-D heading (v_o = 0) and
/// scores, from the library and from `intent eval`; `intent replay`
/// refuses it (its forces are planar).
#[test]
fn three_d_ros2_poses_score_against_the_3d_heading() {
    use super::replay::pose_fixture;
    let dir = tempfile::tempdir().unwrap();
    let bag = dir.path().join("line.mcap");
    let v = [0.02, 0.01, 0.03];
    pose_fixture::write_poses(&bag, 3000, |i| {
        let t = i as f64 * 1e-3;
        (1_000_000_000 + i * 1_000_000, v.map(|c| c * t))
    });
    let intervals = dir.path().join("l.csv");
    std::fs::write(&intervals, "0,3,following\n").unwrap();
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    let input = Input {
        path: bag.clone(),
        labels: LabelSource::Intervals(
            intent::labels::Intervals::load(&intervals, &classes).unwrap(),
        ),
        scene: None,
    };
    let o = WalkOptions {
        recording: RecordingOptions {
            dims: log::Dims::Three,
            ..RecordingOptions::default()
        },
        ..WalkOptions::default()
    };
    let speed = v.iter().map(|c| c * c).sum::<f64>().sqrt();
    let mut fed = Vec::new();
    let info = intent::recordings::walk(
        &input,
        &o,
        |w| Ok(w.velocity),
        |l| {
            fed.push(l.item);
            Ok(())
        },
    )
    .unwrap();
    assert_eq!(info.projection, None);
    assert_eq!(fed.len(), 300);
    for v in &fed[1..] {
        assert!((v.x - speed).abs() < 1e-9 && v.y.abs() < 1e-9, "{v:?}");
    }
    let model = builtin::builtin_model().unwrap();
    let e = evaluate_model(&model, &[input], &[], &o, 0, &mut |_, _, _| {}).unwrap();
    assert_eq!(e.pooled.labelled, 300);
    let p = |p: &Path| p.to_str().unwrap().to_string();
    let eval = super::cli::intent(&["eval", &p(&bag), "--dims", "3", "--labels", &p(&intervals)]);
    assert!(
        matches!(eval.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&eval.stderr)
    );
    let replay = super::cli::intent(&["replay", &p(&bag), "--dims", "3"]);
    assert_eq!(replay.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&replay.stderr).contains("--dims 3 is for train and eval"));
}

/// `intent train` on recordings with an `unknown` calibration: the windows
/// beyond the cap are held out and the rule is calibrated on them; the
/// class models are the same as without the calibration, and the rule
/// rejects about its target share of fresh known windows (trials of other
/// tuning seeds, scored as the experiment scores them).
#[test]
fn recordings_training_calibrates_the_unknown_rule_on_held_out_windows() {
    use intent::recordings::train::train_on_recordings;
    use intent::sim::deploy::{DeploySettings, UnknownCalibration};
    use intent::sim::windows::{cut_windows, WindowSpec};

    let trials = trials();
    let dir = tempfile::tempdir().unwrap();
    let inputs: Vec<Input> = write_logs(dir.path(), &trials)
        .into_iter()
        .map(|path| Input {
            path,
            labels: LabelSource::Log,
            scene: None,
        })
        .collect();
    let rate = 0.1;
    let mut settings = DeploySettings {
        windows_per_class: 60,
        ..DeploySettings::default()
    };
    let train = |s: &DeploySettings| {
        train_on_recordings(&inputs, s, &WalkOptions::default(), 0, &mut |_| {}).unwrap()
    };
    let (plain, plain_info) = train(&settings);
    assert_eq!(plain_info.held_out, [0; NUM_CLASSES]);
    settings.unknown = Some(UnknownCalibration {
        statistic: intent::core::recognizer::UnknownStatistic::BestLogLikelihoodPerFrame,
        false_rejection: rate,
    });
    let (model, info) = train(&settings);
    let rule = model.recognizer.unknown.expect("a calibrated rule");
    assert!(rule.threshold.is_finite());
    let mut without_rule = model.clone();
    without_rule.recognizer.unknown = None;
    assert_eq!(without_rule, plain, "the calibration changed the training");
    assert_eq!(info.windows, plain_info.windows);
    // At most the cap again per class; the classes with more windows than
    // the cap have some held out.
    assert!(
        info.held_out.iter().all(|&n| n <= 60),
        "{:?}",
        info.held_out
    );
    assert!(
        info.held_out.iter().sum::<usize>() > 100,
        "{:?}",
        info.held_out
    );

    // Fresh known windows: tuning seeds the training did not see.
    let spec = WindowSpec::for_recognizer(&model.recognizer);
    let fresh: Vec<PoolTrial> = trials_of(&[7, 8, 9, 10])
        .iter()
        .map(|(s, r)| PoolTrial::of(*s, r))
        .collect();
    let mut views = Vec::new();
    let mut classes = Vec::new();
    let mut windows = Vec::new();
    for t in &fresh {
        for w in cut_windows(&t.parallel, &t.orthogonal, &t.labels, &spec).unwrap() {
            if !w.straddles {
                classes.push(w.label);
                windows.push((t, w));
            }
        }
    }
    for (t, w) in &windows {
        let end = w.start + spec.samples();
        views.push(intent::sim::unknown::KnownWindow {
            parallel: &w.parallel,
            orthogonal: &w.orthogonal,
            goal_progress: intent::sim::unknown::goal_progress_after(
                &model,
                &t.parallel[..end],
                &t.orthogonal[..end],
            ),
        });
    }
    let frr =
        intent::sim::unknown::balanced_rejection_rate(&model, &rule, &views, &classes).unwrap();
    println!(
        "held out {:?}; fresh windows {}; false rejection {frr:.3} (target {rate})",
        info.held_out,
        views.len()
    );
    assert!(
        (0.02..0.3).contains(&frr),
        "false rejection {frr} against {rate}"
    );
}

/// The goal progress the calibration gives a window (its trial's pool
/// components up to the window's end) is the recogniser's statistic at
/// the scoring that ends there, over a whole simulated trial, to rounding
/// (the recogniser normalises the reference before decomposing, the pool
/// decomposes against it as given).
#[test]
fn calibration_goal_progress_is_the_recognisers_at_every_scoring() {
    use intent::core::recognizer::{UnknownRule, UnknownStatistic};
    let mut model = intent::sim::builtin::builtin_model().unwrap();
    model.recognizer.unknown = Some(UnknownRule {
        statistic: UnknownStatistic::GoalProgress,
        threshold: 0.2,
    });
    let (s, r) = trials_of(&[11]).remove(0);
    let pool = PoolTrial::of(s, &r);
    let mut rec = model.recognizer().unwrap();
    let mut scorings = 0;
    model
        .with_views(|views| {
            for (i, sample) in r.trace.samples.iter().enumerate() {
                let o = rec.push(views, sample.velocity, sample.reference).unwrap();
                if o.frame_completed && rec.unknown_statistic().is_finite() {
                    let want = intent::sim::unknown::goal_progress_after(
                        &model,
                        &pool.parallel[..=i],
                        &pool.orthogonal[..=i],
                    );
                    let got = rec.unknown_statistic();
                    assert!((got - want).abs() <= 1e-12, "sample {i}: {got} vs {want}");
                    scorings += 1;
                }
            }
        })
        .unwrap();
    assert!(scorings > 100, "{scorings}");
}

/// Recordings labelled with two classes only train a model of every
/// class: the missing ones get a placeholder of prior 0 (never decided)
/// and a warning naming each; labels of one class are refused.
#[test]
fn training_on_recordings_that_lack_a_class_leaves_it_out_and_says_so() {
    use intent::recordings::train::train_on_recordings;
    use intent::sim::deploy::DeploySettings;

    let dir = tempfile::tempdir().unwrap();
    let (csv, labels) = (
        dir.path().join("rest.csv"),
        dir.path().join("rest.labels.csv"),
    );
    recording_fixture::write_recording(&csv, 60_000);
    recording_fixture::write_labels(&labels, 60);
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    let input = |labels: &Path| Input {
        path: csv.clone(),
        labels: LabelSource::Intervals(intent::labels::Intervals::load(labels, &classes).unwrap()),
        scene: None,
    };
    let settings = DeploySettings {
        windows_per_class: 60,
        context: intent::sim::deploy::DeployedContext::None,
        ..DeploySettings::default()
    };
    let mut warnings = Vec::new();
    let (model, info) = train_on_recordings(
        &[input(&labels)],
        &settings,
        &WalkOptions::default(),
        0,
        &mut |w| warnings.push(w),
    )
    .unwrap();
    model.validate().unwrap();
    let (following, stopping) = (0, NUM_CLASSES - 1);
    for (c, name) in CLASS_NAMES.iter().enumerate() {
        let trained = c == following || c == stopping;
        assert_eq!(model.priors[c] > 0.0, trained, "{name}: {:?}", model.priors);
        let named = warnings
            .iter()
            .any(|w| w.contains(name) && w.contains("no training window"));
        assert_eq!(named, !trained, "{name}: {warnings:?}");
    }
    assert!(info.label_counts[following] > 0 && info.label_counts[stopping] > 0);
    // The left-out classes are never decided.
    let eval = evaluate_model(
        &model,
        &[input(&labels)],
        &[],
        &WalkOptions::default(),
        0,
        &mut |_, _, _| {},
    )
    .unwrap();
    for c in (0..NUM_CLASSES).filter(|&c| c != following && c != stopping) {
        assert_eq!(eval.pooled.decided_time_s[c], 0.0, "{}", CLASS_NAMES[c]);
    }

    let one = dir.path().join("one.labels.csv");
    std::fs::write(&one, "start_s,end_s,label\n0,60,following\n").unwrap();
    let e = train_on_recordings(
        &[input(&one)],
        &settings,
        &WalkOptions::default(),
        0,
        &mut |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("at least two classes") && e.contains("following"),
        "{e}"
    );
}

/// `intent eval --samples` writes one row per scored sample, each
/// recording once, with the label and decision of every sample: the
/// accuracy and confusion counted from the rows are the `--json`'s.
#[test]
fn eval_samples_file_holds_every_scored_sample_with_its_label_and_decision() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, labels) = (
        dir.path().join("p1-a.csv"),
        dir.path().join("p1-a.labels.csv"),
    );
    recording_fixture::write_recording(&csv, 30_000);
    recording_fixture::write_labels(&labels, 30);
    let (json, samples) = (dir.path().join("e.json"), dir.path().join("s.csv"));
    let o = super::cli::intent(&[
        "eval",
        csv.to_str().unwrap(),
        "--labels",
        labels.to_str().unwrap(),
        "--group-by",
        r"(p\d+)-a\.csv$",
        "--json",
        json.to_str().unwrap(),
        "--samples",
        samples.to_str().unwrap(),
    ]);
    assert!(
        matches!(super::cli::code(&o), 0 | 3),
        "{}",
        super::cli::stderr(&o)
    );
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let text = std::fs::read_to_string(&samples).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "recording,group,t_s,segment_start,x_m,y_m,vx_mps,vy_mps,ref_x,ref_y,goal_distance_m,label,decision"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len() as u64, e["samples"].as_u64().unwrap());
    let classes: Vec<&str> = CLASS_NAMES.to_vec();
    let mut confusion = vec![vec![0u64; classes.len()]; classes.len()];
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), 13);
        assert_eq!((r[0], r[1]), (csv.to_str().unwrap(), "p1"));
        let t: f64 = r[2].parse().unwrap();
        assert!((t - i as f64 * 0.01).abs() < 1e-9, "row {i}: t {t}");
        assert_eq!(r[3], if i == 0 { "1" } else { "0" });
        let v = intent::core::Vec2::new(r[6].parse().unwrap(), r[7].parse().unwrap());
        assert!(v.x.is_finite() && v.y.is_finite());
        assert_eq!(r[10], "", "no scene: no goal distance");
        let label = classes.iter().position(|c| *c == r[11]);
        let decision = classes.iter().position(|c| *c == r[12]);
        if let (Some(l), Some(d)) = (label, decision) {
            confusion[l][d] += 1;
        }
    }
    let expected: Vec<Vec<u64>> = serde_json::from_value(e["confusion"]["counts"].clone()).unwrap();
    assert_eq!(confusion, expected);
    let hits: u64 = (0..classes.len()).map(|c| confusion[c][c]).sum();
    let decided: u64 = confusion.iter().flatten().sum();
    let accuracy = e["accuracy"]["value"].as_f64().unwrap();
    assert!((hits as f64 / decided as f64 - accuracy).abs() < 1e-12);
}

/// `intent eval --reference-classifier` without a Python that can run the
/// reference exits 2 saying what to install, and writes nothing.
#[test]
fn eval_reference_classifier_without_python_exits_2_saying_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, labels) = (
        dir.path().join("p1-a.csv"),
        dir.path().join("p1-a.labels.csv"),
    );
    recording_fixture::write_recording(&csv, 20_000);
    recording_fixture::write_labels(&labels, 20);
    let json = dir.path().join("e.json");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_intent"))
        .args([
            "eval",
            csv.to_str().unwrap(),
            "--labels",
            labels.to_str().unwrap(),
        ])
        .args(["--group-by", r"(p\d+)-a\.csv$", "--reference-classifier"])
        .args(["--json", json.to_str().unwrap()])
        .env("INTENT_PYTHON", dir.path().join("no-such-python"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--reference-classifier") && stderr.contains("intent-assist[reference]"),
        "{stderr}"
    );
    assert!(!json.exists());
}
