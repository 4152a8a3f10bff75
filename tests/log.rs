//! The MCAP log layer: linear reading and faults on the shared sample files,
//! CDR decoding against the Python `mcap-ros2-support` writer, resampling,
//! trial recording round trip and the annotated copy.
//!
//! Independent references: the conformance suite's `.json` record lists, the
//! `mcap` crate's own `MessageStream` and `Summary`, fixtures written by
//! `tests/data/make_cdr_fixtures.py`, and hand-computed values.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use intent::log::{
    self, cdr, own, read_log, resample, CountOnly, FaultKind, LogError, LogVisitor, MessageRef,
    SourceKind, StreamOptions, TimeBase,
};
use intent::sim::record::{self, Circle, TrialLog, TrialSample, TrialScene};
use proptest::prelude::*;

/// The shared sample data (public MCAP files no one here wrote): the folder
/// named by `INTENT_SHARED_DATA`, else `shared/data/mcap` beside the
/// repository or one level further up, else `/work/shared/data/mcap`. The
/// tests fail loudly if none exists.
pub fn data_dir() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut candidates: Vec<PathBuf> = Vec::new();
    if let Some(dir) = std::env::var_os("INTENT_SHARED_DATA") {
        candidates.push(PathBuf::from(dir));
    }
    candidates.push(root.join("../shared/data/mcap"));
    candidates.push(root.join("../../shared/data/mcap"));
    candidates.push(PathBuf::from("/work/shared/data/mcap"));
    match candidates.iter().find(|d| d.join("SOURCES.md").is_file()) {
        Some(dir) => dir.clone(),
        None => panic!(
            "shared MCAP sample data not found (looked in {candidates:?}); set INTENT_SHARED_DATA to the folder holding SOURCES.md"
        ),
    }
}

/// Files with the given extension in a folder (recursively), sorted.
pub fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let p = entry.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|e| e == ext) {
                out.push(p);
            }
        }
    }
    out.sort();
    assert!(!out.is_empty(), "no .{ext} files in {}", dir.display());
    out
}

/// Message counts per channel id from a conformance `.json` expectation.
pub fn expected_counts(json: &Path) -> BTreeMap<u16, u64> {
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap();
    let mut out = BTreeMap::new();
    for r in v["records"].as_array().unwrap() {
        if r["type"] == "Message" {
            let fields = r["fields"].as_array().unwrap();
            let ch = fields.iter().find(|f| f[0] == "channel_id").unwrap()[1]
                .as_str()
                .unwrap()
                .parse::<u16>()
                .unwrap();
            *out.entry(ch).or_insert(0) += 1;
        }
    }
    out
}

/// Messages the `mcap` crate's own streaming reader yields before it stops.
fn mcap_crate_count(path: &Path) -> u64 {
    let bytes = std::fs::read(path).unwrap();
    let mut n = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        if m.is_err() {
            break;
        }
        n += 1;
    }
    n
}

#[test]
fn conformance_files_read_cleanly_with_expected_counts() {
    for path in files(&data_dir().join("conformance"), "mcap") {
        let report = read_log(&path, &mut CountOnly).unwrap();
        assert!(
            report.faults.is_empty(),
            "{}: {:?}",
            path.display(),
            report.faults
        );
        let want = expected_counts(&path.with_extension("json"));
        let got: BTreeMap<u16, u64> = report
            .channels
            .values()
            .filter(|c| c.messages > 0)
            .map(|c| (c.id, c.messages))
            .collect();
        assert_eq!(got, want, "{}", path.display());
        assert_eq!(report.messages, want.values().sum::<u64>());
    }
}

fn invalid(name: &str) -> PathBuf {
    data_dir().join("invalid").join(name)
}

#[test]
fn bad_chunk_crc_drops_the_chunk_and_names_its_offset() {
    let path = invalid("TenMessages-ch-chx-mx-st-sum.bad-chunk-crc.mcap");
    let report = read_log(&path, &mut CountOnly).unwrap();
    // The summary is intact here: its chunk index says where the chunk is.
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::read::Summary::read(&bytes).unwrap().unwrap();
    let chunk_offset = summary.chunk_indexes[0].chunk_start_offset;
    let f = &report.faults[0];
    assert!(matches!(f.kind, FaultKind::BadChunkCrc { .. }), "{f:?}");
    assert_eq!(f.offset, chunk_offset);
    assert_eq!((f.messages_before, f.messages_dropped), (0, Some(10)));
    assert_eq!(report.messages, 0);
    // The flipped byte also breaks the data section CRC.
    assert!(report
        .faults
        .iter()
        .any(|f| matches!(f.kind, FaultKind::BadDataCrc { .. })));
    assert!(f
        .to_string()
        .contains(&format!("bad CRC in chunk at byte {chunk_offset}")));
    assert!(!report.truncated());
}

