//! Fixed-step classic Runge–Kutta (RK4) integration of a closed loop, the run drivers and the
//! gravity-free-twin runner (DESIGN §1 flex-sim, §5).
//!
//! * [`Plant`]: ẋ = f(t, x, u) plus how to turn a state into a logged [`Sample`].
//! * [`Controller`]: u = k(t, x), full-state feedback (the laws of 000_daacad520e10b47d.txt,
//!   e.g. (13), (19–21), (26), (39), are functions of the whole state).
//! * [`Rk4`]: the integrator; owns every buffer (allocated in [`Rk4::new`]), so
//!   [`Rk4::step`] allocates nothing, and never touches files.
//! * [`Sim`]: one (plant, controller, state) triple with `step` and `run`.
//! * [`TwinSim`]: two [`Sim`]s advanced in lockstep with the same `dt` and [`ControlMode`],
//!   logged on [`Channel::Robot`] and [`Channel::Twin`] — the gravity-loaded plant and its
//!   gravity-free twin with matched initial conditions, for the "q ≡ q₀" checks of DESIGN §5.
//!
//! Classic RK4 with step h, from (tₖ, xₖ):
//! k₁ = f(tₖ, xₖ, u₁), k₂ = f(tₖ + h/2, xₖ + h/2·k₁, u₂), k₃ = f(tₖ + h/2, xₖ + h/2·k₂, u₃),
//! k₄ = f(tₖ + h, xₖ + h·k₃, u₄), xₖ₊₁ = xₖ + h/6·(k₁ + 2k₂ + 2k₃ + k₄).
//! In [`ControlMode::Continuous`] uᵢ = k(stage time, stage state): the closed loop
//! ẋ = f(t, x, k(t, x)) is integrated with 4th-order accuracy, which is what makes the
//! papers' q ≡ q₀ checkable to 1e-6 rad. In [`ControlMode::Sampled`] u₁ = … = u₄ is the value
//! held (zero-order hold) since the last control instant.

use crate::error::{Result, SimError, check_finite, check_len};
use crate::sink::{Channel, Sample, SampleDims, SampleMut, Sink};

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
    /// Maps a state and the input applied at that state to the logged fields q, q̇, θ, θ̇, τ, σ
    /// (DESIGN §6; antagonistic motors listed all first motors, then all second motors).
    fn observe(&mut self, t: f64, x: &[f64], u: &[f64], out: SampleMut<'_>) -> Result<()>;
}

/// A feedback law u = k(t, x) reading the full plant state.
pub trait Controller {
    /// Size of u; must equal the plant's `input_dim`.
    fn input_dim(&self) -> usize;
    /// Writes u = k(t, x) into `u` (zeroed before the call). Must not allocate. A
    /// [`flex_ctrl::CtrlError`] converts into [`SimError::Ctrl`] with `?`.
    fn compute(&mut self, t: f64, x: &[f64], u: &mut [f64]) -> Result<()>;
}

