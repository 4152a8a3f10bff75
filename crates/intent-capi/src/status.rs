//! Status codes: every entry point returns one as an `int32_t`. Zero is
//! success, negative values are errors; on any error of
//! [`crate::intent_servo_step`] the force written is zero. Each error has a
//! row `capi-N` in `docs/errors.md` and a test.

/// Success.
pub const INTENT_OK: i32 = 0;
/// A required pointer argument is NULL (nothing was done).
pub const INTENT_ERR_NULL: i32 = -1;
/// The storage given to `intent_system_init` is shorter than
/// `intent_system_size()` bytes (nothing was written).
pub const INTENT_ERR_STORAGE_SIZE: i32 = -2;
/// The storage or handle is not aligned to `intent_system_align()` bytes
/// (nothing was written or read).
pub const INTENT_ERR_STORAGE_ALIGN: i32 = -3;
/// The handle holds no live system: never initialised, its initialisation
/// failed, or it was freed.
pub const INTENT_ERR_NOT_INITIALISED: i32 = -4;
/// The model text is not UTF-8, not JSON or not an intent model file.
pub const INTENT_ERR_MODEL_FORMAT: i32 = -5;
/// The model file's version is one this build does not read.
pub const INTENT_ERR_MODEL_VERSION: i32 = -6;
/// The model file has a missing or malformed field, or values out of range
/// (`intent_system_check` gives the message naming the field).
pub const INTENT_ERR_MODEL_INVALID: i32 = -7;
/// The scene text is not UTF-8, not a scene file or describes an invalid
/// scene (`intent_system_check` gives the message naming the field).
pub const INTENT_ERR_SCENE: i32 = -8;
/// A sample holds a NaN or infinite position or (flagged) velocity, or the
/// velocity estimated from the positions overflows; the sample was
/// rejected and the system is unchanged. The force written is the last
/// one, held for 3 rejected steps in a row, then ramping to zero over
/// 25 ms (never a one-step drop).
pub const INTENT_ERR_NON_FINITE: i32 = -9;
/// A sample's time stamp is not later than the previous step's (or lies
/// more than 2^63 ns from the first); the sample was rejected and the system
/// is unchanged. The force written is held, then ramps, as for
/// `INTENT_ERR_NON_FINITE`.
pub const INTENT_ERR_TIME: i32 = -10;
/// The step ran but the arbiter reported a fault (a law's force was not
/// finite): the force falls toward zero at the rate limit, and ramps in
/// again after.
pub const INTENT_ERR_ARBITER_FAULT: i32 = -11;
/// A panic inside the library was caught at the boundary (a bug): zero
/// force; the system refuses steps until `intent_reset`.
pub const INTENT_ERR_PANIC: i32 = -12;
/// An argument is out of its range (`intent_set_max_force`: NaN or
/// negative); nothing changed.
pub const INTENT_ERR_ARGUMENT: i32 = -13;

/// Every status with its description, for `intent_status_str`.
pub(crate) const DESCRIPTIONS: [(i32, &str); 14] = [
    (INTENT_OK, "ok\0"),
    (INTENT_ERR_NULL, "a required pointer argument is NULL\0"),
    (
        INTENT_ERR_STORAGE_SIZE,
        "the storage is shorter than intent_system_size() bytes\0",
    ),
    (
        INTENT_ERR_STORAGE_ALIGN,
        "the storage is not aligned to intent_system_align() bytes\0",
    ),
    (
        INTENT_ERR_NOT_INITIALISED,
        "the handle holds no live system (not initialised, failed or freed)\0",
    ),
    (
        INTENT_ERR_MODEL_FORMAT,
        "the model text is not UTF-8 JSON of an intent model file\0",
    ),
    (
        INTENT_ERR_MODEL_VERSION,
        "the model file's version is not supported by this build\0",
    ),
    (
        INTENT_ERR_MODEL_INVALID,
        "the model file has a missing or malformed field or a value out of range\0",
    ),
    (
        INTENT_ERR_SCENE,
        "the scene text is not a valid scene file\0",
    ),
    (
        INTENT_ERR_NON_FINITE,
        "the sample has a NaN or infinite position or velocity; the last force is held, then ramps\0",
    ),
    (
        INTENT_ERR_TIME,
        "the sample's time stamp is not later than the previous step's; the last force is held, then ramps\0",
    ),
    (
        INTENT_ERR_ARBITER_FAULT,
        "the arbiter reported a fault; the force falls toward zero\0",
    ),
    (
        INTENT_ERR_PANIC,
        "internal error (a panic was caught); call intent_reset\0",
    ),
    (
        INTENT_ERR_ARGUMENT,
        "an argument is out of its range\0",
    ),
];

/// The description of an unknown status.
pub(crate) const UNKNOWN: &str = "unknown status code\0";

/// The NUL-terminated description of `status`.
pub(crate) fn describe(status: i32) -> &'static str {
    DESCRIPTIONS
        .iter()
        .find(|(code, _)| *code == status)
        .map_or(UNKNOWN, |(_, text)| text)
}

#[cfg(test)]
#[allow(clippy::indexing_slicing)]
mod tests {
    use super::*;

    #[test]
    fn every_description_is_one_c_string_and_codes_are_distinct() {
        for (i, (code, text)) in DESCRIPTIONS.iter().enumerate() {
            assert_eq!(text.find('\0'), Some(text.len() - 1), "{code}");
            assert!(DESCRIPTIONS[..i].iter().all(|(c, _)| c != code), "{code}");
            assert_eq!(describe(*code), *text);
        }
        assert_eq!(describe(12345), UNKNOWN);
    }
}