#[test]
fn truncated_files_keep_what_came_before() {
    // (file, messages delivered, recovered from an unfinished chunk,
    //  agrees with the mcap crate's MessageStream)
    let cases = [
        (
            "TenMessages-ch-chx-mx-st-sum.truncated-mid-chunk.mcap",
            4,
            4,
            true,
        ),
        (
            "TenMessages-ch-chx-mx-st-sum.truncated-after-chunk.mcap",
            10,
            0,
            true,
        ),
        ("cmd_vel_only.truncated-in-zstd-chunk.mcap", 0, 0, true),
        // The crate gives up on the unclosed chunk; its records are complete.
        ("TenMessages-ch.chunk-not-closed.mcap", 10, 10, false),
    ];
    for (name, messages, recovered, agrees) in cases {
        let path = invalid(name);
        let report = read_log(&path, &mut CountOnly).unwrap();
        assert!(report.truncated(), "{name}: {:?}", report.faults);
        let f = report.faults.last().unwrap();
        assert!(f.stopped);
        assert_eq!(report.messages, messages, "{name}");
        assert_eq!(f.recovered_unverified, recovered, "{name}");
        assert_eq!(f.messages_before, messages);
        assert!(
            f.to_string()
                .starts_with(&format!("truncated after {messages} messages")),
            "{f}"
        );
        assert_eq!(mcap_crate_count(&path) == messages, agrees, "{name}");
    }
    let zstd = read_log(
        &invalid("cmd_vel_only.truncated-in-zstd-chunk.mcap"),
        &mut CountOnly,
    )
    .unwrap();
    assert!(zstd.faults[0].to_string().contains("zstd-compressed chunk"));
}

#[test]
fn bad_end_magic_keeps_every_message() {
    let path = invalid("TenMessages.bad-end-magic.mcap");
    let report = read_log(&path, &mut CountOnly).unwrap();
    assert_eq!(report.messages, 10);
    assert_eq!(mcap_crate_count(&path), 10);
    assert_eq!(report.faults.len(), 1);
    assert_eq!(report.faults[0].kind, FaultKind::BadEndMagic);
    assert_eq!(report.faults[0].offset, report.file_len - 8);
}

#[test]
fn every_prefix_of_a_file_reads_without_panic() {
    // Truncation at every byte: never a panic, never more messages than the
    // whole file, never fewer than at a shorter cut of an uncompressed file.
    let whole = data_dir().join("conformance/TenMessages-ch-chx-mx-st-sum.mcap");
    let bytes = std::fs::read(&whole).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("cut.mcap");
    let mut last = 0;
    for n in 0..bytes.len() {
        std::fs::write(&cut, &bytes[..n]).unwrap();
        match read_log(&cut, &mut CountOnly) {
            Err(LogError::NotMcap { .. }) => assert!(n < 8),
            Err(e) => panic!("cut at {n}: {e}"),
            Ok(r) => {
                assert!(r.damaged(), "cut at {n} not reported");
                assert!(r.messages <= 10 && r.messages >= last, "cut at {n}");
                last = r.messages;
            }
        }
    }
    assert_eq!(last, 10);
}

#[test]
fn flipped_bytes_never_panic() {
    let whole = data_dir().join("replay_testing/cmd_vel_only.mcap");
    let bytes = std::fs::read(&whole).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("flip.mcap");
    for i in (8..bytes.len()).step_by(7) {
        let mut b = bytes.clone();
        b[i] ^= 0x5a;
        std::fs::write(&p, &b).unwrap();
        let r = read_log(&p, &mut CountOnly).unwrap();
        assert!(r.messages <= 51);
        let _ = log::read_stream(&p, &StreamOptions::default());
    }
}

#[test]
fn not_mcap_files_are_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    for (name, content) in [
        ("empty.mcap", &b""[..]),
        ("short.mcap", b"\x89MC"),
        ("text.mcap", b"hello, this is not an MCAP file\n"),
    ] {
        let p = dir.path().join(name);
        std::fs::write(&p, content).unwrap();
        let e = read_log(&p, &mut CountOnly).unwrap_err();
        assert!(matches!(e, LogError::NotMcap { .. }), "{e}");
        let text = e.to_string();
        assert!(
            text.contains(name) && text.contains("not an MCAP file"),
            "{text}"
        );
    }
    let e = read_log(&dir.path().join("missing.mcap"), &mut CountOnly).unwrap_err();
    assert!(matches!(e, LogError::Io { .. }));
}

fn ros2_files() -> Vec<PathBuf> {
    let d = data_dir();
    let mut all = files(&d.join("replay_testing"), "mcap");
    all.extend(files(&d.join("rosbag2"), "mcap"));
    all.extend(files(&d.join("synthetic"), "mcap"));
    all
}

