//! Antagonistic variable-stiffness devices in (p, s) coordinates (slides
//! 002_9580e003c46fd393.txt, "Application to Antagonistic Variable Stiffness Devices" and
//! "Actual Variable Stiffness Joint Implementations").
//!
//! With the two motor positions θ_α, θ_β of one joint, the slides introduce
//! p = (θ_α − θ_β)/2 (position of the generalized joint actuator) and s = θ_α + θ_β (state of
//! the virtual stiffness actuator), τ = τ_α − τ_β and τ_k = τ_α + τ_β, and write the model as
//!
//! ```text
//! M(q) q̈ + N(q, q̇) + F(s) g(q − p) = 0
//! 2B p̈ + F(s) g(p − q)             = τ
//!  B s̈ + h(q − p, s)                = τ_k
//! ```
//!
//! with F(s) = f(s) the generalized joint stiffness, g strictly increasing (generalized
//! displacement) and h(0, 0) = 0 the load on the stiffness actuator. The link receives the
//! elastic torque F(s) g(q − p), and the joint stiffness is
//! k = ∂(F(s) g(q − p))/∂q = F(s) g′(q − p).
//!
//! A device is written once, generically over [`Real`], by implementing
//! [`DeviceFunctions`]; the blanket implementation of [`AntagonisticDevice`] returns the
//! values and the derivatives a feedback-linearization law needs (f, f′, f″, f‴;
//! g, g′, g″, g‴; h, ∂h/∂(q − p), ∂h/∂s) via [`Jet`] evaluation.
//!
//! The three characteristics of the slides are provided: [`PalliExponential`],
//! [`MiglioreQuadratic`], [`VsaCubicPolynomial`]. **The slides give no numerical
//! coefficients**; the `Default` values of these types are plausible, dimensionally
//! consistent choices of ours (SI: N·m, rad) for tests and examples, not data of the cited
//! devices.

use crate::check::check_param;
use crate::error::{CtrlError, Result};
use crate::jet::{Jet, Real};

/// (p, s) = ((θ_α − θ_β)/2, θ_α + θ_β) from the two motor positions (002 slides,
/// "Application to Antagonistic Variable Stiffness Devices").
#[must_use]
pub fn ps_from_motors(theta_alpha: f64, theta_beta: f64) -> (f64, f64) {
    (0.5 * (theta_alpha - theta_beta), theta_alpha + theta_beta)
}

/// (θ_α, θ_β) = (p + s/2, s/2 − p), the inverse of [`ps_from_motors`].
#[must_use]
pub fn motors_from_ps(p: f64, s: f64) -> (f64, f64) {
    (p + 0.5 * s, 0.5 * s - p)
}

/// (τ_α, τ_β) = ((τ_k + τ)/2, (τ_k − τ)/2) from τ = τ_α − τ_β and τ_k = τ_α + τ_β
/// (002 slides, "Application to Antagonistic Variable Stiffness Devices").
#[must_use]
pub fn motor_torques(tau: f64, tau_k: f64) -> (f64, f64) {
    (0.5 * (tau_k + tau), 0.5 * (tau_k - tau))
}

/// The three functions that define an antagonistic device in (p, s) coordinates (002
/// slides), written once generically over [`Real`]:
/// f(s) (generalized stiffness F(s)), g(δ) (generalized displacement, δ = q − p, strictly
/// increasing) and h(δ, s) (stiffness-actuator load, h(0, 0) = 0).
///
/// ```
/// use flex_ctrl::jet::Real;
/// use flex_ctrl::variable_stiffness::devices::{AntagonisticDevice, DeviceFunctions};
///
/// /// f = e^{s}, g = δ, h = s² (a toy device).
/// struct Toy;
/// impl DeviceFunctions for Toy {
///     const NAME: &'static str = "toy";
///     fn f<T: Real>(&self, s: T) -> T { s.exp() }
///     fn g<T: Real>(&self, delta: T) -> T { delta }
///     fn h<T: Real>(&self, _delta: T, s: T) -> T { s * s }
/// }
/// let e = Toy.eval(0.1, 0.0, 0.0)?;
/// assert!((e.torque - 0.1).abs() < 1e-15);    // F(s) g(q − p)
/// assert!((e.stiffness - 1.0).abs() < 1e-15); // F(s) g′(q − p)
/// assert!((e.df - 1.0).abs() < 1e-15);        // f′(s), obtained automatically
/// # Ok::<(), flex_ctrl::CtrlError>(())
/// ```
pub trait DeviceFunctions {
    /// Name of the device (for error messages).
    const NAME: &'static str;
    /// Generalized joint stiffness f(s) = F(s).
    fn f<T: Real>(&self, s: T) -> T;
    /// Generalized joint displacement g(δ), δ = q − p.
    fn g<T: Real>(&self, delta: T) -> T;
    /// Load of the stiffness actuator h(δ, s), with h(0, 0) = 0.
    fn h<T: Real>(&self, delta: T, s: T) -> T;
}

