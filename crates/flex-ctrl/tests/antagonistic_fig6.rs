//! System (40) of 000_daacad520e10b47d.txt: Fig. 6 check, singular cases, rates after (43).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use flex_ctrl::CtrlError;
use flex_ctrl::antagonistic::{
    AntagonisticNewton, antagonistic_matrix, antagonistic_rates, antagonistic_rates_at,
    antagonistic_residual, solve_antagonistic,
};
use flex_ctrl::transmission::{Cubic, Linear, Transmission, VsaII};

fn fig6() -> Cubic {
    Cubic::new(100.0, 500.0).unwrap()
}

fn round4(x: f64) -> f64 {
    (x * 1e4).round() / 1e4
}

fn check_fig6_solution(phi10: f64, phi20: f64) {
    let pair = (round4(phi10), round4(phi20));
    assert!(
        pair == (0.1136, -0.0209) || pair == (-0.0209, 0.1136),
        "got ({phi10}, {phi20})"
    );
    let r = antagonistic_residual(&fig6(), phi10, phi20, 10.0, 220.0).unwrap();
    assert!(r.0.hypot(r.1) < 1e-12, "residual {r:?}");
}

#[test]
fn fig6_from_sensible_guess() {
    let s = solve_antagonistic(&fig6(), 10.0, 220.0, (0.1, -0.02)).unwrap();
    println!("Fig. 6 from (0.1, -0.02): {s:?}");
    check_fig6_solution(s.phi10, s.phi20);
    assert!(s.residual < 1e-12);
    assert!((round4(s.phi10), round4(s.phi20)) == (0.1136, -0.0209));
    // The cubic parametrization (42)-(43): φ = R(cos α, sin α), R² = (σ_t − 2K)/(3K_c).
    let r2 = (220.0 - 200.0) / 1500.0;
    assert!((s.phi10 * s.phi10 + s.phi20 * s.phi20 - r2).abs() < 1e-14);
}

#[test]
fn fig6_from_crude_guesses() {
    for guess in [
        (0.3, -0.3),
        (0.5, 0.0),
        (0.05, -0.2),
        (-0.1, 0.2),
        (1.0, -1.0),
        (0.0, 0.1),
        (2.0, 0.5),
    ] {
        let s = solve_antagonistic(&fig6(), 10.0, 220.0, guess).unwrap();
        println!("Fig. 6 from {guess:?}: {s:?}");
        check_fig6_solution(s.phi10, s.phi20);
        assert!(s.iterations <= 50);
    }
    // the swapped branch from a swapped guess
    let s = solve_antagonistic(&fig6(), 10.0, 220.0, (-0.02, 0.1)).unwrap();
    assert_eq!((round4(s.phi10), round4(s.phi20)), (-0.0209, 0.1136));
}

#[test]
fn symmetric_guess_is_singular() {
    for g in [0.0, 0.05, -0.1] {
        let r = solve_antagonistic(&fig6(), 10.0, 220.0, (g, g));
        assert!(
            matches!(
                r,
                Err(CtrlError::Singular {
                    what: "antagonistic matrix A"
                })
            ),
            "{r:?}"
        );
    }
}

#[test]
fn symmetric_solution_is_singular() {
    // a1 = 2 τ_e(0.05), σ_t = 2 σ(0.05): the only solution is φ₁₀ = φ₂₀ = 0.05 (double root).
    let t = fig6();
    let e = t.eval(0.05).unwrap();
    for guess in [(0.1, 0.0), (0.2, -0.1), (0.06, 0.04)] {
        let r = solve_antagonistic(&t, 2.0 * e.tau, 2.0 * e.sigma, guess);
        println!("symmetric solution from {guess:?}: {r:?}");
        assert!(matches!(r, Err(CtrlError::Singular { .. })), "{r:?}");
    }
}

#[test]
fn linear_transmissions_are_always_singular() {
    let t = Linear::new(100.0).unwrap();
    let r = solve_antagonistic(&t, 10.0, 200.0, (0.1, -0.05));
    assert!(matches!(r, Err(CtrlError::Singular { .. })), "{r:?}");
}

#[test]
fn no_solution_is_an_error() {
    // σ_t < 2K: no real solution of (42)
    let r = solve_antagonistic(&fig6(), 10.0, 150.0, (0.1, -0.1));
    assert!(
        matches!(
            r,
            Err(CtrlError::NoConvergence { .. } | CtrlError::Singular { .. })
        ),
        "{r:?}"
    );
    // |a1| beyond the bound after (43)
    let r = solve_antagonistic(&fig6(), 100.0, 220.0, (0.1, -0.1));
    assert!(r.is_err(), "{r:?}");
}

#[test]
fn non_finite_inputs() {
    let t = fig6();
    for (a1, st, g) in [
        (f64::NAN, 220.0, (0.1, -0.1)),
        (10.0, f64::INFINITY, (0.1, -0.1)),
        (10.0, 220.0, (f64::NAN, -0.1)),
    ] {
        assert!(matches!(
            solve_antagonistic(&t, a1, st, g),
            Err(CtrlError::NonFinite { .. })
        ));
    }
}

