//! Feedback linearization of antagonistic variable-stiffness devices directly in (p, s)
//! coordinates (002 slides, "Application to Antagonistic Variable Stiffness Devices",
//! "Actual Variable Stiffness Joint Implementations"): [`AntagonisticFl`] (derivation in
//! the [module docs](super)).

use alloc::vec;
use alloc::vec::Vec;

use flex_dyn::Model;
use nalgebra::{DMatrix, DVector};

use super::devices::{AntagonisticDevice, DeviceEval, DeviceFunctions, motor_torques};
use super::linearization::{FlWork, PsState, VsGains};
use super::model::VsReference;
use super::{at, atv, check_positive, put};
use crate::check::{check_output, check_size, getters, izip};
use crate::error::{CtrlError, Result};

/// The second derivatives of the elastic torque e = F(s)g(δ) and of the joint stiffness
/// k = F(s)g′(δ) of one antagonistic joint as affine functions of its inputs (τ, τ_k)
/// (002 slides, "Application to Antagonistic Variable Stiffness Devices"; derived in the
/// module docs): ë = e₀ + e_τ τ + e_τk τ_k, k̈ = k₀ + k_τ τ + k_τk τ_k, with
/// e_τ = −f g′/(2B), e_τk = f′g/B, k_τ = −f g″/(2B), k_τk = f′g′/B.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DeviceJointAffine {
    /// ë at τ = τ_k = 0.
    pub e0: f64,
    /// ∂ë/∂τ = −f g′/(2B).
    pub e_tau: f64,
    /// ∂ë/∂τ_k = f′g/B.
    pub e_tau_k: f64,
    /// k̈ at τ = τ_k = 0.
    pub k0: f64,
    /// ∂k̈/∂τ = −f g″/(2B) (zero iff g″ = 0: only then k̈ = β + γτ_k holds).
    pub k_tau: f64,
    /// ∂k̈/∂τ_k = f′g′/B (the slides' γ when g is linear).
    pub k_tau_k: f64,
}

impl DeviceJointAffine {
    /// From the device evaluation at (δ = q − p, s), g(p − q) (= −g(δ) for odd g), the
    /// rates δ̇ = q̇ − ṗ, ṡ, the link acceleration q̈ᵢ and the motor inertia B:
    /// with δ̈ = q̈ + f g(p − q)/(2B) − τ/(2B) (from 2Bp̈ + F(s)g(p − q) = τ) and
    /// s̈ = (τ_k − h)/B (from Bs̈ + h = τ_k).
    #[must_use]
    pub fn new(ev: &DeviceEval, g_pq: f64, delta_dot: f64, s_dot: f64, qdd: f64, b: f64) -> Self {
        let dd0 = qdd + ev.f * g_pq / (2.0 * b);
        let sdd0 = -ev.h / b;
        let e0 = ev.ddf * ev.g * s_dot * s_dot
            + 2.0 * ev.df * ev.dg * s_dot * delta_dot
            + ev.f * ev.ddg * delta_dot * delta_dot
            + ev.df * ev.g * sdd0
            + ev.f * ev.dg * dd0;
        let k0 = ev.stiffness_acceleration(delta_dot, s_dot, dd0, sdd0);
        Self {
            e0,
            e_tau: -ev.f * ev.dg / (2.0 * b),
            e_tau_k: ev.df * ev.g / b,
            k0,
            k_tau: -ev.f * ev.ddg / (2.0 * b),
            k_tau_k: ev.df * ev.dg / b,
        }
    }

    /// (β, γ) of the "Second-Order Stiffness Model" k̈ = β + γτ_k when k̈ does not depend on
    /// τ (g″ = 0, i.e. linear g); `None` otherwise (Palli), where that model does not apply.
    #[must_use]
    pub fn beta_gamma(&self) -> Option<(f64, f64)> {
        (self.k_tau == 0.0).then_some((self.k0, self.k_tau_k))
    }

    /// The determinant e_τ k_τk − e_τk k_τ = −f f′(g′² − g g″)/(2B²) of the joint's 2 × 2
    /// decoupling block.
    #[must_use]
    pub fn determinant(&self) -> f64 {
        self.e_tau * self.k_tau_k - self.e_tau_k * self.k_tau
    }

    fn singular(&self) -> bool {
        let scale = (self.e_tau * self.k_tau_k).abs() + (self.e_tau_k * self.k_tau).abs();
        let det = self.determinant();
        !(det.is_finite() && det.abs() > 1e-12 * scale && scale > 0.0)
    }
}

/// The output of [`AntagonisticFl`].
#[derive(Debug, Clone, Copy)]
pub struct PsCommand<'a> {
    /// τ = τ_α − τ_β.
    pub tau: &'a DVector<f64>,
    /// τ_k = τ_α + τ_β.
    pub tau_k: &'a DVector<f64>,
    /// Motor torque τ_α = (τ_k + τ)/2.
    pub tau_alpha: &'a DVector<f64>,
    /// Motor torque τ_β = (τ_k − τ)/2.
    pub tau_beta: &'a DVector<f64>,
}

