//! The assistance laws and the arbiter allocate nothing, faults included.

use super::count_allocations;
use intent::core::assist::{
    attractive_field, path_fixture_force, repulsive_field, ActiveLaw, Arbiter, ArbiterConfig,
    EffectorState, Intent, LawOutput, LawSet, NoForce, PathFixture, Scene, Sphere,
};
use intent::core::geometry::Vec2;
use intent::core::Error;

#[test]
fn laws_and_arbiter_are_allocation_free() {
    let path = [
        Vec2::new(0.0, 0.0),
        Vec2::new(-0.08, 0.05),
        Vec2::new(0.08, 0.05),
        Vec2::new(0.0, 0.0),
    ];
    let targets = [
        Sphere::new(Vec2::new(-0.08, 0.05), 0.008),
        Sphere::new(Vec2::new(0.08, 0.05), 0.008),
    ];
    let obstacles = [Sphere::new(Vec2::new(0.0, 0.045), 0.015)];
    let scene = Scene::new(&path, &targets, &obstacles);
    let bad_path = [Vec2::new(0.0, 0.0), Vec2::new(f64::NAN, 0.0)];
    let bad_scene = Scene::new(&bad_path, &targets, &obstacles);
    let config = ArbiterConfig {
        damping: 0.5,
        stopping_damping: 1.0,
        rate_limit: Some(200.0),
        ..ArbiterConfig::default()
    };
    let custom = |s: &EffectorState, _: &Scene<'_>| -> Result<LawOutput, Error> {
        Ok(LawOutput {
            force: s.velocity * -0.1,
            active: ActiveLaw::Custom { id: 1 },
        })
    };
    let fixture = PathFixture::default();
    let laws = LawSet {
        following: &fixture,
        aligning: &custom,
        avoiding: &NoForce,
        stopping: &NoForce,
    };
    let ((sum, faults), allocations) = count_allocations(|| {
        let mut arbiter = Arbiter::new(config).unwrap_or_default();
        let mut sum = 0.0;
        let mut faults = 0;
        for i in 0..10_000 {
            let t = i as f64 * 1e-3;
            let p = Vec2::new(0.08 * (t * 0.7).sin(), 0.05 * (t * 1.3).cos());
            let state = EffectorState::new(p, Vec2::new(0.05, -0.02));
            let intent = Intent::from_index((i / 300) % 5);
            let scene = if i % 997 == 0 { &bad_scene } else { &scene };
            let out = if i % 2 == 0 {
                arbiter.update(intent, &state, scene, 1e-3)
            } else {
                arbiter.update_with(&laws, intent, &state, scene, 1e-3)
            };
            faults += usize::from(out.flags.fault.is_some());
            sum += out.force.x + out.force.y;
            sum += path_fixture_force(p, &path, 500.0).map_or(0.0, |f| f.x);
            sum += attractive_field(p, targets[0].centre, 0.02, 20.0, 0.002).map_or(0.0, |f| f.y);
            sum += repulsive_field(p, obstacles[0].centre, 0.03, 20.0, 0.002).map_or(0.0, |f| f.x);
        }
        (sum, faults)
    });
    assert!(sum.is_finite());
    assert!(faults > 0, "the poisoned scene must have been seen");
    assert_eq!(allocations, 0);
}

#[test]
fn goal_directed_assistance_is_allocation_free() {
    use intent::core::assist::{
        Arbiter, ArbiterConfig, EffectorState, GoalArbitration, GoalDirected, Intent, LawSet,
        Scene, Sphere,
    };
    use intent::core::geometry::Vec2;
    let goals: [Sphere; 3] =
        core::array::from_fn(|g| Sphere::new(Vec2::new(0.05 * g as f64, 0.2), 0.01));
    let (force, allocations) = count_allocations(|| {
        let config = ArbiterConfig::default();
        let mut arbiter = Arbiter::new(config).ok()?;
        let (fixture, field, obstacle, stopping) = (
            config.path_fixture(),
            config.target_field_law(),
            config.obstacle_field_law(),
            config.stopping_law(),
        );
        let mut weights = [0.0; 3];
        let mut force = Vec2::default();
        for i in 0..1000 {
            let p = [0.2, 0.3, 0.5];
            // Every goal's law summed, then the most probable one's alone.
            let arbitration = if i % 2 == 0 {
                GoalArbitration::Posterior
            } else {
                GoalArbitration::MostProbable
            };
            let w = arbitration.weights(&p, 0.2, &mut weights).ok()?;
            let (follow, align) = (
                GoalDirected {
                    law: &fixture,
                    start: Vec2::default(),
                    goals: &goals,
                    weights: w,
                },
                GoalDirected {
                    law: &field,
                    start: Vec2::default(),
                    goals: &goals,
                    weights: w,
                },
            );
            let laws = LawSet {
                following: &follow,
                aligning: &align,
                avoiding: &obstacle,
                stopping: &stopping,
            };
            let state =
                EffectorState::new(Vec2::new(1e-4 * i as f64, 2e-4 * i as f64), Vec2::default());
            let intent = if i % 2 == 0 {
                Intent::Following
            } else {
                Intent::Aligning
            };
            force = arbiter
                .update_with(
                    &laws,
                    Some(intent),
                    &state,
                    &Scene::new(&[], &[], &[]),
                    0.001,
                )
                .force;
        }
        Some(force)
    });
    assert!(force.is_some());
    assert_eq!(allocations, 0);
}
