//! What the spring damping D of the 001 slides does to the dynamic gravity cancellation (13)
//! of 000_daacad520e10b47d.txt, which the paper derives without dissipative terms: on the
//! single link of Sect. 2.1 (τ₀ = sin(0.1πt), 10 s) the link follows its gravity-free twin to
//! the integration error with D = 0, and departs from it with D > 0 by an amount that grows
//! with D (the link-side residual D K⁻¹ ġ(q) no static feedback can cancel).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::f64::consts::PI;

use flex_ctrl::{ElasticDrives, GravityCancellation, Sines};
use flex_dyn::samples;
use flex_sim::plants::without_gravity;
use flex_sim::{
    ControlMode, ElasticPlant, LawController, NullSink, SignalController, Sim, TwinSim,
};

fn twin_error(d_spring: f64) -> f64 {
    let model = samples::single_link().unwrap();
    let free = without_gravity(&model).unwrap();
    let drives = ElasticDrives::uniform(1, 50.0, 100.0, 0.1, 1.0)
        .unwrap()
        .with_spring_damping(&[d_spring])
        .unwrap();
    let tau0 = Sines::single(&[0.0], &[1.0], &[0.1 * PI], &[0.0]).unwrap();
    let robot = Sim::new(
        ElasticPlant::new(&model, &drives).unwrap(),
        LawController::new(GravityCancellation::new(&model, &drives).unwrap())
            .with_tau0(tau0.clone())
            .unwrap(),
        &[0.0; 4],
        1e-4,
        ControlMode::Continuous,
    )
    .unwrap();
    let twin = Sim::new(
        ElasticPlant::new(&free, &drives).unwrap(),
        SignalController::new(tau0),
        &[0.0; 4],
        1e-4,
        ControlMode::Continuous,
    )
    .unwrap();
    let mut ts = TwinSim::new(robot, twin).unwrap();
    let mut worst = 0.0f64;
    ts.run_with_hook(10.0, 1000, &mut NullSink::new(), |s| {
        worst = worst.max((s.robot.state()[0] - s.twin.state()[0]).abs());
        Ok(())
    })
    .unwrap();
    worst
}

#[test]
fn spring_damping_breaks_the_exactness_of_the_cancellation() {
    let e: Vec<f64> = [0.0, 0.1, 1.0, 10.0]
        .iter()
        .map(|d| twin_error(*d))
        .collect();
    println!("max |q - q_twin| for D = 0, 0.1, 1, 10: {e:?}");
    assert!(e[0] < 1e-6, "exact without spring damping: {e:?}");
    assert!(e[1] > 1e-6, "not exact with D = 0.1: {e:?}");
    assert!(e.windows(2).all(|w| w[1] > w[0]), "grows with D: {e:?}");
}
