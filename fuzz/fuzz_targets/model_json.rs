//! Model-file loading (`IntentModel::from_json`) of arbitrary text.
//!
//! Properties: no panic; a model that loads validates, builds its views and
//! a recogniser, survives a JSON round trip unchanged, and runs the
//! recogniser over a short finite velocity signal without an error.
#![no_main]

use intent_core::Vec2;
use intent_sim::model::IntentModel;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(model) = IntentModel::from_json(text) else {
        return;
    };
    model.validate().expect("a loaded model validates");
    let back = IntentModel::from_json(&model.to_json()).expect("a loaded model round-trips");
    assert_eq!(back, model);
    let mut recognizer = model
        .recognizer()
        .expect("a loaded model gives a recogniser");
    let n_classes = model.n_classes();
    model
        .with_views(|rm| {
            for k in 0..200u32 {
                let t = f64::from(k) * 0.01;
                let v = Vec2::new(0.05 * (7.0 * t).sin(), 0.02 * (3.0 * t).cos());
                let out = recognizer
                    .push(rm, v, Vec2::new(1.0, 0.0))
                    .expect("finite samples are accepted");
                if let Some(d) = out.decision {
                    assert!(d < n_classes);
                }
                assert!(out.posterior.is_finite() && (0.0..=1.0 + 1e-9).contains(&out.posterior));
            }
        })
        .expect("views build");
});
