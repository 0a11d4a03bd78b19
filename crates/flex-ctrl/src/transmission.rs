//! Flexibility characteristics τ_e(φ) of elastic transmissions and the inverse problem
//! τ_e(φ₀) = a of eq. (28) of 000_daacad520e10b47d.txt.
//!
//! Conventions (DESIGN §2.5): deformation φ = q − θ, the link receives `+τ_e(φ)`, the motor
//! `−τ_e(φ)` (eqs. (22)–(23)); stiffness σ = ∂τ_e/∂φ.
//!
//! There are two ways to provide a characteristic:
//!
//! * implement [`Characteristic`] — one generic function `tau_e<T: Real>(&self, phi: T) -> T`
//!   — and get [`Transmission`] (with σ, σ′, σ″ by forward differentiation on a
//!   [`Jet`]) from the blanket implementation;
//! * or implement [`Transmission`] directly with hand-coded derivatives.
//!
//! ```
//! use flex_ctrl::jet::Real;
//! use flex_ctrl::transmission::{solve_deformation, Characteristic, Transmission};
//!
//! /// A smooth hardening spring τ_e = K φ_s sinh(φ/φ_s), σ(0) = K.
//! struct Sinh {
//!     k: f64,
//!     phi_s: f64,
//! }
//! impl Characteristic for Sinh {
//!     const NAME: &'static str = "sinh";
//!     fn tau_e<T: Real>(&self, phi: T) -> T {
//!         (phi / self.phi_s).sinh() * (self.k * self.phi_s)
//!     }
//! }
//! let t = Sinh { k: 100.0, phi_s: 0.2 };
//! let e = t.eval(0.0)?;
//! assert!((e.sigma - 100.0).abs() < 1e-12); // σ(0) = K, obtained automatically
//! let (phi0, _iterations) = solve_deformation(&t, 15.0, 0.0)?; // eq. (28)
//! assert!((t.torque(phi0)? - 15.0).abs() < 1e-12);
//! # Ok::<(), flex_ctrl::CtrlError>(())
//! ```

use crate::check::check_param;
use crate::error::{CtrlError, Result};
use crate::jet::{Jet, Real};

/// τ_e and its first three derivatives at one deformation φ:
/// `tau` = τ_e(φ), `sigma` = σ(φ) = ∂τ_e/∂φ, `dsigma` = ∂σ/∂φ, `ddsigma` = ∂²σ/∂φ².
///
/// These are the quantities entering the cancellation laws (26) and (39), the matrix 𝒜 of
/// Sect. 5 and eq. (38) of 000_daacad520e10b47d.txt.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TransmissionEval {
    /// Flexibility torque τ_e(φ) (eqs. (22), (29)).
    pub tau: f64,
    /// Stiffness σ(φ) = ∂τ_e/∂φ (eqs. (29), (34)).
    pub sigma: f64,
    /// ∂σ/∂φ (eqs. (26), (36), (37), second row of 𝒜).
    pub dsigma: f64,
    /// ∂²σ/∂φ² (eqs. (38), (39)).
    pub ddsigma: f64,
}

impl TransmissionEval {
    /// From a [`Jet`] of τ_e at φ (`[τ_e, σ, σ′, σ″]`).
    #[must_use]
    pub const fn from_jet(j: Jet) -> Self {
        Self {
            tau: j.v,
            sigma: j.d1,
            dsigma: j.d2,
            ddsigma: j.d3,
        }
    }

    /// `true` when all four numbers are finite.
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.tau.is_finite()
            && self.sigma.is_finite()
            && self.dsigma.is_finite()
            && self.ddsigma.is_finite()
    }
}

/// `e[i]`, or a `DimensionMismatch` instead of a panic.
pub(crate) fn eval_at(e: &[TransmissionEval], i: usize) -> Result<TransmissionEval> {
    e.get(i).copied().ok_or(CtrlError::DimensionMismatch {
        what: "evaluations",
        expected: i + 1,
        got: e.len(),
    })
}

