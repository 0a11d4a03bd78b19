//! Composite control of the singularly perturbed elastic-joint robot (001 slides, "Singular
//! perturbation model", 001_531fe8eb57572bd9.txt).
//!
//! For a large but finite stiffness K = K̂/ε² the robot has two time scales: the slow link
//! motion M(q)q̈ + n(q, q̇) = τ_J and the fast joint-torque dynamics
//!
//! ```text
//! ε² τ̈_J = K̂ { B⁻¹τ − [B⁻¹ + M⁻¹(q)] τ_J + M⁻¹(q) n(q, q̇) }
//! ```
//!
//! ([`CompositeControl`] also carries the viscous D_q, D_θ and the spring damping D of the
//! drives). The composite control τ = τ_s(q, q̇, t) + ε τ_f(q, q̇, τ_J, τ̇_J) designs τ_s for the
//! rigid robot obtained at ε = 0, [M(q) + B]q̈ + n(q, q̇) = τ_s, and lets τ_f damp the fast
//! dynamics around the slow manifold.

#[cfg(not(feature = "std"))]
use num_traits::Float;

use flex_dyn::{Data, Model, crba, rnea};
use nalgebra::DVector;

use crate::check::{check_elements, check_output, getters, izip};
use crate::elastic::drives::ElasticDrives;
use crate::elastic::gains::PdGains;
use crate::elastic::state::{ElasticRobot, ElasticState};
use crate::elastic::tracking::Reference;
use crate::error::{CtrlError, Result};

/// Composite (slow + fast) tracking control of the elastic-joint robot (001 slides,
/// "Singular perturbation model"):
///
/// ```text
/// τ   = τ_s + ε τ_f
/// τ_s = [M(q) + B] a + n(q, q̇) + (D_q + D_θ) q̇,   a = q̈_d + K_D(q̇_d − q̇) + K_P(q_d − q)
/// ε τ_f = −K_v(q) τ̇_J,   τ̇_J = K(θ̇ − q̇)
/// ```
///
/// τ_s is the computed-torque law of the rigid robot [M(q) + B]q̈ + n + (D_q + D_θ)q̇ = τ that
/// the elastic robot becomes at ε = 0 (motors and links then move together), evaluated at the
/// link state (q, q̇); it is one RNEA plus diagonal terms.
///
/// **The fast term.** With K = K̂/ε² and the fast time σ = t/ε, the joint-torque dynamics of
/// the slides read, per joint and with the coupling through M⁻¹ kept on the diagonal,
/// d²τ_J/dσ² + K̂B⁻¹ε⁻¹K_v dτ_J/dσ + K̂(B⁻¹ + M_ii⁻¹)(τ_J − τ̄_J) = 0 for ε τ_f = −K_v τ̇_J.
/// Choosing τ_f = −K_f τ̇_J with K_f = 2ζB√((B⁻¹ + M_ii⁻¹)/K̂) gives the fast subsystem the
/// damping ratio ζ, and then
///
/// ```text
/// K_v = ε K_f = 2 ζ B √((B⁻¹ + M_ii(q)⁻¹) / K),    ε = √(K̂ / K),
/// ```
///
/// which no longer depends on the normalisation K̂: ε is the ratio of the fast time scale
/// √(B M/((B + M)K)) to the slow one, and only K enters. The default ζ = 0.7. M_ii(q) comes
/// from one CRBA per call. Since τ̇_J ≠ 0 along the slow motion too, the fast term perturbs
/// the slow dynamics by O(ε), and so does the neglected elasticity: the tracking error is
/// O(ε) = O(K^(−1/2)) (Tikhonov), and vanishes as K → ∞; the `composite-control` scenario
/// measures the slope.
#[derive(Debug, Clone)]
pub struct CompositeControl {
    robot: ElasticRobot,
    gains: PdGains,
    zeta: f64,
    data: Data,
    a: DVector<f64>,
    tau_s: DVector<f64>,
    tau_f: DVector<f64>,
    k_v: DVector<f64>,
    tau: DVector<f64>,
}

