//! Where simulation results go: the [`Sink`] trait, the [`Record`] it receives, and the
//! in-memory, null and fan-out sinks (DESIGN §6).
//!
//! A record is a flat snapshot of one system at one simulated time: link positions `q` and
//! velocities `dq`, motor positions `theta` and velocities `dtheta`, motor torques `tau`
//! (the plant input), transmission `stiffness` σ = ∂τ_e/∂φ (DESIGN §2.5), and the joint torque
//! `tau_j` τ_J a joint torque sensor measures with its rate `dtau_j` τ̇_J (001 slides,
//! Full-state feedback: τ_J = K(θ − q)). For antagonistic joints the motor-side slices (and
//! the per-spring `stiffness`, `tau_j`, `dtau_j`) list all first motors, then all second
//! motors (DESIGN §6). A plant with interaction sources ([`crate::Interaction`]) also logs
//! their world wrenches `wrench` (6 per source) and the external joint torque `tau_ext`
//! τ_ext = Σ J(q)ᵀ w (001 slides: τ_ext = Jᵀ(q)F); both are empty otherwise.
//! The sizes are whatever the plant reports in [`SampleDims`]; a slice that does not apply is
//! empty.
//!
//! The integrator never touches files: [`crate::rk4::Sim::run`] hands records to a sink
//! between steps, never inside [`crate::rk4::Rk4::step`].

use std::collections::BTreeMap;
use std::sync::Arc;

use flex_dyn::Model;

use crate::error::{Result, SimError};

mod memory;
mod robot;
pub use memory::{ChannelLog, MemorySink, Series};
pub use robot::RobotDescription;

/// Which stream a record belongs to (the MCAP topics of DESIGN §6).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// The gravity-loaded plant under the controller being verified (MCAP `/robot`).
    Robot,
    /// The gravity-free twin integrated beside it with matched initial conditions (DESIGN §5;
    /// MCAP `/twin`).
    Twin,
    /// A reference trajectory q_d(t), θ_d(t), … where the scenario has one (MCAP `/reference`).
    Reference,
}

impl Channel {
    /// All channels, in a fixed order.
    pub const ALL: [Channel; 3] = [Channel::Robot, Channel::Twin, Channel::Reference];

    /// The MCAP topic: `"/robot"`, `"/twin"` or `"/reference"`.
    pub fn topic(self) -> &'static str {
        match self {
            Channel::Robot => "/robot",
            Channel::Twin => "/twin",
            Channel::Reference => "/reference",
        }
    }

    /// The channel whose MCAP topic is `topic`, if any.
    pub fn from_topic(topic: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.topic() == topic)
    }

    /// Position of this channel in [`Channel::ALL`].
    pub(crate) fn index(self) -> usize {
        match self {
            Channel::Robot => 0,
            Channel::Twin => 1,
            Channel::Reference => 2,
        }
    }
}

/// The ten flat fields of a record, in their canonical order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Field {
    /// Link positions q.
    Q,
    /// Link velocities q̇.
    Dq,
    /// Motor positions θ (antagonistic: all first motors, then all second motors).
    Theta,
    /// Motor velocities θ̇ (same order as θ).
    Dtheta,
    /// Motor torques τ, the plant input (same order as θ).
    Tau,
    /// Transmission stiffness σ = ∂τ_e/∂φ (per transmission, or per joint for a total stiffness).
    Stiffness,
    /// Joint torque τ_J, the torque a joint torque sensor between spring and link measures
    /// (001 slides, Full-state feedback: τ_J = K(θ − q)): the spring torque acting on the link,
    /// τ_J,i = −τ_e,i(φᵢ) with φᵢ = q − θᵢ, without the spring damper term Dᵢ(θ̇ᵢ − q̇); one per
    /// spring (same order as σ; antagonistic: all first motors, then all second motors).
    TauJ,
    /// Rate of the joint torque τ̇_J = σ(φ)(θ̇ − q̇) (variable stiffness: k̇(θ − q) + k(θ̇ − q̇));
    /// same order as τ_J.
    DtauJ,
    /// World wrenches (fx, fy, fz, mx, my, mz) of the plant's interaction sources, 6 per
    /// source in source order, each applied at the origin of its frame (world axes;
    /// [`crate::Interaction`]); empty without interactions.
    Wrench,
    /// The external joint torque τ_ext = Σ J(q)ᵀ w of the interaction sources (001 slides: "In
    /// case of contact with environment, additional term for N link eqs τ_ext = Jᵀ(q)F"), one
    /// per joint; empty without interactions.
    TauExt,
}

impl Field {
    /// All fields, in the order they appear in a record and in the MCAP JSON messages.
    pub const ALL: [Field; 10] = [
        Field::Q,
        Field::Dq,
        Field::Theta,
        Field::Dtheta,
        Field::Tau,
        Field::Stiffness,
        Field::TauJ,
        Field::DtauJ,
        Field::Wrench,
        Field::TauExt,
    ];

