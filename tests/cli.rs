//! Process tests of the `intent` binary: exit codes (0 ok, 1 error, 2 usage,
//! 3 finished with warnings), stdout and the `--json` keys.

use std::path::Path;
use std::process::{Command, Output};

use super::log::{data_dir, expected_counts, files};

fn intent(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_intent"))
        .args(args)
        .output()
        .expect("the intent binary runs")
}

fn code(o: &Output) -> i32 {
    o.status.code().expect("exited normally")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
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
