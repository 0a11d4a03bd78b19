//! Trajectory tracking for elastic joints (001 slides, "Trajectory Tracking",
//! 001_531fe8eb57572bd9.txt; DESIGN §4):
//!
//! - [`FeedbackLinearization`] — exact linearization (relative degree 4 per joint) by static
//!   state feedback, q̈ and q⁽³⁾ from the state, torque from one high-order RNEA:
//!   `u = τ_rnea(q, q̇, q̈) + D_q q̇ + D_θ θ̇ + B q̈ + B K⁻¹[τ̈_rnea(q, q̇, q̈, q⁽³⁾, v) + D_q q⁽³⁾]`,
//!   `v = q_d⁽⁴⁾ + K₃e⁽³⁾ + K₂ë + K₁ė + K₀e`, e = q_d − q;
//! - [`Feedforward`] — the nominal τ_d, θ_d, θ̇_d along q_d(t) ("computed torque" of the
//!   reduced model, with the viscous terms);
//! - [`LinearTracking`] — τ = τ_d + K_P(θ_d − θ) + K_D(θ̇_d − θ̇) ("even simpler realization
//!   using only motor measures").
//!
//! The formulas: from (1), τ_rnea(q, q̇, q̈) + D_q q̇ = K(θ − q); differentiating twice,
//! θ̈ = q̈ + K⁻¹(τ̈_rnea + D_q q⁽³⁾); substituting in (2) gives the torque above.

use flex_dyn::{Data, Model, rnea_derivatives};
use nalgebra::DVector;

use crate::drives::ElasticDrives;
use crate::elastic::{ElasticState, LinkWork, PdGains, check_input, check_output};
use crate::error::{CtrlError, Result};

/// A reference link trajectory sample q_d and its first four time derivatives (each size nv).
#[derive(Debug, Clone, Copy)]
pub struct Reference<'a> {
    /// q_d.
    pub q: &'a [f64],
    /// q̇_d.
    pub dq: &'a [f64],
    /// q̈_d.
    pub ddq: &'a [f64],
    /// q_d⁽³⁾.
    pub d3q: &'a [f64],
    /// q_d⁽⁴⁾.
    pub d4q: &'a [f64],
}

impl Reference<'_> {
    /// Check sizes and finiteness.
    pub fn check(&self, n: usize) -> Result<()> {
        check_input("q_d", self.q, n)?;
        check_input("dq_d", self.dq, n)?;
        check_input("ddq_d", self.ddq, n)?;
        check_input("d3q_d", self.d3q, n)?;
        check_input("d4q_d", self.d4q, n)
    }
}

/// Gains K₀…K₃ of the linearized error dynamics e⁽⁴⁾ + K₃e⁽³⁾ + K₂ë + K₁ė + K₀e = 0 per joint,
/// checked to make s⁴ + K₃s³ + K₂s² + K₁s + K₀ Hurwitz (Routh–Hurwitz).
#[derive(Debug, Clone, PartialEq)]
pub struct FlGains {
    k: [DVector<f64>; 4],
}

impl FlGains {
    /// Per-joint gains (K₀, K₁, K₂, K₃), each of length n.
    pub fn new(k0: &[f64], k1: &[f64], k2: &[f64], k3: &[f64]) -> Result<Self> {
        let n = k0.len();
        for (what, x) in [("K1", k1), ("K2", k2), ("K3", k3)] {
            if x.len() != n {
                return Err(CtrlError::DimensionMismatch {
                    what,
                    expected: n,
                    got: x.len(),
                });
            }
        }
        for i in 0..n {
            let g = |x: &[f64]| x.get(i).copied().unwrap_or(f64::NAN);
            let (a0, a1, a2, a3) = (g(k0), g(k1), g(k2), g(k3));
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
        })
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

    /// K₀ … K₃.
    pub fn gains(&self) -> &[DVector<f64>; 4] {
        &self.k
    }
}

/// Feedback linearization of the elastic-joint robot (1–2) (001 slides, "Feedback
/// linearization", relative degree 4 per joint): makes q⁽⁴⁾ = v with
/// v = q_d⁽⁴⁾ + K₃(q_d⁽³⁾ − q⁽³⁾) + K₂(q̈_d − q̈) + K₁(q̇_d − q̇) + K₀(q_d − q), so the tracking
/// error decays exponentially. q̈ and q⁽³⁾ are computed from the state (q, θ, q̇, θ̇) through
/// (1) and its derivative; the torque needs one high-order RNEA (DESIGN §4 formula, with the
/// viscous terms D_q, D_θ).
#[derive(Debug, Clone)]
pub struct FeedbackLinearization {
    model: Model,
    drives: ElasticDrives,
    gains: FlGains,
    work: LinkWork,
    v: DVector<f64>,
    tau: DVector<f64>,
}

