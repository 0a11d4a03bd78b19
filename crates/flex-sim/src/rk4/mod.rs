//! Fixed-step classic Runge–Kutta (RK4) integration of a closed loop, the run drivers and the
//! gravity-free-twin runner (DESIGN §1 flex-sim, §5).
//!
//! * [`Plant`]: ẋ = f(t, x, u) plus how to turn a state into a logged
//!   [`Sample`](crate::sink::Sample).
//! * [`Controller`]: u = k(t, x), full-state feedback (the laws of 000_daacad520e10b47d.txt,
//!   e.g. (13), (19–21), (26), (39), are functions of the whole state).
//! * [`Rk4`]: the integrator; owns every buffer (allocated in [`Rk4::new`]), so
//!   [`Rk4::step`] allocates nothing, and never touches files.
//! * [`Sim`]: one (plant, controller, state) triple with `step` and `run`.
//! * [`TwinSim`]: two [`Sim`]s advanced in lockstep with the same `dt` and [`ControlMode`],
//!   logged on [`Channel::Robot`](crate::sink::Channel::Robot) and
//!   [`Channel::Twin`](crate::sink::Channel::Twin) — the gravity-loaded plant and its
//!   gravity-free twin with matched initial conditions, for the "q ≡ q₀" checks of DESIGN §5.
//!
//! Classic RK4 with step h, from (tₖ, xₖ):
//! k₁ = f(tₖ, xₖ, u₁), k₂ = f(tₖ + h/2, xₖ + h/2·k₁, u₂), k₃ = f(tₖ + h/2, xₖ + h/2·k₂, u₃),
//! k₄ = f(tₖ + h, xₖ + h·k₃, u₄), xₖ₊₁ = xₖ + h/6·(k₁ + 2k₂ + 2k₃ + k₄).
//! In [`ControlMode::Continuous`] uᵢ = k(stage time, stage state): the closed loop
//! ẋ = f(t, x, k(t, x)) is integrated with 4th-order accuracy, which is what makes the
//! papers' q ≡ q₀ checkable to 1e-6 rad. In [`ControlMode::Sampled`] u₁ = … = u₄ is the value
//! held since the last control instant: by default k(tₖ, xₖ) (zero-order hold), or with
//! [`Hold::Predictive`] k(tₖ + T/2, x̂(tₖ + T/2)) at the state a predictor plant predicts half
//! a period ahead (second order in the period T).

use crate::error::Result;
use crate::sink::{SampleDims, SampleMut};

