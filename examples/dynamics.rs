//! Load a bundled URDF and run the flex-dyn algorithms: RNEA, gravity, mass matrix, and the
//! high-order RNEA (τ, τ̇, τ̈) no other dynamics library offers.
//!
//! `cargo run --example dynamics [path/to/robot.urdf]`

use flexjoint::dynamics::{
    Data, Model, crba, gravity, gravity_derivatives, rnea, rnea_derivatives, samples,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = match std::env::args().nth(1) {
        Some(path) => Model::from_urdf_file(path)?,
        None => samples::ur5()?,
    };
    let n = model.nv();
    println!(
        "{}: nv = {n}, joints {:?}",
        model.name(),
        model.joint_names()
    );
    let mut data = Data::new(&model); // every buffer allocated once, here
    let q: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 + 1.0).sin()).collect();
    let v = vec![0.5; n];
    let a = vec![-0.2; n];
    let (jerk, snap) = (vec![1.0; n], vec![0.0; n]);

    println!(
        "rnea(q, v, a) = {:.4?}",
        rnea(&model, &mut data, &q, &v, &a)?.as_slice()
    );
    println!(
        "gravity(q)    = {:.4?}",
        gravity(&model, &mut data, &q)?.as_slice()
    );
    let m = crba(&model, &mut data, &q)?;
    println!("M(q) diagonal = {:.4?}", m.diagonal().as_slice());
    let d = rnea_derivatives(&model, &mut data, &q, &v, &a, &jerk, &snap)?;
    println!("tau-dot       = {:.4?}", d.dtau.as_slice());
    println!("tau-ddot      = {:.4?}", d.ddtau.as_slice());
    let (_, dg, ddg) = gravity_derivatives(&model, &mut data, &q, &v, &a)?;
    println!("g-dot         = {:.4?}", dg.as_slice());
    println!("g-ddot        = {:.4?}", ddg.as_slice());
    Ok(())
}
