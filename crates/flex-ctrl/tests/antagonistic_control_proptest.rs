//! Property tests: `VsaCancellation` (39) and `AntagonisticConstantCancellation` (54–56) of
//! 000_daacad520e10b47d.txt return finite outputs or an error at any state — never NaN/inf.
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

use flex_ctrl::{
    AntagonisticConstantCancellation, AntagonisticState, ConstantAntagonisticDrives, Cubic,
    SharedTransmission, VsaCancellation, VsaII, VsaJoints,
};
use flex_dyn::samples;
use proptest::prelude::*;

fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -1.0f64..1.0,
        1 => -1e6f64..1e6,
        1 => prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(-f64::INFINITY), Just(1e300)],
    ]
}

fn finite(x: &nalgebra::DVector<f64>) -> bool {
    x.iter().all(|v| v.is_finite())
}

fn check_vsa(ctrl: &mut VsaCancellation, s: &AntagonisticState<'_>, tau0: &[f64]) {
    match ctrl.compute(s, tau0) {
        Ok(tau) => {
            assert!(finite(tau));
            assert!(finite(ctrl.phi0()) && finite(ctrl.dphi0()));
            assert!(ctrl.residuals().iter().all(|r| r.is_finite()));
            assert!(ctrl.iterations().iter().all(|i| *i <= 3 * 50));
        }
        Err(e) => {
            if let flex_ctrl::CtrlError::NoConvergence { residual, .. } = e {
                assert!(!residual.is_nan());
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn vsa_single_link_never_nan(
        vsa2 in any::<bool>(),
        q in value(), th1 in value(), th2 in value(),
        dq in value(), dth1 in value(), dth2 in value(),
        t1 in value(), t2 in value(),
    ) {
        let model = samples::single_link().unwrap();
        let t: SharedTransmission = if vsa2 {
            Arc::new(VsaII::new(800.0, 1.5).unwrap())
        } else {
            Arc::new(Cubic::new(100.0, 500.0).unwrap())
        };
        let joints = VsaJoints::new(vec![t], &[50.0, 50.0], &[0.1], &[1.0, 1.0]).unwrap();
        let mut ctrl = VsaCancellation::new(&model, &joints).unwrap();
        let theta = [th1, th2];
        let dtheta = [dth1, dth2];
        let s = AntagonisticState { q: &[q], theta: &theta, dq: &[dq], dtheta: &dtheta };
        check_vsa(&mut ctrl, &s, &[t1, t2]);
        check_vsa(&mut ctrl, &s, &[t1, t2]); // warm
    }

    #[test]
    fn vsa_panda_never_nan(
        q in proptest::collection::vec(value(), 7),
        phi in proptest::collection::vec(-0.3f64..0.3, 14),
        dq in proptest::collection::vec(value(), 7),
        dth in proptest::collection::vec(value(), 14),
        tau0 in proptest::collection::vec(value(), 14),
    ) {
        let model = samples::panda_arm().unwrap();
        let joints = VsaJoints::uniform(7, Cubic::new(300.0, 3e4).unwrap(), 0.2, 0.1, 0.5).unwrap();
        let mut ctrl = VsaCancellation::new(&model, &joints).unwrap();
        let th: Vec<f64> = (0..14).map(|k| q[k % 7] - phi[k]).collect();
        let s = AntagonisticState { q: &q, theta: &th, dq: &dq, dtheta: &dth };
        check_vsa(&mut ctrl, &s, &tau0);
    }

    #[test]
    fn constant_never_nan(
        three in any::<bool>(),
        q in value(), th in proptest::collection::vec(value(), 3),
        dq in value(), dth in proptest::collection::vec(value(), 3),
        tau0 in proptest::collection::vec(value(), 3),
        a in proptest::collection::vec(-2.0f64..2.0, 3),
    ) {
        let model = samples::single_link().unwrap();
        let m = if three { 3 } else { 2 };
        let d = ConstantAntagonisticDrives::new(
            m, &[100.0, 50.0, 80.0][..m], &[50.0; 3][..m], &[0.1], &[1.0; 3][..m],
        ).unwrap();
        let ctrl = if three {
            AntagonisticConstantCancellation::with_weights(&model, &d, &a)
        } else {
            AntagonisticConstantCancellation::new(&model, &d, &a[..2])
        };
        if let Ok(mut ctrl) = ctrl {
            assert!(finite(ctrl.shares()));
            let s = AntagonisticState { q: &[q], theta: &th[..m], dq: &[dq], dtheta: &dth[..m] };
            if let Ok(tau) = ctrl.compute(&s, &tau0[..m]) {
                assert!(finite(tau));
                assert!(finite(ctrl.gravity_torque()));
            }
        }
    }
}
