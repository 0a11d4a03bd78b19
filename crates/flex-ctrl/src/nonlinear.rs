//! Joints with nonlinear flexibility (Sect. 4 of 000_daacad520e10b47d.txt), generalised to
//! n joints: dynamic gravity cancellation (26) with the target deformation φ₀ of (28) and its
//! rate φ̇₀ of (30).
//!
//! # Model
//!
//! The text writes the single-link model (22–23); for n joints with diagonal (per-joint)
//! flexibility τ_e(φ) = (τ_e,1(φ₁), …, τ_e,n(φₙ)), motor inertia B and damping D_q, D_θ:
//!
//! ```text
//! M(q)q̈ + c(q, q̇) + g(q) + D_q q̇ + τ_e(φ) = 0          (22), n-DoF
//! B θ̈ + D_θ θ̇ − τ_e(φ) = τ                               (23), n-DoF,   φ = q − θ
//! ```
//!
//! and the gravity-free target (24–25) is the same with g ≡ 0 and every variable labelled 0.
//!
//! # The n-DoF law (derived here; the text states only the single-dof (26))
//!
//! Imposing q ≡ q₀ (so q, q̇, q̈, q⁽³⁾, q⁽⁴⁾ agree and so do M(q)q̈ + c + D_q q̇ and all its
//! time derivatives), the link equations give, **joint by joint** because τ_e is diagonal,
//!
//! ```text
//! τ_e(φ₀) = g(q) + τ_e(φ)                              (28)  ⇒ φ₀
//! σ(φ₀)φ̇₀ = σ(φ)φ̇ + ġ                                 (30)  ⇒ φ̇₀,  θ̇₀ = q̇ − φ̇₀
//! σ′(φ₀)φ̇₀² + σ(φ₀)φ̈₀ = σ′(φ)φ̇² + σ(φ)φ̈ + g̈            (second derivative of (28))
//! ```
//!
//! with φ̈ = q̈ − θ̈, θ̈ = B⁻¹(τ + τ_e(φ) − D_θθ̇) from (23) and the same for the target with
//! τ₀. Solving the last line for τ (scalars per joint, σ = σ(φ), σ₀ = σ(φ₀)):
//!
//! ```text
//! τ = D_θθ̇ − τ_e(φ) + B q̈ (σ − σ₀)/σ + (σ₀/σ)(τ₀ + τ_e(φ₀) − D_θθ̇₀)
//!       + (B/σ)(σ′(φ)φ̇² − σ′(φ₀)φ̇₀²) + (B/σ) g̈
//!   = τ_g + α_g τ₀,        α_g = σ(φ₀)/σ(φ)                              (26), n-DoF
//! ```
//!
//! where q̈ is the full link acceleration from (22) (n-DoF: M⁻¹(−c − g − D_q q̇ − τ_e(φ))) and
//! ġ, g̈ = ∂g/∂q q̈ + q̇ᵀ∂²g/∂q²q̇ come from the O(n) gravity recursion of flex-dyn.
//! Substituting (28), (30) and, for a single link, τ_e(φ) = −Mq̈ − D_q q̇ − g, this is
//! **exactly the printed (26)**:
//!
//! ```text
//! τ = g + (D_θ/σ)ġ + (B/σ)g̈ + ((σ − σ₀)/σ)((B + M)q̈ + (D_q + D_θ)q̇)
//!       + (B/σ)(σ′(φ)φ̇² − σ′(φ₀)φ̇₀²) + (σ₀/σ)τ₀
//! ```
//!
//! For n joints "M q̈" in that form becomes the j-th entry of M(q)q̈ + c(q, q̇). For σ ≡ K
//! (σ′ ≡ 0, σ₀ = σ) it reduces to (12–13). Both facts are checked in
//! `tests/nonlinear_cancellation.rs`, where the defining property (q̈, q⁽³⁾, q⁽⁴⁾ of the
//! gravity-loaded plant under τ equal those of the gravity-free plant at the matched state
//! θ₀ = q − φ₀, θ̇₀ = q̇ − φ̇₀ under τ₀) is verified by finite differences of the plant
//! equations.
//!
//! Notes on the machine-extracted text: the printed (25) reads "Bθ₀ + D_θθ₀" and should read
//! Bθ̈₀ + D_θθ̇₀; the factor below (26) is named α_q in one place and α_g in (26) (same
//! quantity); in (28) "∂U_e/∂q" and "∂τ_e/∂q" are derivatives with respect to φ (equal
//! because φ = q − θ). The formulas above were re-derived, not copied.
//!
//! # Transmissions
//!
//! Each joint owns its characteristic as a [`SharedTransmission`]
//! (`Arc<dyn Transmission + Send + Sync>`): joints may mix [`crate::Cubic`],
//! [`crate::Linear`], [`crate::VsaII`] or any user [`crate::Characteristic`]; the controller
//! stays `Clone + Send + Sync`, and one dynamic call per joint and step costs a few ns.
//! φ₀ is the closed-form real root for [`crate::Cubic`] (the formula after (29)) and
//! [`crate::Linear`], and the safeguarded Newton iteration of [`solve_deformation`]
//! otherwise, warm-started from the previous φ₀ of the same joint.

