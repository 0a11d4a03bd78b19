//! The single elastic joint of the 001 slides, section "Single flexible joint example"
//! (under "Regulation Control"): one link of inertia M coupled by a spring K (with spring
//! damping D) to one motor of inertia B, viscous friction F_q on the link and F_θ on the
//! motor, no gravity:
//!
//! ```text
//! M q̈ + F_q q̇ + D(q̇ − θ̇) + K(q − θ) = 0
//! B θ̈ + F_θ θ̇ + D(θ̇ − q̇) + K(θ − q) = τ
//! ```
//!
//! * [`SingleJoint`]: the parameters; the transfer functions θ(s)/τ(s) and q(s)/τ(s) of the
//!   slides ([`SingleJoint::theta_over_tau`], [`SingleJoint::q_over_tau`]).
//! * [`Sensors`], [`SingleJointPd`]: the PD law τ = K_P (q_d − y_p) − K_D y_v with the
//!   position y_p and the velocity y_v measured on the link or on the motor.
//! * [`SingleJoint::closed_loop`] → [`SingleJointClosedLoop`]: the closed-loop
//!   characteristic polynomial (degree 4), its four poles, the stability verdict and the
//!   rightmost pole.
//! * [`polynomial_roots`]: the roots of a real polynomial (eigenvalues of its balanced
//!   companion matrix, polished by Newton steps).
//!
//! Polynomials are coefficient vectors with the **highest power first** (the convention of
//! MATLAB `tf` and NumPy `polyval`): `[a₀, a₁, …, a_n]` is a₀ sⁿ + a₁ sⁿ⁻¹ + … + a_n.
//!
//! # Known results (001 slides, "Single flexible joint example")
//!
//! The slides state, for the model without dissipation (D = F_q = F_θ = 0):
//!
//! * link position + link velocity ([`Sensors::LinkLink`]): "closed-loop poles unstable no
//!   matter how gains are chosen";
//! * motor position + link velocity ([`Sensors::MotorLink`]): "unstable!";
//! * link position + motor velocity ([`Sensors::LinkMotor`]): characteristic equation
//!   B M s⁴ + M K_D s³ + (B + M) K s² + K K_D s + K K_P = 0, asymptotically stable iff
//!   K_D > 0 and 0 < K_P < K;
//! * motor position + motor velocity ([`Sensors::MotorMotor`]): asymptotically stable iff
//!   K_P > 0 and K_D > 0.
//!
//! Verified here (derivation by Routh–Hurwitz on the polynomial of
//! [`SingleJoint::characteristic_polynomial`], checked numerically in
//! `tests/single_joint.rs`), without dissipation:
//!
//! * [`Sensors::LinkLink`]: B M s⁴ + (B + M) K s² + K K_D s + K K_P, and
//!   [`Sensors::MotorLink`]: B M s⁴ + (B K + M K + M K_P) s² + K K_D s + K K_P. Both lack
//!   the s³ term, so the poles sum to zero: either all lie on the imaginary axis or one lies
//!   in the open right half-plane. Never asymptotically stable.
//! * [`Sensors::LinkMotor`]: the polynomial above. With a₄…a₀ its coefficients,
//!   a₃a₂ − a₄a₁ = M² K K_D and a₁(a₃a₂ − a₄a₁) − a₃² a₀ = M² K K_D² (K − K_P): stable iff
//!   K_D > 0 and 0 < K_P < K. At the boundary K_P = K two poles are ±j √(K/M), the
//!   slides' locked frequency ω_l (the test finds the verdict flip at K_P = K).
//! * [`Sensors::MotorMotor`]: B M s⁴ + M K_D s³ + (B K + M K + M K_P) s² + K K_D s + K K_P;
//!   the Routh–Hurwitz determinants are M² K_D (K + K_P) and M² K² K_D²: stable iff
//!   K_P > 0 and K_D > 0.
//!
//! With dissipation the slides give no gain boundaries; the module computes the poles for
//! any non-negative D, F_q, F_θ, but no claim is made here about those boundaries.

#[cfg(not(feature = "std"))]
use num_traits::Float;

use alloc::vec;
use alloc::vec::Vec;

use nalgebra::{Complex, DMatrix, Schur};

use crate::check::check_param;
use crate::error::{CtrlError, Result};

