//! Assistance laws (paper §4, eq. 11–13) and the arbiter: each law against
//! its equation at hand-computed points (SI), the fixture against a
//! brute-force closest point, and properties of the arbiter over random
//! scenes, motions and intent sequences.

use intent::core::assist::{
    attractive_field, damping_force, fixture_gate, nearest_sphere, path_fixture_force,
    project_on_path, repulsive_field, saturate, ActiveLaw, Arbiter, ArbiterConfig, EffectorState,
    FieldParams, Intent, Law, LawOutput, LawSet, NoForce, PathFixture, Scene, Sphere, TargetField,
    DEFAULT_BLEND_TIME, DEFAULT_FORCE_LIMIT,
};
use intent::core::geometry::{Vec2, Vec3, Vector};
use intent::core::Error;
use proptest::prelude::*;

/// Absolute allowance for a handful of f64 operations on forces of a few N
/// and positions of a few cm (about 10⁴ ulps at 1 N).
const ROUNDING: f64 = 1e-12;

/// Servo period, s.
const DT: f64 = 1e-3;

/// Allowance on a per-tick force change: the arbiter's addition and the
/// test's subtraction each round at half an ulp of the force (≤ a few N),
/// so 8 ulps of the limit cover both with margin.
fn step_rounding(limit: f64) -> f64 {
    8.0 * f64::EPSILON * limit
}

fn v(x: f64, y: f64) -> Vec2 {
    Vec2::new(x, y)
}

fn close(a: Vec2, b: Vec2, tol: f64) -> bool {
    (a - b).norm() <= tol
}

fn assert_close(a: Vec2, b: Vec2, tol: f64) {
    assert!(close(a, b, tol), "{a:?} != {b:?} (tol {tol})");
}

/// The paper's scene (§5.1) in metres: origin → object → destination →
/// origin, object and destination of 8 mm radius, obstacle of 15 mm.
fn paper_path() -> [Vec2; 4] {
    [v(0.0, 0.0), v(-0.08, 0.05), v(0.08, 0.05), v(0.0, 0.0)]
}
fn paper_targets() -> [Sphere; 2] {
    [
        Sphere::new(v(-0.08, 0.05), 0.008),
        Sphere::new(v(0.08, 0.05), 0.008),
    ]
}
fn paper_obstacles() -> [Sphere; 1] {
    [Sphere::new(v(0.0, 0.045), 0.015)]
}

fn at_rest(p: Vec2) -> EffectorState {
    EffectorState::new(p, Vec2::ZERO)
}

// ---------------------------------------------------------------- Intent

#[test]
fn intent_indices_names_and_order_follow_table_2() {
    let names = ["following", "aligning", "avoiding", "stopping"];
    assert_eq!(Intent::ALL.len(), Intent::COUNT);
    for (i, intent) in Intent::ALL.iter().enumerate() {
        assert_eq!(intent.index(), i);
        assert_eq!(Intent::from_index(i), Some(*intent));
        assert_eq!(intent.name(), names[i]);
        assert_eq!(intent.to_string(), names[i]);
        assert_eq!(Intent::from_name(names[i]), Some(*intent));
        assert_eq!(Intent::from_name(&names[i].to_uppercase()), Some(*intent));
    }
    assert_eq!(Intent::from_index(4), None);
    assert_eq!(Intent::from_name("hovering"), None);
    assert_eq!(Intent::ALL[0], Intent::Following);
    assert_eq!(Intent::ALL[3], Intent::Stopping);
}

// ---------------------------------------------------------------- fixture

#[test]
fn fixture_on_a_straight_segment_by_hand() {
    // k_o = 500 N/m; 4 mm above the x axis: 2 N down; 2 mm below: 1 N up.
    let path = [v(0.0, 0.0), v(0.1, 0.0)];
    assert_close(
        path_fixture_force(v(0.05, 0.004), &path, 500.0).unwrap(),
        v(0.0, -2.0),
        ROUNDING,
    );
    assert_close(
        path_fixture_force(v(0.03, -0.002), &path, 500.0).unwrap(),
        v(0.0, 1.0),
        ROUNDING,
    );
    assert_close(
        path_fixture_force(v(0.07, 0.0), &path, 500.0).unwrap(),
        v(0.0, 0.0),
        ROUNDING,
    );
    // Zero tangential stiffness: past either end the hand is held on the
    // line, never pulled back along it.
    assert_close(
        path_fixture_force(v(0.15, 0.004), &path, 500.0).unwrap(),
        v(0.0, -2.0),
        ROUNDING,
    );
    assert_close(
        path_fixture_force(v(-0.05, -0.004), &path, 500.0).unwrap(),
        v(0.0, 2.0),
        ROUNDING,
    );
    // A slanted segment: (0,0)→(0.03,0.04) has unit normal (−0.8, 0.6);
    // 5 mm along the normal: 2.5 N back along −normal.
    let slanted = [v(0.0, 0.0), v(0.03, 0.04)];
    let p = v(0.015, 0.02) + v(-0.8, 0.6) * 0.005;
    assert_close(
        path_fixture_force(p, &slanted, 500.0).unwrap(),
        v(2.0, -1.5),
        ROUNDING,
    );
}

