//! Assistance toward candidate goals (`intent_core::assist::GoalDirected`,
//! `GoalArbitration`): one-hot weights give the single-goal law bit for bit,
//! any weights give the weighted sum of the laws computed directly, and the
//! weights of each arbitration are as documented.

use intent::core::assist::{
    attractive_field, path_fixture_force, ActiveLaw, Arbiter, ArbiterConfig, EffectorState,
    GoalArbitration, GoalDirected, Intent, Law, PathFixture, Scene, Sphere, TargetField,
};
use intent::core::geometry::{Vec2, Vector};
use intent::core::Error;
use proptest::prelude::*;

const START: Vec2 = Vec2::new(0.0, 0.0);
const GOALS: [Sphere; 3] = [
    Sphere::new(Vec2::new(-0.08, 0.1), 0.01),
    Sphere::new(Vec2::new(0.0, 0.12), 0.01),
    Sphere::new(Vec2::new(0.08, 0.1), 0.01),
];

fn fixture() -> PathFixture {
    ArbiterConfig::default().path_fixture()
}

fn field() -> TargetField {
    ArbiterConfig::default().target_field_law()
}

fn evaluate(law: &dyn Law, weights: &[f64], at: Vec2) -> Result<(Vec2, ActiveLaw), Error> {
    let directed = GoalDirected {
        law,
        start: START,
        goals: &GOALS,
        weights,
    };
    let out = directed.evaluate(
        &EffectorState::new(at, Vec2::new(0.0, 0.1)),
        &Scene::new(&[], &[], &[]),
    )?;
    Ok((out.force, out.active))
}

/// Goal `g`'s fixture force at `p`, from the core's pure function.
fn fixture_toward(g: usize, p: Vec2) -> Vec2 {
    let k = ArbiterConfig::default().fixture_stiffness;
    path_fixture_force(p, &[START, GOALS[g].centre], k).unwrap_or_else(|e| unreachable!("{e}"))
}

/// Goal `g`'s attractive field at `p`, from the core's pure function.
fn field_toward(g: usize, p: Vec2) -> Vec2 {
    let f = ArbiterConfig::default().target_field;
    let radius = f.field_radius(GOALS[g].radius);
    attractive_field(p, GOALS[g].centre, radius, f.stiffness, f.core_radius)
        .unwrap_or_else(|e| unreachable!("{e}"))
}

#[test]
fn one_hot_weights_are_the_single_goal_view_bit_for_bit() {
    let at = Vec2::new(0.05, 0.09);
    for g in 0..GOALS.len() {
        let mut weights = [0.0; 3];
        weights[g] = 1.0;
        let path = [START, GOALS[g].centre];
        let view = Scene::new(&path, &GOALS[g..=g], &[]);
        let state = EffectorState::new(at, Vec2::new(0.0, 0.1));
        for law in [&fixture() as &dyn Law, &field()] {
            let single = law
                .evaluate(&state, &view)
                .unwrap_or_else(|e| unreachable!("{e}"));
            let (force, _) = evaluate(law, &weights, at).unwrap_or_else(|e| unreachable!("{e}"));
            assert_eq!(force.x.to_bits(), single.force.x.to_bits(), "goal {g}");
            assert_eq!(force.y.to_bits(), single.force.y.to_bits(), "goal {g}");
        }
    }
}

#[test]
fn the_heaviest_goal_names_the_target_field() {
    // Inside goal 2's field: its index is reported, not the view's 0.
    let at = GOALS[2].centre + Vec2::new(0.012, 0.0);
    let (_, active) =
        evaluate(&field(), &[0.2, 0.1, 0.7], at).unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(active, ActiveLaw::TargetField { index: 2 });
    let (force, active) = evaluate(&field(), &[0.0; 3], at).unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!((force, active), (Vec2::ZERO, ActiveLaw::None));
}

#[test]
fn weights_are_checked() {
    let at = Vec2::new(0.01, 0.05);
    assert!(matches!(
        evaluate(&fixture(), &[1.0, 0.0], at),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        evaluate(&fixture(), &[1.0, -0.1, 0.0], at),
        Err(Error::OutOfRange { .. })
    ));
    assert!(matches!(
        evaluate(&fixture(), &[1.0, f64::NAN, 0.0], at),
        Err(Error::NonFinite { index: 1, .. })
    ));
    let mut out = [0.0; 2];
    assert!(matches!(
        GoalArbitration::Posterior.weights(&[0.2, 0.3, 0.5], 0.0, &mut out),
        Err(Error::BufferTooSmall {
            required: 3,
            actual: 2,
            ..
        })
    ));
    assert!(GoalArbitration::Posterior
        .weights(&[], 0.0, &mut out)
        .is_err());
    assert_eq!(out, [0.0; 2], "an error leaves the output as it was");
}

