//! Elastic joints of constant stiffness (model (1–2) of 000_daacad520e10b47d.txt):
//!
//! ```text
//! M(q)q̈ + c(q, q̇) + g(q) + D_q q̇ + K(q − θ) = 0          (1)
//! B θ̈ + D_θ θ̇ + K(θ − q) = τ                              (2)
//! ```
//!
//! [`GravityCancellation`] — dynamic gravity cancellation τ = τ_g + τ₀, τ_g of (13);
//! [`CancellingPd`] — the PD regulator with cancellation (19–21) (Theorem 1).
//! The regulation baselines are in [`crate::regulation`], feedback linearization and
//! feedforward in [`crate::tracking`].
//!
//! Every controller is built once (it owns its workspace) and its `compute` neither allocates
//! nor panics; non-finite or mis-sized inputs return an error instead of a torque, and a
//! torque is never NaN/inf.

use flex_dyn::{
    Data, Model, cholesky, crba, gravity_derivatives, mass_solve_in_place, nonlinear_effects,
    rnea_first_derivative,
};

use crate::transmission::check_param;
use nalgebra::DVector;

use crate::drives::ElasticDrives;
use crate::error::{CtrlError, Result};

/// The measured full state (q, θ, q̇, θ̇) of an elastic-joint robot (each of size nv).
#[derive(Debug, Clone, Copy)]
pub struct ElasticState<'a> {
    /// Link positions q.
    pub q: &'a [f64],
    /// Motor positions θ (reflected through the reduction, as in (1–2)).
    pub theta: &'a [f64],
    /// Link velocities q̇.
    pub dq: &'a [f64],
    /// Motor velocities θ̇.
    pub dtheta: &'a [f64],
}

/// Check a vector input: size, then finiteness.
pub(crate) fn check_input(what: &'static str, x: &[f64], n: usize) -> Result<()> {
    if x.len() != n {
        return Err(CtrlError::DimensionMismatch {
            what,
            expected: n,
            got: x.len(),
        });
    }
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

impl ElasticState<'_> {
    /// Check sizes and finiteness of all four vectors.
    pub fn check(&self, n: usize) -> Result<()> {
        check_input("q", self.q, n)?;
        check_input("theta", self.theta, n)?;
        check_input("dq", self.dq, n)?;
        check_input("dtheta", self.dtheta, n)
    }
}

/// Validate a parameter vector: length `n`, finite, `> 0` (`strict`) or `≥ 0`.
pub(crate) fn check_params(what: &'static str, x: &[f64], n: usize, strict: bool) -> Result<()> {
    if x.len() != n {
        return Err(CtrlError::DimensionMismatch {
            what,
            expected: n,
            got: x.len(),
        });
    }
    for (i, v) in x.iter().enumerate() {
        if strict {
            check_param(
                &format!("{what}[{i}]"),
                *v,
                *v > 0.0,
                "must be finite and > 0",
            )?;
        } else {
            check_param(
                &format!("{what}[{i}]"),
                *v,
                *v >= 0.0,
                "must be finite and >= 0",
            )?;
        }
    }
    Ok(())
}

/// The link acceleration q̈ = M(q)⁻¹(−c(q, q̇) − g(q) − D_q q̇ − τ_link) of the link equation
/// ((22), (31), (44) of 000_daacad520e10b47d.txt, n-DoF), τ_link being the total
/// flexibility torque on each joint. Leaves c + g in `data.nle`, M in `data.m` and its
/// Cholesky factor in `data.chol`. Allocation free.
pub(crate) fn link_acceleration(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    dq: &[f64],
    d_q: &DVector<f64>,
    tau_link: &DVector<f64>,
    qdd: &mut DVector<f64>,
) -> Result<()> {
    nonlinear_effects(model, data, q, dq)?;
    for ((((out, nle), d), v), t) in qdd
        .iter_mut()
        .zip(data.nle.iter())
        .zip(d_q.iter())
        .zip(dq)
        .zip(tau_link.iter())
    {
        *out = -nle - d * v - t;
    }
    crba(model, data, q)?;
    cholesky(model, data)?;
    mass_solve_in_place(model, data, qdd.as_mut_slice())?;
    check_output("link acceleration", qdd)
}

