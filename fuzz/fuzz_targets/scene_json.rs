//! Scene-file loading (`Scene::from_json_str`) of arbitrary text.
//!
//! Properties: no panic; a scene that loads validates, round-trips through
//! `to_json_string` (metres: exact), and a short closed-loop trial on it
//! (rapier device, synthetic operator) runs without a panic and keeps the
//! end-effector finite.
#![no_main]

use intent_sim::operator::Subject;
use intent_sim::scene::{Scene, Units};
use intent_sim::trial::{run_trial, NoAssistance, TrialConfig};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(scene) = Scene::from_json_str(text) else {
        return;
    };
    scene.validate().expect("a loaded scene validates");
    let back = Scene::from_json_str(&scene.to_json_string(Units::Metres))
        .expect("a loaded scene round-trips");
    assert_eq!(back, scene);
    let config = TrialConfig {
        time_cap: 0.05,
        record_steps: false,
        ..TrialConfig::default()
    };
    let subject = Subject::base("fuzz");
    let result =
        run_trial(&scene, &subject, &mut NoAssistance, &config, 1).expect("a valid scene runs");
    for s in &result.trace.samples {
        assert!(
            s.position.x.is_finite() && s.position.y.is_finite(),
            "{s:?}"
        );
    }
});
