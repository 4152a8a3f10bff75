//! Bad input through the ABI from Rust (capi-3's misaligned pointers at
//! every offset, which C can form only through an integer address), and
//! the small entry points (sizes, texts, messages).
// Calling the C ABI from Rust is unsafe by nature; each call's SAFETY
// comment says why it meets the contract.
#![allow(unsafe_code)]

use std::ffi::{c_char, CStr, CString};

use intent_capi::status::*;
use intent_capi::*;
use intent_core::Vector;
use intent_sim::builtin::BUILTIN_MODEL_JSON;

use super::common::paper_scene_json;

/// Storage with room to offset a handle by a few bytes.
fn roomy_storage() -> Vec<u64> {
    vec![0u64; INTENT_SYSTEM_WORDS + 2]
}

#[test]
fn misaligned_storage_and_handles_are_refused_without_a_write() {
    let model = CString::new(BUILTIN_MODEL_JSON).unwrap();
    let mut words = roomy_storage();
    words.fill(0xabab_abab_abab_abab);
    for offset in [1usize, 2, 4] {
        // SAFETY: the offset pointer stays inside `words`, which has
        // INTENT_SYSTEM_SIZE + 16 bytes, so `size` bytes from it are
        // writable; the library must refuse it before writing.
        let status = unsafe {
            let p = words
                .as_mut_ptr()
                .cast::<u8>()
                .add(offset)
                .cast::<IntentSystem>();
            intent_system_init(p, INTENT_SYSTEM_SIZE, model.as_ptr(), std::ptr::null())
        };
        assert_eq!(status, INTENT_ERR_STORAGE_ALIGN, "offset {offset}");
        assert!(words.iter().all(|&w| w == 0xabab_abab_abab_abab), "written");

        let mut out = IntentForce {
            force: [1.0; 3],
            label: 9,
            recognised: 9,
        };
        let sample = IntentSample::default();
        let mut d = IntentDecision::default();
        // SAFETY: as above; the library must refuse the pointer before it
        // reads through it.
        unsafe {
            let p = words
                .as_mut_ptr()
                .cast::<u8>()
                .add(offset)
                .cast::<IntentSystem>();
            assert_eq!(
                intent_servo_step(p, &sample, &mut out),
                INTENT_ERR_STORAGE_ALIGN
            );
            assert_eq!(intent_decision(p, &mut d), INTENT_ERR_STORAGE_ALIGN);
            assert_eq!(intent_reset(p), INTENT_ERR_STORAGE_ALIGN);
            assert_eq!(intent_system_free(p), INTENT_ERR_STORAGE_ALIGN);
        }
        assert_eq!(out.force, [0.0; 3]);
        assert_eq!(out.label, -1);
    }
}

#[test]
fn misaligned_samples_and_outputs_are_refused() {
    let mut handle = super::common::Handle::builtin_in_paper_scene();
    let sample = IntentSample::default();
    // Room for the three structs at odd offsets, all bytes 0xab.
    let mut bytes = vec![0xabab_abab_abab_abab_u64; 64];
    let base = bytes.as_mut_ptr().cast::<u8>();
    let mut out = IntentForce {
        force: [1.0; 3],
        label: 9,
        recognised: 9,
    };
    // SAFETY: every offset pointer stays inside `bytes` (512 bytes) with a
    // whole struct after it; the library must refuse each before reading
    // or writing through it; `sample` and `out` are whole, aligned structs.
    unsafe {
        let loose_sample = base.add(1).cast::<IntentSample>();
        loose_sample.write_unaligned(sample);
        assert_eq!(
            intent_servo_step(handle.raw(), loose_sample, &mut out),
            INTENT_ERR_STORAGE_ALIGN
        );
        assert_eq!(out.force, [0.0; 3], "the zero force on an aligned output");
        let loose_out = base.add(201).cast::<IntentForce>();
        assert_eq!(
            intent_servo_step(handle.raw(), &sample, loose_out),
            INTENT_ERR_STORAGE_ALIGN
        );
        let loose_decision = base.add(259).cast::<IntentDecision>();
        assert_eq!(
            intent_decision(handle.raw(), loose_decision),
            INTENT_ERR_STORAGE_ALIGN
        );
    }
    // Past the sample (bytes 1..73), every byte is as it was.
    assert!(
        bytes[10..].iter().all(|&w| w == 0xabab_abab_abab_abab),
        "a misaligned output was written"
    );
    // Nothing was stepped: the first accepted step is a first step.
    assert_eq!(handle.step(&sample).0, INTENT_OK);
    assert_eq!(handle.decision().samples, 1);
}

