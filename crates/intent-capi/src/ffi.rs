//! The one module with `unsafe`: the `extern "C"` entry points (raw
//! pointers from C) and the owned holder of a model's core views.
//!
//! Every entry point checks its pointers (NULL, alignment, the handle's tag)
//! before it reads or writes through them, runs the safe code of
//! [`crate::servo`] and [`crate::load`] inside `catch_unwind`, and returns a
//! status code.
#![allow(unsafe_code)]

use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr::{self, NonNull};
use std::sync::OnceLock;

use intent_core::recognizer::RecognizerModel;
use intent_system::model::{IntentModel, ModelError, ViewBuffers};
use intent_system::rating::DeviceRating;

use crate::arrays::{model_from_slices, product, HmmSlices, ModelSlices};
use crate::load::{load, load_model, LoadError};
use crate::servo::ServoSystem;
use crate::status::{
    describe, INTENT_ERR_ARGUMENT, INTENT_ERR_MODEL_INVALID, INTENT_ERR_NOT_INITIALISED,
    INTENT_ERR_NULL, INTENT_ERR_PANIC, INTENT_ERR_STORAGE_ALIGN, INTENT_ERR_STORAGE_SIZE,
    INTENT_OK,
};
use intent_system::classes::NUM_CLASSES;

use crate::{
    IntentDecision, IntentForce, IntentGoals, IntentModelArrays, IntentSample, IntentSystem,
    INTENT_ABI_VERSION, INTENT_SYSTEM_ALIGN, INTENT_SYSTEM_SIZE,
};

/// What a model's views borrow, on the heap at a fixed address. The buffers
/// come first so they drop before the model their views point into.
struct Store {
    buffers: ViewBuffers<'static>,
    model: IntentModel,
}

/// A model with its core views (`IntentModel::views_in`), built once: a
/// self-referential pair made of one boxed `Store` and the views into it.
///
/// Soundness: the views are stored with a `'static` lifetime but handed out
/// only through `LoadedModel::views`, bounded by a borrow of `self`; the
/// store is never mutated after the views are built and is freed only in
/// `Drop`, after which nothing reads the views.
struct LoadedModel {
    store: NonNull<Store>,
    views: RecognizerModel<'static>,
}

impl LoadedModel {
    fn new(model: IntentModel) -> Result<Self, ModelError> {
        let raw = Box::into_raw(Box::new(Store {
            buffers: ViewBuffers::default(),
            model,
        }));
        // SAFETY: `raw` comes from `Box::into_raw` just above: valid,
        // aligned and not aliased. The `'static` borrow lasts until the box
        // is reclaimed (below on error, else in `Drop`); the only things
        // derived from it are the views, whose use is bounded as the type's
        // docs say.
        let store: &'static mut Store = unsafe { &mut *raw };
        let Store { buffers, model } = store;
        match model.views_in(buffers) {
            Ok(views) => Ok(Self {
                // SAFETY: `Box::into_raw` never returns NULL.
                store: unsafe { NonNull::new_unchecked(raw) },
                views,
            }),
            Err(e) => {
                // SAFETY: `raw` is from `Box::into_raw` and reclaimed once,
                // here; `views_in` failed, so no view into the store exists.
                drop(unsafe { Box::from_raw(raw) });
                Err(e)
            }
        }
    }

    /// The views, for as long as `self` is borrowed.
    fn views(&self) -> &RecognizerModel<'_> {
        &self.views
    }
}

impl Drop for LoadedModel {
    fn drop(&mut self) {
        // SAFETY: `store` is from `Box::into_raw` in `new` and reclaimed
        // only here, once. `self.views` (plain references, no drop glue)
        // is not read after this point, and no borrow of it outlives `self`.
        drop(unsafe { Box::from_raw(self.store.as_ptr()) });
    }
}

/// Marks storage that holds a live system ("INTENT" and the ABI version).
const TAG: u64 = 0x494e_5445_4e54_0000 | INTENT_ABI_VERSION as u64;

/// What lives in the caller's storage. `repr(C)` keeps the tag at offset 0,
/// where every entry point reads it before anything else.
#[repr(C)]
struct State {
    tag: u64,
    /// A panic was caught in a step: refuse steps until reset.
    poisoned: bool,
    model: LoadedModel,
    servo: ServoSystem,
}

