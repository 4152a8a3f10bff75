//! The simulator: scene files, the device, the synthetic operator, the
//! closed-loop trial and labelled windows.

use intent::core::assist::ArbiterConfig;
use intent::core::geometry::{closest_point_on_polyline, closest_point_on_segment, Vec2, Vector};
use intent::sim::deploy::default_assistance as default_arbiter;
use intent::sim::device::{Device, DeviceParams, CONTACT_TOLERANCE};
use intent::sim::experiment::bulk_trial;
use intent::sim::operator::{
    fitts_time, min_jerk, min_jerk_rate, plan_segment, Operator, Sensed, Subject, ALIGNING,
    AVOIDING, FELT_SMOOTHING, FOLLOWING, NUM_CLASSES, STOPPING,
};
use intent::sim::scene::{Scene, SceneError, Units};
use intent::sim::trial::{
    run_trial, Assistance, Event, NoAssistance, ProgressTracker, TrialConfig, TrialResult,
};
use intent::sim::windows::{cut_windows, WindowError, WindowSpec};

/// Unit conversions and a few sums: relative rounding of f64.
const ROUNDING: f64 = 1e-12;

fn paper_json_mm() -> &'static str {
    r#"{
        "units": "mm",
        "origin": [0, 0],
        "home_radius": 8,
        "home_dwell": 0.5,
        "end_effector_radius": 5,
        "targets": [
            { "name": "object", "center": [-80, 50], "radius": 8, "dwell": 0.5 },
            { "name": "destination", "center": [80, 50], "radius": 8, "dwell": 0.5 }
        ],
        "obstacles": [ { "name": "obstacle", "center": [0, 45], "radius": 15 } ]
    }"#
}

fn trial(subject: &Subject, seed: u64, assistance: &mut dyn Assistance) -> TrialResult {
    run_trial(
        &Scene::paper_default(),
        subject,
        assistance,
        &TrialConfig::default(),
        seed,
    )
    .unwrap()
}

// ---------------------------------------------------------------- scene

#[test]
fn paper_scene_has_the_papers_geometry() {
    let s = Scene::paper_default();
    assert_eq!(s.origin, Vec2::new(0.0, 0.0));
    assert_eq!(s.targets[0].center, Vec2::new(-0.080, 0.050));
    assert_eq!(s.targets[1].center, Vec2::new(0.080, 0.050));
    assert_eq!(s.obstacles[0].center, Vec2::new(0.0, 0.045));
    assert_eq!(
        (
            s.targets[0].radius,
            s.obstacles[0].radius,
            s.end_effector_radius
        ),
        (0.008, 0.015, 0.005)
    );
    // The object→destination line passes 5 mm from the obstacle centre
    // (SPEC §4): y = 50 mm against a centre at y = 45 mm.
    let (q, _) = closest_point_on_segment(
        s.obstacles[0].center,
        s.targets[0].center,
        s.targets[1].center,
    );
    assert!(((q - s.obstacles[0].center).norm() - 0.005).abs() < ROUNDING);
    let path = s.nominal_path();
    assert_eq!(path.len(), 4);
    assert_eq!((path[0], path[3]), (s.origin, s.origin));
}

#[test]
fn scene_file_in_mm_equals_the_built_in_scene() {
    let parsed = Scene::from_json_str(paper_json_mm()).unwrap();
    let builtin = Scene::paper_default();
    let close = |a: Vec2, b: Vec2| (a - b).norm() < ROUNDING;
    assert!(close(parsed.targets[0].center, builtin.targets[0].center));
    assert!(close(
        parsed.obstacles[0].center,
        builtin.obstacles[0].center
    ));
    assert!((parsed.obstacles[0].radius - builtin.obstacles[0].radius).abs() < ROUNDING);
    assert_eq!(parsed.targets[1].name, "destination");
    for units in [Units::Metres, Units::Millimetres] {
        let again = Scene::from_json_str(&builtin.to_json_string(units)).unwrap();
        assert!(close(again.targets[1].center, builtin.targets[1].center));
        assert!((again.end_effector_radius - builtin.end_effector_radius).abs() < ROUNDING);
        assert_eq!(again.targets.len(), 2);
    }
}

