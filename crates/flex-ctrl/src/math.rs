//! The few f64 functions called where [`crate::jet::Real`] is in scope too (so a
//! `num_traits::Float` import would make `x.sin()` ambiguous): std's methods with the `std`
//! feature, libm's (through `num_traits::Float`) without.

#[cfg(not(feature = "std"))]
use num_traits::Float;

/// (sin x, cos x).
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    x.sin_cos()
}

/// √(x² + y²) without undue overflow.
#[inline]
pub(crate) fn hypot(x: f64, y: f64) -> f64 {
    x.hypot(y)
}

/// The real cube root.
#[inline]
pub(crate) fn cbrt(x: f64) -> f64 {
    x.cbrt()
}
