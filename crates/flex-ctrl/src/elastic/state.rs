//! The measured state of an elastic-joint robot and the link-side quantities every law of
//! model (1–2) of 000_daacad520e10b47d.txt derives from it: q̈ from the link equation (1)
//! and q⁽³⁾ from its time derivative.

use flex_dyn::{
    Data, Model, cholesky, crba, mass_solve_in_place, nonlinear_effects, rnea_first_derivative,
};
use nalgebra::DVector;

use crate::check::{check_input, check_output};
use crate::elastic::drives::ElasticDrives;
use crate::error::{CtrlError, Result};

/// The measured full state (q, θ, q̇, θ̇) of an elastic-joint robot (each of size nv).
///
/// The flat layout used by the simulator's plants and by [`ElasticState::from_flat`] is
/// x = (q, θ, q̇, θ̇), 4n entries: `x[0..n]` = q, `x[n..2n]` = θ, `x[2n..3n]` = q̇,
/// `x[3n..4n]` = θ̇.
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

impl<'a> ElasticState<'a> {
    /// Views a flat state x = (q, θ, q̇, θ̇) of `n` joints (4n entries, layout in the type
    /// docs) without copying.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] unless `x.len() == 4n`.
    pub fn from_flat(x: &'a [f64], n: usize) -> Result<Self> {
        if x.len() != 4 * n {
            return Err(CtrlError::DimensionMismatch {
                what: "flat elastic state (q, theta, dq, dtheta)",
                expected: 4 * n,
                got: x.len(),
            });
        }
        let (q, rest) = x.split_at(n);
        let (theta, rest) = rest.split_at(n);
        let (dq, dtheta) = rest.split_at(n);
        Ok(Self {
            q,
            theta,
            dq,
            dtheta,
        })
    }
}

impl ElasticState<'_> {
    /// Check sizes and finiteness of all four vectors.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] or [`CtrlError::NonFinite`], naming the vector.
    pub fn check(&self, n: usize) -> Result<()> {
        check_input("q", self.q, n)?;
        check_input("theta", self.theta, n)?;
        check_input("dq", self.dq, n)?;
        check_input("dtheta", self.dtheta, n)
    }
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
        .as_mut_slice()
        .iter_mut()
        .zip(data.nle.as_slice().iter())
        .zip(d_q.as_slice().iter())
        .zip(dq)
        .zip(tau_link.as_slice().iter())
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
    /// Buffers for `model`.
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
            .as_mut_slice()
            .iter_mut()
            .zip(drives.stiffness().as_slice().iter())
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
        for (((((out, k), d_q), (v, w)), a), d) in self
            .q3
            .as_mut_slice()
            .iter_mut()
            .zip(drives.stiffness().as_slice().iter())
            .zip(drives.link_damping().as_slice().iter())
            .zip(s.dq.iter().zip(s.dtheta))
            .zip(self.qdd.as_slice().iter())
            .zip(self.data.dtau.as_slice().iter())
        {
            *out = k * (w - v) - d_q * a - d;
        }
        mass_solve_in_place(model, &self.data, self.q3.as_mut_slice())?;
        Ok(())
    }
}
