//! Motor-inertia shaping with a joint-torque sensor (001 slides, "Full-state feedback"):
//! [`InertiaShaping`] wraps any [`ElasticLaw`] (the *outer* law) so that the robot with motor
//! inertia B behaves exactly like the same robot with a chosen motor inertia B_θ driven by
//! the outer law.
//!
//! # Derivation
//!
//! With the spring damping D of the 001 slides the motor equation of model (1–2) is
//!
//! ```text
//! B θ̈ + D_θ θ̇ + D(θ̇ − q̇) + K(θ − q) = τ
//! ```
//!
//! and with the joint torque τ_J = K(θ − q) a torque sensor measures (so that
//! D(θ̇ − q̇) = D K⁻¹ τ̇_J):
//!
//! ```text
//! B θ̈ + D_θ θ̇ + τ_J + D K⁻¹ τ̇_J = τ                                   (M)
//! ```
//!
//! The slides (001, "Full-state feedback", which take D_θ = 0) feed back
//!
//! ```text
//! τ = B B_θ⁻¹ u + (I − B B_θ⁻¹)(τ_J + D K⁻¹ τ̇_J)
//! ```
//!
//! and obtain B_θ θ̈ + τ_J + D K⁻¹ τ̇_J = u: the motors answer the auxiliary input u as if
//! their inertia were B_θ. **Generalization to D_θ ≠ 0** (this module): with
//! w = τ_J + D K⁻¹ τ̇_J + D_θ θ̇, the law
//!
//! ```text
//! τ = B B_θ⁻¹ u + (I − B B_θ⁻¹) w                                       (S)
//! ```
//!
//! turns (M), B θ̈ = τ − w, into B θ̈ = B B_θ⁻¹ (u − w), i.e.
//!
//! ```text
//! B_θ θ̈ + D_θ θ̇ + τ_J + D K⁻¹ τ̇_J = u
//! ```
//!
//! — the motor equation of the *same* robot (same M(q), K, D, D_q, D_θ) with motor inertia
//! B_θ. The link equation (1) does not contain B or τ, so it is unchanged: the closed loop is
//! exactly the robot with drives [`InertiaShaping::shaped_drives`] (B replaced by B_θ) under
//! u. All matrices are diagonal, so (S) is a per-joint formula; for B_θ = B it is τ = u.
//!
//! Taking u from an outer law designed for the B_θ robot (any [`ElasticLaw`]) gives that
//! robot's closed loop on the real one: e.g. the slides' auxiliary input
//! u = K_P,θ(θ_d − θ) − K_D,θ θ̇ + g(q_d) ([`crate::PdConstantGravity`]) gives the full-state
//! feedback τ = K_P(θ_d − θ) − K_D θ̇ + K_T[g(q_d) − τ_J] − K_S τ̇_J + g(q_d) with
//! K_P = B B_θ⁻¹ K_P,θ, K_D = B B_θ⁻¹ K_D,θ, K_T = B B_θ⁻¹ − I, K_S = (B B_θ⁻¹ − I) D K⁻¹
//! (for D_θ = 0). A small B_θ makes the motors light and the joints better damped
//! ("arbitrarily small apparent motor inertia").
//!
//! **Model-based outer laws must be built for the shaped robot**: a law whose formula
//! contains B (e.g. the gravity cancellation (13), τ_g = g + K⁻¹D_θ ġ + K⁻¹B g̈, feedback
//! linearization, the feedforward) has to be constructed with the drives of the shaped
//! robot, `drives.clone().with_motor_inertia(b_theta)` ([`ElasticDrives::with_motor_inertia`]
//! — what [`InertiaShaping::shaped_drives`] returns), since it is the B_θ robot it controls.
//! The motor-PD baselines do not depend on B (their θ_d = q_d + K⁻¹g(q_d) does not).
//!
//! ```
//! use flex_ctrl::{Command, ElasticDrives, ElasticState, InertiaShaping, PdConstantGravity};
//! use flex_ctrl::PdGains;
//! use flex_dyn::samples;
//!
//! let model = samples::panda_arm()?;
//! let drives = ElasticDrives::builder(7).motor_inertia(0.5).stiffness(5000.0).build()?;
//! let b_theta = [0.05; 7];
//! // The outer law is designed for the robot with motor inertia B_θ.
//! let light = drives.clone().with_motor_inertia(&b_theta)?;
//! let gains = PdGains::uniform(7, 200.0, 10.0)?;
//! let outer = PdConstantGravity::new(&model, &light, &gains, &[0.2; 7])?;
//! let mut law = InertiaShaping::new(&drives, &b_theta, outer)?;
//! assert_eq!(law.shaped_drives(), &light);
//! let (q, theta, v) = ([0.1; 7], [0.11; 7], [0.0; 7]);
//! let s = ElasticState { q: &q, theta: &theta, dq: &v, dtheta: &v };
//! let tau = law.compute(&s, &Command::at(0.0))?;
//! assert!(tau.iter().all(|t| t.is_finite()));
//! # Ok::<(), flex_ctrl::CtrlError>(())
//! ```
//!
//! # Sensors
//!
//! [`InertiaShaping::compute`] takes the full state (q, θ, q̇, θ̇) and forms τ_J = K(θ − q),
//! τ̇_J = K(θ̇ − q̇). [`InertiaShaping::compute_with_torque`] takes what a joint-torque
//! sensor gives instead of a link encoder, [`TorqueSensorState`] (θ, θ̇, τ_J, τ̇_J), and
//! reconstructs q = θ − K⁻¹τ_J, q̇ = θ̇ − K⁻¹τ̇_J for the outer law — (q, τ_J, q̇, τ̇_J) and
//! (q, θ, q̇, θ̇) are equivalent state variables (001 slides, "Feedback linearization",
//! measures needed).

