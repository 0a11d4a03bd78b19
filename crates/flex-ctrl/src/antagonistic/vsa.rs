//! Dynamic gravity cancellation for variable-stiffness antagonistic joints (Sect. 5 of
//! 000_daacad520e10b47d.txt, (31–43)), generalised to n joints: [`VsaCancellation`], law
//! (39) with the target deformations of (40) found by the warm-started
//! [`AntagonisticNewton`] and their rates from the 𝒜⁻¹ formula after (43).
//!
//! # VSA law, n-DoF (derived here; the text states the single-dof (39))
//!
//! Link equation (31) n-DoF: M(q)q̈ + c + g + D_q q̇ + τ_e(φ₁) + τ_e(φ₂) = 0; motors (32–33):
//! B_i θ̈_i + D_θ,i θ̇_i − τ_e(φ_i) = τ_i, φ_i = q − θ_i, all per joint (diagonal); one
//! characteristic τ_e per joint, shared by its two motors (the symmetry assumption of
//! (31–33)); B and D_θ may differ per motor (this costs nothing in the derivation).
//! Matching q ≡ q₀ and σ_t ≡ σ_t0 (σ_t = σ(φ₁) + σ(φ₂), (34)) joint by joint gives
//!
//! ```text
//! τ_e(φ₁₀) + τ_e(φ₂₀) = a₁ = τ_e(φ₁) + τ_e(φ₂) + g_j,   σ(φ₁₀) + σ(φ₂₀) = σ_t    (40)
//! 𝒜₀ (φ̇₁₀, φ̇₂₀) = (σ(φ₁)φ̇₁ + σ(φ₂)φ̇₂ + ġ_j,  σ′(φ₁)φ̇₁ + σ′(φ₂)φ̇₂)            (after (43))
//! 𝒜 ü = 𝒜₀ ü₀ + r,   ü = (θ̈₁, θ̈₂),  ü₀ = (θ̈₁₀, θ̈₂₀)                          (36), (38)
//! r₁ = g̈_j + Σ_i (σ′(φ_i)φ̇_i² − σ′(φ_i0)φ̇_i0²)
//! r₂ = Σ_i (σ′(φ_i) − σ′(φ_i0)) q̈_j + Σ_i (σ″(φ_i)φ̇_i² − σ″(φ_i0)φ̇_i0²)
//! ```
//!
//! with 𝒜 = 𝒜(φ₁, φ₂), 𝒜₀ = 𝒜(φ₁₀, φ₂₀) (rows (σ(φ₁), σ(φ₂)) and (σ′(φ₁), σ′(φ₂))); the
//! q̈ terms of the first row cancel because σ_t = σ_t0. With θ̈_i = (τ_i + τ_e(φ_i) −
//! D_θ,iθ̇_i)/B_i, θ̈_i0 the same with τ_i0, φ_i0, θ̇_i0 = q̇ − φ̇_i0:
//!
//! ```text
//! τ_i = B_i [𝒜⁻¹(𝒜₀ ü₀ + r)]_i + D_θ,i θ̇_i − τ_e(φ_i)                              (39)
//! ```
//!
//! which for B₁ = B₂ = B is exactly the printed (39) (B factored out of ü₀). q̈_j is the
//! full link acceleration (n-DoF), ġ, g̈ come from flex-dyn.
//!
//! Every `compute` here allocates nothing, never panics, rejects non-finite/mis-sized
//! inputs and never returns NaN/inf.

use alloc::vec;
use alloc::vec::Vec;

use flex_dyn::Model;
use nalgebra::DVector;

use crate::antagonistic::AntagonisticState;
use crate::antagonistic::solver::{AntagonisticNewton, MATRIX_A, Mat2, NewtonOptions, solve_mat2};
use crate::check::{at, check_input, check_output, check_size, getters, put};
use crate::elastic::state::{GravityWork, LinkSample};
use crate::error::{CtrlError, Result};
use crate::joints::VsaJoints;
use crate::transmission::{TransmissionEval, eval_at};

