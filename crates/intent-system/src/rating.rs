//! The device's force rating: a peak force it may exert briefly and a
//! continuous force it can sustain, and the clamp between the two that
//! the safety layer applies last ([`crate::safety::Safety`]).
//!
//! A haptic device's motors heat with the square of their current, so of
//! the force. The clamp keeps an estimate of that heat: the mean square of
//! the force handed to the device, exponentially weighted over
//! [`DeviceRating::thermal_time_constant_s`],
//! `H ← F² + (H − F²)·exp(−Δt / τ)` over each interval of constant force
//! `F`. The force norm allowed falls linearly in `H` from the peak force
//! (cold, `H = 0`) to the continuous rating (`H ≥ F_c²`):
//! `L = F_c + (F_p − F_c)·max(0, 1 − H / F_c²)`. Sustained at any level,
//! the force therefore settles at or below the continuous rating; after a
//! rest the peak is available again.
//!
//! The Touch's figures are 3D Systems' specification (Touch, "maximum
//! exertable force at nominal position" 3.3 N, "continuous exertable force
//! (24 hrs)" > 0.88 N). OpenHaptics clamps the force to the device's peak
//! (`HD_MAX_FORCE_CLAMPING`) and reports both ratings
//! (`HD_NOMINAL_MAX_FORCE`, `HD_NOMINAL_MAX_CONTINUOUS_FORCE`); how its
//! driver lowers the force of a hot motor is not published, so the model
//! above is ours. The motors' thermal time constant is not published
//! either: [`TOUCH_THERMAL_TIME_CONSTANT_S`] is a choice, shorter than the
//! tens of seconds of small DC motor windings, so the clamp acts before the
//! device's own protection would.

use intent_core::assist::saturate;
use intent_core::{Vec2, Vector};

/// The Touch's peak force, N (3D Systems' specification).
pub const TOUCH_PEAK_FORCE_N: f64 = 3.3;

/// The Touch's continuous force rating, N (3D Systems' specification).
pub const TOUCH_CONTINUOUS_FORCE_N: f64 = 0.88;

/// Time constant of the heat estimate, s (a choice: module docs).
pub const TOUCH_THERMAL_TIME_CONSTANT_S: f64 = 10.0;

/// The device rating every front end uses unless told otherwise: the Touch.
pub const DEFAULT_DEVICE: Option<DeviceRating> = Some(DeviceRating::TOUCH);

/// A device's force rating.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeviceRating {
    /// Force norm the device may exert briefly, N.
    pub peak_force_n: f64,
    /// Force norm the device can sustain, N (≤ the peak).
    pub continuous_force_n: f64,
    /// Time over which the heat estimate averages the squared force, s.
    pub thermal_time_constant_s: f64,
}

impl DeviceRating {
    /// The Geomagic (3D Systems) Touch, the device of the deployed default.
    pub const TOUCH: Self = Self {
        peak_force_n: TOUCH_PEAK_FORCE_N,
        continuous_force_n: TOUCH_CONTINUOUS_FORCE_N,
        thermal_time_constant_s: TOUCH_THERMAL_TIME_CONSTANT_S,
    };

    /// Whether the figures are usable: finite, a continuous rating above
    /// zero and at most the peak, a time constant above zero.
    pub fn is_valid(&self) -> bool {
        self.continuous_force_n > 0.0
            && self.continuous_force_n <= self.peak_force_n
            && self.peak_force_n.is_finite()
            && self.thermal_time_constant_s > 0.0
            && self.thermal_time_constant_s.is_finite()
    }
}

/// The clamp's state: the heat estimate of the force handed to the device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeviceClamp {
    rating: DeviceRating,
    /// Exponentially weighted mean square force, N².
    heat: f64,
    /// The last step (s) and its decay factor exp(−Δt/τ): a servo loop's
    /// steps are nearly all equal, and the exponential is most of the
    /// clamp's cost per step.
    decay: (f64, f64),
}