/// Where a sensor of the single elastic joint sits (001 slides, "Single flexible joint
/// example").
///
/// Each variant names the **position** sensor first and the **velocity** sensor second:
/// [`Sensors::LinkMotor`] is the slides' "link position (optical encoder on load shaft) and
/// motor velocity (tachometer integrated in DC motor)".
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sensors {
    /// Link position q, link velocity q̇ (slides: unstable whatever the gains).
    LinkLink,
    /// Motor position θ, link velocity q̇ (slides: unstable).
    MotorLink,
    /// Link position q, motor velocity θ̇ (slides: stable iff K_D > 0 and 0 < K_P < K).
    LinkMotor,
    /// Motor position θ, motor velocity θ̇ (slides: stable iff K_P > 0 and K_D > 0).
    MotorMotor,
}

impl Sensors {
    /// The four combinations, in the order of the slides' discussion.
    pub const ALL: [Self; 4] = [
        Self::LinkLink,
        Self::MotorLink,
        Self::LinkMotor,
        Self::MotorMotor,
    ];

    /// Whether the position y_p is the link position q (else the motor position θ).
    #[must_use]
    pub fn position_on_link(self) -> bool {
        matches!(self, Self::LinkLink | Self::LinkMotor)
    }

    /// Whether the velocity y_v is the link velocity q̇ (else the motor velocity θ̇).
    #[must_use]
    pub fn velocity_on_link(self) -> bool {
        matches!(self, Self::LinkLink | Self::MotorLink)
    }
}

/// A transfer function numerator(s)/denominator(s), both coefficient vectors with the
/// highest power first (001 slides, "Single flexible joint example", "Laplace transforms").
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    /// Numerator coefficients, highest power first.
    pub numerator: Vec<f64>,
    /// Denominator coefficients, highest power first.
    pub denominator: Vec<f64>,
}

impl TransferFunction {
    /// The zeros (roots of the numerator), see [`polynomial_roots`].
    ///
    /// # Errors
    /// As [`polynomial_roots`].
    pub fn zeros(&self) -> Result<Vec<Complex<f64>>> {
        polynomial_roots(&self.numerator)
    }

    /// The poles (roots of the denominator), see [`polynomial_roots`].
    ///
    /// # Errors
    /// As [`polynomial_roots`].
    pub fn poles(&self) -> Result<Vec<Complex<f64>>> {
        polynomial_roots(&self.denominator)
    }
}

/// The single elastic joint without gravity of the 001 slides, section "Single flexible
/// joint example": link inertia M, motor inertia B, stiffness K, spring damping D, link
/// friction F_q, motor friction F_θ (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleJoint {
    m: f64,
    b: f64,
    k: f64,
    d_spring: f64,
    f_q: f64,
    f_theta: f64,
}