#[test]
fn ros2_samples_read_cleanly_and_geometry_topics_give_streams() {
    let mut streams = 0;
    for path in ros2_files() {
        let report = read_log(&path, &mut CountOnly).unwrap();
        assert!(
            report.faults.is_empty(),
            "{}: {:?}",
            path.display(),
            report.faults
        );
        assert_eq!(
            report.messages,
            mcap_crate_count(&path),
            "{}",
            path.display()
        );
        let summary = log::read_summary(&path).unwrap();
        assert_eq!(summary.messages, Some(report.messages));
        for c in log::candidates(&report) {
            let options = StreamOptions {
                topic: Some(c.topic.clone()),
                ..StreamOptions::default()
            };
            let s = log::read_stream(&path, &options).unwrap();
            assert_eq!(s.messages_used, c.messages, "{}", c.topic);
            assert!(s.samples() > 0, "{}: {}", path.display(), c.topic);
            assert_eq!(s.decode_errors, 0);
            streams += 1;
        }
    }
    // cmd_vel_only (1) + cmd_vel_only_2 (2) + synthetic device (3) + scene file (0).
    assert_eq!(streams, 6);
}

#[test]
fn ambiguous_and_missing_topics_list_the_candidates() {
    let d = data_dir();
    let e = log::read_stream(
        &d.join("replay_testing/cmd_vel_only_2.mcap"),
        &StreamOptions::default(),
    )
    .unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, LogError::Ambiguous { .. }));
    assert!(
        text.contains("/scaled/cmd_vel") && text.contains("/vehicle/cmd_vel"),
        "{text}"
    );

    let one = log::read_stream(
        &d.join("replay_testing/cmd_vel_only.mcap"),
        &StreamOptions::default(),
    )
    .unwrap();
    assert_eq!(one.source.topic, "/vehicle/cmd_vel");
    assert_eq!(one.source.kind, SourceKind::TwistStamped);
    assert_eq!(one.time_base, TimeBase::HeaderStamp);

    let missing = StreamOptions {
        topic: Some("/nope".into()),
        ..StreamOptions::default()
    };
    let e = log::read_stream(&d.join("replay_testing/cmd_vel_only.mcap"), &missing).unwrap_err();
    assert!(matches!(e, LogError::TopicNotFound { .. }));
    assert!(e.to_string().contains("/vehicle/cmd_vel"));

    let talker = d.join("rosbag2/talker/talker.mcap");
    let e = log::read_stream(&talker, &StreamOptions::default()).unwrap_err();
    assert!(matches!(e, LogError::NoSource { .. }));
    assert!(e.to_string().contains("std_msgs/msg/String"));
    let wrong = StreamOptions {
        topic: Some("/topic".into()),
        ..StreamOptions::default()
    };
    let e = log::read_stream(&talker, &wrong).unwrap_err();
    assert!(matches!(e, LogError::UnsupportedTopic { .. }), "{e}");
}

/// Decoded (stamp ns, xyz) of every message on a topic, with the decoder
/// that the CDR fixture tests check against the Python writer.
pub(super) fn decoded(path: &Path, topic: &str) -> Vec<(i64, [f64; 3])> {
    struct V<'a>(&'a str, Vec<(i64, [f64; 3])>);
    impl LogVisitor for V<'_> {
        fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
            if m.channel.topic == self.0 {
                let (h, v) = if let Ok(p) = cdr::decode_twist_stamped(m.data) {
                    (p.header, p.linear)
                } else {
                    let p = cdr::decode_pose_stamped(m.data).unwrap();
                    (p.header, p.position)
                };
                self.1.push((h.stamp_ns(), v));
            }
            Ok(())
        }
    }
    let mut v = V(topic, Vec::new());
    read_log(path, &mut v).unwrap();
    v.1
}

#[test]
fn synthetic_streams_match_the_messages_at_grid_points() {
    let path = data_dir().join("synthetic/synthetic_device_ros2_lz4.mcap");
    let opts = |t: &str| StreamOptions {
        topic: Some(t.into()),
        ..StreamOptions::default()
    };
    // Twist at 100 Hz with stamps on the 10 ms grid: the stream is the
    // messages' x-y, sample for sample.
    let twist = log::read_stream(&path, &opts("/device/twist")).unwrap();
    let raw = decoded(&path, "/device/twist");
    assert_eq!(twist.segments.len(), 1);
    let seg = &twist.segments[0];
    assert_eq!(seg.len(), raw.len());
    for (v, r) in seg.velocity.iter().zip(&raw) {
        assert_eq!(*v, [r.1[0], r.1[1]]);
    }
    // Pose: velocity by central differences of the positions, by hand.
    let pose = log::read_stream(&path, &opts("/device/pose")).unwrap();
    let raw = decoded(&path, "/device/pose");
    let seg = &pose.segments[0];
    let h = 0.01;
    for i in 1..raw.len() - 1 {
        let want = [
            (raw[i + 1].1[0] - raw[i - 1].1[0]) / (2.0 * h),
            (raw[i + 1].1[1] - raw[i - 1].1[1]) / (2.0 * h),
        ];
        assert_eq!(seg.velocity[i], want, "sample {i}");
    }
    assert_eq!(
        seg.position.as_ref().unwrap()[5],
        [raw[5].1[0], raw[5].1[1]]
    );
    // Millimetres: the same log read as mm is 1000 times smaller.
    let mm = log::read_stream(
        &path,
        &StreamOptions {
            scale: log::Units::Millimetres.scale(),
            ..opts("/device/twist")
        },
    )
    .unwrap();
    let (a, b) = (twist.segments[0].velocity[50], mm.segments[0].velocity[50]);
    assert_eq!([a[0] * 1e-3, a[1] * 1e-3], b);
}

