//! Trajectory tracking for elastic joints (001 slides, "Trajectory Tracking",
//! 001_531fe8eb57572bd9.txt; DESIGN §4):
//!
//! - [`FeedbackLinearization`] — exact linearization (relative degree 4 per joint; 3 with
//!   spring damping, see [`FeedbackLinearization::new`]) by static state feedback, q̈ and q⁽³⁾
//!   from the state, torque from one high-order RNEA:
//!   `u = τ_rnea(q, q̇, q̈) + D_q q̇ + D_θ θ̇ + B q̈ + B K⁻¹[τ̈_rnea(q, q̇, q̈, q⁽³⁾, v) + D_q q⁽³⁾]`,
//!   `v = q_d⁽⁴⁾ + K₃e⁽³⁾ + K₂ë + K₁ė + K₀e`, e = q_d − q;
//! - [`Feedforward`] — the nominal τ_d, θ_d, θ̇_d along q_d(t) ("computed torque" of the
//!   reduced model, with the viscous terms);
//! - [`LinearTracking`] — τ = τ_d + K_P(θ_d − θ) + K_D(θ̇_d − θ̇) ("even simpler realization
//!   using only motor measures"), on the [`DampedFeedforward`] of [`crate::elastic::damped`]
//!   (any spring damping D ≥ 0).
//!
//! The formulas: from (1), τ_rnea(q, q̇, q̈) + D_q q̇ = K(θ − q); differentiating twice,
//! θ̈ = q̈ + K⁻¹(τ̈_rnea + D_q q⁽³⁾); substituting in (2) gives the torque above.

use flex_dyn::{
    Data, Model, mass_solve_in_place, rnea_derivatives, rnea_derivatives_staged,
    rnea_first_derivative,
};
use nalgebra::DVector;

use crate::check::{check_input, check_output, check_size, getters, izip};
use crate::elastic::damped::DampedFeedforward;
use crate::elastic::drives::ElasticDrives;
use crate::elastic::gains::{FlGains, PdGains};
use crate::elastic::state::{ElasticRobot, ElasticState, Leave, LinkWork};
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

/// Feedback linearization of the elastic-joint robot (1–2) (001 slides, "Feedback
/// linearization", relative degree 4 per joint; with spring damping 3, q⁽³⁾ = v, as
/// described at [`FeedbackLinearization::new`]): makes q⁽⁴⁾ = v with
/// v = q_d⁽⁴⁾ + K₃(q_d⁽³⁾ − q⁽³⁾) + K₂(q̈_d − q̈) + K₁(q̇_d − q̇) + K₀(q_d − q), so the tracking
/// error decays exponentially. q̈ and q⁽³⁾ are computed from the state (q, θ, q̇, θ̇) through
/// (1) and its derivative; the torque needs one high-order RNEA (DESIGN §4 formula, with the
/// viscous terms D_q, D_θ).
#[derive(Debug, Clone)]
pub struct FeedbackLinearization {
    robot: ElasticRobot,
    gains: FlGains,
    work: LinkWork,
    v: DVector<f64>,
    tau: DVector<f64>,
}

