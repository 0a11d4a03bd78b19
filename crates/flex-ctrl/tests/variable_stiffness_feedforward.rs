//! Dynamic inversion of the 002 slides ("Dynamic Inversion", "Actuator Torques
//! Computation") checked by finite differences along a smooth (q_d, k_d), and closed-loop
//! tracking with both stiffness models on the planar two-link arm (`vsa-fl` in short).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod variable_stiffness_common;

use flex_ctrl::variable_stiffness::{
    ConstantGain, DirectStiffness, JointSample, StiffnessDynamics, StiffnessFn,
    VariableStiffnessFl, VsFeedforward, VsGains, VsReference, VsState,
};
use flex_ctrl::{CtrlError, Reference};
use flex_dyn::{Data, rnea, samples};
use variable_stiffness_common::k_plant_rhs;

const B: [f64; 2] = [0.1, 0.15];

/// q_d, its four derivatives, k_d and its two derivatives at t (smooth sinusoids).
fn reference(t: f64) -> [Vec<f64>; 8] {
    let a = [0.6, -0.4];
    let w = [1.3, 2.1];
    let ph = [0.2, -0.7];
    let c = [0.3, -0.5];
    let mut out: [Vec<f64>; 8] = Default::default();
    for i in 0..2 {
        let s = (w[i] * t + ph[i]).sin();
        let co = (w[i] * t + ph[i]).cos();
        let wi = w[i];
        out[0].push(c[i] + a[i] * s);
        out[1].push(a[i] * wi * co);
        out[2].push(-a[i] * wi * wi * s);
        out[3].push(-a[i] * wi.powi(3) * co);
        out[4].push(a[i] * wi.powi(4) * s);
        let (k0, ak, wk) = ([50.0, 35.0][i], [15.0, 10.0][i], [0.9, 1.7][i]);
        out[5].push(k0 + ak * (wk * t).sin());
        out[6].push(ak * wk * (wk * t).cos());
        out[7].push(-ak * wk * wk * (wk * t).sin());
    }
    out
}

fn vsref(r: &[Vec<f64>; 8]) -> VsReference<'_> {
    VsReference {
        link: Reference {
            q: &r[0],
            dq: &r[1],
            ddq: &r[2],
            d3q: &r[3],
            d4q: &r[4],
        },
        k: &r[5],
        dk: &r[6],
        ddk: &r[7],
    }
}

fn beta_gamma(i: usize, x: &JointSample) -> (f64, f64) {
    let phi = x.q - x.theta;
    (
        -3.0 * x.dk - 40.0 * phi * phi + (x.q + i as f64).sin(),
        2.0 + phi.cos() + 0.1 * x.dtheta * x.dtheta,
    )
}

/// (θ_d, θ̇_d, θ̈_d, τ_d, τ_k,d, input_d) at t.
fn ff_at<S: StiffnessDynamics>(ff: &mut VsFeedforward<S>, t: f64) -> [Vec<f64>; 6] {
    let r = reference(t);
    let o = ff.compute(&vsref(&r)).unwrap();
    [
        o.theta.as_slice().to_vec(),
        o.dtheta.as_slice().to_vec(),
        o.ddtheta.as_slice().to_vec(),
        o.tau.as_slice().to_vec(),
        o.tau_k.as_slice().to_vec(),
        o.stiffness_input.as_slice().to_vec(),
    ]
}

