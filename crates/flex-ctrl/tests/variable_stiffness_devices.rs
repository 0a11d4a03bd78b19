//! The antagonistic devices of the 002 slides ("Application to Antagonistic Variable
//! Stiffness Devices", "Actual Variable Stiffness Joint Implementations") under feedback
//! linearization in (p, s) coordinates: the (p, s) plant integrated by RK4 with the inputs
//! held has q⁽⁴⁾ = v_q and k̈ = v_k (k = F(s)g′(q − p)) for all three devices; for the
//! linear-g devices the K(q − θ) law with the device's (β, γ) gives the same torques.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod variable_stiffness_common;

use flex_ctrl::CtrlError;
use flex_ctrl::Reference;
use flex_ctrl::jet::Jet;
use flex_ctrl::variable_stiffness::devices::{
    AntagonisticDevice, DeviceFunctions, MiglioreQuadratic, PalliExponential, VsaCubicPolynomial,
};
use flex_ctrl::variable_stiffness::{
    AntagonisticFl, DeviceJointAffine, JointSample, LinearDeviceStiffness, PsState,
    StiffnessDynamics, VariableStiffnessFl, VsGains, VsReference,
};
use flex_dyn::samples::{self, SampleRng};
use flex_dyn::{Data, Model};
use nalgebra::DVector;
use variable_stiffness_common::{
    ps_link_acc, ps_plant_rhs, ps_stiffness, rel_err, second_derivative_along,
};

const B: [f64; 2] = [0.02, 0.03];

fn ps(x: &[f64], n: usize) -> PsState<'_> {
    PsState {
        q: &x[..n],
        dq: &x[n..2 * n],
        p: &x[2 * n..3 * n],
        dp: &x[3 * n..4 * n],
        s: &x[4 * n..5 * n],
        ds: &x[5 * n..],
    }
}

fn random_ps_state(rng: &mut SampleRng, n: usize) -> Vec<f64> {
    let q = rng.vec(n, -1.2, 1.2);
    let dq = rng.vec(n, -1.0, 1.0);
    let delta = rng.vec(n, -0.1, 0.1);
    let p: Vec<f64> = q.iter().zip(&delta).map(|(a, b)| a - b).collect();
    let dp = rng.vec(n, -1.0, 1.0);
    let s = rng.vec(n, 0.2, 0.6);
    let ds = rng.vec(n, -1.0, 1.0);
    [q, dq, p, dp, s, ds].concat()
}

fn check_device<D: DeviceFunctions + Clone>(devices: Vec<D>, seed: u64) -> f64 {
    let model = samples::planar_two_link();
    let n = 2;
    let gains = VsGains::from_poles(n, 10.0, 10.0).unwrap();
    let mut law = AntagonisticFl::new(&model, devices.clone(), &B, &gains).unwrap();
    let mut rng = SampleRng::new(seed);
    let mut worst = 0.0_f64;
    for _ in 0..8 {
        let x0 = random_ps_state(&mut rng, n);
        let v_q = rng.vec(n, -50.0, 50.0);
        let v_k = rng.vec(n, -100.0, 100.0);
        let cmd = law.compute_with_input(&ps(&x0, n), &v_q, &v_k).unwrap();
        let tau = cmd.tau.as_slice().to_vec();
        let tau_k = cmd.tau_k.as_slice().to_vec();
        for i in 0..n {
            assert!(
                (cmd.tau_alpha[i] - cmd.tau_beta[i] - tau[i]).abs() < 1e-12 * (1.0 + tau[i].abs())
            );
            assert!(
                (cmd.tau_alpha[i] + cmd.tau_beta[i] - tau_k[i]).abs()
                    < 1e-12 * (1.0 + tau_k[i].abs())
            );
        }
        // the stiffness reported is F(s) g'(q − p)
        let k = ps_stiffness(&devices, &x0);
        assert!(rel_err(law.stiffness().as_slice(), &k) < 1e-14);
        let mut data = Data::new(&model);
        let mut data2 = Data::new(&model);
        let mut f = |x: &[f64]| ps_plant_rhs(&model, &mut data, &devices, &B, x, &tau, &tau_k);
        let q4 = second_derivative_along(
            &mut f,
            &mut |x: &[f64]| ps_link_acc(&model, &mut data2, &devices, x),
            &x0,
            1.5e-3,
            80,
        );
        let kdd = second_derivative_along(
            &mut f,
            &mut |x: &[f64]| ps_stiffness(&devices, x),
            &x0,
            1.5e-3,
            80,
        );
        let e_q = rel_err(&q4, &v_q);
        let e_k = rel_err(&kdd, &v_k);
        assert!(e_q < 1e-6, "{}: q4 {q4:?} vs {v_q:?}: {e_q:e}", D::NAME);
        assert!(e_k < 1e-6, "{}: kdd {kdd:?} vs {v_k:?}: {e_k:e}", D::NAME);
        worst = worst.max(e_q).max(e_k);
    }
    println!("{}: worst relative error {worst:e}", D::NAME);
    worst
}

