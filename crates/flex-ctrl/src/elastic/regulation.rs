//! Regulation baselines for elastic joints from the 001 slides ("Regulation Control",
//! 001_531fe8eb57572bd9.txt) and the introduction of 000_daacad520e10b47d.txt — all motor-side
//! PD laws towards a link set-point q_d, with θ_d = q_d + K⁻¹g(q_d):
//!
//! - [`MotorPd`]: τ = K_P(q_d − θ) − K_D θ̇ (no gravity compensation; "PD control using only
//!   motor variables", θ_d = q_d);
//! - [`PdConstantGravity`]: τ = K_P(θ_d − θ) − K_D θ̇ + g(q_d) (Tomei);
//! - [`PdOnlineGravity`]: τ = K_P(θ_d − θ) − K_D θ̇ + g(θ̃), θ̃ = θ − K⁻¹g(q_d) (De Luca,
//!   Siciliano, Zollo);
//! - [`PdQuasiStatic`]: τ = K_P(θ_d − θ) − K_D θ̇ + g(q̄(θ)), q̄ solving the quasi-static
//!   relation g(q̄) + K(q̄ − θ) = 0 by Newton with warm start (Kugi, Ott et al.).
//!
//! They take the full [`ElasticState`] for a uniform interface but read only θ and θ̇.

use flex_dyn::{Data, Model, gravity, gravity_jacobian};
use nalgebra::{DMatrix, DVector};

use crate::check::{check_input, check_output};
use crate::elastic::drives::ElasticDrives;
use crate::elastic::gains::PdGains;
use crate::elastic::state::ElasticState;
use crate::error::{CtrlError, Result};

/// Common part of the baselines: gains, set-point, θ_d and g(q_d).
#[derive(Debug, Clone)]
struct MotorPdCore {
    model: Model,
    drives: ElasticDrives,
    gains: PdGains,
    q_d: DVector<f64>,
    theta_d: DVector<f64>,
    g_d: DVector<f64>,
    data: Data,
    tau: DVector<f64>,
}

impl MotorPdCore {
    fn new(model: &Model, drives: &ElasticDrives, gains: &PdGains, q_d: &[f64]) -> Result<Self> {
        let n = model.nv();
        drives.check_model(model)?;
        gains.check(n)?;
        let mut core = Self {
            model: model.clone(),
            drives: drives.clone(),
            gains: gains.clone(),
            q_d: DVector::zeros(n),
            theta_d: DVector::zeros(n),
            g_d: DVector::zeros(n),
            data: Data::new(model),
            tau: DVector::zeros(n),
        };
        core.set_target(q_d)?;
        Ok(core)
    }

    fn set_target(&mut self, q_d: &[f64]) -> Result<()> {
        check_input("q_d", q_d, self.q_d.len())?;
        self.q_d.copy_from_slice(q_d);
        let g = gravity(&self.model, &mut self.data, q_d)?;
        self.g_d.copy_from(g);
        for (((t, q), g), k) in self
            .theta_d
            .as_mut_slice()
            .iter_mut()
            .zip(q_d)
            .zip(self.g_d.as_slice().iter())
            .zip(self.drives.stiffness().as_slice().iter())
        {
            *t = q + g / k;
        }
        Ok(())
    }

    /// τ = K_P(target − θ) − K_D θ̇ + comp.
    fn pd(&mut self, s: &ElasticState<'_>, use_theta_d: bool, comp: Comp<'_>) -> Result<()> {
        let n = self.q_d.len();
        s.check(n)?;
        let target = if use_theta_d {
            &self.theta_d
        } else {
            &self.q_d
        };
        let gains = self
            .gains
            .kp()
            .as_slice()
            .iter()
            .zip(self.gains.kd().as_slice().iter());
        for (i, ((t, (x, (th, w))), (kp, kd))) in self
            .tau
            .as_mut_slice()
            .iter_mut()
            .zip(target.as_slice().iter().zip(s.theta.iter().zip(s.dtheta)))
            .zip(gains)
            .enumerate()
        {
            let c = match comp {
                Comp::Zero => 0.0,
                Comp::TargetGravity => crate::check::at(self.g_d.as_slice(), i, "g(q_d)")?,
                Comp::Vector(v) => crate::check::at(v.as_slice(), i, "gravity compensation")?,
            };
            *t = kp * (x - th) - kd * w + c;
        }
        check_output("torque", &self.tau)
    }
}

