//! A real person's recording in the tests: the GoFitts trace of
//! `../shared/data/human/gofitts/` (one participant, 81 mouse aiming
//! trials at about 125 Hz, MIT licence, not ours; see its SOURCES.md).
//!
//! The importer writes each trial as the files a lab would bring: a CSV
//! recording (`t` in ms, `x`, `y` in screen pixels), a scene (start as the
//! origin, the target as a disc of diameter W, dwell 0) and an interval
//! file of labels from the trial's geometry (the scene labeller,
//! [`intent::labels::rule`], with the final approach defined as the last
//! quarter of the amplitude: aligning within the target radius + A/4 of
//! its centre; stopping while the pointer rests below 1 cm/s for 0.1 s;
//! following in the ballistic middle). Pixel size 0.25 mm (a desktop
//! monitor; the file does not record it). Then `intent train` and `intent
//! eval --cv` run on it from the command line. The figures are a
//! measurement, printed, not a target: no setting was chosen by them.

use std::path::{Path, PathBuf};

use intent::labels::{intervals::runs_as_intervals, LabelRules, LabelSource};
use intent::log::csv::{CsvOptions, LengthUnit, TimeUnit};
use intent::log::RecordingOptions;
use intent::recordings::{walk, Input, WalkOptions};
use intent::sim::operator::CLASS_NAMES;
use intent::sim::scene::Scene;

/// Metres per screen pixel assumed (SOURCES.md: not recorded).
pub const PX_M: f64 = 0.25e-3;
/// The labeller's rest speed and shortest rest for the mouse (a click
/// follows a rest far shorter than the paper's 0.5 s dwell).
const V_REST: f64 = 0.01;
const T_REST: f64 = 0.1;

/// One aiming trial of the trace.
#[derive(Debug, Clone)]
pub struct Trial {
    /// Amplitude and width, px.
    pub a: f64,
    /// Target width (diameter), px.
    pub w: f64,
    /// Sequence and trial number in the block.
    pub sequence: u32,
    /// Trial number within the sequence.
    pub trial: u32,
    /// Start and target centre, px.
    pub from: [f64; 2],
    /// Target centre, px.
    pub to: [f64; 2],
    /// Samples: time ms, x px, y px (repeated stamps dropped).
    pub samples: Vec<[f64; 3]>,
}

/// The trace file of the shared data folder.
pub fn trace_path() -> PathBuf {
    super::log::data_dir().join("../human/gofitts/FittsTask-P50-C00-S00-G00-2D-MB-B02.sd3")
}

fn numbers(fields: &[&str]) -> Vec<f64> {
    fields
        .iter()
        .filter(|f| !f.trim().is_empty())
        .map(|f| f.trim().parse().unwrap())
        .collect()
}

/// Parses the trace: three lines (`t=`, `x=`, `y=`) per trial after the
/// `TRACE DATA` line and the header.
pub fn read_trace(path: &Path) -> Vec<Trial> {
    let text = std::fs::read_to_string(path).unwrap();
    let lines: Vec<&str> = text
        .lines()
        .skip(2)
        .filter(|l| !l.trim().is_empty())
        .collect();
    lines
        .chunks(3)
        .map(|c| {
            let f: Vec<Vec<&str>> = c.iter().map(|l| l.split(',').collect()).collect();
            assert_eq!((f[0][16], f[1][16], f[2][16]), ("t=", "x=", "y="));
            let key = |k: usize| f[0][k].trim().parse::<f64>().unwrap();
            let (t, x, y) = (
                numbers(&f[0][17..]),
                numbers(&f[1][17..]),
                numbers(&f[2][17..]),
            );
            assert!(t.len() == x.len() && x.len() == y.len());
            let mut samples: Vec<[f64; 3]> = Vec::with_capacity(t.len());
            for i in 0..t.len() {
                match samples.last_mut() {
                    // A repeated stamp: keep the later position.
                    Some(last) if last[0] >= t[i] => *last = [last[0], x[i], y[i]],
                    _ => samples.push([t[i], x[i], y[i]]),
                }
            }
            Trial {
                a: key(9),
                w: key(10),
                sequence: key(8) as u32,
                trial: key(11) as u32,
                from: [key(12), key(13)],
                to: [key(14), key(15)],
                samples,
            }
        })
        .collect()
}

impl Trial {
    /// File stem: condition, sequence and trial.
    pub fn stem(&self) -> String {
        format!(
            "A{}-W{}-s{}-t{:02}",
            self.a, self.w, self.sequence, self.trial
        )
    }

    /// The trial's scene, mm: start → target (dwell 0); home zone the
    /// target's size.
    pub fn scene(&self) -> Scene {
        let mm = |p: [f64; 2]| [p[0] * PX_M * 1e3, p[1] * PX_M * 1e3];
        let r = 0.5 * self.w * PX_M * 1e3;
        let text = serde_json::json!({
            "units": "mm", "origin": mm(self.from), "home_radius": r, "home_dwell": 0.0,
            "end_effector_radius": 0.5,
            "targets": [{"name": "target", "center": mm(self.to), "radius": r, "dwell": 0.0}],
        });
        Scene::from_json_str(&text.to_string()).unwrap()
    }

