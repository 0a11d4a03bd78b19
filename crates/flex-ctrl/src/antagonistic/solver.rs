//! The antagonistic VSA deformation problem of Sect. 5 of 000_daacad520e10b47d.txt.
//!
//! For a joint driven by two motors through identical transmissions τ_e, the gravity-free
//! target deformations (φ₁₀, φ₂₀) solve system (40):
//!
//! ```text
//! τ_e(φ₁₀) + τ_e(φ₂₀) = a₁        (a₁ = −M q̈ − D_q q̇ = g(q) + τ_e(φ₁) + τ_e(φ₂))
//!   σ(φ₁₀) +   σ(φ₂₀) = σ_t       (σ_t = σ(φ₁) + σ(φ₂), eq. (34))
//! ```
//!
//! whose Jacobian is the matrix 𝒜(φ₁₀, φ₂₀) = [[σ(φ₁₀), σ(φ₂₀)], [σ′(φ₁₀), σ′(φ₂₀)]] of
//! Sect. 5. If (φ_a, φ_b) solves (40) so does (φ_b, φ_a); the text picks one branch at
//! t = 0 and then tracks it by "a local numerical search around the previous solution",
//! which is [`AntagonisticNewton`]. The rates follow from the formula after eq. (43),
//! (φ̇₁₀, φ̇₂₀) = 𝒜⁻¹(ȧ₁, σ̇_t): [`antagonistic_rates`].
//!
//! 𝒜 is singular when φ₁₀ = φ₂₀ (θ₁ = θ₂ in the text). Note that this is not the only
//! case: for the cubic (29), det 𝒜 = 6K_c(φ₂ − φ₁)(K − 3K_cφ₁φ₂), which also vanishes on
//! the hyperbola φ₁φ₂ = K/(3K_c); and for a linear τ_e (σ′ ≡ 0) 𝒜 is always singular
//! (constant stiffness cannot be controlled, cf. Sect. 6). Singular matrices are reported
//! as [`CtrlError::Singular`]`{ what: "antagonistic matrix A" }`, never as NaN.
//!
//! Everything here is allocation free.

#[cfg(not(feature = "std"))]
use num_traits::Float;

use crate::error::{CtrlError, Result};
use crate::transmission::{Transmission, TransmissionEval};

/// A 2×2 matrix, row major: `m[row][column]`.
pub type Mat2 = [[f64; 2]; 2];

/// The name used in [`CtrlError::Singular`] for the matrix 𝒜 of Sect. 5.
pub const MATRIX_A: &str = "antagonistic matrix A";

/// Options of the Newton solvers of system (40) (eq. (40) of 000_daacad520e10b47d.txt).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonOptions {
    /// Maximum number of Newton iterations (each one a 2×2 solve plus a line search).
    pub max_iterations: usize,
    /// Convergence tolerance on the relative residual:
    /// |τ_e(φ₁₀) + τ_e(φ₂₀) − a₁| ≤ tol·max(|a₁|, |τ_e(φ₁₀)| + |τ_e(φ₂₀)|) and
    /// |σ(φ₁₀) + σ(φ₂₀) − σ_t| ≤ tol·max(|σ_t|, |σ(φ₁₀)| + |σ(φ₂₀)|).
    pub tolerance: f64,
    /// An iterate's 𝒜 counts as singular when
    /// |det 𝒜| ≤ `singular_tolerance`·(|σ(φ₁)σ′(φ₂)| + |σ(φ₂)σ′(φ₁)|).
    pub singular_tolerance: f64,
    /// A converged solution is rejected as [`CtrlError::Singular`] when its relative
    /// determinant (as above) is below this value: near a double root (φ₁₀ ≈ φ₂₀) the
    /// rates after eq. (43) and the law (39) would amplify errors by its inverse.
    pub solution_singular_tolerance: f64,
}

impl Default for NewtonOptions {
    /// `max_iterations = 50`, `tolerance = 1e-15`, `singular_tolerance = 1e-12`,
    /// `solution_singular_tolerance = 1e-6`.
    fn default() -> Self {
        Self {
            max_iterations: 50,
            tolerance: 1e-15,
            singular_tolerance: 1e-12,
            solution_singular_tolerance: 1e-6,
        }
    }
}

