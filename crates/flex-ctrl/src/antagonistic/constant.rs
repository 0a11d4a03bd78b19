//! Dynamic gravity cancellation for antagonistic joints with transmissions of constant but
//! different stiffness (Sect. 6 of 000_daacad520e10b47d.txt, (44–56)), generalised to n
//! joints and m motors: [`AntagonisticConstantCancellation`], the closed form (54–55) for
//! two motors per joint and the m-motor form (56) (corrected, see below).
//!
//! # n-DoF and m motors
//!
//! With τ_e,i = K_i φ_i the matching conditions q ≡ q₀ (link equation (44)) and y ≡ y₀
//! (outputs (50)) are linear in θ: per joint the twin differs by θ_i − θ_i0 = β_i g(q)
//! (and so θ̇_i − θ̇_i0 = β_i ġ, θ̈_i − θ̈_i0 = β_i g̈), where Σ_i K_i β_i = 1 is the link
//! condition and the outputs fix the direction of β. Then (45–46) give exactly
//!
//! ```text
//! τ_i = τ_i0 + β_i (K_i g + D_θ,i ġ + B_i g̈)                                  (54), (56)
//! two motors, y = α₁θ₁ + α₂θ₂ (50):  β₁ = α₂/(K₁α₂ − K₂α₁),  β₂ = −α₁/(K₁α₂ − K₂α₁)   (55)
//! m motors with weights w_i:          β_i = w_i / Σ_j K_j w_j                       (56)
//! ```
//!
//! **Note on the printed (56).** The text prints β_i = α_i/(K_iα_i − Σ_{j≠i} K_jα_j). For
//! m = 2 this is (55) with α₁ and α₂ swapped (the text calls them "discounting factors"
//! there) and satisfies Σ K_iβ_i = 1; for m ≥ 3 it does not (e.g. K_iα_i = 1 for all three motors
//! gives Σ K_iβ_i = −3), so the link would not match the gravity-free one. We implement the
//! form above, which equals (55) for m = 2 with w = (α₂, −α₁), gives the single-motor case
//! (13) for w = e_i and the "natural" static sharing (49) for equal weights. This is
//! checked in `tests/antagonistic_control_constant.rs`.
//!
//! Every `compute` here allocates nothing, never panics, rejects non-finite/mis-sized
//! inputs and never returns NaN/inf.

use alloc::borrow::ToOwned;
use alloc::format;
use alloc::vec;

use flex_dyn::Model;
use nalgebra::DVector;

use crate::antagonistic::AntagonisticState;
use crate::check::{at, check_input, check_output, check_params, check_size, getters, put};
use crate::elastic::state::GravityWork;
use crate::error::{CtrlError, Result};

/// Parameters of n joints each driven by m motors through linear transmissions of constant
/// (possibly different) stiffness (model (44–46) of 000_daacad520e10b47d.txt, n-DoF and m
/// motors): K > 0, B > 0, D_θ ≥ 0 per motor (m·n, motor-major: motor i of joint j at
/// i·n + j) and D_q ≥ 0 per joint (n).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantAntagonisticDrives {
    motors: usize,
    k: DVector<f64>,
    b: DVector<f64>,
    d_q: DVector<f64>,
    d_theta: DVector<f64>,
}

impl ConstantAntagonisticDrives {
    /// Drives of n = `d_q.len()` joints with `motors` motors each; `k`, `b`, `d_theta` have
    /// `motors`·n entries (motor-major).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] for `motors == 0` or a value out of range,
    /// [`CtrlError::DimensionMismatch`] for wrong lengths.
    pub fn new(motors: usize, k: &[f64], b: &[f64], d_q: &[f64], d_theta: &[f64]) -> Result<Self> {
        if motors == 0 {
            return Err(CtrlError::InvalidParameter {
                what: "motors".to_owned(),
                value: 0.0,
                reason: "at least one motor per joint",
            });
        }
        let n = d_q.len();
        check_params("K", k, motors * n, true)?;
        check_params("B", b, motors * n, true)?;
        check_params("D_q", d_q, n, false)?;
        check_params("D_theta", d_theta, motors * n, false)?;
        Ok(Self {
            motors,
            k: DVector::from_column_slice(k),
            b: DVector::from_column_slice(b),
            d_q: DVector::from_column_slice(d_q),
            d_theta: DVector::from_column_slice(d_theta),
        })
    }

    /// Two motors per joint with the same (K₁, K₂, B₁, B₂, D_θ1, D_θ2) on each of `n`
    /// joints (model (44–46)).
    ///
    /// # Errors
    /// As [`ConstantAntagonisticDrives::new`].
    pub fn two_motor_uniform(
        n: usize,
        k: (f64, f64),
        b: (f64, f64),
        d_q: f64,
        d_theta: (f64, f64),
    ) -> Result<Self> {
        let pair = |p: (f64, f64)| {
            let mut v = vec![p.0; n];
            v.extend(core::iter::repeat_n(p.1, n));
            v
        };
        Self::new(2, &pair(k), &pair(b), &vec![d_q; n], &pair(d_theta))
    }