#[test]
fn fixture_on_a_polyline_corner_by_hand() {
    let path = [v(0.0, 0.0), v(0.1, 0.0), v(0.1, 0.1)];
    // Outside the convex corner the closest point is the vertex (0.1, 0).
    assert_close(
        path_fixture_force(v(0.104, -0.003), &path, 500.0).unwrap(),
        v(-2.0, 1.5),
        ROUNDING,
    );
    // Near the second segment: pushed along −x toward x = 0.1.
    assert_close(
        path_fixture_force(v(0.097, 0.05), &path, 500.0).unwrap(),
        v(1.5, 0.0),
        ROUNDING,
    );
    // Inside the corner: 4 mm from the first segment, 5 mm from the second.
    let proj = project_on_path(v(0.095, 0.004), &path).unwrap().unwrap();
    assert_eq!(proj.segment, 0);
    assert!((proj.distance - 0.004).abs() < ROUNDING);
    assert_close(
        path_fixture_force(v(0.095, 0.004), &path, 500.0).unwrap(),
        v(0.0, -2.0),
        ROUNDING,
    );
}

#[test]
fn fixture_skips_repeated_waypoints_and_rejects_bad_paths() {
    let path = [v(0.0, 0.0), v(0.0, 0.0), v(0.1, 0.0), v(0.1, 0.0)];
    // The only real segment is extended both ways.
    assert_close(
        path_fixture_force(v(-0.02, 0.004), &path, 500.0).unwrap(),
        v(0.0, -2.0),
        ROUNDING,
    );
    assert_close(
        path_fixture_force(v(0.2, 0.004), &path, 500.0).unwrap(),
        v(0.0, -2.0),
        ROUNDING,
    );
    // All vertices equal: no direction, no force.
    let point = [v(0.01, 0.01); 3];
    assert_eq!(project_on_path(v(0.0, 0.0), &point), Ok(None));
    assert_eq!(
        path_fixture_force(v(0.0, 0.0), &point, 500.0),
        Ok(Vec2::ZERO)
    );
    assert!(matches!(
        path_fixture_force(v(0.0, 0.0), &path[..1], 500.0),
        Err(Error::BufferTooSmall { .. })
    ));
    assert!(matches!(
        path_fixture_force(v(f64::NAN, 0.0), &path, 500.0),
        Err(Error::NonFinite {
            what: "position",
            ..
        })
    ));
    let bad = [v(0.0, 0.0), v(f64::INFINITY, 0.0)];
    assert_eq!(
        path_fixture_force(v(0.0, 0.0), &bad, 500.0),
        Err(Error::NonFinite {
            what: "path",
            index: 1
        })
    );
    assert!(path_fixture_force(v(0.0, 0.0), &path, -1.0).is_err());
    assert!(path_fixture_force(v(0.0, 0.0), &path, f64::NAN).is_err());
}

#[test]
fn fixture_switches_off_within_the_obstacle_field_radius_eq_11() {
    // Obstacle radius 15 mm + margin 15 mm: r = 30 mm (exact in binary:
    // 0.03 is twice 0.015). d = r is inside (eq. 11: k_o = 0 for d ≤ r).
    let obstacles = [Sphere::new(v(0.0, 0.0), 0.015)];
    assert_eq!(fixture_gate(v(0.03, 0.0), &obstacles, 0.015), Some(0));
    assert_eq!(fixture_gate(v(0.0, -0.03), &obstacles, 0.015), Some(0));
    assert_eq!(fixture_gate(v(0.030_000_1, 0.0), &obstacles, 0.015), None);
    assert_eq!(fixture_gate(v(0.0, 0.0), &[], 0.015), None);

    let path = [v(-0.1, 0.004), v(0.1, 0.004)];
    let scene = Scene::new(&path, &[], &obstacles);
    let law = PathFixture {
        stiffness: 500.0,
        obstacle_margin: 0.015,
    };
    let inside = law.evaluate(&at_rest(v(0.03, 0.0)), &scene).unwrap();
    assert_eq!(inside.force, Vec2::ZERO);
    assert_eq!(inside.active, ActiveLaw::FixtureSuspended { obstacle: 0 });
    let outside = law.evaluate(&at_rest(v(0.031, 0.0)), &scene).unwrap();
    assert_eq!(outside.active, ActiveLaw::PathFixture);
    assert_close(outside.force, v(0.0, 2.0), ROUNDING);
}

/// Distance from `p` to the path with extended ends, by sampling each piece
/// densely: the segments, plus rays of `RAY` m before the start and after
/// the end. Returns (distance, sample spacing).
fn brute_force_distance(p: Vec2, path: &[Vec2]) -> (f64, f64) {
    const SAMPLES: usize = 4000;
    const RAY: f64 = 0.6;
    let mut best = f64::INFINITY;
    let mut spacing: f64 = 0.0;
    let mut sample = |a: Vec2, b: Vec2| {
        spacing = spacing.max((b - a).norm() / SAMPLES as f64);
        for i in 0..=SAMPLES {
            let q = a + (b - a) * (i as f64 / SAMPLES as f64);
            best = best.min((p - q).norm());
        }
    };
    for w in path.windows(2) {
        sample(w[0], w[1]);
    }
    let n = path.len();
    let t0 = (path[1] - path[0]) * (1.0 / (path[1] - path[0]).norm());
    let t1 = (path[n - 1] - path[n - 2]) * (1.0 / (path[n - 1] - path[n - 2]).norm());
    sample(path[0], path[0] - t0 * RAY);
    sample(path[n - 1], path[n - 1] + t1 * RAY);
    (best, spacing)
}