impl DeviceClamp {
    /// A cold device of `rating` (peak force available).
    pub fn new(rating: DeviceRating) -> Self {
        Self {
            rating,
            heat: 0.0,
            decay: (0.0, 1.0),
        }
    }

    /// The rating.
    pub fn rating(&self) -> &DeviceRating {
        &self.rating
    }

    /// The heat estimate, N² (the weighted mean square force).
    pub fn heat(&self) -> f64 {
        self.heat
    }

    /// The force norm allowed now, N (module docs).
    pub fn limit(&self) -> f64 {
        let DeviceRating {
            peak_force_n: peak,
            continuous_force_n: cont,
            ..
        } = self.rating;
        let headroom = (1.0 - self.heat / (cont * cont)).max(0.0);
        cont + (peak - cont) * headroom
    }

    /// The device exerted `force` (N) for `dt_s` seconds: the heat
    /// estimate moves toward its square (a non-finite or negative `dt_s`
    /// counts as no time).
    pub fn exert(&mut self, force: Vec2, dt_s: f64) {
        if dt_s.is_nan() || dt_s <= 0.0 {
            return;
        }
        let square = force.norm_squared();
        if self.decay.0 != dt_s {
            self.decay = (dt_s, (-dt_s / self.rating.thermal_time_constant_s).exp());
        }
        let keep = self.decay.1;
        let heat = square + (self.heat - square) * keep;
        // A non-finite force (never published) must not poison the state.
        if heat.is_finite() {
            self.heat = heat;
        }
    }

    /// `force` (N) under the limit allowed now, direction kept.
    pub fn clamp(&self, force: Vec2) -> Vec2 {
        saturate(force, self.limit()).0
    }

    /// The same heat on a device of `rating` (a rating changed while
    /// running keeps what the device has exerted).
    pub fn rerated(self, rating: DeviceRating) -> Self {
        Self {
            rating,
            heat: self.heat,
            decay: (0.0, 1.0),
        }
    }

