//! Dynamic inversion of robots with variable joint stiffness (002 slides, "Dynamic
//! Inversion", "Actuator Torques Computation"): the nominal (θ_d, θ̇_d, τ_d) along
//! (q_d, k_d) ([`VsFeedforward`]) and the dynamic extension τ̈_k = u_k of stiffness model 1
//! ([`DynamicExtension`]).

use flex_dyn::{Data, Model, rnea_derivatives};
use nalgebra::DVector;

use super::model::*;
use super::{at, atv, check_beta_gamma, check_positive, put};
use crate::check::{check_input, check_output};
use crate::error::{CtrlError, Result};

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
            check_beta_gamma(beta, gamma, "stiffness model (gamma_i = 0)")?;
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
