//! Characteristics τ_e(φ) of eqs. (29) and Sect. 5.2 of 000_daacad520e10b47d.txt: values,
//! σ, σ′, σ″ against closed forms and central finite differences, domains, parameters.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::CtrlError;
use flex_ctrl::jet::Real;
use flex_ctrl::transmission::{Characteristic, Cubic, Linear, Transmission, VsaII};

/// Checks σ, σ′, σ″ at `phi` against central differences of τ_e, σ, σ′ (step `h`).
fn check_fd(t: &dyn Transmission, phi: f64, h: f64, rtol: f64) {
    let e = t.eval(phi).unwrap();
    let p = t.eval(phi + h).unwrap();
    let m = t.eval(phi - h).unwrap();
    let fd = [
        (p.tau - m.tau) / (2.0 * h),
        (p.sigma - m.sigma) / (2.0 * h),
        (p.dsigma - m.dsigma) / (2.0 * h),
    ];
    for (name, got, want) in [
        ("sigma", e.sigma, fd[0]),
        ("dsigma", e.dsigma, fd[1]),
        ("ddsigma", e.ddsigma, fd[2]),
    ] {
        let scale = got.abs().max(want.abs()).max(1.0);
        assert!(
            (got - want).abs() <= rtol * scale,
            "{} {name} at phi={phi}: {got} vs fd {want}",
            t.name()
        );
    }
    assert_eq!(t.torque(phi).unwrap(), e.tau);
    assert_eq!(t.stiffness(phi).unwrap(), e.sigma);
}

#[test]
fn linear_closed_form_and_fd() {
    let t = Linear::new(100.0).unwrap();
    let e = t.eval(0.3).unwrap();
    assert_eq!(
        (e.tau, e.sigma, e.dsigma, e.ddsigma),
        (30.0, 100.0, 0.0, 0.0)
    );
    for phi in [-1.0, 0.0, 0.2] {
        check_fd(&t, phi, 1e-5, 1e-7);
    }
}

#[test]
fn cubic_closed_form_and_fd() {
    let (k, kc) = (100.0, 500.0);
    let t = Cubic::new(k, kc).unwrap();
    for phi in [-0.5, -0.18, 0.0, 0.1136, 0.3] {
        let e = t.eval(phi).unwrap();
        let rel = |a: f64, b: f64| (a - b).abs() <= 1e-13 * b.abs().max(1.0);
        assert!(rel(e.tau, k * phi + kc * phi.powi(3)));
        assert!(rel(e.sigma, k + 3.0 * kc * phi * phi));
        assert!(rel(e.dsigma, 6.0 * kc * phi));
        assert!(rel(e.ddsigma, 6.0 * kc));
        check_fd(&t, phi, 1e-5, 1e-7);
    }
    // Sect. 4.1: sigma increases by about 45% at |phi| = 0.18.
    let ratio = t.stiffness(0.18).unwrap() / t.stiffness(0.0).unwrap();
    assert!((ratio - 1.486).abs() < 1e-3, "{ratio}");
}

#[test]
fn vsa2_closed_form_and_fd() {
    let (k, c) = (800.0, 1.5);
    let t = VsaII::new(k, c).unwrap();
    // closed forms of beta, beta', tau_e = 2 K beta beta'
    for phi in [-1.2, -0.3, 0.0, 0.3, 0.9] {
        let h = 0.5 * phi;
        let beta = (c * h.sin()).asin() - h;
        let dbeta = 0.5 * c * h.cos() / (1.0 - (c * h.sin()).powi(2)).sqrt() - 0.5;
        let e = t.eval(phi).unwrap();
        assert!((e.tau - 2.0 * k * beta * dbeta).abs() < 1e-12 * e.tau.abs().max(1.0));
        check_fd(&t, phi, 1e-5, 1e-6);
    }
    // sigma(0) = K (C − 1)² / 2 = 100 for the data of Sect. 5.2 (note: equal to the K of 4.1)
    let s0 = t.stiffness(0.0).unwrap();
    assert!((s0 - 100.0).abs() < 1e-12, "{s0}");
    // odd torque, even stiffness
    let (a, b) = (t.eval(0.4).unwrap(), t.eval(-0.4).unwrap());
    assert!((a.tau + b.tau).abs() < 1e-12 && (a.sigma - b.sigma).abs() < 1e-12);
}