/// A reference signal logged on [`Channel::Reference`] (e.g. q_d(t) with its derivatives, or
/// the twin-free targets θ_d, τ_d of a feedforward). Fill only the fields that apply and give
/// the others size 0 in [`ReferenceSignal::dims`].
pub trait ReferenceSignal {
    /// Sizes of the fields [`ReferenceSignal::sample`] fills.
    fn dims(&self) -> SampleDims;
    /// Writes the reference at time `t`.
    fn sample(&mut self, t: f64, out: SampleMut<'_>) -> Result<()>;
}

impl<T: Plant + ?Sized> Plant for &mut T {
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

impl<T: Plant + ?Sized> Plant for Box<T> {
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

impl<T: Controller + ?Sized> Controller for &mut T {
    fn input_dim(&self) -> usize {
        (**self).input_dim()
    }
    fn compute(&mut self, t: f64, x: &[f64], u: &mut [f64]) -> Result<()> {
        (**self).compute(t, x, u)
    }
}

impl<T: Controller + ?Sized> Controller for Box<T> {
    fn input_dim(&self) -> usize {
        (**self).input_dim()
    }
    fn compute(&mut self, t: f64, x: &[f64], u: &mut [f64]) -> Result<()> {
        (**self).compute(t, x, u)
    }
}

impl<T: ReferenceSignal + ?Sized> ReferenceSignal for Box<T> {
    fn dims(&self) -> SampleDims {
        (**self).dims()
    }
    fn sample(&mut self, t: f64, out: SampleMut<'_>) -> Result<()> {
        (**self).sample(t, out)
    }
}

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
    /// Zero-order hold: the controller is evaluated at t₀ + j·`period` and its output held
    /// while the plant is sub-stepped with dt. `period` must be a positive integer multiple of
    /// dt within 1e-9 s. Used by `panda-elastic-fl` (1 kHz).
    Sampled {
        /// Control period \[s\].
        period: f64,
    },
}

/// Tolerance \[s\] for "the control period is an integer multiple of dt".
pub const PERIOD_TOLERANCE: f64 = 1e-9;

/// Fixed-step classic RK4 integrator of a closed loop (module docs give the scheme).
///
/// Owns its stage buffers (allocated in [`Rk4::new`]); [`Rk4::step`] allocates nothing. Time is
/// computed as t₀ + k·dt from the step counter k, so it does not drift.
#[derive(Debug, Clone)]
pub struct Rk4 {
    dt: f64,
    mode: ControlMode,
    /// Steps per control period (1 in continuous mode).
    hold_steps: u64,
    state_dim: usize,
    input_dim: usize,
    t0: f64,
    steps: u64,
    k1: Vec<f64>,
    k2: Vec<f64>,
    k3: Vec<f64>,
    k4: Vec<f64>,
    xs: Vec<f64>,
    /// The input applied at (tₖ, xₖ): held value (sampled) or stage-1 value (continuous).
    u: Vec<f64>,
    /// Whether `u` belongs to the current (tₖ, xₖ).
    u_valid: bool,
    /// Stage input (continuous mode).
    us: Vec<f64>,
}

impl Rk4 {
    /// An integrator for a plant with `state_dim` states and `input_dim` inputs, step `dt` \[s\],
    /// starting at t = 0. Errors: `InvalidOption` for dt ≤ 0 or non-finite, or a sampled
    /// period that is not a positive integer multiple of dt within [`PERIOD_TOLERANCE`].
    pub fn new(dt: f64, mode: ControlMode, state_dim: usize, input_dim: usize) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::invalid_option(
                "dt",
                format!("the time step must be finite and > 0, got {dt}"),
            ));
        }
        let hold_steps = match mode {
            ControlMode::Continuous => 1,
            ControlMode::Sampled { period } => hold_steps(period, dt)?,
        };
        Ok(Rk4 {
            dt,
            mode,
            hold_steps,
            state_dim,
            input_dim,
            t0: 0.0,
            steps: 0,
            k1: vec![0.0; state_dim],
            k2: vec![0.0; state_dim],
            k3: vec![0.0; state_dim],
            k4: vec![0.0; state_dim],
            xs: vec![0.0; state_dim],
            u: vec![0.0; input_dim],
            u_valid: false,
            us: vec![0.0; input_dim],
        })
    }

    /// An integrator sized for `plant`, checking that `controller` has the plant's input size.
    pub fn for_system<P: Plant + ?Sized, C: Controller + ?Sized>(
        plant: &P,
        controller: &C,
        dt: f64,
        mode: ControlMode,
    ) -> Result<Self> {
        check_len(
            "controller input",
            plant.input_dim(),
            controller.input_dim(),
        )?;
        Rk4::new(dt, mode, plant.state_dim(), plant.input_dim())
    }

    /// Time step \[s\].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Size of the state.
    pub fn state_dim(&self) -> usize {
        self.state_dim
    }

    /// Size of the input.
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Control mode.
    pub fn mode(&self) -> ControlMode {
        self.mode
    }

    /// Integration steps per control period (1 in continuous mode).
    pub fn steps_per_control(&self) -> u64 {
        self.hold_steps
    }

    /// Current simulated time tₖ = t₀ + k·dt \[s\].
    pub fn time(&self) -> f64 {
        self.t0 + self.steps as f64 * self.dt
    }

    /// Steps taken since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Restarts the clock at `t0` (step counter 0) and forgets the held input.
    pub fn reset(&mut self, t0: f64) {
        self.t0 = t0;
        self.steps = 0;
        self.u_valid = false;
    }

    /// Declares that the state was changed from outside: in continuous mode the cached input is
    /// recomputed; in sampled mode the held value stays until the next control instant (as on a
    /// real controller).
    pub fn state_changed(&mut self) {
        if matches!(self.mode, ControlMode::Continuous) {
            self.u_valid = false;
        }
    }

    /// Declares that the controller's output changed without the state changing (a new
    /// command pushed into a [`crate::HeldInput`]): the cached input is recomputed at the next
    /// evaluation, in both modes.
    pub fn input_changed(&mut self) {
        self.u_valid = false;
    }

    /// The input applied at the current (tₖ, xₖ): the value held since the last control
    /// instant (sampled), or k(tₖ, xₖ) (continuous). Calls the controller only if that value is
    /// not known yet — at most once per control instant; the next [`Rk4::step`] reuses it as
    /// its first-stage input, so logging does not add controller calls.
    pub fn current_input<C: Controller + ?Sized>(
        &mut self,
        controller: &mut C,
        x: &[f64],
    ) -> Result<&[f64]> {
        self.ensure_input(controller, x)?;
        Ok(&self.u)
    }

    /// The last input computed (possibly stale; see [`Rk4::current_input`]).
    pub fn last_input(&self) -> &[f64] {
        &self.u
    }

    fn ensure_input<C: Controller + ?Sized>(
        &mut self,
        controller: &mut C,
        x: &[f64],
    ) -> Result<()> {
        if self.u_valid {
            return Ok(());
        }
        check_len("state", self.state_dim, x.len())?;
        let t = self.time();
        self.u.fill(0.0);
        controller
            .compute(t, x, &mut self.u)
            .map_err(|e| SimError::controller_failed_at(t, e))?;
        check_finite("controller output", t, &self.u)?;
        self.u_valid = true;
        Ok(())
    }

    /// Advances `x` from tₖ to tₖ₊₁ = tₖ + dt by one RK4 step. Allocates nothing.
    ///
    /// On error `x` and the clock are left unchanged. Errors: `DimensionMismatch` if `x` is not
    /// of size `state_dim`; `NonFinite { t }` if the controller output (at the stage time), a
    /// stage derivative (at the stage time) or the new state (at tₖ₊₁) is NaN/inf; whatever the
    /// plant or controller returns.
    pub fn step<P: Plant + ?Sized, C: Controller + ?Sized>(
        &mut self,
        plant: &mut P,
        controller: &mut C,
        x: &mut [f64],
    ) -> Result<()> {
        check_len("state", self.state_dim, x.len())?;
        self.ensure_input(controller, x)?;
        let t = self.time();
        let h = self.dt;
        let continuous = matches!(self.mode, ControlMode::Continuous);
        let Rk4 {
            k1,
            k2,
            k3,
            k4,
            xs,
            u,
            us,
            ..
        } = self;

        // Stage 1 at (t, x) with the input applied at (t, x).
        plant.derivative(t, x, u, k1)?;
        check_finite("state derivative", t, k1)?;

        // Stage 2 at (t + h/2, x + h/2 k1).
        let th = t + 0.5 * h;
        axpy_to(xs, x, 0.5 * h, k1);
        stage(plant, controller, continuous, th, xs, u, us, k2)?;

        // Stage 3 at (t + h/2, x + h/2 k2).
        axpy_to(xs, x, 0.5 * h, k2);
        stage(plant, controller, continuous, th, xs, u, us, k3)?;

        // Stage 4 at (t + h, x + h k3).
        let t1 = t + h;
        axpy_to(xs, x, h, k3);
        stage(plant, controller, continuous, t1, xs, u, us, k4)?;

        // x_{k+1} = x + h/6 (k1 + 2 k2 + 2 k3 + k4), checked before it replaces x.
        let c = h / 6.0;
        for (((((o, xi), a), b), d), e) in xs
            .iter_mut()
            .zip(x.iter())
            .zip(k1.iter())
            .zip(k2.iter())
            .zip(k3.iter())
            .zip(k4.iter())
        {
            *o = xi + c * (a + 2.0 * b + 2.0 * d + e);
        }
        let t_next = self.t0 + (self.steps + 1) as f64 * h;
        check_finite("state", t_next, &self.xs)?;
        x.copy_from_slice(&self.xs);
        self.steps += 1;
        // Continuous: the next step needs k(t_{k+1}, x_{k+1}). Sampled: the held value stays
        // valid until the next multiple of the control period.
        self.u_valid = !continuous && !self.steps.is_multiple_of(self.hold_steps);
        Ok(())
    }
}

