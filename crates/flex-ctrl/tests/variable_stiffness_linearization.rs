//! The variable-stiffness feedback linearization of the 002 slides ("Feedback Linearized
//! Model", "Dynamic Feedback Linearization", "Control Strategy") against an independent
//! evaluation: under the computed (τ, τ_k) (model 2) or (τ, u_k) (model 1), the plant
//! integrated by RK4 with the inputs held has q⁽⁴⁾ = v_q and k̈ = v_k (finite differences),
//! on the planar two-link arm; the decoupling matrix Q, its singularities, Ψ and the gains.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod variable_stiffness_common;

use flex_ctrl::variable_stiffness::{
    ConstantGain, DirectStiffness, JointSample, StiffnessDynamics, StiffnessFn,
    VariableStiffnessFl, VsGains, VsReference, VsState,
};
use flex_ctrl::{CtrlError, FlGains, Reference};
use flex_dyn::samples::{self, SampleRng};
use flex_dyn::{Data, crba};
use nalgebra::{DMatrix, DVector};
use variable_stiffness_common::{
    first_derivative_along, k_link_acc, k_plant_rhs, random_k_state, rel_err,
    second_derivative_along,
};

const B: [f64; 2] = [0.1, 0.15];

fn state(x: &[f64], n: usize) -> VsState<'_> {
    VsState {
        q: &x[..n],
        dq: &x[n..2 * n],
        theta: &x[2 * n..3 * n],
        dtheta: &x[3 * n..4 * n],
        k: &x[4 * n..5 * n],
        dk: &x[5 * n..],
    }
}

/// A state-dependent second-order stiffness model: β = −3k̇ − 40(q − θ)² + sin q,
/// γ = 2 + cos(q − θ) + 0.1 θ̇².
fn beta_gamma(i: usize, x: &JointSample) -> (f64, f64) {
    let phi = x.q - x.theta;
    (
        -3.0 * x.dk - 40.0 * phi * phi + (x.q + i as f64).sin(),
        2.0 + phi.cos() + 0.1 * x.dtheta * x.dtheta,
    )
}

/// Check q⁽⁴⁾ = v_q, k̈ = v_k on the plant for `law`, with the plant's stiffness dynamics
/// k̈ = β + γ w given by `coeff`: |error| ≤ 1e-6 max(1, ‖v‖∞). Also prints the error
/// relative to the plant's drift α = q⁽⁴⁾ at zero input (the size of the terms the law
/// cancels). Returns the worst error relative to ‖v‖∞.
fn check_law<S: StiffnessDynamics>(
    law: &mut VariableStiffnessFl<S>,
    coeff: &dyn Fn(usize, &JointSample) -> (f64, f64),
    seed: u64,
) -> f64 {
    let model = samples::planar_two_link();
    let n = model.nv();
    let mut rng = SampleRng::new(seed);
    let mut worst = 0.0_f64;
    let (h, steps) = (1.5e-3, 80);
    for _ in 0..8 {
        let x0 = random_k_state(&mut rng, n);
        let v_q = rng.vec(n, -50.0, 50.0);
        let v_k = rng.vec(n, -100.0, 100.0);
        let cmd = law.compute_with_input(&state(&x0, n), &v_q, &v_k).unwrap();
        let tau = cmd.tau.as_slice().to_vec();
        let w = cmd.stiffness_input.as_slice().to_vec();
        let mut data = Data::new(&model);
        let mut data2 = Data::new(&model);
        let zero = vec![0.0; n];
        let mut f0 = |x: &[f64]| k_plant_rhs(&model, &mut data, &B, coeff, x, &zero, &zero);
        let alpha = second_derivative_along(
            &mut f0,
            &mut |x: &[f64]| k_link_acc(&model, &mut data2, x),
            &x0,
            h,
            steps,
        );
        let mut f = |x: &[f64]| k_plant_rhs(&model, &mut data, &B, coeff, x, &tau, &w);
        let q4 = second_derivative_along(
            &mut f,
            &mut |x: &[f64]| k_link_acc(&model, &mut data2, x),
            &x0,
            h,
            steps,
        );
        let kdd = second_derivative_along(
            &mut f,
            &mut |x: &[f64]| x[4 * n..5 * n].to_vec(),
            &x0,
            h,
            steps,
        );
        let amax = |x: &[f64]| x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let dq = amax(&q4.iter().zip(&v_q).map(|(a, b)| a - b).collect::<Vec<_>>());
        let tol = 1e-6 * amax(&v_q).max(1.0);
        assert!(
            dq <= tol,
            "q4 {q4:?} vs v_q {v_q:?} (alpha {alpha:?}): {dq:e}"
        );
        let e_k = rel_err(&kdd, &v_k);
        assert!(e_k < 1e-6, "kdd {kdd:?} vs v_k {v_k:?}: {e_k:e}");
        println!(
            "  |q4 - v_q| = {dq:.2e} = {:.2e} |v_q| = {:.2e} |alpha|; k̈: {e_k:.2e}",
            dq / amax(&v_q),
            dq / amax(&alpha)
        );
        worst = worst.max(dq / amax(&v_q)).max(e_k);
    }
    worst
}

