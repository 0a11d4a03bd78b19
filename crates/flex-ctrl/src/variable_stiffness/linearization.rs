//! Feedback linearization of robots with variable joint stiffness (002 slides, "Decoupling
//! Matrix", "Feedback Linearized Model", "Control Strategy"): [`VariableStiffnessFl`], the
//! static feedback to q⁽⁴⁾ = v_q, k̈ = v_k with the outer loop of [`VsGains`] (derivation in
//! the [module docs](super)).

use alloc::format;
use alloc::vec;
use alloc::vec::Vec;

use flex_dyn::{
    Data, Model, cholesky, crba, mass_solve_in_place, nonlinear_effects, rnea_derivatives,
    rnea_first_derivative,
};
use nalgebra::{DMatrix, DVector};

use super::devices::DeviceFunctions;
use super::model::*;
use super::{at, atv, check_beta_gamma, check_positive, put};
use crate::check::{check_input, check_output, check_size, getters};
use crate::elastic::FlGains;
use crate::error::{CtrlError, Result};

/// The gains P of the outer loop v = v_f + P(z_d − Ψ(x_e)) (002 slides, "Control System
/// Architecture": P = [[P_q0 P_q1 P_q2 P_q3 0 0], [0 0 0 0 P_k0 P_k1]], all diagonal):
/// the position chain s⁴ + P_q3 s³ + P_q2 s² + P_q1 s + P_q0 and the stiffness chain
/// s² + P_k1 s + P_k0, each checked Hurwitz per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct VsGains {
    position: FlGains,
    stiffness: [DVector<f64>; 2],
}

impl VsGains {
    /// Position gains (Hurwitz-checked by [`FlGains`]) and stiffness gains P_k0, P_k1
    /// (s² + P_k1 s + P_k0 Hurwitz ⇔ P_k0 > 0, P_k1 > 0).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`]; [`CtrlError::InvalidParameter`] when a chain is not
    /// Hurwitz.
    pub fn new(position: &FlGains, pk0: &[f64], pk1: &[f64]) -> Result<Self> {
        if position.order() != 4 {
            return Err(CtrlError::InvalidParameter {
                what: "position gains".into(),
                value: position.order() as f64,
                reason: "the position chain of the 002 slides has relative degree 4: give \
                         fourth-order gains (FlGains::new / from_pole)",
            });
        }
        let n = position.gains()[0].len();
        for (what, x) in [("P_k0", pk0), ("P_k1", pk1)] {
            check_size(what, n, x.len())?;
        }
        for (i, (a0, a1)) in pk0.iter().zip(pk1).enumerate() {
            if !(a0.is_finite() && a1.is_finite() && *a0 > 0.0 && *a1 > 0.0) {
                return Err(CtrlError::InvalidParameter {
                    what: format!("stiffness gains of joint {i}"),
                    value: *a0,
                    reason: "s² + P_k1 s + P_k0 is not Hurwitz (need P_k0 > 0, P_k1 > 0)",
                });
            }
        }
        Ok(Self {
            position: position.clone(),
            stiffness: [
                DVector::from_column_slice(pk0),
                DVector::from_column_slice(pk1),
            ],
        })
    }

    /// Poles at −λ for the position chain, (s + λ)⁴, and at −μ for the stiffness chain,
    /// (s + μ)² = s² + 2μ s + μ².
    ///
    /// # Errors
    /// As [`VsGains::new`] (λ, μ must be finite and > 0).
    pub fn from_poles(n: usize, lambda: f64, mu: f64) -> Result<Self> {
        Self::new(
            &FlGains::from_pole(n, lambda)?,
            &vec![mu * mu; n],
            &vec![2.0 * mu; n],
        )
    }

    /// Position-chain gains P_q0 … P_q3.
    #[must_use]
    pub fn position(&self) -> &FlGains {
        &self.position
    }