#[test]
fn palli_exponential_is_linearized_in_ps_coordinates() {
    check_device(
        vec![
            PalliExponential::default(),
            PalliExponential::new(1.5, 0.8, 4.0, 0.5).unwrap(),
        ],
        31,
    );
}

#[test]
fn migliore_quadratic_is_linearized_in_ps_coordinates() {
    check_device(
        vec![
            MiglioreQuadratic::default(),
            MiglioreQuadratic::new(15.0, 8.0, 4.0, 2.0).unwrap(),
        ],
        32,
    );
}

#[test]
fn vsa_cubic_is_linearized_in_ps_coordinates() {
    check_device(
        vec![
            VsaCubicPolynomial::default(),
            VsaCubicPolynomial::new([20.0, 5.0, 8.0], [1.0, 3.0, 0.5]).unwrap(),
        ],
        33,
    );
}

/// For g linear, the K(q − θ) law (θ = p, motor inertia 2B, k = f(s), β = f″ṡ² − f′h/B,
/// γ = f′/B) gives the same (τ, τ_k) as the (p, s) law.
fn check_linear_equivalence<D: DeviceFunctions + Clone>(devices: Vec<D>, seed: u64) {
    let model = samples::planar_two_link();
    let n = 2;
    let gains = VsGains::from_poles(n, 10.0, 10.0).unwrap();
    let mut ps_law = AntagonisticFl::new(&model, devices.clone(), &B, &gains).unwrap();
    let mut k_law =
        VariableStiffnessFl::for_linear_device(&model, devices.clone(), &B, &gains).unwrap();
    let mut rng = SampleRng::new(seed);
    for _ in 0..10 {
        let x0 = random_ps_state(&mut rng, n);
        let x = ps(&x0, n);
        let v_q = rng.vec(n, -50.0, 50.0);
        let v_k = rng.vec(n, -100.0, 100.0);
        let a = ps_law.compute_with_input(&x, &v_q, &v_k).unwrap();
        let (ta, tka) = (a.tau.clone(), a.tau_k.clone());
        let b = k_law.compute_ps_with_input(&x, &v_q, &v_k).unwrap();
        assert!((b.tau - &ta).amax() < 1e-10 * (1.0 + ta.amax()));
        assert!((b.stiffness_input - &tka).amax() < 1e-10 * (1.0 + tka.amax()));
        // tracking law too
        let r: Vec<Vec<f64>> = (0..8).map(|_| rng.vec(n, -1.0, 1.0)).collect();
        let kd = rng.vec(n, 5.0, 15.0);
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
        let a = ps_law.compute(&x, &rf).unwrap();
        let (ta, tka) = (a.tau.clone(), a.tau_k.clone());
        let b = k_law.compute_ps(&x, &rf).unwrap();
        assert!((b.tau - &ta).amax() < 1e-10 * (1.0 + ta.amax()));
        assert!((b.stiffness_input - &tka).amax() < 1e-10 * (1.0 + tka.amax()));
        // the affine (β, γ) equals the stiffness model's
        for i in 0..n {
            let d = &devices[i];
            let (q, p, s, dd, ds) = (x.q[i], x.p[i], x.s[i], x.dq[i] - x.dp[i], x.ds[i]);
            let ev = d.eval(q, p, s).unwrap();
            let aff = DeviceJointAffine::new(&ev, d.g(p - q), dd, ds, 0.3, B[i]);
            let (beta, gamma) = aff.beta_gamma().unwrap();
            let js = JointSample {
                q,
                dq: x.dq[i],
                theta: p,
                dtheta: x.dp[i],
                k: ev.stiffness,
                dk: ev.stiffness_rate(dd, ds),
            };
            let (b2, g2) = k_law.stiffness_model().coefficients(i, &js).unwrap();
            assert!((beta - b2).abs() < 1e-12 * (1.0 + beta.abs()));
            assert!((gamma - g2).abs() < 1e-12 * (1.0 + gamma.abs()));
        }
    }
}

