//! Feedback linearization and dynamic inversion of robots with **variable joint stiffness**
//! (002 slides, 002_9580e003c46fd393.txt, from "Dynamic Model of Robots with Variable Joint
//! Stiffness" on; DESIGN §4, §5 `vsa-fl`).
//!
//! # Model (002 slides, "Dynamic Model of Robots with Variable Joint Stiffness")
//!
//! ```text
//! M(q)q̈ + N(q, q̇) + K(q − θ) = 0                                            (L)
//! B θ̈ + K(θ − q)            = τ                                             (A)
//! K = diag(k(t)) > 0,   K(q − θ) = Φ k,   Φ = diag(q − θ),   N = c(q, q̇) + g(q)
//! ```
//!
//! No viscous terms (the slides have none). Two stiffness models:
//!
//! 1. k = τ_k (slides, item 1). Its decoupling matrix is structurally singular (slides,
//!    "Dynamic Feedback Linearization"), so the input is dynamically extended,
//!    τ̈_k = u_k: the extended state holds τ_k = k and τ̇_k = k̇ and the new input is u_k
//!    ([`DirectStiffness`], [`DynamicExtension`]).
//! 2. k̈ = β(x) + γ(x) τ_k (slides, "Second-Order Stiffness Model"), β, γ given per joint
//!    by a [`StiffnessDynamics`] (default [`ConstantGain`]: β = 0, γ = const).
//!
//! In both cases the state is x_e = (q, q̇, θ, θ̇, k, k̇) ∈ ℝ⁶ⁿ ([`VsState`]) and the outputs
//! are y = (q, k). Model 1 is model 2 with (β, γ) = (0, 1) and input u_k instead of τ_k.
//!
//! # Derivation (re-done here; the slides are repeated and partly garbled)
//!
//! Write τ_r(q, q̇, q̈) = M(q)q̈ + N(q, q̇) (the RNEA torque), so (L) reads τ_r + Φk = 0.
//! Its time derivatives, with τ̇_r = M q⁽³⁾ + Ṁq̈ + Ṅ and
//! τ̈_r = M q⁽⁴⁾ + 2Ṁq⁽³⁾ + M̈q̈ + N̈ (both from one high-order RNEA pass), are
//!
//! ```text
//! τ̇_r + Φ̇k + Φk̇ = 0,                        Φ̇ = diag(q̇ − θ̇)                (L′)
//! τ̈_r + K(q̈ − θ̈) + 2K̇(q̇ − θ̇) + Φk̈ = 0                                      (L″)
//! ```
//!
//! so q̈ and q⁽³⁾ are functions of the state ("Control Strategy", Ψ):
//! M q̈ = −N − Φk and M q⁽³⁾ = −τ̇_r(q, q̇, q̈, 0) − Φ̇k − Φk̇ (τ̇_r(q, q̇, q̈, 0) = Ṁq̈ + Ṅ).
//! Insert θ̈ = B⁻¹(τ − K(θ − q)) from (A) and k̈ = β + γτ_k into (L″):
//!
//! ```text
//! M q⁽⁴⁾ = −(2Ṁq⁽³⁾ + M̈q̈ + N̈) − K q̈ − 2K̇(q̇ − θ̇) − KB⁻¹K(θ − q) − Φβ
//!          + K B⁻¹ τ − Φγ τ_k
//! ```
//!
//! hence [q⁽⁴⁾; k̈] = [α(x_e); β] + Q(x_e)[τ; τ_k] with the decoupling matrix
//!
//! ```text
//! Q = [ M⁻¹KB⁻¹   −M⁻¹Φγ ]        det Q = det(M)⁻¹ · Πᵢ (kᵢ/bᵢ) · Πᵢ γᵢ
//!     [    0         γ   ]
//! ```
//!
//! nonsingular iff kᵢ ≠ 0 and γᵢ ≠ 0 (the slides: kᵢ > 0, γᵢ ≠ 0 — we require kᵢ > 0).
//! Instead of inverting the 2n × 2n matrix, the static feedback is solved in closed form
//! per joint: impose q⁽⁴⁾ = v_q in τ̈_r (one high-order RNEA with snap = v_q) and k̈ = v_k in
//! (L″), then solve (L″) for θ̈ and (A) for τ:
//!
//! ```text
//! τ   = B K⁻¹ [ τ̈_r(q, q̇, q̈, q⁽³⁾, v_q) + K q̈ + 2K̇(q̇ − θ̇) + Φ v_k ] + K(θ − q)
//! τ_k = γ⁻¹ (v_k − β)            (model 2)        u_k = v_k        (model 1)
//! ```
//!
//! Outer loop ("Control Strategy", "Control System Architecture"):
//! v = v_f + P(z_d − Ψ(x_e)), z = (q, q̇, q̈, q⁽³⁾, k, k̇), v_f = (q_d⁽⁴⁾, k̈_d), i.e. per joint
//! v_q = q_d⁽⁴⁾ + P_q3 e⁽³⁾ + P_q2 ë + P_q1 ė + P_q0 e, v_k = k̈_d + P_k1 ė_k + P_k0 e_k, with
//! s⁴ + P_q3 s³ + P_q2 s² + P_q1 s + P_q0 and s² + P_k1 s + P_k0 Hurwitz ([`VsGains`]).
//!
//! Dynamic inversion ("Dynamic Inversion", "Actuator Torques Computation"): along
//! (q_d, k_d), with w = θ_d − q_d = K_d⁻¹τ_r,d (from (L)) and its derivatives from
//! K_d w = τ_r,d,
//!
//! ```text
//! θ_d  = q_d + K_d⁻¹ τ_r,d
//! θ̇_d  = q̇_d + K_d⁻¹ (τ̇_r,d − K̇_d K_d⁻¹ τ_r,d)                (the slide's formula)
//! θ̈_d  = q̈_d + K_d⁻¹ (τ̈_r,d − 2K̇_d (θ̇_d − q̇_d) − K̈_d (θ_d − q_d))
//! τ_d  = B θ̈_d + τ_r,d = M(q_d)q̈_d + N(q_d, q̇_d) + B K_d⁻¹ α_d
//! α_d  = τ̈_r,d + K_d q̈_d + 2K̇_d(q̇_d − θ̇_d) + Φ_d k̈_d
//!      = τ̈_r,d + K_d q̈_d − 2K̇_d K_d⁻¹(τ̇_r,d − K̇_d K_d⁻¹τ_r,d) − K̈_d K_d⁻¹ τ_r,d
//! ```
//!
//! (the torque of the static feedback with v_q = q_d⁽⁴⁾, v_k = k̈_d at x_e = x_d), and
//! τ_k,d = k_d (model 1, u_k,d = k̈_d) or τ_k,d = γ⁻¹(k̈_d − β) at x_d (model 2).
//!
//! # Where the slides are wrong or garbled
//!
//! - "Feedback Linearized Model" (model 2): the upper-right block of Q is printed
//!   `+M⁻¹Φγ`; with Φ = diag(q − θ) the derivation above gives **−M⁻¹Φγ** (the model-1
//!   slide, `−M⁻¹Φ`, has the right sign). The drift of the q⁽⁴⁾ row is also not α of model 1:
//!   it contains −M⁻¹Φβ.
//! - "Control Strategy": v_f is printed (q_d⁽⁴⁾, k̇_d); it must be (q_d⁽⁴⁾, **k̈_d**) (v_k
//!   replaces k̈).
//! - "Dynamic Inversion": the repeated copies garble the derivative marks (`\ddot{q}^{[3]}`,
//!   `\dot{\ddot{q}}`, `\dot{q}^{[4]}`); the intended equations are (L′), (L″) above.
//! - "Second-Order Stiffness Model": β, γ are written β(q, θ), γ(q, θ); for the antagonistic
//!   devices β also depends on the stiffness-actuator state (s, ṡ) (see below), so the
//!   [`StiffnessDynamics`] trait receives the whole joint state.
//! - "Application to Antagonistic Variable Stiffness Devices": in the η form the link gets
//!   +(η_α − η_β) and the motor difference equation also +(η_α − η_β), which contradicts the
//!   (p, s) form (link +F(s)g(q − p), motor F(s)g(p − q) = −F(s)g(q − p) for odd g). We
//!   implement the (p, s) form literally (motor term F(s)g(p − q)).
//!
//! # Antagonistic devices in (p, s) coordinates
//!
//! The slides' model ([`crate::vsa_device`]): M q̈ + N + F(s)g(q − p) = 0,
//! 2B p̈ + F(s)g(p − q) = τ, B s̈ + h(q − p, s) = τ_k, joint stiffness k = F(s)g′(q − p).
//! With δ = q − p and e = F(s)g(δ) (elastic torque):
//!
//! ```text
//! ë = f″g ṡ² + 2f′g′ ṡδ̇ + f g″ δ̇² + f′g s̈ + f g′ δ̈
//! k̈ = f″g′ṡ² + 2f′g″ṡδ̇ + f g‴δ̇² + f′g′ s̈ + f g″ δ̈
//! δ̈ = q̈ − p̈ = q̈ + f g(p − q)/(2B) − τ/(2B),        s̈ = (τ_k − h)/B
//! ```
//!
//! so ë = e₀ − (f g′/2B) τ + (f′g/B) τ_k and k̈ = k₀ − (f g″/2B) τ + (f′g′/B) τ_k
//! ([`DeviceJointAffine`]). **Departure from the K(q − θ) model:** when g is not linear
//! (Palli: g = b sinh(cδ)) the elastic torque is not k·(q − p) and k̈ depends on τ too
//! (coefficient −f g″/2B ≠ 0), so k̈ = β + γτ_k does not hold; the honest law is the
//! per-joint 2 × 2 solve of τ̈_r,i(…, v_q) + ëᵢ = 0, k̈ᵢ = v_k,i ([`AntagonisticFl`]), whose
//! determinant is −f f′(g′² − g g″)/(2B²) (Palli: g′² − g g″ = b²c² > 0, never singular for
//! a ≠ 0). When g(δ) = c δ (Migliore, VSA cubic: c = 1) the (p, s) model **is** the K model
//! with θ = p, motor inertia 2B, k = c f(s), k̇ = c f′(s)ṡ and
//! β = c(f″ṡ² − f′h(q − p, s)/B), γ = c f′(s)/B ([`LinearDeviceStiffness`],
//! [`VariableStiffnessFl::compute_ps`]).
//!
//! Every controller is built once (it owns its workspace); `compute` neither allocates nor
//! panics, rejects mis-sized or non-finite inputs with a [`CtrlError`] and never returns a
//! NaN/inf output.

