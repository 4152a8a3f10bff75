//! A model given as its arrays (`intent_system_init_arrays`): the arrays
//! of the built-in model file give the JSON path's forces and decisions bit
//! for bit; bad arrays get their status code and message and leave no live
//! system (row capi-13 of docs/errors.md; `tests/c/bad_input.c` covers it
//! from C).
// Calling the C ABI from Rust is unsafe by nature; each call's SAFETY
// comment says why it meets the contract.
#![allow(unsafe_code)]

use std::ffi::{c_char, CStr, CString};
use std::ptr;

use super::common::{assisted_trial, paper_scene_json, sample_of, Handle};
use intent_capi::status::{
    INTENT_ERR_MODEL_INVALID, INTENT_ERR_NOT_INITIALISED, INTENT_ERR_NULL, INTENT_OK,
};
use intent_capi::{
    intent_servo_step, intent_system_check_arrays, intent_system_free, intent_system_init_arrays,
    IntentAssistSettings, IntentCodebookArrays, IntentContextSettings, IntentForce,
    IntentHmmArrays, IntentModelArrays, IntentRecognizerSettings, IntentSystem,
    INTENT_FEATURES_LOG_POWER, INTENT_FEATURES_POWER, INTENT_SYSTEM_SIZE, INTENT_TOPOLOGY_ERGODIC,
    INTENT_UNKNOWN_BEST_LOG_LIKELIHOOD_PER_FRAME, INTENT_UNKNOWN_GOAL_PROGRESS,
    INTENT_UNKNOWN_NONE, INTENT_UNKNOWN_POSTERIOR_CERTAINTY, INTENT_UNKNOWN_POSTERIOR_MARGIN,
    INTENT_WINDOW_PERIODIC, INTENT_WINDOW_SYMMETRIC,
};
use intent_core::hmm::Topology;
use intent_core::psd::WindowKind;
use intent_core::recognizer::{Features, UnknownStatistic};
use intent_sim::builtin::{builtin_model, BUILTIN_MODEL_JSON};
use intent_sim::model::IntentModel;

/// The arrays of `model`, pointing into it and into `hmms` / `offsets`
/// (which the caller keeps alive while the arrays are used).
fn arrays_of(
    model: &IntentModel,
    hmms: &mut Vec<IntentHmmArrays>,
    offsets: &mut Vec<f64>,
) -> IntentModelArrays {
    *hmms = model
        .hmms
        .iter()
        .map(|h| IntentHmmArrays {
            n_states: h.n_states,
            n_symbols: [h.n_symbols[0], h.n_symbols[1]],
            start: h.start.as_ptr(),
            transition: h.transition.as_ptr(),
            emission: h.emission.as_ptr(),
            max_jump: match h.topology {
                Topology::LeftRight { max_jump } => max_jump as i32,
                Topology::Ergodic => INTENT_TOPOLOGY_ERGODIC,
            },
        })
        .collect();
    let r = model.recognizer;
    let (features, log_power_floor) = match r.features {
        Features::Power => (INTENT_FEATURES_POWER, 0.0),
        Features::LogPower { floor } => (INTENT_FEATURES_LOG_POWER, floor),
    };
    let (unknown_statistic, unknown_threshold) = match r.unknown {
        None => (INTENT_UNKNOWN_NONE, 0.0),
        Some(u) => (
            match u.statistic {
                UnknownStatistic::BestLogLikelihoodPerFrame => {
                    INTENT_UNKNOWN_BEST_LOG_LIKELIHOOD_PER_FRAME
                }
                UnknownStatistic::PosteriorMargin => INTENT_UNKNOWN_POSTERIOR_MARGIN,
                UnknownStatistic::PosteriorCertainty => INTENT_UNKNOWN_POSTERIOR_CERTAINTY,
                UnknownStatistic::GoalProgress => INTENT_UNKNOWN_GOAL_PROGRESS,
            },
            u.threshold,
        ),
    };
    let a = model.assistance;
    let gate = model.context.gate;
    let learned = model.context.learned.as_ref();
    *offsets = learned
        .map(|t| t.offsets.iter().flatten().copied().collect())
        .unwrap_or_default();
    let book = |i: usize| IntentCodebookArrays {
        codewords: model.codebooks[i].codewords.as_ptr(),
        size: model.codebooks[i].size(),
        dim: model.codebooks[i].dim,
    };
    IntentModelArrays {
        n_classes: model.hmms.len(),
        priors: model.priors.as_ptr(),
        hmms: hmms.as_ptr(),
        codebooks: [book(0), book(1)],
        recognizer: IntentRecognizerSettings {
            frame_len: r.framing.frame_len(),
            hop: r.framing.hop(),
            frame_window: match r.framing.window() {
                WindowKind::Symmetric => INTENT_WINDOW_SYMMETRIC,
                WindowKind::Periodic => INTENT_WINDOW_PERIODIC,
            },
            features,
            log_power_floor,
            window: r.window,
            min_frames: r.min_frames,
            sample_rate_hz: r.sample_rate_hz,
            hysteresis_s: r.hysteresis_s,
            unknown_statistic,
            unknown_threshold,
        },
        assistance: IntentAssistSettings {
            fixture_stiffness: a.fixture_stiffness,
            target_stiffness: a.target_field.stiffness,
            target_margin: a.target_field.margin,
            target_core_radius: a.target_field.core_radius,
            obstacle_stiffness: a.obstacle_field.stiffness,
            obstacle_margin: a.obstacle_field.margin,
            obstacle_core_radius: a.obstacle_field.core_radius,
            stopping_damping: a.stopping_damping,
            damping: a.damping,
            blend_time: a.blend_time,
            force_limit: a.force_limit,
            rate_limit: a.rate_limit.unwrap_or(0.0),
        },
        context: IntentContextSettings {
            has_gate: i32::from(gate.is_some()),
            gate_lead: gate.map_or(0.0, |g| g.lead),
            gate_edge: gate.map_or(0.0, |g| g.edge),
            gate_outside: gate.map_or(0.0, |g| g.outside),
            learned_cells: learned.map_or(0, |t| t.cells),
            learned_cell: learned.map_or(0.0, |t| t.cell),
            learned_shrinkage: learned.map_or(0.0, |t| t.shrinkage),
            learned_weight: learned.map_or(0.0, |t| t.weight),
            learned_offsets: if offsets.is_empty() {
                ptr::null()
            } else {
                offsets.as_ptr()
            },
        },
    }
}