#[test]
fn migliore_k_model_equals_ps_model() {
    check_linear_equivalence(
        vec![
            MiglioreQuadratic::default(),
            MiglioreQuadratic::new(15.0, 8.0, 4.0, 2.0).unwrap(),
        ],
        41,
    );
}

#[test]
fn vsa_cubic_k_model_equals_ps_model() {
    check_linear_equivalence(
        vec![
            VsaCubicPolynomial::default(),
            VsaCubicPolynomial::new([20.0, 5.0, 8.0], [1.0, 3.0, 0.5]).unwrap(),
        ],
        42,
    );
}

#[test]
fn palli_departs_from_the_k_model() {
    // nonlinear g: rejected as a K(q − θ) stiffness model ...
    let r = LinearDeviceStiffness::new(vec![PalliExponential::default(); 2], &B);
    assert!(matches!(r, Err(CtrlError::InvalidParameter { .. })));
    // ... because k̈ depends on τ (k_τ = −f g″/2B ≠ 0 for δ ≠ 0): no k̈ = β + γτ_k
    let d = PalliExponential::default();
    let ev = d.eval_delta(0.05, 0.3).unwrap();
    let aff = DeviceJointAffine::new(&ev, d.g(-0.05), 0.2, -0.1, 1.0, 0.02);
    assert!(aff.k_tau != 0.0);
    assert!(aff.beta_gamma().is_none());
    // determinant −f f′(g′² − g g″)/(2B²), Palli: g′² − g g″ = b²c²
    let (a, b, c, _) = d.params();
    let f = (a * 0.3_f64).exp();
    let expect = -f * a * f * (b * c).powi(2) / (2.0 * 0.02 * 0.02);
    assert!((aff.determinant() - expect).abs() < 1e-10 * expect.abs());
    // the elastic torque is not k·(q − p)
    assert!((ev.torque - ev.stiffness * 0.05).abs() > 1e-4);
}