fn vec2_in(range: f64) -> impl Strategy<Value = Vec2> {
    (-range..range, -range..range).prop_map(|(x, y)| v(x, y))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// The fixture's distance is the brute-force minimum (within the sample
    /// spacing), its force is k·(c − p) with c on the path, and it has no
    /// part along the segment whenever c lies inside a segment or on a ray.
    #[test]
    fn fixture_matches_brute_force_closest_point(
        path in prop::collection::vec(vec2_in(0.1), 2..6),
        p in vec2_in(0.15),
        k in 1.0f64..1000.0,
    ) {
        let lengths_ok = path.windows(2).all(|w| (w[1] - w[0]).norm() > 1e-3);
        prop_assume!(lengths_ok);
        let proj = project_on_path(p, &path).unwrap().unwrap();
        let (brute, spacing) = brute_force_distance(p, &path);
        prop_assert!(proj.distance <= brute + ROUNDING, "{} > {}", proj.distance, brute);
        prop_assert!(brute - proj.distance <= spacing, "{} vs {}", proj.distance, brute);
        let f = path_fixture_force(p, &path, k).unwrap();
        prop_assert!((f.norm() - k * proj.distance).abs() <= ROUNDING * k);
        let a = path[proj.segment];
        let b = path[proj.segment + 1];
        // c lies on the segment's line.
        prop_assert!((proj.point - a).cross(b - a).abs() <= ROUNDING);
        let interior = proj.s > 1e-9 && proj.s < 1.0 - 1e-9;
        let on_ray = (proj.segment == 0 && proj.s < 0.0)
            || (proj.segment == path.len() - 2 && proj.s > 1.0);
        if interior || on_ray {
            prop_assert!(f.dot(proj.tangent).abs() <= ROUNDING * k);
        }
    }
}

// ---------------------------------------------------------------- fields

#[test]
fn target_field_by_hand_eq_12() {
    // Target of 8 mm + 12 mm margin: r = 20 mm, k = 20 N/m. At d = 12 mm in
    // the direction (0.6, 0.8): |f| = 20·(0.020 − 0.012) = 0.16 N toward c.
    let c = v(0.08, 0.05);
    let p = c + v(0.6, 0.8) * 0.012;
    let f = attractive_field(p, c, 0.02, 20.0, 0.002).unwrap();
    assert_close(f, v(-0.096, -0.128), ROUNDING);
    // Eq. 13 is the same magnitude away from the centre.
    let f = repulsive_field(p, c, 0.02, 20.0, 0.002).unwrap();
    assert_close(f, v(0.096, 0.128), ROUNDING);
}

#[test]
fn fields_vanish_at_and_beyond_the_radius() {
    // Centre at the origin so d = r is exact: 0.02 = hypot(0.02, 0).
    let c = Vec2::ZERO;
    for field in [attractive_field::<Vec2>, repulsive_field::<Vec2>] {
        assert_eq!(
            field(v(0.02, 0.0), c, 0.02, 20.0, 0.002).unwrap().norm(),
            0.0
        );
        assert_eq!(
            field(v(0.0, -0.02), c, 0.02, 20.0, 0.002).unwrap().norm(),
            0.0
        );
        assert_eq!(
            field(v(0.0201, 0.0), c, 0.02, 20.0, 0.002).unwrap(),
            Vec2::ZERO
        );
        assert_eq!(
            field(v(1.0, 1.0), c, 0.02, 20.0, 0.002).unwrap(),
            Vec2::ZERO
        );
        // Just inside: k(r − d) = 20·1e-5 = 2e-4 N.
        let f = field(v(0.019_99, 0.0), c, 0.02, 20.0, 0.002).unwrap();
        assert!((f.norm() - 2e-4).abs() < ROUNDING);
    }
}

#[test]
fn field_centre_ramp_is_continuous_and_zero_at_the_centre() {
    let c = Vec2::ZERO;
    let (r, k, core) = (0.02, 20.0, 0.002);
    // At the centre: zero, not NaN.
    assert_eq!(attractive_field(c, c, r, k, core).unwrap(), Vec2::ZERO);
    assert_eq!(repulsive_field(c, c, r, k, core).unwrap(), Vec2::ZERO);
    // At d = core both forms give k(r − core) = 0.36 N.
    let f = attractive_field(v(core, 0.0), c, r, k, core).unwrap();
    assert_close(f, v(-0.36, 0.0), ROUNDING);
    // Inside: k(r − d)·d/core = 20·0.019·0.5 = 0.19 N at d = 1 mm.
    let f = attractive_field(v(0.0, 0.001), c, r, k, core).unwrap();
    assert_close(f, v(0.0, -0.19), ROUNDING);
}

#[test]
fn crossing_the_target_centre_does_not_chatter() {
    // Sweep through the centre in 1 µm steps. Inside the core the force is
    // k(r − d)(c − x)/core, whose gradient norm is at most k(r + core)/core;
    // eq. 12 taken literally would flip by 2k·r = 0.8 N in one step.
    let (r, k, core) = (0.02, 20.0, 0.002);
    let step = 1e-6;
    let lipschitz = k * (r + core) / core;
    let mut prev = attractive_field(v(-0.005, 0.0), Vec2::ZERO, r, k, core).unwrap();
    let mut largest: f64 = 0.0;
    for i in 1..=10_000 {
        let p = v(-0.005 + i as f64 * step, 0.0);
        let f = attractive_field(p, Vec2::ZERO, r, k, core).unwrap();
        assert!(f.is_finite());
        largest = largest.max((f - prev).norm());
        prev = f;
    }
    assert!(largest <= lipschitz * step + ROUNDING, "{largest}");
    assert!(largest < 2.0 * k * r / 1000.0);
}

#[test]
fn field_arguments_are_checked() {
    let c = Vec2::ZERO;
    let p = v(0.01, 0.0);
    assert!(attractive_field(v(f64::NAN, 0.0), c, 0.02, 20.0, 0.002).is_err());
    assert!(attractive_field(p, v(0.0, f64::INFINITY), 0.02, 20.0, 0.002).is_err());
    assert!(attractive_field(p, c, f64::NAN, 20.0, 0.002).is_err());
    assert!(attractive_field(p, c, -0.02, 20.0, 0.002).is_err());
    assert!(attractive_field(p, c, 0.02, -20.0, 0.002).is_err());
    assert!(attractive_field(p, c, 0.02, 20.0, 0.0).is_err());
    assert!(repulsive_field(p, c, 0.02, 20.0, f64::NAN).is_err());
}