const _: () = assert!(std::mem::size_of::<State>() <= INTENT_SYSTEM_SIZE);
// The budget is fixed by the ABI: keep a quarter of it free, so that a
// growing state is noticed long before it would break the ABI.
const _: () = assert!(std::mem::size_of::<State>() <= INTENT_SYSTEM_SIZE / 4 * 3);
const _: () = assert!(std::mem::align_of::<State>() <= INTENT_SYSTEM_ALIGN);
const _: () = assert!(std::mem::align_of::<IntentSystem>() == INTENT_SYSTEM_ALIGN);
const _: () = assert!(std::mem::size_of::<IntentSystem>() == INTENT_SYSTEM_SIZE);

/// Runs `f`, turning a panic into `INTENT_ERR_PANIC`.
fn guarded(f: impl FnOnce() -> i32) -> i32 {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(INTENT_ERR_PANIC)
}

/// A read-only query of a handle's servo system: `read`'s answer written
/// to `out`; NULL or misaligned pointers and dead handles refused.
///
/// # Safety
/// `sys` as for [`state`], not mutated during the call; `out` NULL or
/// pointing to a writable `T`.
unsafe fn query<T>(sys: *const IntentSystem, out: *mut T, read: fn(&ServoSystem) -> T) -> i32 {
    if out.is_null() {
        return INTENT_ERR_NULL;
    }
    if !out.is_aligned() {
        return INTENT_ERR_STORAGE_ALIGN;
    }
    guarded(|| {
        // SAFETY: the caller's contract.
        let state = match unsafe { state(sys) } {
            Ok(s) => s,
            Err(status) => return status,
        };
        // SAFETY: a live `State` (tag checked), not mutated during the call
        // (the caller's contract); `out` is writable and aligned.
        unsafe { out.write(read(&(*state).servo)) };
        INTENT_OK
    })
}

/// Whether `p` is aligned to the storage's alignment.
fn aligned<T>(p: *const T) -> bool {
    p.addr() % INTENT_SYSTEM_ALIGN == 0
}

/// The state behind a handle: NULL, misaligned and not-live handles are
/// refused.
///
/// # Safety
/// A non-NULL, aligned `sys` must point to at least 8 readable bytes (the
/// caller's storage, as the entry points require), and to a live `State`
/// whenever its first 8 bytes hold `TAG`.
unsafe fn state(sys: *const IntentSystem) -> Result<*mut State, i32> {
    if sys.is_null() {
        return Err(INTENT_ERR_NULL);
    }
    if !aligned(sys) {
        return Err(INTENT_ERR_STORAGE_ALIGN);
    }
    // SAFETY: non-NULL and aligned (checked above), readable (the caller's
    // contract).
    let tag = unsafe { sys.cast::<u64>().read() };
    if tag != TAG {
        return Err(INTENT_ERR_NOT_INITIALISED);
    }
    Ok(sys.cast::<State>().cast_mut())
}

/// Version of the ABI this library implements (`INTENT_ABI_VERSION` of
/// the header it was built with).
#[no_mangle]
pub extern "C" fn intent_abi_version() -> u32 {
    INTENT_ABI_VERSION
}

/// Bytes of storage one system needs (`INTENT_SYSTEM_SIZE`).
#[no_mangle]
pub extern "C" fn intent_system_size() -> usize {
    INTENT_SYSTEM_SIZE
}

/// Alignment of the storage, bytes (`INTENT_SYSTEM_ALIGN`).
#[no_mangle]
pub extern "C" fn intent_system_align() -> usize {
    INTENT_SYSTEM_ALIGN
}

/// A static, NUL-terminated description of `status` ("unknown status
/// code" for a value that is none of the `INTENT_*` codes).
#[no_mangle]
pub extern "C" fn intent_status_str(status: i32) -> *const c_char {
    describe(status).as_ptr().cast()
}

/// A static C string, made once.
fn c_text(cell: &'static OnceLock<Option<CString>>, make: fn() -> String) -> *const c_char {
    cell.get_or_init(|| CString::new(make()).ok())
        .as_ref()
        .map_or(ptr::null(), |s| s.as_ptr())
}

