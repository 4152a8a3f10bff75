//! Process tests of the `intent` binary: exit codes (0 ok, 1 error, 2 usage,
//! 3 finished with warnings), stdout and the `--json` keys.

use intent::core::{Vec2, Vector};
use std::path::Path;
use std::process::{Command, Output};

use super::log::{data_dir, expected_counts, files};

pub(super) fn intent(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_intent"))
        .args(args)
        .output()
        .expect("the intent binary runs")
}

pub(super) fn code(o: &Output) -> i32 {
    o.status.code().expect("exited normally")
}

pub(super) fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub(super) fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn inspect_json(path: &Path) -> (i32, serde_json::Value, String) {
    let o = intent(&["inspect", path.to_str().unwrap(), "--json"]);
    let v = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "{}: stdout is not JSON ({e}): {}",
            path.display(),
            stdout(&o)
        )
    });
    (code(&o), v, stderr(&o))
}

/// The documented keys of `inspect --json` (docs/mcap.md).
const INSPECT_KEYS: [&str; 19] = [
    "file",
    "file_bytes",
    "profile",
    "library",
    "chunks",
    "compressions",
    "attachments",
    "metadata",
    "messages",
    "start_ns",
    "end_ns",
    "duration_s",
    "schemas",
    "channels",
    "replay",
    "summary",
    "faults",
    "warnings",
    "truncated",
];

#[test]
fn inspect_conformance_files_exit_0_with_expected_counts() {
    for path in files(&data_dir().join("conformance"), "mcap") {
        let (c, v, err) = inspect_json(&path);
        assert_eq!(c, 0, "{}: {err}", path.display());
        let keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        let mut want = INSPECT_KEYS.to_vec();
        want.sort();
        assert_eq!(keys, want);
        let expected = expected_counts(&path.with_extension("json"));
        assert_eq!(v["messages"], expected.values().sum::<u64>());
        for ch in v["channels"].as_array().unwrap() {
            let id = ch["id"].as_u64().unwrap() as u16;
            assert_eq!(ch["messages"], expected.get(&id).copied().unwrap_or(0));
        }
        assert_eq!(v["truncated"], false);
        assert!(v["warnings"].as_array().unwrap().is_empty());
    }
}

#[test]
fn inspect_invalid_files_exit_3_with_the_documented_message() {
    let cases = [
        (
            "TenMessages-ch-chx-mx-st-sum.bad-chunk-crc.mcap",
            "bad CRC in chunk at byte",
            false,
            0,
        ),
        (
            "TenMessages-ch-chx-mx-st-sum.truncated-after-chunk.mcap",
            "truncated after 10 messages",
            true,
            10,
        ),
        (
            "TenMessages-ch-chx-mx-st-sum.truncated-mid-chunk.mcap",
            "truncated after 4 messages",
            true,
            4,
        ),
        (
            "TenMessages-ch.chunk-not-closed.mcap",
            "truncated after 10 messages",
            true,
            10,
        ),
        (
            "TenMessages.bad-end-magic.mcap",
            "does not end with the MCAP magic",
            false,
            10,
        ),
        (
            "cmd_vel_only.truncated-in-zstd-chunk.mcap",
            "truncated after 0 messages",
            true,
            0,
        ),
    ];
    let dir = data_dir().join("invalid");
    assert_eq!(
        files(&dir, "mcap").len(),
        cases.len(),
        "a new invalid file needs a case here"
    );
    for (name, message, truncated, messages) in cases {
        let path = dir.join(name);
        let (c, v, err) = inspect_json(&path);
        assert_eq!(c, 3, "{name}: {err}");
        assert!(
            err.contains("intent: warning: ") && err.contains(name),
            "{err}"
        );
        assert!(err.contains(message), "{name}: {err}");
        assert_eq!(v["truncated"], truncated, "{name}");
        assert_eq!(v["messages"], messages, "{name}");
        assert!(v["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains(message)));
        // The text report prints what was read, and the same exit code.
        let o = intent(&["inspect", path.to_str().unwrap()]);
        assert_eq!(code(&o), 3);
        assert!(
            stdout(&o).contains(&format!("messages:  {messages}")),
            "{}",
            stdout(&o)
        );
    }
}

#[test]
fn inspect_ros2_samples_says_what_replay_would_use() {
    let d = data_dir();
    let (c, v, _) = inspect_json(&d.join("replay_testing/cmd_vel_only.mcap"));
    assert_eq!(c, 0);
    assert_eq!(v["profile"], "ros2");
    assert_eq!(v["replay"]["status"], "ok");
    assert_eq!(v["replay"]["topic"], "/vehicle/cmd_vel");
    assert_eq!(v["replay"]["kind"], "twist_stamped");
    assert_eq!(v["compressions"], serde_json::json!(["zstd"]));
    let (_, v, _) = inspect_json(&d.join("replay_testing/cmd_vel_only_2.mcap"));
    assert_eq!(v["replay"]["status"], "ambiguous");
    assert_eq!(v["replay"]["candidates"].as_array().unwrap().len(), 2);
    let (_, v, _) = inspect_json(&d.join("rosbag2/talker/talker.mcap"));
    assert_eq!(v["replay"]["status"], "none");
    let ch = v["channels"].as_array().unwrap();
    assert!(ch
        .iter()
        .any(|c| c["topic"] == "/parameter_events" && c["messages"] == 0));
    for path in files(&d.join("rosbag2"), "mcap")
        .into_iter()
        .chain(files(&d.join("synthetic"), "mcap"))
    {
        let (c, v, err) = inspect_json(&path);
        assert_eq!(c, 0, "{}: {err}", path.display());
        assert_eq!(v["summary"]["agrees"], true);
    }
    let o = intent(&[
        "inspect",
        d.join("synthetic/synthetic_device_ros2_lz4.mcap")
            .to_str()
            .unwrap(),
    ]);
    let text = stdout(&o);
    assert!(text.contains("/device/pose") && text.contains("geometry_msgs/msg/PoseStamped"));
    assert!(text.contains("replay:    ambiguous"), "{text}");
}

#[test]
fn errors_exit_1_and_usage_errors_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, "plain text\n").unwrap();
    let o = intent(&["inspect", text.to_str().unwrap()]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("not an MCAP file") && stderr(&o).contains("notes.mcap"));
    assert!(stdout(&o).is_empty());
    let o = intent(&["inspect", dir.path().join("missing.mcap").to_str().unwrap()]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("missing.mcap"));
    assert_eq!(code(&intent(&[])), 2);
    assert_eq!(code(&intent(&["inspect"])), 2);
    assert_eq!(code(&intent(&["inspect", "x.mcap", "--bogus"])), 2);
    assert_eq!(code(&intent(&["frobnicate"])), 2);
    let help = intent(&["inspect", "--help"]);
    assert_eq!(code(&help), 0);
    assert!(stdout(&help).contains("--json"));
}

/// Every message of a log as (topic, channel id, sequence, log time,
/// publish time, payload), in file order.
pub(super) type Msg = (String, u16, u32, u64, u64, Vec<u8>);

pub(super) fn all_messages(path: &Path) -> (Vec<Msg>, intent::log::ReadReport) {
    struct Collect(Vec<Msg>);
    impl intent::log::LogVisitor for Collect {
        fn message(&mut self, m: intent::log::MessageRef<'_>) -> Result<(), intent::log::LogError> {
            self.0.push((
                m.channel.topic.clone(),
                m.header.channel_id,
                m.header.sequence,
                m.header.log_time,
                m.header.publish_time,
                m.data.to_vec(),
            ));
            Ok(())
        }
    }
    let mut c = Collect(Vec::new());
    let report = intent::log::read_log(path, &mut c).unwrap();
    (c.0, report)
}

