//! The run drivers: [`Sim`] (one plant, its controller, the state) and [`TwinSim`] (the
//! gravity-loaded robot beside its gravity-free twin, DESIGN §5).

use super::{ControlMode, Controller, Hold, Plant, ReferenceSignal, Rk4};
use crate::error::{Result, SimError, check_finite, check_len};
use crate::sink::{Channel, Sample, Sink};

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

/// What [`run_loop`] needs of a [`Sim`] or a [`TwinSim`].
trait Stepped {
    fn dt(&self) -> f64;
    fn time(&self) -> f64;
    fn advance(&mut self) -> Result<()>;
    fn log<S: Sink + ?Sized>(&mut self, sink: &mut S) -> Result<u64>;
}

/// Runs `system` for `duration` seconds (see [`steps_for`]), logging at the start, every
/// `log_every` steps and at the end, and calling `hook` at the start and after every step.
fn run_loop<T, S, F>(
    system: &mut T,
    duration: f64,
    log_every: usize,
    sink: &mut S,
    mut hook: F,
) -> Result<RunStats>
where
    T: Stepped,
    S: Sink + ?Sized,
    F: FnMut(&T) -> Result<()>,
{
    let n = steps_for(duration, system.dt())?;
    let every = check_log_every(log_every)?;
    let mut records = system.log(sink)?;
    hook(system)?;
    for i in 1..=n {
        system.advance()?;
        hook(system)?;
        if i.is_multiple_of(every) || i == n {
            records += system.log(sink)?;
        }
    }
    Ok(RunStats {
        steps: n,
        records,
        t_end: system.time(),
    })
}

impl<P: Plant, C: Controller> Stepped for Sim<P, C> {
    fn dt(&self) -> f64 {
        self.rk4.dt()
    }
    fn time(&self) -> f64 {
        self.t()
    }
    fn advance(&mut self) -> Result<()> {
        self.step()
    }
    fn log<S: Sink + ?Sized>(&mut self, sink: &mut S) -> Result<u64> {
        self.log_to(Channel::Robot, sink)
    }
}