use flex_dyn::{
    Data, Model, cholesky, crba, mass_solve_in_place, nonlinear_effects, rnea_derivatives,
    rnea_first_derivative,
};
use nalgebra::{DMatrix, DVector};

use crate::elastic::{check_input, check_output};
use crate::error::{CtrlError, Result};
use crate::jet::Jet;
use crate::tracking::{FlGains, Reference};
use crate::vsa_device::{AntagonisticDevice, DeviceEval, DeviceFunctions, motor_torques};

#[inline]
fn at(x: &[f64], i: usize) -> f64 {
    x.get(i).copied().unwrap_or(0.0)
}

#[inline]
fn atv(x: &DVector<f64>, i: usize) -> f64 {
    x.get(i).copied().unwrap_or(0.0)
}

#[inline]
fn put(x: &mut DVector<f64>, i: usize, v: f64) {
    if let Some(y) = x.get_mut(i) {
        *y = v;
    }
}

fn check_positive(what: &str, x: &[f64], n: usize) -> Result<()> {
    if x.len() != n {
        return Err(CtrlError::DimensionMismatch {
            what: "motor inertia B",
            expected: n,
            got: x.len(),
        });
    }
    for (i, v) in x.iter().enumerate() {
        if !v.is_finite() || *v <= 0.0 {
            return Err(CtrlError::InvalidParameter {
                what: format!("{what}[{i}]"),
                value: *v,
                reason: "must be finite and > 0",
            });
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// State, reference
// ---------------------------------------------------------------------------------------

/// The measured extended state x_e = (q, q̇, θ, θ̇, k, k̇) ∈ ℝ⁶ⁿ of a robot with variable
/// joint stiffness (002 slides, "Dynamic Model of Robots with Variable Joint Stiffness":
/// x_e = [qᵀ q̇ᵀ θᵀ θ̇ᵀ kᵀ k̇ᵀ]ᵀ), each slice of size n. For stiffness model 1 (k = τ_k with
/// the dynamic extension τ̈_k = u_k), `k` = τ_k and `dk` = τ̇_k are the extension's states.
#[derive(Debug, Clone, Copy)]
pub struct VsState<'a> {
    /// Link positions q.
    pub q: &'a [f64],
    /// Link velocities q̇.
    pub dq: &'a [f64],
    /// Motor positions θ.
    pub theta: &'a [f64],
    /// Motor velocities θ̇.
    pub dtheta: &'a [f64],
    /// Joint stiffnesses k (K = diag(k)).
    pub k: &'a [f64],
    /// Stiffness rates k̇.
    pub dk: &'a [f64],
}

impl VsState<'_> {
    /// Check sizes and finiteness of the six vectors.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn check(&self, n: usize) -> Result<()> {
        check_input("q", self.q, n)?;
        check_input("dq", self.dq, n)?;
        check_input("theta", self.theta, n)?;
        check_input("dtheta", self.dtheta, n)?;
        check_input("k", self.k, n)?;
        check_input("dk", self.dk, n)
    }

    /// The state of joint `i` (zeros past the end).
    #[must_use]
    pub fn joint(&self, i: usize) -> JointSample {
        JointSample {
            q: at(self.q, i),
            dq: at(self.dq, i),
            theta: at(self.theta, i),
            dtheta: at(self.dtheta, i),
            k: at(self.k, i),
            dk: at(self.dk, i),
        }
    }
}

/// The state of one joint, (qᵢ, q̇ᵢ, θᵢ, θ̇ᵢ, kᵢ, k̇ᵢ), handed to a [`StiffnessDynamics`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointSample {
    /// qᵢ.
    pub q: f64,
    /// q̇ᵢ.
    pub dq: f64,
    /// θᵢ.
    pub theta: f64,
    /// θ̇ᵢ.
    pub dtheta: f64,
    /// kᵢ.
    pub k: f64,
    /// k̇ᵢ.
    pub dk: f64,
}

/// A reference sample for (q_d, k_d) (002 slides, "Dynamic Inversion": q_d ∈ C⁴,
/// k_d ∈ C²): q_d … q_d⁽⁴⁾ and k_d, k̇_d, k̈_d, each of size n.
#[derive(Debug, Clone, Copy)]
pub struct VsReference<'a> {
    /// q_d and its first four derivatives.
    pub link: Reference<'a>,
    /// k_d.
    pub k: &'a [f64],
    /// k̇_d.
    pub dk: &'a [f64],
    /// k̈_d.
    pub ddk: &'a [f64],
}

impl VsReference<'_> {
    /// Check sizes and finiteness.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn check(&self, n: usize) -> Result<()> {
        self.link.check(n)?;
        check_input("k_d", self.k, n)?;
        check_input("dk_d", self.dk, n)?;
        check_input("ddk_d", self.ddk, n)
    }
}

// ---------------------------------------------------------------------------------------
// Stiffness models
// ---------------------------------------------------------------------------------------

/// The stiffness dynamics k̈ᵢ = βᵢ(x) + γᵢ(x)·(stiffness input)ᵢ per joint (002 slides,
/// "Second-Order Stiffness Model": k̈ = β(q, θ) + γ(q, θ)τ_k; the slides' β(q, θ) is
/// generalised to the whole joint state, see the module docs).
///
/// For model 1 (k = τ_k, slides item 1) after the dynamic extension τ̈_k = u_k
/// ("Dynamic Feedback Linearization") the stiffness input is u_k and (β, γ) = (0, 1):
/// that is [`DirectStiffness`].
pub trait StiffnessDynamics {
    /// `true` for model 1 (k = τ_k, input u_k = τ̈_k of the dynamic extension); `false`
    /// (the default) for model 2 (input τ_k).
    fn dynamic_extension(&self) -> bool {
        false
    }

    /// (βᵢ, γᵢ) of joint `joint` at its state `x`. Must be finite; γᵢ = 0 makes the
    /// decoupling matrix singular.
    ///
    /// # Errors
    /// Any [`CtrlError`] (the controller forwards it).
    fn coefficients(&self, joint: usize, x: &JointSample) -> Result<(f64, f64)>;
}

/// Stiffness model 1 of the 002 slides: k = τ_k, with the dynamic extension τ̈_k = u_k
/// ("Dynamic Feedback Linearization": the decoupling matrix of k = τ_k is structurally
/// singular). The controller's stiffness input is u_k; (β, γ) = (0, 1), so
/// Q = [[M⁻¹KB⁻¹, −M⁻¹Φ], [0, I]] ("Feedback Linearized Model", model 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DirectStiffness;

impl StiffnessDynamics for DirectStiffness {
    fn dynamic_extension(&self) -> bool {
        true
    }

    fn coefficients(&self, _joint: usize, _x: &JointSample) -> Result<(f64, f64)> {
        Ok((0.0, 1.0))
    }
}

/// The default stiffness model 2 (002 slides, "Second-Order Stiffness Model") with
/// β = 0 and γᵢ constant: k̈ᵢ = γᵢ τ_k,i (a stiffness actuator that is a pure double
/// integrator of τ_k scaled by γᵢ, e.g. γᵢ = 1/B_s,i for an inertia B_s,i).
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantGain {
    gamma: DVector<f64>,
}

impl ConstantGain {
    /// γᵢ per joint (finite, nonzero).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] for a zero or non-finite γᵢ.
    pub fn new(gamma: &[f64]) -> Result<Self> {
        for (i, g) in gamma.iter().enumerate() {
            if !g.is_finite() || *g == 0.0 {
                return Err(CtrlError::InvalidParameter {
                    what: format!("gamma[{i}]"),
                    value: *g,
                    reason: "must be finite and nonzero (else Q is singular)",
                });
            }
        }
        Ok(Self {
            gamma: DVector::from_column_slice(gamma),
        })
    }

