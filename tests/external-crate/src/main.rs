//! An outside user of `flexjoint = { default-features = false }`: load a URDF, attach elastic
//! drives, run two control laws once and check the torques are finite.

use flexjoint::control::{
    ElasticDrives, ElasticState, FeedbackLinearization, FlGains, GravityCancellation, Reference,
};
use flexjoint::dynamics::{Model, samples};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // From a URDF file (flex-dyn's `urdf` feature) and from the bundled sample.
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/urdf/ur5.urdf");
    let ur5 = Model::from_urdf_file(path)?;
    assert_eq!(ur5, samples::ur5()?);
    let n = ur5.nv();
    let drives = ElasticDrives::uniform(n, 0.5, 5000.0, 0.1, 0.1)?;

    let q = [0.1, -1.2, 1.0, -0.4, 0.3, 0.0];
    let theta: Vec<f64> = q.iter().map(|x| x + 1e-3).collect();
    let v = [0.2; 6];
    let state = ElasticState {
        q: &q,
        theta: &theta,
        dq: &v,
        dtheta: &v,
    };

    let mut cancel = GravityCancellation::new(&ur5, &drives)?;
    let tau = cancel.compute(&state, &[0.0; 6])?;
    assert!(
        tau.iter().all(|t| t.is_finite()),
        "gravity cancellation: {tau}"
    );
    println!("gravity cancellation: tau = {:.4?}", tau.as_slice());

    let mut fl = FeedbackLinearization::new(&ur5, &drives, &FlGains::from_pole(n, 20.0)?)?;
    let zero = [0.0; 6];
    let reference = Reference {
        q: &[0.0; 6],
        dq: &zero,
        ddq: &zero,
        d3q: &zero,
        d4q: &zero,
    };
    let tau = fl.compute(&state, &reference)?;
    assert!(
        tau.iter().all(|t| t.is_finite()),
        "feedback linearization: {tau}"
    );
    println!("feedback linearization: tau = {:.4?}", tau.as_slice());
    Ok(())
}