fn error_of(json: &str) -> String {
    match Scene::from_json_str(json) {
        Ok(_) => panic!("accepted a bad scene: {json}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn scene_errors_name_the_field() {
    let good = paper_json_mm();
    let cases = [
        (
            r#""radius": 15"#,
            r#""radius": -1"#,
            "obstacles[0].radius must be > 0",
        ),
        (
            r#""center": [80, 50]"#,
            r#""center": [80, null]"#,
            "targets[1].center[1]",
        ),
        (
            r#""home_radius": 8"#,
            r#""home_radius": 0"#,
            "home_radius must be > 0",
        ),
        (
            r#""dwell": 0.5 },
            { "name": "destination""#,
            r#""dwell": -2 },
            { "name": "destination""#,
            "targets[0].dwell must be >= 0",
        ),
        (r#""units": "mm""#, r#""units": "inch""#, "units"),
        (
            r#""home_dwell": 0.5,"#,
            r#""home_dwell": 0.5, "colour": 1,"#,
            "colour",
        ),
        (r#""end_effector_radius": 5,"#, "", "end_effector_radius"),
        (
            r#""center": [0, 45], "radius": 15"#,
            r#""center": [-80, 50], "radius": 15"#,
            "obstacles[0] covers the whole of targets[0]",
        ),
        (
            r#""center": [0, 45], "radius": 15"#,
            r#""center": [0, 5], "radius": 15"#,
            "obstacles[0] overlaps the origin",
        ),
    ];
    for (from, to, expected) in cases {
        assert!(good.contains(from), "fixture lacks {from}");
        let message = error_of(&good.replacen(from, to, 1));
        assert!(
            message.contains(expected),
            "{message:?} does not contain {expected:?}"
        );
    }
    let empty = good.replace(
        r#"{ "name": "object", "center": [-80, 50], "radius": 8, "dwell": 0.5 },
            { "name": "destination", "center": [80, 50], "radius": 8, "dwell": 0.5 }"#,
        "",
    );
    assert!(error_of(&empty).contains("targets must hold at least one target"));
    assert!(matches!(
        Scene::from_json_file("/nonexistent/scene.json"),
        Err(SceneError::Io { .. })
    ));
}

// ---------------------------------------------------------------- device

#[test]
fn device_counts_one_contact_when_pushed_into_the_obstacle() {
    let scene = Scene::paper_default();
    let obstacle = scene.obstacles[0].center;
    let mut device = Device::new(&scene, &DeviceParams::default(), 0.5, Vec2::new(0.0, 0.0));
    let mut closest = f64::INFINITY;
    // 2 N toward the obstacle centre for 2 s: the body must stop on the surface.
    for _ in 0..2000 {
        let push = (obstacle - device.position()) * (2.0 / (obstacle - device.position()).norm());
        device.step(push);
        closest = closest.min((device.position() - obstacle).norm());
    }
    let contact = scene.obstacles[0].radius + scene.end_effector_radius;
    assert_eq!(device.contact_starts(), 1);
    assert!(device.steps_in_contact() > 1000);
    // Rapier keeps penetration within its tolerances (well under 0.5 mm).
    assert!(closest > contact - 5e-4, "penetrated to {closest}");
    assert!((device.position() - obstacle).norm() <= contact + CONTACT_TOLERANCE);
}

#[test]
fn free_device_accelerates_as_newton_says() {
    // No obstacle in reach, no damping: x = F t² / (2 m) after t.
    let scene = Scene::paper_default();
    let params = DeviceParams {
        damping: 0.0,
        ..DeviceParams::default()
    };
    let mut device = Device::new(&scene, &params, 0.0, Vec2::new(0.0, -0.05));
    let force = 0.09; // N, 2 m/s² on 45 g
    let steps = 100;
    for _ in 0..steps {
        device.step(Vec2::new(force, 0.0));
    }
    let t = steps as f64 * params.dt;
    let exact = force * t * t / (2.0 * params.apparent_mass);
    // Symplectic Euler overshoots the exact parabola by F·t·dt/(2m); f32 state.
    let discretisation = force * t * params.dt / (2.0 * params.apparent_mass);
    let x = device.position().x;
    assert!(
        (x - exact).abs() <= discretisation * 1.01 + 1e-6,
        "{x} vs {exact}"
    );
    assert!((device.velocity().x - force * t / params.apparent_mass).abs() < 1e-4);
}

// ---------------------------------------------------------------- operator

#[test]
fn minimum_jerk_profile_and_fitts_time() {
    assert_eq!(min_jerk(0.0), 0.0);
    assert_eq!(min_jerk(1.0), 1.0);
    assert!((min_jerk(0.5) - 0.5).abs() < ROUNDING);
    // The rate against central differences.
    let h = 1e-6;
    for i in 1..20 {
        let tau = i as f64 / 20.0;
        let numeric = (min_jerk(tau + h) - min_jerk(tau - h)) / (2.0 * h);
        assert!((numeric - min_jerk_rate(tau)).abs() < 1e-6);
    }
    // Peak speed of a minimum-jerk reach is 1.875 D/T (Flash & Hogan 1985).
    assert!((min_jerk_rate(0.5) - 1.875).abs() < ROUNDING);
    // a + b log2(1 + D/W): D = 3W gives exactly 2 bits.
    assert!((fitts_time(0.1, 0.2, 0.03, 0.01) - 0.5).abs() < ROUNDING);
}

#[test]
fn the_detour_keeps_clear_of_the_obstacle() {
    let scene = Scene::paper_default();
    let subject = Subject::base("s");
    let goals = scene.goals();
    let legs = plan_segment(&scene, &subject, scene.targets[0].center, &goals[1]);
    let labels: Vec<usize> = legs.iter().map(|l| l.label).collect();
    assert_eq!(
        labels,
        [FOLLOWING, AVOIDING, AVOIDING, AVOIDING, AVOIDING, FOLLOWING, ALIGNING]
    );
    // Every straight piece between via-points stays outside contact.
    let o = &scene.obstacles[0];
    let contact = o.radius + scene.end_effector_radius;
    let mut from = scene.targets[0].center;
    for leg in &legs {
        let (q, _) = closest_point_on_segment(o.center, from, leg.to);
        assert!(
            (q - o.center).norm() > contact,
            "leg to {:?} cuts the obstacle",
            leg.to
        );
        from = leg.to;
    }
    // The first and last segments pass far from the obstacle: no detour.
    let first = plan_segment(&scene, &subject, scene.origin, &goals[0]);
    assert_eq!(
        first.iter().map(|l| l.label).collect::<Vec<_>>(),
        [FOLLOWING, ALIGNING]
    );
}

/// Effort: held still 5 mm away from its equilibrium (as by a field), the
/// operator lets go of the push with about its slack time (plus the felt
/// smoothing); with slacking off it keeps pushing.
#[test]
fn operator_lets_go_of_a_push_that_does_not_move_the_hand() {
    let scene = Scene::paper_default();
    let mut subject = Subject::base("quiet");
    subject.drift_noise = 0.0;
    subject.tremor_amplitude = 0.0;
    subject.start_delay = 1e3;
    let held = Sensed {
        position: scene.origin + Vec2::new(0.005, 0.0),
        ..Sensed::default()
    };
    let dt = 1e-3;
    let force_after = |slack_time: f64, seconds: f64| {
        let mut s = subject.clone();
        s.slack_time = slack_time;
        let mut op = Operator::new(&scene, &s, dt, 3);
        let steps = (seconds / dt) as usize;
        (0..steps)
            .map(|k| op.step(k as f64 * dt, held).force)
            .last()
            .unwrap()
    };
    let initial = subject.hand_stiffness * 0.005;
    let kept = force_after(0.0, 3.0);
    assert!((kept.norm() - initial).abs() < 1e-9, "{kept:?}");
    assert!(kept.x < 0.0, "pulls back toward its equilibrium: {kept:?}");
    // The stretch e and its smoothed feel f: f' = (e − f)/a, e' = −f/τ, with
    // f(0) = 0. Underdamped for a = 0.2 s, τ = 0.5 s (τ < 4a): e/e0 =
    // e^(−αt)·(cos ωt + (α/ω) sin ωt), α = 1/(2a), ω = √(1/(aτ) − α²).
    let (a, tau) = (FELT_SMOOTHING, subject.slack_time);
    let alpha = 1.0 / (2.0 * a);
    let omega = (1.0 / (a * tau) - alpha * alpha).sqrt();
    let by_hand =
        |t: f64| (-alpha * t).exp() * ((omega * t).cos() + alpha / omega * (omega * t).sin());
    for t in [0.25, 0.5, 0.75, 1.0] {
        let left = force_after(tau, t).norm() / initial;
        assert!(
            (left - by_hand(t).abs()).abs() < 0.01,
            "after {t} s: {left} vs {}",
            by_hand(t)
        );
    }
    assert!(force_after(tau, 3.0).norm() / initial < 0.002);
}

/// A stylus of mass `m` (kg) and damping `c` (N·s/m) driven by the
/// operator's hand, optionally held by a test fixture of `k_fix` (N/m)
/// across the line through `line_point` with unit normal `normal`; returns
/// (equilibrium, stylus position) per 1 ms step.
fn drive_stylus(
    subject: &Subject,
    steps: usize,
    k_fix: f64,
    line_point: Vec2,
    normal: Vec2,
) -> Vec<(Vec2, Vec2)> {
    let scene = Scene::paper_default();
    let (m, c, dt) = (0.6, 2.0, 1e-3);
    let mut op = Operator::new(&scene, subject, dt, 5);
    let mut sensed = Sensed::default();
    let mut out = Vec::with_capacity(steps);
    for k in 0..steps {
        let cmd = op.step(k as f64 * dt, sensed);
        let across = (sensed.position - line_point).dot(normal);
        let fixture = normal * (-k_fix * across);
        let a = (cmd.force + fixture - sensed.velocity * c) * (1.0 / m);
        sensed.velocity += a * dt;
        sensed.position += sensed.velocity * dt;
        out.push((cmd.equilibrium, sensed.position));
    }
    out
}

/// A quiet subject (no wander, tremor, endpoint noise or governor) that
/// starts at once.
fn quiet_subject() -> Subject {
    let mut s = Subject::base("quiet");
    s.drift_noise = 0.0;
    s.tremor_amplitude = 0.0;
    s.endpoint_noise = 0.0;
    s.governor_gain = 0.0;
    s.start_delay = 0.0;
    s
}

/// Moving freely along the straight first segment, the hand's lag is along
/// the motion: slacking changes the movement by well under a millimetre.
#[test]
fn slacking_leaves_a_free_movement_alone() {
    let subject = quiet_subject();
    let run = |slack_time: f64| {
        let mut s = subject.clone();
        s.slack_time = slack_time;
        drive_stylus(&s, 2500, 0.0, Vec2::ZERO, Vec2::new(0.0, 1.0))
    };
    let (with, without) = (run(subject.slack_time), run(0.0));
    let moved = (with[2499].1 - with[0].1).norm();
    assert!(moved > 0.05, "it moved {moved} m");
    let worst = with
        .iter()
        .zip(&without)
        .map(|(a, b)| (a.1 - b.1).norm())
        .fold(0.0, f64::max);
    assert!(
        worst < 2e-4,
        "slacking changed a free movement by {worst} m"
    );
}

/// Held 5 mm to the side of its planned line by a stiff fixture while it
/// moves along it, the operator lets go of the sideways push (its
/// equilibrium comes to the stylus) and keeps the drive along the line (the
/// progress is the same as without slacking).
#[test]
fn operator_lets_go_across_its_motion_and_keeps_driving_along_it() {
    let subject = quiet_subject();
    let scene = Scene::paper_default();
    let object = scene.targets[0].center;
    let along = object * (1.0 / object.norm());
    let normal = Vec2::new(-along.y, along.x);
    let line_point = normal * 0.005;
    let run = |slack_time: f64| {
        let mut s = subject.clone();
        s.slack_time = slack_time;
        drive_stylus(&s, 1500, 500.0, line_point, normal)
    };
    let (with, without) = (run(subject.slack_time), run(0.0));
    // Without slacking the stylus sits where the hand spring and the
    // fixture balance, 500/(150 + 500) of the way to the fixture's line.
    let (eq, x) = without[1499];
    let held = 0.005 * 500.0 / (subject.hand_stiffness + 500.0);
    assert!(
        ((eq - x).dot(normal) + held).abs() < 2e-4,
        "{}",
        (eq - x).dot(normal)
    );
    // With it, most of the sideways stretch is let go of.
    let (eq, x) = with[1499];
    let left = (eq - x).dot(normal).abs();
    assert!(left < 0.2 * held, "{left} of {held}");
    // Along the line, the same progress (1.5 s into a 90 mm reach).
    let progress = |r: &[(Vec2, Vec2)]| r[1499].1.dot(along);
    assert!(progress(&with) > 0.04, "{}", progress(&with));
    assert!(
        (progress(&with) - progress(&without)).abs() < 0.01 * progress(&without),
        "{} vs {}",
        progress(&with),
        progress(&without)
    );
}

#[test]
fn tremor_has_the_requested_rms_and_frequency() {
    use rustfft::{num_complex::Complex, FftPlanner};
    let scene = Scene::paper_default();
    let mut subject = Subject::base("tremor only");
    subject.drift_noise = 0.0;
    subject.start_delay = 1e3; // stays at rest: the equilibrium is origin + tremor
    subject.tremor_frequency = 9.0;
    let dt = 1e-3;
    let n = 65_536;
    let mut op = Operator::new(&scene, &subject, dt, 7);
    let xs: Vec<f64> = (0..n)
        .map(|k| op.step(k as f64 * dt, Sensed::default()).equilibrium.x - scene.origin.x)
        .collect();
    let rms = (xs.iter().map(|x| x * x).sum::<f64>() / n as f64).sqrt();
    // 65 s of a band ≈ 2 Hz wide: ~130 independent cycles of the envelope,
    // so the RMS estimate is within a few per cent; allow 15 % for that and
    // for the Euler discretisation of the resonator.
    assert!(
        (rms / subject.tremor_amplitude - 1.0).abs() < 0.15,
        "rms {rms} vs {}",
        subject.tremor_amplitude
    );
    let mut buf: Vec<Complex<f64>> = xs.iter().map(|&x| Complex::new(x, 0.0)).collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let df = 1.0 / (n as f64 * dt);
    let peak = (1..n / 2)
        .max_by(|&a, &b| buf[a].norm().total_cmp(&buf[b].norm()))
        .unwrap();
    let f_peak = peak as f64 * df;
    assert!((f_peak - 9.0).abs() < 1.0, "tremor peak at {f_peak} Hz");
}

// ---------------------------------------------------------------- trial

#[test]
fn same_seed_same_trace_and_different_seed_different_trace() {
    let subject = &Subject::paper_subjects()[1];
    let a = trial(subject, 11, &mut NoAssistance);
    let b = trial(subject, 11, &mut NoAssistance);
    let c = trial(subject, 12, &mut NoAssistance);
    assert_eq!(a.trace.digest(), b.trace.digest());
    assert_eq!(a.metrics, b.metrics);
    assert_ne!(a.trace.digest(), c.trace.digest());
}

#[test]
fn every_subject_completes_unassisted_with_all_four_classes() {
    let config = TrialConfig {
        record_steps: false,
        ..TrialConfig::default()
    };
    for subject in Subject::paper_subjects() {
        for seed in 0..3 {
            let r = run_trial(
                &Scene::paper_default(),
                &subject,
                &mut NoAssistance,
                &config,
                seed,
            )
            .unwrap();
            let m = r.metrics;
            assert!(m.completed, "{} seed {seed} did not finish", subject.name);
            assert!(m.execution_time > 1.0 && m.execution_time < m.simulated_time);
            assert!(m.path_error > 0.0 && m.path_error < 0.03);
            assert_eq!(m.peak_assistance_force, 0.0);
            let mut seen = [false; NUM_CLASSES];
            for s in &r.trace.samples {
                seen[s.label] = true;
            }
            assert_eq!(seen, [true; NUM_CLASSES], "{} seed {seed}", subject.name);
            // Goals acquired in order, the last one home, at the end.
            let acquired: Vec<usize> = r
                .trace
                .events
                .iter()
                .filter_map(|e| match e {
                    Event::Acquired { goal, .. } => Some(*goal),
                    _ => None,
                })
                .collect();
            assert_eq!(acquired, [0, 1, 2]);
            assert!(m.goal_entries >= 3);
        }
    }
}

#[test]
fn labels_follow_the_task_order() {
    let r = trial(&Subject::paper_subjects()[0], 3, &mut NoAssistance);
    let labels = r.trace.sample_labels();
    // Starts still, ends still (the final dwell), and avoids only on the
    // middle segment.
    assert_eq!(labels.first(), Some(&STOPPING));
    assert!(r
        .trace
        .samples
        .iter()
        .filter(|s| s.label == AVOIDING)
        .all(|s| s.segment == 1));
    let first_avoid = labels.iter().position(|&l| l == AVOIDING).unwrap();
    assert!(labels[..first_avoid].contains(&ALIGNING));
}

/// A spring toward the nominal path, off near the obstacle: a stand-in for
/// the paper's fixture, only to check that forces reach the hand.
struct PathSpring {
    path: Vec<Vec2>,
    obstacle: Vec2,
}

impl Assistance for PathSpring {
    fn reset(&mut self) {}
    fn observe(&mut self, _: f64, _: Vec2, _: Vec2, _: Vec2) -> Option<usize> {
        Some(FOLLOWING)
    }
    fn force(&mut self, _: f64, p: Vec2, _: Vec2, _: usize, _: f64) -> Vec2 {
        if (p - self.obstacle).norm() < 0.03 {
            return Vec2::ZERO;
        }
        let q = closest_point_on_polyline(p, &self.path).unwrap().point;
        let f = (q - p) * 500.0;
        let n = f.norm();
        if n > 3.3 {
            f * (3.3 / n)
        } else {
            f
        }
    }
}

#[test]
fn a_path_spring_reduces_path_error_through_the_hand() {
    let scene = Scene::paper_default();
    let mut spring = PathSpring {
        path: scene.nominal_path(),
        obstacle: scene.obstacles[0].center,
    };
    let (mut free, mut held) = (0.0, 0.0);
    for subject in Subject::paper_subjects() {
        for seed in 0..2 {
            let a = trial(&subject, seed, &mut NoAssistance).metrics;
            let b = trial(&subject, seed, &mut spring).metrics;
            assert!(b.completed);
            assert!(b.peak_assistance_force > 0.0 && b.peak_assistance_force <= 3.3 + ROUNDING);
            assert!(b.rms_assistance_force > 0.0);
            free += a.path_error;
            held += b.path_error;
        }
    }
    assert!(held < free, "spring {held} vs free {free}");
}

/// Pushes toward the obstacle centre with 2 N whenever within 40 mm of it.
struct IntoTheObstacle(Vec2);

impl Assistance for IntoTheObstacle {
    fn reset(&mut self) {}
    fn observe(&mut self, _: f64, _: Vec2, _: Vec2, _: Vec2) -> Option<usize> {
        None
    }
    fn force(&mut self, _: f64, p: Vec2, _: Vec2, _: usize, _: f64) -> Vec2 {
        let d = self.0 - p;
        if d.norm() < 0.04 {
            d * (2.0 / d.norm())
        } else {
            Vec2::ZERO
        }
    }
}

#[test]
fn contacts_are_counted_when_driven_into_the_obstacle() {
    let scene = Scene::paper_default();
    let subject = &Subject::paper_subjects()[0];
    let r = trial(subject, 5, &mut IntoTheObstacle(scene.obstacles[0].center));
    assert!(r.metrics.contacts >= 1);
    assert!(r.metrics.contact_steps >= 100);
    let in_contact = r.trace.steps.iter().filter(|s| s.in_contact).count();
    assert_eq!(in_contact, r.metrics.contact_steps);
    let events = r
        .trace
        .events
        .iter()
        .filter(|e| matches!(e, Event::Contact { .. }))
        .count();
    assert_eq!(events, r.metrics.contacts);
}

struct Broken;

impl Assistance for Broken {
    fn reset(&mut self) {}
    fn observe(&mut self, _: f64, _: Vec2, _: Vec2, _: Vec2) -> Option<usize> {
        Some(AVOIDING)
    }
    fn force(&mut self, _: f64, _: Vec2, _: Vec2, label: usize, _: f64) -> Vec2 {
        assert_eq!(label, AVOIDING);
        Vec2::new(f64::NAN, 0.0)
    }
}

#[test]
fn non_finite_assistance_is_replaced_by_zero_and_counted() {
    let config = TrialConfig {
        time_cap: 1.0,
        initial_label: AVOIDING,
        ..TrialConfig::default()
    };
    let r = run_trial(
        &Scene::paper_default(),
        &Subject::paper_subjects()[0],
        &mut Broken,
        &config,
        0,
    )
    .unwrap();
    assert!(!r.metrics.completed);
    assert_eq!(r.metrics.nonfinite_assistance_steps, r.trace.steps.len());
    assert!(r
        .trace
        .steps
        .iter()
        .all(|s| s.assistance_force == Vec2::ZERO));
    assert!((r.metrics.simulated_time - 1.0).abs() < 1e-9);
}

#[test]
fn metrics_match_a_recomputation_from_the_trace() {
    let scene = Scene::paper_default();
    let mut spring = PathSpring {
        path: scene.nominal_path(),
        obstacle: scene.obstacles[0].center,
    };
    let r = trial(&Subject::paper_subjects()[2], 9, &mut spring);
    let steps = &r.trace.steps;
    let start = steps
        .iter()
        .position(|s| s.position.norm() > scene.home_radius)
        .unwrap();
    let end = start + (r.metrics.execution_time / 1e-3).round() as usize;
    let path = scene.nominal_path();
    let (mut sum, mut n, mut sq, mut peak) = (0.0, 0, 0.0, 0.0f64);
    for s in &steps[start..end] {
        let f = s.assistance_force.norm();
        sq += f * f;
        peak = peak.max(f);
        // Following steps only, outside obstacle + end-effector radius + 15 mm
        // (35 mm here), written out by hand.
        let exclusion = 0.015 + 0.005 + 0.015;
        let following = usize::from(s.label) == intent::sim::operator::FOLLOWING;
        if following && (s.position - scene.obstacles[0].center).norm() > exclusion {
            sum += closest_point_on_polyline(s.position, &path)
                .unwrap()
                .distance;
            n += 1;
        }
    }
    assert!((r.metrics.path_error - sum / n as f64).abs() < 1e-12);
    assert_eq!(r.metrics.peak_assistance_force, peak);
    assert!((r.metrics.rms_assistance_force - (sq / (end - start) as f64).sqrt()).abs() < 1e-12);
    // The end is the last entry home: inside from there on.
    assert!(steps[end..]
        .iter()
        .all(|s| s.position.norm() <= scene.home_radius));
    assert!(steps[end - 1].position.norm() > scene.home_radius);
}

#[test]
fn progress_tracker_points_at_the_current_segment_end() {
    let scene = Scene::paper_default();
    let mut tracker = ProgressTracker::new(&scene);
    let d = tracker.update(Vec2::new(0.0, 0.0), 0);
    let expect = scene.targets[0].center * (1.0 / scene.targets[0].center.norm());
    assert!((d - expect).norm() < ROUNDING);
    // Near the destination but the object not yet acquired: still segment 0.
    tracker.update(Vec2::new(0.07, 0.05), 0);
    assert_eq!(tracker.segment(), 0);
    let d = tracker.update(Vec2::new(-0.08, 0.05), 1);
    assert_eq!(tracker.segment(), 1);
    assert!((d - Vec2::new(1.0, 0.0)).norm() < ROUNDING);
    // Never goes back, and on the end point the direction is zero.
    tracker.update(Vec2::new(0.0, 0.0), 0);
    assert_eq!(tracker.segment(), 1);
    assert_eq!(tracker.update(scene.targets[1].center, 1), Vec2::ZERO);
    assert!(tracker.progress() >= 1.999);
}

#[test]
fn velocity_components_split_along_the_reference() {
    let r = trial(&Subject::paper_subjects()[3], 1, &mut NoAssistance);
    let (vp, vo) = r.trace.velocity_components();
    for ((s, p), o) in r.trace.samples.iter().zip(&vp).zip(&vo) {
        let recomposed = s.reference * *p + s.reference.perp() * *o;
        if s.reference != Vec2::ZERO {
            assert!((recomposed - s.velocity).norm() < 1e-12);
        }
    }
    // Following is mostly along the path, avoiding mostly across it.
    let mean_ratio = |class: usize| {
        let (a, b): (Vec<f64>, Vec<f64>) = r
            .trace
            .samples
            .iter()
            .zip(vp.iter().zip(&vo))
            .filter(|(s, _)| s.label == class)
            .map(|(_, (p, o))| (p.abs(), o.abs()))
            .unzip();
        a.iter().sum::<f64>() / b.iter().sum::<f64>()
    };

    // Unassisted following still wanders sideways (paper §5.2: v_o "not
    // small"), so the margin is moderate.
    assert!(mean_ratio(FOLLOWING) > 1.5 * mean_ratio(AVOIDING));
}

// ---------------------------------------------------------------- windows

#[test]
fn windows_take_the_majority_label_and_flag_straddles() {
    let spec = WindowSpec {
        frame_len: 4,
        frame_hop: 2,
        frames: 2,
        stride: 3,
    };
    assert_eq!(spec.samples(), 6);
    let labels = [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2];
    let vp: Vec<f64> = (0..labels.len()).map(|i| i as f64).collect();
    let vo: Vec<f64> = vp.iter().map(|x| -x).collect();
    let w = cut_windows(&vp, &vo, &labels, &spec).unwrap();
    // Starts 0, 3, 6 (a start at 9 would run past 14 samples).
    assert_eq!(w.iter().map(|w| w.start).collect::<Vec<_>>(), [0, 3, 6]);
    assert_eq!((w[0].label, w[0].straddles, w[0].majority), (0, false, 1.0));
    // Samples 3..9: three 0s and three 1s: a tie goes to the lower class.
    assert_eq!((w[1].label, w[1].straddles), (0, true));
    // Samples 6..12: four 1s, two 2s.
    assert_eq!((w[2].label, w[2].straddles), (1, true));
    assert!((w[2].majority - 4.0 / 6.0).abs() < ROUNDING);
    assert_eq!(w[2].parallel, [6.0, 7.0, 8.0, 9.0, 10.0, 11.0]);
    assert_eq!(w[2].orthogonal[0], -6.0);

    assert_eq!(
        cut_windows(&vp[..3], &vo, &labels, &spec),
        Err(WindowError::LengthMismatch {
            what: "parallel",
            actual: 3,
            expected: 14
        })
    );
    let mut bad = labels;
    bad[5] = 4;
    assert_eq!(
        cut_windows(&vp, &vo, &bad, &spec),
        Err(WindowError::BadLabel { index: 5, label: 4 })
    );
    let zero = WindowSpec { stride: 0, ..spec };
    assert_eq!(
        cut_windows(&vp, &vo, &labels, &zero),
        Err(WindowError::ZeroSize("stride"))
    );
    assert!(cut_windows(&vp[..5], &vo[..5], &labels[..5], &spec)
        .unwrap()
        .is_empty());
}

#[test]
fn a_trial_yields_pure_windows_of_every_class() {
    let r = trial(&Subject::paper_subjects()[0], 2, &mut NoAssistance);
    let (vp, vo) = r.trace.velocity_components();
    let spec = WindowSpec::paper(3);
    let w = cut_windows(&vp, &vo, &r.trace.sample_labels(), &spec).unwrap();
    for class in 0..NUM_CLASSES {
        assert!(
            w.iter().any(|w| w.label == class && !w.straddles),
            "no pure window of class {class}"
        );
    }
}

/// The fixture of the intent-aware assistance follows the segment of the
/// pending goal. Leaving the destination (pending: home, segment 2), a hand
/// 4 mm off segment 2 on the side of segment 1 is nearer segment 1 (the two
/// meet at 32°): the whole polyline's fixture pulls it onto segment 1, the
/// pending segment's fixture back onto segment 2.
#[test]
fn fixture_follows_the_pending_segment() {
    use intent::core::assist::path_fixture_force;
    use intent::sim::assisted::AssistGeometry;

    let scene = Scene::paper_default();
    let g = AssistGeometry::of(&scene);
    assert_eq!(g.path.len(), 4);
    for k in 0..3 {
        assert_eq!(g.pending_view(Some(k)).path, &g.path[k..k + 2]);
        assert_eq!(g.pending_view(Some(k)).targets, &g.targets[k..=k]);
    }
    assert_eq!(g.pending_view(Some(3)).path, &g.path[..]);
    assert_eq!(g.pending_view(None).path, &g.path[..]);

    let (destination, home) = (g.path[2], g.path[3]);
    let u = (home - destination) * (1.0 / (home - destination).norm());
    let left = Vec2::new(-u.y, u.x);
    // The side of segment 1 (y = 50 mm), 10 mm along segment 2.
    let side = if left.y > 0.0 { left } else { left * -1.0 };
    let p = destination + u * 0.010 + side * 0.004;
    let seg1_distance = (0.05 - p.y).abs();
    assert!(seg1_distance < 0.004, "{seg1_distance}");
    let whole = path_fixture_force(p, &g.path, 500.0).unwrap();
    let pending = path_fixture_force(p, g.pending_view(Some(2)).path, 500.0).unwrap();
    // Whole path: straight up onto segment 1, |f| = 500 N/m · distance.
    assert!(
        (whole.norm() - 500.0 * seg1_distance).abs() < 1e-9,
        "{whole:?}"
    );
    // Pending segment: 2 N back across segment 2, orthogonal to it.
    assert!((pending.norm() - 2.0).abs() < 1e-9, "{pending:?}");
    assert!(pending.dot(u).abs() < 1e-9 && pending.dot(side) < 0.0);
}

/// Through the assistance itself: after the task reports goal 2 pending,
/// the fixture force is the pending segment's, reached by a blend from the
/// previous segment's force, with no step at the acquisition.
#[test]
fn intent_assistance_blends_to_the_next_segment_at_an_acquisition() {
    use super::util::with_assistance;
    use intent::core::assist::{path_fixture_force, DEFAULT_BLEND_TIME};
    use intent::sim::assisted::AssistGeometry;
    use intent::sim::builtin::builtin_model;

    let scene = Scene::paper_default();
    let g = AssistGeometry::of(&scene);
    let (destination, home) = (g.path[2], g.path[3]);
    let u = (home - destination) * (1.0 / (home - destination).norm());
    // 6 mm from the destination along segment 2, 2 mm toward segment 1.
    let p = destination + u * 0.006 + Vec2::new(0.0, 0.002);
    let on_1 = path_fixture_force(p, &g.path[1..3], 500.0).unwrap();
    let on_2 = path_fixture_force(p, &g.path[2..4], 500.0).unwrap();
    assert!((on_1 - on_2).norm() > 0.5, "{on_1:?} {on_2:?}");
    let dt = 1e-3;
    let ticks = (DEFAULT_BLEND_TIME / dt).round() as usize;
    let model = builtin_model().unwrap();
    with_assistance(&model, &scene, |a| {
        a.reset();
        let mut f = Vec2::ZERO;
        for _ in 0..3 * ticks {
            a.task_progress(1);
            f = a.force(0.0, p, Vec2::ZERO, FOLLOWING, dt);
        }
        assert!((f - on_1).norm() < 1e-9, "{f:?} {on_1:?}");
        let largest_step = (0..3 * ticks)
            .map(|_| {
                a.task_progress(2);
                let next = a.force(0.0, p, Vec2::ZERO, FOLLOWING, dt);
                let step = (next - f).norm();
                f = next;
                step
            })
            .fold(0.0, f64::max);
        assert!((f - on_2).norm() < 1e-9, "{f:?} {on_2:?}");
        let per_tick = (on_2 - on_1).norm() * dt / DEFAULT_BLEND_TIME;
        assert!(
            largest_step <= per_tick + 1e-12,
            "{largest_step} > {per_tick}"
        );
    });
}

/// Contacts over `n` trials (subjects in turn, seeds 0..n) with the
/// arbiter fed the ground-truth label (`None`: no assistance).
fn oracle_contacts(arbiter: Option<ArbiterConfig>, n: u64) -> usize {
    let scene = Scene::paper_default();
    let subjects = Subject::paper_subjects();
    let config = TrialConfig {
        oracle_labels: true,
        ..bulk_trial()
    };
    let contacts = |assistance: &mut dyn Assistance| -> usize {
        (0..n)
            .map(|seed| {
                let subject = &subjects[(seed % 4) as usize];
                run_trial(&scene, subject, assistance, &config, seed)
                    .unwrap()
                    .metrics
                    .contacts
            })
            .sum()
    };
    match arbiter {
        None => contacts(&mut NoAssistance),
        Some(a) => {
            let model = intent::sim::builtin::builtin_model().unwrap();
            super::util::with_assistance_of(&model, &scene, a, |assist| contacts(assist))
        }
    }
}

#[test]
fn the_experiments_obstacle_field_keeps_the_hand_off_the_obstacle() {
    // The detour's superposed sub-movements cut the corner at the top of
    // the arc; the experiment's 200 N/m field pushes 3 N at contact, the
    // paper's 20 N/m only 0.3 N (a 2 mm deflection of a 150 N/m hand).
    let n = 40;
    let unassisted = oracle_contacts(None, n);
    let experiment = oracle_contacts(Some(default_arbiter()), n);
    let mut paper = default_arbiter();
    paper.obstacle_field.stiffness = 20.0;
    let papers_field = oracle_contacts(Some(paper), n);
    assert!(
        unassisted >= 5,
        "the task should be hard: {unassisted} contacts"
    );
    assert!(
        4 * experiment <= unassisted,
        "experiment's field {experiment} vs none {unassisted}"
    );
    assert!(
        2 * experiment < papers_field,
        "experiment's field {experiment} vs the paper's {papers_field}"
    );
}

/// The operator is blind to whether assistance is on: an assistance that
/// runs the deployed recogniser every sample but pushes with zero force
/// gives the trajectory of no assistance at all, bit for bit (every
/// sample's and every step's position and velocity, and every task event).
#[test]
fn zero_force_assistance_gives_the_unassisted_trajectory_bit_for_bit() {
    use intent::sim::assisted::{IntentAssistance, ObserveOnly};
    use intent::sim::system::System;
    let scene = Scene::paper_default();
    let model = intent::sim::builtin::builtin_model().unwrap();
    let system = System::from_model(&model, Some(&scene)).unwrap();
    let config = TrialConfig::default();
    let bits = |r: &intent::sim::trial::TrialResult| -> Vec<u64> {
        let mut v = Vec::new();
        for s in &r.trace.samples {
            v.extend([s.position.x, s.position.y, s.velocity.x, s.velocity.y].map(f64::to_bits));
        }
        for s in &r.trace.steps {
            v.extend([s.position.x, s.position.y, s.operator_force.x].map(f64::to_bits));
        }
        v
    };
    for (subject, seed) in [(0usize, 3u64), (2, 11)] {
        let subj = &Subject::paper_subjects()[subject];
        let free = run_trial(&scene, subj, &mut NoAssistance, &config, seed).unwrap();
        let observed = model
            .with_views(|views| {
                let mut a =
                    ObserveOnly(IntentAssistance::new(views, system.clone(), &scene).unwrap());
                let r = run_trial(&scene, subj, &mut a, &config, seed).unwrap();
                assert!(a.0.log.iter().any(|s| s.decision.is_some()));
                r
            })
            .unwrap();
        assert_eq!(bits(&free), bits(&observed));
        assert_eq!(free.trace.events, observed.trace.events);
        assert_eq!(free.metrics, observed.metrics);
    }
}

mod other_motion {
    //! Motions that are none of the four: labels, kinematics, determinism,
    //! and the task's trials left as they were.

    use intent::core::geometry::{Vec2, Vector};
    use intent::sim::experiment::{assist_trial_seed, bulk_trial};
    use intent::sim::operator::{Subject, OTHER};
    use intent::sim::other_motion::{
        run_other_trial, OtherKind, OtherPlan, OTHER_DURATION_S, REPOSITION_JUMP_M,
        REPOSITION_JUMP_S, REPOSITION_RADIUS_M, SCRIBBLE_RADIUS_M,
    };
    use intent::sim::scene::Scene;
    use intent::sim::trial::{run_trial, NoAssistance, TrialConfig, TrialResult};

    const DT: f64 = 1e-3;
    /// The device body's position is single precision: about 1e-8 m here.
    const DEVICE_ROUNDING_M: f64 = 1e-6;

    fn trial(kind: OtherKind, subject: &Subject, seed: u64) -> (OtherPlan, TrialResult) {
        let scene = Scene::paper_default();
        let plan = OtherPlan::draw(kind, &scene, subject, DT, seed).unwrap();
        let r = run_other_trial(
            &scene,
            subject,
            &plan,
            &mut NoAssistance,
            &TrialConfig::default(),
            seed,
        )
        .unwrap();
        (plan, r)
    }

    #[test]
    fn every_step_and_sample_is_labelled_other_for_the_whole_motion() {
        let subject = &Subject::paper_subjects()[0];
        for kind in OtherKind::ALL {
            let (plan, r) = trial(kind, subject, 11);
            let steps = (OTHER_DURATION_S / DT).round() as usize;
            assert_eq!(r.trace.steps.len(), steps, "{kind:?}");
            assert_eq!(r.trace.samples.len(), steps / 10, "{kind:?}");
            assert!(r.trace.steps.iter().all(|s| usize::from(s.label) == OTHER));
            assert!(r.trace.samples.iter().all(|s| s.label == OTHER));
            assert_eq!(OTHER, intent::sim::operator::NUM_CLASSES);
            // Unassisted: no force, and the stylus starts where the plan does.
            assert_eq!(r.metrics.rms_assistance_force, 0.0);
            // The device body stores f32-rounded positions.
            assert!((r.trace.steps[0].position - plan.hand.start).norm() < DEVICE_ROUNDING_M);
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_motion_and_kinds_differ() {
        let subject = &Subject::paper_subjects()[1];
        let (_, a) = trial(OtherKind::Scribble, subject, 5);
        let (_, b) = trial(OtherKind::Scribble, subject, 5);
        let (_, c) = trial(OtherKind::Circle, subject, 5);
        assert_eq!(a.trace.digest(), b.trace.digest());
        assert_ne!(a.trace.digest(), c.trace.digest());
    }

    /// Digests of unassisted task trials of the quick experiment of seed 3
    /// (subjects 1 and 2, assistance trial 0), recorded before the other
    /// motions existed: the task's operator is unchanged bit for bit.
    #[test]
    fn task_trials_are_bit_identical_to_before_the_other_motions() {
        let golden = ["3c4c761903437a26", "c3af82c3cf8576b0"];
        let scene = Scene::paper_default();
        for (k, want) in golden.iter().enumerate() {
            let subject = &Subject::paper_subjects()[k];
            let seed = assist_trial_seed(3, k, 0);
            let r = run_trial(&scene, subject, &mut NoAssistance, &bulk_trial(), seed).unwrap();
            assert_eq!(&r.trace.digest_hex(), want, "subject {}", k + 1);
        }
    }

    /// Power of `x` (sampled every `dt` s) at frequency `f` (Hz): a plain
    /// DFT bin, independent of the generator.
    fn power_at(x: &[f64], dt: f64, f: f64) -> f64 {
        let (mut re, mut im) = (0.0, 0.0);
        for (i, &v) in x.iter().enumerate() {
            let phase = std::f64::consts::TAU * f * i as f64 * dt;
            re += v * phase.cos();
            im -= v * phase.sin();
        }
        re * re + im * im
    }

    /// The peak must lie within this of the subject's tremor frequency, Hz:
    /// the resonator's band is about 2 Hz wide (Q = 5) and 6 s of data give
    /// bins of 0.17 Hz.
    const TREMOR_PEAK_TOLERANCE_HZ: f64 = 1.0;

    #[test]
    fn rest_tremor_peaks_at_the_subjects_tremor_frequency_with_sub_millimetre_amplitude() {
        for subject in Subject::paper_subjects() {
            let (_, r) = trial(OtherKind::RestTremor, &subject, 3);
            // The hand's force on the stylus carries the tremor of its
            // equilibrium point (the stylus itself sees it through the
            // hand–device low-pass, which moves its peak down by 1–2 Hz);
            // the wander is slow.
            // One periodogram is too noisy to locate a 2 Hz wide band: both
            // axes, smoothed over 1 Hz.
            let fx: Vec<f64> = r.trace.steps.iter().map(|s| s.operator_force.x).collect();
            let fy: Vec<f64> = r.trace.steps.iter().map(|s| s.operator_force.y).collect();
            let power = |f: f64| power_at(&fx, DT, f) + power_at(&fy, DT, f);
            let smoothed = |f: f64| (-5..=5).map(|j| power(f + 0.1 * j as f64)).sum::<f64>();
            let grid: Vec<f64> = (40..=180).map(|i| 0.1 * i as f64).collect();
            let peak = grid
                .iter()
                .copied()
                .max_by(|&a, &b| smoothed(a).total_cmp(&smoothed(b)))
                .unwrap();
            assert!(
                (peak - subject.tremor_frequency).abs() <= TREMOR_PEAK_TOLERANCE_HZ,
                "{}: peak {peak} Hz, tremor {} Hz",
                subject.name,
                subject.tremor_frequency
            );
            // Sub-millimetre: the stylus stays within 1 mm of its mean.
            let n = r.trace.steps.len() as f64;
            let mean = r
                .trace
                .steps
                .iter()
                .fold(Vec2::ZERO, |m, s| m + s.position * (1.0 / n));
            let rms = (r
                .trace
                .steps
                .iter()
                .map(|s| (s.position - mean).norm_squared())
                .sum::<f64>()
                / n)
                .sqrt();
            assert!(rms < 1e-3, "{}: {rms} m", subject.name);
        }
    }

    /// Slope of the least-squares line of log speed on log curvature.
    fn power_law_exponent(plan: &OtherPlan, from_s: f64) -> f64 {
        let k0 = (from_s / plan.hand.dt) as usize;
        let mut pts = Vec::new();
        for k in k0.max(1)..plan.hand.velocities.len() - 1 {
            let v = plan.hand.velocities[k];
            let a =
                (plan.hand.velocities[k + 1] - plan.hand.velocities[k - 1]) * (0.5 / plan.hand.dt);
            let speed = v.norm();
            let kappa = (v.x * a.y - v.y * a.x).abs() / speed.powi(3);
            pts.push((kappa.ln(), speed.ln()));
        }
        let n = pts.len() as f64;
        let (mx, my) = pts
            .iter()
            .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x / n, b + y / n));
        let sxy: f64 = pts.iter().map(|&(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = pts.iter().map(|&(x, _)| (x - mx) * (x - mx)).sum();
        sxy / sxx
    }

    /// Finite differences of the 1 kHz plan recover the law's exponent to
    /// well within this.
    const EXPONENT_TOLERANCE: f64 = 0.02;

    #[test]
    fn circles_follow_the_two_thirds_power_law() {
        // v = K·κ^(−1/3) (Lacquaniti et al. 1983): after the speed-up from
        // rest, log v against log κ has slope −1/3. Only ovals whose
        // curvature varies enough give a well-posed fit.
        let subject = &Subject::paper_subjects()[0];
        let scene = Scene::paper_default();
        let mut tested = 0;
        for seed in 0..40 {
            let plan = OtherPlan::draw(OtherKind::Circle, &scene, subject, DT, seed).unwrap();
            let kappa: Vec<f64> = plan.hand.velocities[1000..]
                .windows(3)
                .map(|w| {
                    let a = (w[2] - w[0]) * (0.5 / DT);
                    (w[1].x * a.y - w[1].y * a.x).abs() / w[1].norm().powi(3)
                })
                .collect();
            let (lo, hi) = kappa
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(l, h), &k| (l.min(k), h.max(k)));
            if hi / lo < 1.5 {
                continue;
            }
            let beta = power_law_exponent(&plan, 1.0);
            assert!(
                (beta + 1.0 / 3.0).abs() < EXPONENT_TOLERANCE,
                "seed {seed}: {beta}"
            );
            tested += 1;
        }
        assert!(tested >= 5, "only {tested} ovals");
    }

    #[test]
    fn figure_eights_slow_in_the_bends_and_cross_at_speed() {
        let subject = &Subject::paper_subjects()[0];
        let plan = OtherPlan::draw(
            OtherKind::FigureEight,
            &Scene::paper_default(),
            subject,
            DT,
            2,
        )
        .unwrap();
        let speeds: Vec<f64> = plan.hand.velocities[1000..]
            .iter()
            .map(|v| v.norm())
            .collect();
        let (lo, hi) = speeds
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(l, h), &s| (l.min(s), h.max(s)));
        // Curvature floored at 1/27 of its largest: a speed ratio of at most 3.
        assert!(hi / lo > 1.5 && hi / lo <= 3.0 + 1e-6, "{lo} .. {hi}");
        // Speeds of free drawing, about 0.05–0.5 m/s.
        assert!(lo > 0.02 && hi < 0.6, "{lo} .. {hi}");
    }

    #[test]
    fn scribbles_and_repositions_stay_near_their_start_at_their_stated_speeds() {
        let subject = &Subject::paper_subjects()[2];
        let scene = Scene::paper_default();
        let scribble = OtherPlan::draw(OtherKind::Scribble, &scene, subject, DT, 4).unwrap();
        // Superposed strokes can overshoot an aim point only by a fraction.
        assert!(scribble
            .hand
            .offsets
            .iter()
            .all(|x| x.norm() <= 1.5 * SCRIBBLE_RADIUS_M));
        let jumps = OtherPlan::draw(OtherKind::Reposition, &scene, subject, DT, 4).unwrap();
        assert!(jumps
            .hand
            .offsets
            .iter()
            .all(|x| x.norm() <= REPOSITION_RADIUS_M + 1e-9));
        // Minimum-jerk peak speed 1.875·D/T, within the jumps' ranges.
        let peak = jumps
            .hand
            .velocities
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max);
        let lo = 1.875 * REPOSITION_JUMP_M[0] / REPOSITION_JUMP_S[1];
        let hi = 1.875 * REPOSITION_JUMP_M[1] / REPOSITION_JUMP_S[0];
        assert!(peak >= lo && peak <= hi + 1e-9, "{peak}");
        // It pauses between jumps: part of the time the plan stands still.
        let still = jumps
            .hand
            .velocities
            .iter()
            .filter(|v| v.norm() < 1e-6)
            .count();
        assert!(still > jumps.hand.velocities.len() / 10);
    }
}

/// One unassisted trial of paper subject 1 on the paper scene (seed 7)
/// under each config, which must give the same metrics.
fn unassisted_pair(a: &TrialConfig, b: &TrialConfig) -> (TrialResult, TrialResult) {
    let scene = Scene::paper_default();
    let subject = &Subject::paper_subjects()[1];
    let run = |c| run_trial(&scene, subject, &mut NoAssistance, c, 7).unwrap();
    let pair = (run(a), run(b));
    assert_eq!(pair.0.metrics, pair.1.metrics);
    pair
}

#[test]
fn samples_from_positions_carry_the_backward_difference_and_the_device_trial_is_unchanged() {
    use intent::sim::trial::SampleVelocity;
    let device = TrialConfig {
        record_steps: true,
        ..TrialConfig::default()
    };
    let positions = TrialConfig {
        sample_velocity: SampleVelocity::Positions,
        ..device.clone()
    };
    // Without assistance nothing acts on the velocity: the same motion.
    let (a, b) = unassisted_pair(&device, &positions);
    assert_eq!(a.trace.samples.len(), b.trace.samples.len());
    let period = device.sample_every as f64 * device.device.dt;
    assert_eq!(b.trace.samples[0].velocity, Vec2::ZERO);
    let mut differ = 0;
    for (k, (x, y)) in a.trace.samples.iter().zip(&b.trace.samples).enumerate() {
        assert_eq!(x.position, y.position);
        if k > 0 {
            let q = b.trace.samples[k - 1].position;
            assert_eq!(y.velocity, (y.position - q) * (1.0 / period), "sample {k}");
        }
        differ += usize::from(x.velocity != y.velocity);
        // The device velocity is the step's, not a difference.
        let step = &a.trace.steps[k * device.sample_every];
        assert_eq!(x.velocity, step.velocity);
    }
    assert!(differ > a.trace.samples.len() / 2);
}

#[test]
fn heading_samples_are_decomposed_against_the_mean_of_the_last_quarter_second() {
    use intent::sim::trial::SampleReference;
    let along_path = TrialConfig {
        record_steps: false,
        ..TrialConfig::default()
    };
    let heading = TrialConfig {
        reference: SampleReference::Heading,
        ..along_path.clone()
    };
    // Without assistance the reference changes no motion.
    let (a, b) = unassisted_pair(&along_path, &heading);
    // 0.25 s at the 100 Hz recognition rate.
    let n = 25;
    let mut differ = 0;
    for (k, (x, y)) in a.trace.samples.iter().zip(&b.trace.samples).enumerate() {
        assert_eq!((x.position, x.velocity), (y.position, y.velocity));
        let recent = &b.trace.samples[k.saturating_sub(n - 1)..=k];
        let sum = recent.iter().fold(Vec2::ZERO, |s, r| s + r.velocity);
        let want = if sum.norm() > 0.0 {
            sum * (1.0 / sum.norm())
        } else {
            Vec2::ZERO
        };
        assert!(
            (y.reference - want).norm() < 1e-12,
            "sample {k}: {:?} against {want:?}",
            y.reference
        );
        differ += usize::from((x.reference - y.reference).norm() > 1e-3);
    }
    assert!(
        differ > a.trace.samples.len() / 10,
        "{differ} samples differ"
    );
}