/// The built-in model file's JSON text (`intent`'s default model: the
/// deployed system of `intent demo` for seed 0), static and NUL-terminated.
/// The first call allocates it; NULL only if that failed.
#[no_mangle]
pub extern "C" fn intent_builtin_model_json() -> *const c_char {
    static TEXT: OnceLock<Option<CString>> = OnceLock::new();
    c_text(&TEXT, || {
        intent_system::builtin::BUILTIN_MODEL_JSON.to_owned()
    })
}

/// The paper's scene (Yu, Dubey & Pernalete 2005, §5.1) as a scene file's
/// JSON text in mm, static and NUL-terminated. The first call allocates it;
/// NULL only if that failed.
#[no_mangle]
pub extern "C" fn intent_paper_scene_json() -> *const c_char {
    static TEXT: OnceLock<Option<CString>> = OnceLock::new();
    c_text(&TEXT, || {
        intent_system::scene::Scene::paper_default()
            .to_json_string(intent_system::scene::Units::Millimetres)
    })
}

/// The bytes of a NUL-terminated string, or `None` for NULL.
///
/// # Safety
/// A non-NULL `text` must be a NUL-terminated string that stays unchanged
/// for `'a`.
unsafe fn c_bytes<'a>(text: *const c_char) -> Option<&'a [u8]> {
    // SAFETY: non-NULL and NUL-terminated (the caller's contract).
    (!text.is_null()).then(|| unsafe { CStr::from_ptr(text) }.to_bytes())
}

/// Loads the texts as `intent_system_init` does (after its NULL check of
/// the model).
///
/// # Safety
/// As `c_bytes` for both texts.
unsafe fn load_texts(
    model_json: *const c_char,
    scene_json: *const c_char,
) -> Result<crate::load::Loaded, LoadError> {
    // SAFETY: the caller's contract.
    let (model, scene) = unsafe { (c_bytes(model_json), c_bytes(scene_json)) };
    let model = model.ok_or((INTENT_ERR_NULL, "the model text is NULL".to_owned()))?;
    load(model, scene)
}

/// Builds a system in `storage` from a model file's JSON text and,
/// optionally, a scene file's: parses both, builds the deployed system
/// (recogniser, scene context, arbiter, geometry) and its core views. Not
/// for the servo thread: it allocates and takes milliseconds.
///
/// `scene_json` NULL: no scene (heading reference, no context, no
/// geometry; see the opening comment of intent.h). On error the storage holds no live system (the
/// other entry points return `INTENT_ERR_NOT_INITIALISED`), except for
/// NULL, size and alignment errors, which write nothing.
///
/// # Safety
/// `storage` must be NULL or point to `size` writable bytes not holding a
/// live system (free it first: init does not read the old contents); the
/// texts must be NULL or NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn intent_system_init(
    storage: *mut IntentSystem,
    size: usize,
    model_json: *const c_char,
    scene_json: *const c_char,
) -> i32 {
    // SAFETY: the caller's contract on the storage and the texts.
    unsafe {
        init_with(storage, size, model_json.is_null(), || {
            load_texts(model_json, scene_json)
        })
    }
}

/// `intent_system_init` with the loading step `load`: the storage checks,
/// then the system `load` builds written into the storage.
///
/// # Safety
/// As `intent_system_init` for `storage` and `size`; `load` must be safe
/// to call (its own pointers valid).
unsafe fn init_with(
    storage: *mut IntentSystem,
    size: usize,
    model_null: bool,
    load: impl FnOnce() -> Result<crate::load::Loaded, LoadError>,
) -> i32 {
    if storage.is_null() || model_null {
        return INTENT_ERR_NULL;
    }
    if size < INTENT_SYSTEM_SIZE {
        return INTENT_ERR_STORAGE_SIZE;
    }
    if !aligned(storage) {
        return INTENT_ERR_STORAGE_ALIGN;
    }
    // SAFETY: non-NULL, aligned, at least INTENT_SYSTEM_SIZE ≥ 8 writable
    // bytes (checked above and the caller's contract). Cleared first, so a
    // failed init leaves no tag behind.
    unsafe { storage.cast::<u64>().write(0) };
    guarded(|| {
        let loaded = match load() {
            Ok(l) => l,
            Err((status, _)) => return status,
        };
        let model = match LoadedModel::new(loaded.model) {
            Ok(m) => m,
            Err(_) => return INTENT_ERR_MODEL_INVALID,
        };
        let state = State {
            tag: TAG,
            poisoned: false,
            model,
            servo: loaded.servo,
        };
        // SAFETY: as for the tag above: the storage is writable, aligned
        // for `State` (align ≤ INTENT_SYSTEM_ALIGN) and large enough
        // (size ≤ INTENT_SYSTEM_SIZE), compile-time checked.
        unsafe { storage.cast::<State>().write(state) };
        INTENT_OK
    })
}

