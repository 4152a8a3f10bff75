//! Reading a ROS 2 PoseStamped log: one hour at 1 kHz (3.6 M messages,
//! zstd chunks of 1 MiB as rosbag2 writes them), generated into a temporary
//! folder. Measures the whole path of `intent::log::read_stream`: linear
//! read with chunk-CRC checks, CDR decoding, resampling to 100 Hz and
//! differentiation; the same plus the replay (recogniser with the built-in
//! model, heading reference, arbiter at 100 Hz), as `intent replay` runs it
//! without output files; and, for comparison, the linear read alone.

use std::path::{Path, PathBuf};

use criterion::{Criterion, Throughput};
use intent::log::{self, CountOnly, StreamOptions};

#[path = "../tests/pose_fixture.rs"]
mod pose_fixture;
use pose_fixture::{write_pose_bag, HOUR_MESSAGES as MESSAGES};

fn generate(path: &Path) {
    write_pose_bag(path, MESSAGES, 0.0);
}

/// Generates the log on first use, so benches filtered out never pay for it.
fn fixture(slot: &mut Option<(tempfile::TempDir, PathBuf)>) -> PathBuf {
    let (_, path) = slot.get_or_insert_with(|| {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("pose_1h_1khz.mcap");
        generate(&path);
        let check = log::read_stream(&path, &StreamOptions::default()).unwrap();
        assert_eq!(check.messages_used, MESSAGES);
        assert!(check.report.faults.is_empty());
        (dir, path)
    });
    path.clone()
}

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let mut slot = None;
    let mut g = c.benchmark_group("log");
    g.sample_size(10);
    g.throughput(Throughput::Elements(MESSAGES));
    g.bench_function("read_stream_pose_1h_1khz", |b| {
        let path = fixture(&mut slot);
        b.iter(|| {
            log::read_stream(&path, &StreamOptions::default())
                .unwrap()
                .samples()
        })
    });
    g.bench_function("replay_pose_1h_1khz", |b| {
        let path = fixture(&mut slot);
        let model = intent::sim::builtin::builtin_model().unwrap();
        let options = intent::replay::ReplayOptions::default();
        let system = intent::sim::system::System::from_model(&model, None).unwrap();
        b.iter(|| {
            let stream = log::read_stream(&path, &StreamOptions::default()).unwrap();
            model
                .with_views(|rm| {
                    let mut decided = 0u64;
                    let report =
                        intent::replay::replay(&stream, rm, &system, None, &options, |s| {
                            decided += u64::from(s.decision.is_some());
                            Ok(())
                        })
                        .unwrap();
                    (report.samples, decided)
                })
                .unwrap()
        })
    });
    g.bench_function("read_log_only_pose_1h_1khz", |b| {
        let path = fixture(&mut slot);
        b.iter(|| log::read_log(&path, &mut CountOnly).unwrap().messages)
    });
    g.finish();
    // Dropping the slot removes the temporary folder.
    drop(slot);
}