use alloc::vec::Vec;

use nalgebra::DVector;

use crate::check::{check_input, check_output, check_params, check_size, getters, izip};
use crate::elastic::drives::ElasticDrives;
use crate::elastic::state::ElasticState;
use crate::error::{CtrlError, Result};
use crate::law::{Command, ElasticLaw};

/// What a joint-torque sensor and a motor encoder measure (001 slides, "Full-state
/// feedback"): motor positions θ and velocities θ̇, joint torques τ_J = K(θ − q) and their
/// rates τ̇_J = K(θ̇ − q̇), each of size n. Equivalent to the state (q, θ, q̇, θ̇) of
/// [`ElasticState`] (q = θ − K⁻¹τ_J, q̇ = θ̇ − K⁻¹τ̇_J).
#[derive(Debug, Clone, Copy)]
pub struct TorqueSensorState<'a> {
    /// Motor positions θ.
    pub theta: &'a [f64],
    /// Motor velocities θ̇.
    pub dtheta: &'a [f64],
    /// Joint torques τ_J = K(θ − q).
    pub tau_j: &'a [f64],
    /// Joint-torque rates τ̇_J = K(θ̇ − q̇).
    pub dtau_j: &'a [f64],
}

impl TorqueSensorState<'_> {
    /// Check sizes and finiteness of all four vectors.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] or [`CtrlError::NonFinite`], naming the vector.
    pub fn check(&self, n: usize) -> Result<()> {
        check_input("theta", self.theta, n)?;
        check_input("dtheta", self.dtheta, n)?;
        check_input("tau_j", self.tau_j, n)?;
        check_input("dtau_j", self.dtau_j, n)
    }
}

/// Motor-inertia shaping (001 slides, "Full-state feedback", generalized to D_θ ≠ 0; module
/// docs): τ = B B_θ⁻¹ u + (I − B B_θ⁻¹)(τ_J + D K⁻¹ τ̇_J + D_θ θ̇), with u the output of the
/// outer law `L` at the same state and command. The robot with drives `drives` then moves
/// exactly like the robot with drives [`Self::shaped_drives`] (motor inertia B_θ) under the
/// outer law alone.
///
/// `L` is any [`ElasticLaw`], also `Box<dyn ElasticLaw + Send>`; build model-based outer laws
/// with [`Self::shaped_drives`] (module docs). Allocation free after construction; never
/// returns a non-finite torque.
#[derive(Debug, Clone)]
pub struct InertiaShaping<L> {
    outer: L,
    drives: ElasticDrives,
    shaped: ElasticDrives,
    /// The constants of (S), one per joint.
    joints: Vec<JointConstants>,
    /// q reconstructed by [`Self::compute_with_torque`].
    q: DVector<f64>,
    /// q̇ reconstructed by [`Self::compute_with_torque`].
    dq: DVector<f64>,
    tau_j: DVector<f64>,
    dtau_j: DVector<f64>,
    u: DVector<f64>,
    tau: DVector<f64>,
}

