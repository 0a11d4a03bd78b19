//! Property tests: the variable-stiffness laws of the 002 slides never return NaN/inf —
//! a finite command or an error — at random (also singular or extreme) states.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::Reference;
use flex_ctrl::variable_stiffness::devices::{
    MiglioreQuadratic, PalliExponential, VsaCubicPolynomial,
};
use flex_ctrl::variable_stiffness::{
    AntagonisticFl, ConstantGain, DirectStiffness, JointSample, PsState, StiffnessFn,
    VariableStiffnessFl, VsFeedforward, VsGains, VsReference, VsState,
};
use flex_dyn::samples;
use nalgebra::DVector;
use proptest::prelude::*;

fn finite(v: &DVector<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn gamma_fn(_: usize, x: &JointSample) -> (f64, f64) {
    // vanishes on q − θ = 0.5 and blows up for large rates
    (x.dk * x.dtheta.exp(), (x.q - x.theta - 0.5) * 3.0)
}

fn vec2() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(
        prop_oneof![
            8 => -3.0f64..3.0,
            1 => -1e6f64..1e6,
            1 => Just(0.0),
        ],
        2,
    )
}

fn kvec() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(
        prop_oneof![
            6 => 1.0f64..200.0,
            1 => -10.0f64..1.0,
            1 => Just(0.0),
            1 => 0.0f64..1e-300,
            1 => 1e200f64..1e300,
        ],
        2,
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn k_model_laws_never_nan(
        q in vec2(), dq in vec2(), th in vec2(), dth in vec2(), k in kvec(), dk in vec2(),
        vq in vec2(), vk in vec2(), r in prop::collection::vec(vec2(), 8), kd in kvec(),
    ) {
        let model = samples::planar_two_link();
        let b = [0.1, 0.2];
        let gains = VsGains::from_poles(2, 10.0, 5.0).unwrap();
        let x = VsState { q: &q, dq: &dq, theta: &th, dtheta: &dth, k: &k, dk: &dk };
        let rf = VsReference {
            link: Reference { q: &r[0], dq: &r[1], ddq: &r[2], d3q: &r[3], d4q: &r[4] },
            k: &kd, dk: &r[5], ddk: &r[6],
        };
        let mut l1 = VariableStiffnessFl::new(&model, &b, DirectStiffness, &gains).unwrap();
        let mut l2 = VariableStiffnessFl::new(
            &model, &b, ConstantGain::new(&[2.0, -1.0]).unwrap(), &gains).unwrap();
        let mut l3 = VariableStiffnessFl::new(&model, &b, StiffnessFn(gamma_fn), &gains).unwrap();
        macro_rules! check {
            ($law:expr) => {{
                if let Ok(c) = $law.compute(&x, &rf) {
                    prop_assert!(finite(c.tau) && finite(c.stiffness_input));
                }
                if let Ok(c) = $law.compute_with_input(&x, &vq, &vk) {
                    prop_assert!(finite(c.tau) && finite(c.stiffness_input));
                }
                if let Ok(m) = $law.decoupling_matrix(&x) {
                    prop_assert!(m.iter().all(|v| v.is_finite()));
                }
                let mut z = [0.0; 12];
                if $law.linearizing_coordinates(&x, &mut z).is_ok() {
                    prop_assert!(z.iter().all(|v| v.is_finite()));
                }
            }};
        }
        check!(l1);
        check!(l2);
        check!(l3);
        let mut ff = VsFeedforward::new(&model, &b, StiffnessFn(gamma_fn)).unwrap();
        if let Ok(o) = ff.compute(&rf) {
            prop_assert!(finite(o.tau) && finite(o.theta) && finite(o.dtheta));
            prop_assert!(finite(o.ddtheta) && finite(o.tau_k) && finite(o.stiffness_input));
        }
    }

    #[test]
    fn ps_laws_never_nan(
        q in vec2(), dq in vec2(), p in vec2(), dp in vec2(), s in vec2(), ds in vec2(),
        vq in vec2(), vk in vec2(), r in prop::collection::vec(vec2(), 8), kd in kvec(),
    ) {
        let model = samples::planar_two_link();
        let b = [0.02, 0.03];
        let gains = VsGains::from_poles(2, 10.0, 5.0).unwrap();
        let x = PsState { q: &q, dq: &dq, p: &p, dp: &dp, s: &s, ds: &ds };
        let rf = VsReference {
            link: Reference { q: &r[0], dq: &r[1], ddq: &r[2], d3q: &r[3], d4q: &r[4] },
            k: &kd, dk: &r[5], ddk: &r[6],
        };
        let mut a = AntagonisticFl::new(&model, vec![PalliExponential::default(); 2], &b, &gains).unwrap();
        let mut m = AntagonisticFl::new(&model, vec![MiglioreQuadratic::default(); 2], &b, &gains).unwrap();
        let mut v = AntagonisticFl::new(&model, vec![VsaCubicPolynomial::default(); 2], &b, &gains).unwrap();
        macro_rules! check {
            ($law:expr) => {{
                if let Ok(c) = $law.compute(&x, &rf) {
                    prop_assert!(finite(c.tau) && finite(c.tau_k) && finite(c.tau_alpha) && finite(c.tau_beta));
                }
                if let Ok(c) = $law.compute_with_input(&x, &vq, &vk) {
                    prop_assert!(finite(c.tau) && finite(c.tau_k));
                }
                if let Ok(q) = $law.decoupling_matrix(&x) {
                    prop_assert!(q.iter().all(|v| v.is_finite()));
                }
            }};
        }
        check!(a);
        check!(m);
        check!(v);
        let mut kl = VariableStiffnessFl::for_linear_device(
            &model, vec![VsaCubicPolynomial::default(); 2], &b, &gains).unwrap();
        if let Ok(c) = kl.compute_ps(&x, &rf) {
            prop_assert!(finite(c.tau) && finite(c.stiffness_input));
        }
        if let Ok(c) = kl.compute_ps_with_input(&x, &vq, &vk) {
            prop_assert!(finite(c.tau) && finite(c.stiffness_input));
        }
    }
}
