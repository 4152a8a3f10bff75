//! The servo step of the C ABI: the device loop of `intent-system`
//! ([`intent_system::device::DeviceLoop`]: the one servo loop and the
//! safety layer on the caller's stamps) with the ABI's sample, force and
//! status types.
//!
//! Nothing here allocates after [`ServoSystem::new`].

use intent_core::recognizer::RecognizerModel;
use intent_core::Vec2;
use intent_system::device::{DeviceLoop, Enable};
use intent_system::rating::DeviceRating;
use intent_system::scene::Scene;
use intent_system::servo::{ServoError, ServoSample};
use intent_system::system::System;

use crate::status::{INTENT_ERR_ARBITER_FAULT, INTENT_ERR_NON_FINITE, INTENT_ERR_TIME, INTENT_OK};
use crate::{
    IntentDecision, IntentForce, IntentGoals, IntentSample, INTENT_ENABLE_HELD, INTENT_ENABLE_NONE,
    INTENT_HEADING_WINDOW_S, INTENT_MAX_CLASSES,
};

/// One system's device loop.
pub(crate) struct ServoSystem {
    device: DeviceLoop,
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

/// The sample's enable input (any value but none and held: released).
fn enable_of(sample: &IntentSample) -> Enable {
    match sample.enable {
        INTENT_ENABLE_NONE => Enable::None,
        INTENT_ENABLE_HELD => Enable::Held,
        _ => Enable::Released,
    }
}

impl ServoSystem {
    /// The loop of `system` (built by [`System::from_model`] in `scene`).
    pub(crate) fn new(system: System, scene: Option<&Scene>) -> Result<Self, intent_core::Error> {
        Ok(Self {
            device: DeviceLoop::new(system, scene, INTENT_HEADING_WINDOW_S)?,
        })
    }

    /// Back to the state after construction, the operator's cap kept (no
    /// allocation).
    pub(crate) fn reset(&mut self) {
        self.device.reset();
    }

    /// Sets the device's force rating (`None`: no device clamp).
    pub(crate) fn set_device(&mut self, rating: Option<DeviceRating>) {
        self.device.set_device(rating);
    }

    /// Sets the operator's force cap (N; `None`: the model's limit).
    pub(crate) fn set_max_force(&mut self, max_force: Option<f64>) {
        self.device.set_max_force(max_force);
    }

    /// One servo step (crate docs). A rejected sample leaves the loop as
    /// it was; its force is the safety layer's hold, then ramp.
    pub(crate) fn step(
        &mut self,
        views: &RecognizerModel<'_>,
        sample: &IntentSample,
    ) -> StepOutput {
        let enable = enable_of(sample);
        // z is ignored but must be finite (the ABI's contract).
        if !(sample.position[2].is_finite()
            && (sample.has_velocity == 0 || sample.velocity[2].is_finite()))
        {
            self.device.set_enable(enable);
            let f = self.device.missed();
            return rejected(f, INTENT_ERR_NON_FINITE);
        }
        let [px, py, _] = sample.position;
        let [vx, vy, _] = sample.velocity;
        let input = ServoSample {
            time_ns: sample.time_ns,
            position: Vec2::new(px, py),
            velocity: (sample.has_velocity != 0).then(|| Vec2::new(vx, vy)),
        };
        let out = self.device.step(views, &input, enable);
        match out.step {
            Ok(step) => StepOutput {
                force: IntentForce {
                    force: [out.force.x, out.force.y, 0.0],
                    label: index_i32(Some(step.label)),
                    recognised: i32::from(step.recognised),
                },
                status: if step.fault {
                    INTENT_ERR_ARBITER_FAULT
                } else {
                    INTENT_OK
                },
            },
            Err(ServoError::NonFinite) => rejected(out.force, INTENT_ERR_NON_FINITE),
            Err(ServoError::Time) => rejected(out.force, INTENT_ERR_TIME),
        }
    }

    /// The recogniser's state for [`crate::intent_decision`].
    pub(crate) fn decision(&self) -> IntentDecision {
        let mut posteriors = [0.0; INTENT_MAX_CLASSES];
        let mut log_likelihoods = [0.0; INTENT_MAX_CLASSES];
        for (slot, &p) in posteriors
            .iter_mut()
            .zip(self.device.servo().recognizer().posteriors())
        {
            *slot = p;
        }
        for (slot, &l) in log_likelihoods
            .iter_mut()
            .zip(self.device.servo().recognizer().log_likelihoods())
        {
            *slot = l;
        }
        IntentDecision {
            decision: index_i32(self.device.servo().recognizer().decision()),
            label: index_i32(Some(self.device.servo().label())),
            pending_goal: index_i32(self.device.servo().pending()),
            n_classes: index_i32(Some(self.device.servo().recognizer().posteriors().len())),
            samples: self.device.servo().recognizer().samples(),
            frames: self.device.servo().recognizer().frames(),
            posteriors,
            log_likelihoods,
        }
    }
}

impl ServoSystem {
    /// The goal inference's state after the latest step (`n_goals` 0 in a
    /// fixed-order scene).
    pub(crate) fn goals(&self) -> IntentGoals {
        let mut out = IntentGoals {
            most_probable: -1,
            ..IntentGoals::default()
        };
        if let Some((posterior, weights)) = self.device.servo().goals() {
            out.n_goals = index_i32(Some(posterior.len()));
            out.most_probable = index_i32(Some(intent_core::goal::most_probable(posterior).0));
            for (slot, &p) in out.posterior.iter_mut().zip(posterior) {
                *slot = p;
            }
            for (slot, &w) in out.weights.iter_mut().zip(weights) {
                *slot = w;
            }
        }
        out
    }
}

/// A rejected sample's output: the held (then ramping) force, no class.
fn rejected(force: Vec2, status: i32) -> StepOutput {
    StepOutput {
        force: IntentForce {
            force: [force.x, force.y, 0.0],
            label: -1,
            recognised: 0,
        },
        status,
    }
}

/// An index as the ABI's int32 (−1 for none; indices here are small).
fn index_i32(index: Option<usize>) -> i32 {
    index.map_or(-1, |i| i32::try_from(i).unwrap_or(i32::MAX))
}
