//! Embedding flex-ctrl laws in a Rust control loop through the common law trait
//! (`flexjoint::control::ElasticLaw`): the application holds "a law" without knowing which,
//! switches laws at run time and writes the torque into its own buffer.
//!
//! A Panda arm with elastic drives (K = 5000 N·m/rad, B = 0.5 kg·m²) regulates to a pose with
//! the PD with gravity cancellation (19–21) of 000_daacad520e10b47d.txt for 1 s, then tracks
//! a rest-to-rest motion with feedback linearization (001 slides). The robot is flex-sim's
//! elastic plant, stepped between control ticks with the torque the loop computed.
//!
//! `cargo run --release --example embed_law`

use flexjoint::control::{
    CancellingPd, Command, ElasticDrives, ElasticLaw, ElasticState, FeedbackLinearization, FlGains,
    PdGains, ReferenceSample, RestToRest, Trajectory,
};
use flexjoint::dynamics::samples;
use flexjoint::sim::{ControlMode, ElasticPlant, HeldInput, Sim};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = samples::panda_arm()?; // 7 joints, fingers locked
    let n = model.nv();
    let drives = ElasticDrives::builder(n)
        .motor_inertia(0.5)
        .stiffness(5000.0)
        .build()?;
    let home = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let goal = [0.3, 0.0, -0.2, -1.6, 0.1, 2.0, 0.5];

    // Built once, before the loop: every buffer is allocated here.
    let pd = CancellingPd::new(&model, &drives, &PdGains::uniform(n, 400.0, 40.0)?, &home)?;
    let fl = FeedbackLinearization::new(&model, &drives, &FlGains::from_pole(n, 20.0)?)?;
    let mut laws: [Box<dyn ElasticLaw + Send>; 2] = [Box::new(pd), Box::new(fl)];
    let motion = RestToRest::starting_at(&home, &goal, 1.0, 2.0)?;
    let mut sample = ReferenceSample::new(n);
    let mut tau = vec![0.0; n];

    // The "robot": at rest at home, springs loaded by gravity (θ = q + K⁻¹g(q)).
    let mut theta = home.to_vec();
    let mut data = flexjoint::dynamics::Data::new(&model);
    let g = flexjoint::dynamics::gravity(&model, &mut data, &home)?;
    for ((th, g), k) in theta
        .iter_mut()
        .zip(g.iter())
        .zip(drives.stiffness().iter())
    {
        *th += g / k;
    }
    let x0 = [home.to_vec(), theta, vec![0.0; n], vec![0.0; n]].concat();
    let plant = ElasticPlant::new(&model, &drives)?;
    // The torque is held between control ticks (what a motor driver does with the last
    // command it received): push-style stepping with `step_with_input`.
    let mut robot = Sim::new(plant, HeldInput::new(n), &x0, 1e-4, ControlMode::Continuous)?;

    let period = 1e-3; // 1 kHz
    let mut worst_tracking = 0.0f64;
    for tick in 0..3000 {
        let t = tick as f64 * period;
        // Read the sensors (here: the simulated state) into slices.
        let x = robot.state();
        let state = ElasticState::from_flat(x, n)?;
        // Pick the law: regulate until t = 1 s, then track.
        let tracking = t >= 1.0;
        let [regulate, track] = &mut laws;
        let law = if tracking { track } else { regulate };
        motion.sample_into(t, &mut sample)?;
        let cmd = Command::at(t).with_reference(sample.view());
        law.compute_into(&state, &cmd, &mut tau)?; // allocation-free
        if tracking {
            let e = state
                .q
                .iter()
                .zip(sample.derivative(0))
                .fold(0.0f64, |m, (q, qd)| m.max((q - qd).abs()));
            worst_tracking = worst_tracking.max(e);
        }
        // Send the torque; the robot moves for one period.
        for _ in 0..10 {
            robot.step_with_input(&tau)?;
        }
    }
    let final_error = ElasticState::from_flat(robot.state(), n)?
        .q
        .iter()
        .zip(goal)
        .fold(0.0f64, |m, (q, g)| m.max((q - g).abs()));
    println!(
        "law switch at t = 1 s ({} -> {}): max tracking error {worst_tracking:.2e} rad, \
         final error {final_error:.2e} rad",
        laws.first().map_or("", |l| l.kind()),
        laws.last().map_or("", |l| l.kind())
    );
    assert!(final_error < 1e-2, "the arm did not reach the goal");
    Ok(())
}