/// Workspace shared by the elastic-joint laws: q̈ and q⁽³⁾ of the link from the state.
#[derive(Debug, Clone)]
pub(crate) struct LinkWork {
    pub data: Data,
    /// q̈ from (1).
    pub qdd: DVector<f64>,
    /// q⁽³⁾ from the time derivative of (1).
    pub q3: DVector<f64>,
    /// Kept at zero.
    pub zeros: DVector<f64>,
    /// Flexibility torque on the links, K(q − θ).
    pub tau_link: DVector<f64>,
}

impl LinkWork {
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        Self {
            data: Data::new(model),
            qdd: DVector::zeros(n),
            q3: DVector::zeros(n),
            zeros: DVector::zeros(n),
            tau_link: DVector::zeros(n),
        }
    }

    /// q̈ = M⁻¹(K(θ − q) − c − g − D_q q̇), the link equation (1) solved for q̈ (through
    /// [`link_acceleration`] with τ_link = K(q − θ)); leaves the Cholesky factor of M(q) in
    /// `data.chol`.
    pub fn link_acceleration(
        &mut self,
        model: &Model,
        drives: &ElasticDrives,
        s: &ElasticState<'_>,
    ) -> Result<()> {
        for (((t, k), q), th) in self
            .tau_link
            .iter_mut()
            .zip(drives.stiffness().iter())
            .zip(s.q)
            .zip(s.theta)
        {
            *t = k * (q - th);
        }
        link_acceleration(
            model,
            &mut self.data,
            s.q,
            s.dq,
            drives.link_damping(),
            &self.tau_link,
            &mut self.qdd,
        )
    }

    /// q⁽³⁾ = M⁻¹(K(θ̇ − q̇) − D_q q̈ − [Ṁq̈ + ṅ]) from the time derivative of (1), where
    /// Ṁq̈ + ṅ = τ̇_rnea(q, q̇, q̈, 0) (one first-order high-order RNEA pass). Call
    /// [`Self::link_acceleration`] first. Overwrites `data.tau` with τ_rnea(q, q̇, q̈).
    pub fn link_jerk(
        &mut self,
        model: &Model,
        drives: &ElasticDrives,
        s: &ElasticState<'_>,
    ) -> Result<()> {
        rnea_first_derivative(
            model,
            &mut self.data,
            s.q,
            s.dq,
            self.qdd.as_slice(),
            self.zeros.as_slice(),
        )?;
        for (i, out) in self.q3.iter_mut().enumerate() {
            let k = drives.stiffness().get(i).copied().unwrap_or(0.0);
            let dq = drives.link_damping().get(i).copied().unwrap_or(0.0);
            let (Some(v), Some(w), Some(a), Some(d)) = (
                s.dq.get(i),
                s.dtheta.get(i),
                self.qdd.get(i),
                self.data.dtau.get(i),
            ) else {
                continue;
            };
            *out = k * (w - v) - dq * a - d;
        }
        mass_solve_in_place(model, &self.data, self.q3.as_mut_slice())?;
        Ok(())
    }
}

/// Dynamic gravity cancellation for elastic joints: τ = τ_g + τ₀ (12) with
///
/// ```text
/// τ_g = g(q) + D_θ K⁻¹ ġ(q) + B K⁻¹ g̈(q)                   (13)
/// ```
///
/// of 000_daacad520e10b47d.txt, where ġ = ∂g/∂q q̇, g̈ = ∂g/∂q q̈ + q̇ᵀ∂²g/∂q² q̇, and q̈
/// comes from the link equation (1) at the measured state. With matched initial conditions
/// (14), the link motion q(t) equals that of the same robot without gravity under τ₀.
/// ġ, g̈ come from the O(n) gravity recursion of flex-dyn.
#[derive(Debug, Clone)]
pub struct GravityCancellation {
    model: Model,
    drives: ElasticDrives,
    pub(crate) work: LinkWork,
    tau_g: DVector<f64>,
    tau: DVector<f64>,
}

