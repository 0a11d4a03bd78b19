//! Truncated Taylor arithmetic (forward-mode automatic differentiation up to the third
//! derivative) and the [`Real`] scalar trait.
//!
//! DESIGN §2.4 asks that every elasticity characteristic be written **once**, generically,
//! so that the quantities the control laws of `000_daacad520e10b47d.txt` need — the
//! flexibility torque τ_e(φ), the stiffness σ = ∂τ_e/∂φ (eq. (29), eq. (34)), its derivative
//! ∂σ/∂φ (eqs. (26), (36)–(38), matrix 𝒜 of Sect. 5) and ∂²σ/∂φ² (eq. (38), eq. (39)) — come
//! for free. A [`Jet`] carries a value and its first three derivatives with respect to one
//! variable; evaluating a generic function `fn f<T: Real>(x: T) -> T` on
//! [`Jet::variable`]`(x)` returns `(f, f′, f″, f‴)` at `x`, exact up to rounding.
//!
//! ```
//! use flex_ctrl::jet::{Jet, Real};
//!
//! fn tau_e<T: Real>(phi: T) -> T {
//!     // eq. (29) of 000_daacad520e10b47d.txt with K = 100, K_c = 500
//!     phi * 100.0 + phi.powi(3) * 500.0
//! }
//! let j = tau_e(Jet::variable(0.1));
//! assert!((j.v - 10.5).abs() < 1e-12); // τ_e
//! assert!((j.d1 - 115.0).abs() < 1e-12); // σ = K + 3 K_c φ²
//! assert!((j.d2 - 300.0).abs() < 1e-12); // σ′ = 6 K_c φ
//! assert!((j.d3 - 3000.0).abs() < 1e-12); // σ″ = 6 K_c
//! // the same function evaluates plainly on f64:
//! assert!((tau_e(0.1_f64) - 10.5).abs() < 1e-12);
//! ```

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A value together with its first three derivatives with respect to one scalar variable:
/// `v = f(x)`, `d1 = f′(x)`, `d2 = f″(x)`, `d3 = f‴(x)`.
///
/// Arithmetic follows the Leibniz rule and elementary functions the Faà di Bruno formula,
/// truncated after the third order. This is the device that gives τ_e, σ, ∂σ/∂φ and
/// ∂²σ/∂φ² of a characteristic written once (DESIGN §2.4; eqs. (29), (34), (38) of
/// 000_daacad520e10b47d.txt). `Jet` is `Copy` and never allocates.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Jet {
    /// Value f(x).
    pub v: f64,
    /// First derivative f′(x).
    pub d1: f64,
    /// Second derivative f″(x).
    pub d2: f64,
    /// Third derivative f‴(x).
    pub d3: f64,
}

impl Jet {
    /// A jet from its four components `(f, f′, f″, f‴)`.
    #[must_use]
    pub const fn new(v: f64, d1: f64, d2: f64, d3: f64) -> Self {
        Self { v, d1, d2, d3 }
    }

    /// A constant (all derivatives zero).
    #[must_use]
    pub const fn constant(v: f64) -> Self {
        Self::new(v, 0.0, 0.0, 0.0)
    }

    /// The independent variable at `x` (first derivative one, higher derivatives zero).
    #[must_use]
    pub const fn variable(x: f64) -> Self {
        Self::new(x, 1.0, 0.0, 0.0)
    }

    /// The components as an array `[f, f′, f″, f‴]`.
    #[must_use]
    pub const fn to_array(self) -> [f64; 4] {
        [self.v, self.d1, self.d2, self.d3]
    }

    /// `true` when all four components are finite.
    #[must_use]
    pub fn is_finite(self) -> bool {
        self.v.is_finite() && self.d1.is_finite() && self.d2.is_finite() && self.d3.is_finite()
    }

    /// Composition `u ∘ self` of a scalar function `u` whose value and first three
    /// derivatives at `self.v` are `u0, u1, u2, u3` (Faà di Bruno, truncated):
    /// `(u∘x)′ = u1 x′`, `(u∘x)″ = u2 x′² + u1 x″`, `(u∘x)‴ = u3 x′³ + 3 u2 x′ x″ + u1 x‴`.
    #[must_use]
    pub fn compose(self, u0: f64, u1: f64, u2: f64, u3: f64) -> Self {
        let x1 = self.d1;
        let x2 = self.d2;
        let x3 = self.d3;
        // Terms with an exactly vanishing jet component are skipped so that an infinite
        // derivative of `u` times a zero derivative of the argument does not give NaN.
        let t = |coef: f64, w: f64| if w == 0.0 { 0.0 } else { coef * w };
        Self {
            v: u0,
            d1: t(u1, x1),
            d2: t(u2, x1 * x1) + t(u1, x2),
            d3: t(u3, x1 * x1 * x1) + t(3.0 * u2, x1 * x2) + t(u1, x3),
        }
    }

