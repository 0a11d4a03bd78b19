//! Property test: `NonlinearCancellation::compute` (law (26) of 000_daacad520e10b47d.txt,
//! n-DoF) returns finite outputs or an error at any state — never NaN/inf.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic,
    clippy::too_many_arguments,
    clippy::needless_range_loop,
    clippy::type_complexity,
    missing_docs
)]

use std::sync::Arc;

use flex_ctrl::jet::Real;
use flex_ctrl::{
    Characteristic, Cubic, ElasticState, Linear, NonlinearCancellation, NonlinearJoints,
    SharedTransmission, VsaII,
};
use flex_dyn::samples;
use proptest::prelude::*;

struct Sinh;
impl Characteristic for Sinh {
    const NAME: &'static str = "sinh";
    fn tau_e<T: Real>(&self, phi: T) -> T {
        (phi / 0.3).sinh() * 30.0
    }
}

fn check(ctrl: &mut NonlinearCancellation, s: &ElasticState<'_>, tau0: &[f64]) {
    match ctrl.compute(s, tau0) {
        Ok(tau) => {
            assert!(tau.iter().all(|x| x.is_finite()));
            assert!(ctrl.phi0().iter().all(|x| x.is_finite()));
            assert!(ctrl.dphi0().iter().all(|x| x.is_finite()));
            assert!(ctrl.alpha_g().iter().all(|x| x.is_finite() && *x > 0.0));
            assert!(ctrl.gravity_torque().iter().all(|x| x.is_finite()));
        }
        Err(e) => {
            if let flex_ctrl::CtrlError::NoConvergence { residual, .. } = e {
                assert!(!residual.is_nan());
            }
        }
    }
}

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -3.0f64..3.0,
        1 => -1e6f64..1e6,
        1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-f64::INFINITY), Just(1e300)],
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn single_link_never_nan(
        which in 0usize..4,
        q in value(), th in value(), dq in value(), dth in value(), tau0 in value(),
    ) {
        let model = samples::single_link().unwrap();
        let t: SharedTransmission = match which {
            0 => Arc::new(Cubic::new(100.0, 500.0).unwrap()),
            1 => Arc::new(VsaII::new(800.0, 1.5).unwrap()),
            2 => Arc::new(Sinh),
            _ => Arc::new(Linear::new(100.0).unwrap()),
        };
        let joints = NonlinearJoints::new(vec![t], &[50.0], &[0.1], &[1.0]).unwrap();
        let mut ctrl = NonlinearCancellation::new(&model, &joints).unwrap();
        let s = ElasticState { q: &[q], theta: &[th], dq: &[dq], dtheta: &[dth] };
        check(&mut ctrl, &s, &[tau0]);
        // and a second call, warm-started
        check(&mut ctrl, &s, &[tau0]);
    }

    #[test]
    fn ur5_never_nan(
        q in proptest::collection::vec(value(), 6),
        phi in proptest::collection::vec(-0.5f64..0.5, 6),
        dq in proptest::collection::vec(value(), 6),
        dth in proptest::collection::vec(value(), 6),
        tau0 in proptest::collection::vec(value(), 6),
    ) {
        let model = samples::ur5().unwrap();
        let ts: Vec<SharedTransmission> = vec![
            Arc::new(Cubic::new(4000.0, 4e6).unwrap()),
            Arc::new(Cubic::new(5000.0, 5e6).unwrap()),
            Arc::new(VsaII::new(8000.0, 1.5).unwrap()),
            Arc::new(Sinh),
            Arc::new(Linear::new(500.0).unwrap()),
            Arc::new(Cubic::new(300.0, 1e5).unwrap()),
        ];
        let joints = NonlinearJoints::new(ts, &[0.5; 6], &[0.2; 6], &[0.5; 6]).unwrap();
        let mut ctrl = NonlinearCancellation::new(&model, &joints).unwrap();
        let th: Vec<f64> = q.iter().zip(&phi).map(|(a, b)| a - b).collect();
        let s = ElasticState { q: &q, theta: &th, dq: &dq, dtheta: &dth };
        check(&mut ctrl, &s, &tau0);
    }
}
