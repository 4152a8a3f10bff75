//! What stands between the arbiter and the device: the norm clamp, the
//! rate limit, the hold of a missed sample and the watchdog. Time is passed
//! in (ns on a monotonic clock: the caller's servo clock, or the receive
//! time of a live session), never read here.
//!
//! - **Clamp**: the force norm never exceeds [`SafetyConfig::force_limit`]
//!   (direction kept): the model's limit, lowered by the operator's cap
//!   ([`SafetyConfig::capped`]), even if the arbiter's own clamp were
//!   bypassed.
//! - **Rate limit**: on every good sample, ‖F_k − F_(k−1)‖ ≤ r · dt with dt
//!   the smaller of the stamp step and the clock step since the previous
//!   good sample (at least
//!   [`MIN_RATE_DT_S`]): a driver clock that jumps cannot jump the force.
//!   r is the model's `rate_limit`, or, when the model sets none,
//!   `force_limit / FULL_SCALE_S` (full scale in 10 ms: above what the
//!   arbiter's blended laws ask for at hand speeds, so it only acts on
//!   steps).
//! - **Hold**: a missed sample (rejected, repeated or stale) keeps the last
//!   force for [`SafetyConfig::hold_ticks`] servo ticks: a driver whose
//!   timer repeats a pose now and then (omni_common publishes from a timer
//!   not tied to its servo loop) sees no dip, and never a one-tick drop.
//! - **Watchdog**: after the hold, or when no sample has arrived for
//!   [`SafetyConfig::timeout_s`], the force norm falls linearly to zero at
//!   `force_limit / ramp_s` per second: zero at most `timeout_s + ramp_s`
//!   (45 ms by default) after the last good sample. When good samples
//!   return, the force ramps back in from where it is, over `ramp_s`.
//! - **Device rating** (applied last, on every force handed out): the
//!   device's peak force, falling toward its continuous rating as the
//!   squared force it has exerted builds up ([`crate::rating`]; the Touch's
//!   3.3 N and 0.88 N by default, [`SafetyConfig::device`]).
//! - **Enable** (deadman): while the person does not hold the stylus
//!   ([`Safety::set_enabled`] with `false`: an enable source says released)
//!   the force is zero at once, whatever the arbiter asks: a released
//!   stylus is never dragged toward a goal. Held again, the force ramps
//!   back in from zero over `ramp_s`. Without an enable source nothing
//!   says released, and assistance acts throughout.

use intent_core::assist::{saturate, ArbiterConfig};
use intent_core::{Vec2, Vector};

use crate::rating::{DeviceClamp, DeviceRating, DEFAULT_DEVICE};

/// Time in which the default rate limit allows a full-scale change, s.
pub const FULL_SCALE_S: f64 = 0.01;

/// Shortest step the rate limit assumes, s: two samples with nearly equal
/// stamps must not freeze the force.
pub const MIN_RATE_DT_S: f64 = 1e-4;

/// Servo ticks a missed sample holds the last force by default.
pub const HOLD_TICKS: u32 = 3;

/// Settings of the watchdog and the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Time without a sample after which the force ramps down, s.
    pub timeout_s: f64,
    /// Time of a full-scale ramp down (or back in), s.
    pub ramp_s: f64,
    /// Force norm limit, N.
    pub force_limit: f64,
    /// Rate limit, N/s.
    pub rate_limit: f64,
    /// Missed samples in a row that hold the last force before it ramps.
    pub hold_ticks: u32,
    /// The device's force rating (`None`: no device clamp, the force
    /// limit alone).
    pub device: Option<DeviceRating>,
}

impl SafetyConfig {
    /// Default timings (20 ms timeout, 25 ms ramp, a 3-tick hold), the
    /// limits of `arbiter` and the default device rating ([`DEFAULT_DEVICE`]:
    /// the Touch's).
    pub fn of(arbiter: &ArbiterConfig) -> Self {
        Self {
            timeout_s: 0.02,
            ramp_s: 0.025,
            force_limit: arbiter.force_limit,
            rate_limit: arbiter
                .rate_limit
                .unwrap_or(arbiter.force_limit / FULL_SCALE_S),
            hold_ticks: HOLD_TICKS,
            device: DEFAULT_DEVICE,
        }
    }