    /// Stiffness-chain gains [P_k0, P_k1].
    #[must_use]
    pub fn stiffness(&self) -> &[DVector<f64>; 2] {
        &self.stiffness
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.stiffness[0].len()
    }
}

/// Workspace of the feedback-linearizing laws of this module (the K(q − θ) law
/// [`VariableStiffnessFl`] and the (p, s) law [`AntagonisticFl`](super::AntagonisticFl)):
/// the model, the outer-loop gains, q̈ and q⁽³⁾ from the state (Ψ), the new inputs
/// (v_q, v_k) and the decoupling matrix Q.
#[derive(Debug, Clone)]
pub(super) struct FlWork {
    pub(super) model: Model,
    pub(super) gains: VsGains,
    pub(super) data: Data,
    pub(super) qdd: DVector<f64>,
    pub(super) q3: DVector<f64>,
    zeros: DVector<f64>,
    pub(super) v_q: DVector<f64>,
    pub(super) v_k: DVector<f64>,
    pub(super) qmat: DMatrix<f64>,
    col: DVector<f64>,
}

impl FlWork {
    /// Buffers for `model`; `gains` must be for its n joints.
    pub(super) fn new(model: &Model, gains: &VsGains) -> Result<Self> {
        let n = model.nv();
        check_size("gains", n, gains.nv())?;
        let z = || DVector::zeros(n);
        Ok(Self {
            model: model.clone(),
            gains: gains.clone(),
            data: Data::new(model),
            qdd: z(),
            q3: z(),
            zeros: z(),
            v_q: z(),
            v_k: z(),
            qmat: DMatrix::zeros(2 * n, 2 * n),
            col: z(),
        })
    }

    /// M(q) and its Cholesky factor.
    pub(super) fn factor(&mut self, q: &[f64]) -> Result<()> {
        crba(&self.model, &mut self.data, q)?;
        cholesky(&self.model, &mut self.data)?;
        Ok(())
    }

    /// q̈ = −M⁻¹(N + e), q⁽³⁾ = −M⁻¹(τ̇_r(q, q̇, q̈, 0) + ė) for the elastic torque e on the
    /// links (002 slides, "Control Strategy", Ψ): `acc` writes −N − e into q̈ given N,
    /// `jerk` writes −τ̇_r − ė into q⁽³⁾ given τ̇_r. Call [`Self::factor`] first.
    pub(super) fn link_derivatives(
        &mut self,
        q: &[f64],
        dq: &[f64],
        acc: impl FnOnce(&mut [f64], &[f64]),
        jerk: impl FnOnce(&mut [f64], &[f64]),
    ) -> Result<()> {
        let nle = nonlinear_effects(&self.model, &mut self.data, q, dq)?;
        acc(self.qdd.as_mut_slice(), nle.as_slice());
        // `nonlinear_effects` does not touch `data.chol` (factored in `factor`).
        mass_solve_in_place(&self.model, &self.data, self.qdd.as_mut_slice())?;
        let (_, dtau) = rnea_first_derivative(
            &self.model,
            &mut self.data,
            q,
            dq,
            self.qdd.as_slice(),
            self.zeros.as_slice(),
        )?;
        jerk(self.q3.as_mut_slice(), dtau.as_slice());
        mass_solve_in_place(&self.model, &self.data, self.q3.as_mut_slice())?;
        check_output("link acceleration", &self.qdd)?;
        check_output("link jerk", &self.q3)
    }

    /// τ̈_r(q, q̇, q̈, q⁽³⁾, v_q) into `data.ddtau` (one second-order high-order RNEA).
    pub(super) fn snap_torque(&mut self, q: &[f64], dq: &[f64]) -> Result<()> {
        rnea_derivatives(
            &self.model,
            &mut self.data,
            q,
            dq,
            self.qdd.as_slice(),
            self.q3.as_slice(),
            self.v_q.as_slice(),
        )?;
        Ok(())
    }