    /// The recording as CSV text (`t` ms, `x`, `y` px).
    pub fn csv(&self) -> String {
        let mut s = String::from("t,x,y\n");
        for p in &self.samples {
            s.push_str(&format!("{},{},{}\n", p[0], p[1], p[2]));
        }
        s
    }
}

/// Longest gap inside a segment, s: a mouse reports only when it moves,
/// so a still pointer leaves gaps; up to half a second they are rests
/// (interpolated as no motion), longer ones split the trial.
pub const MAX_GAP_S: f64 = 0.5;

/// How the importer's CSV files are read (as the CLI flags
/// `--time ms --units px --px-size 0.00025 --max-gap 0.5` say).
pub fn recording_options() -> RecordingOptions {
    RecordingOptions {
        max_gap_s: MAX_GAP_S,
        csv: CsvOptions {
            time: TimeUnit::Ms,
            length: LengthUnit::Px(PX_M),
            ..CsvOptions::default()
        },
        ..RecordingOptions::default()
    }
}

/// Writes every trial's CSV, scene and labels into `dir`'s `rec/`,
/// `scenes/` and `labels/` (same stem); returns the CSV paths.
pub fn import(dir: &Path) -> Vec<PathBuf> {
    for sub in ["rec", "scenes", "labels"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    let classes: Vec<String> = CLASS_NAMES.iter().map(|c| c.to_string()).collect();
    let walk_options = WalkOptions {
        recording: recording_options(),
        ..WalkOptions::default()
    };
    read_trace(&trace_path())
        .iter()
        .map(|t| {
            let csv = dir.join(format!("rec/{}.csv", t.stem()));
            std::fs::write(&csv, t.csv()).unwrap();
            let scene = t.scene();
            let scene_file = dir.join(format!("scenes/{}.json", t.stem()));
            std::fs::write(
                &scene_file,
                scene.to_json_string(intent::sim::scene::Units::Millimetres),
            )
            .unwrap();
            let rules = LabelRules {
                v_rest: V_REST,
                t_rest: T_REST,
                target_margin: 0.25 * t.a * PX_M,
                ..LabelRules::default()
            };
            let input = Input {
                path: csv.clone(),
                labels: LabelSource::Scene(rules),
                scene: Some(scene),
            };
            let mut labels = Vec::new();
            walk(
                &input,
                &walk_options,
                |_| Ok(()),
                |l| {
                    labels.push(l.label);
                    Ok(())
                },
            )
            .unwrap();
            let text = runs_as_intervals(&labels, 100.0, &classes);
            std::fs::write(dir.join(format!("labels/{}.csv", t.stem())), text).unwrap();
            csv
        })
        .collect()
}

#[test]
fn the_trace_has_81_trials_of_9_conditions() {
    let trials = read_trace(&trace_path());
    assert_eq!(trials.len(), 81);
    let mut conditions: Vec<(u64, u64)> = trials.iter().map(|t| (t.a as u64, t.w as u64)).collect();
    conditions.sort();
    conditions.dedup();
    assert_eq!(conditions.len(), 9);
    for t in &trials {
        assert!(t.samples.len() >= 2, "{}", t.stem());
        assert!(t.samples.windows(2).all(|w| w[1][0] > w[0][0]));
    }
}

#[test]
fn import_label_train_and_cross_validate_from_the_command_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csvs = import(d);
    let pattern = |s: &str| d.join(s).to_str().unwrap().to_string();
    let common = [
        "--time",
        "ms",
        "--units",
        "px",
        "--px-size",
        "0.00025",
        "--max-gap",
        "0.5",
    ];
    let model = d.join("model.json");
    let mut train: Vec<String> = vec!["train".into(), pattern("rec/*.csv")];
    train.extend(common.iter().map(|s| s.to_string()));
    train.extend([
        "--scene".into(),
        pattern("scenes/{stem}.json"),
        "--labels".into(),
        pattern("labels/{stem}.csv"),
        "--out".into(),
        model.to_str().unwrap().into(),
    ]);
    let o = super::cli::intent(&train.iter().map(String::as_str).collect::<Vec<_>>());
    // Exit 3: a few trials have gaps longer than 0.5 s (warned).
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    println!("{}", String::from_utf8_lossy(&o.stdout));
    assert!(model.exists());

    let json = d.join("eval.json");
    let mut eval: Vec<String> = vec![
        "eval".into(),
        pattern("rec/*.csv"),
        "--cv".into(),
        "--group-by".into(),
        r"(A\d+-W\d+)".into(),
    ];
    eval.extend(common.iter().map(|s| s.to_string()));
    eval.extend([
        "--scene".into(),
        pattern("scenes/{stem}.json"),
        "--labels".into(),
        pattern("labels/{stem}.csv"),
        "--json".into(),
        json.to_str().unwrap().into(),
    ]);
    let o = super::cli::intent(&eval.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(
        matches!(o.status.code(), Some(0 | 3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    println!("{}", String::from_utf8_lossy(&o.stdout));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["recordings"], csvs.len());
    assert_eq!(v["folds"].as_array().unwrap().len(), 9);
    let acc = v["accuracy"]["value"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&acc));
}