/// Checks a model file's and a scene file's JSON texts as
/// `intent_system_init` would, without building a handle, and writes the
/// reason into `message` ("ok", or the error naming the field): at most
/// `capacity` bytes with the terminating NUL (truncated to fit). Returns
/// the status `intent_system_init` would return for these texts.
///
/// # Safety
/// The texts must be NULL or NUL-terminated strings; `message` must be
/// NULL or point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn intent_system_check(
    model_json: *const c_char,
    scene_json: *const c_char,
    message: *mut c_char,
    capacity: usize,
) -> i32 {
    // SAFETY: the caller's contract on the texts and the message buffer.
    unsafe { check_with(|| load_texts(model_json, scene_json), message, capacity) }
}

/// `intent_system_check` with the loading step `load`.
///
/// # Safety
/// As `intent_system_check` for `message` and `capacity`; `load` must be
/// safe to call.
unsafe fn check_with(
    load: impl FnOnce() -> Result<crate::load::Loaded, LoadError>,
    message: *mut c_char,
    capacity: usize,
) -> i32 {
    let mut text = String::new();
    let status = guarded(|| {
        match load().and_then(|l| {
            LoadedModel::new(l.model).map_err(|e| (INTENT_ERR_MODEL_INVALID, e.to_string()))
        }) {
            Ok(_) => {
                text = "ok".to_owned();
                INTENT_OK
            }
            Err((status, why)) => {
                text = why;
                status
            }
        }
    });
    if !message.is_null() && capacity > 0 {
        let n = text.len().min(capacity - 1);
        // SAFETY: `message` has `capacity` writable bytes (the caller's
        // contract); n + 1 ≤ capacity bytes are written, from a `String`
        // that does not overlap them.
        unsafe {
            ptr::copy_nonoverlapping(text.as_ptr(), message.cast::<u8>(), n);
            message.add(n).write(0);
        }
    }
    status
}

/// A slice of `len` values at `p`: empty for `len` 0 (any `p`), else `p`
/// must be non-NULL and aligned.
///
/// # Safety
/// A non-NULL `p` with `len` > 0 must point to `len` readable values that
/// stay unchanged for `'a`.
unsafe fn slice_at<'a, T>(what: &str, p: *const T, len: usize) -> Result<&'a [T], LoadError> {
    if len == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err((INTENT_ERR_NULL, format!("{what} is NULL")));
    }
    if !p.is_aligned() {
        return Err((
            INTENT_ERR_MODEL_INVALID,
            format!("{what} is not aligned for its type"),
        ));
    }
    // SAFETY: non-NULL and aligned (checked), `len` readable values (the
    // caller's contract); a slice over more than isize::MAX bytes cannot
    // be readable memory, so the contract excludes it.
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// The slices of a model's arrays, with the lengths their sizes imply.
///
/// # Safety
/// Every pointer of `m` must be NULL or point to as many readable values
/// as `IntentModelArrays` documents, unchanged during the call.
unsafe fn model_slices(m: &IntentModelArrays) -> Result<ModelSlices<'_>, LoadError> {
    let n = m.n_classes;
    // SAFETY: the caller's contract, for every slice below.
    let priors = unsafe { slice_at("priors", m.priors, n)? };
    // SAFETY: the caller's contract.
    let hmm_arrays = unsafe { slice_at("hmms", m.hmms, n)? };
    let mut hmms = Vec::with_capacity(hmm_arrays.len());
    for (c, h) in hmm_arrays.iter().enumerate() {
        let states = h.n_states;
        let symbols = h.n_symbols[0].checked_add(h.n_symbols[1]).ok_or_else(|| {
            (
                INTENT_ERR_MODEL_INVALID,
                format!("hmms[{c}].n_symbols overflow"),
            )
        })?;
        let transition = product(&format!("hmms[{c}].transition"), states, states)?;
        let emission = product(&format!("hmms[{c}].emission"), states, symbols)?;
        hmms.push(HmmSlices {
            n_states: states,
            n_symbols: h.n_symbols,
            // SAFETY: the caller's contract.
            start: unsafe { slice_at(&format!("hmms[{c}].start"), h.start, states)? },
            // SAFETY: the caller's contract.
            transition: unsafe {
                slice_at(&format!("hmms[{c}].transition"), h.transition, transition)?
            },
            // SAFETY: the caller's contract.
            emission: unsafe { slice_at(&format!("hmms[{c}].emission"), h.emission, emission)? },
            max_jump: h.max_jump,
        });
    }
    let mut codebooks: [(&[f32], usize); 2] = [(&[], 0); 2];
    for (i, (slot, book)) in codebooks.iter_mut().zip(&m.codebooks).enumerate() {
        let len = product(&format!("codebooks[{i}]"), book.size, book.dim)?;
        // SAFETY: the caller's contract.
        *slot = (
            unsafe { slice_at(&format!("codebooks[{i}].codewords"), book.codewords, len)? },
            book.dim,
        );
    }
    let cells = m.context.learned_cells;
    let offsets = product("context.learned_offsets", cells, cells)
        .and_then(|rows| product("context.learned_offsets", rows, NUM_CLASSES))?;
    Ok(ModelSlices {
        priors,
        hmms,
        codebooks,
        recognizer: m.recognizer,
        assistance: m.assistance,
        context: m.context,
        // SAFETY: the caller's contract.
        learned_offsets: unsafe {
            slice_at(
                "context.learned_offsets",
                m.context.learned_offsets,
                offsets,
            )?
        },
    })
}

