//! The joint torque τ_J and its rate τ̇_J of every record (001 slides, Full-state feedback:
//! τ_J = K(θ − q)): against the state logged with it, and τ̇_J against the time derivative of
//! the logged τ_J (central differences), for the elastic plant with spring damping, the
//! antagonistic plant with cubic springs and the variable-stiffness plant.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::error::Error;
use std::sync::Arc;

use flex_ctrl::{ConstantGain, Cubic, ElasticDrives, SharedTransmission};
use flex_dyn::samples;
use flex_sim::{
    AntagonisticMotors, AntagonisticPlant, ChannelLog, ControlMode, Controller, ElasticPlant,
    FnController, MemorySink, Meta, Plant, Sim, Sink, VariableStiffnessPlant,
};

type TestResult = Result<(), Box<dyn Error>>;

/// RK4 step [s].
const DT: f64 = 1e-4;
/// A record every `LOG_EVERY` steps: the log period h = 0.5 ms.
const LOG_EVERY: usize = 5;
const H: f64 = DT * LOG_EVERY as f64;

/// Runs `duration` seconds in continuous mode (a smooth input, so τ_J is smooth) and returns
/// the `/robot` log.
fn run<P: Plant, C: Controller>(plant: P, ctrl: C, x0: &[f64], duration: f64) -> ChannelLog {
    let mut sim = Sim::new(plant, ctrl, x0, DT, ControlMode::Continuous).unwrap();
    let mut sink = MemorySink::new();
    sink.begin(&Meta::with_default_joint_names("joint-torque", 2))
        .unwrap();
    sim.run(duration, LOG_EVERY, &mut sink).unwrap();
    sink.finish().unwrap();
    let (_, [robot, ..]) = sink.into_logs();
    assert_eq!(robot.len(), (duration / H).round() as usize + 1);
    for w in robot.t().windows(2) {
        assert!((w[1] - w[0] - H).abs() < 1e-12, "log period {w:?}");
    }
    robot
}

/// |a − b| ≤ 1e-12 (1 + |b|).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * (1.0 + b.abs())
}

/// `dtau_j` is the time derivative of the logged `tau_j`, column by column.
///
/// The central difference (f(t + h) − f(t − h))/(2h) differs from f'(t) by h²/6 · f'''(ξ),
/// ξ ∈ [t − h, t + h]. f''' is estimated from the same log by third differences
/// (f(t + 2h) − 3f(t + h) + 3f(t) − f(t − h))/h³ (accurate to O(h)); the tolerance is
/// 2 · h²/6 · max|f'''| (the factor 2 covers the estimate's error and the variation of f'''
/// over a window) plus the rounding of the difference, 1e-13 · max|f| / h. The check must be
/// meaningful: the tolerance stays below 1 % of max|τ̇_J| at h = 0.5 ms (a wrong sign or factor
/// fails), and the error found is about half the tolerance (the truncation error itself).
fn check_rate_is_the_derivative(log: &ChannelLog, what: &str) {
    let (tau_j, dtau_j) = (log.tau_j(), log.dtau_j());
    assert!(
        tau_j.width() > 0 && dtau_j.width() == tau_j.width(),
        "{what}"
    );
    for j in 0..tau_j.width() {
        let f = tau_j.column(j).unwrap();
        let g = dtau_j.column(j).unwrap();
        let n = f.len();
        let d3 = (1..n - 2)
            .map(|k| (f[k + 2] - 3.0 * f[k + 1] + 3.0 * f[k] - f[k - 1]).abs() / H.powi(3))
            .fold(0.0, f64::max);
        let f_max = f.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let g_max = g.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let tol = 2.0 * H * H / 6.0 * d3 + 1e-13 * f_max / H;
        assert!(
            g_max > 1.0 && tol < 1e-2 * g_max,
            "{what} spring {j}: max |dtau_j| = {g_max}, tolerance {tol}"
        );
        for k in 1..n - 1 {
            let central = (f[k + 1] - f[k - 1]) / (2.0 * H);
            assert!(
                (central - g[k]).abs() <= tol,
                "{what} spring {j}, t = {}: central difference {central} vs dtau_j {} (tol {tol})",
                log.t()[k],
                g[k]
            );
        }
    }
}

#[test]
fn elastic_plant_logs_k_theta_minus_q_without_the_damper() -> TestResult {
    let model = samples::planar_two_link();
    let drives =
        ElasticDrives::uniform(2, 0.5, 800.0, 0.0, 0.0)?.with_spring_damping(&[3.0, 2.0])?;
    let (k, d) = (drives.stiffness().clone(), drives.spring_damping().clone());
    let plant = ElasticPlant::new(&model, &drives)?;
    let ctrl = FnController::new(2, |t: f64, _x: &[f64], u: &mut [f64]| {
        u[0] = 2.0 * (7.0 * t).sin();
        u[1] = -1.5 * (4.0 * t).cos();
        Ok(())
    });
    let x0 = [0.3, -0.2, 0.33, -0.24, 0.0, 0.0, 0.0, 0.0];
    let log = run(plant, ctrl, &x0, 0.5);
    assert_eq!((log.tau_j().width(), log.dtau_j().width()), (2, 2));
    let mut damper_max: f64 = 0.0;
    for i in 0..log.len() {
        let (q, th) = (log.q().row(i).unwrap(), log.theta().row(i).unwrap());
        let (dq, dth) = (log.dq().row(i).unwrap(), log.dtheta().row(i).unwrap());
        let (tj, dtj) = (log.tau_j().row(i).unwrap(), log.dtau_j().row(i).unwrap());
        for j in 0..2 {
            assert!(close(tj[j], k[j] * (th[j] - q[j])), "tau_j {i} {j}");
            assert!(close(dtj[j], k[j] * (dth[j] - dq[j])), "dtau_j {i} {j}");
            damper_max = damper_max.max((d[j] * (dth[j] - dq[j])).abs());
        }
    }
    // The damper term D(θ̇ − q̇) is far above the tolerance, so τ_J really leaves it out.
    assert!(damper_max > 0.1, "damper torque {damper_max}");
    check_rate_is_the_derivative(&log, "elastic");
    Ok(())
}