fn check_feedforward<S: StiffnessDynamics + Clone>(
    st: S,
    coeff: &dyn Fn(usize, &JointSample) -> (f64, f64),
) {
    let model = samples::planar_two_link();
    let mut ff = VsFeedforward::new(&model, &B, st.clone()).unwrap();
    let gains = VsGains::from_poles(2, 8.0, 8.0).unwrap();
    let mut fl = VariableStiffnessFl::new(&model, &B, st.clone(), &gains).unwrap();
    let mut data = Data::new(&model);
    let h = 1e-4;
    for &t in &[0.0, 0.37, 1.1, 2.5, 4.0] {
        let c = ff_at(&mut ff, t);
        let p = ff_at(&mut ff, t + h);
        let m = ff_at(&mut ff, t - h);
        let p2 = ff_at(&mut ff, t + 2.0 * h);
        let m2 = ff_at(&mut ff, t - 2.0 * h);
        // 4th-order central differences
        let d =
            |k: usize, i: usize| (8.0 * (p[k][i] - m[k][i]) - (p2[k][i] - m2[k][i])) / (12.0 * h);
        let r = reference(t);
        for i in 0..2 {
            // θ̇_d = d/dt θ_d (the slide's formula), θ̈_d = d/dt θ̇_d
            assert!(
                (c[1][i] - d(0, i)).abs() < 1e-7 * (1.0 + c[1][i].abs()),
                "dtheta"
            );
            assert!(
                (c[2][i] - d(1, i)).abs() < 1e-7 * (1.0 + c[2][i].abs()),
                "ddtheta"
            );
            // motor equation along the nominal: B θ̈_d + K_d(θ_d − q_d) = τ_d, θ̈_d by FD
            let lhs = B[i] * d(1, i) + r[5][i] * (c[0][i] - r[0][i]);
            assert!(
                (lhs - c[3][i]).abs() < 1e-7 * (1.0 + c[3][i].abs()),
                "motor eq"
            );
        }
        // link equation along the nominal: M q̈_d + N + K_d(q_d − θ_d) = 0
        let tr = rnea(&model, &mut data, &r[0], &r[1], &r[2])
            .unwrap()
            .clone();
        for i in 0..2 {
            assert!((tr[i] + r[5][i] * (r[0][i] - c[0][i])).abs() < 1e-11 * (1.0 + tr[i].abs()));
        }
        // stiffness: k̈_d = β(x_d) + γ(x_d) input_d; τ_k,d = k_d for model 1
        for i in 0..2 {
            let js = JointSample {
                q: r[0][i],
                dq: r[1][i],
                theta: c[0][i],
                dtheta: c[1][i],
                k: r[5][i],
                dk: r[6][i],
            };
            let (b, g) = coeff(i, &js);
            assert!((b + g * c[5][i] - r[7][i]).abs() < 1e-11 * (1.0 + r[7][i].abs()));
            if st.dynamic_extension() {
                assert_eq!(c[4][i], r[5][i]);
            } else {
                assert_eq!(c[4][i], c[5][i]);
            }
        }
        // at x_e = x_d the tracking law returns the feedforward (Ψ(x_d) = z_d, so v = v_f)
        let xd: Vec<f64> = [
            r[0].clone(),
            r[1].clone(),
            c[0].clone(),
            c[1].clone(),
            r[5].clone(),
            r[6].clone(),
        ]
        .concat();
        let x = VsState {
            q: &xd[0..2],
            dq: &xd[2..4],
            theta: &xd[4..6],
            dtheta: &xd[6..8],
            k: &xd[8..10],
            dk: &xd[10..12],
        };
        let cmd = fl.compute(&x, &vsref(&r)).unwrap();
        let (tau, inp) = (cmd.tau.clone(), cmd.stiffness_input.clone());
        for i in 0..2 {
            assert!((tau[i] - c[3][i]).abs() < 1e-9 * (1.0 + c[3][i].abs()));
            assert!((inp[i] - c[5][i]).abs() < 1e-9 * (1.0 + c[5][i].abs()));
            assert!((fl.link_acceleration()[i] - r[2][i]).abs() < 1e-9);
            assert!((fl.link_jerk()[i] - r[3][i]).abs() < 1e-8);
        }
    }
}

#[test]
fn feedforward_model1() {
    check_feedforward(DirectStiffness, &|_, _| (0.0, 1.0));
}

#[test]
fn feedforward_model2_constant_gain() {
    check_feedforward(ConstantGain::new(&[3.0, 5.0]).unwrap(), &|i, _| {
        (0.0, [3.0, 5.0][i])
    });
}

#[test]
fn feedforward_model2_state_dependent() {
    check_feedforward(StiffnessFn(beta_gamma), &beta_gamma);
}

#[test]
fn feedforward_rejects_nonpositive_stiffness() {
    let model = samples::planar_two_link();
    let mut ff = VsFeedforward::new(&model, &B, DirectStiffness).unwrap();
    let mut r = reference(0.3);
    r[5][1] = 0.0;
    assert!(matches!(
        ff.compute(&vsref(&r)),
        Err(CtrlError::Singular { .. })
    ));
    r[5][1] = f64::NAN;
    assert!(matches!(
        ff.compute(&vsref(&r)),
        Err(CtrlError::NonFinite { .. })
    ));
}