/// The gravity compensation term of a baseline.
#[derive(Clone, Copy)]
enum Comp<'a> {
    Zero,
    TargetGravity,
    Vector(&'a DVector<f64>),
}

macro_rules! baseline_common {
    () => {
        /// Number of joints.
        pub fn nv(&self) -> usize {
            self.core.q_d.len()
        }

        /// Change the set-point q_d (recomputes θ_d and g(q_d); allocation-free).
        pub fn set_target(&mut self, q_d: &[f64]) -> Result<()> {
            self.core.set_target(q_d)
        }

        /// The motor reference θ_d = q_d + K⁻¹g(q_d).
        pub fn motor_reference(&self) -> &DVector<f64> {
            &self.core.theta_d
        }
    };
}

/// A baseline that is the motor PD of `MotorPdCore::pd` alone: the struct, `new` and
/// `compute` (target θ_d or q_d, compensation `$comp`).
macro_rules! plain_baseline {
    ($(#[$doc:meta])* $name:ident, use_theta_d = $theta_d:literal, comp = $comp:expr) => {
        $(#[$doc])*
        #[derive(Debug, Clone)]
        pub struct $name {
            core: MotorPdCore,
        }

        impl $name {
            /// Build the law towards q_d.
            pub fn new(
                model: &Model,
                drives: &ElasticDrives,
                gains: &PdGains,
                q_d: &[f64],
            ) -> Result<Self> {
                Ok(Self {
                    core: MotorPdCore::new(model, drives, gains, q_d)?,
                })
            }

            baseline_common!();

            /// Motor torque at the measured state.
            pub fn compute(&mut self, s: &ElasticState<'_>) -> Result<&DVector<f64>> {
                self.core.pd(s, $theta_d, $comp)?;
                Ok(&self.core.tau)
            }
        }
    };
}

plain_baseline!(
    /// Motor PD without gravity compensation: τ = K_P(q_d − θ) − K_D θ̇ (001 slides, "PD control
    /// using only motor variables", θ_d = q_d). Regulates exactly only without gravity.
    MotorPd,
    use_theta_d = false,
    comp = Comp::Zero
);

plain_baseline!(
    /// PD with constant gravity compensation: τ = K_P(θ_d − θ) − K_D θ̇ + g(q_d),
    /// θ_d = q_d + K⁻¹g(q_d) (001 slides; intro of 000_daacad520e10b47d.txt, ref. \[7\]).
    PdConstantGravity,
    use_theta_d = true,
    comp = Comp::TargetGravity
);

/// PD with on-line gravity compensation: τ = K_P(θ_d − θ) − K_D θ̇ + g(θ̃),
/// θ̃ = θ − K⁻¹g(q_d) (001 slides; 000_daacad520e10b47d.txt ref. \[8\]).
#[derive(Debug, Clone)]
pub struct PdOnlineGravity {
    core: MotorPdCore,
    theta_tilde: DVector<f64>,
    comp: DVector<f64>,
}

impl PdOnlineGravity {
    /// Build the law towards q_d.
    pub fn new(
        model: &Model,
        drives: &ElasticDrives,
        gains: &PdGains,
        q_d: &[f64],
    ) -> Result<Self> {
        let n = model.nv();
        Ok(Self {
            core: MotorPdCore::new(model, drives, gains, q_d)?,
            theta_tilde: DVector::zeros(n),
            comp: DVector::zeros(n),
        })
    }

    baseline_common!();

    /// Motor torque at the measured state.
    pub fn compute(&mut self, s: &ElasticState<'_>) -> Result<&DVector<f64>> {
        let n = self.comp.len();
        check_input("theta", s.theta, n)?;
        for (((t, th), g), k) in self
            .theta_tilde
            .as_mut_slice()
            .iter_mut()
            .zip(s.theta)
            .zip(self.core.g_d.as_slice().iter())
            .zip(self.core.drives.stiffness().as_slice().iter())
        {
            *t = th - g / k;
        }
        let g = gravity(
            &self.core.model,
            &mut self.core.data,
            self.theta_tilde.as_slice(),
        )?;
        self.comp.copy_from(g);
        self.core.pd(s, true, Comp::Vector(&self.comp))?;
        Ok(&self.core.tau)
    }
}

/// Newton settings of [`PdQuasiStatic`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuasiStaticOptions {
    /// Maximum Newton iterations per call.
    pub max_iterations: usize,
    /// Convergence when ‖g(q̄) + K(q̄ − θ)‖∞ ≤ `tolerance` · max(1, ‖Kθ‖∞).
    pub tolerance: f64,
}

impl Default for QuasiStaticOptions {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            tolerance: 1e-12,
        }
    }
}