impl FeedbackLinearization {
    /// Build the law.
    pub fn new(model: &Model, drives: &ElasticDrives, gains: &FlGains) -> Result<Self> {
        drives.check_model(model)?;
        let n = model.nv();
        if gains.k[0].len() != n {
            return Err(CtrlError::DimensionMismatch {
                what: "gains",
                expected: n,
                got: gains.k[0].len(),
            });
        }
        Ok(Self {
            model: model.clone(),
            drives: drives.clone(),
            gains: gains.clone(),
            work: LinkWork::new(model),
            v: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.model.nv()
    }

    /// The torque making q⁽⁴⁾ = `v` exactly (no outer loop): the inner linearizing law.
    pub fn compute_with_input(&mut self, s: &ElasticState<'_>, v: &[f64]) -> Result<&DVector<f64>> {
        let n = self.nv();
        s.check(n)?;
        check_input("v", v, n)?;
        self.work.link_acceleration(&self.model, &self.drives, s)?;
        self.work.link_jerk(&self.model, &self.drives, s)?;
        self.v.copy_from_slice(v);
        self.torque(s)
    }

    /// The tracking law: outer loop v from the reference and the state, then the linearizing
    /// torque.
    pub fn compute(&mut self, s: &ElasticState<'_>, r: &Reference<'_>) -> Result<&DVector<f64>> {
        let n = self.nv();
        s.check(n)?;
        r.check(n)?;
        self.work.link_acceleration(&self.model, &self.drives, s)?;
        self.work.link_jerk(&self.model, &self.drives, s)?;
        let [k0, k1, k2, k3] = &self.gains.k;
        for i in 0..n {
            let get = |x: &[f64]| x.get(i).copied().unwrap_or(0.0);
            let getv = |x: &DVector<f64>| x.get(i).copied().unwrap_or(0.0);
            let e0 = get(r.q) - get(s.q);
            let e1 = get(r.dq) - get(s.dq);
            let e2 = get(r.ddq) - getv(&self.work.qdd);
            let e3 = get(r.d3q) - getv(&self.work.q3);
            if let Some(vi) = self.v.get_mut(i) {
                *vi = get(r.d4q) + getv(k3) * e3 + getv(k2) * e2 + getv(k1) * e1 + getv(k0) * e0;
            }
        }
        self.torque(s)
    }

    fn torque(&mut self, s: &ElasticState<'_>) -> Result<&DVector<f64>> {
        let d = rnea_derivatives(
            &self.model,
            &mut self.work.data,
            s.q,
            s.dq,
            self.work.qdd.as_slice(),
            self.work.q3.as_slice(),
            self.v.as_slice(),
        )?;
        let dr = &self.drives;
        for (i, t) in self.tau.iter_mut().enumerate() {
            let g = |x: &DVector<f64>| x.get(i).copied().unwrap_or(0.0);
            let (b, k, dq, dth) = (
                g(dr.motor_inertia()),
                g(dr.stiffness()),
                g(dr.link_damping()),
                g(dr.motor_damping()),
            );
            let qd = s.dq.get(i).copied().unwrap_or(0.0);
            let w = s.dtheta.get(i).copied().unwrap_or(0.0);
            let qdd = g(&self.work.qdd);
            let q3 = g(&self.work.q3);
            *t = g(d.tau) + dq * qd + dth * w + b * qdd + b / k * (g(d.ddtau) + dq * q3);
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// q̈ computed from the state by the last call.
    pub fn link_acceleration(&self) -> &DVector<f64> {
        &self.work.qdd
    }

    /// q⁽³⁾ computed from the state by the last call.
    pub fn link_jerk(&self) -> &DVector<f64> {
        &self.work.q3
    }

    /// The new input v of the last call.
    pub fn new_input(&self) -> &DVector<f64> {
        &self.v
    }
}

/// The nominal motor trajectory along q_d(t) (001 slides, "Computed Torque", reduced model,
/// with viscous terms), from one high-order RNEA at (q_d … q_d⁽⁴⁾):
///
/// ```text
/// θ_d  = q_d + K⁻¹(τ_rnea + D_q q̇_d)
/// θ̇_d  = q̇_d + K⁻¹(τ̇_rnea + D_q q̈_d)
/// τ_d  = τ_rnea + D_q q̇_d + D_θ θ̇_d + B q̈_d + B K⁻¹(τ̈_rnea + D_q q_d⁽³⁾)
/// ```
#[derive(Debug, Clone)]
pub struct Feedforward {
    model: Model,
    drives: ElasticDrives,
    data: Data,
    tau_d: DVector<f64>,
    theta_d: DVector<f64>,
    dtheta_d: DVector<f64>,
}

/// The outputs of [`Feedforward::compute`].
#[derive(Debug, Clone, Copy)]
pub struct FeedforwardOutput<'a> {
    /// Nominal motor torque τ_d.
    pub tau: &'a DVector<f64>,
    /// Nominal motor position θ_d.
    pub theta: &'a DVector<f64>,
    /// Nominal motor velocity θ̇_d.
    pub dtheta: &'a DVector<f64>,
}

impl Feedforward {
    /// Build the feedforward for `model` with `drives`.
    pub fn new(model: &Model, drives: &ElasticDrives) -> Result<Self> {
        drives.check_model(model)?;
        let n = model.nv();
        Ok(Self {
            model: model.clone(),
            drives: drives.clone(),
            data: Data::new(model),
            tau_d: DVector::zeros(n),
            theta_d: DVector::zeros(n),
            dtheta_d: DVector::zeros(n),
        })
    }

    /// τ_d, θ_d, θ̇_d at one reference sample.
    pub fn compute(&mut self, r: &Reference<'_>) -> Result<FeedforwardOutput<'_>> {
        let n = self.model.nv();
        r.check(n)?;
        let d = rnea_derivatives(&self.model, &mut self.data, r.q, r.dq, r.ddq, r.d3q, r.d4q)?;
        let dr = &self.drives;
        for i in 0..n {
            let g = |x: &DVector<f64>| x.get(i).copied().unwrap_or(0.0);
            let gs = |x: &[f64]| x.get(i).copied().unwrap_or(0.0);
            let (b, k, dq, dth) = (
                g(dr.motor_inertia()),
                g(dr.stiffness()),
                g(dr.link_damping()),
                g(dr.motor_damping()),
            );
            let theta = gs(r.q) + (g(d.tau) + dq * gs(r.dq)) / k;
            let dtheta = gs(r.dq) + (g(d.dtau) + dq * gs(r.ddq)) / k;
            let tau = g(d.tau)
                + dq * gs(r.dq)
                + dth * dtheta
                + b * gs(r.ddq)
                + b / k * (g(d.ddtau) + dq * gs(r.d3q));
            if let (Some(t), Some(th), Some(w)) = (
                self.tau_d.get_mut(i),
                self.theta_d.get_mut(i),
                self.dtheta_d.get_mut(i),
            ) {
                *t = tau;
                *th = theta;
                *w = dtheta;
            }
        }
        check_output("feedforward torque", &self.tau_d)?;
        check_output("feedforward motor position", &self.theta_d)?;
        check_output("feedforward motor velocity", &self.dtheta_d)?;
        Ok(FeedforwardOutput {
            tau: &self.tau_d,
            theta: &self.theta_d,
            dtheta: &self.dtheta_d,
        })
    }
}

/// Feedforward plus motor PD on the trajectory errors:
/// τ = τ_d + K_P(θ_d − θ) + K_D(θ̇_d − θ̇) (001 slides, "Linear control").
#[derive(Debug, Clone)]
pub struct LinearTracking {
    ff: Feedforward,
    gains: PdGains,
    tau: DVector<f64>,
}

impl LinearTracking {
    /// Build the law.
    pub fn new(model: &Model, drives: &ElasticDrives, gains: &PdGains) -> Result<Self> {
        gains.check(model.nv())?;
        Ok(Self {
            ff: Feedforward::new(model, drives)?,
            gains: gains.clone(),
            tau: DVector::zeros(model.nv()),
        })
    }

    /// Motor torque at the measured state for the reference sample.
    pub fn compute(&mut self, s: &ElasticState<'_>, r: &Reference<'_>) -> Result<&DVector<f64>> {
        let n = self.tau.len();
        s.check(n)?;
        let out = self.ff.compute(r)?;
        for i in 0..n {
            let g = |x: &DVector<f64>| x.get(i).copied().unwrap_or(0.0);
            let th = s.theta.get(i).copied().unwrap_or(0.0);
            let w = s.dtheta.get(i).copied().unwrap_or(0.0);
            if let Some(t) = self.tau.get_mut(i) {
                *t = g(out.tau)
                    + g(self.gains.kp()) * (g(out.theta) - th)
                    + g(self.gains.kd()) * (g(out.dtheta) - w);
            }
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// The feedforward part.
    pub fn feedforward(&self) -> &Feedforward {
        &self.ff
    }
}
