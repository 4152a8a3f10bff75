//! Damaged-file sweeps: a recorded trial log (written by
//! `intent_sim::record::write_trial_file` from a short simulated trial) and
//! a ROS 2 bag from the shared samples, truncated at ≥ 2,000 offsets and
//! with single bytes flipped at a few hundred positions.
//!
//! In process, for every damaged copy: the linear read never panics and
//! gives `NotMcap` (exit 1) only when the start magic is gone, else a
//! report (exit 0 intact, 3 damaged) whose message count never exceeds the
//! original's (and never drops as a truncation point moves later); the
//! replay stream reads without a panic; the annotated copy (`replay --out`)
//! leaves either a complete output or nothing in its folder, never a
//! temporary file. Out of process, a sample of the damaged copies goes
//! through `intent inspect --json` (and `intent replay`, once the binary has
//! it): exit code 0, 1 or 3 only, never a signal, and the JSON summary says
//! how many messages were read, equal to the in-process count.

use std::path::{Path, PathBuf};
use std::process::Command;

use intent::log::{
    self, read_log, AnnotatedWriter, CountOnly, LogError, LogVisitor, MessageRef, StreamOptions,
};
use intent::sim::operator::Subject;
use intent::sim::record::{self, Circle, TrialLog, TrialSample, TrialScene};
use intent::sim::scene::Scene;
use intent::sim::trial::{run_trial, NoAssistance, TrialConfig};

use super::log::data_dir;

/// Truncation offsets per file (every offset when the file is shorter).
const TRUNCATIONS: usize = 2000;
/// Single-byte flips per file.
const FLIPS: usize = 300;
/// Damaged copies per file that also go through the binary.
const PROCESS_SAMPLE: usize = 24;

/// A short simulated trial (3 s, 100 Hz samples) recorded as a trial log.
fn trial_log(path: &Path) {
    let scene = Scene::paper_default();
    let subject = &Subject::paper_subjects()[1];
    let config = TrialConfig {
        time_cap: 3.0,
        record_steps: true,
        ..TrialConfig::default()
    };
    let result = run_trial(&scene, subject, &mut NoAssistance, &config, 11).unwrap();
    let circle = |name: &str, c: intent::core::Vec2, r: f64| Circle {
        name: name.into(),
        centre: [c.x, c.y],
        radius: r,
    };
    let log = TrialLog {
        scene: TrialScene {
            path: scene.nominal_path().iter().map(|p| [p.x, p.y]).collect(),
            targets: scene
                .targets
                .iter()
                .map(|t| circle(&t.name, t.center, t.radius))
                .collect(),
            obstacles: scene
                .obstacles
                .iter()
                .map(|o| circle(&o.name, o.center, o.radius))
                .collect(),
            end_effector_radius: scene.end_effector_radius,
        },
        samples: result
            .trace
            .samples
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let step = &result.trace.steps[i * config.sample_every];
                TrialSample {
                    t: s.t,
                    position: [s.position.x, s.position.y],
                    velocity: [s.velocity.x, s.velocity.y],
                    force: [step.assistance_force.x, step.assistance_force.y],
                    label: s.label as u8,
                    decision: s.decision,
                    posterior: [0.25; 4],
                    log_likelihood: [f64::NEG_INFINITY; 4],
                }
            })
            .collect(),
    };
    record::write_trial_file(path, &log).unwrap();
}

/// What `intent inspect` would exit with for this read (see its docs).
fn inspect_exit(read: &Result<log::ReadReport, LogError>) -> i32 {
    match read {
        Ok(r) if r.damaged() => 3,
        Ok(_) => 0,
        Err(_) => 1,
    }
}

struct Sweep {
    name: &'static str,
    original: Vec<u8>,
    messages: u64,
    /// Digest of every message of the intact file.
    digest: u64,
    /// The data section CRC is stored (non-zero), so every flipped byte of
    /// the data section is detected. Without it, a flip in a record the
    /// linear read does not use (a message index) cannot be seen; then the
    /// messages read must be exactly the original ones.
    data_crc: bool,
    topic: Option<String>,
}

/// FNV-1a over (channel, sequence, log time, payload) of every message.
#[derive(Default)]
struct Digest(u64, u64);