#[test]
fn model2_constant_gain_linearizes_the_plant() {
    let model = samples::planar_two_link();
    let gains = VsGains::from_poles(2, 10.0, 10.0).unwrap();
    let cg = ConstantGain::new(&[4.0, -2.5]).unwrap();
    let mut law = VariableStiffnessFl::new(&model, &B, cg, &gains).unwrap();
    let worst = check_law(&mut law, &|i, _| (0.0, if i == 0 { 4.0 } else { -2.5 }), 11);
    println!("model 2 (constant gamma): worst relative error {worst:e}");
}

#[test]
fn model2_state_dependent_linearizes_the_plant() {
    let model = samples::planar_two_link();
    let gains = VsGains::from_poles(2, 10.0, 10.0).unwrap();
    let mut law = VariableStiffnessFl::new(&model, &B, StiffnessFn(beta_gamma), &gains).unwrap();
    let worst = check_law(&mut law, &beta_gamma, 12);
    println!("model 2 (beta, gamma of the state): worst relative error {worst:e}");
}

#[test]
fn model1_dynamic_extension_linearizes_the_plant() {
    // Model 1: k = τ_k with τ̈_k = u_k: the plant's (k, k̇) are the extension's states and
    // k̈ = u_k, i.e. (β, γ) = (0, 1) with w = u_k.
    let model = samples::planar_two_link();
    let gains = VsGains::from_poles(2, 10.0, 10.0).unwrap();
    let mut law = VariableStiffnessFl::new(&model, &B, DirectStiffness, &gains).unwrap();
    let worst = check_law(&mut law, &|_, _| (0.0, 1.0), 13);
    println!("model 1 (dynamic extension): worst relative error {worst:e}");
}

#[test]
fn psi_gives_the_plant_acceleration_and_jerk() {
    let model = samples::planar_two_link();
    let n = 2;
    let gains = VsGains::from_poles(n, 10.0, 10.0).unwrap();
    let mut law = VariableStiffnessFl::new(&model, &B, StiffnessFn(beta_gamma), &gains).unwrap();
    let mut rng = SampleRng::new(5);
    for _ in 0..5 {
        let x0 = random_k_state(&mut rng, n);
        let mut z = vec![0.0; 6 * n];
        law.linearizing_coordinates(&state(&x0, n), &mut z).unwrap();
        assert_eq!(&z[..2 * n], &x0[..2 * n]);
        assert_eq!(&z[4 * n..], &x0[4 * n..]);
        let zero = vec![0.0; n];
        let mut data = Data::new(&model);
        let mut data2 = Data::new(&model);
        let mut f = |x: &[f64]| k_plant_rhs(&model, &mut data, &B, &beta_gamma, x, &zero, &zero);
        let qdd =
            first_derivative_along(&mut f, &mut |x: &[f64]| x[n..2 * n].to_vec(), &x0, 2e-3, 80);
        let q3 = first_derivative_along(
            &mut f,
            &mut |x: &[f64]| k_link_acc(&model, &mut data2, x),
            &x0,
            1.5e-3,
            80,
        );
        assert!(rel_err(&z[2 * n..3 * n], &qdd) < 1e-8, "{z:?} {qdd:?}");
        assert!(rel_err(&z[3 * n..4 * n], &q3) < 1e-7, "{z:?} {q3:?}");
    }
}