    /// The same γ on each of `n` joints.
    ///
    /// # Errors
    /// As [`ConstantGain::new`].
    pub fn uniform(n: usize, gamma: f64) -> Result<Self> {
        Self::new(&vec![gamma; n])
    }

    /// γ.
    #[must_use]
    pub fn gamma(&self) -> &DVector<f64> {
        &self.gamma
    }
}

impl StiffnessDynamics for ConstantGain {
    fn coefficients(&self, joint: usize, _x: &JointSample) -> Result<(f64, f64)> {
        let g = self
            .gamma
            .get(joint)
            .copied()
            .ok_or(CtrlError::DimensionMismatch {
                what: "gamma",
                expected: joint + 1,
                got: self.gamma.len(),
            })?;
        Ok((0.0, g))
    }
}

/// A stiffness model 2 (002 slides, "Second-Order Stiffness Model") from a closure
/// `|joint, x| -> (β, γ)` (it must not allocate if the controller is to stay
/// allocation-free).
#[derive(Clone, Copy)]
pub struct StiffnessFn<F>(pub F);

impl<F> core::fmt::Debug for StiffnessFn<F> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("StiffnessFn")
    }
}

impl<F: Fn(usize, &JointSample) -> (f64, f64)> StiffnessDynamics for StiffnessFn<F> {
    fn coefficients(&self, joint: usize, x: &JointSample) -> Result<(f64, f64)> {
        Ok((self.0)(joint, x))
    }
}

/// An antagonistic device with **linear** generalized displacement g(δ) = c δ (Migliore
/// quadratic, VSA cubic polynomial: c = 1) seen as stiffness model 2 of the K(q − θ) model
/// (002 slides, "Application to Antagonistic Variable Stiffness Devices" → "Second-Order
/// Stiffness Model"): θ = p, motor inertia 2B, k = c f(s), k̇ = c f′(s)ṡ,
/// k̈ = β + γτ_k with β = c(f″(s)ṡ² − f′(s) h(q − p, s)/B), γ = c f′(s)/B (B s̈ + h = τ_k).
///
/// β depends on the stiffness-actuator state (s, ṡ), which is not part of x_e: call
/// [`LinearDeviceStiffness::set_actuator_state`] before each `compute` (or use
/// [`VariableStiffnessFl::compute_ps`], which does it). Devices with nonlinear g (Palli)
/// are rejected: use [`AntagonisticFl`].
#[derive(Debug, Clone)]
pub struct LinearDeviceStiffness<D> {
    devices: Vec<D>,
    b: DVector<f64>,
    c: DVector<f64>,
    s: DVector<f64>,
    ds: DVector<f64>,
    k: DVector<f64>,
    dk: DVector<f64>,
}

impl<D: DeviceFunctions> LinearDeviceStiffness<D> {
    /// One device per joint and the inertia B of each of its two motors (> 0). Checks that
    /// g is linear, g(δ) = c δ with c > 0 (g(0) = 0, g″ = g‴ = 0 and g′ constant at sample
    /// points δ ∈ [−1, 1]).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`]; [`CtrlError::InvalidParameter`] for B ≤ 0 or a
    /// nonlinear g.
    pub fn new(devices: Vec<D>, motor_inertia: &[f64]) -> Result<Self> {
        let n = devices.len();
        check_positive("B", motor_inertia, n)?;
        let mut c = DVector::zeros(n);
        for (i, d) in devices.iter().enumerate() {
            let c0 = d.g(Jet::variable(0.0)).d1;
            let linear = [-1.0, -0.4, 0.0, 0.3, 1.0].iter().all(|&x| {
                let j = d.g(Jet::variable(x));
                let tol = 1e-12 * (1.0 + c0.abs());
                (j.v - c0 * x).abs() <= tol
                    && (j.d1 - c0).abs() <= tol
                    && j.d2.abs() <= tol
                    && j.d3.abs() <= tol
            });
            if !(linear && c0.is_finite() && c0 > 0.0) {
                return Err(CtrlError::InvalidParameter {
                    what: format!("g of the {} device of joint {i}", D::NAME),
                    value: c0,
                    reason: "must be linear, g(δ) = c δ with c > 0, for the K(q − θ) model \
                             (use AntagonisticFl for a nonlinear g)",
                });
            }
            put(&mut c, i, c0);
        }
        Ok(Self {
            devices,
            b: DVector::from_column_slice(motor_inertia),
            c,
            s: DVector::zeros(n),
            ds: DVector::zeros(n),
            k: DVector::zeros(n),
            dk: DVector::zeros(n),
        })
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.devices.len()
    }

    /// Store the stiffness-actuator state (s, ṡ) of every joint and compute k = c f(s),
    /// k̇ = c f′(s)ṡ. Allocation-free.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn set_actuator_state(&mut self, s: &[f64], ds: &[f64]) -> Result<()> {
        let n = self.nv();
        check_input("s", s, n)?;
        check_input("ds", ds, n)?;
        for (i, d) in self.devices.iter().enumerate() {
            let f = d.f(Jet::variable(at(s, i)));
            let c = atv(&self.c, i);
            put(&mut self.s, i, at(s, i));
            put(&mut self.ds, i, at(ds, i));
            put(&mut self.k, i, c * f.v);
            put(&mut self.dk, i, c * f.d1 * at(ds, i));
        }
        check_output("device stiffness k", &self.k)?;
        check_output("device stiffness rate", &self.dk)
    }

    /// k = c f(s) of the last [`Self::set_actuator_state`].
    #[must_use]
    pub fn stiffness(&self) -> &DVector<f64> {
        &self.k
    }

    /// k̇ = c f′(s)ṡ of the last [`Self::set_actuator_state`].
    #[must_use]
    pub fn stiffness_rate(&self) -> &DVector<f64> {
        &self.dk
    }

    /// The motor inertia B of each of the two motors of a joint.
    #[must_use]
    pub fn motor_inertia(&self) -> &DVector<f64> {
        &self.b
    }
}

impl<D: DeviceFunctions> StiffnessDynamics for LinearDeviceStiffness<D> {
    fn coefficients(&self, joint: usize, x: &JointSample) -> Result<(f64, f64)> {
        let d = self
            .devices
            .get(joint)
            .ok_or(CtrlError::DimensionMismatch {
                what: "devices",
                expected: joint + 1,
                got: self.devices.len(),
            })?;
        let (s, ds, b, c) = (
            atv(&self.s, joint),
            atv(&self.ds, joint),
            atv(&self.b, joint),
            atv(&self.c, joint),
        );
        let f = d.f(Jet::variable(s));
        let h = d.h(x.q - x.theta, s);
        let beta = c * (f.d2 * ds * ds - f.d1 * h / b);
        let gamma = c * f.d1 / b;
        Ok((beta, gamma))
    }
}

// ---------------------------------------------------------------------------------------
// Gains
// ---------------------------------------------------------------------------------------

/// The gains P of the outer loop v = v_f + P(z_d − Ψ(x_e)) (002 slides, "Control System
/// Architecture": P = [[P_q0 P_q1 P_q2 P_q3 0 0], [0 0 0 0 P_k0 P_k1]], all diagonal):
/// the position chain s⁴ + P_q3 s³ + P_q2 s² + P_q1 s + P_q0 and the stiffness chain
/// s² + P_k1 s + P_k0, each checked Hurwitz per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct VsGains {
    position: FlGains,
    stiffness: [DVector<f64>; 2],
}

impl VsGains {
    /// Position gains (Hurwitz-checked by [`FlGains`]) and stiffness gains P_k0, P_k1
    /// (s² + P_k1 s + P_k0 Hurwitz ⇔ P_k0 > 0, P_k1 > 0).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`]; [`CtrlError::InvalidParameter`] when a chain is not
    /// Hurwitz.
    pub fn new(position: &FlGains, pk0: &[f64], pk1: &[f64]) -> Result<Self> {
        let n = position.gains()[0].len();
        for (what, x) in [("P_k0", pk0), ("P_k1", pk1)] {
            if x.len() != n {
                return Err(CtrlError::DimensionMismatch {
                    what,
                    expected: n,
                    got: x.len(),
                });
            }
        }
        for (i, (a0, a1)) in pk0.iter().zip(pk1).enumerate() {
            if !(a0.is_finite() && a1.is_finite() && *a0 > 0.0 && *a1 > 0.0) {
                return Err(CtrlError::InvalidParameter {
                    what: format!("stiffness gains of joint {i}"),
                    value: *a0,
                    reason: "s² + P_k1 s + P_k0 is not Hurwitz (need P_k0 > 0, P_k1 > 0)",
                });
            }
        }
        Ok(Self {
            position: position.clone(),
            stiffness: [
                DVector::from_column_slice(pk0),
                DVector::from_column_slice(pk1),
            ],
        })
    }