impl LogVisitor for Digest {
    fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
        let mut h = if self.1 == 0 {
            0xcbf2_9ce4_8422_2325
        } else {
            self.0
        };
        let h_ref = &mut h;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                *h_ref ^= u64::from(b);
                *h_ref = h_ref.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        eat(&m.header.channel_id.to_le_bytes());
        eat(&m.header.sequence.to_le_bytes());
        eat(&m.header.log_time.to_le_bytes());
        eat(m.data);
        self.0 = h;
        self.1 += 1;
        Ok(())
    }
}

/// One damaged copy, in process; returns the exit code `inspect` would give
/// and the messages read.
fn check_in_process(s: &Sweep, dir: &Path, bytes: &[u8], what: &str) -> (i32, u64) {
    let input = dir.join("damaged.mcap");
    std::fs::write(&input, bytes).unwrap();
    let mut digest = Digest::default();
    let read = read_log(&input, &mut digest);
    let messages = match &read {
        Err(LogError::NotMcap { path, .. }) => {
            assert_eq!(path, &input);
            assert!(
                bytes.len() < 8 || bytes[..8] != s.original[..8],
                "{}: {what}: NotMcap with the magic intact",
                s.name
            );
            0
        }
        Err(e) => panic!("{}: {what}: unexpected error {e}", s.name),
        Ok(r) => {
            assert!(
                r.messages <= s.messages,
                "{}: {what}: {} messages of {}",
                s.name,
                r.messages,
                s.messages
            );
            if bytes != s.original && !r.damaged() {
                assert!(!s.data_crc, "{}: {what}: damage not reported", s.name);
                assert_eq!(
                    (r.messages, digest.0),
                    (s.messages, s.digest),
                    "{}: {what}: unreported damage changed the messages",
                    s.name
                );
            }
            r.messages
        }
    };
    let options = StreamOptions {
        topic: s.topic.clone(),
        ..StreamOptions::default()
    };
    let _ = log::read_stream(&input, &options);
    (inspect_exit(&read), messages)
}

/// The annotated copy of a damaged file: a complete output or nothing.
fn check_annotated_copy(s: &Sweep, dir: &Path, bytes: &[u8], what: &str) {
    let input = dir.join("damaged.mcap");
    std::fs::write(&input, bytes).unwrap();
    let output = dir.join("annotated.mcap");
    let _ = std::fs::remove_file(&output);
    let result = AnnotatedWriter::create(&input, &output).and_then(AnnotatedWriter::commit);
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    match result {
        Ok(copied) => {
            assert_eq!(
                names,
                ["annotated.mcap", "damaged.mcap"],
                "{}: {what}",
                s.name
            );
            let back = read_log(&output, &mut CountOnly).unwrap();
            assert!(
                back.faults.is_empty(),
                "{}: {what}: the copy is damaged",
                s.name
            );
            assert_eq!(back.messages, copied.messages);
        }
        Err(_) => assert_eq!(
            names,
            ["damaged.mcap"],
            "{}: {what}: left {names:?}",
            s.name
        ),
    }
}

fn intent_bin(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_intent"))
        .args(args)
        .output()
        .unwrap()
}

/// Whether the binary has a `replay` subcommand (being added in parallel).
fn has_replay() -> bool {
    let o = intent_bin(&["help"]);
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .any(|l| l.trim_start().starts_with("replay"))
}