    /// The JSON key: `"q"`, `"dq"`, `"theta"`, `"dtheta"`, `"tau"`, `"stiffness"`, `"tau_j"`,
    /// `"dtau_j"`, `"wrench"` or `"tau_ext"`.
    pub fn name(self) -> &'static str {
        match self {
            Field::Q => "q",
            Field::Dq => "dq",
            Field::Theta => "theta",
            Field::Dtheta => "dtheta",
            Field::Tau => "tau",
            Field::Stiffness => "stiffness",
            Field::TauJ => "tau_j",
            Field::DtauJ => "dtau_j",
            Field::Wrench => "wrench",
            Field::TauExt => "tau_ext",
        }
    }
}

/// Run-level information given to a sink once, by [`Sink::begin`], before any record.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Meta {
    /// Scenario name (DESIGN §5), e.g. `"elastic-cancel"`.
    pub scenario: String,
    /// Joint names in joint order (DESIGN §2.6), one per entry of `q`; published with the
    /// positions on MCAP `/joint_states`.
    pub joint_names: Vec<String>,
    /// Free-form key/value pairs (parameters, units, …) stored as MCAP channel metadata.
    pub extra: BTreeMap<String, String>,
    /// The robot, for the MCAP `/tf` and `/robot_description` channels (see
    /// [`Meta::with_robot`]); `None`: neither channel is written.
    pub robot: Option<Arc<RobotDescription>>,
}

impl Meta {
    /// Metadata with the given scenario name and joint names.
    pub fn new(scenario: impl Into<String>, joint_names: Vec<String>) -> Self {
        Meta {
            scenario: scenario.into(),
            joint_names,
            extra: BTreeMap::new(),
            robot: None,
        }
    }

    /// Adds the robot description ([`RobotDescription::new`]): the MCAP sink then writes
    /// `/robot_description` and `/tf`.
    ///
    /// # Errors
    /// As [`RobotDescription::new`].
    pub fn with_robot(mut self, model: &Model, urdf: Option<String>) -> Result<Self> {
        self.robot = Some(Arc::new(RobotDescription::new(model, urdf)?));
        Ok(self)
    }

    /// Metadata with joints named `joint1`, …, `jointN` (for models built from numbers, like the
    /// single link of Sect. 2.1 of 000_daacad520e10b47d.txt, that have no URDF names).
    pub fn with_default_joint_names(scenario: impl Into<String>, n: usize) -> Self {
        Meta::new(scenario, (1..=n).map(|i| format!("joint{i}")).collect())
    }

    /// Adds one `extra` key/value pair.
    pub fn with_extra(mut self, key: impl Into<String>, value: impl Into<String>) -> Self {
        self.extra.insert(key.into(), value.into());
        self
    }
}

/// One snapshot handed to a sink: channel, simulated time and the ten flat fields
/// (borrowed).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Record<'a> {
    /// Which stream.
    pub channel: Channel,
    /// Simulated time \[s\].
    pub t: f64,
    /// Link positions q.
    pub q: &'a [f64],
    /// Link velocities q̇.
    pub dq: &'a [f64],
    /// Motor positions θ.
    pub theta: &'a [f64],
    /// Motor velocities θ̇.
    pub dtheta: &'a [f64],
    /// Motor torques τ (plant input).
    pub tau: &'a [f64],
    /// Transmission stiffness σ.
    pub stiffness: &'a [f64],
    /// Joint torque τ_J = −τ_e(φ) (= K(θ − q) for linear springs; 001 slides, Full-state
    /// feedback), per spring, without the spring damper term ([`Field::TauJ`]).
    pub tau_j: &'a [f64],
    /// Joint torque rate τ̇_J = σ(φ)(θ̇ − q̇), per spring ([`Field::DtauJ`]).
    pub dtau_j: &'a [f64],
    /// Interaction wrenches, 6 per source ([`Field::Wrench`]).
    pub wrench: &'a [f64],
    /// External joint torque τ_ext = Σ Jᵀ w ([`Field::TauExt`]).
    pub tau_ext: &'a [f64],
}

impl<'a> Record<'a> {
    /// The slice of one field.
    pub fn field(&self, field: Field) -> &'a [f64] {
        match field {
            Field::Q => self.q,
            Field::Dq => self.dq,
            Field::Theta => self.theta,
            Field::Dtheta => self.dtheta,
            Field::Tau => self.tau,
            Field::Stiffness => self.stiffness,
            Field::TauJ => self.tau_j,
            Field::DtauJ => self.dtau_j,
            Field::Wrench => self.wrench,
            Field::TauExt => self.tau_ext,
        }
    }

    /// `Err(NonFinite { what: field name, t })` if `t` or any value is NaN or ±inf.
    pub fn check_finite(&self) -> Result<()> {
        if !self.t.is_finite() {
            return Err(SimError::NonFinite {
                what: "t",
                t: self.t,
            });
        }
        for f in Field::ALL {
            crate::error::check_finite(f.name(), self.t, self.field(f))?;
        }
        Ok(())
    }
}