    /// Poles at −λ for the position chain, (s + λ)⁴, and at −μ for the stiffness chain,
    /// (s + μ)² = s² + 2μ s + μ².
    ///
    /// # Errors
    /// As [`VsGains::new`] (λ, μ must be finite and > 0).
    pub fn from_poles(n: usize, lambda: f64, mu: f64) -> Result<Self> {
        Self::new(
            &FlGains::from_pole(n, lambda)?,
            &vec![mu * mu; n],
            &vec![2.0 * mu; n],
        )
    }

    /// Position-chain gains P_q0 … P_q3.
    #[must_use]
    pub fn position(&self) -> &FlGains {
        &self.position
    }

    /// Stiffness-chain gains [P_k0, P_k1].
    #[must_use]
    pub fn stiffness(&self) -> &[DVector<f64>; 2] {
        &self.stiffness
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.stiffness[0].len()
    }
}

/// v = v_f + P(z_d − z) per joint (002 slides, "Control Strategy").
#[allow(clippy::too_many_arguments)]
fn outer_loop(
    gains: &VsGains,
    q: &[f64],
    dq: &[f64],
    qdd: &[f64],
    q3: &[f64],
    k: &[f64],
    dk: &[f64],
    r: &VsReference<'_>,
    v_q: &mut DVector<f64>,
    v_k: &mut DVector<f64>,
) {
    let [p0, p1, p2, p3] = gains.position.gains();
    let [c0, c1] = &gains.stiffness;
    for (i, (vq, vk)) in v_q.iter_mut().zip(v_k.iter_mut()).enumerate() {
        let e0 = at(r.link.q, i) - at(q, i);
        let e1 = at(r.link.dq, i) - at(dq, i);
        let e2 = at(r.link.ddq, i) - at(qdd, i);
        let e3 = at(r.link.d3q, i) - at(q3, i);
        *vq = at(r.link.d4q, i)
            + atv(p3, i) * e3
            + atv(p2, i) * e2
            + atv(p1, i) * e1
            + atv(p0, i) * e0;
        let ek0 = at(r.k, i) - at(k, i);
        let ek1 = at(r.dk, i) - at(dk, i);
        *vk = at(r.ddk, i) + atv(c1, i) * ek1 + atv(c0, i) * ek0;
    }
}

// ---------------------------------------------------------------------------------------
// The K(q − θ) model: feedback linearization
// ---------------------------------------------------------------------------------------

/// The output of a variable-stiffness feedback-linearization step.
#[derive(Debug, Clone, Copy)]
pub struct VsCommand<'a> {
    /// Motor torque τ.
    pub tau: &'a DVector<f64>,
    /// Stiffness input: τ_k (model 2) or u_k = τ̈_k of the dynamic extension (model 1,
    /// [`DirectStiffness`]).
    pub stiffness_input: &'a DVector<f64>,
}

/// Workspace and model data of the K(q − θ) laws.
#[derive(Debug, Clone)]
struct KCore {
    model: Model,
    b: DVector<f64>,
    data: Data,
    qdd: DVector<f64>,
    q3: DVector<f64>,
    zeros: DVector<f64>,
    v_q: DVector<f64>,
    v_k: DVector<f64>,
    beta: DVector<f64>,
    gamma: DVector<f64>,
    tau: DVector<f64>,
    input: DVector<f64>,
    qmat: DMatrix<f64>,
    col: DVector<f64>,
}

impl KCore {
    fn new(model: &Model, motor_inertia: &[f64]) -> Result<Self> {
        let n = model.nv();
        check_positive("B", motor_inertia, n)?;
        let z = || DVector::zeros(n);
        Ok(Self {
            model: model.clone(),
            b: DVector::from_column_slice(motor_inertia),
            data: Data::new(model),
            qdd: z(),
            q3: z(),
            zeros: z(),
            v_q: z(),
            v_k: z(),
            beta: z(),
            gamma: z(),
            tau: z(),
            input: z(),
            qmat: DMatrix::zeros(2 * n, 2 * n),
            col: z(),
        })
    }

    /// Check the state, evaluate (β, γ), check the non-singularity conditions (kᵢ > 0,
    /// γᵢ ≠ 0), factor M(q).
    fn coefficients<S: StiffnessDynamics>(&mut self, st: &S, x: &VsState<'_>) -> Result<()> {
        let n = self.model.nv();
        x.check(n)?;
        for i in 0..n {
            let js = x.joint(i);
            if js.k <= 0.0 {
                return Err(CtrlError::Singular {
                    what: "decoupling matrix Q (joint stiffness k_i <= 0)",
                });
            }
            let (b, g) = st.coefficients(i, &js)?;
            if !(b.is_finite() && g.is_finite()) {
                return Err(CtrlError::NonFinite {
                    what: "stiffness-model coefficients (beta, gamma)",
                });
            }
            if g == 0.0 {
                return Err(CtrlError::Singular {
                    what: "decoupling matrix Q (gamma_i = 0)",
                });
            }
            put(&mut self.beta, i, b);
            put(&mut self.gamma, i, g);
        }
        crba(&self.model, &mut self.data, x.q)?;
        cholesky(&self.model, &mut self.data)?;
        Ok(())
    }

    /// q̈ = −M⁻¹(N + Φk), q⁽³⁾ = −M⁻¹(τ̇_r(q, q̇, q̈, 0) + Φ̇k + Φk̇) (002 slides, "Control
    /// Strategy", Ψ). Call [`Self::coefficients`] first.
    fn link_derivatives(&mut self, x: &VsState<'_>) -> Result<()> {
        let nle = nonlinear_effects(&self.model, &mut self.data, x.q, x.dq)?;
        for (i, a) in self.qdd.iter_mut().enumerate() {
            let j = x.joint(i);
            *a = -atv(nle, i) - (j.q - j.theta) * j.k;
        }
        // `nonlinear_effects` does not touch `data.chol` (factored in `coefficients`).
        mass_solve_in_place(&self.model, &self.data, self.qdd.as_mut_slice())?;
        let (_, dtau) = rnea_first_derivative(
            &self.model,
            &mut self.data,
            x.q,
            x.dq,
            self.qdd.as_slice(),
            self.zeros.as_slice(),
        )?;
        for (i, j3) in self.q3.iter_mut().enumerate() {
            let j = x.joint(i);
            *j3 = -atv(dtau, i) - (j.dq - j.dtheta) * j.k - (j.q - j.theta) * j.dk;
        }
        mass_solve_in_place(&self.model, &self.data, self.q3.as_mut_slice())?;
        check_output("link acceleration", &self.qdd)?;
        check_output("link jerk", &self.q3)
    }

    /// τ = BK⁻¹[τ̈_r(q, q̇, q̈, q⁽³⁾, v_q) + Kq̈ + 2K̇(q̇ − θ̇) + Φv_k] + K(θ − q),
    /// stiffness input = γ⁻¹(v_k − β).
    fn torque(&mut self, x: &VsState<'_>) -> Result<()> {
        let d = rnea_derivatives(
            &self.model,
            &mut self.data,
            x.q,
            x.dq,
            self.qdd.as_slice(),
            self.q3.as_slice(),
            self.v_q.as_slice(),
        )?;
        for (i, (t, u)) in self.tau.iter_mut().zip(self.input.iter_mut()).enumerate() {
            let j = x.joint(i);
            let b = atv(&self.b, i);
            let vk = atv(&self.v_k, i);
            *t = b / j.k
                * (atv(d.ddtau, i)
                    + j.k * atv(&self.qdd, i)
                    + 2.0 * j.dk * (j.dq - j.dtheta)
                    + (j.q - j.theta) * vk)
                + j.k * (j.theta - j.q);
            *u = (vk - atv(&self.beta, i)) / atv(&self.gamma, i);
        }
        check_output("torque", &self.tau)?;
        check_output("stiffness input", &self.input)
    }

    /// Q(x_e) into `qmat` (after [`Self::coefficients`]).
    fn fill_decoupling(&mut self, x: &VsState<'_>) -> Result<()> {
        let n = self.model.nv();
        self.qmat.fill(0.0);
        for j in 0..n {
            self.col.fill(0.0);
            put(&mut self.col, j, 1.0);
            mass_solve_in_place(&self.model, &self.data, self.col.as_mut_slice())?;
            let js = x.joint(j);
            let kb = js.k / atv(&self.b, j);
            let pg = -(js.q - js.theta) * atv(&self.gamma, j);
            for i in 0..n {
                let m = atv(&self.col, i);
                if let Some(e) = self.qmat.get_mut((i, j)) {
                    *e = m * kb;
                }
                if let Some(e) = self.qmat.get_mut((i, n + j)) {
                    *e = m * pg;
                }
            }
            if let Some(e) = self.qmat.get_mut((n + j, n + j)) {
                *e = atv(&self.gamma, j);
            }
        }
        if self.qmat.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(CtrlError::NonFinite {
                what: "decoupling matrix Q",
            })
        }
    }
}