#[test]
fn laws_work_in_three_dimensions() {
    let path = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 0.1)];
    let f = path_fixture_force(Vec3::new(0.003, 0.004, 0.05), &path, 500.0).unwrap();
    assert!((f - Vec3::new(-1.5, -2.0, 0.0)).norm() < ROUNDING);
    let f = attractive_field(
        Vec3::new(0.0, 0.0, 0.012),
        Vec3::new(0.0, 0.0, 0.0),
        0.02,
        20.0,
        0.002,
    )
    .unwrap();
    assert!((f - Vec3::new(0.0, 0.0, -0.16)).norm() < ROUNDING);
    let mut arbiter = Arbiter::<Vec3>::new(ArbiterConfig::paper()).unwrap();
    let scene = Scene::new(&path, &[], &[]);
    let out = arbiter.update(
        Some(Intent::Following),
        &EffectorState::new(Vec3::new(0.003, 0.004, 0.05), Vec3::ZERO),
        &scene,
        DT,
    );
    assert!((out.force - Vec3::new(-1.5, -2.0, 0.0)).norm() < ROUNDING);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Eq. 12 in polar form, written out here from d: zero for d > r,
    /// k(r − d) toward the centre for core ≤ d ≤ r, k(r − d)·d/core inside.
    #[test]
    fn fields_follow_eq_12_and_13(
        c in vec2_in(0.1),
        offset in vec2_in(0.05),
        r in 0.001f64..0.05,
        k in 0.0f64..100.0,
        core in 0.0005f64..0.005,
    ) {
        let p = c + offset;
        let d = offset.norm();
        let f = attractive_field(p, c, r, k, core).unwrap();
        let g = repulsive_field(p, c, r, k, core).unwrap();
        prop_assert_eq!(g, -f);
        let expected = if d > r { 0.0 } else if d >= core { k * (r - d) } else { k * (r - d) * d / core };
        prop_assert!((f.norm() - expected).abs() <= ROUNDING);
        if d > 1e-9 && expected > 0.0 {
            // Toward the centre, along the line through it.
            let u = offset * (-1.0 / d);
            prop_assert!((f.dot(u) - expected).abs() <= ROUNDING);
            prop_assert!(f.cross(u).abs() <= ROUNDING);
        }
    }
}

#[test]
fn nearest_sphere_and_damping_by_hand() {
    let spheres = paper_targets();
    assert_eq!(nearest_sphere(v(-0.05, 0.0), &spheres), Some(0));
    assert_eq!(nearest_sphere(v(0.05, 0.0), &spheres), Some(1));
    // Equidistant: the lower index.
    assert_eq!(nearest_sphere(v(0.0, 0.0), &spheres), Some(0));
    assert_eq!(nearest_sphere::<Vec2>(v(0.0, 0.0), &[]), None);
    assert_close(
        damping_force(v(0.1, -0.2), 2.0).unwrap(),
        v(-0.2, 0.4),
        ROUNDING,
    );
    assert!(damping_force(v(f64::NAN, 0.0), 2.0).is_err());
    assert!(damping_force(v(0.0, 0.0), -2.0).is_err());
}

#[test]
fn target_law_uses_the_nearest_target_field_radius() {
    let targets = paper_targets();
    let scene = Scene::new(&[], &targets, &[]);
    let law = TargetField::default();
    // 12 mm right of the destination: r = 8 + 12 = 20 mm, 0.16 N toward it.
    let out = law.evaluate(&at_rest(v(0.092, 0.05)), &scene).unwrap();
    assert_eq!(out.active, ActiveLaw::TargetField { index: 1 });
    assert_close(out.force, v(-0.16, 0.0), ROUNDING);
    let empty = Scene::<Vec2>::new(&[], &[], &[]);
    assert_eq!(
        law.evaluate(&at_rest(v(0.0, 0.0)), &empty).unwrap(),
        LawOutput::NONE
    );
}

// ---------------------------------------------------------------- arbiter

#[test]
fn paper_mode_switches_instantly() {
    let path = paper_path();
    let targets = paper_targets();
    let obstacles = paper_obstacles();
    let scene = Scene::new(&path, &targets, &obstacles);
    let mut arbiter = Arbiter::new(ArbiterConfig::paper()).unwrap();
    // 3 mm above the object→destination segment (y = 0.05), 70 mm from the
    // obstacle (its field reaches 30 mm), 7.8 mm from the first segment:
    // 1.5 N down at once.
    let p = v(-0.07, 0.053);
    let out = arbiter.update(Some(Intent::Following), &at_rest(p), &scene, DT);
    assert_eq!(out.active, ActiveLaw::PathFixture);
    assert_close(out.force, v(0.0, -1.5), ROUNDING);
    assert!(!out.flags.blending && out.flags.fault.is_none());
    // Aligning: the object field, r = 20 mm, d = hypot(0.01, 0.003).
    let out = arbiter.update(Some(Intent::Aligning), &at_rest(p), &scene, DT);
    assert_eq!(out.active, ActiveLaw::TargetField { index: 0 });
    let d = (0.01f64).hypot(0.003);
    let expected = (v(-0.08, 0.05) - p) * (20.0 * (0.02 - d) / d);
    assert_close(out.force, expected, ROUNDING);
    // No decision: nothing.
    let out = arbiter.update(None, &at_rest(p), &scene, DT);
    assert_eq!((out.force, out.active), (Vec2::ZERO, ActiveLaw::None));
}