/// A flexibility characteristic τ_e(φ) of an elastic transmission (eqs. (22)–(23) of
/// 000_daacad520e10b47d.txt), object safe (`&dyn Transmission` works).
///
/// All methods are allocation free and return errors instead of NaN: a non-finite φ gives
/// [`CtrlError::NonFinite`], a φ outside [`Transmission::domain`] gives
/// [`CtrlError::OutOfDomain`].
pub trait Transmission {
    /// Name of the characteristic (used in error messages).
    fn name(&self) -> &'static str;

    /// The open interval `(lo, hi)` of admissible deformations φ (may be infinite).
    /// Used by the root finders of eqs. (28) and (40) to keep iterates admissible.
    fn domain(&self) -> (f64, f64) {
        (f64::NEG_INFINITY, f64::INFINITY)
    }

    /// `Ok(())` if φ is finite and admissible, otherwise `NonFinite` / `OutOfDomain`.
    ///
    /// # Errors
    /// [`CtrlError::NonFinite`] for NaN/inf, [`CtrlError::OutOfDomain`] outside the domain.
    fn check_domain(&self, phi: f64) -> Result<()> {
        check_interval(phi, self.domain(), self.name())
    }

    /// τ_e(φ), σ(φ), ∂σ/∂φ, ∂²σ/∂φ² (eqs. (29), (34), (38) of 000_daacad520e10b47d.txt).
    ///
    /// # Errors
    /// As [`Transmission::check_domain`]; [`CtrlError::NonFinite`] if a result overflows.
    fn eval(&self, phi: f64) -> Result<TransmissionEval>;

    /// The flexibility torque τ_e(φ) (link side `+τ_e`, motor side `−τ_e`, eqs. (22)–(23)).
    ///
    /// # Errors
    /// As [`Transmission::eval`].
    fn torque(&self, phi: f64) -> Result<f64> {
        Ok(self.eval(phi)?.tau)
    }

    /// The stiffness σ(φ) = ∂τ_e/∂φ (eq. (29), eq. (34) of 000_daacad520e10b47d.txt).
    ///
    /// # Errors
    /// As [`Transmission::eval`].
    fn stiffness(&self, phi: f64) -> Result<f64> {
        Ok(self.eval(phi)?.sigma)
    }

    /// Hook for a closed-form solution of τ_e(φ₀) = a (eq. (28)); `None` (the default)
    /// makes [`solve_deformation`] use its safeguarded Newton iteration.
    ///
    /// Implementations must return `Some(Ok(φ₀))` only with a finite root.
    fn closed_form_deformation(&self, a: f64) -> Option<Result<f64>> {
        let _ = a;
        None
    }
}

/// A characteristic written **once**, generically over [`Real`]; the blanket implementation
/// turns it into a [`Transmission`] whose σ, σ′, σ″ come from evaluating
/// [`Characteristic::tau_e`] on a [`Jet`] (DESIGN §2.4; eqs. (29), (34), (38) of
/// 000_daacad520e10b47d.txt). See the module documentation for an example.
pub trait Characteristic {
    /// Name of the characteristic (used in error messages).
    const NAME: &'static str;

    /// τ_e(φ), written generically.
    fn tau_e<T: Real>(&self, phi: T) -> T;

    /// The open interval of admissible φ (default: the whole real line).
    fn phi_domain(&self) -> (f64, f64) {
        (f64::NEG_INFINITY, f64::INFINITY)
    }

    /// Domain check; the default checks finiteness and [`Characteristic::phi_domain`].
    ///
    /// # Errors
    /// [`CtrlError::NonFinite`] / [`CtrlError::OutOfDomain`].
    fn check_phi(&self, phi: f64) -> Result<()> {
        check_interval(phi, self.phi_domain(), Self::NAME)
    }

    /// Optional closed-form inverse of τ_e (eq. (28)); see
    /// [`Transmission::closed_form_deformation`].
    fn closed_form_inverse(&self, a: f64) -> Option<Result<f64>> {
        let _ = a;
        None
    }
}

