//! Composite control of the 001 slides ("Singular perturbation model"): the torque against a
//! hand computation from flex-dyn's RNEA and CRBA, the fast gain's formula, bad inputs.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{
    Command, CompositeControl, CtrlError, ElasticDrives, ElasticLaw, ElasticState, PdGains,
    Reference,
};
use flex_dyn::{Data, crba, rnea, samples};

#[test]
fn torque_is_rigid_computed_torque_plus_fast_torque_damping() {
    let model = samples::planar_two_link();
    let (b, k, dq_, dth_) = ([0.05, 0.04], [2000.0, 1500.0], [0.1, 0.05], [0.2, 0.3]);
    let drives = ElasticDrives::new(&b, &k, &dq_, &dth_)
        .unwrap()
        .with_spring_damping(&[1.0, 2.0])
        .unwrap();
    let (kp, kd, zeta) = ([100.0, 80.0], [20.0, 18.0], 0.6);
    let mut law =
        CompositeControl::new(&model, &drives, &PdGains::new(&kp, &kd).unwrap(), zeta).unwrap();
    let (q, th, v, w) = ([0.3, -0.5], [0.32, -0.49], [0.4, -0.1], [0.2, 0.3]);
    let (qd, dqd, ddqd, z) = ([0.1, -0.4], [0.5, 0.2], [-1.0, 2.0], [7.0, -3.0]);
    let s = ElasticState {
        q: &q,
        theta: &th,
        dq: &v,
        dtheta: &w,
    };
    let r = Reference {
        q: &qd,
        dq: &dqd,
        ddq: &ddqd,
        d3q: &z,
        d4q: &z,
    };
    let tau = law.compute(&s, &r).unwrap().clone();
    let a: Vec<f64> = (0..2)
        .map(|i| ddqd[i] + kd[i] * (dqd[i] - v[i]) + kp[i] * (qd[i] - q[i]))
        .collect();
    let mut data = Data::new(&model);
    let t_rnea = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
    let m = crba(&model, &mut data, &q).unwrap().clone();
    for i in 0..2 {
        let ts = t_rnea[i] + b[i] * a[i] + (dq_[i] + dth_[i]) * v[i];
        let kv = 2.0 * zeta * (b[i] * b[i] * (1.0 / b[i] + 1.0 / m[(i, i)]) / k[i]).sqrt();
        let tf = -kv * k[i] * (w[i] - v[i]);
        assert!((law.slow_torque()[i] - ts).abs() < 1e-12, "slow {i}");
        assert!((law.fast_gain()[i] - kv).abs() < 1e-15, "K_v {i}");
        assert!((law.fast_torque()[i] - tf).abs() < 1e-12, "fast {i}");
        assert!((tau[i] - ts - tf).abs() < 1e-12, "total {i}");
    }
    // Through the common law trait: the same torque; without a reference, an error.
    let mut out = [0.0; 2];
    law.compute_into(&s, &Command::at(0.0).with_reference(r), &mut out)
        .unwrap();
    assert_eq!(out.as_slice(), tau.as_slice());
    assert_eq!(law.kind(), "composite_control");
    let e = law
        .compute_into(&s, &Command::at(0.0), &mut out)
        .unwrap_err();
    assert!(matches!(e, CtrlError::MissingCommand { .. }), "{e}");
}

#[test]
fn bad_inputs_are_errors() {
    let model = samples::planar_two_link();
    let drives = ElasticDrives::uniform(2, 0.05, 1000.0, 0.0, 0.0).unwrap();
    let gains = PdGains::uniform(2, 100.0, 20.0).unwrap();
    for zeta in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(CompositeControl::new(&model, &drives, &gains, zeta).is_err());
    }
    assert!(
        CompositeControl::new(
            &model,
            &drives,
            &PdGains::uniform(3, 1.0, 1.0).unwrap(),
            0.7
        )
        .is_err()
    );
    let mut law = CompositeControl::new(&model, &drives, &gains, 0.7).unwrap();
    let (ok, nan) = ([0.1, 0.2], [0.1, f64::NAN]);
    let r = Reference {
        q: &ok,
        dq: &ok,
        ddq: &ok,
        d3q: &ok,
        d4q: &ok,
    };
    let s = ElasticState {
        q: &nan,
        theta: &ok,
        dq: &ok,
        dtheta: &ok,
    };
    assert!(matches!(
        law.compute(&s, &r).unwrap_err(),
        CtrlError::NonFinite { .. }
    ));
    let short = [0.1];
    let s = ElasticState {
        q: &short,
        theta: &ok,
        dq: &ok,
        dtheta: &ok,
    };
    assert!(matches!(
        law.compute(&s, &r).unwrap_err(),
        CtrlError::DimensionMismatch { .. }
    ));
}