/// The values and derivatives of an antagonistic device at one (δ = q − p, s) (002 slides,
/// "Actual Variable Stiffness Joint Implementations").
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct DeviceEval {
    /// δ = q − p.
    pub delta: f64,
    /// s = θ_α + θ_β.
    pub s: f64,
    /// f(s).
    pub f: f64,
    /// f′(s).
    pub df: f64,
    /// f″(s).
    pub ddf: f64,
    /// f‴(s).
    pub dddf: f64,
    /// g(δ).
    pub g: f64,
    /// g′(δ).
    pub dg: f64,
    /// g″(δ).
    pub ddg: f64,
    /// g‴(δ) (needed by k̈, see [`DeviceEval::stiffness_acceleration`]).
    pub dddg: f64,
    /// h(δ, s).
    pub h: f64,
    /// ∂h/∂δ.
    pub dh_ddelta: f64,
    /// ∂h/∂s.
    pub dh_ds: f64,
    /// Elastic torque on the link F(s) g(q − p).
    pub torque: f64,
    /// Joint stiffness k = ∂(F(s) g(q − p))/∂q = F(s) g′(q − p).
    pub stiffness: f64,
}

impl DeviceEval {
    /// Time derivative of the elastic torque, d/dt[F(s) g(δ)] = f′ g ṡ + f g′ δ̇.
    #[must_use]
    pub fn torque_rate(&self, delta_dot: f64, s_dot: f64) -> f64 {
        self.df * self.g * s_dot + self.f * self.dg * delta_dot
    }

    /// Time derivative of the joint stiffness, k̇ = f′ g′ ṡ + f g″ δ̇ (k = F(s) g′(δ)).
    #[must_use]
    pub fn stiffness_rate(&self, delta_dot: f64, s_dot: f64) -> f64 {
        self.df * self.dg * s_dot + self.f * self.ddg * delta_dot
    }

    /// Second time derivative of the joint stiffness,
    /// k̈ = f″ g′ ṡ² + 2 f′ g″ ṡ δ̇ + f g‴ δ̇² + f′ g′ s̈ + f g″ δ̈; with s̈ = (τ_k − h)/B
    /// from the slides' stiffness-actuator equation this is the k̈ = β + γ τ_k model of
    /// the 002 slides ("Second-Order Stiffness Model"), γ = f′ g′ / B.
    #[must_use]
    pub fn stiffness_acceleration(
        &self,
        delta_dot: f64,
        s_dot: f64,
        delta_ddot: f64,
        s_ddot: f64,
    ) -> f64 {
        self.ddf * self.dg * s_dot * s_dot
            + 2.0 * self.df * self.ddg * s_dot * delta_dot
            + self.f * self.dddg * delta_dot * delta_dot
            + self.df * self.dg * s_ddot
            + self.f * self.ddg * delta_ddot
    }
}

/// An antagonistic variable-stiffness device in (p, s) coordinates (002 slides), object
/// safe. Implemented for every [`DeviceFunctions`].
pub trait AntagonisticDevice {
    /// Name of the device.
    fn name(&self) -> &'static str;

    /// All values and derivatives at δ = q − p and s.
    ///
    /// # Errors
    /// [`CtrlError::NonFinite`] if an input or a result is not finite.
    fn eval_delta(&self, delta: f64, s: f64) -> Result<DeviceEval>;

    /// All values and derivatives at (q, p, s), δ = q − p.
    ///
    /// # Errors
    /// [`CtrlError::NonFinite`] if an input or a result is not finite.
    fn eval(&self, q: f64, p: f64, s: f64) -> Result<DeviceEval> {
        if !(q.is_finite() && p.is_finite()) {
            return Err(CtrlError::NonFinite { what: "q or p" });
        }
        self.eval_delta(q - p, s)
    }

    /// Elastic torque on the link F(s) g(q − p) (002 slides).
    ///
    /// # Errors
    /// As [`AntagonisticDevice::eval`].
    fn elastic_torque(&self, q: f64, p: f64, s: f64) -> Result<f64> {
        Ok(self.eval(q, p, s)?.torque)
    }

    /// Joint stiffness k = ∂(F(s) g(q − p))/∂q = F(s) g′(q − p) (002 slides).
    ///
    /// # Errors
    /// As [`AntagonisticDevice::eval`].
    fn joint_stiffness(&self, q: f64, p: f64, s: f64) -> Result<f64> {
        Ok(self.eval(q, p, s)?.stiffness)
    }
}