/// Number of dt steps in a control period, or `InvalidOption`.
fn hold_steps(period: f64, dt: f64) -> Result<u64> {
    if !(period.is_finite() && period > 0.0) {
        return Err(SimError::invalid_option(
            "control period",
            format!("the control period must be finite and > 0, got {period}"),
        ));
    }
    let m = (period / dt).round();
    if m < 1.0 || (period - m * dt).abs() > PERIOD_TOLERANCE || m > 1e15 {
        return Err(SimError::invalid_option(
            "control period",
            format!(
                "the control period {period} s must be a positive integer multiple of dt = {dt} s \
                 (within {PERIOD_TOLERANCE} s)"
            ),
        ));
    }
    // m is a positive integer-valued float below 1e15, so the conversion is exact.
    Ok(m as u64)
}

/// `out = x + a·k` (all of the same size).
fn axpy_to(out: &mut [f64], x: &[f64], a: f64, k: &[f64]) {
    for ((o, xi), ki) in out.iter_mut().zip(x.iter()).zip(k.iter()) {
        *o = xi + a * ki;
    }
}

/// One RK4 stage derivative at (t, xs), with the controller evaluated there (continuous) or the
/// held input (sampled).
#[allow(clippy::too_many_arguments)]
fn stage<P: Plant + ?Sized, C: Controller + ?Sized>(
    plant: &mut P,
    controller: &mut C,
    continuous: bool,
    t: f64,
    xs: &[f64],
    u_held: &[f64],
    us: &mut [f64],
    dx: &mut [f64],
) -> Result<()> {
    if continuous {
        us.fill(0.0);
        controller
            .compute(t, xs, us)
            .map_err(|e| SimError::controller_failed_at(t, e))?;
        check_finite("controller output", t, us)?;
        plant.derivative(t, xs, us, dx)?;
    } else {
        plant.derivative(t, xs, u_held, dx)?;
    }
    check_finite("state derivative", t, dx)
}

