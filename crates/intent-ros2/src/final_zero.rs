//! The final zero force on every exit the process survives: the loop's
//! normal end, an error it returns (a reader that fails) and a panic that
//! unwinds through it. The workspace's profiles unwind on panic (none sets
//! `panic = "abort"`, which a test checks), so the unwinding is caught,
//! the zero sent, and the panic resumed.
//!
//! What no process can cover: SIGKILL or a power cut. The `omni_common`
//! driver re-applies the last force it received with no time-out, so the
//! driver needs its own (`docs/live.md`).

use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};

/// Runs `body` on `state`, then `zero` on it whatever happened in `body`
/// (a result or an unwinding panic, which is resumed after `zero`).
pub fn with_final_zero<S, T>(
    state: &mut S,
    body: impl FnOnce(&mut S) -> T,
    zero: impl FnOnce(&mut S),
) -> T {
    let outcome = catch_unwind(AssertUnwindSafe(|| body(state)));
    zero(state);
    match outcome {
        Ok(value) => value,
        Err(panic) => resume_unwind(panic),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;
    use std::panic::{AssertUnwindSafe, catch_unwind};

    #[test]
    fn the_zero_follows_a_result_an_error_and_a_panic() {
        let zeros = Cell::new(0);
        let zero = |_: &mut ()| zeros.set(zeros.get() + 1);
        let ok: Result<u32, String> = with_final_zero(&mut (), |_| Ok(7), zero);
        assert_eq!((ok, zeros.get()), (Ok(7), 1));
        let err: Result<u32, String> =
            with_final_zero(&mut (), |_| Err("the reader failed".into()), zero);
        assert_eq!((err, zeros.get()), (Err("the reader failed".into()), 2));
        let panicked = catch_unwind(AssertUnwindSafe(|| {
            with_final_zero(&mut (), |_| -> u32 { panic!("a bug") }, zero)
        }));
        assert!(panicked.is_err(), "the panic was swallowed");
        assert_eq!(zeros.get(), 3);
    }

    #[test]
    fn no_profile_aborts_on_panic() {
        // Under `panic = "abort"` nothing unwinds and no zero could follow
        // a panic: every profile of the workspace must unwind.
        let manifest = include_str!("../../../Cargo.toml");
        let mut profile = false;
        for line in manifest.lines().map(str::trim) {
            if line.starts_with('[') {
                profile = line.starts_with("[profile");
            } else if profile {
                let setting: String = line.chars().filter(|c| !c.is_whitespace()).collect();
                assert_ne!(setting, "panic=\"abort\"", "a profile aborts on panic");
            }
        }
    }
}
