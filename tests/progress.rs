//! The goal-progress statistic (`intent_core::progress`): against a direct
//! computation of its documented formula, its bounds, and what it says of
//! straight, closed and still motion.

use intent::core::progress::GoalProgress;
use proptest::prelude::*;

const RATE_HZ: f64 = 100.0;
const BLOCK: usize = 8;

/// The module docs' formula written out over the whole signal at once:
/// block means, then the two moving averages as explicit weighted sums
/// (weight (1 − a)·a^(n−1−j) on block j of n), then the ratio.
fn direct(parallel: &[f64], orthogonal: &[f64]) -> f64 {
    let tau = GoalProgress::TIME_CONSTANT_S;
    let a = (-(BLOCK as f64 / RATE_HZ) / tau).exp();
    let blocks: Vec<(f64, f64)> = parallel
        .chunks_exact(BLOCK)
        .zip(orthogonal.chunks_exact(BLOCK))
        .map(|(p, o)| {
            let n = BLOCK as f64;
            (p.iter().sum::<f64>() / n, o.iter().sum::<f64>() / n)
        })
        .collect();
    let n = blocks.len();
    let (mut toward, mut path) = (0.0, 0.0);
    for (j, &(p, o)) in blocks.iter().enumerate() {
        let w = (1.0 - a) * a.powi((n - 1 - j) as i32);
        toward += w * p;
        path += w * (p * p + o * o).sqrt();
    }
    let d0 = GoalProgress::SLACK_M;
    (tau * toward + d0) / (tau * path + d0)
}

fn tracked(parallel: &[f64], orthogonal: &[f64]) -> f64 {
    let mut g = GoalProgress::new(BLOCK, RATE_HZ);
    for (&p, &o) in parallel.iter().zip(orthogonal) {
        g.push(p, o);
    }
    g.value()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The tracker equals the direct computation, stays within [−1, 1],
    /// and a reset forgets everything.
    #[test]
    fn goal_progress_is_its_formula(
        samples in prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 0..400),
    ) {
        let (p, o): (Vec<f64>, Vec<f64>) = samples.into_iter().unzip();
        let got = tracked(&p, &o);
        let want = direct(&p, &o);
        prop_assert!((got - want).abs() <= 1e-9 * want.abs().max(1.0), "{got} vs {want}");
        prop_assert!((-1.0 - 1e-12..=1.0 + 1e-12).contains(&got), "{got}");
        let mut g = GoalProgress::new(BLOCK, RATE_HZ);
        for (&p, &o) in p.iter().zip(&o) {
            g.push(p, o);
        }
        g.reset();
        prop_assert_eq!(g, GoalProgress::new(BLOCK, RATE_HZ));
    }
}

/// Straight at the goal gives about 1, straight away about −1, a circle
/// (its path returns where it began) near 0, and holding still with a
/// tremor of 10 Hz well above 0.
#[test]
fn goal_progress_tells_progress_from_motion_that_makes_none() {
    let n = 300;
    let t = |i: usize| i as f64 / RATE_HZ;
    let toward: Vec<f64> = vec![0.1; n];
    assert!(tracked(&toward, &vec![0.0; n]) > 0.99);
    let away: Vec<f64> = vec![-0.1; n];
    assert!(tracked(&away, &vec![0.0; n]) < -0.85);
    // A circle of radius 25 mm, one turn a second.
    let w = 2.0 * std::f64::consts::PI;
    let (cp, co): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| (0.025 * w * (w * t(i)).cos(), 0.025 * w * (w * t(i)).sin()))
        .unzip();
    let circle = tracked(&cp, &co);
    assert!(circle.abs() < 0.3, "{circle}");
    // Still, with a 0.2 mm tremor at 10 Hz (12.6 mm/s peak velocity).
    let f = 2.0 * std::f64::consts::PI * 10.0;
    let (sp, so): (Vec<f64>, Vec<f64>) = (0..n)
        .map(|i| {
            (
                0.0002 * f * (f * t(i)).cos(),
                0.0002 * f * (f * t(i) + 1.0).cos(),
            )
        })
        .unzip();
    // A 0.08 s block keeps about a quarter of a 10 Hz tremor's speed.
    let still = tracked(&sp, &so);
    assert!((0.5..0.8).contains(&still), "{still}");
}

/// Nothing pushed, and non-finite or absurd components, leave a finite
/// statistic; a bad rate falls back to 100 Hz.
#[test]
fn goal_progress_is_finite_on_any_input() {
    assert_eq!(GoalProgress::new(BLOCK, RATE_HZ).value(), 1.0);
    let mut g = GoalProgress::new(0, f64::NAN);
    assert_eq!(g, {
        let mut h = GoalProgress::new(1, RATE_HZ);
        h.reset();
        h
    });
    for x in [f64::NAN, f64::INFINITY, -f64::INFINITY, 1e300, -1e300, 0.0] {
        g.push(x, x);
        assert!(g.value().is_finite(), "{x}");
    }
}