#[test]
fn vsa2_near_domain_edge() {
    let t = VsaII::new(800.0, 1.5).unwrap();
    let pm = t.phi_max();
    assert!((pm - 2.0 * (1.0_f64 / 1.5).asin()).abs() < 1e-15);
    for frac in [0.9, 0.99, 0.999] {
        let phi = frac * pm;
        // step small compared with the distance to the edge
        let h = (pm - phi) * 1e-3;
        check_fd(&t, phi, h, 1e-5);
        check_fd(&t, -phi, h, 1e-5);
    }
    // stiffness grows without bound toward the edge
    assert!(t.stiffness(0.999 * pm).unwrap() > 10.0 * t.stiffness(0.9 * pm).unwrap());
    // just inside: finite; at and beyond the edge: OutOfDomain
    let inside = pm * (1.0 - 1e-12);
    let e = t.eval(inside).unwrap();
    assert!(e.is_finite());
    for phi in [
        pm,
        -pm,
        pm * (1.0 + 1e-12),
        2.0,
        -3.0,
        6.0,
        2.0 * std::f64::consts::PI,
    ] {
        match t.eval(phi) {
            Err(CtrlError::OutOfDomain { characteristic, .. }) => {
                assert_eq!(characteristic, "VSA-II");
            }
            other => panic!("phi = {phi}: expected OutOfDomain, got {other:?}"),
        }
        assert!(matches!(t.torque(phi), Err(CtrlError::OutOfDomain { .. })));
        assert!(matches!(
            t.stiffness(phi),
            Err(CtrlError::OutOfDomain { .. })
        ));
    }
}

#[test]
fn non_finite_phi_is_rejected() {
    let ts: [&dyn Transmission; 3] = [
        &Linear::new(1.0).unwrap(),
        &Cubic::new(1.0, 1.0).unwrap(),
        &VsaII::new(1.0, 2.0).unwrap(),
    ];
    for t in ts {
        for phi in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert!(matches!(t.eval(phi), Err(CtrlError::NonFinite { .. })));
            assert!(matches!(t.torque(phi), Err(CtrlError::NonFinite { .. })));
            assert!(matches!(
                t.check_domain(phi),
                Err(CtrlError::NonFinite { .. })
            ));
        }
    }
}

#[test]
fn overflow_is_an_error_not_inf() {
    let t = Cubic::new(100.0, 500.0).unwrap();
    assert!(matches!(t.eval(1e120), Err(CtrlError::NonFinite { .. })));
    assert!(matches!(t.torque(1e120), Err(CtrlError::NonFinite { .. })));
}

#[test]
fn parameters_are_validated() {
    let bad = |r: Result<(), CtrlError>| matches!(r, Err(CtrlError::InvalidParameter { .. }));
    assert!(bad(Linear::new(0.0).map(|_| ())));
    assert!(bad(Linear::new(-1.0).map(|_| ())));
    assert!(bad(Linear::new(f64::NAN).map(|_| ())));
    assert!(bad(Linear::new(f64::INFINITY).map(|_| ())));
    assert!(bad(Cubic::new(0.0, 1.0).map(|_| ())));
    assert!(bad(Cubic::new(1.0, 0.0).map(|_| ())));
    assert!(bad(Cubic::new(1.0, -2.0).map(|_| ())));
    assert!(bad(Cubic::new(1.0, f64::NAN).map(|_| ())));
    assert!(bad(VsaII::new(1.0, 1.0).map(|_| ())));
    assert!(bad(VsaII::new(1.0, 0.5).map(|_| ())));
    assert!(bad(VsaII::new(-1.0, 1.5).map(|_| ())));
    assert!(bad(VsaII::new(1.0, f64::INFINITY).map(|_| ())));
    let t = VsaII::new(800.0, 1.5).unwrap();
    assert_eq!((t.k(), t.c()), (800.0, 1.5));
    let t = Cubic::new(100.0, 500.0).unwrap();
    assert_eq!((t.k(), t.kc()), (100.0, 500.0));
    assert_eq!(Linear::new(3.0).unwrap().k(), 3.0);
}

/// A user-defined characteristic written once over `Real` gets σ, σ′, σ″ automatically.
#[test]
fn user_defined_characteristic() {
    struct Tanh {
        tau_max: f64,
        k: f64,
    }
    impl Characteristic for Tanh {
        const NAME: &'static str = "tanh";
        fn tau_e<T: Real>(&self, phi: T) -> T {
            (phi * (self.k / self.tau_max)).tanh() * self.tau_max
        }
    }
    let t = Tanh {
        tau_max: 20.0,
        k: 100.0,
    };
    assert!((t.stiffness(0.0).unwrap() - 100.0).abs() < 1e-12);
    assert_eq!(t.name(), "tanh");
    for phi in [-0.3, 0.0, 0.05, 0.2] {
        check_fd(&t, phi, 1e-5, 1e-6);
    }
}
