//! The live loop without the network: the watchdog's ramp, the clamp and
//! the rate limit, the verdicts on stale, old, jumping and gapped poses,
//! and decoders that reject what the network may send without panicking.

use intent_core::assist::ArbiterConfig;
use intent_core::{Vec2, Vector};
use intent_ros2::engine::{Discard, LiveConfig, LiveLoop, Verdict};
use intent_ros2::input::{self, Frame, InputError, Plane, PoseSample};
use intent_ros2::msg::{Header, OmniState, Pose, PoseStamped, Time, TwistStamped, Vector3};
use intent_ros2::safety::{Safety, SafetyConfig};
use intent_sim::system::System;

const MS: i64 = 1_000_000;

/// Float slack of the ramp's arithmetic, N.
const RAMP_SLACK_N: f64 = 1e-12;

fn safety() -> Safety {
    Safety::new(SafetyConfig::of(&ArbiterConfig::default()))
}

#[test]
fn the_watchdog_ramps_to_zero_within_50_ms_of_the_last_pose() {
    let mut s = safety();
    let f = Vec2::new(2.0, -1.0);
    let mut now = 0;
    for _ in 0..200 {
        now += MS;
        s.on_pose(f, 0.001, now);
    }
    assert_eq!(s.published(), f, "full force before the poses stop");
    let last = now;
    let mut previous = f.norm();
    let mut zero_at = None;
    while now < last + 100 * MS {
        now += MS;
        let out = s.on_idle(now).unwrap_or(s.published());
        assert!(
            out.norm() <= previous + RAMP_SLACK_N,
            "the force grew while ramping down"
        );
        if now - last <= 20 * MS {
            assert_eq!(out, f, "ramping before the 20 ms timeout");
        }
        previous = out.norm();
        if out == Vec2::ZERO && zero_at.is_none() {
            zero_at = Some(now - last);
        }
    }
    let zero_at = zero_at.expect("never reached zero");
    assert!(zero_at <= 50 * MS, "zero only after {} ms", zero_at / MS);
    assert!(s.config().zero_within_s() <= 0.05);
}

#[test]
fn a_stale_pose_starts_the_ramp_at_once_and_good_poses_ramp_back_in() {
    let mut s = safety();
    let f = Vec2::new(3.0, 0.0);
    let mut now = 0;
    for _ in 0..100 {
        now += MS;
        s.on_pose(f, 0.001, now);
    }
    s.on_stale();
    let start = now;
    while s.published() != Vec2::ZERO {
        now += MS;
        s.on_idle(now);
        assert!(
            now - start <= 26 * MS,
            "a stale pose ramped for more than the 25 ms ramp"
        );
    }
    now += MS;
    let first = s.on_pose(f, 0.001, now);
    assert!(first.norm() < 0.1 * f.norm(), "no ramp back in: {first:?}");
    for _ in 0..30 {
        now += MS;
        s.on_pose(f, 0.001, now);
    }
    assert_eq!(s.published(), f);
}

/// Regression: a pause in the poses longer than the ramp (here 41 ms of
/// stamps and wall clock) brought the full force back on the first pose
/// after it, because that pose's stamp step counted as ramp time.
#[test]
fn after_a_pause_longer_than_the_ramp_the_force_ramps_back_in_from_zero() {
    let mut s = safety();
    let f = Vec2::new(1.0, 0.5);
    let mut now = 0;
    for _ in 0..100 {
        now += MS;
        s.on_pose(f, 0.001, now);
    }
    for _ in 0..40 {
        now += MS;
        s.on_idle(now);
    }
    assert_eq!(s.published(), Vec2::ZERO, "not ramped down in the pause");
    now += MS;
    assert_eq!(
        s.on_pose(f, 0.041, now),
        Vec2::ZERO,
        "the force came back at once"
    );
    let ramp = s.config().ramp_s;
    for k in 1..=30 {
        now += MS;
        let out = s.on_pose(f, 0.001, now);
        let expected = (f64::from(k) * 0.001 / ramp).min(1.0);
        assert!(
            (out.norm() - expected * f.norm()).abs() <= RAMP_SLACK_N,
            "pose {k} after the pause: {out:?}"
        );
    }
    assert_eq!(s.published(), f);
}

#[test]
fn the_force_is_clamped_and_rate_limited() {
    let config = SafetyConfig::of(&ArbiterConfig::default());
    let mut s = Safety::new(config);
    let mut now = 0;
    let mut before = Vec2::ZERO;
    for _ in 0..50 {
        now += MS;
        let out = s.on_pose(Vec2::new(30.0, 40.0), 0.001, now);
        assert!(out.norm() <= config.force_limit + RAMP_SLACK_N, "{out:?}");
        assert!(
            (out - before).norm() <= config.rate_limit * 0.001 + RAMP_SLACK_N,
            "step {:?}",
            out - before
        );
        before = out;
    }
    assert!(
        (before.norm() - config.force_limit).abs() < 1e-6,
        "{before:?}"
    );
    assert!(
        s.on_pose(Vec2::new(f64::NAN, 0.0), 0.001, now + MS)
            .is_finite()
    );
    assert_eq!(s.zero(), Vec2::ZERO);
}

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
    let model = intent_sim::builtin::builtin_model().expect("model");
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