/// Feedback linearization of a robot with variable joint stiffness (002 slides, "Feedback
/// Linearized Model", "Dynamic Feedback Linearization", "Control Strategy"): the static
/// feedback
///
/// ```text
/// τ   = B K⁻¹ [ τ̈_rnea(q, q̇, q̈, q⁽³⁾, v_q) + K q̈ + 2K̇(q̇ − θ̇) + Φ v_k ] + K(θ − q)
/// τ_k = γ⁻¹ (v_k − β)    (model 2)           u_k = v_k    (model 1, DirectStiffness)
/// ```
///
/// gives q⁽⁴⁾ = v_q, k̈ = v_k (this is [τ; τ_k] = Q⁻¹(x_e)(v − [α; β]) solved per joint,
/// without inverting Q; the module docs derive it), and the outer loop
/// v = v_f + P(z_d − Ψ(x_e)) ([`VsGains`]) makes q → q_d, k → k_d exponentially.
/// q̈, q⁽³⁾ come from the state (Ψ); one CRBA + Cholesky, one RNEA, one first-order and one
/// second-order high-order RNEA per step.
#[derive(Debug, Clone)]
pub struct VariableStiffnessFl<S> {
    core: KCore,
    gains: VsGains,
    stiffness: S,
}

impl<S: StiffnessDynamics> VariableStiffnessFl<S> {
    /// Build the law for `model`, motor inertias B (> 0, one per joint), the stiffness
    /// model and the outer-loop gains.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::InvalidParameter`].
    pub fn new(
        model: &Model,
        motor_inertia: &[f64],
        stiffness: S,
        gains: &VsGains,
    ) -> Result<Self> {
        let n = model.nv();
        if gains.nv() != n {
            return Err(CtrlError::DimensionMismatch {
                what: "gains",
                expected: n,
                got: gains.nv(),
            });
        }
        Ok(Self {
            core: KCore::new(model, motor_inertia)?,
            gains: gains.clone(),
            stiffness,
        })
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.core.model.nv()
    }

    /// The inner linearizing law only: (τ, stiffness input) making q⁽⁴⁾ = `v_q`,
    /// k̈ = `v_k` (002 slides, "Feedback Linearized Model").
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`] for bad inputs or a
    /// non-finite result; [`CtrlError::Singular`] when kᵢ ≤ 0 or γᵢ = 0.
    pub fn compute_with_input(
        &mut self,
        x: &VsState<'_>,
        v_q: &[f64],
        v_k: &[f64],
    ) -> Result<VsCommand<'_>> {
        let n = self.nv();
        check_input("v_q", v_q, n)?;
        check_input("v_k", v_k, n)?;
        self.core.coefficients(&self.stiffness, x)?;
        self.core.link_derivatives(x)?;
        self.core.v_q.copy_from_slice(v_q);
        self.core.v_k.copy_from_slice(v_k);
        self.core.torque(x)?;
        Ok(self.command())
    }

    /// The tracking law: v = v_f + P(z_d − Ψ(x_e)) (002 slides, "Control Strategy"), then
    /// the linearizing feedback.
    ///
    /// # Errors
    /// As [`Self::compute_with_input`].
    pub fn compute(&mut self, x: &VsState<'_>, r: &VsReference<'_>) -> Result<VsCommand<'_>> {
        r.check(self.nv())?;
        self.core.coefficients(&self.stiffness, x)?;
        self.core.link_derivatives(x)?;
        let c = &mut self.core;
        outer_loop(
            &self.gains,
            x.q,
            x.dq,
            c.qdd.as_slice(),
            c.q3.as_slice(),
            x.k,
            x.dk,
            r,
            &mut c.v_q,
            &mut c.v_k,
        );
        self.core.torque(x)?;
        Ok(self.command())
    }

    fn command(&self) -> VsCommand<'_> {
        VsCommand {
            tau: &self.core.tau,
            stiffness_input: &self.core.input,
        }
    }

    /// The decoupling matrix Q(x_e) (2n × 2n) of [q⁽⁴⁾; k̈] = [α; β] + Q[τ; τ_k]
    /// (002 slides, "Feedback Linearized Model", sign corrected):
    /// Q = [[M⁻¹KB⁻¹, −M⁻¹Φγ], [0, γ]] (model 1: γ = I). Allocation-free.
    ///
    /// # Errors
    /// [`CtrlError::Singular`] when a non-singularity condition (kᵢ > 0, γᵢ ≠ 0) fails;
    /// input errors as [`Self::compute_with_input`].
    pub fn decoupling_matrix(&mut self, x: &VsState<'_>) -> Result<&DMatrix<f64>> {
        self.core.coefficients(&self.stiffness, x)?;
        self.core.fill_decoupling(x)?;
        Ok(&self.core.qmat)
    }

    /// z = Ψ(x_e) = (q, q̇, q̈, q⁽³⁾, k, k̇) written into `z` (size 6n) (002 slides, "Control
    /// Strategy"). Allocation-free.
    ///
    /// # Errors
    /// As [`Self::decoupling_matrix`]; [`CtrlError::DimensionMismatch`] if `z.len() != 6n`.
    pub fn linearizing_coordinates(&mut self, x: &VsState<'_>, z: &mut [f64]) -> Result<()> {
        let n = self.nv();
        if z.len() != 6 * n {
            return Err(CtrlError::DimensionMismatch {
                what: "z",
                expected: 6 * n,
                got: z.len(),
            });
        }
        self.core.coefficients(&self.stiffness, x)?;
        self.core.link_derivatives(x)?;
        let parts: [&[f64]; 6] = [
            x.q,
            x.dq,
            self.core.qdd.as_slice(),
            self.core.q3.as_slice(),
            x.k,
            x.dk,
        ];
        for (chunk, src) in z.chunks_mut(n.max(1)).zip(parts) {
            chunk.copy_from_slice(src);
        }
        Ok(())
    }

    /// q̈ computed from the state by the last call.
    #[must_use]
    pub fn link_acceleration(&self) -> &DVector<f64> {
        &self.core.qdd
    }

    /// q⁽³⁾ computed from the state by the last call.
    #[must_use]
    pub fn link_jerk(&self) -> &DVector<f64> {
        &self.core.q3
    }

    /// The new inputs (v_q, v_k) of the last call.
    #[must_use]
    pub fn new_input(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.core.v_q, &self.core.v_k)
    }

    /// (β, γ) of the last call.
    #[must_use]
    pub fn coefficients(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.core.beta, &self.core.gamma)
    }

    /// The stiffness model.
    #[must_use]
    pub fn stiffness_model(&self) -> &S {
        &self.stiffness
    }

    /// The stiffness model, mutable (e.g. to update a state-dependent model).
    pub fn stiffness_model_mut(&mut self) -> &mut S {
        &mut self.stiffness
    }

    /// The gains.
    #[must_use]
    pub fn gains(&self) -> &VsGains {
        &self.gains
    }

    /// The model.
    #[must_use]
    pub fn model(&self) -> &Model {
        &self.core.model
    }
}

/// The state (q, q̇, p, ṗ, s, ṡ) of an antagonistic variable-stiffness robot in the (p, s)
/// coordinates of the 002 slides ("Application to Antagonistic Variable Stiffness
/// Devices": p = (θ_α − θ_β)/2, s = θ_α + θ_β), each of size n.
#[derive(Debug, Clone, Copy)]
pub struct PsState<'a> {
    /// Link positions q.
    pub q: &'a [f64],
    /// Link velocities q̇.
    pub dq: &'a [f64],
    /// Generalized joint-actuator positions p.
    pub p: &'a [f64],
    /// ṗ.
    pub dp: &'a [f64],
    /// Virtual stiffness-actuator states s.
    pub s: &'a [f64],
    /// ṡ.
    pub ds: &'a [f64],
}

impl PsState<'_> {
    /// Check sizes and finiteness.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn check(&self, n: usize) -> Result<()> {
        check_input("q", self.q, n)?;
        check_input("dq", self.dq, n)?;
        check_input("p", self.p, n)?;
        check_input("dp", self.dp, n)?;
        check_input("s", self.s, n)?;
        check_input("ds", self.ds, n)
    }
}

impl<D: DeviceFunctions> VariableStiffnessFl<LinearDeviceStiffness<D>> {
    /// The K(q − θ) law for antagonistic devices with linear g (Migliore, VSA cubic; 002
    /// slides, "Application to Antagonistic Variable Stiffness Devices"): θ = p, motor
    /// inertia 2B, stiffness model [`LinearDeviceStiffness`].
    ///
    /// # Errors
    /// As [`LinearDeviceStiffness::new`] and [`VariableStiffnessFl::new`].
    pub fn for_linear_device(
        model: &Model,
        devices: Vec<D>,
        motor_inertia: &[f64],
        gains: &VsGains,
    ) -> Result<Self> {
        let st = LinearDeviceStiffness::new(devices, motor_inertia)?;
        let two_b: Vec<f64> = motor_inertia.iter().map(|b| 2.0 * b).collect();
        Self::new(model, &two_b, st, gains)
    }

    /// The tracking law from the (p, s) state: sets (s, ṡ) in the stiffness model, maps to
    /// x_e = (q, q̇, p, ṗ, c f(s), c f′(s)ṡ) and runs [`Self::compute`]. The command is
    /// (τ = τ_α − τ_β, τ_k = τ_α + τ_β).
    ///
    /// # Errors
    /// As [`Self::compute`].
    pub fn compute_ps(&mut self, x: &PsState<'_>, r: &VsReference<'_>) -> Result<VsCommand<'_>> {
        let n = self.nv();
        x.check(n)?;
        r.check(n)?;
        self.stiffness.set_actuator_state(x.s, x.ds)?;
        let xs = VsState {
            q: x.q,
            dq: x.dq,
            theta: x.p,
            dtheta: x.dp,
            k: self.stiffness.k.as_slice(),
            dk: self.stiffness.dk.as_slice(),
        };
        self.core.coefficients(&self.stiffness, &xs)?;
        self.core.link_derivatives(&xs)?;
        let c = &mut self.core;
        outer_loop(
            &self.gains,
            xs.q,
            xs.dq,
            c.qdd.as_slice(),
            c.q3.as_slice(),
            xs.k,
            xs.dk,
            r,
            &mut c.v_q,
            &mut c.v_k,
        );
        self.core.torque(&xs)?;
        Ok(VsCommand {
            tau: &self.core.tau,
            stiffness_input: &self.core.input,
        })
    }

    /// The inner law from the (p, s) state making q⁽⁴⁾ = `v_q`, k̈ = `v_k`.
    ///
    /// # Errors
    /// As [`Self::compute_with_input`].
    pub fn compute_ps_with_input(
        &mut self,
        x: &PsState<'_>,
        v_q: &[f64],
        v_k: &[f64],
    ) -> Result<VsCommand<'_>> {
        let n = self.nv();
        x.check(n)?;
        check_input("v_q", v_q, n)?;
        check_input("v_k", v_k, n)?;
        self.stiffness.set_actuator_state(x.s, x.ds)?;
        let xs = VsState {
            q: x.q,
            dq: x.dq,
            theta: x.p,
            dtheta: x.dp,
            k: self.stiffness.k.as_slice(),
            dk: self.stiffness.dk.as_slice(),
        };
        self.core.coefficients(&self.stiffness, &xs)?;
        self.core.link_derivatives(&xs)?;
        self.core.v_q.copy_from_slice(v_q);
        self.core.v_k.copy_from_slice(v_k);
        self.core.torque(&xs)?;
        Ok(VsCommand {
            tau: &self.core.tau,
            stiffness_input: &self.core.input,
        })
    }
}

// ---------------------------------------------------------------------------------------
// Dynamic inversion
// ---------------------------------------------------------------------------------------

/// The outputs of [`VsFeedforward::compute`].
#[derive(Debug, Clone, Copy)]
pub struct VsFeedforwardOutput<'a> {
    /// Nominal motor torque τ_d.
    pub tau: &'a DVector<f64>,
    /// Nominal motor position θ_d.
    pub theta: &'a DVector<f64>,
    /// Nominal motor velocity θ̇_d.
    pub dtheta: &'a DVector<f64>,
    /// Nominal motor acceleration θ̈_d.
    pub ddtheta: &'a DVector<f64>,
    /// Nominal stiffness command τ_k,d: k_d (model 1) or γ⁻¹(k̈_d − β) at x_d (model 2).
    pub tau_k: &'a DVector<f64>,
    /// Nominal stiffness input of the controller: u_k,d = k̈_d (model 1) or τ_k,d (model 2).
    pub stiffness_input: &'a DVector<f64>,
}

/// Dynamic inversion along (q_d(t), k_d(t)) (002 slides, "Dynamic Inversion", "Actuator
/// Torques Computation"), from one high-order RNEA at (q_d … q_d⁽⁴⁾):
///
/// ```text
/// θ_d = q_d + K_d⁻¹(M(q_d)q̈_d + N(q_d, q̇_d))
/// θ̇_d = q̇_d + K_d⁻¹(M q_d⁽³⁾ + Ṁq̈_d + Ṅ − K̇_d K_d⁻¹(M q̈_d + N))
/// τ_d = M(q_d)q̈_d + N(q_d, q̇_d) + B K_d⁻¹ α_d,
/// α_d = τ̈_r,d + K_d q̈_d + 2K̇_d(q̇_d − θ̇_d) + Φ_d k̈_d,   Φ_d = diag(q_d − θ_d)
/// ```
///
/// and τ_k,d = k_d (model 1) or γ⁻¹(k̈_d − β) at x_d = (q_d, q̇_d, θ_d, θ̇_d, k_d, k̇_d)
/// (model 2). Requires k_d > 0.
#[derive(Debug, Clone)]
pub struct VsFeedforward<S> {
    model: Model,
    b: DVector<f64>,
    stiffness: S,
    data: Data,
    tau: DVector<f64>,
    theta: DVector<f64>,
    dtheta: DVector<f64>,
    ddtheta: DVector<f64>,
    tau_k: DVector<f64>,
    input: DVector<f64>,
}

impl<S: StiffnessDynamics> VsFeedforward<S> {
    /// Build the feedforward for `model`, motor inertias B (> 0) and the stiffness model.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::InvalidParameter`].
    pub fn new(model: &Model, motor_inertia: &[f64], stiffness: S) -> Result<Self> {
        let n = model.nv();
        check_positive("B", motor_inertia, n)?;
        let z = || DVector::zeros(n);
        Ok(Self {
            model: model.clone(),
            b: DVector::from_column_slice(motor_inertia),
            stiffness,
            data: Data::new(model),
            tau: z(),
            theta: z(),
            dtheta: z(),
            ddtheta: z(),
            tau_k: z(),
            input: z(),
        })
    }