    /// Check the new inputs (v_q, v_k) of the inner law: n each, finite.
    pub(super) fn check_input(&self, v_q: &[f64], v_k: &[f64]) -> Result<()> {
        let n = self.model.nv();
        check_input("v_q", v_q, n)?;
        check_input("v_k", v_k, n)
    }

    /// The new inputs (v_q, v_k) given (the inner law; checked by [`Self::check_input`]).
    pub(super) fn set_input(&mut self, v_q: &[f64], v_k: &[f64]) {
        self.v_q.copy_from_slice(v_q);
        self.v_k.copy_from_slice(v_k);
    }

    /// v = v_f + P(z_d − z) per joint (002 slides, "Control Strategy"), z = (q, q̇, q̈, q⁽³⁾,
    /// k, k̇) with q̈, q⁽³⁾ of [`Self::link_derivatives`].
    pub(super) fn outer_loop(
        &mut self,
        q: &[f64],
        dq: &[f64],
        k: &[f64],
        dk: &[f64],
        r: &VsReference<'_>,
    ) {
        let [p0, p1, p2, p3] = self.gains.position.gains();
        let [c0, c1] = &self.gains.stiffness;
        let (qdd, q3) = (self.qdd.as_slice(), self.q3.as_slice());
        for (i, (vq, vk)) in self.v_q.iter_mut().zip(self.v_k.iter_mut()).enumerate() {
            let e0 = at(r.link.q, i) - at(q, i);
            let e1 = at(r.link.dq, i) - at(dq, i);
            let e2 = at(r.link.ddq, i) - at(qdd, i);
            let e3 = at(r.link.d3q, i) - at(q3, i);
            *vq = at(r.link.d4q, i)
                + atv(p3, i) * e3
                + atv(p2, i) * e2
                + atv(p1, i) * e1
                + atv(p0, i) * e0;
            let ek0 = at(r.k, i) - at(k, i);
            let ek1 = at(r.dk, i) - at(dk, i);
            *vk = at(r.ddk, i) + atv(c1, i) * ek1 + atv(c0, i) * ek0;
        }
    }

    /// Q of [q⁽⁴⁾; k̈] = [·] + Q[τ; τ_k] into `qmat` (after [`Self::factor`]), from per-joint
    /// coefficients `[u_τ, u_τk, l_τ, l_τk]`: column j of the upper blocks is M⁻¹e_j u_τ and
    /// M⁻¹e_j u_τk, the lower blocks are diagonal with l_τ, l_τk. `what` names Q in the error
    /// for a non-finite entry.
    pub(super) fn fill_decoupling(
        &mut self,
        coefficients: impl IntoIterator<Item = [f64; 4]>,
        what: &'static str,
    ) -> Result<()> {
        let n = self.model.nv();
        self.qmat.fill(0.0);
        for (j, [u_tau, u_tau_k, l_tau, l_tau_k]) in coefficients.into_iter().enumerate() {
            self.col.fill(0.0);
            put(&mut self.col, j, 1.0);
            mass_solve_in_place(&self.model, &self.data, self.col.as_mut_slice())?;
            for (i, m) in self.col.as_slice().iter().enumerate() {
                if let Some(e) = self.qmat.get_mut((i, j)) {
                    *e = m * u_tau;
                }
                if let Some(e) = self.qmat.get_mut((i, n + j)) {
                    *e = m * u_tau_k;
                }
            }
            if let Some(e) = self.qmat.get_mut((n + j, j)) {
                *e = l_tau;
            }
            if let Some(e) = self.qmat.get_mut((n + j, n + j)) {
                *e = l_tau_k;
            }
        }
        if self.qmat.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(CtrlError::NonFinite { what })
        }
    }
}

// ---------------------------------------------------------------------------------------
// The K(q − θ) model: feedback linearization
// ---------------------------------------------------------------------------------------

/// The output of a variable-stiffness feedback-linearization step.
#[derive(Debug, Clone, Copy)]
pub struct VsCommand<'a> {
    /// Motor torque τ.
    pub tau: &'a DVector<f64>,
    /// Stiffness input: τ_k (model 2) or u_k = τ̈_k of the dynamic extension (model 1,
    /// [`DirectStiffness`]).
    pub stiffness_input: &'a DVector<f64>,
}