/// Loads a model's arrays as `intent_system_init_arrays` does (after its
/// NULL check of the model).
///
/// # Safety
/// As `model_slices` for `*model`, and `scene_json` as `c_bytes`.
unsafe fn load_arrays(
    model: *const IntentModelArrays,
    scene_json: *const c_char,
) -> Result<crate::load::Loaded, LoadError> {
    if model.is_null() {
        return Err((INTENT_ERR_NULL, "the model arrays are NULL".to_owned()));
    }
    if !model.is_aligned() {
        return Err((
            INTENT_ERR_MODEL_INVALID,
            "the model arrays struct is not aligned".to_owned(),
        ));
    }
    // SAFETY: non-NULL and aligned (checked), readable (the caller's
    // contract).
    let m = unsafe { &*model };
    // SAFETY: the caller's contract.
    let slices = unsafe { model_slices(m)? };
    let model = model_from_slices(&slices)?;
    // SAFETY: the caller's contract.
    load_model(model, unsafe { c_bytes(scene_json) })
}

/// Builds a system in `storage` from a model given as its arrays
/// (`IntentModelArrays`: codebooks, class HMMs, priors, recogniser,
/// assistance and context settings) and, optionally, a scene file's JSON
/// text. The arrays are checked as a model file is (sizes, probabilities,
/// topology, ranges) and copied: they need not outlive the call. The same
/// arrays as a model file's give the same forces, bit for bit. Not for the
/// servo thread: it allocates.
///
/// Errors as `intent_system_init`; a NULL array whose length (from the
/// sizes) is nonzero is `INTENT_ERR_NULL`, a bad size, value or code
/// `INTENT_ERR_MODEL_INVALID` (`intent_system_check_arrays` gives the
/// message naming the field).
///
/// # Safety
/// `storage` as for `intent_system_init`; `model` must be NULL or point to
/// an `IntentModelArrays` whose pointers are NULL or point to the number
/// of readable values its documentation gives; `scene_json` must be NULL
/// or a NUL-terminated string.
#[no_mangle]
pub unsafe extern "C" fn intent_system_init_arrays(
    storage: *mut IntentSystem,
    size: usize,
    model: *const IntentModelArrays,
    scene_json: *const c_char,
) -> i32 {
    // SAFETY: the caller's contract on the storage, the arrays and the text.
    unsafe {
        init_with(storage, size, model.is_null(), || {
            load_arrays(model, scene_json)
        })
    }
}