#[test]
fn each_arbitration_weights_as_documented() {
    let mut out = [9.0; 4];
    let w = GoalArbitration::Posterior
        .weights(&[0.2, 0.5, 0.3], 0.9, &mut out)
        .unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(w, &[0.2, 0.5, 0.3], "the posterior ignores the threshold");
    // Confidence above chance: (0.5 − 1/3) / (1 − 1/3) = 0.25.
    let w = GoalArbitration::MostProbable
        .weights(&[0.2, 0.5, 0.3], 0.0, &mut out)
        .unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(w[0], 0.0);
    assert!((w[1] - 0.25).abs() < 1e-15 && w[2] == 0.0, "{w:?}");
    assert_eq!(out[3], 9.0, "only the posterior's length is written");
    let uniform = GoalArbitration::MostProbable
        .weights(&[0.25; 4], 0.0, &mut out)
        .unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(uniform, &[0.0; 4], "no pull while undecided");
    let one = GoalArbitration::MostProbable
        .weights(&[1.0], 0.5, &mut out)
        .unwrap_or_else(|e| unreachable!("{e}"));
    assert_eq!(one, &[1.0]);
}

/// The most probable arbitration's weights of `posterior` from `threshold`.
fn most_probable_weights(posterior: &[f64], threshold: f64) -> Vec<f64> {
    let mut out = vec![9.0; posterior.len()];
    GoalArbitration::MostProbable
        .weights(posterior, threshold, &mut out)
        .unwrap_or_else(|e| unreachable!("{e}"));
    out
}

#[test]
fn the_confidence_threshold_ramps_the_most_probable_goals_weight() {
    // Above chance 0.25; from a threshold of 0.2: (0.25 − 0.2) / 0.8.
    let w = most_probable_weights(&[0.2, 0.5, 0.3], 0.2);
    assert!(
        (w[1] - 0.0625).abs() < 1e-15 && w[0] == 0.0 && w[2] == 0.0,
        "{w:?}"
    );
    let below = most_probable_weights(&[0.2, 0.5, 0.3], 0.3);
    assert_eq!(below, [0.0; 3], "nothing below the threshold");
    let certain = most_probable_weights(&[0.0, 1.0, 0.0], 0.6);
    assert_eq!(certain, [0.0, 1.0, 0.0], "full weight when certain");
    for bad in [-0.1, 1.0, f64::NAN, f64::INFINITY] {
        let mut out = [9.0; 3];
        assert!(matches!(
            GoalArbitration::MostProbable.weights(&[0.2, 0.5, 0.3], bad, &mut out),
            Err(Error::OutOfRange { .. })
        ));
        assert_eq!(out, [9.0; 3], "an error leaves the output as it was");
    }
}

#[test]
fn through_the_arbiter_the_posterior_force_stays_within_the_limit() {
    let mut arbiter = Arbiter::new(ArbiterConfig::paper()).unwrap_or_else(|e| unreachable!("{e}"));
    let fixture = fixture();
    let directed = GoalDirected {
        law: &fixture,
        start: START,
        goals: &GOALS,
        weights: &[0.3, 0.3, 0.4],
    };
    let field = field();
    let laws = intent::core::assist::LawSet {
        following: &directed,
        aligning: &field,
        avoiding: &field,
        stopping: &field,
    };
    // 20 cm off every path: each fixture asks for far more than 3.3 N.
    let state = EffectorState::new(Vec2::new(0.3, -0.1), Vec2::ZERO);
    let out = arbiter.update_with(
        &laws,
        Some(Intent::Following),
        &state,
        &Scene::new(&[], &[], &[]),
        0.001,
    );
    assert!(out.flags.fault.is_none() && out.flags.saturated);
    assert!(out.force.norm() <= ArbiterConfig::paper().force_limit);
}

fn posterior() -> impl Strategy<Value = [f64; 3]> {
    [0.0..1.0f64, 0.0..1.0f64, 0.0..1.0f64].prop_filter_map("not all zero", |w| {
        let sum: f64 = w.iter().sum();
        (sum > 1e-6).then(|| w.map(|x| x / sum))
    })
}

proptest! {
    #[test]
    fn the_force_is_the_weighted_sum_of_each_goals_law(
        w in posterior(),
        x in -0.15..0.15f64,
        y in -0.05..0.2f64,
    ) {
        let at = Vec2::new(x, y);
        let (fixture_force, _) = evaluate(&fixture(), &w, at).unwrap_or_else(|e| unreachable!("{e}"));
        let (field_force, _) = evaluate(&field(), &w, at).unwrap_or_else(|e| unreachable!("{e}"));
        let mut want_fixture = Vec2::ZERO;
        let mut want_field = Vec2::ZERO;
        for (g, &weight) in w.iter().enumerate() {
            want_fixture += fixture_toward(g, at) * weight;
            want_field += field_toward(g, at) * weight;
        }
        prop_assert!((fixture_force - want_fixture).norm() <= 1e-12);
        prop_assert!((field_force - want_field).norm() <= 1e-12);
    }

    #[test]
    fn most_probable_weights_are_one_hot_on_the_argmax(w in posterior(), t in 0.0..0.99f64) {
        let mut out = [0.0; 3];
        let got = GoalArbitration::MostProbable.weights(&w, t, &mut out).unwrap_or_else(|e| unreachable!("{e}"));
        let (best, confidence) = intent::core::goal::most_probable(&w);
        let above_chance = ((confidence - 1.0 / 3.0) * 1.5).clamp(0.0, 1.0);
        let ramped = ((above_chance - t) / (1.0 - t)).max(0.0);
        for (k, &x) in got.iter().enumerate() {
            if k == best {
                prop_assert!((x - ramped).abs() < 1e-12);
            } else {
                prop_assert_eq!(x, 0.0);
            }
        }
        prop_assert!(w.iter().all(|&p| p <= confidence));
    }
}