    /// Back to a cold device.
    pub fn reset(&mut self) {
        self.heat = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const DT: f64 = 0.001;

    /// Asks for `force` at 1 kHz for `seconds`, the clamped force exerted;
    /// the last force out.
    fn sustain(clamp: &mut DeviceClamp, force: Vec2, seconds: f64) -> Vec2 {
        let mut out = Vec2::ZERO;
        for _ in 0..(seconds / DT).round() as usize {
            out = clamp.clamp(force);
            clamp.exert(out, DT);
        }
        out
    }

    #[test]
    fn a_cold_touch_allows_its_peak_and_no_more() {
        let clamp = DeviceClamp::new(DeviceRating::TOUCH);
        assert_eq!(clamp.limit(), TOUCH_PEAK_FORCE_N);
        let out = clamp.clamp(Vec2::new(6.0, 8.0));
        assert!((out.norm() - 3.3).abs() < 1e-12, "{out:?}");
        // Direction kept.
        assert!((out.x / out.y - 0.75).abs() < 1e-12);
        assert_eq!(clamp.clamp(Vec2::new(1.0, 0.0)), Vec2::new(1.0, 0.0));
    }

    #[test]
    fn sustained_force_settles_at_the_continuous_rating() {
        let mut clamp = DeviceClamp::new(DeviceRating::TOUCH);
        // The peak asked for a minute (six time constants).
        let out = sustain(&mut clamp, Vec2::new(3.3, 0.0), 60.0);
        assert!(out.norm() <= TOUCH_CONTINUOUS_FORCE_N + 1e-3, "{out:?}");
        assert!(out.norm() >= TOUCH_CONTINUOUS_FORCE_N - 1e-2, "{out:?}");
        // The peak is available at first, and the limit falls smoothly
        // (at most 3 N/s at the peak).
        let mut fresh = DeviceClamp::new(DeviceRating::TOUCH);
        assert!((sustain(&mut fresh, Vec2::new(3.3, 0.0), DT).x - 3.3).abs() < 1e-12);
        let mut last = fresh.limit();
        for _ in 0..1000 {
            sustain(&mut fresh, Vec2::new(3.3, 0.0), DT);
            let limit = fresh.limit();
            assert!(limit <= last && last - limit < 0.005, "{last} -> {limit}");
            last = limit;
        }
        // The force exerted falls with the limit, so the heat builds ever
        // more slowly: after a second of asking the peak, 1.7 N.
        assert!(last < 2.0, "{last}");
    }

    #[test]
    fn force_under_the_continuous_rating_is_never_lowered() {
        let mut clamp = DeviceClamp::new(DeviceRating::TOUCH);
        let f = Vec2::new(0.0, 0.85);
        assert_eq!(sustain(&mut clamp, f, 120.0), f);
    }

    #[test]
    fn a_rest_restores_the_peak() {
        let mut clamp = DeviceClamp::new(DeviceRating::TOUCH);
        sustain(&mut clamp, Vec2::new(3.3, 0.0), 60.0);
        assert!(clamp.limit() < 1.0);
        clamp.exert(Vec2::ZERO, 100.0);
        assert!(clamp.limit() > 3.29, "{}", clamp.limit());
    }

    #[test]
    fn bad_inputs_leave_the_state_as_it_was() {
        let mut clamp = DeviceClamp::new(DeviceRating::TOUCH);
        clamp.exert(Vec2::new(1.0, 0.0), 1.0);
        let heat = clamp.heat();
        clamp.exert(Vec2::new(f64::NAN, 0.0), 0.001);
        clamp.exert(Vec2::new(1.0, 0.0), f64::NAN);
        clamp.exert(Vec2::new(1.0, 0.0), -1.0);
        assert_eq!(clamp.heat(), heat);
        assert_eq!(clamp.clamp(Vec2::new(f64::NAN, 0.0)), Vec2::ZERO);
    }

    #[test]
    fn invalid_ratings_are_told_apart() {
        assert!(DeviceRating::TOUCH.is_valid());
        let bad = |f: fn(&mut DeviceRating)| {
            let mut r = DeviceRating::TOUCH;
            f(&mut r);
            r.is_valid()
        };
        assert!(!bad(|r| r.continuous_force_n = 0.0));
        assert!(!bad(|r| r.continuous_force_n = 4.0));
        assert!(!bad(|r| r.peak_force_n = f64::INFINITY));
        assert!(!bad(|r| r.thermal_time_constant_s = 0.0));
        assert!(!bad(|r| r.peak_force_n = f64::NAN));
    }

    proptest! {
        /// Whatever is asked, the force out never exceeds the peak, and
        /// the limit stays between the two ratings.
        #[test]
        fn the_limit_stays_between_the_ratings(
            asks in proptest::collection::vec((-10.0f64..10.0, -10.0f64..10.0, 0.0f64..2.0), 1..200)
        ) {
            let mut clamp = DeviceClamp::new(DeviceRating::TOUCH);
            for (x, y, dt) in asks {
                let out = clamp.clamp(Vec2::new(x, y));
                prop_assert!(out.norm() <= TOUCH_PEAK_FORCE_N * (1.0 + 1e-12));
                let limit = clamp.limit();
                prop_assert!((TOUCH_CONTINUOUS_FORCE_N..=TOUCH_PEAK_FORCE_N).contains(&limit));
                clamp.exert(out, dt);
            }
        }

        /// The heat estimate matches the closed form of a constant force
        /// over any split of the same time.
        #[test]
        fn the_heat_is_the_closed_form_whatever_the_steps(
            force in 0.0f64..3.3, steps in proptest::collection::vec(0.0001f64..0.5, 1..50)
        ) {
            let mut clamp = DeviceClamp::new(DeviceRating::TOUCH);
            let total: f64 = steps.iter().sum();
            for dt in &steps {
                clamp.exert(Vec2::new(force, 0.0), *dt);
            }
            let exact = force * force * (1.0 - (-total / TOUCH_THERMAL_TIME_CONSTANT_S).exp());
            prop_assert!((clamp.heat() - exact).abs() <= 1e-9 * (1.0 + exact));
        }
    }
}