/// Q(u₁ − u₂) = v₁ − v₂ for the static feedback u(v), and Q has the structure of the
/// slides (sign-corrected) against an explicit M⁻¹.
#[test]
fn decoupling_matrix_is_consistent_with_the_law() {
    let model = samples::planar_two_link();
    let n = 2;
    let gains = VsGains::from_poles(n, 10.0, 10.0).unwrap();
    let mut law = VariableStiffnessFl::new(&model, &B, StiffnessFn(beta_gamma), &gains).unwrap();
    let mut law1 = VariableStiffnessFl::new(&model, &B, DirectStiffness, &gains).unwrap();
    let mut rng = SampleRng::new(9);
    for _ in 0..10 {
        let x0 = random_k_state(&mut rng, n);
        let x = state(&x0, n);
        let (v1q, v1k, v2q, v2k) = (
            rng.vec(n, -50.0, 50.0),
            rng.vec(n, -50.0, 50.0),
            rng.vec(n, -50.0, 50.0),
            rng.vec(n, -50.0, 50.0),
        );
        let u = |law: &mut VariableStiffnessFl<_>, vq: &[f64], vk: &[f64]| {
            let c = law.compute_with_input(&x, vq, vk).unwrap();
            DVector::from_iterator(2 * n, c.tau.iter().chain(c.stiffness_input.iter()).copied())
        };
        let du = u(&mut law, &v1q, &v1k) - u(&mut law, &v2q, &v2k);
        let q = law.decoupling_matrix(&x).unwrap().clone();
        let dv = DVector::from_iterator(
            2 * n,
            v1q.iter()
                .zip(&v2q)
                .map(|(a, b)| a - b)
                .chain(v1k.iter().zip(&v2k).map(|(a, b)| a - b)),
        );
        assert!((&q * du - &dv).amax() < 1e-9 * dv.amax());

        // explicit structure
        let mut data = Data::new(&model);
        let minv = crba(&model, &mut data, x.q)
            .unwrap()
            .clone()
            .try_inverse()
            .unwrap();
        let kb = DMatrix::from_fn(n, n, |i, j| if i == j { x.k[i] / B[i] } else { 0.0 });
        let gam: Vec<f64> = (0..n).map(|i| beta_gamma(i, &x.joint(i)).1).collect();
        let pg = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                (x.q[i] - x.theta[i]) * gam[i]
            } else {
                0.0
            }
        });
        let mut expect = DMatrix::zeros(2 * n, 2 * n);
        expect.view_mut((0, 0), (n, n)).copy_from(&(&minv * kb));
        expect.view_mut((0, n), (n, n)).copy_from(&(-(&minv * pg)));
        for i in 0..n {
            expect[(n + i, n + i)] = gam[i];
        }
        assert!((&q - &expect).amax() < 1e-12 * expect.amax());

        // model 1: the slide's [[M⁻¹KB⁻¹, −M⁻¹Φ], [0, I]]
        let q1 = law1.decoupling_matrix(&x).unwrap();
        for i in 0..n {
            for j in 0..n {
                let phi = x.q[j] - x.theta[j];
                assert!((q1[(i, n + j)] + minv[(i, j)] * phi).abs() < 1e-12);
                assert_eq!(q1[(n + i, j)], 0.0);
                assert_eq!(q1[(n + i, n + j)], if i == j { 1.0 } else { 0.0 });
            }
        }
    }
}