impl<C: Characteristic> Transmission for C {
    fn name(&self) -> &'static str {
        C::NAME
    }

    fn domain(&self) -> (f64, f64) {
        self.phi_domain()
    }

    fn check_domain(&self, phi: f64) -> Result<()> {
        self.check_phi(phi)
    }

    fn eval(&self, phi: f64) -> Result<TransmissionEval> {
        self.check_phi(phi)?;
        let e = TransmissionEval::from_jet(self.tau_e(Jet::variable(phi)));
        if e.is_finite() {
            Ok(e)
        } else {
            Err(CtrlError::NonFinite {
                what: "tau_e(phi) or its derivatives",
            })
        }
    }

    fn torque(&self, phi: f64) -> Result<f64> {
        self.check_phi(phi)?;
        let t = self.tau_e(phi);
        if t.is_finite() {
            Ok(t)
        } else {
            Err(CtrlError::NonFinite { what: "tau_e(phi)" })
        }
    }

    fn closed_form_deformation(&self, a: f64) -> Option<Result<f64>> {
        self.closed_form_inverse(a)
    }
}

fn check_interval(phi: f64, (lo, hi): (f64, f64), characteristic: &'static str) -> Result<()> {
    if !phi.is_finite() {
        return Err(CtrlError::NonFinite { what: "phi" });
    }
    if phi > lo && phi < hi {
        Ok(())
    } else {
        Err(CtrlError::OutOfDomain {
            what: "phi",
            value: phi,
            characteristic,
            domain: "the open interval returned by Transmission::domain()",
        })
    }
}

// ---------------------------------------------------------------------------------------
// Linear
// ---------------------------------------------------------------------------------------

/// Linear elasticity τ_e = Kφ, σ = K (the constant-stiffness joints of Sect. 2 of
/// 000_daacad520e10b47d.txt, model (1–2)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linear {
    k: f64,
}

impl Linear {
    /// A linear characteristic of stiffness `k` > 0 (finite).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] unless `k` is finite and positive.
    pub fn new(k: f64) -> Result<Self> {
        check_param("k", k, k > 0.0, "the stiffness K must be finite and > 0")?;
        Ok(Self { k })
    }

    /// The stiffness K.
    #[must_use]
    pub const fn k(&self) -> f64 {
        self.k
    }
}

impl Characteristic for Linear {
    const NAME: &'static str = "linear";

    fn tau_e<T: Real>(&self, phi: T) -> T {
        phi * self.k
    }

    /// Exact root φ₀ = a / K of eq. (28).
    fn closed_form_inverse(&self, a: f64) -> Option<Result<f64>> {
        Some(finite_root(a / self.k))
    }
}

// ---------------------------------------------------------------------------------------
// Cubic
// ---------------------------------------------------------------------------------------

/// Cubic flexibility of eq. (29) of 000_daacad520e10b47d.txt: τ_e = Kφ + K_cφ³,
/// σ = K + 3K_cφ² (from the potential U_e = ½Kφ² + ¼K_cφ⁴, K > 0, K_c > 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cubic {
    k: f64,
    kc: f64,
}

impl Cubic {
    /// A cubic characteristic with K = `k` > 0 and K_c = `kc` > 0 (both finite), as required
    /// by the text after eq. (28) (for K_c = 0 use [`Linear`]).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] if a parameter is non-finite or not positive.
    pub fn new(k: f64, kc: f64) -> Result<Self> {
        check_param(
            "k",
            k,
            k > 0.0,
            "the linear stiffness K must be finite and > 0",
        )?;
        check_param(
            "kc",
            kc,
            kc > 0.0,
            "the cubic stiffness K_c must be finite and > 0 (eq. (29))",
        )?;
        Ok(Self { k, kc })
    }

    /// The linear coefficient K.
    #[must_use]
    pub const fn k(&self) -> f64 {
        self.k
    }

    /// The cubic coefficient K_c.
    #[must_use]
    pub const fn kc(&self) -> f64 {
        self.kc
    }