/// Number of steps for a run of `duration` seconds: the first step time at or past `duration`
/// (a duration within 1e-9 relative of a multiple of dt gives exactly that multiple).
pub fn steps_for(duration: f64, dt: f64) -> Result<u64> {
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(SimError::invalid_option(
            "duration",
            format!("the duration must be finite and >= 0, got {duration}"),
        ));
    }
    let n = (duration / dt * (1.0 - 1e-9)).ceil();
    if n > 1e15 {
        return Err(SimError::invalid_option(
            "duration",
            format!("{duration} s at dt = {dt} s is too many steps"),
        ));
    }
    // 0 <= n <= 1e15 and integer-valued: the conversion is exact.
    Ok(n.max(0.0) as u64)
}

fn check_log_every(log_every: usize) -> Result<u64> {
    if log_every == 0 {
        return Err(SimError::invalid_option(
            "log_every",
            "must be at least 1 (log every step)",
        ));
    }
    Ok(log_every as u64)
}

/// What a run did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunStats {
    /// Integration steps taken.
    pub steps: u64,
    /// Records handed to the sink (all channels).
    pub records: u64,
    /// Simulated time at the end \[s\].
    pub t_end: f64,
}

/// One simulated system: a plant, its controller, the state and the integrator.
///
/// All buffers (integrator stages, the logged sample, the reference sample) are allocated in
/// [`Sim::new`] / [`Sim::with_reference`]; [`Sim::step`] allocates nothing.
pub struct Sim<P, C> {
    plant: P,
    controller: C,
    x: Vec<f64>,
    rk4: Rk4,
    sample: Sample,
    reference: Option<(Box<dyn ReferenceSignal + Send>, Sample)>,
}