/// `residual` = g + K(x − θ); returns its max norm.
fn residual_of(
    residual: &mut DVector<f64>,
    g: &DVector<f64>,
    k: &DVector<f64>,
    x: &DVector<f64>,
    theta: &[f64],
) -> f64 {
    let mut norm = 0.0f64;
    for ((((r, g), k), x), th) in residual
        .as_mut_slice()
        .iter_mut()
        .zip(g.as_slice().iter())
        .zip(k.as_slice().iter())
        .zip(x.as_slice().iter())
        .zip(theta)
    {
        *r = g + k * (x - th);
        norm = norm.max(r.abs());
    }
    norm
}

/// The quasi-static link estimate q̄(θ) of the 001 slides: the solution of
/// g(q̄) + K(q̄ − θ) = 0 (the solver of [`PdQuasiStatic`], shared with the Cartesian
/// compliance law). Allocation free after construction.
#[derive(Debug, Clone)]
pub(crate) struct QuasiStaticSolver {
    model: Model,
    data: Data,
    k: DVector<f64>,
    options: QuasiStaticOptions,
    pub(crate) q_bar: DVector<f64>,
    trial: DVector<f64>,
    residual: DVector<f64>,
    step: DVector<f64>,
    jac: DMatrix<f64>,
    shifted: DMatrix<f64>,
    chol: DMatrix<f64>,
    /// `chol` holds the factor of ∂g/∂q + K at an earlier iterate (see `newton`).
    factor_valid: bool,
    /// `data.g` holds g(q̄) for the current `q_bar` (set when a solve succeeds).
    g_at_q_bar: bool,
    warm: bool,
    pub(crate) iterations: usize,
    pub(crate) last_residual: f64,
}

impl QuasiStaticSolver {
    /// A solver for `model` and the stiffness of `drives`.
    pub(crate) fn new(
        model: &Model,
        drives: &ElasticDrives,
        options: QuasiStaticOptions,
    ) -> Result<Self> {
        drives.check_model(model)?;
        let n = model.nv();
        if options.max_iterations == 0 || options.tolerance.is_nan() || options.tolerance <= 0.0 {
            return Err(CtrlError::InvalidParameter {
                what: "quasi-static Newton options".into(),
                value: options.tolerance,
                reason: "need max_iterations ≥ 1 and tolerance > 0",
            });
        }
        Ok(Self {
            model: model.clone(),
            data: Data::new(model),
            k: drives.stiffness().clone(),
            options,
            q_bar: DVector::zeros(n),
            trial: DVector::zeros(n),
            residual: DVector::zeros(n),
            step: DVector::zeros(n),
            jac: DMatrix::zeros(n, n),
            shifted: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            factor_valid: false,
            g_at_q_bar: false,
            warm: false,
            iterations: 0,
            last_residual: 0.0,
        })
    }

    /// Forget the warm start (and the factor of ∂g/∂q + K kept for chord steps).
    pub(crate) fn reset(&mut self) {
        self.warm = false;
        self.factor_valid = false;
        self.g_at_q_bar = false;
    }

