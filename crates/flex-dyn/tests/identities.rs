//! Identities between the algorithms, on real URDFs, chains and random trees (seeded).
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

mod common;
use common::{assert_close, robots};
use flex_dyn::samples::{self, SampleRng};
use flex_dyn::{
    Data, HighOrderOptions, coriolis, crba, forward_dynamics, gravity, gravity_derivatives,
    gravity_jacobian, nonlinear_effects, rnea, rnea_derivatives, rnea_derivatives_staged,
    rnea_derivatives_with, rnea_first_derivative,
};

#[test]
fn mass_matrix_columns_are_rnea_of_unit_accelerations_minus_gravity() {
    let mut rng = SampleRng::new(11);
    for model in robots() {
        let n = model.nv();
        let mut data = Data::new(&model);
        let q = rng.vec(n, -2.0, 2.0);
        let m = crba(&model, &mut data, &q).unwrap().clone();
        let g = gravity(&model, &mut data, &q).unwrap().clone();
        for i in 0..n {
            let mut e = vec![0.0; n];
            e[i] = 1.0;
            let col = rnea(&model, &mut data, &q, &vec![0.0; n], &e).unwrap() - &g;
            assert_close(
                &format!("{} column {i}", model.name()),
                col.as_slice(),
                m.column(i).as_slice(),
                1e-12,
            );
        }
        assert!((&m - m.transpose()).amax() < 1e-12, "M symmetric");
    }
}

#[test]
fn nonlinear_effects_and_coriolis_are_rnea_at_zero_acceleration() {
    let mut rng = SampleRng::new(12);
    for model in robots() {
        let n = model.nv();
        let mut data = Data::new(&model);
        let (q, v) = (rng.vec(n, -2.0, 2.0), rng.vec(n, -1.0, 1.0));
        let tau = rnea(&model, &mut data, &q, &v, &vec![0.0; n])
            .unwrap()
            .clone();
        let nle = nonlinear_effects(&model, &mut data, &q, &v)
            .unwrap()
            .clone();
        assert_close("nle", nle.as_slice(), tau.as_slice(), 1e-13);
        let g = gravity(&model, &mut data, &q).unwrap().clone();
        let c = coriolis(&model, &mut data, &q, &v).unwrap().clone();
        assert_close("c + g", (c + g).as_slice(), tau.as_slice(), 1e-12);
    }
}

#[test]
fn forward_dynamics_inverts_rnea() {
    let mut rng = SampleRng::new(13);
    for model in robots() {
        let n = model.nv();
        let mut data = Data::new(&model);
        let (q, v, tau) = (
            rng.vec(n, -2.0, 2.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -5.0, 5.0),
        );
        let ddq = forward_dynamics(&model, &mut data, &q, &v, &tau)
            .unwrap()
            .clone();
        let back = rnea(&model, &mut data, &q, &v, ddq.as_slice())
            .unwrap()
            .clone();
        assert_close(
            &format!("{} rnea(fd(τ))", model.name()),
            back.as_slice(),
            &tau,
            1e-9,
        );
    }
}