#[test]
fn singular_device_states_are_errors() {
    let model = samples::planar_two_link();
    let n = 2;
    let gains = VsGains::from_poles(n, 10.0, 10.0).unwrap();
    let mut rng = SampleRng::new(7);
    let x0 = random_ps_state(&mut rng, n);
    let v = [1.0, -1.0];
    // VSA cubic: f′(s) = 2a₁s + a₂ = 0 at s = −a₂/(2a₁) (γ = 0), f > 0 there
    let d = VsaCubicPolynomial::default();
    let ([a1, a2, _], _) = d.params();
    let mut x = x0.clone();
    x[4 * n] = -a2 / (2.0 * a1);
    let mut law = AntagonisticFl::new(&model, vec![d; 2], &B, &gains).unwrap();
    assert!(matches!(
        law.compute_with_input(&ps(&x, n), &v, &v),
        Err(CtrlError::Singular { .. })
    ));
    assert!(matches!(
        law.decoupling_matrix(&ps(&x, n)),
        Err(CtrlError::Singular { .. })
    ));
    let mut kl = VariableStiffnessFl::for_linear_device(&model, vec![d; 2], &B, &gains).unwrap();
    assert!(matches!(
        kl.compute_ps_with_input(&ps(&x, n), &v, &v),
        Err(CtrlError::Singular { .. })
    ));
    // Migliore: k = a₁s + a₂ = 0 at s = −a₂/a₁
    let m = MiglioreQuadratic::default();
    let (a1, a2, _, _) = m.params();
    let mut x = x0.clone();
    x[4 * n + 1] = -a2 / a1;
    let mut law = AntagonisticFl::new(&model, vec![m; 2], &B, &gains).unwrap();
    assert!(matches!(
        law.compute_with_input(&ps(&x, n), &v, &v),
        Err(CtrlError::Singular { .. })
    ));
    x[4 * n + 1] = -a2 / a1 - 0.1; // k < 0
    assert!(matches!(
        law.compute_with_input(&ps(&x, n), &v, &v),
        Err(CtrlError::Singular { .. })
    ));
    // wrong sizes
    assert!(AntagonisticFl::new(&model, vec![m; 3], &B, &gains).is_err());
    assert!(AntagonisticFl::new(&model, vec![m; 2], &[0.1, -0.1], &gains).is_err());
}

/// Q(u₁ − u₂) = v₁ − v₂ for the (p, s) law (Palli, Migliore).
fn check_ps_decoupling<D: DeviceFunctions + Clone>(model: &Model, devices: Vec<D>) {
    let n = 2;
    let gains = VsGains::from_poles(n, 10.0, 10.0).unwrap();
    let mut law = AntagonisticFl::new(model, devices, &B, &gains).unwrap();
    let mut rng = SampleRng::new(77);
    for _ in 0..5 {
        let x0 = random_ps_state(&mut rng, n);
        let x = ps(&x0, n);
        let vs: Vec<Vec<f64>> = (0..4).map(|_| rng.vec(n, -50.0, 50.0)).collect();
        let mut u = |vq: &[f64], vk: &[f64]| {
            let c = law.compute_with_input(&x, vq, vk).unwrap();
            DVector::from_iterator(2 * n, c.tau.iter().chain(c.tau_k.iter()).copied())
        };
        let du = u(&vs[0], &vs[1]) - u(&vs[2], &vs[3]);
        let q = law.decoupling_matrix(&x).unwrap().clone();
        let dv = DVector::from_iterator(
            2 * n,
            vs[0]
                .iter()
                .zip(&vs[2])
                .map(|(a, b)| a - b)
                .chain(vs[1].iter().zip(&vs[3]).map(|(a, b)| a - b)),
        );
        assert!((&q * du - &dv).amax() < 1e-9 * dv.amax());
    }
}

#[test]
fn ps_decoupling_matrix_is_consistent() {
    let model = samples::planar_two_link();
    check_ps_decoupling(&model, vec![PalliExponential::default(); 2]);
    check_ps_decoupling(&model, vec![MiglioreQuadratic::default(); 2]);
    check_ps_decoupling(&model, vec![VsaCubicPolynomial::default(); 2]);
}

#[test]
fn linear_device_stiffness_maps_s_to_k() {
    let d = VsaCubicPolynomial::default();
    let mut st = LinearDeviceStiffness::new(vec![d; 2], &B).unwrap();
    st.set_actuator_state(&[0.3, 0.5], &[1.0, -2.0]).unwrap();
    for (i, (s, ds)) in [(0.3, 1.0), (0.5, -2.0)].into_iter().enumerate() {
        let f = d.f(Jet::variable(s));
        assert!((st.stiffness()[i] - f.v).abs() < 1e-14);
        assert!((st.stiffness_rate()[i] - f.d1 * ds).abs() < 1e-13);
    }
    assert!(st.set_actuator_state(&[0.3], &[1.0, 1.0]).is_err());
    assert!(
        st.set_actuator_state(&[0.3, f64::NAN], &[1.0, 1.0])
            .is_err()
    );
}
