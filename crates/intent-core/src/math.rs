//! The one shim to `libm`: identical transcendental results on every target.
//!
//! `core` has no `ln`, `exp` or `sqrt` for floats; `libm` gives the same bits
//! on a Cortex-M4 as on x86-64, which keeps golden digests portable.

/// Natural logarithm (f64).
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// Exponential (f64).
#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// Base-2 logarithm (f64).
#[inline]
pub fn log2(x: f64) -> f64 {
    libm::log2(x)
}

/// 2 to the power `x` (f64).
#[inline]
pub fn exp2(x: f64) -> f64 {
    libm::exp2(x)
}

/// Square root (f64).
#[inline]
pub fn sqrt(x: f64) -> f64 {
    libm::sqrt(x)
}

/// Cosine of an angle in radians (f64).
#[inline]
pub fn cos(x: f64) -> f64 {
    libm::cos(x)
}

/// Square root (f32).
#[inline]
pub fn sqrtf(x: f32) -> f32 {
    libm::sqrtf(x)
}

/// Natural logarithm (f32).
#[inline]
pub fn lnf(x: f32) -> f32 {
    libm::logf(x)
}

/// Hypotenuse sqrt(x² + y²) without undue overflow (f64).
#[inline]
pub fn hypot(x: f64, y: f64) -> f64 {
    libm::hypot(x, y)
}