// ---------------------------------------------------------------- CDR

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

#[test]
fn cdr_matches_the_python_writer_for_every_frame_id_length() {
    let expected: serde_json::Value =
        serde_json::from_slice(&std::fs::read(fixture("cdr_expected.json")).unwrap()).unwrap();
    struct Collect(Vec<(String, Vec<u8>)>);
    impl LogVisitor for Collect {
        fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
            self.0.push((m.channel.topic.clone(), m.data.to_vec()));
            Ok(())
        }
    }
    for (file, endian) in [
        ("cdr_le.mcap", cdr::Endian::Little),
        ("cdr_be.mcap", cdr::Endian::Big),
    ] {
        let mut c = Collect(Vec::new());
        let report = read_log(&fixture(file), &mut c).unwrap();
        let rows = expected[file].as_array().unwrap();
        assert_eq!(c.0.len(), rows.len());
        let mut lengths = std::collections::BTreeSet::new();
        for ((topic, data), row) in c.0.iter().zip(rows) {
            assert_eq!(topic, row["topic"].as_str().unwrap());
            assert_eq!(cdr::endian(data).unwrap(), endian);
            let (header, floats): (cdr::Header<'_>, Vec<f64>) = match row["type"].as_str().unwrap()
            {
                "geometry_msgs/msg/PoseStamped" => {
                    let p = cdr::decode_pose_stamped(data).unwrap();
                    (
                        p.header,
                        p.position.iter().chain(&p.orientation).copied().collect(),
                    )
                }
                "geometry_msgs/msg/TwistStamped" => {
                    let p = cdr::decode_twist_stamped(data).unwrap();
                    (
                        p.header,
                        p.linear.iter().chain(&p.angular).copied().collect(),
                    )
                }
                "geometry_msgs/msg/Vector3Stamped" => {
                    let p = cdr::decode_vector3_stamped(data).unwrap();
                    (p.header, p.vector.to_vec())
                }
                other => panic!("unexpected type {other}"),
            };
            assert_eq!(header.frame_id, row["frame_id"].as_str().unwrap());
            assert_eq!(i64::from(header.sec), row["sec"].as_i64().unwrap());
            assert_eq!(u64::from(header.nanosec), row["nanosec"].as_u64().unwrap());
            let want: Vec<f64> = row["floats"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| s.as_str().unwrap().parse::<f64>().unwrap())
                .collect();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&floats), bits(&want), "{file} seq {}", row["sequence"]);
            lengths.insert(header.frame_id.len());
        }
        assert_eq!(lengths, (0..=16).collect(), "{file}");
        // The stream layer chooses among the three fixture topics only by name.
        assert_eq!(log::candidates(&report).len(), 3);
    }
}

#[test]
fn cdr_rejects_every_truncation_and_foreign_encapsulations() {
    let bytes = std::fs::read(fixture("cdr_le.mcap")).unwrap();
    let mut payloads = Vec::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        payloads.push((m.channel.topic.clone(), m.data.to_vec()));
    }
    for (topic, data) in &payloads {
        let decode = |d: &[u8]| match topic.as_str() {
            "/fixture/pose" => cdr::decode_pose_stamped(d).map(drop),
            "/fixture/twist" => cdr::decode_twist_stamped(d).map(drop),
            _ => cdr::decode_vector3_stamped(d).map(drop),
        };
        assert!(decode(data).is_ok());
        // Every cut that loses a field is an error (the writer adds no padding
        // after the last float64).
        for n in 0..data.len() {
            assert!(decode(&data[..n]).is_err(), "{topic} cut at {n}");
        }
        let mut pl = data.clone();
        pl[1] = 0x03; // PL_CDR_LE
        assert_eq!(
            decode(&pl),
            Err(cdr::CdrError::UnsupportedEncapsulation([0, 3]))
        );
    }
}

