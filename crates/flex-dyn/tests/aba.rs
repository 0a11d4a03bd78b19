//! The articulated-body algorithm ([`aba`], the path of [`forward_dynamics`]) against the
//! CRBA + Cholesky path ([`forward_dynamics_crba`]) on trees with revolute and prismatic
//! joints, and its singular-inertia errors. (Against Pinocchio's ABA: `tests/pinocchio.rs`.)
#![allow(clippy::unwrap_used, clippy::indexing_slicing, clippy::panic)]

use flex_dyn::samples::{self, SampleRng};
use flex_dyn::{
    Data, DynError, Inertia, JointKind, ModelBuilder, Se3, aba, forward_dynamics,
    forward_dynamics_crba,
};

fn rel_err(x: &[f64], r: &[f64]) -> f64 {
    let scale = r.iter().fold(1.0f64, |m, v| m.max(v.abs()));
    x.iter()
        .zip(r)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
        / scale
}

#[test]
fn aba_equals_crba_cholesky() {
    let mut models = vec![
        samples::ur5().unwrap(),
        samples::panda().unwrap(),
        samples::baxter().unwrap(),
        samples::chain(24),
        samples::planar_two_link(),
    ];
    for seed in 0..6 {
        models.push(samples::random_tree(15, seed));
    }
    let mut rng = SampleRng::new(21);
    for model in &models {
        let n = model.nv();
        let mut data = Data::new(model);
        for _ in 0..20 {
            let (q, v, tau) = (
                rng.vec(n, -2.0, 2.0),
                rng.vec(n, -2.0, 2.0),
                rng.vec(n, -10.0, 10.0),
            );
            let reference = forward_dynamics_crba(model, &mut data, &q, &v, &tau)
                .unwrap()
                .clone();
            let ours = aba(model, &mut data, &q, &v, &tau).unwrap().clone();
            let e = rel_err(ours.as_slice(), reference.as_slice());
            assert!(
                e <= 1e-12,
                "{}: ABA vs CRBA relative error {e:e}",
                model.name()
            );
            let fd = forward_dynamics(model, &mut data, &q, &v, &tau).unwrap();
            assert_eq!(fd.as_slice(), ours.as_slice(), "{}", model.name());
        }
    }
}

#[test]
fn aba_singular_is_an_error() {
    let mut b = ModelBuilder::new("massless");
    b.add_joint(
        0,
        "j",
        JointKind::prismatic([1.0, 0.0, 0.0]).unwrap(),
        Se3::IDENTITY,
        Inertia::ZERO,
    )
    .unwrap();
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    assert_eq!(
        aba(&model, &mut data, &[0.3], &[0.1], &[1.0]).unwrap_err(),
        DynError::Singular {
            what: "mass matrix"
        }
    );
    assert_eq!(
        aba(&model, &mut data, &[0.3], &[0.1], &[f64::NAN]).unwrap_err(),
        DynError::NonFinite { what: "tau" }
    );
}
