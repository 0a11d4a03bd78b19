//! Dynamic gravity cancellation for joints with antagonistic actuation (Sects. 5 and 6 of
//! 000_daacad520e10b47d.txt), generalised to n joints:
//!
//! * [`VsaCancellation`] — variable-stiffness antagonistic joints (31–43): law (39) with the
//!   target deformations of (40) found by the warm-started [`AntagonisticNewton`] and their
//!   rates from the 𝒜⁻¹ formula after (43);
//! * [`AntagonisticConstantCancellation`] — antagonistic transmissions of constant but
//!   different stiffness (44–56): the closed form (54–55) for two motors per joint, and the
//!   m-motor form (56) (corrected, see below).
//!
//! # State layout (DESIGN §6)
//!
//! [`AntagonisticState`]: q, q̇ have n entries (one per joint); θ, θ̇ have m·n entries,
//! **all first motors, then all second motors** (…): motor i of joint j is entry i·n + j.
//! The inputs τ₀ and the output torques use the same layout. For the VSA law m = 2.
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
//! # Constant stiffness, n-DoF and m motors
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

use std::sync::Arc;

use flex_dyn::{Data, Model, gravity_derivatives};
use nalgebra::DVector;

use crate::antagonistic::{AntagonisticNewton, MATRIX_A, Mat2, NewtonOptions, solve_mat2};
use crate::elastic::{check_input, check_output};
use crate::error::{CtrlError, Result};
use crate::nonlinear::{SharedTransmission, at, check_params, link_acceleration, put};
use crate::transmission::{Transmission, TransmissionEval};

/// The measured state of n antagonistic joints with m motors each (Sects. 5–6 of
/// 000_daacad520e10b47d.txt): link q, q̇ (n each), motors θ, θ̇ (m·n each, all first motors,
/// then all second motors, …; motor i of joint j at i·n + j).
#[derive(Debug, Clone, Copy)]
pub struct AntagonisticState<'a> {
    /// Link positions q (n).
    pub q: &'a [f64],
    /// Motor positions θ (m·n, motor-major).
    pub theta: &'a [f64],
    /// Link velocities q̇ (n).
    pub dq: &'a [f64],
    /// Motor velocities θ̇ (m·n, motor-major).
    pub dtheta: &'a [f64],
}

impl AntagonisticState<'_> {
    /// Check sizes (n joints, m motors per joint) and finiteness.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] or [`CtrlError::NonFinite`].
    pub fn check(&self, n: usize, m: usize) -> Result<()> {
        check_input("q", self.q, n)?;
        check_input("theta", self.theta, m * n)?;
        check_input("dq", self.dq, n)?;
        check_input("dtheta", self.dtheta, m * n)
    }
}

// ---------------------------------------------------------------------------------------
// Variable stiffness (Sect. 5)
// ---------------------------------------------------------------------------------------

/// Parameters of n variable-stiffness antagonistic joints (model (31–33) of
/// 000_daacad520e10b47d.txt, n-DoF): one characteristic τ_e per joint (both motors of a
/// joint act through the same characteristic, as in (31–33)), motor inertias B > 0 and motor
/// damping D_θ ≥ 0 per motor (2n, first motors then second motors), link damping D_q ≥ 0
/// per joint (n).
#[derive(Clone)]
pub struct VsaJoints {
    transmissions: Vec<SharedTransmission>,
    b: DVector<f64>,
    d_q: DVector<f64>,
    d_theta: DVector<f64>,
}

impl core::fmt::Debug for VsaJoints {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("VsaJoints")
            .field(
                "transmissions",
                &self
                    .transmissions
                    .iter()
                    .map(|t| t.name())
                    .collect::<Vec<_>>(),
            )
            .field("b", &self.b.as_slice())
            .field("d_q", &self.d_q.as_slice())
            .field("d_theta", &self.d_theta.as_slice())
            .finish()
    }
}