impl<D: DeviceFunctions> AntagonisticDevice for D {
    fn name(&self) -> &'static str {
        D::NAME
    }

    fn eval_delta(&self, delta: f64, s: f64) -> Result<DeviceEval> {
        if !(delta.is_finite() && s.is_finite()) {
            return Err(CtrlError::NonFinite {
                what: "device coordinates (q - p, s)",
            });
        }
        let fj = self.f(Jet::variable(s));
        let gj = self.g(Jet::variable(delta));
        let hd = self.h(Jet::variable(delta), Jet::constant(s));
        let hs = self.h(Jet::constant(delta), Jet::variable(s));
        let e = DeviceEval {
            delta,
            s,
            f: fj.v,
            df: fj.d1,
            ddf: fj.d2,
            dddf: fj.d3,
            g: gj.v,
            dg: gj.d1,
            ddg: gj.d2,
            dddg: gj.d3,
            h: hd.v,
            dh_ddelta: hd.d1,
            dh_ds: hs.d1,
            torque: fj.v * gj.v,
            stiffness: fj.v * gj.d1,
        };
        let all = [
            e.f,
            e.df,
            e.ddf,
            e.dddf,
            e.g,
            e.dg,
            e.ddg,
            e.dddg,
            e.h,
            e.dh_ddelta,
            e.dh_ds,
            e.torque,
            e.stiffness,
        ];
        if all.iter().all(|v| v.is_finite()) {
            Ok(e)
        } else {
            Err(CtrlError::NonFinite {
                what: "antagonistic device evaluation",
            })
        }
    }
}

/// Palli et al. (2007) exponential force/compression characteristic (002 slides, "Actual
/// Variable Stiffness Joint Implementations"):
/// f(s) = e^{a s}, g(δ) = b sinh(c δ), h(δ, s) = d [cosh(c δ) e^{a s} − 1].
///
/// Joint stiffness k = b c e^{a s} cosh(c δ).
/// Defaults (ours, the slides give no numbers): a = 2 rad⁻¹, b = 1 N·m, c = 5 rad⁻¹,
/// d = 1 N·m, i.e. k = 5 N·m/rad at s = δ = 0, ×e at s = 0.5 rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PalliExponential {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
}

impl PalliExponential {
    /// A Palli exponential device. Requires a ≠ 0 (else the stiffness cannot be varied:
    /// γ ∝ f′ = 0), b > 0 and c > 0 (g strictly increasing), d > 0; all finite.
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] for a violated condition.
    pub fn new(a: f64, b: f64, c: f64, d: f64) -> Result<Self> {
        check_param("a", a, a != 0.0, "a must be finite and nonzero")?;
        check_param("b", b, b > 0.0, "b must be finite and > 0 (g increasing)")?;
        check_param("c", c, c > 0.0, "c must be finite and > 0 (g increasing)")?;
        check_param("d", d, d > 0.0, "d must be finite and > 0")?;
        Ok(Self { a, b, c, d })
    }

    /// Parameters `(a, b, c, d)`.
    #[must_use]
    pub const fn params(&self) -> (f64, f64, f64, f64) {
        (self.a, self.b, self.c, self.d)
    }
}

impl Default for PalliExponential {
    /// a = 2, b = 1, c = 5, d = 1 (plausible values of ours, not from the slides).
    fn default() -> Self {
        Self {
            a: 2.0,
            b: 1.0,
            c: 5.0,
            d: 1.0,
        }
    }
}

impl DeviceFunctions for PalliExponential {
    const NAME: &'static str = "Palli exponential";
    fn f<T: Real>(&self, s: T) -> T {
        (s * self.a).exp()
    }
    fn g<T: Real>(&self, delta: T) -> T {
        (delta * self.c).sinh() * self.b
    }
    fn h<T: Real>(&self, delta: T, s: T) -> T {
        ((delta * self.c).cosh() * (s * self.a).exp() - 1.0) * self.d
    }
}

/// Migliore et al. (2005) quadratic force/compression characteristic (002 slides, "Actual
/// Variable Stiffness Joint Implementations"):
/// f(s) = a₁ s + a₂, g(δ) = δ, h(δ, s) = b₁ s² + b₂ δ².
///
/// Joint stiffness k = a₁ s + a₂ (positive for s > −a₂/a₁ when a₁ > 0).
/// Defaults (ours): a₁ = 20 N·m/rad², a₂ = 5 N·m/rad, b₁ = 10 N·m/rad², b₂ = 5 N·m/rad².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MiglioreQuadratic {
    a1: f64,
    a2: f64,
    b1: f64,
    b2: f64,
}

