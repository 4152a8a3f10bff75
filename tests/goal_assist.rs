//! Assistance toward candidate goals in the deployed servo loop
//! (`intent_system::goal_assist`): any target acquired first, the
//! posterior and the reference toward the goal reached, the fixture of the
//! most probable goal, the return home, and a reset.

use intent::core::assist::GoalArbitration;
use intent::core::geometry::{Vec2, Vector};
use intent::sim::scene::Scene;
use intent::system::builtin::builtin_model;
use intent::system::model::IntentModel;
use intent::system::servo::{ServoLoop, ServoSample};
use intent::system::system::System;
use intent::system::task::TaskProgress;

use super::util::three_goals;

#[test]
fn any_target_dwelt_in_is_acquired_then_home_is_pending() {
    let scene = three_goals();
    let mut task = TaskProgress::new(&scene);
    let middle = scene.targets[1].center;
    // Through the right target's disc without stopping, then dwell in the middle one.
    task.update(0.0, scene.targets[2].center);
    task.update(0.1, Vec2::new(0.03, 0.03));
    assert_eq!(task.acquired(), 0);
    let entered = task.update(0.2, middle);
    assert_eq!(entered.entered, Some(1));
    let step = task.update(0.75, middle);
    assert_eq!(step.acquired, Some(1));
    assert_eq!(
        (task.acquired(), task.reached()),
        (scene.targets.len(), Some(1))
    );
    // Home is the goal now: the other targets are not.
    task.update(0.8, scene.targets[0].center);
    task.update(1.5, scene.targets[0].center);
    assert_eq!(task.acquired(), scene.targets.len());
    task.update(1.6, scene.origin);
    task.update(2.2, scene.origin);
    assert_eq!(task.acquired(), scene.targets.len() + 1);
    task.reset();
    assert_eq!((task.acquired(), task.reached()), (0, None));
    // In the fixed order the second target does not count first.
    let mut fixed_scene = scene.clone();
    fixed_scene.order = intent::sim::scene::GoalOrder::Fixed;
    let mut fixed = TaskProgress::new(&fixed_scene);
    fixed.update(0.0, middle);
    fixed.update(0.7, middle);
    assert_eq!((fixed.acquired(), fixed.reached()), (0, None));
}

/// A loop over the three-goal scene with the built-in model and `arbitration`.
fn servo(arbitration: GoalArbitration) -> (intent::system::model::IntentModel, ServoLoop) {
    let scene = three_goals();
    let mut model = builtin_model().unwrap();
    model.goals.arbitration = arbitration;
    let system = System::from_model(&model, Some(&scene)).unwrap();
    let servo = ServoLoop::new(system, Some(&scene)).unwrap();
    (model, servo)
}

/// 1 kHz samples: a minimum-jerk reach from the origin toward `goal` over
/// 0.8 s passing `offset` (m) to its left at mid-reach, 0.7 s on it, and
/// back home.
fn reach(goal: Vec2, offset: f64) -> Vec<Vec2> {
    let along = goal.norm();
    let u = goal * (1.0 / along);
    let left = Vec2::new(-u.y, u.x);
    let mj = |s: f64| s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
    let mut out = Vec::new();
    for k in 0..800 {
        let s = mj(k as f64 / 800.0);
        out.push(u * (along * s) + left * (offset * (std::f64::consts::PI * s).sin()));
    }
    out.extend(std::iter::repeat_n(goal, 700));
    for k in 0..800 {
        out.push(goal * (1.0 - mj(k as f64 / 800.0)));
    }
    out.extend(std::iter::repeat_n(Vec2::ZERO, 700));
    out
}

#[test]
fn the_loop_infers_the_goal_reached_and_returns_home() {
    let scene = three_goals();
    let right = scene.targets[2].center;
    let (model, mut servo) = servo(GoalArbitration::MostProbable);
    let path = reach(right, 0.004);
    let mut history = Vec::new();
    model
        .with_views(|views| {
            for (k, &p) in path.iter().enumerate() {
                let sample = ServoSample {
                    time_ns: k as i64 * 1_000_000,
                    position: p,
                    velocity: None,
                };
                let step = servo.step(views, &sample).unwrap();
                let (posterior, weights) = servo.goals().unwrap();
                history.push((step, posterior.to_vec(), weights.to_vec(), servo.task()));
            }
        })
        .unwrap();
    // Uniform before any motion; the goal reached most probable by 90 %
    // of the reach, and from then on until the target is acquired.
    assert!(history[0].1.iter().all(|&p| (p - 1.0 / 3.0).abs() < 1e-12));
    for (_, posterior, weights, _) in &history[720..1500] {
        assert!(
            posterior[2] > posterior[0] && posterior[2] > posterior[1],
            "{posterior:?}"
        );
        // Most probable × confidence above chance, ramped from the
        // threshold: one weight.
        let t = model.goals.confidence_threshold;
        let above_chance = (posterior[2] - 1.0 / 3.0) * 1.5;
        let ramped = ((above_chance - t) / (1.0 - t)).max(0.0);
        assert_eq!(&weights[..2], &[0.0, 0.0]);
        assert!((weights[2] - ramped).abs() < 1e-12, "{weights:?}");
    }
    let acquired_at = history
        .iter()
        .position(|h| h.3.is_some_and(|(a, _)| a == scene.targets.len()))
        .expect("the right target is acquired");
    assert!((1000..1510).contains(&acquired_at), "{acquired_at}");
    let done = history.last().unwrap().3.unwrap().0;
    assert_eq!(done, scene.targets.len() + 1, "home acquired");
    // Following at mid-reach, 4 mm left of the origin → right segment:
    // the fixture pulls back toward it (to the right of the motion).
    let u = right * (1.0 / right.norm());
    let toward_segment = Vec2::new(u.y, -u.x);
    let mut following = servo.clone();
    following.reset();
    let mut pulls = Vec::new();
    model
        .with_views(|views| {
            for (k, &p) in path.iter().take(800).enumerate() {
                let t = k as f64 * 0.001;
                let v = if k == 0 {
                    Vec2::ZERO
                } else {
                    (p - path[k - 1]) * 1000.0
                };
                let acquired = following.task_update(t, p);
                if k % 10 == 0 {
                    following.recognise(views, p, v, acquired);
                }
                let out = following.arbitrate_on(intent::system::classes::FOLLOWING, p, v, 0.001);
                if (350..450).contains(&k) {
                    pulls.push(out.force.dot(toward_segment));
                }
            }
        })
        .unwrap();
    assert!(pulls.iter().all(|&f| f > 0.0), "{pulls:?}");
    servo.reset();
    assert!(servo
        .goals()
        .unwrap()
        .0
        .iter()
        .all(|&p| (p - 1.0 / 3.0).abs() < 1e-12));
}

