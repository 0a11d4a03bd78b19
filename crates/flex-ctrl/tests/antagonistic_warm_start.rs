//! Warm-started solution of system (40) of 000_daacad520e10b47d.txt along smooth
//! trajectories sampled at 1 kHz ("a local numerical search around the previous solution").
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::f64::consts::PI;

use flex_ctrl::antagonistic::{AntagonisticNewton, antagonistic_residual};
use flex_ctrl::transmission::{Cubic, Transmission, VsaII};

/// Runs the warm-started solver along (a₁(t), σ_t(t)) for `duration` s at 1 kHz, checks
/// every residual and branch continuity, returns the mean iterations.
fn run(
    t: &dyn Transmission,
    a1: impl Fn(f64) -> f64,
    sigma_t: impl Fn(f64) -> f64,
    measured0: (f64, f64),
    duration: f64,
    extrapolate: bool,
) -> (f64, usize) {
    let mut w = AntagonisticNewton::default().with_extrapolation(extrapolate);
    let dt = 1e-3;
    let steps = (duration / dt).round() as usize;
    let mut prev: Option<(f64, f64)> = None;
    let mut max_it = 0;
    for k in 0..=steps {
        let time = k as f64 * dt;
        let (a, s) = (a1(time), sigma_t(time));
        let sol = w.solve(t, a, s, measured0).unwrap();
        let r = antagonistic_residual(t, sol.phi10, sol.phi20, a, s).unwrap();
        assert!(r.0.hypot(r.1) < 1e-12, "t={time}: residual {r:?}");
        assert_eq!(w.last_iterations(), sol.iterations);
        if let Some((p1, p2)) = prev {
            // the branch is kept: the solution moves continuously
            assert!(
                (sol.phi10 - p1).abs() < 1e-2 && (sol.phi20 - p2).abs() < 1e-2,
                "t={time}"
            );
        }
        prev = Some((sol.phi10, sol.phi20));
        max_it = max_it.max(sol.iterations);
    }
    assert_eq!(w.solves(), steps as u64 + 1);
    (w.mean_iterations(), max_it)
}

#[test]
fn cubic_trajectory_mean_iterations() {
    let t = Cubic::new(100.0, 500.0).unwrap();
    // σ_t within (2K, 4K) and |a₁| below the existence bound after (43).
    let a1 = |time: f64| 2.0 + 8.0 * (2.0 * PI * 0.5 * time).sin();
    let sigma_t = |time: f64| 260.0 + 30.0 * (2.0 * PI * 0.3 * time).sin();
    for extrapolate in [false, true] {
        let (mean, max_it) = run(&t, a1, sigma_t, (0.1, -0.1), 10.0, extrapolate);
        println!("cubic (extrapolate {extrapolate}): mean iterations {mean}, max {max_it}");
        assert!(mean <= 3.0, "mean iterations {mean}");
    }
}

#[test]
fn cubic_fig6_branch_trajectory() {
    // start exactly at the Fig. 6 data and move away smoothly
    let t = Cubic::new(100.0, 500.0).unwrap();
    let a1 = |time: f64| 10.0 * (2.0 * PI * 0.2 * time).cos();
    let sigma_t = |time: f64| 220.0 + 40.0 * (1.0 - (2.0 * PI * 0.1 * time).cos());
    for extrapolate in [false, true] {
        let (mean, max_it) = run(&t, a1, sigma_t, (0.11, -0.02), 5.0, extrapolate);
        println!("cubic, Fig. 6 start (extrapolate {extrapolate}): mean {mean}, max {max_it}");
        assert!(mean <= 3.0, "mean iterations {mean}");
    }
}

#[test]
fn vsa2_trajectory_mean_iterations() {
    let t = VsaII::new(800.0, 1.5).unwrap();
    let s0 = 2.0 * t.stiffness(0.3).unwrap();
    let a1 = |time: f64| 10.0 * (2.0 * PI * 0.5 * time).sin();
    let sigma_t = move |time: f64| s0 * (1.0 + 0.1 * (2.0 * PI * 0.25 * time).sin());
    for extrapolate in [false, true] {
        let (mean, max_it) = run(&t, a1, sigma_t, (0.3, -0.3), 10.0, extrapolate);
        println!("VSA-II (extrapolate {extrapolate}): mean iterations {mean}, max {max_it}");
        assert!(mean <= 3.0, "mean iterations {mean}");
    }
}