    /// These settings for a device of `rating` (`None`: no device clamp).
    pub fn rated(self, rating: Option<DeviceRating>) -> Self {
        Self {
            device: rating,
            ..self
        }
    }

    /// These settings under the operator's cap `max_force` (N): the force
    /// limit becomes the smaller of the two; a cap can only lower it (a NaN
    /// or negative cap gives zero force).
    pub fn capped(self, max_force: Option<f64>) -> Self {
        let Some(cap) = max_force else {
            return self;
        };
        let cap = if cap >= 0.0 { cap } else { 0.0 };
        Self {
            force_limit: self.force_limit.min(cap),
            ..self
        }
    }

    /// Longest time from the last good sample to a zero force, s.
    pub fn zero_within_s(&self) -> f64 {
        self.timeout_s + self.ramp_s
    }
}

/// The watchdog's and limits' state.
#[derive(Debug, Clone)]
pub struct Safety {
    config: SafetyConfig,
    /// The force last handed to the device, N.
    published: Vec2,
    /// Scale of the arbiter's force while ramping back in (1: full).
    scale: f64,
    /// Clock time of the last good sample, ns (`None` before the first).
    last_good_ns: Option<i64>,
    /// Clock time of the last tick (good, missed or idle), ns.
    last_tick_ns: i64,
    /// Missed samples since the last good one.
    missed: u32,
    /// The person holds the stylus (or nothing says otherwise).
    enabled: bool,
    /// The device clamp and the clock time its heat estimate is at, ns.
    device: Option<(DeviceClamp, Option<i64>)>,
}

impl Safety {
    /// A watchdog that has seen no sample (force zero, full scale for the first).
    pub fn new(config: SafetyConfig) -> Self {
        Self {
            config,
            published: Vec2::ZERO,
            scale: 1.0,
            last_good_ns: None,
            last_tick_ns: 0,
            missed: 0,
            enabled: true,
            device: config.device.map(|r| (DeviceClamp::new(r), None)),
        }
    }

    /// A watchdog that has seen no sample, as [`Safety::new`], on the same
    /// device: the heat it has exerted is kept (a reset between trials does
    /// not cool the motors), its clock starts again.
    pub fn renewed(&self, config: SafetyConfig) -> Self {
        let mut fresh = Self::new(config);
        if let (Some((clamp, _)), Some((old, _))) = (fresh.device.as_mut(), self.device.as_ref()) {
            *clamp = old.rerated(*clamp.rating());
        }
        fresh
    }

    /// The settings.
    pub fn config(&self) -> &SafetyConfig {
        &self.config
    }

    /// New settings (an operator's cap set while running); the force in
    /// flight is brought under the new limit by the next good sample's
    /// clamp and rate limit.
    /// A new device rating keeps the heat the device has.
    pub fn set_config(&mut self, config: SafetyConfig) {
        self.device = match (config.device, self.device.take()) {
            (None, _) => None,
            (Some(r), Some((clamp, at))) => Some((clamp.rerated(r), at)),
            (Some(r), None) => Some((DeviceClamp::new(r), None)),
        };
        self.config = config;
    }

    /// The device clamp's force norm limit now, N (`None`: no clamp).
    pub fn device_limit(&self) -> Option<f64> {
        self.device.as_ref().map(|(clamp, _)| clamp.limit())
    }

    /// The device has exerted the published force until `now_ns`.
    fn warm(&mut self, now_ns: i64) {
        let published = self.published;
        if let Some((clamp, at)) = self.device.as_mut() {
            if let Some(t) = *at {
                clamp.exert(published, now_ns.saturating_sub(t) as f64 * 1e-9);
            }
            // A clock that starts again (stamps from zero after a reset)
            // counts no time, heating or cooling, and is followed from here.
            *at = Some(now_ns);
        }
    }