/// Sizes of the logged fields of a plant or reference (`dq` has the size of `q`, `dtheta` the
/// size of `theta`, `dtau_j` the size of `tau_j`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SampleDims {
    /// Entries of `q` and `dq`.
    pub q: usize,
    /// Entries of `theta` and `dtheta`.
    pub theta: usize,
    /// Entries of `tau`.
    pub tau: usize,
    /// Entries of `stiffness`.
    pub stiffness: usize,
    /// Entries of `tau_j` and `dtau_j`: one per spring (m·n, like `stiffness`), 0 where there
    /// is no joint torque (references).
    pub tau_j: usize,
    /// Entries of `wrench`: 6 per interaction source, 0 without interactions.
    pub wrench: usize,
    /// Entries of `tau_ext`: n with interactions, 0 without.
    pub tau_ext: usize,
}

impl SampleDims {
    /// Dimensions of an n-joint elastic-joint robot: q, θ, τ, σ, τ_J all of size n (model
    /// (1–2) of 000_daacad520e10b47d.txt).
    pub fn elastic(n: usize) -> Self {
        SampleDims {
            q: n,
            theta: n,
            tau: n,
            stiffness: n,
            tau_j: n,
            wrench: 0,
            tau_ext: 0,
        }
    }

    /// Dimensions of an n-joint antagonistic robot (two motors per joint, Sect. 5–6 of
    /// 000_daacad520e10b47d.txt): q of size n, θ and τ of size 2n, σ and τ_J of size 2n (one
    /// per transmission, first motors then second motors).
    pub fn antagonistic(n: usize) -> Self {
        SampleDims {
            q: n,
            theta: 2 * n,
            tau: 2 * n,
            stiffness: 2 * n,
            tau_j: 2 * n,
            wrench: 0,
            tau_ext: 0,
        }
    }

    /// Size of one field.
    pub fn of(&self, field: Field) -> usize {
        match field {
            Field::Q | Field::Dq => self.q,
            Field::Theta | Field::Dtheta => self.theta,
            Field::Tau => self.tau,
            Field::Stiffness => self.stiffness,
            Field::TauJ | Field::DtauJ => self.tau_j,
            Field::Wrench => self.wrench,
            Field::TauExt => self.tau_ext,
        }
    }
}

/// Mutable views of the ten fields, filled in by a plant's `observe` (or a reference). The
/// slices have exactly the sizes of the plant's [`SampleDims`].
#[derive(Debug)]
pub struct SampleMut<'a> {
    /// Link positions q.
    pub q: &'a mut [f64],
    /// Link velocities q̇.
    pub dq: &'a mut [f64],
    /// Motor positions θ.
    pub theta: &'a mut [f64],
    /// Motor velocities θ̇.
    pub dtheta: &'a mut [f64],
    /// Motor torques τ.
    pub tau: &'a mut [f64],
    /// Transmission stiffness σ.
    pub stiffness: &'a mut [f64],
    /// Joint torque τ_J ([`Field::TauJ`]).
    pub tau_j: &'a mut [f64],
    /// Joint torque rate τ̇_J ([`Field::DtauJ`]).
    pub dtau_j: &'a mut [f64],
    /// Interaction wrenches ([`Field::Wrench`]).
    pub wrench: &'a mut [f64],
    /// External joint torque τ_ext ([`Field::TauExt`]).
    pub tau_ext: &'a mut [f64],
}

/// An owned snapshot buffer, allocated once from [`SampleDims`] and reused for every sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sample {
    dims: SampleDims,
    q: Vec<f64>,
    dq: Vec<f64>,
    theta: Vec<f64>,
    dtheta: Vec<f64>,
    tau: Vec<f64>,
    stiffness: Vec<f64>,
    tau_j: Vec<f64>,
    dtau_j: Vec<f64>,
    wrench: Vec<f64>,
    tau_ext: Vec<f64>,
}

impl Sample {
    /// A zeroed sample of the given sizes (the only allocation).
    pub fn new(dims: SampleDims) -> Self {
        Sample {
            dims,
            q: vec![0.0; dims.q],
            dq: vec![0.0; dims.q],
            theta: vec![0.0; dims.theta],
            dtheta: vec![0.0; dims.theta],
            tau: vec![0.0; dims.tau],
            stiffness: vec![0.0; dims.stiffness],
            tau_j: vec![0.0; dims.tau_j],
            dtau_j: vec![0.0; dims.tau_j],
            wrench: vec![0.0; dims.wrench],
            tau_ext: vec![0.0; dims.tau_ext],
        }
    }