    fn residual_at(&mut self, x_is_trial: bool, theta: &[f64]) -> Result<f64> {
        let x = if x_is_trial { &self.trial } else { &self.q_bar };
        let g = gravity(&self.model, &mut self.data, x.as_slice())?;
        Ok(residual_of(&mut self.residual, g, &self.k, x, theta))
    }

    /// The Newton matrix ∂g/∂q + K at `q_bar` into `jac`, and (from the same recursive pass,
    /// which yields g as well) the residual there; returns its norm.
    fn jacobian_and_residual(&mut self, theta: &[f64]) -> Result<f64> {
        let jac = gravity_jacobian(&self.model, &mut self.data, self.q_bar.as_slice())?;
        self.jac.copy_from(jac);
        for (i, k) in self.k.as_slice().iter().enumerate() {
            if let Some(d) = self.jac.get_mut((i, i)) {
                *d += k;
            }
        }
        Ok(residual_of(
            &mut self.residual,
            &self.data.g,
            &self.k,
            &self.q_bar,
            theta,
        ))
    }

    /// g(q̄) at the last solution (valid after a successful [`Self::solve`]: the residual of
    /// the accepted iterate was evaluated there, so no further gravity pass is needed).
    pub(crate) fn gravity_at_solution(&self) -> &DVector<f64> {
        &self.data.g
    }

    /// Solve g(q̄) + K(q̄ − θ) = 0 for q̄; returns the iteration count. Newton starts from the
    /// previous solution (warm start); if that fails — e.g. when K does not dominate ∂g/∂q
    /// and the tracked branch of solutions ends at a fold — it restarts from θ.
    pub(crate) fn solve(&mut self, theta: &[f64]) -> Result<usize> {
        let n = self.q_bar.len();
        check_input("theta", theta, n)?;
        let mut total = 0;
        if self.warm {
            match self.newton(theta) {
                Ok(it) => return Ok(it),
                Err(CtrlError::NoConvergence { .. } | CtrlError::Singular { .. }) => {
                    total = self.iterations;
                }
                Err(e) => return Err(e),
            }
        }
        self.q_bar.copy_from_slice(theta);
        let r = self.newton(theta);
        self.iterations += total;
        match r {
            Ok(_) => Ok(self.iterations),
            Err(e) => {
                self.warm = false;
                Err(e)
            }
        }
    }

    /// `step` = −residual, the right-hand side of a Newton or descent step.
    fn step_from_residual(&mut self) {
        for (s, r) in self
            .step
            .as_mut_slice()
            .iter_mut()
            .zip(self.residual.as_slice().iter())
        {
            *s = -r;
        }
    }

    /// `trial` = q̄ + `lambda`·`step`.
    fn set_trial(&mut self, lambda: f64) {
        for ((t, q), s) in self
            .trial
            .as_mut_slice()
            .iter_mut()
            .zip(self.q_bar.as_slice().iter())
            .zip(self.step.as_slice().iter())
        {
            *t = q + lambda * s;
        }
    }

    /// Shifted-Hessian descent step from `q_bar` into `trial` (see `newton`).
    fn descent_step(&mut self) -> Result<()> {
        let scale = self.shifted.amax().max(1.0);
        let mut mu = 1e-8 * scale;
        loop {
            self.jac.copy_from(&self.shifted);
            for i in 0..self.q_bar.len() {
                if let Some(d) = self.jac.get_mut((i, i)) {
                    *d += mu;
                }
            }
            if flex_dyn::cholesky_in_place(
                &self.jac,
                &mut self.chol,
                "shifted quasi-static Hessian",
            )
            .is_ok()
            {
                break;
            }
            mu *= 10.0;
            if mu > 1e12 * scale {
                return Err(CtrlError::Singular {
                    what: "shifted quasi-static Hessian",
                });
            }
        }
        self.step_from_residual();
        flex_dyn::cholesky_solve_in_place(&self.chol, self.step.as_mut_slice())?;
        let len = self.step.amax();
        let cap = if len > 0.5 { 0.5 / len } else { 1.0 };
        self.set_trial(cap);
        Ok(())
    }