    /// τ_d, θ_d, θ̇_d, θ̈_d, τ_k,d at one reference sample.
    ///
    /// # Errors
    /// Input errors; [`CtrlError::Singular`] when k_d,i ≤ 0 or γᵢ(x_d) = 0.
    pub fn compute(&mut self, r: &VsReference<'_>) -> Result<VsFeedforwardOutput<'_>> {
        let n = self.model.nv();
        r.check(n)?;
        if r.k.iter().any(|k| *k <= 0.0) {
            return Err(CtrlError::Singular {
                what: "desired stiffness K_d (k_d,i <= 0)",
            });
        }
        let l = &r.link;
        let d = rnea_derivatives(&self.model, &mut self.data, l.q, l.dq, l.ddq, l.d3q, l.d4q)?;
        let direct = self.stiffness.dynamic_extension();
        for i in 0..n {
            let (k, dk, ddk) = (at(r.k, i), at(r.dk, i), at(r.ddk, i));
            let (tr, dtr, ddtr) = (atv(d.tau, i), atv(d.dtau, i), atv(d.ddtau, i));
            // w = θ_d − q_d with K_d w = τ_r,d, differentiated twice.
            let w = tr / k;
            let dw = (dtr - dk * w) / k;
            let ddw = (ddtr - 2.0 * dk * dw - ddk * w) / k;
            let theta = at(l.q, i) + w;
            let dtheta = at(l.dq, i) + dw;
            let ddtheta = at(l.ddq, i) + ddw;
            let js = JointSample {
                q: at(l.q, i),
                dq: at(l.dq, i),
                theta,
                dtheta,
                k,
                dk,
            };
            let (beta, gamma) = self.stiffness.coefficients(i, &js)?;
            if !(beta.is_finite() && gamma.is_finite()) {
                return Err(CtrlError::NonFinite {
                    what: "stiffness-model coefficients (beta, gamma)",
                });
            }
            if gamma == 0.0 {
                return Err(CtrlError::Singular {
                    what: "stiffness model (gamma_i = 0)",
                });
            }
            let input = (ddk - beta) / gamma;
            put(&mut self.theta, i, theta);
            put(&mut self.dtheta, i, dtheta);
            put(&mut self.ddtheta, i, ddtheta);
            put(&mut self.tau, i, atv(&self.b, i) * ddtheta + tr);
            put(&mut self.input, i, input);
            put(&mut self.tau_k, i, if direct { k } else { input });
        }
        check_output("feedforward torque", &self.tau)?;
        check_output("feedforward motor position", &self.theta)?;
        check_output("feedforward motor velocity", &self.dtheta)?;
        check_output("feedforward motor acceleration", &self.ddtheta)?;
        check_output("feedforward stiffness input", &self.input)?;
        check_output("feedforward stiffness command", &self.tau_k)?;
        Ok(VsFeedforwardOutput {
            tau: &self.tau,
            theta: &self.theta,
            dtheta: &self.dtheta,
            ddtheta: &self.ddtheta,
            tau_k: &self.tau_k,
            stiffness_input: &self.input,
        })
    }
}

/// The dynamic extension τ̈_k = u_k of stiffness model 1 (002 slides, "Dynamic Feedback
/// Linearization": "Dynamic extension on the input τ_k is needed"): a double integrator
/// per joint whose state (τ_k, τ̇_k) = (k, k̇) is part of x_e. [`Self::step`] is exact for
/// u_k held constant over the step (zero-order hold).
#[derive(Debug, Clone, PartialEq)]
pub struct DynamicExtension {
    tau_k: DVector<f64>,
    dtau_k: DVector<f64>,
}

impl DynamicExtension {
    /// Start from τ_k = `k0`, τ̇_k = `dk0`.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn new(k0: &[f64], dk0: &[f64]) -> Result<Self> {
        check_input("dk0", dk0, k0.len())?;
        check_input("k0", k0, k0.len())?;
        Ok(Self {
            tau_k: DVector::from_column_slice(k0),
            dtau_k: DVector::from_column_slice(dk0),
        })
    }