/// The open-loop dynamics ẋ = f(t, x, u) of a simulated system, and its logged outputs.
pub trait Plant {
    /// Size of the state x.
    fn state_dim(&self) -> usize;
    /// Size of the input u (motor torques, and stiffness inputs where there are).
    fn input_dim(&self) -> usize;
    /// Writes ẋ = f(t, x, u) into `dx` (`x` and `dx` of size `state_dim`, `u` of size
    /// `input_dim`). Must not allocate (it runs four times per step).
    fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()>;
    /// Sizes of the fields [`Plant::observe`] fills.
    fn sample_dims(&self) -> SampleDims;
    /// Maps a state and the input applied at that state to the logged fields q, q̇, θ, θ̇, τ, σ,
    /// τ_J, τ̇_J (DESIGN §6; antagonistic motors listed all first motors, then all second
    /// motors). Called once per log record: write into `out`, do not allocate.
    fn observe(&mut self, t: f64, x: &[f64], u: &[f64], out: SampleMut<'_>) -> Result<()>;
}

/// A feedback law u = k(t, x) reading the full plant state.
pub trait Controller {
    /// Size of u; must equal the plant's `input_dim`.
    fn input_dim(&self) -> usize;
    /// Writes u = k(t, x) into `u` (zeroed before the call). Must not allocate. A
    /// [`flex_ctrl::CtrlError`] converts into [`SimError::Ctrl`](crate::SimError::Ctrl) with `?`.
    fn compute(&mut self, t: f64, x: &[f64], u: &mut [f64]) -> Result<()>;
    /// Forgets what the controller carries from call to call (the internal dynamics of a
    /// dynamic feedforward, Newton warm starts, …); [`Sim::reset`] calls it. A no-op by
    /// default.
    fn reset(&mut self) {}
}

/// A reference signal logged on [`Channel::Reference`](crate::sink::Channel::Reference) (e.g. q_d(t) with its derivatives, or
/// the twin-free targets θ_d, τ_d of a feedforward). Fill only the fields that apply and give
/// the others size 0 in [`ReferenceSignal::dims`].
pub trait ReferenceSignal {
    /// Sizes of the fields [`ReferenceSignal::sample`] fills.
    fn dims(&self) -> SampleDims;
    /// Writes the reference at time `t`.
    fn sample(&mut self, t: f64, out: SampleMut<'_>) -> Result<()>;
}

/// `Plant`, `Controller` and `ReferenceSignal` for `&mut T` and `Box<T>`: forward every call.
macro_rules! forward {
    ($($wrapper:ty),*) => {$(
        impl<T: Plant + ?Sized> Plant for $wrapper {
            fn state_dim(&self) -> usize {
                (**self).state_dim()
            }
            fn input_dim(&self) -> usize {
                (**self).input_dim()
            }
            fn derivative(&mut self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) -> Result<()> {
                (**self).derivative(t, x, u, dx)
            }
            fn sample_dims(&self) -> SampleDims {
                (**self).sample_dims()
            }
            fn observe(&mut self, t: f64, x: &[f64], u: &[f64], out: SampleMut<'_>) -> Result<()> {
                (**self).observe(t, x, u, out)
            }
        }

        impl<T: Controller + ?Sized> Controller for $wrapper {
            fn input_dim(&self) -> usize {
                (**self).input_dim()
            }
            fn compute(&mut self, t: f64, x: &[f64], u: &mut [f64]) -> Result<()> {
                (**self).compute(t, x, u)
            }
            fn reset(&mut self) {
                (**self).reset();
            }
        }

        impl<T: ReferenceSignal + ?Sized> ReferenceSignal for $wrapper {
            fn dims(&self) -> SampleDims {
                (**self).dims()
            }
            fn sample(&mut self, t: f64, out: SampleMut<'_>) -> Result<()> {
                (**self).sample(t, out)
            }
        }
    )*};
}
forward!(&mut T, Box<T>);

/// The controller u ≡ 0 (open loop, or a plant without inputs when `n` = 0).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ZeroController {
    n: usize,
}

impl ZeroController {
    /// u ≡ 0 of size `n`.
    pub fn new(n: usize) -> Self {
        ZeroController { n }
    }
}

impl Controller for ZeroController {
    fn input_dim(&self) -> usize {
        self.n
    }
    fn compute(&mut self, _t: f64, _x: &[f64], u: &mut [f64]) -> Result<()> {
        u.fill(0.0);
        Ok(())
    }
}

/// A controller from a closure `(t, x, u) -> Result<()>` (open-loop inputs such as
/// τ₀ = sin(0.1πt) of Sect. 2.1 of 000_daacad520e10b47d.txt, test laws, …).
pub struct FnController<F> {
    n: usize,
    f: F,
}

impl<F> FnController<F>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<()>,
{
    /// Wraps `f` as a controller with `n` inputs.
    pub fn new(n: usize, f: F) -> Self {
        FnController { n, f }
    }
}

impl<F> Controller for FnController<F>
where
    F: FnMut(f64, &[f64], &mut [f64]) -> Result<()>,
{
    fn input_dim(&self) -> usize {
        self.n
    }
    fn compute(&mut self, t: f64, x: &[f64], u: &mut [f64]) -> Result<()> {
        (self.f)(t, x, u)
    }
}

impl<F> std::fmt::Debug for FnController<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FnController")
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

/// When the controller is evaluated (DESIGN §5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlMode {
    /// At every RK4 stage, at the stage's (t, x): the closed loop is integrated as one smooth
    /// ODE (4th order). Used for the papers' exact-cancellation checks.
    Continuous,
    /// Sampled control: the controller is evaluated at t₀ + j·`period` and its output held
    /// while the plant is sub-stepped with dt — a zero-order hold by default, or a
    /// [`Hold::Predictive`] midpoint hold (see [`Rk4::set_hold`]). `period` must be a
    /// positive integer multiple of dt within 1e-9 s. Used by `panda-elastic-fl` (1 kHz).
    Sampled {
        /// Control period \[s\].
        period: f64,
    },
}