    /// `force` under the device clamp's limit now.
    fn rate_for_device(&self, force: Vec2) -> Vec2 {
        match &self.device {
            Some((clamp, _)) => clamp.clamp(force),
            None => force,
        }
    }

    /// The force last handed to the device, N.
    pub fn published(&self) -> Vec2 {
        self.published
    }

    /// Missed samples since the last good one.
    pub fn missed(&self) -> u32 {
        self.missed
    }

    /// The enable input: `false` (released) zeroes the force at once and
    /// keeps it zero; `true` (held) lets it ramp back in from zero.
    pub fn set_enabled(&mut self, enabled: bool) {
        if !enabled {
            self.published = Vec2::ZERO;
            self.scale = 0.0;
        }
        self.enabled = enabled;
    }

    /// Whether assistance may act (the enable input's last state).
    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// The force for a good sample whose arbiter force is `force` (N),
    /// `stamp_dt_s` after the previous one by the stamps, at clock time
    /// `now_ns`.
    pub fn on_good(&mut self, force: Vec2, stamp_dt_s: f64, now_ns: i64) -> Vec2 {
        self.warm(now_ns);
        let clock_dt_s = match self.last_good_ns {
            Some(t) => now_ns.saturating_sub(t).max(0) as f64 * 1e-9,
            None => stamp_dt_s,
        };
        let dt = stamp_dt_s.min(clock_dt_s).max(MIN_RATE_DT_S);
        if !self.enabled {
            self.missed = 0;
            self.last_good_ns = Some(now_ns);
            self.last_tick_ns = now_ns;
            return self.published;
        }
        let wanted = if force.is_finite() {
            saturate(force, self.config.force_limit).0
        } else {
            Vec2::ZERO
        };
        if self.ramping(now_ns) {
            // Back in from the force the device has now: the scale that
            // gives the published norm, with no ramp time for the gap
            // before this sample (a pause longer than the ramp would
            // otherwise bring the full force back at once).
            let norm = wanted.norm();
            self.scale = if norm > 0.0 {
                (self.published.norm() / norm).min(1.0)
            } else {
                0.0
            };
        } else {
            self.scale = (self.scale + dt / self.config.ramp_s).min(1.0);
        }
        self.missed = 0;
        self.last_good_ns = Some(now_ns);
        self.last_tick_ns = now_ns;
        let wanted = wanted * self.scale;
        let step = wanted - self.published;
        let max_step = self.config.rate_limit * dt;
        // Within the limit the arbiter's force goes out as it is, bit for
        // bit, so a session replays to the forces it published.
        self.published = match saturate(step, max_step) {
            (_, false) => wanted,
            // A limit lowered above the force in flight (the operator's
            // cap) binds at once: the rate limit never holds a force over it.
            (limited, true) => saturate(self.published + limited, self.config.force_limit).0,
        };
        self.published = self.rate_for_device(self.published);
        self.published
    }

    /// A missed sample (rejected, repeated or stale) at clock time
    /// `now_ns`: the force to hand the device (held, then ramping).
    pub fn on_missed(&mut self, now_ns: i64) -> Vec2 {
        self.missed = self.missed.saturating_add(1);
        self.tick(now_ns)
    }

    /// A watchdog tick at clock time `now_ns` without a sample: the
    /// ramped-down force when the watchdog is active and the force is not
    /// yet zero (to be published), else `None`.
    pub fn on_idle(&mut self, now_ns: i64) -> Option<Vec2> {
        self.warm(now_ns);
        if !self.ramping(now_ns) || self.published == Vec2::ZERO {
            self.last_tick_ns = self.last_tick_ns.max(now_ns);
            return None;
        }
        Some(self.tick(now_ns))
    }

    /// The final zero force (exit, bad message): the device is released
    /// at once rather than ramped, the safe direction.
    pub fn zero(&mut self) -> Vec2 {
        self.published = Vec2::ZERO;
        self.published
    }

