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
//! The slides' model ([`devices`]): M q̈ + N + F(s)g(q − p) = 0,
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

pub mod antagonistic_fl;
pub mod devices;
pub mod inversion;
pub mod linearization;
pub mod model;

pub use antagonistic_fl::{AntagonisticFl, DeviceJointAffine, PsCommand};
pub use devices::{
    AntagonisticDevice, DeviceEval, DeviceFunctions, MiglioreQuadratic, PalliExponential,
    VsaCubicPolynomial, motor_torques, motors_from_ps, ps_from_motors,
};
pub use inversion::{DynamicExtension, VsFeedforward, VsFeedforwardOutput};
pub use linearization::{PsState, VariableStiffnessFl, VsCommand, VsGains};
pub use model::{
    ConstantGain, DirectStiffness, JointSample, LinearDeviceStiffness, StiffnessDynamics,
    StiffnessFn, VsReference, VsState,
};

use nalgebra::DVector;

use crate::check::{check_elements, check_size};
use crate::error::{CtrlError, Result};

// Per-joint access for the laws of this module. Sizes are checked on entry, so the
// defaults of these helpers are never used.

#[inline]
pub(super) fn at(x: &[f64], i: usize) -> f64 {
    x.get(i).copied().unwrap_or(0.0)
}

#[inline]
pub(super) fn atv(x: &DVector<f64>, i: usize) -> f64 {
    x.get(i).copied().unwrap_or(0.0)
}

#[inline]
pub(super) fn put(x: &mut DVector<f64>, i: usize, v: f64) {
    if let Some(y) = x.get_mut(i) {
        *y = v;
    }
}

pub(super) fn check_positive(what: &str, x: &[f64], n: usize) -> Result<()> {
    check_size("motor inertia B", n, x.len())?;
    check_elements(what, x, true)
}

/// (β, γ) of a stiffness model at one joint must be finite, and γ nonzero (else `singular`:
/// the matrix that is singular).
pub(super) fn check_beta_gamma(beta: f64, gamma: f64, singular: &'static str) -> Result<()> {
    if !(beta.is_finite() && gamma.is_finite()) {
        return Err(CtrlError::NonFinite {
            what: "stiffness-model coefficients (beta, gamma)",
        });
    }
    if gamma == 0.0 {
        return Err(CtrlError::Singular { what: singular });
    }
    Ok(())
}
