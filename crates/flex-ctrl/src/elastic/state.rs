//! The measured state of an elastic-joint robot and the link-side quantities every law of
//! model (1–2) of 000_daacad520e10b47d.txt derives from it: q̈ from the link equation (1)
//! and q⁽³⁾ from its time derivative.

use flex_dyn::{Data, Model, forward_dynamics, forward_dynamics_crba, gravity_derivatives};
use nalgebra::DVector;

use crate::check::{at, check_input, check_output, izip, split_blocks};
use crate::elastic::drives::ElasticDrives;
#[cfg(doc)]
use crate::error::CtrlError;
use crate::error::Result;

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
        let [q, theta, dq, dtheta] =
            split_blocks("flat elastic state (q, theta, dq, dtheta)", x, [n; 4])?;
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

/// What [`link_acceleration`] leaves in the workspace besides q̈.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Leave {
    /// Only q̈ is needed: the O(n) articulated-body algorithm ([`forward_dynamics`]).
    Acceleration,
    /// The caller solves with M(q) again: RNEA, CRBA and Cholesky
    /// ([`forward_dynamics_crba`]), leaving c + g in `data.tau`, M in `data.m` and its
    /// Cholesky factor in `data.chol`.
    MassFactor,
}

/// The link acceleration q̈ = M(q)⁻¹(−c(q, q̇) − g(q) − D_q q̇ − τ_link) of the link equation
/// ((22), (31), (44) of 000_daacad520e10b47d.txt, n-DoF), τ_link being the total
/// flexibility torque on each joint: the forward dynamics of the rigid links (argument
/// checks once) under the joint torque −D_q q̇ − τ_link, which `qdd` holds on the way in;
/// `leave` says whether M(q) and its factor are wanted afterwards. Allocation free.
pub(crate) fn link_acceleration(
    model: &Model,
    data: &mut Data,
    (q, dq): (&[f64], &[f64]),
    d_q: &DVector<f64>,
    tau_link: &DVector<f64>,
    qdd: &mut DVector<f64>,
    leave: Leave,
) -> Result<()> {
    for (((out, d), v), t) in qdd
        .as_mut_slice()
        .iter_mut()
        .zip(d_q.as_slice().iter())
        .zip(dq)
        .zip(tau_link.as_slice().iter())
    {
        *out = -d * v - t;
    }
    let ddq = match leave {
        Leave::Acceleration => forward_dynamics(model, data, q, dq, qdd.as_slice())?,
        Leave::MassFactor => forward_dynamics_crba(model, data, q, dq, qdd.as_slice())?,
    };
    qdd.copy_from(ddq);
    check_output("link acceleration", qdd)
}

/// Workspace of the gravity-cancellation laws whose flexibility torque on the links is
/// computed by the law ((26), (39), (54) of 000_daacad520e10b47d.txt): the model, q̈ from
/// the link equation and g, ġ, g̈ along (q, q̇, q̈).
#[derive(Debug, Clone)]
pub(crate) struct GravityWork {
    pub model: Model,
    /// g, ġ, g̈ (`data.g`, `data.dg`, `data.ddg`) after [`Self::update`].
    pub data: Data,
    /// Total flexibility torque on each link; set by the law before [`Self::update`].
    pub tau_link: DVector<f64>,
    /// q̈ from the link equation.
    pub qdd: DVector<f64>,
}

/// g, ġ, g̈ and q̈ of one joint, from [`GravityWork::joint`].
#[derive(Debug, Clone, Copy)]
pub(crate) struct LinkSample {
    pub g: f64,
    pub dg: f64,
    pub ddg: f64,
    pub qdd: f64,
}

impl GravityWork {
    /// Buffers for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.nv();
        Self {
            model: model.clone(),
            data: Data::new(model),
            tau_link: DVector::zeros(n),
            qdd: DVector::zeros(n),
        }
    }

    /// q̈ from the link equation with `tau_link` ([`link_acceleration`]), then g, ġ, g̈ along
    /// (q, q̇, q̈).
    pub fn update(&mut self, q: &[f64], dq: &[f64], d_q: &DVector<f64>) -> Result<()> {
        link_acceleration(
            &self.model,
            &mut self.data,
            (q, dq),
            d_q,
            &self.tau_link,
            &mut self.qdd,
            Leave::Acceleration,
        )?;
        gravity_derivatives(&self.model, &mut self.data, q, dq, self.qdd.as_slice())?;
        Ok(())
    }

    /// g, ġ, g̈ and q̈ of joint `j` after [`Self::update`].
    pub fn joint(&self, j: usize) -> Result<LinkSample> {
        Ok(LinkSample {
            g: at(self.data.g.as_slice(), j, "g")?,
            dg: at(self.data.dg.as_slice(), j, "dg")?,
            ddg: at(self.data.ddg.as_slice(), j, "ddg")?,
            qdd: at(self.qdd.as_slice(), j, "qdd")?,
        })
    }
}

/// The model of an elastic-joint law and its drives (model (1–2)), checked to fit (one drive
/// per joint).
#[derive(Debug, Clone)]
pub(crate) struct ElasticRobot {
    pub model: Model,
    pub drives: ElasticDrives,
}

impl ElasticRobot {
    /// `model` and `drives`, or the error of [`ElasticDrives::check_model`].
    pub fn new(model: &Model, drives: &ElasticDrives) -> Result<Self> {
        drives.check_model(model)?;
        Ok(Self {
            model: model.clone(),
            drives: drives.clone(),
        })
    }
}

/// Workspace shared by the elastic-joint laws: q̈ and q⁽³⁾ of the link from the state.
#[derive(Debug, Clone)]
pub(crate) struct LinkWork {
    pub data: Data,
    /// q̈ from (1).
    pub qdd: DVector<f64>,
    /// q⁽³⁾ from the time derivative of (1) (set by the laws' high-order pass).
    pub q3: DVector<f64>,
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
            tau_link: DVector::zeros(n),
        }
    }

    /// q̈ = M⁻¹(K(θ − q) + D(θ̇ − q̇) − c − g − D_q q̇), the link equation (1) (with the
    /// spring damping D of the 001 slides) solved for q̈ (through [`link_acceleration`] with
    /// τ_link = K(q − θ) + D(q̇ − θ̇)); with [`Leave::MassFactor`] it leaves the Cholesky
    /// factor of M(q) in `data.chol`.
    pub fn link_acceleration(
        &mut self,
        robot: &ElasticRobot,
        s: &ElasticState<'_>,
        leave: Leave,
    ) -> Result<()> {
        let (model, drives) = (&robot.model, &robot.drives);
        for (t, (k, ds), (q, th), (v, w)) in izip!(
            self.tau_link.as_mut_slice().iter_mut(),
            izip!(
                drives.stiffness().as_slice().iter(),
                drives.spring_damping().as_slice().iter()
            ),
            izip!(s.q, s.theta),
            izip!(s.dq, s.dtheta)
        ) {
            *t = k * (q - th);
            if *ds != 0.0 {
                *t += ds * (v - w);
            }
        }
        link_acceleration(
            model,
            &mut self.data,
            (s.q, s.dq),
            drives.link_damping(),
            &self.tau_link,
            &mut self.qdd,
            leave,
        )
    }
}