#[test]
fn default_mode_ramps_in_and_blends_linearly_on_a_switch() {
    let path = paper_path();
    let targets = paper_targets();
    let scene = Scene::new(&path, &targets, &[]);
    let mut arbiter = Arbiter::default();
    let ticks = (DEFAULT_BLEND_TIME / DT).round() as usize;
    let p = v(-0.07, 0.053);
    let fixture = v(0.0, -1.5);
    // Start-up: from zero to the fixture force in `ticks` equal steps.
    for i in 1..=ticks + 5 {
        let out = arbiter.update(Some(Intent::Following), &at_rest(p), &scene, DT);
        let alpha = (i as f64 / ticks as f64).min(1.0);
        assert_close(out.force, fixture * alpha, 1e-9);
    }
    // Following → aligning at rest: (1 − α)·fixture + α·field.
    let d = (0.01f64).hypot(0.003);
    let field = (v(-0.08, 0.05) - p) * (20.0 * (0.02 - d) / d);
    for i in 1..=ticks + 5 {
        let out = arbiter.update(Some(Intent::Aligning), &at_rest(p), &scene, DT);
        let alpha = (i as f64 / ticks as f64).min(1.0);
        assert_close(out.force, fixture * (1.0 - alpha) + field * alpha, 1e-9);
        assert_eq!(out.flags.blending, i < ticks);
    }
    // A switch half-way through a blend starts from where the output is.
    let _ = arbiter.update(Some(Intent::Following), &at_rest(p), &scene, DT);
    let mid = arbiter.update(Some(Intent::Following), &at_rest(p), &scene, DT);
    let next = arbiter.update(Some(Intent::Stopping), &at_rest(p), &scene, DT);
    assert_close(next.force, mid.force * (1.0 - 1.0 / ticks as f64), 1e-9);
}

#[test]
fn output_is_clamped_to_the_device_limit_keeping_direction() {
    let path = [v(0.0, 0.0), v(0.1, 0.0)];
    let scene = Scene::new(&path, &[], &[]);
    let mut arbiter = Arbiter::new(ArbiterConfig::paper()).unwrap();
    // 10 mm off: 5 N asked, 3.3 N given, straight down.
    let out = arbiter.update(Some(Intent::Following), &at_rest(v(0.05, 0.01)), &scene, DT);
    assert!(out.flags.saturated);
    assert!(out.force.norm() <= DEFAULT_FORCE_LIMIT);
    assert!((out.force.norm() - DEFAULT_FORCE_LIMIT).abs() < ROUNDING);
    assert!(out.force.x.abs() < ROUNDING && out.force.y < 0.0);
    let (f, scaled) = saturate(v(3.0, 4.0), 1.0);
    assert!(scaled && f.norm() <= 1.0 && (f - v(0.6, 0.8)).norm() < ROUNDING);
    assert_eq!(saturate(v(0.3, 0.4), 1.0), (v(0.3, 0.4), false));
    assert_eq!(saturate(v(f64::NAN, 0.0), 1.0), (Vec2::ZERO, true));
}

#[test]
fn crossing_the_fixture_switch_radius_is_blended() {
    // The hand slides along y = 4 mm above a path on the x axis, through the
    // field of an obstacle at (0.05, 0.0): the fixture's 2 N switches off at
    // 30 mm from the centre and back on when the hand leaves.
    let path = [v(0.0, 0.0), v(0.1, 0.0)];
    let obstacles = [Sphere::new(v(0.05, 0.0), 0.015)];
    let scene = Scene::new(&path, &[], &obstacles);
    let speed = 0.1; // m/s
    let run = |config: ArbiterConfig| {
        let mut arbiter = Arbiter::new(config).unwrap();
        let mut prev = Vec2::ZERO;
        let mut largest: f64 = 0.0;
        let mut saw_suspended = false;
        for i in 0..1000 {
            let p = v(i as f64 * speed * DT, 0.004);
            let out = arbiter.update(
                Some(Intent::Following),
                &EffectorState::new(p, v(speed, 0.0)),
                &scene,
                DT,
            );
            saw_suspended |= matches!(out.active, ActiveLaw::FixtureSuspended { obstacle: 0 });
            if i > 100 {
                largest = largest.max((out.force - prev).norm());
            }
            prev = out.force;
        }
        assert!(saw_suspended);
        largest
    };
    // Paper: the full 2 N step at the radius.
    assert!((run(ArbiterConfig::paper()) - 2.0).abs() < ROUNDING);
    // Blended: 2 N spread over the blend time, 2 N·dt/T per tick.
    let blended = run(ArbiterConfig::default());
    assert!(
        blended <= 2.0 * DT / DEFAULT_BLEND_TIME + ROUNDING,
        "{blended}"
    );
}