    /// τ_k ← τ_k + τ̇_k dt + u_k dt²/2, τ̇_k ← τ̇_k + u_k dt. Allocation-free.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`] (`dt` must be finite).
    pub fn step(&mut self, u_k: &[f64], dt: f64) -> Result<()> {
        check_input("u_k", u_k, self.tau_k.len())?;
        if !dt.is_finite() {
            return Err(CtrlError::NonFinite { what: "dt" });
        }
        for ((k, dk), u) in self.tau_k.iter_mut().zip(self.dtau_k.iter_mut()).zip(u_k) {
            *k += *dk * dt + 0.5 * u * dt * dt;
            *dk += u * dt;
        }
        check_output("tau_k", &self.tau_k)?;
        check_output("dtau_k", &self.dtau_k)
    }

    /// τ_k = k.
    #[must_use]
    pub fn tau_k(&self) -> &DVector<f64> {
        &self.tau_k
    }

    /// τ̇_k = k̇.
    #[must_use]
    pub fn dtau_k(&self) -> &DVector<f64> {
        &self.dtau_k
    }
}

// ---------------------------------------------------------------------------------------
// Antagonistic devices in (p, s) coordinates
// ---------------------------------------------------------------------------------------

/// The second derivatives of the elastic torque e = F(s)g(δ) and of the joint stiffness
/// k = F(s)g′(δ) of one antagonistic joint as affine functions of its inputs (τ, τ_k)
/// (002 slides, "Application to Antagonistic Variable Stiffness Devices"; derived in the
/// module docs): ë = e₀ + e_τ τ + e_τk τ_k, k̈ = k₀ + k_τ τ + k_τk τ_k, with
/// e_τ = −f g′/(2B), e_τk = f′g/B, k_τ = −f g″/(2B), k_τk = f′g′/B.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeviceJointAffine {
    /// ë at τ = τ_k = 0.
    pub e0: f64,
    /// ∂ë/∂τ = −f g′/(2B).
    pub e_tau: f64,
    /// ∂ë/∂τ_k = f′g/B.
    pub e_tau_k: f64,
    /// k̈ at τ = τ_k = 0.
    pub k0: f64,
    /// ∂k̈/∂τ = −f g″/(2B) (zero iff g″ = 0: only then k̈ = β + γτ_k holds).
    pub k_tau: f64,
    /// ∂k̈/∂τ_k = f′g′/B (the slides' γ when g is linear).
    pub k_tau_k: f64,
}

impl DeviceJointAffine {
    /// From the device evaluation at (δ = q − p, s), g(p − q) (= −g(δ) for odd g), the
    /// rates δ̇ = q̇ − ṗ, ṡ, the link acceleration q̈ᵢ and the motor inertia B:
    /// with δ̈ = q̈ + f g(p − q)/(2B) − τ/(2B) (from 2Bp̈ + F(s)g(p − q) = τ) and
    /// s̈ = (τ_k − h)/B (from Bs̈ + h = τ_k).
    #[must_use]
    pub fn new(ev: &DeviceEval, g_pq: f64, delta_dot: f64, s_dot: f64, qdd: f64, b: f64) -> Self {
        let dd0 = qdd + ev.f * g_pq / (2.0 * b);
        let sdd0 = -ev.h / b;
        let e0 = ev.ddf * ev.g * s_dot * s_dot
            + 2.0 * ev.df * ev.dg * s_dot * delta_dot
            + ev.f * ev.ddg * delta_dot * delta_dot
            + ev.df * ev.g * sdd0
            + ev.f * ev.dg * dd0;
        let k0 = ev.stiffness_acceleration(delta_dot, s_dot, dd0, sdd0);
        Self {
            e0,
            e_tau: -ev.f * ev.dg / (2.0 * b),
            e_tau_k: ev.df * ev.g / b,
            k0,
            k_tau: -ev.f * ev.ddg / (2.0 * b),
            k_tau_k: ev.df * ev.dg / b,
        }
    }

    /// (β, γ) of the "Second-Order Stiffness Model" k̈ = β + γτ_k when k̈ does not depend on
    /// τ (g″ = 0, i.e. linear g); `None` otherwise (Palli), where that model does not apply.
    #[must_use]
    pub fn beta_gamma(&self) -> Option<(f64, f64)> {
        (self.k_tau == 0.0).then_some((self.k0, self.k_tau_k))
    }

    /// The determinant e_τ k_τk − e_τk k_τ = −f f′(g′² − g g″)/(2B²) of the joint's 2 × 2
    /// decoupling block.
    #[must_use]
    pub fn determinant(&self) -> f64 {
        self.e_tau * self.k_tau_k - self.e_tau_k * self.k_tau
    }

    fn singular(&self) -> bool {
        let scale = (self.e_tau * self.k_tau_k).abs() + (self.e_tau_k * self.k_tau).abs();
        let det = self.determinant();
        !(det.is_finite() && det.abs() > 1e-12 * scale && scale > 0.0)
    }
}

/// The output of [`AntagonisticFl`].
#[derive(Debug, Clone, Copy)]
pub struct PsCommand<'a> {
    /// τ = τ_α − τ_β.
    pub tau: &'a DVector<f64>,
    /// τ_k = τ_α + τ_β.
    pub tau_k: &'a DVector<f64>,
    /// Motor torque τ_α = (τ_k + τ)/2.
    pub tau_alpha: &'a DVector<f64>,
    /// Motor torque τ_β = (τ_k − τ)/2.
    pub tau_beta: &'a DVector<f64>,
}

/// Feedback linearization of an antagonistic variable-stiffness robot directly in the
/// (p, s) coordinates of the 002 slides ("Application to Antagonistic Variable Stiffness
/// Devices", "Actual Variable Stiffness Joint Implementations"), outputs y = (q, k) with
/// the joint stiffness k = F(s)g′(q − p); valid for any device, including a nonlinear g
/// (Palli), where the K(q − θ) model does not apply (module docs).
///
/// Per joint: τ̈_r,i(q, q̇, q̈, q⁽³⁾, v_q) + ëᵢ = 0 and k̈ᵢ = v_k,i, both affine in (τᵢ, τ_k,i)
/// ([`DeviceJointAffine`]), solved as a 2 × 2 system; q̈ = −M⁻¹(N + F g),
/// q⁽³⁾ = −M⁻¹(τ̇_r(q, q̇, q̈, 0) + ė). Outer loop as [`VariableStiffnessFl`]. Singular
/// (error) when the 2 × 2 determinant −f f′(g′² − g g″)/(2B²) vanishes or k ≤ 0.
#[derive(Debug, Clone)]
pub struct AntagonisticFl<D> {
    model: Model,
    devices: Vec<D>,
    b: DVector<f64>,
    gains: VsGains,
    data: Data,
    evals: Vec<DeviceEval>,
    g_pq: DVector<f64>,
    qdd: DVector<f64>,
    q3: DVector<f64>,
    zeros: DVector<f64>,
    k: DVector<f64>,
    dk: DVector<f64>,
    v_q: DVector<f64>,
    v_k: DVector<f64>,
    tau: DVector<f64>,
    tau_k: DVector<f64>,
    tau_a: DVector<f64>,
    tau_b: DVector<f64>,
    qmat: DMatrix<f64>,
    col: DVector<f64>,
}

impl<D: DeviceFunctions> AntagonisticFl<D> {
    /// Build the law: one device per joint, the inertia B (> 0) of each of the two motors of
    /// a joint (so 2B for p and B for s), the outer-loop gains.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::InvalidParameter`].
    pub fn new(
        model: &Model,
        devices: Vec<D>,
        motor_inertia: &[f64],
        gains: &VsGains,
    ) -> Result<Self> {
        let n = model.nv();
        if devices.len() != n {
            return Err(CtrlError::DimensionMismatch {
                what: "devices",
                expected: n,
                got: devices.len(),
            });
        }
        if gains.nv() != n {
            return Err(CtrlError::DimensionMismatch {
                what: "gains",
                expected: n,
                got: gains.nv(),
            });
        }
        check_positive("B", motor_inertia, n)?;
        let z = || DVector::zeros(n);
        Ok(Self {
            model: model.clone(),
            devices,
            b: DVector::from_column_slice(motor_inertia),
            gains: gains.clone(),
            data: Data::new(model),
            evals: vec![DeviceEval::default(); n],
            g_pq: z(),
            qdd: z(),
            q3: z(),
            zeros: z(),
            k: z(),
            dk: z(),
            v_q: z(),
            v_k: z(),
            tau: z(),
            tau_k: z(),
            tau_a: z(),
            tau_b: z(),
            qmat: DMatrix::zeros(2 * n, 2 * n),
            col: z(),
        })
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.model.nv()
    }

