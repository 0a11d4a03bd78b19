//! The spring damping D of the 001 slides in `ElasticDrives` (builder, TOML, checks) and in
//! the laws that are derived for D = 0 (clear errors instead of silently wrong torques).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::{
    CtrlError, ElasticDrives, ElasticState, FeedbackLinearization, Feedforward, FlGains,
    GravityCancellation,
};
use flex_dyn::{Data, gravity_derivatives, samples};

#[test]
fn spring_damping_defaults_to_zero_and_is_set_everywhere() {
    let d = ElasticDrives::uniform(3, 0.5, 100.0, 0.1, 0.2).unwrap();
    assert_eq!(d.spring_damping().as_slice(), &[0.0; 3]);
    assert!(!d.has_spring_damping());
    let d = d.with_spring_damping(&[0.0, 2.0, 0.0]).unwrap();
    assert_eq!(d.spring_damping().as_slice(), &[0.0, 2.0, 0.0]);
    assert!(d.has_spring_damping());
    let b = ElasticDrives::builder(2)
        .motor_inertia(1.0)
        .stiffness(10.0)
        .spring_damping(0.3)
        .build()
        .unwrap();
    assert_eq!(b.spring_damping().as_slice(), &[0.3, 0.3]);
    let b = ElasticDrives::builder(2)
        .motor_inertia(1.0)
        .stiffness(10.0)
        .spring_damping_per_joint(&[0.1, 0.4])
        .build()
        .unwrap();
    assert_eq!(b.spring_damping().as_slice(), &[0.1, 0.4]);
    // Out of range or mis-sized: errors naming D.
    for bad in [&[-1.0, 0.0][..], &[f64::NAN, 0.0][..]] {
        let e = ElasticDrives::uniform(2, 1.0, 1.0, 0.0, 0.0)
            .unwrap()
            .with_spring_damping(bad)
            .unwrap_err();
        assert!(matches!(e, CtrlError::InvalidParameter { .. }), "{e}");
        assert!(e.to_string().contains("spring damping"), "{e}");
    }
    let e = ElasticDrives::uniform(2, 1.0, 1.0, 0.0, 0.0)
        .unwrap()
        .with_spring_damping(&[1.0])
        .unwrap_err();
    assert!(matches!(e, CtrlError::DimensionMismatch { .. }), "{e}");
    let e = ElasticDrives::builder(2)
        .motor_inertia(1.0)
        .stiffness(10.0)
        .spring_damping(-0.1)
        .build()
        .unwrap_err();
    assert!(matches!(e, CtrlError::InvalidParameter { .. }), "{e}");
}

#[test]
fn spring_damping_from_toml() {
    let model = samples::panda_arm().unwrap();
    let text = "[default]\nmotor_inertia = 0.5\nstiffness = 5000.0\nspring_damping = 5.0\n\
                [joints.panda_joint7]\nspring_damping = 1.0\n";
    let d = ElasticDrives::from_toml_str(text, &model).unwrap();
    assert_eq!(d.spring_damping()[0], 5.0);
    assert_eq!(d.spring_damping()[6], 1.0);
    let d =
        ElasticDrives::from_toml_str("[default]\nmotor_inertia = 0.5\nstiffness = 5000.0", &model)
            .unwrap();
    assert!(!d.has_spring_damping());
    let e = ElasticDrives::from_toml_str(
        "[default]\nmotor_inertia = 0.5\nstiffness = 5000.0\nspring_damping = -2.0",
        &model,
    )
    .unwrap_err();
    assert!(matches!(e, CtrlError::InvalidParameter { .. }), "{e}");
}

#[test]
fn laws_derived_for_zero_spring_damping_reject_it() {
    let model = samples::planar_two_link();
    let d = ElasticDrives::uniform(2, 0.5, 1000.0, 0.0, 0.0)
        .unwrap()
        .with_spring_damping(&[0.0, 3.0])
        .unwrap();
    let e =
        FeedbackLinearization::new(&model, &d, &FlGains::from_pole(2, 10.0).unwrap()).unwrap_err();
    assert!(
        matches!(&e, CtrlError::InvalidParameter { what, .. } if what.contains("joint 1")),
        "{e}"
    );
    assert!(e.to_string().contains("some joints only"), "{e}");
    // D on every joint: relative degree 3, third-order gains required (and only then).
    let all = d.clone().with_spring_damping(&[2.0, 3.0]).unwrap();
    let e = FeedbackLinearization::new(&model, &all, &FlGains::from_pole(2, 10.0).unwrap())
        .unwrap_err();
    assert!(e.to_string().contains("relative degree is 3"), "{e}");
    let third = FlGains::third_order_from_pole(2, 10.0).unwrap();
    assert_eq!(third.order(), 3);
    FeedbackLinearization::new(&model, &all, &third).unwrap();
    let none = ElasticDrives::uniform(2, 0.5, 1000.0, 0.0, 0.0).unwrap();
    let e = FeedbackLinearization::new(&model, &none, &third).unwrap_err();
    assert!(e.to_string().contains("third-order gains"), "{e}");
    assert!(
        FlGains::third_order(&[10.0], &[1.0], &[1.0]).is_err(),
        "K2 K1 > K0 required"
    );
    let e = Feedforward::new(&model, &d).unwrap_err();
    assert!(e.to_string().contains("DampedFeedforward"), "{e}");
}

/// With D the cancellation (13) uses q̈ of the damped link equation and (D_θ + D)K⁻¹ġ.
#[test]
fn gravity_cancellation_with_spring_damping_uses_the_damped_link_equation() {
    let model = samples::planar_two_link();
    let (b, k, dth, ds) = ([0.5, 0.3], [800.0, 600.0], [0.2, 0.1], [4.0, 2.5]);
    let drives = ElasticDrives::new(&b, &k, &[0.05, 0.02], &dth)
        .unwrap()
        .with_spring_damping(&ds)
        .unwrap();
    let (q, th, dq, dthv) = ([0.3, -0.4], [0.31, -0.38], [0.5, -0.2], [0.7, 0.1]);
    let s = ElasticState {
        q: &q,
        theta: &th,
        dq: &dq,
        dtheta: &dthv,
    };
    let mut law = GravityCancellation::new(&model, &drives).unwrap();
    let tau_g = law.gravity_torque(&s).unwrap().clone();
    // q̈ by hand: M q̈ = K(θ − q) + D(θ̇ − q̇) − D_q q̇ − c − g.
    let mut data = Data::new(&model);
    let tau_link: Vec<f64> = (0..2)
        .map(|j| k[j] * (th[j] - q[j]) + ds[j] * (dthv[j] - dq[j]) - [0.05, 0.02][j] * dq[j])
        .collect();
    let qdd = flex_dyn::forward_dynamics(&model, &mut data, &q, &dq, &tau_link)
        .unwrap()
        .clone();
    assert!((law.link_acceleration() - &qdd).amax() < 1e-10);
    let (g, dg, ddg) = gravity_derivatives(&model, &mut data, &q, &dq, qdd.as_slice()).unwrap();
    for j in 0..2 {
        let want = g[j] + (dth[j] + ds[j]) / k[j] * dg[j] + b[j] / k[j] * ddg[j];
        assert!(
            (tau_g[j] - want).abs() < 1e-9,
            "joint {j}: {} vs {want}",
            tau_g[j]
        );
    }
}
