//! Shared by the test binaries: a handle over the ABI for Rust callers, and
//! assisted trials of the simulator with their per-step records.
// Calling the C ABI from Rust is unsafe by nature; the SAFETY comments say
// why each call meets its contract.
#![allow(dead_code, unsafe_code)]

use std::ffi::{c_char, CStr, CString};

use intent_capi::{
    intent_decision, intent_paper_scene_json, intent_reset, intent_servo_step, intent_system_free,
    intent_system_init, IntentDecision, IntentForce, IntentSample, IntentSystem,
    INTENT_SYSTEM_SIZE,
};
use intent_sim::assisted::IntentAssistance;
use intent_sim::builtin::{builtin_model, BUILTIN_MODEL_JSON};
use intent_sim::operator::Subject;
use intent_sim::scene::Scene;
use intent_sim::system::System;
use intent_sim::trial::{run_trial, StepRecord, TrialConfig, TrialResult};

/// Nanoseconds per simulator step (its `device.dt` of 1 ms).
pub const STEP_NS: i64 = 1_000_000;

/// A system in heap storage, freed on drop.
pub struct Handle {
    storage: Box<IntentSystem>,
}

impl Handle {
    /// A system of `model` (JSON text) in `scene` (JSON text or none).
    pub fn new(model: &str, scene: Option<&str>) -> Result<Self, i32> {
        let mut storage = Box::new(IntentSystem::zeroed());
        let model = CString::new(model).expect("no NUL in the model text");
        let scene = scene.map(|s| CString::new(s).expect("no NUL in the scene text"));
        // SAFETY: the storage is a whole, aligned IntentSystem; the texts
        // are NUL-terminated and outlive the call.
        let status = unsafe {
            intent_system_init(
                &mut *storage,
                INTENT_SYSTEM_SIZE,
                model.as_ptr(),
                scene.as_ref().map_or(std::ptr::null(), |s| s.as_ptr()),
            )
        };
        if status == 0 {
            Ok(Self { storage })
        } else {
            Err(status)
        }
    }

    /// The built-in model in the paper's scene, on an ideal device as the
    /// simulator's (no device rating, so the forces are the arbiter's; the
    /// rating has its own test).
    pub fn builtin_in_paper_scene() -> Self {
        let mut handle = Self::touch_in_paper_scene();
        assert_eq!(handle.set_device_rating(f64::INFINITY, f64::INFINITY), 0);
        handle
    }

    /// The built-in model in the paper's scene with the default device
    /// rating (the Touch's).
    pub fn touch_in_paper_scene() -> Self {
        Self::new(BUILTIN_MODEL_JSON, Some(&paper_scene_json())).expect("the built-in system loads")
    }

    /// Sets the device's rating (N): the status.
    pub fn set_device_rating(&mut self, peak: f64, continuous: f64) -> i32 {
        // SAFETY: a live handle.
        unsafe { intent_capi::intent_set_device_rating(self.raw(), peak, continuous) }
    }

    /// The raw handle.
    pub fn raw(&mut self) -> *mut IntentSystem {
        &mut *self.storage
    }

    /// One step: the status and the force written.
    pub fn step(&mut self, sample: &IntentSample) -> (i32, IntentForce) {
        let mut out = IntentForce::default();
        // SAFETY: a live handle; both pointers are to whole structs.
        let status = unsafe { intent_servo_step(self.raw(), sample, &mut out) };
        (status, out)
    }

    /// The recogniser's state.
    pub fn decision(&self) -> IntentDecision {
        let mut out = IntentDecision::default();
        // SAFETY: a live handle and a whole struct.
        let status = unsafe { intent_decision(&*self.storage, &mut out) };
        assert_eq!(status, 0);
        out
    }

    /// The goal inference's state.
    pub fn goals(&self) -> intent_capi::IntentGoals {
        let mut out = intent_capi::IntentGoals::default();
        // SAFETY: a live handle and a whole struct.
        let status = unsafe { intent_capi::intent_goals(&*self.storage, &mut out) };
        assert_eq!(status, 0);
        out
    }

    /// Sets the operator's force cap (N): the status.
    pub fn set_max_force(&mut self, newtons: f64) -> i32 {
        // SAFETY: a live handle.
        unsafe { intent_capi::intent_set_max_force(self.raw(), newtons) }
    }

    /// Starts over.
    pub fn reset(&mut self) {
        // SAFETY: a live handle.
        assert_eq!(unsafe { intent_reset(self.raw()) }, 0);
    }
}

impl Drop for Handle {
    fn drop(&mut self) {
        // SAFETY: a live handle, freed once.
        unsafe { intent_system_free(self.raw()) };
    }
}

/// The library's paper scene text (mm).
pub fn paper_scene_json() -> String {
    let p: *const c_char = intent_paper_scene_json();
    assert!(!p.is_null());
    // SAFETY: a static NUL-terminated string (non-NULL: checked).
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .expect("UTF-8")
        .to_owned()
}

/// An assisted trial of the built-in system in the scene of `scene_json`
/// (parsed as the library parses it), subject `subject` (0-based) and
/// operator seed `seed`, with every servo step recorded.
pub fn assisted_trial(scene_json: &str, subject: usize, seed: u64) -> TrialResult {
    let scene = Scene::from_json_str(scene_json).expect("valid scene");
    let model = builtin_model().expect("built-in model");
    let system = System::from_model(&model, Some(&scene)).expect("system");
    // The simulator's servo loop (1 ms steps, a recognition sample every
    // 10); the rest of the settings only change the trial's metrics.
    let config = TrialConfig {
        record_steps: true,
        ..TrialConfig::default()
    };
    let subjects = Subject::paper_subjects();
    model
        .with_views(|views| {
            let mut assistance = IntentAssistance::new(views, system, &scene).expect("assistance");
            run_trial(&scene, &subjects[subject], &mut assistance, &config, seed)
        })
        .expect("views")
        .expect("trial")
}

/// The servo sample of step `k` of a trial, with the device's velocity
/// when `with_velocity`.
pub fn sample_of(k: usize, step: &StepRecord, with_velocity: bool) -> IntentSample {
    IntentSample {
        time_ns: k as i64 * STEP_NS,
        position: [step.position.x, step.position.y, 0.0],
        velocity: [step.velocity.x, step.velocity.y, 0.0],
        has_velocity: i32::from(with_velocity),
        enable: intent_capi::INTENT_ENABLE_NONE,
    }
}