/// The constants of the shaping law (S) of one joint.
#[derive(Debug, Clone, Copy)]
struct JointConstants {
    /// Stiffness K.
    k: f64,
    /// B B_θ⁻¹.
    ratio: f64,
    /// 1 − B B_θ⁻¹.
    complement: f64,
    /// D K⁻¹.
    d_over_k: f64,
    /// D_θ.
    d_theta: f64,
}

impl JointConstants {
    /// τ = B B_θ⁻¹ u + (1 − B B_θ⁻¹)(τ_J + D K⁻¹ τ̇_J + D_θ θ̇), (S) of one joint.
    #[inline]
    fn torque(&self, u: f64, tau_j: f64, dtau_j: f64, dtheta: f64) -> f64 {
        self.ratio * u + self.complement * (tau_j + self.d_over_k * dtau_j + self.d_theta * dtheta)
    }
}

impl<L: ElasticLaw> InertiaShaping<L> {
    /// Shape the motor inertia of the robot with `drives` (B, K, D, D_q, D_θ) to `b_theta`
    /// (B_θ, one per joint), the auxiliary input u coming from `outer`.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] unless `b_theta` has one entry per drive and `outer`
    /// is a law for as many joints; [`CtrlError::InvalidParameter`] unless every B_θ is
    /// finite and > 0.
    pub fn new(drives: &ElasticDrives, b_theta: &[f64], outer: L) -> Result<Self> {
        let n = drives.len();
        check_params("B_theta", b_theta, n, true)?;
        check_size("outer law (joints)", n, outer.nv())?;
        let shaped = drives.clone().with_motor_inertia(b_theta)?;
        let joints = izip!(
            drives.motor_inertia().as_slice(),
            b_theta,
            drives.stiffness().as_slice(),
            drives.spring_damping().as_slice(),
            drives.motor_damping().as_slice()
        )
        .map(|(b, bt, k, d, d_theta)| {
            let ratio = b / bt;
            JointConstants {
                k: *k,
                ratio,
                complement: 1.0 - ratio,
                d_over_k: d / k,
                d_theta: *d_theta,
            }
        })
        .collect();
        Ok(Self {
            outer,
            drives: drives.clone(),
            shaped,
            joints,
            q: DVector::zeros(n),
            dq: DVector::zeros(n),
            tau_j: DVector::zeros(n),
            dtau_j: DVector::zeros(n),
            u: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// Number of joints n.
    pub fn nv(&self) -> usize {
        self.tau.len()
    }

    /// The motor torque (S) at the measured state: τ_J = K(θ − q), τ̇_J = K(θ̇ − q̇), u = the
    /// outer law's output at `s` and `cmd`, then
    /// τ = B B_θ⁻¹ u + (I − B B_θ⁻¹)(τ_J + D K⁻¹ τ̇_J + D_θ θ̇) (001 slides, "Full-state
    /// feedback"). Allocation free.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] or [`CtrlError::NonFinite`] for a mis-sized or
    /// non-finite state (naming the vector); whatever the outer law returns;
    /// [`CtrlError::NonFinite`] if u or τ would not be finite.
    pub fn compute(&mut self, s: &ElasticState<'_>, cmd: &Command<'_>) -> Result<&DVector<f64>> {
        let n = self.nv();
        check_size("q", n, s.q.len())?;
        check_size("theta", n, s.theta.len())?;
        check_size("dq", n, s.dq.len())?;
        check_size("dtheta", n, s.dtheta.len())?;
        self.outer.compute_into(s, cmd, self.u.as_mut_slice())?;
        // One flat zip of slices (no nested adapters), so that the loop stays a plain
        // counted loop; it also checks τ.
        let mut finite = true;
        for (t, tj, dtj, c, u, q, th, v, w) in izip!(
            self.tau.as_mut_slice(),
            self.tau_j.as_mut_slice(),
            self.dtau_j.as_mut_slice(),
            &self.joints,
            self.u.as_slice(),
            s.q,
            s.theta,
            s.dq,
            s.dtheta
        ) {
            let (tau_j, dtau_j) = (c.k * (th - q), c.k * (w - v));
            *tj = tau_j;
            *dtj = dtau_j;
            *t = c.torque(*u, tau_j, dtau_j, *w);
            finite &= t.is_finite();
        }
        // A non-finite state or u gives a non-finite τ (0·NaN = 0·∞ = NaN), so one check of τ
        // covers them all; the slow path then names the culprit.
        if !finite {
            s.check(n)?;
            check_output("auxiliary input u (outer law output)", &self.u)?;
            return Err(CtrlError::NonFinite { what: "torque" });
        }
        Ok(&self.tau)
    }

    /// The motor torque (S) from a joint-torque sensor instead of a link encoder: q = θ −
    /// K⁻¹τ_J and q̇ = θ̇ − K⁻¹τ̇_J are reconstructed (the equivalent state variables of the
    /// 001 slides), u is the outer law's output at (q, θ, q̇, θ̇) and `cmd`, and τ is (S)
    /// with the measured τ_J, τ̇_J. Allocation free.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] or [`CtrlError::NonFinite`] for mis-sized or
    /// non-finite measurements (naming the vector); whatever the outer law returns;
    /// [`CtrlError::NonFinite`] if u or τ would not be finite.
    pub fn compute_with_torque(
        &mut self,
        m: &TorqueSensorState<'_>,
        cmd: &Command<'_>,
    ) -> Result<&DVector<f64>> {
        let n = self.nv();
        m.check(n)?;
        for (q, v, c, th, w, mt, md) in izip!(
            self.q.as_mut_slice(),
            self.dq.as_mut_slice(),
            &self.joints,
            m.theta,
            m.dtheta,
            m.tau_j,
            m.dtau_j
        ) {
            *q = th - mt / c.k;
            *v = w - md / c.k;
        }
        self.tau_j.copy_from_slice(m.tau_j);
        self.dtau_j.copy_from_slice(m.dtau_j);
        let s = ElasticState {
            q: self.q.as_slice(),
            theta: m.theta,
            dq: self.dq.as_slice(),
            dtheta: m.dtheta,
        };
        self.outer.compute_into(&s, cmd, self.u.as_mut_slice())?;
        check_output("auxiliary input u (outer law output)", &self.u)?;
        for (t, c, u, tj, dtj, w) in izip!(
            self.tau.as_mut_slice(),
            &self.joints,
            self.u.as_slice(),
            m.tau_j,
            m.dtau_j,
            m.dtheta
        ) {
            *t = c.torque(*u, *tj, *dtj, *w);
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// The outer law.
    pub fn outer(&self) -> &L {
        &self.outer
    }

    /// The outer law, mutably (e.g. to change its set-point).
    pub fn outer_mut(&mut self) -> &mut L {
        &mut self.outer
    }

    /// The outer law, giving up the shaping.
    pub fn into_outer(self) -> L {
        self.outer
    }

    /// The desired motor inertias B_θ.
    pub fn b_theta(&self) -> &DVector<f64> {
        self.shaped.motor_inertia()
    }

    getters! {
        /// The drives of the real robot (motor inertia B).
        pub fn drives -> ElasticDrives = drives;
        /// The drives with B replaced by B_θ (same K, D, D_q, D_θ): the robot the closed loop
        /// behaves like, and the one the outer law must be designed and built for
        /// (model-based outer laws need these drives; module docs).
        pub fn shaped_drives -> ElasticDrives = shaped;
        /// The auxiliary input u (the outer law's output) of the last call.
        pub fn auxiliary_input -> DVector<f64> = u;
        /// The joint torque τ_J of the last call (computed from the state, or measured).
        pub fn joint_torque -> DVector<f64> = tau_j;
        /// The joint-torque rate τ̇_J of the last call (computed from the state, or measured).
        pub fn joint_torque_rate -> DVector<f64> = dtau_j;
        /// The motor torque τ of the last call.
        pub fn torque -> DVector<f64> = tau;
    }
}

impl<L: ElasticLaw> ElasticLaw for InertiaShaping<L> {
    fn kind(&self) -> &'static str {
        "inertia_shaping"
    }

    fn nv(&self) -> usize {
        InertiaShaping::nv(self)
    }

    fn compute_into(
        &mut self,
        s: &ElasticState<'_>,
        cmd: &Command<'_>,
        tau: &mut [f64],
    ) -> Result<()> {
        check_size("output torque buffer", self.nv(), tau.len())?;
        let out = self.compute(s, cmd)?;
        tau.copy_from_slice(out.as_slice());
        Ok(())
    }

    fn reset(&mut self) {
        self.outer.reset();
    }
}
