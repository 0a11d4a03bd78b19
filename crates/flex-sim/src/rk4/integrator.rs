//! The fixed-step RK4 integrator [`Rk4`] of a closed loop (scheme in the [module docs](super)).

use super::{ControlMode, Controller, PERIOD_TOLERANCE, Plant};
use crate::error::{Result, SimError, check_finite, check_len};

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

    pub(super) fn ensure_input<C: Controller + ?Sized>(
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
}