/// Feedback linearization of an antagonistic variable-stiffness robot directly in the
/// (p, s) coordinates of the 002 slides ("Application to Antagonistic Variable Stiffness
/// Devices", "Actual Variable Stiffness Joint Implementations"), outputs y = (q, k) with
/// the joint stiffness k = F(s)g′(q − p); valid for any device, including a nonlinear g
/// (Palli), where the K(q − θ) model does not apply (module docs).
///
/// Per joint: τ̈_r,i(q, q̇, q̈, q⁽³⁾, v_q) + ëᵢ = 0 and k̈ᵢ = v_k,i, both affine in (τᵢ, τ_k,i)
/// ([`DeviceJointAffine`]), solved as a 2 × 2 system; q̈ = −M⁻¹(N + F g),
/// q⁽³⁾ = −M⁻¹(τ̇_r(q, q̇, q̈, 0) + ė). Outer loop as [`VariableStiffnessFl`](super::VariableStiffnessFl). Singular
/// (error) when the 2 × 2 determinant −f f′(g′² − g g″)/(2B²) vanishes or k ≤ 0.
#[derive(Debug, Clone)]
pub struct AntagonisticFl<D> {
    work: FlWork,
    devices: Vec<D>,
    b: DVector<f64>,
    evals: Vec<DeviceEval>,
    g_pq: DVector<f64>,
    k: DVector<f64>,
    dk: DVector<f64>,
    tau: DVector<f64>,
    tau_k: DVector<f64>,
    tau_a: DVector<f64>,
    tau_b: DVector<f64>,
}

impl<D: DeviceFunctions> AntagonisticFl<D> {
    /// Build the law: one device per joint, the inertia B (> 0) of each of the two motors of
    /// a joint (so 2B for p and B for s), the outer-loop gains.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::InvalidParameter`].
    pub fn new(
        model: &Model,
        devices: Vec<D>,
        motor_inertia: &[f64],
        gains: &VsGains,
    ) -> Result<Self> {
        let n = model.nv();
        check_size("devices", n, devices.len())?;
        let work = FlWork::new(model, gains)?;
        check_positive("B", motor_inertia, n)?;
        let z = || DVector::zeros(n);
        Ok(Self {
            work,
            devices,
            b: DVector::from_column_slice(motor_inertia),
            evals: vec![DeviceEval::default(); n],
            g_pq: z(),
            k: z(),
            dk: z(),
            tau: z(),
            tau_k: z(),
            tau_a: z(),
            tau_b: z(),
        })
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.work.model.nv()
    }

    /// Device evaluations, k, k̇, the non-singularity check, M(q) factored.
    fn prepare(&mut self, x: &PsState<'_>) -> Result<()> {
        let n = self.nv();
        x.check(n)?;
        for (i, (d, ev)) in self.devices.iter().zip(self.evals.iter_mut()).enumerate() {
            let (q, p) = (at(x.q, i), at(x.p, i));
            let (dd, ds) = (at(x.dq, i) - at(x.dp, i), at(x.ds, i));
            *ev = d.eval_delta(q - p, at(x.s, i))?;
            let g_pq: f64 = d.g(p - q);
            if !g_pq.is_finite() {
                return Err(CtrlError::NonFinite {
                    what: "antagonistic device evaluation",
                });
            }
            if ev.stiffness <= 0.0 {
                return Err(CtrlError::Singular {
                    what: "decoupling matrix of the (p, s) model (joint stiffness k_i <= 0)",
                });
            }
            let aff = DeviceJointAffine::new(ev, g_pq, dd, ds, 0.0, atv(&self.b, i));
            if aff.singular() {
                return Err(CtrlError::Singular {
                    what: "decoupling matrix of the (p, s) model (f f'(g'^2 - g g'') = 0)",
                });
            }
            put(&mut self.g_pq, i, g_pq);
            put(&mut self.k, i, ev.stiffness);
            put(&mut self.dk, i, ev.stiffness_rate(dd, ds));
        }
        check_output("joint stiffness rate", &self.dk)?;
        self.work.factor(x.q)
    }

    /// q̈ = −M⁻¹(N + F g), q⁽³⁾ = −M⁻¹(τ̇_r(q, q̇, q̈, 0) + ė) (after [`Self::prepare`]).
    fn link_derivatives(&mut self, x: &PsState<'_>) -> Result<()> {
        let evals = &self.evals;
        self.work.link_derivatives(
            x.q,
            x.dq,
            |qdd, nle| {
                for (a, nle, ev) in izip!(qdd, nle, evals) {
                    *a = -nle - ev.torque;
                }
            },
            |q3, dtau| {
                for (i, (j3, dtau, ev)) in izip!(q3, dtau, evals).enumerate() {
                    let dd = at(x.dq, i) - at(x.dp, i);
                    *j3 = -dtau - ev.torque_rate(dd, at(x.ds, i));
                }
            },
        )
    }

