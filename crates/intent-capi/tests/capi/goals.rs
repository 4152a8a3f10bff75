//! The goal posterior through the ABI (`intent_goals`): in a scene of
//! candidate goals it is the servo loop's at every step; in a fixed-order
//! scene there is none.

use intent_capi::{IntentSample, INTENT_ENABLE_NONE, INTENT_MAX_GOALS};
use intent_core::Vec2;
use intent_sim::builtin::{builtin_model, BUILTIN_MODEL_JSON};
use intent_sim::scene::Scene;
use intent_sim::system::System;
use intent_system::servo::{ServoLoop, ServoSample};

use super::common::{Handle, STEP_NS};

const THREE_GOALS: &str = include_str!("../../../../examples/scenes/three-goals.json");

#[test]
fn the_goal_posterior_is_the_servo_loops() {
    let scene = Scene::from_json_str(THREE_GOALS).unwrap();
    let mut handle = Handle::new(BUILTIN_MODEL_JSON, Some(THREE_GOALS)).unwrap();
    assert_eq!(handle.set_device_rating(f64::INFINITY, f64::INFINITY), 0);
    let model = builtin_model().unwrap();
    let mut servo = ServoLoop::new(
        System::from_model(&model, Some(&scene)).unwrap(),
        Some(&scene),
    )
    .unwrap();
    let goal = scene.targets[0].center;
    model
        .with_views(|views| {
            for k in 0..900usize {
                let s = (k as f64 / 800.0).min(1.0);
                let p = goal * (s * s * (3.0 - 2.0 * s));
                let sample = IntentSample {
                    time_ns: k as i64 * STEP_NS,
                    position: [p.x, p.y, 0.0],
                    velocity: [0.0; 3],
                    has_velocity: 0,
                    enable: INTENT_ENABLE_NONE,
                };
                assert_eq!(handle.step(&sample).0, 0);
                let ours = ServoSample {
                    time_ns: sample.time_ns,
                    position: Vec2::new(p.x, p.y),
                    velocity: None,
                };
                servo.step(views, &ours).unwrap();
                let (posterior, weights) = servo.goals().unwrap();
                let got = handle.goals();
                assert_eq!(got.n_goals, 3);
                assert_eq!(&got.posterior[..3], posterior, "step {k}");
                assert_eq!(&got.weights[..3], weights, "step {k}");
                assert!(got.posterior[3..INTENT_MAX_GOALS].iter().all(|&x| x == 0.0));
                let best = intent_core::goal::most_probable(posterior).0;
                assert_eq!(got.most_probable, best as i32);
            }
        })
        .unwrap();
    assert_eq!(handle.goals().most_probable, 0, "the target reached");
    let fixed = Handle::builtin_in_paper_scene().goals();
    assert_eq!((fixed.n_goals, fixed.most_probable), (0, -1));
}