/// How a sampled controller's output is held over a control period ([`ControlMode::Sampled`]).
///
/// With period T and control instants tₖ = t₀ + j·T:
///
/// * [`Hold::ZeroOrder`] (the default): uₖ = k(tₖ, xₖ), held over [tₖ, tₖ + T). A law that is
///   exact in continuous time (the papers' cancellation and linearization laws) is then only
///   first-order accurate in T: the loop sees the input of the start of the period all along.
/// * [`Hold::Predictive`]: the law is evaluated at the middle of the period, at the state its
///   own model predicts there. At tₖ a *predictor* plant (the controller's model of the robot,
///   given to [`Sim::with_predictive_hold`] or [`Rk4::step_with_predictor`]) is integrated from
///   (tₖ, xₖ) over T/2 with the input held since the previous instant, giving x̂(tₖ + T/2);
///   then uₖ = k(tₖ + T/2, x̂(tₖ + T/2)) is held over [tₖ, tₖ + T). This is the midpoint rule
///   for the held input, so the hold is second-order accurate in T.
///
/// The prediction is ⌈m/2⌉ classic RK4 steps of T/(2⌈m/2⌉) ≤ dt, m = T/dt the integration
/// steps per period (so the prediction is as accurate and as stable as the simulation itself).
/// At the first control instant after construction or [`Rk4::reset`] there is no previous
/// input: the predictor is then driven by k(tₖ, xₖ) (one extra controller call).
///
/// Trade-off of [`Hold::Predictive`]:
/// * cost: one prediction over T/2 per control period with the predictor — 4⌈m/2⌉
///   predictor-derivative evaluations against the 4m plant evaluations of the period's m
///   steps, so about 50 % more dynamics evaluations (measured: +0 to +60 % wall time on the
///   built-in scenarios at 1 ms) — and no extra controller call after the first instant;
///   allocation-free (buffers sized at construction);
/// * accuracy: the error of a held exact law falls as T² instead of T (measured ratio ≈ 4
///   when T is halved, against ≈ 2 for the zero-order hold);
/// * it needs the controller's model of the plant. In the built-in scenarios the controllers
///   know the exact model, so the predictor is a copy of the simulated plant. With a wrong
///   model the predicted midpoint state x̂ is off by O(T·Δf) (Δf the model's error in ẋ), so
///   the law is evaluated at a slightly wrong state: the result degrades gracefully towards
///   (and, for gross model errors, possibly past) the zero-order hold, and the exactness of a
///   cancellation law is lost anyway for the part of the dynamics the model gets wrong;
/// * it only applies to [`ControlMode::Sampled`]: asking for it in continuous mode is an
///   `InvalidOption` error (the controller already runs at every RK4 stage there).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub enum Hold {
    /// Zero-order hold of k(tₖ, xₖ) (first order in the control period).
    #[default]
    ZeroOrder,
    /// Midpoint hold of k(tₖ + T/2, x̂(tₖ + T/2)) with x̂ from a predictor plant (second order).
    Predictive,
}

impl Hold {
    /// The command-line / Python name: `"zoh"` or `"predictive"`.
    pub fn name(self) -> &'static str {
        match self {
            Hold::ZeroOrder => "zoh",
            Hold::Predictive => "predictive",
        }
    }
}

/// Tolerance \[s\] for "the control period is an integer multiple of dt".
pub const PERIOD_TOLERANCE: f64 = 1e-9;

mod integrator;
mod run;

pub use integrator::Rk4;
pub use run::{RunStats, Sim, TwinSim, steps_for};