proptest! {
    #[test]
    fn cdr_never_panics_on_random_bytes(data in proptest::collection::vec(any::<u8>(), 0..128)) {
        let _ = cdr::decode_pose_stamped(&data);
        let _ = cdr::decode_twist_stamped(&data);
        let _ = cdr::decode_vector3_stamped(&data);
    }
}

// ---------------------------------------------------------------- resampling

#[test]
fn grid_gaps_interpolation_and_hold_by_hand() {
    assert_eq!(
        resample::grid(0, 30_000_000, 100.0),
        vec![0, 10_000_000, 20_000_000, 30_000_000]
    );
    // Step 10 ns: 5, then 15 is past the end.
    assert_eq!(resample::grid(5, 14, 1e8), vec![5]);
    assert_eq!(
        resample::split_at_gaps(&[0, 10, 20, 200, 210, 500], 100),
        vec![0..3, 3..5, 5..6]
    );
    // Values 0 at t=0, 10 at t=10, 30 at t=20: at 5 → 5, at 15 → 20.
    let v = resample::interpolate(&[0, 10, 20], &[[0.0], [10.0], [30.0]], &[0, 5, 10, 15, 20]);
    assert_eq!(v, vec![[0.0], [5.0], [10.0], [20.0], [30.0]]);
    assert_eq!(
        resample::hold(&[10, 20], &[1u8, 2], &[0, 10, 15, 20, 99]),
        vec![None, Some(1), Some(1), Some(2), Some(2)]
    );
}

#[test]
fn central_differences_are_exact_for_quadratics() {
    // p(t) = (t², 3t) on a 0.01 s grid: v = (2t, 3) inside (exact for a
    // quadratic); one-sided at the ends: (t0 + t1, 3).
    let h = 0.01;
    let p: Vec<[f64; 2]> = (0..6)
        .map(|k| k as f64 * h)
        .map(|t| [t * t, 3.0 * t])
        .collect();
    let v = resample::central_difference(&p, h);
    /// Rounding of a few operations on values of order 1.
    const TOL: f64 = 1e-12;
    for (k, vk) in v.iter().enumerate().take(5).skip(1) {
        assert!((vk[0] - 2.0 * k as f64 * h).abs() < TOL && (vk[1] - 3.0).abs() < TOL);
    }
    assert!((v[0][0] - h).abs() < TOL);
    assert!(resample::central_difference(&p[..1], h).is_empty());
}

proptest! {
    #[test]
    fn interpolation_stays_between_neighbours(
        steps in proptest::collection::vec(1i64..5_000_000, 2..40),
        values in proptest::collection::vec(-10.0f64..10.0, 41),
    ) {
        let mut t = vec![0i64];
        for s in &steps { t.push(t.last().unwrap() + s); }
        let v: Vec<[f64; 1]> = t.iter().enumerate().map(|(i, _)| [values[i]]).collect();
        let grid = resample::grid(t[0], *t.last().unwrap(), 1000.0);
        let out = resample::interpolate(&t, &v, &grid);
        for (g, o) in grid.iter().zip(&out) {
            let i = t.partition_point(|x| x <= g).saturating_sub(1);
            let j = (i + 1).min(t.len() - 1);
            let (lo, hi) = (v[i][0].min(v[j][0]), v[i][0].max(v[j][0]));
            prop_assert!(o[0] >= lo - 1e-12 && o[0] <= hi + 1e-12);
        }
    }
}

// ---------------------------------------------------------------- recording

/// A small trial: 1 kHz samples along x with a 0.3 s pause in the log,
/// labels changing every 100 samples, a −∞ log-likelihood now and then.
fn trial(n: usize) -> TrialLog {
    let scene = TrialScene {
        path: vec![[0.0, 0.0], [0.05, 0.01], [0.1, 0.0]],
        targets: vec![
            Circle {
                name: "object".into(),
                centre: [0.0, 0.0],
                radius: 0.01,
            },
            Circle {
                name: "destination".into(),
                centre: [0.1, 0.0],
                radius: 0.015,
            },
        ],
        obstacles: vec![Circle {
            name: "obstacle".into(),
            centre: [0.05, 0.005],
            radius: 0.01,
        }],
        end_effector_radius: 0.004,
    };
    let samples = (0..n)
        .map(|i| {
            // A 0.3 s hole in the samples after i = 500.
            let t = if i < 500 {
                i as f64 * 1e-3
            } else {
                i as f64 * 1e-3 + 0.3
            };
            let x = 0.02 * t + 1e-3 * (7.0 * t).sin();
            TrialSample {
                t,
                position: [x, 0.001 * t * t],
                velocity: [0.02 + 7e-3 * (7.0 * t).cos(), 0.002 * t],
                force: [0.1 * (i % 7) as f64, -0.25],
                label: ((i / 100) % 4) as u8,
                // Decision 4 is `unknown` (the model's unknown rule).
                decision: (i >= 20).then_some((i / 130) % 5),
                posterior: [0.1, 0.2, 0.3, 0.4],
                log_likelihood: [-1.5, f64::NEG_INFINITY, -(i as f64) / 3.0, -1e-300],
            }
        })
        .collect();
    TrialLog { scene, samples }
}