impl<P1: Plant, C1: Controller, P2: Plant, C2: Controller> Stepped for TwinSim<P1, C1, P2, C2> {
    fn dt(&self) -> f64 {
        self.robot.integrator().dt()
    }
    fn time(&self) -> f64 {
        self.t()
    }
    fn advance(&mut self) -> Result<()> {
        self.step()
    }
    fn log<S: Sink + ?Sized>(&mut self, sink: &mut S) -> Result<u64> {
        self.log_to(sink)
    }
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
///
/// In sampled mode the controller's output is held with a zero-order hold unless
/// [`Sim::with_predictive_hold`] gave the controller's model of the plant (see [`Hold`]).
pub struct Sim<P, C> {
    plant: P,
    controller: C,
    x: Vec<f64>,
    rk4: Rk4,
    sample: Sample,
    reference: Option<(Box<dyn ReferenceSignal + Send>, Sample)>,
    /// The controller's model of `plant`, set with the predictive hold only.
    predictor: Option<Box<dyn Plant + Send>>,
}

impl<P: std::fmt::Debug, C: std::fmt::Debug> std::fmt::Debug for Sim<P, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sim")
            .field("plant", &self.plant)
            .field("controller", &self.controller)
            .field("x", &self.x)
            .field("rk4", &self.rk4)
            .field("has_reference", &self.reference.is_some())
            .field("hold", &self.rk4.hold())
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
            predictor: None,
        })
    }

    /// Switches the sampled mode to the [`Hold::Predictive`] midpoint hold: at every control
    /// instant tₖ, `predictor` — the controller's model of the plant (a copy of the plant
    /// when the controller knows the exact model) — is integrated over half a control period
    /// T/2 with the input held since the previous instant, and the controller is evaluated at
    /// (tₖ + T/2, x̂(tₖ + T/2)); that value is held over [tₖ, tₖ + T). Second order in T
    /// instead of first, for one prediction over T/2 per period; a wrong model moves the
    /// evaluation point by O(T·model error). [`Hold`] gives the details and the trade-off.
    ///
    /// The predictor is integrated from the simulated state at every control instant, so it
    /// carries no state of its own between instants; it must not allocate in
    /// [`Plant::derivative`] (the step stays allocation-free).
    ///
    /// # Errors
    /// `InvalidOption` in [`ControlMode::Continuous`] (there the controller already runs at
    /// every RK4 stage); `DimensionMismatch` unless `predictor` has the plant's state and
    /// input sizes.
    pub fn with_predictive_hold<Q: Plant + Send + 'static>(mut self, predictor: Q) -> Result<Self> {
        self.rk4.check_predictor(&predictor)?;
        self.rk4.set_hold(Hold::Predictive)?;
        self.predictor = Some(Box::new(predictor));
        Ok(self)
    }

    /// The predictor of the [`Hold::Predictive`] hold (None with the zero-order hold), e.g.
    /// to update the controller's model of the plant between steps.
    pub fn predictor_mut(&mut self) -> Option<&mut (dyn Plant + Send + 'static)> {
        self.predictor.as_deref_mut()
    }

    /// Attaches a reference signal, logged on [`Channel::Reference`] at every logged step.
    pub fn with_reference(mut self, reference: Box<dyn ReferenceSignal + Send>) -> Self {
        let s = Sample::new(reference.dims());
        self.reference = Some((reference, s));
        self
    }

    /// Restarts at time `t0` in state `x`, and resets the controller ([`Controller::reset`]:
    /// a dynamic law starts its internal dynamics again).
    pub fn reset(&mut self, t0: f64, x: &[f64]) -> Result<()> {
        check_len("state", self.x.len(), x.len())?;
        check_finite("state", t0, x)?;
        self.x.copy_from_slice(x);
        self.rk4.reset(t0);
        self.controller.reset();
        Ok(())
    }

    /// One RK4 step (allocation-free).
    pub fn step(&mut self) -> Result<()> {
        match self.predictor.as_deref_mut() {
            Some(predictor) => self.rk4.step_with_predictor(
                &mut self.plant,
                predictor,
                &mut self.controller,
                &mut self.x,
            ),
            None => self
                .rk4
                .step(&mut self.plant, &mut self.controller, &mut self.x),
        }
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
        self.rk4
            .ensure_input(&mut self.controller, self.predictor.as_deref_mut(), &self.x)?;
        Ok(self.rk4.last_input())
    }

    /// The integrator (dt, mode, hold, step count).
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
        self.rk4
            .ensure_input(&mut self.controller, self.predictor.as_deref_mut(), &self.x)?;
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
        hook: F,
    ) -> Result<RunStats>
    where
        S: Sink + ?Sized,
        F: FnMut(&Self) -> Result<()>,
    {
        run_loop(self, duration, log_every, sink, hook)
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
        // A bad input is the caller's, not a divergence of the simulation.
        check_finite("input", self.rk4.time(), u)?;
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
    /// Pairs two systems. Errors: `InvalidOption` unless both have the same dt, control mode,
    /// hold ([`Hold`]) and current time.
    pub fn new(robot: Sim<P1, C1>, twin: Sim<P2, C2>) -> Result<Self> {
        let (a, b) = (robot.integrator(), twin.integrator());
        if a.dt() != b.dt() || a.mode() != b.mode() || a.hold() != b.hold() {
            return Err(SimError::invalid_option(
                "twin",
                format!(
                    "robot and twin must share dt, control mode and hold (robot: {} s {:?} {:?}, \
                     twin: {} s {:?} {:?})",
                    a.dt(),
                    a.mode(),
                    a.hold(),
                    b.dt(),
                    b.mode(),
                    b.hold()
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
        hook: F,
    ) -> Result<RunStats>
    where
        S: Sink + ?Sized,
        F: FnMut(&Self) -> Result<()>,
    {
        run_loop(self, duration, log_every, sink, hook)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_counts() {
        assert_eq!(steps_for(10.0, 1e-4).ok(), Some(100_000));
        assert_eq!(steps_for(40.0, 1e-4).ok(), Some(400_000));
        assert_eq!(steps_for(1.0, 0.3).ok(), Some(4));
        assert_eq!(steps_for(0.0, 0.3).ok(), Some(0));
        assert!(steps_for(-1.0, 0.3).is_err());
    }
}
