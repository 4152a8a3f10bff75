//! CSV recordings: import speed (rows/s, the bar is 5 M rows/s)
//! and an hour of 1 kHz poses imported, labelled from intervals and
//! evaluated with the built-in model (bar: 5 s).

use std::path::PathBuf;

use criterion::{Criterion, Throughput};
use intent::labels::{Intervals, LabelSource};
use intent::log::csv::{for_each_row, CsvOptions};
use intent::log::LogError;
use intent::recordings::cv::evaluate_model;
use intent::recordings::{Input, WalkOptions};

#[path = "../tests/recording_fixture.rs"]
mod recording_fixture;
use recording_fixture::{write_labels, write_recording, HOUR_ROWS};

fn fixture(slot: &mut Option<(tempfile::TempDir, PathBuf, PathBuf)>) -> (PathBuf, PathBuf) {
    let (_, csv, labels) = slot.get_or_insert_with(|| {
        let dir = tempfile::tempdir().unwrap();
        let csv = dir.path().join("hour.csv");
        let labels = dir.path().join("hour.labels.csv");
        write_recording(&csv, HOUR_ROWS);
        write_labels(&labels, HOUR_ROWS / 1000);
        (dir, csv, labels)
    });
    (csv.clone(), labels.clone())
}

/// Registers this module's benchmarks.
pub fn benches(c: &mut Criterion) {
    let mut slot = None;
    let mut g = c.benchmark_group("recordings");
    g.sample_size(10);
    g.throughput(Throughput::Elements(HOUR_ROWS));
    g.bench_function("csv_import_1h_1khz", |b| {
        let (csv, _) = fixture(&mut slot);
        b.iter(|| {
            let mut sum = 0.0;
            for_each_row::<LogError>(&csv, &CsvOptions::default(), |r| {
                sum += r.p[0];
                Ok(())
            })
            .unwrap();
            sum
        })
    });
    g.bench_function("csv_import_and_eval_1h_1khz", |b| {
        let (csv, labels) = fixture(&mut slot);
        let model = intent::sim::builtin::builtin_model().unwrap();
        let input = Input {
            path: csv,
            labels: LabelSource::Intervals(Intervals::load(&labels, &model.classes).unwrap()),
            scene: None,
        };
        b.iter(|| {
            let e = evaluate_model(
                &model,
                std::slice::from_ref(&input),
                &[],
                &WalkOptions::default(),
                0,
                &mut |_, _, _| {},
            )
            .unwrap();
            e.pooled.decided
        })
    });
    g.finish();
    drop(slot);
}