impl<P: std::fmt::Debug, C: std::fmt::Debug> std::fmt::Debug for Sim<P, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sim")
            .field("plant", &self.plant)
            .field("controller", &self.controller)
            .field("x", &self.x)
            .field("rk4", &self.rk4)
            .field("has_reference", &self.reference.is_some())
            .finish()
    }
}

impl<P: Plant, C: Controller> Sim<P, C> {
    /// A system at t = 0 in state `x0`. Errors: `DimensionMismatch` (x0 vs `state_dim`,
    /// controller vs plant input size), `NonFinite` (x0), `InvalidOption` (dt, mode; see
    /// [`Rk4::new`]).
    pub fn new(plant: P, controller: C, x0: &[f64], dt: f64, mode: ControlMode) -> Result<Self> {
        let rk4 = Rk4::for_system(&plant, &controller, dt, mode)?;
        check_len("initial state", plant.state_dim(), x0.len())?;
        check_finite("initial state", 0.0, x0)?;
        let sample = Sample::new(plant.sample_dims());
        Ok(Sim {
            plant,
            controller,
            x: x0.to_vec(),
            rk4,
            sample,
            reference: None,
        })
    }

    /// Attaches a reference signal, logged on [`Channel::Reference`] at every logged step.
    pub fn with_reference(mut self, reference: Box<dyn ReferenceSignal + Send>) -> Self {
        let s = Sample::new(reference.dims());
        self.reference = Some((reference, s));
        self
    }

    /// Restarts at time `t0` in state `x`.
    pub fn reset(&mut self, t0: f64, x: &[f64]) -> Result<()> {
        check_len("state", self.x.len(), x.len())?;
        check_finite("state", t0, x)?;
        self.x.copy_from_slice(x);
        self.rk4.reset(t0);
        Ok(())
    }

    /// One RK4 step (allocation-free).
    pub fn step(&mut self) -> Result<()> {
        self.rk4
            .step(&mut self.plant, &mut self.controller, &mut self.x)
    }

    /// Current simulated time \[s\].
    pub fn t(&self) -> f64 {
        self.rk4.time()
    }

    /// Current state.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// Overwrites the current state (e.g. a disturbance); see [`Rk4::state_changed`].
    pub fn set_state(&mut self, x: &[f64]) -> Result<()> {
        check_len("state", self.x.len(), x.len())?;
        check_finite("state", self.rk4.time(), x)?;
        self.x.copy_from_slice(x);
        self.rk4.state_changed();
        Ok(())
    }

    /// The input applied at the current time (see [`Rk4::current_input`]).
    pub fn current_input(&mut self) -> Result<&[f64]> {
        self.rk4.current_input(&mut self.controller, &self.x)
    }

