//! The live loop's network input: arbitrary bytes through the decoders the
//! pose subscription uses (rustdds' CDR via `intent_ros2::input::decode_cdr`)
//! and the conversion to a sample, then through the loop itself. No panic;
//! a decoded sample is finite with a nonzero stamp; every force published is
//! finite and within the model's limit.
#![no_main]

use intent_ros2::engine::{Discard, LiveConfig, LiveLoop};
use intent_ros2::input::{self, Frame, Plane};
use intent_ros2::msg::{OmniState, PoseStamped, TwistStamped};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let frame = Frame { scale: 1e-3, plane: Plane::Xy };
    let samples = [
        input::decode_cdr::<PoseStamped>(data).and_then(|m| input::from_pose(&m, &frame)),
        input::decode_cdr::<TwistStamped>(data).and_then(|m| input::from_twist(&m, &frame)),
        input::decode_cdr::<OmniState>(data).and_then(|m| input::from_omni_state(&m, &frame)),
    ];
    let Ok(model) = intent_sim::builtin::builtin_model() else { return };
    let Ok(system) = intent_sim::system::System::from_model(&model, None) else { return };
    let limit = system.arbiter.force_limit;
    let _ = model.with_views(|views| {
        let config = LiveConfig { max_age_s: f64::INFINITY, ..LiveConfig::default() };
        let Ok(mut l) = LiveLoop::new(views, system, None, config) else { return };
        for s in samples.iter().flatten() {
            assert!(s.stamp_ns != 0);
            assert!(s.position.iter().flatten().chain(s.velocity.iter().flatten()).all(|v| v.is_finite()));
            for k in 0..3 {
                let mut p = *s;
                p.stamp_ns = p.stamp_ns.saturating_add(k * 1_000_000);
                let (_, f) = l.on_pose(&p, p.stamp_ns, &mut Discard);
                assert!(f.x.is_finite() && f.y.is_finite());
                assert!((f.x * f.x + f.y * f.y).sqrt() <= limit * (1.0 + 1e-12));
            }
        }
    });
});
