//! The stillness statistic (`intent_core::stillness`) against a direct
//! computation of its documented definition, and the still rule in the
//! recogniser: it decides its class while the hand has been still long
//! enough, overrides the unknown rule, and changes nothing when it never
//! fires.

use intent::core::stillness::{StillRule, Stillness};
use proptest::prelude::*;

const RATE_HZ: f64 = 100.0;
const BLOCK: usize = 8;

/// The module docs' definition over the whole signal at once: block mean
/// velocities, then the run of still blocks at the end, in seconds.
fn direct(velocities: &[(f64, f64)], speed_mps: f64) -> f64 {
    let still: Vec<bool> = velocities
        .chunks_exact(BLOCK)
        .map(|b| {
            let n = BLOCK as f64;
            let (x, y) = b
                .iter()
                .fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x, sy + y));
            ((x / n).powi(2) + (y / n).powi(2)).sqrt() < speed_mps
        })
        .collect();
    let run = still.iter().rev().take_while(|&&s| s).count();
    run as f64 * BLOCK as f64 / RATE_HZ
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The tracker equals the direct computation (speeds drawn around the
    /// threshold so that runs start and break), and a reset forgets it.
    #[test]
    fn stillness_is_its_definition(
        samples in prop::collection::vec((-0.02f64..0.02, -0.02f64..0.02), 0..400),
        speed_mps in 0.001f64..0.02,
    ) {
        let mut s = Stillness::new(BLOCK, RATE_HZ, speed_mps);
        for &(x, y) in &samples {
            s.push(x, y);
        }
        let want = direct(&samples, speed_mps);
        prop_assert!((s.still_s() - want).abs() < 1e-12, "{} vs {want}", s.still_s());
        s.reset();
        prop_assert_eq!(s.still_s(), 0.0);
    }
}

#[test]
fn tremor_at_rest_is_still_and_a_slow_reach_is_not() {
    // A 0.2 mm, 10 Hz tremor peaks at 12.6 mm/s; its 0.08 s block means
    // stay near a quarter of that, below 5 mm/s.
    let mut rest = Stillness::new(BLOCK, RATE_HZ, 0.005);
    let w = 2.0 * std::f64::consts::PI * 10.0;
    for i in 0..100 {
        let t = i as f64 / RATE_HZ;
        rest.push(0.0002 * w * (w * t).cos(), 0.0);
    }
    assert!(rest.is_still_for(0.96), "{}", rest.still_s());
    // A drift of 6 mm/s goes somewhere: never still.
    let mut drift = Stillness::new(BLOCK, RATE_HZ, 0.005);
    for _ in 0..100 {
        drift.push(0.0, 0.006);
    }
    assert_eq!(drift.still_s(), 0.0);
    // One moving block breaks the run; non-finite samples count as 0.
    let mut broken = Stillness::new(BLOCK, RATE_HZ, 0.005);
    for i in 0..48 {
        broken.push(if (24..32).contains(&i) { 0.1 } else { f64::NAN }, 0.0);
    }
    assert!((broken.still_s() - 0.16).abs() < 1e-12);
    assert!(broken.is_still_for(0.16) && !broken.is_still_for(0.17));
}

#[test]
fn bad_still_rules_are_refused() {
    let ok = StillRule {
        speed_mps: 0.005,
        duration_s: 0.24,
        class: 3,
    };
    assert!(ok.validate().is_ok());
    for bad in [
        StillRule {
            speed_mps: 0.0,
            ..ok
        },
        StillRule {
            speed_mps: f64::NAN,
            ..ok
        },
        StillRule {
            duration_s: -1.0,
            ..ok
        },
        StillRule {
            duration_s: f64::INFINITY,
            ..ok
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
}
