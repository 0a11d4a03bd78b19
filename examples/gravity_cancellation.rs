//! Dynamic gravity cancellation (eq. (13) of 000_daacad520e10b47d.txt) on the paper's single
//! elastic link and on a UR5 with elastic drives: one control step each.
//!
//! `cargo run --example gravity_cancellation`

use flexjoint::control::{ElasticDrives, ElasticState, GravityCancellation};
use flexjoint::dynamics::samples;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // Sect. 2.1: M = 8.333, B = 50, m d g0 = 245.25 [N·mm], D_q = 0.1, D_theta = 1, K = 100.
    let link = samples::single_link()?;
    let drives = ElasticDrives::uniform(1, 50.0, 100.0, 0.1, 1.0)?;
    let mut law = GravityCancellation::new(&link, &drives)?; // builds its workspace once
    let state = ElasticState {
        q: &[0.5],
        theta: &[0.2],
        dq: &[0.3],
        dtheta: &[0.1],
    };
    let tau = law.compute(&state, &[1.0])?; // tau = tau_g + tau_0, allocation-free
    println!(
        "single link: tau = {:.6} N·mm (tau_g = {:.6})",
        tau[0],
        tau[0] - 1.0
    );

    // The same law on a 6-DoF arm with drives from a TOML file kept beside the URDF.
    let ur5 = samples::ur5()?;
    let drives = ElasticDrives::from_toml_str(
        "[default]\nmotor_inertia = 0.5\nstiffness = 5000.0\nlink_damping = 0.1\nmotor_damping = 0.1\n",
        &ur5,
    )?;
    let mut law = GravityCancellation::new(&ur5, &drives)?;
    let q = [0.1, -1.2, 1.0, -0.4, 0.3, 0.0];
    let theta: Vec<f64> = q.iter().map(|x| x + 1e-3).collect();
    let v = [0.2; 6];
    let state = ElasticState {
        q: &q,
        theta: &theta,
        dq: &v,
        dtheta: &v,
    };
    let tau = law.compute(&state, &[0.0; 6])?;
    println!("ur5: tau_g = {:.4?} N·m", tau.as_slice());
    // Bad input is an error, never a NaN torque.
    let bad = ElasticState {
        q: &[f64::NAN; 6],
        ..state
    };
    match law.compute(&bad, &[0.0; 6]) {
        Ok(tau) => println!("unexpected torque {tau}"),
        Err(e) => println!("with a NaN in q: {e}"),
    }
    Ok(())
}
