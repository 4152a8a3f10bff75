//! The live loop without the network: the verdicts on stale, old,
//! future, jumping and gapped poses, the operator's cap, and decoders that
//! reject what the network may send without panicking. The safety layer's
//! own rules are tested in `intent-system` (`safety`).

use intent_core::{Vec2, Vector};
use intent_ros2::engine::{Discard, LiveConfig, LiveLoop, Verdict};
use intent_ros2::input::{self, Frame, InputError, Plane, PoseSample};
use intent_ros2::msg::{Header, OmniState, Pose, PoseStamped, Time, TwistStamped, Vector3};
use intent_system::system::System;

const MS: i64 = 1_000_000;

fn pose(stamp_ns: i64, x: f64) -> PoseSample {
    PoseSample {
        stamp_ns,
        position: Some([x, 0.0]),
        velocity: None,
        raw_position: [x, 0.0, 0.0],
    }
}

#[test]
fn stale_old_jumping_and_gapped_poses_get_their_verdicts() {
    let model = intent_system::builtin::builtin_model().expect("model");
    let system = System::from_model(&model, None).expect("system");
    model
        .with_views(|views| {
            let mut l = LiveLoop::new(views, system, None, LiveConfig::default()).expect("loop");
            let t0 = 1_700_000_000 * 1_000 * MS;
            let v = |l: &mut LiveLoop<'_, '_>, p: &PoseSample, now: i64| {
                l.on_pose(p, now, &mut Discard).0
            };
            assert_eq!(v(&mut l, &pose(t0, 0.0), t0), Verdict::Restarted);
            assert_eq!(v(&mut l, &pose(t0 + MS, 0.0001), t0 + MS), Verdict::Used);
            assert_eq!(
                v(&mut l, &pose(t0 + MS, 0.0001), t0 + 2 * MS),
                Verdict::NotNewer
            );
            assert_eq!(
                v(&mut l, &pose(t0 + 2 * MS, 0.0002), t0 + 200 * MS),
                Verdict::TooOld
            );
            // Stamped half a second ahead of the driver's clock offset.
            assert_eq!(
                v(&mut l, &pose(t0 + 500 * MS, 0.0002), t0 + 2 * MS),
                Verdict::Ahead
            );
            // 3 m/s allows 3 mm per ms: 10 mm is a jump.
            assert_eq!(
                v(&mut l, &pose(t0 + 2 * MS, 0.0101), t0 + 2 * MS),
                Verdict::Jumped
            );
            assert_eq!(
                v(&mut l, &pose(t0 + 3 * MS, 0.0003), t0 + 3 * MS),
                Verdict::Used
            );
            assert_eq!(
                v(&mut l, &pose(t0 + 200 * MS, 0.05), t0 + 200 * MS),
                Verdict::Restarted
            );
        })
        .expect("views");
}

fn frame() -> Frame {
    Frame {
        scale: 1e-3,
        plane: Plane::Xz,
    }
}

#[test]
fn messages_convert_to_si_on_the_chosen_plane() {
    let m = OmniState {
        header: Header {
            stamp: Time { sec: 5, nanosec: 7 },
            frame_id: "base".into(),
        },
        pose: Pose {
            position: Vector3 {
                x: 10.0,
                y: 20.0,
                z: 30.0,
            },
            ..Pose::default()
        },
        velocity: Vector3 {
            x: 100.0,
            y: 0.0,
            z: -50.0,
        },
        ..OmniState::default()
    };
    let s = input::from_omni_state(&m, &frame()).expect("sample");
    assert_eq!(s.stamp_ns, 5_000_000_007);
    assert_eq!(s.position, Some([0.01, 0.03]));
    assert_eq!(s.velocity, Some([0.1, -0.05]));
    assert_eq!(Plane::Xz.lift([1.0, 2.0]), [1.0, 0.0, 2.0]);
    let unstamped = PoseStamped::default();
    assert_eq!(
        input::from_pose(&unstamped, &frame()),
        Err(InputError::NoStamp)
    );
    let mut nan = TwistStamped::default();
    nan.header.stamp = Time { sec: 1, nanosec: 0 };
    nan.twist.linear.z = f64::NAN;
    assert_eq!(
        input::from_twist(&nan, &frame()),
        Err(InputError::NonFinite)
    );
}