/// A solution of system (40) of 000_daacad520e10b47d.txt.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AntagonisticSolution {
    /// φ₁₀, deformation of the first transmission of the gravity-free target system.
    pub phi10: f64,
    /// φ₂₀, deformation of the second transmission of the gravity-free target system.
    pub phi20: f64,
    /// Newton iterations used (0 if the guess already satisfied the tolerance).
    pub iterations: usize,
    /// Euclidean norm of the residual of (40),
    /// ‖(τ_e(φ₁₀) + τ_e(φ₂₀) − a₁, σ(φ₁₀) + σ(φ₂₀) − σ_t)‖.
    pub residual: f64,
}

/// The matrix 𝒜(φ₁, φ₂) = [[σ(φ₁), σ(φ₂)], [∂σ/∂φ(φ₁), ∂σ/∂φ(φ₂)]] of Sect. 5 of
/// 000_daacad520e10b47d.txt (the decoupling matrix of (36), (38) up to a factor, and the
/// Jacobian of system (40)).
///
/// # Errors
/// Errors of [`Transmission::eval`] at either deformation.
pub fn antagonistic_matrix<T: Transmission + ?Sized>(t: &T, phi1: f64, phi2: f64) -> Result<Mat2> {
    let e1 = t.eval(phi1)?;
    let e2 = t.eval(phi2)?;
    Ok(matrix_of(&e1, &e2))
}

fn matrix_of(e1: &TransmissionEval, e2: &TransmissionEval) -> Mat2 {
    [[e1.sigma, e2.sigma], [e1.dsigma, e2.dsigma]]
}

/// The residual of system (40) of 000_daacad520e10b47d.txt at (φ₁₀, φ₂₀):
/// `(τ_e(φ₁₀) + τ_e(φ₂₀) − a₁, σ(φ₁₀) + σ(φ₂₀) − σ_t)`.
///
/// # Errors
/// Errors of [`Transmission::eval`].
pub fn antagonistic_residual<T: Transmission + ?Sized>(
    t: &T,
    phi10: f64,
    phi20: f64,
    a1: f64,
    sigma_t: f64,
) -> Result<(f64, f64)> {
    let e1 = t.eval(phi10)?;
    let e2 = t.eval(phi20)?;
    Ok((e1.tau + e2.tau - a1, e1.sigma + e2.sigma - sigma_t))
}

/// Relative determinant |det m| / (|m₀₀m₁₁| + |m₀₁m₁₀|) (0 when both products vanish).
fn relative_det(m: &Mat2) -> (f64, f64) {
    let [[a, b], [c, d]] = *m;
    let det = a * d - b * c;
    let scale = (a * d).abs() + (b * c).abs();
    let rel = if scale > 0.0 { det.abs() / scale } else { 0.0 };
    (det, rel)
}

/// Solves the 2×2 system m·x = rhs by Cramer's rule, with a relative singularity test
/// |det m| ≤ `singular_tolerance`·(|m₀₀m₁₁| + |m₀₁m₁₀|) → [`CtrlError::Singular`]
/// `{ what }`. Used for the Newton step on (40) and the rates after eq. (43) of
/// 000_daacad520e10b47d.txt.
///
/// # Errors
/// [`CtrlError::NonFinite`] if an entry or the right-hand side is not finite,
/// [`CtrlError::Singular`] as described.
pub fn solve_mat2(
    m: &Mat2,
    rhs: (f64, f64),
    singular_tolerance: f64,
    what: &'static str,
) -> Result<(f64, f64)> {
    let [[a, b], [c, d]] = *m;
    if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()) {
        return Err(CtrlError::NonFinite { what });
    }
    if !(rhs.0.is_finite() && rhs.1.is_finite()) {
        return Err(CtrlError::NonFinite {
            what: "right-hand side of a 2x2 system",
        });
    }
    let (det, rel) = relative_det(m);
    if rel <= singular_tolerance || det == 0.0 || !det.is_finite() {
        return Err(CtrlError::Singular { what });
    }
    let x0 = (d * rhs.0 - b * rhs.1) / det;
    let x1 = (a * rhs.1 - c * rhs.0) / det;
    if x0.is_finite() && x1.is_finite() {
        Ok((x0, x1))
    } else {
        Err(CtrlError::Singular { what })
    }
}

