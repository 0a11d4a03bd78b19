//! Trajectory tracking with spring damping (001 slides, 001_531fe8eb57572bd9.txt, "Presence
//! of dissipative terms" and "Linear control"):
//!
//! - [`DampedFeedforward`] — the nominal motor trajectory θ_d, θ̇_d, θ̈_d, the nominal torque
//!   τ_d and the nominal joint torque τ_J,d = K(θ_d − q_d) along q_d(t) for drives with spring
//!   damping D ≥ 0, where θ_d is the state of the internal dynamics;
//! - [`TorqueTracking`] — the second linear-control law of the slides,
//!   τ = τ_d + K_P,θ(θ_d − θ) + K_D,θ(θ̇_d − θ̇) + K_P,J(τ_J,d − τ_J) + K_D,J(τ̇_J,d − τ̇_J).
//!
//! # The internal dynamics (slides, "Presence of dissipative terms")
//!
//! With the spring damping D of the reduced model (module [`crate::elastic::drives`]), the
//! link equation along q_d(t) no longer fixes θ_d algebraically:
//!
//! ```text
//! M(q_d)q̈_d + n(q_d, q̇_d) + (D + F_q)q̇_d + K q_d = D θ̇_d + K θ_d          (link equation)
//!     y_d := τ_rnea(q_d, q̇_d, q̈_d) + (D + F_q)q̇_d + K q_d
//!     D θ̇_d + K θ_d = y_d(t),   D θ̈_d + K θ̇_d = w_d := ẏ_d = τ̇_rnea + (D + F_q)q̈_d + K q̇_d
//! τ_d = M(q_d)q̈_d + n(q_d, q̇_d) + F_q q̇_d + B θ̈_d + F_θ θ̇_d                  (nominal torque)
//! ```
//!
//! θ_d is the state of a first-order, asymptotically stable linear system per joint (pole
//! −K/D) forced by y_d(t), "to be solved for given initial condition"; q_d needs only a
//! continuously differentiable acceleration (y_d and ẏ_d need q_d … q_d⁽³⁾). Then
//! θ̇_d = (y_d − Kθ_d)/D and θ̈_d = (w_d − Kθ̇_d)/D. Joints with D = 0 are algebraic: for them
//! the formulas of [`Feedforward`](crate::elastic::Feedforward) are used unchanged (they need
//! q_d⁽⁴⁾), so with D = 0 on every joint [`DampedFeedforward`] returns bit for bit what
//! `Feedforward` returns.
//!
//! # The integrator
//!
//! The same equation written for the joint deflection φ_d = θ_d − q_d is the link equation
//! itself, D φ̇_d + K φ_d = z_d(t) with z_d := y_d − D q̇_d − K q_d = τ_rnea + F_q q̇_d (the
//! torque the links need), and its solution splits as
//! φ_d = K⁻¹(z_d − (D/K)ż_d) + δ, the first-order slow manifold plus a deviation δ, so that
//!
//! ```text
//! θ_d = q_d + K⁻¹(z_d − (D/K)ż_d) + δ,   θ̇_d = q̇_d + K⁻¹ż_d − aδ,   θ̈_d = q̈_d + a²δ,
//! a = K/D,   τ_J,d = Kφ_d,   τ̇_J,d = ż_d − Kaδ.
//! ```
//!
//! [`DampedFeedforward`] keeps an anchor (t_a, δ(t_a), z_d(t_a), ż_d(t_a)) per joint. A call
//! at t represents the forcing over [t_a, t] by the cubic Hermite interpolant p(s) of
//! (z_d, ż_d) at both ends and takes the *exact* solution of D φ̇ + K φ = p(s), h = t − t_a —
//! the polynomial particular solution φ_p = K⁻¹[p − (D/K)p′ + (D/K)²p″ − (D/K)³p‴] plus the
//! decayed homogeneous part e^{−ah}(φ(0) − φ_p(0)) — in its deviation form
//!
//! ```text
//! δ(h) = e^{−x}δ(0) + K⁻¹[G₀(x)·(z_t − z_a − h·ż_a) + (D/K)·G₁(x)·(ż_t − ż_a)],   x = a·h,
//! E₁ = (1 − e^{−x})/x,  E₂ = (x − 1 + e^{−x})/x²,
//! G₀ = 6(E₁ − 2E₂)/x,  G₁ = 6E₂ − 2E₁                     (→ −1 and 1 as x → 0)
//! ```
//!
//! (for |x| → ∞ it tends to φ_p(h) − K⁻¹(z_t − (D/K)ż_t); for x → 0 to δ(0) minus the change
//! of the slow manifold). The functions are taken in closed form (`exp_m1`) for |x| ≥ 1 and as
//! their Taylor series (terms (−x)ᵏ/(k+1)!, (−x)ᵏ/(k+2)!, 6(k+1)(−x)ᵏ/(k+3)!, summed until a
//! term is below 1e-17 of the sum, at most 30) for |x| < 1, where the closed form would
//! cancel. Nothing is divided by h, and z_d, ż_d enter only through the small differences
//! z_t − z_a − hż_a = O(h²) and ż_t − ż_a = O(h): δ is stored to the precision of δ (≪ that of θ_d), so θ̇_d and θ̈_d
//! carry no cancellation error. (Integrating θ_d itself and forming θ̈_d = (w_d − Kθ̇_d)/D
//! turns the rounding of θ_d at every re-anchoring into a motor-velocity kick of
//! a·ulp(θ_d)/2; open loop on an arm that is unstable along the reference these kicks grew
//! to 8e-8 rad in 3 s on the Panda arm, against 4e-11 rad without spring damping.)
//!
//! The only approximation is the forcing's interpolation (error ≤ h⁴·max|z_d⁽⁴⁾|/384, of the
//! link torque z_d only: the K q_d part of y_d is exact): a step is exact for a z_d that is a
//! cubic in t, and for the short gaps of a control loop (h = 50 µs … 1 ms) accurate to
//! rounding for smooth references. Forward in time the step is unconditionally stable
//! (0 < e^{−x} ≤ 1 and |G₀|, |G₁| ≤ 1 for any h ≥ 0). Backward (h < 0) it is the exact
//! backward solution, which amplifies the deviation from the slow manifold by e^{a|h|} —
//! harmless for the short backward jumps of a simulator; a jump back by more than 36 time
//! constants D/K (amplification > e³⁶ ≈ 4e15, where rounding would dominate) is refused with
//! an error (call `reset` before going back in time).
//!
//! # Calling convention
//!
//! [`DampedFeedforward`] is a *dynamic* law: call it at the control instants, in any order
//! (RK4 stage times t, t + h/2, t + h/2, t + h in continuous simulation, once per period when
//! sampled); each call integrates from the previous call's time to its own and re-anchors
//! there. Repeated calls at the same time return the same θ_d. The first call after
//! construction or [`DampedFeedforward::reset`] starts the internal dynamics at
//! θ_d(t₀) = the value given with [`DampedFeedforward::set_initial_motor_position`], or by
//! default at θ_d(t₀) = K⁻¹(y_d(t₀) − D·ẏ_d(t₀)/K), the slow manifold to first order (the
//! rest state θ̇_d = 0 for a reference that starts at rest; δ(t₀) = −(D/K)²q̈_d(t₀)).
//! [`DampedFeedforward::initial_motor_state`] gives (θ_d(t₀), θ̇_d(t₀)) without changing the
//! law, so that a simulation can start the plant on the nominal trajectory.