    /// Newton from the current `q_bar`, starting with chord (simplified-Newton) steps: when
    /// `chol` holds a valid factor of ∂g/∂q + K from an earlier call — whose q̄ is close when θ
    /// moves smoothly — a step solves with that factor and costs one gravity pass instead of
    /// a Jacobian, a factorization and a gravity pass. A chord step is kept only if it at
    /// least halves the residual; the factor is used for the next step only if the step cut
    /// the residual by [`CHORD_KEEP`] (else, and after any fresh step, the iteration goes on
    /// with plain Newton steps); a rejected chord step is replaced by a Newton step at the
    /// same q̄. Convergence is tested on the residual exactly as for plain Newton.
    fn newton(&mut self, theta: &[f64]) -> Result<usize> {
        let scale = theta
            .iter()
            .zip(self.k.as_slice().iter())
            .fold(1.0f64, |m, (t, k)| m.max((t * k).abs()));
        let tol = self.options.tolerance * scale;
        // g(q̄) is still in the workspace when q̄ is the last solution: the residual for the
        // new θ then needs no gravity pass.
        let mut norm = if self.g_at_q_bar {
            let g = &self.data.g;
            residual_of(&mut self.residual, g, &self.k, &self.q_bar, theta)
        } else {
            self.residual_at(false, theta)?
        };
        self.g_at_q_bar = false;
        let mut chord = self.factor_valid;
        let mut it = 0;
        while norm > tol {
            if it >= self.options.max_iterations {
                self.iterations = it;
                self.last_residual = norm;
                return Err(CtrlError::NoConvergence {
                    iterations: it,
                    residual: norm,
                });
            }
            it += 1;
            if chord {
                self.step_from_residual();
                if flex_dyn::cholesky_solve_in_place(&self.chol, self.step.as_mut_slice()).is_ok() {
                    self.set_trial(1.0);
                    let trial_norm = self.residual_at(true, theta)?;
                    if trial_norm < CHORD_ACCEPT * norm {
                        chord = trial_norm <= CHORD_KEEP * norm;
                        norm = trial_norm;
                        self.q_bar.copy_from(&self.trial);
                        continue;
                    }
                }
            }
            // A fresh Newton step: the matrix at q̄ and, from the same recursive pass, the
            // residual there again (equal to rounding; `residual` may hold a rejected trial's).
            norm = self.jacobian_and_residual(theta)?;
            self.step_from_residual();
            self.shifted.copy_from(&self.jac);
            // Newton only where ∂g/∂q + K is positive definite (near a stable quasi-static
            // equilibrium, a local minimum of the potential); elsewhere a descent step.
            self.factor_valid =
                flex_dyn::cholesky_in_place(&self.jac, &mut self.chol, "quasi-static Jacobian")
                    .is_ok();
            let newton_ok = self.factor_valid
                && flex_dyn::cholesky_solve_in_place(&self.chol, self.step.as_mut_slice()).is_ok();
            // Backtracking: halve the step until the residual decreases.
            let mut lambda = 1.0;
            let mut improved = false;
            while newton_ok && lambda >= 1e-4 {
                self.set_trial(lambda);
                let trial_norm = self.residual_at(true, theta)?;
                if trial_norm < norm {
                    norm = trial_norm;
                    improved = true;
                    break;
                }
                lambda *= 0.5;
            }
            if !improved {
                // Newton is not applicable or stalls (near a fold of q̄(θ), where ∂g/∂q + K is
                // singular or indefinite): take a descent step of the potential U = U_g(q̄) + ½(q̄ − θ)ᵀK(q̄ − θ),
                // whose gradient is the residual, with a shifted positive-definite Hessian
                // (∂g/∂q + K + μI), length capped at 0.5 rad. This leaves the vanishing branch
                // towards a stable quasi-static equilibrium, where Newton converges again.
                // `chol` then holds the shifted factor: no chord step with it.
                self.factor_valid = false;
                self.descent_step()?;
                norm = self.residual_at(true, theta)?;
            }
            // Newton converges quadratically from here: no chord step until the next call.
            chord = false;
            self.q_bar.copy_from(&self.trial);
        }
        self.warm = true;
        // Every exit of the loop above evaluated g at the final q̄ last.
        self.g_at_q_bar = true;
        self.iterations = it;
        self.last_residual = norm;
        Ok(it)
    }
}

