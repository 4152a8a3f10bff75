//! The latency `intent live` adds between a pose and its force, in the
//! process: CDR payload of a PoseStamped → decoded sample → the loop (grid
//! recognition when due, arbiter, safety) → CDR payload of the
//! WrenchStamped. The DDS write itself is measured by the session
//! (`Report::latency`) and by the end-to-end test (tests/live.rs).
//!
//! Besides criterion's mean, a plain loop prints p50/p99/max per pose over
//! 100 000 poses: the figure the target (p99 ≤ 100 µs) is about.

use std::hint::black_box;
use std::time::Instant;

use criterion::{Criterion, criterion_group};
use intent_ros2::engine::{Discard, LiveConfig, LiveLoop};
use intent_ros2::input::{self, Frame, Plane};
use intent_ros2::msg::{Header, Pose, PoseStamped, Time, Vector3, Wrench, WrenchStamped};
use intent_system::scene::Scene;
use intent_system::system::System;

const MS: i64 = 1_000_000;
const T0: i64 = 1_700_000_000_000_000_000;

/// The payload of pose `k` of a slow circle in the paper's scene (1 kHz).
fn payload(k: i64) -> Vec<u8> {
    let a = k as f64 * 1e-3;
    let m = PoseStamped {
        header: Header {
            stamp: Time::from_ns(T0 + k * MS),
            frame_id: "world".into(),
        },
        pose: Pose {
            position: Vector3 {
                x: 0.05 + 0.03 * a.cos(),
                y: 0.03 * a.sin(),
                z: 0.0,
            },
            ..Pose::default()
        },
    };
    input::encode_cdr(&m).unwrap_or_default()
}

/// One pose through the path; the force payload.
fn one(l: &mut LiveLoop<'_, '_>, bytes: &[u8], frame: &Frame) -> Vec<u8> {
    let Ok(m) = input::decode_cdr::<PoseStamped>(bytes) else {
        return Vec::new();
    };
    let Ok(sample) = input::from_pose(&m, frame) else {
        return Vec::new();
    };
    let (_, f) = l.on_pose(&sample, sample.stamp_ns, &mut Discard);
    let out = WrenchStamped {
        header: m.header,
        wrench: Wrench {
            force: Vector3::from_array(frame.plane.lift([f.x, f.y])),
            torque: Vector3::default(),
        },
    };
    input::encode_cdr(&out).unwrap_or_default()
}

fn percentiles() {
    let Ok(model) = intent_system::builtin::builtin_model() else {
        return;
    };
    let scene = Scene::paper_default();
    let Ok(system) = System::from_model(&model, Some(&scene)) else {
        return;
    };
    let frame = Frame {
        scale: 1.0,
        plane: Plane::Xy,
    };
    let payloads: Vec<Vec<u8>> = (0..100_000).map(payload).collect();
    let _ = model.with_views(|views| {
        let Ok(mut l) = LiveLoop::new(views, system, Some(&scene), LiveConfig { max_age_s: f64::INFINITY, ..LiveConfig::default() }) else {
            return;
        };
        let mut ns: Vec<u64> = Vec::with_capacity(payloads.len());
        for p in &payloads {
            let start = Instant::now();
            black_box(one(&mut l, black_box(p), &frame));
            ns.push(start.elapsed().as_nanos() as u64);
        }
        ns.sort_unstable();
        let at = |q: f64| ns[((ns.len() - 1) as f64 * q).round() as usize] as f64 / 1e3;
        println!(
            "live/pose_to_force_payload: p50 {:.2} us, p99 {:.2} us, max {:.2} us over {} poses (1 in 10 runs the recogniser)",
            at(0.5),
            at(0.99),
            at(1.0),
            ns.len()
        );
    });
}

fn bench(c: &mut Criterion) {
    let Ok(model) = intent_system::builtin::builtin_model() else {
        return;
    };
    let scene = Scene::paper_default();
    let Ok(system) = System::from_model(&model, Some(&scene)) else {
        return;
    };
    let frame = Frame {
        scale: 1.0,
        plane: Plane::Xy,
    };
    let config = LiveConfig {
        max_age_s: f64::INFINITY,
        ..LiveConfig::default()
    };
    let payloads: Vec<Vec<u8>> = (0..100_000).map(payload).collect();
    let _ = model.with_views(|views| {
        let fresh = || LiveLoop::new(views, system.clone(), Some(&scene), config);
        let Ok(mut l) = fresh() else {
            return;
        };
        let mut k = 0usize;
        c.bench_function("live/pose_to_force_payload", |b| {
            b.iter(|| {
                // A new loop at every wrap: the stamps must keep rising, or
                // every later pose would take the cheap stale path.
                if k == payloads.len() {
                    k = 0;
                    if let Ok(new) = fresh() {
                        l = new;
                    }
                }
                let p = &payloads[k];
                k += 1;
                black_box(one(&mut l, black_box(p), &frame))
            })
        });
    });
}

criterion_group!(benches, bench);

fn main() {
    percentiles();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
