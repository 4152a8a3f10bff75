//! The Hamming window (Hamming 1977; Harris, Proc. IEEE 1978, eq. 30).

use core::f64::consts::PI;

use crate::math;
use crate::Error;

/// Which of the two common Hamming windows to use.
///
/// The paper (§3.1) says "a hamming window" without saying which; the
/// project uses the symmetric one by default because that is what MATLAB's
/// `hamming(k)` and numpy's `np.hamming(k)` return, the tools the paper's
/// authors most likely used.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(rename_all = "snake_case")
)]
pub enum WindowKind {
    /// `h[n] = 0.54 − 0.46·cos(2πn/(k−1))`, n = 0..k: symmetric about its
    /// centre, equal to MATLAB's `hamming(k)` and numpy's `np.hamming(k)`.
    #[default]
    Symmetric,
    /// `h[n] = 0.54 − 0.46·cos(2πn/k)`, n = 0..k: the "DFT-even" window,
    /// equal to MATLAB's `hamming(k, 'periodic')` and to what
    /// `scipy.signal.get_window("hamming", k)` returns.
    Periodic,
}

/// Fills `out` with the Hamming window of length `out.len()` and the given kind.
///
/// Each value is computed in f64 and rounded once to f32. The symmetric
/// window is computed for the first half and mirrored, so it is exactly
/// symmetric, as MATLAB's `hamming` is. A window of length 1 is `[1.0]`, as in
/// numpy and scipy.
///
/// # Errors
/// [`Error::Empty`] if `out` is empty.
///
/// # Examples
/// ```
/// use intent_core::psd::{hamming, WindowKind};
///
/// let mut h = [0.0f32; 16];
/// hamming(WindowKind::Symmetric, &mut h)?;
/// assert!((h[0] - 0.08).abs() < 1e-6);
/// assert_eq!(h[0], h[15]);
/// # Ok::<(), intent_core::Error>(())
/// ```
pub fn hamming(kind: WindowKind, out: &mut [f32]) -> Result<(), Error> {
    if out.is_empty() {
        return Err(Error::Empty { what: "out" });
    }
    fill_hamming(kind, out);
    Ok(())
}

/// [`hamming`] without the emptiness check (an empty `out` stays empty).
pub(crate) fn fill_hamming(kind: WindowKind, out: &mut [f32]) {
    let len = out.len();
    if len <= 1 {
        out.fill(1.0);
        return;
    }
    match kind {
        WindowKind::Symmetric => {
            let denominator = (len - 1) as f64;
            let half = len.div_ceil(2);
            for n in 0..half {
                let value = hamming_value(n as f64 / denominator);
                out[n] = value;
                out[len - 1 - n] = value;
            }
        }
        WindowKind::Periodic => {
            let denominator = len as f64;
            for (n, value) in out.iter_mut().enumerate() {
                *value = hamming_value(n as f64 / denominator);
            }
        }
    }
}

/// `0.54 − 0.46·cos(2π·fraction)` in f64, rounded once to f32.
fn hamming_value(fraction: f64) -> f32 {
    (0.54 - 0.46 * math::cos(2.0 * PI * fraction)) as f32
}