use alloc::format;

#[cfg(not(feature = "std"))]
use num_traits::Float;

use flex_dyn::{Data, HighOrderOptions, Model, rnea_derivatives_with};
use nalgebra::DVector;

use crate::check::{check_input, check_output, getters, izip};
use crate::elastic::drives::ElasticDrives;
use crate::elastic::gains::PdGains;
use crate::elastic::shaping::TorqueSensorState;
use crate::elastic::state::{ElasticRobot, ElasticState};
use crate::elastic::tracking::Reference;
use crate::error::{CtrlError, Result};

/// The longest backward jump, in time constants D/K of the internal dynamics: e^{36} ≈ 4e15,
/// beyond which the rounding of the slow-manifold deviation would dominate (module docs).
const MAX_BACKWARD_TIME_CONSTANTS: f64 = 36.0;

/// A Taylor term below this fraction of the sum ends the series (module docs).
const TAYLOR_TOLERANCE: f64 = 1e-17;
/// At most this many Taylor terms (|x| < 1: the 30th is below 1/30! ≈ 4e-33).
const TAYLOR_MAX_TERMS: usize = 30;

/// (e^{−x}, 1 − e^{−x}, G₀(x), G₁(x)) of the module docs, from E₁ = (1 − e^{−x})/x and
/// E₂ = (x − 1 + e^{−x})/x²: G₀ = 6(E₁ − 2E₂)/x, G₁ = 6E₂ − 2E₁ — closed form for |x| ≥ 1,
/// Taylor series for |x| < 1 (no cancellation in either).
fn decay_functions(x: f64) -> [f64; 4] {
    let decay = (-x).exp();
    if x.abs() >= 1.0 {
        let e = -(-x).exp_m1();
        let x2 = x * x;
        let (e1, e2) = (e / x, (x - e) / x2);
        let g0 = 6.0 * (e * (x + 2.0) - 2.0 * x) / (x2 * x);
        return [decay, e, g0, 6.0 * e2 - 2.0 * e1];
    }
    // E₁ = Σ (−x)ᵏ/(k+1)!, E₂ = Σ (−x)ᵏ/(k+2)!, G₀ = −Σ 6(k+1)(−x)ᵏ/(k+3)!, k ≥ 0.
    let (mut e1, mut e2, mut g0) = (1.0, 0.5, -1.0);
    let mut power = 1.0; // (−x)ᵏ/(k+1)!
    for k in 1..TAYLOR_MAX_TERMS {
        let k = k as f64;
        power *= -x / (k + 1.0);
        let t2 = power / (k + 2.0);
        e1 += power;
        e2 += t2;
        g0 -= 6.0 * (k + 1.0) * t2 / (k + 3.0);
        if power.abs() <= TAYLOR_TOLERANCE * e1.abs() {
            break;
        }
    }
    [decay, x * e1, g0, 6.0 * e2 - 2.0 * e1]
}