/// The fixture's path changes under the arbiter (the next segment of a
/// task): stepped unless the caller says so, blended after `restart_blend`.
#[test]
fn restart_blend_spreads_a_change_of_scene_over_the_blend_time() {
    let first = [v(0.0, 0.0), v(0.1, 0.0)];
    let second = [v(0.0, 0.004), v(0.1, 0.004)];
    let p = v(0.05, 0.002);
    let ticks = (DEFAULT_BLEND_TIME / DT).round() as usize;
    let run = |restart: bool| {
        let mut arbiter = Arbiter::default();
        for _ in 0..2 * ticks {
            arbiter.update(
                Some(Intent::Following),
                &at_rest(p),
                &Scene::new(&first, &[], &[]),
                DT,
            );
        }
        // 2 mm below the second line: from 1 N down to 1 N up.
        assert_close(arbiter.force(), v(0.0, -1.0), 1e-12);
        if restart {
            arbiter.restart_blend();
        }
        let mut forces = vec![arbiter.force()];
        for _ in 0..2 * ticks {
            let out = arbiter.update(
                Some(Intent::Following),
                &at_rest(p),
                &Scene::new(&second, &[], &[]),
                DT,
            );
            assert_eq!(out.active, ActiveLaw::PathFixture);
            forces.push(out.force);
        }
        forces
    };
    let stepped = run(false);
    assert_close(stepped[1], v(0.0, 1.0), 1e-12);
    let blended = run(true);
    for (i, f) in blended.iter().enumerate() {
        let alpha = (i as f64 / ticks as f64).min(1.0);
        assert_close(*f, v(0.0, -1.0 + 2.0 * alpha), 1e-9);
    }
}

#[test]
fn damping_and_the_stopping_law() {
    let scene = Scene::<Vec2>::new(&[], &[], &[]);
    let config = ArbiterConfig {
        stopping_damping: 2.0,
        damping: 1.0,
        ..ArbiterConfig::paper()
    };
    let mut arbiter = Arbiter::new(config).unwrap();
    let state = EffectorState::new(v(0.0, 0.0), v(0.1, -0.2));
    // Stopping: −2·v from the law, −1·v added: −3·v.
    let out = arbiter.update(Some(Intent::Stopping), &state, &scene, DT);
    assert_eq!(out.active, ActiveLaw::Damping);
    assert_close(out.force, v(-0.3, 0.6), ROUNDING);
    // Following without a path: no law, the extra damping only.
    let out = arbiter.update(Some(Intent::Following), &state, &scene, DT);
    assert_eq!(out.active, ActiveLaw::None);
    assert_close(out.force, v(-0.1, 0.2), ROUNDING);
    // Default stopping law: none.
    let mut arbiter = Arbiter::new(ArbiterConfig::paper()).unwrap();
    let out = arbiter.update(Some(Intent::Stopping), &state, &scene, DT);
    assert_eq!((out.force, out.active), (Vec2::ZERO, ActiveLaw::None));
}

#[test]
fn bad_input_gives_zero_force_and_a_fault_flag() {
    let path = paper_path();
    let targets = paper_targets();
    let obstacles = paper_obstacles();
    let good = Scene::new(&path, &targets, &obstacles);
    let p = v(-0.06, 0.047);
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let bad_path = [v(0.0, 0.0), v(nan, 0.05)];
    let bad_target = [Sphere::new(v(0.0, 0.0), inf)];
    let negative = [Sphere::new(v(0.0, 0.0), -0.01)];
    let bad_obstacle = [Sphere::new(v(0.0, -inf), 0.01)];
    let cases: [(EffectorState, Scene, f64, Error); 10] = [
        (
            at_rest(v(nan, 0.0)),
            good,
            DT,
            Error::NonFinite {
                what: "position",
                index: 0,
            },
        ),
        (
            at_rest(v(0.0, inf)),
            good,
            DT,
            Error::NonFinite {
                what: "position",
                index: 0,
            },
        ),
        (
            EffectorState::new(p, v(0.0, nan)),
            good,
            DT,
            Error::NonFinite {
                what: "velocity",
                index: 0,
            },
        ),
        (
            at_rest(p),
            good,
            nan,
            Error::NonFinite {
                what: "dt",
                index: 0,
            },
        ),
        (at_rest(p), good, 0.0, Error::OutOfRange { what: "dt" }),
        (at_rest(p), good, -DT, Error::OutOfRange { what: "dt" }),
        (
            at_rest(p),
            Scene::new(&bad_path, &targets, &obstacles),
            DT,
            Error::NonFinite {
                what: "path",
                index: 1,
            },
        ),
        (
            at_rest(p),
            Scene::new(&path, &bad_target, &obstacles),
            DT,
            Error::NonFinite {
                what: "targets",
                index: 0,
            },
        ),
        (
            at_rest(p),
            Scene::new(&path, &targets, &negative),
            DT,
            Error::OutOfRange {
                what: "obstacle radius",
            },
        ),
        (
            at_rest(p),
            Scene::new(&path, &targets, &bad_obstacle),
            DT,
            Error::NonFinite {
                what: "obstacles",
                index: 0,
            },
        ),
    ];
    let config = ArbiterConfig {
        rate_limit: Some(50.0),
        ..ArbiterConfig::default()
    };
    for (state, scene, dt, error) in cases {
        for intent in Intent::ALL {
            let mut arbiter = Arbiter::new(config).unwrap();
            for _ in 0..200 {
                arbiter.update(Some(intent), &at_rest(p), &good, DT);
            }
            let out = arbiter.update(Some(intent), &state, &scene, dt);
            assert_eq!(out.force, Vec2::ZERO);
            assert_eq!(out.flags.fault, Some(error));
            assert_eq!(out.active, ActiveLaw::None);
            // Recovery ramps in from zero, within the rate limit.
            let out = arbiter.update(Some(intent), &at_rest(p), &good, DT);
            assert!(out.flags.fault.is_none());
            assert!(out.force.norm() <= 50.0 * DT + ROUNDING);
        }
    }
}

