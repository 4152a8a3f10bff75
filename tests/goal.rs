//! Goal inference (`intent_core::goal`): against a direct computation of
//! its documented formula, the posterior as a distribution, the prior before
//! any motion, one goal certain, and a straight reach raising its goal.

use intent::core::geometry::{Vec2, Vector};
use intent::core::goal::{GoalInference, GoalInferenceConfig, MAX_GOALS};
use intent::core::Error;
use proptest::prelude::*;

const TWO: [Vec2; 2] = [Vec2::new(-0.18, 0.23), Vec2::new(0.18, 0.23)];

fn inference(prior: &[f64]) -> GoalInference {
    GoalInference::new(GoalInferenceConfig::default(), prior)
        .unwrap_or_else(|e| unreachable!("{e}"))
}

/// The definition computed directly, for a reference.
fn by_formula(
    c: GoalInferenceConfig,
    prior: &[f64],
    goals: &[Vec2],
    s: Vec2,
    x: Vec2,
    v: Vec2,
) -> [f64; 2] {
    let ahead = x + v * c.lookahead_s;
    let scale = ((s - goals[0]).norm() + (s - goals[1]).norm()) / 2.0;
    let beta = c.rationality / scale;
    let w: [f64; 2] = core::array::from_fn(|g| {
        prior[g] * (-beta * ((ahead - goals[g]).norm() - (s - goals[g]).norm())).exp()
    });
    [w[0] / (w[0] + w[1]), w[1] / (w[0] + w[1])]
}

#[test]
fn the_prior_alone_decides_before_any_motion() {
    let mut i = inference(&[1.0, 3.0]);
    assert_eq!(i.posterior(), &[0.25, 0.75]);
    i.update(&TWO, Vec2::new(0.0, -0.1), Vec2::ZERO)
        .unwrap_or_else(|e| unreachable!("{e}"));
    assert!((i.posterior()[1] - 0.75).abs() < 1e-15);
    assert_eq!(i.most_probable().0, 1);
}

#[test]
fn one_goal_is_certain_and_a_zero_prior_never_probable() {
    let mut one = inference(&[2.0]);
    let mut zero = inference(&[0.0, 1.0]);
    for k in 0..50 {
        let x = Vec2::new(-0.004 * k as f64, 0.0);
        one.update(&TWO[..1], x, Vec2::new(-0.4, 0.0))
            .unwrap_or_else(|e| unreachable!("{e}"));
        zero.update(&TWO, x, Vec2::new(-0.4, 0.3))
            .unwrap_or_else(|e| unreachable!("{e}"));
        assert_eq!(one.posterior(), &[1.0]);
        assert_eq!(zero.posterior(), &[0.0, 1.0]);
    }
}

#[test]
fn it_matches_the_formula_and_reset_returns_to_the_prior() {
    let c = GoalInferenceConfig {
        lookahead_s: 0.2,
        rationality: 7.0,
    };
    let mut i = GoalInference::new(c, &[1.0, 2.0]).unwrap_or_else(|e| unreachable!("{e}"));
    let s = Vec2::new(0.01, -0.1);
    let path = [
        (s, Vec2::new(0.05, 0.2)),
        (Vec2::new(0.0, -0.05), Vec2::new(-0.3, 0.4)),
    ];
    for (x, v) in path {
        i.update(&TWO, x, v).unwrap_or_else(|e| unreachable!("{e}"));
        let want = by_formula(c, &[1.0, 2.0], &TWO, s, x, v);
        assert!(
            (i.posterior()[0] - want[0]).abs() < 1e-12,
            "{:?} vs {want:?}",
            i.posterior()
        );
    }
    i.reset();
    assert!((i.posterior()[1] - 2.0 / 3.0).abs() < 1e-15);
}