#[test]
fn antagonistic_plant_logs_minus_tau_e_and_sigma_times_the_deformation_rate() -> TestResult {
    let model = samples::planar_two_link();
    let n = 2;
    let first: SharedTransmission = Arc::new(Cubic::new(100.0, 500.0)?);
    let second: SharedTransmission = Arc::new(Cubic::new(80.0, 400.0)?);
    let transmissions = [vec![first.clone(); n], vec![second.clone(); n]];
    let motors = AntagonisticMotors {
        b: [vec![0.05; n], vec![0.04; n]],
        d_theta: [vec![0.01; n], vec![0.02; n]],
        d_q: vec![0.02; n],
    };
    let plant = AntagonisticPlant::new(&model, transmissions, motors)?;
    let ctrl = FnController::new(2 * n, |t: f64, _x: &[f64], u: &mut [f64]| {
        u[0] = (5.0 * t).sin();
        u[1] = 0.5 * (3.0 * t).cos();
        u[2] = -0.8 * (4.0 * t).sin();
        u[3] = 0.3;
        Ok(())
    });
    // (q, θ₁, θ₂, q̇, θ̇₁, θ̇₂), pretensioned springs.
    let x0 = [
        0.2, -0.1, 0.1, -0.22, 0.32, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ];
    let log = run(plant, ctrl, &x0, 0.5);
    assert_eq!((log.tau_j().width(), log.dtau_j().width()), (2 * n, 2 * n));
    for i in 0..log.len() {
        let (q, th) = (log.q().row(i).unwrap(), log.theta().row(i).unwrap());
        let (dq, dth) = (log.dq().row(i).unwrap(), log.dtheta().row(i).unwrap());
        let (tj, dtj) = (log.tau_j().row(i).unwrap(), log.dtau_j().row(i).unwrap());
        let sigma = log.stiffness().row(i).unwrap();
        // All first motors, then all second motors.
        for (m, t) in [&first, &second].into_iter().enumerate() {
            for j in 0..n {
                let s = m * n + j;
                let phi = q[j] - th[s];
                assert!(close(tj[s], -t.torque(phi)?), "tau_j {i} {s}");
                assert!(close(sigma[s], t.stiffness(phi)?), "stiffness {i} {s}");
                let rate = t.stiffness(phi)? * (dth[s] - dq[j]);
                assert!(close(dtj[s], rate), "dtau_j {i} {s}");
            }
        }
    }
    check_rate_is_the_derivative(&log, "antagonistic");
    Ok(())
}

#[test]
fn variable_stiffness_plant_logs_k_theta_minus_q_and_its_rate() -> TestResult {
    let model = samples::planar_two_link();
    let plant =
        VariableStiffnessPlant::new(&model, &[0.05; 2], Box::new(ConstantGain::uniform(2, 1.0)?))?;
    let ctrl = FnController::new(4, |t: f64, _x: &[f64], u: &mut [f64]| {
        u[0] = 0.5 * (3.0 * t).sin();
        u[1] = -0.3 * (2.0 * t).cos();
        u[2] = 50.0 * (2.0 * t).sin(); // k̈ = u_k
        u[3] = -30.0 * (3.0 * t).cos();
        Ok(())
    });
    // (q, θ, q̇, θ̇, k, k̇)
    let x0 = [
        0.2, -0.1, 0.25, -0.15, 0.0, 0.0, 0.0, 0.0, 60.0, 40.0, 5.0, -3.0,
    ];
    let log = run(plant, ctrl, &x0, 0.5);
    assert_eq!((log.tau_j().width(), log.dtau_j().width()), (2, 2));
    // k̇ is not logged, but known: k̈ = u_k gives k̇₁ = 5 + 25(1 − cos 2t), k̇₂ = −3 − 10 sin 3t
    // (RK4 integrates a function of t alone like Simpson's rule: error far below 1e-10).
    let dk = |t: f64| {
        [
            5.0 + 25.0 * (1.0 - (2.0 * t).cos()),
            -3.0 - 10.0 * (3.0 * t).sin(),
        ]
    };
    for i in 0..log.len() {
        let (q, th) = (log.q().row(i).unwrap(), log.theta().row(i).unwrap());
        let (dq, dth) = (log.dq().row(i).unwrap(), log.dtheta().row(i).unwrap());
        let (tj, dtj) = (log.tau_j().row(i).unwrap(), log.dtau_j().row(i).unwrap());
        let k = log.stiffness().row(i).unwrap();
        let dk = dk(log.t()[i]);
        for j in 0..2 {
            assert!(close(tj[j], k[j] * (th[j] - q[j])), "tau_j {i} {j}");
            let rate = dk[j] * (th[j] - q[j]) + k[j] * (dth[j] - dq[j]);
            assert!((dtj[j] - rate).abs() < 1e-9, "dtau_j {i} {j}");
        }
    }
    check_rate_is_the_derivative(&log, "variable stiffness");
    Ok(())
}