    /// Whether the watchdog is lowering the force at `now_ns`: more missed
    /// samples than the hold, or no good sample for the timeout.
    fn ramping(&self, now_ns: i64) -> bool {
        self.missed > self.config.hold_ticks
            || self
                .last_good_ns
                .is_some_and(|t| now_ns.saturating_sub(t) as f64 * 1e-9 > self.config.timeout_s)
    }

    /// Lowers the published force by the ramp over the time since the last
    /// tick, when the watchdog is active; holds it otherwise.
    fn tick(&mut self, now_ns: i64) -> Vec2 {
        self.warm(now_ns);
        let dt = now_ns.saturating_sub(self.last_tick_ns).max(0) as f64 * 1e-9;
        self.last_tick_ns = self.last_tick_ns.max(now_ns);
        // A limit lowered since the last good sample binds the hold too
        // (and a released stylus has none).
        self.published = self.rate_for_device(saturate(self.published, self.config.force_limit).0);
        if !self.enabled {
            self.published = Vec2::ZERO;
        }
        if !self.ramping(now_ns) {
            return self.published;
        }
        let norm = self.published.norm();
        let fall = self.config.force_limit * dt / self.config.ramp_s;
        self.published = if norm > fall && norm.is_finite() {
            self.published * ((norm - fall) / norm)
        } else {
            Vec2::ZERO
        };
        self.published
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    fn safety() -> Safety {
        Safety::new(SafetyConfig::of(&ArbiterConfig::default()))
    }

    /// Good samples at 1 kHz from t = 1 ms up to `until_ms` with force `f`.
    fn run_good(s: &mut Safety, from_ms: i64, until_ms: i64, f: Vec2) -> Vec2 {
        let mut out = Vec2::ZERO;
        for k in from_ms..=until_ms {
            out = s.on_good(f, 0.001, k * MS);
        }
        out
    }

    #[test]
    fn a_repeated_sample_holds_the_force_and_the_next_good_one_carries_on() {
        let mut s = safety();
        let f = Vec2::new(1.0, 0.0);
        assert_eq!(run_good(&mut s, 1, 50, f), f);
        // One repeated pose, then good ones: no dip at all (no saw-tooth).
        assert_eq!(s.on_missed(51 * MS), f);
        assert_eq!(s.on_good(f, 0.002, 52 * MS), f);
        assert_eq!(s.on_good(f, 0.001, 53 * MS), f);
    }

    #[test]
    fn missed_samples_hold_then_ramp_to_zero_within_the_ramp_time() {
        let mut s = safety();
        let f = Vec2::new(2.0, 0.0);
        run_good(&mut s, 1, 50, f);
        let config = *s.config();
        let mut forces = Vec::new();
        for k in 1..=40 {
            forces.push(s.on_missed((50 + k) * MS).x);
        }
        let hold = config.hold_ticks as usize;
        assert!(forces[..hold].iter().all(|&x| x == 2.0), "{forces:?}");
        // Then it falls, never by more than one tick of the ramp.
        let fall = config.force_limit * 0.001 / config.ramp_s;
        let mut last = 2.0;
        for &x in &forces[hold..] {
            assert!(x < last || x == 0.0, "{forces:?}");
            assert!(last - x <= fall + 1e-12, "{forces:?}");
            last = x;
        }
        let zero_after = 2.0 / fall;
        assert_eq!(forces[hold + zero_after.ceil() as usize], 0.0, "{forces:?}");
    }

    #[test]
    fn good_samples_after_a_ramp_bring_the_force_back_without_a_drop() {
        let mut s = safety();
        let f = Vec2::new(2.0, 0.0);
        run_good(&mut s, 1, 50, f);
        for k in 1..=10 {
            s.on_missed((50 + k) * MS);
        }
        let low = s.published().x;
        assert!(low > 0.0 && low < 2.0, "{low}");
        let mut last = low;
        for k in 61..=120 {
            let x = s.on_good(f, 0.001, k * MS).x;
            assert!(x >= last, "t {k} ms: {x} < {last}");
            last = x;
        }
        assert_eq!(last, 2.0);
    }

    /// Regression: a pause in the samples longer than the ramp (41 ms of
    /// stamps and clock) brought the full force back on the first sample
    /// after it, because its stamp step counted as ramp time.
    #[test]
    fn after_a_pause_longer_than_the_ramp_the_force_ramps_back_in_from_zero() {
        let mut s = safety();
        let f = Vec2::new(1.0, 0.5);
        run_good(&mut s, 1, 100, f);
        for k in 101..=140 {
            s.on_idle(k * MS);
        }
        assert_eq!(s.published(), Vec2::ZERO, "not ramped down in the pause");
        assert_eq!(
            s.on_good(f, 0.041, 141 * MS),
            Vec2::ZERO,
            "the force came back at once"
        );
        let ramp = s.config().ramp_s;
        for k in 1..=30 {
            let out = s.on_good(f, 0.001, (141 + k) * MS);
            let expected = (k as f64 * 0.001 / ramp).min(1.0);
            assert!(
                (out.norm() - expected * f.norm()).abs() <= 1e-12,
                "sample {k} after the pause: {out:?}"
            );
        }
        assert_eq!(s.published(), f);
    }

    #[test]
    fn no_sample_for_the_timeout_ramps_the_force_to_zero() {
        let mut s = safety();
        let f = Vec2::new(3.0, 0.0);
        run_good(&mut s, 1, 50, f);
        let config = *s.config();
        // Within the timeout nothing changes.
        assert_eq!(s.on_idle(50 * MS + 19 * MS), None);
        let mut t = 50 * MS + 19 * MS;
        let mut last = None;
        while t < 50 * MS + ((config.zero_within_s() + 0.002) * 1e9) as i64 {
            t += MS;
            if let Some(v) = s.on_idle(t) {
                last = Some(v);
            }
        }
        assert_eq!(last, Some(Vec2::ZERO));
        assert_eq!(s.published(), Vec2::ZERO);
    }

    #[test]
    fn the_rate_limit_takes_the_smaller_of_the_stamp_and_clock_steps() {
        let mut s = safety();
        let config = *s.config();
        run_good(&mut s, 1, 5, Vec2::ZERO);
        // The stamps say a second passed; the clock says 1 ms: the force
        // may rise by one millisecond's worth only.
        let out = s.on_good(Vec2::new(3.0, 0.0), 1.0, 6 * MS);
        assert!((out.x - config.rate_limit * 0.001).abs() < 1e-12, "{out:?}");
        // And the other way round: a clock jump does not free the stamps.
        let mut s = safety();
        run_good(&mut s, 1, 5, Vec2::ZERO);
        let out = s.on_good(Vec2::new(3.0, 0.0), 0.001, 5_000 * MS);
        assert!(out.x <= config.rate_limit * 0.001 + 1e-12, "{out:?}");
    }

    #[test]
    fn a_released_stylus_gets_no_force_and_held_again_the_force_ramps_in() {
        let mut s = safety();
        let f = Vec2::new(2.0, 0.0);
        run_good(&mut s, 1, 50, f);
        s.set_enabled(false);
        assert_eq!(s.published(), Vec2::ZERO);
        for k in 51..=100 {
            assert_eq!(s.on_good(f, 0.001, k * MS), Vec2::ZERO, "dragged at {k} ms");
        }
        assert_eq!(s.on_missed(101 * MS), Vec2::ZERO);
        s.set_enabled(true);
        let ramp = s.config().ramp_s;
        let mut last = 0.0;
        for k in 1..=40 {
            let out = s.on_good(f, 0.001, (101 + k) * MS).norm();
            let expected = (k as f64 * 0.001 / ramp).min(1.0) * f.norm();
            assert!((out - expected).abs() < 1e-12, "{k}: {out} vs {expected}");
            assert!(out >= last);
            last = out;
        }
    }

    #[test]
    fn the_operators_cap_only_lowers_the_limit() {
        let config = SafetyConfig::of(&ArbiterConfig::default());
        assert_eq!(config.capped(Some(1.0)).force_limit, 1.0);
        assert_eq!(config.capped(Some(100.0)).force_limit, config.force_limit);
        assert_eq!(config.capped(Some(f64::NAN)).force_limit, 0.0);
        assert_eq!(config.capped(Some(-1.0)).force_limit, 0.0);
        assert_eq!(config.capped(None), config);
        // A cap set while a larger force is in flight binds at once.
        let mut s = Safety::new(config);
        run_good(&mut s, 1, 50, Vec2::new(3.0, 0.0));
        s.set_config(config.capped(Some(1.0)));
        let out = s.on_good(Vec2::new(3.0, 0.0), 0.001, 51 * MS);
        assert!(out.norm() <= 1.0, "{out:?}");
        let mut s = Safety::new(config.capped(Some(1.0)));
        let out = run_good(&mut s, 1, 50, Vec2::new(3.0, 0.0));
        // At the cap (the clamp shrinks by a few ulps to stay inside).
        assert!(
            out.x <= 1.0 && out.x > 1.0 - 1e-12 && out.y == 0.0,
            "{out:?}"
        );
    }

    #[test]
    fn sustained_force_falls_to_the_devices_continuous_rating() {
        let config = SafetyConfig::of(&ArbiterConfig::default());
        let rating = config.device.expect("the Touch by default");
        let f = Vec2::new(3.0, 0.0);
        let mut s = Safety::new(config);
        // 30 s of a 3 N request at 1 kHz: under the force limit (3.3 N),
        // over what the device sustains.
        let out = run_good(&mut s, 1, 30_000, f);
        assert!(out.norm() <= rating.continuous_force_n + 0.01, "{out:?}");
        assert!(s.device_limit().is_some_and(|l| l < 1.0));
        // The clamp never steps: from one tick to the next the force falls
        // by a few mN (the rate limit would allow 330 mN).
        let mut s = Safety::new(config);
        let mut last = run_good(&mut s, 1, 1, f).norm();
        for k in 2..=30_000 {
            let now = s.on_good(f, 0.001, k * MS).norm();
            assert!(last - now < 0.005, "{k} ms: {last} -> {now}");
            last = now;
        }
        // Without a rating, the force limit alone.
        let mut s = Safety::new(config.rated(None));
        assert_eq!(run_good(&mut s, 1, 30_000, f), f);
        assert_eq!(s.device_limit(), None);
    }

    #[test]
    fn the_held_force_is_under_the_device_limit_too() {
        let config = SafetyConfig::of(&ArbiterConfig::default());
        let mut s = Safety::new(config);
        run_good(&mut s, 1, 30_000, Vec2::new(3.0, 0.0));
        let held = s.on_missed(30_001 * MS);
        assert!(held.norm() <= s.device_limit().unwrap_or(0.0) + 1e-12);
        // A new rating keeps the heat: lowering the continuous rating
        // binds on the next tick.
        let lower = crate::rating::DeviceRating {
            continuous_force_n: 0.5,
            ..crate::rating::DeviceRating::TOUCH
        };
        s.set_config(config.rated(Some(lower)));
        let out = s.on_good(Vec2::new(3.0, 0.0), 0.001, 30_002 * MS);
        assert!(out.norm() <= 0.5 + 1e-9, "{out:?}");
    }

    #[test]
    fn a_renewed_watchdog_keeps_the_heat_and_follows_a_new_clock() {
        let config = SafetyConfig::of(&ArbiterConfig::default());
        let mut s = Safety::new(config);
        run_good(&mut s, 1, 30_000, Vec2::new(3.0, 0.0));
        let hot = s.device_limit().unwrap_or(f64::NAN);
        // Stamps from zero again after the reset.
        let mut r = s.renewed(config);
        assert_eq!(r.device_limit(), Some(hot));
        let out = run_good(&mut r, 1, 100, Vec2::new(3.0, 0.0));
        assert!(out.norm() < 1.0, "{out:?}");
        // The heat follows the new clock (a frozen clock would keep the
        // limit exactly), staying near the continuous rating.
        let now = r.device_limit().unwrap_or(f64::NAN);
        assert!(now != hot && now < 1.0, "{hot} -> {now}");
    }
}