/// The rates of the target deformations, from the formula after eq. (43) of
/// 000_daacad520e10b47d.txt: (φ̇₁₀, φ̇₂₀) = 𝒜⁻¹(φ₁₀, φ₂₀)·(ȧ₁, σ̇_t), where
/// ȧ₁ = −M q^\[3\] − D_q q̈ = σ(φ₁)φ̇₁ + σ(φ₂)φ̇₂ + (∂g/∂q) q̇ (eq. (35)) and
/// σ̇_t = σ′(φ₁)φ̇₁ + σ′(φ₂)φ̇₂ (eq. (37)). `a` is 𝒜 at the solution (see
/// [`antagonistic_matrix`]).
///
/// # Errors
/// [`CtrlError::Singular`]`{ what: "antagonistic matrix A" }` if
/// |det 𝒜| ≤ 1e-12·(|σ₁σ′₂| + |σ₂σ′₁|); [`CtrlError::NonFinite`] for non-finite input.
pub fn antagonistic_rates(a: &Mat2, a1_dot: f64, sigma_t_dot: f64) -> Result<(f64, f64)> {
    solve_mat2(
        a,
        (a1_dot, sigma_t_dot),
        NewtonOptions::default().singular_tolerance,
        MATRIX_A,
    )
}

/// [`antagonistic_rates`] with 𝒜 evaluated at (φ₁₀, φ₂₀) from the characteristic.
///
/// # Errors
/// As [`antagonistic_matrix`] and [`antagonistic_rates`].
pub fn antagonistic_rates_at<T: Transmission + ?Sized>(
    t: &T,
    phi10: f64,
    phi20: f64,
    a1_dot: f64,
    sigma_t_dot: f64,
) -> Result<(f64, f64)> {
    let a = antagonistic_matrix(t, phi10, phi20)?;
    antagonistic_rates(&a, a1_dot, sigma_t_dot)
}

/// Solves system (40) of 000_daacad520e10b47d.txt for (φ₁₀, φ₂₀) by Newton's method from
/// `guess`, with the default [`NewtonOptions`]. See [`solve_antagonistic_with`].
///
/// # Errors
/// As [`solve_antagonistic_with`].
pub fn solve_antagonistic<T: Transmission + ?Sized>(
    t: &T,
    a1: f64,
    sigma_t: f64,
    guess: (f64, f64),
) -> Result<AntagonisticSolution> {
    solve_antagonistic_with(t, a1, sigma_t, guess, &NewtonOptions::default())
}