#[test]
fn user_laws_plug_in_and_their_faults_are_caught() {
    let scene = Scene::<Vec2>::new(&[], &[], &[]);
    // A constant push to the right, labelled 7.
    let push = |_: &EffectorState, _: &Scene<'_>| -> Result<LawOutput, Error> {
        Ok(LawOutput {
            force: v(1.0, 0.0),
            active: ActiveLaw::Custom { id: 7 },
        })
    };
    let broken = |_: &EffectorState, _: &Scene<'_>| -> Result<LawOutput, Error> {
        Ok(LawOutput {
            force: v(f64::NAN, 0.0),
            active: ActiveLaw::Custom { id: 8 },
        })
    };
    let failing = |_: &EffectorState, _: &Scene<'_>| -> Result<LawOutput, Error> {
        Err(Error::OutOfRange { what: "mine" })
    };
    let laws = LawSet {
        following: &push,
        aligning: &broken,
        avoiding: &failing,
        stopping: &NoForce,
    };
    let mut arbiter = Arbiter::new(ArbiterConfig::paper()).unwrap();
    let state = at_rest(v(0.0, 0.0));
    let out = arbiter.update_with(&laws, Some(Intent::Following), &state, &scene, DT);
    assert_eq!(
        (out.force, out.active),
        (v(1.0, 0.0), ActiveLaw::Custom { id: 7 })
    );
    let out = arbiter.update_with(&laws, Some(Intent::Aligning), &state, &scene, DT);
    assert_eq!(out.force, Vec2::ZERO);
    assert_eq!(
        out.flags.fault,
        Some(Error::NonFinite {
            what: "law force",
            index: 0
        })
    );
    let out = arbiter.update_with(&laws, Some(Intent::Avoiding), &state, &scene, DT);
    assert_eq!(out.flags.fault, Some(Error::OutOfRange { what: "mine" }));
    let out = arbiter.update_with(&laws, Some(Intent::Stopping), &state, &scene, DT);
    assert_eq!(
        (out.force, out.active, out.flags.fault),
        (Vec2::ZERO, ActiveLaw::None, None)
    );
}

#[test]
fn invalid_settings_are_rejected() {
    let ok = ArbiterConfig::default();
    assert!(ok.validate().is_ok());
    let cases = [
        (
            ArbiterConfig {
                fixture_stiffness: -1.0,
                ..ok
            },
            "fixture stiffness",
        ),
        (
            ArbiterConfig {
                blend_time: -0.1,
                ..ok
            },
            "blend time",
        ),
        (
            ArbiterConfig {
                force_limit: 0.0,
                ..ok
            },
            "force limit",
        ),
        (
            ArbiterConfig {
                damping: -1.0,
                ..ok
            },
            "damping",
        ),
        (
            ArbiterConfig {
                stopping_damping: -1.0,
                ..ok
            },
            "stopping damping",
        ),
        (
            ArbiterConfig {
                rate_limit: Some(0.0),
                ..ok
            },
            "rate limit",
        ),
        (
            ArbiterConfig {
                target_field: FieldParams {
                    margin: 0.0,
                    ..FieldParams::TARGET
                },
                ..ok
            },
            "field margin",
        ),
        (
            ArbiterConfig {
                obstacle_field: FieldParams {
                    core_radius: -1.0,
                    ..FieldParams::OBSTACLE
                },
                ..ok
            },
            "core radius",
        ),
    ];
    for (config, what) in cases {
        assert_eq!(
            Arbiter::<Vec2>::new(config).err(),
            Some(Error::OutOfRange { what })
        );
    }
    let nan = ArbiterConfig {
        force_limit: f64::NAN,
        ..ok
    };
    assert!(matches!(
        Arbiter::<Vec2>::new(nan),
        Err(Error::NonFinite {
            what: "force limit",
            ..
        })
    ));
    let mut arbiter = Arbiter::<Vec2>::default();
    assert!(arbiter.set_config(nan).is_err());
    assert_eq!(arbiter.config(), &ok);
}

#[test]
fn lowering_the_limit_takes_effect_at_once_even_with_a_rate_limit() {
    let path = [v(0.0, 0.0), v(0.1, 0.0)];
    let scene = Scene::new(&path, &[], &[]);
    let config = ArbiterConfig {
        rate_limit: Some(10.0),
        ..ArbiterConfig::paper()
    };
    let mut arbiter = Arbiter::new(config).unwrap();
    let state = at_rest(v(0.05, 0.01)); // 5 N asked
    for _ in 0..1000 {
        arbiter.update(Some(Intent::Following), &state, &scene, DT);
    }
    assert!((arbiter.force().norm() - DEFAULT_FORCE_LIMIT).abs() < ROUNDING);
    arbiter
        .set_config(ArbiterConfig {
            force_limit: 1.0,
            ..config
        })
        .unwrap();
    let out = arbiter.update(Some(Intent::Following), &state, &scene, DT);
    assert!(out.force.norm() <= 1.0);
    assert!((out.force.norm() - 1.0).abs() < ROUNDING);
}

// ---------------------------------------------------------------- properties

/// One tick of a random run: intent (4 = none), position, velocity, dt, and
/// which value (if any) is poisoned with a NaN or an infinity.
#[derive(Clone, Debug)]
struct Tick {
    intent: usize,
    position: Vec2,
    velocity: Vec2,
    dt: f64,
    poison: Option<(usize, f64)>,
}

fn tick(faults: bool) -> impl Strategy<Value = Tick> {
    let poison = if faults {
        prop::option::weighted(
            0.05,
            (
                0usize..6,
                prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
            ),
        )
        .boxed()
    } else {
        Just(None).boxed()
    };
    (
        0usize..5,
        vec2_in(0.12),
        vec2_in(1.0),
        0.0005f64..0.002,
        poison,
    )
        .prop_map(|(intent, position, velocity, dt, poison)| Tick {
            intent,
            position,
            velocity,
            dt,
            poison,
        })
}