impl GravityCancellation {
    /// Build the law for `model` with `drives` (one per joint).
    pub fn new(model: &Model, drives: &ElasticDrives) -> Result<Self> {
        drives.check_model(model)?;
        let n = model.nv();
        Ok(Self {
            model: model.clone(),
            drives: drives.clone(),
            work: LinkWork::new(model),
            tau_g: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.model.nv()
    }

    /// The gravity-cancelling torque τ_g of (13) at the measured state.
    pub fn gravity_torque(&mut self, s: &ElasticState<'_>) -> Result<&DVector<f64>> {
        s.check(self.nv())?;
        self.update(s)?;
        Ok(&self.tau_g)
    }

    fn update(&mut self, s: &ElasticState<'_>) -> Result<()> {
        self.work.link_acceleration(&self.model, &self.drives, s)?;
        let (g, dg, ddg) = gravity_derivatives(
            &self.model,
            &mut self.work.data,
            s.q,
            s.dq,
            self.work.qdd.as_slice(),
        )?;
        let d = &self.drives;
        for (i, out) in self.tau_g.iter_mut().enumerate() {
            let (Some(g), Some(dg), Some(ddg), Some(k), Some(b), Some(dth)) = (
                g.get(i),
                dg.get(i),
                ddg.get(i),
                d.stiffness().get(i),
                d.motor_inertia().get(i),
                d.motor_damping().get(i),
            ) else {
                continue;
            };
            *out = g + dth / k * dg + b / k * ddg;
        }
        check_output("gravity-cancelling torque", &self.tau_g)
    }

    /// τ = τ_g + τ₀ (12): the motor torque that makes the link move as the gravity-free robot
    /// driven by `tau0`.
    pub fn compute(&mut self, s: &ElasticState<'_>, tau0: &[f64]) -> Result<&DVector<f64>> {
        let n = self.nv();
        s.check(n)?;
        check_input("tau0", tau0, n)?;
        self.update(s)?;
        for ((t, g), t0) in self.tau.iter_mut().zip(self.tau_g.iter()).zip(tau0) {
            *t = g + t0;
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// q̈ of the last call (from the link equation (1)).
    pub fn link_acceleration(&self) -> &DVector<f64> {
        &self.work.qdd
    }

    /// g(q) of the last call.
    pub fn gravity(&self) -> &DVector<f64> {
        &self.work.data.g
    }

    /// ġ of the last call.
    pub fn gravity_rate(&self) -> &DVector<f64> {
        &self.work.data.dg
    }

    /// The drives.
    pub fn drives(&self) -> &ElasticDrives {
        &self.drives
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }
}

/// Diagonal PD gains K_P, K_D (per joint, each > 0).
#[derive(Debug, Clone, PartialEq)]
pub struct PdGains {
    kp: DVector<f64>,
    kd: DVector<f64>,
}

impl PdGains {
    /// Gains from per-joint values (same length, finite, > 0).
    pub fn new(kp: &[f64], kd: &[f64]) -> Result<Self> {
        if kd.len() != kp.len() {
            return Err(CtrlError::DimensionMismatch {
                what: "kd",
                expected: kp.len(),
                got: kd.len(),
            });
        }
        for (what, x) in [("K_P", kp), ("K_D", kd)] {
            for (i, v) in x.iter().enumerate() {
                if !v.is_finite() || *v <= 0.0 {
                    return Err(CtrlError::InvalidParameter {
                        what: format!("{what}[{i}]"),
                        value: *v,
                        reason: "must be finite and > 0",
                    });
                }
            }
        }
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
        if self.kp.len() != n {
            return Err(CtrlError::DimensionMismatch {
                what: "gains",
                expected: n,
                got: self.kp.len(),
            });
        }
        Ok(())
    }
}

/// The PD-type regulator with dynamic gravity cancellation (19–21) of
/// 000_daacad520e10b47d.txt:
///
/// ```text
/// τ = τ_g + τ₀,   τ_g of (13) (with the D_θ, D_q terms),
/// τ₀ = K_P(q_d − θ + K⁻¹g(q)) − K_D(θ̇ − K⁻¹ġ(q))            (21)
/// ```
///
/// Theorem 1: the state (18) q = q_d, θ = q_d + K⁻¹g(q_d), q̇ = θ̇ = 0 is globally
/// asymptotically stable for any K_P, K_D > 0 and any K > 0 (no lower bound on K).
/// τ₀ equals the motor PD τ₀ = K_P(q_d − θ₀) − K_D θ̇₀ of the gravity-free robot.
#[derive(Debug, Clone)]
pub struct CancellingPd {
    cancel: GravityCancellation,
    gains: PdGains,
    q_d: DVector<f64>,
    tau0: DVector<f64>,
    tau: DVector<f64>,
}

impl CancellingPd {
    /// Build the regulator towards the link set-point `q_d`.
    pub fn new(
        model: &Model,
        drives: &ElasticDrives,
        gains: &PdGains,
        q_d: &[f64],
    ) -> Result<Self> {
        let n = model.nv();
        gains.check(n)?;
        check_input("q_d", q_d, n)?;
        Ok(Self {
            cancel: GravityCancellation::new(model, drives)?,
            gains: gains.clone(),
            q_d: DVector::from_column_slice(q_d),
            tau0: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// Change the set-point (allocation-free).
    pub fn set_target(&mut self, q_d: &[f64]) -> Result<()> {
        check_input("q_d", q_d, self.q_d.len())?;
        self.q_d.copy_from_slice(q_d);
        Ok(())
    }

    /// Motor torque (19) at the measured state.
    pub fn compute(&mut self, s: &ElasticState<'_>) -> Result<&DVector<f64>> {
        let n = self.q_d.len();
        s.check(n)?;
        self.cancel.update(s)?;
        let g = &self.cancel.work.data.g;
        let dg = &self.cancel.work.data.dg;
        let k = self.cancel.drives.stiffness();
        for i in 0..n {
            let (Some(t0), Some(qd), Some(th), Some(w), Some(g), Some(dg), Some(k)) = (
                self.tau0.get_mut(i),
                self.q_d.get(i),
                s.theta.get(i),
                s.dtheta.get(i),
                g.get(i),
                dg.get(i),
                k.get(i),
            ) else {
                continue;
            };
            let kp = self.gains.kp.get(i).copied().unwrap_or(0.0);
            let kd = self.gains.kd.get(i).copied().unwrap_or(0.0);
            *t0 = kp * (qd - th + g / k) - kd * (w - dg / k);
        }
        for ((t, g), t0) in self
            .tau
            .iter_mut()
            .zip(self.cancel.tau_g.iter())
            .zip(self.tau0.iter())
        {
            *t = g + t0;
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// The PD part τ₀ (21) of the last call.
    pub fn pd_torque(&self) -> &DVector<f64> {
        &self.tau0
    }

    /// The gravity-cancelling part τ_g (13) of the last call.
    pub fn gravity_torque(&self) -> &DVector<f64> {
        &self.cancel.tau_g
    }

    /// The desired motor position θ_d = q_d + K⁻¹g(q_d) of the equilibrium (18) (allocates;
    /// not for the control loop).
    pub fn motor_equilibrium(&self) -> Result<DVector<f64>> {
        let model = &self.cancel.model;
        let mut data = Data::new(model);
        let g = flex_dyn::gravity(model, &mut data, self.q_d.as_slice())?;
        Ok(DVector::from_fn(self.q_d.len(), |i, _| {
            let k = self
                .cancel
                .drives
                .stiffness()
                .get(i)
                .copied()
                .unwrap_or(1.0);
            self.q_d.get(i).copied().unwrap_or(0.0) + g.get(i).copied().unwrap_or(0.0) / k
        }))
    }
}