    /// The sizes.
    pub fn dims(&self) -> SampleDims {
        self.dims
    }

    /// Mutable views of the fields, for `observe`.
    pub fn as_mut(&mut self) -> SampleMut<'_> {
        SampleMut {
            q: &mut self.q,
            dq: &mut self.dq,
            theta: &mut self.theta,
            dtheta: &mut self.dtheta,
            tau: &mut self.tau,
            stiffness: &mut self.stiffness,
            tau_j: &mut self.tau_j,
            dtau_j: &mut self.dtau_j,
            wrench: &mut self.wrench,
            tau_ext: &mut self.tau_ext,
        }
    }

    /// A record borrowing this sample.
    pub fn record(&self, channel: Channel, t: f64) -> Record<'_> {
        Record {
            channel,
            t,
            q: &self.q,
            dq: &self.dq,
            theta: &self.theta,
            dtheta: &self.dtheta,
            tau: &self.tau,
            stiffness: &self.stiffness,
            tau_j: &self.tau_j,
            dtau_j: &self.dtau_j,
            wrench: &self.wrench,
            tau_ext: &self.tau_ext,
        }
    }
}

/// Receives the results of a run (DESIGN §6).
///
/// Protocol: [`begin`](Sink::begin) once, then any number of [`record`](Sink::record) calls in
/// non-decreasing simulated time per channel, then [`finish`](Sink::finish) once. `finish`
/// reports errors that buffered sinks could only detect at the end (a full disk, …); never skip
/// it. The runners of [`crate::rk4`] only call `record`; whoever owns the sink calls `begin`
/// and `finish`, so that several runs can be written into one sink.
pub trait Sink {
    /// Called once before any record with the run's metadata (scenario, joint names).
    fn begin(&mut self, meta: &Meta) -> Result<()>;
    /// Receives one record. The slices are only borrowed for the call.
    fn record(&mut self, record: &Record<'_>) -> Result<()>;
    /// Called once after the last record; completes and closes the output.
    fn finish(&mut self) -> Result<()>;
}

impl<S: Sink + ?Sized> Sink for &mut S {
    fn begin(&mut self, meta: &Meta) -> Result<()> {
        (**self).begin(meta)
    }
    fn record(&mut self, record: &Record<'_>) -> Result<()> {
        (**self).record(record)
    }
    fn finish(&mut self) -> Result<()> {
        (**self).finish()
    }
}

impl<S: Sink + ?Sized> Sink for Box<S> {
    fn begin(&mut self, meta: &Meta) -> Result<()> {
        (**self).begin(meta)
    }
    fn record(&mut self, record: &Record<'_>) -> Result<()> {
        (**self).record(record)
    }
    fn finish(&mut self) -> Result<()> {
        (**self).finish()
    }
}

/// A sink that discards everything (for benchmarks and allocation tests). Never allocates.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NullSink {
    records: u64,
}

impl NullSink {
    /// A new null sink.
    pub fn new() -> Self {
        NullSink { records: 0 }
    }

    /// How many records it was handed.
    pub fn records(&self) -> u64 {
        self.records
    }
}

impl Sink for NullSink {
    fn begin(&mut self, _meta: &Meta) -> Result<()> {
        Ok(())
    }
    fn record(&mut self, _record: &Record<'_>) -> Result<()> {
        self.records = self.records.saturating_add(1);
        Ok(())
    }
    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}

/// Forwards everything to two sinks (e.g. a [`MemorySink`] for the Python arrays and an
/// [`crate::mcap_sink::McapSink`] for the file).
#[derive(Debug, Default)]
pub struct TeeSink<A, B> {
    /// The first sink.
    pub first: A,
    /// The second sink.
    pub second: B,
}

impl<A: Sink, B: Sink> TeeSink<A, B> {
    /// Fans out to `first` and `second`.
    pub fn new(first: A, second: B) -> Self {
        TeeSink { first, second }
    }

    /// The two sinks back.
    pub fn into_inner(self) -> (A, B) {
        (self.first, self.second)
    }
}

impl<A: Sink, B: Sink> Sink for TeeSink<A, B> {
    fn begin(&mut self, meta: &Meta) -> Result<()> {
        self.first.begin(meta)?;
        self.second.begin(meta)
    }
    fn record(&mut self, record: &Record<'_>) -> Result<()> {
        self.first.record(record)?;
        self.second.record(record)
    }
    /// Finishes both sinks, even if the first fails; returns the first error.
    fn finish(&mut self) -> Result<()> {
        let a = self.first.finish();
        let b = self.second.finish();
        a.and(b)
    }
}