    /// Number of joints n.
    #[must_use]
    pub fn len(&self) -> usize {
        self.d_q.len()
    }

    /// Whether there are no joints.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.d_q.is_empty()
    }

    /// Motors per joint m.
    #[must_use]
    pub const fn motors(&self) -> usize {
        self.motors
    }

    getters! {
        /// Stiffnesses K (m·n, motor-major).
        #[must_use] pub fn stiffness -> DVector<f64> = k;
        /// Motor inertias B (m·n, motor-major).
        #[must_use] pub fn motor_inertia -> DVector<f64> = b;
        /// Link damping D_q (n).
        #[must_use] pub fn link_damping -> DVector<f64> = d_q;
        /// Motor damping D_θ (m·n, motor-major).
        #[must_use] pub fn motor_damping -> DVector<f64> = d_theta;
    }
}

/// Dynamic gravity cancellation for antagonistic joints with constant but different
/// stiffness, eqs. (54–56) of 000_daacad520e10b47d.txt for n joints and m motors per joint:
///
/// ```text
/// τ_i = τ_i0 + τ_ig,   τ_ig = β_i (K_i g(q) + D_θ,i ġ(q) + B_i g̈(q))             (54)
/// ```
///
/// per joint and motor, with the gravity shares β_i (Σ_i K_iβ_i = 1):
///
/// * [`AntagonisticConstantCancellation::new`] — two motors, outputs y = α₁θ₁ + α₂θ₂ (50):
///   β₁ = α₂/(K₁α₂ − K₂α₁), β₂ = −α₁/(K₁α₂ − K₂α₁), i.e. (55). α₁ = 0 gives τ₂g = 0 and
///   τ₁g = (13); α = (−1, 1) gives the natural static sharing (49).
/// * [`AntagonisticConstantCancellation::with_weights`] — m motors, weights w_i:
///   β_i = w_i/Σ_j K_j w_j, the corrected (56) (see the module docs for why the printed
///   denominator only works for m = 2).
///
/// q̈ (for g̈) comes from the link equation (44), n-DoF. The link then moves as the
/// gravity-free robot under τ₀ and the outputs (50) coincide (θ − θ₀ = β g(q)).
#[derive(Debug, Clone)]
pub struct AntagonisticConstantCancellation {
    work: GravityWork,
    drives: ConstantAntagonisticDrives,
    beta: DVector<f64>,
    tau_g: DVector<f64>,
    tau: DVector<f64>,
    /// Kept at zero (τ₀ = 0 for the law traits).
    zeros: DVector<f64>,
}

impl AntagonisticConstantCancellation {
    /// The two-motor law (54–55) with output constants `alpha` of (50) (2n: all α₁, then
    /// all α₂).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] if the drives do not have 2 motors, if an α is not
    /// finite, or if K₁α₂ − K₂α₁ = 0 on a joint (singular decoupling matrix (53));
    /// [`CtrlError::DimensionMismatch`] for sizes not matching the model.
    pub fn new(model: &Model, drives: &ConstantAntagonisticDrives, alpha: &[f64]) -> Result<Self> {
        let n = model.nv();
        check_drives(model, drives)?;
        if drives.motors != 2 {
            #[allow(clippy::cast_precision_loss)]
            let value = drives.motors as f64;
            return Err(CtrlError::InvalidParameter {
                what: "motors".to_owned(),
                value,
                reason: "the law (54-55) needs two motors per joint (use with_weights for m)",
            });
        }
        check_alpha(alpha, 2 * n)?;
        let mut beta = DVector::zeros(2 * n);
        for j in 0..n {
            let k1 = at(drives.k.as_slice(), j, "K")?;
            let k2 = at(drives.k.as_slice(), n + j, "K")?;
            let a1 = at(alpha, j, "alpha")?;
            let a2 = at(alpha, n + j, "alpha")?;
            let det = k1 * a2 - k2 * a1;
            let scale = (k1 * a2).abs() + (k2 * a1).abs();
            if det == 0.0 || det.abs() <= 1e-12 * scale || !det.is_finite() {
                return Err(CtrlError::InvalidParameter {
                    what: format!("alpha of joint {j} (K1*alpha2 - K2*alpha1)"),
                    value: det,
                    reason: "must be nonzero: the decoupling matrix (53) is singular",
                });
            }
            put(beta.as_mut_slice(), j, a2 / det, "beta")?;
            put(beta.as_mut_slice(), n + j, -a1 / det, "beta")?;
        }
        Ok(Self::build(model, drives, beta))
    }