    /// The unique real root of K_cφ³ + Kφ − a = 0 (the formula after eq. (29) of
    /// 000_daacad520e10b47d.txt), written without cancellation.
    ///
    /// With p = K/K_c, r = |a|/K_c, b = √(p³/27 + r²/4) and u = ∛(r/2 + b), the text's
    /// φ₀ = ∛(r/2 + b) + ∛(r/2 − b) equals u − p/(3u) (the two cube roots multiply to
    /// −p/3); since u³ − (p/(3u))³ = r, this is evaluated as r / (u² + p/3 + (p/(3u))²),
    /// a sum of positive terms. The sign of `a` is restored by oddness. `b` is formed with
    /// `hypot` and p³ as p·p·p split to avoid overflow.
    #[must_use]
    pub fn real_root(&self, a: f64) -> f64 {
        let p = self.k / self.kc;
        let r = a.abs() / self.kc;
        // b = sqrt(p^3/27 + r^2/4) without overflow of p^3 or r^2.
        let b = crate::math::hypot(p * (p / 27.0).sqrt(), 0.5 * r);
        let u = crate::math::cbrt(0.5 * r + b);
        let w = p / (3.0 * u);
        let x = r / (u * u + p / 3.0 + w * w);
        x.copysign(a)
    }
}

impl Characteristic for Cubic {
    const NAME: &'static str = "cubic";

    fn tau_e<T: Real>(&self, phi: T) -> T {
        phi * self.k + phi.powi(3) * self.kc
    }

    /// Closed-form real root (after eq. (29)), see [`Cubic::real_root`].
    fn closed_form_inverse(&self, a: f64) -> Option<Result<f64>> {
        Some(finite_root(self.real_root(a)))
    }
}

fn finite_root(x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(CtrlError::NonFinite {
            what: "closed-form deformation phi0",
        })
    }
}

// ---------------------------------------------------------------------------------------
// VSA-II
// ---------------------------------------------------------------------------------------

/// The VSA-II characteristic of Sect. 5.2 of 000_daacad520e10b47d.txt (University of Pisa
/// 4-bar antagonistic transmission): τ_e(φ) = 2Kβ(φ)β′(φ) with
/// β(φ) = asin(C sin(φ/2)) − φ/2 and β′(φ) = (C/2)cos(φ/2)/√(1 − C²sin²(φ/2)) − 1/2,
/// K > 0 the spring stiffness and C > 1 a geometric parameter.
///
/// The domain is the branch through φ = 0 of |C sin(φ/2)| < 1, i.e.
/// |φ| < φ_max = 2 asin(1/C) (for C = 1.5, φ_max ≈ 1.4595 rad); τ_e and σ grow without
/// bound at its edges. The small-deformation stiffness is σ(0) = K(C − 1)²/2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VsaII {
    k: f64,
    c: f64,
    phi_max: f64,
}

impl VsaII {
    /// A VSA-II characteristic with spring stiffness K = `k` > 0 and geometric parameter
    /// C = `c` > 1 (both finite).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] unless k > 0 and c > 1, both finite.
    pub fn new(k: f64, c: f64) -> Result<Self> {
        check_param(
            "k",
            k,
            k > 0.0,
            "the spring stiffness K must be finite and > 0",
        )?;
        check_param(
            "c",
            c,
            c > 1.0,
            "the VSA-II geometric parameter C must be finite and > 1",
        )?;
        Ok(Self {
            k,
            c,
            phi_max: 2.0 * (1.0 / c).asin(),
        })
    }

    /// The spring stiffness K.
    #[must_use]
    pub const fn k(&self) -> f64 {
        self.k
    }

    /// The geometric parameter C.
    #[must_use]
    pub const fn c(&self) -> f64 {
        self.c
    }

    /// Half-width φ_max = 2 asin(1/C) of the admissible deformations.
    #[must_use]
    pub const fn phi_max(&self) -> f64 {
        self.phi_max
    }

    /// β(φ) = asin(C sin(φ/2)) − φ/2 (Sect. 5.2), generic.
    pub fn beta<T: Real>(&self, phi: T) -> T {
        let h = phi * 0.5;
        (h.sin() * self.c).asin() - h
    }