/// Checks a model's arrays and a scene file's JSON text as
/// `intent_system_init_arrays` would, without building a handle, and
/// writes the reason into `message` as `intent_system_check` does. Returns
/// the status `intent_system_init_arrays` would return.
///
/// # Safety
/// `model` and `scene_json` as for `intent_system_init_arrays`; `message`
/// must be NULL or point to `capacity` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn intent_system_check_arrays(
    model: *const IntentModelArrays,
    scene_json: *const c_char,
    message: *mut c_char,
    capacity: usize,
) -> i32 {
    // SAFETY: the caller's contract.
    unsafe { check_with(|| load_arrays(model, scene_json), message, capacity) }
}

/// Releases the system in `sys` (the model's arrays, the scene's
/// geometry); the storage then holds no live system and may be
/// initialised again or reused.
///
/// # Safety
/// `sys` must be NULL or point to storage given to `intent_system_init`
/// (or zeroed storage), not in use by another thread.
#[no_mangle]
pub unsafe extern "C" fn intent_system_free(sys: *mut IntentSystem) -> i32 {
    guarded(|| {
        // SAFETY: the caller's contract.
        let state = match unsafe { state(sys) } {
            Ok(s) => s,
            Err(status) => return status,
        };
        // SAFETY: `state` points to a live `State` (tag checked); it is
        // dropped once, and the tag cleared so no entry point reads it
        // again.
        unsafe {
            ptr::drop_in_place(state);
            sys.cast::<u64>().write(0);
        }
        INTENT_OK
    })
}

/// The force written on every error: zero, no class.
const ZERO_FORCE: IntentForce = IntentForce {
    force: [0.0; 3],
    label: -1,
    recognised: 0,
};

/// One servo step (the opening comment of intent.h says how it runs): goal acquisition, the recogniser when its
/// sample falls due by the time stamps, the arbiter. Writes the force to
/// `out` (zero on any error). Allocation-free, lock-free, O(1) except on
/// the steps that complete a PSD frame (every 8th recognition sample).
///
/// # Safety
/// `sys` must be NULL or a handle given to `intent_system_init` (or zeroed
/// storage), used by no other thread during the call; `sample` and `out`
/// must be NULL or point to an `IntentSample` and to a writable
/// `IntentForce`.
#[no_mangle]
pub unsafe extern "C" fn intent_servo_step(
    sys: *mut IntentSystem,
    sample: *const IntentSample,
    out: *mut IntentForce,
) -> i32 {
    if out.is_null() {
        return INTENT_ERR_NULL;
    }
    if !out.is_aligned() {
        return INTENT_ERR_STORAGE_ALIGN;
    }
    // SAFETY: non-NULL, aligned, writable (the caller's contract).
    unsafe { out.write(ZERO_FORCE) };
    if sample.is_null() {
        return INTENT_ERR_NULL;
    }
    if !sample.is_aligned() {
        return INTENT_ERR_STORAGE_ALIGN;
    }
    // SAFETY: non-NULL, aligned, readable (the caller's contract); copied
    // so that nothing aliases the caller's struct during the step.
    let sample = unsafe { sample.read() };
    // SAFETY: the caller's contract.
    let state = match unsafe { state(sys) } {
        Ok(s) => s,
        Err(status) => return status,
    };
    // SAFETY: a live `State` (tag checked), used by this thread alone.
    if unsafe { (*state).poisoned } {
        return INTENT_ERR_PANIC;
    }
    // The force is written inside the closure, so that only the status
    // comes back through the unwind boundary: returned whole, the step's
    // output went through memory and its reload stalled every step.
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: as above; this is the only reference to the state while
        // the step runs.
        let state = unsafe { &mut *state };
        let step = state.servo.step(state.model.views(), &sample);
        // SAFETY: as for the zero force above.
        unsafe { out.write(step.force) };
        step.status
    }));
    match result {
        Ok(status) => status,
        Err(_) => {
            // SAFETY: a live `State`; the closure's reference ended with
            // the unwind.
            unsafe { (*state).poisoned = true };
            INTENT_ERR_PANIC
        }
    }
}

/// The recogniser's state after the latest step: decision, class in
/// force, pending goal, posteriors and log-likelihoods. Allocation-free.
///
/// # Safety
/// `sys` must be NULL or a handle given to `intent_system_init` (or zeroed
/// storage), not being stepped by another thread; `out` must be NULL or
/// point to a writable `IntentDecision`.
#[no_mangle]
pub unsafe extern "C" fn intent_decision(
    sys: *const IntentSystem,
    out: *mut IntentDecision,
) -> i32 {
    // SAFETY: the caller's contract.
    unsafe { query(sys, out, ServoSystem::decision) }
}