/// Workspace and model data of the K(q − θ) laws.
#[derive(Debug, Clone)]
struct KCore {
    work: FlWork,
    b: DVector<f64>,
    beta: DVector<f64>,
    gamma: DVector<f64>,
    tau: DVector<f64>,
    input: DVector<f64>,
}

impl KCore {
    fn new(model: &Model, motor_inertia: &[f64], gains: &VsGains) -> Result<Self> {
        let work = FlWork::new(model, gains)?;
        let n = model.nv();
        check_positive("B", motor_inertia, n)?;
        let z = || DVector::zeros(n);
        Ok(Self {
            work,
            b: DVector::from_column_slice(motor_inertia),
            beta: z(),
            gamma: z(),
            tau: z(),
            input: z(),
        })
    }

    /// Check the state, evaluate (β, γ), check the non-singularity conditions (kᵢ > 0,
    /// γᵢ ≠ 0), factor M(q).
    fn coefficients<S: StiffnessDynamics>(&mut self, st: &S, x: &VsState<'_>) -> Result<()> {
        let n = self.work.model.nv();
        x.check(n)?;
        for i in 0..n {
            let js = x.joint(i);
            if js.k <= 0.0 {
                return Err(CtrlError::Singular {
                    what: "decoupling matrix Q (joint stiffness k_i <= 0)",
                });
            }
            let (b, g) = st.coefficients(i, &js)?;
            check_beta_gamma(b, g, "decoupling matrix Q (gamma_i = 0)")?;
            put(&mut self.beta, i, b);
            put(&mut self.gamma, i, g);
        }
        self.work.factor(x.q)
    }

    /// q̈ = −M⁻¹(N + Φk), q⁽³⁾ = −M⁻¹(τ̇_r(q, q̇, q̈, 0) + Φ̇k + Φk̇) (002 slides, "Control
    /// Strategy", Ψ). Call [`Self::coefficients`] first.
    fn link_derivatives(&mut self, x: &VsState<'_>) -> Result<()> {
        self.work.link_derivatives(
            x.q,
            x.dq,
            |qdd, nle| {
                for (i, (a, nle)) in qdd.iter_mut().zip(nle).enumerate() {
                    let j = x.joint(i);
                    *a = -nle - (j.q - j.theta) * j.k;
                }
            },
            |q3, dtau| {
                for (i, (j3, dtau)) in q3.iter_mut().zip(dtau).enumerate() {
                    let j = x.joint(i);
                    *j3 = -dtau - (j.dq - j.dtheta) * j.k - (j.q - j.theta) * j.dk;
                }
            },
        )
    }

    /// τ = BK⁻¹[τ̈_r(q, q̇, q̈, q⁽³⁾, v_q) + Kq̈ + 2K̇(q̇ − θ̇) + Φv_k] + K(θ − q),
    /// stiffness input = γ⁻¹(v_k − β).
    fn torque(&mut self, x: &VsState<'_>) -> Result<()> {
        self.work.snap_torque(x.q, x.dq)?;
        let w = &self.work;
        for (i, (t, u)) in self.tau.iter_mut().zip(self.input.iter_mut()).enumerate() {
            let j = x.joint(i);
            let b = atv(&self.b, i);
            let vk = atv(&w.v_k, i);
            *t = b / j.k
                * (atv(&w.data.ddtau, i)
                    + j.k * atv(&w.qdd, i)
                    + 2.0 * j.dk * (j.dq - j.dtheta)
                    + (j.q - j.theta) * vk)
                + j.k * (j.theta - j.q);
            *u = (vk - atv(&self.beta, i)) / atv(&self.gamma, i);
        }
        check_output("torque", &self.tau)?;
        check_output("stiffness input", &self.input)
    }