/// Dynamic gravity cancellation for n variable-stiffness antagonistic joints: the law (39)
/// of 000_daacad520e10b47d.txt generalised to n joints (derivation in the module docs),
///
/// ```text
/// (τ₁, τ₂) = (D_θθ̇₁ − τ_e(φ₁), D_θθ̇₂ − τ_e(φ₂))
///          + B 𝒜⁻¹(φ₁, φ₂){𝒜(φ₁₀, φ₂₀) ü₀ + r}                                  (39)
/// ```
///
/// per joint, with (φ₁₀, φ₂₀) from (40) solved by a warm-started [`AntagonisticNewton`]
/// per joint (branch chosen at the first call from the measured deformations), their rates
/// from the 𝒜⁻¹ formula after (43) (first entry σ(φ₁)φ̇₁ + σ(φ₂)φ̇₂ + ġ_j), q̈ from the
/// link equation (31) and g̈ from flex-dyn. With the initial matching of Sect. 5 the link
/// moves as the gravity-free VSA robot under τ₀ and the device stiffnesses σ_t coincide.
///
/// Layout: see [`AntagonisticState`] (m = 2); `tau0` and the output have 2n entries, first
/// motors then second motors.
///
/// **Feasibility.** The law imposes σ_t ≡ σ_t0, so the gravity-loaded joint must carry
/// τ_e(φ₁) + τ_e(φ₂) = a₁ − g_j at the stiffness of the gravity-free twin. On the level set
/// σ(φ₁) + σ(φ₂) = σ_t of a symmetric hardening characteristic that sum is largest at the
/// fold φ₁ = φ₂ = φ̄, σ(φ̄) = σ_t/2, where 𝒜 is singular: the cancellation exists only while
/// |a₁ − g_j| < 2τ_e(φ̄). Approaching it the torques grow like 1/det 𝒜 and `compute`
/// returns `Singular`. Example (Sect. 5.1 data, pre-charge ±0.1 rad, σ_t ≈ 230 N·mm/rad):
/// 2τ_e(0.1) = 21 N·mm, so the single link can follow its twin only for
/// |q| < asin(21/245.25) ≈ 0.086 rad (see `tests/antagonistic_control_vsa.rs`).
#[derive(Debug, Clone)]
pub struct VsaCancellation {
    work: GravityWork,
    joints: VsaJoints,
    newton: Vec<AntagonisticNewton>,
    eval: Vec<TransmissionEval>,
    phi0: DVector<f64>,
    dphi0: DVector<f64>,
    sigma_t: DVector<f64>,
    tau: DVector<f64>,
    iterations: Vec<usize>,
    residuals: Vec<f64>,
    /// Kept at zero (τ₀ = 0 for the law traits).
    zeros: DVector<f64>,
}

impl VsaCancellation {
    /// Build the law for `model` with the default [`NewtonOptions`] (at most 50 Newton
    /// iterations per joint and start).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] if `joints.len() != model.nv()`.
    pub fn new(model: &Model, joints: &VsaJoints) -> Result<Self> {
        Self::with_options(model, joints, NewtonOptions::default())
    }

    /// Build the law with explicit Newton options (iteration bound, tolerances) for (40).
    ///
    /// # Errors
    /// As [`VsaCancellation::new`]; [`CtrlError::InvalidParameter`] for a zero iteration
    /// bound or non-finite/negative tolerances.
    pub fn with_options(model: &Model, joints: &VsaJoints, options: NewtonOptions) -> Result<Self> {
        let n = model.nv();
        check_size("VSA joints", n, joints.len())?;
        #[allow(clippy::cast_precision_loss)]
        let iters = options.max_iterations as f64;
        crate::check::check_param(
            "max_iterations",
            iters,
            options.max_iterations > 0,
            "must be > 0",
        )?;
        for (what, v) in [
            ("tolerance", options.tolerance),
            ("singular_tolerance", options.singular_tolerance),
            (
                "solution_singular_tolerance",
                options.solution_singular_tolerance,
            ),
        ] {
            crate::check::check_param(what, v, v >= 0.0, "must be finite and >= 0")?;
        }
        Ok(Self {
            work: GravityWork::new(model),
            joints: joints.clone(),
            newton: vec![AntagonisticNewton::new(options); n],
            eval: vec![TransmissionEval::default(); 2 * n],
            phi0: DVector::zeros(2 * n),
            dphi0: DVector::zeros(2 * n),
            sigma_t: DVector::zeros(n),
            tau: DVector::zeros(2 * n),
            iterations: vec![0; n],
            residuals: vec![0.0; n],
            zeros: DVector::zeros(2 * n),
        })
    }