#[test]
fn the_decoders_round_trip_and_reject_garbage_without_panicking() {
    let m = PoseStamped {
        header: Header {
            stamp: Time { sec: 1, nanosec: 2 },
            frame_id: "abc".into(),
        },
        pose: Pose {
            position: Vector3 {
                x: 0.5,
                y: -0.25,
                z: 1.0,
            },
            ..Pose::default()
        },
    };
    let bytes = input::encode_cdr(&m).expect("encode");
    assert_eq!(input::decode_cdr::<PoseStamped>(&bytes), Ok(m.clone()));
    // rustdds' CDRDeserializerAdapter also takes PL_CDR_LE (read as
    // little-endian CDR) and refuses PL_CDR_BE; the decoder does the same.
    let mut pl = bytes.clone();
    pl[1] = 0x03;
    assert_eq!(input::decode_cdr::<PoseStamped>(&pl), Ok(m));
    pl[1] = 0x02;
    assert_eq!(
        input::decode_cdr::<PoseStamped>(&pl),
        Err(InputError::Decode)
    );
    // Every truncation of a valid payload, and seeded random bytes.
    for n in 0..bytes.len() {
        let _ = input::decode_cdr::<PoseStamped>(&bytes[..n]);
    }
    let mut state = 0x2545_f491_4f6c_dd1du64;
    for len in 0..2000usize {
        let mut buf = vec![0u8; len % 300];
        for b in &mut buf {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            *b = state as u8;
        }
        if let Some(h) = buf.get_mut(..2) {
            h.copy_from_slice(&[0, (len % 2) as u8]);
        }
        let _ = input::decode_cdr::<PoseStamped>(&buf);
        let _ = input::decode_cdr::<OmniState>(&buf);
        let _ = input::decode_cdr::<TwistStamped>(&buf);
    }
}

/// The `omni_common` drivers' two axis mappings, from `omni_state_callback`
/// in `omni_common/src/omni_state.cpp` (the Geomagic Touch ROS 2 ports and
/// the ROS 1 driver they come from): the published position is
/// `(T[3][0], −T[3][2], T[3][1])` of the OpenHaptics transform `T`, and the
/// force received is set as `(f[0], f[2], −f[1])` in the device frame.
mod omni_common {
    /// A device-frame vector in the frame of the published pose.
    pub fn pose_frame(device: [f64; 3]) -> [f64; 3] {
        [device[0], -device[2], device[1]]
    }

    /// The device-frame force the driver sets for a received `force`.
    pub fn device_force(force: [f64; 3]) -> [f64; 3] {
        [force[0], force[2], -force[1]]
    }
}

#[test]
fn a_force_along_a_pose_axis_acts_along_that_axis_through_the_omni_common_driver() {
    for plane in [Plane::Xy, Plane::Xz, Plane::Yz] {
        for (planar, sign) in [([1.0, 0.0], 1.0), ([0.0, -2.0], -2.0)] {
            let lifted = plane.lift(planar);
            let axis = plane.axes()[usize::from(planar[0] == 0.0)];
            let sent = intent_ros2::node::omni_feedback(lifted, [1.0, 2.0, 3.0]);
            // The pose axis' own OmniFeedback component, with its sign.
            let mut expected = [0.0; 3];
            expected[axis] = sign;
            assert_eq!(sent.force.to_array(), expected, "{plane:?} {planar:?}");
            assert_eq!(sent.position.to_array(), [1.0, 2.0, 3.0]);
            // What the stylus feels, seen in the frame of the pose read.
            let felt = omni_common::pose_frame(omni_common::device_force(sent.force.to_array()));
            assert_eq!(felt, expected, "{plane:?} {planar:?}");
            assert_eq!(plane.project(felt), planar);
        }
    }
    // The two mappings are inverse rotations, not one mapping to undo.
    for e in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
        assert_eq!(omni_common::device_force(omni_common::pose_frame(e)), e);
    }
}

/// Poses at 1 kHz from `from` (ms) to `to`, moving along x at 0.1 m/s,
/// received when stamped (plus `skew_ns`); the published forces.
fn feed(l: &mut LiveLoop<'_, '_>, from: i64, to: i64, skew_ns: i64) -> Vec<(Verdict, Vec2)> {
    (from..to)
        .map(|k| {
            l.on_pose(
                &pose(k * MS, 1e-4 * k as f64),
                k * MS + skew_ns,
                &mut Discard,
            )
        })
        .collect()
}

