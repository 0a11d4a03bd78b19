//! Antagonistic devices in (p, s) coordinates (002_9580e003c46fd393.txt, "Actual Variable
//! Stiffness Joint Implementations"): derivatives against finite differences, closed forms,
//! parameter validation.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::CtrlError;
use flex_ctrl::variable_stiffness::devices::{
    AntagonisticDevice, DeviceEval, MiglioreQuadratic, PalliExponential, VsaCubicPolynomial,
    motor_torques, motors_from_ps, ps_from_motors,
};

fn close(a: f64, b: f64, rtol: f64, what: &str) {
    let scale = a.abs().max(b.abs()).max(1.0);
    assert!((a - b).abs() <= rtol * scale, "{what}: {a} vs {b}");
}

fn check_fd(d: &dyn AntagonisticDevice, delta: f64, s: f64) {
    let h = 1e-5;
    let e = d.eval_delta(delta, s).unwrap();
    let sp = d.eval_delta(delta, s + h).unwrap();
    let sm = d.eval_delta(delta, s - h).unwrap();
    let dp = d.eval_delta(delta + h, s).unwrap();
    let dm = d.eval_delta(delta - h, s).unwrap();
    let c = |p: f64, m: f64| (p - m) / (2.0 * h);
    let n = d.name();
    close(e.df, c(sp.f, sm.f), 1e-7, &format!("{n} f'"));
    close(e.ddf, c(sp.df, sm.df), 1e-7, &format!("{n} f''"));
    close(e.dddf, c(sp.ddf, sm.ddf), 1e-7, &format!("{n} f'''"));
    close(e.dg, c(dp.g, dm.g), 1e-7, &format!("{n} g'"));
    close(e.ddg, c(dp.dg, dm.dg), 1e-7, &format!("{n} g''"));
    close(e.dddg, c(dp.ddg, dm.ddg), 1e-7, &format!("{n} g'''"));
    close(e.dh_ddelta, c(dp.h, dm.h), 1e-7, &format!("{n} dh/ddelta"));
    close(e.dh_ds, c(sp.h, sm.h), 1e-7, &format!("{n} dh/ds"));
    // torque and stiffness: k = ∂(F(s) g(q − p))/∂q
    close(e.torque, e.f * e.g, 1e-15, &format!("{n} torque"));
    let q = 0.3;
    let p = q - delta;
    let tq = |q: f64| d.elastic_torque(q, p, s).unwrap();
    close(
        d.joint_stiffness(q, p, s).unwrap(),
        (tq(q + h) - tq(q - h)) / (2.0 * h),
        1e-7,
        &format!("{n} stiffness"),
    );
    // the q, p form agrees with the delta form
    let ep = d.eval(q, p, s).unwrap();
    close(
        ep.stiffness,
        e.stiffness,
        1e-12,
        &format!("{n} eval(q,p,s)"),
    );
}

/// k̇ and k̈ along a smooth motion (δ(t), s(t)) by finite differences in time.
fn check_rates(d: &dyn AntagonisticDevice) {
    let delta = |t: f64| 0.05 * (3.0 * t).sin();
    let ddelta = |t: f64| 0.15 * (3.0 * t).cos();
    let dddelta = |t: f64| -0.45 * (3.0 * t).sin();
    let s = |t: f64| 0.2 + 0.1 * (2.0 * t).cos();
    let ds = |t: f64| -0.2 * (2.0 * t).sin();
    let dds = |t: f64| -0.4 * (2.0 * t).cos();
    let at = |t: f64| -> DeviceEval { d.eval_delta(delta(t), s(t)).unwrap() };
    let h = 1e-5;
    for t in [0.1, 0.7, 1.9] {
        let e = at(t);
        let k = |t: f64| at(t).stiffness;
        let tau = |t: f64| at(t).torque;
        close(
            e.torque_rate(ddelta(t), ds(t)),
            (tau(t + h) - tau(t - h)) / (2.0 * h),
            1e-7,
            "torque rate",
        );
        close(
            e.stiffness_rate(ddelta(t), ds(t)),
            (k(t + h) - k(t - h)) / (2.0 * h),
            1e-7,
            "stiffness rate",
        );
        let kd = |t: f64| at(t).stiffness_rate(ddelta(t), ds(t));
        close(
            e.stiffness_acceleration(ddelta(t), ds(t), dddelta(t), dds(t)),
            (kd(t + h) - kd(t - h)) / (2.0 * h),
            1e-6,
            "stiffness acceleration",
        );
    }
}

#[test]
fn palli_exponential() {
    let d = PalliExponential::default();
    assert_eq!(d.params(), (2.0, 1.0, 5.0, 1.0));
    for (delta, s) in [(0.0, 0.0), (0.1, 0.3), (-0.2, -0.5), (0.05, 1.0)] {
        check_fd(&d, delta, s);
        let (a, b, c, dd) = d.params();
        let e = d.eval_delta(delta, s).unwrap();
        close(e.f, (a * s).exp(), 1e-14, "f");
        close(e.g, b * (c * delta).sinh(), 1e-14, "g");
        close(
            e.h,
            dd * ((c * delta).cosh() * (a * s).exp() - 1.0),
            1e-14,
            "h",
        );
        close(
            e.stiffness,
            b * c * (a * s).exp() * (c * delta).cosh(),
            1e-14,
            "k",
        );
        close(
            e.dh_ds,
            dd * a * (c * delta).cosh() * (a * s).exp(),
            1e-14,
            "dh/ds",
        );
        close(
            e.dh_ddelta,
            dd * c * (c * delta).sinh() * (a * s).exp(),
            1e-14,
            "dh/dd",
        );
    }
    assert_eq!(d.eval_delta(0.0, 0.0).unwrap().h, 0.0);
    check_rates(&d);
    // overflow → error, not inf
    assert!(matches!(
        d.eval_delta(0.0, 1e3),
        Err(CtrlError::NonFinite { .. })
    ));
}