    /// The m-motor law (56) (corrected form β_i = w_i/Σ_j K_j w_j) with weights `weights`
    /// (m·n, motor-major). For m = 2, `weights` = (α₂, −α₁) reproduces (55).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] if a weight is not finite or Σ_j K_j w_j = 0 on a
    /// joint; [`CtrlError::DimensionMismatch`] for sizes not matching the model.
    pub fn with_weights(
        model: &Model,
        drives: &ConstantAntagonisticDrives,
        weights: &[f64],
    ) -> Result<Self> {
        let n = model.nv();
        let m = drives.motors;
        check_drives(model, drives)?;
        check_alpha(weights, m * n)?;
        let mut beta = DVector::zeros(m * n);
        for j in 0..n {
            let (mut den, mut scale) = (0.0, 0.0);
            for i in 0..m {
                let kw = at(drives.k.as_slice(), i * n + j, "K")? * at(weights, i * n + j, "w")?;
                den += kw;
                scale += kw.abs();
            }
            if den == 0.0 || den.abs() <= 1e-12 * scale || !den.is_finite() {
                return Err(CtrlError::InvalidParameter {
                    what: format!("weights of joint {j} (sum of K_i w_i)"),
                    value: den,
                    reason: "must be nonzero: the gravity cannot be shared (56)",
                });
            }
            for i in 0..m {
                let w = at(weights, i * n + j, "w")?;
                put(beta.as_mut_slice(), i * n + j, w / den, "beta")?;
            }
        }
        Ok(Self::build(model, drives, beta))
    }

    fn build(model: &Model, drives: &ConstantAntagonisticDrives, beta: DVector<f64>) -> Self {
        let mn = drives.motors * model.nv();
        Self {
            work: GravityWork::new(model),
            drives: drives.clone(),
            beta,
            tau_g: DVector::zeros(mn),
            tau: DVector::zeros(mn),
            zeros: DVector::zeros(mn),
        }
    }

    /// Number of joints n.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.work.model.nv()
    }

    /// Motors per joint m.
    #[must_use]
    pub fn motors(&self) -> usize {
        self.drives.motors
    }

    /// The gravity shares β (m·n, motor-major): θ − θ₀ = β g(q), Σ_i K_iβ_i = 1 per joint.
    #[must_use]
    pub fn shares(&self) -> &DVector<f64> {
        &self.beta
    }

    /// The motor torques τ = τ₀ + τ_g of (54) (m·n, motor-major) at the measured state `s`
    /// for the gravity-free commands `tau0` (m·n).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] / [`CtrlError::NonFinite`] for bad inputs, errors of
    /// the dynamics, [`CtrlError::NonFinite`] instead of a non-finite output.
    pub fn compute(&mut self, s: &AntagonisticState<'_>, tau0: &[f64]) -> Result<&DVector<f64>> {
        let n = self.nv();
        let m = self.drives.motors;
        s.check(n, m)?;
        check_input("tau0", tau0, m * n)?;
        // Total elastic torque Σ_i K_i(q − θ_i) on each joint (44).
        for j in 0..n {
            let q = at(s.q, j, "q")?;
            let mut t = 0.0;
            for i in 0..m {
                let k = at(self.drives.k.as_slice(), i * n + j, "K")?;
                t += k * (q - at(s.theta, i * n + j, "theta")?);
            }
            put(self.work.tau_link.as_mut_slice(), j, t, "tau_link")?;
        }
        self.work.update(s.q, s.dq, &self.drives.d_q)?;
        let (g, dg, ddg) = (&self.work.data.g, &self.work.data.dg, &self.work.data.ddg);
        for (idx, ((((tg, t), beta), t0), ((k, b), d))) in self
            .tau_g
            .iter_mut()
            .zip(self.tau.iter_mut())
            .zip(self.beta.iter())
            .zip(tau0)
            .zip(
                self.drives
                    .k
                    .iter()
                    .zip(self.drives.b.iter())
                    .zip(self.drives.d_theta.iter()),
            )
            .enumerate()
        {
            let j = idx % n.max(1);
            let gj = at(g.as_slice(), j, "g")?;
            let dgj = at(dg.as_slice(), j, "dg")?;
            let ddgj = at(ddg.as_slice(), j, "ddg")?;
            *tg = beta * (k * gj + d * dgj + b * ddgj);
            *t = t0 + *tg;
        }
        check_output("gravity-cancelling torque", &self.tau_g)?;
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    crate::law::compute_or_zero!(AntagonisticState);

    getters! {
        /// τ_g of (55)/(56) of the last call (m·n, motor-major).
        #[must_use] pub fn gravity_torque -> DVector<f64> = tau_g;
        /// q̈ of the last call (link equation (44), n-DoF).
        #[must_use] pub fn link_acceleration -> DVector<f64> = work.qdd;
        /// g(q) of the last call.
        #[must_use] pub fn gravity -> DVector<f64> = work.data.g;
        /// The drives.
        #[must_use] pub fn drives -> ConstantAntagonisticDrives = drives;
        /// The model.
        #[must_use] pub fn model -> Model = work.model;
    }
}

fn check_drives(model: &Model, drives: &ConstantAntagonisticDrives) -> Result<()> {
    check_size("antagonistic drives", model.nv(), drives.len())
}

fn check_alpha(alpha: &[f64], len: usize) -> Result<()> {
    check_size("alpha", len, alpha.len())?;
    for (i, a) in alpha.iter().enumerate() {
        crate::check::check_param(&format!("alpha[{i}]"), *a, true, "must be finite")?;
    }
    Ok(())
}
