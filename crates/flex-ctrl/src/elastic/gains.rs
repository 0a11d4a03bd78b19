//! Gains of the elastic-joint laws: PD gains K_P, K_D (Sect. 3 of 000_daacad520e10b47d.txt,
//! the 001 slides' regulation and linear-tracking laws) and the gains K₀…K₃ of the
//! linearized error dynamics of feedback linearization (001 slides, "Feedback
//! linearization").

#[cfg(not(feature = "std"))]
use num_traits::Float;

use alloc::format;
use alloc::vec;

use nalgebra::DVector;

use crate::check::{check_elements, check_size};
use crate::error::{CtrlError, Result};

/// Diagonal PD gains K_P, K_D (per joint, each > 0).
#[derive(Debug, Clone, PartialEq)]
pub struct PdGains {
    kp: DVector<f64>,
    kd: DVector<f64>,
}

impl PdGains {
    /// Gains from per-joint values (same length, finite, > 0).
    pub fn new(kp: &[f64], kd: &[f64]) -> Result<Self> {
        check_size("kd", kp.len(), kd.len())?;
        check_elements("K_P", kp, true)?;
        check_elements("K_D", kd, true)?;
        Ok(Self {
            kp: DVector::from_column_slice(kp),
            kd: DVector::from_column_slice(kd),
        })
    }

    /// The same gains on each of `n` joints.
    pub fn uniform(n: usize, kp: f64, kd: f64) -> Result<Self> {
        Self::new(&vec![kp; n], &vec![kd; n])
    }

    /// K_P.
    pub fn kp(&self) -> &DVector<f64> {
        &self.kp
    }

    /// K_D.
    pub fn kd(&self) -> &DVector<f64> {
        &self.kd
    }

    pub(crate) fn check(&self, n: usize) -> Result<()> {
        check_size("gains", n, self.kp.len())
    }
}

/// Gains K₀…K₃ of the linearized error dynamics e⁽⁴⁾ + K₃e⁽³⁾ + K₂ë + K₁ė + K₀e = 0 per joint,
/// checked to make s⁴ + K₃s³ + K₂s² + K₁s + K₀ Hurwitz (Routh–Hurwitz) — or, for drives with
/// spring damping (relative degree 3, 001 slides "Feedback linearization": "third-order
/// decoupled differential relation"), K₀…K₂ of e⁽³⁾ + K₂ë + K₁ė + K₀e = 0
/// ([`FlGains::third_order`], [`FlGains::third_order_from_pole`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FlGains {
    k: [DVector<f64>; 4],
    order: usize,
}

impl FlGains {
    /// Per-joint gains (K₀, K₁, K₂, K₃), each of length n.
    pub fn new(k0: &[f64], k1: &[f64], k2: &[f64], k3: &[f64]) -> Result<Self> {
        let n = k0.len();
        for (what, x) in [("K1", k1), ("K2", k2), ("K3", k3)] {
            check_size(what, n, x.len())?;
        }
        for (i, (((&a0, &a1), &a2), &a3)) in k0.iter().zip(k1).zip(k2).zip(k3).enumerate() {
            let hurwitz = [a0, a1, a2, a3].iter().all(|a| a.is_finite() && *a > 0.0)
                && a3 * a2 > a1
                && a3 * a2 * a1 > a1 * a1 + a3 * a3 * a0;
            if !hurwitz {
                return Err(CtrlError::InvalidParameter {
                    what: format!("feedback-linearization gains of joint {i}"),
                    value: a0,
                    reason: "s⁴ + K₃s³ + K₂s² + K₁s + K₀ is not Hurwitz",
                });
            }
        }
        Ok(Self {
            k: [
                DVector::from_column_slice(k0),
                DVector::from_column_slice(k1),
                DVector::from_column_slice(k2),
                DVector::from_column_slice(k3),
            ],
            order: 4,
        })
    }

    /// Per-joint gains (K₀, K₁, K₂) of the third-order error dynamics
    /// e⁽³⁾ + K₂ë + K₁ė + K₀e = 0 (relative degree 3: drives with spring damping), checked to
    /// make s³ + K₂s² + K₁s + K₀ Hurwitz (all > 0, K₂K₁ > K₀).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], or [`CtrlError::InvalidParameter`] if not Hurwitz.
    pub fn third_order(k0: &[f64], k1: &[f64], k2: &[f64]) -> Result<Self> {
        let n = k0.len();
        for (what, x) in [("K1", k1), ("K2", k2)] {
            check_size(what, n, x.len())?;
        }
        for (i, ((&a0, &a1), &a2)) in k0.iter().zip(k1).zip(k2).enumerate() {
            let hurwitz = [a0, a1, a2].iter().all(|a| a.is_finite() && *a > 0.0) && a2 * a1 > a0;
            if !hurwitz {
                return Err(CtrlError::InvalidParameter {
                    what: format!("third-order feedback-linearization gains of joint {i}"),
                    value: a0,
                    reason: "s³ + K₂s² + K₁s + K₀ is not Hurwitz",
                });
            }
        }
        Ok(Self {
            k: [
                DVector::from_column_slice(k0),
                DVector::from_column_slice(k1),
                DVector::from_column_slice(k2),
                DVector::zeros(n),
            ],
            order: 3,
        })
    }

    /// Third-order gains placing all three poles at s = −λ: (s + λ)³ = s³ + 3λs² + 3λ²s + λ³.
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] unless λ is finite and > 0.
    pub fn third_order_from_pole(n: usize, lambda: f64) -> Result<Self> {
        let l = lambda;
        Self::third_order(
            &vec![l.powi(3); n],
            &vec![3.0 * l * l; n],
            &vec![3.0 * l; n],
        )
    }

    /// The order of the error dynamics these gains make Hurwitz: 4 ([`FlGains::new`],
    /// [`FlGains::from_pole`]) or 3 ([`FlGains::third_order`]).
    pub fn order(&self) -> usize {
        self.order
    }

    /// Gains placing all four poles at s = −λ: (s + λ)⁴ = s⁴ + 4λs³ + 6λ²s² + 4λ³s + λ⁴.
    pub fn from_pole(n: usize, lambda: f64) -> Result<Self> {
        let l = lambda;
        Self::new(
            &vec![l.powi(4); n],
            &vec![4.0 * l.powi(3); n],
            &vec![6.0 * l * l; n],
            &vec![4.0 * l; n],
        )
    }

    /// K₀ … K₃ (K₃ = 0 for third-order gains).
    pub fn gains(&self) -> &[DVector<f64>; 4] {
        &self.k
    }
}
