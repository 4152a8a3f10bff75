//! What stands between the arbiter and the device: the norm clamp, the
//! rate limit and the watchdog.
//!
//! - **Clamp**: the force norm never exceeds the model's
//!   [`ArbiterConfig::force_limit`] (direction kept), even if the arbiter's
//!   own clamp were bypassed.
//! - **Rate limit**: on every pose, ‖F_k − F_(k−1)‖ ≤ r · dt with dt the
//!   pose's stamp step (at least [`MIN_RATE_DT_S`]) and r the model's
//!   [`ArbiterConfig::rate_limit`], or, when the model sets none,
//!   `force_limit / FULL_SCALE_S` (full scale in 10 ms: above what the
//!   arbiter's blended laws ask for at hand speeds, so it only acts on
//!   steps).
//! - **Watchdog**: when no pose has arrived for [`SafetyConfig::timeout_s`]
//!   (wall clock), or a pose is stale (its stamp not newer than the last, or
//!   older than the loop's maximum age), the force norm falls linearly to
//!   zero at `force_limit / ramp_s` per second: zero at most
//!   `timeout_s + ramp_s` (45 ms by default, plus one poll period of 1 ms)
//!   after the last good pose. When good poses return, the force ramps back
//!   in from zero over `ramp_s` of stamps, starting at zero on the first
//!   of them whatever the gap before it.

use intent_core::assist::{ArbiterConfig, saturate};
use intent_core::{Vec2, Vector};

/// Time in which the default rate limit allows a full-scale change, s.
pub const FULL_SCALE_S: f64 = 0.01;

/// Shortest step the rate limit assumes, s: two poses with nearly equal
/// stamps must not freeze the force.
pub const MIN_RATE_DT_S: f64 = 1e-4;

/// Settings of the watchdog and the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Time without a pose after which the force ramps down, s.
    pub timeout_s: f64,
    /// Time of a full-scale ramp down (or back in), s.
    pub ramp_s: f64,
    /// Force norm limit, N.
    pub force_limit: f64,
    /// Rate limit, N/s.
    pub rate_limit: f64,
}

impl SafetyConfig {
    /// Default timings (20 ms timeout, 25 ms ramp) and the limits of `arbiter`.
    pub fn of(arbiter: &ArbiterConfig) -> Self {
        Self {
            timeout_s: 0.02,
            ramp_s: 0.025,
            force_limit: arbiter.force_limit,
            rate_limit: arbiter
                .rate_limit
                .unwrap_or(arbiter.force_limit / FULL_SCALE_S),
        }
    }

    /// Longest time from the last good pose to a zero force, s.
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
    /// Wall time of the last good pose, ns (`None` before the first).
    last_pose_ns: Option<i64>,
    /// Wall time of the last watchdog tick, ns.
    last_tick_ns: i64,
    /// A stale pose arrived since the last good one.
    stale: bool,
}

impl Safety {
    /// A watchdog that has seen no pose (force zero, full scale for the first).
    pub fn new(config: SafetyConfig) -> Self {
        Self {
            config,
            published: Vec2::ZERO,
            scale: 1.0,
            last_pose_ns: None,
            last_tick_ns: 0,
            stale: false,
        }
    }

    /// The settings.
    pub fn config(&self) -> &SafetyConfig {
        &self.config
    }

    /// The force last handed to the device, N.
    pub fn published(&self) -> Vec2 {
        self.published
    }

    /// The force for a good pose whose arbiter force is `force` (N), `dt_s`
    /// after the previous pose (stamps), at wall time `now_ns`.
    pub fn on_pose(&mut self, force: Vec2, dt_s: f64, now_ns: i64) -> Vec2 {
        let dt = dt_s.max(MIN_RATE_DT_S);
        // After the watchdog fired the ramp back in starts at zero on this
        // pose: the stamp gap before it is no ramp time (a gap longer than
        // the ramp would otherwise bring the full force back at once).
        self.scale = if self.stale || self.timed_out(now_ns) {
            0.0
        } else {
            (self.scale + dt / self.config.ramp_s).min(1.0)
        };
        self.stale = false;
        self.last_pose_ns = Some(now_ns);
        self.last_tick_ns = now_ns;
        let wanted = if force.is_finite() {
            saturate(force, self.config.force_limit).0 * self.scale
        } else {
            Vec2::ZERO
        };
        let step = wanted - self.published;
        let max_step = self.config.rate_limit * dt;
        // Within the limit the arbiter's force goes out as it is, bit for
        // bit, so a session replays to the forces it published.
        self.published = match saturate(step, max_step) {
            (_, false) => wanted,
            (limited, true) => self.published + limited,
        };
        self.published
    }

    /// Marks a stale pose: the force starts ramping down at once.
    pub fn on_stale(&mut self) {
        self.stale = true;
    }

    fn timed_out(&self, now_ns: i64) -> bool {
        self.last_pose_ns
            .is_some_and(|t| now_ns.saturating_sub(t) as f64 * 1e-9 > self.config.timeout_s)
    }

    /// A watchdog tick at wall time `now_ns` without a good pose: the
    /// ramped-down force when the watchdog is active and the force is not
    /// yet zero (to be published), else `None`.
    pub fn on_idle(&mut self, now_ns: i64) -> Option<Vec2> {
        let dt = now_ns.saturating_sub(self.last_tick_ns).max(0) as f64 * 1e-9;
        self.last_tick_ns = now_ns;
        if !(self.stale || self.timed_out(now_ns)) || self.published == Vec2::ZERO {
            return None;
        }
        let norm = self.published.norm();
        let fall = self.config.force_limit * dt / self.config.ramp_s;
        self.published = if norm > fall && norm.is_finite() {
            self.published * ((norm - fall) / norm)
        } else {
            Vec2::ZERO
        };
        Some(self.published)
    }

    /// The final zero force (exit, bad message): the device is released
    /// at once rather than ramped, the safe direction.
    pub fn zero(&mut self) -> Vec2 {
        self.published = Vec2::ZERO;
        self.published
    }
}