impl MiglioreQuadratic {
    /// A Migliore quadratic device. Requires a₁ ≠ 0 (variable stiffness), a₂ > 0
    /// (positive stiffness at s = 0), b₁, b₂ finite.
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] for a violated condition.
    pub fn new(a1: f64, a2: f64, b1: f64, b2: f64) -> Result<Self> {
        check_param("a1", a1, a1 != 0.0, "a1 must be finite and nonzero")?;
        check_param("a2", a2, a2 > 0.0, "a2 = k(s = 0) must be finite and > 0")?;
        check_param("b1", b1, true, "b1 must be finite")?;
        check_param("b2", b2, true, "b2 must be finite")?;
        Ok(Self { a1, a2, b1, b2 })
    }

    /// Parameters `(a1, a2, b1, b2)`.
    #[must_use]
    pub const fn params(&self) -> (f64, f64, f64, f64) {
        (self.a1, self.a2, self.b1, self.b2)
    }
}

impl Default for MiglioreQuadratic {
    /// a₁ = 20, a₂ = 5, b₁ = 10, b₂ = 5 (plausible values of ours, not from the slides).
    fn default() -> Self {
        Self {
            a1: 20.0,
            a2: 5.0,
            b1: 10.0,
            b2: 5.0,
        }
    }
}

impl DeviceFunctions for MiglioreQuadratic {
    const NAME: &'static str = "Migliore quadratic";
    fn f<T: Real>(&self, s: T) -> T {
        s * self.a1 + self.a2
    }
    fn g<T: Real>(&self, delta: T) -> T {
        delta
    }
    fn h<T: Real>(&self, delta: T, s: T) -> T {
        s * s * self.b1 + delta * delta * self.b2
    }
}

/// VSA third-order polynomial approximation (Boccardo, Bicchi et al. 2006; 002 slides,
/// "Actual Variable Stiffness Joint Implementations"):
/// f(s) = a₁ s² + a₂ s + a₃, g(δ) = δ, h(δ, s) = b₁ s³ + b₂ δ² s + b₃ s.
///
/// Joint stiffness k = a₁ s² + a₂ s + a₃.
/// Defaults (ours): a₁ = 30 N·m/rad³, a₂ = 10 N·m/rad², a₃ = 5 N·m/rad,
/// b₁ = 2 N·m/rad³, b₂ = 5 N·m/rad³, b₃ = 1 N·m/rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VsaCubicPolynomial {
    a: [f64; 3],
    b: [f64; 3],
}

impl VsaCubicPolynomial {
    /// A VSA cubic-polynomial device from `a = [a₁, a₂, a₃]`, `b = [b₁, b₂, b₃]`.
    /// Requires a₃ > 0 (positive stiffness at s = 0), (a₁, a₂) ≠ (0, 0) (variable
    /// stiffness), all finite.
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] for a violated condition.
    pub fn new(a: [f64; 3], b: [f64; 3]) -> Result<Self> {
        let [a1, a2, a3] = a;
        let [b1, b2, b3] = b;
        check_param("a1", a1, true, "a1 must be finite")?;
        check_param(
            "a2",
            a2,
            a1 != 0.0 || a2 != 0.0,
            "a2 must be finite and (a1, a2) not both zero",
        )?;
        check_param("a3", a3, a3 > 0.0, "a3 = k(s = 0) must be finite and > 0")?;
        check_param("b1", b1, true, "b1 must be finite")?;
        check_param("b2", b2, true, "b2 must be finite")?;
        check_param("b3", b3, true, "b3 must be finite")?;
        Ok(Self { a, b })
    }

    /// Coefficients `([a1, a2, a3], [b1, b2, b3])`.
    #[must_use]
    pub const fn params(&self) -> ([f64; 3], [f64; 3]) {
        (self.a, self.b)
    }
}

impl Default for VsaCubicPolynomial {
    /// a = [30, 10, 5], b = [2, 5, 1] (plausible values of ours, not from the slides).
    fn default() -> Self {
        Self {
            a: [30.0, 10.0, 5.0],
            b: [2.0, 5.0, 1.0],
        }
    }
}

impl DeviceFunctions for VsaCubicPolynomial {
    const NAME: &'static str = "VSA cubic polynomial";
    fn f<T: Real>(&self, s: T) -> T {
        let [a1, a2, a3] = self.a;
        s * s * a1 + s * a2 + a3
    }
    fn g<T: Real>(&self, delta: T) -> T {
        delta
    }
    fn h<T: Real>(&self, delta: T, s: T) -> T {
        let [b1, b2, b3] = self.b;
        s.powi(3) * b1 + delta * delta * s * b2 + s * b3
    }
}