impl FeedbackLinearization {
    /// Build the law.
    ///
    /// Without spring damping the relative degree is 4 and `gains` must be of order 4
    /// ([`FlGains::new`], [`FlGains::from_pole`]). With spring damping D > 0 on every joint
    /// the torque enters q⁽³⁾ through D(θ̈ − q̈): the relative degree is 3 (001 slides,
    /// "Feedback linearization": "third-order decoupled differential relation between new
    /// input v and q ..., leaving N-dimensional unobservable (asymptotically stable) dynamics"),
    /// the law makes q⁽³⁾ = v exactly and `gains` must be of order 3
    /// ([`FlGains::third_order_from_pole`]). From the link equation differentiated once,
    /// τ̇_rnea(q, q̇, q̈, v) + D_q q̈ = K(θ̇ − q̇) + D(θ̈ − q̈), so
    ///
    /// ```text
    /// θ̈ = q̈ + D⁻¹[τ̇_rnea(q, q̇, q̈, v) + D_q q̈ − K(θ̇ − q̇)]
    /// τ  = B θ̈ + D_θ θ̇ + D(θ̇ − q̇) + K(θ − q)
    /// v  = q_d⁽³⁾ + K₂(q̈_d − q̈) + K₁(q̇_d − q̇) + K₀(q_d − q)
    /// ```
    ///
    /// (one first-order high-order RNEA pass); θ is then the state of the stable internal
    /// dynamics, and only the link motion is linearized.
    ///
    /// # Errors
    /// Sizes that do not fit; [`crate::CtrlError::InvalidParameter`] when the order of `gains`
    /// does not match the drives, or when only some joints have spring damping (the decoupling
    /// matrix M⁻¹DB⁻¹ is then singular and no static feedback linearizes the robot).
    pub fn new(model: &Model, drives: &ElasticDrives, gains: &FlGains) -> Result<Self> {
        let n = model.nv();
        let damped = drives.spring_damping().iter().filter(|d| **d > 0.0).count();
        match (damped, gains.order()) {
            (0, 4) => {}
            (d, 3) if d == n && n > 0 => {}
            (0, _) => {
                return Err(CtrlError::InvalidParameter {
                    what: "feedback-linearization gains".into(),
                    value: gains.order() as f64,
                    reason: "third-order gains are for drives with spring damping on every \
                             joint; without it the relative degree is 4 (FlGains::from_pole)",
                });
            }
            (d, _) if d == n => {
                return Err(CtrlError::InvalidParameter {
                    what: "feedback-linearization gains".into(),
                    value: gains.order() as f64,
                    reason: "with spring damping the relative degree is 3 (001 slides): give \
                             third-order gains (FlGains::third_order_from_pole)",
                });
            }
            _ => drives.require_no_spring_damping(
                "spring damping on some joints only: the decoupling matrix M⁻¹DB⁻¹ is \
                 singular, no static feedback linearizes the robot (give D > 0 on every \
                 joint or on none)",
            )?,
        }
        let robot = ElasticRobot::new(model, drives)?;
        check_size("gains", n, gains.gains()[0].len())?;
        Ok(Self {
            robot,
            gains: gains.clone(),
            work: LinkWork::new(model),
            v: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.robot.model.nv()
    }

    /// The torque making q⁽⁴⁾ = `v` exactly (no outer loop): the inner linearizing law.
    pub fn compute_with_input(&mut self, s: &ElasticState<'_>, v: &[f64]) -> Result<&DVector<f64>> {
        let n = self.nv();
        s.check(n)?;
        check_input("v", v, n)?;
        self.work
            .link_acceleration(&self.robot, s, Leave::MassFactor)?;
        self.v.copy_from_slice(v);
        if self.gains.order() == 3 {
            return self.torque_third_order(s, None);
        }
        self.torque(s, None)
    }

    /// The tracking law: outer loop v from the reference and the state, then the linearizing
    /// torque.
    pub fn compute(&mut self, s: &ElasticState<'_>, r: &Reference<'_>) -> Result<&DVector<f64>> {
        let n = self.nv();
        s.check(n)?;
        r.check(n)?;
        self.work
            .link_acceleration(&self.robot, s, Leave::MassFactor)?;
        if self.gains.order() == 3 {
            return self.torque_third_order(s, Some(r));
        }
        self.torque(s, Some(r))
    }

    /// The relative-degree-3 law (drives with spring damping, [`Self::new`]): v from the
    /// reference (or the given v when `r` is `None`), then the torque. Needs q̈ in `work`.
    fn torque_third_order(
        &mut self,
        s: &ElasticState<'_>,
        r: Option<&Reference<'_>>,
    ) -> Result<&DVector<f64>> {
        if let Some(r) = r {
            let [k0, k1, k2, _] = self.gains.gains();
            for (v, (qd, dqd, ddqd, d3qd), (q, dq, ddq), (k0, k1, k2)) in izip!(
                self.v.as_mut_slice().iter_mut(),
                izip!(r.q, r.dq, r.ddq, r.d3q),
                izip!(s.q, s.dq, self.work.qdd.as_slice().iter()),
                izip!(
                    k0.as_slice().iter(),
                    k1.as_slice().iter(),
                    k2.as_slice().iter()
                ),
            ) {
                *v = d3qd + k2 * (ddqd - ddq) + k1 * (dqd - dq) + k0 * (qd - q);
            }
        }
        // q⁽³⁾ = v: what the law imposes (the jerk depends on τ, not on the state alone).
        self.work.q3.copy_from(&self.v);
        rnea_first_derivative(
            &self.robot.model,
            &mut self.work.data,
            s.q,
            s.dq,
            self.work.qdd.as_slice(),
            self.v.as_slice(),
        )?;
        let dr = &self.robot.drives;
        for (t, (b, k, d_q, d_th, ds), (q, th, v, w), (qdd, dtau)) in izip!(
            self.tau.as_mut_slice().iter_mut(),
            izip!(
                dr.motor_inertia().as_slice().iter(),
                dr.stiffness().as_slice().iter(),
                dr.link_damping().as_slice().iter(),
                dr.motor_damping().as_slice().iter(),
                dr.spring_damping().as_slice().iter()
            ),
            izip!(s.q, s.theta, s.dq, s.dtheta),
            izip!(
                self.work.qdd.as_slice().iter(),
                self.work.data.dtau.as_slice().iter()
            ),
        ) {
            let thdd = qdd + (dtau + d_q * qdd - k * (w - v)) / ds;
            *t = b * thdd + d_th * w + ds * (w - v) + k * (th - q);
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// The relative-degree-4 law: q⁽³⁾ from the differentiated link equation (1),
    /// q⁽³⁾ = M⁻¹(K(θ̇ − q̇) − D_q q̈ − τ̇_rnea(q, q̇, q̈, 0)) (the time derivative of (1)), v from
    /// the reference (or the v already in `self.v` when `r` is `None`), then the torque — all
    /// in one staged high-order RNEA ([`rnea_derivatives_staged`]: the second-order pass
    /// continues the first-order one). Needs q̈ and the Cholesky factor of M in `work`.
    fn torque(&mut self, s: &ElasticState<'_>, r: Option<&Reference<'_>>) -> Result<&DVector<f64>> {
        let model = &self.robot.model;
        let dr = &self.robot.drives;
        let gains = &self.gains;
        let qdd = &self.work.qdd;
        let d = rnea_derivatives_staged(
            model,
            &mut self.work.data,
            s.q,
            s.dq,
            qdd.as_slice(),
            self.work.q3.as_mut_slice(),
            self.v.as_mut_slice(),
            |data: &Data, q3: &mut [f64], vin: &mut [f64]| -> Result<()> {
                for (out, (k, d_q), (v, w), (a, d)) in izip!(
                    q3.iter_mut(),
                    izip!(
                        dr.stiffness().as_slice().iter(),
                        dr.link_damping().as_slice().iter()
                    ),
                    izip!(s.dq, s.dtheta),
                    izip!(qdd.as_slice().iter(), data.dtau.as_slice().iter())
                ) {
                    *out = k * (w - v) - d_q * a - d;
                }
                mass_solve_in_place(model, data, q3)?;
                if let Some(r) = r {
                    let [k0, k1, k2, k3] = gains.gains();
                    for (v, (qd, dqd, ddqd, d3qd, d4qd), (q, dq, ddq, d3q), (k0, k1, k2, k3)) in izip!(
                        vin.iter_mut(),
                        izip!(r.q, r.dq, r.ddq, r.d3q, r.d4q),
                        izip!(s.q, s.dq, qdd.as_slice().iter(), q3.iter()),
                        izip!(
                            k0.as_slice().iter(),
                            k1.as_slice().iter(),
                            k2.as_slice().iter(),
                            k3.as_slice().iter()
                        ),
                    ) {
                        *v = d4qd
                            + k3 * (d3qd - d3q)
                            + k2 * (ddqd - ddq)
                            + k1 * (dqd - dq)
                            + k0 * (qd - q);
                    }
                }
                Ok(())
            },
        )?;
        let dr = &self.robot.drives;
        for (t, (b, k, d_q, d_th), (v, w, qdd, q3), (tau, ddtau)) in izip!(
            self.tau.as_mut_slice().iter_mut(),
            izip!(
                dr.motor_inertia().as_slice().iter(),
                dr.stiffness().as_slice().iter(),
                dr.link_damping().as_slice().iter(),
                dr.motor_damping().as_slice().iter()
            ),
            izip!(
                s.dq,
                s.dtheta,
                self.work.qdd.as_slice().iter(),
                self.work.q3.as_slice().iter()
            ),
            izip!(d.tau.as_slice().iter(), d.ddtau.as_slice().iter()),
        ) {
            *t = tau + d_q * v + d_th * w + b * qdd + b / k * (ddtau + d_q * q3);
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    getters! {
        /// q̈ computed from the state by the last call.
        pub fn link_acceleration -> DVector<f64> = work.qdd;
        /// q⁽³⁾ computed from the state by the last call (with spring damping: the q⁽³⁾ = v
        /// the law imposes).
        pub fn link_jerk -> DVector<f64> = work.q3;
        /// The new input v of the last call.
        pub fn new_input -> DVector<f64> = v;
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
    robot: ElasticRobot,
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
    ///
    /// # Errors
    /// Sizes that do not fit, and [`crate::CtrlError::InvalidParameter`] for drives with spring
    /// damping D ≠ 0: then θ_d is no longer an algebraic function of q_d … q_d⁽⁴⁾ but the
    /// state of the internal dynamics D θ̇_d + K θ_d = y_d(t) (001 slides, "Presence of
    /// dissipative terms"); use `DampedFeedforward`.
    pub fn new(model: &Model, drives: &ElasticDrives) -> Result<Self> {
        drives.require_no_spring_damping(
            "this feedforward is algebraic and derived for D = 0; with spring damping use \
             DampedFeedforward (it integrates the internal dynamics D dtheta_d + K theta_d = y_d)",
        )?;
        let n = model.nv();
        Ok(Self {
            robot: ElasticRobot::new(model, drives)?,
            data: Data::new(model),
            tau_d: DVector::zeros(n),
            theta_d: DVector::zeros(n),
            dtheta_d: DVector::zeros(n),
        })
    }

    /// τ_d, θ_d, θ̇_d at one reference sample.
    pub fn compute(&mut self, r: &Reference<'_>) -> Result<FeedforwardOutput<'_>> {
        let model = &self.robot.model;
        r.check(model.nv())?;
        let d = rnea_derivatives(model, &mut self.data, r.q, r.dq, r.ddq, r.d3q, r.d4q)?;
        let dr = &self.robot.drives;
        for ((t, th, w), (b, k, d_q, d_th), (q, dq, ddq, d3q), (tau, dtau, ddtau)) in izip!(
            izip!(
                self.tau_d.as_mut_slice().iter_mut(),
                self.theta_d.as_mut_slice().iter_mut(),
                self.dtheta_d.as_mut_slice().iter_mut()
            ),
            izip!(
                dr.motor_inertia().as_slice().iter(),
                dr.stiffness().as_slice().iter(),
                dr.link_damping().as_slice().iter(),
                dr.motor_damping().as_slice().iter()
            ),
            izip!(r.q, r.dq, r.ddq, r.d3q),
            izip!(
                d.tau.as_slice().iter(),
                d.dtau.as_slice().iter(),
                d.ddtau.as_slice().iter()
            ),
        ) {
            *th = q + (tau + d_q * dq) / k;
            *w = dq + (dtau + d_q * ddq) / k;
            *t = tau + d_q * dq + d_th * *w + b * ddq + b / k * (ddtau + d_q * d3q);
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
///
/// τ_d, θ_d, θ̇_d come from a [`DampedFeedforward`], so any spring damping D ≥ 0 is accepted
/// (001 slides, "Presence of dissipative terms"); with D = 0 they are those of
/// [`Feedforward`] bit for bit. With D ≠ 0 the feedforward integrates its internal dynamics
/// in time: call [`LinearTracking::compute_at`] at the control instants (the [`ElasticLaw`]
/// path passes the command's time) — [`LinearTracking::compute`], which has no time, is only
/// for D = 0.
///
/// [`ElasticLaw`]: crate::ElasticLaw
#[derive(Debug, Clone)]
pub struct LinearTracking {
    ff: DampedFeedforward,
    gains: PdGains,
    tau: DVector<f64>,
}

impl LinearTracking {
    /// Build the law (any spring damping D ≥ 0).
    pub fn new(model: &Model, drives: &ElasticDrives, gains: &PdGains) -> Result<Self> {
        gains.check(model.nv())?;
        Ok(Self {
            ff: DampedFeedforward::new(model, drives)?,
            gains: gains.clone(),
            tau: DVector::zeros(model.nv()),
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.tau.len()
    }

    /// Motor torque at the measured state for the reference sample, for drives without
    /// spring damping (then the feedforward is algebraic and time plays no role).
    ///
    /// # Errors
    /// [`CtrlError::MissingCommand`] if some joint has D ≠ 0: the feedforward then has
    /// internal dynamics and needs the time — use [`LinearTracking::compute_at`] or the
    /// [`ElasticLaw`](crate::ElasticLaw) path; otherwise as [`LinearTracking::compute_at`].
    pub fn compute(&mut self, s: &ElasticState<'_>, r: &Reference<'_>) -> Result<&DVector<f64>> {
        if self.ff.is_dynamic() {
            return Err(CtrlError::MissingCommand {
                law: "linear_tracking",
                what: "time t (with spring damping D != 0 the feedforward integrates its \
                       internal dynamics: call LinearTracking::compute_at(t, ..) — in Python \
                       compute(..., t=t) — or ElasticLaw::compute_into with the command's t)",
            });
        }
        self.compute_at(0.0, s, r)
    }

    /// Motor torque at time `t` for the measured state and the reference sample at `t`; the
    /// feedforward integrates its internal dynamics to `t` ([`DampedFeedforward::compute`]).
    /// Allocation free.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn compute_at(
        &mut self,
        t: f64,
        s: &ElasticState<'_>,
        r: &Reference<'_>,
    ) -> Result<&DVector<f64>> {
        let n = self.tau.len();
        s.check(n)?;
        let out = self.ff.compute(t, r)?;
        for (t, (tau_d, th_d, w_d), (th, w), (kp, kd)) in izip!(
            self.tau.as_mut_slice().iter_mut(),
            izip!(
                out.tau.as_slice().iter(),
                out.theta.as_slice().iter(),
                out.dtheta.as_slice().iter()
            ),
            izip!(s.theta, s.dtheta),
            izip!(
                self.gains.kp().as_slice().iter(),
                self.gains.kd().as_slice().iter()
            ),
        ) {
            *t = tau_d + kp * (th_d - th) + kd * (w_d - w);
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// Forget the feedforward's anchor ([`DampedFeedforward::reset`]).
    pub fn reset(&mut self) {
        self.ff.reset();
    }

    /// The feedforward part.
    pub fn feedforward(&self) -> &DampedFeedforward {
        &self.ff
    }

    /// The feedforward part, mutably (e.g. [`DampedFeedforward::set_initial_motor_position`]).
    pub fn feedforward_mut(&mut self) -> &mut DampedFeedforward {
        &mut self.ff
    }
}