    /// Reciprocal 1/x.
    #[must_use]
    pub fn recip(self) -> Self {
        let r = 1.0 / self.v;
        let r2 = r * r;
        self.compose(r, -r2, 2.0 * r2 * r, -6.0 * r2 * r2)
    }
}

impl From<f64> for Jet {
    fn from(v: f64) -> Self {
        Self::constant(v)
    }
}

impl Add for Jet {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Self::new(self.v + o.v, self.d1 + o.d1, self.d2 + o.d2, self.d3 + o.d3)
    }
}

impl Sub for Jet {
    type Output = Self;
    fn sub(self, o: Self) -> Self {
        Self::new(self.v - o.v, self.d1 - o.d1, self.d2 - o.d2, self.d3 - o.d3)
    }
}

impl Mul for Jet {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        // Leibniz rule up to the third derivative.
        Self::new(
            self.v * o.v,
            self.d1 * o.v + self.v * o.d1,
            self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2,
            self.d3 * o.v + 3.0 * (self.d2 * o.d1 + self.d1 * o.d2) + self.v * o.d3,
        )
    }
}

impl Div for Jet {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        // h = f/g from h·g = f, solved order by order.
        let h0 = self.v / o.v;
        let h1 = (self.d1 - h0 * o.d1) / o.v;
        let h2 = (self.d2 - 2.0 * h1 * o.d1 - h0 * o.d2) / o.v;
        let h3 = (self.d3 - 3.0 * h2 * o.d1 - 3.0 * h1 * o.d2 - h0 * o.d3) / o.v;
        Self::new(h0, h1, h2, h3)
    }
}

impl Neg for Jet {
    type Output = Self;
    fn neg(self) -> Self {
        Self::new(-self.v, -self.d1, -self.d2, -self.d3)
    }
}

impl Add<f64> for Jet {
    type Output = Self;
    fn add(self, o: f64) -> Self {
        Self::new(self.v + o, self.d1, self.d2, self.d3)
    }
}

impl Sub<f64> for Jet {
    type Output = Self;
    fn sub(self, o: f64) -> Self {
        Self::new(self.v - o, self.d1, self.d2, self.d3)
    }
}

impl Mul<f64> for Jet {
    type Output = Self;
    fn mul(self, o: f64) -> Self {
        Self::new(self.v * o, self.d1 * o, self.d2 * o, self.d3 * o)
    }
}

impl Div<f64> for Jet {
    type Output = Self;
    fn div(self, o: f64) -> Self {
        Self::new(self.v / o, self.d1 / o, self.d2 / o, self.d3 / o)
    }
}

impl Add<Jet> for f64 {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        o + self
    }
}

impl Sub<Jet> for f64 {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        Jet::new(self - o.v, -o.d1, -o.d2, -o.d3)
    }
}

impl Mul<Jet> for f64 {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        o * self
    }
}

impl Div<Jet> for f64 {
    type Output = Jet;
    fn div(self, o: Jet) -> Jet {
        Jet::constant(self) / o
    }
}