    /// β′(φ) = (C/2)cos(φ/2)/√(1 − C²sin²(φ/2)) − 1/2 (Sect. 5.2), generic.
    pub fn dbeta<T: Real>(&self, phi: T) -> T {
        let h = phi * 0.5;
        let cs = h.sin() * self.c;
        let root = (T::cst(1.0) - cs * cs).sqrt();
        h.cos() * (0.5 * self.c) / root - 0.5
    }
}

impl Characteristic for VsaII {
    const NAME: &'static str = "VSA-II";

    fn tau_e<T: Real>(&self, phi: T) -> T {
        self.beta(phi) * self.dbeta(phi) * (2.0 * self.k)
    }

    fn phi_domain(&self) -> (f64, f64) {
        (-self.phi_max, self.phi_max)
    }

    fn check_phi(&self, phi: f64) -> Result<()> {
        if !phi.is_finite() {
            return Err(CtrlError::NonFinite { what: "phi" });
        }
        let cs = self.c * (0.5 * phi).sin();
        if phi.abs() < self.phi_max && cs.abs() < 1.0 {
            Ok(())
        } else {
            Err(CtrlError::OutOfDomain {
                what: "phi",
                value: phi,
                characteristic: Self::NAME,
                domain: "|C sin(phi/2)| < 1 on the branch |phi| < 2 asin(1/C)",
            })
        }
    }
}

// ---------------------------------------------------------------------------------------
// Inverse characteristic, eq. (28)
// ---------------------------------------------------------------------------------------

/// Iteration bound of the safeguarded Newton iteration of [`solve_deformation`].
pub const DEFORMATION_MAX_ITERATIONS: usize = 100;

/// Solves τ_e(φ₀) = a for φ₀ (eq. (28) of 000_daacad520e10b47d.txt, with
/// a = g(q) + τ_e(φ); for n joints it is solved once per joint, see the text after
/// eq. (30)), returning `(φ₀, iterations)`.
///
/// If the characteristic has a closed form ([`Transmission::closed_form_deformation`]:
/// [`Linear`] exactly, [`Cubic`] by the real root after eq. (29)) it is used and the
/// iteration count is 0. Otherwise a safeguarded Newton iteration starts from `guess`
/// (replaced by the centre of the domain if not admissible): it keeps a bracket
/// `[lo, hi]` with τ_e(lo) < a < τ_e(hi) inside [`Transmission::domain`], takes Newton
/// steps φ ← φ − (τ_e(φ) − a)/σ(φ) while they stay inside the bracket and shrink fast
/// enough (the `rtsafe` rule), and bisects (or expands geometrically while one side is
/// unbounded) otherwise. This converges for every
/// strictly increasing τ_e whose range contains `a`. It stops when
/// |τ_e(φ) − a| ≤ 1e-15·max(|a|, |τ_e(φ)|), or at the rounding floor (step or bracket
/// below a few ulps of φ, with a bracketing sign change or a relative residual ≤ 1e-8),
/// within [`DEFORMATION_MAX_ITERATIONS`] iterations. No allocation.
///
/// # Errors
/// [`CtrlError::NonFinite`] if `a` or `guess` is not finite, errors of
/// [`Transmission::eval`], [`CtrlError::NoConvergence`] `{ iterations, residual }` if the
/// bound is hit (e.g. `a` outside the range of τ_e or τ_e not monotone).
pub fn solve_deformation<T: Transmission + ?Sized>(
    t: &T,
    a: f64,
    guess: f64,
) -> Result<(f64, usize)> {
    check_deformation_inputs(a, guess)?;
    if let Some(r) = t.closed_form_deformation(a) {
        return r.map(|x| (x, 0));
    }
    newton_deformation(t, a, guess)
}

