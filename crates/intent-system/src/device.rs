//! The servo loop as a device front end steps it: [`ServoLoop`] and the
//! safety layer ([`Safety`]) on the caller's stamps, with the enable
//! (deadman) input and the operator's cap. The C ABI's `intent_servo_step`
//! and Python's `ServoLoop` are this type.
//!
//! Per call, in this order:
//! 1. the enable input: released, the force is zero at once (and ramps back
//!    in over the ramp time once held again);
//! 2. the servo loop's step ([`ServoLoop::step`]);
//! 3. accepted: the safety layer's force for the loop's (clamp under the
//!    cap, rate limit, the device's rating); rejected (NaN, a repeated or backward stamp): the
//!    loop is unchanged, and the force is the last one held for
//!    [`crate::safety::HOLD_TICKS`] rejected calls in a row, then ramping
//!    to zero, each rejected call counted as long as the last accepted step.
//!
//! Nothing here allocates after [`DeviceLoop::new`].

use intent_core::recognizer::RecognizerModel;
use intent_core::Vec2;

use crate::rating::DeviceRating;
use crate::safety::{Safety, SafetyConfig};
use crate::scene::Scene;
use crate::servo::{ServoError, ServoLoop, ServoSample, ServoStep, FIRST_STEP_NS};
use crate::system::System;

/// The enable (deadman) input of one call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Enable {
    /// No enable source: assistance acts throughout.
    None,
    /// The person holds the stylus.
    Held,
    /// The stylus is released: zero force.
    Released,
}

/// What one call gave the device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeviceStep {
    /// The force for the device, N: the safety layer's.
    pub force: Vec2,
    /// The loop's step, or why the sample was rejected.
    pub step: Result<ServoStep, ServoError>,
}

/// The servo loop and its safety layer (module docs).
#[derive(Clone)]
pub struct DeviceLoop {
    servo: ServoLoop,
    safety: Safety,
    /// The model's limits, before the operator's cap.
    limits: SafetyConfig,
    /// The operator's cap, N (`None`: the model's limit).
    max_force: Option<f64>,
    /// Time of the latest call (accepted, or a rejected one counted a
    /// period on), ns on the caller's clock.
    tick_ns: Option<i64>,
    /// The latest accepted step's length, ns.
    period_ns: i64,
}

impl DeviceLoop {
    /// The loop of `system` (built by [`System::from_model`] in `scene`),
    /// the heading reference over `heading_window_s` without a scene.
    ///
    /// # Errors
    /// As [`ServoLoop::with_heading_window`].
    pub fn new(
        system: System,
        scene: Option<&Scene>,
        heading_window_s: f64,
    ) -> Result<Self, intent_core::Error> {
        let limits = SafetyConfig::of(&system.arbiter);
        Ok(Self {
            servo: ServoLoop::with_heading_window(system, scene, heading_window_s)?,
            safety: Safety::new(limits),
            limits,
            max_force: None,
            tick_ns: None,
            period_ns: FIRST_STEP_NS,
        })
    }

    /// Back to the state after construction, the operator's cap, the
    /// device rating and the device's heat kept (no allocation).
    pub fn reset(&mut self) {
        self.servo.reset();
        self.safety = self.safety.renewed(self.limits.capped(self.max_force));
        self.tick_ns = None;
        self.period_ns = FIRST_STEP_NS;
    }

    /// Sets the operator's force cap, N (`None`: the model's limit); it can
    /// only lower the model's limit, and binds from the next call.
    pub fn set_max_force(&mut self, max_force: Option<f64>) {
        self.max_force = max_force;
        self.safety.set_config(self.limits.capped(max_force));
    }

    /// Sets the device's force rating (`None`: no device clamp; the Touch's
    /// by default, [`SafetyConfig::of`]); the heat exerted so far is kept.
    pub fn set_device(&mut self, rating: Option<DeviceRating>) {
        self.limits = self.limits.rated(rating);
        self.safety.set_config(self.limits.capped(self.max_force));
    }

    /// One call (module docs).
    pub fn step(
        &mut self,
        views: &RecognizerModel<'_>,
        sample: &ServoSample,
        enable: Enable,
    ) -> DeviceStep {
        let enabled = enable != Enable::Released;
        if enabled != self.safety.enabled() {
            self.safety.set_enabled(enabled);
        }
        let step = self.servo.step(views, sample);
        let force = match &step {
            Ok(s) => {
                // The stamp step (ns, exact below 2^53): the length a
                // rejected call is taken to have.
                self.period_ns = (s.dt * 1e9).round() as i64;
                self.tick_ns = Some(sample.time_ns);
                self.safety.on_good(s.force, s.dt, sample.time_ns)
            }
            Err(_) => self.missed(),
        };
        DeviceStep { force, step }
    }

    /// A call whose sample was refused before the loop saw it (the C ABI's
    /// own checks): the hold, then the ramp.
    pub fn missed(&mut self) -> Vec2 {
        let now = self.tick_ns.map_or(0, |t| t.saturating_add(self.period_ns));
        self.tick_ns = Some(now);
        self.safety.on_missed(now)
    }

    /// Sets the enable input without a step (a released stylus: zero force
    /// at once).
    pub fn set_enable(&mut self, enable: Enable) {
        let enabled = enable != Enable::Released;
        if enabled != self.safety.enabled() {
            self.safety.set_enabled(enabled);
        }
    }

    /// The servo loop (decision, posteriors, pending goal).
    pub fn servo(&self) -> &ServoLoop {
        &self.servo
    }

    /// The safety layer (the force last handed to the device).
    pub fn safety(&self) -> &Safety {
        &self.safety
    }
}