#[test]
fn trial_round_trip_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trial.mcap");
    let log = trial(1200);
    record::write_trial_file(&path, &log).unwrap();
    let (back, report) = own::read_trial_log(&path).unwrap();
    assert!(report.faults.is_empty());
    assert_eq!(back, log);
    // For tests/data/check_json_schemas.py (schema validation in Python).
    if let Some(keep) = std::env::var_os("INTENT_KEEP_TRIAL") {
        std::fs::copy(&path, keep).unwrap();
    }
    // Small chunks, all checked.
    assert!(report.chunks > 3, "{} chunks", report.chunks);
    assert_eq!(report.compressions.iter().collect::<Vec<_>>(), vec!["zstd"]);
    // Only the trial file is left in the folder (no temporary file).
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn trial_stream_resamples_to_100_hz_with_labels_and_gap() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trial.mcap");
    let log = trial(1200);
    record::write_trial_file(&path, &log).unwrap();
    let s = log::read_stream(&path, &StreamOptions::default()).unwrap();
    assert_eq!(s.source.kind, SourceKind::DeviceState);
    assert_eq!(s.time_base, TimeBase::LogTime);
    assert_eq!(s.segments.len(), 2);
    assert_eq!(s.gaps.len(), 1);
    assert!((s.gaps[0].start_s - 0.499).abs() < 1e-9 && (s.gaps[0].end_s - 0.8).abs() < 1e-9);
    // Grid points fall on samples (every 10th): values are the samples'.
    for (seg, first) in s.segments.iter().zip([0usize, 500]) {
        let labels = seg.labels.as_ref().unwrap();
        let pos = seg.position.as_ref().unwrap();
        for k in 0..seg.len() {
            let x = &log.samples[first + 10 * k];
            assert_eq!(seg.velocity[k], x.velocity, "k {k}");
            assert_eq!(pos[k], x.position);
            assert_eq!(labels[k], Some(x.label));
        }
    }
    assert_eq!(s.segments[0].len(), 50);
    assert_eq!(s.segments[1].len(), 70);
    assert!(s.warnings.iter().any(|w| w.contains("gaps")));
}

#[test]
fn invalid_trials_are_refused_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    let mut log = trial(10);
    log.samples[3].position[1] = f64::NAN;
    let e = record::write_trial_file(&path, &log).unwrap_err();
    assert!(e.to_string().contains("sample 3"), "{e}");
    let mut log = trial(10);
    log.samples[4].label = 4;
    assert!(record::write_trial_file(&path, &log).is_err());
    let mut log = trial(30);
    log.samples[25].decision = Some(5);
    let e = record::write_trial_file(&path, &log).unwrap_err();
    assert!(e.to_string().contains("sample 25"), "{e}");
    let mut log = trial(10);
    log.samples[5].t = 0.0;
    assert!(record::write_trial_file(&path, &log).is_err());
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// The task channel of [`trial`]'s samples with servo steps of 0.25 ms
/// (four per 1 ms sample, none in the 0.3 s hole), goals acquired counting
/// up every 250 steps, values that need all 17 digits.
fn task_with_servo(log: &TrialLog) -> Vec<record::TaskSample> {
    let dt = 2.5e-4;
    let mut n = 0usize;
    log.samples
        .iter()
        .map(|s| record::TaskSample {
            t: s.t,
            segment: 0,
            progress: 0.1 * s.t,
            reference: [1.0, 0.0],
            servo: (0..4)
                .map(|j| {
                    n += 1;
                    let t = s.t + j as f64 * dt;
                    record::ServoStep {
                        t,
                        dt,
                        position: [s.position[0] + 1e-7 * j as f64, s.position[1] / 3.0],
                        velocity: [s.velocity[0], -s.velocity[1] * 7.0],
                        goals_acquired: n / 250,
                        force: [(t * 11.0).sin() / 3.0, -0.1 / 7.0],
                    }
                })
                .collect(),
        })
        .collect()
}