/// Solves system (40) of 000_daacad520e10b47d.txt,
/// τ_e(φ₁₀) + τ_e(φ₂₀) = a₁, σ(φ₁₀) + σ(φ₂₀) = σ_t, by Newton's method from `guess`.
///
/// Each iteration solves 𝒜(φ₁₀, φ₂₀)·d = −r (𝒜 of Sect. 5 is the Jacobian of (40)) and
/// takes the largest step φ + λd, λ ∈ {1, ½, ¼, …}, that stays inside
/// [`Transmission::domain`] and decreases the scaled merit
/// (r₁/s₁)² + (r₂/s₂)² (Armijo rule; s₁, s₂ fixed from the data and the guess). The
/// iteration converges to the solution of the branch the guess lies on (the swapped pair
/// is the other branch). No allocation.
///
/// # Errors
/// * [`CtrlError::NonFinite`] if `a1`, `sigma_t` or `guess` is not finite;
/// * errors of [`Transmission::eval`] at the guess (e.g. [`CtrlError::OutOfDomain`] for a
///   VSA-II guess with |C sin(φ/2)| ≥ 1);
/// * [`CtrlError::Singular`]`{ what: "antagonistic matrix A" }` when 𝒜 is singular at an
///   iterate (e.g. a symmetric guess φ₁ = φ₂) or nearly singular at the solution (a
///   symmetric solution, see [`NewtonOptions::solution_singular_tolerance`]);
/// * [`CtrlError::NoConvergence`]`{ iterations, residual }` if the iteration bound is hit
///   or the line search stalls (e.g. no solution exists: for the cubic, σ_t < 2K).
pub fn solve_antagonistic_with<T: Transmission + ?Sized>(
    t: &T,
    a1: f64,
    sigma_t: f64,
    guess: (f64, f64),
    opts: &NewtonOptions,
) -> Result<AntagonisticSolution> {
    if !a1.is_finite() {
        return Err(CtrlError::NonFinite {
            what: "a1 (right-hand side of eq. (40))",
        });
    }
    if !sigma_t.is_finite() {
        return Err(CtrlError::NonFinite {
            what: "sigma_t (right-hand side of eq. (40))",
        });
    }
    if !(guess.0.is_finite() && guess.1.is_finite()) {
        return Err(CtrlError::NonFinite {
            what: "guess for (phi10, phi20)",
        });
    }
    let (mut x1, mut x2) = guess;
    let mut e1 = t.eval(x1)?;
    let mut e2 = t.eval(x2)?;
    // Fixed scales of the merit function of the line search.
    let s1 = a1
        .abs()
        .max(e1.tau.abs() + e2.tau.abs())
        .max(f64::MIN_POSITIVE);
    let s2 = sigma_t
        .abs()
        .max(e1.sigma.abs() + e2.sigma.abs())
        .max(f64::MIN_POSITIVE);
    let merit = |r: (f64, f64)| {
        let (u, v) = (r.0 / s1, r.1 / s2);
        u * u + v * v
    };
    let residual_of = |e1: &TransmissionEval, e2: &TransmissionEval| {
        (e1.tau + e2.tau - a1, e1.sigma + e2.sigma - sigma_t)
    };
    let mut r = residual_of(&e1, &e2);
    let mut iterations = 0;
    // Ends converged (`false`) or stalled (`true`).
    let stuck = loop {
        let c1 = a1.abs().max(e1.tau.abs() + e2.tau.abs());
        let c2 = sigma_t.abs().max(e1.sigma.abs() + e2.sigma.abs());
        if r.0.abs() <= opts.tolerance * c1 && r.1.abs() <= opts.tolerance * c2 {
            break false;
        }
        if iterations >= opts.max_iterations {
            return Err(CtrlError::NoConvergence {
                iterations,
                residual: r.0.hypot(r.1),
            });
        }
        iterations += 1;
        let a = matrix_of(&e1, &e2);
        let (d1, d2) = solve_mat2(&a, (-r.0, -r.1), opts.singular_tolerance, MATRIX_A)?;
        let m0 = merit(r);
        let mut lambda = 1.0;
        let mut accepted = None;
        for _ in 0..40 {
            let y1 = x1 + lambda * d1;
            let y2 = x2 + lambda * d2;
            if let (Ok(f1), Ok(f2)) = (t.eval(y1), t.eval(y2)) {
                let ry = residual_of(&f1, &f2);
                if merit(ry) <= (1.0 - 1e-4 * lambda) * m0 {
                    accepted = Some((y1, y2, f1, f2, ry));
                    break;
                }
            }
            lambda *= 0.5;
        }
        match accepted {
            Some((y1, y2, f1, f2, ry)) => {
                let tiny_step = (y1 - x1).abs() <= 4.0 * f64::EPSILON * x1.abs()
                    && (y2 - x2).abs() <= 4.0 * f64::EPSILON * x2.abs();
                (x1, x2, e1, e2, r) = (y1, y2, f1, f2, ry);
                if tiny_step {
                    break true;
                }
            }
            None => break true,
        }
    };
    let it = Iterate {
        x1,
        x2,
        e1,
        e2,
        r,
        iterations,
    };
    if stuck {
        stalled(&it, a1, sigma_t, opts)
    } else {
        accept(&it, opts)
    }
}

/// The last iterate of the Newton solve of (40): the deformations, the characteristic
/// there, the residual and the iterations spent.
#[derive(Clone, Copy)]
struct Iterate {
    x1: f64,
    x2: f64,
    e1: TransmissionEval,
    e2: TransmissionEval,
    r: (f64, f64),
    iterations: usize,
}

