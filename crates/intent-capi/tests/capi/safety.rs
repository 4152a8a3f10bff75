//! The safety rules of the C step: a rejected or repeated sample holds the
//! last force, then ramps it to zero (never a one-step drop), a good sample
//! after brings it back without a step, the operator's cap only lowers
//! the model's limit, and the device's rating holds sustained force to its
//! continuous rating.

use super::common::{assisted_trial, paper_scene_json, sample_of, Handle};
use intent_capi::status::{INTENT_ERR_ARGUMENT, INTENT_ERR_NON_FINITE, INTENT_ERR_TIME, INTENT_OK};
use intent_capi::IntentSample;
use intent_core::assist::ArbiterConfig;

fn norm(f: [f64; 3]) -> f64 {
    f[0].hypot(f[1])
}

/// The forces of a whole assisted trial stepped through the ABI.
fn trial_forces(handle: &mut Handle, samples: &[IntentSample]) -> Vec<[f64; 3]> {
    samples
        .iter()
        .map(|s| {
            let (status, out) = handle.step(s);
            assert_eq!(status, INTENT_OK);
            out.force
        })
        .collect()
}

fn trial_samples() -> Vec<IntentSample> {
    let trial = assisted_trial(&paper_scene_json(), 0, 7);
    trial
        .trace
        .steps
        .iter()
        .enumerate()
        .map(|(k, s)| sample_of(k, s, true))
        .collect()
}

/// The first step whose force exceeds `newtons`, after `from`.
fn strong_step(forces: &[[f64; 3]], from: usize, newtons: f64) -> usize {
    (from..forces.len())
        .find(|&k| norm(forces[k]) > newtons)
        .expect("a step with a strong force")
}

#[test]
fn a_rejected_sample_holds_the_force_then_ramps_it_to_zero() {
    let samples = trial_samples();
    let forces = trial_forces(&mut Handle::builtin_in_paper_scene(), &samples);
    let k0 = strong_step(&forces, 100, 0.5);
    let mut handle = Handle::builtin_in_paper_scene();
    trial_forces(&mut handle, &samples[..=k0]);
    let held = forces[k0];
    let bad = IntentSample {
        time_ns: samples[k0 + 1].time_ns,
        position: [f64::NAN, 0.0, 0.0],
        ..samples[k0 + 1]
    };
    let config = ArbiterConfig::default();
    let fall = config.force_limit * 0.001 / 0.025;
    let mut out = Vec::new();
    for _ in 0..60 {
        let (status, o) = handle.step(&bad);
        assert_eq!(status, INTENT_ERR_NON_FINITE);
        assert_eq!(o.label, -1);
        out.push(o.force);
    }
    // Held for three rejected steps: the hand feels no change.
    assert!(
        out[..3].iter().all(|f| *f == held),
        "{:?} vs {held:?}",
        &out[..4]
    );
    // Then down by at most one step of the 25 ms ramp, to zero.
    let mut last = norm(held);
    for f in &out[3..] {
        let n = norm(*f);
        assert!(n <= last && last - n <= fall + 1e-12, "{n} after {last}");
        last = n;
    }
    assert_eq!(out[59], [0.0; 3]);
}

#[test]
fn a_repeated_stamp_holds_the_force_and_the_next_sample_carries_on() {
    let samples = trial_samples();
    let forces = trial_forces(&mut Handle::builtin_in_paper_scene(), &samples);
    let k0 = strong_step(&forces, 100, 0.5);
    let mut handle = Handle::builtin_in_paper_scene();
    trial_forces(&mut handle, &samples[..=k0]);
    // A driver's timer sends the same pose again.
    let (status, o) = handle.step(&samples[k0]);
    assert_eq!(status, INTENT_ERR_TIME);
    assert_eq!(o.force, forces[k0], "the repeat dropped the force");
    // The trial goes on: the same forces as without the repeat, bit for bit
    // (the repeat changed no state and no limit acted).
    for k in k0 + 1..k0 + 200 {
        let (status, o) = handle.step(&samples[k]);
        assert_eq!(status, INTENT_OK);
        assert_eq!(
            o.force.map(f64::to_bits),
            forces[k].map(f64::to_bits),
            "step {k}"
        );
    }
}

#[test]
fn good_samples_after_rejections_bring_the_force_back_without_a_step() {
    let samples = trial_samples();
    let forces = trial_forces(&mut Handle::builtin_in_paper_scene(), &samples);
    let k0 = strong_step(&forces, 100, 0.5);
    let mut handle = Handle::builtin_in_paper_scene();
    trial_forces(&mut handle, &samples[..=k0]);
    let bad = IntentSample {
        position: [f64::INFINITY, 0.0, 0.0],
        ..samples[k0 + 1]
    };
    let mut last = forces[k0];
    for _ in 0..12 {
        last = handle.step(&bad).1.force;
    }
    assert!(norm(last) < norm(forces[k0]), "the ramp had not begun");
    let rate = ArbiterConfig::default().force_limit / 0.01;
    for (k, sample) in samples.iter().enumerate().skip(k0 + 1).take(59) {
        let (status, o) = handle.step(sample);
        assert_eq!(status, INTENT_OK);
        let jump = (o.force[0] - last[0]).hypot(o.force[1] - last[1]);
        assert!(jump <= rate * 0.001 + 1e-12, "step {k}: {jump} N in 1 ms");
        last = o.force;
    }
}