    /// The integrator (dt, mode, step count).
    pub fn integrator(&self) -> &Rk4 {
        &self.rk4
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The plant, mutably.
    pub fn plant_mut(&mut self) -> &mut P {
        &mut self.plant
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The controller, mutably.
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }

    /// Fills the internal sample from the current state and input, and returns it
    /// (allocation-free).
    pub fn observe(&mut self) -> Result<&Sample> {
        let t = self.rk4.time();
        self.rk4.ensure_input(&mut self.controller, &self.x)?;
        let Sim {
            plant,
            x,
            rk4,
            sample,
            ..
        } = self;
        plant.observe(t, x, rk4.last_input(), sample.as_mut())?;
        Ok(&self.sample)
    }

    /// Observes and hands the sample to `sink` on `channel`, then the reference (if any) on
    /// [`Channel::Reference`]. Returns the number of records written.
    pub fn log_to<S: Sink + ?Sized>(&mut self, channel: Channel, sink: &mut S) -> Result<u64> {
        let t = self.rk4.time();
        self.observe()?;
        sink.record(&self.sample.record(channel, t))?;
        let mut n = 1;
        if let Some((r, s)) = self.reference.as_mut() {
            r.sample(t, s.as_mut())?;
            sink.record(&s.record(Channel::Reference, t))?;
            n += 1;
        }
        Ok(n)
    }

    /// Runs for `duration` seconds (see [`steps_for`]), logging on [`Channel::Robot`] (and
    /// the reference) at the start, every `log_every` steps and at the end. Does not call
    /// `sink.begin` / `sink.finish`: the owner of the sink does.
    pub fn run<S: Sink + ?Sized>(
        &mut self,
        duration: f64,
        log_every: usize,
        sink: &mut S,
    ) -> Result<RunStats> {
        self.run_with_hook(duration, log_every, sink, |_| Ok(()))
    }

    /// [`Sim::run`] calling `hook(&sim)` at the start and after every step (for checks that
    /// must see every step, not only the logged ones).
    pub fn run_with_hook<S, F>(
        &mut self,
        duration: f64,
        log_every: usize,
        sink: &mut S,
        mut hook: F,
    ) -> Result<RunStats>
    where
        S: Sink + ?Sized,
        F: FnMut(&Self) -> Result<()>,
    {
        let n = steps_for(duration, self.rk4.dt())?;
        let every = check_log_every(log_every)?;
        let mut records = self.log_to(Channel::Robot, sink)?;
        hook(self)?;
        for i in 1..=n {
            self.step()?;
            hook(self)?;
            if i.is_multiple_of(every) || i == n {
                records += self.log_to(Channel::Robot, sink)?;
            }
        }
        Ok(RunStats {
            steps: n,
            records,
            t_end: self.t(),
        })
    }
}

impl<P: Plant> Sim<P, crate::laws::HeldInput> {
    /// Push-style stepping: holds `u` (the application's own torque) and advances one RK4
    /// step with it, in either control mode (the new input takes effect at once).
    /// Allocation free.
    ///
    /// # Errors
    /// `DimensionMismatch` / `NonFinite` for a bad `u`; errors of the step.
    pub fn step_with_input(&mut self, u: &[f64]) -> Result<()> {
        self.controller.set(u)?;
        self.rk4.input_changed();
        self.step()
    }
}

/// Two systems advanced in lockstep with the same dt and control mode: the gravity-loaded
/// `robot` and its gravity-free `twin` with matched initial conditions (DESIGN §5), logged on
/// [`Channel::Robot`] and [`Channel::Twin`] (and the robot's reference on
/// [`Channel::Reference`]).
#[derive(Debug)]
pub struct TwinSim<P1, C1, P2, C2> {
    /// The gravity-loaded plant under the controller being verified.
    pub robot: Sim<P1, C1>,
    /// The gravity-free twin.
    pub twin: Sim<P2, C2>,
}

impl<P1, C1, P2, C2> TwinSim<P1, C1, P2, C2>
where
    P1: Plant,
    C1: Controller,
    P2: Plant,
    C2: Controller,
{
    /// Pairs two systems. Errors: `InvalidOption` unless both have the same dt, control mode
    /// and current time.
    pub fn new(robot: Sim<P1, C1>, twin: Sim<P2, C2>) -> Result<Self> {
        let (a, b) = (robot.integrator(), twin.integrator());
        if a.dt() != b.dt() || a.mode() != b.mode() {
            return Err(SimError::invalid_option(
                "twin",
                format!(
                    "robot and twin must share dt and control mode (robot: {} s {:?}, twin: {} s {:?})",
                    a.dt(),
                    a.mode(),
                    b.dt(),
                    b.mode()
                ),
            ));
        }
        if a.time() != b.time() {
            return Err(SimError::invalid_option(
                "twin",
                format!(
                    "robot and twin must start at the same time ({} s vs {} s)",
                    a.time(),
                    b.time()
                ),
            ));
        }
        Ok(TwinSim { robot, twin })
    }

    /// Advances both systems by one step (allocation-free).
    pub fn step(&mut self) -> Result<()> {
        self.robot.step()?;
        self.twin.step()
    }

    /// Current simulated time \[s\].
    pub fn t(&self) -> f64 {
        self.robot.t()
    }

    /// Logs the robot (and its reference) and the twin at the current time.
    pub fn log_to<S: Sink + ?Sized>(&mut self, sink: &mut S) -> Result<u64> {
        let a = self.robot.log_to(Channel::Robot, sink)?;
        let b = self.twin.log_to(Channel::Twin, sink)?;
        Ok(a + b)
    }

    /// Runs both for `duration` seconds, logging both at the start, every `log_every` steps and
    /// at the end (see [`Sim::run`]).
    pub fn run<S: Sink + ?Sized>(
        &mut self,
        duration: f64,
        log_every: usize,
        sink: &mut S,
    ) -> Result<RunStats> {
        self.run_with_hook(duration, log_every, sink, |_| Ok(()))
    }

    /// [`TwinSim::run`] calling `hook(&twin_sim)` at the start and after every step, e.g. to
    /// accumulate max |q − q₀| over every step (DESIGN §5).
    pub fn run_with_hook<S, F>(
        &mut self,
        duration: f64,
        log_every: usize,
        sink: &mut S,
        mut hook: F,
    ) -> Result<RunStats>
    where
        S: Sink + ?Sized,
        F: FnMut(&Self) -> Result<()>,
    {
        let n = steps_for(duration, self.robot.integrator().dt())?;
        let every = check_log_every(log_every)?;
        let mut records = self.log_to(sink)?;
        hook(self)?;
        for i in 1..=n {
            self.step()?;
            hook(self)?;
            if i.is_multiple_of(every) || i == n {
                records += self.log_to(sink)?;
            }
        }
        Ok(RunStats {
            steps: n,
            records,
            t_end: self.t(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn period_multiples() {
        assert_eq!(hold_steps(1e-3, 1e-4).ok(), Some(10));
        assert_eq!(hold_steps(1e-4, 1e-4).ok(), Some(1));
        assert!(hold_steps(1.5e-4, 1e-4).is_err());
        assert!(hold_steps(0.0, 1e-4).is_err());
        assert!(hold_steps(f64::NAN, 1e-4).is_err());
        assert!(hold_steps(0.4e-4, 1e-4).is_err());
    }

    #[test]
    fn step_counts() {
        assert_eq!(steps_for(10.0, 1e-4).ok(), Some(100_000));
        assert_eq!(steps_for(40.0, 1e-4).ok(), Some(400_000));
        assert_eq!(steps_for(1.0, 0.3).ok(), Some(4));
        assert_eq!(steps_for(0.0, 0.3).ok(), Some(0));
        assert!(steps_for(-1.0, 0.3).is_err());
    }
}