#[test]
fn singular_when_stiffness_vanishes_or_gamma_is_zero() {
    let model = samples::planar_two_link();
    let n = 2;
    let gains = VsGains::from_poles(n, 10.0, 10.0).unwrap();
    let mut rng = SampleRng::new(3);
    let x0 = random_k_state(&mut rng, n);
    let v = [1.0, 2.0];
    let is_singular = |r: Result<(), CtrlError>| matches!(r, Err(CtrlError::Singular { .. }));
    for kbad in [0.0, -1.0, -1e-300] {
        let mut x = x0.clone();
        x[4 * n + 1] = kbad;
        let mut law = VariableStiffnessFl::new(&model, &B, DirectStiffness, &gains).unwrap();
        assert!(is_singular(
            law.compute_with_input(&state(&x, n), &v, &v).map(|_| ())
        ));
        assert!(is_singular(
            law.decoupling_matrix(&state(&x, n)).map(|_| ())
        ));
        let mut law2 =
            VariableStiffnessFl::new(&model, &B, ConstantGain::uniform(2, 1.0).unwrap(), &gains)
                .unwrap();
        let r = VsReference {
            link: Reference {
                q: &v,
                dq: &v,
                ddq: &v,
                d3q: &v,
                d4q: &v,
            },
            k: &v,
            dk: &v,
            ddk: &v,
        };
        assert!(is_singular(law2.compute(&state(&x, n), &r).map(|_| ())));
    }
    // k_i → 0⁺: either a finite command or an error, never NaN/inf
    for ksmall in [1e-3, 1e-12, 1e-200, 1e-320] {
        let mut x = x0.clone();
        x[4 * n] = ksmall;
        let mut law = VariableStiffnessFl::new(&model, &B, DirectStiffness, &gains).unwrap();
        match law.compute_with_input(&state(&x, n), &v, &v) {
            Ok(c) => assert!(c.tau.iter().all(|t| t.is_finite())),
            Err(e) => assert!(matches!(
                e,
                CtrlError::NonFinite { .. } | CtrlError::Singular { .. }
            )),
        }
    }
    // γ_i = 0 at this state
    let gamma0 = |i: usize, _: &JointSample| (0.0, if i == 1 { 0.0 } else { 1.0 });
    let mut law = VariableStiffnessFl::new(&model, &B, StiffnessFn(gamma0), &gains).unwrap();
    assert!(is_singular(
        law.compute_with_input(&state(&x0, n), &v, &v).map(|_| ())
    ));
    assert!(is_singular(
        law.decoupling_matrix(&state(&x0, n)).map(|_| ())
    ));
    assert!(ConstantGain::new(&[1.0, 0.0]).is_err());
    // non-finite coefficients from a user model are an error, not a NaN torque
    let bad = |_: usize, _: &JointSample| (f64::NAN, 1.0);
    let mut law = VariableStiffnessFl::new(&model, &B, StiffnessFn(bad), &gains).unwrap();
    assert!(matches!(
        law.compute_with_input(&state(&x0, n), &v, &v),
        Err(CtrlError::NonFinite { .. })
    ));
}

