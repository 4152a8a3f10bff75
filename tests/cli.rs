//! Process tests of the `intent` binary: exit codes (0 ok, 1 error, 2 usage,
//! 3 finished with warnings), stdout and the `--json` keys.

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
type Msg = (String, u16, u32, u64, u64, Vec<u8>);

fn all_messages(path: &Path) -> (Vec<Msg>, intent::log::ReadReport) {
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
const REPLAY_KEYS: [&str; 11] = [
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

    let s = read_summary(&summary);
    assert_eq!(s["samples"], live.len());
    assert_eq!(s["topic"], "/intent/device");
    assert_eq!(s["messages_read"], original.len());
    assert_eq!(s["truncated"], false);
    assert!(s["warnings"].as_array().unwrap().is_empty());
    let confusion = &s["confusion"]["counts"];
    let decided: u64 = confusion
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|r| r.as_array().unwrap().iter().map(|n| n.as_u64().unwrap()))
        .sum();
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
    // One trial may hold no window of some class: then training says so.
    if code(&o) == 0 {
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
            stderr(&o).contains("has no training window"),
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
        &["train", "--out", "m.json"],
        &["train", "a.mcap", "--sim", "--out", "m.json"],
        &["train", "--sim"],
        &["train", "a.mcap", "--trials", "3", "--out", "m.json"],
        &["train", "--sim", "--codebook", "0", "--out", "m.json"],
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
                "--trials",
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

#[test]
fn train_sim_writes_a_loadable_versioned_model() {
    let dir = tempfile::tempdir().unwrap();
    let model = dir.path().join("m.json");
    let o = intent(&[
        "train",
        "--sim",
        "--trials",
        "4",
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