#[test]
fn bad_settings_and_inputs_are_errors_and_leave_the_posterior() {
    let c = GoalInferenceConfig::default();
    for bad in [
        GoalInferenceConfig {
            lookahead_s: -0.1,
            ..c
        },
        GoalInferenceConfig {
            lookahead_s: f64::NAN,
            ..c
        },
        GoalInferenceConfig {
            rationality: 0.0,
            ..c
        },
        GoalInferenceConfig {
            rationality: f64::INFINITY,
            ..c
        },
    ] {
        assert!(GoalInference::uniform(bad, 2).is_err());
    }
    assert!(matches!(
        GoalInference::uniform(c, 0),
        Err(Error::Empty { .. })
    ));
    assert!(matches!(
        GoalInference::uniform(c, MAX_GOALS + 1),
        Err(Error::BufferTooSmall { .. })
    ));
    for prior in [
        &[0.0, 0.0][..],
        &[-1.0, 2.0],
        &[f64::NAN, 1.0],
        &[f64::MAX, f64::MAX],
    ] {
        assert!(GoalInference::new(c, prior).is_err(), "{prior:?}");
    }
    let mut i = inference(&[1.0, 1.0]);
    let before = i;
    assert!(matches!(
        i.update(&TWO[..1], Vec2::ZERO, Vec2::ZERO),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(i
        .update(&TWO, Vec2::new(f64::NAN, 0.0), Vec2::ZERO)
        .is_err());
    assert!(i
        .update(
            &[TWO[0], Vec2::new(0.0, f64::INFINITY)],
            Vec2::ZERO,
            Vec2::ZERO
        )
        .is_err());
    assert_eq!(i, before);
}

fn finite_point() -> impl Strategy<Value = Vec2> {
    (-1e12f64..1e12, -1e12f64..1e12).prop_map(|(x, y)| Vec2::new(x, y))
}

proptest! {
    #[test]
    fn the_posterior_is_a_distribution(
        prior in prop::collection::vec(0.0f64..10.0, 1..=MAX_GOALS),
        goals in prop::collection::vec(finite_point(), MAX_GOALS),
        path in prop::collection::vec((finite_point(), finite_point()), 1..20),
        lookahead_s in 0.0f64..5.0,
        rationality in 1e-3f64..1e3,
    ) {
        prop_assume!(prior.iter().sum::<f64>() > 0.0);
        let config = GoalInferenceConfig { lookahead_s, rationality };
        let mut i = GoalInference::new(config, &prior).unwrap_or_else(|e| unreachable!("{e}"));
        for (x, v) in path {
            i.update(&goals[..prior.len()], x, v).unwrap_or_else(|e| unreachable!("{e}"));
            let p = i.posterior();
            prop_assert!(p.iter().all(|q| q.is_finite() && (0.0..=1.0).contains(q)));
            prop_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            for (q, w) in p.iter().zip(&prior) {
                prop_assert!(*w > 0.0 || *q == 0.0);
            }
        }
    }

    #[test]
    fn straight_motion_to_a_goal_raises_its_probability(
        goals in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 2..=MAX_GOALS),
        target in 0usize..MAX_GOALS,
        speed in 0.05f64..1.0,
    ) {
        let goals: Vec<Vec2> = goals.into_iter().map(|(x, y)| Vec2::new(x, y)).collect();
        let target = target % goals.len();
        let start = Vec2::new(0.0, -1.5);
        let to_goal = goals[target] - start;
        let length = to_goal.norm();
        let direction = to_goal * (1.0 / length);
        let config = GoalInferenceConfig::default();
        let mut i = GoalInference::uniform(config, goals.len()).unwrap_or_else(|e| unreachable!("{e}"));
        let mut last = 0.0;
        let dt = 0.01;
        // Noiseless straight motion at constant speed while the position
        // evaluated τ ahead has not passed the goal.
        let mut t = 0.0;
        while speed * (t + config.lookahead_s) <= length {
            let x = start + direction * (speed * t);
            i.update(&goals, x, direction * if t == 0.0 { 0.0 } else { speed }).unwrap_or_else(|e| unreachable!("{e}"));
            let p = i.posterior()[target];
            prop_assert!(p >= last - 1e-12, "{p} after {last} at t = {t}");
            last = p;
            t += dt;
        }
    }
}

#[test]
fn the_posterior_does_not_depend_on_the_scale_of_the_reach() {
    let path = [
        (Vec2::new(0.0, 0.0), Vec2::ZERO),
        (Vec2::new(0.01, 0.03), Vec2::new(0.1, 0.25)),
        (Vec2::new(-0.02, 0.08), Vec2::new(-0.2, 0.1)),
    ];
    for k in [0.25, 0.5, 3.0] {
        let (mut one, mut scaled) = (inference(&[1.0, 1.0]), inference(&[1.0, 1.0]));
        let goals = TWO.map(|g| g * k);
        for (x, v) in path {
            one.update(&TWO, x, v)
                .unwrap_or_else(|e| unreachable!("{e}"));
            scaled
                .update(&goals, x * k, v * k)
                .unwrap_or_else(|e| unreachable!("{e}"));
            assert!(
                (one.posterior()[0] - scaled.posterior()[0]).abs() < 1e-12,
                "scale {k}"
            );
        }
    }
    // Every goal at the start: no scale, the prior stays.
    let mut at_start = inference(&[1.0, 3.0]);
    let here = [Vec2::new(0.1, 0.1); 2];
    at_start
        .update(&here, Vec2::new(0.1, 0.1), Vec2::ZERO)
        .unwrap_or_else(|e| unreachable!("{e}"));
    at_start
        .update(&here, Vec2::new(0.3, 0.1), Vec2::new(1.0, 0.0))
        .unwrap_or_else(|e| unreachable!("{e}"));
    assert!((at_start.posterior()[1] - 0.75).abs() < 1e-15);
}

#[test]
fn an_extreme_rationality_or_scale_keeps_a_distribution_and_the_zero_prior() {
    let config = GoalInferenceConfig {
        lookahead_s: 0.3,
        rationality: f64::MAX,
    };
    // Goals 1 m to 1e-300 m from the start: β overflows without its cap,
    // and 0·∞ at the start would be NaN.
    for scale in [1e-9, 1e-300, 1.0] {
        let goals = [
            Vec2::new(-scale, scale),
            Vec2::new(scale, scale),
            Vec2::new(0.0, -scale),
        ];
        let mut i =
            GoalInference::new(config, &[1.0, 1.0, 0.0]).unwrap_or_else(|e| unreachable!("{e}"));
        for (x, v) in [
            (Vec2::ZERO, Vec2::ZERO),
            (Vec2::new(0.0, -scale), Vec2::new(0.0, -1.0)),
            (Vec2::new(0.5 * scale, 0.5 * scale), Vec2::ZERO),
        ] {
            i.update(&goals, x, v)
                .unwrap_or_else(|e| unreachable!("{e}"));
            let p = i.posterior();
            assert!(
                p.iter().all(|q| q.is_finite() && *q >= 0.0),
                "{scale}: {p:?}"
            );
            assert!(
                (p.iter().sum::<f64>() - 1.0).abs() < 1e-12,
                "{scale}: {p:?}"
            );
            assert_eq!(p[2], 0.0, "a goal of prior 0 is never probable ({scale})");
        }
        // At 1e-300 m the squares of the distances underflow: no evidence.
        if scale > 1e-100 {
            assert_eq!(i.most_probable().0, 1, "{scale}: the hand went right");
        }
    }
}