/// Decisions on a recogniser-output topic, in order.
fn decisions(messages: &[Msg], topic: &str) -> Vec<Option<u64>> {
    messages
        .iter()
        .filter(|m| m.0 == topic)
        .map(|m| {
            let v: serde_json::Value = serde_json::from_slice(&m.5).unwrap();
            v["decision"].as_u64()
        })
        .collect()
}

/// The documented keys of `replay --json` (docs/mcap.md).
const REPLAY_KEYS: [&str; 12] = [
    "file",
    "topic",
    "messages_read",
    "samples",
    "duration_s",
    "time_per_class_s",
    "switches",
    "accuracy",
    "confusion",
    "warnings",
    "truncated",
    "force_rate_hz",
];

pub(super) fn read_summary(path: &Path) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap();
    let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort();
    let mut want = REPLAY_KEYS.to_vec();
    want.sort();
    assert_eq!(keys, want);
    v
}

/// Files in a folder whose name starts with a dot (temporary files).
pub(super) fn hidden_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn sim_inspect_replay_round_trip_gives_the_live_decisions() {
    let dir = tempfile::tempdir().unwrap();
    let trial = dir.path().join("trial.mcap");
    let o = intent(&[
        "sim",
        "--assist",
        "on",
        "--subject",
        "3",
        "--seed",
        "5",
        "--out",
        trial.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("completed:") && text.contains("path error:"),
        "{text}"
    );

    let (c, v, err) = inspect_json(&trial);
    assert_eq!(c, 0, "{err}");
    assert_eq!(v["replay"]["topic"], "/intent/device");
    assert!(v["channels"]
        .as_array()
        .unwrap()
        .iter()
        .any(|ch| ch["topic"] == "/intent/task"));

    let annotated = dir.path().join("annotated.mcap");
    let summary = dir.path().join("summary.json");
    let o = intent(&[
        "replay",
        trial.to_str().unwrap(),
        "--out",
        annotated.to_str().unwrap(),
        "--json",
        summary.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let text = stdout(&o);
    for line in [
        "reference:  scene",
        "recorded task channel",
        "switches:",
        "accuracy:",
        "confusion:",
        "latency:",
    ] {
        assert!(text.contains(line), "{line}: {text}");
    }

    let (original, _) = all_messages(&trial);
    let (copy, report) = all_messages(&annotated);
    assert!(report.faults.is_empty());
    // Every original message, byte for byte, header included, in order.
    let kept: Vec<&Msg> = copy
        .iter()
        .filter(|m| !m.0.starts_with("/intent/replay/"))
        .collect();
    assert_eq!(kept.len(), original.len());
    assert!(kept.iter().zip(&original).all(|(a, b)| *a == b));
    // The replayed decisions are the live ones, sample by sample.
    let live = decisions(&original, "/intent/recogniser");
    let replayed = decisions(&copy, "/intent/replay/recogniser");
    assert_eq!(live.len(), replayed.len());
    assert_eq!(live, replayed);
    assert!(live.iter().filter(|d| d.is_some()).count() > live.len() / 2);
    let forces = copy
        .iter()
        .filter(|m| m.0 == "/intent/replay/force")
        .count();
    assert_eq!(forces, live.len());
    // The log carries the servo steps (/intent/servo): the replayed arbiter
    // runs over them at 1 kHz with the live decisions and the live scene
    // view, so every force is the recorded one to the bit.
    let force_of = |topic: &str, m: &[Msg]| -> Vec<Vec2> {
        m.iter()
            .filter(|x| x.0 == topic)
            .map(|x| {
                let v: serde_json::Value = serde_json::from_slice(&x.5).unwrap();
                Vec2::new(
                    v["force"]["x"].as_f64().unwrap(),
                    v["force"]["y"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let (live_f, replay_f) = (
        force_of("/intent/force", &original),
        force_of("/intent/replay/force", &copy),
    );
    assert_eq!(live_f.len(), replay_f.len());
    let mut diff: Vec<f64> = live_f
        .iter()
        .zip(&replay_f)
        .map(|(a, b)| (*a - *b).norm())
        .collect();
    let mean_live = live_f.iter().map(|f| f.norm()).sum::<f64>() / live_f.len() as f64;
    assert!(mean_live > 0.1, "{mean_live}");
    diff.retain(|d| *d != 0.0);
    assert!(diff.is_empty(), "{} forces differ: {diff:?}", diff.len());

    let s = read_summary(&summary);
    assert_eq!(s["samples"], live.len());
    assert_eq!(s["topic"], "/intent/device");
    assert_eq!(s["force_rate_hz"], 1000.0);
    assert_eq!(s["messages_read"], original.len());
    assert_eq!(s["truncated"], false);
    assert!(s["warnings"].as_array().unwrap().is_empty());
    let confusion = &s["confusion"]["counts"];
    let unknown: u64 = s["confusion"]["unknown"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_u64().unwrap())
        .sum();
    let decided: u64 = confusion
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|n| n.as_u64().unwrap()))
        .sum::<u64>()
        + unknown;
    assert_eq!(
        decided as usize,
        live.iter().filter(|d| d.is_some()).count()
    );
    let total: f64 = s["time_per_class_s"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_f64().unwrap())
        .sum();
    assert!((total - s["duration_s"].as_f64().unwrap()).abs() < 1e-9);
    assert!(hidden_files(dir.path()).is_empty());

    // Training from the recorded (labelled) log works and gives a model
    // that replay accepts.
    let model = dir.path().join("model.json");
    let o = intent(&[
        "train",
        trial.to_str().unwrap(),
        "--codebook",
        "8",
        "--out",
        model.to_str().unwrap(),
    ]);
    // One trial may hold no window of some class: then training says so
    // and leaves it out.
    if code(&o) == 0 || code(&o) == 3 {
        let o = intent(&[
            "replay",
            trial.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
    } else {
        assert_eq!(code(&o), 1);
        assert!(
            stderr(&o).contains("at least two classes"),
            "{}",
            stderr(&o)
        );
        assert!(!model.exists());
    }
}

#[test]
fn replay_refuses_output_equal_to_input_and_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let trial = dir.path().join("t.mcap");
    let o = intent(&["sim", "--assist", "off", "--out", trial.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let before = std::fs::read(&trial).unwrap();
    let o = intent(&[
        "replay",
        trial.to_str().unwrap(),
        "--out",
        trial.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert!(
        stderr(&o).contains("the output is the input") && stderr(&o).contains("t.mcap"),
        "{}",
        stderr(&o)
    );
    // The same file by another path.
    let other = dir.path().join(".").join("t.mcap");
    let o = intent(&[
        "replay",
        trial.to_str().unwrap(),
        "--out",
        other.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert_eq!(std::fs::read(&trial).unwrap(), before);
    // An error after the copy started (no such topic) leaves no output.
    let out = dir.path().join("out.mcap");
    let summary = dir.path().join("s.json");
    let o = intent(&[
        "replay",
        trial.to_str().unwrap(),
        "--topic",
        "/nope",
        "--out",
        out.to_str().unwrap(),
        "--json",
        summary.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("no topic `/nope`"), "{}", stderr(&o));
    assert!(!out.exists() && !summary.exists());
    assert!(
        hidden_files(dir.path()).is_empty(),
        "{:?}",
        hidden_files(dir.path())
    );
}

#[test]
fn replay_of_a_truncated_trial_reports_what_was_read_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let trial = dir.path().join("t.mcap");
    let o = intent(&["sim", "--seed", "1", "--out", trial.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let (full, _) = all_messages(&trial);
    let full_samples = full.iter().filter(|m| m.0 == "/intent/device").count();
    let bytes = std::fs::read(&trial).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let summary = dir.path().join("s.json");
    let annotated = dir.path().join("a.mcap");
    let o = intent(&[
        "replay",
        cut.to_str().unwrap(),
        "--json",
        summary.to_str().unwrap(),
        "--out",
        annotated.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("intent: warning: ") && stderr(&o).contains("cut.mcap"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("truncated after"), "{}", stderr(&o));
    let s = read_summary(&summary);
    assert_eq!(s["truncated"], true);
    let samples = s["samples"].as_u64().unwrap() as usize;
    assert!(
        samples > 0 && samples < full_samples,
        "{samples} of {full_samples}"
    );
    assert!(s["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .any(|w| w.as_str().unwrap().contains("truncated after")));
    // The annotated copy of a damaged log holds what was read, and is intact.
    let (copy, report) = all_messages(&annotated);
    assert!(report.faults.is_empty());
    assert_eq!(
        copy.iter()
            .filter(|m| m.0 == "/intent/replay/recogniser")
            .count(),
        samples
    );
}

#[test]
fn replay_ros2_samples_with_geometry_messages() {
    let d = data_dir();
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, Option<&str>, &str); 5] = [
        ("replay_testing/cmd_vel_only.mcap", None, "/vehicle/cmd_vel"),
        (
            "replay_testing/cmd_vel_only_2.mcap",
            Some("/scaled/cmd_vel"),
            "/scaled/cmd_vel",
        ),
        (
            "synthetic/synthetic_device_ros2_lz4.mcap",
            Some("/device/pose"),
            "/device/pose",
        ),
        (
            "synthetic/synthetic_device_ros2_lz4.mcap",
            Some("/device/twist"),
            "/device/twist",
        ),
        (
            "synthetic/synthetic_device_ros2_lz4.mcap",
            Some("/device/velocity"),
            "/device/velocity",
        ),
    ];
    for (i, (file, topic, want)) in cases.iter().enumerate() {
        let path = d.join(file);
        let summary = dir.path().join(format!("s{i}.json"));
        let annotated = dir.path().join(format!("a{i}.mcap"));
        let mut args = vec![
            "replay",
            path.to_str().unwrap(),
            "--json",
            summary.to_str().unwrap(),
            "--out",
            annotated.to_str().unwrap(),
        ];
        if let Some(t) = topic {
            args.extend(["--topic", t]);
        }
        let o = intent(&args);
        assert!(
            matches!(code(&o), 0 | 3),
            "{file}: {} {}",
            code(&o),
            stderr(&o)
        );
        assert!(stdout(&o).contains("reference:  heading"), "{}", stdout(&o));
        let s = read_summary(&summary);
        assert_eq!(s["topic"], *want);
        assert!(s["samples"].as_u64().unwrap() > 0);
        assert_eq!(s["accuracy"], serde_json::Value::Null);
        assert_eq!(s["confusion"], serde_json::Value::Null);
        // The annotated copy keeps every original message byte for byte.
        let (original, _) = all_messages(&path);
        let (copy, _) = all_messages(&annotated);
        let kept: Vec<&Msg> = copy
            .iter()
            .filter(|m| !m.0.starts_with("/intent/replay/"))
            .collect();
        assert_eq!(kept.len(), original.len(), "{file}");
        assert!(kept.iter().zip(&original).all(|(a, b)| *a == b), "{file}");
    }
    // The ambiguous file without --topic: exit 1, candidates listed.
    let o = intent(&[
        "replay",
        d.join("synthetic/synthetic_device_ros2_lz4.mcap")
            .to_str()
            .unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    let err = stderr(&o);
    assert!(
        err.contains("several topics") && err.contains("/device/pose") && err.contains("--topic"),
        "{err}"
    );
    // Bags without geometry messages: exit 1, naming the file and its channels.
    for path in files(&d.join("rosbag2"), "mcap") {
        let o = intent(&["replay", path.to_str().unwrap()]);
        assert_eq!(code(&o), 1, "{}", path.display());
        let err = stderr(&o);
        let name = path.file_name().unwrap().to_str().unwrap();
        assert!(
            err.contains(name) && err.contains("no channel with a supported message type"),
            "{err}"
        );
    }
}

#[test]
fn replay_invalid_files_exit_1_with_the_fault_and_the_reason() {
    // None of the damaged sample files holds a replayable topic (the
    // TenMessages files carry a foreign `Example` schema; the zstd bag lost
    // its only chunk, channels included): exit 1, the fault as a warning.
    let cases = [
        (
            "TenMessages-ch-chx-mx-st-sum.bad-chunk-crc.mcap",
            "bad CRC in chunk",
        ),
        (
            "TenMessages-ch-chx-mx-st-sum.truncated-after-chunk.mcap",
            "truncated after 10 messages",
        ),
        (
            "TenMessages-ch-chx-mx-st-sum.truncated-mid-chunk.mcap",
            "truncated after 4 messages",
        ),
        (
            "TenMessages-ch.chunk-not-closed.mcap",
            "truncated after 10 messages",
        ),
        (
            "TenMessages.bad-end-magic.mcap",
            "does not end with the MCAP magic",
        ),
        (
            "cmd_vel_only.truncated-in-zstd-chunk.mcap",
            "truncated after 0 messages",
        ),
    ];
    let dir = data_dir().join("invalid");
    assert_eq!(files(&dir, "mcap").len(), cases.len());
    let out = tempfile::tempdir().unwrap();
    for (name, fault) in cases {
        let summary = out.path().join("s.json");
        let o = intent(&[
            "replay",
            dir.join(name).to_str().unwrap(),
            "--json",
            summary.to_str().unwrap(),
        ]);
        assert_eq!(code(&o), 1, "{name}");
        let err = stderr(&o);
        assert!(
            err.contains("intent: warning: ") && err.contains(fault),
            "{name}: {err}"
        );
        assert!(
            err.contains("intent: error: ") && err.contains(name) && err.contains("no channel"),
            "{name}: {err}"
        );
        assert!(!summary.exists());
    }
    // Not an MCAP file at all.
    let text = out.path().join("notes.mcap");
    std::fs::write(&text, "hello").unwrap();
    let o = intent(&["replay", text.to_str().unwrap()]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("not an MCAP file") && stderr(&o).contains("notes.mcap"));
}

#[test]
fn sim_train_replay_usage_errors_exit_2_and_help_lists_every_flag() {
    for args in [
        &["sim"][..],
        &["sim", "--out", "x.mcap", "--subject", "5"],
        &["sim", "--out", "x.mcap", "--assist", "maybe"],
        &["sim", "--out", "x.mcap", "--context", "everything"],
        &["train", "--out", "m.json"],
        &["train", "a.mcap", "--sim", "--out", "m.json"],
        &["train", "--sim"],
        &[
            "train",
            "a.mcap",
            "--unassisted-trials",
            "3",
            "--out",
            "m.json",
        ],
        &["train", "--sim", "--codebook", "0", "--out", "m.json"],
        &[
            "train",
            "a.csv",
            "--reference",
            "heading",
            "--out",
            "m.json",
        ],
        &["replay"],
        &["replay", "a.mcap", "--reference", "north"],
        &["replay", "a.mcap", "--units", "inches"],
    ] {
        assert_eq!(code(&intent(args)), 2, "{args:?}");
    }
    for (cmd, flags) in [
        (
            "sim",
            &[
                "--scene",
                "--subject",
                "--assist",
                "--seed",
                "--model",
                "--out",
            ][..],
        ),
        (
            "train",
            &[
                "--sim",
                "--codebook",
                "--states",
                "--window",
                "--seed",
                "--unassisted-trials",
                "--assisted-trials",
                "--windows-per-class",
                "--features",
                "--hysteresis",
                "--context",
                "--target-stiffness",
                "--obstacle-stiffness",
                "--blend-time",
                "--force-limit",
                "--out",
            ],
        ),
        (
            "replay",
            &[
                "--model",
                "--scene",
                "--topic",
                "--units",
                "--reference",
                "--out",
                "--json",
                "--timeline-figure",
            ],
        ),
    ] {
        let o = intent(&[cmd, "--help"]);
        assert_eq!(code(&o), 0);
        for f in flags {
            assert!(stdout(&o).contains(f), "{cmd} --help lacks {f}");
        }
    }
    assert!(stdout(&intent(&["replay", "--help"])).contains("built-in model"));
}

/// `intent train --sim --population`: the training subjects are drawn from
/// the population (by name or from its file, alike), not the paper's four.
#[test]
fn train_sim_draws_its_subjects_from_a_population() {
    let dir = tempfile::tempdir().unwrap();
    let people_file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/intent-sim/populations/people.json");
    let small = [
        "train",
        "--sim",
        "--unassisted-trials",
        "4",
        "--assisted-trials",
        "0",
        "--codebook",
        "8",
        "--states",
        "3",
    ];
    let train = |extra: &[&str], name: &str| {
        let out = dir.path().join(name);
        let o = intent(&[&small[..], extra, &["--out", out.to_str().unwrap()]].concat());
        assert_eq!(code(&o), 0, "{extra:?}: {}", stderr(&o));
        (std::fs::read_to_string(&out).unwrap(), stdout(&o))
    };
    let (paper, _) = train(&[], "paper.json");
    let (named, said) = train(&["--population", "people"], "named.json");
    let (from_file, _) = train(
        &["--population", people_file.to_str().unwrap()],
        "file.json",
    );
    assert!(
        said.contains("4 subjects drawn from population people"),
        "{said}"
    );
    assert_ne!(
        named, paper,
        "the population's subjects train another model"
    );
    assert_eq!(
        named, from_file,
        "a population by name and from its file train alike"
    );
    let (two, _) = train(&["--population", "people", "--subjects", "2"], "two.json");
    assert_ne!(two, named);
    let (heading, _) = train(&["--reference", "heading"], "heading.json");
    assert_ne!(
        heading, paper,
        "samples against the heading train another model"
    );
    let out = dir.path().join("x.json");
    let o = intent(
        &[
            &small[..],
            &["--subjects", "2", "--out", out.to_str().unwrap()],
        ]
        .concat(),
    );
    assert_eq!(code(&o), 2, "--subjects needs --population");
    let o = intent(
        &[
            &small[..],
            &["--population", "nobody", "--out", out.to_str().unwrap()],
        ]
        .concat(),
    );
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("nobody"), "{}", stderr(&o));
}

#[test]
fn train_sim_writes_a_loadable_versioned_model() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let o = intent(&[
        "train",
        "--sim",
        "--unassisted-trials",
        "4",
        "--assisted-trials",
        "2",
        "--codebook",
        "8",
        "--states",
        "3",
        "--window",
        "4",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let m = intent::sim::model::IntentModel::load(&model).unwrap();
    assert_eq!(m.version, intent::sim::model::MODEL_VERSION);
    assert_eq!(m.recognizer.window, 4);
    assert_eq!(m.codebooks[0].size(), 8);
    assert_eq!(m.hmms[0].n_states, 3);
    // A log without labels cannot train.
    let bag = data_dir().join("replay_testing/cmd_vel_only.mcap");
    let o = intent(&[
        "train",
        bag.to_str().unwrap(),
        "--out",
        model.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains("no labels"), "{}", stderr(&o));
}

// --- docs/errors.md rows cli-4 .. cli-7: every bad input of the row ---------

/// The paper's scene as a scene file (millimetres), the fuzzing seed.
fn scene_file(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("scene.json");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/scene/paper_mm.json"),
        &path,
    )
    .unwrap();
    path
}

/// The built-in model as a model file.
fn model_file(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("model.json");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/intent-system/data/builtin_model.json"),
        &path,
    )
    .unwrap();
    path
}

/// An unassisted trial log of `intent sim` (labelled, with a scene channel).
fn trial_file(dir: &Path, name: &str, seed: u64) -> std::path::PathBuf {
    let path = dir.join(name);
    let seed = seed.to_string();
    let o = intent(&[
        "sim",
        "--assist",
        "off",
        "--seed",
        &seed,
        "--out",
        path.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    path
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Exit 1 with `intent: error: ` and every one of `parts` on stderr,
/// nothing on stdout.
fn assert_error(o: &Output, parts: &[&str]) {
    let err = stderr(o);
    assert_eq!(code(o), 1, "{err}");
    assert!(
        err.lines().any(|l| l.starts_with("intent: error: ")),
        "{err}"
    );
    for p in parts {
        assert!(err.contains(p), "`{p}` missing from: {err}");
    }
}

#[test]
fn cli_4_sim_bad_scene_subject_or_output_exits_with_the_reason_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = scene_file(d);
    let model = model_file(d);
    let out = d.join("trial.mcap");
    let out_s = out.to_str().unwrap();
    let bad = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let good = std::fs::read_to_string(&scene).unwrap();
    let cases = [
        (
            bad("notjson.json", "not json"),
            vec!["notjson.json", "expected"],
        ),
        (
            bad(
                "nodwell.json",
                &good.replace("\"dwell\": 0.5\n", "\"x\": 1\n"),
            ),
            vec!["nodwell.json", "targets[0]", "unknown field `x`"],
        ),
        (
            bad(
                "negative.json",
                &good.replace("\"radius\": 15", "\"radius\": -15"),
            ),
            vec!["negative.json", "obstacles[0].radius must be > 0 (got -15)"],
        ),
        (
            bad("units.json", &good.replace("\"mm\"", "\"inch\"")),
            vec!["units.json", "units"],
        ),
        (
            d.join("absent.json"),
            vec!["cannot read scene file", "absent.json"],
        ),
    ];
    for (path, parts) in &cases {
        let o = intent(&["sim", "--scene", path.to_str().unwrap(), "--out", out_s]);
        assert_error(&o, parts);
    }
    // Unknown subject: a usage error (clap checks the range 1..=4).
    for s in ["0", "5"] {
        let o = intent(&["sim", "--subject", s, "--out", out_s]);
        assert_eq!(code(&o), 2);
        assert!(stderr(&o).contains("not in 1..=4"), "{}", stderr(&o));
    }
    // Unwritable --out: its folder is a file; the path is an existing folder.
    let o = intent(&[
        "sim",
        "--out",
        d.join("scene.json/t.mcap").to_str().unwrap(),
    ]);
    assert_error(&o, &["cannot write the trial log", "scene.json/t.mcap"]);
    std::fs::create_dir(d.join("folder")).unwrap();
    let o = intent(&["sim", "--out", d.join("folder").to_str().unwrap()]);
    assert_error(
        &o,
        &["cannot write the trial log", "folder", "Is a directory"],
    );
    // --out equal to an input, also by another path: refused before any work.
    for (flag, input, what) in [
        ("--scene", &scene, "the --scene file"),
        ("--model", &model, "the --model file"),
    ] {
        let before = std::fs::read(input).unwrap();
        for alias in [input.clone(), d.join(".").join(input.file_name().unwrap())] {
            let o = intent(&[
                "sim",
                flag,
                input.to_str().unwrap(),
                "--out",
                alias.to_str().unwrap(),
            ]);
            assert_error(&o, &["the output is the input file", what]);
            assert!(stdout(&o).is_empty());
        }
        assert_eq!(std::fs::read(input).unwrap(), before);
    }
    // Nothing partial anywhere: no output, no temporary file.
    let mut want: Vec<String> = ["absent.json", "folder", "model.json", "scene.json"]
        .iter()
        .map(|s| s.to_string())
        .chain(
            cases
                .iter()
                .map(|(p, _)| p.file_name().unwrap().to_string_lossy().into_owned()),
        )
        .filter(|n| n != "absent.json")
        .collect();
    want.sort();
    assert_eq!(names(d), want);
    assert!(names(&d.join("folder")).is_empty());
}

#[test]
fn cli_5_train_bad_logs_or_output_exits_with_the_reason_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let trial = trial_file(d, "t0.mcap", 0);
    let trial1 = trial_file(d, "t1.mcap", 1);
    let scene = scene_file(d);
    let model = d.join("m.json");
    let model_s = model.to_str().unwrap();
    let train = |logs: &[&Path], extra: &[&str]| {
        let mut args = vec!["train".to_string()];
        args.extend(logs.iter().map(|p| p.to_str().unwrap().to_string()));
        args.extend(["--codebook", "8"].iter().map(|s| s.to_string()));
        args.extend(extra.iter().map(|s| s.to_string()));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        intent(&args)
    };
    // A log without the label channel (a ROS 2 bag).
    let bag = data_dir().join("replay_testing/cmd_vel_only.mcap");
    let o = train(&[&bag], &["--out", model_s]);
    assert_error(&o, &["cmd_vel_only.mcap", "no labels", "intent.Label"]);
    // Not an MCAP file.
    let text = d.join("notes.mcap");
    std::fs::write(&text, "hello").unwrap();
    assert_error(
        &train(&[&text], &["--out", model_s]),
        &["notes.mcap", "not an MCAP file"],
    );
    // Too few classes: the start of a trial holds fewer than two classes'
    // windows, which is refused (one class left cannot be recognised).
    let bytes = std::fs::read(&trial).unwrap();
    let start = d.join("start.mcap");
    std::fs::write(&start, &bytes[..bytes.len() / 40]).unwrap();
    let o = train(&[&start], &["--out", model_s]);
    assert_error(&o, &["training needs windows of at least two classes"]);
    assert!(stderr(&o).contains("intent: warning: ") && stderr(&o).contains("truncated after"));
    assert!(!model.exists());
    // A truncated log is used up to its fault: exit 3, warning, model written.
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let o = train(&[&trial1, &cut], &["--out", model_s]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(
        stderr(&o).contains("intent: warning: ")
            && stderr(&o).contains("cut.mcap")
            && stderr(&o).contains("truncated after"),
        "{}",
        stderr(&o)
    );
    intent::sim::model::IntentModel::load(&model).unwrap();
    std::fs::remove_file(&model).unwrap();
    // Unwritable --out (its folder is a file, or it is a folder).
    let o = train(
        &[&trial],
        &["--out", d.join("t0.mcap/m.json").to_str().unwrap()],
    );
    assert_error(&o, &["cannot write the model", "t0.mcap/m.json"]);
    std::fs::create_dir(d.join("folder")).unwrap();
    let o = train(&[&trial], &["--out", d.join("folder").to_str().unwrap()]);
    assert_error(&o, &["cannot write the model", "folder"]);
    // --out equal to a training log or to the scene file: refused at once.
    let before = std::fs::read(&trial1).unwrap();
    let o = train(
        &[&trial, &trial1],
        &["--out", d.join("./t1.mcap").to_str().unwrap()],
    );
    assert_error(&o, &["the output is the input file", "a training log"]);
    assert_eq!(std::fs::read(&trial1).unwrap(), before);
    let o = train(
        &[&trial],
        &[
            "--scene",
            scene.to_str().unwrap(),
            "--out",
            scene.to_str().unwrap(),
        ],
    );
    assert_error(&o, &["the output is the input file", "the --scene file"]);
    // Nothing partial: only the inputs remain, no temporary file.
    assert_eq!(
        names(d),
        [
            "cut.mcap",
            "folder",
            "notes.mcap",
            "scene.json",
            "start.mcap",
            "t0.mcap",
            "t1.mcap"
        ]
    );
    assert!(names(&d.join("folder")).is_empty());
}

#[test]
fn cli_6_replay_bad_log_model_topic_or_output_exits_with_the_reason_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let trial = trial_file(d, "t.mcap", 2);
    let trial_s = trial.to_str().unwrap();
    let before = std::fs::read(&trial).unwrap();
    let out = d.join("a.mcap");
    let json = d.join("s.json");
    let (out_s, json_s) = (out.to_str().unwrap(), json.to_str().unwrap());
    // Not an MCAP file.
    let text = d.join("notes.mcap");
    std::fs::write(&text, "hello").unwrap();
    let o = intent(&[
        "replay",
        text.to_str().unwrap(),
        "--out",
        out_s,
        "--json",
        json_s,
    ]);
    assert_error(&o, &["notes.mcap", "not an MCAP file"]);
    // A damaged file: replayed up to the fault, exit 3, `truncated` in the summary.
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &before[..before.len() / 2]).unwrap();
    let o = intent(&["replay", cut.to_str().unwrap(), "--json", json_s]);
    assert_eq!(code(&o), 3, "{}", stderr(&o));
    assert!(stderr(&o).contains("truncated after"), "{}", stderr(&o));
    let s = read_summary(&json);
    assert_eq!(s["truncated"], true);
    assert!(s["messages_read"].as_u64().unwrap() > 0);
    std::fs::remove_file(&json).unwrap();
    // Unknown topic: the topics are listed; ambiguous: the candidates.
    let o = intent(&[
        "replay", trial_s, "--topic", "/nope", "--out", out_s, "--json", json_s,
    ]);
    assert_error(
        &o,
        &[
            "t.mcap",
            "no topic `/nope`",
            "the log has:",
            "/intent/device",
        ],
    );
    let ros = data_dir().join("synthetic/synthetic_device_ros2_lz4.mcap");
    let o = intent(&["replay", ros.to_str().unwrap()]);
    assert_error(&o, &["several topics", "/device/pose", "--topic"]);
    // Wrong model version; not a model at all.
    let model = model_file(d);
    let mut m: serde_json::Value = serde_json::from_slice(&std::fs::read(&model).unwrap()).unwrap();
    m["version"] = serde_json::json!(intent::sim::model::MODEL_VERSION + 1);
    let v2 = d.join("v2.json");
    std::fs::write(&v2, m.to_string()).unwrap();
    let o = intent(&[
        "replay",
        trial_s,
        "--model",
        v2.to_str().unwrap(),
        "--out",
        out_s,
    ]);
    let version = format!(
        "model file version {} is not supported",
        intent::sim::model::MODEL_VERSION + 1
    );
    assert_error(&o, &["v2.json", &version]);
    let o = intent(&["replay", trial_s, "--model", text.to_str().unwrap()]);
    assert_error(&o, &["notes.mcap", "not a JSON model file"]);
    // Wrong units are not detectable: a metre log read as millimetres replays.
    let o = intent(&["replay", trial_s, "--units", "mm"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    // --out or --json equal to the input (also by another path), to the
    // model file, or to each other: refused before anything is read.
    let alias = d.join(".").join("t.mcap");
    for args in [
        vec!["--out", trial_s],
        vec!["--out", alias.to_str().unwrap()],
        vec!["--json", trial_s],
        vec!["--json", alias.to_str().unwrap()],
        vec![
            "--model",
            model.to_str().unwrap(),
            "--json",
            model.to_str().unwrap(),
        ],
    ] {
        let mut all = vec!["replay", trial_s];
        all.extend(&args);
        let o = intent(&all);
        assert_error(&o, &["the output is the input file"]);
        assert!(stdout(&o).is_empty());
    }
    let o = intent(&["replay", trial_s, "--out", out_s, "--json", out_s]);
    assert_error(&o, &["a.mcap", "--out and --json name the same file"]);
    assert_eq!(std::fs::read(&trial).unwrap(), before);
    // Unwritable --out or --json: the path is named, nothing is left.
    let o = intent(&[
        "replay",
        trial_s,
        "--out",
        d.join("t.mcap/a.mcap").to_str().unwrap(),
    ]);
    assert_error(&o, &["t.mcap/a.mcap", "Not a directory"]);
    let o = intent(&[
        "replay",
        trial_s,
        "--json",
        d.join("t.mcap/s.json").to_str().unwrap(),
    ]);
    assert_error(&o, &["t.mcap/s.json", "cannot create a temporary file"]);
    std::fs::create_dir(d.join("folder")).unwrap();
    let o = intent(&[
        "replay",
        trial_s,
        "--json",
        d.join("folder").to_str().unwrap(),
    ]);
    assert_error(&o, &["folder", "cannot rename the temporary file"]);
    let o = intent(&[
        "replay",
        trial_s,
        "--out",
        d.join("folder").to_str().unwrap(),
    ]);
    assert_error(&o, &["folder"]);
    assert_eq!(
        names(d),
        [
            "cut.mcap",
            "folder",
            "model.json",
            "notes.mcap",
            "t.mcap",
            "v2.json"
        ]
    );
    assert!(names(&d.join("folder")).is_empty());
}

#[test]
fn cli_7_demo_unwritable_output_folder_exits_1_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = d.join("file.txt");
    std::fs::write(&file, "x").unwrap();
    // The folder cannot be created (an existing file; below a file): the
    // experiment does not run, nothing is written.
    for out in [file.clone(), file.join("demo")] {
        let o = intent(&["demo", "--quick", "--out", out.to_str().unwrap()]);
        assert_error(
            &o,
            &["cannot create output folder", &out.display().to_string()],
        );
        assert!(stdout(&o).is_empty());
    }
    assert_eq!(names(d), ["file.txt"]);
    // A file inside the folder cannot be written (summary.json is a folder):
    // exit 1 naming it, after the experiment.
    let out = d.join("demo");
    std::fs::create_dir_all(out.join("summary.json")).unwrap();
    let o = intent(&["demo", "--quick", "--out", out.to_str().unwrap()]);
    assert_error(&o, &["cannot write", "summary.json"]);
    assert_eq!(names(&out), ["summary.json"]);
}

#[test]
fn cli_9_demo_set_naming_no_setting_or_a_bad_value_exits_1_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let out = out.to_str().unwrap();
    for (set, want) in [
        (
            "assistance.fixture_stifness=300",
            &[
                "no setting `assistance.fixture_stifness`",
                "fixture_stiffness",
            ][..],
        ),
        (
            "assistance.fixture_stiffness=stiff",
            &["assistance.fixture_stiffness", "invalid type"],
        ),
        (
            "assistance.force_limit=0",
            &["assistance.force_limit = 0 must be finite and > 0"],
        ),
    ] {
        let o = intent(&["demo", "--quick", "--out", out, "--set", set]);
        assert_error(&o, want);
    }
    // Checked before the experiment runs: nothing written.
    assert!(!dir.path().join("demo").exists());
    let o = intent(&["demo", "--quick", "--out", out, "--set", "no-equals-sign"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
}

/// A Python that is not there, or has no `intent_assist.study` (here: the
/// system's python3 without its site-packages), is an environment error:
/// exit 2, as a usage error, saying what to install; nothing runs.
#[test]
fn cli_10_study_without_the_python_runner_exits_2_saying_what_to_install() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let grid = d.join("grid.json");
    std::fs::write(&grid, r#"{"seeds": [1], "quick": true}"#).unwrap();
    let out = d.join("r.parquet");
    let study = |python: &Path| {
        Command::new(env!("CARGO_BIN_EXE_intent"))
            .args([
                "study",
                grid.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .env("INTENT_PYTHON", python)
            .output()
            .expect("the intent binary runs")
    };
    let o = study(&d.join("no-such-python"));
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    for want in [
        "intent: error: ",
        "no-such-python",
        "pip install 'intent-assist[study]'",
    ] {
        assert!(
            stderr(&o).contains(want),
            "{want:?} missing: {}",
            stderr(&o)
        );
    }
    // python3 -I -S: no site-packages, so neither the package nor dask.
    if Command::new("python3").arg("-V").output().is_ok() {
        let bare = d.join("bare-python");
        std::fs::write(&bare, "#!/bin/sh\nexec python3 -I -S \"$@\"\n").unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&bare, std::fs::Permissions::from_mode(0o755)).unwrap();
        }
        let o = study(&bare);
        assert_eq!(code(&o), 2, "{}", stderr(&o));
        for want in [
            "intent_assist.study",
            "dask.distributed",
            "pip install 'intent-assist[study]'",
        ] {
            assert!(
                stderr(&o).contains(want),
                "{want:?} missing: {}",
                stderr(&o)
            );
        }
    }
    assert!(!out.exists() && !d.join("r.parquet.parts").exists());
    let help = stdout(&intent(&["--help"]));
    assert!(help.contains("study"), "{help}");
    let help = stdout(&intent(&["study", "--help"]));
    for f in ["--out", "--scheduler", "--workers", "INTENT_PYTHON"] {
        assert!(help.contains(f), "study --help lacks {f}: {help}");
    }
}

/// `intent sim` runs the system of the model file: a model trained with
/// the field gate decides otherwise than one trained without, from the same
/// trial seed, and the output says which context decided.
#[test]
fn sim_runs_the_context_of_the_model_file_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let mut texts = Vec::new();
    for context in ["none", "gate"] {
        let model = dir.path().join(format!("{context}.json"));
        let o = intent(&[
            "train",
            "--sim",
            "--unassisted-trials",
            "16",
            "--assisted-trials",
            "4",
            "--windows-per-class",
            "100",
            "--context",
            context,
            "--out",
            model.to_str().unwrap(),
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let out = dir.path().join(format!("{context}.mcap"));
        let o = intent(&[
            "sim",
            "--seed",
            "3",
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let text = stdout(&o);
        let says = if context == "none" {
            "decision from velocity alone"
        } else {
            "decision from the model's scene context"
        };
        assert!(text.contains(says), "{text}");
        texts.push(
            text.lines()
                .filter(|l| l.starts_with("recognition:") || l.starts_with("trace digest:"))
                .map(str::to_owned)
                .collect::<Vec<_>>(),
        );
    }
    assert_eq!(texts[0].len(), 2);
    assert_ne!(texts[0], texts[1]);
}

/// The value of `key:` in `intent sim`'s output.
fn sim_line<'a>(text: &'a str, key: &str) -> &'a str {
    text.lines()
        .find_map(|l| l.strip_prefix(key))
        .map(str::trim)
        .unwrap_or_else(|| panic!("no {key} in {text}"))
}

/// One system: the demo writes the deployed system it measured as
/// model.json; `intent sim` with that file reruns any of its assisted and
/// oracle trials bit for bit (the trace digest of summary.json); `intent train --sim` with the demo's settings writes the
/// same file byte for byte.
#[test]
fn demo_model_reruns_its_trials_in_sim_and_train_reproduces_it() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let o = intent(&[
        "demo",
        "--quick",
        "--seed",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let model = out.join("model.json");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for (subject, trial) in [(0usize, 0usize), (2, 1)] {
        let s = &summary["assistance"]["subjects"][subject];
        let seed = s["trial_seeds"][trial].as_u64().unwrap();
        for (assist, condition) in [("on", "assisted"), ("oracle", "oracle")] {
            let log = dir.path().join(format!("{subject}-{trial}-{assist}.mcap"));
            let o = intent(&[
                "sim",
                "--model",
                model.to_str().unwrap(),
                "--subject",
                &(subject + 1).to_string(),
                "--seed",
                &seed.to_string(),
                "--assist",
                assist,
                "--out",
                log.to_str().unwrap(),
            ]);
            assert_eq!(code(&o), 0, "{}", stderr(&o));
            let text = stdout(&o);
            let digest = sim_line(&text, "trace digest:");
            assert_eq!(
                digest,
                s[condition]["digests"][trial].as_str().unwrap(),
                "subject {subject} trial {trial} {condition}"
            );
        }
    }
    let trained = dir.path().join("trained.json");
    let o = intent(&[
        "train",
        "--sim",
        "--seed",
        "5",
        "--unassisted-trials",
        "32",
        "--assisted-trials",
        "4",
        "--windows-per-class",
        "50",
        "--out",
        trained.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        std::fs::read(&trained).unwrap() == std::fs::read(&model).unwrap(),
        "intent train --sim with the quick demo's settings must write its model.json"
    );
}

/// `demo --seeds A..B` runs every seed of the range (both ends) and writes
/// one summary whose rows are those seeds' own summaries, and each seed's
/// files; the seed's row equals a single `--seed` run.
#[test]
fn demo_seed_range_writes_one_summary_with_a_row_per_seed() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("range");
    let o = intent(&[
        "demo",
        "--quick",
        "--seeds",
        "7..8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let all = read_json(&out.join("summary.json"));
    assert_eq!(all["seeds"], serde_json::json!([7, 8]));
    assert_eq!(all["rows"].as_array().unwrap().len(), 2);
    assert_eq!(all["targets_met"]["pairs"], 8);
    for seed in [7, 8] {
        let own = read_json(&out.join(format!("seed-{seed}/summary.json")));
        assert!(out.join(format!("seed-{seed}/model.json")).is_file());
        let row = &all["rows"][seed - 7];
        assert_eq!(row["online_accuracy"], own["online"]["accuracy"]);
        assert_eq!(
            row["time_reduction_pct"][2],
            own["assistance"]["subjects"][2]["time_reduction_pct"]
        );
    }
    let single = dir.path().join("single");
    let o = intent(&[
        "demo",
        "--quick",
        "--seed",
        "8",
        "--out",
        single.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert_eq!(
        read_json(&single.join("summary.json")),
        read_json(&out.join("seed-8/summary.json"))
    );
    assert_eq!(code(&intent(&["demo", "--seeds", "9..3"])), 2);
}

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `intent train --sim --unknown-rate R` stores a calibrated `unknown` rule
/// in the model file; a rate outside [0, 1) is refused, and nothing is
/// written. On recordings see
/// `train_unknown_rate_on_recordings_holds_out_the_windows_beyond_the_cap`.
#[test]
fn train_unknown_rate_stores_a_calibrated_rule() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("m.json");
    let base = [
        "train",
        "--sim",
        "--unassisted-trials",
        "16",
        "--assisted-trials",
        "2",
        "--windows-per-class",
        "40",
    ];
    let with = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        a.extend_from_slice(&["--out", out.to_str().unwrap()]);
        intent(&a)
    };
    let o = with(&["--unknown-rate", "1.5"]);
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("--unknown-rate"), "{}", stderr(&o));
    assert!(!out.exists());
    // A statistic without a rate is a usage error.
    let o = with(&["--unknown-statistic", "posterior-margin"]);
    assert_eq!(code(&o), 2, "{}", stderr(&o));
    assert!(!out.exists());
    let o = with(&[
        "--unknown-rate",
        "0.02",
        "--unknown-statistic",
        "best-log-likelihood-per-frame",
    ]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let model = intent::sim::model::IntentModel::load(&out).unwrap();
    let rule = model.recognizer.unknown.expect("a rule in the model file");
    assert_eq!(
        rule.statistic,
        intent::core::recognizer::UnknownStatistic::BestLogLikelihoodPerFrame
    );
    assert!(rule.threshold.is_finite());
    // Without --unknown-statistic: the deployed choice.
    let o = with(&["--unknown-rate", "0.02"]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let model = intent::sim::model::IntentModel::load(&out).unwrap();
    let rule = model.recognizer.unknown.expect("a rule in the model file");
    assert_eq!(
        rule.statistic,
        intent::sim::deploy::DEFAULT_UNKNOWN.statistic
    );
}

/// `intent train LOGS --unknown-rate R` calibrates the rule on the windows
/// beyond --windows-per-class and says so; with a cap that leaves no
/// window beyond it, it is refused naming the flag, and nothing is written.
#[test]
fn train_unknown_rate_on_recordings_holds_out_the_windows_beyond_the_cap() {
    let dir = tempfile::tempdir().unwrap();
    let trial = dir.path().join("t.mcap");
    let o = intent(&["sim", "--assist", "off", "--out", trial.to_str().unwrap()]);
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    let out = dir.path().join("m.json");
    let train = |cap: &str| {
        intent(&[
            "train",
            trial.to_str().unwrap(),
            "--windows-per-class",
            cap,
            "--unknown-rate",
            "0.1",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let o = train("1000000");
    assert_eq!(code(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("--windows-per-class"), "{}", stderr(&o));
    assert!(!out.exists());
    // One trial's stopping has about a dozen windows: a cap of 8 leaves
    // some of every class.
    let o = train("8");
    assert_eq!(code(&o), 0, "{}", stderr(&o));
    assert!(
        stdout(&o).contains("held out to calibrate the unknown rule")
            && stdout(&o).contains("unknown: a window whose goal_progress is below"),
        "{}",
        stdout(&o)
    );
    let model = intent::sim::model::IntentModel::load(&out).unwrap();
    let rule = model.recognizer.unknown.expect("a rule in the model file");
    assert_eq!(
        rule.statistic,
        intent::sim::deploy::DEFAULT_UNKNOWN.statistic
    );
    assert!(rule.threshold.is_finite());
}

/// The built-in model file with `rule` as its unknown rule (JSON as in the
/// model file; `None` removes any rule).
fn model_with_rule(dir: &Path, name: &str, rule: Option<serde_json::Value>) -> std::path::PathBuf {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/intent-system/data/builtin_model.json"),
    )
    .unwrap();
    let mut model: serde_json::Value = serde_json::from_str(&text).unwrap();
    let recognizer = model["recognizer"].as_object_mut().unwrap();
    match rule {
        Some(r) => recognizer.insert("unknown".into(), r),
        None => recognizer.remove("unknown"),
    };
    let path = dir.join(name);
    std::fs::write(&path, serde_json::to_string(&model).unwrap()).unwrap();
    path
}

/// With a model whose unknown rule fires on some windows, `replay` says
/// how long the decision was `unknown` in the text, the JSON summary
/// (`time_per_class_s.unknown`, `confusion.unknown`), the annotated
/// recogniser channel (decision 4 `unknown`, the statistic and the
/// threshold) and the timeline figure; without a rule the text has no
/// such line, the JSON says 0 and the channel is the simulator's.
#[test]
fn replay_reports_the_unknown_decision_in_text_json_mcap_and_figure() {
    const THRESHOLD: f64 = 0.9;
    let dir = tempfile::tempdir().unwrap();
    let trial = trial_file(dir.path(), "t.mcap", 5);
    let rule = model_with_rule(
        dir.path(),
        "rule.json",
        Some(serde_json::json!({"statistic": "posterior_margin", "threshold": THRESHOLD})),
    );
    let plain = model_with_rule(dir.path(), "plain.json", None);
    let run = |model: &Path, tag: &str| {
        let summary = dir.path().join(format!("{tag}-summary.json"));
        let annotated = dir.path().join(format!("{tag}.mcap"));
        let figure = dir.path().join(format!("{tag}.svg"));
        let o = intent(&[
            "replay",
            trial.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--json",
            summary.to_str().unwrap(),
            "--out",
            annotated.to_str().unwrap(),
            "--timeline-figure",
            figure.to_str().unwrap(),
        ]);
        assert_eq!(code(&o), 0, "{}", stderr(&o));
        let svg = std::fs::read_to_string(&figure).unwrap();
        (
            stdout(&o),
            read_summary(&summary),
            all_messages(&annotated).0,
            svg,
        )
    };

    let (text, s, messages, svg) = run(&rule, "rule");
    let line = text
        .lines()
        .find(|l| l.starts_with("unknown:"))
        .unwrap_or_else(|| panic!("no unknown line: {text}"));
    assert!(line.contains("posterior_margin below 0.9"), "{line}");
    assert!(text.contains(" unknown undecided"), "{text}");
    assert!(
        text.lines()
            .any(|l| l.starts_with("figure:") && l.contains("rule.svg") && l.contains("threshold")),
        "{text}"
    );
    let per_class = s["time_per_class_s"].as_object().unwrap();
    let unknown_s = per_class["unknown"].as_f64().unwrap();
    assert!(unknown_s > 0.0, "{s}");
    let total: f64 = per_class.values().map(|v| v.as_f64().unwrap()).sum();
    assert!((total - s["duration_s"].as_f64().unwrap()).abs() < 1e-9);
    let recogniser: Vec<serde_json::Value> = messages
        .iter()
        .filter(|m| m.0 == "/intent/replay/recogniser")
        .map(|m| serde_json::from_slice(&m.5).unwrap())
        .collect();
    let unknown: Vec<&serde_json::Value> =
        recogniser.iter().filter(|m| m["decision"] == 4).collect();
    assert!(!unknown.is_empty());
    assert!(unknown.iter().all(|m| m["decision_name"] == "unknown"));
    // 100 Hz samples: the JSON time is their count times 0.01 s.
    assert!((unknown.len() as f64 * 0.01 - unknown_s).abs() < 1e-9);
    assert!(recogniser
        .iter()
        .all(|m| m["unknown_threshold"].as_f64() == Some(THRESHOLD)));
    let stats: Vec<f64> = recogniser
        .iter()
        .filter_map(|m| m["unknown_statistic"].as_f64())
        .collect();
    assert!(stats.len() > recogniser.len() / 2);
    assert!(stats.iter().all(|v| (0.0..=1.0).contains(v)));
    assert!(stats.iter().any(|&v| v < THRESHOLD));
    // Labelled unknown samples are in the confusion's own column and count
    // as decided (wrong) in the accuracy.
    let c = &s["confusion"];
    let sum = |v: &serde_json::Value| -> u64 {
        v.as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_u64().unwrap())
            .sum()
    };
    let counts = c["counts"].as_array().unwrap();
    let in_matrix: u64 = counts.iter().map(sum).sum();
    let correct: u64 = (0..4).map(|i| counts[i][i].as_u64().unwrap()).sum();
    let labelled_unknown = sum(&c["unknown"]);
    assert!(labelled_unknown > 0);
    let accuracy = s["accuracy"].as_f64().unwrap();
    assert_eq!(
        accuracy,
        correct as f64 / (in_matrix + labelled_unknown) as f64
    );
    for want in [
        "posterior following",
        "posterior stopping",
        "decision unknown",
        "unknown statistic: posterior margin",
        "threshold 0.9000",
    ] {
        assert!(svg.contains(want), "the figure lacks {want:?}");
    }

    let (text, s, messages, svg) = run(&plain, "plain");
    assert!(!text.lines().any(|l| l.starts_with("unknown:")), "{text}");
    assert!(!text.contains(" unknown undecided"), "{text}");
    assert_eq!(s["time_per_class_s"]["unknown"], 0.0);
    assert!(sum(&s["confusion"]["unknown"]) == 0);
    let recogniser: Vec<serde_json::Value> = messages
        .iter()
        .filter(|m| m.0 == "/intent/replay/recogniser")
        .map(|m| serde_json::from_slice(&m.5).unwrap())
        .collect();
    assert!(recogniser
        .iter()
        .all(|m| m.get("unknown_statistic").is_none() && m["decision"] != 4));
    assert!(svg.contains("posterior following") && svg.contains("no unknown rule"));
    assert!(!svg.contains("threshold"));

    // A figure path that is neither .svg nor .png is refused before
    // anything is read or written.
    let bad = dir.path().join("figure.pdf");
    let o = intent(&[
        "replay",
        trial.to_str().unwrap(),
        "--timeline-figure",
        bad.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), 1);
    assert!(stderr(&o).contains(".svg or .png"), "{}", stderr(&o));
    assert!(!bad.exists());
    assert!(hidden_files(dir.path()).is_empty());
}

/// A build without the feature `live` says how to get `intent live`,
/// whatever the arguments, instead of "unrecognized subcommand".
#[cfg(not(feature = "live"))]
#[test]
fn live_without_the_feature_says_how_to_build_it() {
    for args in [
        &["live"][..],
        &["live", "--scene", "s.json", "--max-force", "1"],
    ] {
        let o = intent(args);
        assert_eq!(code(&o), 2, "{}", stderr(&o));
        assert!(
            stderr(&o).contains("cargo build --release --features live"),
            "{}",
            stderr(&o)
        );
    }
}