/// δ(t_a + h) of one joint (module docs, "The integrator"): the exact deviation from the
/// first-order slow manifold of D φ̇ + K φ = p(s), p the cubic Hermite interpolant of
/// (z, ż) = `start` at s = 0 and `end` at s = h, from δ(t_a) = `delta0`; `a` = K/D, `h` of
/// either sign.
fn deviation_step(a: f64, k: f64, delta0: f64, h: f64, start: (f64, f64), end: (f64, f64)) -> f64 {
    if h == 0.0 {
        return delta0;
    }
    let ((z0, w0), (z1, w1)) = (start, end);
    let x = a * h;
    let [decay, lost, g0, g1] = decay_functions(x);
    let forced = (g0 * ((z1 - z0) - h * w0) + g1 * (w1 - w0) / a) / k;
    if x.abs() < 1.0 {
        // δ(0) plus a small increment: its rounding is relative to the increment.
        delta0 + (forced - lost * delta0)
    } else {
        decay * delta0 + forced
    }
}

/// The nominal motor trajectory along q_d(t) for drives with spring damping D ≥ 0 (001
/// slides, "Presence of dissipative terms"): θ_d from the internal dynamics
/// D θ̇_d + K θ_d = y_d(t), then θ̇_d, θ̈_d, τ_d and τ_J,d (module docs: formulas, integrator,
/// calling convention). Joints with D = 0 use the algebraic formulas of
/// [`Feedforward`](crate::elastic::Feedforward), bit for bit.
///
/// A dynamic law: [`DampedFeedforward::compute`] takes the time and integrates from the
/// previous call; [`DampedFeedforward::reset`] forgets.
#[derive(Debug, Clone)]
pub struct DampedFeedforward {
    robot: ElasticRobot,
    data: Data,
    /// Some joint has D = 0 (its θ̇_d needs τ̈_rnea, hence q_d⁽⁴⁾).
    algebraic: bool,
    /// t_a of the anchor; `None` after construction or `reset`.
    anchor: Option<f64>,
    anchor_delta: DVector<f64>,
    anchor_z: DVector<f64>,
    anchor_dz: DVector<f64>,
    /// θ_d(t₀) of the first call, if `has_initial` (the user gave one).
    initial: DVector<f64>,
    has_initial: bool,
    /// δ, z_d and ż_d of the last evaluation (module docs).
    delta: DVector<f64>,
    z: DVector<f64>,
    dz: DVector<f64>,
    tau_d: DVector<f64>,
    theta_d: DVector<f64>,
    dtheta_d: DVector<f64>,
    ddtheta_d: DVector<f64>,
    tau_j: DVector<f64>,
    dtau_j: DVector<f64>,
}