/// The iteration cannot make progress: accept at the rounding floor (relative residual
/// ≤ 1e-10), otherwise report non-convergence.
fn stalled(
    it: &Iterate,
    a1: f64,
    sigma_t: f64,
    opts: &NewtonOptions,
) -> Result<AntagonisticSolution> {
    let Iterate { e1, e2, r, .. } = it;
    let c1 = a1.abs().max(e1.tau.abs() + e2.tau.abs());
    let c2 = sigma_t.abs().max(e1.sigma.abs() + e2.sigma.abs());
    let floor = 1e-10_f64.max(opts.tolerance);
    if r.0.abs() <= floor * c1 && r.1.abs() <= floor * c2 {
        accept(it, opts)
    } else {
        check_solution_nonsingular(it, opts)?;
        Err(CtrlError::NoConvergence {
            iterations: it.iterations,
            residual: r.0.hypot(r.1),
        })
    }
}

fn accept(it: &Iterate, opts: &NewtonOptions) -> Result<AntagonisticSolution> {
    check_solution_nonsingular(it, opts)?;
    Ok(AntagonisticSolution {
        phi10: it.x1,
        phi20: it.x2,
        iterations: it.iterations,
        residual: it.r.0.hypot(it.r.1),
    })
}

/// `Singular` when 𝒜 at the iterate is below [`NewtonOptions::solution_singular_tolerance`].
fn check_solution_nonsingular(it: &Iterate, opts: &NewtonOptions) -> Result<()> {
    let (_, rel) = relative_det(&matrix_of(&it.e1, &it.e2));
    if rel <= opts.solution_singular_tolerance {
        return Err(CtrlError::Singular { what: MATRIX_A });
    }
    Ok(())
}

/// Warm-started solver of system (40) for one antagonistic joint (Sect. 5 of
/// 000_daacad520e10b47d.txt: "Once a specific solution has been chosen at t = 0, the
/// process is repeated on line and a local numerical search around the previous solution
/// generates a single update").
///
/// * The first call of [`AntagonisticNewton::solve`] (and the first after
///   [`AntagonisticNewton::reset`]) starts Newton from the **measured** deformations
///   (φ₁, φ₂) = (q − θ₁, q − θ₂) and chooses the branch with the same ordering
///   (sign(φ₁₀ − φ₂₀) = sign(φ₁ − φ₂)), swapping the pair if needed — by the symmetry of
///   (40) the swapped pair is also a solution. This matches the initial state matching
///   σ_t(0) = σ_t0(0) of Sect. 5.
/// * Every later call starts from the previous solution, or — with extrapolation on (the
///   default) and two previous solutions available — from the linear predictor
///   2x_k − x_{k−1}, which saves about one iteration per call on a uniformly sampled
///   trajectory. If that start fails, the plain previous solution and then the measured
///   deformations are tried; if all fail, the error is returned and the previous solution
///   kept.
///
/// One instance per joint; it holds only a few numbers (no allocation, `Copy`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AntagonisticNewton {
    options: NewtonOptions,
    extrapolate: bool,
    previous: Option<(f64, f64)>,
    before_previous: Option<(f64, f64)>,
    last_iterations: usize,
    last_residual: f64,
    solves: u64,
    total_iterations: u64,
}

impl Default for AntagonisticNewton {
    fn default() -> Self {
        Self::new(NewtonOptions::default())
    }
}

impl AntagonisticNewton {
    /// A solver with the given options, extrapolation on and no previous solution.
    #[must_use]
    pub const fn new(options: NewtonOptions) -> Self {
        Self {
            options,
            extrapolate: true,
            previous: None,
            before_previous: None,
            last_iterations: 0,
            last_residual: 0.0,
            solves: 0,
            total_iterations: 0,
        }
    }

    /// Turns the linear predictor from the last two solutions on or off (builder style).
    /// Off, every call starts exactly at the previous solution (the text's "local
    /// numerical search around the previous solution"); on, at 2x_k − x_{k−1}.
    #[must_use]
    pub const fn with_extrapolation(mut self, on: bool) -> Self {
        self.extrapolate = on;
        self
    }

    /// The options.
    #[must_use]
    pub const fn options(&self) -> &NewtonOptions {
        &self.options
    }

