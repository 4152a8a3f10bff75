//! The C ABI's servo step fed arbitrary sample sequences: stamps that
//! repeat, go back or leap, NaN and infinite values, flagged and estimated
//! velocities, resets and operator caps, on the built-in system in the
//! paper's scene.
//!
//! Properties on every call: no panic reaches the boundary; the status is
//! one the step documents; the force is finite, in the plane, and its norm
//! ≤ the smaller of the model's limit and the operator's cap; a rejected
//! sample's force is never larger than the force before it (held, then
//! ramping); a released stylus gets zero force.
#![no_main]

use intent_capi::status::{
    INTENT_ERR_ARBITER_FAULT, INTENT_ERR_NON_FINITE, INTENT_ERR_TIME, INTENT_OK,
};
use intent_capi::{
    intent_builtin_model_json, intent_paper_scene_json, intent_reset, intent_servo_step,
    intent_set_max_force, intent_system_free, intent_system_init, IntentForce, IntentSample,
    IntentSystem, INTENT_ENABLE_HELD, INTENT_ENABLE_NONE, INTENT_SYSTEM_SIZE,
};
use libfuzzer_sys::arbitrary::{self, Arbitrary};
use libfuzzer_sys::fuzz_target;

/// The built-in model's force limit, N.
const FORCE_LIMIT: f64 = 3.3;

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Value {
    Near(i16),
    Any(f64),
}

impl Value {
    /// A position or velocity component: mostly within the scene (±0.33 m
    /// in 10 µm steps), sometimes anything.
    fn get(self) -> f64 {
        match self {
            Value::Near(x) => f64::from(x) * 1e-5,
            Value::Any(x) => x,
        }
    }
}

#[derive(Arbitrary, Debug, Clone, Copy)]
enum Op {
    Step {
        dt_us: i16,
        position: [Value; 3],
        velocity: Option<[Value; 3]>,
        enable: i32,
    },
    Reset,
    Cap(f64),
}

fuzz_target!(|ops: Vec<Op>| {
    let mut sys = Box::new(IntentSystem::zeroed());
    // SAFETY: whole aligned storage; static NUL-terminated texts.
    let status = unsafe {
        intent_system_init(
            &mut *sys,
            INTENT_SYSTEM_SIZE,
            intent_builtin_model_json(),
            intent_paper_scene_json(),
        )
    };
    assert_eq!(status, INTENT_OK);
    let mut t_ns: i64 = 0;
    let mut limit = FORCE_LIMIT;
    let mut last = 0.0f64;
    for op in ops.into_iter().take(20_000) {
        match op {
            Op::Reset => {
                // SAFETY: a live handle.
                assert_eq!(unsafe { intent_reset(&mut *sys) }, INTENT_OK);
                last = 0.0;
            }
            Op::Cap(n) => {
                // SAFETY: a live handle.
                let status = unsafe { intent_set_max_force(&mut *sys, n) };
                if n >= 0.0 {
                    assert_eq!(status, INTENT_OK);
                    limit = FORCE_LIMIT.min(n);
                } else {
                    assert_ne!(status, INTENT_OK);
                }
            }
            Op::Step {
                dt_us,
                position,
                velocity,
                enable,
            } => {
                t_ns = t_ns.saturating_add(i64::from(dt_us) * 1000);
                let sample = IntentSample {
                    time_ns: t_ns,
                    position: position.map(Value::get),
                    velocity: velocity.map_or([0.0; 3], |v| v.map(Value::get)),
                    has_velocity: i32::from(velocity.is_some()),
                    enable,
                };
                let mut out = IntentForce::default();
                // SAFETY: a live handle and whole structs.
                let status = unsafe { intent_servo_step(&mut *sys, &sample, &mut out) };
                assert!(
                    [INTENT_OK, INTENT_ERR_NON_FINITE, INTENT_ERR_TIME, INTENT_ERR_ARBITER_FAULT]
                        .contains(&status),
                    "status {status}"
                );
                let n = out.force[0].hypot(out.force[1]);
                assert!(n.is_finite() && out.force[2] == 0.0, "{out:?}");
                assert!(n <= limit + 1e-9, "{n} N over {limit} N");
                if enable != INTENT_ENABLE_NONE && enable != INTENT_ENABLE_HELD {
                    assert_eq!(n, 0.0, "a released stylus felt {n} N");
                }
                if status == INTENT_ERR_NON_FINITE || status == INTENT_ERR_TIME {
                    assert!(n <= last + 1e-12, "a rejected sample raised the force: {n} after {last}");
                }
                last = n;
            }
        }
    }
    // SAFETY: a live handle, freed once.
    unsafe { intent_system_free(&mut *sys) };
});
