//! Property tests: solving system (40) of 000_daacad520e10b47d.txt never yields NaN — the
//! result is a finite solution with a small residual, or an error.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::antagonistic::{
    AntagonisticNewton, antagonistic_matrix, antagonistic_rates, antagonistic_residual,
    solve_antagonistic,
};
use flex_ctrl::transmission::{Cubic, Transmission, VsaII, solve_deformation};
use proptest::prelude::*;

fn check(t: &dyn Transmission, a1: f64, sigma_t: f64, guess: (f64, f64)) {
    match solve_antagonistic(t, a1, sigma_t, guess) {
        Ok(s) => {
            assert!(s.phi10.is_finite() && s.phi20.is_finite());
            assert!(s.residual.is_finite());
            let r = antagonistic_residual(t, s.phi10, s.phi20, a1, sigma_t).unwrap();
            let scale = a1.abs().max(sigma_t.abs()).max(1.0);
            assert!(r.0.hypot(r.1) <= 1e-9 * scale, "residual {r:?}");
            assert!(s.iterations <= 50);
            // the rates are finite or an error
            let a = antagonistic_matrix(t, s.phi10, s.phi20).unwrap();
            if let Ok((d1, d2)) = antagonistic_rates(&a, 1.0, -2.0) {
                assert!(d1.is_finite() && d2.is_finite());
            }
        }
        Err(e) => {
            // errors carry finite diagnostics
            if let flex_ctrl::CtrlError::NoConvergence { residual, .. } = e {
                assert!(!residual.is_nan());
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn cubic_never_nan(
        a1 in -40.0f64..40.0,
        sigma_t in 100.0f64..500.0,
        g1 in -0.6f64..0.6,
        g2 in -0.6f64..0.6,
    ) {
        let t = Cubic::new(100.0, 500.0).unwrap();
        check(&t, a1, sigma_t, (g1, g2));
    }

    #[test]
    fn cubic_symmetric_guess_never_nan(a1 in -40.0f64..40.0, sigma_t in 100.0f64..500.0, g in -0.6f64..0.6) {
        let t = Cubic::new(100.0, 500.0).unwrap();
        prop_assert!(solve_antagonistic(&t, a1, sigma_t, (g, g)).is_err());
    }

    #[test]
    fn vsa2_never_nan(
        a1 in -80.0f64..80.0,
        sigma_t in 150.0f64..600.0,
        g1 in -1.6f64..1.6,
        g2 in -1.6f64..1.6,
    ) {
        let t = VsaII::new(800.0, 1.5).unwrap();
        check(&t, a1, sigma_t, (g1, g2));
    }

    #[test]
    fn warm_solver_never_nan(
        a1 in -40.0f64..40.0,
        sigma_t in 150.0f64..450.0,
        da in -2.0f64..2.0,
        ds in -5.0f64..5.0,
    ) {
        let t = Cubic::new(100.0, 500.0).unwrap();
        let mut w = AntagonisticNewton::default();
        for k in 0..5 {
            let kf = f64::from(k);
            if let Ok(s) = w.solve(&t, a1 + kf * da, sigma_t + kf * ds, (0.1, -0.1)) {
                prop_assert!(s.phi10.is_finite() && s.phi20.is_finite() && s.residual.is_finite());
            }
            prop_assert!(w.last_residual().is_finite());
        }
    }

    #[test]
    fn deformation_never_nan(a in -1e4f64..1e4, guess in -2.0f64..2.0) {
        let t = VsaII::new(800.0, 1.5).unwrap();
        if let Ok((phi, _)) = solve_deformation(&t, a, guess) {
            prop_assert!(phi.is_finite() && phi.abs() < t.phi_max());
            let r = (t.torque(phi).unwrap() - a).abs();
            prop_assert!(r <= 1e-12 * a.abs().max(1.0));
        }
        let c = Cubic::new(100.0, 500.0).unwrap();
        let (phi, _) = solve_deformation(&c, a, guess).unwrap();
        prop_assert!((c.torque(phi).unwrap() - a).abs() <= 1e-12 * a.abs().max(1e-300));
    }
}
