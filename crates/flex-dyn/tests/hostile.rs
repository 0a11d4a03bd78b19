//! Big and hostile models: long chains load in near-linear time, models too big for their
//! workspace are refused at load time (no abort), absurd parameters are refused and the
//! algorithms never return non-finite outputs.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::indexing_slicing,
    clippy::panic
)]

use std::fmt::Write;

use flex_dyn::{
    Data, DynError, MAX_MATRIX_BYTES, MAX_NV, Model, coriolis, crba, forward_dynamics,
    forward_kinematics, gravity, gravity_derivatives, gravity_jacobian, nonlinear_effects, rnea,
    rnea_derivatives, rnea_first_derivative, samples,
};

/// A serial chain of `n` revolute joints (`n + 1` links), with the last link's mass `mass`.
fn chain(n: usize, mass: &str) -> String {
    let mut s = String::with_capacity(400 * (n + 1));
    s.push_str("<robot name=\"chain\">\n");
    for i in 0..=n {
        let m = if i == n { mass } else { "1" };
        writeln!(
            s,
            r#"<link name="l{i}"><inertial><origin xyz="0 0 0.05"/><mass value="{m}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>"#
        )
        .unwrap();
    }
    for i in 1..=n {
        writeln!(
            s,
            r#"<joint name="j{i}" type="revolute"><parent link="l{}"/><child link="l{i}"/><origin xyz="0 0 0.1"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
            i - 1
        )
        .unwrap();
    }
    s.push_str("</robot>\n");
    s
}

#[test]
fn max_nv_matches_the_byte_limit() {
    let bytes = |n: usize| (n as u128) * (n as u128) * 8;
    assert!(bytes(MAX_NV) <= u128::from(MAX_MATRIX_BYTES));
    assert!(bytes(MAX_NV + 1) > u128::from(MAX_MATRIX_BYTES));
}

#[test]
fn a_20000_link_chain_loads() {
    let m = Model::from_urdf_str(&chain(20_000, "1")).unwrap();
    assert_eq!(m.nv(), 20_000);
    assert_eq!(m.joint_names()[0], "j1");
    assert_eq!(m.joint_names()[19_999], "j20000");
    assert_eq!(m.parents()[20_000], 19_999);
    assert_eq!(m.frames().len(), 20_001);
}

#[test]
fn a_200000_link_chain_is_refused_not_an_abort() {
    let e = Model::from_urdf_str(&chain(200_000, "1")).unwrap_err();
    let msg = e.to_string();
    assert!(
        matches!(e, DynError::InvalidModel { .. }),
        "{e:?} should be InvalidModel"
    );
    assert!(msg.contains("nv = 200000"), "{msg}");
    assert!(msg.contains("320000000000 bytes"), "{msg}");
}

#[test]
fn just_over_the_limit_is_refused_by_the_builder() {
    let mut b = flex_dyn::ModelBuilder::new("long");
    let body = flex_dyn::Inertia::new(
        1.0,
        nalgebra::Vector3::zeros(),
        nalgebra::Matrix3::identity() * 1e-3,
    );
    let kind = flex_dyn::JointKind::revolute([0.0, 0.0, 1.0]).unwrap();
    for i in 0..=MAX_NV {
        b.add_joint(i, &format!("j{i}"), kind, flex_dyn::Se3::IDENTITY, body)
            .unwrap();
    }
    let e = b.build().unwrap_err();
    assert!(
        e.to_string().contains(&format!("nv = {}", MAX_NV + 1)),
        "{e}"
    );
}

#[test]
fn absurd_mass_is_refused_at_load_naming_the_link() {
    let e = Model::from_urdf_str(&chain(3, "1e308")).unwrap_err();
    assert!(
        matches!(e, DynError::InvalidInertia { ref link, .. } if link == "l3"),
        "{e:?}"
    );
    let e = Model::from_urdf_str(&chain(3, "1e101")).unwrap_err();
    assert!(matches!(e, DynError::InvalidInertia { .. }), "{e:?}");
    // Large but within the limit: loads.
    Model::from_urdf_str(&chain(3, "1e99")).unwrap();
}

#[test]
fn absurd_payload_is_refused() {
    let m = samples::ur5().unwrap();
    let frame = m.frames().last().unwrap().name.clone();
    let e = m
        .with_payload(&frame, 1e300, [0.0; 3], [[0.0; 3]; 3])
        .unwrap_err();
    assert!(matches!(e, DynError::InvalidModel { .. }), "{e:?}");
}

#[test]
fn huge_states_give_non_finite_errors_not_nan() {
    let model = samples::ur5().unwrap();
    let mut data = Data::new(&model);
    let n = model.nv();
    let q = vec![0.3; n];
    let big = vec![1e200; n];
    let zero = vec![0.0; n];
    let non_finite = |e: DynError| matches!(e, DynError::NonFinite { .. });
    let e = rnea(&model, &mut data, &q, &big, &zero).unwrap_err();
    assert!(non_finite(e.clone()), "{e:?}");
    assert!(e.to_string().contains("rnea"), "{e}");
    let e = rnea(&model, &mut data, &q, &zero, &vec![1e308; n]).unwrap_err();
    assert!(non_finite(e), "accelerations 1e308");
    assert!(non_finite(
        nonlinear_effects(&model, &mut data, &q, &big).unwrap_err()
    ));
    assert!(non_finite(
        coriolis(&model, &mut data, &q, &big).unwrap_err()
    ));
    assert!(non_finite(
        rnea_derivatives(&model, &mut data, &q, &big, &zero, &zero, &zero).unwrap_err()
    ));
    assert!(non_finite(
        rnea_first_derivative(&model, &mut data, &q, &big, &zero, &zero).unwrap_err()
    ));
    assert!(non_finite(
        gravity_derivatives(&model, &mut data, &q, &big, &zero).unwrap_err()
    ));
    let e = forward_dynamics(&model, &mut data, &q, &big, &zero).unwrap_err();
    assert!(
        matches!(e, DynError::NonFinite { .. } | DynError::Singular { .. }),
        "{e:?}"
    );
    // After the errors, ordinary inputs work again and are finite.
    let tau = rnea(&model, &mut data, &q, &zero, &zero).unwrap();
    assert!(tau.iter().all(|t| t.is_finite()));
}

#[test]
fn huge_but_valid_parameters_with_huge_states_are_caught() {
    // Masses at the limit and large configurations/velocities: whatever overflows is an error.
    let model = Model::from_urdf_str(&chain(4, "1e100")).unwrap();
    let mut data = Data::new(&model);
    let q = [1e150; 4];
    let v = [1e150; 4];
    let z = [0.0; 4];
    for r in [
        rnea(&model, &mut data, &q, &v, &z).cloned(),
        gravity(&model, &mut data, &q).cloned(),
        nonlinear_effects(&model, &mut data, &q, &v).cloned(),
    ] {
        match r {
            Ok(t) => assert!(t.iter().all(|x| x.is_finite())),
            Err(e) => assert!(matches!(e, DynError::NonFinite { .. }), "{e:?}"),
        }
    }
    for r in [
        crba(&model, &mut data, &q).cloned(),
        gravity_jacobian(&model, &mut data, &q).cloned(),
    ] {
        match r {
            Ok(m) => assert!(m.iter().all(|x| x.is_finite())),
            Err(e) => assert!(matches!(e, DynError::NonFinite { .. }), "{e:?}"),
        }
    }
    let fk = forward_kinematics(&model, &mut data, &q).unwrap();
    assert!(
        fk.iter()
            .all(|m| m.translation.iter().all(|x| x.is_finite()))
    );
}