impl SingleJoint {
    /// The joint without dissipation (D = F_q = F_θ = 0, the slides' "worst case").
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] unless M, B and K are finite and > 0.
    pub fn new(m: f64, b: f64, k: f64) -> Result<Self> {
        check_param("M", m, m > 0.0, "must be finite and > 0")?;
        check_param("B", b, b > 0.0, "must be finite and > 0")?;
        check_param("K", k, k > 0.0, "must be finite and > 0")?;
        Ok(Self {
            m,
            b,
            k,
            d_spring: 0.0,
            f_q: 0.0,
            f_theta: 0.0,
        })
    }

    /// The same joint with spring damping D and viscous friction F_q (link), F_θ (motor).
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] unless all three are finite and ≥ 0.
    pub fn with_damping(self, d_spring: f64, f_q: f64, f_theta: f64) -> Result<Self> {
        check_param("D", d_spring, d_spring >= 0.0, "must be finite and >= 0")?;
        check_param("F_q", f_q, f_q >= 0.0, "must be finite and >= 0")?;
        check_param(
            "F_theta",
            f_theta,
            f_theta >= 0.0,
            "must be finite and >= 0",
        )?;
        Ok(Self {
            d_spring,
            f_q,
            f_theta,
            ..self
        })
    }

    /// Link inertia M.
    #[must_use]
    pub fn m(&self) -> f64 {
        self.m
    }

    /// Motor inertia B.
    #[must_use]
    pub fn b(&self) -> f64 {
        self.b
    }

    /// Joint stiffness K.
    #[must_use]
    pub fn k(&self) -> f64 {
        self.k
    }

    /// Spring damping D.
    #[must_use]
    pub fn d_spring(&self) -> f64 {
        self.d_spring
    }

    /// Link viscous friction F_q.
    #[must_use]
    pub fn f_q(&self) -> f64 {
        self.f_q
    }

    /// Motor viscous friction F_θ.
    #[must_use]
    pub fn f_theta(&self) -> f64 {
        self.f_theta
    }

    /// L(s) = M s² + (D + F_q) s + K (the link row acting on q).
    fn link_poly(&self) -> [f64; 3] {
        [self.m, self.d_spring + self.f_q, self.k]
    }

    /// R(s) = B s² + (D + F_θ) s + K (the motor row acting on θ).
    fn motor_poly(&self) -> [f64; 3] {
        [self.b, self.d_spring + self.f_theta, self.k]
    }

    /// C(s) = D s + K (the coupling).
    fn coupling_poly(&self) -> [f64; 2] {
        [self.d_spring, self.k]
    }

    /// den(s) = L(s) R(s) − C(s)² of the slides: {M B s³ + [M(D + F_θ) + B(D + F_q)] s² +
    /// [(M + B) K + (F_q + F_θ) D + F_q F_θ] s + (F_q + F_θ) K} s, highest power first
    /// (five coefficients, the last one 0).
    #[must_use]
    pub fn denominator(&self) -> Vec<f64> {
        let c = self.coupling_poly();
        poly_sub(
            &poly_mul(&self.link_poly(), &self.motor_poly()),
            &poly_mul(&c, &c),
        )
    }

    /// θ(s)/τ(s) = (M s² + (D + F_q) s + K) / den(s) (001 slides, "Single flexible joint
    /// example", "Laplace transforms": antiresonance at √(K/M) without dissipation, then
    /// resonance). Coefficients highest power first: numerator of length 3, denominator of
    /// length 5 (see [`SingleJoint::denominator`]).
    #[must_use]
    pub fn theta_over_tau(&self) -> TransferFunction {
        TransferFunction {
            numerator: self.link_poly().to_vec(),
            denominator: self.denominator(),
        }
    }

    /// q(s)/τ(s) = (D s + K) / den(s) (001 slides, "Single flexible joint example": resonance,
    /// no zeros without spring damping, high-frequency lag of 270°). Coefficients highest
    /// power first: numerator of length 2, denominator of length 5.
    #[must_use]
    pub fn q_over_tau(&self) -> TransferFunction {
        TransferFunction {
            numerator: self.coupling_poly().to_vec(),
            denominator: self.denominator(),
        }
    }

    /// The closed-loop characteristic polynomial of the joint under
    /// τ = K_P (q_d − y_p) − K_D y_v (001 slides, "Single flexible joint example"), five
    /// coefficients highest power first (`[B M, …, a₀]`).
    ///
    /// It is det [[L, −C], [−C + P_q, R + P_θ]] = L R − C² + L P_θ + C P_q, with P_q, P_θ the
    /// feedback K_P + K_D s split by where y_p and y_v are measured (e.g. for
    /// [`Sensors::LinkMotor`] P_q = K_P, P_θ = K_D s). Without dissipation and with
    /// [`Sensors::LinkMotor`] this is the slides' B M s⁴ + M K_D s³ + (B + M) K s² + K K_D s
    /// + K K_P.
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] if K_P or K_D is not finite (any sign is accepted:
    /// the polynomial is meaningful for every real gain).
    pub fn characteristic_polynomial(
        &self,
        sensors: Sensors,
        kp: f64,
        kd: f64,
    ) -> Result<[f64; 5]> {
        check_gains(kp, kd)?;
        // Feedback acting on q (P_q) and on θ (P_θ), each a polynomial a s + b.
        let mut p_q = [0.0_f64; 2];
        let mut p_theta = [0.0_f64; 2];
        let [pq1, pq0] = &mut p_q;
        let [pt1, pt0] = &mut p_theta;
        if sensors.position_on_link() {
            *pq0 += kp;
        } else {
            *pt0 += kp;
        }
        if sensors.velocity_on_link() {
            *pq1 += kd;
        } else {
            *pt1 += kd;
        }
        let lr_c2 = self.denominator();
        let l_pt = poly_mul(&self.link_poly(), &p_theta);
        let c_pq = poly_mul(&self.coupling_poly(), &p_q);
        let sum = poly_add(&poly_add(&lr_c2, &l_pt), &c_pq);
        let mut out = [0.0_f64; 5];
        // Right-aligned copy (the sum has exactly five coefficients since B M > 0).
        for (o, v) in out.iter_mut().rev().zip(sum.iter().rev()) {
            *o = *v;
        }
        if out.iter().any(|v| !v.is_finite()) {
            return Err(CtrlError::NonFinite {
                what: "single-joint characteristic polynomial",
            });
        }
        Ok(out)
    }

    /// The closed loop under τ = K_P (q_d − y_p) − K_D y_v (001 slides, "Single flexible
    /// joint example"): characteristic polynomial, its four poles, stability verdict.
    ///
    /// # Errors
    /// As [`SingleJoint::characteristic_polynomial`] and [`polynomial_roots`].
    pub fn closed_loop(&self, sensors: Sensors, kp: f64, kd: f64) -> Result<SingleJointClosedLoop> {
        let coefficients = self.characteristic_polynomial(sensors, kp, kd)?;
        let roots = polynomial_roots(&coefficients)?;
        let got = roots.len();
        let poles: [Complex<f64>; 4] =
            roots.try_into().map_err(|_| CtrlError::DimensionMismatch {
                what: "single-joint closed-loop poles",
                expected: 4,
                got,
            })?;
        Ok(SingleJointClosedLoop {
            law: SingleJointPd { sensors, kp, kd },
            coefficients,
            poles,
        })
    }
}