    /// Number of joints n.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.work.model.nv()
    }

    /// Forget the previous solutions of (40): the next call chooses the branch again from the
    /// measured deformations (as at t = 0).
    pub fn reset(&mut self) {
        for s in &mut self.newton {
            s.reset();
        }
    }

    /// The motor torques (τ₁, τ₂) of (39) (2n, first motors then second motors) at the
    /// measured state `s` (m = 2) for the gravity-free commands `tau0` (2n, same layout).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] / [`CtrlError::NonFinite`] for bad inputs;
    /// [`CtrlError::Singular`]`{ what: "antagonistic matrix A" }` when 𝒜(φ₁, φ₂) is
    /// singular (θ₁ = θ₂; for the cubic also φ₁φ₂ = K/(3K_c)) or 𝒜(φ₁₀, φ₂₀) is, i.e. its
    /// relative determinant is ≤ [`NewtonOptions::solution_singular_tolerance`]; errors of the characteristic and of the
    /// Newton solver ([`CtrlError::NoConvergence`] after the bounded iterations, e.g. when
    /// (40) has no solution); [`CtrlError::NonFinite`] instead of a non-finite output. On
    /// error the previous solutions of (40) are kept for the next warm start.
    pub fn compute(&mut self, s: &AntagonisticState<'_>, tau0: &[f64]) -> Result<&DVector<f64>> {
        let n = self.nv();
        s.check(n, 2)?;
        check_input("tau0", tau0, 2 * n)?;
        // Measured deformations and the singularity of 𝒜(φ₁, φ₂) (θ₁ = θ₂; near it (39)
        // amplifies by 1/det 𝒜, so the relative determinant must exceed
        // `solution_singular_tolerance`, as for 𝒜(φ₁₀, φ₂₀)).
        let opts = self
            .newton
            .first()
            .map(|s| *s.options())
            .unwrap_or_default();
        for j in 0..n {
            let t = self.joints.transmission(j)?;
            let q = at(s.q, j, "q")?;
            let e1 = t.eval(q - at(s.theta, j, "theta")?)?;
            let e2 = t.eval(q - at(s.theta, n + j, "theta")?)?;
            check_nonsingular(&matrix(&e1, &e2), opts.solution_singular_tolerance)?;
            let tau_link = self.work.tau_link.as_mut_slice();
            put(tau_link, j, e1.tau + e2.tau, "tau_link")?;
            if let Some(e) = self.eval.get_mut(j) {
                *e = e1;
            }
            if let Some(e) = self.eval.get_mut(n + j) {
                *e = e2;
            }
        }
        self.work.update(s.q, s.dq, &self.joints.d_q)?;
        for j in 0..n {
            self.joint(s, tau0, j)?;
        }
        check_output("phi0", &self.phi0)?;
        check_output("dphi0", &self.dphi0)?;
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// (40), the rates after (43) and (39) for joint `j`.
    fn joint(&mut self, s: &AntagonisticState<'_>, tau0: &[f64], j: usize) -> Result<()> {
        let n = self.nv();
        let (j1, j2) = (j, n + j);
        let t = self.joints.transmission(j)?;
        let e1 = eval_at(&self.eval, j1)?;
        let e2 = eval_at(&self.eval, j2)?;
        let q = at(s.q, j, "q")?;
        let dq = at(s.dq, j, "dq")?;
        let phi1 = q - at(s.theta, j1, "theta")?;
        let phi2 = q - at(s.theta, j2, "theta")?;
        let dth1 = at(s.dtheta, j1, "dtheta")?;
        let dth2 = at(s.dtheta, j2, "dtheta")?;
        let (dphi1, dphi2) = (dq - dth1, dq - dth2);
        let LinkSample { g, dg, ddg, qdd } = self.work.joint(j)?;
        let b1 = at(self.joints.b.as_slice(), j1, "B")?;
        let b2 = at(self.joints.b.as_slice(), j2, "B")?;
        let d1 = at(self.joints.d_theta.as_slice(), j1, "D_theta")?;
        let d2 = at(self.joints.d_theta.as_slice(), j2, "D_theta")?;
        let t10 = at(tau0, j1, "tau0")?;
        let t20 = at(tau0, j2, "tau0")?;

        // (40), warm started.
        let a1 = e1.tau + e2.tau + g;
        let sigma_t = e1.sigma + e2.sigma;
        let newton = self.newton.get_mut(j).ok_or(CtrlError::DimensionMismatch {
            what: "Newton solvers",
            expected: j + 1,
            got: n,
        })?;
        let sol = newton.solve(&**t, a1, sigma_t, (phi1, phi2))?;
        let e10 = t.eval(sol.phi10)?;
        let e20 = t.eval(sol.phi20)?;
        let a0 = matrix(&e10, &e20);
        let singular = newton.options().singular_tolerance;
        // Rates, formula after (43) (n-DoF first row: + ġ_j).
        let (dphi10, dphi20) = solve_mat2(
            &a0,
            (
                e1.sigma * dphi1 + e2.sigma * dphi2 + dg,
                e1.dsigma * dphi1 + e2.dsigma * dphi2,
            ),
            singular,
            MATRIX_A,
        )?;
        let (dth10, dth20) = (dq - dphi10, dq - dphi20);
        // θ̈₀ of the target from (32–33) with τ₀.
        let u10 = (t10 + e10.tau - d1 * dth10) / b1;
        let u20 = (t20 + e20.tau - d2 * dth20) / b2;
        let sq = |x: f64| x * x;
        let r1 = ddg + e1.dsigma * sq(dphi1) + e2.dsigma * sq(dphi2)
            - e10.dsigma * sq(dphi10)
            - e20.dsigma * sq(dphi20);
        let r2 = (e1.dsigma + e2.dsigma - e10.dsigma - e20.dsigma) * qdd
            + e1.ddsigma * sq(dphi1)
            + e2.ddsigma * sq(dphi2)
            - e10.ddsigma * sq(dphi10)
            - e20.ddsigma * sq(dphi20);
        let rhs = (
            a0[0][0] * u10 + a0[0][1] * u20 + r1,
            a0[1][0] * u10 + a0[1][1] * u20 + r2,
        );
        // (39): θ̈ = 𝒜⁻¹(𝒜₀θ̈₀ + r), τ_i = B_i θ̈_i + D_θ,i θ̇_i − τ_e(φ_i).
        let (u1, u2) = solve_mat2(&matrix(&e1, &e2), rhs, singular, MATRIX_A)?;
        let tau = self.tau.as_mut_slice();
        put(tau, j1, b1 * u1 + d1 * dth1 - e1.tau, "tau")?;
        put(tau, j2, b2 * u2 + d2 * dth2 - e2.tau, "tau")?;
        put(self.phi0.as_mut_slice(), j1, sol.phi10, "phi0")?;
        put(self.phi0.as_mut_slice(), j2, sol.phi20, "phi0")?;
        put(self.dphi0.as_mut_slice(), j1, dphi10, "dphi0")?;
        put(self.dphi0.as_mut_slice(), j2, dphi20, "dphi0")?;
        put(self.sigma_t.as_mut_slice(), j, sigma_t, "sigma_t")?;
        if let Some(x) = self.iterations.get_mut(j) {
            *x = sol.iterations;
        }
        if let Some(x) = self.residuals.get_mut(j) {
            *x = sol.residual;
        }
        Ok(())
    }

    crate::law::compute_or_zero!(AntagonisticState);

    getters! {
        /// The target deformations (φ₁₀, φ₂₀) of (40) of the last call (2n: all φ₁₀, then all
        /// φ₂₀); θ_i0 = q − φ_i0.
        #[must_use] pub fn phi0 -> DVector<f64> = phi0;
        /// Their rates (φ̇₁₀, φ̇₂₀) (formula after (43)) of the last call (2n, same layout);
        /// θ̇_i0 = q̇ − φ̇_i0.
        #[must_use] pub fn dphi0 -> DVector<f64> = dphi0;
        /// The device stiffness σ_t = σ(φ₁) + σ(φ₂) (34) per joint at the last call (n).
        #[must_use] pub fn device_stiffness -> DVector<f64> = sigma_t;
        /// Newton iterations spent on (40) per joint at the last call (n), for logging.
        #[must_use] pub fn iterations -> [usize] = iterations;
        /// Residual norm of (40) per joint at the last call (n), for logging.
        #[must_use] pub fn residuals -> [f64] = residuals;
        /// The per-joint warm-started solvers (statistics: `mean_iterations`, `solves`, …).
        #[must_use] pub fn solvers -> [AntagonisticNewton] = newton;
    }

    /// Mean Newton iterations per joint solve since construction, over all joints.
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn mean_iterations(&self) -> f64 {
        let (mut it, mut solves) = (0.0, 0u64);
        for s in &self.newton {
            it += s.mean_iterations() * s.solves() as f64;
            solves += s.solves();
        }
        if solves == 0 { 0.0 } else { it / solves as f64 }
    }

    getters! {
        /// q̈ of the last call (link equation (31), n-DoF).
        #[must_use] pub fn link_acceleration -> DVector<f64> = work.qdd;
        /// g(q) of the last call.
        #[must_use] pub fn gravity -> DVector<f64> = work.data.g;
        /// The joint parameters.
        #[must_use] pub fn joints -> VsaJoints = joints;
        /// The model.
        #[must_use] pub fn model -> Model = work.model;
    }
}

/// 𝒜(φ₁, φ₂) of Sect. 5 from two evaluations.
fn matrix(e1: &TransmissionEval, e2: &TransmissionEval) -> Mat2 {
    [[e1.sigma, e2.sigma], [e1.dsigma, e2.dsigma]]
}

/// `Singular` when |det 𝒜| ≤ tol·(|σ₁σ′₂| + |σ₂σ′₁|) (includes θ₁ = θ₂ and σ′ ≡ 0).
fn check_nonsingular(a: &Mat2, tol: f64) -> Result<()> {
    let [[p, q], [r, s]] = *a;
    let det = p * s - q * r;
    let scale = (p * s).abs() + (q * r).abs();
    if det == 0.0 || det.abs() <= tol * scale || !det.is_finite() {
        Err(CtrlError::Singular { what: MATRIX_A })
    } else {
        Ok(())
    }
}