impl VsaJoints {
    /// n joints from one characteristic per joint, `b` and `d_theta` (2n, first motors then
    /// second motors) and `d_q` (n).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] for wrong lengths, [`CtrlError::InvalidParameter`]
    /// unless B > 0 and D ≥ 0, all finite.
    pub fn new(
        transmissions: Vec<SharedTransmission>,
        b: &[f64],
        d_q: &[f64],
        d_theta: &[f64],
    ) -> Result<Self> {
        let n = transmissions.len();
        check_params("B", b, 2 * n, true)?;
        check_params("D_q", d_q, n, false)?;
        check_params("D_theta", d_theta, 2 * n, false)?;
        Ok(Self {
            transmissions,
            b: DVector::from_column_slice(b),
            d_q: DVector::from_column_slice(d_q),
            d_theta: DVector::from_column_slice(d_theta),
        })
    }

    /// `n` identical joints (same characteristic, B and D_θ for both motors, D_q), the
    /// symmetric set-up of (31–33).
    ///
    /// # Errors
    /// As [`VsaJoints::new`].
    pub fn uniform<T: Transmission + Send + Sync + 'static>(
        n: usize,
        transmission: T,
        b: f64,
        d_q: f64,
        d_theta: f64,
    ) -> Result<Self> {
        let t: SharedTransmission = Arc::new(transmission);
        Self::new(
            vec![t; n],
            &vec![b; 2 * n],
            &vec![d_q; n],
            &vec![d_theta; 2 * n],
        )
    }

    /// Number of joints n.
    #[must_use]
    pub fn len(&self) -> usize {
        self.transmissions.len()
    }

    /// Whether there are no joints.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.transmissions.is_empty()
    }

    /// The characteristics (n).
    #[must_use]
    pub fn transmissions(&self) -> &[SharedTransmission] {
        &self.transmissions
    }

    /// Motor inertias (2n, motor-major).
    #[must_use]
    pub fn motor_inertia(&self) -> &DVector<f64> {
        &self.b
    }

    /// Link damping (n).
    #[must_use]
    pub fn link_damping(&self) -> &DVector<f64> {
        &self.d_q
    }

    /// Motor damping (2n, motor-major).
    #[must_use]
    pub fn motor_damping(&self) -> &DVector<f64> {
        &self.d_theta
    }
}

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
    model: Model,
    joints: VsaJoints,
    data: Data,
    newton: Vec<AntagonisticNewton>,
    eval: Vec<TransmissionEval>,
    tau_link: DVector<f64>,
    qdd: DVector<f64>,
    phi0: DVector<f64>,
    dphi0: DVector<f64>,
    sigma_t: DVector<f64>,
    tau: DVector<f64>,
    iterations: Vec<usize>,
    residuals: Vec<f64>,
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
        if joints.len() != n {
            return Err(CtrlError::DimensionMismatch {
                what: "VSA joints",
                expected: n,
                got: joints.len(),
            });
        }
        #[allow(clippy::cast_precision_loss)]
        let iters = options.max_iterations as f64;
        crate::transmission::check_param(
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
            crate::transmission::check_param(what, v, v >= 0.0, "must be finite and >= 0")?;
        }
        Ok(Self {
            model: model.clone(),
            joints: joints.clone(),
            data: Data::new(model),
            newton: vec![AntagonisticNewton::new(options); n],
            eval: vec![TransmissionEval::default(); 2 * n],
            tau_link: DVector::zeros(n),
            qdd: DVector::zeros(n),
            phi0: DVector::zeros(2 * n),
            dphi0: DVector::zeros(2 * n),
            sigma_t: DVector::zeros(n),
            tau: DVector::zeros(2 * n),
            iterations: vec![0; n],
            residuals: vec![0.0; n],
        })
    }

    /// Number of joints n.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.model.nv()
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
            let t = transmission(&self.joints.transmissions, j)?;
            let q = at(s.q, j, "q")?;
            let e1 = t.eval(q - at(s.theta, j, "theta")?)?;
            let e2 = t.eval(q - at(s.theta, n + j, "theta")?)?;
            check_nonsingular(&matrix(&e1, &e2), opts.solution_singular_tolerance)?;
            put(self.tau_link.as_mut_slice(), j, e1.tau + e2.tau, "tau_link")?;
            if let Some(e) = self.eval.get_mut(j) {
                *e = e1;
            }
            if let Some(e) = self.eval.get_mut(n + j) {
                *e = e2;
            }
        }
        link_acceleration(
            &self.model,
            &mut self.data,
            s.q,
            s.dq,
            &self.joints.d_q,
            &self.tau_link,
            &mut self.qdd,
        )?;
        gravity_derivatives(&self.model, &mut self.data, s.q, s.dq, self.qdd.as_slice())?;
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
        let t = transmission(&self.joints.transmissions, j)?;
        let e1 = eval_at(&self.eval, j1)?;
        let e2 = eval_at(&self.eval, j2)?;
        let q = at(s.q, j, "q")?;
        let dq = at(s.dq, j, "dq")?;
        let phi1 = q - at(s.theta, j1, "theta")?;
        let phi2 = q - at(s.theta, j2, "theta")?;
        let dth1 = at(s.dtheta, j1, "dtheta")?;
        let dth2 = at(s.dtheta, j2, "dtheta")?;
        let (dphi1, dphi2) = (dq - dth1, dq - dth2);
        let g = at(self.data.g.as_slice(), j, "g")?;
        let dg = at(self.data.dg.as_slice(), j, "dg")?;
        let ddg = at(self.data.ddg.as_slice(), j, "ddg")?;
        let qdd = at(self.qdd.as_slice(), j, "qdd")?;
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
        put(
            self.tau.as_mut_slice(),
            j1,
            b1 * u1 + d1 * dth1 - e1.tau,
            "tau",
        )?;
        put(
            self.tau.as_mut_slice(),
            j2,
            b2 * u2 + d2 * dth2 - e2.tau,
            "tau",
        )?;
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

    /// The target deformations (φ₁₀, φ₂₀) of (40) of the last call (2n: all φ₁₀, then all
    /// φ₂₀); θ_i0 = q − φ_i0.
    #[must_use]
    pub fn phi0(&self) -> &DVector<f64> {
        &self.phi0
    }

    /// Their rates (φ̇₁₀, φ̇₂₀) (formula after (43)) of the last call (2n, same layout);
    /// θ̇_i0 = q̇ − φ̇_i0.
    #[must_use]
    pub fn dphi0(&self) -> &DVector<f64> {
        &self.dphi0
    }

    /// The device stiffness σ_t = σ(φ₁) + σ(φ₂) (34) per joint at the last call (n).
    #[must_use]
    pub fn device_stiffness(&self) -> &DVector<f64> {
        &self.sigma_t
    }

    /// Newton iterations spent on (40) per joint at the last call (n), for logging.
    #[must_use]
    pub fn iterations(&self) -> &[usize] {
        &self.iterations
    }

    /// Residual norm of (40) per joint at the last call (n), for logging.
    #[must_use]
    pub fn residuals(&self) -> &[f64] {
        &self.residuals
    }

    /// The per-joint warm-started solvers (statistics: `mean_iterations`, `solves`, …).
    #[must_use]
    pub fn solvers(&self) -> &[AntagonisticNewton] {
        &self.newton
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

    /// q̈ of the last call (link equation (31), n-DoF).
    #[must_use]
    pub fn link_acceleration(&self) -> &DVector<f64> {
        &self.qdd
    }

    /// g(q) of the last call.
    #[must_use]
    pub fn gravity(&self) -> &DVector<f64> {
        &self.data.g
    }

    /// The joint parameters.
    #[must_use]
    pub fn joints(&self) -> &VsaJoints {
        &self.joints
    }

    /// The model.
    #[must_use]
    pub fn model(&self) -> &Model {
        &self.model
    }
}