#[test]
fn the_posterior_arbitration_weights_by_the_posterior() {
    let scene = three_goals();
    let (model, mut servo) = servo(GoalArbitration::Posterior);
    let path = reach(scene.targets[0].center, 0.0);
    step_through(&model, &mut servo, &path[..900], |posterior, weights| {
        assert_eq!(posterior, weights);
        assert!((posterior.iter().sum::<f64>() - 1.0).abs() < 1e-12);
    });
    let posterior = servo.goals().unwrap().0;
    assert!(
        posterior[0] > 0.6 && posterior[0] > posterior[1] + 0.3,
        "{posterior:?}"
    );
}

/// Steps `servo` through `path` (1 kHz samples, positions only), calling
/// `each` with the goal posterior and the weights after every step.
fn step_through(
    model: &IntentModel,
    servo: &mut ServoLoop,
    path: &[Vec2],
    mut each: impl FnMut(&[f64], &[f64]),
) {
    model
        .with_views(|views| {
            for (k, &p) in path.iter().enumerate() {
                let sample = ServoSample {
                    time_ns: k as i64 * 1_000_000,
                    position: p,
                    velocity: None,
                };
                servo.step(views, &sample).unwrap();
                let (posterior, weights) = servo.goals().unwrap();
                each(posterior, weights);
            }
        })
        .unwrap();
}

#[test]
fn a_fixed_order_scene_has_no_goal_posterior() {
    let scene = Scene::paper_default();
    let model = builtin_model().unwrap();
    let system = System::from_model(&model, Some(&scene)).unwrap();
    let servo = ServoLoop::new(system, Some(&scene)).unwrap();
    assert!(servo.goals().is_none());
}

#[test]
fn the_model_files_confidence_threshold_ramps_the_weights_and_is_checked() {
    let (model, _) = servo(GoalArbitration::MostProbable);
    let mut json: serde_json::Value = serde_json::from_str(&model.to_json()).unwrap();
    json["goals"]
        .as_object_mut()
        .unwrap()
        .remove("confidence_threshold");
    let loaded = IntentModel::from_json(&json.to_string()).unwrap();
    assert_eq!(
        loaded.goals.confidence_threshold,
        intent::core::assist::DEFAULT_CONFIDENCE_THRESHOLD,
        "a file without the key loads the default"
    );
    for bad in [1.0, -0.5] {
        json["goals"]["confidence_threshold"] = bad.into();
        let err = IntentModel::from_json(&json.to_string()).unwrap_err();
        assert!(err.to_string().contains("confidence threshold"), "{err}");
    }
    let scene = three_goals();
    let mut model = model;
    model.goals.confidence_threshold = 1.5;
    let refused = System::from_model(&model, Some(&scene))
        .err()
        .expect("refused");
    assert!(refused.to_string().contains("goals:"), "{refused}");
    model.goals.confidence_threshold = 0.5;
    let system = System::from_model(&model, Some(&scene)).unwrap();
    let mut servo = ServoLoop::new(system, Some(&scene)).unwrap();
    let path = reach(scene.targets[0].center, 0.0);
    let mut acted = false;
    step_through(&model, &mut servo, &path[..900], |posterior, weights| {
        let (best, c) = intent::core::goal::most_probable(posterior);
        let above_chance = ((c - 1.0 / 3.0) * 1.5).clamp(0.0, 1.0);
        let want = ((above_chance - 0.5) / 0.5).max(0.0);
        assert!(
            (weights[best] - want).abs() < 1e-12,
            "{weights:?} {posterior:?}"
        );
        acted |= want > 0.0;
    });
    assert!(acted, "the reach became confident enough to act");
}