/// The safeguarded Newton iteration behind [`solve_deformation`], without the closed-form
/// shortcut (useful to cross-check a closed form). Same contract as [`solve_deformation`].
///
/// # Errors
/// As [`solve_deformation`].
pub fn newton_deformation<T: Transmission + ?Sized>(
    t: &T,
    a: f64,
    guess: f64,
) -> Result<(f64, usize)> {
    check_deformation_inputs(a, guess)?;
    let (dlo, dhi) = t.domain();
    // Bracket: τ_e(lo) < a < τ_e(hi); starts as the (open) domain.
    let mut lo = dlo;
    let mut hi = dhi;
    let mut x = if t.check_domain(guess).is_ok() {
        guess
    } else {
        interior_point(dlo, dhi)
    };
    let mut e = t.eval(x)?;
    let mut residual = e.tau - a;
    let mut dx = f64::INFINITY;
    let mut dx_old = f64::INFINITY;
    for it in 1..=DEFORMATION_MAX_ITERATIONS {
        let scale = a.abs().max(e.tau.abs());
        if residual == 0.0 || residual.abs() <= 1e-15 * scale {
            return Ok((x, it - 1));
        }
        if residual < 0.0 {
            lo = x;
        } else {
            hi = x;
        }
        let newton = x - residual / e.sigma;
        // Newton is used if it stays in the bracket and (with a finite bracket) at least
        // halves the step before the last one (rtsafe rule); otherwise bisect/expand.
        let fast = !(lo.is_finite() && hi.is_finite()) || (newton - x).abs() <= 0.5 * dx_old;
        let mut next = if e.sigma > 0.0 && newton.is_finite() && newton > lo && newton < hi && fast
        {
            newton
        } else {
            fallback_point(x, residual, lo, hi)
        };
        // Shrink toward x if the candidate is not admissible (or its evaluation fails).
        let mut shrink = 0;
        let en = loop {
            match t.eval(next) {
                Ok(en) => break en,
                Err(err) => {
                    shrink += 1;
                    if shrink > 60 {
                        return Err(err);
                    }
                    if residual < 0.0 {
                        hi = hi.min(next);
                    } else {
                        lo = lo.max(next);
                    }
                    next = 0.5 * (x + next);
                }
            }
        };
        let step = next - x;
        dx_old = dx;
        dx = step.abs();
        x = next;
        e = en;
        residual = e.tau - a;
        // Rounding floor: the step (or the bracket) is below a few ulps of φ. Accept if the
        // residual is small relative to a, or if a sign change brackets the root within
        // a few ulps; otherwise go on (and end in NoConvergence).
        let tiny_step = step.abs() <= 4.0 * f64::EPSILON * x.abs();
        let collapsed = lo.is_finite()
            && hi.is_finite()
            && (hi - lo) <= 8.0 * f64::EPSILON * lo.abs().max(hi.abs());
        if collapsed || (tiny_step && residual.abs() <= 1e-8 * a.abs().max(e.tau.abs())) {
            return Ok((x, it));
        }
    }
    Err(CtrlError::NoConvergence {
        iterations: DEFORMATION_MAX_ITERATIONS,
        residual: residual.abs(),
    })
}

/// `a` and `guess` of [`solve_deformation`] / [`newton_deformation`] must be finite.
fn check_deformation_inputs(a: f64, guess: f64) -> Result<()> {
    if !a.is_finite() {
        return Err(CtrlError::NonFinite {
            what: "a (right-hand side of eq. (28))",
        });
    }
    if !guess.is_finite() {
        return Err(CtrlError::NonFinite { what: "guess" });
    }
    Ok(())
}

/// A point strictly inside the open interval (lo, hi).
fn interior_point(lo: f64, hi: f64) -> f64 {
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) => 0.5 * (lo + hi),
        (true, false) => lo + 1.0 + lo.abs(),
        (false, true) => hi - 1.0 - hi.abs(),
        (false, false) => 0.0,
    }
}

/// Bisection inside a finite bracket side, geometric expansion toward an unbounded one.
fn fallback_point(x: f64, residual: f64, lo: f64, hi: f64) -> f64 {
    if residual < 0.0 {
        // the root is above x
        if hi.is_finite() {
            0.5 * (x + hi)
        } else {
            x + 1.0 + x.abs()
        }
    } else if lo.is_finite() {
        0.5 * (x + lo)
    } else {
        x - 1.0 - x.abs()
    }
}