    /// Q(x_e) into `qmat` (after [`Self::coefficients`]).
    fn fill_decoupling(&mut self, x: &VsState<'_>) -> Result<()> {
        let n = self.work.model.nv();
        let (b, gamma) = (&self.b, &self.gamma);
        let coefficients = (0..n).map(|j| {
            let js = x.joint(j);
            let kb = js.k / atv(b, j);
            let pg = -(js.q - js.theta) * atv(gamma, j);
            [kb, pg, 0.0, atv(gamma, j)]
        });
        self.work
            .fill_decoupling(coefficients, "decoupling matrix Q")
    }

    /// The tracking law: the outer loop (002 slides, "Control Strategy"), then the
    /// linearizing feedback.
    fn track<S: StiffnessDynamics>(
        &mut self,
        st: &S,
        x: &VsState<'_>,
        r: &VsReference<'_>,
    ) -> Result<()> {
        self.coefficients(st, x)?;
        self.link_derivatives(x)?;
        self.work.outer_loop(x.q, x.dq, x.k, x.dk, r);
        self.torque(x)
    }

    /// The inner linearizing law for the new inputs (`v_q`, `v_k`).
    fn with_input<S: StiffnessDynamics>(
        &mut self,
        st: &S,
        x: &VsState<'_>,
        v_q: &[f64],
        v_k: &[f64],
    ) -> Result<()> {
        self.coefficients(st, x)?;
        self.link_derivatives(x)?;
        self.work.set_input(v_q, v_k);
        self.torque(x)
    }
}

/// Feedback linearization of a robot with variable joint stiffness (002 slides, "Feedback
/// Linearized Model", "Dynamic Feedback Linearization", "Control Strategy"): the static
/// feedback
///
/// ```text
/// τ   = B K⁻¹ [ τ̈_rnea(q, q̇, q̈, q⁽³⁾, v_q) + K q̈ + 2K̇(q̇ − θ̇) + Φ v_k ] + K(θ − q)
/// τ_k = γ⁻¹ (v_k − β)    (model 2)           u_k = v_k    (model 1, DirectStiffness)
/// ```
///
/// gives q⁽⁴⁾ = v_q, k̈ = v_k (this is [τ; τ_k] = Q⁻¹(x_e)(v − [α; β]) solved per joint,
/// without inverting Q; the module docs derive it), and the outer loop
/// v = v_f + P(z_d − Ψ(x_e)) ([`VsGains`]) makes q → q_d, k → k_d exponentially.
/// q̈, q⁽³⁾ come from the state (Ψ); one CRBA + Cholesky, one RNEA, one first-order and one
/// second-order high-order RNEA per step.
#[derive(Debug, Clone)]
pub struct VariableStiffnessFl<S> {
    core: KCore,
    stiffness: S,
}

impl<S: StiffnessDynamics> VariableStiffnessFl<S> {
    /// Build the law for `model`, motor inertias B (> 0, one per joint), the stiffness
    /// model and the outer-loop gains.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::InvalidParameter`].
    pub fn new(
        model: &Model,
        motor_inertia: &[f64],
        stiffness: S,
        gains: &VsGains,
    ) -> Result<Self> {
        Ok(Self {
            core: KCore::new(model, motor_inertia, gains)?,
            stiffness,
        })
    }

    /// Number of joints.
    #[must_use]
    pub fn nv(&self) -> usize {
        self.core.work.model.nv()
    }