    /// Forgets the previous solutions: the next solve chooses the branch again from the
    /// measured deformations. The statistics are kept.
    pub fn reset(&mut self) {
        self.previous = None;
        self.before_previous = None;
    }

    /// The previous solution (φ₁₀, φ₂₀), if any.
    #[must_use]
    pub const fn previous(&self) -> Option<(f64, f64)> {
        self.previous
    }

    /// Iterations of the last successful solve (including failed starts), for logging.
    #[must_use]
    pub const fn last_iterations(&self) -> usize {
        self.last_iterations
    }

    /// Residual norm of (40) at the last successful solve, for logging.
    #[must_use]
    pub const fn last_residual(&self) -> f64 {
        self.last_residual
    }

    /// Number of successful solves since construction.
    #[must_use]
    pub const fn solves(&self) -> u64 {
        self.solves
    }

    /// Mean Newton iterations per successful solve (0 before the first solve).
    #[must_use]
    #[allow(clippy::cast_precision_loss)]
    pub fn mean_iterations(&self) -> f64 {
        if self.solves == 0 {
            0.0
        } else {
            self.total_iterations as f64 / self.solves as f64
        }
    }

    /// One update of (φ₁₀, φ₂₀) from system (40) of 000_daacad520e10b47d.txt for the
    /// current right-hand sides `a1` = g(q) + τ_e(φ₁) + τ_e(φ₂) and
    /// `sigma_t` = σ(φ₁) + σ(φ₂), warm-started from the previous solution; `measured` =
    /// (φ₁, φ₂) = (q − θ₁, q − θ₂) selects the branch at start-up (see the type docs).
    ///
    /// # Errors
    /// As [`solve_antagonistic_with`]; on error the previous solution is kept.
    pub fn solve<T: Transmission + ?Sized>(
        &mut self,
        t: &T,
        a1: f64,
        sigma_t: f64,
        measured: (f64, f64),
    ) -> Result<AntagonisticSolution> {
        let mut spent = 0;
        let mut found = None;
        if let Some(prev) = self.previous {
            let predicted = match (self.extrapolate, self.before_previous) {
                (true, Some(pp)) => {
                    let g = (2.0 * prev.0 - pp.0, 2.0 * prev.1 - pp.1);
                    // keep the predictor on the branch of prev (never across φ₁ = φ₂)
                    ((g.0 - g.1) * (prev.0 - prev.1) > 0.0).then_some(g)
                }
                _ => None,
            };
            for guess in [predicted, Some(prev)].into_iter().flatten() {
                match solve_antagonistic_with(t, a1, sigma_t, guess, &self.options) {
                    Ok(s) if (s.phi10 - s.phi20) * (prev.0 - prev.1) > 0.0 => {
                        found = Some(s);
                        break;
                    }
                    Ok(s) => spent += s.iterations,
                    Err(err) => spent += failed_iterations(&err),
                }
            }
        }
        let sol = match found {
            Some(s) => s,
            None => self.start_up(t, a1, sigma_t, measured)?,
        };
        let iterations = sol.iterations + spent;
        self.before_previous = self.previous;
        self.previous = Some((sol.phi10, sol.phi20));
        self.last_iterations = iterations;
        self.last_residual = sol.residual;
        self.solves += 1;
        self.total_iterations += iterations as u64;
        Ok(AntagonisticSolution { iterations, ..sol })
    }

    fn start_up<T: Transmission + ?Sized>(
        &self,
        t: &T,
        a1: f64,
        sigma_t: f64,
        measured: (f64, f64),
    ) -> Result<AntagonisticSolution> {
        let s = solve_antagonistic_with(t, a1, sigma_t, measured, &self.options)?;
        let order_measured = measured.0 - measured.1;
        let order_solution = s.phi10 - s.phi20;
        if order_measured * order_solution < 0.0 {
            Ok(AntagonisticSolution {
                phi10: s.phi20,
                phi20: s.phi10,
                ..s
            })
        } else {
            Ok(s)
        }
    }
}

/// Work done by a failed solve, for the statistics.
fn failed_iterations(err: &CtrlError) -> usize {
    match err {
        CtrlError::NoConvergence { iterations, .. } => *iterations,
        _ => 1,
    }
}