/// The closed loop of a [`SingleJoint`] under a PD law (001 slides, "Single flexible joint
/// example"): the characteristic polynomial and its poles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleJointClosedLoop {
    law: SingleJointPd,
    coefficients: [f64; 5],
    poles: [Complex<f64>; 4],
}

impl SingleJointClosedLoop {
    /// The PD law of this loop (its sensors and gains).
    #[must_use]
    pub fn law(&self) -> &SingleJointPd {
        &self.law
    }

    /// The characteristic polynomial, highest power first (see
    /// [`SingleJoint::characteristic_polynomial`]).
    #[must_use]
    pub fn coefficients(&self) -> [f64; 5] {
        self.coefficients
    }

    /// The four closed-loop poles, sorted by decreasing real part (then decreasing
    /// imaginary part): the first one is the rightmost.
    #[must_use]
    pub fn poles(&self) -> [Complex<f64>; 4] {
        self.poles
    }

    /// The rightmost pole (largest real part; of a complex pair, the one with positive
    /// imaginary part).
    #[must_use]
    pub fn rightmost_pole(&self) -> Complex<f64> {
        let [first, ..] = self.poles;
        first
    }

    /// The spectral abscissa: the largest real part of the poles (the asymptotic growth
    /// rate of the free response).
    #[must_use]
    pub fn spectral_abscissa(&self) -> f64 {
        self.rightmost_pole().re
    }

    /// Asymptotic stability: every pole has a real part < 0 (computed poles; at a stability
    /// boundary the verdict is decided by rounding).
    #[must_use]
    pub fn is_stable(&self) -> bool {
        self.poles.iter().all(|p| p.re < 0.0)
    }
}

/// The PD law of the 001 slides' "Single flexible joint example",
/// τ = K_P (q_d − y_p) − K_D y_v, with the position y_p and the velocity y_v taken from the
/// link or the motor as [`Sensors`] says. (For the motor-only law the slides' set-point
/// θ_d = q_d holds without gravity.)
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SingleJointPd {
    sensors: Sensors,
    kp: f64,
    kd: f64,
}

impl SingleJointPd {
    /// The law with the given sensors and gains.
    ///
    /// # Errors
    /// [`CtrlError::InvalidParameter`] if K_P or K_D is not finite.
    pub fn new(sensors: Sensors, kp: f64, kd: f64) -> Result<Self> {
        check_gains(kp, kd)?;
        Ok(Self { sensors, kp, kd })
    }

    /// The sensor combination.
    #[must_use]
    pub fn sensors(&self) -> Sensors {
        self.sensors
    }

    /// The proportional gain K_P.
    #[must_use]
    pub fn kp(&self) -> f64 {
        self.kp
    }

    /// The derivative gain K_D.
    #[must_use]
    pub fn kd(&self) -> f64 {
        self.kd
    }