#[test]
fn servo_channel_round_trips_exactly_and_leaves_the_other_channels_alone() {
    let dir = tempfile::tempdir().unwrap();
    let log = trial(1200);
    let task = task_with_servo(&log);
    let plain = dir.path().join("plain.mcap");
    let path = dir.path().join("servo.mcap");
    record::write_trial_file(&plain, &log).unwrap();
    record::write_trial_file_with_task(&path, &log, &task).unwrap();
    // For tests/data/check_json_schemas.py (schema validation in Python).
    if let Some(keep) = std::env::var_os("INTENT_KEEP_SERVO_TRIAL") {
        std::fs::copy(&path, keep).unwrap();
    }

    let channels = own::read_scene_channels(&path).unwrap();
    assert_eq!(channels.servo_fault, None);
    let want: Vec<&record::ServoStep> = task.iter().flat_map(|k| &k.servo).collect();
    assert_eq!(channels.servo.len(), want.len());
    for (i, ((t_ns, m), w)) in channels.servo.iter().zip(&want).enumerate() {
        assert_eq!(*t_ns, (w.t * 1e9).round() as u64, "log time of step {i}");
        let got = [
            m.t,
            m.dt,
            m.position.x,
            m.position.y,
            m.velocity.x,
            m.velocity.y,
            m.force.x,
            m.force.y,
        ];
        let expected = [
            w.t,
            w.dt,
            w.position[0],
            w.position[1],
            w.velocity[0],
            w.velocity[1],
            w.force[0],
            w.force[1],
        ];
        assert_eq!(
            got.map(f64::to_bits),
            expected.map(f64::to_bits),
            "step {i}"
        );
        assert_eq!(m.goals_acquired, w.goals_acquired, "step {i}");
    }
    let (back, report) = own::read_trial_log(&path).unwrap();
    assert!(report.faults.is_empty());
    assert_eq!(back, log);
    // The channels of a plain trial log keep their ids and every message
    // byte for byte; the task and servo channels come after them.
    let (plain_msgs, plain_report) = all_messages(&plain);
    let (msgs, report) = all_messages(&path);
    let kept: Messages = msgs
        .iter()
        .filter(|m| plain_report.channels.contains_key(&m.0))
        .cloned()
        .collect();
    assert_eq!(kept, plain_msgs);
    let topics: Vec<&str> = report.channels.values().map(|c| c.topic.as_str()).collect();
    let mut want_topics: Vec<&str> = record::CHANNELS.iter().map(|c| c.topic).collect();
    want_topics.extend([record::TASK.topic, record::SERVO.topic]);
    assert_eq!(topics, want_topics);
    // Log times never go back (the servo steps of a sample follow it).
    assert!(msgs.windows(2).all(|w| w[0].2 <= w[1].2));
    // Chunks stay small with 5 messages per sample on top.
    assert!(report.chunks > 3, "{} chunks", report.chunks);
}

#[test]
fn invalid_servo_steps_are_refused_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.mcap");
    let log = trial(20);
    type Edit = fn(&mut record::ServoStep);
    let edits: [(Edit, &str); 5] = [
        (|s| s.t += 1e-3, "interval"),
        (|s| s.t -= 1e-6, "interval"),
        (|s| s.dt = 0.0, "not positive"),
        (|s| s.force[1] = f64::NAN, "servo force"),
        (|s| s.velocity[0] = f64::INFINITY, "servo velocity"),
    ];
    for (edit, why) in edits {
        let mut task = task_with_servo(&log);
        edit(&mut task[7].servo[0]);
        let e = record::write_trial_file_with_task(&path, &log, &task).unwrap_err();
        assert!(e.to_string().contains(why), "{why}: {e}");
        assert!(e.to_string().contains("sample 7"), "{e}");
    }
    let mut task = task_with_servo(&log);
    task[3].servo.swap(1, 2);
    let e = record::write_trial_file_with_task(&path, &log, &task).unwrap_err();
    assert!(e.to_string().contains("does not increase"), "{e}");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_servo_message_that_does_not_decode_ends_the_servo_track_without_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("servo.mcap");
    let good = |k: u64| {
        record::servo_message(&record::ServoStep {
            t: k as f64 * 1e-3,
            dt: 1e-3,
            position: [0.0, 0.0],
            velocity: [0.0, 0.0],
            goals_acquired: 0,
            force: [0.0, 0.0],
        })
    };
    let payloads = [
        good(0),
        good(1),
        br#"{"t": 0.002, "dt": 0.001}"#.to_vec(),
        good(3),
    ];
    {
        let file = std::fs::File::create(&path).unwrap();
        let mut w = record::write_options()
            .create(std::io::BufWriter::new(file))
            .unwrap();
        let ch = record::add_channel(&mut w, &record::SERVO).unwrap();
        for (k, data) in payloads.iter().enumerate() {
            let header = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: k as u32,
                log_time: k as u64 * 1_000_000,
                publish_time: k as u64 * 1_000_000,
            };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
    }
    let channels = own::read_scene_channels(&path).unwrap();
    assert!(channels.scene.is_none() && channels.task.is_empty());
    assert_eq!(channels.servo.len(), 2);
    let fault = channels.servo_fault.unwrap();
    assert!(
        fault.contains("message 2") && fault.contains(record::SERVO.topic),
        "{fault}"
    );
    let track = intent::replay::ServoTrack::from_messages(&channels.servo, Some(fault.clone()));
    assert_eq!(track.len(), 2);
    assert_eq!(track.note.as_deref(), Some(fault.as_str()));
}