/// A system built from `arrays` in heap storage.
struct ArraysHandle {
    storage: Box<IntentSystem>,
}

impl ArraysHandle {
    fn new(arrays: &IntentModelArrays, scene: Option<&CStr>) -> Result<Self, i32> {
        let mut storage = Box::new(IntentSystem::zeroed());
        // SAFETY: a whole, aligned IntentSystem; the arrays point into
        // live model data; the scene text is NUL-terminated.
        let status = unsafe {
            intent_system_init_arrays(
                &mut *storage,
                INTENT_SYSTEM_SIZE,
                arrays,
                scene.map_or(ptr::null(), CStr::as_ptr),
            )
        };
        if status == INTENT_OK {
            Ok(Self { storage })
        } else {
            Err(status)
        }
    }
}

impl Drop for ArraysHandle {
    fn drop(&mut self) {
        // SAFETY: a live handle, freed once.
        unsafe { intent_system_free(&mut *self.storage) };
    }
}

/// The status and message of `intent_system_check_arrays`.
fn check(arrays: &IntentModelArrays) -> (i32, String) {
    let mut message = [0 as c_char; 512];
    // SAFETY: the arrays point into live data; the buffer is writable.
    let status = unsafe {
        intent_system_check_arrays(arrays, ptr::null(), message.as_mut_ptr(), message.len())
    };
    // SAFETY: the check wrote a NUL-terminated string into the buffer.
    let text = unsafe { CStr::from_ptr(message.as_ptr()) };
    (status, text.to_string_lossy().into_owned())
}

#[test]
fn the_builtin_models_arrays_give_the_json_paths_forces_bit_for_bit() {
    let model = builtin_model().unwrap();
    let (mut hmms, mut offsets) = (Vec::new(), Vec::new());
    let arrays = arrays_of(&model, &mut hmms, &mut offsets);
    assert!(arrays.context.learned_cells > 0 && arrays.context.has_gate != 0);
    let scene = paper_scene_json();
    let scene_c = CString::new(scene.clone()).unwrap();
    let mut nonzero = 0usize;
    for (subject, seed, with_scene) in [(0, 7, true), (2, 3, true), (1, 11, false)] {
        let trial = assisted_trial(&scene, subject, seed);
        let mut json = Handle::new(BUILTIN_MODEL_JSON, with_scene.then_some(&*scene)).unwrap();
        let mut by_arrays =
            ArraysHandle::new(&arrays, with_scene.then_some(scene_c.as_c_str())).unwrap();
        for (k, step) in trial.trace.steps.iter().enumerate() {
            let sample = sample_of(k, step, k % 3 != 0);
            let (status, want) = json.step(&sample);
            let mut got = IntentForce::default();
            // SAFETY: a live handle; whole structs.
            let got_status =
                unsafe { intent_servo_step(&mut *by_arrays.storage, &sample, &mut got) };
            assert_eq!(
                (got_status, got.label, got.recognised),
                (status, want.label, want.recognised),
                "step {k}"
            );
            assert_eq!(
                got.force.map(f64::to_bits),
                want.force.map(f64::to_bits),
                "step {k}"
            );
            nonzero += usize::from(want.force != [0.0; 3]);
        }
    }
    assert!(nonzero > 5_000, "{nonzero} steps with a force");
}

