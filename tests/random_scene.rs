//! Random scenes: seeded, valid, within the documented ranges, completable
//! by the synthetic operator, and written to and read from scene files.

use intent::core::geometry::{Vec2, Vector};
use intent::sim::operator::Subject;
use intent::sim::random_scene::{random_scene, RandomSceneError, SceneRanges};
use intent::sim::scene::{distance_to_polyline, Obstacle, Scene, Units};
use intent::sim::trial::{run_trial, NoAssistance, TrialConfig};

const MM: f64 = 1e-3;

/// Seeds of the validity test.
const MANY: u64 = 200;

/// Metres → millimetres → metres in a scene file: relative f64 rounding.
const UNIT_ROUNDING: f64 = 1e-12;

#[test]
fn a_seed_gives_the_same_scene_and_seeds_differ() {
    for seed in 0..20 {
        assert_eq!(random_scene(seed).unwrap(), random_scene(seed).unwrap());
    }
    let a = random_scene(1).unwrap();
    let b = random_scene(2).unwrap();
    assert_ne!(a.targets[0].center, b.targets[0].center);
}

#[test]
fn many_draws_are_valid_and_within_the_documented_ranges() {
    let r = SceneRanges::default();
    let mut combos = std::collections::BTreeSet::new();
    let (mut obstacles, mut on_path) = (0usize, 0usize);
    for seed in 0..MANY {
        let s = random_scene(seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        s.validate().unwrap();
        r.check(&s).unwrap();
        let (nt, no) = (s.targets.len(), s.obstacles.len());
        assert!(
            (2..=4).contains(&nt) && no <= 3,
            "seed {seed}: {nt} targets, {no} obstacles"
        );
        combos.insert((nt, no));
        let ee = s.end_effector_radius;
        assert_eq!(
            (s.origin, ee, s.home_radius),
            (Vec2::ZERO, 5.0 * MM, 8.0 * MM)
        );
        for (i, t) in s.targets.iter().enumerate() {
            let d = t.center.norm();
            assert!(
                (50.0 * MM..=100.0 * MM).contains(&d),
                "seed {seed}: target {i} at {d} m"
            );
            assert!((6.0 * MM..=10.0 * MM).contains(&t.radius));
            assert!(d + t.radius <= 120.0 * MM);
            // Goal discs apart, with room for the end-effector between them.
            assert!(d >= t.radius + s.home_radius + 2.0 * ee);
            for u in &s.targets[i + 1..] {
                assert!((t.center - u.center).norm() >= t.radius + u.radius + 2.0 * ee);
            }
        }
        let path = s.nominal_path();
        for (i, o) in s.obstacles.iter().enumerate() {
            assert!((10.0 * MM..=18.0 * MM).contains(&o.radius));
            assert!(o.center.norm() + o.radius <= 120.0 * MM);
            let contact = o.radius + ee;
            for goal in s.goals() {
                assert!(
                    (o.center - goal.center).norm() > contact + goal.radius,
                    "seed {seed}: obstacle {i} touches a goal"
                );
            }
            for p in &s.obstacles[i + 1..] {
                assert!((o.center - p.center).norm() > o.radius + p.radius + 2.0 * ee);
            }
            obstacles += 1;
            // On the path: the straight path would run into the obstacle's
            // detour clearance (Subject::base's margin, 10 mm).
            on_path += usize::from(distance_to_polyline(o.center, &path) < contact + 10.0 * MM);
        }
    }
    assert_eq!(
        combos.len(),
        12,
        "every count pair 2–4 × 0–3 occurs: {combos:?}"
    );
    // Module docs: three in four drawn, about three in five kept (rule 3
    // rejects more of those on the line): neither all nor few.
    let share = on_path as f64 / obstacles as f64;
    assert!(
        (0.5..=0.75).contains(&share),
        "{on_path} of {obstacles} obstacles on the path"
    );
}

#[test]
fn random_scenes_round_trip_through_scene_files() {
    for seed in 0..10 {
        let s = random_scene(seed).unwrap();
        let back = Scene::from_json_str(&s.to_json_string(Units::Metres)).unwrap();
        assert_eq!(back, s, "seed {seed}");
        let mm = Scene::from_json_str(&s.to_json_string(Units::Millimetres)).unwrap();
        assert_eq!(
            (mm.targets.len(), mm.obstacles.len()),
            (s.targets.len(), s.obstacles.len())
        );
        let close = |a: f64, b: f64| (a - b).abs() <= UNIT_ROUNDING * b.abs().max(MM);
        for (a, b) in mm.targets.iter().zip(&s.targets) {
            assert!(close(a.center.x, b.center.x) && close(a.center.y, b.center.y));
            assert!(close(a.radius, b.radius) && a.dwell == b.dwell && a.name == b.name);
        }
        for (a, b) in mm.obstacles.iter().zip(&s.obstacles) {
            assert!(close(a.center.x, b.center.x) && close(a.center.y, b.center.y));
            assert!(close(a.radius, b.radius) && a.name == b.name);
        }
    }
}

/// Seeds of the completion test, and how many must complete: all of them
/// (measured: 20 of 20 for trial seed 7).
const COMPLETION_SEEDS: u64 = 20;

#[test]
fn the_first_subject_completes_random_scenes_unassisted() {
    let subject = &Subject::paper_subjects()[0];
    let config = TrialConfig {
        record_steps: false,
        ..Default::default()
    };
    let mut failed = Vec::new();
    for seed in 0..COMPLETION_SEEDS {
        let scene = random_scene(seed).unwrap();
        let r = run_trial(&scene, subject, &mut NoAssistance, &config, 7).unwrap();
        if !(r.metrics.completed && r.metrics.simulated_time < config.time_cap) {
            failed.push(seed);
        }
    }
    assert!(failed.is_empty(), "scenes not completed: {failed:?}");
}

#[test]
fn the_papers_scene_passes_the_rules_and_broken_scenes_do_not() {
    let r = SceneRanges::default();
    r.check(&Scene::paper_default()).unwrap();
    let unfit = |s: &Scene| match r.check(s) {
        Err(RandomSceneError::Unfit(m)) => m,
        other => panic!("expected a broken rule, got {other:?}"),
    };
    let obstacle = |x: f64, y: f64| Obstacle {
        name: "o".into(),
        center: Vec2::new(x * MM, y * MM),
        radius: 15.0 * MM,
    };
    // Rule 3: the obstacle's clearance reaches into the object (22 mm away).
    let mut s = Scene::paper_default();
    s.obstacles[0] = obstacle(-80.0, 28.0);
    assert!(unfit(&s).contains("reaches into goal 0"));
    // Rule 4: two clearance circles overlap (50 mm apart, 30 mm each).
    let mut s = Scene::paper_default();
    s.obstacles = vec![obstacle(-25.0, 45.0), obstacle(25.0, 45.0)];
    assert!(unfit(&s).contains("clearances overlap"));
    // Rule 5: detours on opposite sides of one segment: the first one's exit
    // point lies 20.6 mm from the second obstacle's centre, 0.6 mm from
    // contact.
    let mut s = Scene::paper_default();
    s.obstacles = vec![obstacle(0.0, 79.0), obstacle(35.0, 30.0)];
    assert!(unfit(&s).contains("planned route passes"), "{}", unfit(&s));
    // Rule 6: the detour round an obstacle on a line 90 mm out bulges to
    // 120 mm, and the end-effector 5 mm beyond.
    let mut s = Scene::paper_default();
    s.targets[0].center = Vec2::new(-60.0 * MM, 90.0 * MM);
    s.targets[1].center = Vec2::new(60.0 * MM, 90.0 * MM);
    s.obstacles[0] = obstacle(0.0, 90.0);
    assert!(unfit(&s).contains("beyond the workspace"), "{}", unfit(&s));
    // Rule 2: goals closer than 40 mm.
    let mut s = Scene::paper_default();
    s.obstacles.clear();
    s.targets[1].center = Vec2::new(-50.0 * MM, 50.0 * MM);
    assert!(unfit(&s).contains("goal spacing"));
}

#[test]
fn malformed_ranges_are_refused_and_impossible_ones_exhaust() {
    let mut r = SceneRanges {
        min_targets: 0,
        ..SceneRanges::default()
    };
    assert!(matches!(
        r.draw(0),
        Err(RandomSceneError::Range {
            field: "min_targets",
            ..
        })
    ));
    r = SceneRanges::default();
    r.target_radius.lo = -1.0;
    assert!(matches!(
        r.validate(),
        Err(RandomSceneError::Range {
            field: "target_radius",
            ..
        })
    ));
    // Targets 50–100 mm out cannot be 150 mm from the origin.
    let r = SceneRanges {
        min_targets: 4,
        goal_spacing: 0.150,
        attempts: 5,
        ..SceneRanges::default()
    };
    match r.draw(3) {
        Err(RandomSceneError::Exhausted {
            seed: 3,
            targets: 4,
            attempts: 5,
            ..
        }) => {}
        other => panic!("expected exhaustion, got {other:?}"),
    }
}