/// A chord step (with a factor of ∂g/∂q + K from an earlier iterate) is kept if it multiplies
/// the residual by less than this.
const CHORD_ACCEPT: f64 = 0.5;
/// The factor is used again for the next step if the chord step multiplied the residual by
/// at most this (else the next step recomputes ∂g/∂q): a stale factor is kept only while it
/// still converges about as fast as Newton does from a warm start. On the warm-started
/// 1 kHz benchmark of `quasi_static_pd` (Panda arm) this gives 2.0 iterations per call as
/// plain Newton does, at 13.5k instructions per call (callgrind) instead of 33.6k.
const CHORD_KEEP: f64 = 1e-5;

/// PD with quasi-static gravity compensation: τ = K_P(θ_d − θ) − K_D θ̇ + g(q̄(θ)), where
/// q̄(θ) solves g(q̄) + K(q̄ − θ) = 0 (001 slides, "quasi-static estimate q̄(θ)";
/// 000_daacad520e10b47d.txt ref. \[9\]) by Newton with Jacobian ∂g/∂q + K, warm-started from the
/// previous solution (the first call starts from θ), with backtracking on the residual, and
/// shifted-Hessian descent steps on the potential where ∂g/∂q + K is not positive definite
/// (when K does not dominate ∂g/∂q, q̄(θ) is multivalued; the iteration then settles on a
/// stable branch, a local minimum of U_g(q̄) + ½(q̄ − θ)ᵀK(q̄ − θ)).
/// Non-convergence within the iteration bound → [`CtrlError::NoConvergence`].
#[derive(Debug, Clone)]
pub struct PdQuasiStatic {
    core: MotorPdCore,
    solver: QuasiStaticSolver,
    comp: DVector<f64>,
}

impl PdQuasiStatic {
    /// Build the law towards q_d with default Newton options.
    pub fn new(
        model: &Model,
        drives: &ElasticDrives,
        gains: &PdGains,
        q_d: &[f64],
    ) -> Result<Self> {
        Self::with_options(model, drives, gains, q_d, QuasiStaticOptions::default())
    }

    /// Build the law with explicit Newton options.
    pub fn with_options(
        model: &Model,
        drives: &ElasticDrives,
        gains: &PdGains,
        q_d: &[f64],
        options: QuasiStaticOptions,
    ) -> Result<Self> {
        let core = MotorPdCore::new(model, drives, gains, q_d)?;
        Ok(Self {
            solver: QuasiStaticSolver::new(model, drives, options)?,
            comp: DVector::zeros(model.nv()),
            core,
        })
    }

    baseline_common!();

    /// Forget the warm start (the next call starts from θ).
    pub fn reset(&mut self) {
        self.solver.reset();
    }

    /// Newton iterations of the last call.
    pub fn iterations(&self) -> usize {
        self.solver.iterations
    }

    /// Final residual ‖g(q̄) + K(q̄ − θ)‖∞ of the last call.
    pub fn residual(&self) -> f64 {
        self.solver.last_residual
    }

    /// q̄(θ) of the last call.
    pub fn quasi_static_position(&self) -> &DVector<f64> {
        &self.solver.q_bar
    }

    /// Solve g(q̄) + K(q̄ − θ) = 0 for q̄; returns the iteration count. Newton starts from the
    /// previous solution (warm start); if that fails — e.g. when K does not dominate ∂g/∂q
    /// and the tracked branch of solutions ends at a fold — it restarts from θ.
    pub fn solve_quasi_static(&mut self, theta: &[f64]) -> Result<usize> {
        self.solver.solve(theta)
    }

    /// Motor torque at the measured state.
    pub fn compute(&mut self, s: &ElasticState<'_>) -> Result<&DVector<f64>> {
        s.check(self.solver.q_bar.len())?;
        self.solver.solve(s.theta)?;
        self.comp.copy_from(self.solver.gravity_at_solution());
        self.core.pd(s, true, Comp::Vector(&self.comp))?;
        Ok(&self.core.tau)
    }
}