#[test]
fn a_storage_buffer_of_the_stated_size_and_alignment_works() {
    // Not an IntentSystem, just words at an 8-byte boundary: what a C
    // caller gets from malloc(intent_system_size()).
    assert_eq!(intent_system_size(), INTENT_SYSTEM_SIZE);
    assert_eq!(intent_system_align(), INTENT_SYSTEM_ALIGN);
    assert_eq!(std::mem::size_of::<IntentSystem>(), intent_system_size());
    assert_eq!(std::mem::align_of::<IntentSystem>(), intent_system_align());
    let model = CString::new(BUILTIN_MODEL_JSON).unwrap();
    let scene = CString::new(paper_scene_json()).unwrap();
    let mut words = roomy_storage();
    // SAFETY: `words` has more than INTENT_SYSTEM_SIZE bytes at an 8-byte
    // boundary; the texts are NUL-terminated.
    unsafe {
        let p = words.as_mut_ptr().add(1).cast::<IntentSystem>();
        assert_eq!(
            intent_system_init(p, INTENT_SYSTEM_SIZE, model.as_ptr(), scene.as_ptr()),
            INTENT_OK
        );
        let mut out = IntentForce::default();
        let sample = IntentSample::default();
        assert_eq!(intent_servo_step(p, &sample, &mut out), INTENT_OK);
        assert_eq!(out.recognised, 1);
        assert_eq!(intent_system_free(p), INTENT_OK);
    }
}

#[test]
fn the_built_in_texts_are_the_simulators() {
    // SAFETY: static NUL-terminated strings (checked non-NULL).
    let model = unsafe { CStr::from_ptr(intent_builtin_model_json()) };
    assert_eq!(model.to_str().unwrap(), BUILTIN_MODEL_JSON);
    let scene = paper_scene_json();
    let parsed = intent_sim::scene::Scene::from_json_str(&scene).unwrap();
    let paper = intent_sim::scene::Scene::paper_default();
    assert_eq!(parsed.targets.len(), paper.targets.len());
    assert_eq!(parsed.obstacles.len(), paper.obstacles.len());
    for (a, b) in parsed.nominal_path().iter().zip(paper.nominal_path()) {
        assert!((*a - b).norm() < 1e-12, "{a:?} vs {b:?}");
    }
    assert_eq!(intent_abi_version(), INTENT_ABI_VERSION);
}

#[test]
fn check_writes_the_message_truncated_to_the_capacity() {
    let model =
        CString::new(BUILTIN_MODEL_JSON.replacen("\"version\": 2", "\"version\": 3", 1)).unwrap();
    let want = "version: model file version 3 is not supported (this build reads versions 1 to 2)";
    for capacity in [0usize, 1, 10, want.len() + 1, 1000] {
        let mut buf = vec![b'#' as c_char; capacity + 4];
        // SAFETY: `buf` has at least `capacity` writable bytes; the model
        // text is NUL-terminated; no scene.
        let status = unsafe {
            intent_system_check(model.as_ptr(), std::ptr::null(), buf.as_mut_ptr(), capacity)
        };
        assert_eq!(status, INTENT_ERR_MODEL_VERSION);
        let bytes: Vec<u8> = buf.iter().map(|&c| c as u8).collect();
        if capacity == 0 {
            assert!(bytes.iter().all(|&b| b == b'#'), "nothing written");
            continue;
        }
        let n = (capacity - 1).min(want.len());
        assert_eq!(&bytes[..n], &want.as_bytes()[..n], "capacity {capacity}");
        assert_eq!(bytes[n], 0, "NUL at {n}");
        assert!(
            bytes[n + 1..].iter().all(|&b| b == b'#'),
            "past the capacity"
        );
    }
}

#[test]
fn every_status_has_a_description() {
    for code in INTENT_ERR_PANIC..=INTENT_OK {
        // SAFETY: a static NUL-terminated string.
        let text = unsafe { CStr::from_ptr(intent_status_str(code)) }
            .to_str()
            .unwrap();
        assert!(
            !text.is_empty() && text != "unknown status code",
            "{code}: {text}"
        );
    }
    // SAFETY: as above.
    let unknown = unsafe { CStr::from_ptr(intent_status_str(1)) };
    assert_eq!(unknown.to_str().unwrap(), "unknown status code");
}
