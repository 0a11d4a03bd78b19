//! Input, parameter and output checks shared by every law of the crate (DESIGN §2.3: sizes
//! and finiteness are checked before anything reaches a torque, and no output is NaN/inf).

use alloc::borrow::ToOwned;
use alloc::format;

use nalgebra::DVector;

use crate::error::{CtrlError, Result};

/// `DimensionMismatch { what, expected, got }` unless `got == expected`.
#[inline]
pub(crate) fn check_size(what: &'static str, expected: usize, got: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(CtrlError::DimensionMismatch {
            what,
            expected,
            got,
        })
    }
}

/// The consecutive blocks of `x` of the given sizes (a flat state viewed without copying),
/// or `DimensionMismatch { what, .. }` unless `x` has exactly their total size.
pub(crate) fn split_blocks<'a, const N: usize>(
    what: &'static str,
    x: &'a [f64],
    sizes: [usize; N],
) -> Result<[&'a [f64]; N]> {
    check_size(what, sizes.iter().sum(), x.len())?;
    let mut rest = x;
    Ok(sizes.map(|k| {
        let (block, tail) = rest.split_at(k);
        rest = tail;
        block
    }))
}

/// Check a vector input: size `n`, then finiteness.
pub(crate) fn check_input(what: &'static str, x: &[f64], n: usize) -> Result<()> {
    check_size(what, n, x.len())?;
    if x.iter().any(|v| !v.is_finite()) {
        return Err(CtrlError::NonFinite { what });
    }
    Ok(())
}

/// Refuse to hand out a non-finite output.
pub(crate) fn check_output(what: &'static str, x: &DVector<f64>) -> Result<()> {
    if x.iter().any(|v| !v.is_finite()) {
        return Err(CtrlError::NonFinite { what });
    }
    Ok(())
}

/// One scalar parameter: finite and `ok`, else `InvalidParameter { what, value, reason }`.
pub(crate) fn check_param(what: &str, value: f64, ok: bool, reason: &'static str) -> Result<()> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(CtrlError::InvalidParameter {
            what: what.to_owned(),
            value,
            reason,
        })
    }
}

/// Validate a parameter vector: length `n`, finite, `> 0` (`strict`) or `≥ 0`; the error
/// names the element (`B[2]`).
pub(crate) fn check_params(what: &'static str, x: &[f64], n: usize, strict: bool) -> Result<()> {
    check_size(what, n, x.len())?;
    check_elements(what, x, strict)
}

/// Every element finite and `> 0` (`strict`) or `≥ 0`; the error names the element
/// (`B[2]`).
pub(crate) fn check_elements(what: &str, x: &[f64], strict: bool) -> Result<()> {
    for (i, v) in x.iter().enumerate() {
        let (ok, reason) = if strict {
            (*v > 0.0, "must be finite and > 0")
        } else {
            (*v >= 0.0, "must be finite and >= 0")
        };
        if !(v.is_finite() && ok) {
            check_param(&format!("{what}[{i}]"), *v, ok, reason)?;
        }
    }
    Ok(())
}

/// `x[i]`, or a `DimensionMismatch` instead of a panic (sizes are validated before use, so
/// this never fails in practice).
#[inline]
pub(crate) fn at(x: &[f64], i: usize, what: &'static str) -> Result<f64> {
    x.get(i).copied().ok_or(CtrlError::DimensionMismatch {
        what,
        expected: i + 1,
        got: x.len(),
    })
}

/// Write `x[i] = v`, or a `DimensionMismatch` instead of a panic.
#[inline]
pub(crate) fn put(x: &mut [f64], i: usize, v: f64, what: &'static str) -> Result<()> {
    let got = x.len();
    let slot = x.get_mut(i).ok_or(CtrlError::DimensionMismatch {
        what,
        expected: i + 1,
        got,
    })?;
    *slot = v;
    Ok(())
}

/// Zip any number of iterables into one iterator of flat tuples,
/// `izip!(a, b, c)` → `(a_i, b_i, c_i)` (the `izip!` of the itertools crate): per-joint loops
/// over many equally long vectors without indexing. Stops at the shortest input; callers
/// check the sizes first.
macro_rules! izip {
    (@closure $p:pat => $tup:expr) => {
        |$p| $tup
    };
    (@closure $p:pat => ($($tup:tt)*), $_iter:expr $(, $tail:expr)*) => {
        $crate::check::izip!(@closure ($p, b) => ($($tup)*, b) $(, $tail)*)
    };
    ($first:expr $(,)?) => {
        ::core::iter::IntoIterator::into_iter($first)
    };
    ($first:expr, $second:expr $(,)?) => {
        $crate::check::izip!($first).zip($second)
    };
    ($first:expr $(, $rest:expr)* $(,)?) => {
        $crate::check::izip!($first)
            $(.zip($rest))*
            .map($crate::check::izip!(@closure a => (a) $(, $rest)*))
    };
}
pub(crate) use izip;

/// Accessors that hand out a reference to a field (or to a field of a field):
///
/// ```text
/// getters! {
///     /// Docs.
///     #[must_use] pub fn name -> Type = field.path;
/// }
/// ```
///
/// is `pub fn name(&self) -> &Type { &self.field.path }` with the docs and attributes given.
macro_rules! getters {
    ($($(#[$attr:meta])* $vis:vis fn $name:ident -> $ty:ty = $($field:ident).+;)*) => {
        $(
            $(#[$attr])*
            $vis fn $name(&self) -> &$ty {
                &self.$($field).+
            }
        )*
    };
}
pub(crate) use getters;