#[test]
fn outer_loop_is_v_f_plus_p_times_error() {
    let model = samples::planar_two_link();
    let n = 2;
    let fl = FlGains::new(&[1.0, 2.0], &[3.0, 4.0], &[5.0, 6.0], &[4.0, 5.0]).unwrap();
    let gains = VsGains::new(&fl, &[7.0, 8.0], &[9.0, 10.0]).unwrap();
    let mut law = VariableStiffnessFl::new(&model, &B, StiffnessFn(beta_gamma), &gains).unwrap();
    let mut rng = SampleRng::new(21);
    let x0 = random_k_state(&mut rng, n);
    let x = state(&x0, n);
    let r: Vec<Vec<f64>> = (0..8).map(|_| rng.vec(n, -2.0, 2.0)).collect();
    let kd = rng.vec(n, 30.0, 60.0);
    let rf = VsReference {
        link: Reference {
            q: &r[0],
            dq: &r[1],
            ddq: &r[2],
            d3q: &r[3],
            d4q: &r[4],
        },
        k: &kd,
        dk: &r[6],
        ddk: &r[7],
    };
    let cmd = law.compute(&x, &rf).unwrap();
    let (tau, w) = (cmd.tau.clone(), cmd.stiffness_input.clone());
    let qdd = law.link_acceleration().clone();
    let q3 = law.link_jerk().clone();
    let g = fl.gains();
    let vq: Vec<f64> = (0..n)
        .map(|i| {
            r[4][i]
                + g[3][i] * (r[3][i] - q3[i])
                + g[2][i] * (r[2][i] - qdd[i])
                + g[1][i] * (r[1][i] - x.dq[i])
                + g[0][i] * (r[0][i] - x.q[i])
        })
        .collect();
    let sk = gains.stiffness();
    let vk: Vec<f64> = (0..n)
        .map(|i| r[7][i] + sk[1][i] * (r[6][i] - x.dk[i]) + sk[0][i] * (kd[i] - x.k[i]))
        .collect();
    let c2 = law.compute_with_input(&x, &vq, &vk).unwrap();
    assert!((c2.tau - tau).amax() < 1e-12 * (1.0 + c2.tau.amax()));
    assert!((c2.stiffness_input - w).amax() < 1e-12 * (1.0 + c2.stiffness_input.amax()));
}

#[test]
fn gains_must_be_hurwitz_and_inputs_checked() {
    let fl = FlGains::from_pole(2, 5.0).unwrap();
    assert!(VsGains::new(&fl, &[1.0, -1.0], &[1.0, 1.0]).is_err());
    assert!(VsGains::new(&fl, &[1.0, 1.0], &[0.0, 1.0]).is_err());
    assert!(VsGains::new(&fl, &[1.0], &[1.0]).is_err());
    assert!(VsGains::new(&fl, &[f64::NAN, 1.0], &[1.0, 1.0]).is_err());
    assert!(VsGains::from_poles(2, 5.0, -1.0).is_err());
    assert!(VsGains::from_poles(2, -5.0, 1.0).is_err());
    let g = VsGains::from_poles(2, 5.0, 3.0).unwrap();
    assert_eq!(g.stiffness()[0][0], 9.0);
    assert_eq!(g.stiffness()[1][0], 6.0);

    let model = samples::planar_two_link();
    assert!(VariableStiffnessFl::new(&model, &[0.1], DirectStiffness, &g).is_err());
    assert!(VariableStiffnessFl::new(&model, &[0.1, 0.0], DirectStiffness, &g).is_err());
    let g3 = VsGains::from_poles(3, 5.0, 3.0).unwrap();
    assert!(VariableStiffnessFl::new(&model, &B, DirectStiffness, &g3).is_err());
    let mut law = VariableStiffnessFl::new(&model, &B, DirectStiffness, &g).unwrap();
    let mut rng = SampleRng::new(1);
    let mut x0 = random_k_state(&mut rng, 2);
    assert!(matches!(
        law.compute_with_input(&state(&x0, 2), &[1.0], &[1.0, 1.0]),
        Err(CtrlError::DimensionMismatch { .. })
    ));
    x0[3] = f64::INFINITY;
    assert!(matches!(
        law.compute_with_input(&state(&x0, 2), &[1.0, 1.0], &[1.0, 1.0]),
        Err(CtrlError::NonFinite { .. })
    ));
}