#[test]
fn bad_arrays_are_refused_with_their_code_and_message_and_no_live_system() {
    let model = builtin_model().unwrap();
    let (mut hmms, mut offsets) = (Vec::new(), Vec::new());
    let good = arrays_of(&model, &mut hmms, &mut offsets);
    assert_eq!(check(&good), (INTENT_OK, "ok".to_owned()));

    let bad_emission: Vec<f64> = model.hmms[1].emission.iter().map(|p| p * 2.0).collect();
    let mut bad_hmms = hmms.clone();
    bad_hmms[1].emission = bad_emission.as_ptr();
    let mut null_start = hmms.clone();
    null_start[2].start = ptr::null();
    let bad_priors = [0.5, 0.5, 0.5, 0.5];
    type Edit = Box<dyn Fn(&mut IntentModelArrays)>;
    let cases: Vec<(Edit, i32, &str)> = vec![
        (
            Box::new(|m| m.priors = ptr::null()),
            INTENT_ERR_NULL,
            "priors is NULL",
        ),
        (
            Box::new(move |m| m.hmms = null_start.as_ptr()),
            INTENT_ERR_NULL,
            "hmms[2].start is NULL",
        ),
        (
            Box::new(|m| m.codebooks[0].codewords = ptr::null()),
            INTENT_ERR_NULL,
            "codebooks[0].codewords is NULL",
        ),
        (
            Box::new(move |m| m.priors = bad_priors.as_ptr()),
            INTENT_ERR_MODEL_INVALID,
            "priors",
        ),
        (
            Box::new(move |m| m.hmms = bad_hmms.as_ptr()),
            INTENT_ERR_MODEL_INVALID,
            "hmms[1]",
        ),
        (Box::new(|m| m.n_classes = 0), INTENT_ERR_MODEL_INVALID, ""),
        (
            Box::new(|m| m.codebooks[1].size = usize::MAX),
            INTENT_ERR_MODEL_INVALID,
            "codebooks[1]: ",
        ),
        (
            Box::new(|m| m.recognizer.frame_len = 17),
            INTENT_ERR_MODEL_INVALID,
            "recognizer.framing",
        ),
        (
            Box::new(|m| m.recognizer.features = 9),
            INTENT_ERR_MODEL_INVALID,
            "recognizer.features = 9",
        ),
        (
            Box::new(|m| m.recognizer.unknown_statistic = 7),
            INTENT_ERR_MODEL_INVALID,
            "recognizer.unknown_statistic = 7",
        ),
        (
            Box::new(|m| m.assistance.force_limit = f64::NAN),
            INTENT_ERR_MODEL_INVALID,
            "assistance.force_limit",
        ),
        (
            Box::new(|m| m.assistance.rate_limit = -1.0),
            INTENT_ERR_MODEL_INVALID,
            "rate_limit",
        ),
        (
            Box::new(|m| m.context.gate_outside = 2.0),
            INTENT_ERR_MODEL_INVALID,
            "context.gate.outside",
        ),
        (
            Box::new(|m| m.context.learned_offsets = ptr::null()),
            INTENT_ERR_NULL,
            "context.learned_offsets is NULL",
        ),
    ];
    for (i, (edit, status, message)) in cases.iter().enumerate() {
        let mut arrays = good;
        edit(&mut arrays);
        let (got, text) = check(&arrays);
        assert_eq!(got, *status, "case {i}: {text}");
        assert!(
            text.contains(message),
            "case {i}: {text:?} lacks {message:?}"
        );
        assert_eq!(
            ArraysHandle::new(&arrays, None).err(),
            Some(*status),
            "case {i}"
        );
        // No live system behind a failed init.
        let mut storage = Box::new(IntentSystem::zeroed());
        // SAFETY: as in `ArraysHandle::new`.
        let init = unsafe {
            intent_system_init_arrays(&mut *storage, INTENT_SYSTEM_SIZE, &arrays, ptr::null())
        };
        assert_eq!(init, *status, "case {i}");
        let mut out = IntentForce::default();
        let sample = intent_capi::IntentSample::default();
        // SAFETY: zeroed or failed storage is a valid handle argument.
        let step = unsafe { intent_servo_step(&mut *storage, &sample, &mut out) };
        assert_eq!(
            (step, out.force),
            (INTENT_ERR_NOT_INITIALISED, [0.0; 3]),
            "case {i}"
        );
    }
    let mut storage = Box::new(IntentSystem::zeroed());
    // SAFETY: NULL arrays are refused before anything is read.
    let init = unsafe {
        intent_system_init_arrays(&mut *storage, INTENT_SYSTEM_SIZE, ptr::null(), ptr::null())
    };
    assert_eq!(init, INTENT_ERR_NULL);
}