// ---------------------------------------------------------------- annotated copy

/// (channel id, sequence, log time, publish time, payload) of every message.
type Messages = Vec<(u16, u32, u64, u64, Vec<u8>)>;

fn all_messages(path: &Path) -> (Messages, log::ReadReport) {
    struct V(Messages);
    impl LogVisitor for V {
        fn message(&mut self, m: MessageRef<'_>) -> Result<(), LogError> {
            let h = m.header;
            self.0.push((
                h.channel_id,
                h.sequence,
                h.log_time,
                h.publish_time,
                m.data.to_vec(),
            ));
            Ok(())
        }
    }
    let mut v = V(Vec::new());
    let r = read_log(path, &mut v).unwrap();
    (v.0, r)
}

#[test]
fn annotated_copy_keeps_every_original_byte_and_adds_channels() {
    let dir = tempfile::tempdir().unwrap();
    for input in [
        data_dir().join("synthetic/synthetic_device_ros2_lz4.mcap"),
        data_dir().join("replay_testing/cmd_vel_only_2.mcap"),
        data_dir().join("synthetic/synthetic_scene_foxglove_json.mcap"),
    ] {
        let out = dir.path().join("annotated.mcap");
        let mut w = log::AnnotatedWriter::create(&input, &out).unwrap();
        let ch = w.add_json_channel(&record::RECOGNISER_OUTPUT).unwrap();
        assert!(!w.copied().channels.contains_key(&ch));
        for k in 0..10u64 {
            let msg = record::recogniser_message(
                k as f64,
                Some(1),
                &[0.1, 0.7, 0.1, 0.1],
                &[-1.0; 4],
                None,
            );
            w.write(ch, k * 1_000_000, &msg).unwrap();
        }
        assert!(!out.exists(), "output visible before commit");
        w.commit().unwrap();
        let (orig, orig_report) = all_messages(&input);
        let (copy, copy_report) = all_messages(&out);
        assert!(copy_report.faults.is_empty());
        let copied: Messages = copy.iter().filter(|m| m.0 != ch).cloned().collect();
        assert_eq!(copied, orig, "{}", input.display());
        assert_eq!(copy.len(), orig.len() + 10);
        assert_eq!(copy_report.profile, orig_report.profile);
        for (id, c) in &orig_report.channels {
            let d = &copy_report.channels[id];
            assert_eq!(
                (&d.topic, &d.message_encoding, d.schema_id, &d.metadata),
                (&c.topic, &c.message_encoding, c.schema_id, &c.metadata)
            );
        }
        for (id, s) in &orig_report.schemas {
            assert_eq!(&copy_report.schemas[id], s);
        }
        assert_eq!(
            copy_report.channels[&ch].topic,
            record::RECOGNISER_OUTPUT.topic
        );
        std::fs::remove_file(&out).unwrap();
    }
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn annotated_copy_refuses_its_input_and_leaves_nothing_on_drop() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("in.mcap");
    std::fs::copy(data_dir().join("replay_testing/cmd_vel_only.mcap"), &input).unwrap();
    let before = std::fs::read(&input).unwrap();
    for out in [input.clone(), dir.path().join(".").join("in.mcap")] {
        let e = log::AnnotatedWriter::create(&input, &out).unwrap_err();
        assert!(matches!(e, LogError::OutputIsInput { .. }), "{e}");
    }
    #[cfg(unix)]
    {
        let link = dir.path().join("link.mcap");
        std::fs::hard_link(&input, &link).unwrap();
        let e = log::AnnotatedWriter::create(&input, &link).unwrap_err();
        assert!(matches!(e, LogError::OutputIsInput { .. }));
        std::fs::remove_file(&link).unwrap();
    }
    let out = dir.path().join("out.mcap");
    let w = log::AnnotatedWriter::create(&input, &out).unwrap();
    drop(w);
    assert!(!out.exists());
    // A damaged input copies up to its fault; a non-MCAP input is an error
    // and leaves nothing either.
    let truncated = invalid("TenMessages-ch-chx-mx-st-sum.truncated-mid-chunk.mcap");
    let w = log::AnnotatedWriter::create(&truncated, &out).unwrap();
    assert!(w.copied().truncated());
    w.commit().unwrap();
    assert_eq!(all_messages(&out).0.len(), 4);
    let text = dir.path().join("text.mcap");
    std::fs::write(&text, "not mcap").unwrap();
    let other = dir.path().join("other.mcap");
    assert!(log::AnnotatedWriter::create(&text, &other).is_err());
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    let mut names = names;
    names.sort();
    assert_eq!(names, vec!["in.mcap", "out.mcap", "text.mcap"]);
    assert_eq!(std::fs::read(&input).unwrap(), before);
}