    fn torque(&mut self, x: &PsState<'_>) -> Result<()> {
        self.work.snap_torque(x.q, x.dq)?;
        let w = &self.work;
        for (i, ev) in self.evals.iter().enumerate() {
            let dd = at(x.dq, i) - at(x.dp, i);
            let aff = DeviceJointAffine::new(
                ev,
                atv(&self.g_pq, i),
                dd,
                at(x.ds, i),
                atv(&w.qdd, i),
                atv(&self.b, i),
            );
            let r1 = -atv(&w.data.ddtau, i) - aff.e0;
            let r2 = atv(&w.v_k, i) - aff.k0;
            let det = aff.determinant();
            let tau = (r1 * aff.k_tau_k - aff.e_tau_k * r2) / det;
            let tau_k = (aff.e_tau * r2 - aff.k_tau * r1) / det;
            let (ta, tb) = motor_torques(tau, tau_k);
            put(&mut self.tau, i, tau);
            put(&mut self.tau_k, i, tau_k);
            put(&mut self.tau_a, i, ta);
            put(&mut self.tau_b, i, tb);
        }
        check_output("torque", &self.tau)?;
        check_output("stiffness torque", &self.tau_k)?;
        check_output("motor torque alpha", &self.tau_a)?;
        check_output("motor torque beta", &self.tau_b)
    }

    fn command(&self) -> PsCommand<'_> {
        PsCommand {
            tau: &self.tau,
            tau_k: &self.tau_k,
            tau_alpha: &self.tau_a,
            tau_beta: &self.tau_b,
        }
    }

    /// The inner law: (τ, τ_k) making q⁽⁴⁾ = `v_q` and k̈ = `v_k` (k = F(s)g′(q − p)).
    ///
    /// # Errors
    /// Input errors; [`CtrlError::Singular`] at a singular state; [`CtrlError::NonFinite`].
    pub fn compute_with_input(
        &mut self,
        x: &PsState<'_>,
        v_q: &[f64],
        v_k: &[f64],
    ) -> Result<PsCommand<'_>> {
        self.work.check_input(v_q, v_k)?;
        self.prepare(x)?;
        self.link_derivatives(x)?;
        self.work.set_input(v_q, v_k);
        self.torque(x)?;
        Ok(self.command())
    }

    /// The tracking law v = v_f + P(z_d − Ψ) (002 slides, "Control Strategy") then the
    /// linearizing feedback.
    ///
    /// # Errors
    /// As [`Self::compute_with_input`].
    pub fn compute(&mut self, x: &PsState<'_>, r: &VsReference<'_>) -> Result<PsCommand<'_>> {
        r.check(self.nv())?;
        self.prepare(x)?;
        self.link_derivatives(x)?;
        let (k, dk) = (self.k.as_slice(), self.dk.as_slice());
        self.work.outer_loop(x.q, x.dq, k, dk, r);
        self.torque(x)?;
        Ok(self.command())
    }

    /// The decoupling matrix of [q⁽⁴⁾; k̈] = [α; κ] + Q[τ; τ_k] in (p, s) coordinates:
    /// Q = [[−M⁻¹E_τ, −M⁻¹E_τk], [K_τ, K_τk]] with the diagonal coefficients of
    /// [`DeviceJointAffine`] (for linear g it equals the K-model Q with B → 2B,
    /// γ = f′/B). Allocation-free.
    ///
    /// # Errors
    /// As [`Self::compute_with_input`].
    pub fn decoupling_matrix(&mut self, x: &PsState<'_>) -> Result<&DMatrix<f64>> {
        self.prepare(x)?;
        let (g_pq, b) = (&self.g_pq, &self.b);
        let coefficients = self.evals.iter().enumerate().map(|(j, ev)| {
            let dd = at(x.dq, j) - at(x.dp, j);
            let aff = DeviceJointAffine::new(ev, atv(g_pq, j), dd, at(x.ds, j), 0.0, atv(b, j));
            [-aff.e_tau, -aff.e_tau_k, aff.k_tau, aff.k_tau_k]
        });
        self.work
            .fill_decoupling(coefficients, "decoupling matrix of the (p, s) model")?;
        Ok(&self.work.qmat)
    }

    getters! {
        /// Joint stiffness k = F(s)g′(q − p) of the last call.
        #[must_use] pub fn stiffness -> DVector<f64> = k;
        /// k̇ of the last call.
        #[must_use] pub fn stiffness_rate -> DVector<f64> = dk;
        /// q̈ from the state, last call.
        #[must_use] pub fn link_acceleration -> DVector<f64> = work.qdd;
        /// q⁽³⁾ from the state, last call.
        #[must_use] pub fn link_jerk -> DVector<f64> = work.q3;
    }

    /// The new inputs (v_q, v_k) of the last call.
    #[must_use]
    pub fn new_input(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.work.v_q, &self.work.v_k)
    }

    getters! {
        /// The devices.
        #[must_use] pub fn devices -> [D] = devices;
    }
}