use alloc::vec;
use alloc::vec::Vec;

use flex_dyn::Model;
use nalgebra::DVector;

use crate::check::{at, check_input, check_output, check_size, getters, put};
use crate::elastic::ElasticState;
use crate::elastic::state::{GravityWork, LinkSample};
use crate::error::{CtrlError, Result};
pub use crate::joints::{NonlinearJoints, SharedTransmission};
use crate::transmission::{TransmissionEval, eval_at, solve_deformation};

/// Dynamic gravity cancellation for n joints with nonlinear flexibility: eq. (26) of
/// 000_daacad520e10b47d.txt generalised to n joints (derivation in the module docs),
///
/// ```text
/// τ = D_θθ̇ − τ_e(φ) + B q̈ (σ − σ₀)/σ + (σ₀/σ)(τ₀ + τ_e(φ₀) − D_θθ̇₀)
///       + (B/σ)(σ′(φ)φ̇² − σ′(φ₀)φ̇₀²) + (B/σ) g̈  =  τ_g + α_g τ₀        (26)
/// ```
///
/// per joint, with φ₀ from (28) τ_e(φ₀) = g(q) + τ_e(φ), φ̇₀ from (30)
/// σ(φ₀)φ̇₀ = σ(φ)φ̇ + ġ, θ̇₀ = q̇ − φ̇₀, q̈ from the link equation (22) and ġ, g̈ from the
/// O(n) gravity recursion. With the initial matching (27), the link moves as the gravity-free
/// robot (24–25) driven by τ₀.
///
/// Built once ([`NonlinearCancellation::new`]); [`NonlinearCancellation::compute`] allocates
/// nothing, never panics, rejects non-finite/mis-sized inputs and never returns NaN/inf.
#[derive(Debug, Clone)]
pub struct NonlinearCancellation {
    work: GravityWork,
    joints: NonlinearJoints,
    eval: Vec<TransmissionEval>,
    phi0: DVector<f64>,
    dphi0: DVector<f64>,
    alpha_g: DVector<f64>,
    tau_g: DVector<f64>,
    tau: DVector<f64>,
    iterations: Vec<usize>,
    warm: bool,
    /// Kept at zero (τ₀ = 0 for [`crate::ElasticLaw`]).
    zeros: DVector<f64>,
}

impl NonlinearCancellation {
    /// Build the law for `model` with one set of joint parameters per joint.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] if `joints.len() != model.nv()`.
    pub fn new(model: &Model, joints: &NonlinearJoints) -> Result<Self> {
        let n = model.nv();
        check_size("nonlinear joints", n, joints.len())?;
        Ok(Self {
            work: GravityWork::new(model),
            joints: joints.clone(),
            eval: vec![TransmissionEval::default(); n],
            phi0: DVector::zeros(n),
            dphi0: DVector::zeros(n),
            alpha_g: DVector::zeros(n),
            tau_g: DVector::zeros(n),
            tau: DVector::zeros(n),
            iterations: vec![0; n],
            warm: false,
            zeros: DVector::zeros(n),
        })
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.work.model.nv()
    }

    /// Forget the previous φ₀ (the next Newton solve starts from the measured φ).
    pub fn reset(&mut self) {
        self.warm = false;
    }

    /// The motor torque τ of (26) (n-DoF) at the measured state `s` (q, θ, q̇, θ̇, each n)
    /// for the gravity-free command `tau0` (n): the link then moves as the gravity-free
    /// robot (24–25) under τ₀.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] / [`CtrlError::NonFinite`] for bad inputs; errors of
    /// the characteristic ([`CtrlError::OutOfDomain`]), of [`solve_deformation`]
    /// ([`CtrlError::NoConvergence`]) and of the dynamics; [`CtrlError::Singular`] if
    /// σ(φ) or σ(φ₀) vanishes; [`CtrlError::NonFinite`] instead of a non-finite output.
    pub fn compute(&mut self, s: &ElasticState<'_>, tau0: &[f64]) -> Result<&DVector<f64>> {
        let n = self.nv();
        s.check(n)?;
        check_input("tau0", tau0, n)?;
        // Measured deformations φ = q − θ and τ_e, σ, σ′ there.
        for (((e, t), q), th) in self
            .eval
            .iter_mut()
            .zip(&self.joints.transmissions)
            .zip(s.q)
            .zip(s.theta)
        {
            *e = t.eval(q - th)?;
        }
        for (tl, e) in self.work.tau_link.as_mut_slice().iter_mut().zip(&self.eval) {
            *tl = e.tau;
        }
        // q̈ from (22), then g, ġ, g̈ along (q, q̇, q̈).
        self.work.update(s.q, s.dq, &self.joints.d_q)?;
        for i in 0..n {
            self.joint(s, tau0, i)?;
        }
        check_output("phi0", &self.phi0)?;
        check_output("dphi0", &self.dphi0)?;
        check_output("alpha_g", &self.alpha_g)?;
        check_output("gravity-cancelling torque", &self.tau_g)?;
        check_output("torque", &self.tau)?;
        self.warm = true;
        Ok(&self.tau)
    }