#[test]
fn vsa2_solves_and_out_of_domain() {
    let t = VsaII::new(800.0, 1.5).unwrap();
    // pre-charged at rest: φ₁ = +0.3, φ₂ = −0.3 (Sect. 5.2 / DESIGN §5 vsa2-cancel)
    let e1 = t.eval(0.3).unwrap();
    let sigma_t = 2.0 * e1.sigma;
    let a1 = 5.0;
    let s = solve_antagonistic(&t, a1, sigma_t, (0.3, -0.3)).unwrap();
    println!("VSA-II: {s:?}");
    assert!(s.residual < 1e-10 * sigma_t);
    assert!(s.phi10 > s.phi20);
    // a guess outside the domain → OutOfDomain
    let r = solve_antagonistic(&t, a1, sigma_t, (1.5, -0.3));
    assert!(matches!(r, Err(CtrlError::OutOfDomain { .. })), "{r:?}");
    let r = solve_antagonistic(&t, a1, sigma_t, (0.3, -4.0));
    assert!(matches!(r, Err(CtrlError::OutOfDomain { .. })), "{r:?}");
    // iterates never leave the domain, even from a guess near the edge
    let pm = t.phi_max();
    let s = solve_antagonistic(&t, a1, sigma_t, (0.95 * pm, -0.3)).unwrap();
    assert!(s.phi10.abs() < pm && s.phi20.abs() < pm);
}

#[test]
fn rates_after_eq43() {
    let t = fig6();
    let s = solve_antagonistic(&t, 10.0, 220.0, (0.1, -0.02)).unwrap();
    let a = antagonistic_matrix(&t, s.phi10, s.phi20).unwrap();
    let (a1_dot, st_dot) = (3.0, -7.0);
    let (d1, d2) = antagonistic_rates(&a, a1_dot, st_dot).unwrap();
    // A · (d1, d2) = rhs
    assert!((a[0][0] * d1 + a[0][1] * d2 - a1_dot).abs() < 1e-12);
    assert!((a[1][0] * d1 + a[1][1] * d2 - st_dot).abs() < 1e-12);
    // … and equal to finite differences of the solution along the right-hand side.
    let h = 1e-6;
    let p = solve_antagonistic(
        &t,
        10.0 + h * a1_dot,
        220.0 + h * st_dot,
        (s.phi10, s.phi20),
    )
    .unwrap();
    let m = solve_antagonistic(
        &t,
        10.0 - h * a1_dot,
        220.0 - h * st_dot,
        (s.phi10, s.phi20),
    )
    .unwrap();
    assert!(((p.phi10 - m.phi10) / (2.0 * h) - d1).abs() < 1e-6);
    assert!(((p.phi20 - m.phi20) / (2.0 * h) - d2).abs() < 1e-6);
    let (e1, e2) = antagonistic_rates_at(&t, s.phi10, s.phi20, a1_dot, st_dot).unwrap();
    assert_eq!((e1, e2), (d1, d2));
    // singular A
    let a = antagonistic_matrix(&t, 0.1, 0.1).unwrap();
    assert!(matches!(
        antagonistic_rates(&a, 1.0, 1.0),
        Err(CtrlError::Singular { .. })
    ));
    // cubic: det A also vanishes on φ₁φ₂ = K/(3K_c)
    let (p1, p2) = (0.5, (100.0 / 1500.0) / 0.5);
    let a = antagonistic_matrix(&t, p1, p2).unwrap();
    let det = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    assert!(det.abs() < 1e-9, "{det}");
    assert!(matches!(
        antagonistic_rates(&a, 1.0, 1.0),
        Err(CtrlError::Singular { .. })
    ));
    assert!(matches!(
        antagonistic_rates(&[[f64::NAN, 1.0], [0.0, 1.0]], 1.0, 1.0),
        Err(CtrlError::NonFinite { .. })
    ));
    assert!(matches!(
        antagonistic_rates(&a, f64::NAN, 1.0),
        Err(CtrlError::NonFinite { .. })
    ));
}

#[test]
fn warm_solver_chooses_branch_from_measurement() {
    let t = fig6();
    // measured deformations with φ₁ < φ₂ select the branch with φ₁₀ < φ₂₀, even when
    // the Newton iteration started there would converge to the other one.
    let mut w = AntagonisticNewton::default();
    let s = w.solve(&t, 10.0, 220.0, (-0.05, 0.12)).unwrap();
    assert_eq!((round4(s.phi10), round4(s.phi20)), (-0.0209, 0.1136));
    let mut w = AntagonisticNewton::default();
    let s = w.solve(&t, 10.0, 220.0, (0.12, -0.05)).unwrap();
    assert_eq!((round4(s.phi10), round4(s.phi20)), (0.1136, -0.0209));
    assert_eq!(w.previous(), Some((s.phi10, s.phi20)));
    assert_eq!(w.last_iterations(), s.iterations);
    assert_eq!(w.last_residual(), s.residual);
    assert_eq!(w.solves(), 1);
    // a failing step keeps the previous solution
    assert!(w.solve(&t, f64::NAN, 220.0, (0.12, -0.05)).is_err());
    assert_eq!(w.previous(), Some((s.phi10, s.phi20)));
    w.reset();
    assert_eq!(w.previous(), None);
}