/// Regression: a pose stamped in the future was accepted; every real pose
/// after it was "not newer" and the session sat at zero force, silently.
#[test]
fn a_pose_stamped_in_the_future_is_refused_and_the_real_ones_go_on() {
    let model = intent_system::builtin::builtin_model().expect("model");
    let scene = intent_system::scene::Scene::paper_default();
    let system = System::from_model(&model, Some(&scene)).expect("system");
    model
        .with_views(|views| {
            let mut l =
                LiveLoop::new(views, system, Some(&scene), LiveConfig::default()).expect("loop");
            feed(&mut l, 1, 300, 0);
            let future = pose(3_600_000 * MS, 0.03);
            assert_eq!(l.on_pose(&future, 300 * MS, &mut Discard).0, Verdict::Ahead);
            let after = feed(&mut l, 301, 400, 0);
            assert!(
                after.iter().all(|(v, _)| *v == Verdict::Used),
                "{:?}",
                after.iter().map(|(v, _)| *v).collect::<Vec<_>>()
            );
        })
        .expect("views");
}

/// A driver on another host whose clock is an hour off this one's: its
/// poses are used (the offset is tracked), where a comparison with this
/// host's clock refused every one of them.
#[test]
fn a_driver_clock_far_from_this_hosts_is_followed_by_its_offset() {
    let model = intent_system::builtin::builtin_model().expect("model");
    let system = System::from_model(&model, None).expect("system");
    model
        .with_views(|views| {
            let mut l = LiveLoop::new(views, system, None, LiveConfig::default()).expect("loop");
            let verdicts = feed(&mut l, 1, 200, -3_600_000 * MS);
            assert_eq!(verdicts[0].0, Verdict::Restarted);
            assert!(verdicts[1..].iter().all(|(v, _)| *v == Verdict::Used));
        })
        .expect("views");
}

#[test]
fn the_operators_cap_bounds_every_published_force() {
    let model = intent_system::builtin::builtin_model().expect("model");
    let scene = intent_system::scene::Scene::paper_default();
    let run = |config: LiveConfig| {
        let system = System::from_model(&model, Some(&scene)).expect("system");
        model
            .with_views(|views| {
                let mut l = LiveLoop::new(views, system, Some(&scene), config).expect("loop");
                feed(&mut l, 1, 2000, 0)
                    .iter()
                    .map(|(_, f)| f.norm())
                    .fold(0.0, f64::max)
            })
            .expect("views")
    };
    let free = run(LiveConfig::default());
    assert!(free > 0.0, "the loop never pushed");
    let cap = free / 2.0;
    let capped = run(LiveConfig {
        max_force: Some(cap),
        ..LiveConfig::default()
    });
    assert!(capped <= cap + 1e-12, "{capped} N over the cap {cap} N");
    assert!(capped > 0.9 * cap, "the cap did not bind: {capped} N");
    // A cap above the model's limit changes nothing.
    let loose = LiveConfig {
        max_force: Some(1e3),
        ..LiveConfig::default()
    };
    assert_eq!(run(loose), free);
}

#[test]
fn a_released_stylus_gets_no_force_from_the_live_loop() {
    let model = intent_system::builtin::builtin_model().expect("model");
    let scene = intent_system::scene::Scene::paper_default();
    let system = System::from_model(&model, Some(&scene)).expect("system");
    model
        .with_views(|views| {
            let mut l =
                LiveLoop::new(views, system, Some(&scene), LiveConfig::default()).expect("loop");
            let pushed = feed(&mut l, 1, 1000, 0);
            assert!(
                pushed.iter().any(|(_, f)| f.norm() > 0.0),
                "nothing to hold back"
            );
            l.set_enabled(false);
            let released = feed(&mut l, 1000, 1500, 0);
            assert!(released.iter().all(|(_, f)| *f == Vec2::ZERO));
            l.set_enabled(true);
            let held = feed(&mut l, 1500, 1600, 0);
            // Back from zero, never faster than the 25 ms ramp allows.
            let step = 3.3 * 0.001 / 0.025 + 1e-9;
            let mut last = 0.0;
            for (_, f) in &held {
                assert!(f.norm() <= last + step, "{} after {last}", f.norm());
                last = f.norm();
            }
        })
        .expect("views");
}

#[test]
fn a_button_event_reads_as_held_when_either_button_is_down() {
    use intent_ros2::msg::OmniButtonEvent;
    let held = OmniButtonEvent {
        grey_button: 1,
        white_button: 0,
    };
    let bytes = input::encode_cdr(&held).expect("encode");
    let back: OmniButtonEvent = input::decode_cdr(&bytes).expect("decode");
    assert_eq!(back, held);
    assert!(back.held());
    assert!(
        OmniButtonEvent {
            grey_button: 0,
            white_button: 1
        }
        .held()
    );
    assert!(!OmniButtonEvent::default().held());
}