    /// Eqs. (28), (30) and (26) for joint `i` (q̈ and g, ġ, g̈ already computed).
    fn joint(&mut self, s: &ElasticState<'_>, tau0: &[f64], i: usize) -> Result<()> {
        let t = self.joints.transmission(i)?;
        let e = eval_at(&self.eval, i)?;
        let q = at(s.q, i, "q")?;
        let th = at(s.theta, i, "theta")?;
        let dq = at(s.dq, i, "dq")?;
        let dth = at(s.dtheta, i, "dtheta")?;
        let t0 = at(tau0, i, "tau0")?;
        let LinkSample { g, dg, ddg, qdd } = self.work.joint(i)?;
        let b = at(self.joints.b.as_slice(), i, "B")?;
        let d_theta = at(self.joints.d_theta.as_slice(), i, "D_theta")?;
        let phi = q - th;
        // (28): τ_e(φ₀) = g(q) + τ_e(φ), warm-started from the previous φ₀.
        let guess = if self.warm {
            at(self.phi0.as_slice(), i, "phi0")?
        } else {
            phi
        };
        let (phi0, iterations) = solve_deformation(&**t, g + e.tau, guess)?;
        let e0 = t.eval(phi0)?;
        if e.sigma == 0.0 {
            return Err(CtrlError::Singular {
                what: "stiffness sigma(phi)",
            });
        }
        if e0.sigma == 0.0 {
            return Err(CtrlError::Singular {
                what: "stiffness sigma(phi0)",
            });
        }
        // (30): σ(φ₀)φ̇₀ = σ(φ)φ̇ + ġ.
        let dphi = dq - dth;
        let dphi0 = (e.sigma * dphi + dg) / e0.sigma;
        let dtheta0 = dq - dphi0;
        let alpha = e0.sigma / e.sigma;
        let bs = b / e.sigma;
        // (26), n-DoF form (module docs).
        let tau_g = d_theta * dth - e.tau
            + b * qdd * (e.sigma - e0.sigma) / e.sigma
            + alpha * (e0.tau - d_theta * dtheta0)
            + bs * (e.dsigma * dphi * dphi - e0.dsigma * dphi0 * dphi0)
            + bs * ddg;
        put(self.phi0.as_mut_slice(), i, phi0, "phi0")?;
        put(self.dphi0.as_mut_slice(), i, dphi0, "dphi0")?;
        put(self.alpha_g.as_mut_slice(), i, alpha, "alpha_g")?;
        put(self.tau_g.as_mut_slice(), i, tau_g, "tau_g")?;
        put(self.tau.as_mut_slice(), i, tau_g + alpha * t0, "tau")?;
        if let Some(it) = self.iterations.get_mut(i) {
            *it = iterations;
        }
        Ok(())
    }

    crate::law::compute_or_zero!(ElasticState);

    getters! {
        /// The scaling α_g = σ(φ₀)/σ(φ) of τ₀ in (26) (per joint), of the last call.
        #[must_use] pub fn alpha_g -> DVector<f64> = alpha_g;
        /// τ_g of (26), τ = τ_g + α_g τ₀, of the last call.
        #[must_use] pub fn gravity_torque -> DVector<f64> = tau_g;
        /// The gravity-free target deformations φ₀ of (28) of the last call
        /// (θ₀ = q − φ₀).
        #[must_use] pub fn phi0 -> DVector<f64> = phi0;
        /// Their rates φ̇₀ of (30) of the last call (θ̇₀ = q̇ − φ̇₀).
        #[must_use] pub fn dphi0 -> DVector<f64> = dphi0;
        /// Newton iterations spent on (28) per joint in the last call (0 for closed forms).
        #[must_use] pub fn iterations -> [usize] = iterations;
        /// q̈ of the last call (from the link equation (22)).
        #[must_use] pub fn link_acceleration -> DVector<f64> = work.qdd;
        /// g(q) of the last call.
        #[must_use] pub fn gravity -> DVector<f64> = work.data.g;
        /// ġ of the last call.
        #[must_use] pub fn gravity_rate -> DVector<f64> = work.data.dg;
        /// g̈ of the last call.
        #[must_use] pub fn gravity_acceleration -> DVector<f64> = work.data.ddg;
        /// The joint parameters.
        #[must_use] pub fn joints -> NonlinearJoints = joints;
        /// The model.
        #[must_use] pub fn model -> Model = work.model;
    }
}