#[test]
fn migliore_quadratic() {
    let d = MiglioreQuadratic::default();
    let (a1, a2, b1, b2) = d.params();
    for (delta, s) in [(0.0, 0.0), (0.1, 0.3), (-0.2, -0.1)] {
        check_fd(&d, delta, s);
        let e = d.eval_delta(delta, s).unwrap();
        close(e.stiffness, a1 * s + a2, 1e-14, "k");
        close(e.h, b1 * s * s + b2 * delta * delta, 1e-14, "h");
        close(e.torque, (a1 * s + a2) * delta, 1e-14, "torque");
    }
    assert_eq!(d.eval_delta(0.0, 0.0).unwrap().h, 0.0);
    check_rates(&d);
}

#[test]
fn vsa_cubic_polynomial() {
    let d = VsaCubicPolynomial::default();
    let ([a1, a2, a3], [b1, b2, b3]) = d.params();
    for (delta, s) in [(0.0, 0.0), (0.1, 0.3), (-0.2, -0.1), (0.3, 0.8)] {
        check_fd(&d, delta, s);
        let e = d.eval_delta(delta, s).unwrap();
        close(e.stiffness, a1 * s * s + a2 * s + a3, 1e-14, "k");
        close(
            e.h,
            b1 * s.powi(3) + b2 * delta * delta * s + b3 * s,
            1e-14,
            "h",
        );
        close(
            e.dh_ds,
            3.0 * b1 * s * s + b2 * delta * delta + b3,
            1e-14,
            "dh/ds",
        );
        close(e.dh_ddelta, 2.0 * b2 * delta * s, 1e-14, "dh/ddelta");
    }
    assert_eq!(d.eval_delta(0.0, 0.0).unwrap().h, 0.0);
    check_rates(&d);
}

#[test]
fn parameters_are_validated() {
    let bad = |r: Result<(), CtrlError>| matches!(r, Err(CtrlError::InvalidParameter { .. }));
    assert!(bad(PalliExponential::new(0.0, 1.0, 1.0, 1.0).map(|_| ())));
    assert!(bad(PalliExponential::new(1.0, 0.0, 1.0, 1.0).map(|_| ())));
    assert!(bad(PalliExponential::new(1.0, 1.0, -1.0, 1.0).map(|_| ())));
    assert!(bad(
        PalliExponential::new(1.0, 1.0, 1.0, f64::NAN).map(|_| ())
    ));
    assert!(PalliExponential::new(-1.0, 1.0, 1.0, 1.0).is_ok());
    assert!(bad(MiglioreQuadratic::new(0.0, 1.0, 1.0, 1.0).map(|_| ())));
    assert!(bad(MiglioreQuadratic::new(1.0, 0.0, 1.0, 1.0).map(|_| ())));
    assert!(bad(
        MiglioreQuadratic::new(1.0, 1.0, f64::INFINITY, 1.0).map(|_| ())
    ));
    assert!(MiglioreQuadratic::new(2.0, 1.0, 0.0, 0.0).is_ok());
    assert!(bad(
        VsaCubicPolynomial::new([0.0, 0.0, 1.0], [1.0; 3]).map(|_| ())
    ));
    assert!(bad(
        VsaCubicPolynomial::new([1.0, 0.0, 0.0], [1.0; 3]).map(|_| ())
    ));
    assert!(bad(VsaCubicPolynomial::new(
        [1.0, 0.0, 1.0],
        [1.0, f64::NAN, 1.0]
    )
    .map(|_| ())));
    assert!(VsaCubicPolynomial::new([0.0, 1.0, 1.0], [0.0; 3]).is_ok());
}

#[test]
fn non_finite_inputs() {
    let d = VsaCubicPolynomial::default();
    assert!(matches!(
        d.eval(f64::NAN, 0.0, 0.0),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        d.eval(0.0, f64::INFINITY, 0.0),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        d.eval(0.0, 0.0, f64::NAN),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        d.elastic_torque(0.0, 0.0, f64::NAN),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        d.joint_stiffness(f64::NAN, 0.0, 0.0),
        Err(CtrlError::NonFinite { .. })
    ));
}

#[test]
fn ps_coordinates_round_trip() {
    let (ta, tb) = (0.7, -0.2);
    let (p, s) = ps_from_motors(ta, tb);
    assert!((p - 0.45).abs() < 1e-15 && (s - 0.5).abs() < 1e-15);
    let (a, b) = motors_from_ps(p, s);
    assert!((a - ta).abs() < 1e-15 && (b - tb).abs() < 1e-15);
    let (tau_a, tau_b) = motor_torques(3.0, 5.0);
    assert_eq!((tau_a - tau_b, tau_a + tau_b), (3.0, 5.0));
}