    /// The inner linearizing law only: (τ, stiffness input) making q⁽⁴⁾ = `v_q`,
    /// k̈ = `v_k` (002 slides, "Feedback Linearized Model").
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`] for bad inputs or a
    /// non-finite result; [`CtrlError::Singular`] when kᵢ ≤ 0 or γᵢ = 0.
    pub fn compute_with_input(
        &mut self,
        x: &VsState<'_>,
        v_q: &[f64],
        v_k: &[f64],
    ) -> Result<VsCommand<'_>> {
        self.core.work.check_input(v_q, v_k)?;
        self.core.with_input(&self.stiffness, x, v_q, v_k)?;
        Ok(self.command())
    }

    /// The tracking law: v = v_f + P(z_d − Ψ(x_e)) (002 slides, "Control Strategy"), then
    /// the linearizing feedback.
    ///
    /// # Errors
    /// As [`Self::compute_with_input`].
    pub fn compute(&mut self, x: &VsState<'_>, r: &VsReference<'_>) -> Result<VsCommand<'_>> {
        r.check(self.nv())?;
        self.core.track(&self.stiffness, x, r)?;
        Ok(self.command())
    }

    fn command(&self) -> VsCommand<'_> {
        VsCommand {
            tau: &self.core.tau,
            stiffness_input: &self.core.input,
        }
    }

    /// The decoupling matrix Q(x_e) (2n × 2n) of [q⁽⁴⁾; k̈] = [α; β] + Q[τ; τ_k]
    /// (002 slides, "Feedback Linearized Model", sign corrected):
    /// Q = [[M⁻¹KB⁻¹, −M⁻¹Φγ], [0, γ]] (model 1: γ = I). Allocation-free.
    ///
    /// # Errors
    /// [`CtrlError::Singular`] when a non-singularity condition (kᵢ > 0, γᵢ ≠ 0) fails;
    /// input errors as [`Self::compute_with_input`].
    pub fn decoupling_matrix(&mut self, x: &VsState<'_>) -> Result<&DMatrix<f64>> {
        self.core.coefficients(&self.stiffness, x)?;
        self.core.fill_decoupling(x)?;
        Ok(&self.core.work.qmat)
    }

    /// z = Ψ(x_e) = (q, q̇, q̈, q⁽³⁾, k, k̇) written into `z` (size 6n) (002 slides, "Control
    /// Strategy"). Allocation-free.
    ///
    /// # Errors
    /// As [`Self::decoupling_matrix`]; [`CtrlError::DimensionMismatch`] if `z.len() != 6n`.
    pub fn linearizing_coordinates(&mut self, x: &VsState<'_>, z: &mut [f64]) -> Result<()> {
        let n = self.nv();
        check_size("z", 6 * n, z.len())?;
        self.core.coefficients(&self.stiffness, x)?;
        self.core.link_derivatives(x)?;
        let parts: [&[f64]; 6] = [
            x.q,
            x.dq,
            self.core.work.qdd.as_slice(),
            self.core.work.q3.as_slice(),
            x.k,
            x.dk,
        ];
        for (chunk, src) in z.chunks_mut(n.max(1)).zip(parts) {
            chunk.copy_from_slice(src);
        }
        Ok(())
    }

    getters! {
        /// q̈ computed from the state by the last call.
        #[must_use] pub fn link_acceleration -> DVector<f64> = core.work.qdd;
        /// q⁽³⁾ computed from the state by the last call.
        #[must_use] pub fn link_jerk -> DVector<f64> = core.work.q3;
    }

    /// The new inputs (v_q, v_k) of the last call.
    #[must_use]
    pub fn new_input(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.core.work.v_q, &self.core.work.v_k)
    }

    /// (β, γ) of the last call.
    #[must_use]
    pub fn coefficients(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.core.beta, &self.core.gamma)
    }

    getters! {
        /// The stiffness model.
        #[must_use] pub fn stiffness_model -> S = stiffness;
    }

    /// The stiffness model, mutable (e.g. to update a state-dependent model).
    pub fn stiffness_model_mut(&mut self) -> &mut S {
        &mut self.stiffness
    }

    getters! {
        /// The gains.
        #[must_use] pub fn gains -> VsGains = core.work.gains;
        /// The model.
        #[must_use] pub fn model -> Model = core.work.model;
    }
}

/// The state (q, q̇, p, ṗ, s, ṡ) of an antagonistic variable-stiffness robot in the (p, s)
/// coordinates of the 002 slides ("Application to Antagonistic Variable Stiffness
/// Devices": p = (θ_α − θ_β)/2, s = θ_α + θ_β), each of size n.
#[derive(Debug, Clone, Copy)]
pub struct PsState<'a> {
    /// Link positions q.
    pub q: &'a [f64],
    /// Link velocities q̇.
    pub dq: &'a [f64],
    /// Generalized joint-actuator positions p.
    pub p: &'a [f64],
    /// ṗ.
    pub dp: &'a [f64],
    /// Virtual stiffness-actuator states s.
    pub s: &'a [f64],
    /// ṡ.
    pub ds: &'a [f64],
}

impl PsState<'_> {
    /// Check sizes and finiteness.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn check(&self, n: usize) -> Result<()> {
        check_input("q", self.q, n)?;
        check_input("dq", self.dq, n)?;
        check_input("p", self.p, n)?;
        check_input("dp", self.dp, n)?;
        check_input("s", self.s, n)?;
        check_input("ds", self.ds, n)
    }
}

impl<D: DeviceFunctions> VariableStiffnessFl<LinearDeviceStiffness<D>> {
    /// The K(q − θ) law for antagonistic devices with linear g (Migliore, VSA cubic; 002
    /// slides, "Application to Antagonistic Variable Stiffness Devices"): θ = p, motor
    /// inertia 2B, stiffness model [`LinearDeviceStiffness`].
    ///
    /// # Errors
    /// As [`LinearDeviceStiffness::new`] and [`VariableStiffnessFl::new`].
    pub fn for_linear_device(
        model: &Model,
        devices: Vec<D>,
        motor_inertia: &[f64],
        gains: &VsGains,
    ) -> Result<Self> {
        let st = LinearDeviceStiffness::new(devices, motor_inertia)?;
        let two_b: Vec<f64> = motor_inertia.iter().map(|b| 2.0 * b).collect();
        Self::new(model, &two_b, st, gains)
    }

    /// The tracking law from the (p, s) state: sets (s, ṡ) in the stiffness model, maps to
    /// x_e = (q, q̇, p, ṗ, c f(s), c f′(s)ṡ) and runs [`Self::compute`]. The command is
    /// (τ = τ_α − τ_β, τ_k = τ_α + τ_β).
    ///
    /// # Errors
    /// As [`Self::compute`].
    pub fn compute_ps(&mut self, x: &PsState<'_>, r: &VsReference<'_>) -> Result<VsCommand<'_>> {
        let n = self.nv();
        x.check(n)?;
        r.check(n)?;
        self.stiffness.set_actuator_state(x.s, x.ds)?;
        let xs = k_state(x, &self.stiffness);
        self.core.track(&self.stiffness, &xs, r)?;
        Ok(self.command())
    }

    /// The inner law from the (p, s) state making q⁽⁴⁾ = `v_q`, k̈ = `v_k`.
    ///
    /// # Errors
    /// As [`Self::compute_with_input`].
    pub fn compute_ps_with_input(
        &mut self,
        x: &PsState<'_>,
        v_q: &[f64],
        v_k: &[f64],
    ) -> Result<VsCommand<'_>> {
        x.check(self.nv())?;
        self.core.work.check_input(v_q, v_k)?;
        self.stiffness.set_actuator_state(x.s, x.ds)?;
        let xs = k_state(x, &self.stiffness);
        self.core.with_input(&self.stiffness, &xs, v_q, v_k)?;
        Ok(self.command())
    }
}

/// x_e = (q, q̇, p, ṗ, c f(s), c f′(s)ṡ) of the (p, s) state, with k and k̇ of the last
/// [`LinearDeviceStiffness::set_actuator_state`].
fn k_state<'a, D>(x: &PsState<'a>, st: &'a LinearDeviceStiffness<D>) -> VsState<'a> {
    VsState {
        q: x.q,
        dq: x.dq,
        theta: x.p,
        dtheta: x.dp,
        k: st.k.as_slice(),
        dk: st.dk.as_slice(),
    }
}
