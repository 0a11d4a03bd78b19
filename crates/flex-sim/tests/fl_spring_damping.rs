//! Feedback linearization with spring damping (relative degree 3, 001 slides): the two-link
//! arm and the Panda arm with D > 0 on every joint track their references exactly in
//! continuous mode (the error obeys e⁽³⁾ + K₂ë + K₁ė + K₀e = 0), and the motors — the state of
//! the internal dynamics — stay bounded.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{
    ElasticDrives, FeedbackLinearization, FlGains, ReferenceSample, Sines, Trajectory,
};
use flex_dyn::{Model, samples};
use flex_sim::scenarios::static_motor_positions;
use flex_sim::{ControlMode, ElasticPlant, LawController, NullSink, Sim};

/// Max |q − q_d| over the last second and max |θ − q| over the run.
fn track(model: &Model, drives: &ElasticDrives, reference: &Sines, seconds: f64) -> (f64, f64) {
    let n = model.nv();
    let law = FeedbackLinearization::new(
        model,
        drives,
        &FlGains::third_order_from_pole(n, 10.0).unwrap(),
    )
    .unwrap();
    let r0 = reference.sample(0.0).unwrap();
    let q0: Vec<f64> = r0.derivative(0).iter().map(|q| q + 0.05).collect();
    let th0 = static_motor_positions(model, &q0, drives.stiffness().as_slice()).unwrap();
    let x0 = [q0, th0, vec![0.0; n], vec![0.0; n]].concat();
    let mut sim = Sim::new(
        ElasticPlant::new(model, drives).unwrap(),
        LawController::new(law)
            .with_reference(reference.clone())
            .unwrap(),
        &x0,
        1e-4,
        ControlMode::Continuous,
    )
    .unwrap();
    let mut r = ReferenceSample::new(n);
    let (mut last, mut deflection) = (0.0f64, 0.0f64);
    sim.run_with_hook(seconds, 1000, &mut NullSink::new(), |s| {
        let x = s.state();
        reference.sample_into(s.t(), &mut r).unwrap();
        for j in 0..n {
            deflection = deflection.max((x[n + j] - x[j]).abs());
            if s.t() >= seconds - 1.0 {
                last = last.max((x[j] - r.derivative(0)[j]).abs());
            }
        }
        Ok(())
    })
    .unwrap();
    (last, deflection)
}

#[test]
fn two_link_arm_with_spring_damping_tracks_exactly() {
    let model = samples::planar_two_link();
    let drives = ElasticDrives::uniform(2, 0.05, 200.0, 0.01, 0.02)
        .unwrap()
        .with_spring_damping(&[0.5, 0.3])
        .unwrap();
    let reference = Sines::single(&[-0.5, 0.8], &[0.5, 0.4], &[1.0, 1.5], &[0.0, 1.0]).unwrap();
    let (last, deflection) = track(&model, &drives, &reference, 5.0);
    println!(
        "two-link: max |q - q_d| over the last second {last:.3e}, max |theta - q| {deflection:.3e}"
    );
    assert!(last < 1e-9, "{last}");
    assert!(deflection < 0.5, "bounded internal dynamics: {deflection}");
}

#[test]
fn panda_arm_with_spring_damping_tracks_exactly() {
    let model = samples::panda_arm().unwrap();
    let drives = ElasticDrives::uniform(7, 0.5, 5000.0, 0.0, 0.0)
        .unwrap()
        .with_spring_damping(&[5.0; 7])
        .unwrap();
    let offset = [0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8];
    let reference = Sines::single(
        &offset,
        &[0.3; 7],
        &[0.5 * std::f64::consts::PI; 7],
        &[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
    )
    .unwrap();
    let (last, deflection) = track(&model, &drives, &reference, 4.0);
    println!(
        "panda: max |q - q_d| over the last second {last:.3e}, max |theta - q| {deflection:.3e}"
    );
    assert!(last < 1e-9, "{last}");
    assert!(deflection < 0.1, "bounded internal dynamics: {deflection}");
}