#[derive(Clone, Debug)]
struct RandomScene {
    path: Vec<Vec2>,
    targets: Vec<Sphere>,
    obstacles: Vec<Sphere>,
}

fn sphere() -> impl Strategy<Value = Sphere> {
    (vec2_in(0.1), 0.0f64..0.02).prop_map(|(c, r)| Sphere::new(c, r))
}

fn scene() -> impl Strategy<Value = RandomScene> {
    (
        prop::collection::vec(vec2_in(0.1), 0..6),
        prop::collection::vec(sphere(), 0..4),
        prop::collection::vec(sphere(), 0..4),
    )
        .prop_map(|(path, targets, obstacles)| RandomScene {
            path,
            targets,
            obstacles,
        })
}

fn config(rate: bool) -> impl Strategy<Value = ArbiterConfig> {
    (
        prop_oneof![Just(0.0), 0.001f64..0.2],
        0.5f64..5.0,
        0.0f64..5.0,
        0.0f64..5.0,
        10.0f64..2000.0,
        1.0f64..2000.0,
    )
        .prop_map(
            move |(blend_time, force_limit, damping, stopping_damping, k, r)| ArbiterConfig {
                fixture_stiffness: k,
                blend_time,
                force_limit,
                damping,
                stopping_damping,
                rate_limit: rate.then_some(r),
                ..ArbiterConfig::default()
            },
        )
}

/// Runs `ticks` through a fresh arbiter, poisoning values as asked, and
/// returns each tick's (dt, output).
fn run(
    config: ArbiterConfig,
    scene: &RandomScene,
    ticks: &[Tick],
) -> Vec<(f64, intent::core::assist::ArbiterOutput)> {
    let mut arbiter = Arbiter::new(config).unwrap();
    ticks
        .iter()
        .map(|t| {
            let mut state = EffectorState::new(t.position, t.velocity);
            let mut dt = t.dt;
            let mut path = scene.path.clone();
            let mut targets = scene.targets.clone();
            let mut obstacles = scene.obstacles.clone();
            if let Some((which, bad)) = t.poison {
                match which {
                    0 => state.position.x = bad,
                    1 => state.velocity.y = bad,
                    2 => dt = bad,
                    3 => path.push(v(0.0, bad)),
                    4 => targets.push(Sphere::new(v(0.0, 0.0), bad)),
                    _ => obstacles.push(Sphere::new(v(bad, 0.0), 0.01)),
                }
            }
            let scene = Scene::new(&path, &targets, &obstacles);
            let out = arbiter.update(Intent::from_index(t.intent), &state, &scene, dt);
            if t.poison.is_some() {
                assert!(out.flags.fault.is_some(), "poisoned tick not flagged");
            }
            (dt, out)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Whatever the scene, motion, intents or poison: finite, never above
    /// the limit (no tolerance), zero with a flag on a fault.
    #[test]
    fn output_is_finite_and_within_the_limit(
        config in config(false),
        rate in any::<bool>(),
        scene in scene(),
        ticks in prop::collection::vec(tick(true), 1..300),
    ) {
        let config = ArbiterConfig { rate_limit: rate.then_some(100.0), ..config };
        for (_, out) in run(config, &scene, &ticks) {
            prop_assert!(out.force.is_finite());
            prop_assert!(out.force.norm() <= config.force_limit, "{}", out.force.norm());
            prop_assert!((0.0..=1.0).contains(&out.blend));
            if out.flags.fault.is_some() {
                prop_assert_eq!(out.force, Vec2::ZERO);
            }
        }
    }

    /// With a rate limit R the output moves by at most R·dt per tick on
    /// every tick that is not a fault: at switches, across the fixture's
    /// radius, under random jumps of the hand, and on the first tick after a
    /// fault (which starts from zero).
    #[test]
    fn rate_limit_bounds_every_step(
        config in config(true),
        scene in scene(),
        ticks in prop::collection::vec(tick(true), 2..300),
    ) {
        let rate = config.rate_limit.unwrap();
        let mut prev = Vec2::ZERO;
        for (dt, out) in run(config, &scene, &ticks) {
            if out.flags.fault.is_none() {
                let step = (out.force - prev).norm();
                prop_assert!(
                    step <= rate * dt + step_rounding(config.force_limit),
                    "step {} > {}", step, rate * dt
                );
            }
            prev = out.force;
        }
    }

    /// Blending alone, hand at rest (so the laws' own forces do not move):
    /// every tick, switches included, changes the force by at most
    /// 2·L·dt/T.
    #[test]
    fn blending_bounds_every_step_for_a_hand_at_rest(
        config in config(false),
        blend_time in 0.005f64..0.2,
        scene in scene(),
        position in vec2_in(0.12),
        velocity in vec2_in(0.5),
        intents in prop::collection::vec((0usize..5, 1usize..80), 1..20),
    ) {
        let config = ArbiterConfig { blend_time, ..config };
        let ticks: Vec<Tick> = intents
            .iter()
            .flat_map(|&(intent, hold)| {
                std::iter::repeat_n(
                    Tick { intent, position, velocity, dt: DT, poison: None },
                    hold,
                )
            })
            .collect();
        let bound = 2.0 * config.force_limit * DT / blend_time;
        // Damping adds the constant −b·v from the first tick on; start from it.
        let (first, _) = saturate(velocity * -config.damping, config.force_limit);
        let mut prev: Option<Vec2> = None;
        for (_, out) in run(config, &scene, &ticks) {
            let reference = prev.unwrap_or(first);
            let step = (out.force - reference).norm();
            prop_assert!(step <= bound + ROUNDING, "step {} > {}", step, bound);
            prev = Some(out.force);
        }
    }
}