    /// τ for the set-point `q_d` and the state `x = [q, θ, q̇, θ̇]`.
    ///
    /// # Errors
    /// [`CtrlError::NonFinite`] if `q_d`, the state or the torque is not finite.
    pub fn torque(&self, q_d: f64, x: [f64; 4]) -> Result<f64> {
        if !q_d.is_finite() {
            return Err(CtrlError::NonFinite { what: "q_d" });
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(CtrlError::NonFinite {
                what: "single-joint state",
            });
        }
        let [q, theta, dq, dtheta] = x;
        let y_p = if self.sensors.position_on_link() {
            q
        } else {
            theta
        };
        let y_v = if self.sensors.velocity_on_link() {
            dq
        } else {
            dtheta
        };
        let tau = self.kp * (q_d - y_p) - self.kd * y_v;
        if tau.is_finite() {
            Ok(tau)
        } else {
            Err(CtrlError::NonFinite {
                what: "single-joint torque",
            })
        }
    }
}

/// The roots of the real polynomial `coeffs` (highest power first), with multiplicity;
/// used for the poles of the 001 slides' "Single flexible joint example".
///
/// Leading zero coefficients are dropped (the degree is that of the first nonzero one).
/// Trailing zero coefficients give exact roots at 0; the rest
/// are the eigenvalues of the companion matrix of the polynomial rescaled to s = ω σ with
/// ω = max_i |a_i/a₀|^(1/i) (so that the companion entries are ≤ 1), computed by nalgebra's
/// real Schur decomposition (should it stall, on the polynomial shifted by 0.125 ω, then by
/// −0.3125 ω), then polished by up to four Newton steps on the original polynomial (a step
/// is kept only if it lowers |p|). Sorted by decreasing real part, then
/// decreasing imaginary part.
///
/// # Errors
/// * [`CtrlError::NonFinite`] if a coefficient or a computed root is not finite;
/// * [`CtrlError::InvalidParameter`] if every coefficient is 0 or `coeffs` is empty;
/// * [`CtrlError::NoConvergence`] if the Schur iteration does not converge.
pub fn polynomial_roots(coeffs: &[f64]) -> Result<Vec<Complex<f64>>> {
    if coeffs.iter().any(|v| !v.is_finite()) {
        return Err(CtrlError::NonFinite {
            what: "polynomial coefficients",
        });
    }
    let leading_zeros = coeffs.iter().take_while(|v| **v == 0.0).count();
    let coeffs = coeffs.get(leading_zeros..).unwrap_or_default();
    let lead = coeffs.first().copied().unwrap_or(0.0);
    check_param(
        "polynomial",
        lead,
        lead != 0.0,
        "must have a nonzero coefficient",
    )?;
    let zeros_at_origin = coeffs.iter().rev().take_while(|v| **v == 0.0).count();
    let core = coeffs
        .get(..coeffs.len() - zeros_at_origin)
        .unwrap_or_default();
    let n = core.len().saturating_sub(1);
    // Monic coefficients a_i/a₀, i = 1..n.
    let monic: Vec<f64> = core.iter().skip(1).map(|a| a / lead).collect();
    let mut roots: Vec<Complex<f64>> = Vec::with_capacity(n + zeros_at_origin);
    if n > 0 {
        let omega = monic
            .iter()
            .zip(1_i32..)
            .map(|(a, i)| a.abs().powf(1.0 / f64::from(i)))
            .fold(0.0_f64, f64::max);
        // Scaled monic coefficients c_i = (a_i/a₀)/ωⁱ of σⁿ + Σ c_i σⁿ⁻ⁱ.
        let mut scaled = Vec::with_capacity(n);
        let mut scale = 1.0_f64;
        for a in &monic {
            scale *= omega;
            scaled.push(a / scale);
        }
        // The unshifted companion matrix first; if the Schur iteration stalls (it can on
        // polynomials with roots symmetric about the imaginary axis, e.g. even ones), the
        // roots of the polynomial shifted by h (σ = τ + h), which breaks the symmetry.
        let max_iterations = 200 * n;
        let mut found = None;
        for h in [0.0, 0.125, -0.3125] {
            let shifted = taylor_shift(&scaled, h);
            if let Some(schur) = Schur::try_new(companion(&shifted), f64::EPSILON, max_iterations) {
                found = Some((schur, h));
                break;
            }
        }
        let (schur, h) = found.ok_or(CtrlError::NoConvergence {
            iterations: max_iterations,
            residual: f64::INFINITY,
        })?;
        for tau in schur.complex_eigenvalues().iter() {
            roots.push(polish(&monic, (tau + h) * omega));
        }
    }
    roots.extend(core::iter::repeat_n(
        Complex::new(0.0, 0.0),
        zeros_at_origin,
    ));
    if roots
        .iter()
        .any(|z| !(z.re.is_finite() && z.im.is_finite()))
    {
        return Err(CtrlError::NonFinite {
            what: "polynomial roots",
        });
    }
    roots.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    Ok(roots)
}