fn transmission(ts: &[SharedTransmission], j: usize) -> Result<&SharedTransmission> {
    ts.get(j).ok_or(CtrlError::DimensionMismatch {
        what: "transmissions",
        expected: j + 1,
        got: ts.len(),
    })
}

fn eval_at(e: &[TransmissionEval], i: usize) -> Result<TransmissionEval> {
    e.get(i).copied().ok_or(CtrlError::DimensionMismatch {
        what: "evaluations",
        expected: i + 1,
        got: e.len(),
    })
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

// ---------------------------------------------------------------------------------------
// Constant but different stiffness (Sect. 6)
// ---------------------------------------------------------------------------------------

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
            v.extend(std::iter::repeat_n(p.1, n));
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

    /// Stiffnesses K (m·n, motor-major).
    #[must_use]
    pub fn stiffness(&self) -> &DVector<f64> {
        &self.k
    }

    /// Motor inertias B (m·n, motor-major).
    #[must_use]
    pub fn motor_inertia(&self) -> &DVector<f64> {
        &self.b
    }

    /// Link damping D_q (n).
    #[must_use]
    pub fn link_damping(&self) -> &DVector<f64> {
        &self.d_q
    }

    /// Motor damping D_θ (m·n, motor-major).
    #[must_use]
    pub fn motor_damping(&self) -> &DVector<f64> {
        &self.d_theta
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
    model: Model,
    drives: ConstantAntagonisticDrives,
    beta: DVector<f64>,
    data: Data,
    tau_link: DVector<f64>,
    qdd: DVector<f64>,
    tau_g: DVector<f64>,
    tau: DVector<f64>,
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
        let n = model.nv();
        let mn = drives.motors * n;
        Self {
            model: model.clone(),
            drives: drives.clone(),
            beta,
            data: Data::new(model),
            tau_link: DVector::zeros(n),
            qdd: DVector::zeros(n),
            tau_g: DVector::zeros(mn),
            tau: DVector::zeros(mn),
        }
    }

    /// Number of joints n.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.model.nv()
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
            put(self.tau_link.as_mut_slice(), j, t, "tau_link")?;
        }
        link_acceleration(
            &self.model,
            &mut self.data,
            s.q,
            s.dq,
            &self.drives.d_q,
            &self.tau_link,
            &mut self.qdd,
        )?;
        let (g, dg, ddg) =
            gravity_derivatives(&self.model, &mut self.data, s.q, s.dq, self.qdd.as_slice())?;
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

    /// τ_g of (55)/(56) of the last call (m·n, motor-major).
    #[must_use]
    pub fn gravity_torque(&self) -> &DVector<f64> {
        &self.tau_g
    }

    /// q̈ of the last call (link equation (44), n-DoF).
    #[must_use]
    pub fn link_acceleration(&self) -> &DVector<f64> {
        &self.qdd
    }

    /// g(q) of the last call.
    #[must_use]
    pub fn gravity(&self) -> &DVector<f64> {
        &self.data.g
    }

    /// The drives.
    #[must_use]
    pub fn drives(&self) -> &ConstantAntagonisticDrives {
        &self.drives
    }

    /// The model.
    #[must_use]
    pub fn model(&self) -> &Model {
        &self.model
    }
}

fn check_drives(model: &Model, drives: &ConstantAntagonisticDrives) -> Result<()> {
    if drives.len() != model.nv() {
        return Err(CtrlError::DimensionMismatch {
            what: "antagonistic drives",
            expected: model.nv(),
            got: drives.len(),
        });
    }
    Ok(())
}

fn check_alpha(alpha: &[f64], len: usize) -> Result<()> {
    if alpha.len() != len {
        return Err(CtrlError::DimensionMismatch {
            what: "alpha",
            expected: len,
            got: alpha.len(),
        });
    }
    for (i, a) in alpha.iter().enumerate() {
        crate::transmission::check_param(&format!("alpha[{i}]"), *a, true, "must be finite")?;
    }
    Ok(())
}