/// The goal inference's state after the latest step, in a scene of
/// candidate goals (`"order": "any"`): the posterior over the targets, the
/// most probable one and the weight of each target's laws in the force;
/// `n_goals` is 0 in a fixed-order scene. Allocation-free.
///
/// # Safety
/// As `intent_decision`, with `out` NULL or pointing to a writable
/// `IntentGoals`.
#[no_mangle]
pub unsafe extern "C" fn intent_goals(sys: *const IntentSystem, out: *mut IntentGoals) -> i32 {
    // SAFETY: the caller's contract.
    unsafe { query(sys, out, ServoSystem::goals) }
}

/// Back to the state right after `intent_system_init`: the recogniser, the
/// arbiter, the task and the clock start over (the next step is a first
/// step); the model and scene stay. Allocation-free.
///
/// # Safety
/// `sys` must be NULL or a handle given to `intent_system_init` (or zeroed
/// storage), used by no other thread during the call.
#[no_mangle]
pub unsafe extern "C" fn intent_reset(sys: *mut IntentSystem) -> i32 {
    // SAFETY: the caller's contract.
    let state = match unsafe { state(sys) } {
        Ok(s) => s,
        Err(status) => return status,
    };
    guarded(|| {
        // SAFETY: a live `State` (tag checked), used by this thread alone.
        let state = unsafe { &mut *state };
        state.servo.reset();
        state.poisoned = false;
        INTENT_OK
    })
}

/// The device's force rating, N: the force norm never exceeds
/// `peak_force_n`, and falls toward `continuous_force_n` under sustained
/// force (the heat estimate of docs/capi.md, time constant 10 s). The
/// Touch's (3.3 N, 0.88 N) by default; `INFINITY` for both removes the
/// clamp; otherwise 0 < continuous ≤ peak < ∞ or `INTENT_ERR_ARGUMENT`.
/// It stays through `intent_reset`, and so does the heat.
/// Allocation-free; call it from the servo thread (or between steps).
///
/// # Safety
/// `sys` must be NULL or a handle given to `intent_system_init` (or zeroed
/// storage), used by no other thread during the call.
#[no_mangle]
pub unsafe extern "C" fn intent_set_device_rating(
    sys: *mut IntentSystem,
    peak_force_n: f64,
    continuous_force_n: f64,
) -> i32 {
    let rating = if peak_force_n == f64::INFINITY && continuous_force_n == f64::INFINITY {
        None
    } else {
        let rating = DeviceRating {
            peak_force_n,
            continuous_force_n,
            ..DeviceRating::TOUCH
        };
        if !rating.is_valid() {
            return INTENT_ERR_ARGUMENT;
        }
        Some(rating)
    };
    // SAFETY: the caller's contract.
    let state = match unsafe { state(sys) } {
        Ok(s) => s,
        Err(status) => return status,
    };
    guarded(|| {
        // SAFETY: a live `State` (tag checked), used by this thread alone.
        let state = unsafe { &mut *state };
        state.servo.set_device(rating);
        INTENT_OK
    })
}

/// The operator's force cap, N: the force norm never exceeds the smaller
/// of `max_force_n` and the model's `force_limit` (a cap can only lower
/// it). `INFINITY` removes the cap. It stays through `intent_reset`.
/// Allocation-free; call it from the servo thread (or between steps).
///
/// # Safety
/// `sys` must be NULL or a handle given to `intent_system_init` (or zeroed
/// storage), used by no other thread during the call.
#[no_mangle]
pub unsafe extern "C" fn intent_set_max_force(sys: *mut IntentSystem, max_force_n: f64) -> i32 {
    if max_force_n.is_nan() || max_force_n < 0.0 {
        return INTENT_ERR_ARGUMENT;
    }
    // SAFETY: the caller's contract.
    let state = match unsafe { state(sys) } {
        Ok(s) => s,
        Err(status) => return status,
    };
    guarded(|| {
        // SAFETY: a live `State` (tag checked), used by this thread alone.
        let state = unsafe { &mut *state };
        let cap = max_force_n.is_finite().then_some(max_force_n);
        state.servo.set_max_force(cap);
        INTENT_OK
    })
}