/// The companion matrix of the monic σⁿ + Σ c_i σⁿ⁻ⁱ: first row −c, ones below the diagonal.
fn companion(c: &[f64]) -> DMatrix<f64> {
    let n = c.len();
    let mut m = DMatrix::<f64>::zeros(n, n);
    for (j, a) in c.iter().enumerate() {
        if let Some(e) = m.get_mut((0, j)) {
            *e = -a;
        }
    }
    for i in 1..n {
        if let Some(e) = m.get_mut((i, i - 1)) {
            *e = 1.0;
        }
    }
    m
}

/// The monic coefficients of p(τ + h), p the monic σⁿ + Σ c_i σⁿ⁻ⁱ (repeated synthetic
/// division).
fn taylor_shift(c: &[f64], h: f64) -> Vec<f64> {
    // Full coefficient list, highest power first, leading 1.
    let mut a: Vec<f64> = core::iter::once(1.0).chain(c.iter().copied()).collect();
    if h == 0.0 {
        a.remove(0);
        return a;
    }
    let n = a.len();
    for k in (1..n).rev() {
        // One synthetic-division pass over a[0..=k]: afterwards a[k] is the next Taylor
        // coefficient (from the constant term up).
        for i in 1..=k {
            let prev = a.get(i - 1).copied().unwrap_or(0.0);
            if let Some(e) = a.get_mut(i) {
                *e += h * prev;
            }
        }
    }
    a.remove(0);
    a
}

/// Up to four Newton steps on the monic polynomial sⁿ + Σ monic_i sⁿ⁻ⁱ from `z`, each kept
/// only if it lowers |p|.
fn polish(monic: &[f64], mut z: Complex<f64>) -> Complex<f64> {
    let mut best = modulus(horner(monic, z).0);
    for _ in 0..4 {
        let (p, dp) = horner(monic, z);
        if modulus(dp) == 0.0 || best == 0.0 {
            break;
        }
        let candidate = z - p / dp;
        let value = modulus(horner(monic, candidate).0);
        if value.is_finite() && value < best {
            z = candidate;
            best = value;
        } else {
            break;
        }
    }
    z
}

/// (p(z), p′(z)) of the monic polynomial sⁿ + Σ monic_i sⁿ⁻ⁱ.
fn horner(monic: &[f64], z: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
    let mut p = Complex::new(1.0, 0.0);
    let mut dp = Complex::new(0.0, 0.0);
    for a in monic {
        dp = dp * z + p;
        p = p * z + a;
    }
    (p, dp)
}

/// |z| without the complex `norm` (which needs `std` or libm in num-complex).
fn modulus(z: Complex<f64>) -> f64 {
    crate::math::hypot(z.re, z.im)
}

/// K_P and K_D finite.
fn check_gains(kp: f64, kd: f64) -> Result<()> {
    check_param("K_P", kp, true, "must be finite")?;
    check_param("K_D", kd, true, "must be finite")
}

/// Product of two polynomials (any consistent ordering).
fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, ai) in a.iter().enumerate() {
        for (o, bj) in out.iter_mut().skip(i).zip(b) {
            *o += ai * bj;
        }
    }
    out
}

/// a + b, highest power first (aligned at the constant term).
fn poly_add(a: &[f64], b: &[f64]) -> Vec<f64> {
    poly_combine(a, b, 1.0)
}

/// a − b, highest power first.
fn poly_sub(a: &[f64], b: &[f64]) -> Vec<f64> {
    poly_combine(a, b, -1.0)
}

fn poly_combine(a: &[f64], b: &[f64], sign: f64) -> Vec<f64> {
    let mut out = vec![0.0; a.len().max(b.len())];
    for (o, v) in out.iter_mut().rev().zip(a.iter().rev()) {
        *o += v;
    }
    for (o, v) in out.iter_mut().rev().zip(b.iter().rev()) {
        *o += sign * v;
    }
    out
}
