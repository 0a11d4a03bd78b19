//! The antagonistic VSA solver of Sect. 5 of 000_daacad520e10b47d.txt: the 2×2 system (40)
//! for the paper's Fig. 6 data, cold and warm-started.
//!
//! `cargo run --example vsa_solver`

use flexjoint::control::{AntagonisticNewton, Cubic, solve_antagonistic};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let t = Cubic::new(100.0, 500.0)?; // K = 100, K_c = 500 (Sect. 4.1)
    let s = solve_antagonistic(&t, 10.0, 220.0, (0.1, -0.02))?; // a1 = 10, sigma_t = 220
    println!(
        "Fig. 6: (phi10, phi20) = ({:.4}, {:.4}) rad in {} iterations, residual {:.1e}",
        s.phi10, s.phi20, s.iterations, s.residual
    );
    // In a control loop: warm start from the previous solution.
    let mut newton = AntagonisticNewton::default();
    let mut total = 0;
    for k in 0..1000 {
        let time = k as f64 * 1e-3;
        let a1 = 10.0 + 2.0 * (time * 3.0).sin();
        // (0.1, -0.02): the measured deformations (phi1, phi2), which pick the branch at start-up.
        let sol = newton.solve(&t, a1, 220.0, (0.1, -0.02))?;
        total += sol.iterations;
    }
    println!(
        "warm-started along a 1 kHz trajectory: {:.2} iterations on average",
        total as f64 / 1000.0
    );
    Ok(())
}