impl CompositeControl {
    /// The law for `model` with `drives`, slow PD gains `slow` (on the link tracking error of
    /// the rigid computed-torque loop, so each joint's error obeys ë + K_D ė + K_P e = 0 at
    /// ε = 0) and the fast damping ratio `zeta` (> 0; 0.7 is a good default).
    ///
    /// # Errors
    /// Sizes that do not fit, or a ζ that is not finite and positive.
    pub fn new(model: &Model, drives: &ElasticDrives, slow: &PdGains, zeta: f64) -> Result<Self> {
        let robot = ElasticRobot::new(model, drives)?;
        let n = model.nv();
        slow.check(n)?;
        check_elements("fast damping ratio zeta", &[zeta], true)?;
        Ok(Self {
            robot,
            gains: slow.clone(),
            zeta,
            data: Data::new(model),
            a: DVector::zeros(n),
            tau_s: DVector::zeros(n),
            tau_f: DVector::zeros(n),
            k_v: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.tau.len()
    }

    /// The fast damping ratio ζ.
    pub fn fast_damping_ratio(&self) -> f64 {
        self.zeta
    }

    /// Motor torque at the measured state for the reference sample.
    ///
    /// # Errors
    /// Non-finite or mis-sized inputs, a dynamics error, or a non-finite torque.
    pub fn compute(&mut self, s: &ElasticState<'_>, r: &Reference<'_>) -> Result<&DVector<f64>> {
        let n = self.nv();
        s.check(n)?;
        r.check(n)?;
        for (a, (qd, dqd, ddqd), (q, dq), (kp, kd)) in izip!(
            self.a.as_mut_slice().iter_mut(),
            izip!(r.q, r.dq, r.ddq),
            izip!(s.q, s.dq),
            izip!(
                self.gains.kp().as_slice().iter(),
                self.gains.kd().as_slice().iter()
            )
        ) {
            *a = ddqd + kd * (dqd - dq) + kp * (qd - q);
        }
        let model = &self.robot.model;
        let tau_rnea = rnea(model, &mut self.data, s.q, s.dq, self.a.as_slice())?;
        self.tau_s.copy_from(tau_rnea);
        crba(model, &mut self.data, s.q)?;
        let d = &self.robot.drives;
        for ((ts, tf, kv), (a, m_ii), (b, k, d_q, d_th), (dq, dth), zeta) in izip!(
            izip!(
                self.tau_s.as_mut_slice().iter_mut(),
                self.tau_f.as_mut_slice().iter_mut(),
                self.k_v.as_mut_slice().iter_mut()
            ),
            // The diagonal of M without a copy: every (n + 1)-th entry (column-major).
            izip!(self.a.as_slice().iter(), self.data.m.iter().step_by(n + 1)),
            izip!(
                d.motor_inertia().as_slice().iter(),
                d.stiffness().as_slice().iter(),
                d.link_damping().as_slice().iter(),
                d.motor_damping().as_slice().iter()
            ),
            izip!(s.dq, s.dtheta),
            core::iter::repeat(self.zeta)
        ) {
            if m_ii.is_nan() || *m_ii <= 0.0 {
                return Err(CtrlError::Singular {
                    what: "mass matrix (non-positive diagonal entry)",
                });
            }
            *ts += b * a + (d_q + d_th) * dq;
            *kv = 2.0 * zeta * b * ((1.0 / b + 1.0 / m_ii) / k).sqrt();
            *tf = -*kv * k * (dth - dq);
        }
        for (t, (ts, tf)) in self.tau.as_mut_slice().iter_mut().zip(
            self.tau_s
                .as_slice()
                .iter()
                .zip(self.tau_f.as_slice().iter()),
        ) {
            *t = ts + tf;
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    getters! {
        /// The slow (rigid computed-torque) part τ_s of the last call.
        pub fn slow_torque -> DVector<f64> = tau_s;
        /// The fast part ε τ_f = −K_v τ̇_J of the last call.
        pub fn fast_torque -> DVector<f64> = tau_f;
        /// The fast gains K_v(q) = 2ζB√((B⁻¹ + M_ii⁻¹)/K) of the last call \[s\].
        pub fn fast_gain -> DVector<f64> = k_v;
    }
}
