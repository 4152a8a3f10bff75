//! The live node's network input: arbitrary bytes through every decoder the
//! node runs on bytes from the wire, the way rustdds' `CDRDeserializerAdapter`
//! runs them (`intent_ros2::input::decode_cdr`):
//! - the pose topic's three types and their conversion to a sample, then
//!   the loop itself;
//! - what ros2-client's spinner reads on every node: `ros_discovery_info`
//!   (`rmw_dds_common/ParticipantEntitiesInfo`, whose node names are
//!   validated while decoding) and `/clock` (`builtin_interfaces/Time`,
//!   converted to a ROS time). The node starts no parameter services
//!   (`intent_ros2::node`), so their requests are never decoded.
//!
//! No panic; a decoded sample is finite with a nonzero stamp; every force
//! published is finite and within the model's limit.
#![no_main]

use std::sync::OnceLock;

use intent_ros2::engine::{Discard, LiveConfig, LiveLoop};
use intent_sim::model::IntentModel;
use intent_sim::system::System;
use intent_ros2::input::{self, Frame, Plane};
use intent_ros2::msg::{OmniState, PoseStamped, TwistStamped};
use libfuzzer_sys::fuzz_target;
use ros2_client::builtin_interfaces;
use ros2_client::entities_info::ParticipantEntitiesInfo;
use ros2_client::ros_time::ROSTime;

/// The built-in model and its system, parsed once: parsing the model's
/// JSON on every input would spend the fuzzer's time outside the decoders.
fn model() -> Option<&'static (IntentModel, System)> {
    static MODEL: OnceLock<Option<(IntentModel, System)>> = OnceLock::new();
    MODEL
        .get_or_init(|| {
            let model = intent_sim::builtin::builtin_model().ok()?;
            let system = System::from_model(&model, None).ok()?;
            Some((model, system))
        })
        .as_ref()
}

fuzz_target!(|data: &[u8]| {
    if let Ok(info) = input::decode_cdr::<ParticipantEntitiesInfo>(data) {
        // The spinner keys its table by the GID and keeps the node list.
        let _ = info.gid();
        for node in info.nodes() {
            let _ = (node.namespace(), node.name(), node.fully_qualified_name());
        }
    }
    if let Ok(t) = input::decode_cdr::<builtin_interfaces::Time>(data) {
        let _ = ROSTime::from(t).to_nanos();
    }
    let frame = Frame { scale: 1e-3, plane: Plane::Xy };
    let samples = [
        input::decode_cdr::<PoseStamped>(data).and_then(|m| input::from_pose(&m, &frame)),
        input::decode_cdr::<TwistStamped>(data).and_then(|m| input::from_twist(&m, &frame)),
        input::decode_cdr::<OmniState>(data).and_then(|m| input::from_omni_state(&m, &frame)),
    ];
    if samples.iter().all(Result::is_err) {
        return;
    }
    let Some((model, system)) = model() else { return };
    let system = system.clone();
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
