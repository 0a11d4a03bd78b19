//! Inverse characteristic τ_e(φ₀) = a (eq. (28) of 000_daacad520e10b47d.txt): closed forms
//! (Linear; Cubic, the real root after eq. (29)) and the safeguarded Newton iteration.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::CtrlError;
use flex_ctrl::jet::Real;
use flex_ctrl::transmission::{
    Characteristic, Cubic, Linear, Transmission, VsaII, newton_deformation, solve_deformation,
};

fn rel_residual(t: &dyn Transmission, phi: f64, a: f64) -> f64 {
    let r = (t.torque(phi).unwrap() - a).abs();
    if a == 0.0 { r } else { r / a.abs() }
}

const TARGETS: [f64; 16] = [
    0.0, 1e-300, -1e-300, 1e-12, -3e-9, 0.5, -0.5, 10.0, 10.5, -42.0, 245.25, 1e3, -1e5, 1e12,
    -1e30, 1e150,
];

#[test]
fn linear_is_exact() {
    let t = Linear::new(100.0).unwrap();
    for a in TARGETS {
        let (phi, it) = solve_deformation(&t, a, 0.0).unwrap();
        assert_eq!(it, 0);
        assert_eq!(phi, a / 100.0);
    }
}

#[test]
fn cubic_closed_form_residual() {
    for (k, kc) in [(100.0, 500.0), (1.0, 1e-6), (1e-3, 1e6), (5000.0, 2.0)] {
        let t = Cubic::new(k, kc).unwrap();
        for a in TARGETS {
            let (phi, it) = solve_deformation(&t, a, 0.0).unwrap();
            assert_eq!(it, 0);
            assert!(phi.is_finite());
            let r = rel_residual(&t, phi, a);
            assert!(
                r < 1e-12,
                "K={k} Kc={kc} a={a}: phi={phi}, rel residual {r:e}"
            );
            if a == 0.0 {
                assert_eq!(phi, 0.0);
            }
            // oddness
            let (m, _) = solve_deformation(&t, -a, 0.0).unwrap();
            assert_eq!(m, -phi);
        }
    }
}

#[test]
fn cubic_closed_form_matches_newton_and_text_formula() {
    let t = Cubic::new(100.0, 500.0).unwrap();
    for a in [-200.0, -10.0, -0.1, 1e-6, 0.3, 10.0, 10.5, 245.25, 1e4] {
        let (closed, _) = solve_deformation(&t, a, 0.0).unwrap();
        let (newton, it) = newton_deformation(&t, a, 0.0).unwrap();
        assert!(it > 0 && it < 60, "iterations {it}");
        assert!(
            (closed - newton).abs() <= 1e-12 * closed.abs(),
            "a={a}: closed {closed} vs newton {newton}"
        );
        assert!(rel_residual(&t, newton, a) < 1e-12);
        // The formula as printed after eq. (29), for moderate a.
        let (k, kc) = (100.0_f64, 500.0_f64);
        let b = ((k / kc).powi(3) / 27.0 + 0.25 * (a / kc).powi(2)).sqrt();
        let text = (0.5 * a / kc + b).cbrt() + (0.5 * a / kc - b).cbrt();
        assert!(
            (text - closed).abs() < 1e-10,
            "a={a}: text {text} vs {closed}"
        );
    }
    // φ₀ = 0.1 ⇔ a = τ_e(0.1) = 10.5
    let (phi, _) = solve_deformation(&t, 10.5, 0.0).unwrap();
    assert!((phi - 0.1).abs() < 1e-15);
}

#[test]
fn vsa2_newton_residual() {
    let t = VsaII::new(800.0, 1.5).unwrap();
    let pm = t.phi_max();
    for a in [0.0, 1e-9, -0.5, 3.0, -30.0, 100.0, 1e3, -1e4] {
        for guess in [0.0, 0.3, -0.3, 0.99 * pm, -1.4, 5.0] {
            let (phi, it) = solve_deformation(&t, a, guess).unwrap();
            assert!(phi.abs() < pm);
            assert!(it <= 100);
            let r = rel_residual(&t, phi, a);
            assert!(
                r < 1e-12,
                "a={a} guess={guess}: phi={phi} it={it} rel res {r:e}"
            );
        }
    }
}

#[test]
fn newton_on_user_characteristic_unbounded_domain() {
    /// τ_e = K φ_s sinh(φ/φ_s): steep, from a far guess
    struct Sinh;
    impl Characteristic for Sinh {
        const NAME: &'static str = "sinh";
        fn tau_e<T: Real>(&self, phi: T) -> T {
            (phi / 0.1).sinh() * 10.0
        }
    }
    for a in [-1e6, -3.0, 0.0, 0.7, 50.0, 1e8] {
        for guess in [-5.0, -0.5, 0.0, 0.5, 2.0] {
            let (phi, it) = solve_deformation(&Sinh, a, guess).unwrap();
            assert!(it <= 100);
            assert!(rel_residual(&Sinh, phi, a) < 1e-12, "a={a} guess={guess}");
        }
    }
}

#[test]
fn errors_instead_of_nan() {
    let t = VsaII::new(800.0, 1.5).unwrap();
    assert!(matches!(
        solve_deformation(&t, f64::NAN, 0.0),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        solve_deformation(&t, 1.0, f64::INFINITY),
        Err(CtrlError::NonFinite { .. })
    ));
    let c = Cubic::new(100.0, 500.0).unwrap();
    assert!(matches!(
        solve_deformation(&c, f64::INFINITY, 0.0),
        Err(CtrlError::NonFinite { .. })
    ));
    // A non-monotone characteristic whose range does not contain a: NoConvergence.
    struct Sin;
    impl Characteristic for Sin {
        const NAME: &'static str = "sin";
        fn tau_e<T: Real>(&self, phi: T) -> T {
            phi.sin()
        }
    }
    match solve_deformation(&Sin, 2.0, 0.0) {
        Err(CtrlError::NoConvergence {
            iterations,
            residual,
        }) => {
            assert!(iterations > 0 && residual.is_finite());
        }
        other => panic!("expected an error, got {other:?}"),
    }
}