/// One damaged copy through the binary.
fn check_process(
    s: &Sweep,
    dir: &Path,
    bytes: &[u8],
    what: &str,
    expect: (i32, u64),
    replay: bool,
) {
    let input = dir.join("damaged.mcap");
    std::fs::write(&input, bytes).unwrap();
    let path = input.to_str().unwrap();
    let o = intent_bin(&["inspect", path, "--json"]);
    let code = o.status.code();
    assert!(
        matches!(code, Some(0 | 1 | 3)),
        "{}: {what}: inspect exited with {:?}: {}",
        s.name,
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(code, Some(expect.0), "{}: {what}", s.name);
    if expect.0 != 1 {
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(v["messages"], expect.1, "{}: {what}", s.name);
        assert_eq!(v["warnings"].as_array().unwrap().is_empty(), expect.0 == 0);
    }
    if replay {
        let out = dir.join("replayed.mcap");
        let summary = dir.join("summary.json");
        let o = intent_bin(&[
            "replay",
            path,
            "--out",
            out.to_str().unwrap(),
            "--json",
            summary.to_str().unwrap(),
        ]);
        assert!(
            matches!(o.status.code(), Some(0 | 1 | 3)),
            "{}: {what}: replay exited with {:?}",
            s.name,
            o.status
        );
        if let Ok(text) = std::fs::read(&summary) {
            let v: serde_json::Value = serde_json::from_slice(&text).unwrap();
            assert!(v["messages_read"].as_u64().unwrap() <= s.messages);
        }
        for e in std::fs::read_dir(dir).unwrap() {
            let name = e.unwrap().file_name().to_string_lossy().into_owned();
            assert!(
                ["damaged.mcap", "replayed.mcap", "summary.json"].contains(&name.as_str()),
                "{}: {what}: replay left {name}",
                s.name
            );
        }
        let _ = std::fs::remove_file(&out);
        let _ = std::fs::remove_file(&summary);
    }
}

fn sweep(s: &Sweep) {
    let dir = tempfile::tempdir().unwrap();
    let len = s.original.len();
    let replay = has_replay();
    let mut process_cases: Vec<(Vec<u8>, String, (i32, u64))> = Vec::new();
    let process_every = (TRUNCATIONS + FLIPS) / PROCESS_SAMPLE;

    // Truncations: evenly spaced offsets (every byte of a short file), plus
    // the whole file; a later cut never reads fewer messages.
    let cuts: Vec<usize> = if len <= TRUNCATIONS {
        (0..=len).collect()
    } else {
        (0..TRUNCATIONS)
            .map(|i| i * len / TRUNCATIONS)
            .chain([len])
            .collect()
    };
    let mut last = 0;
    for (i, &n) in cuts.iter().enumerate() {
        let what = format!("cut at {n} of {len}");
        let got = check_in_process(s, dir.path(), &s.original[..n], &what);
        assert!(got.1 >= last, "{}: {what}: {} < {last}", s.name, got.1);
        last = got.1;
        if i % 10 == 0 {
            check_annotated_copy(s, dir.path(), &s.original[..n], &what);
        }
        if i % process_every == 0 {
            process_cases.push((s.original[..n].to_vec(), what, got));
        }
    }
    assert_eq!(last, s.messages, "{}: the whole file", s.name);

    // Flips: one byte XOR 0x5a at evenly spaced positions.
    for i in 0..FLIPS {
        let at = (i * len / FLIPS + i) % len;
        let mut bytes = s.original.clone();
        bytes[at] ^= 0x5a;
        let what = format!("byte {at} flipped");
        let got = check_in_process(s, dir.path(), &bytes, &what);
        if i % 3 == 0 {
            check_annotated_copy(s, dir.path(), &bytes, &what);
        }
        if i % process_every == 0 {
            process_cases.push((bytes, what, got));
        }
    }
    let _ = std::fs::remove_file(dir.path().join("annotated.mcap"));
    for (bytes, what, expect) in &process_cases {
        check_process(s, dir.path(), bytes, what, *expect, replay);
    }
    eprintln!(
        "{}: {len} bytes, {} messages: {} cuts, {FLIPS} flips, {} through the binary{}",
        s.name,
        s.messages,
        cuts.len(),
        process_cases.len(),
        if replay {
            " (inspect and replay)"
        } else {
            " (inspect; no replay command yet)"
        }
    );
}

fn sweep_of(name: &'static str, path: PathBuf, topic: Option<&str>, data_crc: bool) -> Sweep {
    let original = std::fs::read(&path).unwrap();
    let mut digest = Digest::default();
    let report = read_log(&path, &mut digest).unwrap();
    assert!(report.faults.is_empty(), "{name} is not intact");
    assert!(report.messages > 0);
    Sweep {
        name,
        original,
        messages: report.messages,
        digest: digest.0,
        data_crc,
        topic: topic.map(str::to_string),
    }
}

#[test]
fn damaged_trial_logs_never_panic_and_leave_no_partial_output() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trial.mcap");
    trial_log(&path);
    // The project's writer stores the data section CRC.
    sweep(&sweep_of("trial log", path, None, true));
}

#[test]
fn damaged_ros2_bags_never_panic_and_leave_no_partial_output() {
    let path = data_dir().join("synthetic/synthetic_device_ros2_lz4.mcap");
    // Written without a data section CRC (its data end record holds 0).
    sweep(&sweep_of(
        "ROS 2 bag (lz4)",
        path,
        Some("/device/pose"),
        false,
    ));
    let path = data_dir().join("replay_testing/cmd_vel_only.mcap");
    sweep(&sweep_of("ROS 2 bag (zstd)", path, None, false));
}
