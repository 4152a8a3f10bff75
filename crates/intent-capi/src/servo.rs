//! The servo step of the C ABI: the one servo loop
//! ([`intent_system::servo::ServoLoop`]) and the safety layer
//! ([`intent_system::safety::Safety`] on the caller's stamps: clamp to the
//! model's limit under the operator's cap, rate limit, and the hold then
//! ramp of a rejected sample), with the ABI's sample, force and status
//! types.
//!
//! Nothing here allocates after [`ServoSystem::new`].

use intent_core::recognizer::RecognizerModel;
use intent_core::Vec2;
use intent_system::safety::{Safety, SafetyConfig};
use intent_system::scene::Scene;
use intent_system::servo::{ServoError, ServoLoop, ServoSample, FIRST_STEP_NS};
use intent_system::system::System;

use crate::status::{INTENT_ERR_ARBITER_FAULT, INTENT_ERR_NON_FINITE, INTENT_ERR_TIME};
use crate::{
    IntentDecision, IntentForce, IntentSample, INTENT_ENABLE_HELD, INTENT_ENABLE_NONE,
    INTENT_HEADING_WINDOW_S, INTENT_MAX_CLASSES,
};

/// One system's servo loop and its safety layer.
pub(crate) struct ServoSystem {
    servo: ServoLoop,
    safety: Safety,
    /// The model's limits, before the operator's cap.
    limits: SafetyConfig,
    /// The operator's cap, N (`None`: the model's limit).
    max_force: Option<f64>,
    /// Time of the latest tick (accepted, or a rejected one counted a
    /// servo period on), ns on the caller's clock.
    tick_ns: Option<i64>,
    /// The latest accepted step's length, ns: the period a rejected tick
    /// is taken to last.
    period_ns: i64,
}

/// What one step produced.
pub(crate) struct StepOutput {
    /// The force for the device, N: the safety layer's (held, then
    /// ramping, after a rejected sample).
    pub force: IntentForce,
    /// `INTENT_OK`, `INTENT_ERR_ARBITER_FAULT` (the step ran; the force
    /// falls toward zero), or the rejection's status.
    pub status: i32,
}

impl ServoSystem {
    /// The loop of `system` (built by [`System::from_model`] in `scene`).
    pub(crate) fn new(system: System, scene: Option<&Scene>) -> Result<Self, intent_core::Error> {
        let limits = SafetyConfig::of(&system.arbiter);
        Ok(Self {
            servo: ServoLoop::with_heading_window(system, scene, INTENT_HEADING_WINDOW_S)?,
            safety: Safety::new(limits),
            limits,
            max_force: None,
            tick_ns: None,
            period_ns: FIRST_STEP_NS,
        })
    }

    /// Back to the state after construction, the operator's cap kept (no
    /// allocation).
    pub(crate) fn reset(&mut self) {
        self.servo.reset();
        self.safety = Safety::new(self.limits.capped(self.max_force));
        self.tick_ns = None;
        self.period_ns = FIRST_STEP_NS;
    }

    /// Sets the operator's force cap (N; `None`: the model's limit). The
    /// force in flight is not touched: the next step's clamp brings it
    /// under the cap.
    pub(crate) fn set_max_force(&mut self, max_force: Option<f64>) {
        self.max_force = max_force;
        self.safety.set_config(self.limits.capped(max_force));
    }

    /// One servo step (crate docs). A rejected sample leaves the loop as
    /// it was; its force is the safety layer's hold, then ramp.
    pub(crate) fn step(
        &mut self,
        views: &RecognizerModel<'_>,
        sample: &IntentSample,
    ) -> StepOutput {
        // The deadman first: a released stylus gets no force, whatever the
        // sample (a rejected one included).
        let enabled = matches!(sample.enable, INTENT_ENABLE_NONE | INTENT_ENABLE_HELD);
        if enabled != self.safety.enabled() {
            self.safety.set_enabled(enabled);
        }
        match self.accept(views, sample) {
            Ok(out) => out,
            Err(status) => {
                let now = self.tick_ns.map_or(0, |t| t.saturating_add(self.period_ns));
                self.tick_ns = Some(now);
                let f = self.safety.on_missed(now);
                StepOutput {
                    force: IntentForce {
                        force: [f.x, f.y, 0.0],
                        label: -1,
                        recognised: 0,
                    },
                    status,
                }
            }
        }
    }

    fn accept(
        &mut self,
        views: &RecognizerModel<'_>,
        sample: &IntentSample,
    ) -> Result<StepOutput, i32> {
        // z is ignored but must be finite (the ABI's contract).
        if !(sample.position[2].is_finite()
            && (sample.has_velocity == 0 || sample.velocity[2].is_finite()))
        {
            return Err(INTENT_ERR_NON_FINITE);
        }
        let [px, py, _] = sample.position;
        let [vx, vy, _] = sample.velocity;
        let input = ServoSample {
            time_ns: sample.time_ns,
            position: Vec2::new(px, py),
            velocity: (sample.has_velocity != 0).then(|| Vec2::new(vx, vy)),
        };
        let step = self.servo.step(views, &input).map_err(|e| match e {
            ServoError::NonFinite => INTENT_ERR_NON_FINITE,
            ServoError::Time => INTENT_ERR_TIME,
        })?;
        let status = if step.fault {
            INTENT_ERR_ARBITER_FAULT
        } else {
            crate::status::INTENT_OK
        };
        // The stamp step of the loop (ns, exact below 2^53): the length a
        // rejected tick is taken to have.
        self.period_ns = (step.dt * 1e9).round() as i64;
        self.tick_ns = Some(sample.time_ns);
        let force = self.safety.on_good(step.force, step.dt, sample.time_ns);
        Ok(StepOutput {
            force: IntentForce {
                force: [force.x, force.y, 0.0],
                label: index_i32(Some(step.label)),
                recognised: i32::from(step.recognised),
            },
            status,
        })
    }

    /// The recogniser's state for [`crate::intent_decision`].
    pub(crate) fn decision(&self) -> IntentDecision {
        let mut posteriors = [0.0; INTENT_MAX_CLASSES];
        let mut log_likelihoods = [0.0; INTENT_MAX_CLASSES];
        for (slot, &p) in posteriors
            .iter_mut()
            .zip(self.servo.recognizer().posteriors())
        {
            *slot = p;
        }
        for (slot, &l) in log_likelihoods
            .iter_mut()
            .zip(self.servo.recognizer().log_likelihoods())
        {
            *slot = l;
        }
        IntentDecision {
            decision: index_i32(self.servo.recognizer().decision()),
            label: index_i32(Some(self.servo.label())),
            pending_goal: index_i32(self.servo.pending()),
            n_classes: index_i32(Some(self.servo.recognizer().posteriors().len())),
            samples: self.servo.recognizer().samples(),
            frames: self.servo.recognizer().frames(),
            posteriors,
            log_likelihoods,
        }
    }
}

/// An index as the ABI's int32 (−1 for none; indices here are small).
fn index_i32(index: Option<usize>) -> i32 {
    index.map_or(-1, |i| i32::try_from(i).unwrap_or(i32::MAX))
}
