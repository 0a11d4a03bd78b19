//! The elastic plant with the spring damping D of the 001 slides: its derivative against the
//! model written out by hand, and the energy balance dE/dt = τᵀθ̇ − D_q q̇² − D_θ θ̇² −
//! D(q̇ − θ̇)² along a simulated trajectory.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic,
    clippy::excessive_precision
)]

use flex_ctrl::ElasticDrives;
use flex_dyn::{Data, crba, forward_dynamics, gravity, samples};
use flex_sim::{ElasticPlant, Plant};

fn drives() -> ElasticDrives {
    ElasticDrives::new(&[0.5, 0.3], &[800.0, 600.0], &[0.05, 0.02], &[0.2, 0.1])
        .unwrap()
        .with_spring_damping(&[4.0, 2.5])
        .unwrap()
}

#[test]
fn derivative_matches_the_damped_model() {
    let model = samples::planar_two_link();
    let d = drives();
    let mut plant = ElasticPlant::new(&model, &d).unwrap();
    let x = [0.3, -0.4, 0.31, -0.38, 0.5, -0.2, 0.7, 0.1];
    let u = [1.5, -0.7];
    let mut dx = [0.0; 8];
    plant.derivative(0.0, &x, &u, &mut dx).unwrap();
    let (q, th, dq, dth) = (&x[0..2], &x[2..4], &x[4..6], &x[6..8]);
    let (b, k, d_q, d_th, ds) = (
        d.motor_inertia(),
        d.stiffness(),
        d.link_damping(),
        d.motor_damping(),
        d.spring_damping(),
    );
    let link: Vec<f64> = (0..2)
        .map(|j| -d_q[j] * dq[j] - ds[j] * (dq[j] - dth[j]) - k[j] * (q[j] - th[j]))
        .collect();
    let mut data = Data::new(&model);
    let qdd = forward_dynamics(&model, &mut data, q, dq, &link)
        .unwrap()
        .clone();
    for j in 0..2 {
        let thdd =
            (u[j] - d_th[j] * dth[j] - ds[j] * (dth[j] - dq[j]) - k[j] * (th[j] - q[j])) / b[j];
        assert_eq!(dx[j], dq[j]);
        assert_eq!(dx[2 + j], dth[j]);
        assert!((dx[4 + j] - qdd[j]).abs() < 1e-12, "q'' {j}");
        assert!((dx[6 + j] - thdd).abs() < 1e-12, "theta'' {j}");
    }
    // D = 0 gives back the undamped plant exactly.
    let d0 = ElasticDrives::new(&[0.5, 0.3], &[800.0, 600.0], &[0.05, 0.02], &[0.2, 0.1]).unwrap();
    let mut p0 = ElasticPlant::new(&model, &d0).unwrap();
    let mut p1 =
        ElasticPlant::new(&model, &d0.clone().with_spring_damping(&[0.0; 2]).unwrap()).unwrap();
    let (mut a, mut c) = ([0.0; 8], [0.0; 8]);
    p0.derivative(0.0, &x, &u, &mut a).unwrap();
    p1.derivative(0.0, &x, &u, &mut c).unwrap();
    assert_eq!(a, c);
    assert_ne!(a, dx);
}

/// Total energy T + U_grav + U_spring of the free (τ = 0) plant loses exactly the power
/// dissipated by D_q, D_θ and D (integrated with the state, RK4 at 1e-4 s).
#[test]
fn energy_balance_with_spring_damping() {
    let model = samples::planar_two_link();
    let d = drives();
    let mut plant = ElasticPlant::new(&model, &d).unwrap();
    let mut data = Data::new(&model);
    let energy = |data: &mut Data, x: &[f64]| {
        let (q, th, dq, dth) = (&x[0..2], &x[2..4], &x[4..6], &x[6..8]);
        crba(&model, data, q).unwrap();
        let m = data.m.clone();
        let v = nalgebra::DVector::from_column_slice(dq);
        let t_link = 0.5 * v.dot(&(&m * &v));
        // U_grav from the gravity torque: g = ∂U/∂q; potential of the planar arm computed
        // by integrating g along the straight path from 0 to q (Gauss–Legendre, 8 points).
        let nodes = [
            (0.019_855_071_751_231_856, 0.050_614_268_145_188_13),
            (0.101_666_761_293_186_63, 0.111_190_517_226_687_24),
            (0.237_233_795_041_835_5, 0.156_853_322_938_943_64),
            (0.408_282_678_752_175_1, 0.181_341_891_689_180_99),
            (0.591_717_321_247_824_9, 0.181_341_891_689_180_99),
            (0.762_766_204_958_164_5, 0.156_853_322_938_943_64),
            (0.898_333_238_706_813_4, 0.111_190_517_226_687_24),
            (0.980_144_928_248_768_1, 0.050_614_268_145_188_13),
        ];
        let mut u_grav = 0.0;
        for (s, w) in nodes {
            let qs = [s * q[0], s * q[1]];
            let g = gravity(&model, data, &qs).unwrap();
            u_grav += w * (g[0] * q[0] + g[1] * q[1]);
        }
        let k = d.stiffness();
        let b = d.motor_inertia();
        let spring: f64 = (0..2).map(|j| 0.5 * k[j] * (q[j] - th[j]).powi(2)).sum();
        let motors: f64 = (0..2).map(|j| 0.5 * b[j] * dth[j] * dth[j]).sum();
        t_link + u_grav + spring + motors
    };
    let power = |x: &[f64]| {
        let (dq, dth) = (&x[4..6], &x[6..8]);
        (0..2)
            .map(|j| {
                d.link_damping()[j] * dq[j] * dq[j]
                    + d.motor_damping()[j] * dth[j] * dth[j]
                    + d.spring_damping()[j] * (dq[j] - dth[j]).powi(2)
            })
            .sum::<f64>()
    };
    let mut x = [0.3, -0.4, 0.35, -0.3, 0.5, -0.2, -0.7, 0.9];
    let e0 = energy(&mut data, &x);
    let (h, u) = (1e-4, [0.0; 2]);
    // The dissipated energy integrated as a ninth state by the same RK4.
    let mut dissipated = 0.0;
    for _ in 0..5000 {
        let mut ks = [[0.0; 8]; 4];
        let mut ps = [0.0; 4];
        let mut xs = x;
        for s in 0..4 {
            let mut k = [0.0; 8];
            plant.derivative(0.0, &xs, &u, &mut k).unwrap();
            ks[s] = k;
            ps[s] = power(&xs);
            let c = if s < 2 { 0.5 * h } else { h };
            for i in 0..8 {
                xs[i] = x[i] + c * k[i];
            }
        }
        for i in 0..8 {
            x[i] += h / 6.0 * (ks[0][i] + 2.0 * ks[1][i] + 2.0 * ks[2][i] + ks[3][i]);
        }
        dissipated += h / 6.0 * (ps[0] + 2.0 * ps[1] + 2.0 * ps[2] + ps[3]);
    }
    let e1 = energy(&mut data, &x);
    assert!(
        dissipated > 0.1 * e0.abs().max(1.0),
        "the test must dissipate: {dissipated}"
    );
    let balance = (e0 - e1 - dissipated).abs();
    assert!(
        balance < 1e-8 * dissipated,
        "E0 − E1 = {} vs dissipated {dissipated}",
        e0 - e1
    );
}