#[test]
fn the_operators_cap_only_lowers_the_models_limit() {
    let samples = trial_samples();
    let free = trial_forces(&mut Handle::builtin_in_paper_scene(), &samples);
    let peak = free.iter().map(|f| norm(*f)).fold(0.0, f64::max);
    assert!(peak > 0.5, "{peak} N");
    let cap = peak / 2.0;
    let mut handle = Handle::builtin_in_paper_scene();
    assert_eq!(handle.set_max_force(cap), INTENT_OK);
    let capped = trial_forces(&mut handle, &samples);
    let capped_peak = capped.iter().map(|f| norm(*f)).fold(0.0, f64::max);
    assert!(capped_peak <= cap + 1e-12, "{capped_peak} N over {cap} N");
    assert!(capped_peak > 0.99 * cap, "the cap never bound");
    // The cap stays through a reset; a cap above the limit changes nothing.
    handle.reset();
    assert_eq!(handle.set_max_force(f64::NAN), INTENT_ERR_ARGUMENT);
    assert_eq!(handle.set_max_force(-1.0), INTENT_ERR_ARGUMENT);
    assert_eq!(handle.set_max_force(1e3), INTENT_OK);
    let loose = trial_forces(&mut handle, &samples);
    assert_eq!(loose, free);
    assert_eq!(handle.set_max_force(f64::INFINITY), INTENT_OK);
    handle.reset();
    assert_eq!(trial_forces(&mut handle, &samples), free);
}

#[test]
fn a_released_stylus_gets_no_force_and_held_again_the_force_ramps_in() {
    use intent_capi::{INTENT_ENABLE_HELD, INTENT_ENABLE_RELEASED};
    let samples = trial_samples();
    let free = trial_forces(&mut Handle::builtin_in_paper_scene(), &samples);
    let k0 = strong_step(&free, 100, 0.5);
    let mut handle = Handle::builtin_in_paper_scene();
    trial_forces(&mut handle, &samples[..k0]);
    // Released for 200 ms while the arbiter pushes: nothing reaches the hand.
    for sample in &samples[k0..k0 + 200] {
        let released = IntentSample {
            enable: INTENT_ENABLE_RELEASED,
            ..*sample
        };
        let (status, o) = handle.step(&released);
        assert_eq!(status, INTENT_OK);
        assert_eq!(o.force, [0.0; 3], "a released stylus was pushed");
    }
    // Any value but none and held reads as released, the safe reading.
    let odd = IntentSample {
        enable: 77,
        ..samples[k0 + 200]
    };
    assert_eq!(handle.step(&odd).1.force, [0.0; 3]);
    // Held again: from zero, rising by at most a 25 ms ramp's share.
    let limit = ArbiterConfig::default().force_limit;
    let mut last = 0.0;
    for (j, sample) in samples[k0 + 201..k0 + 260].iter().enumerate() {
        let held = IntentSample {
            enable: INTENT_ENABLE_HELD,
            ..*sample
        };
        let n = norm(handle.step(&held).1.force);
        assert!(
            n <= last + limit * 0.001 / 0.025 + 1e-9,
            "step {j}: {n} after {last}"
        );
        last = n;
    }
    assert!(last > 0.0, "the force never came back");
}

#[test]
fn the_touchs_rating_holds_sustained_force_to_its_continuous_rating() {
    let samples = trial_samples();
    let ideal = trial_forces(&mut Handle::builtin_in_paper_scene(), &samples);
    let touch = trial_forces(&mut Handle::touch_in_paper_scene(), &samples);
    // The same trial asks more than the Touch sustains: by its end the
    // device clamp has lowered the force, and never above its peak.
    let lowered = ideal
        .iter()
        .zip(&touch)
        .filter(|(i, t)| norm(**t) < norm(**i) - 1e-9)
        .count();
    assert!(lowered > 0, "the rating never bound");
    assert!(touch.iter().all(|f| norm(*f) <= 3.3 + 1e-12));
    assert!(touch
        .iter()
        .zip(&ideal)
        .all(|(t, i)| norm(*t) <= norm(*i) + 1e-9));
    // A lower continuous rating lowers the late forces of the trial more;
    // figures outside the rating are refused.
    let mut handle = Handle::touch_in_paper_scene();
    let mut handle_bad = Handle::touch_in_paper_scene();
    assert_eq!(handle_bad.set_device_rating(1.0, 2.0), INTENT_ERR_ARGUMENT);
    assert_eq!(
        handle_bad.set_device_rating(f64::NAN, 0.5),
        INTENT_ERR_ARGUMENT
    );
    assert_eq!(handle_bad.set_device_rating(1.0, 0.0), INTENT_ERR_ARGUMENT);
    assert_eq!(
        handle_bad.set_device_rating(f64::INFINITY, 0.5),
        INTENT_ERR_ARGUMENT
    );
    assert_eq!(handle.set_device_rating(3.3, 0.5), INTENT_OK);
    let last = trial_forces(&mut handle, &samples);
    let tail = &last[last.len() * 3 / 4..];
    let ideal_tail = &ideal[ideal.len() * 3 / 4..];
    let rms =
        |f: &[[f64; 3]]| (f.iter().map(|x| norm(*x).powi(2)).sum::<f64>() / f.len() as f64).sqrt();
    assert!(
        rms(tail) < rms(ideal_tail),
        "{} vs {}",
        rms(tail),
        rms(ideal_tail)
    );
}