    /// Device evaluations, k, k̇, the non-singularity check, M(q) factored.
    fn prepare(&mut self, x: &PsState<'_>) -> Result<()> {
        let n = self.nv();
        x.check(n)?;
        for (i, (d, ev)) in self.devices.iter().zip(self.evals.iter_mut()).enumerate() {
            let (q, p) = (at(x.q, i), at(x.p, i));
            let (dd, ds) = (at(x.dq, i) - at(x.dp, i), at(x.ds, i));
            *ev = d.eval_delta(q - p, at(x.s, i))?;
            let g_pq: f64 = d.g(p - q);
            if !g_pq.is_finite() {
                return Err(CtrlError::NonFinite {
                    what: "antagonistic device evaluation",
                });
            }
            if ev.stiffness <= 0.0 {
                return Err(CtrlError::Singular {
                    what: "decoupling matrix of the (p, s) model (joint stiffness k_i <= 0)",
                });
            }
            let aff = DeviceJointAffine::new(ev, g_pq, dd, ds, 0.0, atv(&self.b, i));
            if aff.singular() {
                return Err(CtrlError::Singular {
                    what: "decoupling matrix of the (p, s) model (f f'(g'^2 - g g'') = 0)",
                });
            }
            put(&mut self.g_pq, i, g_pq);
            put(&mut self.k, i, ev.stiffness);
            put(&mut self.dk, i, ev.stiffness_rate(dd, ds));
        }
        check_output("joint stiffness rate", &self.dk)?;
        crba(&self.model, &mut self.data, x.q)?;
        cholesky(&self.model, &mut self.data)?;
        Ok(())
    }

    fn link_derivatives(&mut self, x: &PsState<'_>) -> Result<()> {
        let nle = nonlinear_effects(&self.model, &mut self.data, x.q, x.dq)?;
        for (i, (a, ev)) in self.qdd.iter_mut().zip(&self.evals).enumerate() {
            *a = -atv(nle, i) - ev.torque;
        }
        mass_solve_in_place(&self.model, &self.data, self.qdd.as_mut_slice())?;
        let (_, dtau) = rnea_first_derivative(
            &self.model,
            &mut self.data,
            x.q,
            x.dq,
            self.qdd.as_slice(),
            self.zeros.as_slice(),
        )?;
        for (i, (j3, ev)) in self.q3.iter_mut().zip(&self.evals).enumerate() {
            let dd = at(x.dq, i) - at(x.dp, i);
            *j3 = -atv(dtau, i) - ev.torque_rate(dd, at(x.ds, i));
        }
        mass_solve_in_place(&self.model, &self.data, self.q3.as_mut_slice())?;
        check_output("link acceleration", &self.qdd)?;
        check_output("link jerk", &self.q3)
    }

    fn torque(&mut self, x: &PsState<'_>) -> Result<()> {
        let d = rnea_derivatives(
            &self.model,
            &mut self.data,
            x.q,
            x.dq,
            self.qdd.as_slice(),
            self.q3.as_slice(),
            self.v_q.as_slice(),
        )?;
        for (i, ev) in self.evals.iter().enumerate() {
            let dd = at(x.dq, i) - at(x.dp, i);
            let aff = DeviceJointAffine::new(
                ev,
                atv(&self.g_pq, i),
                dd,
                at(x.ds, i),
                atv(&self.qdd, i),
                atv(&self.b, i),
            );
            let r1 = -atv(d.ddtau, i) - aff.e0;
            let r2 = atv(&self.v_k, i) - aff.k0;
            let det = aff.determinant();
            let tau = (r1 * aff.k_tau_k - aff.e_tau_k * r2) / det;
            let tau_k = (aff.e_tau * r2 - aff.k_tau * r1) / det;
            let (ta, tb) = motor_torques(tau, tau_k);
            put(&mut self.tau, i, tau);
            put(&mut self.tau_k, i, tau_k);
            put(&mut self.tau_a, i, ta);
            put(&mut self.tau_b, i, tb);
        }
        check_output("torque", &self.tau)?;
        check_output("stiffness torque", &self.tau_k)?;
        check_output("motor torque alpha", &self.tau_a)?;
        check_output("motor torque beta", &self.tau_b)
    }

    fn command(&self) -> PsCommand<'_> {
        PsCommand {
            tau: &self.tau,
            tau_k: &self.tau_k,
            tau_alpha: &self.tau_a,
            tau_beta: &self.tau_b,
        }
    }

    /// The inner law: (τ, τ_k) making q⁽⁴⁾ = `v_q` and k̈ = `v_k` (k = F(s)g′(q − p)).
    ///
    /// # Errors
    /// Input errors; [`CtrlError::Singular`] at a singular state; [`CtrlError::NonFinite`].
    pub fn compute_with_input(
        &mut self,
        x: &PsState<'_>,
        v_q: &[f64],
        v_k: &[f64],
    ) -> Result<PsCommand<'_>> {
        let n = self.nv();
        check_input("v_q", v_q, n)?;
        check_input("v_k", v_k, n)?;
        self.prepare(x)?;
        self.link_derivatives(x)?;
        self.v_q.copy_from_slice(v_q);
        self.v_k.copy_from_slice(v_k);
        self.torque(x)?;
        Ok(self.command())
    }

    /// The tracking law v = v_f + P(z_d − Ψ) (002 slides, "Control Strategy") then the
    /// linearizing feedback.
    ///
    /// # Errors
    /// As [`Self::compute_with_input`].
    pub fn compute(&mut self, x: &PsState<'_>, r: &VsReference<'_>) -> Result<PsCommand<'_>> {
        r.check(self.nv())?;
        self.prepare(x)?;
        self.link_derivatives(x)?;
        outer_loop(
            &self.gains,
            x.q,
            x.dq,
            self.qdd.as_slice(),
            self.q3.as_slice(),
            self.k.as_slice(),
            self.dk.as_slice(),
            r,
            &mut self.v_q,
            &mut self.v_k,
        );
        self.torque(x)?;
        Ok(self.command())
    }

    /// The decoupling matrix of [q⁽⁴⁾; k̈] = [α; κ] + Q[τ; τ_k] in (p, s) coordinates:
    /// Q = [[−M⁻¹E_τ, −M⁻¹E_τk], [K_τ, K_τk]] with the diagonal coefficients of
    /// [`DeviceJointAffine`] (for linear g it equals the K-model Q with B → 2B,
    /// γ = f′/B). Allocation-free.
    ///
    /// # Errors
    /// As [`Self::compute_with_input`].
    pub fn decoupling_matrix(&mut self, x: &PsState<'_>) -> Result<&DMatrix<f64>> {
        self.prepare(x)?;
        let n = self.nv();
        self.qmat.fill(0.0);
        for j in 0..n {
            let ev = self.evals.get(j).copied().unwrap_or_default();
            let dd = at(x.dq, j) - at(x.dp, j);
            let aff = DeviceJointAffine::new(
                &ev,
                atv(&self.g_pq, j),
                dd,
                at(x.ds, j),
                0.0,
                atv(&self.b, j),
            );
            self.col.fill(0.0);
            put(&mut self.col, j, 1.0);
            mass_solve_in_place(&self.model, &self.data, self.col.as_mut_slice())?;
            for i in 0..n {
                let m = atv(&self.col, i);
                if let Some(e) = self.qmat.get_mut((i, j)) {
                    *e = -m * aff.e_tau;
                }
                if let Some(e) = self.qmat.get_mut((i, n + j)) {
                    *e = -m * aff.e_tau_k;
                }
            }
            if let Some(e) = self.qmat.get_mut((n + j, j)) {
                *e = aff.k_tau;
            }
            if let Some(e) = self.qmat.get_mut((n + j, n + j)) {
                *e = aff.k_tau_k;
            }
        }
        if self.qmat.iter().all(|v| v.is_finite()) {
            Ok(&self.qmat)
        } else {
            Err(CtrlError::NonFinite {
                what: "decoupling matrix of the (p, s) model",
            })
        }
    }

    /// Joint stiffness k = F(s)g′(q − p) of the last call.
    #[must_use]
    pub fn stiffness(&self) -> &DVector<f64> {
        &self.k
    }

    /// k̇ of the last call.
    #[must_use]
    pub fn stiffness_rate(&self) -> &DVector<f64> {
        &self.dk
    }

    /// q̈ from the state, last call.
    #[must_use]
    pub fn link_acceleration(&self) -> &DVector<f64> {
        &self.qdd
    }

    /// q⁽³⁾ from the state, last call.
    #[must_use]
    pub fn link_jerk(&self) -> &DVector<f64> {
        &self.q3
    }

    /// The new inputs (v_q, v_k) of the last call.
    #[must_use]
    pub fn new_input(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.v_q, &self.v_k)
    }

    /// The devices.
    #[must_use]
    pub fn devices(&self) -> &[D] {
        &self.devices
    }
}