/// Closed loop (controller at every RK4 stage), from a perturbed initial state:
/// q → q_d and k → k_d.
fn closed_loop<S: StiffnessDynamics + Clone>(
    st: S,
    coeff: &dyn Fn(usize, &JointSample) -> (f64, f64),
) -> (f64, f64, f64, f64) {
    let model = samples::planar_two_link();
    let n = 2;
    let gains = VsGains::from_poles(n, 8.0, 6.0).unwrap();
    let mut fl = VariableStiffnessFl::new(&model, &B, st.clone(), &gains).unwrap();
    let mut ff = VsFeedforward::new(&model, &B, st).unwrap();
    let r0 = reference(0.0);
    let o = ff.compute(&vsref(&r0)).unwrap();
    let mut x: Vec<f64> = [
        r0[0].iter().map(|v| v + 0.05).collect::<Vec<_>>(),
        r0[1].clone(),
        o.theta.as_slice().to_vec(),
        o.dtheta.as_slice().to_vec(),
        r0[5].iter().map(|v| v - 6.0).collect(),
        r0[6].clone(),
    ]
    .concat();
    let err = |x: &[f64], t: f64| {
        let r = reference(t);
        let eq = (0..n).fold(0.0_f64, |m, i| m.max((x[i] - r[0][i]).abs()));
        let ek = (0..n).fold(0.0_f64, |m, i| m.max((x[4 * n + i] - r[5][i]).abs()));
        (eq, ek)
    };
    let (eq0, ek0) = err(&x, 0.0);
    let dt = 1e-3;
    let mut data = Data::new(&model);
    let steps = 3000;
    for s in 0..steps {
        let t0 = s as f64 * dt;
        // one RK4 step with the controller evaluated at every stage
        let mut f = |xs: &[f64], tt: f64| {
            let r = reference(tt);
            let xe = VsState {
                q: &xs[0..2],
                dq: &xs[2..4],
                theta: &xs[4..6],
                dtheta: &xs[6..8],
                k: &xs[8..10],
                dk: &xs[10..12],
            };
            let c = fl.compute(&xe, &vsref(&r)).unwrap();
            let tau = c.tau.as_slice().to_vec();
            let w = c.stiffness_input.as_slice().to_vec();
            k_plant_rhs(&model, &mut data, &B, coeff, xs, &tau, &w)
        };
        let k1 = f(&x, t0);
        let xa: Vec<f64> = x.iter().zip(&k1).map(|(a, b)| a + dt / 2.0 * b).collect();
        let k2 = f(&xa, t0 + dt / 2.0);
        let xb: Vec<f64> = x.iter().zip(&k2).map(|(a, b)| a + dt / 2.0 * b).collect();
        let k3 = f(&xb, t0 + dt / 2.0);
        let xc: Vec<f64> = x.iter().zip(&k3).map(|(a, b)| a + dt * b).collect();
        let k4 = f(&xc, t0 + dt);
        for i in 0..x.len() {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    let (eq, ek) = err(&x, steps as f64 * dt);
    (eq0, ek0, eq, ek)
}

#[test]
fn closed_loop_tracking_model1() {
    let (eq0, ek0, eq, ek) = closed_loop(DirectStiffness, &|_, _| (0.0, 1.0));
    println!("model 1: |q - q_d| {eq0:.2e} -> {eq:.2e}, |k - k_d| {ek0:.2e} -> {ek:.2e}");
    assert!(eq < 1e-4 * eq0 && ek < 1e-4 * ek0);
}

#[test]
fn closed_loop_tracking_model2() {
    let (eq0, ek0, eq, ek) = closed_loop(StiffnessFn(beta_gamma), &beta_gamma);
    println!("model 2: |q - q_d| {eq0:.2e} -> {eq:.2e}, |k - k_d| {ek0:.2e} -> {ek:.2e}");
    assert!(eq < 1e-4 * eq0 && ek < 1e-4 * ek0);
}