macro_rules! assign_ops {
    ($($tr:ident $m:ident $op:tt),*) => {$(
        impl $tr for Jet {
            fn $m(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
        impl $tr<f64> for Jet {
            fn $m(&mut self, o: f64) {
                *self = *self $op o;
            }
        }
    )*};
}
assign_ops!(AddAssign add_assign +, SubAssign sub_assign -, MulAssign mul_assign *, DivAssign div_assign /);

/// The scalar type a characteristic is written over: implemented by `f64` (plain
/// evaluation) and by [`Jet`] (evaluation with the first three derivatives).
///
/// Write a characteristic once as `fn tau_e<T: Real>(&self, phi: T) -> T` and obtain
/// τ_e, σ, σ′, σ″ (eqs. (29), (34), (38) of 000_daacad520e10b47d.txt) by evaluating it on
/// [`Jet::variable`]. Mixed arithmetic with `f64` constants is available with the `T` on
/// the left (`phi * k`, `phi + 1.0`); use [`Real::cst`] for a constant on the left.
///
/// The elementary functions have their usual real domains; outside them the result is
/// NaN, which the callers of this crate turn into an error (never into a torque).
pub trait Real:
    Copy
    + Debug
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
{
    /// A constant of this type.
    fn cst(v: f64) -> Self;
    /// The plain value (for branching in piecewise characteristics).
    fn value(self) -> f64;
    /// Sine.
    fn sin(self) -> Self;
    /// Cosine.
    fn cos(self) -> Self;
    /// Tangent.
    fn tan(self) -> Self;
    /// Arcsine (domain |x| ≤ 1; derivatives need |x| < 1).
    fn asin(self) -> Self;
    /// Arctangent.
    fn atan(self) -> Self;
    /// Square root (domain x ≥ 0; derivatives need x > 0).
    fn sqrt(self) -> Self;
    /// Exponential.
    fn exp(self) -> Self;
    /// Natural logarithm (domain x > 0).
    fn ln(self) -> Self;
    /// Hyperbolic sine.
    fn sinh(self) -> Self;
    /// Hyperbolic cosine.
    fn cosh(self) -> Self;
    /// Hyperbolic tangent.
    fn tanh(self) -> Self;
    /// Integer power xⁿ.
    fn powi(self, n: i32) -> Self;
}

/// The elementary functions of [`Real`] for `f64`: the inherent methods of the same name.
// With `std`, f64's own (std) methods; without, libm's through `num_traits::Float` (core has
// no transcendental functions).
#[cfg(feature = "std")]
macro_rules! f64_functions {
    ($($m:ident),*) => {$(
        fn $m(self) -> Self {
            f64::$m(self)
        }
    )*};
}
#[cfg(not(feature = "std"))]
macro_rules! f64_functions {
    ($($m:ident),*) => {$(
        fn $m(self) -> Self {
            <f64 as num_traits::Float>::$m(self)
        }
    )*};
}

impl Real for f64 {
    fn cst(v: f64) -> Self {
        v
    }
    fn value(self) -> f64 {
        self
    }
    f64_functions!(sin, cos, tan, asin, atan, sqrt, exp, ln, sinh, cosh, tanh);
    #[cfg(feature = "std")]
    fn powi(self, n: i32) -> Self {
        f64::powi(self, n)
    }
    #[cfg(not(feature = "std"))]
    fn powi(self, n: i32) -> Self {
        <f64 as num_traits::Float>::powi(self, n)
    }
}

/// `c · x^e`, with the convention that a zero coefficient gives exactly zero
/// (so `d³/dx³ x²` at `x = 0` is `0`, not `0 · ∞`).
fn coef_pow(c: f64, x: f64, e: i32) -> f64 {
    if c == 0.0 { 0.0 } else { c * x.powi(e) }
}

impl Real for Jet {
    fn cst(v: f64) -> Self {
        Self::constant(v)
    }
    fn value(self) -> f64 {
        self.v
    }
    fn sin(self) -> Self {
        let (s, c) = crate::math::sin_cos(self.v);
        self.compose(s, c, -s, -c)
    }
    fn cos(self) -> Self {
        let (s, c) = crate::math::sin_cos(self.v);
        self.compose(c, -s, -c, s)
    }
    fn tan(self) -> Self {
        let t = self.v.tan();
        let sec2 = 1.0 + t * t;
        self.compose(t, sec2, 2.0 * t * sec2, 2.0 * sec2 * (1.0 + 3.0 * t * t))
    }
    fn asin(self) -> Self {
        let x = self.v;
        let w = 1.0 - x * x; // (1 − x²)
        let r = 1.0 / w.sqrt(); // (1 − x²)^(−1/2)
        let r3 = r * r * r;
        let r5 = r3 * r * r;
        self.compose(x.asin(), r, x * r3, (1.0 + 2.0 * x * x) * r5)
    }
    fn atan(self) -> Self {
        let x = self.v;
        let w = 1.0 / (1.0 + x * x);
        self.compose(
            x.atan(),
            w,
            -2.0 * x * w * w,
            (6.0 * x * x - 2.0) * w * w * w,
        )
    }
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        let ir = 1.0 / r;
        let ir3 = ir * ir * ir;
        self.compose(r, 0.5 * ir, -0.25 * ir3, 0.375 * ir3 * ir * ir)
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.compose(e, e, e, e)
    }
    fn ln(self) -> Self {
        let x = self.v;
        let ix = 1.0 / x;
        self.compose(x.ln(), ix, -ix * ix, 2.0 * ix * ix * ix)
    }
    fn sinh(self) -> Self {
        let (s, c) = (self.v.sinh(), self.v.cosh());
        self.compose(s, c, s, c)
    }
    fn cosh(self) -> Self {
        let (s, c) = (self.v.sinh(), self.v.cosh());
        self.compose(c, s, c, s)
    }
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        let s2 = 1.0 - t * t; // sech²
        self.compose(t, s2, -2.0 * t * s2, 2.0 * s2 * (3.0 * t * t - 1.0))
    }
    fn powi(self, n: i32) -> Self {
        let x = self.v;
        let nf = f64::from(n);
        let c1 = nf;
        let c2 = nf * (nf - 1.0);
        let c3 = c2 * (nf - 2.0);
        self.compose(
            x.powi(n),
            coef_pow(c1, x, n.saturating_sub(1)),
            coef_pow(c2, x, n.saturating_sub(2)),
            coef_pow(c3, x, n.saturating_sub(3)),
        )
    }
}