/// The outputs of [`DampedFeedforward::compute`] (001 slides, "Presence of dissipative
/// terms", "Linear control").
#[derive(Debug, Clone, Copy)]
pub struct DampedFeedforwardOutput<'a> {
    /// Nominal motor torque τ_d.
    pub tau: &'a DVector<f64>,
    /// Nominal motor position θ_d (the state of the internal dynamics).
    pub theta: &'a DVector<f64>,
    /// Nominal motor velocity θ̇_d = (y_d − Kθ_d)/D.
    pub dtheta: &'a DVector<f64>,
    /// Nominal motor acceleration θ̈_d = (ẏ_d − Kθ̇_d)/D.
    pub ddtheta: &'a DVector<f64>,
    /// Nominal joint torque τ_J,d = K(θ_d − q_d).
    pub tau_j: &'a DVector<f64>,
    /// Its rate τ̇_J,d = K(θ̇_d − q̇_d).
    pub dtau_j: &'a DVector<f64>,
}

impl DampedFeedforward {
    /// Build the feedforward for `model` with `drives` (any spring damping D ≥ 0).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] unless there is one drive per joint.
    pub fn new(model: &Model, drives: &ElasticDrives) -> Result<Self> {
        let robot = ElasticRobot::new(model, drives)?;
        let n = model.nv();
        let z = || DVector::zeros(n);
        Ok(Self {
            algebraic: drives.spring_damping().iter().any(|d| *d == 0.0),
            robot,
            data: Data::new(model),
            anchor: None,
            anchor_delta: z(),
            anchor_z: z(),
            anchor_dz: z(),
            initial: z(),
            has_initial: false,
            delta: z(),
            z: z(),
            dz: z(),
            tau_d: z(),
            theta_d: z(),
            dtheta_d: z(),
            ddtheta_d: z(),
            tau_j: z(),
            dtau_j: z(),
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.tau_d.len()
    }

    /// Whether the feedforward has internal dynamics (some joint has D ≠ 0): then its output
    /// depends on the time and on the previous calls.
    pub fn is_dynamic(&self) -> bool {
        self.robot.drives.has_spring_damping()
    }

    /// The drives it was built with.
    pub fn drives(&self) -> &ElasticDrives {
        &self.robot.drives
    }

    /// τ_d, θ_d, θ̇_d, θ̈_d, τ_J,d, τ̇_J,d at time `t` for the reference sample `r` at `t`:
    /// integrates the internal dynamics from the previous call (or starts them, module docs)
    /// and re-anchors at `t`. Allocation free.
    ///
    /// # Errors
    /// [`CtrlError::NonFinite`] for a non-finite `t` or reference, or if an output would not
    /// be finite; [`CtrlError::InvalidParameter`] for a jump back in time by more than 36
    /// time constants D/K (module docs); [`CtrlError::DimensionMismatch`]. On error the
    /// anchor is unchanged.
    pub fn compute(&mut self, t: f64, r: &Reference<'_>) -> Result<DampedFeedforwardOutput<'_>> {
        self.evaluate(t, r)?;
        self.anchor = Some(t);
        self.anchor_delta.copy_from(&self.delta);
        self.anchor_z.copy_from(&self.z);
        self.anchor_dz.copy_from(&self.dz);
        Ok(self.output())
    }

    /// (θ_d(t₀), θ̇_d(t₀)): what [`DampedFeedforward::compute`] at (`t0`, `r`) would return,
    /// without changing the law's memory — after construction or
    /// [`DampedFeedforward::reset`] the start of the internal dynamics (module docs),
    /// otherwise the state integrated from the anchor. Start a simulated plant at
    /// (q_d(t₀), θ_d(t₀), q̇_d(t₀), θ̇_d(t₀)) to put it on the nominal trajectory. Overwrites
    /// the outputs of the last call.
    ///
    /// # Errors
    /// As [`DampedFeedforward::compute`].
    pub fn initial_motor_state(
        &mut self,
        t0: f64,
        r: &Reference<'_>,
    ) -> Result<(&DVector<f64>, &DVector<f64>)> {
        self.evaluate(t0, r)?;
        Ok((&self.theta_d, &self.dtheta_d))
    }

    /// Start the internal dynamics at θ_d(t₀) = `theta0` (size n, finite; only the entries of
    /// joints with D ≠ 0 are used) at the first call after construction or
    /// [`DampedFeedforward::reset`] — this one and every later one, until
    /// [`DampedFeedforward::clear_initial_motor_position`]. A call while anchored does not
    /// restart the integration: call [`DampedFeedforward::reset`] for that.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`].
    pub fn set_initial_motor_position(&mut self, theta0: &[f64]) -> Result<()> {
        check_input("initial motor position theta_d(t0)", theta0, self.nv())?;
        self.initial.copy_from_slice(theta0);
        self.has_initial = true;
        Ok(())
    }

    /// Back to the default start θ_d(t₀) = K⁻¹(y_d(t₀) − D·ẏ_d(t₀)/K) (module docs).
    pub fn clear_initial_motor_position(&mut self) {
        self.has_initial = false;
    }

    /// Forget the anchor: the next call starts the internal dynamics again (module docs).
    pub fn reset(&mut self) {
        self.anchor = None;
    }

    /// The time of the last call (the anchor), `None` after construction or `reset`.
    pub fn anchor_time(&self) -> Option<f64> {
        self.anchor
    }

    getters! {
        /// τ_d of the last call.
        pub fn nominal_torque -> DVector<f64> = tau_d;
        /// θ_d of the last call.
        pub fn motor_position -> DVector<f64> = theta_d;
        /// θ̇_d of the last call.
        pub fn motor_velocity -> DVector<f64> = dtheta_d;
        /// θ̈_d of the last call.
        pub fn motor_acceleration -> DVector<f64> = ddtheta_d;
        /// τ_J,d = K(θ_d − q_d) of the last call.
        pub fn joint_torque -> DVector<f64> = tau_j;
        /// τ̇_J,d = K(θ̇_d − q̇_d) of the last call.
        pub fn joint_torque_rate -> DVector<f64> = dtau_j;
    }

    fn output(&self) -> DampedFeedforwardOutput<'_> {
        DampedFeedforwardOutput {
            tau: &self.tau_d,
            theta: &self.theta_d,
            dtheta: &self.dtheta_d,
            ddtheta: &self.ddtheta_d,
            tau_j: &self.tau_j,
            dtau_j: &self.dtau_j,
        }
    }

    /// The outputs at (`t`, `r`) and δ, z_d, ż_d into the buffers; the anchor is not touched.
    fn evaluate(&mut self, t: f64, r: &Reference<'_>) -> Result<()> {
        if !t.is_finite() {
            return Err(CtrlError::NonFinite { what: "time t" });
        }
        let model = &self.robot.model;
        r.check(model.nv())?;
        let d = rnea_derivatives_with(
            model,
            &mut self.data,
            r.q,
            r.dq,
            r.ddq,
            r.d3q,
            Some(r.d4q),
            HighOrderOptions {
                gravity: true,
                second_derivative: self.algebraic,
            },
        )?;
        let dr = &self.robot.drives;
        let gap = self.anchor.map(|ta| t - ta);
        let has_initial = self.has_initial;
        for (
            (out_tau, out_th, out_w, out_a, out_tj, out_dtj),
            (out_delta, out_z, out_dz),
            (b, k, d_q, d_th, ds),
            (q, dq, ddq, d3q),
            (tau, dtau, ddtau),
            (delta_a, z_a, dz_a, th_0),
        ) in izip!(
            izip!(
                self.tau_d.as_mut_slice().iter_mut(),
                self.theta_d.as_mut_slice().iter_mut(),
                self.dtheta_d.as_mut_slice().iter_mut(),
                self.ddtheta_d.as_mut_slice().iter_mut(),
                self.tau_j.as_mut_slice().iter_mut(),
                self.dtau_j.as_mut_slice().iter_mut()
            ),
            izip!(
                self.delta.as_mut_slice().iter_mut(),
                self.z.as_mut_slice().iter_mut(),
                self.dz.as_mut_slice().iter_mut()
            ),
            izip!(
                dr.motor_inertia().as_slice().iter(),
                dr.stiffness().as_slice().iter(),
                dr.link_damping().as_slice().iter(),
                dr.motor_damping().as_slice().iter(),
                dr.spring_damping().as_slice().iter()
            ),
            izip!(r.q, r.dq, r.ddq, r.d3q),
            izip!(
                d.tau.as_slice().iter(),
                d.dtau.as_slice().iter(),
                d.ddtau.as_slice().iter()
            ),
            izip!(
                self.anchor_delta.as_slice().iter(),
                self.anchor_z.as_slice().iter(),
                self.anchor_dz.as_slice().iter(),
                self.initial.as_slice().iter()
            ),
        ) {
            // The link torque along q_d: D φ̇_d + K φ_d = z_d, φ_d = θ_d − q_d.
            let z = tau + d_q * dq;
            let dz = dtau + d_q * ddq;
            (*out_z, *out_dz) = (z, dz);
            if *ds == 0.0 {
                // Algebraic (Feedforward, term for term).
                *out_th = q + z / k;
                *out_w = dq + (dtau + d_q * ddq) / k;
                *out_tau = tau + d_q * dq + d_th * *out_w + b * ddq + b / k * (ddtau + d_q * d3q);
                *out_a = ddq + (ddtau + d_q * d3q) / k;
                *out_tj = k * (*out_th - q);
                *out_dtj = k * (*out_w - dq);
                *out_delta = 0.0;
                continue;
            }
            let a = k / ds;
            let manifold = (z - dz / a) / k;
            let delta = match gap {
                Some(h) if a * h < -MAX_BACKWARD_TIME_CONSTANTS => {
                    return Err(CtrlError::InvalidParameter {
                        what: format!("time t = {t} (the last call was at {})", t - h),
                        value: a * h,
                        reason: "a backward jump of more than 36 time constants D/K of the \
                                 internal dynamics (it would amplify rounding by more than \
                                 e^36): reset() before going back in time",
                    });
                }
                Some(h) => deviation_step(a, *k, *delta_a, h, (*z_a, *dz_a), (z, dz)),
                None if has_initial => (th_0 - q) - manifold,
                // θ_d(t₀) = K⁻¹(y_d − (D/K)ẏ_d) (module docs).
                None => -ddq / (a * a),
            };
            *out_delta = delta;
            let phi = manifold + delta;
            let dphi = dz / k - a * delta;
            let a_delta = a * a * delta;
            *out_th = q + phi;
            *out_w = dq + dphi;
            *out_a = ddq + a_delta;
            *out_tj = k * phi;
            *out_dtj = dz - k * a * delta;
            *out_tau = tau + d_q * dq + b * *out_a + d_th * *out_w;
        }
        check_output("damped feedforward torque", &self.tau_d)?;
        check_output("damped feedforward motor position", &self.theta_d)?;
        check_output("damped feedforward motor velocity", &self.dtheta_d)?;
        check_output("damped feedforward motor acceleration", &self.ddtheta_d)?;
        check_output("damped feedforward joint torque", &self.tau_j)?;
        check_output("damped feedforward joint torque rate", &self.dtau_j)?;
        check_output("internal dynamics deviation", &self.delta)?;
        Ok(())
    }
}

/// Feedforward plus motor and joint-torque PD on the trajectory errors (001 slides, "Linear
/// control", second form):
///
/// ```text
/// τ = τ_d + K_P,θ(θ_d − θ) + K_D,θ(θ̇_d − θ̇) + K_P,J(τ_J,d − τ_J) + K_D,J(τ̇_J,d − τ̇_J)
/// ```
///
/// with τ_d, θ_d, θ̇_d, τ_J,d = K(θ_d − q_d), τ̇_J,d = K(θ̇_d − q̇_d) from a
/// [`DampedFeedforward`] (any spring damping D ≥ 0) and τ_J = K(θ − q), τ̇_J = K(θ̇ − q̇) from
/// the measured state with the law's K. Like its feedforward it is a dynamic law: call
/// [`TorqueTracking::compute`] at the control instants; [`TorqueTracking::reset`] forgets.
#[derive(Debug, Clone)]
pub struct TorqueTracking {
    ff: DampedFeedforward,
    motor: PdGains,
    torque: PdGains,
    k: DVector<f64>,
    tau: DVector<f64>,
    tau_j: DVector<f64>,
    dtau_j: DVector<f64>,
}

impl TorqueTracking {
    /// Build the law: `motor` = (K_P,θ, K_D,θ), `torque` = (K_P,J, K_D,J).
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`] for drives or gains not of size n.
    pub fn new(
        model: &Model,
        drives: &ElasticDrives,
        motor: &PdGains,
        torque: &PdGains,
    ) -> Result<Self> {
        let n = model.nv();
        motor.check(n)?;
        torque.check(n)?;
        let ff = DampedFeedforward::new(model, drives)?;
        Ok(Self {
            k: drives.stiffness().clone(),
            ff,
            motor: motor.clone(),
            torque: torque.clone(),
            tau: DVector::zeros(n),
            tau_j: DVector::zeros(n),
            dtau_j: DVector::zeros(n),
        })
    }

    /// Number of joints.
    pub fn nv(&self) -> usize {
        self.tau.len()
    }

    /// Motor torque at time `t` for the measured state `s` and the reference sample `r` at
    /// `t` (the feedforward integrates its internal dynamics to `t`). Allocation free.
    ///
    /// # Errors
    /// [`CtrlError::DimensionMismatch`], [`CtrlError::NonFinite`] (inputs, or a non-finite
    /// torque).
    pub fn compute(
        &mut self,
        t: f64,
        s: &ElasticState<'_>,
        r: &Reference<'_>,
    ) -> Result<&DVector<f64>> {
        s.check(self.nv())?;
        for ((tj, dtj), (k, (q, th, dq, w))) in self
            .tau_j
            .as_mut_slice()
            .iter_mut()
            .zip(self.dtau_j.as_mut_slice().iter_mut())
            .zip(
                self.k
                    .as_slice()
                    .iter()
                    .zip(izip!(s.q, s.theta, s.dq, s.dtheta)),
            )
        {
            *tj = k * (th - q);
            *dtj = k * (w - dq);
        }
        self.law_torque(t, s.theta, s.dtheta, r)
    }

    /// The same law from a joint-torque sensor instead of a link encoder: the measured motor
    /// position and velocity and the measured τ_J, τ̇_J (the law needs no q). With a sensor
    /// the torque loop acts on the true joint torque, whereas [`Self::compute`] forms
    /// τ_J = K(θ − q) with the law's own K.
    ///
    /// # Errors
    /// Non-finite or mis-sized inputs (naming them), a feedforward error, or a non-finite
    /// torque.
    pub fn compute_with_torque(
        &mut self,
        t: f64,
        m: &TorqueSensorState<'_>,
        r: &Reference<'_>,
    ) -> Result<&DVector<f64>> {
        m.check(self.nv())?;
        self.tau_j.copy_from_slice(m.tau_j);
        self.dtau_j.copy_from_slice(m.dtau_j);
        self.law_torque(t, m.theta, m.dtheta, r)
    }

    /// τ from the motor state and the joint torque in `tau_j`, `dtau_j` (checked inputs).
    fn law_torque(
        &mut self,
        t: f64,
        theta: &[f64],
        dtheta: &[f64],
        r: &Reference<'_>,
    ) -> Result<&DVector<f64>> {
        let out = self.ff.compute(t, r)?;
        for (out_tau, (tau_d, th_d, w_d, tj_d, dtj_d), (th, w, tj, dtj), (kp, kd, kpj, kdj)) in izip!(
            self.tau.as_mut_slice().iter_mut(),
            izip!(
                out.tau.as_slice().iter(),
                out.theta.as_slice().iter(),
                out.dtheta.as_slice().iter(),
                out.tau_j.as_slice().iter(),
                out.dtau_j.as_slice().iter()
            ),
            izip!(
                theta,
                dtheta,
                self.tau_j.as_slice().iter(),
                self.dtau_j.as_slice().iter()
            ),
            izip!(
                self.motor.kp().as_slice().iter(),
                self.motor.kd().as_slice().iter(),
                self.torque.kp().as_slice().iter(),
                self.torque.kd().as_slice().iter()
            ),
        ) {
            *out_tau =
                tau_d + kp * (th_d - th) + kd * (w_d - w) + kpj * (tj_d - tj) + kdj * (dtj_d - dtj);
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

    /// τ_J,d = K(θ_d − q_d) of the last call.
    pub fn desired_joint_torque(&self) -> &DVector<f64> {
        self.ff.joint_torque()
    }

    /// τ̇_J,d of the last call.
    pub fn desired_joint_torque_rate(&self) -> &DVector<f64> {
        self.ff.joint_torque_rate()
    }

    getters! {
        /// τ_J = K(θ − q) of the state of the last call (the law's K).
        pub fn joint_torque -> DVector<f64> = tau_j;
        /// τ̇_J = K(θ̇ − q̇) of the state of the last call.
        pub fn joint_torque_rate -> DVector<f64> = dtau_j;
    }
}
