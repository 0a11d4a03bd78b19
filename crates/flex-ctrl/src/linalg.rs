//! Small allocation-free dense linear algebra for the controllers' workspaces.

use nalgebra::DMatrix;

use crate::error::{CtrlError, Result};

/// Solve `A x = b` in place by Gaussian elimination with partial pivoting (`a` is destroyed,
/// `b` overwritten by x). `Singular { what }` when a pivot is tiny relative to ‖A‖∞.
pub fn lu_solve_in_place(a: &mut DMatrix<f64>, b: &mut [f64], what: &'static str) -> Result<()> {
    let n = a.nrows();
    if a.ncols() != n || b.len() != n {
        return Err(CtrlError::DimensionMismatch {
            what,
            expected: n,
            got: b.len(),
        });
    }
    let scale = a.amax();
    if !scale.is_finite() {
        return Err(CtrlError::NonFinite { what });
    }
    let tiny = 1e-13 * scale.max(f64::MIN_POSITIVE);
    let m = a.as_mut_slice(); // column-major: (r, c) at c * n + r
    let idx = |r: usize, c: usize| c * n + r;
    for col in 0..n {
        // Pivot.
        let mut piv = col;
        let mut best = 0.0;
        for r in col..n {
            let v = m.get(idx(r, col)).copied().unwrap_or(0.0).abs();
            if v > best {
                best = v;
                piv = r;
            }
        }
        if best.is_nan() || best <= tiny {
            return Err(CtrlError::Singular { what });
        }
        if piv != col {
            for c in 0..n {
                m.swap(idx(col, c), idx(piv, c));
            }
            b.swap(col, piv);
        }
        let d = m.get(idx(col, col)).copied().unwrap_or(1.0);
        let bc = b.get(col).copied().unwrap_or(0.0);
        for r in (col + 1)..n {
            let f = m.get(idx(r, col)).copied().unwrap_or(0.0) / d;
            if f == 0.0 {
                continue;
            }
            for c in col..n {
                let top = m.get(idx(col, c)).copied().unwrap_or(0.0);
                if let Some(x) = m.get_mut(idx(r, c)) {
                    *x -= f * top;
                }
            }
            if let Some(x) = b.get_mut(r) {
                *x -= f * bc;
            }
        }
    }
    for r in (0..n).rev() {
        let mut s = b.get(r).copied().unwrap_or(0.0);
        for c in (r + 1)..n {
            s -= m.get(idx(r, c)).copied().unwrap_or(0.0) * b.get(c).copied().unwrap_or(0.0);
        }
        if let Some(x) = b.get_mut(r) {
            *x = s / m.get(idx(r, r)).copied().unwrap_or(1.0);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::indexing_slicing)]
    use super::*;

    #[test]
    fn solves_and_detects_singular() {
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        let x = [1.0, -2.0, 0.5];
        let mut b: Vec<f64> = (0..3)
            .map(|r| (0..3).map(|c| a[(r, c)] * x[c]).sum())
            .collect();
        let mut m = a.clone();
        assert!(lu_solve_in_place(&mut m, &mut b, "A").is_ok());
        for (u, v) in b.iter().zip(x) {
            assert!((u - v).abs() < 1e-14);
        }
        let mut s = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        let mut b = [1.0, 1.0];
        assert_eq!(
            lu_solve_in_place(&mut s, &mut b, "S").unwrap_err(),
            CtrlError::Singular { what: "S" }
        );
    }
}
