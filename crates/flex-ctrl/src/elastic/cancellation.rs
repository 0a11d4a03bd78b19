//! Dynamic gravity cancellation for elastic joints (Sects. 2–3 of 000_daacad520e10b47d.txt):
//! [`GravityCancellation`], τ = τ_g + τ₀ with τ_g of (13), and [`CancellingPd`], the PD
//! regulator with cancellation (19–21) of Theorem 1.

use flex_dyn::{Data, Model, gravity_derivatives};
use nalgebra::DVector;

use crate::check::{check_input, check_output, getters};
use crate::elastic::drives::ElasticDrives;
use crate::elastic::gains::PdGains;
use crate::elastic::state::{ElasticRobot, ElasticState, Leave, LinkWork};
use crate::error::Result;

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
///
/// **Spring damping.** The paper derives (13) without dissipative terms (its footnote 1).
/// With the spring damping D of the 001 slides ([`ElasticDrives::spring_damping`]) the law
/// uses q̈ of the damped link equation and the motor-side term (D_θ + D)K⁻¹ġ in place of
/// D_θK⁻¹ġ, which makes the motor equation of θ̃ = θ − K⁻¹g(q) exactly gravity-free; the
/// link equation keeps the residual torque D K⁻¹ ġ(q) (D(q̇ − θ̇) = D(q̇ − θ̃̇) − DK⁻¹ġ),
/// which no static feedback can remove (τ does not enter the link equation). So the
/// cancellation is exact only for D = 0; with D ≠ 0 q(t) departs from the gravity-free twin
/// by an amount that grows with D/K and the speed of the motion (measured in the README,
/// section "Joint-torque feedback").
#[derive(Debug, Clone)]
pub struct GravityCancellation {
    robot: ElasticRobot,
    pub(crate) work: LinkWork,
    tau_g: DVector<f64>,
    tau: DVector<f64>,
}

impl GravityCancellation {
    /// Build the law for `model` with `drives` (one per joint).
    pub fn new(model: &Model, drives: &ElasticDrives) -> Result<Self> {
        let n = model.nv();
        Ok(Self {
            robot: ElasticRobot::new(model, drives)?,
            work: LinkWork::new(model),
            tau_g: DVector::zeros(n),
            tau: DVector::zeros(n),
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.robot.model.nv()
    }

    /// The gravity-cancelling torque τ_g of (13) at the measured state.
    pub fn gravity_torque(&mut self, s: &ElasticState<'_>) -> Result<&DVector<f64>> {
        s.check(self.nv())?;
        self.update(s)?;
        Ok(&self.tau_g)
    }

    fn update(&mut self, s: &ElasticState<'_>) -> Result<()> {
        self.work
            .link_acceleration(&self.robot, s, Leave::Acceleration)?;
        let (g, dg, ddg) = gravity_derivatives(
            &self.robot.model,
            &mut self.work.data,
            s.q,
            s.dq,
            self.work.qdd.as_slice(),
        )?;
        let d = &self.robot.drives;
        for ((out, (g, (dg, ddg))), (k, (b, dth))) in self
            .tau_g
            .as_mut_slice()
            .iter_mut()
            .zip(
                g.as_slice()
                    .iter()
                    .zip(dg.as_slice().iter().zip(ddg.as_slice().iter())),
            )
            .zip(
                d.stiffness().as_slice().iter().zip(
                    d.motor_inertia().as_slice().iter().zip(
                        d.motor_damping()
                            .as_slice()
                            .iter()
                            .zip(d.spring_damping().as_slice().iter()),
                    ),
                ),
            )
        {
            // (D_θ + D)K⁻¹ġ: with D = 0 exactly the D_θK⁻¹ġ of (13).
            let (dth, ds) = dth;
            *out = g + (dth + ds) / k * dg + b / k * ddg;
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
        for ((t, g), t0) in self
            .tau
            .as_mut_slice()
            .iter_mut()
            .zip(self.tau_g.as_slice().iter())
            .zip(tau0)
        {
            *t = g + t0;
        }
        check_output("torque", &self.tau)?;
        Ok(&self.tau)
    }

    /// [`Self::compute`] with τ₀ = 0 when `tau0` is `None` (for [`crate::ElasticLaw`]).
    pub(crate) fn compute_or_zero(
        &mut self,
        s: &ElasticState<'_>,
        tau0: Option<&[f64]>,
    ) -> Result<&DVector<f64>> {
        match tau0 {
            Some(tau0) => self.compute(s, tau0),
            None => {
                let n = self.nv();
                s.check(n)?;
                self.update(s)?;
                self.tau.copy_from(&self.tau_g);
                Ok(&self.tau)
            }
        }
    }

    getters! {
        /// q̈ of the last call (from the link equation (1)).
        pub fn link_acceleration -> DVector<f64> = work.qdd;
        /// g(q) of the last call.
        pub fn gravity -> DVector<f64> = work.data.g;
        /// ġ of the last call.
        pub fn gravity_rate -> DVector<f64> = work.data.dg;
        /// The drives.
        pub fn drives -> ElasticDrives = robot.drives;
        /// The model.
        pub fn model -> Model = robot.model;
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

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.q_d.len()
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
        let data = &self.cancel.work.data;
        let k = self.cancel.robot.drives.stiffness();
        for ((((t0, qd), (th, w)), (g, dg)), ((k, kp), kd)) in self
            .tau0
            .as_mut_slice()
            .iter_mut()
            .zip(self.q_d.as_slice().iter())
            .zip(s.theta.iter().zip(s.dtheta))
            .zip(data.g.as_slice().iter().zip(data.dg.as_slice().iter()))
            .zip(
                k.as_slice()
                    .iter()
                    .zip(self.gains.kp().as_slice().iter())
                    .zip(self.gains.kd().as_slice().iter()),
            )
        {
            *t0 = kp * (qd - th + g / k) - kd * (w - dg / k);
        }
        for ((t, g), t0) in self
            .tau
            .as_mut_slice()
            .iter_mut()
            .zip(self.cancel.tau_g.as_slice().iter())
            .zip(self.tau0.as_slice().iter())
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
        let model = &self.cancel.robot.model;
        let mut data = Data::new(model);
        let g = flex_dyn::gravity(model, &mut data, self.q_d.as_slice())?;
        let mut theta = self.q_d.clone();
        for ((th, g), k) in theta
            .as_mut_slice()
            .iter_mut()
            .zip(g.as_slice().iter())
            .zip(self.cancel.robot.drives.stiffness().as_slice().iter())
        {
            *th += g / k;
        }
        Ok(theta)
    }
}