#[test]
fn high_order_identities() {
    let mut rng = SampleRng::new(14);
    for model in robots() {
        let n = model.nv();
        let name = model.name().to_string();
        let mut data = Data::new(&model);
        let (q, v, a, j, s) = (
            rng.vec(n, -2.0, 2.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
            rng.vec(n, -1.0, 1.0),
        );
        let m = crba(&model, &mut data, &q).unwrap().clone();
        let full = rnea_derivatives(&model, &mut data, &q, &v, &a, &j, &s).unwrap();
        let (tau, dtau, ddtau) = (full.tau.clone(), full.dtau.clone(), full.ddtau.clone());
        let plain = rnea(&model, &mut data, &q, &v, &a).unwrap().clone();
        assert_close(
            &format!("{name} tau"),
            tau.as_slice(),
            plain.as_slice(),
            1e-12,
        );
        // τ̇ is affine in the jerk with slope M: τ̇(e_i) − τ̇(0) = M e_i.
        let zero = vec![0.0; n];
        let base = rnea_derivatives(&model, &mut data, &q, &v, &a, &zero, &s)
            .unwrap()
            .dtau
            .clone();
        for i in 0..n {
            let mut e = vec![0.0; n];
            e[i] = 1.0;
            let d = rnea_derivatives(&model, &mut data, &q, &v, &a, &e, &s)
                .unwrap()
                .dtau
                - &base;
            assert_close(
                &format!("{name} dtau column {i}"),
                d.as_slice(),
                m.column(i).as_slice(),
                1e-11,
            );
        }
        // The τ̇-only variant agrees with the full pass.
        let (t1, d1) = rnea_first_derivative(&model, &mut data, &q, &v, &a, &j).unwrap();
        assert_close("first-order tau", t1.as_slice(), tau.as_slice(), 1e-13);
        assert_close("first-order dtau", d1.as_slice(), dtau.as_slice(), 1e-13);
        // The staged pass: stage 1 is the first-order pass at zero jerk, the continuation
        // agrees with the full pass at the jerk and snap the callback sets.
        let (_, d_zero) = rnea_first_derivative(&model, &mut data, &q, &v, &a, &zero).unwrap();
        let d_zero = d_zero.clone();
        let (mut jb, mut sb) = (vec![f64::NAN; n], vec![0.0; n]);
        let st = rnea_derivatives_staged(
            &model,
            &mut data,
            &q,
            &v,
            &a,
            &mut jb,
            &mut sb,
            |d: &Data, jerk: &mut [f64], snap: &mut [f64]| -> flex_dyn::Result<()> {
                assert!(jerk.iter().all(|x| *x == 0.0), "{name}: jerk zeroed");
                assert_close(
                    "staged stage-1 dtau",
                    d.dtau.as_slice(),
                    d_zero.as_slice(),
                    1e-13,
                );
                jerk.copy_from_slice(&j);
                snap.copy_from_slice(&s);
                Ok(())
            },
        )
        .unwrap();
        assert_close("staged tau", st.tau.as_slice(), tau.as_slice(), 1e-13);
        assert_close("staged dtau", st.dtau.as_slice(), dtau.as_slice(), 1e-12);
        assert_close("staged ddtau", st.ddtau.as_slice(), ddtau.as_slice(), 1e-12);
        // Gravity-free pass + gravity derivatives = full pass.
        let nog = HighOrderOptions {
            gravity: false,
            second_derivative: true,
        };
        let r = rnea_derivatives_with(&model, &mut data, &q, &v, &a, &j, Some(&s), nog).unwrap();
        let (t0, d0, dd0) = (r.tau.clone(), r.dtau.clone(), r.ddtau.clone());
        let (g, dg, ddg) = gravity_derivatives(&model, &mut data, &q, &v, &a).unwrap();
        assert_close(
            "tau = tau0 + g",
            (&t0 + g).as_slice(),
            tau.as_slice(),
            1e-12,
        );
        assert_close(
            "dtau = dtau0 + dg",
            (&d0 + dg).as_slice(),
            dtau.as_slice(),
            1e-12,
        );
        assert_close(
            "ddtau = ddtau0 + ddg",
            (&dd0 + ddg).as_slice(),
            ddtau.as_slice(),
            1e-12,
        );
        // ġ = ∂g/∂q q̇.
        let dg = dg.clone();
        let jac = gravity_jacobian(&model, &mut data, &q).unwrap().clone();
        let dg2 = &jac * nalgebra::DVector::from_column_slice(&v);
        assert_close("dg = dg/dq v", dg2.as_slice(), dg.as_slice(), 1e-12);
        // Without gravity at v = a = 0: τ = 0, τ̇ = M q⁽³⁾, τ̈ = M q⁽⁴⁾; all vanish at rest.
        let r =
            rnea_derivatives_with(&model, &mut data, &q, &zero, &zero, &j, Some(&s), nog).unwrap();
        assert!(r.tau.amax() < 1e-14, "{name}: tau0 at rest");
        let mj = &m * nalgebra::DVector::from_column_slice(&j);
        let ms = &m * nalgebra::DVector::from_column_slice(&s);
        assert_close("dtau0 at v=a=0", r.dtau.as_slice(), mj.as_slice(), 1e-12);
        assert_close("ddtau0 at v=a=0", r.ddtau.as_slice(), ms.as_slice(), 1e-12);
        let r = rnea_derivatives_with(&model, &mut data, &q, &zero, &zero, &zero, Some(&zero), nog)
            .unwrap();
        assert!(
            r.tau.amax() == 0.0 && r.dtau.amax() == 0.0 && r.ddtau.amax() == 0.0,
            "{name}: all zero"
        );
    }
}

#[test]
fn one_workspace_shared_by_models_and_configurations_gives_fresh_results() {
    // The joint placements are cached per (model kinematics, q): switching model or q must
    // never reuse stale placements.
    let ur5 = samples::ur5().unwrap();
    // Same size and frames, other kinematics: a longer upper arm.
    let chain = flex_dyn::Model::from_urdf_str(
        &samples::UR5_URDF.replace(r#"xyz="0.0 -0.1197 0.425""#, r#"xyz="0.0 -0.1197 0.6""#),
    )
    .unwrap();
    let mut tilted = ur5.clone();
    tilted.set_gravity([1.0, 2.0, -9.0]).unwrap();
    let mut rng = SampleRng::new(15);
    let mut shared = Data::new(&ur5);
    for _ in 0..5 {
        let (q, v, a) = (
            rng.vec(6, -2.0, 2.0),
            rng.vec(6, -1.0, 1.0),
            rng.vec(6, -1.0, 1.0),
        );
        // The three models really differ at this state (else the test could not see a stale
        // cache).
        let t_ur5 = rnea(&ur5, &mut Data::new(&ur5), &q, &v, &a)
            .unwrap()
            .clone();
        assert!((&t_ur5 - rnea(&chain, &mut Data::new(&chain), &q, &v, &a).unwrap()).amax() > 1e-3);
        assert!(
            (&t_ur5 - rnea(&tilted, &mut Data::new(&tilted), &q, &v, &a).unwrap()).amax() > 1e-3
        );
        for model in [&ur5, &chain, &tilted, &ur5] {
            let fresh = rnea(model, &mut Data::new(model), &q, &v, &a)
                .unwrap()
                .clone();
            let reused = rnea(model, &mut shared, &q, &v, &a).unwrap().clone();
            assert_eq!(fresh, reused, "{}", model.name());
            let fresh_m = crba(model, &mut Data::new(model), &q).unwrap().clone();
            assert_eq!(fresh_m, *crba(model, &mut shared, &q).unwrap());
        }
    }
    assert_eq!(ur5, ur5.clone());
    assert_eq!(
        samples::ur5().unwrap(),
        ur5,
        "equal parameters compare equal"
    );
}
